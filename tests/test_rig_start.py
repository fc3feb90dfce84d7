"""A simulated run starts settled at the reference's first feedforward pressures."""

from __future__ import annotations

import math

import numpy as np
import pytest

from hea_opt.cli.cmd_run import start_pressures
from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import forward, inverse_pressures
from hea_opt.model.params import PRESETS
from hea_opt.rig.sim_driver import SimDriver
from hea_opt.trajectory import Trajectory

PAPER = PRESETS["paper"]


def test_sim_driver_starts_at_the_equilibrium_of_its_initial_pressures() -> None:
    p0 = inverse_pressures(PAPER, math.radians(40.0), 0.2)
    drv = SimDriver(PAPER, initial_pressures=(float(p0[0]), float(p0[1])))
    drv.configure()
    try:
        state = drv.read()
        th, _ = forward(PAPER, p0[0], p0[1])
        assert float(th) == pytest.approx(math.radians(40.0), abs=1e-9)
        resolution = 2 * math.pi / (4 * 2000)  # the default encoder
        assert state.angle == pytest.approx(float(th), abs=resolution)
        assert drv.command == pytest.approx((float(p0[0]), float(p0[1])))
    finally:
        drv.close()


def test_initial_pressures_pass_the_final_gate() -> None:
    with pytest.raises(InvalidInputError, match="p1_cmd"):
        SimDriver(PAPER, initial_pressures=(float("nan"), 0.0))
    with pytest.raises(InvalidInputError, match="p2_cmd"):
        SimDriver(PAPER, initial_pressures=(0.0, 400e3))


def test_start_pressures_from_the_reference() -> None:
    t = np.array([0.0, 1.0])
    with_p = Trajectory(t, np.zeros(2), np.full(2, 0.2), np.array([1e5, 0.0]), np.array([2e5, 0.0]))
    assert start_pressures(PAPER, with_p) == (1e5, 2e5)
    bare = Trajectory(t, np.radians([-30.0, 0.0]), np.array([0.2, 0.2]))
    p1, p2 = start_pressures(PAPER, bare)
    assert p1 / 1e3 == pytest.approx(120.8, abs=0.05) and p2 / 1e3 == pytest.approx(189.3, abs=0.05)
    too_far = Trajectory(t, np.radians([90.0, 0.0]), np.array([0.0, 0.2]))  # needs 308 kPa
    assert max(start_pressures(PAPER, too_far)) == PAPER.p_max


def test_run_records_send_times_on_the_schedule_with_a_fake_clock() -> None:
    from hea_opt.control.base import FeedforwardController
    from hea_opt.rig.clock import FakeClock
    from hea_opt.rig.loop import run_closed_loop

    clock = FakeClock(0.0)
    drv = SimDriver(PAPER, clock=clock)
    ref = Trajectory(np.array([0.0, 1.0]), np.zeros(2), np.full(2, 0.2))
    with drv:
        res = run_closed_loop(
            drv, FeedforwardController(PAPER), ref, rate_hz=50.0, duration=0.2, clock=clock
        )
    assert res.t_sent is not None
    # simulated time does not move while the loop computes: filtered exactly on schedule
    np.testing.assert_allclose(res.t_sent - res.t_sent[0], np.arange(10) / 50.0, atol=1e-12)
