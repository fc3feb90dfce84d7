"""The MPCs in closed loop with the simulated joint.

* offset-free: a constant unknown load torque is rejected to zero steady-state angle
  error (the feedforward misses by tau / K, the closed form of the spring law), and
  the offset state converges to the true load;
* the velocity estimate follows the plant's true velocity;
* every logged step of a run through the rig loop is inside the pressure bounds and
  the slew limit, checked from the CSV log itself;
* LTV-MPC and NMPC (full SQP) agree on a small-signal case;
* (slow) the issue's acceptance run: hysteresis on, 10 % error in k and a*A, 30 ms
  dead time, 80 ms lag, a planner trajectory through -60..60 deg and 0.1..0.4 Nm/rad.
"""

from __future__ import annotations

import csv
import math
from pathlib import Path

import numpy as np
import pytest
from tolerances import TOL

from hea_opt.control.base import FeedforwardController
from hea_opt.control.ltv import LtvMpc
from hea_opt.control.nmpc import Nmpc
from hea_opt.model.equilibrium import forward, inverse_pressures
from hea_opt.model.params import get_preset
from hea_opt.sim import Plant, PlantConfig
from hea_opt.trajectory import Trajectory
from hea_opt.types import JointState

P = get_preset("paper")
RATE = 100.0
DT = 1.0 / RATE
N = 50


def hold(angle_deg: float, k: float, duration: float) -> Trajectory:
    t = np.arange(0.0, duration + DT / 2, DT)
    return Trajectory(t, np.full(t.size, math.radians(angle_deg)), np.full(t.size, k))


def drive(ctrl, plant: Plant, ref: Trajectory, steps: int, n: int = N):  # type: ignore[no-untyped-def]
    log = []
    for _ in range(steps):
        s = plant.read()
        out = ctrl.step(s, ref.window(s.t, n, DT))
        log.append((s, out, plant.theta, plant.omega))
        plant.advance(out.p1, out.p2, DT)
    return log


@pytest.mark.parametrize("cls", [LtvMpc, Nmpc])
def test_constant_unknown_load_rejected_to_zero_steady_error(cls: type) -> None:
    tau, angle, k = 0.02, 20.0, 0.3
    ref = hold(angle, k, 4.0)
    cfg = PlantConfig()
    p_ff = inverse_pressures(P, math.radians(angle), k)

    def start() -> Plant:
        plant = Plant(P, config=cfg, seed=1, external_torque=lambda t: tau)
        plant.reset(theta=None, p1=float(p_ff[0]), p2=float(p_ff[1]))
        return plant

    # feedforward: the load moves the joint by -tau / K*(P) (paper's sign), the closed form
    log_ff = drive(FeedforwardController(P), start(), ref, 200)
    th_star, k_star = forward(P, *p_ff)
    miss = np.mean([e[2] for e in log_ff[-50:]]) - math.radians(angle)
    assert miss == pytest.approx(-tau / float(k_star), rel=0.05)
    assert abs(math.degrees(miss)) > 3.0

    ctrl = cls(P, rate_hz=RATE, horizon=N, jit=False)
    log = drive(ctrl, start(), ref, 300)
    # steady state: the mean encoder error over the last second
    err = np.mean([e[0].angle for e in log[-100:]]) - math.radians(angle)
    assert abs(math.degrees(err)) < TOL["mpc_offset_free_deg"]
    # and the stiffness (the model's, of the measured pressures) is the commanded one
    s = log[-1][0]
    assert float(forward(P, s.p1, s.p2)[1]) == pytest.approx(k, abs=0.005)
    # the offset state found the load (no other model error in this plant)
    assert ctrl.estimator.d[0] == pytest.approx(tau, abs=TOL["mpc_load_estimate_abs"])


def test_velocity_estimate_follows_true_velocity() -> None:
    t = np.arange(0.0, 3.0 + DT / 2, DT)
    ang = np.radians(30.0) * np.sin(2 * np.pi * t / 1.5)
    ref = Trajectory(t, ang, np.full(t.size, 0.25))
    ctrl = LtvMpc(P, rate_hz=RATE, horizon=N, jit=False)
    plant = Plant(P, config=PlantConfig(), seed=2)
    p1, p2 = inverse_pressures(P, 0.0, 0.25)
    plant.reset(theta=None, p1=float(p1), p2=float(p2))
    est, true = [], []
    for i in range(250):
        s = plant.read()
        ctrl.step(s, ref.window(s.t, N, DT))
        if i > 50:
            est.append(ctrl.estimator.x[1])
            true.append(plant.omega)
        out_p = ctrl._sent[-1]
        plant.advance(float(out_p[0]), float(out_p[1]), DT)
    est_a, true_a = np.array(est), np.array(true)
    rms_true = np.sqrt(np.mean(true_a**2))
    assert rms_true > 0.5  # the joint really moves (about 1.3 rad/s peak)
    assert np.sqrt(np.mean((est_a - true_a) ** 2)) < 0.1 * rms_true


def test_every_logged_step_is_within_limits(tmp_path: Path) -> None:
    """Through the rig loop, with a reference that pushes against the upper bound.

    Checked twice, independently: every command the controller returned against its
    own hard limits (bounds and slew), and every row of the CSV log (what the driver
    sent, after the rig's safety filter) against the bounds.
    """
    from hea_opt.control.qp import QpWeights
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.sim_driver import SimDriver

    p_max = 180e3
    w = QpWeights(p_min=10e3, p_max=p_max, slew=1.5e6, k_floor=0.0)
    t = np.arange(0.0, 2.0 + DT / 2, DT)
    ang = np.radians(60.0) * np.sin(2 * np.pi * t / 2.0)
    ref = Trajectory(t, ang, np.full(t.size, 0.12))  # needs about 250 kPa at +-60 deg
    need = np.max(np.vstack(inverse_pressures(P, ang, 0.12)))
    assert need > p_max
    ctrl = LtvMpc(P, rate_hz=RATE, horizon=N, jit=False, weights=w)
    outs = []

    class Recorder:
        def reset(self) -> None:
            ctrl.reset()

        def step(self, state, window):  # type: ignore[no-untyped-def]
            out = ctrl.step(state, window)
            outs.append(out)
            return out

    log_path = tmp_path / "run.csv"
    res = run_closed_loop(
        SimDriver(P, plant_config=PlantConfig(), seed=0),
        Recorder(),
        ref,
        rate_hz=RATE,
        log_path=log_path,
    )
    assert res.outcome == "complete"
    tol = TOL["mpc_limit_pa"]
    prev = None
    hit_bound = 0
    for i, o in enumerate(outs):
        u = np.array([o.p1, o.p2])
        assert np.all(np.isfinite(u)), i
        assert np.all(u >= w.p_min - tol) and np.all(u <= p_max + tol), (i, u)
        if prev is not None:
            assert np.all(np.abs(u - prev) <= w.slew * DT + tol), (i, u, prev)
        hit_bound += int(np.any(u >= p_max - 500.0))
        prev = u
    assert hit_bound > 10  # the bound was really active
    rows = list(csv.DictReader(log_path.open()))
    assert len(rows) == res.cycles == len(outs) > 150
    tol_kpa = 1e-3  # the log's rounding in kPa
    for i, r in enumerate(rows):
        u = np.array([float(r["p1_cmd_kpa"]), float(r["p2_cmd_kpa"])])
        assert np.all(np.isfinite(u)), i
        assert np.all(u >= P.p_min_kpa - tol_kpa) and np.all(u <= p_max / 1e3 + tol_kpa), (i, u)


def _small_signal_plans(a: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """LTV and NMPC (full SQP) plans for a step of a deg and 0.01 a N m/rad from an
    equilibrium, the state slightly off it; solved to tight tolerances."""
    from hea_opt.control.backends import OsqpBackend

    k = 0.3
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    ref = Trajectory(t, np.where(t > 0.1, math.radians(a), 0.0), np.where(t > 0.2, k + 0.01 * a, k))
    p1, p2 = (float(v) for v in inverse_pressures(P, 0.0, k))
    s = JointState(t=0.0, angle=math.radians(0.2 * a), p1=p1 + 500.0 * a, p2=p2 - 500.0 * a)

    def tight() -> OsqpBackend:
        return OsqpBackend(eps_abs=1e-8, eps_rel=1e-8, max_iter=100000)

    ltv = LtvMpc(P, rate_hz=RATE, horizon=N, jit=False, backend=tight(), deadline=60.0)
    nmpc = Nmpc(
        P,
        rate_hz=RATE,
        horizon=N,
        jit=False,
        backend=tight(),
        deadline=60.0,
        mode="sqp",
        sqp_max_iter=30,
        sqp_tol=1e-9,
    )
    out_a = ltv.step(s, ref.window(0.0, N, DT))
    out_b = nmpc.step(s, ref.window(0.0, N, DT))
    assert not out_a.fallback and not out_b.fallback
    assert nmpc.sqp_iterations > 1  # the NMPC really iterated on the nonlinear model
    plan_a, plan_b = ltv.diagnostics.plan, nmpc.diagnostics.plan
    assert plan_a is not None and plan_b is not None
    return plan_a, plan_b, np.array([[p1], [p2]])


def test_ltv_and_nmpc_agree_on_small_signal() -> None:
    """Near an equilibrium the NLP (NMPC, SQP to convergence) and the QP linearised along
    the reference (LTV) agree to first order: their difference is a small fraction of
    the plan's response and shrinks quadratically with the signal (about 4x per halving)."""
    a1, b1, eq = _small_signal_plans(1.0)
    a2, b2, _ = _small_signal_plans(0.5)
    response = np.abs(a1 - eq).max()
    assert response > 1e3  # the plans respond to the step (kPa scale)
    diff1 = np.abs(a1 - b1).max()
    diff2 = np.abs(a2 - b2).max()
    assert diff1 < TOL["mpc_small_signal_rel"] * response
    assert diff2 < diff1 / 3.0


@pytest.mark.slow
def test_acceptance_run() -> None:
    """The issue's numbers, on the benchmark's scenario (benchmarks/bench_mpc.py)."""
    from hea_opt.control.scenario import acceptance_run

    res = acceptance_run(controllers=("ltv", "nmpc"))
    ff = res["feedforward"]
    for name in ("ltv", "nmpc"):
        r = res[name]
        assert r["angle_rms_deg"] <= 0.5, (name, r)
        assert r["angle_rms_steady_deg"] <= 0.2, (name, r)
        assert ff["angle_rms_deg"] >= 3.0 * r["angle_rms_deg"], (name, r, ff)
        assert r["stiffness_rms"] <= 0.01, (name, r)
        assert r["pressure_violations"] == 0, (name, r)
        assert r["faults"] == 0
