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

import casadi as ca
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
                [
                    c.angle_process_sd,
                    c.omega_sd,
                    c.pressure_process_sd,
                    c.pressure_process_sd,
                    c.torque_walk_sd,
                    c.pressure_walk_sd,
                    c.pressure_walk_sd,
                ]
            )
        )
        self.R = np.diag(np.square([c.angle_sd, c.pressure_sd, c.pressure_sd]))
        self._r = (c.angle_sd**2, c.pressure_sd**2, c.pressure_sd**2)
        self.z = np.zeros(NZ)
        self.P = np.eye(NZ, order="F")
        fun = self._ekf_function()
        if jit:
            from hea_opt.control.qp import compile_function

            fun = compile_function(fun)
        # zero-copy: the Function reads z, P, the measurement and the command from these
        # buffers and writes the new z and P back into them
        self._meas = np.zeros(3)
        self._u = np.zeros(2 * NU)
        self._z_new = np.zeros(NZ)
        self._P_new = np.zeros((NZ, NZ), order="F")
        self._eval = bind_buffers(
            fun, [self.z, self.P, self._meas, self._u], [self._z_new, self._P_new]
        )
        self.initialised = False

    def _ekf_function(self) -> ca.Function:
        """One EKF period (predict with the commands that acted, three scalar updates) as
        a CasADi Function: (z, P, [theta, p1, p2], [u_prev; u]) -> (z+, P+)."""
        z = ca.SX.sym("z", NZ)
        P = ca.SX.sym("P", NZ, NZ)
        meas = ca.SX.sym("y", 3)
        u = ca.SX.sym("u", 2 * NU)
        xf, A, _, _, Bd = self.model.F2_jac_sparse(z[:NX], u[:NU], u[NU:], z[NX:])
        Phi = ca.SX.eye(NZ)
        Phi[:NX, :NX] = A
        Phi[:NX, NX:] = Bd
        zn = ca.vertcat(xf, z[NX:])
        Pn = ca.mtimes([Phi, P, Phi.T]) + ca.DM(self.Q)
        # the measurement noises are independent: three scalar updates (theta, p1, p2)
        for i, j, r in ((0, 0, self._r[0]), (2, 1, self._r[1]), (3, 2, self._r[2])):
            col = Pn[:, i]
            gain = col / (col[i] + r)
            zn = zn + gain * (meas[j] - zn[i])
            Pn = Pn - ca.mtimes(gain, col.T)
        Pn = 0.5 * (Pn + Pn.T)
        return ca.Function("hea_ekf", [z, P, meas, u], [ca.densify(zn), ca.densify(Pn)])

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
        """Start at the measurement, at rest, with no offset (in place: buffers are bound)."""
        c = self.config
        self.z[:] = [angle, 0.0, p1, p2, 0.0, 0.0, 0.0]
        self.P[:] = np.diag(
            np.square([c.angle_sd * 3, 1.0, c.pressure_sd * 3, c.pressure_sd * 3, 0.02, 5e3, 5e3])
        )
        self.initialised = True

    def update(
        self,
        angle: float,
        p1: float,
        p2: float,
        u_applied: Array | None,
        u_before: Array | None = None,
    ) -> Array:
        """Predict over one period with the command that acted on the regulators during
        it (``u_applied`` [Pa], None on the first call; ``u_before`` the one before it,
        which still acts for the dead time's fraction of a period, default the same),
        then correct with the measurement. Returns the estimate z (a view; copy to keep it).
        """
        if not self.initialised or u_applied is None:
            if not self.initialised:
                self.initialise(angle, p1, p2)
            return self.z
        self._meas[0] = angle
        self._meas[1] = p1
        self._meas[2] = p2
        self._u[:NU] = u_applied if u_before is None else u_before
        self._u[NU:] = u_applied
        self._eval()
        self.z[:] = self._z_new
        self.P[:] = self._P_new
        return self.z
