"""Infeasible targets: status, and the nearest feasible point checked by brute force."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hea_opt.model.equilibrium import forward
from hea_opt.model.params import PRESETS, JointParams
from hea_opt.model.solve import solve_pressures
from hea_opt.status import Status
from tests.tolerances import TOL

PAPER = PRESETS["paper"]
ASYM = PAPER.with_(k1=1000.0, k2=1250.0, A1=5.2e-8, A2=6.3e-8, x01=0.055, x02=0.064)


def reachable_grid(p: JointParams, tau: float, n: int = 601) -> tuple[np.ndarray, np.ndarray]:
    """(theta, K) of every pressure pair on an n x n grid inside the bounds, K >= floor."""
    P = np.linspace(p.p_min, p.p_max, n)
    P1, P2 = np.meshgrid(P, P)
    th, K = forward(p, P1.ravel(), P2.ravel(), tau)
    ok = K >= p.k_floor
    return th[ok], K[ok]


CASES = [
    # (params, tau, angle_deg, stiffness): all infeasible
    (PAPER, 0.0, -30.0, 0.9),  # too stiff: angle kept
    (PAPER, 0.0, 90.0, 0.0),  # K = 0 at 90 deg needs 308 kPa: angle kept, K raised
    (PAPER.with_(k_floor=0.1), 0.0, 60.0, 0.02),  # below the floor
    (PAPER, 0.0, 150.0, 0.2),  # angle out of reach
    (PAPER, 0.0, -179.0, 0.5),
    (PRESETS["paper-table1"], 0.0, -30.0, 0.2),  # the literal Table I: only small angles
    (ASYM, 0.03, 120.0, 0.1),
    (ASYM.with_(p_max_kpa=150.0), -0.02, -80.0, 0.3),
]


@pytest.mark.parametrize(("params", "tau", "angle_deg", "k"), CASES)
def test_nearest_feasible_matches_brute_force(
    params: JointParams, tau: float, angle_deg: float, k: float
) -> None:
    sol = solve_pressures(params, math.radians(angle_deg), k, tau)
    assert sol.status is Status.INFEASIBLE
    assert sol.p1 is None and sol.p2 is None
    n = sol.nearest
    assert n is not None
    # the nearest point is really feasible: its pressures are in bounds and give it
    assert params.p_min <= n.p1 <= params.p_max and params.p_min <= n.p2 <= params.p_max
    th_f, k_f = forward(params, n.p1, n.p2, tau)
    assert float(th_f) == pytest.approx(n.angle, abs=1e-7)
    assert float(k_f) == pytest.approx(n.stiffness, abs=1e-7)
    assert n.stiffness >= params.k_floor - 1e-9

    th, K = reachable_grid(params, tau)
    target = math.radians(angle_deg)
    dist = np.abs(th - target)
    if dist.min() < TOL["bruteforce_theta_abs"]:
        # rule 1: the angle is reachable, keep it, clip the stiffness into the band
        assert n.angle == pytest.approx(target, abs=1e-12)
        near = dist < TOL["bruteforce_theta_abs"]
        expect = float(np.clip(k, K[near].min(), K[near].max()))
        assert n.stiffness == pytest.approx(expect, abs=TOL["bruteforce_k_abs"])
    else:
        # rule 2: the nearest reachable angle, then clip there
        best = th[np.argmin(dist)]
        assert n.angle == pytest.approx(best, abs=TOL["bruteforce_theta_abs"])
        near = np.abs(th - n.angle) < TOL["bruteforce_theta_abs"]
        expect = float(np.clip(k, K[near].min(), K[near].max()))
        assert n.stiffness == pytest.approx(expect, abs=TOL["bruteforce_k_abs"])


def test_closed_and_casadi_agree_on_nearest() -> None:
    for params, tau, deg, k in CASES:
        a = solve_pressures(params, math.radians(deg), k, tau, method="casadi").nearest
        b = solve_pressures(params, math.radians(deg), k, tau, method="closed").nearest
        assert a is not None and b is not None
        tol = TOL["nearest_casadi_vs_closed_abs"]
        assert a.angle == pytest.approx(b.angle, abs=tol)
        assert a.stiffness == pytest.approx(b.stiffness, abs=tol)


def test_nothing_feasible_gives_no_nearest() -> None:
    # a floor above the zero-pressure stiffness: nothing anywhere is feasible
    p = PAPER.with_(k_floor=0.9)
    sol = solve_pressures(p, 0.0, 0.95)
    assert sol.status is Status.INFEASIBLE and sol.nearest is None


def test_feasible_edge_targets_are_optimal() -> None:
    # exactly on the top edge (one pressure at 0) is feasible, not infeasible
    th = math.radians(30.0)
    k_top = 2 * PAPER.k1 * PAPER.x01 * PAPER.r**2 / (PAPER.x01 + PAPER.r * th)
    sol = solve_pressures(PAPER, th, k_top)
    assert sol.status is Status.OPTIMAL
    assert min(sol.p1, sol.p2) == pytest.approx(0.0, abs=1e-3)  # type: ignore[type-var]
