"""The feasible angle-stiffness envelope and workspace maps.

The envelope at an angle is the interval of stiffness [k_min, k_max] that
pressures inside [p_min, p_max] can give, clipped below at the stiffness
floor (a joint at K <= 0 has slack wires). Empty intervals are NaN.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.model.actuator import ActuatorModel
from hea_opt.model.casadi_model import casadi_equilibrium
from hea_opt.model.equilibrium import inverse_pressures, stiffness_band
from hea_opt.model.params import JointParams
from hea_opt.validation import finite_array, finite_scalar

Array = NDArray[np.float64]


@dataclass(frozen=True)
class Envelope:
    """Stiffness band per angle.

    Attributes
    ----------
    angle
        Angles [rad], shape (n,).
    k_min, k_max
        Band edges [N m/rad], NaN where nothing is feasible.
    torque
        Load torque [N m] (paper's sign).
    params
        The parameters (bounds, floor) it was computed for.
    method
        ``"casadi"`` or ``"closed"``; ``solve_time`` [s].
    """

    angle: Array
    k_min: Array
    k_max: Array
    torque: float
    params: JointParams
    method: str
    solve_time: float

    @property
    def feasible(self) -> NDArray[np.bool_]:
        return np.isfinite(self.k_min)

    def contains(self, angle: Any, stiffness: Any) -> NDArray[np.bool_]:
        """Whether (angle, stiffness) lies in the band, by interpolating the band edges."""
        th = np.asarray(angle, dtype=float)
        k = np.asarray(stiffness, dtype=float)
        lo = np.interp(th, self.angle, np.where(self.feasible, self.k_min, np.inf))
        hi = np.interp(th, self.angle, np.where(self.feasible, self.k_max, -np.inf))
        return (k >= lo) & (k <= hi)


def envelope(
    params: JointParams,
    angles: Any,
    torque: float = 0.0,
    *,
    method: str = "casadi",
    actuator: ActuatorModel | None = None,
) -> Envelope:
    """The feasible stiffness band at each angle [rad] under load ``torque`` [N m].

    ``method="casadi"`` uses the CasADi formulation (works for any increasing
    actuator model); ``"closed"`` the closed form of the linear model (fast path).
    """
    th = finite_array("angles", angles, ndim=1)
    if th.size == 0:
        raise InvalidInputError("angles", "needs at least one angle")
    tau = finite_scalar("torque", torque)
    if method not in ("casadi", "closed"):
        raise InvalidInputError("method", f"expected 'casadi' or 'closed', got {method!r}")
    t0 = time.perf_counter()
    if method == "closed":
        if actuator is not None:
            raise InvalidInputError("actuator", "the closed form only knows the linear actuator")
        k_lo, k_hi = stiffness_band(params, th, tau)
    else:
        eq = casadi_equilibrium(params, actuator)
        k_lo, k_hi = eq.band(th, tau, params.p_min, params.p_max, params.k_floor)
    return Envelope(th, k_lo, k_hi, tau, params, method, time.perf_counter() - t0)


@dataclass(frozen=True)
class WorkspaceMap:
    """Required pressures over an angle x stiffness grid (closed form, linear model).

    Arrays have shape (n_stiffness, n_angle): angle along the last axis.

    Attributes
    ----------
    angle, stiffness
        Grid axes [rad], [N m/rad].
    p1, p2
        Required pressures [Pa] (may lie outside the bounds).
    feasible
        Both pressures within bounds and stiffness >= floor.
    margin
        Distance to the nearest pressure bound [Pa]: min over both actuators of
        min(P - p_min, p_max - P); negative outside the bounds.
    """

    angle: Array
    stiffness: Array
    p1: Array
    p2: Array
    feasible: NDArray[np.bool_]
    margin: Array
    torque: float
    params: JointParams


def workspace_map(
    params: JointParams, angles: Any, stiffnesses: Any, torque: float = 0.0
) -> WorkspaceMap:
    """Required P1, P2 over the grid, the feasibility mask and the margin to the bounds."""
    th = finite_array("angles", angles, ndim=1)
    ks = finite_array("stiffnesses", stiffnesses, ndim=1)
    tau = finite_scalar("torque", torque)
    TH, KK = np.meshgrid(th, ks)
    p1, p2 = inverse_pressures(params, TH, KK, tau)
    margin = np.minimum.reduce(
        [p1 - params.p_min, params.p_max - p1, p2 - params.p_min, params.p_max - p2]
    )
    s_ok = (params.x01 + params.r * TH > 0) & (params.x02 - params.r * TH > 0)
    feasible = (margin >= 0) & (KK >= params.k_floor) & s_ok
    return WorkspaceMap(th, ks, p1, p2, feasible, margin, tau, params)
