"""The CasADi formulation against the closed form, and with a nonlinear actuator."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hea_opt.errors import InvalidInputError
from hea_opt.model.actuator import PolynomialActuator
from hea_opt.model.envelope import envelope, workspace_map
from hea_opt.model.equilibrium import inverse_pressures, stiffness_band
from hea_opt.model.params import PRESETS
from hea_opt.model.solve import solve_pressures
from hea_opt.status import Status
from tests.tolerances import TOL

PAPER = PRESETS["paper"]
ASYM = PAPER.with_(k1=1000.0, k2=1250.0, A1=5.2e-8, A2=6.3e-8, x01=0.055, x02=0.064)


@pytest.mark.parametrize("params", [PAPER, ASYM], ids=["paper", "asymmetric"])
@pytest.mark.parametrize("tau", [0.0, 0.04, -0.03])
def test_casadi_solve_matches_closed_form(params, tau: float) -> None:  # type: ignore[no-untyped-def]
    rng = np.random.default_rng(7)
    checked = 0
    for _ in range(60):
        th = math.radians(rng.uniform(-90, 90))
        lo, hi = stiffness_band(params, th, tau)
        if not np.isfinite(lo):
            continue
        K = float(lo + rng.uniform(0.02, 0.98) * (hi - lo))
        sol = solve_pressures(params, th, K, tau)
        assert sol.status is Status.OPTIMAL and sol.method == "casadi"
        P1, P2 = inverse_pressures(params, th, K, tau)
        assert sol.p1 == pytest.approx(float(P1), rel=TOL["casadi_vs_closed_rel"], abs=1e-3)
        assert sol.p2 == pytest.approx(float(P2), rel=TOL["casadi_vs_closed_rel"], abs=1e-3)
        checked += 1
    assert checked > 30


@pytest.mark.parametrize("params", [PAPER, ASYM, ASYM.with_(k_floor=0.08, p_max_kpa=250.0)])
@pytest.mark.parametrize("tau", [0.0, 0.05])
def test_casadi_envelope_matches_closed_form(params, tau: float) -> None:  # type: ignore[no-untyped-def]
    th = np.radians(np.linspace(-150, 150, 301))
    a = envelope(params, th, tau, method="casadi")
    b = envelope(params, th, tau, method="closed")
    np.testing.assert_array_equal(a.feasible, b.feasible)
    assert a.feasible.any() and not a.feasible.all()  # the range covers empty angles too
    np.testing.assert_allclose(a.k_min[a.feasible], b.k_min[b.feasible], atol=TOL["envelope_abs"])
    np.testing.assert_allclose(a.k_max[a.feasible], b.k_max[b.feasible], atol=TOL["envelope_abs"])


def test_nonlinear_actuator_solution_satisfies_the_paper_equations() -> None:
    # a stiffening third-order elongation curve, evaluated independently with numpy below
    c = PAPER.c1
    act = PolynomialActuator((c, -0.4 * c / 300e3, 0.1 * c / 300e3**2), (c, -0.3 * c / 300e3, 0.0))
    act.check_monotone(300e3)
    th, K, tau = math.radians(-20.0), 0.3, 0.01
    sol = solve_pressures(PAPER, th, K, tau, actuator=act)
    assert sol.found
    p = PAPER

    def xp(coef: tuple[float, ...], P: float) -> float:
        return sum(cj * P ** (j + 1) for j, cj in enumerate(coef))

    x1, x2 = xp(act.coef1, sol.p1), xp(act.coef2, sol.p2)  # type: ignore[arg-type]
    eq2 = (p.k1 + p.k2) * p.r * th + tau / p.r - (p.k1 * x1 - p.k2 * x2)
    s1, s2 = p.x01 + p.r * th, p.x02 - p.r * th
    eq4 = (p.k1 - p.k1 * x1 / s1 + p.k2 - p.k2 * x2 / s2) * p.r**2
    assert abs(eq2) < 1e-9
    assert eq4 == pytest.approx(K, abs=1e-9)
    # and it differs from the linear answer: the actuator model really was used
    lin = solve_pressures(PAPER, th, K, tau)
    assert abs(sol.p1 - lin.p1) > 1e3  # type: ignore[operator]


def test_nonlinear_envelope_against_brute_force() -> None:
    c = PAPER.c1
    act = PolynomialActuator((c, 0.3 * c / 300e3), (0.9 * c, 0.2 * c / 300e3))
    th = np.radians(np.array([-60.0, -10.0, 0.0, 35.0, 80.0]))
    env = envelope(PAPER, th, 0.0, actuator=act)
    # brute force: fine pressure grid through the forward map with the same actuator
    P = np.linspace(0, 300e3, 1501)
    P1, P2 = np.meshgrid(P, P)
    x1 = c * P1 + 0.3 * c / 300e3 * P1**2
    x2 = 0.9 * c * P2 + 0.2 * c / 300e3 * P2**2
    p = PAPER
    TH = (p.k1 * x1 - p.k2 * x2) / ((p.k1 + p.k2) * p.r)
    KK = (p.k1 - p.k1 * x1 / (p.x01 + p.r * TH) + p.k2 - p.k2 * x2 / (p.x02 - p.r * TH)) * p.r**2
    for j, t in enumerate(th):
        near = (np.abs(TH - t) < TOL["bruteforce_theta_abs"]) & (KK >= 0)
        assert near.any()
        assert env.k_max[j] == pytest.approx(KK[near].max(), abs=TOL["bruteforce_k_abs"])
        assert env.k_min[j] == pytest.approx(max(KK[near].min(), 0.0), abs=TOL["bruteforce_k_abs"])


def test_workspace_map_mask_and_margin() -> None:
    th = np.radians(np.linspace(-90, 90, 19))
    ks = np.linspace(0, 0.8, 17)
    ws = workspace_map(PAPER, th, ks)
    assert ws.p1.shape == (17, 19)
    lo, hi = stiffness_band(PAPER, th)
    inside = (ks[:, None] >= lo[None, :] - 1e-12) & (ks[:, None] <= hi[None, :] + 1e-12)
    np.testing.assert_array_equal(ws.feasible, inside)
    np.testing.assert_array_equal(ws.margin >= 0, inside)
    # on the top edge one pressure sits on p_min: the margin is exactly zero there, and
    # 0.01 Nm/rad below the edge it is that actuator's slope beta_i (pressures are affine
    # in K at fixed angle) times 0.01
    for j, t in enumerate(th):
        edge = workspace_map(PAPER, [t], [hi[j], hi[j] - 0.01])
        assert edge.margin[0, 0] == pytest.approx(0.0, abs=1e-6)
        P1a, P2a = inverse_pressures(PAPER, t, 0.0)
        P1b, P2b = inverse_pressures(PAPER, t, 1.0)
        beta = (float(P1a - P1b), float(P2a - P2b))  # Pa per Nm/rad, both positive
        at_zero = 0 if t >= 0 else 1  # the more extended actuator empties first
        assert edge.margin[1, 0] == pytest.approx(0.01 * beta[at_zero], rel=1e-9)


def test_bad_input_is_refused_before_any_solve(monkeypatch: pytest.MonkeyPatch) -> None:
    from hea_opt.model import envelope as envelope_module
    from hea_opt.model import solve as solve_module

    calls = []

    def spy(*a: object, **k: object) -> None:
        calls.append(a)
        raise AssertionError("a solver was built")

    # patch the names the callers use
    monkeypatch.setattr(solve_module, "casadi_equilibrium", spy)
    monkeypatch.setattr(envelope_module, "casadi_equilibrium", spy)
    for bad in (float("nan"), float("inf"), "3", None, 1e308):
        with pytest.raises(InvalidInputError, match="angle"):
            solve_pressures(PAPER, bad, 0.2)  # type: ignore[arg-type]
        with pytest.raises(InvalidInputError, match="stiffness"):
            solve_pressures(PAPER, 0.1, bad)  # type: ignore[arg-type]
        with pytest.raises(InvalidInputError, match="torque"):
            solve_pressures(PAPER, 0.1, 0.2, bad)  # type: ignore[arg-type]
    with pytest.raises(InvalidInputError, match=r"angles\[2\]"):
        envelope(PAPER, [0.0, 0.1, float("nan")])
    with pytest.raises(InvalidInputError, match="angles"):
        envelope(PAPER, [[0.0, 0.1]])
    with pytest.raises(InvalidInputError, match="method"):
        solve_pressures(PAPER, 0.1, 0.2, method="magic")
    assert calls == []
    # and the spy is really in the path a valid call takes
    with pytest.raises(AssertionError, match="a solver was built"):
        solve_pressures(PAPER, 0.1, 0.2)
    assert len(calls) == 1


def test_non_monotone_actuator_is_refused() -> None:
    c = PAPER.c1
    act = PolynomialActuator((c, -c / 300e3), (c,))  # elongation falls past 150 kPa
    with pytest.raises(InvalidInputError, match="coef1"):
        solve_pressures(PAPER, 0.0, 0.6, actuator=act)
    with pytest.raises(InvalidInputError, match="coef1"):
        envelope(PAPER, [0.0], actuator=act)


def test_polynomial_coefficients_are_validated_and_hashable() -> None:
    c = PAPER.c1
    act = PolynomialActuator([c], [c])  # type: ignore[arg-type]
    assert act.coef1 == (c,)
    lin = solve_pressures(PAPER, 0.2, 0.3)
    sol = solve_pressures(PAPER, 0.2, 0.3, actuator=act)  # same law as the linear one
    assert sol.p1 == pytest.approx(lin.p1, rel=TOL["casadi_vs_closed_rel"])
    with pytest.raises(InvalidInputError, match=r"coef2\[0\]"):
        PolynomialActuator((c,), (float("nan"),))
    with pytest.raises(InvalidInputError, match="coef1"):
        PolynomialActuator((), (c,))


def test_root_failure_at_a_feasible_target_is_not_called_infeasible() -> None:
    # An increasing actuator whose elongation saturates so hard that Newton from every
    # starting guess overshoots is hard to build; instead, break the root-finder and keep
    # the envelope: a reachable target must then come back as a numerical error.
    from hea_opt.model.casadi_model import casadi_equilibrium

    eq = casadi_equilibrium(PAPER)
    original = eq.solve

    def failing(*a: object, **k: object) -> tuple[np.ndarray, bool, float]:
        return np.array([np.nan, np.nan]), False, float("nan")

    eq.solve = failing  # type: ignore[method-assign]
    try:
        sol = solve_pressures(PAPER, 0.2, 0.3)
    finally:
        eq.solve = original  # type: ignore[method-assign]
    assert sol.status is Status.NUMERICAL_ERROR
    assert sol.p1 is None and sol.p2 is None and sol.nearest is None
