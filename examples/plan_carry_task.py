"""Plan the carry-then-compliant task of examples/data/plan_carry_waypoints.csv.

Usage: ``python examples/plan_carry_task.py [OUT_DIR]`` (default ./out). Plans with each
objective, replays the track plan open-loop through the simulated plant, and writes the
trajectories (CSV), the figures (PNG) and a summary (JSON) into OUT_DIR.
"""

from __future__ import annotations

import json
import math
import sys
from pathlib import Path

import numpy as np

from hea_opt.model.params import PRESETS
from hea_opt.planner import PlanConfig, plan, read_waypoints
from hea_opt.plotting.planner import plot_plan
from hea_opt.sim import Plant, PlantConfig

HERE = Path(__file__).resolve().parent


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    params = PRESETS["paper"]
    wp = read_waypoints(HERE / "data" / "plan_carry_waypoints.csv")
    summary = {}
    for objective in ("track", "energy", "time"):
        r = plan(params, wp, PlanConfig(objective=objective))
        r.trajectory.to_csv(out / f"plan_{objective}.csv")
        plot_plan(r).savefig(out / f"plan_{objective}.png", dpi=110)
        summary[objective] = r.summary()
        print(
            f"{objective:>6}: arrival {r.arrival:.2f} s, peak {r.peak_pressure / 1e3:.0f} kPa, "
            f"{r.pressure_time_integral / 1e3:.0f} kPa s, {r.solve_time:.2f} s"
        )
    # open-loop replay of the track plan through the plant (default regulators), each
    # command held for the plan's dt as a feedforward controller at 100 Hz does
    tr = plan(params, wp, PlanConfig(objective="track")).trajectory
    if tr.p1 is None or tr.p2 is None:
        raise RuntimeError("plan without pressures")
    plant = Plant(params, PlantConfig(), seed=0)
    plant.reset(theta=None, p1=float(tr.p1[0]), p2=float(tr.p2[0]))
    err = []
    dt_plan = float(tr.t[1] - tr.t[0])
    for i in range(int(round(tr.duration / plant.dt))):
        j = min(int(i * plant.dt / dt_plan + 1e-9), tr.t.size - 1)
        plant.step(float(tr.p1[j]), float(tr.p2[j]))  # each command held for dt
        err.append(plant.theta - float(np.interp(plant.t + tr.t[0], tr.t, tr.angle)))
    rms = math.degrees(float(np.sqrt(np.mean(np.square(err)))))
    summary["open_loop_rms_deg"] = rms  # type: ignore[assignment]
    print(f"open-loop replay through the plant: {rms:.3f} deg RMS")
    (out / "plan_summary.json").write_text(json.dumps(summary, indent=2))


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out"))
