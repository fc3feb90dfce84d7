"""What an MPC sends when its solve cannot be used.

Order of preference (issue 5): the previous plan shifted by the steps since it was
made, if that command is still within the pressure bounds and the slew limit of the
last command sent; else the feedforward pressures of the reference (eqs (5)-(6), or
the reference's own), clipped to the bounds and slew-limited from the last command.
Every function here returns finite pressures inside [p_min, p_max].
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

Array = NDArray[np.float64]


def limit(cmd: Array, last: Array | None, p_min: float, p_max: float, slew_step: float) -> Array:
    """``cmd`` made finite, slew-limited from ``last`` and clipped to [p_min, p_max] [Pa]."""
    out = np.array(cmd, dtype=float)
    if out.ndim == 1 and last is not None:
        # the per-step case (a few entries): the same operations on floats
        base_l = np.asarray(last, dtype=float).tolist()
        if len(base_l) == out.size and all(math.isfinite(b) for b in base_l):
            res = []
            for x, b in zip(out.tolist(), base_l, strict=True):
                if not math.isfinite(x):
                    x = b
                x = min(max(x, b - slew_step), b + slew_step)
                res.append(min(max(x, p_min), p_max))
            return np.array(res)
    base = np.full(out.shape, p_min) if last is None else np.asarray(last, dtype=float)
    bad = ~np.isfinite(out)
    out[bad] = base[bad]
    if last is not None:
        out = np.clip(out, base - slew_step, base + slew_step)
    return np.clip(out, p_min, p_max)


def shifted_plan_command(
    plan: Array | None,
    shift: int,
    last: Array | None,
    p_min: float,
    p_max: float,
    slew_step: float,
    tol: float = 1e-6,
) -> Array | None:
    """Column ``shift`` of the plan (NU, N) [Pa] if it exists and is within limits, else None.

    Within limits: finite, inside [p_min, p_max] and within ``slew_step`` of ``last``,
    each up to ``tol`` [Pa] (then clipped onto them).
    """
    if plan is None or shift >= plan.shape[1]:
        return None
    cmd = np.asarray(plan[:, shift], dtype=float)
    if not np.all(np.isfinite(cmd)):
        return None
    if np.any(cmd < p_min - tol) or np.any(cmd > p_max + tol):
        return None
    if last is not None and np.any(np.abs(cmd - last) > slew_step + tol):
        return None
    return limit(cmd, last, p_min, p_max, slew_step)


def feedforward_command(
    p_ff: Array, last: Array | None, p_min: float, p_max: float, slew_step: float
) -> Array:
    """The reference's feedforward pressures [Pa], clipped and slew-limited."""
    ff = np.asarray(p_ff, dtype=float)
    if not np.all(np.isfinite(ff)):
        ff = np.array([math.nan, math.nan])
    return limit(ff, last, p_min, p_max, slew_step)
