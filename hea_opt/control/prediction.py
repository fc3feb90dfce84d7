"""The MPC prediction model: joint dynamics, regulator lag and dead time, in CasADi.

State ``x = [theta, omega, p1, p2]`` [rad, rad/s, Pa, Pa], input ``u = [p1_cmd, p2_cmd]``
[Pa], offset (disturbance) ``d = [tau_d, dp1, dp2]`` [N m, Pa, Pa], held constant over
the horizon::

    J omega' = -K*(p) (theta - theta*(p)) - b omega - tau_d        (paper's sign of tau)
    p_i'     = (u_i(t - T_d) + dp_i - p_i) / T(p_i),   T(p) = lag + lag_per_pa * p

theta*(p) and K*(p) are the paper's forward map (eqs (2)-(4) read forward, tau = 0).
Outputs are the angle and the model stiffness K*(p). The dead time is kept out of
the optimisation: the state is predicted over it with the commands already sent.

The sample step is discretised exactly for coefficients frozen over the period
(the 10-30 Hz, lightly damped mechanical mode is not Euler material at 100 Hz):
see :meth:`PredictionModel._discrete`. The condensed QP built on it is in
:mod:`hea_opt.control.qp`.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.validation import finite_scalar

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

NX = 4  # theta, omega, p1, p2
NU = 2  # p1_cmd, p2_cmd
ND = 3  # tau_d, dp1, dp2
#: Input scale inside the QP [Pa]: the QP's input variables are in bar.
U_SCALE = 1e5


@dataclass(frozen=True)
class ModelConfig:
    """Controller-side model of the rig's dynamics (defaults follow the simulated rig).

    Attributes
    ----------
    inertia
        Joint inertia [kg m^2].
    damping
        Viscous damping b [N m s/rad].
    lag, lag_per_pa
        Regulator time constant ``lag + lag_per_pa * p`` [s], [s/Pa].
    dead_time
        Regulator transport delay [s]; rounded to whole control periods.
    """

    inertia: float = 2.3e-5
    damping: float = 3e-4
    lag: float = 0.040
    lag_per_pa: float = 3e-7
    dead_time: float = 0.030

    def __post_init__(self) -> None:
        for name in ("inertia", "damping", "lag", "lag_per_pa", "dead_time"):
            v = finite_scalar(f"model.{name}", getattr(self, name))
            if v < 0 or (v == 0 and name in ("inertia", "lag")):
                raise InvalidInputError(f"model.{name}", f"must be > 0, got {v}")
            object.__setattr__(self, name, v)


def theta_star_sym(p: JointParams, p1: ca.SX, p2: ca.SX) -> ca.SX:
    """Equilibrium angle theta*(P) [rad] (eq (2), tau = 0): linear in the pressures."""
    return (p.k1 * p.c1 * p1 - p.k2 * p.c2 * p2) / ((p.k1 + p.k2) * p.r)


def k_star_sym(p: JointParams, p1: ca.SX, p2: ca.SX) -> ca.SX:
    """Model stiffness K*(P) [N m/rad]: eqs (3)-(4) at theta*(P)."""
    th = theta_star_sym(p, p1, p2)
    s1 = p.x01 + p.r * th
    s2 = p.x02 - p.r * th
    return p.r**2 * (p.k1 * (1 - p.c1 * p1 / s1) + p.k2 * (1 - p.c2 * p2 / s2))


def k_star_float(p: JointParams, p1: float, p2: float) -> float:
    """K*(P) [N m/rad] on plain floats (the same formula as :func:`k_star_sym`)."""
    th = (p.k1 * p.c1 * p1 - p.k2 * p.c2 * p2) / ((p.k1 + p.k2) * p.r)
    s1 = p.x01 + p.r * th
    s2 = p.x02 - p.r * th
    return p.r**2 * (p.k1 * (1 - p.c1 * p1 / s1) + p.k2 * (1 - p.c2 * p2 / s2))


class PredictionModel:
    """The discretised model and its derivatives, as CasADi Functions.

    Parameters
    ----------
    params
        The controller's joint parameters.
    dt
        Control period [s].
    config
        Dynamics not in :class:`JointParams` (inertia, damping, regulator).
    """

    def __init__(self, params: JointParams, dt: float, config: ModelConfig | None = None) -> None:
        self.params = params
        self.dt = float(dt)
        self.config = config or ModelConfig()
        periods = self.config.dead_time / self.dt
        D = int(math.floor(periods + 1e-9))
        frac = periods - D
        if frac < 1e-6:
            frac = 0.0
        #: whole periods of dead time, and the fraction of one more: a command sent at t
        #: reaches the regulators at t + (delay_steps + delay_fraction) dt
        self.delay_steps = D
        self.delay_fraction = frac
        x = ca.SX.sym("x", NX)
        u = ca.SX.sym("u", NU)
        d = ca.SX.sym("d", ND)
        self._x, self._u, self._d = x, u, d
        xdot = self._ode(x, u, d)
        self.ode = ca.Function("ode", [x, u, d], [xdot], ["x", "u", "d"], ["xdot"])
        xk = self._discrete(x, u, d)
        self.F = ca.Function("F", [x, u, d], [xk], ["x", "u", "d"], ["xf"])
        #: the same, keeping structural zeros (for symbolic use inside other graphs)
        self.F_jac_sparse = ca.Function(
            "F_jac_sparse",
            [x, u, d],
            [xk, ca.jacobian(xk, x), ca.jacobian(xk, u), ca.jacobian(xk, d)],
            ["x", "u", "d"],
            ["xf", "A", "B", "Bd"],
        )
        self.F_jac = ca.Function(
            "F_jac",
            [x, u, d],
            # dense outputs: zero-copy buffers (Function.buffer) expect every entry
            [
                ca.densify(xk),
                ca.densify(ca.jacobian(xk, x)),
                ca.densify(ca.jacobian(xk, u)),
                ca.densify(ca.jacobian(xk, d)),
            ],
            ["x", "u", "d"],
            ["xf", "A", "B", "Bd"],
        )
        # the input switches from the previous command to this one at delay_fraction dt
        ua = ca.SX.sym("u_prev", NU)
        x2 = self._discrete(x, u, d, ua)
        jac2 = [ca.jacobian(x2, x), ca.jacobian(x2, ua), ca.jacobian(x2, u), ca.jacobian(x2, d)]
        self.F2 = ca.Function("F2", [x, ua, u, d], [x2], ["x", "u_prev", "u", "d"], ["xf"])
        self.F2_jac_sparse = ca.Function(
            "F2_jac_sparse",
            [x, ua, u, d],
            [x2, *jac2],
            ["x", "u_prev", "u", "d"],
            ["xf", "A", "Ba", "Bb", "Bd"],
        )
        ks = k_star_sym(params, x[2], x[3])
        self.k_star = ca.Function("k_star", [x], [ks])
        self.k_star_grad = ca.Function("k_star_grad", [x], [ca.gradient(ks, x)])

    def _ode(self, x: ca.SX, u: ca.SX, d: ca.SX) -> ca.SX:
        p, cfg = self.params, self.config
        th, om, p1, p2 = x[0], x[1], x[2], x[3]
        ths = theta_star_sym(p, p1, p2)
        ks = k_star_sym(p, p1, p2)
        acc = (-ks * (th - ths) - cfg.damping * om - d[0]) / cfg.inertia
        t1 = cfg.lag + cfg.lag_per_pa * ca.fmax(p1, 0)
        t2 = cfg.lag + cfg.lag_per_pa * ca.fmax(p2, 0)
        return ca.vertcat(om, acc, (u[0] + d[1] - p1) / t1, (u[1] + d[2] - p2) / t2)

    def _discrete(self, x: ca.SX, u: ca.SX, d: ca.SX, u_prev: ca.SX | None = None) -> ca.SX:
        """One control period, discretised exactly for piecewise-frozen coefficients.

        With ``u_prev`` and a fractional dead time the regulators see ``u_prev`` for the
        first ``delay_fraction`` of the period, then ``u`` (exact for the lag).

        Pressures: the first-order lag, exact for a constant time constant; a
        pressure-dependent one is evaluated at the period's predicted mean pressure.
        Mechanics: the damped oscillator ``J th'' = -K (th - th_eq) - b th'`` with K
        frozen at the period's mean pressure and th_eq = theta*(p) - tau_d / K moving
        linearly between its values at the period's ends (the exact first-order-hold
        solution, trigonometric or hyperbolic).
        """
        p, cfg, dt = self.params, self.config, self.dt
        th, om, p1, p2 = x[0], x[1], x[2], x[3]
        f = self.delay_fraction
        if u_prev is None or f == 0.0:
            p1n = self._lag_step(p1, u[0] + d[1], dt)
            p2n = self._lag_step(p2, u[1] + d[2], dt)
        else:
            p1n = self._lag_step(
                self._lag_step(p1, u_prev[0] + d[1], f * dt), u[0] + d[1], (1 - f) * dt
            )
            p2n = self._lag_step(
                self._lag_step(p2, u_prev[1] + d[2], f * dt), u[1] + d[2], (1 - f) * dt
            )
        K = k_star_sym(p, 0.5 * (p1 + p1n), 0.5 * (p2 + p2n))
        # the equilibrium angle under the offset torque; K is kept away from 0 only here
        k_safe = ca.if_else(ca.fabs(K) > 1e-6, K, 1e-6)
        eq0 = theta_star_sym(p, p1, p2) - d[0] / k_safe
        eq1 = theta_star_sym(p, p1n, p2n) - d[0] / k_safe
        beta = (eq1 - eq0) / dt  # the equilibrium moves linearly over the period (FOH)
        sig = cfg.damping / (2 * cfg.inertia)
        w2 = K / cfg.inertia
        wd2 = w2 - sig**2
        a = ca.sqrt(ca.fabs(wd2))
        # c = cos/cosh(a dt), sn = sin(a dt)/a or sinh(a dt)/a (analytic in wd2)
        small = ca.fabs(wd2) < 1e-9
        c = ca.if_else(wd2 > 0, ca.cos(a * dt), ca.cosh(a * dt))
        trig = ca.if_else(wd2 > 0, ca.sin(a * dt), ca.sinh(a * dt))
        sn = ca.if_else(small, dt, trig / ca.if_else(small, 1, a))
        e = ca.exp(-sig * dt)
        # particular solution for a ramp: th_p = eq(t) - (b / K) beta, th_p' = beta
        lag_off = cfg.damping / k_safe * beta
        e_th = th - (eq0 - lag_off)
        e_om = om - beta
        th_n = eq1 - lag_off + e * ((c + sig * sn) * e_th + sn * e_om)
        om_n = beta + e * (-w2 * sn * e_th + (c - sig * sn) * e_om)
        return ca.vertcat(th_n, om_n, p1n, p2n)

    def _lag_step(self, p: ca.SX, target: ca.SX, dt: float) -> ca.SX:
        cfg = self.config
        if cfg.lag_per_pa == 0:
            return p + (1 - math.exp(-dt / cfg.lag)) * (target - p)
        t0 = cfg.lag + cfg.lag_per_pa * ca.fmax(p, 0)
        pred = p + (1 - ca.exp(-dt / t0)) * (target - p)
        tm = cfg.lag + cfg.lag_per_pa * ca.fmax(0.5 * (p + pred), 0)
        return p + (1 - ca.exp(-dt / tm)) * (target - p)

    # numpy conveniences -------------------------------------------------------
    def step(self, x: Array, u: Array, d: Array) -> Array:
        """One control period of the nonlinear model."""
        return np.asarray(self.F(x, u, d)).ravel()

    def step2(self, x: Array, u_prev: Array, u: Array, d: Array) -> Array:
        """One control period with the input switching from ``u_prev`` to ``u`` at
        ``delay_fraction`` of it (the same as :meth:`step` when the fraction is 0)."""
        return np.asarray(self.F2(x, u_prev, u, d)).ravel()

    def stiffness(self, x: Array) -> float:
        """K*(p) [N m/rad] of the state's pressures."""
        return float(self.k_star(x))


def bind_buffers(fun: ca.Function, ins: list[Array], outs: list[Array]) -> Any:
    """Zero-copy evaluation of ``fun`` on numpy arrays; returns the evaluation callable.

    Arrays must be float64 and column-major (the outputs dense): CasADi reads and
    writes their memory directly. Keep the arrays alive as long as the callable.
    """
    buf, evaluate = fun.buffer()
    for i, a in enumerate(ins):
        flat = a.reshape(-1, order="F")
        buf.set_arg(i, memoryview(flat))  # type: ignore[call-arg, arg-type]
    for i, a in enumerate(outs):
        flat = a.reshape(-1, order="F")
        buf.set_res(i, memoryview(flat))  # type: ignore[call-arg, arg-type]

    # keep the buffer object alive with the callable
    def run() -> None:
        evaluate()

    run.buffer = buf  # type: ignore[attr-defined]
    return run


def default_blocks(n: int) -> tuple[int, ...]:
    """Move-blocking pattern for a horizon of ``n`` steps: short blocks first.

    For n = 50: (1, 1, 2, 2, 3, 4, 5, 7, 10, 15).
    """
    base = [1, 1, 2, 2, 3, 4, 5, 7, 10, 15]
    if n >= sum(base):
        base[-1] += n - sum(base)
        return tuple(base)
    out: list[int] = []
    left = n
    for b in base:
        if left <= 0:
            break
        take = min(b, left)
        out.append(take)
        left -= take
    return tuple(out)
