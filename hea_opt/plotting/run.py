"""Figure of a closed-loop run: references vs responses, pressures with bounds, solve times."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from hea_opt.rig.loop import RunResult


def plot_run(result: RunResult, title: str | None = None) -> Figure:
    """Four stacked panels: angle [deg], stiffness [N m/rad], pressures [kPa], solve time [ms].

    Returns the Figure (never shows it); matplotlib is imported here, not at import time.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(8.0, 9.0), layout="constrained")
    axes: Any = fig.subplots(4, 1, sharex=True)
    t = result.t
    ax = axes[0]
    ax.plot(t, np.degrees(result.angle_ref), "k--", lw=1.2, label="reference")
    ax.plot(t, np.degrees(result.angle), color="C0", lw=1.0, label="measured")
    ax.set_ylabel("angle [deg]")
    ax.legend(loc="best", fontsize=8)
    ax = axes[1]
    ax.plot(t, result.stiffness_ref, "k--", lw=1.2, label="reference")
    ax.plot(t, result.stiffness_est, color="C1", lw=1.0, label="estimate K*(P)")
    ax.set_ylabel("stiffness [N m/rad]")
    ax.legend(loc="best", fontsize=8)
    ax = axes[2]
    ax.plot(t, result.p1_cmd / 1e3, color="C2", lw=1.0, label="p1 command")
    ax.plot(t, result.p1 / 1e3, color="C2", lw=0.8, alpha=0.5, label="p1 measured")
    ax.plot(t, result.p2_cmd / 1e3, color="C3", lw=1.0, label="p2 command")
    ax.plot(t, result.p2 / 1e3, color="C3", lw=0.8, alpha=0.5, label="p2 measured")
    for bound in (result.p_min, result.p_max):
        if np.isfinite(bound):
            ax.axhline(bound / 1e3, color="0.4", ls=":", lw=1.0)
    ax.set_ylabel("pressure [kPa]")
    ax.legend(loc="best", fontsize=8, ncol=2)
    ax = axes[3]
    ax.plot(t, result.solve_time * 1e3, ".", ms=2, color="C4")
    ax.axhline(1e3 / result.rate_hz, color="0.4", ls=":", lw=1.0, label="control period")
    ax.set_ylabel("solve [ms]")
    ax.set_xlabel("time [s]")
    ax.legend(loc="best", fontsize=8)
    s = result.summary()
    fig.suptitle(
        title
        or f"{result.outcome}: angle rms {s['angle_rms_deg']:.2f} deg, "
        f"overruns {s['overruns']}, fallbacks {s['fallbacks']}, faults {s['faults']}"
    )
    return fig
