"""The safety layer every driver shares: clamp, slew limit, the final gate, safe states.

Order of the checks on the way to the rig (SI units, Pa):

1. :meth:`CommandFilter.apply`: a non-finite command is refused (the caller's
   exception handler then puts the rig in its safe state); the command is clamped to
   [p_min, p_max] and slew-limited against the previous one.
2. :func:`check_outgoing`: called by each backend's last function before the
   transport (``sendto`` for UDP, the plant for the simulator), after every filter.
   It refuses anything non-finite or outside [p_min, p_max]; nothing is sent then.

Safe states (MODEL.md): venting makes this joint its *stiffest* and snaps it back to
0 deg, so it is not a limp state. The default is a ramp down at a set rate;
``hold`` keeps the last valid pressures, ``vent`` is the e-stop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import StrEnum

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.types import PressureCommand
from hea_opt.validation import finite_scalar, positive_scalar


class SafeState(StrEnum):
    """What the rig does when stopped, on a fault, or when the link is lost."""

    HOLD = "hold"
    RAMP = "ramp"
    VENT = "vent"

    @classmethod
    def parse(cls, value: str | SafeState) -> SafeState:
        if isinstance(value, SafeState):
            return value
        try:
            return cls(str(value).lower())
        except ValueError:
            raise InvalidInputError(
                "safe_state", f"expected hold, ramp or vent, got {value!r}"
            ) from None


@dataclass(frozen=True)
class SafetyConfig:
    """Limits and fault behaviour of a driver. SI units.

    Attributes
    ----------
    p_min, p_max
        Pressure bounds [Pa]; every command is clamped into them.
    slew_rate
        Largest command change per second [Pa/s] (``inf`` disables the limit).
    timeout
        Host watchdog [s]: a state reply missing for longer than this is a RigTimeout.
    safe_state
        Policy used by ``safe_stop()``, on exceptions and on a lost link.
    ramp_rate
        Ramp-down rate of the ``ramp`` safe state [Pa/s].
    ramp_step
        Command period while ramping down [s].
    rig_watchdog_ms
        Rig-side watchdog sent in every command [ms], 5..1000.
    """

    p_min: float = 0.0
    p_max: float = 300e3
    slew_rate: float = 3.0e6
    timeout: float = 0.05
    safe_state: SafeState = SafeState.RAMP
    ramp_rate: float = 200e3
    ramp_step: float = 0.01
    rig_watchdog_ms: int = 100

    def __post_init__(self) -> None:
        p_min = finite_scalar("safety.p_min", self.p_min)
        p_max = finite_scalar("safety.p_max", self.p_max)
        if p_min < 0.0:
            raise InvalidInputError("safety.p_min", f"must be >= 0, got {p_min}")
        if p_max <= p_min:
            raise InvalidInputError("safety.p_max", f"must be > p_min ({p_min}), got {p_max}")
        slew = float(self.slew_rate)
        if math.isnan(slew) or slew <= 0.0:
            raise InvalidInputError("safety.slew_rate", f"must be > 0 (inf = off), got {slew}")
        object.__setattr__(self, "p_min", p_min)
        object.__setattr__(self, "p_max", p_max)
        object.__setattr__(self, "slew_rate", slew)
        object.__setattr__(self, "timeout", positive_scalar("safety.timeout", self.timeout))
        object.__setattr__(self, "ramp_rate", positive_scalar("safety.ramp_rate", self.ramp_rate))
        object.__setattr__(self, "ramp_step", positive_scalar("safety.ramp_step", self.ramp_step))
        object.__setattr__(self, "safe_state", SafeState.parse(self.safe_state))
        wd = self.rig_watchdog_ms
        if isinstance(wd, bool) or not isinstance(wd, int) or not 5 <= wd <= 1000:
            raise InvalidInputError(
                "safety.rig_watchdog_ms", f"must be an int in 5..1000, got {wd!r}"
            )

    @classmethod
    def from_params(cls, params: JointParams, **changes: object) -> SafetyConfig:
        """Bounds from the joint's ``p_min_kpa``/``p_max_kpa``, other fields as given."""
        return cls(p_min=params.p_min, p_max=params.p_max, **changes)  # type: ignore[arg-type]


def check_outgoing(p1: float, p2: float, p_min: float, p_max: float) -> tuple[float, float]:
    """The last gate before the transport: both finite and in [p_min, p_max] [Pa], or refuse.

    Written so that NaN fails (``not lo <= x <= hi`` is True for NaN).
    """
    out = []
    for name, value in (("p1_cmd", p1), ("p2_cmd", p2)):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(name, f"refused before the transport: not a number ({value!r})")
        x = float(value)
        if not (math.isfinite(x) and p_min <= x <= p_max):
            raise InvalidInputError(
                name, f"refused before the transport: {x} Pa is outside [{p_min}, {p_max}]"
            )
        out.append(x)
    return out[0], out[1]


class CommandFilter:
    """Clamp and slew-limit commands [Pa]; ``reset`` sets the starting point."""

    def __init__(self, config: SafetyConfig) -> None:
        self.config = config
        self.last: tuple[float, float] | None = None
        self.t_last: float | None = None
        self.clamped = 0
        self.slewed = 0

    def reset(self, p1: float, p2: float, t: float) -> None:
        c = self.config
        self.last = (min(max(p1, c.p_min), c.p_max), min(max(p2, c.p_min), c.p_max))
        self.t_last = t

    def apply(self, cmd: PressureCommand, t: float) -> tuple[float, float]:
        """The filtered command [Pa] at time ``t`` [s]; non-finite input is refused."""
        c = self.config
        p = [finite_scalar("p1_cmd", cmd.p1), finite_scalar("p2_cmd", cmd.p2)]
        for i in range(2):
            q = min(max(p[i], c.p_min), c.p_max)
            if q != p[i]:
                self.clamped += 1
            p[i] = q
        if self.last is not None and self.t_last is not None and math.isfinite(c.slew_rate):
            dp = c.slew_rate * max(t - self.t_last, 0.0)
            for i in range(2):
                lo, hi = self.last[i] - dp, self.last[i] + dp
                q = min(max(p[i], lo), hi)
                if q != p[i]:
                    self.slewed += 1
                p[i] = q
        self.last = (p[0], p[1])
        self.t_last = t
        return p[0], p[1]
