"""Planner figures (issue 4): a 5 s plan at 10 ms, and the energy objective's saving.

``plan_500_s``: wall time of one :func:`hea_opt.planner.plan` call on a 5 s task at
10 ms (500 intervals), cold (the NLP is built and solved; nothing cached), the worst of
the repetitions. ``plan_500_warm_s``: the same with the compiled NLP cached (median).
``plan_energy_saving_pct``: 100 (1 - PTI_energy / PTI_track) on the same waypoints and
tolerances, PTI = integral of p1 + p2 of the commands (each held for dt).
``plan_open_loop_rms_deg``: the track plan's commands fed open-loop to the default plant
(each held for dt), RMS angle error against the plan.
"""

from __future__ import annotations

import math
import statistics
import time

import numpy as np

from hea_opt.model.params import PRESETS
from hea_opt.planner import PlanConfig, Waypoints, plan
from hea_opt.planner import ocp as ocp_mod
from hea_opt.sim import Plant, PlantConfig

# the carry-then-compliant task of examples/data/plan_carry_waypoints.csv
TASK = Waypoints.from_degrees(
    [0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
    [0.0, 40.0, 40.0, -30.0, -30.0, 0.0],
    [0.3, 0.3, 0.3, 0.12, 0.12, 0.25],
)


def _pti(p1: np.ndarray, p2: np.ndarray, t: np.ndarray) -> float:
    return float(np.sum((p1[:-1] + p2[:-1]) * np.diff(t)))


def _open_loop_rms_deg(traj) -> float:  # type: ignore[no-untyped-def]
    plant = Plant(PRESETS["paper"], PlantConfig(), seed=0)
    plant.reset(theta=None, p1=float(traj.p1[0]), p2=float(traj.p2[0]))
    n = int(round(traj.duration / plant.dt))
    err = np.empty(n)
    dt_plan = float(traj.t[1] - traj.t[0])
    for i in range(n):
        j = min(int(math.floor(i * plant.dt / dt_plan + 1e-9)), traj.t.size - 1)
        plant.step(float(traj.p1[j]), float(traj.p2[j]))  # each command held for dt
        err[i] = plant.theta - np.interp(plant.t + traj.t[0], traj.t, traj.angle)
    return math.degrees(float(np.sqrt(np.mean(err**2))))


def run(quick: bool = False) -> dict[str, float | None]:
    params = PRESETS["paper"]
    reps = 1 if quick else 3
    cold: list[float] = []
    for _ in range(reps):
        ocp_mod._CACHE.clear()
        t0 = time.perf_counter()
        track = plan(params, TASK, PlanConfig(objective="track"))
        cold.append(time.perf_counter() - t0)
    warm: list[float] = []
    for _ in range(reps):
        t0 = time.perf_counter()
        plan(params, TASK, PlanConfig(objective="track"))
        warm.append(time.perf_counter() - t0)
    energy = plan(params, TASK, PlanConfig(objective="energy"))
    tt, te = track.trajectory, energy.trajectory
    if tt.p1 is None or tt.p2 is None or te.p1 is None or te.p2 is None:
        raise RuntimeError("a plan without pressures")
    saving = 100.0 * (1.0 - _pti(te.p1, te.p2, te.t) / _pti(tt.p1, tt.p2, tt.t))
    return {
        "plan_500_s": max(cold),
        "plan_500_warm_s": statistics.median(warm),
        "plan_energy_saving_pct": saving,
        "plan_open_loop_rms_deg": _open_loop_rms_deg(tt),
    }


if __name__ == "__main__":
    print(run(quick=False))
