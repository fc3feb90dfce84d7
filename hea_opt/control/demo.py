"""MPC against feedforward on the simulated joint (hysteresis, 10 % model error)."""

from __future__ import annotations

from pathlib import Path


def demo_part(out: Path) -> None:
    """A short run (hysteresis on, 10 % model error, 30 ms dead time, 80 ms lag) of
    feedforward and the LTV-MPC on a planner trajectory; prints both RMS errors and
    writes ``control_mpc_vs_feedforward.png``."""
    from hea_opt.control.scenario import reference, run_one
    from hea_opt.fileio import save_figure
    from hea_opt.model.params import get_preset
    from hea_opt.plotting.mpc import plot_mpc_comparison

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    params = get_preset("paper")
    ref = reference(params, quick=True)
    runs = {}
    for name in ("feedforward", "ltv"):
        m, res = run_one(name, params, ref)
        runs["MPC (LTV)" if name == "ltv" else "feedforward"] = res
        print(
            f"    {name:<11}: angle RMS {m['angle_rms_deg']:.3f} deg "
            f"(steady {m['angle_rms_steady_deg']:.3f}), stiffness RMS "
            f"{m['stiffness_rms']:.4f} N m/rad, step median {m['step_ms_median']:.3f} ms, "
            f"{m['pressure_violations']} pressures out of bounds"
        )
    fig = plot_mpc_comparison(
        runs, params.p_min, params.p_max, title="MPC vs feedforward: hysteresis, 10 % model error"
    )
    path = out / "control_mpc_vs_feedforward.png"
    save_figure(fig, path, dpi=110)
    print(f"    wrote {path}")
