"""Planner: a carry-then-compliant task planned for tracking and for low energy."""

from __future__ import annotations

from pathlib import Path

from hea_opt.fileio import save_figure
from hea_opt.model.params import PRESETS
from hea_opt.planner.config import PlanConfig
from hea_opt.planner.core import plan
from hea_opt.planner.waypoints import Corridor, Waypoints

#: stiff while carrying out to 40 deg, compliant (<= 0.15 Nm/rad) near a person at -30 deg
DEMO_TASK = Waypoints.from_degrees(
    [0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
    [0.0, 40.0, 40.0, -30.0, -30.0, 0.0],
    [0.3, 0.3, 0.3, 0.12, 0.12, 0.25],
)
DEMO_CORRIDOR = Corridor("k_max", 3.0, 4.0, 0.15)


def demo_part(out: Path) -> None:
    """Plan the demo task (track and energy), print a line each, write CSVs and figures."""
    from hea_opt.plotting.planner import plot_plan

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = PRESETS["paper"]
    results = {}
    for objective in ("track", "energy"):
        cfg = PlanConfig(objective=objective, corridors=(DEMO_CORRIDOR,))
        r = plan(params, DEMO_TASK, cfg)
        results[objective] = r
        csv_path = out / f"plan_{objective}.csv"
        r.trajectory.to_csv(csv_path)
        png = out / f"plan_{objective}.png"
        save_figure(plot_plan(r), png, dpi=110)
        s = r.summary()
        print(
            f"    {objective:>6}: {'feasible' if r.feasible else 'moved/missed'}, peak "
            f"{s['peak_pressure_kpa']:.0f} kPa, peak slew {s['peak_slew_kpa_per_s']:.0f} kPa/s, "
            f"{s['pressure_time_integral_kpa_s']:.0f} kPa s, solved in {s['solve_s']:.2f} s "
            f"-> {csv_path.name}, {png.name}"
        )
    saving = 100.0 * (
        1.0 - results["energy"].pressure_time_integral / results["track"].pressure_time_integral
    )
    print(f"    energy objective saves {saving:.1f} % of the pressure-time integral")
