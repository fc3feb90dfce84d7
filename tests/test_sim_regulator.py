"""Regulator channels against the closed-form dead time + first-order lag, and their limits."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hea_opt.model.params import PRESETS
from hea_opt.sim import Plant, PlantConfig, RegulatorConfig
from hea_opt.sim.regulator import RegulatorChannel
from tests.tolerances import TOL

DT = 1e-3


def _response(cfg: RegulatorConfig, cmd: float, n: int, p0: float = 0.0) -> np.ndarray:
    ch = RegulatorChannel(cfg, DT)
    ch.reset(p0)
    return np.array([ch.step(cmd) for _ in range(n)])


@pytest.mark.parametrize(("dead_time", "tau"), [(0.03, 0.08), (0.045, 0.04), (0.0, 0.13)])
def test_step_response_matches_dead_time_and_time_constant(dead_time: float, tau: float) -> None:
    P = 200e3
    out = _response(RegulatorConfig.ideal(dead_time, tau), P, 800)
    t = DT * np.arange(1, 801)  # output after each step
    expected = np.where(t > dead_time + 1e-12, P * (1 - np.exp(-(t - dead_time) / tau)), 0.0)
    np.testing.assert_allclose(out, expected, rtol=TOL["sim_regulator_rel"], atol=1e-6)


def test_plant_channels_follow_the_same_closed_form() -> None:
    cfg = PlantConfig().with_regulator(
        dead_time=0.03, tau=0.08, deadband=0.0, fill_rate=math.inf, exhaust_rate=math.inf
    )
    plant = Plant(PRESETS["paper"], cfg)
    plant.reset(None, 100e3, 100e3)
    p1, p2 = [], []
    for _ in range(300):
        plant.step(250e3, 20e3)
        p1.append(plant.p1)
        p2.append(plant.p2)
    t = DT * np.arange(1, 301)
    g = np.where(t > 0.03 + 1e-12, 1 - np.exp(-(t - 0.03) / 0.08), 0.0)
    np.testing.assert_allclose(p1, 100e3 + 150e3 * g, rtol=TOL["sim_regulator_rel"])
    np.testing.assert_allclose(p2, 100e3 - 80e3 * g, rtol=TOL["sim_regulator_rel"])


def test_time_constant_rises_with_pressure() -> None:
    # dp/dt = (P - p) / (tau0 + a p)  =>  t(p) = -(tau0 + a P) ln(1 - p/P) - a p  (from p = 0)
    tau0, a, P = 0.04, 3e-7, 300e3
    cfg = RegulatorConfig(
        dead_time=0.0,
        tau=tau0,
        tau_per_pa=a,
        deadband=0.0,
        fill_rate=math.inf,
        exhaust_rate=math.inf,
    )
    out = _response(cfg, P, 2000)
    for frac in (0.3, 0.632, 0.9):
        t_exact = -(tau0 + a * P) * math.log(1 - frac) - a * frac * P
        t_sim = DT * (int(np.argmax(out >= frac * P)) + 1)
        assert t_sim == pytest.approx(t_exact, abs=TOL["sim_lag_time_steps"] * DT)
    # and it is slower than the constant-lag channel at tau0
    fast = _response(RegulatorConfig.ideal(0.0, tau0), P, 2000)
    assert np.argmax(out >= 0.632 * P) > np.argmax(fast >= 0.632 * P)


def test_fill_and_exhaust_rates_are_limited() -> None:
    cfg = RegulatorConfig(
        dead_time=0.0, tau=0.01, tau_per_pa=0.0, deadband=0.0, fill_rate=1e6, exhaust_rate=2e6
    )
    up = _response(cfg, 300e3, 500)
    assert np.max(np.diff(np.r_[0.0, up])) == pytest.approx(1e6 * DT, rel=1e-12)
    assert up[99] == pytest.approx(100e3, rel=1e-12)  # 0.1 s at 1 MPa/s
    down = _response(cfg, 0.0, 500, p0=300e3)
    assert np.min(np.diff(np.r_[300e3, down])) == pytest.approx(-2e6 * DT, rel=1e-12)


def test_deadband_ignores_small_changes_and_follows_large_ones_to_the_end() -> None:
    """F4: a dead-band on the setpoint, not a bias: a change within it is ignored, a larger
    step is followed exactly as the first-order closed form, all the way to the command."""
    db, tau = 5e3, 0.04
    cfg = RegulatorConfig(
        dead_time=0.0,
        tau=tau,
        tau_per_pa=0.0,
        deadband=db,
        fill_rate=math.inf,
        exhaust_rate=math.inf,
    )
    held = _response(cfg, 104e3, 300, p0=100e3)
    assert np.all(held == 100e3)
    moved = _response(cfg, 150e3, 2000, p0=100e3)
    t = DT * np.arange(1, 2001)
    np.testing.assert_allclose(
        moved, 150e3 - 50e3 * np.exp(-t / tau), rtol=TOL["sim_regulator_rel"]
    )


def test_deadband_return_moves_larger_than_the_band_happen() -> None:
    """Before: after a step the output rested one band short and a return move smaller
    than the band was never made. Now: up 50 kPa (accepted, reached), back down by 8 kPa
    (> 5 kPa band: accepted, reached), then 3 kPa more (within the band: ignored)."""
    ch = RegulatorChannel(
        RegulatorConfig(dead_time=0.0, tau=0.04, tau_per_pa=0.0, deadband=5e3), DT
    )
    ch.reset(100e3)
    for cmd, expect in ((150e3, 150e3), (142e3, 142e3), (139e3, 142e3)):
        for _ in range(2000):
            ch.step(cmd)
        assert ch.setpoint == expect
        assert ch.p == pytest.approx(expect, rel=TOL["sim_regulator_rel"])


def test_commands_are_clamped_to_the_hardware_range() -> None:
    cfg = RegulatorConfig.ideal(0.0, 0.01)
    assert _response(cfg, 5e6, 2000)[-1] == pytest.approx(0.9e6)
    assert np.min(_response(cfg, -1e5, 2000, p0=1e5)) >= 0.0
    assert _response(cfg, -1e5, 2000, p0=1e5)[-1] == pytest.approx(0.0, abs=1e-6)


def test_dead_time_is_whole_steps() -> None:
    ch = RegulatorChannel(RegulatorConfig(dead_time=0.0304), DT)
    assert ch.delay_steps == 30
