"""MPC figures: two runs side by side (e.g. MPC against feedforward) on one reference.

Functions take data and return a Figure; matplotlib is imported lazily and nothing
is shown.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np


def plot_mpc_comparison(
    runs: Mapping[str, Any], p_min: float, p_max: float, title: str | None = None
) -> Any:
    """References against responses for angle and stiffness, pressures with their bounds,
    and step times, for several closed-loop runs (``RunResult`` objects by label).

    Parameters
    ----------
    runs
        Label -> RunResult (SI arrays: t [s], angle [rad], p1_cmd [Pa], solve_time [s] ...).
    p_min, p_max
        Pressure bounds [Pa], drawn on the pressure panel.
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(9.0, 9.0), constrained_layout=True)
    ax = fig.subplots(4, 1, sharex=True)
    first = next(iter(runs.values()))
    ax[0].plot(first.t, np.degrees(first.angle_ref), "k--", lw=1.2, label="reference")
    ax[1].plot(first.t, first.stiffness_ref, "k--", lw=1.2, label="reference")
    for i, (label, r) in enumerate(runs.items()):
        c = f"C{i}"
        ax[0].plot(r.t, np.degrees(r.angle), c, lw=1.0, label=label)
        ax[1].plot(r.t, r.stiffness_est, c, lw=1.0, label=f"{label} (model K*(P))")
        ax[2].plot(r.t, r.p1_cmd / 1e3, c, lw=1.0, label=f"{label} p1 cmd")
        ax[2].plot(r.t, r.p2_cmd / 1e3, c, lw=1.0, ls=":", label=f"{label} p2 cmd")
        ax[3].semilogy(r.t, np.maximum(r.solve_time * 1e3, 1e-3), c, lw=0.6, label=label)
    for b in (p_min, p_max):
        ax[2].axhline(b / 1e3, color="r", lw=0.8, ls="--")
    ax[0].set_ylabel("angle [deg]")
    ax[1].set_ylabel("stiffness [N m/rad]")
    ax[2].set_ylabel("pressure [kPa]")
    ax[3].set_ylabel("step time [ms]")
    ax[3].set_xlabel("t [s]")
    for a in ax:
        a.grid(True, alpha=0.3)
        a.legend(fontsize=7, loc="upper right")
    if title:
        fig.suptitle(title)
    return fig
