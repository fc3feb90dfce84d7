"""Test doubles for the rig layer: an ideal plant, a fake transport and a fake rig.

``FakeTransport`` puts a real :class:`~hea_opt.rig.emulator.RigCore` (the emulator's
rig logic) behind a :class:`~hea_opt.rig.clock.FakeClock`, records every datagram
the host sends, and injects faults on cue: replies stop, write errors, NaN sensors,
stale or corrupted replies. ``recv`` with nothing queued advances the fake clock by
its timeout, so watchdog timings are exact and nothing sleeps.
"""

from __future__ import annotations

import math
import os
import subprocess
import sys
import tempfile
from collections import deque
from collections.abc import Callable

from hea_opt.model.equilibrium import forward
from hea_opt.model.params import JointParams
from hea_opt.rig.clock import FakeClock
from hea_opt.rig.emulator import RigCore
from hea_opt.rig.protocol import Command, unpack_command
from hea_opt.types import JointState


class IdealPlant:
    """Pressures follow the command at once; the angle sits at the model equilibrium.

    ``nan_sensors = True`` makes ``read()`` return NaN pressures (a sensor fault).
    """

    def __init__(self, params: JointParams, dt: float = 1e-3) -> None:
        self.params = params
        self.dt = dt
        self.t = 0.0
        self.steps = 0
        self.p1 = 0.0
        self.p2 = 0.0
        self.theta = 0.0
        self.nan_sensors = False
        self.commands: list[tuple[float, float]] = []

    def reset(self, theta: float | None = None, p1: float = 0.0, p2: float = 0.0) -> None:
        self.t, self.steps, self.p1, self.p2 = 0.0, 0, p1, p2
        self.theta = float(forward(self.params, p1, p2)[0]) if theta is None else theta

    def step(self, p1_cmd: float, p2_cmd: float) -> None:
        if not (math.isfinite(p1_cmd) and math.isfinite(p2_cmd)):
            raise ValueError("non-finite command reached the plant")
        self.commands.append((p1_cmd, p2_cmd))
        self.p1, self.p2 = p1_cmd, p2_cmd
        self.theta = float(forward(self.params, p1_cmd, p2_cmd)[0])
        self.steps += 1
        self.t = self.steps * self.dt

    def advance(self, p1_cmd: float, p2_cmd: float, duration: float) -> None:
        for _ in range(int(round(duration / self.dt))):
            self.step(p1_cmd, p2_cmd)

    def read(self) -> JointState:
        nan = math.nan
        if self.nan_sensors:
            return JointState(t=self.t, angle=self.theta, p1=nan, p2=nan, seq=self.steps)
        return JointState(t=self.t, angle=self.theta, p1=self.p1, p2=self.p2, seq=self.steps)


class FakeTransport:
    """A transport wired to a fake rig (RigCore + IdealPlant) on a fake clock.

    Attributes
    ----------
    sent
        Every datagram ``sendto`` was given, in order (also those that were "lost").
    replying
        False: the rig receives nothing and answers nothing (a cable pulled).
    write_error
        An exception ``sendto`` raises (nothing recorded as delivered).
    mutate
        Optional ``f(reply) -> reply | None`` applied to each reply (corrupt, drop, ...).
    latency
        Time a reply takes [s] (advances the fake clock in ``recv``).
    """

    def __init__(
        self,
        params: JointParams,
        clock: FakeClock | None = None,
        *,
        p_max_kpa: float | None = None,
        dt: float = 1e-3,
    ) -> None:
        self.clock = clock or FakeClock()
        self.plant = IdealPlant(params, dt)
        self.core = RigCore(
            self.plant, p_max_kpa=params.p_max_kpa if p_max_kpa is None else p_max_kpa
        )
        self.sent: list[bytes] = []
        self.delivered: list[bytes] = []
        self.replying = True
        self.write_error: BaseException | None = None
        self.mutate: Callable[[bytes], bytes | None] | None = None
        self.latency = 0.0
        self._queue: deque[bytes] = deque()
        self.opened = False
        self.closed = False

    # Transport API --------------------------------------------------------
    def open(self) -> None:
        self.opened = True

    def close(self) -> None:
        self.closed = True
        self._queue.clear()  # like a socket: unread datagrams die with it

    def sendto(self, data: bytes) -> None:
        if self.write_error is not None:
            raise self.write_error
        self.sent.append(bytes(data))
        self._advance_rig()
        if not self.replying:
            return
        self.delivered.append(bytes(data))
        reply = self.core.handle(bytes(data), self.clock.now())
        if reply is not None and self.mutate is not None:
            reply = self.mutate(reply)
        if reply is not None:
            self._queue.append(reply)

    def recv(self, timeout: float) -> bytes | None:
        if self._queue:
            if self.latency:
                self.clock.advance(min(self.latency, max(timeout, 0.0)))
            return self._queue.popleft()
        self.clock.advance(max(timeout, 0.0))
        self._advance_rig()
        return None

    # helpers --------------------------------------------------------------
    def _advance_rig(self) -> None:
        dt = self.plant.dt
        while self.plant.t + dt <= self.clock.now() - self.core.t0 + 1e-12:
            self.core.tick(self.core.t0 + self.plant.t + dt, dt)
            self.plant.step(*self.core.applied_pa())

    def commands(self) -> list[Command]:
        """Every datagram sent, decoded (raises if one is not a valid command)."""
        return [unpack_command(d) for d in self.sent]


def start_emulator_process(*extra: str) -> tuple[subprocess.Popen[str], int]:
    """``hea-opt rig-emulator --port 0 [extra]`` in a subprocess -> (process, bound port).

    The caller owns the process (terminate it; its stdout carries the final counters).
    Used by the tests and benchmarks that need the emulator in another process.
    """
    env = dict(os.environ, PYTHONUNBUFFERED="1")
    # stderr into a file, not a pipe: a pipe nobody reads would block the emulator once full
    errfile = tempfile.TemporaryFile(mode="w+")
    proc = subprocess.Popen(
        [sys.executable, "-m", "hea_opt.cli.main", "rig-emulator", "--port", "0", *extra],
        stdout=subprocess.PIPE,
        stderr=errfile,
        text=True,
        env=env,
    )
    line = proc.stdout.readline() if proc.stdout is not None else ""
    if "port" not in line:
        proc.kill()
        proc.wait(timeout=10)
        errfile.seek(0)
        raise RuntimeError(f"emulator did not start: {line!r} {errfile.read()!r}")
    return proc, int(line.rsplit("port ", 1)[1].rstrip(")\n").strip())
