"""Target (angle, stiffness) -> pressures, with an answer for infeasible targets.

:func:`solve_pressures` is the public entry point. It validates its input,
solves eqs (2) and (4) for the two pressures with the CasADi formulation
(or the closed form (5)-(6), ``method="closed"``), checks the pressure bounds
and the stiffness floor, and when the target cannot be reached returns
status ``INFEASIBLE`` together with the nearest feasible point.

Nearest-feasible rule
---------------------
1. If any stiffness is feasible at the target angle, keep the angle and clip
   the stiffness into the feasible band [k_min, k_max] there.
2. Otherwise move to the nearest angle whose band is not empty (found on a
   grid over the physical range and refined by bisection to 1e-10 rad), and
   clip the stiffness into the band there.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

from hea_opt.errors import InvalidInputError
from hea_opt.model.actuator import ActuatorModel
from hea_opt.model.casadi_model import casadi_equilibrium
from hea_opt.model.equilibrium import inverse_pressures, stiffness_band
from hea_opt.model.params import JointParams
from hea_opt.status import Status
from hea_opt.validation import in_range

Band = Callable[[np.ndarray], tuple[np.ndarray, np.ndarray]]

# relative slack on the pressure bounds and the floor: a target on an edge is feasible
_EDGE_TOL = 1e-9


@dataclass(frozen=True)
class NearestPoint:
    """The nearest feasible target and its pressures. angle [rad], stiffness [N m/rad], p [Pa]."""

    angle: float
    stiffness: float
    p1: float
    p2: float


@dataclass(frozen=True)
class PressureSolution:
    """Answer to one target.

    Attributes
    ----------
    status
        ``Status.OPTIMAL`` (target reachable) or ``Status.INFEASIBLE``.
    angle, stiffness, torque
        The target as asked: [rad], [N m/rad], [N m] (paper's sign).
    p1, p2
        Pressures [Pa] realising the target; ``None`` when infeasible.
    nearest
        ``None`` when feasible, else the nearest feasible point (module docstring).
    residual
        Largest scaled residual of eqs (2), (4) at the returned pressures.
    solve_time
        Wall time [s].
    method
        ``"casadi"`` or ``"closed"``.
    """

    status: Status
    angle: float
    stiffness: float
    torque: float
    p1: float | None
    p2: float | None
    nearest: NearestPoint | None
    residual: float
    solve_time: float
    method: str

    @property
    def found(self) -> bool:
        return self.status is Status.OPTIMAL


def _closed_band(params: JointParams, tau: float) -> Band:
    def band(th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return stiffness_band(params, th, tau)

    return band


def _casadi_band(params: JointParams, tau: float, actuator: ActuatorModel | None) -> Band:
    eq = casadi_equilibrium(params, actuator)

    def band(th: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return eq.band(th, tau, params.p_min, params.p_max, params.k_floor)

    return band


def angle_domain(params: JointParams) -> tuple[float, float]:
    """Physical angle range [rad]: both springs stretched (s1 > 0, s2 > 0)."""
    return -params.x01 / params.r, params.x02 / params.r


def nearest_feasible_target(
    params: JointParams, angle: float, stiffness: float, band: Band, grid: int = 2001
) -> tuple[float, float] | None:
    """Apply the nearest-feasible rule -> (angle [rad], stiffness [N m/rad]); None if nothing is."""
    lo, hi = angle_domain(params)
    if lo < angle < hi:
        k_lo, k_hi = band(np.array([angle]))
        if np.isfinite(k_lo[0]):
            return angle, float(np.clip(stiffness, k_lo[0], k_hi[0]))
    margin = 1e-9 * (hi - lo)
    ths = np.linspace(lo + margin, hi - margin, grid)
    ok = np.isfinite(band(ths)[0])
    if not ok.any():
        return None
    j = int(np.argmin(np.where(ok, np.abs(ths - angle), np.inf)))
    good = float(ths[j])
    # the infeasible side of the boundary lies toward the target
    bad = angle if abs(angle - good) <= abs(ths[1] - ths[0]) or not (lo < angle < hi) else None
    if bad is None:
        step = ths[1] - ths[0]
        bad = good + math.copysign(step, angle - good)
    bad = float(np.clip(bad, lo + margin, hi - margin))
    if np.isfinite(band(np.array([bad]))[0][0]):
        good = bad  # the domain edge itself is feasible
    else:
        for _ in range(80):
            mid = 0.5 * (good + bad)
            if np.isfinite(band(np.array([mid]))[0][0]):
                good = mid
            else:
                bad = mid
            if abs(good - bad) < 1e-12:
                break
    k_lo, k_hi = band(np.array([good]))
    return good, float(np.clip(stiffness, k_lo[0], k_hi[0]))


#: Magnitudes beyond which nothing is physical for this joint and the arithmetic
#: would overflow: angle [rad], stiffness [N m/rad], torque [N m]. (The paper's joint
#: holds about 1.25 N m at 90 deg; its stiffness is at most 0.8 N m/rad.)
INPUT_LIMITS = {"angle": 1e3, "stiffness": 1e3, "torque": 1e3}


def _check_target(angle: float, stiffness: float, torque: float) -> tuple[float, float, float]:
    out = []
    for name, value in (("angle", angle), ("stiffness", stiffness), ("torque", torque)):
        lim = INPUT_LIMITS[name]
        out.append(in_range(name, value, -lim, lim))
    return out[0], out[1], out[2]


def solve_pressures(
    params: JointParams,
    angle: float,
    stiffness: float,
    torque: float = 0.0,
    *,
    method: str = "casadi",
    actuator: ActuatorModel | None = None,
) -> PressureSolution:
    """Pressures for a target angle [rad] and stiffness [N m/rad] under load ``torque`` [N m].

    Parameters
    ----------
    params
        Joint parameters, including the pressure bounds and stiffness floor.
    angle, stiffness, torque
        The target; ``torque`` has the paper's sign (positive moves the
        equilibrium toward negative angles). The load enters through eq (2)
        as written, i.e. against the tangent stiffness (k1 + k2) r^2; the
        simulated joint's law deflects under a load by torque / K* instead
        (docs/simulator.md), so feedforward with a load misses on the plant by
        torque (1/K - 1/((k1 + k2) r^2)). Feedback (MPC's offset state) removes it.
    method
        ``"casadi"`` (default: the CasADi rootfinder on eqs (2), (4)) or
        ``"closed"`` (eqs (5)-(6)). ``actuator`` only applies to ``"casadi"``.

    Returns
    -------
    PressureSolution
        ``OPTIMAL`` with pressures; ``INFEASIBLE`` with the nearest feasible
        point; or ``NUMERICAL_ERROR`` (no pressures) when the band says the
        target is reachable but the root could not be found, which only a
        badly behaved actuator model can cause.

    Raises
    ------
    InvalidInputError
        Non-finite, non-numeric or absurdly large input (:data:`INPUT_LIMITS`),
        or an unknown method (before any solve).
    """
    th, k, tau = _check_target(angle, stiffness, torque)
    if method not in ("casadi", "closed"):
        raise InvalidInputError("method", f"expected 'casadi' or 'closed', got {method!r}")
    if method == "closed" and actuator is not None:
        raise InvalidInputError("actuator", "the closed form only knows the linear actuator")
    t0 = time.perf_counter()
    p = params
    lo_dom, hi_dom = angle_domain(p)
    pressures: tuple[float, float] | None = None
    residual = math.nan
    in_domain = lo_dom < th < hi_dom
    if in_domain:
        pressures, residual = _pressures(p, th, k, tau, method, actuator)
    feasible = (
        in_domain
        and pressures is not None
        and k >= p.k_floor - _EDGE_TOL * max(1.0, p.k_floor)
        and all(p.p_min - _EDGE_TOL * p.p_max <= q <= p.p_max * (1 + _EDGE_TOL) for q in pressures)
    )
    if feasible and pressures is not None:
        q1 = min(max(pressures[0], p.p_min), p.p_max)
        q2 = min(max(pressures[1], p.p_min), p.p_max)
        return PressureSolution(
            Status.OPTIMAL, th, k, tau, q1, q2, None, residual, time.perf_counter() - t0, method
        )
    band = _closed_band(p, tau) if method == "closed" else _casadi_band(p, tau, actuator)
    if in_domain and pressures is None:
        lo_k, hi_k = band(np.array([th]))
        if np.isfinite(lo_k[0]) and lo_k[0] <= k <= hi_k[0]:
            return PressureSolution(
                Status.NUMERICAL_ERROR,
                th,
                k,
                tau,
                None,
                None,
                None,
                residual,
                time.perf_counter() - t0,
                method,
            )
    target = nearest_feasible_target(p, th, k, band)
    nearest = None
    if target is not None:
        pn, _ = _pressures(p, target[0], target[1], tau, method, actuator)
        if pn is not None:
            nearest = NearestPoint(
                target[0],
                target[1],
                min(max(pn[0], p.p_min), p.p_max),
                min(max(pn[1], p.p_min), p.p_max),
            )
    return PressureSolution(
        Status.INFEASIBLE,
        th,
        k,
        tau,
        None,
        None,
        nearest,
        residual,
        time.perf_counter() - t0,
        method,
    )


def _pressures(
    p: JointParams,
    th: float,
    k: float,
    tau: float,
    method: str,
    actuator: ActuatorModel | None,
) -> tuple[tuple[float, float] | None, float]:
    """Pressures [Pa] solving eqs (2), (4) (no bounds applied), and the residual."""
    if method == "closed":
        a, b = inverse_pressures(p, th, k, tau)
        return (float(a), float(b)), 0.0
    eq = casadi_equilibrium(p, actuator)
    lo, hi = p.p_min_kpa, p.p_max_kpa
    mid, span = 0.5 * (lo + hi), hi - lo
    res = math.nan
    # starting guesses: the middle of the box first (exact for the linear model in one
    # Newton step), then its corners for strongly nonlinear actuators
    for guess in (
        (mid, mid),
        (lo + 0.1 * span,) * 2,
        (hi - 0.1 * span,) * 2,
        (lo + 0.1 * span, hi - 0.1 * span),
        (hi - 0.1 * span, lo + 0.1 * span),
    ):
        x, ok, res = eq.solve(th, k, tau, guess)
        if ok:
            return (float(x[0]), float(x[1])), res
    return None, res
