"""Bring-up self-test of a rig at low pressure: link, sensors, pressure, watchdog, venting.

Used by ``hea-opt rig selftest --driver udp://HOST:PORT``. Every step is a named
check with a pass flag and a one-line detail; the rig is vented and the driver
closed at the end, whatever happened.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

from hea_opt.errors import HeaOptError, RigFault
from hea_opt.rig.driver import Driver, DriverState
from hea_opt.rig.protocol import FaultCode, Flags
from hea_opt.types import PressureCommand


@dataclass(frozen=True)
class Check:
    name: str
    passed: bool
    detail: str
    skipped: bool = False


@dataclass
class SelftestReport:
    checks: list[Check] = field(default_factory=list)

    @property
    def passed(self) -> bool:
        return bool(self.checks) and all(c.passed or c.skipped for c in self.checks)

    def to_dict(self) -> dict[str, Any]:
        return {
            "passed": self.passed,
            "checks": [
                {"name": c.name, "passed": c.passed, "skipped": c.skipped, "detail": c.detail}
                for c in self.checks
            ],
        }


def _wait(driver: Driver, seconds: float, keepalive: bool = True) -> None:
    """Wait ``seconds`` on the driver's clock, exchanging keep-alives every 10 ms if asked."""
    clk = driver.clock
    end = clk.now() + seconds
    t = clk.now()
    while clk.now() < end:
        t = min(t + 0.01, end)
        clk.sleep_until(t)
        if keepalive:
            driver.read()


def _hold(driver: Driver, pressure: float, seconds: float) -> None:
    """Command ``pressure`` [Pa] on both actuators every 10 ms for ``seconds``."""
    clk = driver.clock
    t = clk.now()
    end = t + seconds
    while clk.now() < end:
        t += 0.01
        clk.sleep_until(t)
        driver.read()
        driver.write(PressureCommand(pressure, pressure))


def run_selftest(
    driver: Driver,
    *,
    pressure_kpa: float = 30.0,
    settle: float = 0.6,
    tolerance_kpa: float = 10.0,
) -> SelftestReport:
    """Run the bring-up checks on ``driver`` (unconfigured); returns the report."""
    rep = SelftestReport()
    add = rep.checks.append
    p = pressure_kpa * 1e3
    try:
        # 1. link
        try:
            driver.configure()
            t0 = time.perf_counter()
            st = driver.read()
            rtt = (time.perf_counter() - t0) * 1e3
            note = ""
            if st.flags & Flags.FAULT_LATCHED:
                note = " (a watchdog latch left by an earlier session: cleared on activate)"
            add(Check("link", True, f"state {st.seq} received, round trip {rtt:.2f} ms{note}"))
        except HeaOptError as exc:
            add(Check("link", False, str(exc)))
            return rep
        # 2. sensors at rest
        ok = all(math.isfinite(v) for v in (st.angle, st.p1, st.p2))
        rest = ok and max(abs(st.p1), abs(st.p2)) < tolerance_kpa * 1e3
        add(
            Check(
                "sensors",
                ok and rest,
                f"angle {math.degrees(st.angle):.2f} deg, p1 {st.p1 / 1e3:.1f} kPa, "
                f"p2 {st.p2 / 1e3:.1f} kPa, f1 {st.f1:.2f} N, f2 {st.f2:.2f} N",
            )
        )
        # 3. low pressure: both actuators follow a small command
        try:
            driver.activate()
            _hold(driver, p, settle)
            st = driver.read()
            err = max(abs(st.p1 - p), abs(st.p2 - p)) / 1e3
            add(
                Check(
                    "pressure",
                    err < tolerance_kpa,
                    f"commanded {pressure_kpa:.0f} kPa, measured {st.p1 / 1e3:.1f} / "
                    f"{st.p2 / 1e3:.1f} kPa after {settle:.1f} s",
                )
            )
        except HeaOptError as exc:
            add(Check("pressure", False, str(exc)))
        # 4. watchdog: go quiet, the rig must trip and latch; reset clears it
        if driver.kind == "sim":
            add(Check("watchdog", True, "no rig-side watchdog in simulation", skipped=True))
            add(Check("reset", True, "no rig-side latch in simulation", skipped=True))
        else:
            wd = driver.safety.rig_watchdog_ms / 1e3
            driver.clock.sleep_until(driver.clock.now() + 3 * wd)
            try:
                driver.read()
                add(Check("watchdog", False, f"no trip after {3 * wd * 1e3:.0f} ms of silence"))
            except RigFault as exc:
                tripped = exc.code == FaultCode.WATCHDOG
                add(Check("watchdog", tripped, f"{exc} (fault code {exc.code})"))
            try:
                st = driver.reset()
                clear = not st.flags & (Flags.FAULT_LATCHED | Flags.WATCHDOG)
                add(Check("reset", bool(clear), f"flags after reset 0x{st.flags:02x}"))
            except HeaOptError as exc:
                add(Check("reset", False, str(exc)))
        # 5. venting: pressurise again, vent, pressures must fall to ~0
        try:
            if driver.state is DriverState.INACTIVE:
                driver.activate()
                _hold(driver, p, settle)
            driver.safe_stop("vent")
            _wait(driver, settle)
            st = driver.read()
            top = max(st.p1, st.p2) / 1e3
            add(Check("vent", top < tolerance_kpa, f"{top:.1f} kPa {settle:.1f} s after venting"))
        except HeaOptError as exc:
            add(Check("vent", False, str(exc)))
    finally:
        try:
            if driver.state is not DriverState.CLOSED:
                driver.estop()
        finally:
            driver.close()
    return rep
