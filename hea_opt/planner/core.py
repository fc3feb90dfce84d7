"""Plan a feasible angle-stiffness trajectory from waypoints: :func:`plan`.

Steps: (1) feasibility phase: every waypoint outside the envelope (pressure bounds,
stiffness floor), the angle limits or a corridor is moved to its nearest feasible
point (the core's rule, :func:`hea_opt.model.solve.solve_pressures`) and reported by
index; (2) the OCP of :mod:`hea_opt.planner.ocp` is solved with IPOPT, warm-started
from the static inverse (eqs (5)-(6)) of the interpolated waypoints; (3) the pressures
the regulators' lag must see are shifted earlier by the dead time to give the commands;
(4) the plan is re-checked independently (finite, bounds, slew) before it is returned.

Objectives
----------
``track``
    Follow the waypoints (linear in between), hit each within its tolerance band,
    with smooth commands.
``energy``
    The same bands at the waypoints and the same angle tracking, but the stiffness
    between waypoints is only weakly tracked and the mean pressure is penalised
    (HEAs are stiffest and cheapest at low pressure). Use ``k_max`` corridors where
    compliance matters between waypoints.
``time``
    The waypoint schedule compressed as far as the limits allow (bisection on the
    arrival node, every waypoint still met in order), then holding the last waypoint
    to the end of the same horizon; never later than ``track``.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError, PlanningError
from hea_opt.model.equilibrium import forward, inverse_pressures
from hea_opt.model.params import JointParams
from hea_opt.planner.config import OBJECTIVES, PlanConfig
from hea_opt.planner.feasibility import feasibility_phase, static_load
from hea_opt.planner.ocp import NP, NU, P_SCALE, Ocp, OcpModel, get_ocp
from hea_opt.planner.result import MovedWaypoint, PlanResult, SolveReport
from hea_opt.planner.waypoints import Waypoints
from hea_opt.sim.config import PlantConfig
from hea_opt.status import Status, status_from_backend
from hea_opt.trajectory import Trajectory

log = logging.getLogger(__name__)
Array = NDArray[np.float64]

__all__ = [
    "OBJECTIVES",
    "MovedWaypoint",
    "PlanConfig",
    "PlanResult",
    "SolveReport",
    "check_plan",
    "feasibility_phase",
    "plan",
]

_IPOPT_STATUS: dict[str, Status] = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.NUMERICAL_ERROR,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Search_Direction_Becomes_Too_Small": Status.NUMERICAL_ERROR,
    "Diverging_Iterates": Status.NUMERICAL_ERROR,
    "User_Requested_Stop": Status.NUMERICAL_ERROR,
    "Feasible_Point_Found": Status.NUMERICAL_ERROR,
    "Maximum_Iterations_Exceeded": Status.MAX_ITERATIONS,
    "Restoration_Failed": Status.NUMERICAL_ERROR,
    "Error_In_Step_Computation": Status.NUMERICAL_ERROR,
    "Maximum_CpuTime_Exceeded": Status.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
    "Not_Enough_Degrees_Of_Freedom": Status.NUMERICAL_ERROR,
    "Invalid_Problem_Definition": Status.NUMERICAL_ERROR,
    "Invalid_Option": Status.NUMERICAL_ERROR,
    "Invalid_Number_Detected": Status.NON_FINITE,
    "Unrecoverable_Exception": Status.NUMERICAL_ERROR,
    "NonIpopt_Exception_Thrown": Status.NUMERICAL_ERROR,
    "Insufficient_Memory": Status.NUMERICAL_ERROR,
    "Internal_Error": Status.NUMERICAL_ERROR,
}

# Objective weights (per node, normalised: angle error in deg, stiffness error in
# 0.01 N m/rad, pressure in 100 kPa). Chosen by hand on the demo task; see docs/planner.md.
_W_THETA = 1.0
_W_K_TRACK = 1.0
_W_K_ENERGY = 0.002
_W_ENERGY = 1.0
_W_SMOOTH = 5.0
_RHO = 1.0e4
# margin kept inside the slew limit so IPOPT's constraint tolerance never shows
_SLEW_MARGIN = 1e-6


# the NLP's numbers -----------------------------------------------------------
@dataclass
class _Setup:
    params: JointParams
    config: PlanConfig
    ocp: Ocp
    wp: Waypoints
    n: int
    n_hold: int
    dead_time: float
    slew: float


def _ocp_model(cfg: PlantConfig) -> OcpModel:
    j, r = cfg.joint, cfg.regulator
    return OcpModel(
        j.total_inertia, j.damping, r.tau, r.tau_per_pa, j.gravity_moment, j.gravity_down_angle
    )


def _numbers(
    s: _Setup, nodes: np.ndarray, hold_from: int | None
) -> tuple[dict[str, np.ndarray], np.ndarray, np.ndarray, np.ndarray]:
    """(bounds and parameters for nlpsol, reference angle, stiffness, torque per node)."""
    p, cfg, ocp, n = s.params, s.config, s.ocp, s.n
    kk = np.arange(n + 1, dtype=float)
    th_ref = np.interp(kk, nodes, s.wp.angle)
    k_ref = np.interp(kk, nodes, s.wp.stiffness)
    tau = np.interp(kk, nodes, s.wp.torque_or_zero)
    obj = cfg.objective
    par = np.zeros((NP, n + 1))
    par[0], par[1], par[2] = th_ref, k_ref, tau
    par[3] = _W_THETA
    if obj == "energy":
        par[4] = _W_K_ENERGY
        par[5] = _W_ENERGY
    else:
        par[4] = _W_K_TRACK
    du_scale = s.slew * cfg.dt / P_SCALE
    p_vec = np.concatenate([par.T.ravel(), [_RHO, _W_SMOOTH, du_scale]])

    lo_th, hi_th = (math.radians(a) for a in cfg.angle_limits_deg)
    pl, ph = p.p_min / P_SCALE, p.p_max / P_SCALE
    n1 = n + 1
    xl = np.tile([lo_th, -np.inf, pl, pl], n1)
    xu = np.tile([hi_th, np.inf, ph, ph], n1)
    vl = np.full(NU * n1, pl)
    vu = np.full(NU * n1, ph)
    sl = np.zeros(2 * n1)
    su = np.full(2 * n1, np.inf)
    lbx = np.concatenate([xl, vl, sl])
    ubx = np.concatenate([xu, vu, su])

    off = ocp.offsets()
    ng = off["bands"].stop
    lbg = np.zeros(ng)
    ubg = np.zeros(ng)
    if not cfg.terminal_rest:
        lbg[off["term"]], ubg[off["term"]] = -np.inf, np.inf
    step = s.slew * (1.0 - _SLEW_MARGIN) * cfg.dt / P_SCALE
    sl_lo = np.full((n, NU), -step)
    sl_hi = np.full((n, NU), step)
    sl_lo[: s.n_hold] = 0.0
    sl_hi[: s.n_hold] = 0.0
    lbg[off["slew"]], ubg[off["slew"]] = sl_lo.ravel(), sl_hi.ravel()
    t_nodes = s.wp.t[0] + kk * cfg.dt
    k_lo = np.full(n1, p.k_floor)
    k_hi = np.full(n1, np.inf)
    # corridors are in the waypoints' clock; the "time" search compresses that clock
    # (waypoint i moves from node i_track to node i_track * nodes[-1] / n), windows too;
    # a window reaching the last waypoint also covers the hold after the arrival
    scale = float(nodes[-1]) / n
    t_start, t_last = float(s.wp.t[0]), float(s.wp.t[-1])
    for c in cfg.corridors:
        c0 = t_start + (c.t0 - t_start) * scale
        c1 = math.inf if c.t1 >= t_last - 1e-9 else t_start + (c.t1 - t_start) * scale
        inside = (t_nodes >= c0 - 1e-9) & (t_nodes <= c1 + 1e-9)
        if c.kind == "k_max":
            k_hi[inside] = np.minimum(k_hi[inside], c.value)
        else:
            k_lo[inside] = np.maximum(k_lo[inside], c.value)
    lbg[off["k"]], ubg[off["k"]] = k_lo, k_hi

    active = np.zeros(n1, dtype=bool)
    active[nodes.astype(int)] = True
    if hold_from is not None:
        active[hold_from:] = True
    tol_th = math.radians(cfg.angle_tol_deg)
    tol_k = cfg.stiffness_tol
    b_lo = np.full((2, n1, 2), -np.inf)  # (angle|k, node, lower|upper row)
    b_hi = np.full((2, n1, 2), np.inf)
    # rows per node: e - s <= tol ; e + s >= -tol
    b_hi[0, active, 0] = tol_th
    b_lo[0, active, 1] = -tol_th
    b_hi[1, active, 0] = tol_k
    b_lo[1, active, 1] = -tol_k
    lbg[off["bands"]] = b_lo.reshape(-1)
    ubg[off["bands"]] = b_hi.reshape(-1)
    return (
        {"p": p_vec, "lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg},
        th_ref,
        k_ref,
        tau,
    )


def _initial_guess(s: _Setup, th_ref: Array, k_ref: Array, tau: Array) -> np.ndarray:
    """Static inverse of the interpolated reference, clipped to the bounds (eqs (5)-(6))."""
    p = s.params
    load = static_load(s.config, tau, th_ref)
    k_safe = np.maximum(k_ref, 1e-3)
    p1, p2 = inverse_pressures(p, th_ref + load / k_safe, k_ref, 0.0)
    p1 = np.clip(p1, p.p_min, p.p_max)
    p2 = np.clip(p2, p.p_min, p.p_max)
    th0, k0 = forward(p, p1, p2, 0.0)
    lo, hi = (math.radians(a) for a in s.config.angle_limits_deg)
    th = np.clip(th0 - load / np.maximum(k0, 1e-3), lo, hi)
    X = np.vstack([th, np.zeros_like(th), p1, p2])
    V = np.vstack([p1, p2])
    return s.ocp.pack(X, V, np.zeros((2, s.n + 1)))


@dataclass
class _Solved:
    X: Array
    V: Array
    w: np.ndarray
    iterations: int
    nodes: np.ndarray
    hold_from: int | None
    met: bool


def _solve(s: _Setup, nodes: np.ndarray, hold_from: int | None, x0: np.ndarray | None) -> _Solved:
    nums, th_ref, k_ref, tau = _numbers(s, nodes, hold_from)
    if x0 is None:
        x0 = _initial_guess(s, th_ref, k_ref, tau)
    t0 = time.perf_counter()
    try:
        sol = s.ocp.solver(x0=x0, **nums)
    except RuntimeError as exc:
        raise PlanningError(f"IPOPT raised: {exc}") from exc
    stats = s.ocp.solver.stats()
    ret = str(stats.get("return_status", "unknown"))
    status = status_from_backend(ret, _IPOPT_STATUS)
    iters = int(stats.get("iter_count", 0))
    w = np.asarray(sol["x"], dtype=float).ravel()
    if not stats.get("success", False) or not status.ok or not np.all(np.isfinite(w)):
        if status.ok:
            status = Status.NON_FINITE
        report = SolveReport(status, ret, iters, time.perf_counter() - t0)
        raise PlanningError(f"planning NLP not solved: {ret}", result=report)
    X, V, _ = s.ocp.unpack(w)
    met = _waypoints_met(s, X, nodes, hold_from)
    return _Solved(X, V, w, iters, nodes, hold_from, met)


def _errors(s: _Setup, X: Array, nodes: np.ndarray) -> tuple[Array, Array]:
    """Angle [rad] and stiffness errors at the waypoint nodes, from numpy's forward map."""
    idx = nodes.astype(int)
    _, k = forward(s.params, X[2, idx], X[3, idx], 0.0)
    return X[0, idx] - s.wp.angle, np.asarray(k) - s.wp.stiffness


def _waypoints_met(s: _Setup, X: Array, nodes: np.ndarray, hold_from: int | None) -> bool:
    e_th, e_k = _errors(s, X, nodes)
    ok = bool(
        np.all(np.abs(e_th) <= math.radians(s.config.angle_tol_deg) * (1 + 1e-3))
        and np.all(np.abs(e_k) <= s.config.stiffness_tol * (1 + 1e-3))
    )
    if ok and hold_from is not None:
        _, k = forward(s.params, X[2, hold_from:], X[3, hold_from:], 0.0)
        ok = bool(
            np.all(
                np.abs(X[0, hold_from:] - s.wp.angle[-1])
                <= math.radians(s.config.angle_tol_deg) * (1 + 1e-3)
            )
            and np.all(
                np.abs(np.asarray(k) - s.wp.stiffness[-1]) <= s.config.stiffness_tol * (1 + 1e-3)
            )
        )
    return ok


def _commands(v: Array, t_rel: Array, dead_time: float, hold: str) -> Array:
    """Commands u(t) = v(t + dead time), holding v's last value past the end.

    With a zero-order hold the shift is rounded to whole intervals (exact when the
    dead time is a multiple of dt, as the defaults are: 30 ms at 10 ms).
    """
    if hold == "zoh":
        dt = float(t_rel[1] - t_rel[0])
        m = int(round(dead_time / dt))
        idx = np.minimum(np.arange(v.size) + m, v.size - 1)
        return v[idx]
    return np.interp(t_rel + dead_time, t_rel, v)


def _integral(u: Array, dt: float, hold: str) -> float:
    """Integral of a sampled command [Pa s] under its hold (rectangles or trapezoids)."""
    if hold == "zoh":
        return float(np.sum(u[:-1]) * dt)
    return float(np.trapezoid(u, dx=dt))


def check_plan(traj: Trajectory, params: JointParams, slew: float) -> list[str]:
    """Independent checks of a plan's commands: finite, within bounds, within the slew.

    Returns the list of problems (empty when the plan is sound).
    """
    problems: list[str] = []
    if traj.p1 is None or traj.p2 is None:
        return ["no pressures"]
    dt = np.diff(traj.t)
    for name, p in (("p1", traj.p1), ("p2", traj.p2)):
        if not np.all(np.isfinite(p)):
            problems.append(f"{name} not finite")
            continue
        if np.any(p < params.p_min) or np.any(p > params.p_max):
            problems.append(f"{name} outside [{params.p_min_kpa}, {params.p_max_kpa}] kPa")
        if p.size > 1 and np.any(np.abs(np.diff(p)) > slew * dt):
            problems.append(f"{name} exceeds the slew limit {slew / 1e3:.1f} kPa/s")
    for name in ("angle", "stiffness"):
        if not np.all(np.isfinite(getattr(traj, name))):
            problems.append(f"{name} not finite")
    return problems


def plan(
    params: JointParams,
    waypoints: Waypoints,
    config: PlanConfig | None = None,
) -> PlanResult:
    """Plan a trajectory through ``waypoints`` that the joint can follow.

    Parameters
    ----------
    params
        Joint parameters (pressure bounds, stiffness floor).
    waypoints
        Targets in time (SI).
    config
        Objective, grid, limits, tolerances and the plant model (:class:`PlanConfig`).

    Returns
    -------
    PlanResult
        A checked plan; ``moved`` and ``missed`` say where it departs from the request.

    Raises
    ------
    InvalidInputError
        Bad input (before any solve).
    PlanningError
        The NLP was not solved to optimality (``result`` is a :class:`SolveReport`),
        or the plan failed its independent checks.
    """
    t_start = time.perf_counter()
    cfg = PlanConfig() if config is None else config
    if not isinstance(params, JointParams):
        raise InvalidInputError("params", "expected JointParams")
    if not isinstance(waypoints, Waypoints):
        raise InvalidInputError("waypoints", "expected Waypoints")
    for i, k in enumerate(waypoints.stiffness):
        if k < 0:
            raise InvalidInputError("waypoints.stiffness", f"must be >= 0, got {k}", index=i)
    dt = cfg.dt
    span = float(waypoints.t[-1] - waypoints.t[0])
    n = int(round(span / dt))
    if n < 2:
        raise InvalidInputError(
            "waypoints.t", f"span {span} s is shorter than 2 intervals of {dt} s"
        )
    if n > 20000:
        raise InvalidInputError("waypoints.t", f"too many intervals ({n}); raise dt")
    nodes = np.rint((waypoints.t - waypoints.t[0]) / dt)
    if np.any(np.diff(nodes) < 1):
        j = int(np.argmax(np.diff(nodes) < 1)) + 1
        raise InvalidInputError(
            "waypoints.t", f"closer than dt = {dt} s to the previous one", index=j
        )

    wp, moved = feasibility_phase(params, waypoints, cfg)
    pcfg = cfg.plant_config
    plant_dt = pcfg.dt
    dead_time = round(pcfg.regulator.dead_time / plant_dt) * plant_dt
    # the regulators see the reset pressures until the dead time has passed: the lag's
    # input is held there, so that the first command (= the reset pressures) is v_0 too
    n_hold = max(0, min(int(math.ceil(dead_time / dt - 1e-9)), n - 1))
    ocp = get_ocp(params, _ocp_model(pcfg), n, dt, cfg.hold)
    s = _Setup(params, cfg, ocp, wp, n, n_hold, dead_time, cfg.slew())

    result = _solve(s, nodes, None, None)
    iterations = result.iterations
    extra: dict[str, Any] = {}
    if cfg.objective == "time" and result.met:
        result, it, trials = _time_search(s, nodes, result)
        iterations += it
        extra["time_trials"] = trials

    X, V = result.X, result.V
    t_rel = np.arange(n + 1, dtype=np.float64) * dt
    u1 = np.clip(_commands(V[0], t_rel, dead_time, cfg.hold), params.p_min, params.p_max)
    u2 = np.clip(_commands(V[1], t_rel, dead_time, cfg.hold), params.p_min, params.p_max)
    kk = np.arange(n + 1, dtype=float)
    tau_nodes = np.interp(kk, result.nodes, wp.torque_or_zero)
    _, k_plan = forward(params, X[2], X[3], 0.0)
    traj = Trajectory(
        t=waypoints.t[0] + t_rel,
        angle=X[0].copy(),
        stiffness=np.asarray(k_plan, dtype=float),
        p1=u1,
        p2=u2,
        torque=None if wp.torque is None else tau_nodes,
    )
    problems = check_plan(traj, params, s.slew)
    if problems:
        raise PlanningError("plan failed its checks: " + "; ".join(problems))
    used = Waypoints(waypoints.t[0] + result.nodes * dt, wp.angle, wp.stiffness, wp.torque)
    e_th, e_k = _errors(s, X, result.nodes)
    tol_th = math.radians(cfg.angle_tol_deg) * (1 + 1e-3)
    missed = tuple(
        int(i)
        for i in np.flatnonzero(
            (np.abs(e_th) > tol_th) | (np.abs(e_k) > cfg.stiffness_tol * (1 + 1e-3))
        )
    )
    slope = np.maximum(np.abs(np.diff(u1)), np.abs(np.diff(u2))) / dt
    arrival_node = result.hold_from if result.hold_from is not None else int(result.nodes[-1])
    return PlanResult(
        status=Status.OPTIMAL,
        objective=cfg.objective,
        trajectory=traj,
        regulator_p1=X[2].copy(),
        regulator_p2=X[3].copy(),
        omega=X[1].copy(),
        requested=waypoints,
        waypoints=used,
        moved=moved,
        missed=missed,
        waypoint_error_deg=np.degrees(e_th),
        waypoint_error_k=e_k,
        arrival=float(arrival_node * dt),
        slew_limit=s.slew,
        peak_slew=float(np.max(slope)) if slope.size else 0.0,
        peak_pressure=float(max(np.max(u1), np.max(u2))),
        pressure_time_integral=_integral(u1 + u2, dt, cfg.hold),
        dead_time=dead_time,
        solve_time=time.perf_counter() - t_start,
        iterations=iterations,
        params=params,
        config=cfg,
        extra=extra,
    )


def _time_search(s: _Setup, nodes: np.ndarray, best: _Solved) -> tuple[_Solved, int, int]:
    """Smallest arrival node M whose compressed schedule still meets every waypoint.

    Bisection (to one interval) between a lower bound and the track plan's arrival
    (which is met). The lower bound is what the slew limit alone forbids: between
    consecutive waypoints the static pressures (eqs (5)-(6)) must change by dP at most
    slew per second, with a 20 % allowance for the tolerance bands. Each trial starts
    from the best plan so far (warm start); a failed trial counts as not met.
    """
    hi = int(nodes[-1])
    lo = max(s.n_hold + 1, len(nodes) - 1)
    p = s.params
    load = static_load(s.config, s.wp.torque_or_zero, s.wp.angle)
    k_safe = np.maximum(s.wp.stiffness, 1e-3)
    q1, q2 = inverse_pressures(p, s.wp.angle + load / k_safe, s.wp.stiffness, 0.0)
    need = np.maximum(np.abs(np.diff(q1)), np.abs(np.diff(q2))) / s.slew  # [s]
    gaps = np.diff(nodes) * s.config.dt  # [s] in the track schedule
    scale = float(np.max(need / gaps)) if need.size else 0.0
    lo = max(lo, int(math.floor(0.8 * scale * hi)) - 1)
    iterations = 0
    trials = 0
    best = _Solved(best.X, best.V, best.w, best.iterations, nodes, hi, best.met)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        scaled = np.rint(nodes * mid / nodes[-1])
        if np.any(np.diff(scaled) < 1):
            lo = mid
            continue
        trials += 1
        try:
            trial = _solve(s, scaled, mid, best.w)
        except PlanningError:
            lo = mid
            continue
        iterations += trial.iterations
        if trial.met:
            hi, best = mid, trial
        else:
            lo = mid
    return best, iterations, trials
