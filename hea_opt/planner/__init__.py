"""Trajectory planner: feasible angle-stiffness trajectories from waypoints (CasADi OCP).

Entry point :func:`plan`; input :class:`Waypoints` (or :func:`read_waypoints` for the
CSV) and :class:`PlanConfig`; output :class:`PlanResult` (its ``trajectory`` is a
:class:`hea_opt.trajectory.Trajectory` carrying the pressure commands).
"""

from hea_opt.planner.config import OBJECTIVES, PlanConfig
from hea_opt.planner.core import check_plan, plan
from hea_opt.planner.feasibility import feasibility_phase
from hea_opt.planner.result import MovedWaypoint, PlanResult, SolveReport
from hea_opt.planner.waypoints import Corridor, Waypoints, read_waypoints

__all__ = [
    "OBJECTIVES",
    "Corridor",
    "MovedWaypoint",
    "PlanConfig",
    "PlanResult",
    "SolveReport",
    "Waypoints",
    "check_plan",
    "feasibility_phase",
    "plan",
    "read_waypoints",
]
