"""The paper's experiments on the simulated joint: Table II (push test) and Fig. 7 (step test).

Usage: ``python examples/sim_paper_experiments.py [OUT_DIR]`` (default ``./out``).
Writes ``table2_push_test.png``, ``fig7_step_test.png``, ``table2.json`` and ``fig7.json``.
Also shows model mismatch: the planner uses the ``paper`` preset, the plant a rig whose
actuators elongate 5 % more per pascal (a A) and whose regulators have a 2 kPa dead-band.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hea_opt.model.params import PRESETS
from hea_opt.plotting.sim import plot_push_test, plot_step_test
from hea_opt.sim import PlantConfig, RegulatorConfig
from hea_opt.sim.experiments import push_test, step_test


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    planner = PRESETS["paper"]

    # Table II: 0.1, 0.2, 0.3 Nm/rad, pushes of 5, 10, 15 deg, 5 trials each
    pushes = [push_test(k, trials=5, seed=1) for k in (0.1, 0.2, 0.3)]
    for res in pushes:
        ks = "  ".join(f"{r.push_deg:g} deg: {r.stiffness_mean:.4f}" for r in res.rows)
        print(f"K_jd = {res.stiffness_cmd:g} Nm/rad -> K_j {ks}")
    plot_push_test(pushes).savefig(out / "table2_push_test.png", dpi=120)
    (out / "table2.json").write_text(json.dumps([r.to_dict() for r in pushes], indent=1))

    # Fig. 7: 0 -> angle -> 0 at 0.1 Nm/rad, without and with rubber hysteresis
    angles = (-90.0, -60.0, -30.0, 30.0, 60.0, 90.0)
    steps = [step_test(0.1, angles, trials=5, hysteresis=h, seed=2) for h in (False, True)]
    # and a mismatched rig: 5 % more elongation per pascal, a 2 kPa regulator dead-band
    rig = planner.with_(A1=planner.A1 * 1.05, A2=planner.A2 * 1.05)
    rig_cfg = PlantConfig(regulator=RegulatorConfig(deadband=2e3))
    steps.append(step_test(0.1, angles, trials=5, seed=3, plant_params=rig, config=rig_cfg))
    labels = ("ideal rubber", "rubber hysteresis", "mismatched rig (a A +5 %, 2 kPa dead-band)")
    for label, res in zip(labels, steps, strict=True):
        misses = ", ".join(
            f"{r.cmd_deg:+g}: {r.measured_deg_mean - r.cmd_deg:+.2f}" for r in res.rows
        )
        print(f"step test, {label}: miss [deg] {misses}")
    plot_step_test(steps, labels).savefig(out / "fig7_step_test.png", dpi=120)
    (out / "fig7.json").write_text(json.dumps([r.to_dict() for r in steps], indent=1))
    print(f"wrote figures and JSON to {out}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "out"))
