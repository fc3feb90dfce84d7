"""State and offset estimation from what a rig measures: encoder angle and two pressures.

An extended Kalman filter on the prediction model augmented with the offset state
``d = [tau_d, dp1, dp2]`` (random walks): z = [theta, omega, p1, p2, tau_d, dp1, dp2].
The angular velocity comes from the encoder through the model; tau_d absorbs every
steady torque error (an unknown load, hysteresis, parameter mismatch) and dp_i the
regulators' steady pressure errors, which is what makes the MPC offset-free: at steady
state the model with these offsets reproduces the measurements exactly.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hea_opt.control.prediction import ND, NU, NX, PredictionModel, bind_buffers
from hea_opt.errors import InvalidInputError
from hea_opt.validation import finite_scalar

Array = NDArray[np.float64]
NZ = NX + ND


@dataclass(frozen=True)
class EstimatorConfig:
    """Noise levels of the offset-free EKF (standard deviations, per control period).

    Attributes
    ----------
    angle_sd
        Encoder noise [rad] (quantisation: resolution / sqrt(12)).
    pressure_sd
        Pressure sensor noise [Pa].
    omega_sd, pressure_process_sd
        Process noise on velocity [rad/s] and pressures [Pa].
    torque_walk_sd, pressure_walk_sd
        Random-walk rates of the offsets tau_d [N m] and dp_i [Pa].
    """

    angle_sd: float = 2.3e-4
    pressure_sd: float = 500.0
    angle_process_sd: float = 1e-5
    omega_sd: float = 0.05
    pressure_process_sd: float = 300.0
    torque_walk_sd: float = 3e-4
    pressure_walk_sd: float = 100.0

    def __post_init__(self) -> None:
        for name in self.__dataclass_fields__:
            v = finite_scalar(f"estimator.{name}", getattr(self, name))
            if v <= 0:
                raise InvalidInputError(f"estimator.{name}", f"must be > 0, got {v}")
            object.__setattr__(self, name, v)


class OffsetEstimator:
    """EKF for z = [x, d]; call :meth:`update` once per control period.

    Parameters
    ----------
    model
        The prediction model (its one-period map F and Jacobians are used).
    config
        Noise levels.
    jit
        Compile the model's one-period map to native code (as the MPC's QP Function).
    """

    def __init__(
        self, model: PredictionModel, config: EstimatorConfig | None = None, jit: bool = False
    ) -> None:
        self.model = model
        self.config = c = config or EstimatorConfig()
        self.Q = np.diag(
            np.square(
                [c.angle_process_sd, c.omega_sd, c.pressure_process_sd, c.pressure_process_sd,
                 c.torque_walk_sd, c.pressure_walk_sd, c.pressure_walk_sd]
            )
        )
        self.R = np.diag(np.square([c.angle_sd, c.pressure_sd, c.pressure_sd]))
        self._r = (c.angle_sd**2, c.pressure_sd**2, c.pressure_sd**2)
        self._in: list[Array] = [np.zeros(NX), np.zeros(NU), np.zeros(ND)]
        self._out: list[Array] = [
            np.zeros(NX), np.zeros((NX, NX), order="F"), np.zeros((NX, NU), order="F"),
            np.zeros((NX, ND), order="F"),
        ]
        fun = model.F_jac
        if jit:
            from hea_opt.control.qp import compile_function

            fun = compile_function(fun)
        self._eval = bind_buffers(fun, self._in, self._out)
        self._Phi = np.eye(NZ)
        self.z = np.zeros(NZ)
        self.P = np.eye(NZ)
        self.initialised = False

    def reset(self) -> None:
        """Forget the state: the next measurement initialises it."""
        self.initialised = False

    @property
    def x(self) -> Array:
        """Estimated model state [theta, omega, p1, p2]."""
        return self.z[:NX]

    @property
    def d(self) -> Array:
        """Estimated offsets [tau_d (N m), dp1 (Pa), dp2 (Pa)]."""
        return self.z[NX:]

    def initialise(self, angle: float, p1: float, p2: float) -> None:
        c = self.config
        self.z = np.array([angle, 0.0, p1, p2, 0.0, 0.0, 0.0])
        self.P = np.diag(
            np.square([c.angle_sd * 3, 1.0, c.pressure_sd * 3, c.pressure_sd * 3, 0.02, 5e3, 5e3])
        )
        self.initialised = True

    def update(self, angle: float, p1: float, p2: float, u_applied: Array | None) -> Array:
        """Predict over one period with the command that acted on the regulators during
        it (``u_applied`` [Pa], None on the first call), then correct with the
        measurement. Returns the estimate z (a view; copy to keep it)."""
        if not self.initialised or u_applied is None:
            if not self.initialised:
                self.initialise(angle, p1, p2)
            return self.z
        self._in[0][:] = self.z[:NX]
        self._in[1][:] = u_applied
        self._in[2][:] = self.z[NX:]
        self._eval()
        xf, A, _, Bd = self._out
        Phi = self._Phi
        Phi[:NX, :NX] = A
        Phi[:NX, NX:] = Bd
        z = self.z
        z[:NX] = xf
        P = Phi @ self.P @ Phi.T
        P += self.Q
        # the measurement noises are independent: three scalar updates (theta, p1, p2)
        for i, y, r in ((0, angle, self._r[0]), (2, p1, self._r[1]), (3, p2, self._r[2])):
            col = P[:, i].copy()
            gain = col / (col[i] + r)
            z += gain * (y - z[i])
            P -= np.outer(gain, col)
        self.P = P
        return z
