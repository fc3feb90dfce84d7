"""The controller interface shared by feedforward, LTV-MPC and NMPC.

A controller is called once per control period with the latest measured
:class:`~hea_opt.types.JointState` and the reference window (a
:class:`~hea_opt.trajectory.Trajectory` of N + 1 samples starting now) and
returns a :class:`ControlOutput`. Whatever happens inside, the output's
pressures are finite and inside the controller's bounds: a failed solve
becomes a fallback, never a command.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np

from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import JointParams
from hea_opt.status import Status
from hea_opt.trajectory import Trajectory
from hea_opt.types import JointState


@dataclass(frozen=True)
class ControlOutput:
    """One control decision.

    Attributes
    ----------
    p1, p2
        Commanded pressures [Pa], always finite and within bounds.
    status
        Solver status of this step (``OPTIMAL``, or why the fallback was used).
    solve_time
        Wall time spent in the controller [s].
    angle_est, stiffness_est
        Estimated angle [rad] and model stiffness K*(P) [N m/rad].
    fallback
        True when the command is a fallback, not the solver's answer.
    fault
        True after too many consecutive failures: the caller should stop safely.
    """

    p1: float
    p2: float
    status: Status
    solve_time: float = 0.0
    angle_est: float = math.nan
    stiffness_est: float = math.nan
    fallback: bool = False
    fault: bool = False


class Controller(Protocol):
    """What every controller offers."""

    def reset(self) -> None:
        """Forget estimator state and warm starts."""

    def step(self, state: JointState, reference: Trajectory) -> ControlOutput:
        """One control period: measurement and reference window in, pressures out."""


class FeedforwardController:
    """Open loop through the model, as the paper does: eqs (5)-(6) on the current reference.

    Uses the reference's own feedforward pressures when it carries them, else
    computes them; clipped to the pressure bounds.
    """

    def __init__(self, params: JointParams) -> None:
        self.params = params

    def reset(self) -> None:
        pass

    def step(self, state: JointState, reference: Trajectory) -> ControlOutput:
        p = self.params
        th = float(reference.angle[0])
        k = float(reference.stiffness[0])
        tau = 0.0 if reference.torque is None else float(reference.torque[0])
        if reference.p1 is not None and reference.p2 is not None:
            p1, p2 = float(reference.p1[0]), float(reference.p2[0])
        else:
            a, b = inverse_pressures(p, th, k, tau)
            p1, p2 = float(a), float(b)
        p1 = float(np.clip(p1, p.p_min, p.p_max))
        p2 = float(np.clip(p2, p.p_min, p.p_max))
        from hea_opt.model.equilibrium import forward

        _, k_est = forward(p, state.p1, state.p2, tau)
        return ControlOutput(
            p1=p1,
            p2=p2,
            status=Status.OPTIMAL,
            angle_est=state.angle,
            stiffness_est=float(k_est),
        )
