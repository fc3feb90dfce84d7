"""Figures of the model: the paper's Fig. 6 and the angle-stiffness envelope.

Functions take data and return a :class:`matplotlib.figure.Figure`; they never
call ``plt.show()`` and import matplotlib lazily (headless-safe).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

from hea_opt.model.envelope import Envelope, WorkspaceMap
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import JointParams

if TYPE_CHECKING:
    from matplotlib.figure import Figure


def _new_figure(**kw: Any) -> Figure:
    from matplotlib.figure import Figure

    return Figure(**kw)


def plot_pressure_map(
    params: JointParams,
    stiffnesses: Sequence[float] = (0.0, 0.1, 0.2, 0.3),
    torque: float = 0.0,
    angle_range_deg: tuple[float, float] = (-90.0, 90.0),
) -> Figure:
    """The paper's Fig. 6: required pressure vs angle, one line per stiffness, both actuators.

    Solid lines: actuator 1; dashed: actuator 2. The shaded band is outside
    the pressure bounds.
    """
    fig = _new_figure(figsize=(7.0, 4.5), layout="constrained")
    ax = fig.add_subplot()
    deg = np.linspace(angle_range_deg[0], angle_range_deg[1], 361)
    th = np.radians(deg)
    colors = ["tab:blue", "tab:orange", "tab:green", "tab:red", "tab:purple", "tab:brown"]
    for j, k in enumerate(stiffnesses):
        p1, p2 = inverse_pressures(params, th, k, torque)
        c = colors[j % len(colors)]
        ax.plot(deg, p1 / 1e3, color=c, lw=1.6, label=f"P1, K = {k:g} Nm/rad")
        ax.plot(deg, p2 / 1e3, color=c, lw=1.6, ls="--", label=f"P2, K = {k:g} Nm/rad")
    ax.axhspan(params.p_max_kpa, ax.get_ylim()[1], color="0.85", zorder=0)
    ax.axhline(params.p_max_kpa, color="k", lw=0.8)
    ax.axhline(params.p_min_kpa, color="k", lw=0.8)
    ax.set_xlabel("target joint angle [deg]")
    ax.set_ylabel("applied pressure [kPa]")
    ax.set_title("Required pressures (paper Fig. 6)")
    ax.set_xlim(*angle_range_deg)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=7, ncol=2)
    return fig


def plot_envelope(
    env: Envelope,
    workspace: WorkspaceMap | None = None,
    ax: Any = None,
) -> Figure:
    """The feasible region in the angle-stiffness plane, with pressure contours.

    ``workspace`` (optional) adds contours of P1 (solid) and P2 (dashed) [kPa].
    Pass ``ax`` to draw into existing axes (the planner overlays trajectories).
    """
    if ax is None:
        fig = _new_figure(figsize=(7.0, 4.5), layout="constrained")
        ax = fig.add_subplot()
    else:
        fig = ax.figure
    deg = np.degrees(env.angle)
    ok = env.feasible
    ax.fill_between(
        deg,
        np.where(ok, env.k_min, np.nan),
        np.where(ok, env.k_max, np.nan),
        color="tab:blue",
        alpha=0.18,
        label="feasible",
    )
    ax.plot(deg, env.k_max, color="tab:blue", lw=1.2)
    ax.plot(deg, env.k_min, color="tab:blue", lw=1.2)
    if workspace is not None:
        wd = np.degrees(workspace.angle)
        levels = np.arange(0.0, env.params.p_max_kpa + 1e-9, 50.0)
        for data, ls, name in ((workspace.p1, "-", "P1"), (workspace.p2, "--", "P2")):
            cs = ax.contour(
                wd,
                workspace.stiffness,
                data / 1e3,
                levels=levels,
                colors="0.35",
                linestyles=ls,
                linewidths=0.7,
            )
            ax.clabel(cs, fontsize=6, fmt=f"{name} %g")
    ax.set_xlabel("joint angle [deg]")
    ax.set_ylabel("joint stiffness [Nm/rad]")
    ax.set_title(
        f"Feasible envelope, {env.params.p_min_kpa:g}-{env.params.p_max_kpa:g} kPa, "
        f"tau = {env.torque:g} Nm"
    )
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=8, loc="upper right")
    return fig
