"""The closed-form model against the paper, MODEL.md's independent numbers and invariants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from hea_opt.model.equilibrium import (
    forward,
    inverse_pressures,
    secant_stiffness,
    stiffness_band,
    top_edge_closed_form,
    wire_tensions,
)
from hea_opt.model.params import PRESETS, TABLE1
from hea_opt.model.reproduce import TABLE_II, all_checks, eq7_stiffness
from tests.tolerances import TOL

PAPER = PRESETS["paper"]
ASYM = PAPER.with_(k1=1000.0, k2=1250.0, A1=5.2e-8, A2=6.3e-8, x01=0.055, x02=0.064)


def test_worked_example_table1_literal() -> None:
    # MODEL.md, checked twice independently: 1454.6 and 2278.5 kPa
    p1, p2 = inverse_pressures(TABLE1, math.radians(-30), 0.2)
    assert float(p1) / 1e3 == pytest.approx(1454.6, abs=0.05)
    assert float(p2) / 1e3 == pytest.approx(2278.5, abs=0.05)


def test_worked_example_paper_preset() -> None:
    # MODEL.md: the least-squares A gives 120.8 / 189.3 kPa; the paper quotes 126 / 186
    p1, p2 = inverse_pressures(PAPER, math.radians(-30), 0.2)
    assert float(p1) / 1e3 == pytest.approx(120.8, abs=0.05)
    assert float(p2) / 1e3 == pytest.approx(189.3, abs=0.05)
    assert float(p2 / p1) == pytest.approx(1.566, abs=5e-4)


def test_eq5_as_printed() -> None:
    # eq (5) transcribed literally from the paper, independent of inverse_elongations
    p = ASYM
    th, K, tau = 0.3, 0.15, 0.02
    P1 = (
        1
        / p.A1
        * (p.r * th + p.x01)
        / (p.a * p.k1 * (p.x01 + p.x02))
        * ((p.k1 + p.k2) * p.x02 + tau / p.r - K / p.r**2 * (-p.r * th + p.x02))
    )
    P2 = (
        1
        / p.A2
        * (-p.r * th + p.x02)
        / (p.a * p.k2 * (p.x01 + p.x02))
        * ((p.k1 + p.k2) * p.x01 - tau / p.r - K / p.r**2 * (p.r * th + p.x01))
    )
    q1, q2 = inverse_pressures(p, th, K, tau)
    assert float(q1) == pytest.approx(P1, rel=TOL["closed_form_rel"])
    assert float(q2) == pytest.approx(P2, rel=TOL["closed_form_rel"])


def test_inverse_satisfies_eq2_and_eq4_with_torque() -> None:
    p = ASYM
    th = np.radians(np.linspace(-80, 80, 17))
    K, tau = 0.22, -0.05
    P1, P2 = inverse_pressures(p, th, K, tau)
    xp1, xp2 = p.c1 * P1, p.c2 * P2
    lhs = (p.k1 + p.k2) * p.r * th + tau / p.r
    np.testing.assert_allclose(lhs, p.k1 * xp1 - p.k2 * xp2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(secant_stiffness(p, th, xp1, xp2), K, rtol=1e-12)


@given(
    st.floats(min_value=-90.0, max_value=90.0),
    st.floats(min_value=0.0, max_value=1.0),
    st.floats(min_value=-0.05, max_value=0.05),
)
def test_round_trip_forward_of_inverse(angle_deg: float, frac: float, tau: float) -> None:
    th = math.radians(angle_deg)
    lo, hi = stiffness_band(ASYM, th, tau)
    assume(np.isfinite(lo))  # nothing feasible at this angle and load: the envelope tests
    K = float(lo + frac * (hi - lo))
    P1, P2 = inverse_pressures(ASYM, th, K, tau)
    slack = TOL["bound_slack_pa"]
    assert ASYM.p_min - slack <= float(P1) <= ASYM.p_max + slack
    assert ASYM.p_min - slack <= float(P2) <= ASYM.p_max + slack
    th2, K2 = forward(ASYM, P1, P2, tau)
    assert float(th2) == pytest.approx(th, abs=1e-12)
    assert float(K2) == pytest.approx(K, rel=1e-9, abs=1e-12)


def test_symmetry_p1_of_theta_is_p2_of_minus_theta() -> None:
    th = np.radians(np.linspace(-90, 90, 37))
    for K in (0.0, 0.1, 0.2, 0.3):
        P1, _ = inverse_pressures(PAPER, th, K)
        _, P2m = inverse_pressures(PAPER, -th, K)
        np.testing.assert_allclose(P1, P2m, rtol=TOL["closed_form_rel"])


def test_envelope_top_edge_closed_form() -> None:
    th = np.radians(np.linspace(-90, 90, 181))
    _, k_hi = stiffness_band(PAPER, th)
    np.testing.assert_allclose(k_hi, top_edge_closed_form(PAPER, th), rtol=1e-12)
    assert float(top_edge_closed_form(PAPER, 0.0)) == pytest.approx(0.794, abs=5e-4)
    assert float(top_edge_closed_form(PAPER, math.pi / 2)) == pytest.approx(0.529, abs=5e-4)
    # the top edge is where the more extended actuator's pressure is zero
    P1, P2 = inverse_pressures(PAPER, th, k_hi)
    np.testing.assert_allclose(np.minimum(P1, P2), 0.0, atol=1e-6)


def test_headline_and_its_limits() -> None:
    th = np.radians(np.linspace(-90, 90, 181))
    lo, hi = stiffness_band(PAPER, th)
    assert np.all(lo <= 0.1) and np.all(hi >= 0.3)
    peak = max(float(np.max(inverse_pressures(PAPER, th, k))) for k in (0.1, 0.2, 0.3)) / 1e3
    assert peak == pytest.approx(290.0, abs=2.0) and peak <= 300.0
    need = float(inverse_pressures(PAPER, math.pi / 2, 0.0)[0]) / 1e3
    assert need == pytest.approx(308.0, abs=1.0)
    # Table I literally: only K in [0.698, 0.794] at 0 deg
    lo0, hi0 = stiffness_band(TABLE1, 0.0)
    assert float(lo0) == pytest.approx(0.698, abs=5e-4)
    assert float(hi0) == pytest.approx(0.794, abs=5e-4)
    lo1, _ = stiffness_band(TABLE1, th)
    assert np.all(~(lo1 <= 0.3))  # no paper target is reachable


def test_slack_wires_exactly_where_stiffness_is_not_positive() -> None:
    # MODEL.md: with tau = 0 and symmetric parameters T1 = T2 = k (x0 - c (P1 + P2)/2)
    rng = np.random.default_rng(1)
    P1 = rng.uniform(0, 400e3, 500)
    P2 = rng.uniform(0, 400e3, 500)
    th, K = forward(PAPER, P1, P2)
    T1, T2 = wire_tensions(PAPER, th, P1, P2)
    np.testing.assert_allclose(T1, T2, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(T1, PAPER.k1 * (PAPER.x01 - PAPER.c1 * (P1 + P2) / 2), atol=1e-9)
    s1, s2 = PAPER.x01 + PAPER.r * th, PAPER.x02 - PAPER.r * th
    np.testing.assert_allclose(K, PAPER.r**2 * T1 * (1 / s1 + 1 / s2), rtol=1e-9, atol=1e-12)
    assert np.array_equal(K <= 0, T1 <= 0)


def test_band_is_affine_interval() -> None:
    # brute force: scan K finely at a few angles and compare with the band
    for deg in (-75.0, -20.0, 0.0, 45.0, 90.0):
        th = math.radians(deg)
        ks = np.linspace(-0.2, 1.0, 120001)
        P1, P2 = inverse_pressures(ASYM, th, ks, 0.01)
        ok = (P1 >= 0) & (P1 <= 300e3) & (P2 >= 0) & (P2 <= 300e3) & (ks >= 0)
        lo, hi = stiffness_band(ASYM, th, 0.01)
        if not ok.any():
            assert np.isnan(lo)
            continue
        assert float(lo) == pytest.approx(ks[ok].min(), abs=1e-5)
        assert float(hi) == pytest.approx(ks[ok].max(), abs=1e-5)


def test_table2_against_eq7() -> None:
    # MODEL.md: 0.47 N at 5 deg -> 0.102; 1.85 N at 10 deg -> 0.201; 4.23 N at 15 deg -> 0.307
    assert eq7_stiffness(0.47, 5, 0.019) == pytest.approx(0.102, abs=5e-4)
    assert eq7_stiffness(1.85, 10, 0.019) == pytest.approx(0.201, abs=5e-4)
    assert eq7_stiffness(4.23, 15, 0.019) == pytest.approx(0.307, abs=5e-4)
    # every row within the rounding of its quoted numbers, except three rows that need the
    # paper's own standard deviation as well (0.2047 vs 0.201, 0.2939 vs 0.296, 0.3070 vs
    # 0.306: the mean of F' r / theta over trials need not equal eq (7) on the mean F')
    beyond_rounding = set()
    for k_cmd, rows in TABLE_II.items():
        for push, force, k_quoted, k_sd in rows:
            diff = abs(eq7_stiffness(force, push, 0.019) - k_quoted)
            bound = 0.019 / math.radians(push) * 0.005 + 0.0005
            assert diff <= bound + k_sd
            if diff > bound:
                beyond_rounding.add((k_cmd, push))
    assert beyond_rounding == {(0.2, 5.0), (0.3, 5.0), (0.3, 15.0)}


def test_reproduce_verdicts() -> None:
    by_name = {c.name: c for c in all_checks()}
    assert not by_name["worked example -30 deg, 0.2 Nm/rad [paper-table1]"].holds
    assert by_name["worked example -30 deg, 0.2 Nm/rad [paper]"].holds
    assert not by_name["P2/P1 at the worked example (independent of A)"].holds
    heads = [c for n, c in by_name.items() if n.startswith("headline")]
    assert [c.holds for c in heads] == [False, True]
    assert not by_name["K = 0 at +-90 deg [paper]"].holds
    assert all(c.holds for n, c in by_name.items() if n.startswith("Table II"))
