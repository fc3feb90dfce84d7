"""Clocks for the control loop and the drivers' watchdogs.

Everything that waits or measures time in :mod:`hea_opt.rig` goes through a
:class:`Clock`, so that rates, deadlines and watchdogs can be tested exactly with
:class:`FakeClock` (no sleeping), and simulated runs go as fast as they compute.
"""

from __future__ import annotations

import time
from typing import Protocol

from hea_opt.validation import finite_scalar


class Clock(Protocol):
    """A monotonic time source that can wait until an absolute time."""

    def now(self) -> float:
        """Current time [s] (monotonic, arbitrary origin)."""

    def sleep_until(self, t: float) -> None:
        """Return at (or as soon as possible after) time ``t`` [s]; at once if ``t`` has passed."""


class MonotonicClock:
    """The real monotonic clock (``time.perf_counter``).

    ``sleep_until`` sleeps with ``time.sleep`` until ``spin`` seconds before the
    target, then spins, which keeps the wake-up jitter well below a millisecond on
    a loaded desktop without burning a core for the whole period.
    """

    def __init__(self, spin: float = 3e-4) -> None:
        self.spin = finite_scalar("spin", spin)

    def now(self) -> float:
        return time.perf_counter()

    def sleep_until(self, t: float) -> None:
        while True:
            remaining = t - time.perf_counter()
            if remaining <= 0.0:
                return
            if remaining > self.spin:
                time.sleep(remaining - self.spin)


class FakeClock:
    """A clock that only moves when told to (tests, simulated time).

    ``sleep_until(t)`` jumps to ``t`` (never backwards); ``advance(dt)`` moves on by
    ``dt``. Every wait is recorded in ``sleeps`` for assertions.
    """

    def __init__(self, t0: float = 0.0) -> None:
        self._t = finite_scalar("t0", t0)
        self.sleeps: list[float] = []

    def now(self) -> float:
        return self._t

    def sleep_until(self, t: float) -> None:
        self.sleeps.append(t)
        if t > self._t:
            self._t = float(t)

    def advance(self, dt: float) -> None:
        """Move time forward by ``dt`` [s] (negative values refused)."""
        d = finite_scalar("dt", dt)
        if d < 0.0:
            from hea_opt.errors import InvalidInputError

            raise InvalidInputError("dt", f"a clock never goes back, got {d}")
        self._t += d
