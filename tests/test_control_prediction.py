"""The MPC prediction model against independent numbers.

* one period of the discrete model vs a fine ODE solve (scipy DOP853) of the same
  physics written here from the closed-form forward map (hea_opt.model.equilibrium);
* the equilibrium of eqs (2)-(4) is a fixed point of the model;
* the model's Jacobians and the condensed QP's sensitivities vs central finite
  differences of the nonlinear model (the linearisation matches finite differences);
* K*(p) of the model vs the closed-form forward map.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from tolerances import TOL

from hea_opt.control.prediction import (
    NU,
    NX,
    U_SCALE,
    ModelConfig,
    PredictionModel,
    default_blocks,
    k_star_float,
)
from hea_opt.control.qp import CondensedQp
from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import forward, inverse_pressures
from hea_opt.model.params import get_preset

P = get_preset("paper")
CFG = ModelConfig()
DT = 0.01


@pytest.fixture(scope="module")
def model() -> PredictionModel:
    return PredictionModel(P, DT, CFG)


def _ode(t: float, x: np.ndarray, u: np.ndarray, d: np.ndarray) -> list[float]:
    th, om, p1, p2 = x
    ths, ks = forward(P, p1, p2)
    acc = (-ks * (th - ths) - CFG.damping * om - d[0]) / CFG.inertia
    t1 = CFG.lag + CFG.lag_per_pa * max(p1, 0.0)
    t2 = CFG.lag + CFG.lag_per_pa * max(p2, 0.0)
    return [om, float(acc), (u[0] + d[1] - p1) / t1, (u[1] + d[2] - p2) / t2]


def _cases(n: int, seed: int = 1) -> list[tuple[np.ndarray, np.ndarray, np.ndarray]]:
    rng = np.random.default_rng(seed)
    out = []
    for _ in range(n):
        th0 = rng.uniform(-1.2, 1.2)
        k = rng.uniform(0.1, 0.5)
        pe = np.array(inverse_pressures(P, th0, k), dtype=float).ravel()
        x = np.array([th0 + rng.uniform(-0.05, 0.05), rng.uniform(-2, 2), pe[0], pe[1]])
        u = pe + rng.uniform(-3e4, 3e4, 2)
        d = np.array([rng.uniform(-0.02, 0.02), rng.uniform(-2e3, 2e3), rng.uniform(-2e3, 2e3)])
        out.append((x, u, d))
    return out


def test_one_period_matches_fine_ode_solve(model: PredictionModel) -> None:
    for x, u, d in _cases(25):
        sol = solve_ivp(_ode, (0.0, DT), x, args=(u, d), rtol=1e-11, atol=1e-12, method="DOP853")
        ref = sol.y[:, -1]
        got = model.step(x, u, d)
        assert abs(got[0] - ref[0]) < TOL["mpc_step_angle_abs"]
        assert abs(got[1] - ref[1]) < TOL["mpc_step_omega_abs"]
        assert np.all(np.abs(got[2:] - ref[2:]) < TOL["mpc_step_pressure_abs"])


def test_fractional_dead_time_switches_the_input_inside_the_period() -> None:
    """At 50 Hz a 30 ms dead time is 1.5 periods: the regulators see the previous command
    for the first half of each period, then the new one (ODE with that input). The
    pressures are exact; the mechanics are not checked here: 20 ms periods are near the
    Nyquist limit of the 10-30 Hz mode, outside the model's accuracy class (100 Hz)."""
    dt = 0.02
    m2 = PredictionModel(P, dt, CFG)
    assert m2.delay_steps == 1 and m2.delay_fraction == pytest.approx(0.5)
    for x, u, d in _cases(10, seed=5):
        u_prev = u + np.array([-2e4, 1.5e4])
        half = solve_ivp(
            _ode, (0.0, dt / 2), x, args=(u_prev, d), rtol=1e-11, atol=1e-12, method="DOP853"
        )
        full = solve_ivp(
            _ode, (dt / 2, dt), half.y[:, -1], args=(u, d), rtol=1e-11, atol=1e-12, method="DOP853"
        )
        ref = full.y[:, -1]
        got = m2.step2(x, u_prev, u, d)
        assert np.all(np.abs(got[2:] - ref[2:]) < TOL["mpc_step_pressure_abs"])
        # and the fraction matters: ignoring it misses the pressures by kPa
        assert np.abs(m2.step(x, u, d)[2:] - ref[2:]).max() > 100 * TOL["mpc_step_pressure_abs"]
    # with no fraction, step2 is step whatever the previous command
    x, u, d = _cases(1, seed=6)[0]
    m1 = PredictionModel(P, DT, CFG)
    assert m1.delay_fraction == 0.0
    np.testing.assert_array_equal(m1.step2(x, u + 1e4, u, d), m1.step(x, u, d))


def test_frozen_pressures_are_exact(model: PredictionModel) -> None:
    """With u = p (no pressure change) the mechanical solution is exact."""
    pe = np.array(inverse_pressures(P, 0.3, 0.2), dtype=float).ravel()
    x = np.array([0.35, 1.0, pe[0], pe[1]])
    d = np.array([0.01, 0.0, 0.0])
    sol = solve_ivp(_ode, (0.0, DT), x, args=(pe, d), rtol=1e-12, atol=1e-13, method="DOP853")
    np.testing.assert_allclose(model.step(x, pe, d), sol.y[:, -1], rtol=0, atol=1e-9)


@pytest.mark.parametrize("angle_deg,k", [(-60.0, 0.1), (0.0, 0.3), (45.0, 0.4)])
def test_equilibrium_is_a_fixed_point(model: PredictionModel, angle_deg: float, k: float) -> None:
    th = np.radians(angle_deg)
    pe = np.array(inverse_pressures(P, th, k), dtype=float).ravel()
    x = np.array([th, 0.0, pe[0], pe[1]])
    np.testing.assert_allclose(model.step(x, pe, np.zeros(3)), x, rtol=1e-12, atol=1e-9)
    # with an offset torque the equilibrium moves by -tau / K (paper's sign)
    tau = 0.01
    xd = np.array([th - tau / k, 0.0, pe[0], pe[1]])
    np.testing.assert_allclose(model.step(xd, pe, np.array([tau, 0, 0])), xd, atol=1e-9)


def test_stiffness_matches_closed_form(model: PredictionModel) -> None:
    for x, _, _ in _cases(10, seed=3):
        _, k_ref = forward(P, x[2], x[3])
        assert model.stiffness(x) == pytest.approx(float(k_ref), rel=TOL["closed_form_rel"])
        assert k_star_float(P, x[2], x[3]) == pytest.approx(float(k_ref), rel=1e-12)


def _fd_jac(f, x: np.ndarray, h: np.ndarray) -> np.ndarray:  # type: ignore[no-untyped-def]
    cols = []
    for i in range(x.size):
        e = np.zeros_like(x)
        e[i] = h[i]
        cols.append((f(x + e) - f(x - e)) / (2 * h[i]))
    return np.array(cols).T


def test_model_jacobians_match_finite_differences(model: PredictionModel) -> None:
    for x, u, d in _cases(5, seed=4):
        _, A, B, Bd = (np.asarray(a) for a in model.F_jac(x, u, d))
        hx = np.array([1e-6, 1e-4, 1.0, 1.0])
        A_fd = _fd_jac(lambda xx, u=u, d=d: model.step(xx, u, d), x, hx)
        B_fd = _fd_jac(lambda uu, x=x, d=d: model.step(x, uu, d), u, np.array([1.0, 1.0]))
        Bd_fd = _fd_jac(lambda dd, x=x, u=u: model.step(x, u, dd), d, np.array([1e-7, 1.0, 1.0]))
        for J, J_fd in ((A, A_fd), (B, B_fd), (Bd, Bd_fd)):
            scale = np.abs(J_fd).max(axis=1, keepdims=True) + 1e-300
            assert np.all(np.abs(J - J_fd) / scale < TOL["mpc_fd_rel"])


@pytest.mark.parametrize("dt", [DT, 0.02])  # 30 ms dead time: 3 periods, or 1.5 periods
def test_condensed_sensitivities_match_finite_differences(dt: float) -> None:
    """S (d predicted states / d blocked inputs) vs FD of the nonlinear rollout at the
    linearisation trajectory (where the affine map is the rollout's tangent)."""
    model = PredictionModel(P, dt, CFG)
    n = 12
    blocks = default_blocks(n)
    qp = CondensedQp(model, n, blocks, jit=False)
    pe = np.array(inverse_pressures(P, 0.2, 0.25), dtype=float).ravel()
    x0 = np.array([0.21, 0.3, pe[0] + 2e3, pe[1] - 1e3])
    d = np.array([0.003, 150.0, -80.0])
    nb = len(blocks)
    v = np.tile(pe / U_SCALE, nb) + np.linspace(-0.05, 0.05, NU * nb)
    E = qp.E

    D = model.delay_steps
    u_last = pe + np.array([3e3, -2e3])  # the last command sent (acts first, fractionally)
    ubuf = np.repeat(pe[:, None], D + 1, axis=1)
    ubuf[:, -1] = u_last

    def rollout(vv: np.ndarray) -> np.ndarray:
        u = (E @ vv).reshape(n, NU).T * U_SCALE
        xs = [x0]
        for k in range(n):
            prev = u_last if k == 0 else u[:, k - 1]
            xs.append(model.step2(xs[-1], prev, u[:, k], d))
        return np.array(xs).T  # (NX, n + 1)

    X = rollout(v)
    U = (E @ v).reshape(n, NU).T * U_SCALE
    # x_meas chosen so that the dead-time prediction lands on x0 is not needed: the
    # initial defect enters s0 only; compare S alone
    x0_pred, S, s0, G, y0 = (a.copy() for a in qp.evaluate(x0, d, ubuf, X, U))
    S_fd = _fd_jac(lambda vv: rollout(vv)[:, 1:].T.ravel(), v, np.full(v.size, 1e-5))
    scale = np.abs(S_fd).max(axis=1, keepdims=True) + 1e-12
    assert np.all(np.abs(S - S_fd) / scale < 1e-4)
    # the output map: angle rows are S's angle rows; stiffness rows are dK*/dv
    np.testing.assert_array_equal(G[:n], S[0::NX])

    def kstar(vv: np.ndarray) -> np.ndarray:
        Xv = rollout(vv)
        return np.array([float(forward(P, Xv[2, k], Xv[3, k])[1]) for k in range(1, n + 1)])

    G_fd = _fd_jac(kstar, v, np.full(v.size, 1e-5))
    scale = np.abs(G_fd).max(axis=1, keepdims=True) + 1e-12
    assert np.all(np.abs(G[n:] - G_fd) / scale < 1e-4)
    # the dead-time prediction is D steps of the model with the buffered commands
    xd = x0.copy()
    for j in range(D):
        xd = model.step2(xd, ubuf[:, j], ubuf[:, j + 1], d)
    np.testing.assert_allclose(x0_pred, xd, rtol=1e-12, atol=1e-12)


def test_model_config_refuses_bad_values() -> None:
    with pytest.raises(InvalidInputError, match="model.inertia"):
        ModelConfig(inertia=0.0)
    with pytest.raises(InvalidInputError, match="model.lag"):
        ModelConfig(lag=float("nan"))
    with pytest.raises(InvalidInputError, match="model.damping"):
        ModelConfig(damping=-1.0)


def test_blocks_must_sum_to_horizon(model: PredictionModel) -> None:
    with pytest.raises(InvalidInputError, match="blocks"):
        CondensedQp(model, 10, (3, 3), jit=False)
    assert sum(default_blocks(50)) == 50
    assert sum(default_blocks(7)) == 7
    assert NX == 4


def test_controller_inverse_matches_closed_form() -> None:
    from hea_opt.control.ltv import LtvMpc

    ctrl = LtvMpc(P, rate_hz=100.0, horizon=5, jit=False)
    th = np.radians(np.linspace(-90, 90, 37))
    k = np.linspace(0.05, 0.5, 37)
    got = ctrl._inverse(th, k)
    ref = np.vstack(inverse_pressures(P, th, k))
    np.testing.assert_allclose(got, ref, rtol=TOL["closed_form_rel"], atol=1e-6)
