"""The paper's mechanical-equilibrium model in closed form, vectorised with numpy.

Conventions
-----------
* theta [rad], positive toward actuator 2 (right side of the paper's Fig. 1).
* tau [N m] is the load torque with the paper's sign: as eq (2) is written, a
  positive tau moves the equilibrium toward *negative* angles.
* Pressures [Pa], elongations [m], stiffness [N m/rad].
* The actuator elongation is linear in pressure, ``xP_i = c_i P_i`` with
  ``c_i = a A_i`` [m/Pa]: eqs (5)-(6) divide by ``a A_i``.

All functions broadcast over array arguments. They do not validate: the
public entry points (:mod:`hea_opt.model.solve`, the CLI) do that first.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.model.params import JointParams

Array = NDArray[np.float64]


def actuator_lengths(p: JointParams, theta: Any) -> tuple[Array, Array]:
    """Spring elongations s1 = x01 + r th, s2 = x02 - r th [m]."""
    th = np.asarray(theta, dtype=float)
    return p.x01 + p.r * th, p.x02 - p.r * th


def inverse_elongations(
    p: JointParams, theta: Any, stiffness: Any, tau: Any = 0.0
) -> tuple[Array, Array]:
    """Free elongations xP1, xP2 [m] that give (theta, K) under load tau: eqs (2) and (4) solved.

    The paper's eqs (5)-(6) are these divided by ``a A_i``.
    """
    s1, s2 = actuator_lengths(p, theta)
    K = np.asarray(stiffness, dtype=float)
    t = np.asarray(tau, dtype=float)
    den = p.x01 + p.x02
    xp1 = s1 / (p.k1 * den) * ((p.k1 + p.k2) * p.x02 + t / p.r - K / p.r**2 * s2)
    xp2 = s2 / (p.k2 * den) * ((p.k1 + p.k2) * p.x01 - t / p.r - K / p.r**2 * s1)
    return xp1, xp2


def inverse_pressures(
    p: JointParams, theta: Any, stiffness: Any, tau: Any = 0.0
) -> tuple[Array, Array]:
    """Pressures P1, P2 [Pa] for target angle [rad] and stiffness [N m/rad]: eqs (5)-(6)."""
    xp1, xp2 = inverse_elongations(p, theta, stiffness, tau)
    return xp1 / p.c1, xp2 / p.c2


def equilibrium_angle(p: JointParams, xp1: Any, xp2: Any, tau: Any = 0.0) -> Array:
    """Equilibrium angle [rad] for free elongations xP1, xP2 [m]: eq (2) solved for theta."""
    xp1 = np.asarray(xp1, dtype=float)
    xp2 = np.asarray(xp2, dtype=float)
    return (p.k1 * xp1 - p.k2 * xp2 - np.asarray(tau, dtype=float) / p.r) / ((p.k1 + p.k2) * p.r)


def secant_stiffness(p: JointParams, theta: Any, xp1: Any, xp2: Any) -> Array:
    """Joint stiffness [N m/rad] from eqs (3) and (4) (the paper's secant stiffness)."""
    s1, s2 = actuator_lengths(p, theta)
    K1 = p.k1 - p.k1 * np.asarray(xp1, dtype=float) / s1
    K2 = p.k2 - p.k2 * np.asarray(xp2, dtype=float) / s2
    return (K1 + K2) * p.r**2


def forward(p: JointParams, p1: Any, p2: Any, tau: Any = 0.0) -> tuple[Array, Array]:
    """Forward map: pressures [Pa] -> (equilibrium angle [rad], stiffness [N m/rad])."""
    xp1 = p.c1 * np.asarray(p1, dtype=float)
    xp2 = p.c2 * np.asarray(p2, dtype=float)
    theta = equilibrium_angle(p, xp1, xp2, tau)
    return theta, secant_stiffness(p, theta, xp1, xp2)


def wire_tensions(p: JointParams, theta: Any, p1: Any, p2: Any) -> tuple[Array, Array]:
    """Wire tensions [N] of the linear spring, T_i = k_i (s_i - c_i P_i).

    At the equilibrium of eq (2) with tau = 0, T1 = T2. Negative tension means
    a slack wire (it cannot push).
    """
    s1, s2 = actuator_lengths(p, theta)
    return (
        p.k1 * (s1 - p.c1 * np.asarray(p1, dtype=float)),
        p.k2 * (s2 - p.c2 * np.asarray(p2, dtype=float)),
    )


def pressure_slopes(
    p: JointParams, theta: Any, tau: Any = 0.0
) -> tuple[Array, Array, Array, Array]:
    """At fixed angle the pressures are affine in K: P_i = alpha_i - beta_i K.

    Returns (alpha1, beta1, alpha2, beta2) in [Pa] and [Pa rad / (N m)].
    """
    a1, a2 = inverse_pressures(p, theta, 0.0, tau)
    b1_p, b2_p = inverse_pressures(p, theta, 1.0, tau)
    return a1, a1 - b1_p, a2, a2 - b2_p


def top_edge_closed_form(p: JointParams, theta: Any) -> Array:
    """Upper stiffness edge for symmetric parameters and tau = 0 [N m/rad].

    2 k x0 r^2 / (x0 + r |theta|): where the more extended actuator's pressure is 0.
    Only valid when k1 = k2 and x01 = x02.
    """
    th = np.abs(np.asarray(theta, dtype=float))
    return 2.0 * p.k1 * p.x01 * p.r**2 / (p.x01 + p.r * th)


def stiffness_band(
    p: JointParams,
    theta: Any,
    tau: Any = 0.0,
    p_min: float | None = None,
    p_max: float | None = None,
    k_floor: float | None = None,
) -> tuple[Array, Array]:
    """Feasible stiffness interval [k_min, k_max] at each angle [N m/rad]; NaN where empty.

    The pressures are affine and decreasing in K at fixed angle (beta_i > 0
    while both springs are stretched), so each bound p_min <= P_i <= p_max is
    a half-line in K; the band is their intersection with K >= k_floor.
    Angles where an actuator would be compressed (s_i <= 0) are infeasible.
    """
    lo_p = p.p_min if p_min is None else p_min
    hi_p = p.p_max if p_max is None else p_max
    floor = p.k_floor if k_floor is None else k_floor
    th = np.asarray(theta, dtype=float)
    a1, b1, a2, b2 = pressure_slopes(p, th, tau)
    s1, s2 = actuator_lengths(p, th)
    with np.errstate(divide="ignore", invalid="ignore"):
        # P_i <= hi  <=>  K >= (alpha_i - hi) / beta_i
        # P_i >= lo  <=>  K <= (alpha_i - lo) / beta_i
        k_lo = np.maximum.reduce([(a1 - hi_p) / b1, (a2 - hi_p) / b2, np.full_like(a1, floor)])
        k_hi = np.minimum((a1 - lo_p) / b1, (a2 - lo_p) / b2)
    empty = (k_hi < k_lo) | (s1 <= 0) | (s2 <= 0) | ~np.isfinite(k_lo) | ~np.isfinite(k_hi)
    return np.where(empty, np.nan, k_lo), np.where(empty, np.nan, k_hi)
