"""Nonlinear MPC on CasADi: multiple shooting, real-time iteration.

The NLP is the multiple-shooting problem of :mod:`hea_opt.control.qp` with the
nonlinear model (states X_0..X_N as variables, continuity ``X_{k+1} = F(X_k, u_k)``)
and the exact outputs theta and K*(p). Modes:

``"rti"`` (default)
    Real-time iteration: one SQP (Gauss-Newton) step per sample, linearised at the
    previous solution shifted by one sample (states and inputs), its QP condensed onto
    the move-blocked inputs and solved by OSQP (or ``backend="qrqp"``).
``"sqp"``
    Full SQP: the same steps repeated until the input step is below ``sqp_tol`` [bar]
    or ``sqp_max_iter`` iterations (for comparison with RTI).
``"ipopt"``
    The same NLP solved by IPOPT (slow; for comparison).

A failed step resets the stored trajectory: the next step re-linearises along the
reference, as the LTV-MPC does.
"""

from __future__ import annotations

from typing import Any

import casadi as ca
import numpy as np

from hea_opt.control.backends import QpSolution
from hea_opt.control.mpc import Array, MpcBase
from hea_opt.control.prediction import ND, NU, NX, U_SCALE, k_star_sym
from hea_opt.control.qp import QpData
from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.status import Status, status_from_backend
from hea_opt.trajectory import Trajectory
from hea_opt.validation import positive_scalar

MODES = ("rti", "sqp", "ipopt")

_IPOPT_STATUS = {
    "Solve_Succeeded": Status.OPTIMAL,
    "Solved_To_Acceptable_Level": Status.NUMERICAL_ERROR,
    "Infeasible_Problem_Detected": Status.INFEASIBLE,
    "Maximum_Iterations_Exceeded": Status.MAX_ITERATIONS,
    "Maximum_CpuTime_Exceeded": Status.TIME_LIMIT,
    "Maximum_WallTime_Exceeded": Status.TIME_LIMIT,
    "Invalid_Number_Detected": Status.NON_FINITE,
    "Restoration_Failed": Status.NUMERICAL_ERROR,
    "Search_Direction_Becomes_Too_Small": Status.NUMERICAL_ERROR,
    "Diverging_Iterates": Status.NUMERICAL_ERROR,
    "Error_In_Step_Computation": Status.NUMERICAL_ERROR,
    "User_Requested_Stop": Status.NUMERICAL_ERROR,
    "Feasible_Point_Found": Status.NUMERICAL_ERROR,
    "Not_Enough_Degrees_Of_Freedom": Status.NUMERICAL_ERROR,
    "Invalid_Problem_Definition": Status.NUMERICAL_ERROR,
    "Invalid_Option": Status.NUMERICAL_ERROR,
    "Unrecoverable_Exception": Status.NUMERICAL_ERROR,
    "NonIpopt_Exception_Thrown": Status.NUMERICAL_ERROR,
    "Insufficient_Memory": Status.NUMERICAL_ERROR,
    "Internal_Error": Status.NUMERICAL_ERROR,
}


class Nmpc(MpcBase):
    """Nonlinear MPC (multiple shooting, RTI) tracking angle and model stiffness.

    Parameters
    ----------
    params, rate_hz, horizon
        As :class:`~hea_opt.control.ltv.LtvMpc`.
    **options
        Every option of :class:`~hea_opt.control.ltv.LtvMpc`, plus ``mode`` ("rti",
        "sqp" or "ipopt"), ``sqp_max_iter`` (default 10), ``sqp_tol`` (input step [bar]
        below which SQP stops, default 1e-4) and ``ipopt_max_iter`` (default 100).
    """

    _extra_options = ("mode", "sqp_max_iter", "sqp_tol", "ipopt_max_iter")

    def __init__(
        self, params: JointParams, *, rate_hz: float, horizon: int, **options: Any
    ) -> None:
        super().__init__(params, rate_hz=rate_hz, horizon=horizon, **options)
        mode = self._extra.get("mode", "rti")
        if mode not in MODES:
            raise InvalidInputError("options.mode", f"unknown mode {mode!r} ({', '.join(MODES)})")
        self.mode = mode
        its = self._extra.get("sqp_max_iter", 10)
        if isinstance(its, bool) or not isinstance(its, int) or its < 1:
            raise InvalidInputError("options.sqp_max_iter", f"must be an int >= 1, got {its!r}")
        self.sqp_max_iter = its
        self.sqp_tol = positive_scalar("options.sqp_tol", self._extra.get("sqp_tol", 1e-4))
        ipopt_its = self._extra.get("ipopt_max_iter", 100)
        if isinstance(ipopt_its, bool) or not isinstance(ipopt_its, int) or ipopt_its < 1:
            raise InvalidInputError(
                "options.ipopt_max_iter", f"must be an int >= 1, got {ipopt_its!r}"
            )
        self._ipopt: ca.Function | None = None
        self.sqp_iterations = 0
        if mode == "ipopt":
            self._build_ipopt(ipopt_its)

    # linearisation point: the shifted previous solution --------------------------
    def _reset_linearisation(self) -> None:
        self._Xs: Array | None = None
        self._Us: Array | None = None

    def _linearisation(self, ref: Trajectory, p_eq: Array, u_ff: Array) -> tuple[Array, Array]:
        if self._Xs is None or self._Us is None:
            return self._reference_linearisation(ref, p_eq, u_ff)
        X = np.empty_like(self._Xs)
        X[:, :-1] = self._Xs[:, 1:]
        X[:, -1] = self._Xs[:, -1]
        U = np.empty_like(self._Us)
        U[:, :-1] = self._Us[:, 1:]
        U[:, -1] = self._Us[:, -1]
        return X, U

    def _store(
        self, z: Array, X: Array, data: QpData, U: Array | None = None
    ) -> tuple[Array, Array]:
        dX = (data.S @ z[: self.qp.nv] + data.s0).reshape(self.n, NX).T
        Xn = np.empty_like(X)
        Xn[:, 0] = data.x0
        Xn[:, 1:] = X[:, 1:] + dX
        return Xn, self.qp.inputs(z) if U is None else U

    def _accepted(self, sol: QpSolution, X: Array, data: QpData, plan: Array) -> Array | None:
        if sol.x is not None and self.mode != "ipopt":
            self._Xs, self._Us = self._store(sol.x, X, data, plan)
            return self._Xs[0, 1:]
        return super()._accepted(sol, X, data, plan)

    # optimisation ----------------------------------------------------------------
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
        if self.mode == "rti":
            return super()._optimise(xm, d, ubuf, ref, p_eq, u_ff, uprev)
        if self.mode == "ipopt":
            return self._optimise_ipopt(xm, d, ubuf, ref, p_eq, u_ff, uprev)
        X, U = self._linearisation(ref, p_eq, u_ff)
        yref = self._yref(ref)
        uff = u_ff[:, : self.n]
        z_prev: Array | None = None
        sol: QpSolution | None = None
        data: QpData | None = None
        for it in range(self.sqp_max_iter):
            data = self.qp.build(xm, d, ubuf, X, U, yref, uff, uprev, self.weights)
            sol = self._solve_qp(data)
            if not sol.found or sol.x is None:
                return sol, data, X
            self.sqp_iterations = it + 1
            z = sol.x
            if z_prev is not None and np.abs(z[: self.qp.nv] - z_prev).max() < self.sqp_tol:
                break
            z_prev = z[: self.qp.nv].copy()
            Xn, U = self._store(z, X, data)
            X = Xn
            self._warm = (sol.x, sol.y)
            if self._warm is not None:
                self.backend.warm_start(*self._warm)
        if sol is None or data is None:  # pragma: no cover - sqp_max_iter >= 1
            raise InvalidInputError("options.sqp_max_iter", "must be >= 1")
        return sol, data, X

    # IPOPT on the full NLP ---------------------------------------------------------
    def _build_ipopt(self, max_iter: int) -> None:
        n, nb = self.n, self.qp.nb
        nv, model, par = self.qp.nv, self.model, self.params
        V = ca.SX.sym("v", nv)
        S = ca.SX.sym("s", 2)
        X = ca.SX.sym("X", NX, n + 1)
        x0 = ca.SX.sym("x0", NX)
        d = ca.SX.sym("d", ND)
        yref = ca.SX.sym("yref", 2, n)
        uff = ca.SX.sym("uff", NU, n)
        uprev = ca.SX.sym("uprev", NU)
        wv = ca.SX.sym("w", 9)  # w_angle, w_k, w_rate, w_ff, rho, eps, th_min, th_max, k_floor
        block_of = np.repeat(np.arange(nb), self.qp.blocks)
        cost: Any = 0
        g = [X[:, 0] - x0]
        lbg: list[Any] = [0.0] * NX
        ubg: list[Any] = [0.0] * NX
        for k in range(n):
            j = int(block_of[k])
            u = V[NU * j : NU * j + NU]
            jp = int(block_of[k - 1]) if k > 0 else 0
            ua = uprev if k == 0 else V[NU * jp : NU * jp + NU] * U_SCALE
            g.append(model.F2(X[:, k], ua, u * U_SCALE, d) - X[:, k + 1])
            lbg += [0.0] * NX
            ubg += [0.0] * NX
            th = X[0, k + 1]
            K = k_star_sym(par, X[2, k + 1], X[3, k + 1])
            uprev_k = (
                uprev / U_SCALE
                if k == 0
                else V[NU * int(block_of[k - 1]) : NU * int(block_of[k - 1]) + NU]
            )
            cost += (
                wv[0] * (th - yref[0, k]) ** 2
                + wv[1] * (K - yref[1, k]) ** 2
                + wv[2] * ca.sumsqr(u - uprev_k)
                + wv[3] * ca.sumsqr(u - uff[:, k] / U_SCALE)
            )
            if k in set(self.qp.con_steps.tolist()):
                g += [th + S[0], th - S[0], K + S[1]]
                lbg += ["angle_min", -np.inf, "k_floor"]
                ubg += [np.inf, "angle_max", np.inf]
        cost = cost / n + (wv[4] * (S[0] + S[1]) + wv[5] * ca.sumsqr(S)) / n
        for j in range(nb):
            prev = uprev / U_SCALE if j == 0 else V[NU * (j - 1) : NU * j]
            g.append(V[NU * j : NU * j + NU] - prev)
            lbg += ["-slew"] * NU
            ubg += ["slew"] * NU
        z = ca.vertcat(V, S, ca.vec(X))
        p = ca.vertcat(x0, d, ca.vec(yref), ca.vec(uff), uprev, wv)
        nlp: dict[str, Any] = {"x": z, "f": cost, "g": ca.vertcat(*g), "p": p}
        opts: dict[str, Any] = {
            "ipopt.print_level": 0,
            "print_time": False,
            "ipopt.max_iter": max_iter,
            "ipopt.tol": 1e-8,
            "ipopt.sb": "yes",
        }
        self._ipopt = ca.nlpsol("mpc_nlp", "ipopt", nlp, opts)
        self._ipopt_lbg = lbg
        self._ipopt_ubg = ubg
        self._ipopt_nz = z.numel()

    def _optimise_ipopt(
        self,
        xm: Array,
        d: Array,
        ubuf: Array,
        ref: Trajectory,
        p_eq: Array,
        u_ff: Array,
        uprev: Array,
    ) -> tuple[QpSolution, QpData | None, Array | None]:
        if self._ipopt is None:  # pragma: no cover - built in __init__ for this mode
            raise InvalidInputError("options.mode", "IPOPT solver not built")
        import time

        w = self.weights
        X, U = self._linearisation(ref, p_eq, u_ff)
        yref = self._yref(ref).copy()
        data = self.qp.build(
            xm, d, ubuf, X, U, yref, u_ff[:, : self.n], uprev, w
        )  # for x0 (the dead-time prediction)
        x0 = data.x0
        sl = w.slew * self.dt / U_SCALE
        # the QP's weight vector starts with the nine entries the IPOPT problem takes
        wv = self.qp.weight_vector(w)[:9]
        named = {
            "angle_min": w.angle_min,
            "angle_max": w.angle_max,
            "k_floor": w.k_floor,
            "slew": sl,
            "-slew": -sl,
        }
        lbg = np.array([named[b] if isinstance(b, str) else b for b in self._ipopt_lbg])
        ubg = np.array([named[b] if isinstance(b, str) else b for b in self._ipopt_ubg])
        nv = self.qp.nv
        lbx = np.full(self._ipopt_nz, -np.inf)
        ubx = np.full(self._ipopt_nz, np.inf)
        lbx[:nv] = w.p_min / U_SCALE
        ubx[:nv] = w.p_max / U_SCALE
        lbx[nv : nv + 2] = 0.0
        Xg = X.copy()
        Xg[:, 0] = x0
        v0 = np.clip(
            U[:, np.cumsum((0,) + self.qp.blocks[:-1])].T.ravel() / U_SCALE, lbx[:nv], ubx[:nv]
        )
        z0 = np.concatenate([v0, np.zeros(2), Xg.T.ravel()])
        p = np.concatenate([x0, d, yref.T.ravel(), u_ff[:, : self.n].T.ravel(), uprev, wv])
        t0 = time.perf_counter()
        out = self._ipopt(x0=z0, p=p, lbx=lbx, ubx=ubx, lbg=lbg, ubg=ubg)
        dt = time.perf_counter() - t0
        raw = str(self._ipopt.stats().get("return_status", "unknown"))
        status = status_from_backend(raw, _IPOPT_STATUS)
        z = np.asarray(out["x"]).ravel()
        sol = QpSolution(
            status, z[: nv + 2], None, int(self._ipopt.stats().get("iter_count", 0)), raw, dt
        )
        self.diagnostics.solves += 1
        return sol, None, None
