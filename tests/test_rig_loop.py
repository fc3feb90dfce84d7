"""The control loop on a fake clock: absolute-time schedule, overruns, safe exits, the log."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hea_opt.control.base import ControlOutput, FeedforwardController
from hea_opt.errors import InvalidInputError, RigTimeout
from hea_opt.model.params import PRESETS
from hea_opt.rig.clock import FakeClock
from hea_opt.rig.log import COLUMNS, RunLogWriter, read_run_log
from hea_opt.rig.loop import RunResult, run_closed_loop
from hea_opt.rig.protocol import Mode
from hea_opt.rig.safety import SafetyConfig
from hea_opt.rig.sim_driver import SimDriver
from hea_opt.rig.testing import FakeTransport, IdealPlant
from hea_opt.rig.udp_driver import UdpDriver
from hea_opt.status import Status
from hea_opt.trajectory import Trajectory

P = PRESETS["paper"]
REF = Trajectory(np.array([0.0, 1.0]), np.radians([0.0, 20.0]), np.array([0.3, 0.3]))


class Scripted:
    """A controller that spends a scripted (fake) compute time and can fail on cue."""

    def __init__(
        self,
        clock: FakeClock,
        compute: dict[int, float] | None = None,
        raise_at: int | None = None,
        exc: BaseException | None = None,
        nan_at: int | None = None,
        fault_at: int | None = None,
    ) -> None:
        self.clock, self.compute = clock, compute or {}
        self.raise_at, self.exc, self.nan_at, self.fault_at = raise_at, exc, nan_at, fault_at
        self.k = 0
        self.resets = 0

    def reset(self) -> None:
        self.resets += 1

    def step(self, state, reference):  # type: ignore[no-untyped-def]
        k = self.k
        self.k += 1
        self.clock.advance(self.compute.get(k, 0.0))
        if k == self.raise_at:
            raise self.exc or RuntimeError("controller exploded")
        p = math.nan if k == self.nan_at else 50e3
        return ControlOutput(
            p,
            p,
            Status.OPTIMAL,
            stiffness_est=0.3,
            fault=(k == self.fault_at),
            fallback=(k == self.fault_at),
        )


def sim(policy: str = "vent") -> tuple[SimDriver, IdealPlant, FakeClock]:
    plant = IdealPlant(P)
    clock = FakeClock(10.0)
    d = SimDriver(
        P,
        plant=plant,
        clock=clock,
        safety=SafetyConfig.from_params(P, safe_state=policy, slew_rate=math.inf),
    )
    return d, plant, clock


def test_schedule_is_absolute_no_drift() -> None:
    d, plant, clock = sim("hold")
    ctl = Scripted(clock, compute={k: 0.003 for k in range(100)})
    res = run_closed_loop(d, ctl, REF, rate_hz=100.0, duration=0.5)
    # the first 50 waits are exactly t0 + k / 100 (compute time does not accumulate)
    t0 = 10.0
    assert clock.sleeps[:50] == pytest.approx([t0 + k / 100.0 for k in range(50)], abs=1e-12)
    assert res.cycles == 50 and res.overruns == 0 and res.skipped == 0
    assert np.all(res.jitter == 0.0)
    assert ctl.resets == 1


def test_overrun_counted_and_missed_slot_skipped() -> None:
    d, plant, clock = sim("hold")
    ctl = Scripted(clock, compute={5: 0.012, 20: 0.025})
    res = run_closed_loop(d, ctl, REF, rate_hz=100.0, duration=0.3)
    # cycle 5 ends 2 ms into slot 6: overrun, slot 6 runs late (2 ms jitter), nothing skipped;
    # cycle 20 ends at 0.225: overrun, slot 21 is missed and skipped, slot 22 runs 5 ms late
    assert res.overruns == 2 and res.skipped == 1
    assert res.cycles == 29
    t = np.round(res.t * 100).astype(int)
    assert 21 not in t and list(t[:22]) == list(range(21)) + [22]
    assert res.jitter[6] == pytest.approx(0.002) and res.jitter[21] == pytest.approx(0.005)
    s = res.summary()
    assert s["overruns"] == 2 and s["overrun_pct"] == pytest.approx(200 / 29)


@pytest.mark.parametrize("exc", [RuntimeError("controller exploded"), KeyboardInterrupt()])
def test_exception_puts_rig_safe_then_propagates_with_log_whole(
    exc: BaseException, tmp_path: Path
) -> None:
    d, plant, clock = sim("vent")
    log = tmp_path / "run.csv"
    with pytest.raises(type(exc)) as info:
        run_closed_loop(d, Scripted(clock, raise_at=10, exc=exc), REF, rate_hz=100.0, log_path=log)
    assert d.command == (0.0, 0.0)  # vented before the exception left the loop
    res: RunResult = info.value.run_result  # type: ignore[attr-defined]
    assert res.cycles == 10 and res.faults == 1
    assert res.outcome == ("interrupted" if isinstance(exc, KeyboardInterrupt) else "fault")
    text = log.read_text()
    assert text.endswith("\n")
    assert len(read_run_log(log)["t_s"]) == 10


def test_non_finite_controller_output_never_reaches_plant() -> None:
    d, plant, clock = sim("hold")
    with pytest.raises(InvalidInputError) as info:
        run_closed_loop(d, Scripted(clock, nan_at=3), REF, rate_hz=100.0)
    assert info.value.field == "p1_cmd"
    assert all(math.isfinite(a) and math.isfinite(b) for a, b in plant.commands)


def test_controller_fault_ends_run_safely() -> None:
    d, plant, clock = sim("vent")
    res = run_closed_loop(d, Scripted(clock, fault_at=7), REF, rate_hz=100.0)
    assert res.outcome == "controller-fault" and res.cycles == 8 and res.faults == 1
    assert res.fallbacks == 1 and d.command == (0.0, 0.0)


def test_rig_timeout_in_loop_is_exact_and_once(tmp_path: Path) -> None:
    clock = FakeClock(0.0)
    tr = FakeTransport(P, clock)
    d = UdpDriver(
        "127.0.0.1",
        9,
        P,
        clock=clock,
        transport=tr,
        safety=SafetyConfig.from_params(P, safe_state="vent", timeout=0.05),
    )

    class Cut(Scripted):
        def step(self, state, reference):  # type: ignore[no-untyped-def]
            if self.k == 19:
                tr.replying = False  # the cable is pulled after cycle 19's read
            return super().step(state, reference)

    log = tmp_path / "run.csv"
    with pytest.raises(RigTimeout) as info:
        run_closed_loop(d, Cut(clock), REF, rate_hz=100.0, log_path=log)
    assert "timeout" in str(info.value)
    # cycle 20 starts at 0.20; its read waits exactly the host timeout
    assert clock.now() == pytest.approx(0.20 + 0.05)
    vents = [c for c in tr.commands() if c.mode == Mode.VENT]
    assert len(vents) == 1 and d.fault_safe_states == 1
    assert len(read_run_log(log)["t_s"]) == 20


def test_same_seed_same_run() -> None:
    from hea_opt.sim import PlantConfig

    def once() -> RunResult:
        d = SimDriver(P, plant_config=PlantConfig(), seed=3)
        with d:
            return run_closed_loop(d, FeedforwardController(P), REF, rate_hz=50.0)

    a, b = once(), once()
    assert np.array_equal(a.angle, b.angle) and np.array_equal(a.p1, b.p1)


def test_summary_against_hand_numbers() -> None:
    n = 4
    res = RunResult(
        rate_hz=100.0,
        t=np.arange(n) / 100,
        angle_ref=np.zeros(n),
        angle=np.radians([1.0, -1.0, 1.0, -3.0]),
        stiffness_ref=np.full(n, 0.2),
        stiffness_est=np.array([0.3, 0.1, math.nan, 0.2]),
        p1_cmd=np.zeros(n),
        p2_cmd=np.zeros(n),
        p1=np.zeros(n),
        p2=np.zeros(n),
        solve_time=np.array([1e-3, 2e-3, 3e-3, 4e-3]),
        status=["optimal"] * n,
        jitter=np.zeros(n),
        overruns=1,
    )
    s = res.summary()
    assert s["angle_rms_deg"] == pytest.approx(math.sqrt((1 + 1 + 1 + 9) / 4))
    assert s["angle_max_deg"] == pytest.approx(3.0)
    assert s["stiffness_rms"] == pytest.approx(math.sqrt((0.01 + 0.01 + 0.0) / 3))
    assert s["solve_ms_median"] == pytest.approx(2.5)
    assert s["overruns"] == 1 and s["overrun_pct"] == pytest.approx(25.0)


def test_log_flush_policy_loses_at_most_100ms(tmp_path: Path) -> None:
    wall = {"t": 0.0}
    path = tmp_path / "log.csv"
    w = RunLogWriter(path, wall=lambda: wall["t"])
    row = [0.0] * (len(COLUMNS) - 1) + ["optimal"]
    on_disk_before = []
    for k in range(200):  # one row per 7 ms of wall time
        wall["t"] = k * 0.007
        w.write([k * 0.007, *row[1:]])
        # what another process (or a post-mortem) sees right now
        lines = path.read_text().splitlines()
        on_disk = len(lines) - 1
        on_disk_before.append(on_disk)
        # every row written more than 100 ms ago is on disk
        assert on_disk >= sum(1 for j in range(k + 1) if (k - j) * 0.007 > 0.1)
    w.close()
    assert len(path.read_text().splitlines()) == 201


def test_bad_arguments_refused_before_anything_moves() -> None:
    d, plant, clock = sim()
    for kw, field in (
        ({"rate_hz": 0.0}, "rate"),
        ({"rate_hz": math.nan}, "rate"),
        ({"rate_hz": 100.0, "horizon": 0}, "horizon"),
        ({"rate_hz": 100.0, "duration": -1.0}, "duration"),
    ):
        with pytest.raises(InvalidInputError) as info:
            run_closed_loop(d, Scripted(clock), REF, **kw)  # type: ignore[arg-type]
        assert info.value.field == field
    assert plant.commands == []


def test_plot_run_returns_a_figure() -> None:
    from matplotlib.figure import Figure

    from hea_opt.plotting.run import plot_run

    d, plant, clock = sim("hold")
    res = run_closed_loop(d, Scripted(clock), REF, rate_hz=50.0)
    fig = plot_run(res)
    assert isinstance(fig, Figure) and len(fig.axes) == 4
    # the pressure panel shows the bounds
    ys = {round(line.get_ydata()[0], 6) for line in fig.axes[2].get_lines()[4:]}
    assert ys == {P.p_min_kpa, P.p_max_kpa}
