"""Track a planned angle-stiffness trajectory with the LTV-MPC and the NMPC on the simulated joint.

The plant has hysteresis on and 10 % error in k and a*A against the controllers' model,
30 ms regulator dead time and an 80 ms lag. Writes ``mpc_tracking.png`` and
``mpc_tracking.json`` (the acceptance figures of each controller) into the output folder.

Usage: ``python examples/mpc_tracking.py [OUT_DIR]``
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from hea_opt.control.scenario import reference, run_one
from hea_opt.model.params import get_preset
from hea_opt.plotting.mpc import plot_mpc_comparison


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    params = get_preset("paper")
    ref = reference(params, quick=True)
    figures, runs = {}, {}
    for name in ("feedforward", "ltv", "nmpc"):
        figures[name], runs[name] = run_one(name, params, ref)
        m = figures[name]
        print(
            f"{name:<11} angle RMS {m['angle_rms_deg']:.3f} deg, stiffness RMS "
            f"{m['stiffness_rms']:.4f} N m/rad, step median {m['step_ms_median']:.3f} ms"
        )
    (out / "mpc_tracking.json").write_text(json.dumps(figures, indent=2))
    fig = plot_mpc_comparison(runs, params.p_min, params.p_max)
    fig.savefig(out / "mpc_tracking.png", dpi=110)
    print(f"wrote {out / 'mpc_tracking.png'} and {out / 'mpc_tracking.json'}")


if __name__ == "__main__":
    main(Path(sys.argv[1] if len(sys.argv) > 1 else "out"))
