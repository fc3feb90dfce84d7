"""Feasibility phase: move infeasible waypoints to their nearest feasible point, by index."""

from __future__ import annotations

import logging
import math
from typing import Any

import numpy as np

from hea_opt.errors import PlanningError
from hea_opt.model.equilibrium import stiffness_band
from hea_opt.model.params import JointParams
from hea_opt.model.solve import solve_pressures
from hea_opt.planner.config import PlanConfig
from hea_opt.planner.result import MovedWaypoint
from hea_opt.planner.waypoints import Corridor, Waypoints

log = logging.getLogger(__name__)


def _corridor_range(corridors: tuple[Corridor, ...], t: float) -> tuple[float, float]:
    lo, hi = -math.inf, math.inf
    for c in corridors:
        if c.t0 <= t <= c.t1:
            if c.kind == "k_max":
                hi = min(hi, c.value)
            else:
                lo = max(lo, c.value)
    return lo, hi


def feasibility_phase(
    params: JointParams, wp: Waypoints, config: PlanConfig
) -> tuple[Waypoints, tuple[MovedWaypoint, ...]]:
    """Move every infeasible waypoint to its nearest feasible point; report each by index.

    Order: clip the angle into the angle limits; the core's rule (keep the angle if
    any stiffness is feasible there and clip the stiffness into the band, else the
    nearest reachable angle); then clip the stiffness into any corridor active at
    the waypoint's time, where that leaves the band non-empty.
    """
    lo_deg, hi_deg = config.angle_limits_deg
    lo, hi = math.radians(lo_deg), math.radians(hi_deg)
    tau = wp.torque_or_zero
    angles = wp.angle.copy()
    ks = wp.stiffness.copy()
    moved: list[MovedWaypoint] = []
    for i in range(len(wp)):
        th0, k0 = float(angles[i]), float(ks[i])
        th, k = th0, k0
        reasons = []
        if not lo <= th <= hi:
            th = min(max(th, lo), hi)
            reasons.append("angle limits")
        # the plant's load law: a load tau deflects the arm by -tau / K from th*(P), so
        # (th, K, tau) is reachable iff (th + tau / K, K) is at no load (same rule there)
        t_s = static_load(config, float(tau[i]), th)
        shift = t_s / max(k, 1e-6) if t_s else 0.0
        sol = solve_pressures(params, th + shift, k, 0.0)
        if not sol.status.ok:
            if sol.nearest is None:
                raise PlanningError(f"waypoint {i}: nothing is feasible near it", result=sol)
            k2 = sol.nearest.stiffness
            th2 = sol.nearest.angle - (t_s / max(k2, 1e-6) if t_s else 0.0)
            if not lo <= th2 <= hi:
                raise PlanningError(
                    f"waypoint {i}: its nearest feasible point ({math.degrees(th2):.2f} deg) "
                    "is outside the angle limits",
                    result=sol,
                )
            th, k = th2, k2
            reasons.append("envelope")
        c_lo, c_hi = _corridor_range(config.corridors, float(wp.t[i]))
        if not c_lo <= k <= c_hi and not t_s:
            b_lo, b_hi = stiffness_band(params, th, 0.0)
            lo_k, hi_k = max(float(b_lo), c_lo), min(float(b_hi), c_hi)
            if np.isfinite(b_lo) and lo_k <= hi_k:
                k = min(max(k, lo_k), hi_k)
                reasons.append("corridor")
        if reasons:
            angles[i], ks[i] = th, k
            moved.append(MovedWaypoint(i, float(wp.t[i]), th0, k0, th, k, ", ".join(reasons)))
            log.info("waypoint %d moved (%s)", i, ", ".join(reasons))
    return Waypoints(wp.t, angles, ks, wp.torque), tuple(moved)


def static_load(config: PlanConfig, tau: Any, theta: Any) -> Any:
    """Load plus gravity torque at rest at ``theta`` [N m] (paper's sign)."""
    j = config.plant_config.joint
    g = j.gravity_moment
    if not g:
        return tau
    return tau + g * np.sin(np.asarray(theta) - j.gravity_down_angle)
