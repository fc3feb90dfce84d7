"""The control loop: fixed rate on absolute time, every cycle logged, safe on every way out.

:func:`run_closed_loop` is the one code path for simulated and real-time runs; only
the clock differs (a :class:`~hea_opt.rig.clock.FakeClock` for ``SimDriver``, the
monotonic clock for UDP). Cycle ``k`` is scheduled at ``t0 + k / rate`` (no drift).
A cycle that ends after the next deadline is an overrun; if the loop falls more than
a whole period behind, the missed slots are skipped (the reference stays on time).

Each cycle: ``driver.read()`` -> ``controller.step(state, window)`` ->
``driver.write(cmd)`` -> one log row. Any exception (a rig timeout, a refused
command, Ctrl-C) first puts the rig in its safe state, then closes the log whole,
then propagates, carrying the partial :class:`RunResult` as ``exc.run_result``.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.control.base import Controller
from hea_opt.errors import InvalidInputError
from hea_opt.rig.clock import Clock
from hea_opt.rig.driver import Driver, DriverState
from hea_opt.rig.log import COLUMNS, RunLogWriter
from hea_opt.trajectory import Trajectory
from hea_opt.types import PressureCommand
from hea_opt.validation import positive_scalar

log = logging.getLogger(__name__)
Array = NDArray[np.float64]


@dataclass
class RunResult:
    """What a closed-loop run did. Arrays are SI (rad, Pa, s), one entry per cycle.

    ``status`` holds each cycle's controller status; ``jitter`` the wake-up lateness
    of each cycle [s]; ``t_sent`` the driver clock's time [s] at which its safety
    filter took each command (the slew limit acts on these times; the log's ``t_s``
    is the schedule); ``outcome`` is ``complete``, ``fault``, ``controller-fault``
    or ``interrupted``; ``error`` the one-line reason when not complete.
    """

    rate_hz: float
    t: Array
    angle_ref: Array
    stiffness_ref: Array
    angle: Array
    stiffness_est: Array
    p1_cmd: Array
    p2_cmd: Array
    p1: Array
    p2: Array
    solve_time: Array
    status: list[str]
    jitter: Array
    overruns: int = 0
    skipped: int = 0
    fallbacks: int = 0
    faults: int = 0
    outcome: str = "complete"
    error: str | None = None
    p_min: float = 0.0
    p_max: float = math.nan
    t_sent: Array | None = None
    #: activate() found a watchdog latch an earlier session left and reset it
    rig_latch_cleared: bool = False
    log_path: Path | None = None
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def cycles(self) -> int:
        return int(self.t.size)

    def log_columns(self) -> dict[str, Any]:
        """The columns as the log writes them (degrees, kPa, ms)."""
        return {
            "t_s": self.t,
            "angle_ref_deg": np.degrees(self.angle_ref),
            "stiffness_ref": self.stiffness_ref,
            "angle_deg": np.degrees(self.angle),
            "stiffness_est": self.stiffness_est,
            "p1_cmd_kpa": self.p1_cmd / 1e3,
            "p2_cmd_kpa": self.p2_cmd / 1e3,
            "p1_kpa": self.p1 / 1e3,
            "p2_kpa": self.p2 / 1e3,
            "solve_ms": self.solve_time * 1e3,
            "status": list(self.status),
        }

    def summary(self) -> dict[str, Any]:
        """The ``--json`` summary: angle_rms_deg, angle_max_deg, stiffness_rms,
        solve_ms_median, solve_ms_p99, overruns, fallbacks, faults, and more."""
        err = np.degrees(self.angle - self.angle_ref)
        kerr = self.stiffness_est - self.stiffness_ref
        kerr = kerr[np.isfinite(kerr)]
        solve = self.solve_time * 1e3
        n = self.cycles

        def stat(f: Callable[[Array], Any], a: Array) -> float:
            return float(f(a)) if a.size else math.nan

        return {
            "angle_rms_deg": stat(lambda a: np.sqrt(np.mean(a**2)), err),
            "angle_max_deg": stat(lambda a: np.max(np.abs(a)), err),
            "stiffness_rms": stat(lambda a: np.sqrt(np.mean(a**2)), kerr),
            "solve_ms_median": stat(np.median, solve),
            "solve_ms_p99": stat(lambda a: np.percentile(a, 99), solve),
            "overruns": int(self.overruns),
            "fallbacks": int(self.fallbacks),
            "faults": int(self.faults),
            "cycles": n,
            "skipped": int(self.skipped),
            "rate_hz": float(self.rate_hz),
            "duration_s": float(n / self.rate_hz),
            "overrun_pct": 100.0 * self.overruns / n if n else math.nan,
            "jitter_ms_p99": stat(lambda a: np.percentile(a, 99), self.jitter * 1e3),
            "jitter_ms_max": stat(np.max, self.jitter * 1e3),
            "outcome": self.outcome,
            "error": self.error,
            "rig_latch_cleared": bool(self.rig_latch_cleared),
        }


class _Recorder:
    def __init__(self) -> None:
        self.cols: dict[str, list[float]] = {c: [] for c in COLUMNS if c != "status"}
        self.status: list[str] = []
        self.jitter: list[float] = []
        self.t_sent: list[float] = []


def run_closed_loop(
    driver: Driver,
    controller: Controller,
    reference: Trajectory,
    *,
    rate_hz: float,
    duration: float | None = None,
    horizon: int = 50,
    log_path: str | Path | None = None,
    clock: Clock | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> RunResult:
    """Run ``controller`` on ``driver`` tracking ``reference`` at ``rate_hz``.

    Parameters
    ----------
    driver
        Any driver; configured and activated here if it is not yet. Left disarmed in
        its safe state (configured policy) at the end; not closed.
    controller
        Anything with the :class:`~hea_opt.control.base.Controller` interface.
    reference
        Angle [rad] and stiffness [N m/rad] over time; ``reference.t[0]`` is the start.
    rate_hz
        Control rate [Hz].
    duration
        Run length [s]; default the reference's length. ``round(duration * rate_hz)``
        cycles, at t = 0, 1/rate, ...
    horizon
        Reference window length N handed to the controller (N + 1 samples).
    log_path
        CSV log (see :mod:`hea_opt.rig.log`); None for no file.
    clock
        Default: the driver's clock.
    progress
        Called as ``progress(cycle, cycles)`` after every cycle.
    """
    rate = positive_scalar("rate", rate_hz)
    if isinstance(horizon, bool) or not isinstance(horizon, int) or horizon < 1:
        raise InvalidInputError("horizon", f"must be an integer >= 1, got {horizon!r}")
    dur = reference.duration if duration is None else positive_scalar("duration", duration)
    n = max(1, int(round(dur * rate)))
    period = 1.0 / rate
    clk = clock or driver.clock
    writer = RunLogWriter(log_path) if log_path is not None else None
    rec = _Recorder()
    result_box: dict[str, Any] = {"overruns": 0, "skipped": 0, "fallbacks": 0, "faults": 0}
    outcome, error = "complete", None
    t_start = float(reference.t[0])
    try:
        try:
            if driver.state is DriverState.UNCONFIGURED:
                driver.configure()
            if driver.state is not DriverState.ACTIVE:
                driver.activate()
            controller.reset()
            t0 = clk.now()
            k = 0
            done = 0
            while k < n:
                deadline = t0 + k * period
                clk.sleep_until(deadline)
                rec.jitter.append(max(clk.now() - deadline, 0.0))
                state = driver.read()
                window = reference.window(t_start + k * period, horizon, period)
                ts = time.perf_counter()
                out = controller.step(state, window)
                solve = time.perf_counter() - ts
                sent = driver.write(PressureCommand(out.p1, out.p2))
                rec.t_sent.append(driver.last_write_time)
                row = (
                    k * period,
                    math.degrees(float(window.angle[0])),
                    float(window.stiffness[0]),
                    math.degrees(state.angle),
                    float(out.stiffness_est),
                    sent[0] / 1e3,
                    sent[1] / 1e3,
                    state.p1 / 1e3,
                    state.p2 / 1e3,
                    solve * 1e3,
                    out.status.value,
                )
                for c, v in zip(COLUMNS[:-1], row[:-1], strict=True):
                    rec.cols[c].append(float(v))
                rec.status.append(out.status.value)
                if writer is not None:
                    writer.write(row)
                if out.fallback:
                    result_box["fallbacks"] += 1
                done += 1
                if progress is not None:
                    progress(done, n)
                if out.fault:
                    result_box["faults"] += 1
                    outcome = "controller-fault"
                    error = f"controller fault after {result_box['fallbacks']} fallbacks"
                    log.error("%s: stopping safely", error)
                    break
                end = clk.now()
                k += 1
                if end > t0 + k * period:
                    result_box["overruns"] += 1
                    behind = int(math.floor((end - t0) / period))
                    if behind > k:  # more than a whole period late: skip the missed slots
                        result_box["skipped"] += behind - k
                        k = behind
            driver.safe_stop()
        except BaseException as exc:
            outcome = "interrupted" if isinstance(exc, KeyboardInterrupt) else "fault"
            error = str(exc) or type(exc).__name__
            result_box["faults"] += 1
            try:
                driver.ensure_safe()
            except BaseException as second:  # keep the first error; the safe state was tried
                log.error("safe stop after %s failed: %s", type(exc).__name__, second)
            raise
    except BaseException as exc:
        res = _result(rec, rate, result_box, outcome, error, driver, log_path)
        try:
            exc.run_result = res  # type: ignore[attr-defined]
        except AttributeError:
            pass
        raise
    finally:
        if writer is not None:
            writer.close()
    return _result(rec, rate, result_box, outcome, error, driver, log_path)


def _result(
    rec: _Recorder,
    rate: float,
    box: dict[str, Any],
    outcome: str,
    error: str | None,
    driver: Driver,
    log_path: str | Path | None,
) -> RunResult:
    c = {k: np.asarray(v, dtype=float) for k, v in rec.cols.items()}
    return RunResult(
        rate_hz=rate,
        t=c["t_s"],
        angle_ref=np.radians(c["angle_ref_deg"]),
        stiffness_ref=c["stiffness_ref"],
        angle=np.radians(c["angle_deg"]),
        stiffness_est=c["stiffness_est"],
        p1_cmd=c["p1_cmd_kpa"] * 1e3,
        p2_cmd=c["p2_cmd_kpa"] * 1e3,
        p1=c["p1_kpa"] * 1e3,
        p2=c["p2_kpa"] * 1e3,
        solve_time=c["solve_ms"] / 1e3,
        status=rec.status,
        jitter=np.asarray(rec.jitter[: len(rec.status)], dtype=float),
        t_sent=np.asarray(rec.t_sent[: len(rec.status)], dtype=float),
        rig_latch_cleared=bool(getattr(driver, "stale_latch_cleared", False)),
        overruns=box["overruns"],
        skipped=box["skipped"],
        fallbacks=box["fallbacks"],
        faults=box["faults"],
        outcome=outcome,
        error=error,
        p_min=driver.safety.p_min,
        p_max=driver.safety.p_max,
        log_path=None if log_path is None else Path(log_path),
    )
