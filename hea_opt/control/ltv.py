"""Linear time-varying MPC on OSQP: the model linearised along the reference.

Each step the prediction model is linearised along the reference window (its
angles, finite-difference rates and feedforward pressures), condensed onto
move-blocked inputs, written into the OSQP problem set up on the first step
(``update(q, l, u, Px, Ax)``: no re-setup) and solved warm-started. See
:mod:`hea_opt.control.qp` for the QP and :mod:`hea_opt.control.mpc` for the step.
"""

from __future__ import annotations

from typing import Any

from hea_opt.control.mpc import Array, MpcBase
from hea_opt.model.params import JointParams
from hea_opt.trajectory import Trajectory


class LtvMpc(MpcBase):
    """LTV-MPC tracking angle and model stiffness K*(P), offset-free.

    Parameters
    ----------
    params
        The controller's model of the joint.
    rate_hz
        Control rate [Hz].
    horizon
        Prediction horizon N [steps].
    **options
        ``model`` (:class:`~hea_opt.control.prediction.ModelConfig`: inertia, damping,
        regulator lag and dead time), ``weights`` (:class:`~hea_opt.control.qp.QpWeights`)
        or any of its fields by name (``w_angle``, ``w_stiffness``, ``w_rate``, ``w_ff``,
        ``soft_penalty``, ``angle_min``, ``angle_max``, ``k_floor``, ``p_min``, ``p_max``,
        ``slew``), ``estimator`` (:class:`~hea_opt.control.estimator.EstimatorConfig`),
        ``blocks`` (move-blocking block lengths, summing to N), ``con_stride`` (soft
        constraints every this many steps, default 5), ``jit`` (compile the QP Function,
        default True), ``backend`` ("osqp", "qrqp" or a backend object),
        ``max_failures`` (consecutive failures before ``fault``, default 5),
        ``deadline`` [s] (default one period), ``clock`` (a callable returning seconds).
        Unknown options are refused.
    """

    def __init__(
        self, params: JointParams, *, rate_hz: float, horizon: int, **options: Any
    ) -> None:
        super().__init__(params, rate_hz=rate_hz, horizon=horizon, **options)

    def _linearisation(self, ref: Trajectory, p_eq: Array, u_ff: Array) -> tuple[Array, Array]:
        return self._reference_linearisation(ref, p_eq, u_ff)
