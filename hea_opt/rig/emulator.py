"""The rig emulator: the simulated joint served over the wire protocol, rig side, in real time.

:class:`RigCore` is the rig's logic with time passed in (no sockets, no threads):
validation and dropping of invalid datagrams, stale sequence numbers, clipping, the
watchdog with its latched fault, and the safe states. :class:`Emulator` runs it: a
plant thread steps the simulated joint at ``rate_hz`` on absolute time, and a UDP
server thread answers each valid command with one state. This is the behaviour
``docs/rig-side.md`` asks of the MicroLabBox model.
"""

from __future__ import annotations

import logging
import math
import socket
import threading
import time
from collections import Counter
from collections.abc import Callable
from dataclasses import replace
from typing import Any

from hea_opt.model.params import JointParams
from hea_opt.rig.protocol import (
    DatagramError,
    FaultCode,
    Flags,
    Mode,
    State,
    WireSafeState,
    pack_state,
    seq_newer,
    unpack_command,
)
from hea_opt.validation import positive_scalar

log = logging.getLogger(__name__)


class RigCore:
    """The rig's side of the protocol. Pressures in kPa (wire units), time in s.

    Parameters
    ----------
    plant
        Anything with ``read() -> JointState`` (SI) and ``step(p1, p2)`` [Pa]; the
        core itself never steps it (the caller does, with :meth:`applied_pa`).
    p_max_kpa
        The rig's pressure ceiling [kPa]; commands are clipped to 0..p_max.
    ramp_rate_kpa_s
        Ramp-down rate of the ``ramp`` safe state [kPa/s].
    over_pressure_margin_kpa
        Measured pressure above p_max by more than this latches an over-pressure fault.
    """

    def __init__(
        self,
        plant: Any,
        *,
        p_max_kpa: float,
        ramp_rate_kpa_s: float = 200.0,
        over_pressure_margin_kpa: float = 50.0,
        t0: float = 0.0,
    ) -> None:
        self.plant = plant
        self.p_max_kpa = positive_scalar("p_max_kpa", p_max_kpa)
        self.ramp_rate = positive_scalar("ramp_rate_kpa_s", ramp_rate_kpa_s)
        self.margin = over_pressure_margin_kpa
        self.t0 = t0
        self.applied = (0.0, 0.0)
        self.running = False
        self.latched = False
        self.watchdog_tripped = False
        self.sensor_fault = False
        self.fault = FaultCode.NONE
        self.ramping = False
        self.have_cmd = False
        self.last_seq = 0
        self.last_valid_t = -math.inf
        self.watchdog_ms = 1000
        self.safe_state = WireSafeState.VENT
        self.state_seq = 0
        self.dropped = 0
        self.dropped_by_reason: Counter[str] = Counter()
        self.accepted = 0
        self.stale = 0
        self.trips = 0

    # -- commands -------------------------------------------------------------
    def handle(self, data: bytes, now: float) -> bytes | None:
        """One datagram in; the reply, or None when it is invalid (dropped, counted)."""
        self.check(now)
        try:
            cmd = unpack_command(data)
        except DatagramError as exc:
            self.dropped += 1
            self.dropped_by_reason[exc.reason] += 1
            return None
        if self.have_cmd and not seq_newer(cmd.seq, self.last_seq):
            self.stale += 1
            return self.reply(now)
        self.have_cmd = True
        self.last_seq = cmd.seq
        self.last_valid_t = now
        self.watchdog_ms = cmd.watchdog_ms
        self.safe_state = WireSafeState(cmd.safe_state)
        self.accepted += 1
        clipped = False
        mode = Mode(cmd.mode)
        if mode is Mode.RESET:
            self.latched = self.watchdog_tripped = self.sensor_fault = False
            self.fault = FaultCode.NONE
            self.ramping = self.running = False
        elif mode is Mode.VENT:
            self.applied = (0.0, 0.0)  # venting is always allowed, latched or not
            self.ramping = self.running = False
        elif mode is Mode.HOLD:
            if not self.latched:
                self.ramping = self.running = False
        else:
            p1 = min(max(cmd.p1_kpa, 0.0), self.p_max_kpa)
            p2 = min(max(cmd.p2_kpa, 0.0), self.p_max_kpa)
            clipped = (p1, p2) != (cmd.p1_kpa, cmd.p2_kpa)
            if not self.latched:
                self.applied = (p1, p2)
                self.running = True
                self.ramping = False
        return self.reply(now, clipped=clipped)

    def check(self, now: float) -> None:
        """The watchdog: no valid command for watchdog_ms trips it (once; then latched)."""
        if (
            self.have_cmd
            and not self.latched
            and (now - self.last_valid_t) * 1e3 > self.watchdog_ms + 1e-9
        ):  # (1e-9 ms: float time stamps, so that "exactly watchdog_ms" is not a trip)
            self.watchdog_tripped = True
            self._latch(FaultCode.WATCHDOG, self.safe_state)

    def _latch(self, code: FaultCode, safe: WireSafeState) -> None:
        self.latched = True
        self.trips += 1
        self.fault = code
        self.running = False
        if safe is WireSafeState.VENT:
            self.applied = (0.0, 0.0)
        elif safe is WireSafeState.RAMP:
            self.ramping = True
        log.info("rig fault latched: %s, safe state %s", code.name, safe.name)

    def tick(self, now: float, dt: float) -> None:
        """Called every plant step: watchdog, ramp-down, sensor and over-pressure checks."""
        self.check(now)
        if self.ramping:
            d = self.ramp_rate * dt
            a, b = max(self.applied[0] - d, 0.0), max(self.applied[1] - d, 0.0)
            self.applied = (a, b)
            if a == 0.0 and b == 0.0:
                self.ramping = False

    def applied_pa(self) -> tuple[float, float]:
        return self.applied[0] * 1e3, self.applied[1] * 1e3

    # -- state ----------------------------------------------------------------
    def reply(self, now: float, clipped: bool = False) -> bytes:
        st = self.plant.read()
        vals = (st.angle, st.p1, st.p2)
        if not all(math.isfinite(v) for v in vals) and not self.sensor_fault:
            self.sensor_fault = True
            if not self.latched:
                self._latch(FaultCode.SENSOR, self.safe_state)
        elif not self.latched and max(st.p1, st.p2) / 1e3 > self.p_max_kpa + self.margin:
            self._latch(FaultCode.OVER_PRESSURE, WireSafeState.VENT)
        flags = 0
        if self.running:
            flags |= Flags.RUNNING
        if self.latched:
            flags |= Flags.FAULT_LATCHED
        if self.watchdog_tripped:
            flags |= Flags.WATCHDOG
        if clipped:
            flags |= Flags.CLIPPED
        if self.sensor_fault:
            flags |= Flags.SENSOR_FAULT
        self.state_seq = (self.state_seq + 1) % (1 << 32)
        return pack_state(
            State(
                flags=int(flags),
                seq_echo=self.last_seq,
                state_seq=self.state_seq,
                t_rig=now - self.t0,
                angle=st.angle,
                p1_kpa=st.p1 / 1e3,
                p2_kpa=st.p2 / 1e3,
                f1=st.f1,
                f2=st.f2,
                p_max_kpa=self.p_max_kpa,
                fault=int(self.fault),
            )
        )


class Emulator:
    """The simulated joint over UDP, rig side, in real time.

    Parameters
    ----------
    params
        Joint parameters of the simulated plant (default: the ``paper`` preset).
    plant_config
        :class:`hea_opt.sim.PlantConfig`; its ``dt`` is replaced by ``1 / rate_hz``.
    host, port
        Address to bind; port 0 picks a free one (see :attr:`port`).
    rate_hz
        Plant step rate [Hz]; default 1000.
    seed
        Plant noise seed.
    plant
        A ready plant (tests); overrides params/plant_config.
    p_max_kpa
        The rig's ceiling [kPa]; default ``params.p_max_kpa``.
    """

    def __init__(
        self,
        params: JointParams | None = None,
        plant_config: Any = None,
        *,
        host: str = "127.0.0.1",
        port: int = 0,
        rate_hz: float = 1000.0,
        seed: int = 0,
        plant: Any = None,
        p_max_kpa: float | None = None,
        ramp_rate_kpa_s: float = 200.0,
        clock: Callable[[], float] = time.perf_counter,
    ) -> None:
        from hea_opt.model.params import PRESETS

        self.params = params if params is not None else PRESETS["paper"]
        self.rate_hz = positive_scalar("rate", rate_hz)
        self.host, self._port = host, int(port)
        self._clock = clock
        if plant is None:
            from hea_opt.sim import Plant, PlantConfig

            cfg = plant_config if plant_config is not None else PlantConfig()
            cfg = replace(cfg, dt=1.0 / self.rate_hz)
            plant = Plant(self.params, config=cfg, seed=seed)
        self.plant = plant
        pmax = self.params.p_max_kpa if p_max_kpa is None else p_max_kpa
        self.core = RigCore(plant, p_max_kpa=pmax, ramp_rate_kpa_s=ramp_rate_kpa_s)
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._sock: socket.socket | None = None
        self.plant_steps = 0
        self.plant_late = 0
        self.replies = 0

    @property
    def port(self) -> int:
        return self._port

    @property
    def url(self) -> str:
        return f"udp://{self.host}:{self._port}"

    def start(self) -> Emulator:
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind((self.host, self._port))
        s.settimeout(0.05)
        self._sock = s
        self._port = s.getsockname()[1]
        self._t0 = self._clock()
        self.core.t0 = self._t0
        for target, name in ((self._run_plant, "rig-plant"), (self._serve, "rig-udp")):
            th = threading.Thread(target=target, name=name, daemon=True)
            th.start()
            self._threads.append(th)
        return self

    def stop(self) -> None:
        self._stop.set()
        for th in self._threads:
            th.join(timeout=2.0)
        self._threads.clear()
        if self._sock is not None:
            self._sock.close()
            self._sock = None

    def wait(self, timeout: float | None = None) -> bool:
        """Block until :meth:`stop` is called (from a signal handler or another thread)."""
        return self._stop.wait(timeout)

    def request_stop(self) -> None:
        self._stop.set()

    def __enter__(self) -> Emulator:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()

    def counters(self) -> dict[str, Any]:
        c = self.core
        return {
            "accepted": c.accepted,
            "stale": c.stale,
            "dropped": c.dropped,
            "dropped_by_reason": dict(c.dropped_by_reason),
            "replies": self.replies,
            "watchdog_trips": c.trips,
            "plant_steps": self.plant_steps,
            "plant_late": self.plant_late,
        }

    def _run_plant(self) -> None:
        dt = 1.0 / self.rate_hz
        steps = 0
        while not self._stop.is_set():
            now = self._clock()
            due = int((now - self._t0) / dt)
            if due - steps > 100:  # far behind (the machine stalled): skip, do not bunch
                self.plant_late += due - steps - 1
                steps = due - 1
            with self._lock:
                while steps < due:
                    steps += 1
                    self.core.tick(self._t0 + steps * dt, dt)
                    self.plant.step(*self.core.applied_pa())
                self.plant_steps = steps
            nxt = self._t0 + (steps + 1) * dt
            delay = nxt - self._clock()
            if delay > 0:
                time.sleep(delay)

    def _serve(self) -> None:
        sock = self._sock
        if sock is None:
            return
        while not self._stop.is_set():
            try:
                data, addr = sock.recvfrom(2048)
            except TimeoutError:
                continue
            except OSError:
                if self._stop.is_set():
                    return
                continue
            with self._lock:
                reply = self.core.handle(data, self._clock())
            if reply is not None:
                try:
                    sock.sendto(reply, addr)
                    self.replies += 1
                except OSError as exc:
                    log.warning("reply to %s failed: %s", addr, exc)
