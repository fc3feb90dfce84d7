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


@pytest.mark.network
def test_a_latch_left_by_an_earlier_session_is_reported_or_refused() -> None:
    import time

    from hea_opt.errors import RigFault
    from hea_opt.rig.emulator import Emulator
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.udp_driver import UdpDriver

    safety = SafetyConfig.from_params(PAPER, rig_watchdog_ms=20, safe_state="hold")
    with Emulator(PAPER, None, port=0) as emu:
        with UdpDriver("127.0.0.1", emu.port, PAPER, safety=safety) as first:
            first.activate()
            assert not first.stale_latch_cleared  # a fresh rig has nothing to clear
        time.sleep(0.1)  # the first session went quiet: the rig's watchdog latches
        refusing = UdpDriver("127.0.0.1", emu.port, PAPER, safety=safety)
        refusing.clear_stale_watchdog = False
        with refusing, pytest.raises(RigFault, match="watchdog"):
            refusing.activate()
        with UdpDriver("127.0.0.1", emu.port, PAPER, safety=safety) as second:
            second.activate()
            assert second.stale_latch_cleared


def test_run_passes_the_slew_limit_to_the_mpc(tmp_path) -> None:  # type: ignore[no-untyped-def]
    from hea_opt.cli.main import main
    from hea_opt.rig.log import read_run_log

    t = np.linspace(0.0, 2.0, 21)
    ref = Trajectory(t, np.radians(np.where(t < 0.5, 0.0, 40.0)), np.full(t.size, 0.2))
    ref_csv, log = tmp_path / "ref.csv", tmp_path / "run.csv"
    ref.to_csv(ref_csv)
    slew_kpa_s = 400.0
    code = main(
        [
            "run",
            "--reference",
            str(ref_csv),
            "--controller",
            "ltv",
            "--driver",
            "sim",
            "--slew-kpa-s",
            str(slew_kpa_s),
            "--log",
            str(log),
        ]
    )
    assert code == 0
    rows = read_run_log(log)
    for key in ("p1_cmd_kpa", "p2_cmd_kpa"):
        steps = np.abs(np.diff(np.asarray(rows[key], dtype=float)))
        assert steps.max() <= slew_kpa_s * 0.01 + 1e-6  # 100 Hz: 4 kPa per period
        assert steps.max() >= 0.9 * slew_kpa_s * 0.01  # the 40 deg step really is slew-bound
    # and no fallback was needed to keep it there
    assert set(rows["status"]) == {"optimal"}


def test_a_refusal_inside_the_run_is_a_fault_with_a_summary(tmp_path, capsys, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    import json

    import hea_opt.control.registry as registry
    from hea_opt.cli.main import main
    from hea_opt.control.base import ControlOutput
    from hea_opt.rig.log import read_run_log
    from hea_opt.status import Status

    class GoesNaN:
        """Good for 5 steps, then a NaN command (a broken controller)."""

        def __init__(self) -> None:
            self.k = 0

        def reset(self) -> None:
            self.k = 0

        def step(self, state, reference):  # type: ignore[no-untyped-def]
            self.k += 1
            p = 100e3 if self.k <= 5 else float("nan")
            return ControlOutput(p, p, Status.OPTIMAL)

    monkeypatch.setattr(registry, "make_controller", lambda *a, **k: GoesNaN())
    t = np.linspace(0.0, 1.0, 11)
    ref_csv, log = tmp_path / "ref.csv", tmp_path / "run.csv"
    Trajectory(t, np.zeros(t.size), np.full(t.size, 0.2)).to_csv(ref_csv)
    code = main(
        ["run", "--reference", str(ref_csv), "--driver", "sim", "--log", str(log), "--json"]
    )
    out, err = capsys.readouterr()
    assert code == 4
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "p1_cmd" in lines[0]
    summary = json.loads(out.strip().splitlines()[-1])
    assert summary["outcome"] == "fault" and summary["cycles"] == 5
    assert len(read_run_log(log)["t_s"]) == 5  # the log is whole
