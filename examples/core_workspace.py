"""Workspace of the paper's joint: pressures for a target, the feasible envelope, and figures.

Run: ``python examples/core_workspace.py [OUTDIR]`` (default ./out). Headless.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from hea_opt.model import PRESETS
from hea_opt.model.envelope import envelope, workspace_map
from hea_opt.model.solve import solve_pressures
from hea_opt.plotting.model import plot_envelope, plot_pressure_map


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    params = PRESETS["paper"]

    # 1. one target: -30 deg at 0.2 Nm/rad (the paper's worked example)
    sol = solve_pressures(params, math.radians(-30.0), 0.2)
    print(f"-30 deg, 0.2 Nm/rad -> P1 = {sol.p1 / 1e3:.1f} kPa, P2 = {sol.p2 / 1e3:.1f} kPa")

    # 2. an infeasible one: too stiff for that angle; the nearest feasible point comes back
    sol = solve_pressures(params, math.radians(-30.0), 0.9)
    n = sol.nearest
    print(
        f"-30 deg, 0.9 Nm/rad -> {sol.status.value}; nearest "
        f"{math.degrees(n.angle):.1f} deg, {n.stiffness:.3f} Nm/rad"
    )

    # 3. the envelope under a load torque of 0.1 N m, and the pressure map
    th = np.radians(np.linspace(-90, 90, 181))
    env = envelope(params, th, torque=0.1)
    ws = workspace_map(params, th, np.linspace(0.0, 0.8, 161), torque=0.1)
    print(
        f"envelope with 0.1 N m load: {int(env.feasible.sum())}/181 angles feasible, "
        f"k_max at 0 deg = {env.k_max[90]:.3f} Nm/rad"
    )
    np.savetxt(
        out / "envelope_tau_0.1.csv",
        np.c_[np.degrees(env.angle), env.k_min, env.k_max],
        delimiter=",",
        header="angle_deg,k_min,k_max",
        comments="",
    )
    plot_envelope(env, ws).savefig(out / "envelope_tau_0.1.png", dpi=120)
    plot_pressure_map(params).savefig(out / "fig6_pressures.png", dpi=120)
    print(f"wrote {out}/envelope_tau_0.1.csv, envelope_tau_0.1.png, fig6_pressures.png")


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out"))
