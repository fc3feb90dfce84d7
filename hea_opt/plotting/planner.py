"""Figures of a plan: the trajectory over the envelope, and its time series.

Functions take data and return a matplotlib Figure; matplotlib is imported lazily
and nothing is shown.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from hea_opt.model.envelope import Envelope
    from hea_opt.planner.result import PlanResult


def _new_figure(**kw: Any) -> Figure:
    from matplotlib.figure import Figure

    return Figure(**kw)


def plan_envelope(result: PlanResult, n_angles: int = 181) -> Envelope:
    """The envelope the plan's figures are drawn over (no load, the plan's params)."""
    from hea_opt.model.envelope import envelope

    lo, hi = result.config.angle_limits_deg
    return envelope(result.params, np.radians(np.linspace(lo, hi, n_angles)), method="closed")


def plot_plan_plane(result: PlanResult, env: Envelope | None = None, ax: Any = None) -> Figure:
    """The planned (angle, stiffness) path over the feasible envelope, with the waypoints.

    Moved waypoints are drawn where they were asked (x) and where they went (o).
    """
    from hea_opt.plotting.model import plot_envelope

    env = plan_envelope(result) if env is None else env
    fig = plot_envelope(env, ax=ax)
    ax = fig.axes[0] if ax is None else ax
    tr = result.trajectory
    ax.plot(np.degrees(tr.angle), tr.stiffness, color="tab:red", lw=1.4, label="plan")
    wp, req = result.waypoints, result.requested
    ax.plot(np.degrees(wp.angle), wp.stiffness, "o", color="k", ms=5, label="waypoints")
    for m in result.moved:
        ax.plot(np.degrees(m.angle_from), m.stiffness_from, "x", color="tab:orange", ms=8)
        ax.annotate(
            "",
            xy=(np.degrees(m.angle_to), m.stiffness_to),
            xytext=(np.degrees(m.angle_from), m.stiffness_from),
            arrowprops={"arrowstyle": "->", "color": "tab:orange"},
        )
    if result.moved:
        ax.plot([], [], "x", color="tab:orange", label="moved from")
    for i, (a, k) in enumerate(zip(np.degrees(wp.angle), wp.stiffness, strict=True)):
        ax.annotate(str(i), (a, k), textcoords="offset points", xytext=(4, 4), fontsize=7)
    del req
    ax.set_title(f"Plan ({result.objective}) over the feasible envelope")
    ax.legend(fontsize=8, loc="upper right")
    return fig


def plot_plan_timeseries(result: PlanResult, fig: Any = None) -> Figure:
    """Angle, stiffness and pressures (commands and planned regulator outputs) against time."""
    if fig is None:
        fig = _new_figure(figsize=(7.0, 6.5), layout="constrained")
    axes = fig.subplots(3, 1, sharex=True)
    tr = result.trajectory
    wp = result.waypoints
    axes[0].plot(tr.t, np.degrees(tr.angle), color="tab:red", label="plan")
    axes[0].plot(wp.t, np.degrees(wp.angle), "o", color="k", ms=4, label="waypoints")
    axes[0].set_ylabel("angle [deg]")
    axes[1].plot(tr.t, tr.stiffness, color="tab:red", label="plan K*(p)")
    axes[1].plot(wp.t, wp.stiffness, "o", color="k", ms=4, label="waypoints")
    axes[1].set_ylabel("stiffness [Nm/rad]")
    if tr.p1 is not None and tr.p2 is not None:
        ds = "steps-post" if result.config.hold == "zoh" else "default"
        axes[2].plot(tr.t, tr.p1 / 1e3, color="tab:blue", label="p1 command", drawstyle=ds)
        axes[2].plot(tr.t, tr.p2 / 1e3, color="tab:green", label="p2 command", drawstyle=ds)
    axes[2].plot(tr.t, result.regulator_p1 / 1e3, ":", color="tab:blue", label="p1 regulator")
    axes[2].plot(tr.t, result.regulator_p2 / 1e3, ":", color="tab:green", label="p2 regulator")
    axes[2].set_ylabel("pressure [kPa]")
    axes[2].set_xlabel("time [s]")
    for ax in axes:
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7, loc="best")
    axes[0].set_title(
        f"Plan ({result.objective}): peak {result.peak_pressure / 1e3:.0f} kPa, "
        f"{result.pressure_time_integral / 1e3:.0f} kPa s"
    )
    return fig


def plot_plan(result: PlanResult, env: Envelope | None = None) -> Figure:
    """Both views side by side: the envelope plane (left) and the time series (right)."""
    fig = _new_figure(figsize=(13.0, 6.0), layout="constrained")
    subs: Any = fig.subfigures(1, 2, width_ratios=[1.0, 1.0])
    left, right = subs[0], subs[1]
    plot_plan_plane(result, env, ax=left.add_subplot())
    plot_plan_timeseries(result, fig=right)
    return fig
