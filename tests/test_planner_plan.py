"""Planner behaviour against independent numbers: bounds, slew, waypoints, the plant.

Every check here recomputes what it asserts from the written commands (or the plant),
never from the planner's own report.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from hea_opt.errors import InvalidInputError, PlanningError
from hea_opt.model.equilibrium import forward, top_edge_closed_form
from hea_opt.model.params import PRESETS
from hea_opt.planner import Corridor, PlanConfig, PlanResult, Waypoints, plan
from hea_opt.sim import Plant, PlantConfig
from hea_opt.trajectory import Trajectory
from tests.tolerances import TOL

PARAMS = PRESETS["paper"]

# a small carry-then-compliant task: 1.5 s, 150 intervals
TASK = Waypoints.from_degrees(
    [0.0, 0.5, 1.0, 1.5],
    [0.0, 20.0, 20.0, -10.0],
    [0.3, 0.3, 0.15, 0.2],
)


@pytest.fixture(scope="module")
def plans() -> dict[str, PlanResult]:
    return {obj: plan(PARAMS, TASK, PlanConfig(objective=obj)) for obj in ("track", "energy")}


def replay(
    traj: Trajectory, config: PlantConfig | None = None, torque: float = 0.0, hold: str = "zoh"
):
    """Feed the commands open-loop to the plant at its 1 ms step.

    ``hold="zoh"`` holds each command for the plan's dt (a controller replaying the plan
    at its dt); ``"linear"`` interpolates between samples. Returns (t, theta, K*) at
    every plant step, the plant's own true state.
    """
    assert traj.p1 is not None and traj.p2 is not None
    dt_plan = float(traj.t[1] - traj.t[0])
    plant = Plant(
        PARAMS,
        config or PlantConfig(),
        seed=0,
        external_torque=(lambda t: torque) if torque else None,
    )
    plant.reset(theta=None, p1=float(traj.p1[0]), p2=float(traj.p2[0]))
    n = int(round(traj.duration / plant.dt))
    t = np.empty(n + 1)
    th = np.empty(n + 1)
    k = np.empty(n + 1)
    t[0], th[0], k[0] = 0.0, plant.theta, plant.stiffness
    for i in range(n):
        ti = traj.t[0] + i * plant.dt
        if hold == "zoh":
            j = min(int(math.floor(i * plant.dt / dt_plan + 1e-9)), traj.t.size - 1)
            plant.step(float(traj.p1[j]), float(traj.p2[j]))
        else:
            plant.step(float(np.interp(ti, traj.t, traj.p1)), float(np.interp(ti, traj.t, traj.p2)))
        t[i + 1], th[i + 1], k[i + 1] = plant.t, plant.theta, plant.stiffness
    return t + traj.t[0], th, k


@pytest.mark.parametrize("objective", ["track", "energy"])
def test_pressures_within_bounds_and_slew(plans: dict[str, PlanResult], objective: str) -> None:
    r = plans[objective]
    tr = r.trajectory
    assert tr.p1 is not None and tr.p2 is not None
    slew = 3000e3  # the default regulator's fill rate, the slower of fill / exhaust [Pa/s]
    dt = np.diff(tr.t)
    np.testing.assert_allclose(dt, 0.01, rtol=1e-9)
    for p in (tr.p1, tr.p2):
        assert np.all(np.isfinite(p))
        assert p.min() >= PARAMS.p_min and p.max() <= PARAMS.p_max
        assert np.all(np.abs(np.diff(p)) <= slew * dt)


def test_slew_option_is_honoured() -> None:
    r = plan(PARAMS, TASK, PlanConfig(slew_kpa_per_s=400.0))
    tr = r.trajectory
    assert tr.p1 is not None and tr.p2 is not None
    for p in (tr.p1, tr.p2):
        assert np.all(np.abs(np.diff(p)) <= 400e3 * np.diff(tr.t))


def test_written_csv_within_bounds_and_slew(plans: dict[str, PlanResult], tmp_path) -> None:
    path = tmp_path / "traj.csv"
    plans["track"].trajectory.to_csv(path)
    back = Trajectory.from_csv(path)
    assert back.p1 is not None and back.p2 is not None
    rel = TOL["plan_csv_rel"]
    for p in (back.p1, back.p2):
        assert p.min() >= PARAMS.p_min and p.max() <= PARAMS.p_max * (1 + rel)
        assert np.all(np.abs(np.diff(p)) <= 3000e3 * np.diff(back.t) * (1 + rel) + rel * 3e5)


@pytest.mark.parametrize("objective", ["track", "energy"])
def test_feasible_waypoints_are_met_by_the_plant(
    plans: dict[str, PlanResult], objective: str
) -> None:
    r = plans[objective]
    assert r.feasible and not r.moved and not r.missed
    t, th, k = replay(r.trajectory)
    cfg = r.config
    for i, ti in enumerate(TASK.t):
        j = int(np.argmin(np.abs(t - ti)))
        assert abs(math.degrees(th[j] - TASK.angle[i])) <= (
            cfg.angle_tol_deg + TOL["plan_plant_waypoint_deg"]
        ), i
        assert abs(k[j] - TASK.stiffness[i]) <= cfg.stiffness_tol + TOL["plan_plant_waypoint_k"], i


@pytest.mark.parametrize("objective", ["track", "energy"])
def test_open_loop_replay_reproduces_planned_angle(
    plans: dict[str, PlanResult], objective: str
) -> None:
    tr = plans[objective].trajectory
    t, th, _ = replay(tr)
    planned = np.interp(t, tr.t, tr.angle)
    rms = math.degrees(float(np.sqrt(np.mean((th - planned) ** 2))))
    assert rms <= TOL["plan_open_loop_rms_deg"]


def test_linear_hold_plan_replays_with_interpolation() -> None:
    r = plan(PARAMS, TASK, PlanConfig(hold="linear"))
    tr = r.trajectory
    t, th, _ = replay(tr, hold="linear")
    planned = np.interp(t, tr.t, tr.angle)
    rms = math.degrees(float(np.sqrt(np.mean((th - planned) ** 2))))
    assert rms <= TOL["plan_open_loop_rms_deg"]


def test_planned_stiffness_is_the_forward_map_of_the_regulator_pressures(
    plans: dict[str, PlanResult],
) -> None:
    r = plans["track"]
    _, k = forward(PARAMS, r.regulator_p1, r.regulator_p2)
    np.testing.assert_allclose(r.trajectory.stiffness, k, rtol=TOL["closed_form_rel"])


def test_energy_saves_pressure_time_integral(plans: dict[str, PlanResult]) -> None:
    def pti(tr: Trajectory) -> float:
        """Integral of p1 + p2 with each command held for its interval (the plan's hold)."""
        assert tr.p1 is not None and tr.p2 is not None
        return float(np.sum((tr.p1[:-1] + tr.p2[:-1]) * np.diff(tr.t)))

    e, t = pti(plans["energy"].trajectory), pti(plans["track"].trajectory)
    assert e < 0.95 * t
    # and the summaries report the same integral
    assert plans["track"].summary()["pressure_time_integral_kpa_s"] == pytest.approx(t / 1e3)


def _settle_time(traj: Trajectory, angle: float, tol: float) -> float:
    """First time after which the angle stays within ``tol`` of ``angle``."""
    out = np.abs(traj.angle - angle) > tol
    if not out.any():
        return float(traj.t[0])
    last = int(np.flatnonzero(out)[-1])
    return float(traj.t[min(last + 1, traj.t.size - 1)])


def test_time_objective_never_slower_than_track() -> None:
    wp = Waypoints.from_degrees([0.0, 0.6, 1.2], [0.0, 25.0, -15.0], [0.3, 0.2, 0.2])
    tr = plan(PARAMS, wp, PlanConfig(objective="track"))
    ti = plan(PARAMS, wp, PlanConfig(objective="time"))
    tol = math.radians(0.5)
    s_track = _settle_time(tr.trajectory, wp.angle[-1], tol)
    s_time = _settle_time(ti.trajectory, wp.angle[-1], tol)
    assert s_time <= s_track
    assert s_time < 0.9 * s_track  # a real gain on this easy task
    # the time plan respects the limits too
    for p in (ti.trajectory.p1, ti.trajectory.p2):
        assert p is not None
        assert p.min() >= PARAMS.p_min and p.max() <= PARAMS.p_max
        assert np.all(np.abs(np.diff(p)) <= 3000e3 * 0.01)
    # and the joint really gets there: the plant settles no later than the track plan's
    t, th, _ = replay(ti.trajectory)
    last_out = np.flatnonzero(np.abs(th - wp.angle[-1]) > tol + math.radians(0.2))
    assert t[last_out[-1] + 1] <= s_track


def test_infeasible_waypoint_is_moved_and_reported() -> None:
    # 0.9 Nm/rad at 0 deg is above the top edge 2 k x0 r^2 / x0 = 0.794 Nm/rad
    wp = Waypoints.from_degrees([0.0, 0.5, 1.0], [0.0, 0.0, 10.0], [0.3, 0.9, 0.2])
    r = plan(PARAMS, wp, PlanConfig())
    assert not r.feasible
    assert [m.index for m in r.moved] == [1]
    m = r.moved[0]
    top = float(top_edge_closed_form(PARAMS, 0.0))
    assert m.angle_to == 0.0
    assert m.stiffness_to == pytest.approx(top, abs=TOL["envelope_abs"])
    s = r.summary()
    assert s["feasible"] is False and s["moved"][0]["index"] == 1
    assert s["moved"][0]["to"]["stiffness"] == pytest.approx(top, abs=TOL["envelope_abs"])
    # the plan goes on, and is within the limits
    tr = r.trajectory
    assert tr.p1 is not None and tr.p1.min() >= PARAMS.p_min
    j = int(np.argmin(np.abs(tr.t - 0.5)))
    assert abs(tr.stiffness[j] - top) <= r.config.stiffness_tol * (1 + 1e-3)


def test_waypoint_outside_angle_limits_is_clipped() -> None:
    wp = Waypoints.from_degrees([0.0, 0.5, 1.0], [0.0, 30.0, 0.0], [0.3, 0.3, 0.3])
    r = plan(PARAMS, wp, PlanConfig(angle_limits_deg=(-20.0, 20.0)))
    assert [m.index for m in r.moved] == [1]
    assert math.degrees(r.moved[0].angle_to) == pytest.approx(20.0)
    assert np.degrees(r.trajectory.angle).max() <= 20.0 + 1e-6


def test_k_max_corridor_holds_in_the_plant() -> None:
    # the waypoints allow 0.3 all along; the corridor asks <= 0.2 over [0.4, 0.8] s
    wp = Waypoints.from_degrees([0.0, 0.6, 1.2], [0.0, 10.0, 0.0], [0.3, 0.3, 0.3])
    cfg = PlanConfig(corridors=(Corridor("k_max", 0.4, 0.8, 0.2),))
    r = plan(PARAMS, wp, cfg)
    assert [m.index for m in r.moved] == [1]  # waypoint 1 (0.3) is clipped into the corridor
    assert r.moved[0].stiffness_to == pytest.approx(0.2)
    tr = r.trajectory
    inside = (tr.t >= 0.4) & (tr.t <= 0.8)
    assert tr.stiffness[inside].max() <= 0.2 + 1e-6
    t, _, k = replay(tr)
    inside = (t >= 0.4) & (t <= 0.8)
    assert k[inside].max() <= 0.2 + TOL["plan_plant_waypoint_k"]


def test_time_objective_keeps_corridors_with_the_schedule() -> None:
    # compliant from waypoint 1 to the end; the time plan compresses the schedule and
    # must keep the corridor from (compressed) waypoint 1 through the hold
    wp = Waypoints.from_degrees([0.0, 0.6, 1.2], [0.0, 20.0, 20.0], [0.3, 0.15, 0.15])
    r = plan(
        PARAMS, wp, PlanConfig(objective="time", corridors=(Corridor("k_max", 0.6, 1.2, 0.15),))
    )
    assert r.feasible
    t1 = float(r.waypoints.t[1])
    assert t1 < 0.6  # compressed
    tr = r.trajectory
    assert tr.stiffness[tr.t >= t1 - 1e-9].max() <= 0.15 + 1e-6


def test_known_load_is_planned_for() -> None:
    tau = 0.05  # N m, paper's sign: pushes toward negative angles
    wp = Waypoints.from_degrees([0.0, 0.6, 1.2], [0.0, 20.0, 20.0], [0.3, 0.3, 0.3], [tau] * 3)
    r = plan(PARAMS, wp, PlanConfig())
    assert r.feasible
    t, th, _ = replay(r.trajectory, torque=tau)
    j = int(np.argmin(np.abs(t - 1.2)))
    assert abs(math.degrees(th[j]) - 20.0) <= 0.5 + TOL["plan_plant_waypoint_deg"]
    planned = np.interp(t, r.trajectory.t, r.trajectory.angle)
    assert (
        math.degrees(float(np.sqrt(np.mean((th - planned) ** 2)))) <= TOL["plan_open_loop_rms_deg"]
    )


def test_failed_solve_is_a_planning_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from hea_opt.planner import ocp as ocp_mod
    from hea_opt.planner.result import SolveReport

    class FakeSolver:
        calls = 0

        def __call__(self, **kw):  # type: ignore[no-untyped-def]
            FakeSolver.calls += 1
            return {"x": np.zeros(kw["lbx"].size)}

        def stats(self) -> dict:
            return {
                "success": False,
                "return_status": "Maximum_Iterations_Exceeded",
                "iter_count": 300,
            }

    real = ocp_mod.get_ocp

    def fake_get_ocp(*a, **kw):  # type: ignore[no-untyped-def]
        o = real(*a, **kw)
        monkeypatch.setattr(o, "solver", FakeSolver())
        return o

    monkeypatch.setattr("hea_opt.planner.core.get_ocp", fake_get_ocp)
    with pytest.raises(PlanningError) as info:
        plan(PARAMS, TASK, PlanConfig())
    assert isinstance(info.value.result, SolveReport)
    assert info.value.result.status.value == "max_iterations"
    assert FakeSolver.calls == 1
    ocp_mod._CACHE.clear()  # the patched solver must not leak into other tests


def test_solved_with_nan_is_a_planning_error(monkeypatch: pytest.MonkeyPatch) -> None:
    from hea_opt.planner import ocp as ocp_mod

    class NanSolver:
        def __call__(self, **kw):  # type: ignore[no-untyped-def]
            return {"x": np.full(kw["lbx"].size, np.nan)}

        def stats(self) -> dict:
            return {"success": True, "return_status": "Solve_Succeeded", "iter_count": 3}

    real = ocp_mod.get_ocp

    def fake_get_ocp(*a, **kw):  # type: ignore[no-untyped-def]
        o = real(*a, **kw)
        monkeypatch.setattr(o, "solver", NanSolver())
        return o

    monkeypatch.setattr("hea_opt.planner.core.get_ocp", fake_get_ocp)
    with pytest.raises(PlanningError) as info:
        plan(PARAMS, TASK, PlanConfig())
    assert info.value.result.status.value == "non_finite"
    ocp_mod._CACHE.clear()


def test_bad_input_refused_before_any_solve() -> None:
    with pytest.raises(InvalidInputError) as info:
        Waypoints.from_degrees([0.0, 1.0], [0.0, float("nan")], [0.3, 0.3])
    assert info.value.field == "waypoints.angle_deg" and info.value.index == 1
    with pytest.raises(InvalidInputError) as info:
        Waypoints.from_degrees([0.0, 1.0, 1.0], [0.0, 1.0, 2.0], [0.3, 0.3, 0.3])
    assert info.value.index == 2
    with pytest.raises(InvalidInputError):
        plan(PARAMS, Waypoints.from_degrees([0.0, 1.0], [0.0, 0.0], [0.3, -0.1]))
    with pytest.raises(InvalidInputError):
        plan(PARAMS, Waypoints.from_degrees([0.0, 0.005, 1.0], [0.0, 0.0, 0.0], [0.3] * 3))
    for kw in (
        {"dt": 0.0},
        {"objective": "fast"},
        {"slew_kpa_per_s": float("inf")},
        {"angle_limits_deg": (10.0, -10.0)},
        {"angle_tol_deg": float("nan")},
        {"hold": "cubic"},
        {"terminal_rest": 1},
    ):
        with pytest.raises(InvalidInputError):
            PlanConfig(**kw)  # type: ignore[arg-type]
