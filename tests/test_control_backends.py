"""QP backends: OSQP and qrqp solve the same condensed QP; status mapping by name; the
NMPC's NLP solved by IPOPT and by converged SQP is one optimum."""

from __future__ import annotations

import math

import numpy as np
import pytest
from tolerances import TOL

from hea_opt.control.backends import OSQP_STATUS, FailingBackend, OsqpBackend
from hea_opt.control.nmpc import Nmpc
from hea_opt.errors import SolverError
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import get_preset
from hea_opt.status import Status, status_from_backend
from hea_opt.trajectory import Trajectory
from hea_opt.types import JointState

P = get_preset("paper")
DT = 0.01
N = 50


def _first_plan(backend: object) -> np.ndarray:
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    ref = Trajectory(t, np.radians(30.0) * np.minimum(t, 0.5), np.full(t.size, 0.25))
    p1, p2 = (float(v) for v in inverse_pressures(P, 0.0, 0.25))
    ctrl = Nmpc(P, rate_hz=1 / DT, horizon=N, jit=False, backend=backend, deadline=30.0)
    out = ctrl.step(JointState(t=0.0, angle=0.01, p1=p1, p2=p2), ref.window(0.0, N, DT))
    assert not out.fallback and out.status is Status.OPTIMAL
    assert ctrl.diagnostics.plan is not None
    return ctrl.diagnostics.plan


def test_qrqp_and_osqp_solve_the_same_qp() -> None:
    a = _first_plan("qrqp")
    b = _first_plan(OsqpBackend(eps_abs=1e-7, eps_rel=1e-7, max_iter=100000))
    assert np.ptp(a) > 1e4  # a real move, not a trivial answer
    assert np.abs(a - b).max() < TOL["mpc_qp_backends_pa"]


def test_osqp_status_names() -> None:
    assert status_from_backend("solved", OSQP_STATUS) is Status.OPTIMAL
    for name in (
        "solved inaccurate",
        "primal infeasible",
        "maximum iterations reached",
        "run time limit reached",
        "dual infeasible",
    ):
        assert not status_from_backend(name, OSQP_STATUS).ok
    with pytest.raises(SolverError):
        status_from_backend("something new", OSQP_STATUS)


def test_unknown_backend_status_becomes_fallback() -> None:
    """A status nobody mapped raises SolverError inside the solve; the step falls back."""
    t = np.arange(0.0, 1.0 + DT / 2, DT)
    ref = Trajectory(t, np.zeros(t.size), np.full(t.size, 0.3))
    ctrl = Nmpc(
        P, rate_hz=1 / DT, horizon=10, jit=False, backend=FailingBackend(status="solved but weird")
    )
    p1, p2 = (float(v) for v in inverse_pressures(P, 0.0, 0.3))
    out = ctrl.step(JointState(t=0.0, angle=0.0, p1=p1, p2=p2), ref.window(0.0, 10, DT))
    assert out.fallback and out.status is Status.NUMERICAL_ERROR
    assert math.isfinite(out.p1) and math.isfinite(out.p2)


def test_nmpc_ipopt_and_converged_sqp_find_the_same_optimum() -> None:
    """The NLP solved by IPOPT and by SQP iterations on condensed QPs: one optimum."""
    from hea_opt.control.backends import OsqpBackend

    t = np.arange(0.0, 1.0 + DT / 2, DT)
    ref = Trajectory(t, np.radians(20.0) * np.minimum(t / 0.5, 1.0), np.full(t.size, 0.2))
    p1, p2 = (float(v) for v in inverse_pressures(P, 0.0, 0.3))
    s = JointState(t=0.0, angle=0.02, p1=p1, p2=p2)
    ip = Nmpc(P, rate_hz=1 / DT, horizon=N, jit=False, mode="ipopt", deadline=60.0)
    sq = Nmpc(
        P,
        rate_hz=1 / DT,
        horizon=N,
        jit=False,
        mode="sqp",
        sqp_max_iter=50,
        sqp_tol=1e-9,
        deadline=60.0,
        backend=OsqpBackend(eps_abs=1e-9, eps_rel=1e-9, max_iter=200000),
    )
    a = ip.step(s, ref.window(0.0, N, DT))
    b = sq.step(s, ref.window(0.0, N, DT))
    assert a.status is Status.OPTIMAL and b.status is Status.OPTIMAL
    assert ip.diagnostics.plan is not None and sq.diagnostics.plan is not None
    diff = np.abs(ip.diagnostics.plan - sq.diagnostics.plan).max()
    assert np.ptp(ip.diagnostics.plan) > 2e4  # a real move
    assert diff < TOL["mpc_nlp_pa"]


def test_backend_that_raises_becomes_fallback() -> None:
    class Raising(OsqpBackend):
        def solve(self):  # type: ignore[no-untyped-def]
            self.calls += 1
            raise RuntimeError("solver crashed")

    t = np.arange(0.0, 1.0 + DT / 2, DT)
    ref = Trajectory(t, np.zeros(t.size), np.full(t.size, 0.3))
    backend = Raising()
    ctrl = Nmpc(P, rate_hz=1 / DT, horizon=10, jit=False, backend=backend)
    p1, p2 = (float(v) for v in inverse_pressures(P, 0.0, 0.3))
    out = ctrl.step(JointState(t=0.0, angle=0.0, p1=p1, p2=p2), ref.window(0.0, 10, DT))
    assert backend.calls == 1
    assert out.fallback and out.status is Status.NUMERICAL_ERROR
    assert P.p_min <= out.p1 <= P.p_max and P.p_min <= out.p2 <= P.p_max


def test_a_solve_with_non_finite_duals_is_not_found() -> None:
    # the duals seed the next warm start: NaN there would poison the following solve
    import numpy as np

    from hea_opt.control.backends import QpSolution
    from hea_opt.status import Status

    x = np.zeros(3)
    ok = QpSolution(Status.OPTIMAL, x, np.zeros(2), 5, "solved", 1e-4)
    bad_y = QpSolution(Status.OPTIMAL, x, np.array([0.0, np.nan]), 5, "solved", 1e-4)
    no_y = QpSolution(Status.OPTIMAL, x, None, 5, "solved", 1e-4)
    assert ok.found and no_y.found and not bad_y.found
