"""Figures of the simulated experiments: Table II (push test), Fig. 7 (step test), open-loop runs.

Functions take results and return a :class:`matplotlib.figure.Figure`; they never call
``plt.show()`` and import matplotlib lazily.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from matplotlib.figure import Figure

    from hea_opt.sim.experiments import PushTestResult, SimulationResult, StepTestResult


def _new_figure(**kw: Any) -> Figure:
    from matplotlib.figure import Figure

    return Figure(**kw)


def plot_push_test(results: Sequence[PushTestResult]) -> Figure:
    """Table II as a figure: F' and K_j (eq (7)) per push angle, mean +- SD, one colour per
    commanded stiffness; dashed lines at the commands (and F' = K theta / r)."""
    fig = _new_figure(figsize=(9.0, 3.8), layout="constrained")
    ax_f, ax_k = fig.subplots(1, 2)
    for i, res in enumerate(results):
        colour = f"C{i}"
        push = np.array([r.push_deg for r in res.rows])
        f_mean = np.array([r.force_n_mean for r in res.rows])
        f_sd = np.array([r.force_n_sd for r in res.rows])
        k_mean = np.array([r.stiffness_mean for r in res.rows])
        k_sd = np.array([r.stiffness_sd for r in res.rows])
        label = f"K_jd = {res.stiffness_cmd:g} Nm/rad"
        ax_f.errorbar(push, f_mean, yerr=f_sd, fmt="o", color=colour, capsize=3, label=label)
        grid = np.linspace(0.0, max(push) * 1.1, 50)
        r = res.pulley_radius
        ax_f.plot(grid, res.stiffness_cmd * np.radians(grid) / r, "--", color=colour, lw=0.8)
        ax_k.errorbar(push, k_mean, yerr=k_sd, fmt="o", color=colour, capsize=3, label=label)
        ax_k.axhline(res.stiffness_cmd, ls="--", color=colour, lw=0.8)
    ax_f.set_xlabel("push-in angle [deg]")
    ax_f.set_ylabel("F' [N]")
    ax_f.set_title("wire tension difference")
    ax_f.legend(fontsize=8)
    ax_k.set_xlabel("push-in angle [deg]")
    ax_k.set_ylabel("K_j = F' r / theta [Nm/rad]")
    ax_k.set_title("measured joint stiffness (eq (7))")
    ax_k.set_ylim(bottom=0.0)
    return fig


def plot_step_test(
    results: Sequence[StepTestResult], labels: Sequence[str] | None = None
) -> Figure:
    """Fig. 7: measured vs commanded angle, left side (negative angles) and right side,
    mean +- SD over trials; dashed: the ideal (measured = commanded). ``labels`` name the
    results in the legend (default: stiffness and hysteresis)."""
    fig = _new_figure(figsize=(9.0, 4.0), layout="constrained")
    ax_l, ax_r = fig.subplots(1, 2)
    for i, res in enumerate(results):
        label = (
            labels[i]
            if labels is not None
            else f"K = {res.stiffness_cmd:g} Nm/rad, hysteresis {'on' if res.hysteresis else 'off'}"
        )
        for ax, sign in ((ax_l, -1.0), (ax_r, 1.0)):
            rows = [r for r in res.rows if r.cmd_deg * sign > 0]
            if not rows:
                continue
            cmd = np.array([r.cmd_deg for r in rows])
            mean = np.array([r.measured_deg_mean for r in rows])
            sd = np.array([r.measured_deg_sd for r in rows])
            ax.errorbar(cmd, mean, yerr=sd, fmt="o", color=f"C{i}", capsize=3, label=label)
    for ax, sign, title in ((ax_l, -1.0, "(a) left side"), (ax_r, 1.0, "(b) right side")):
        line = np.array([0.0, 90.0 * sign])
        ax.plot(line, line, "k--", lw=0.8, label="theory")
        ax.set_xlabel("commanded angle [deg]")
        ax.set_ylabel("measured angle [deg]")
        ax.set_title(title)
        ax.legend(fontsize=8)
    return fig


def plot_simulation(res: SimulationResult) -> Figure:
    """An open-loop run: angle, pressures and wire tensions against time."""
    fig = _new_figure(figsize=(8.0, 7.0), layout="constrained")
    ax_a, ax_p, ax_f = fig.subplots(3, 1, sharex=True)
    ax_a.plot(res.t, np.degrees(res.theta), label="true")
    ax_a.plot(res.t, np.degrees(res.angle), lw=0.8, label="encoder")
    ax_a.set_ylabel("angle [deg]")
    ax_a.legend(fontsize=8)
    ax_p.plot(res.t, res.p1 / 1e3, label="p1")
    ax_p.plot(res.t, res.p2 / 1e3, label="p2")
    ax_p.axhline(res.p1_cmd / 1e3, color="C0", ls="--", lw=0.8)
    ax_p.axhline(res.p2_cmd / 1e3, color="C1", ls="--", lw=0.8)
    ax_p.set_ylabel("pressure [kPa]")
    ax_p.legend(fontsize=8)
    ax_f.plot(res.t, res.f1, lw=0.8, label="T1")
    ax_f.plot(res.t, res.f2, lw=0.8, label="T2")
    ax_f.set_ylabel("wire tension [N]")
    ax_f.set_xlabel("t [s]")
    ax_f.legend(fontsize=8)
    return fig
