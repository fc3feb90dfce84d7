"""Hysteresis: the play loop closes and has its set width; the plant's static angle shows it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hea_opt.model.params import PRESETS
from hea_opt.sim import HysteresisConfig, Plant, PlantConfig
from hea_opt.sim.hysteresis import PrandtlIshlinskii
from tests.tolerances import TOL

P = PRESETS["paper"]


def _triangle(lo: float, hi: float, n_half: int, cycles: int) -> np.ndarray:
    up = np.linspace(lo, hi, n_half, endpoint=False)
    down = np.linspace(hi, lo, n_half, endpoint=False)
    return np.tile(np.r_[up, down], cycles)


def _loop(cfg: HysteresisConfig, x: np.ndarray) -> np.ndarray:
    h = PrandtlIshlinskii(cfg)
    h.reset(float(x[0]))
    return np.array([h(float(v)) for v in x])


@pytest.mark.parametrize(("n_ops", "weight"), [(1, 1.0), (10, 0.1), (4, 0.5)])
def test_loop_closes_and_has_the_set_width(n_ops: int, weight: float) -> None:
    R = 30e3
    cfg = HysteresisConfig(enabled=True, max_threshold=R, n_operators=n_ops, weight=weight)
    n = 400
    x = _triangle(0.0, 200e3, n, 3)
    y = _loop(cfg, x)
    period = 2 * n
    # closes: after the first cycle every cycle repeats exactly
    np.testing.assert_allclose(y[period : 2 * period], y[2 * period :], rtol=0, atol=1e-9)
    # width at mid-input, falling minus rising branch, in cycle 2
    mid = 100e3
    rising = y[period : period + n]
    falling = y[period + n : 2 * period]
    xr, xf = x[period : period + n], x[period + n : 2 * period]
    width = np.interp(mid, xf[::-1], falling[::-1]) - np.interp(mid, xr, rising)
    # closed form: 2 * weight * mean(r_k), r_k = R k / n
    expected = 2 * weight * R * (n_ops + 1) / (2 * n_ops)
    assert width == pytest.approx(expected, rel=1e-9)
    assert cfg.loop_width == pytest.approx(expected, rel=1e-12)


def test_single_play_is_backlash_of_half_width_r() -> None:
    cfg = HysteresisConfig(enabled=True, max_threshold=10e3, n_operators=1, weight=1.0)
    h = PrandtlIshlinskii(cfg)
    h.reset(50e3)
    assert h(58e3) == 50e3  # inside the play
    assert h(70e3) == 60e3  # dragged: x - r
    assert h(65e3) == 60e3  # reversal inside the play
    assert h(40e3) == 50e3  # dragged down: x + r


def test_disabled_is_identity() -> None:
    h = PrandtlIshlinskii(HysteresisConfig())
    h.reset(0.0)
    assert [h(v) for v in (1.0, 5e4, 2e3)] == [1.0, 5e4, 2e3]


def test_plant_static_angle_depends_on_the_approach_direction() -> None:
    """Rising vs falling to the same p1: th* differs by k1 c1 width / ((k1 + k2) r) (eq (2))."""
    cfg = PlantConfig().with_hysteresis(True).with_regulator(deadband=0.0)
    cfg = cfg.with_sensor(pressure_noise_sd=0.0, force_noise_sd=0.0)
    hc = cfg.hysteresis
    p_mid, p2 = 150e3, 150e3
    swing = 2 * hc.max_threshold + 20e3  # beyond every play: on the major loop

    def settle_from(p_start: float) -> float:
        plant = Plant(P, cfg)
        plant.reset(None, p_start, p2)
        plant.advance(p_mid, p2, 4.0)
        return plant.theta

    th_rise = settle_from(p_mid - swing)
    th_fall = settle_from(p_mid + swing)
    expected = P.k1 * P.c1 * hc.loop_width / ((P.k1 + P.k2) * P.r)
    assert th_fall - th_rise == pytest.approx(expected, rel=TOL["sim_hyst_gap_rel"])
    assert math.degrees(expected) > 1.0  # a visible effect at the default width
