"""The simulated joint: the paper's push test (Table II) and step test (Fig. 7) at 0.1 Nm/rad."""

from __future__ import annotations

from pathlib import Path

from hea_opt.fileio import save_figure
from hea_opt.sim.experiments import push_test, step_test


def demo_part(out: Path) -> None:
    """Run a short push test (Table II) and step test (Fig. 7), print a summary, write figures."""
    from hea_opt.plotting.sim import plot_push_test, plot_step_test

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    push = push_test(0.1, push_deg=(5.0, 10.0, 15.0), trials=2, seed=0)
    ks = ", ".join(f"{r.push_deg:g} deg: {r.stiffness_mean:.4f}" for r in push.rows)
    print(f"    push test at 0.1 Nm/rad, eq (7) on the load cells -> {ks} Nm/rad")
    angles = (-90.0, -60.0, -30.0, 30.0, 60.0, 90.0)
    off = step_test(0.1, angles, trials=1, hysteresis=False)
    on = step_test(0.1, angles, trials=1, hysteresis=True)
    print(
        f"    step test 0 -> angle -> 0: largest miss {off.max_miss_deg:.2f} deg without "
        f"hysteresis, {on.max_miss_deg:.2f} deg with it (paper's Fig. 7: about 5 deg at 90)"
    )
    for name, fig in (
        ("sim_push_test.png", plot_push_test([push])),
        ("sim_step_test.png", plot_step_test([off, on])),
    ):
        path = out / name
        save_figure(fig, path, dpi=120)
        print(f"    wrote {path}")
