"""What the LTV-MPC and the NMPC share: options, the estimator, the QP and the fallback.

One step (:meth:`MpcBase.step`):

1. check the measurement (non-finite -> :class:`~hea_opt.errors.InvalidInputError`);
2. EKF update with the command that acted during the last period (dead time known);
3. predict the state over the dead time with the commands already sent (inside the QP
   Function), linearise along a trajectory (the reference for the LTV-MPC, the shifted
   previous solution for the NMPC), condense, update the QP in place, warm-start, solve;
4. accept the answer only if the status is optimal, every entry finite and the hard
   limits hold; otherwise, or when the deadline is overrun, send the fallback
   (:mod:`hea_opt.control.fallback`) and reset the warm start. After ``max_failures``
   consecutive failures the output carries ``fault=True``.
"""

from __future__ import annotations

import logging
import math
import time
from collections import deque
from collections.abc import Callable
from dataclasses import dataclass, field, fields, replace
from typing import Any

import casadi as ca
import numpy as np
from numpy.typing import NDArray

from hea_opt.control.backends import OsqpBackend, QpBackend, QpSolution, QrqpBackend
from hea_opt.control.base import ControlOutput
from hea_opt.control.estimator import EstimatorConfig, OffsetEstimator
from hea_opt.control.fallback import feedforward_command, limit, shifted_plan_command
from hea_opt.control.prediction import (
    NU,
    NX,
    U_SCALE,
    ModelConfig,
    PredictionModel,
    bind_buffers,
    default_blocks,
    k_star_float,
)
from hea_opt.control.qp import CondensedQp, QpData, QpWeights, compile_function
from hea_opt.errors import InvalidInputError, SolverError
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import JointParams
from hea_opt.status import Status
from hea_opt.trajectory import Trajectory
from hea_opt.types import JointState
from hea_opt.validation import finite_scalar, positive_scalar

Array = NDArray[np.float64]
log = logging.getLogger(__name__)

_WEIGHT_NAMES = {f.name for f in fields(QpWeights)}


@dataclass
class MpcDiagnostics:
    """Running counters and the last step's details (read ``controller.diagnostics``)."""

    steps: int = 0
    solves: int = 0
    failures: int = 0
    consecutive_failures: int = 0
    overruns: int = 0
    fallbacks: int = 0
    last_status: Status = Status.OPTIMAL
    last_raw_status: str = ""
    last_iterations: int = 0
    last_qp_time: float = 0.0
    plan: Array | None = None  # (NU, N) [Pa], the accepted plan
    predicted_angle: Array | None = None  # (N,) [rad]
    history: list[str] = field(default_factory=list)


_NUMBER = (int, float, np.floating)


def _bool(name: str, v: Any) -> bool:
    if not isinstance(v, bool):
        raise InvalidInputError(name, f"expected true/false, got {v!r}")
    return v


class MpcBase:
    """Shared machinery; see :class:`~hea_opt.control.ltv.LtvMpc` and
    :class:`~hea_opt.control.nmpc.Nmpc` for the options."""

    _extra_options: tuple[str, ...] = ()

    def __init__(
        self, params: JointParams, *, rate_hz: float, horizon: int, **options: Any
    ) -> None:
        self.params = params
        self.rate_hz = positive_scalar("rate_hz", rate_hz)
        self.dt = 1.0 / self.rate_hz
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 2:
            raise InvalidInputError("horizon", f"must be an int >= 2, got {horizon!r}")
        self.n = n = int(horizon)
        opts = dict(options)
        known = (
            {
                "model",
                "weights",
                "estimator",
                "blocks",
                "con_stride",
                "jit",
                "backend",
                "max_failures",
                "deadline",
                "clock",
            }
            | _WEIGHT_NAMES
            | set(self._extra_options)
        )
        for key in opts:
            if key not in known:
                raise InvalidInputError(f"options.{key}", "unknown option")
        self._extra = {k: opts.pop(k) for k in list(opts) if k in self._extra_options}
        model_cfg = opts.pop("model", None) or ModelConfig()
        if not isinstance(model_cfg, ModelConfig):
            raise InvalidInputError("options.model", "expected a ModelConfig")
        weights = opts.pop("weights", None) or QpWeights(
            k_floor=params.k_floor, p_min=params.p_min, p_max=params.p_max
        )
        if not isinstance(weights, QpWeights):
            raise InvalidInputError("options.weights", "expected a QpWeights")
        wchanges = {
            k: finite_scalar(f"options.{k}", opts.pop(k)) for k in list(opts) if k in _WEIGHT_NAMES
        }
        self.weights = replace(weights, **wchanges)
        w = self.weights
        if not (params.p_min <= w.p_min < w.p_max <= params.p_max):
            raise InvalidInputError("options.p_max", "pressure bounds must lie inside the params'")
        if w.slew <= 0:
            raise InvalidInputError("options.slew", f"must be > 0, got {w.slew}")
        est_cfg = opts.pop("estimator", None) or EstimatorConfig()
        blocks = opts.pop("blocks", None)
        blocks = default_blocks(n) if blocks is None else tuple(int(b) for b in blocks)
        con_stride = int(opts.pop("con_stride", 5))
        jit = _bool("options.jit", opts.pop("jit", True))
        deadline = opts.pop("deadline", None)
        self.deadline = (
            self.dt if deadline is None else positive_scalar("options.deadline", deadline)
        )
        backend = opts.pop("backend", None)
        if backend is None or backend == "osqp":
            backend = OsqpBackend(time_limit=self.deadline)
        elif backend == "qrqp":
            backend = QrqpBackend()
        elif isinstance(backend, str):
            raise InvalidInputError("options.backend", f"unknown backend {backend!r} (osqp, qrqp)")
        self.backend: QpBackend = backend
        mf = opts.pop("max_failures", 5)
        if isinstance(mf, bool) or not isinstance(mf, int) or mf < 1:
            raise InvalidInputError("options.max_failures", f"must be an int >= 1, got {mf!r}")
        self.max_failures = mf
        self.clock: Callable[[], float] = opts.pop("clock", None) or time.perf_counter

        self.model = PredictionModel(params, self.dt, model_cfg)
        self.qp = CondensedQp(self.model, n, blocks, con_stride=con_stride, jit=jit)
        self.estimator = OffsetEstimator(self.model, est_cfg, jit=jit)
        self.D = self.model.delay_steps
        self._slew_step = w.slew * self.dt
        k = np.arange(n + 1)
        self._ix = np.minimum(self.D + k, n)  # reference index of predicted state k
        self._ilead = np.minimum(self.D + k + 1, n)  # sample whose pressure a command leads to
        self._setup_done = False
        self._uff_buf = np.empty((NU, n + 1))
        self._xlin_buf = np.empty((NX, n + 1))
        self._yref_buf = np.empty((2, n))
        self._ubuf = np.empty((NU, self.D + 1))
        self._peq_buf = np.empty((NU, n + 1), order="F")
        self._uffc_buf = np.empty((NU, n + 1), order="F")
        # the reference's feedforward, linearisation point and aligned outputs in one
        # (compiled) Function, evaluated zero-copy (see _reference_function)
        self._ref_in = [np.zeros(n + 1) for _ in range(4)] + [np.zeros(2)]
        self._ref_out = [
            self._peq_buf,
            np.empty((NX, n + 1), order="F"),
            np.empty((2, n), order="F"),
            self._uffc_buf,
        ]
        self._xlin_fast = self._ref_out[1]
        self._yref_fast = self._ref_out[2]
        self._ref_eval = bind_buffers(
            compile_function(self._reference_function(), jit), self._ref_in, self._ref_out
        )
        self._fast_ref = False  # this step's window went through _ref_eval
        self._nv = self.qp.nv
        self._blocks = np.asarray(self.qp.blocks)
        self.diagnostics = MpcDiagnostics()
        self.reset()
        self._warm_up()

    # ------------------------------------------------------------------
    def reset(self) -> None:
        """Forget the estimator state, the plan, the warm start and the failure counts."""
        self.estimator.reset()
        # the last D + 2 commands sent, oldest first
        self._sent: deque[Array] = deque(maxlen=self.D + 2)
        self._plan: Array | None = None
        self._plan_age = 0
        self._warm: tuple[Array, Array | None] | None = None
        self.diagnostics = MpcDiagnostics()
        self._reset_linearisation()

    def _reset_linearisation(self) -> None:
        """Subclass hook: forget any stored trajectory."""

    # ------------------------------------------------------------------
    def _check_state(self, s: JointState) -> None:
        for name in ("angle", "p1", "p2"):
            v = getattr(s, name)
            if not isinstance(v, _NUMBER) or not math.isfinite(float(v)):
                raise InvalidInputError(f"state.{name}", f"must be finite, got {v!r}")

    def _window(self, ref: Trajectory) -> Trajectory:
        if ref.t.size == self.n + 1:
            return ref
        return ref.sample(ref.t[0] + self.dt * np.arange(self.n + 1))

    def _feedforward(self, ref: Trajectory) -> tuple[Array, Array]:
        """(p_eq, u_ff), each (NU, N+1) [Pa], clipped to the bounds.

        p_eq: the static pressures of the reference samples (eqs (5)-(6)), the
        pressures the regulators should reach. u_ff: the commands to send at each
        sample: the reference's own p1/p2 when it carries them (a planner's commands
        already lead the lag and dead time), else p_eq shifted by the dead time.

        Without a known torque the work is one Function call (:meth:`_reference_function`),
        which also leaves the reference linearisation and the aligned outputs in buffers.
        """
        w = self.weights
        has_p = ref.p1 is not None and ref.p2 is not None
        if ref.torque is None and ref.t.size == self.n + 1:
            ins = self._ref_in
            ins[0][:] = ref.angle
            ins[1][:] = ref.stiffness
            if has_p:
                ins[2][:] = ref.p1
                ins[3][:] = ref.p2
            lim = ins[4]
            lim[0] = w.p_min
            lim[1] = w.p_max
            self._ref_eval()
            self._fast_ref = True
            p_eq = self._peq_buf
            u_ff = self._uffc_buf if has_p else p_eq[:, self._ilead]
            return p_eq, u_ff
        self._fast_ref = False
        if ref.torque is None:
            p_eq = self._inverse(ref.angle, ref.stiffness)
        else:
            p_eq = np.vstack(inverse_pressures(self.params, ref.angle, ref.stiffness, ref.torque))
        np.minimum(np.maximum(p_eq, w.p_min, out=p_eq), w.p_max, out=p_eq)
        if has_p:
            u_ff = self._uff_buf
            u_ff[0] = ref.p1
            u_ff[1] = ref.p2
            np.minimum(np.maximum(u_ff, w.p_min, out=u_ff), w.p_max, out=u_ff)
        else:
            u_ff = p_eq[:, self._ilead]
        return p_eq, u_ff

    def _reference_function(self) -> ca.Function:
        """(angle, stiffness, p1, p2 (each N+1), [p_min, p_max]) -> (p_eq, Xlin, yref, u_ff):
        :meth:`_inverse` clipped, :meth:`_reference_linearisation`'s states, :meth:`_yref`
        and the reference's own pressures clipped (the same formulas, one call)."""
        n, p, dt = self.n, self.params, self.dt
        th = ca.SX.sym("angle", n + 1)
        k = ca.SX.sym("stiffness", n + 1)
        r1 = ca.SX.sym("p1", n + 1)
        r2 = ca.SX.sym("p2", n + 1)
        lim = ca.SX.sym("lim", 2)

        def clip(v: ca.SX) -> ca.SX:
            return ca.fmin(ca.fmax(v, lim[0]), lim[1])

        s1 = p.x01 + p.r * th
        s2 = p.x02 - p.r * th
        kr = k / p.r**2
        den = p.x01 + p.x02
        e1 = clip(s1 * ((p.k1 + p.k2) * p.x02 - kr * s2) / (p.k1 * den * p.c1))
        e2 = clip(s2 * ((p.k1 + p.k2) * p.x01 - kr * s1) / (p.k2 * den * p.c2))
        ix = [int(i) for i in self._ix]
        thx = ca.vertcat(*[th[i] for i in ix])
        om = [(thx[1] - thx[0]) / dt]
        om += [(thx[j + 1] - thx[j - 1]) * (0.5 / dt) for j in range(1, n)]
        om.append((thx[n] - thx[n - 1]) / dt)
        X = ca.horzcat(
            thx, ca.vertcat(*om), ca.vertcat(*[e1[i] for i in ix]), ca.vertcat(*[e2[i] for i in ix])
        ).T
        yref = ca.horzcat(
            ca.vertcat(*[th[i] for i in ix[1:]]), ca.vertcat(*[k[i] for i in ix[1:]])
        ).T
        outs = [ca.horzcat(e1, e2).T, X, yref, ca.horzcat(clip(r1), clip(r2)).T]
        return ca.Function(
            f"hea_mpc_ref_{n}_{self.D}",
            [th, k, r1, r2, lim],
            [ca.densify(o) for o in outs],
            ["angle", "stiffness", "p1", "p2", "lim"],
            ["p_eq", "Xlin", "yref", "uff"],
        )

    def _inverse(self, angle: Array, stiffness: Array) -> Array:
        """Eqs (5)-(6) with tau = 0, (NU, len) [Pa] (hea_opt.model.equilibrium.inverse_pressures
        with the constants folded)."""
        p = self.params
        s1 = p.x01 + p.r * angle
        s2 = p.x02 - p.r * angle
        kr = stiffness / p.r**2
        den = p.x01 + p.x02
        out = np.empty((NU, angle.size))
        out[0] = s1 * ((p.k1 + p.k2) * p.x02 - kr * s2) / (p.k1 * den * p.c1)
        out[1] = s2 * ((p.k1 + p.k2) * p.x01 - kr * s1) / (p.k2 * den * p.c2)
        return out

    def _reference_linearisation(
        self, ref: Trajectory, p_eq: Array, u_ff: Array
    ) -> tuple[Array, Array]:
        """States and inputs along the reference (the LTV-MPC's linearisation point)."""
        if self._fast_ref:
            return self._xlin_fast, u_ff[:, : self.n]
        ix = self._ix
        X = self._xlin_buf
        th = X[0]
        th[:] = ref.angle[ix]
        om = X[1]
        om[1:-1] = (th[2:] - th[:-2]) * (0.5 / self.dt)
        om[0] = (th[1] - th[0]) / self.dt
        om[-1] = (th[-1] - th[-2]) / self.dt
        X[2:] = p_eq[:, ix]
        return X, u_ff[:, : self.n]

    def _linearisation(self, ref: Trajectory, p_eq: Array, u_ff: Array) -> tuple[Array, Array]:
        raise NotImplementedError

    def _accepted(self, sol: QpSolution, X: Array, data: QpData, plan: Array) -> Array | None:
        """Hook after an accepted solve (``plan`` = its per-step inputs [Pa]); returns the
        predicted angles (N,) [rad] of steps 1..N."""
        if sol.x is None:
            return None
        return X[0, 1:] + (data.S[0::NX] @ sol.x[: self._nv] + data.s0[0::NX])

    # ------------------------------------------------------------------
    def _solve_qp(self, data: QpData) -> QpSolution:
        if not self._setup_done:
            P, A = self.qp.matrices(data)
            self.backend.setup(P, data.q, A, data.l, data.u)
            self._setup_done = True
        else:
            self.backend.update(data.q, data.l, data.u, data.Px, data.Ax)
        if self._warm is not None:
            self.backend.warm_start(*self._warm)
        sol = self.backend.solve()
        self.diagnostics.solves += 1
        return sol

    def _hard_limits_ok(self, z: Array, uprev: Array) -> bool:
        """Independent check of the hard constraints on the solver's blocked inputs."""
        w = self.weights
        v = (z[: self._nv] * U_SCALE).tolist()  # [Pa], blocks' inputs in order, NU each
        # OSQP meets its constraints to eps (about 1e-4 bar here); anything beyond
        # 1 kPa is not a rounding error but a broken answer. The command is then
        # clipped exactly onto the limits (fallback.limit).
        tol = 1e3
        lo = w.p_min - tol
        hi = w.p_max + tol
        lim = self._slew_step + tol
        prev = [float(x) for x in uprev]
        for i, x in enumerate(v):
            # written so that a NaN fails every test
            if not (lo <= x <= hi):
                return False
            base = prev[i] if i < NU else v[i - NU]
            if not (abs(x - base) <= lim):
                return False
        return True

    def _warm_up(self) -> None:
        """Set the backend up on a rest problem (so the first real step is not the slow one)."""
        w = self.weights
        th = np.zeros(self.n + 1)
        k_mid = 0.5 * (self.params.k_floor + self.params.k_zero_pressure)
        e1, e2 = inverse_pressures(self.params, th, k_mid)
        p_eq = np.clip(np.vstack([e1, e2]), w.p_min, w.p_max)
        X = np.vstack([th, th, p_eq])
        U = p_eq[:, : self.n]
        yref = np.vstack([th[1:], np.full(self.n, k_mid)])
        ubuf = np.repeat(p_eq[:, :1], self.D + 1, axis=1)
        data = self.qp.build(X[:, 0], np.zeros(3), ubuf, X, U, yref, U, p_eq[:, 0], w)
        P, A = self.qp.matrices(data)
        self.backend.setup(P, data.q, A, data.l, data.u)
        self._setup_done = True

    def _optimise(
        self,
        xm: Array,
        d: Array,
        ubuf: Array,
        ref: Trajectory,
        p_eq: Array,
        u_ff: Array,
        uprev: Array,
    ) -> tuple[QpSolution, QpData | None, Array | None]:
        """Linearise, build, solve (subclasses may iterate). Returns (solution, data, Xlin)."""
        X, U = self._linearisation(ref, p_eq, u_ff)
        data = self.qp.build(
            xm, d, ubuf, X, U, self._yref(ref), u_ff[:, : self.n], uprev, self.weights
        )
        return self._solve_qp(data), data, X

    def _yref(self, ref: Trajectory) -> Array:
        """Angle and stiffness references (2, N) of the predicted outputs (dead time aligned)."""
        if self._fast_ref:
            return self._yref_fast
        y = self._yref_buf
        y[0] = ref.angle[self._ix[1:]]
        y[1] = ref.stiffness[self._ix[1:]]
        return y

    def step(self, state: JointState, reference: Trajectory) -> ControlOutput:
        """One control period: measurement and reference window in, pressures out."""
        t0 = self.clock()
        self._check_state(state)
        diag = self.diagnostics
        diag.steps += 1
        ref = self._window(reference)
        p_eq, u_ff = self._feedforward(ref)
        sent = self._sent
        if not sent:
            first = np.array([state.p1, state.p2], dtype=float)
            first = np.clip(first, self.weights.p_min, self.weights.p_max)
            for _ in range(self.D + 2):
                sent.append(first)
            u_applied = u_before = None
        else:
            # the period just over: sent[1] acted, after sent[0] for the dead time's fraction
            u_before, u_applied = sent[0], sent[1]
        z = self.estimator.update(
            float(state.angle), float(state.p1), float(state.p2), u_applied, u_before
        )
        xm, d = z[:NX].copy(), z[NX:].copy()
        ubuf = self._ubuf
        for j in range(self.D + 1):
            ubuf[:, j] = sent[j + 1]
        uprev = sent[-1]
        w = self.weights
        cmd: Array | None = None
        status = Status.OPTIMAL
        try:
            sol, data, X = self._optimise(xm, d, ubuf, ref, p_eq, u_ff, uprev)
            diag.last_raw_status = sol.raw_status
            diag.last_iterations = sol.iterations
            diag.last_qp_time = sol.solve_time
            status = sol.status
            if sol.found and sol.x is not None and self._hard_limits_ok(sol.x, uprev):
                plan = self.qp.inputs(sol.x)
                if data is not None and X is not None:
                    diag.predicted_angle = self._accepted(sol, X, data, plan)
                candidate = plan
            else:
                if status is Status.OPTIMAL:  # "solved" with a non-finite or out-of-limit x
                    status = (
                        Status.NON_FINITE
                        if (sol.x is None or not np.all(np.isfinite(sol.x)))
                        else Status.NUMERICAL_ERROR
                    )
                candidate = None
        except InvalidInputError:
            raise
        except (SolverError, ValueError, RuntimeError, ArithmeticError) as exc:
            # a backend that raises (an unknown status, OSQP or CasADi refusing data) is
            # a failed solve like any other: fallback, not a stopped rig
            log.warning("MPC solve failed: %s: %s", type(exc).__name__, exc)
            status = Status.NUMERICAL_ERROR
            candidate = None
        elapsed = self.clock() - t0
        if candidate is not None and elapsed > self.deadline:
            diag.overruns += 1
            status = Status.TIME_LIMIT
            candidate = None
            failed_by_time = True
        else:
            failed_by_time = False
        if candidate is not None:
            cmd = limit(candidate[:, 0], uprev, w.p_min, w.p_max, self._slew_step)
            self._plan = candidate
            self._plan_age = 0
            diag.plan = candidate
            diag.consecutive_failures = 0
            self._warm = (sol.x, sol.y) if sol.x is not None else None
            fallback = False
        else:
            diag.failures += 1
            diag.consecutive_failures += 1
            diag.fallbacks += 1
            if not failed_by_time:
                self._warm = None
                if self._setup_done:
                    self.backend.cold_start()
                self._reset_linearisation()
            self._plan_age += 1
            cmd = shifted_plan_command(
                self._plan, self._plan_age, uprev, w.p_min, w.p_max, self._slew_step
            )
            if cmd is None:
                cmd = feedforward_command(u_ff[:, 0], uprev, w.p_min, w.p_max, self._slew_step)
            fallback = True
        diag.last_status = status
        self._sent.append(cmd)
        k_est = k_star_float(self.params, float(xm[2]), float(xm[3]))
        return ControlOutput(
            p1=float(cmd[0]),
            p2=float(cmd[1]),
            status=status if fallback else Status.OPTIMAL,
            solve_time=self.clock() - t0,
            angle_est=float(xm[0]),
            stiffness_est=float(k_est),
            fallback=fallback,
            fault=diag.consecutive_failures >= self.max_failures,
        )
