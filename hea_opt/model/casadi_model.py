"""CasADi formulation of the equilibrium model: solve eqs (2) and (4) for the pressures.

This path does not use the closed form (5)-(6). It states eq (2) (equilibrium)
and eq (4) (stiffness, with eq (3)) as residuals in the two pressures and
solves them with CasADi's Newton rootfinder, the actuator's elongation coming
from an :class:`~hea_opt.model.actuator.ActuatorModel`. The pressure bounds
are checked on the root; a root outside them means the target is infeasible.

Pressures are scaled to kPa inside the solver for conditioning.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import casadi as ca
import numpy as np

from hea_opt.model.actuator import ActuatorModel, LinearActuator
from hea_opt.model.params import JointParams

_KPA = 1e3
_NEWTON_STEPS = 6
#: largest scaled residual of eqs (2), (4) accepted as a solution
_RES_TOL = 1e-9


def _residuals(
    params: JointParams,
    actuator: ActuatorModel,
    p1_kpa: ca.SX,
    p2_kpa: ca.SX,
    theta: ca.SX,
    stiffness: ca.SX,
    tau: ca.SX,
) -> tuple[ca.SX, ca.SX, ca.SX]:
    """(eq (2) residual, eq (4) residual, stiffness), both residuals scaled to O(1)."""
    p = params
    xp1 = actuator.elongation(1, p1_kpa * _KPA)
    xp2 = actuator.elongation(2, p2_kpa * _KPA)
    s1 = p.x01 + p.r * theta
    s2 = p.x02 - p.r * theta
    eq2 = (p.k1 + p.k2) * p.r * theta + tau / p.r - (p.k1 * xp1 - p.k2 * xp2)
    k_joint = (p.k1 - p.k1 * xp1 / s1 + p.k2 - p.k2 * xp2 / s2) * p.r**2
    force_scale = (p.k1 + p.k2) * (p.x01 + p.x02) / 2.0
    stiff_scale = (p.k1 + p.k2) * p.r**2
    return eq2 / force_scale, (k_joint - stiffness) / stiff_scale, k_joint


@dataclass
class CasadiEquilibrium:
    """Compiled CasADi functions for one parameter set and actuator model.

    Attributes
    ----------
    solve_fn
        rootfinder: (initial pressures [kPa] (2), [theta, K, tau]) -> pressures [kPa].
    edge_fn
        Mapped 1-D rootfinder for the envelope (see :meth:`band`).
    """

    params: JointParams
    actuator: ActuatorModel
    solve_fn: ca.Function = field(init=False, repr=False)
    residual_fn: ca.Function = field(init=False, repr=False)
    _edge_cache: dict[int, ca.Function] = field(init=False, repr=False, default_factory=dict)
    _newton: ca.Function = field(init=False, repr=False)

    def __post_init__(self) -> None:
        P = ca.SX.sym("P", 2)
        par = ca.SX.sym("par", 3)
        r2, r4, _ = _residuals(self.params, self.actuator, P[0], P[1], par[0], par[1], par[2])
        g = ca.Function("hea_residual", [P, par], [ca.vertcat(r2, r4)])
        self.residual_fn = g
        self.solve_fn = ca.rootfinder(
            "hea_pressures",
            "newton",
            g,
            {"abstol": 1e-13, "max_iter": 50, "error_on_fail": False},
        )
        # Fast path: Newton's method unrolled into one SX function that also returns the
        # final residual (one Python-to-CasADi call per solve). Exact in one step for the
        # linear actuator; a nonlinear model that needs more falls back to the rootfinder.
        jac = ca.Function(
            "hea_residual_jac", [P, par], [ca.vertcat(r2, r4), ca.jacobian(ca.vertcat(r2, r4), P)]
        )
        x0 = ca.SX.sym("x0", 2)
        x = x0
        for _ in range(_NEWTON_STEPS):
            gi, Ji = jac(x, par)
            det = Ji[0, 0] * Ji[1, 1] - Ji[0, 1] * Ji[1, 0]
            x = x - ca.vertcat(
                (Ji[1, 1] * gi[0] - Ji[0, 1] * gi[1]) / det,
                (Ji[0, 0] * gi[1] - Ji[1, 0] * gi[0]) / det,
            )
        self._newton = ca.Function("hea_newton", [x0, par], [ca.vertcat(x, g(x, par))])
        # forward map pieces for the envelope: stiffness and eq (2) with one pressure known
        self._build_edge()

    # single target ----------------------------------------------------------
    def solve(
        self, theta: float, stiffness: float, tau: float, guess_kpa: tuple[float, float]
    ) -> tuple[np.ndarray, bool, float]:
        """Root of eqs (2), (4) -> (pressures [Pa], converged, max |residual|)."""
        par = [theta, stiffness, tau]
        out = np.asarray(self._newton(list(guess_kpa), par), dtype=float).ravel()
        x, worst = out[:2], float(np.max(np.abs(out[2:])))
        if not (np.all(np.isfinite(out)) and worst < _RES_TOL):
            x = np.asarray(self.solve_fn(list(guess_kpa), par), dtype=float).ravel()
            res = np.asarray(self.residual_fn(x, par), dtype=float).ravel()
            worst = float(np.max(np.abs(res)))
        ok = bool(np.all(np.isfinite(x))) and worst < _RES_TOL
        return x * _KPA, ok, worst

    # envelope ---------------------------------------------------------------
    def _build_edge(self) -> None:
        # One pressure fixed at a bound (`pb`), solve eq (2) for the other.
        # which = 0: P1 fixed, unknown P2; which = 1: P2 fixed, unknown P1.
        u = ca.SX.sym("u")
        par = ca.SX.sym("par", 4)  # theta, tau, pb [kPa], which
        theta, tau, pb, which = par[0], par[1], par[2], par[3]
        p1 = ca.if_else(which < 0.5, pb, u)
        p2 = ca.if_else(which < 0.5, u, pb)
        r2, _, k = _residuals(self.params, self.actuator, p1, p2, theta, 0.0 * theta, tau)
        g = ca.Function("hea_edge_res", [u, par], [r2])
        rf = ca.rootfinder(
            "hea_edge", "newton", g, {"abstol": 1e-13, "max_iter": 50, "error_on_fail": False}
        )
        u0 = ca.SX.sym("u0")
        usol = rf(u0, par)
        r2s, _, ks = _residuals(
            self.params,
            self.actuator,
            ca.if_else(which < 0.5, pb, usol),
            ca.if_else(which < 0.5, usol, pb),
            theta,
            0.0 * theta,
            tau,
        )
        self._edge = ca.Function("hea_edge_point", [u0, par], [usol, ks, r2s])

    def _edge_mapped(self, n: int) -> ca.Function:
        fn = self._edge_cache.get(n)
        if fn is None:
            fn = self._edge.map(n)
            self._edge_cache[n] = fn
        return fn

    def band(
        self, theta: np.ndarray, tau: float, p_min: float, p_max: float, k_floor: float
    ) -> tuple[np.ndarray, np.ndarray]:
        """Feasible stiffness interval at each angle [N m/rad], NaN where empty.

        At a fixed angle, eq (2) defines a curve in the pressure plane; with
        increasing elongation models it rises in both pressures and the
        stiffness falls along it. Its ends inside the pressure box are where
        one pressure sits on a bound; we solve eq (2) for the other pressure
        at each of the four bounds (all angles in one mapped CasADi call) and
        keep the points that lie inside the box.
        """
        th = np.atleast_1d(np.asarray(theta, dtype=float))
        n = th.size
        lo, hi = p_min / _KPA, p_max / _KPA
        cases = [(lo, 0.0), (hi, 0.0), (lo, 1.0), (hi, 1.0)]
        pars = np.empty((4, 4 * n))
        for j, (pb, which) in enumerate(cases):
            sl = slice(j * n, (j + 1) * n)
            pars[0, sl] = th
            pars[1, sl] = tau
            pars[2, sl] = pb
            pars[3, sl] = which
        u0 = np.full((1, 4 * n), 0.5 * (lo + hi))
        usol, ks, res = self._edge_mapped(4 * n)(u0, pars)
        usol = np.asarray(usol, dtype=float).reshape(4, n)
        ks = np.asarray(ks, dtype=float).reshape(4, n)
        res = np.asarray(res, dtype=float).reshape(4, n)
        tol = 1e-9 * max(hi - lo, 1.0)
        valid = np.isfinite(usol) & (np.abs(res) < 1e-9) & (usol >= lo - tol) & (usol <= hi + tol)
        kk = np.where(valid, ks, np.nan)
        any_valid = valid.any(axis=0)
        with np.errstate(invalid="ignore"):
            k_hi = np.where(any_valid, np.nanmax(np.where(valid, kk, -np.inf), axis=0), np.nan)
            k_lo = np.where(any_valid, np.nanmin(np.where(valid, kk, np.inf), axis=0), np.nan)
        k_lo = np.maximum(k_lo, k_floor)
        s1 = self.params.x01 + self.params.r * th
        s2 = self.params.x02 - self.params.r * th
        empty = ~any_valid | (k_hi < k_lo) | (s1 <= 0) | (s2 <= 0)
        return np.where(empty, np.nan, k_lo), np.where(empty, np.nan, k_hi)


_CACHE: dict[tuple[JointParams, ActuatorModel | None], CasadiEquilibrium] = {}


def casadi_equilibrium(
    params: JointParams, actuator: ActuatorModel | None = None
) -> CasadiEquilibrium:
    """The compiled functions for ``params`` (cached: building them costs milliseconds)."""
    key = (params, actuator)
    eq = _CACHE.get(key)
    if eq is None:
        act = LinearActuator.from_params(params) if actuator is None else actuator
        check = getattr(act, "check_monotone", None)
        if check is not None:
            # the envelope and the solver assume xP_i increasing on the pressure range
            check(params.p_max)
        eq = CasadiEquilibrium(params, act)
        if len(_CACHE) > 32:
            _CACHE.clear()
        _CACHE[key] = eq
    return eq
