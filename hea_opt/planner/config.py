"""Planner configuration: :class:`PlanConfig` (objective, grid, limits, tolerances, plant)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from hea_opt.errors import InvalidInputError
from hea_opt.planner.waypoints import Corridor
from hea_opt.sim.config import PlantConfig
from hea_opt.validation import finite_scalar, positive_scalar

OBJECTIVES = ("track", "energy", "time")
HOLDS = ("zoh", "linear")


@dataclass(frozen=True)
class PlanConfig:
    """How to plan.

    Attributes
    ----------
    dt
        Output and OCP interval [s]; default 10 ms.
    objective
        ``"track"``, ``"energy"`` or ``"time"`` (module docstring).
    slew_kpa_per_s
        Pressure slew limit on each command [kPa/s]; None = the regulators' slower
        rate (``min(fill_rate, exhaust_rate)`` of ``plant.regulator``).
    angle_limits_deg
        Allowed joint angles [deg] along the whole plan.
    corridors
        Stiffness corridors (``k_max`` / ``k_min`` over a time window).
    angle_tol_deg, stiffness_tol
        Half-widths of the band each waypoint must be met in [deg], [N m/rad].
    plant
        The joint and regulator model to plan through; None = ``PlantConfig()``.
        The OCP uses its inertia, damping, dead time and lag (tau, tau_per_pa); the
        dead-band and rate limits are not modelled (the slew limit keeps the rate
        limits inactive when it is at or below them).
    terminal_rest
        End at rest with the regulators settled (holding the last command keeps
        the joint there).
    hold
        How the commands are meant to be replayed between samples: ``"zoh"`` (default:
        each held for dt, as a controller running at the plan's dt does) or
        ``"linear"`` (linear interpolation, e.g. a 1 kHz loop sampling the trajectory).
        The OCP plans for that hold.
    """

    dt: float = 0.01
    objective: str = "track"
    slew_kpa_per_s: float | None = None
    angle_limits_deg: tuple[float, float] = (-90.0, 90.0)
    corridors: tuple[Corridor, ...] = ()
    angle_tol_deg: float = 0.5
    stiffness_tol: float = 0.02
    plant: PlantConfig | None = None
    terminal_rest: bool = True
    hold: str = "zoh"

    def __post_init__(self) -> None:
        dt = positive_scalar("dt", self.dt)
        if not 1e-3 <= dt <= 0.1:
            raise InvalidInputError("dt", f"must be in [0.001, 0.1] s, got {dt}")
        object.__setattr__(self, "dt", dt)
        if self.objective not in OBJECTIVES:
            raise InvalidInputError(
                "objective", f"expected one of {', '.join(OBJECTIVES)}, got {self.objective!r}"
            )
        if self.hold not in HOLDS:
            raise InvalidInputError(
                "hold", f"expected one of {', '.join(HOLDS)}, got {self.hold!r}"
            )
        if not isinstance(self.terminal_rest, bool):
            raise InvalidInputError(
                "terminal_rest", f"expected true/false, got {self.terminal_rest!r}"
            )
        if self.slew_kpa_per_s is not None:
            object.__setattr__(self, "slew_kpa_per_s", positive_scalar("slew", self.slew_kpa_per_s))
        lims = tuple(self.angle_limits_deg)
        if len(lims) != 2:
            raise InvalidInputError("angle_limits_deg", f"expected (lo, hi), got {lims!r}")
        lo = finite_scalar("angle_limits_deg", lims[0])
        hi = finite_scalar("angle_limits_deg", lims[1])
        if not -180.0 < lo < hi < 180.0:
            raise InvalidInputError("angle_limits_deg", f"need -180 < lo < hi < 180, got {lims}")
        object.__setattr__(self, "angle_limits_deg", (lo, hi))
        object.__setattr__(self, "corridors", tuple(self.corridors))
        for i, c in enumerate(self.corridors):
            if not isinstance(c, Corridor):
                raise InvalidInputError("corridors", "expected a Corridor", index=i)
        object.__setattr__(
            self, "angle_tol_deg", positive_scalar("angle_tol_deg", self.angle_tol_deg)
        )
        object.__setattr__(
            self, "stiffness_tol", positive_scalar("stiffness_tol", self.stiffness_tol)
        )
        if self.plant is not None and not isinstance(self.plant, PlantConfig):
            raise InvalidInputError("plant", "expected a PlantConfig")

    @property
    def plant_config(self) -> PlantConfig:
        return PlantConfig() if self.plant is None else self.plant

    def slew(self) -> float:
        """The slew limit in force [Pa/s]."""
        if self.hold not in HOLDS:
            raise InvalidInputError(
                "hold", f"expected one of {', '.join(HOLDS)}, got {self.hold!r}"
            )
        if not isinstance(self.terminal_rest, bool):
            raise InvalidInputError(
                "terminal_rest", f"expected true/false, got {self.terminal_rest!r}"
            )
        if self.slew_kpa_per_s is not None:
            return self.slew_kpa_per_s * 1e3
        reg = self.plant_config.regulator
        rate = min(reg.fill_rate, reg.exhaust_rate)
        return rate if math.isfinite(rate) else 3.0e6
