"""The paper's experiments on the plant: Table II (push test) and Fig. 7 (step test)."""

from __future__ import annotations

import math

import pytest

from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import PRESETS
from hea_opt.sim import PlantConfig
from hea_opt.sim.experiments import push_test, simulate, step_test
from tests.tolerances import TOL

P = PRESETS["paper"]

#: The paper's Table II: K_jd -> {push deg: (F' mean [N], K_j mean [Nm/rad])}
TABLE_II = {
    0.1: {5: (0.47, 0.103), 10: (0.92, 0.101), 15: (1.40, 0.102)},
    0.2: {5: (0.94, 0.201), 10: (1.85, 0.202), 15: (2.76, 0.200)},
    0.3: {5: (1.35, 0.296), 10: (2.79, 0.303), 15: (4.23, 0.306)},
}


@pytest.mark.parametrize("k_cmd", [0.1, 0.2, 0.3])
def test_push_test_stiffness_is_the_command(k_cmd: float) -> None:
    res = push_test(k_cmd, trials=2, seed=1)
    assert [r.push_deg for r in res.rows] == [5.0, 10.0, 15.0]
    for row in res.rows:
        # eq (7) on the simulated load cells gives K* = the command (issue: within 3 %)
        assert row.stiffness_mean == pytest.approx(k_cmd, rel=TOL["sim_push_rel"])
        # F' = K theta / r for the angle the arm reached
        f_expected = k_cmd * math.radians(row.angle_deg_mean) / P.r
        assert row.force_n_mean == pytest.approx(f_expected, rel=TOL["sim_push_rel"])
        # the probe brings the arm to the push angle (short by the contact compliance)
        assert row.angle_deg_mean == pytest.approx(row.push_deg, rel=TOL["sim_push_angle_rel"])
        assert row.stiffness_sd < 0.01 * k_cmd
    # and Table II's measured K_j, within 3 % (issue 3), on the row mean over the three push
    # angles: the paper's single entries scatter by their own measurement error (0.103 at
    # 5 deg is 3 % off its 0.1 command) and eq (7) here carries half an encoder count over
    # the push angle (0.45 % at 5 deg), so one entry cannot carry a 3 % comparison alone.
    paper_mean = sum(k for _, k in TABLE_II[k_cmd].values()) / len(TABLE_II[k_cmd])
    sim_mean = sum(r.stiffness_mean for r in res.rows) / len(res.rows)
    assert sim_mean == pytest.approx(paper_mean, rel=TOL["sim_push_rel"])


def test_push_test_measures_the_plants_stiffness_under_mismatch() -> None:
    """A stiffer plant (k 10 % up) than the planner thinks: the push test measures K*(plant)."""
    from hea_opt.model.equilibrium import forward

    plant_p = P.with_(k1=1.21e3, k2=1.21e3)
    res = push_test(0.2, push_deg=(10.0,), trials=1, params=P, plant_params=plant_p)
    _, k_true = forward(plant_p, res.p1, res.p2)
    assert res.rows[0].stiffness_mean == pytest.approx(float(k_true), rel=TOL["sim_push_rel"])
    assert abs(float(k_true) / 0.2 - 1) > 2 * TOL["sim_push_rel"]  # the mismatch is visible


def _pi_lag(delta: float, cfg: PlantConfig) -> float:
    """Closed-form lag of the PI operator after a monotone swing ``delta`` from relaxed [Pa]."""
    h = cfg.hysteresis
    n = h.n_operators
    return h.weight / n * sum(min(h.max_threshold * (k + 1) / n, delta) for k in range(n))


def _expected_miss_deg(angle_deg: float, k: float, cfg: PlantConfig, hyst: bool) -> float:
    """|measured - command| from eq (2). Each channel's step is far larger than the
    dead-band, so the regulator accepts it and follows it to the end (no dead-band offset);
    with hysteresis each elongation lags by the PI closed form of the full swing, both
    pulling toward 0."""
    a1, a2 = (float(x) for x in inverse_pressures(P, math.radians(angle_deg), k))
    z1, z2 = (float(x) for x in inverse_pressures(P, 0.0, k))
    db = cfg.regulator.deadband
    assert abs(a1 - z1) > db and abs(a2 - z2) > db
    lag = 0.0
    if hyst:
        lag += _pi_lag(abs(a1 - z1), cfg) + _pi_lag(abs(a2 - z2), cfg)
    return math.degrees(P.c1 * lag / (2 * P.r))


ANGLES = [-90.0, -60.0, -30.0, 30.0, 60.0, 90.0]


def test_step_test_without_hysteresis_misses_under_half_a_degree() -> None:
    res = step_test(0.1, ANGLES, trials=2, hysteresis=False)
    cfg = PlantConfig()
    res_deg = math.degrees(cfg.sensor.resolution)
    for row in res.rows:
        miss = abs(row.measured_deg_mean - row.cmd_deg)
        assert miss < TOL["sim_step_miss_deg"]
        expected = _expected_miss_deg(row.cmd_deg, 0.1, cfg, False)
        assert miss == pytest.approx(expected, abs=res_deg)
        assert abs(row.return_deg_mean) < TOL["sim_step_miss_deg"]


def test_step_test_with_hysteresis_misses_a_few_degrees_growing_with_angle() -> None:
    res = step_test(0.1, ANGLES, trials=2, hysteresis=True)
    cfg = PlantConfig().with_hysteresis(True)
    res_deg = math.degrees(cfg.sensor.resolution)
    by_angle = {row.cmd_deg: row for row in res.rows}
    misses = []
    for a in ANGLES:
        row = by_angle[a]
        miss = abs(row.measured_deg_mean - a)
        # the arm falls short (toward 0), by the closed form of the PI operator
        assert abs(row.measured_deg_mean) < abs(a)
        assert miss == pytest.approx(_expected_miss_deg(a, 0.1, cfg, True), abs=res_deg)
        misses.append(miss)
    # symmetric (P1(th) = P2(-th)) and growing with the angle, a few degrees at 90 as Fig. 7
    assert misses[:3][::-1] == pytest.approx(misses[3:], abs=res_deg)
    assert misses[3] < misses[4] < misses[5]
    lo, hi = TOL["sim_hyst_miss_90_deg"]
    assert lo <= misses[5] <= hi


def test_step_test_refuses_unreachable_angles_naming_the_index() -> None:
    with pytest.raises(InvalidInputError) as err:
        step_test(0.0001, [30.0, 90.0], trials=1)
    assert err.value.field == "angles"
    assert err.value.index == 1


def test_open_loop_simulation_settles_at_the_forward_map() -> None:
    from hea_opt.model.equilibrium import forward

    cfg = PlantConfig().with_regulator(deadband=0.0)
    res = simulate(P, 200e3, 100e3, 3.0, config=cfg)
    th, _ = forward(P, 200e3, 100e3)
    assert res.t[0] == 0.0 and res.t[-1] == pytest.approx(3.0)
    assert res.theta[-1] == pytest.approx(float(th), abs=TOL["sim_static_abs"])
    assert res.p1[-1] == pytest.approx(200e3, rel=TOL["sim_regulator_rel"])


@pytest.mark.parametrize("angle", [30.0, -60.0, 90.0])
def test_realistic_deadband_reaches_the_command_and_comes_back(angle: float) -> None:
    """F4: a 20 kPa dead-band (RegulatorConfig.realistic) must not stop every step 20 kPa
    short: the steps here are tens of kPa, larger than the band, so the valve accepts them
    and the arm lands on the command and returns to 0 (before: 30 deg measured 12.56 deg and
    never moved back)."""
    from hea_opt.sim import RegulatorConfig

    cfg = PlantConfig(regulator=RegulatorConfig.realistic())
    res_deg = math.degrees(cfg.sensor.resolution)
    res = step_test(0.1, [angle], trials=2, hysteresis=False, config=cfg)
    row = res.rows[0]
    assert row.measured_deg_mean == pytest.approx(angle, abs=res_deg)
    assert row.return_deg_mean == pytest.approx(0.0, abs=res_deg)


def test_simulate_refuses_a_duration_shorter_than_one_step() -> None:
    with pytest.raises(InvalidInputError) as err:
        simulate(P, 100e3, 100e3, 1e-5)
    assert err.value.field == "duration"
    assert simulate(P, 100e3, 100e3, 1e-3).t.size == 2
