"""The driver contract: the same tests for SimDriver and UdpDriver (against the emulator
running in a thread on 127.0.0.1, port 0). Waits go through the driver's own clock:
simulated time for SimDriver, real time for UDP."""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from hea_opt.control.base import FeedforwardController
from hea_opt.errors import RigFault
from hea_opt.model.equilibrium import forward
from hea_opt.model.params import PRESETS
from hea_opt.rig.driver import Driver, DriverState, DriverStateError
from hea_opt.rig.log import read_run_log
from hea_opt.rig.loop import run_closed_loop
from hea_opt.rig.safety import SafetyConfig
from hea_opt.rig.sim_driver import SimDriver
from hea_opt.rig.udp_driver import UdpDriver
from hea_opt.sim import PlantConfig
from hea_opt.trajectory import Trajectory
from hea_opt.types import PressureCommand
from tests.tolerances import TOL

P = PRESETS["paper"]
CFG = PlantConfig().with_regulator(dead_time=0.0, tau=0.03)


@pytest.fixture(params=["sim", pytest.param("udp", marks=pytest.mark.network)])
def make(request: pytest.FixtureRequest) -> Iterator:  # type: ignore[type-arg]
    emulators = []

    def factory(policy: str = "hold") -> Driver:
        safety = SafetyConfig.from_params(P, safe_state=policy, ramp_rate=1e6)
        if request.param == "sim":
            return SimDriver(P, plant_config=CFG, safety=safety)
        from hea_opt.rig.emulator import Emulator

        emu = Emulator(P, CFG, port=0).start()
        emulators.append(emu)
        return UdpDriver("127.0.0.1", emu.port, P, safety=safety)

    yield factory
    for emu in emulators:
        emu.stop()


def hold_for(d: Driver, seconds: float, cmd: PressureCommand | None = None) -> None:
    clk = d.clock
    t = clk.now()
    end = t + seconds
    while clk.now() < end:
        t += 0.01
        clk.sleep_until(t)
        d.read()
        if cmd is not None:
            d.write(cmd)


def test_lifecycle_and_tracking(make) -> None:  # type: ignore[no-untyped-def]
    d = make("hold")
    assert d.state is DriverState.UNCONFIGURED
    d.configure()
    st = d.read()
    assert np.isfinite([st.angle, st.p1, st.p2]).all()
    assert abs(st.p1) < TOL["rig_pressure_track_pa"] and abs(st.p2) < TOL["rig_pressure_track_pa"]
    first = d.activate()
    assert d.state is DriverState.ACTIVE
    hold_for(d, 0.05)  # commanding the measured pressures: no jump
    st = d.read()
    tol = TOL["rig_pressure_track_pa"]
    assert abs(st.p1 - first.p1) < tol and abs(st.p2 - first.p2) < tol
    hold_for(d, 0.4, PressureCommand(60e3, 30e3))
    st = d.read()
    assert st.p1 == pytest.approx(60e3, abs=tol) and st.p2 == pytest.approx(30e3, abs=tol)
    # eq (2): the equilibrium moves the way k1 xP1 - k2 xP2 says
    assert np.sign(st.angle) == np.sign(forward(P, 60e3, 30e3)[0]) != 0
    d.safe_stop("vent")
    assert d.state is DriverState.INACTIVE
    hold_for(d, 0.4)
    st = d.read()
    assert abs(st.p1) < TOL["rig_vented_pa"] and abs(st.p2) < TOL["rig_vented_pa"]
    d.close()
    assert d.state is DriverState.CLOSED
    with pytest.raises(DriverStateError):
        d.read()


def test_exit_by_exception_leaves_safe_state(make) -> None:  # type: ignore[no-untyped-def]
    d = make("vent")
    with pytest.raises(RuntimeError, match="boom"), d:
        d.activate()
        hold_for(d, 0.3, PressureCommand(50e3, 50e3))
        raise RuntimeError("boom")
    assert d.state is DriverState.CLOSED
    if isinstance(d, SimDriver):
        assert d.command == (0.0, 0.0)  # the regulators are commanded to vent
        return
    d2 = UdpDriver(d.host, d.port, P)  # type: ignore[attr-defined]
    d2.configure()  # a new session looks: the rig vented
    hold_for(d2, 0.3)
    st = d2.read()
    d2.close()
    assert abs(st.p1) < TOL["rig_vented_pa"] and abs(st.p2) < TOL["rig_vented_pa"]


def test_estop_latches_until_reset(make) -> None:  # type: ignore[no-untyped-def]
    d = make("hold")
    with d:
        d.activate()
        d.estop()
        assert d.state is DriverState.FAULT
        with pytest.raises(RigFault) as info:
            d.write(PressureCommand(10e3, 10e3))
        assert info.value.code == 5
        d.reset()
        assert d.state is DriverState.INACTIVE
        d.activate()
        d.write(PressureCommand(10e3, 10e3))


def test_closed_loop_run_and_log(make, tmp_path) -> None:  # type: ignore[no-untyped-def]
    d = make("hold")
    t = np.linspace(0.0, 0.5, 6)
    ref = Trajectory(t, np.radians(np.linspace(0.0, 10.0, 6)), np.full(6, 0.3))
    log = tmp_path / "run.csv"
    with d:
        res = run_closed_loop(d, FeedforwardController(P), ref, rate_hz=100.0, log_path=log)
    assert res.outcome == "complete" and res.faults == 0
    assert res.cycles + res.skipped == 50
    rows = read_run_log(log)
    assert len(rows["t_s"]) == res.cycles
    assert np.allclose([float(x) for x in rows["p1_cmd_kpa"]], res.p1_cmd / 1e3, rtol=1e-8)
    assert set(rows["status"]) == {"optimal"}
    s = res.summary()
    for key in (
        "angle_rms_deg",
        "angle_max_deg",
        "stiffness_rms",
        "solve_ms_median",
        "solve_ms_p99",
        "overruns",
        "fallbacks",
        "faults",
    ):
        assert key in s
