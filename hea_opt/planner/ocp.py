"""The CasADi optimal-control problem behind the planner (direct multiple shooting).

States per node k (scaled): theta [rad], omega [rad/s] / 10, and the two regulator
output pressures p1, p2 [Pa] / 1e5. Controls: the pressures the regulators' lag sees,
v1, v2 (same scale), either held over each interval (``hold="zoh"``, the default: what
a controller replaying the plan at its dt sends) or linear between nodes
(``hold="linear"``: what linear interpolation of the written trajectory sends). The
commands written to the CSV are v shifted earlier by the regulator dead time.

Dynamics (the simulator's model, :mod:`hea_opt.sim`):

* J theta'' = -K*(p) (theta - theta*(p)) - b omega - tau - G sin(theta - theta_down),
  with theta*, K* the paper's no-load forward map (eq (2), eqs (3)-(4) at theta*) and
  tau the known load (paper's sign), exactly the plant's law (:mod:`hea_opt.sim.plant`):
  a constant load deflects the arm statically by -tau / K*;
* p_i' = (v_i(t) - p_i) / (tau_r + tau_per_pa p_i), the regulator lag.

Each interval is integrated by RK4 with substeps short enough for the 10-30 Hz
mechanical mode. Everything that changes between plans of the same length (reference,
weights, windows, bounds) is a parameter or a bound of the NLP, so one compiled solver
serves every plan with the same grid, parameters and plant config.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from hea_opt.model.params import JointParams

#: scales of the NLP variables: pressures in 100 kPa, omega in 10 rad/s
P_SCALE = 1e5
W_SCALE = 10.0
NX = 4
NU = 2
#: per-node parameters: theta_ref, k_ref, torque, w_theta, w_k, w_energy
NP = 6


@dataclass(frozen=True)
class OcpModel:
    """The physical numbers the OCP is built from (all SI).

    Attributes
    ----------
    inertia
        Joint inertia [kg m^2].
    damping
        Viscous damping [N m s/rad].
    tau_reg, tau_per_pa
        Regulator lag time constant at 0 Pa [s] and its rise with pressure [s/Pa].
    gravity_moment, gravity_down_angle
        Peak gravity torque [N m] and the angle the arm hangs at [rad] (0 = no gravity).
    """

    inertia: float
    damping: float
    tau_reg: float
    tau_per_pa: float
    gravity_moment: float = 0.0
    gravity_down_angle: float = 0.0


def forward_sx(params: JointParams, p1: Any, p2: Any) -> tuple[Any, Any]:
    """No-load theta* [rad], K* [N m/rad] from pressures [Pa] (CasADi or numpy): eqs (2)-(4)."""
    p = params
    xp1 = p.c1 * p1
    xp2 = p.c2 * p2
    th = (p.k1 * xp1 - p.k2 * xp2) / ((p.k1 + p.k2) * p.r)
    s1 = p.x01 + p.r * th
    s2 = p.x02 - p.r * th
    k = (p.k1 - p.k1 * xp1 / s1 + p.k2 - p.k2 * xp2 / s2) * p.r**2
    return th, k


def joint_torque(
    params: JointParams, m: OcpModel, th: Any, om: Any, p1: Any, p2: Any, tau: Any
) -> Any:
    """Net torque on the arm [N m]: spring, damping, load (paper's sign), gravity."""
    th_s, k_s = forward_sx(params, p1, p2)
    out = -k_s * (th - th_s) - m.damping * om - tau
    if m.gravity_moment:
        out = out - m.gravity_moment * ca.sin(th - m.gravity_down_angle)
    return out


def _rhs(params: JointParams, m: OcpModel, x: ca.SX, v: ca.SX, tau: ca.SX) -> ca.SX:
    """Time derivative of the SI state [theta, omega, p1, p2] under lag input v [Pa]."""
    th, om, p1, p2 = x[0], x[1], x[2], x[3]
    acc = joint_torque(params, m, th, om, p1, p2, tau) / m.inertia
    tc1 = m.tau_reg + m.tau_per_pa * p1
    tc2 = m.tau_reg + m.tau_per_pa * p2
    return ca.vertcat(om, acc, (v[0] - p1) / tc1, (v[1] - p2) / tc2)


_SC = np.array([1.0, W_SCALE, P_SCALE, P_SCALE])


def interval_function(
    params: JointParams, m: OcpModel, dt: float, n_sub: int, hold: str = "zoh"
) -> ca.Function:
    """(x_k, v_k, v_k+1, tau_k, tau_k+1) scaled -> x_k+1 scaled, RK4 with ``n_sub`` substeps."""
    xs = ca.SX.sym("x", NX)
    v0 = ca.SX.sym("v0", NU)
    v1 = ca.SX.sym("v1", NU)
    t0 = ca.SX.sym("t0")
    t1 = ca.SX.sym("t1")
    sc = ca.DM(_SC)
    x = xs * sc
    h = dt / n_sub
    for j in range(n_sub):
        a = j / n_sub
        b = (j + 0.5) / n_sub
        c = (j + 1) / n_sub

        def vin(s: float) -> ca.SX:
            if hold == "zoh":
                return v0 * P_SCALE
            return (v0 + s * (v1 - v0)) * P_SCALE

        def tin(s: float) -> ca.SX:
            return t0 + s * (t1 - t0)

        k1 = _rhs(params, m, x, vin(a), tin(a))
        k2 = _rhs(params, m, x + h / 2 * k1, vin(b), tin(b))
        k3 = _rhs(params, m, x + h / 2 * k2, vin(b), tin(b))
        k4 = _rhs(params, m, x + h * k3, vin(c), tin(c))
        x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return ca.Function("hea_interval", [xs, v0, v1, t0, t1], [x / sc])


def substeps_for(params: JointParams, m: OcpModel, dt: float) -> int:
    """RK4 substeps so that omega_n h <= 0.5 at the stiffest zero-pressure state."""
    k_top = (params.k1 + params.k2) * params.r**2
    wn = math.sqrt(k_top / m.inertia)
    return max(1, math.ceil(dt * wn / 0.5))


@dataclass
class Ocp:
    """A compiled planning NLP for N intervals of length dt.

    Decision vector ``w = [X (NX x N+1), V (NU x N+1), S (2 x N+1)]`` flattened
    column-major (CasADi's order); S are the slacks of the waypoint bands.

    Constraint vector ``g``: gaps (NX N), initial rest (3), terminal rest (4),
    slew (NU N), stiffness K*(p_k) (N+1), bands (4 (N+1)).
    """

    params: JointParams
    model: OcpModel
    n: int
    dt: float
    n_sub: int
    hold: str = "zoh"
    solver: Any = field(init=False, repr=False)
    stiffness_fn: Any = field(init=False, repr=False)
    sizes: dict[str, int] = field(init=False, repr=False)

    def __post_init__(self) -> None:
        n = self.n
        F = interval_function(self.params, self.model, self.dt, self.n_sub, self.hold).map(n)
        X = ca.MX.sym("X", NX, n + 1)
        V = ca.MX.sym("V", NU, n + 1)
        S = ca.MX.sym("S", 2, n + 1)
        P = ca.MX.sym("P", NP, n + 1)
        rho = ca.MX.sym("rho")
        w_du = ca.MX.sym("w_du")
        du_scale = ca.MX.sym("du_scale")
        tau = P[2, :]
        xn = F(X[:, :-1], V[:, :-1], V[:, 1:], tau[:-1], tau[1:])
        gaps = ca.vec(X[:, 1:] - xn)

        pk = ca.SX.sym("pk", 2)
        _, ks = forward_sx(self.params, pk[0] * P_SCALE, pk[1] * P_SCALE)
        self.stiffness_fn = ca.Function("hea_kstar", [pk], [ks])
        k_star = self.stiffness_fn.map(n + 1)(X[2:4, :])

        # at rest: no speed, no net torque, regulators settled on their input
        xr = ca.SX.sym("xr", NX)
        tr = ca.SX.sym("tr")
        rest = (
            joint_torque(self.params, self.model, xr[0], 0.0, xr[2] * P_SCALE, xr[3] * P_SCALE, tr)
            / self.params.k_zero_pressure
        )
        rest_fn = ca.Function("hea_rest", [xr, tr], [rest])
        g_init = ca.vertcat(X[1, 0], rest_fn(X[:, 0], tau[0]), X[2:4, 0] - V[:, 0])
        g_term = ca.vertcat(X[1, n], rest_fn(X[:, n], tau[n]), X[2:4, n] - V[:, n])
        slew = ca.vec(V[:, 1:] - V[:, :-1])

        e_th = X[0, :] - P[0, :]
        e_k = k_star - P[1, :]
        bands = ca.vertcat(
            ca.vec(ca.vertcat(e_th - S[0, :], e_th + S[0, :])),
            ca.vec(ca.vertcat(e_k - S[1, :], e_k + S[1, :])),
        )
        g = ca.vertcat(gaps, g_init, g_term, slew, ca.vec(k_star), bands)

        # cost: everything normalised per node so weights do not scale with N
        deg = math.pi / 180.0
        j_track = ca.sum2(P[3, :] * (e_th / deg) ** 2 + P[4, :] * (e_k / 0.01) ** 2)
        j_energy = ca.sum2(P[5, :] * (V[0, :] + V[1, :]))
        j_smooth = w_du * ca.sumsqr((V[:, 1:] - V[:, :-1]) / du_scale)
        j_slack = rho * ca.sum2(S[0, :] / deg + S[1, :] / 0.01)
        j = (j_track + j_energy + j_smooth) / (n + 1) + j_slack

        w = ca.vertcat(ca.vec(X), ca.vec(V), ca.vec(S))
        p_all = ca.vertcat(ca.vec(P), rho, w_du, du_scale)
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "ipopt.sb": "yes",
            "print_time": False,
            "ipopt.tol": 1e-8,
            "ipopt.acceptable_tol": 1e-6,
            "ipopt.max_iter": 300,
            "ipopt.mu_strategy": "adaptive",
            "ipopt.linear_solver": "mumps",
        }
        nlp: dict[str, Any] = {"x": w, "p": p_all, "f": j, "g": g}
        self.solver = ca.nlpsol("hea_plan", "ipopt", nlp, opts)
        self.sizes = {
            "gaps": NX * n,
            "init": 4,
            "term": 4,
            "slew": NU * n,
            "k": n + 1,
            "bands": 4 * (n + 1),
        }
        self.sizes["init"] = 4  # omega, theta - theta*, p1 - v1, p2 - v2

    # layout helpers ------------------------------------------------------
    @property
    def n_w(self) -> int:
        return (NX + NU + 2) * (self.n + 1)

    def unpack(self, w: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Flat decision vector -> (X (NX, N+1) SI, V (NU, N+1) [Pa], S (2, N+1))."""
        n1 = self.n + 1
        w = np.asarray(w, dtype=float).ravel()
        X = w[: NX * n1].reshape(n1, NX).T * _SC[:, None]
        V = w[NX * n1 : (NX + NU) * n1].reshape(n1, NU).T * P_SCALE
        S = w[(NX + NU) * n1 :].reshape(n1, 2).T
        return X, V, S

    def pack(self, X: np.ndarray, V: np.ndarray, S: np.ndarray) -> np.ndarray:
        """SI arrays -> flat scaled decision vector (inverse of :meth:`unpack`)."""
        xs = (np.asarray(X, dtype=float) / _SC[:, None]).T.ravel()
        vs = (np.asarray(V, dtype=float) / P_SCALE).T.ravel()
        return np.concatenate([xs, vs, np.asarray(S, dtype=float).T.ravel()])

    def offsets(self) -> dict[str, slice]:
        out: dict[str, slice] = {}
        i = 0
        for key in ("gaps", "init", "term", "slew", "k", "bands"):
            out[key] = slice(i, i + self.sizes[key])
            i += self.sizes[key]
        return out


_CACHE: dict[tuple[Any, ...], Ocp] = {}


def get_ocp(params: JointParams, model: OcpModel, n: int, dt: float, hold: str = "zoh") -> Ocp:
    """A compiled :class:`Ocp` (cached by parameters, model, N and dt)."""
    key_params = params.with_(p_min_kpa=0.0, p_max_kpa=300.0, k_floor=0.0)
    n_sub = substeps_for(params, model, dt)
    key = (key_params, model, int(n), float(dt), n_sub, hold)
    ocp = _CACHE.get(key)
    if ocp is None:
        ocp = Ocp(key_params, model, int(n), float(dt), n_sub, hold)
        if len(_CACHE) > 8:
            _CACHE.clear()
        _CACHE[key] = ocp
    return ocp
