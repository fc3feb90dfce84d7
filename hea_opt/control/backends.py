"""QP backends behind one small interface, and a failing one for tests.

A backend is set up once with the QP's sparsity pattern and values, then only its
vectors and matrix values are updated (``update``), warm-started from the previous
answer, and solved. Every backend maps its status to :class:`~hea_opt.status.Status`
by name (unknown names raise :class:`~hea_opt.errors.SolverError`).

* :class:`OsqpBackend` -- OSQP 1.x (default).
* :class:`QrqpBackend` -- CasADi's active-set ``qrqp`` on the same (small, dense) QP.
* :class:`FailingBackend` -- returns a chosen status and x (e.g. "solved" with NaN),
  optionally only on some calls, delegating the others to a real backend; counts calls.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any, Protocol

import numpy as np
import scipy.sparse as sp
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.status import Status, status_from_backend

Array = NDArray[np.float64]

#: OSQP 1.x status strings -> Status. Only "solved" may become a command.
OSQP_STATUS = {
    "solved": Status.OPTIMAL,
    "solved inaccurate": Status.NUMERICAL_ERROR,
    "primal infeasible": Status.INFEASIBLE,
    "primal infeasible inaccurate": Status.INFEASIBLE,
    "dual infeasible": Status.INFEASIBLE,
    "dual infeasible inaccurate": Status.INFEASIBLE,
    "maximum iterations reached": Status.MAX_ITERATIONS,
    "run time limit reached": Status.TIME_LIMIT,
    "problem non convex": Status.NUMERICAL_ERROR,
    "interrupted": Status.NUMERICAL_ERROR,
    "unsolved": Status.NUMERICAL_ERROR,
}

#: qrqp return statuses -> Status.
QRQP_STATUS = {
    "SOLVER_RET_SUCCESS": Status.OPTIMAL,
    "SOLVER_RET_LIMITED": Status.MAX_ITERATIONS,
    "SOLVER_RET_NAN": Status.NON_FINITE,
    "SOLVER_RET_INFEASIBLE": Status.INFEASIBLE,
    "SOLVER_RET_UNKNOWN": Status.NUMERICAL_ERROR,
    "Maximum number of iterations reached": Status.MAX_ITERATIONS,
    "Failed to calculate search direction": Status.NUMERICAL_ERROR,
    "Failed to compute dual step": Status.NUMERICAL_ERROR,
}


@dataclass(frozen=True)
class QpSolution:
    """One QP answer. ``x`` is None unless the backend returned an array."""

    status: Status
    x: Array | None
    y: Array | None
    iterations: int
    raw_status: str
    solve_time: float

    @property
    def found(self) -> bool:
        """Optimal and every entry finite (the duals too: they seed the next warm start)."""
        return (
            self.status is Status.OPTIMAL
            and self.x is not None
            and bool(np.all(np.isfinite(self.x)))
            and (self.y is None or bool(np.all(np.isfinite(self.y))))
        )


class QpBackend(Protocol):
    """What the MPCs need from a QP solver: min 1/2 x'Px + q'x s.t. l <= Ax <= u."""

    calls: int

    def setup(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array) -> None: ...

    def update(self, q: Array, l: Array, u: Array, Px: Array, Ax: Array) -> None: ...

    def warm_start(self, x: Array, y: Array | None) -> None: ...

    def cold_start(self) -> None: ...

    def solve(self) -> QpSolution: ...


class OsqpBackend:
    """OSQP, set up once; ``update`` changes q, l, u and the values of P and A in place.

    Parameters
    ----------
    eps_abs, eps_rel
        Termination tolerances.
    max_iter
        Iteration cap.
    time_limit
        Wall-time cap of one solve [s] (None: none).
    check_termination
        Check the termination criteria every this many iterations.
    scaling
        Ruiz equilibration passes, redone on every matrix update (OSQP's default 10
        costs about 40 us per update here; 5 gives the same iterations and answers on
        the MPC QPs, and termination is on the unscaled residuals either way).
    """

    def __init__(
        self,
        eps_abs: float = 1e-4,
        eps_rel: float = 1e-4,
        max_iter: int = 4000,
        time_limit: float | None = None,
        check_termination: int = 5,
        scaling: int = 5,
    ) -> None:
        self.settings = dict(
            eps_abs=eps_abs,
            eps_rel=eps_rel,
            max_iter=max_iter,
            check_termination=check_termination,
            polishing=False,
            warm_starting=True,
            verbose=False,
            adaptive_rho=True,
            scaling=scaling,
        )
        if time_limit is not None:
            self.settings["time_limit"] = float(time_limit)
        self._solver: object | None = None
        self.calls = 0

    def setup(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array) -> None:
        import osqp

        solver = osqp.OSQP()
        inf = float(solver.constant("OSQP_INFTY"))
        solver.setup(P, q, A, np.maximum(l, -inf), np.minimum(u, inf), **self.settings)
        self._solver = solver
        self._inf = inf
        self._n = P.shape[0]
        self._m = A.shape[0]
        self._lbuf = np.empty(self._m)
        self._ubuf = np.empty(self._m)
        # The public wrapper's update()/solve() cost tens of microseconds of Python per
        # call (derivative caches, an info namespace); the extension object underneath
        # does the same work directly. Fall back to the wrapper if it is not there.
        ext = getattr(solver, "_solver", None)
        self._ext = (
            ext
            if all(
                hasattr(ext, a)
                for a in ("update_data_vec", "update_data_mat", "solve", "info", "solution")
            )
            else None
        )

    def _s(self) -> Any:
        if self._solver is None:
            raise InvalidInputError("backend", "setup() must be called before use")
        return self._solver

    def update(self, q: Array, l: Array, u: Array, Px: Array, Ax: Array) -> None:
        s = self._s()
        if self._lbuf.shape != l.shape or self._ubuf.shape != u.shape:
            self._lbuf = np.empty(l.shape)
            self._ubuf = np.empty(u.shape)
        l = np.maximum(l, -self._inf, out=self._lbuf)
        u = np.minimum(u, self._inf, out=self._ubuf)
        if self._ext is not None:
            self._ext.update_data_vec(q=q, l=l, u=u)
            self._ext.update_data_mat(P_x=Px, P_i=None, A_x=Ax, A_i=None)
        else:
            s.update(q=q, l=l, u=u, Px=Px, Ax=Ax)

    def warm_start(self, x: Array, y: Array | None) -> None:
        if y is None:
            self._s().warm_start(x=x)
        else:
            self._s().warm_start(x=x, y=y)

    def cold_start(self) -> None:
        # OSQP 1.x: zero primal and dual iterates (a poisoned warm start is forgotten)
        self._s().warm_start(x=np.zeros(self._n), y=np.zeros(self._m))

    def solve(self) -> QpSolution:
        self.calls += 1
        s = self._s()
        t0 = time.perf_counter()
        if self._ext is not None:
            self._ext.solve()
            info, sol = self._ext.info, self._ext.solution
            xs, ys = sol.x, sol.y
        else:
            res = s.solve(raise_error=False)
            info, xs, ys = res.info, res.x, res.y
        dt = time.perf_counter() - t0
        raw = str(info.status)
        status = status_from_backend(raw, OSQP_STATUS)
        x = None if xs is None else np.array(xs, dtype=float)
        y = None if ys is None else np.array(ys, dtype=float)
        return QpSolution(status, x, y, int(info.iter), raw, dt)


class QrqpBackend:
    """CasADi's ``qrqp`` active-set solver on the same QP (dense, small)."""

    def __init__(self, max_iter: int = 100) -> None:
        self.max_iter = max_iter
        self.calls = 0
        self._solver: Any = None
        self._x0: Array | None = None
        self._lam: Array | None = None

    def setup(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array) -> None:
        import casadi as ca

        Pf = sp.triu(P).tocsc()
        Pf = (Pf + sp.triu(Pf, 1).T).tocsc()
        self._P_full_pattern = Pf
        self._P_up = P.copy()
        self._A = A.copy()
        h_sp = ca.Sparsity(Pf.shape[0], Pf.shape[1], Pf.indptr.tolist(), Pf.indices.tolist())
        a_sp = ca.Sparsity(A.shape[0], A.shape[1], A.indptr.tolist(), A.indices.tolist())
        opts = {
            "max_iter": self.max_iter,
            "print_iter": False,
            "print_header": False,
            "print_info": False,
            "error_on_fail": False,
        }
        self._solver = ca.conic("qp", "qrqp", {"h": h_sp, "a": a_sp}, opts)
        self._q, self._l, self._u = q.copy(), l.copy(), u.copy()

    def update(self, q: Array, l: Array, u: Array, Px: Array, Ax: Array) -> None:
        self._q, self._l, self._u = q.copy(), l.copy(), u.copy()
        self._P_up.data[:] = Px
        self._A.data[:] = Ax

    def warm_start(self, x: Array, y: Array | None) -> None:
        self._x0 = x
        self._lam = y

    def cold_start(self) -> None:
        self._x0 = None
        self._lam = None

    def solve(self) -> QpSolution:
        if self._solver is None:
            raise InvalidInputError("backend", "setup() must be called before use")
        self.calls += 1
        Pf = (self._P_up + sp.triu(self._P_up, 1).T).tocsc()
        n = Pf.shape[0]
        big = 1e19
        args = dict(
            h=Pf.toarray(),
            g=self._q,
            a=self._A.toarray(),
            lba=np.maximum(self._l, -big),
            uba=np.minimum(self._u, big),
            lbx=-np.inf * np.ones(n),
            ubx=np.inf * np.ones(n),
        )
        if self._x0 is not None:
            args["x0"] = self._x0
        t0 = time.perf_counter()
        out = self._solver(**args)
        dt = time.perf_counter() - t0
        stats = self._solver.stats()
        raw = str(stats.get("return_status", "SOLVER_RET_UNKNOWN"))
        if stats.get("success", False):
            status = Status.OPTIMAL
        else:
            status = status_from_backend(raw, QRQP_STATUS)
        x = np.asarray(out["x"]).ravel()
        y = np.asarray(out["lam_a"]).ravel()
        return QpSolution(status, x, y, int(stats.get("iter_count", -1)), raw, dt)


class FailingBackend:
    """A test double: fails on chosen calls with a chosen status and x; counts calls.

    Parameters
    ----------
    status
        Backend status name it reports on failing calls, e.g. ``"solved"`` (with a NaN
        x: the nastiest case) or ``"primal infeasible"``. Mapped like OSQP's.
    x
        What it returns as x on failing calls: ``"nan"``, ``"huge"`` (2.1e9, as OSQP
        returned on an infeasible problem) or an array.
    fail_on
        Which calls (1-based) fail; None means every call. Or a predicate on the call number.
    inner
        Real backend for the calls that do not fail (default :class:`OsqpBackend`).
    """

    def __init__(
        self,
        status: str = "solved",
        x: str | Array = "nan",
        fail_on: Iterable[int] | Callable[[int], bool] | None = None,
        inner: QpBackend | None = None,
    ) -> None:
        self.status_name = status
        self.x_kind = x
        if fail_on is None:
            self._fails: Callable[[int], bool] = lambda i: True
        elif callable(fail_on):
            self._fails = fail_on
        else:
            calls = set(fail_on)
            self._fails = lambda i: i in calls
        self.inner: QpBackend = inner if inner is not None else OsqpBackend()
        self.calls = 0
        self.failed_calls: list[int] = []
        self.warm_starts = 0
        self.cold_starts = 0
        self._n = 0

    def setup(self, P: sp.csc_matrix, q: Array, A: sp.csc_matrix, l: Array, u: Array) -> None:
        self._n = P.shape[0]
        self.inner.setup(P, q, A, l, u)

    def update(self, q: Array, l: Array, u: Array, Px: Array, Ax: Array) -> None:
        self.inner.update(q, l, u, Px, Ax)

    def warm_start(self, x: Array, y: Array | None) -> None:
        self.warm_starts += 1
        self.inner.warm_start(x, y)

    def cold_start(self) -> None:
        self.cold_starts += 1
        self.inner.cold_start()

    def solve(self) -> QpSolution:
        self.calls += 1
        if not self._fails(self.calls):
            return self.inner.solve()
        self.failed_calls.append(self.calls)
        if isinstance(self.x_kind, str):
            fill = {"nan": math.nan, "huge": 2.1e9, "inf": math.inf}[self.x_kind]
            x = np.full(self._n, fill)
        else:
            x = np.asarray(self.x_kind, dtype=float)
        status = status_from_backend(self.status_name, OSQP_STATUS)
        return QpSolution(status, x, None, 0, self.status_name, 0.0)
