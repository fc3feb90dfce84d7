"""What the planner returns: :class:`PlanResult`, the moves it made, a failed solve's report."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.model.params import JointParams
from hea_opt.planner.config import PlanConfig
from hea_opt.planner.waypoints import Waypoints
from hea_opt.status import Status
from hea_opt.trajectory import Trajectory

Array = NDArray[np.float64]


@dataclass(frozen=True)
class MovedWaypoint:
    """A waypoint the feasibility phase moved: index, and (angle [rad], stiffness) before/after."""

    index: int
    t: float
    angle_from: float
    stiffness_from: float
    angle_to: float
    stiffness_to: float
    reason: str

    def to_dict(self) -> dict[str, Any]:
        return {
            "index": self.index,
            "t_s": self.t,
            "reason": self.reason,
            "from": {"angle_deg": math.degrees(self.angle_from), "stiffness": self.stiffness_from},
            "to": {"angle_deg": math.degrees(self.angle_to), "stiffness": self.stiffness_to},
        }


@dataclass(frozen=True)
class SolveReport:
    """What a failed solve left: status, IPOPT's return status, iterations, time [s]."""

    status: Status
    return_status: str
    iterations: int
    solve_time: float


@dataclass(frozen=True)
class PlanResult:
    """A checked plan.

    Attributes
    ----------
    status
        Always ``Status.OPTIMAL`` (anything else raises :class:`PlanningError`).
    objective
        The objective used.
    trajectory
        Angle [rad], stiffness K*(p) [N m/rad] and the pressure *commands* p1, p2 [Pa]
        on the plan's grid (commands lead the regulator output by the dead time).
    regulator_p1, regulator_p2, omega
        Planned regulator output pressures [Pa] and joint speed [rad/s].
    requested, waypoints
        The waypoints as asked, and as planned (after the feasibility phase).
    moved
        Waypoints the feasibility phase moved.
    missed
        Indices of waypoints not met within tolerance (dynamically out of reach).
    waypoint_error_deg, waypoint_error_k
        Planned minus target at each waypoint's node [deg], [N m/rad].
    arrival
        Time the last waypoint is reached and held [s] (its node time).
    slew_limit, peak_slew, peak_pressure
        [Pa/s], [Pa/s], [Pa] of the commands.
    pressure_time_integral
        Integral of p1 + p2 (commands) over the plan [Pa s], the energy proxy.
    dead_time
        Dead time the commands were shifted by [s].
    solve_time, iterations
        Total wall time of :func:`plan` [s]; IPOPT iterations summed over solves.
    params, config
        What it was planned with.
    """

    status: Status
    objective: str
    trajectory: Trajectory
    regulator_p1: Array
    regulator_p2: Array
    omega: Array
    requested: Waypoints
    waypoints: Waypoints
    moved: tuple[MovedWaypoint, ...]
    missed: tuple[int, ...]
    waypoint_error_deg: Array
    waypoint_error_k: Array
    arrival: float
    slew_limit: float
    peak_slew: float
    peak_pressure: float
    pressure_time_integral: float
    dead_time: float
    solve_time: float
    iterations: int
    params: JointParams
    config: PlanConfig
    extra: dict[str, Any] = field(default_factory=dict)

    @property
    def feasible(self) -> bool:
        """Every waypoint was feasible as asked and is met within tolerance."""
        return not self.moved and not self.missed

    def summary(self) -> dict[str, Any]:
        """A JSON-ready summary (kPa, deg, s at this edge)."""
        return {
            "feasible": self.feasible,
            "status": self.status.value,
            "objective": self.objective,
            "moved": [m.to_dict() for m in self.moved],
            "missed": list(self.missed),
            "n_waypoints": len(self.requested),
            "duration_s": self.trajectory.duration,
            "arrival_s": self.arrival,
            "dt_s": float(self.trajectory.t[1] - self.trajectory.t[0]),
            "peak_slew_kpa_per_s": self.peak_slew / 1e3,
            "slew_limit_kpa_per_s": self.slew_limit / 1e3,
            "peak_pressure_kpa": self.peak_pressure / 1e3,
            "pressure_time_integral_kpa_s": self.pressure_time_integral / 1e3,
            "max_waypoint_error_deg": float(np.max(np.abs(self.waypoint_error_deg))),
            "max_waypoint_error_nm_per_rad": float(np.max(np.abs(self.waypoint_error_k))),
            "dead_time_s": self.dead_time,
            "solve_s": self.solve_time,
            "iterations": self.iterations,
        }
