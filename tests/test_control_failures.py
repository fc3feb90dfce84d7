"""Promise 2 for the MPCs: a failed solve never becomes a command.

A failing backend (``FailingBackend``: "solved" with NaN, infeasible with a 2.1e9
iterate, chosen calls only) and a real OSQP fed a NaN cost vector; the commands are
checked independently against the bounds and the slew limit on every step.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from tolerances import TOL

from hea_opt.control.backends import FailingBackend, OsqpBackend
from hea_opt.control.base import ControlOutput
from hea_opt.control.ltv import LtvMpc
from hea_opt.control.nmpc import Nmpc
from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import get_preset
from hea_opt.sim import Plant, PlantConfig
from hea_opt.status import Status
from hea_opt.trajectory import Trajectory
from hea_opt.types import JointState

P = get_preset("paper")
RATE = 100.0
DT = 1.0 / RATE
N = 10
SLEW = 2.0e6  # QpWeights default [Pa/s]


def reference(duration: float = 2.0, with_ff: bool = False) -> Trajectory:
    t = np.arange(0.0, duration + DT / 2, DT)
    ang = np.radians(20.0) * np.sin(2 * np.pi * t / 2.0)
    k = 0.25 + 0.05 * np.sin(2 * np.pi * t / 1.5)
    if not with_ff:
        return Trajectory(t, ang, k)
    p1, p2 = inverse_pressures(P, ang, k)
    return Trajectory(t, ang, k, np.asarray(p1), np.asarray(p2))


def make(cls: type = LtvMpc, **opts: object) -> LtvMpc:
    return cls(P, rate_hz=RATE, horizon=N, jit=False, **opts)  # type: ignore[no-any-return]


def run(ctrl: LtvMpc, ref: Trajectory, steps: int, seed: int = 0) -> list[ControlOutput]:
    plant = Plant(P, config=PlantConfig(), seed=seed)
    p1, p2 = inverse_pressures(P, ref.angle[0], ref.stiffness[0])
    plant.reset(theta=None, p1=float(p1), p2=float(p2))
    outs = []
    for _ in range(steps):
        s = plant.read()
        out = ctrl.step(s, ref.window(s.t, N, DT))
        outs.append(out)
        plant.advance(out.p1, out.p2, DT)
    return outs


def check_commands(outs: list[ControlOutput], first: tuple[float, float] | None = None) -> None:
    """Independent check of every command: finite, within bounds, within the slew."""
    tol = TOL["mpc_limit_pa"]
    prev = None if first is None else np.array(first)
    for i, o in enumerate(outs):
        u = np.array([o.p1, o.p2])
        assert np.all(np.isfinite(u)), i
        assert np.all(u >= P.p_min - tol) and np.all(u <= P.p_max + tol), (i, u)
        if prev is not None:
            assert np.all(np.abs(u - prev) <= SLEW * DT + tol), (i, u, prev)
        prev = u


@pytest.mark.parametrize("cls", [LtvMpc, Nmpc])
def test_solved_with_nan_becomes_fallback(cls: type) -> None:
    backend = FailingBackend(status="solved", x="nan", fail_on={5, 6, 7})
    outs = run(make(cls, backend=backend), reference(), 20)
    check_commands(outs)
    for i, o in enumerate(outs):
        if i + 1 in (5, 6, 7):  # solve calls are 1-based, one per step in these modes
            assert o.fallback and o.status is Status.NON_FINITE
        else:
            assert not o.fallback and o.status is Status.OPTIMAL
    assert backend.calls == 20


def test_infeasible_with_huge_iterate_becomes_fallback() -> None:
    backend = FailingBackend(status="primal infeasible", x="huge", fail_on={3})
    outs = run(make(backend=backend), reference(), 6)
    check_commands(outs)
    assert outs[2].fallback and outs[2].status is Status.INFEASIBLE
    assert max(abs(o.p1) for o in outs) < 1e6


def test_fallback_is_the_previous_plan_shifted() -> None:
    backend = FailingBackend(fail_on={8})
    ctrl = make(backend=backend)
    ref = reference()
    plant = Plant(P, config=PlantConfig(), seed=0)
    plant.reset(theta=None, p1=150e3, p2=150e3)
    plan = None
    for i in range(8):
        s = plant.read()
        out = ctrl.step(s, ref.window(s.t, N, DT))
        if i == 6:
            assert ctrl.diagnostics.plan is not None
            plan = ctrl.diagnostics.plan.copy()
            last = np.array([out.p1, out.p2])
        plant.advance(out.p1, out.p2, DT)
    assert plan is not None and out.fallback
    expected = plan[:, 1]
    # the shifted plan is used because it is within the limits of the last command
    assert np.all(np.abs(expected - last) <= SLEW * DT)
    np.testing.assert_allclose([out.p1, out.p2], expected, rtol=0, atol=1e-9)


def test_fallback_without_plan_is_feedforward_slew_limited() -> None:
    ref = reference(with_ff=True)
    ctrl = make(backend=FailingBackend(fail_on={1}))
    s = JointState(t=0.0, angle=0.0, p1=0.0, p2=0.0)
    out = ctrl.step(s, ref.window(0.0, N, DT))
    assert out.fallback
    # feedforward = the reference's own p1/p2 at t = 0, slew-limited from 0 kPa (the
    # measured pressures count as the last command)
    ff = np.array([ref.p1[0], ref.p2[0]])  # type: ignore[index]
    expected = np.clip(ff, 0.0 - SLEW * DT, 0.0 + SLEW * DT)
    np.testing.assert_allclose([out.p1, out.p2], expected, atol=1e-9)


def test_warm_start_reset_after_failure_and_recovery() -> None:
    backend = FailingBackend(status="solved", x="nan", fail_on=set(range(10, 15)))
    ctrl = make(backend=backend)
    ref = reference()
    outs_ok = run(make(), ref, 60)
    outs = []
    plant = Plant(P, config=PlantConfig(), seed=0)
    p1, p2 = inverse_pressures(P, ref.angle[0], ref.stiffness[0])
    plant.reset(theta=None, p1=float(p1), p2=float(p2))
    warm, cold = [], []
    for _ in range(60):
        s = plant.read()
        out = ctrl.step(s, ref.window(s.t, N, DT))
        warm.append(backend.warm_starts)
        cold.append(backend.cold_starts)
        outs.append(out)
        plant.advance(out.p1, out.p2, DT)
    # call 10 (step index 9) is the first failure: the warm start is reset there ...
    assert cold[9] == cold[8] + 1
    # ... so the solves after a failure are not warm-started from the failed answer
    assert warm[10] == warm[9] and warm[14] == warm[13]
    # and once a solve succeeds again, warm starts resume
    assert warm[20] > warm[15]
    check_commands(outs)
    assert all(o.fallback for o in outs[9:14])
    assert not any(o.fallback for o in outs[14:])
    assert all(o.status is Status.OPTIMAL for o in outs[14:])
    # recovered: the last commands agree with an undisturbed run
    for a, b in zip(outs[-5:], outs_ok[-5:], strict=True):
        assert abs(a.p1 - b.p1) < 2e3 and abs(a.p2 - b.p2) < 2e3


class NanCostOsqp(OsqpBackend):
    """A real OSQP whose cost vector gets one NaN on chosen calls (RELIABILITY.md)."""

    def __init__(self, bad: set[int]) -> None:
        super().__init__(time_limit=1.0)
        self.bad = bad
        self.updates = 0

    def update(self, q, l, u, Px, Ax):  # type: ignore[no-untyped-def]
        self.updates += 1
        if self.updates in self.bad:
            q = q.copy()
            q[0] = math.nan
        super().update(q, l, u, Px, Ax)


def test_real_osqp_with_nan_cost_never_commands_and_recovers() -> None:
    backend = NanCostOsqp(bad={6})
    outs = run(make(backend=backend), reference(), 30)
    check_commands(outs)
    # update k is for step k (the setup happened at construction); step 6 is index 5
    assert outs[5].fallback and outs[5].status is not Status.OPTIMAL
    assert not any(o.fallback for o in outs[7:])


def test_fault_after_consecutive_failures() -> None:
    ctrl = make(backend=FailingBackend(), max_failures=3)
    outs = run(ctrl, reference(), 6)
    check_commands(outs)
    assert [o.fault for o in outs] == [False, False, True, True, True, True]
    assert all(o.fallback for o in outs)
    assert ctrl.diagnostics.failures == 6


def test_deadline_overrun_sends_fallback_and_counts() -> None:
    class JumpClock:
        """Each call advances 4 ms: the deadline check sees 4 ms > 3 ms."""

        def __init__(self) -> None:
            self.t = 0.0

        def __call__(self) -> float:
            self.t += 0.004
            return self.t

    backend = FailingBackend(fail_on=set())
    ctrl = make(backend=backend, deadline=0.003, clock=JumpClock())
    outs = run(ctrl, reference(), 5)
    check_commands(outs)
    assert all(o.fallback and o.status is Status.TIME_LIMIT for o in outs)
    assert ctrl.diagnostics.overruns == 5
    # a late but valid answer does not poison the warm start: it is not reset
    assert backend.cold_starts == 0


def test_non_finite_measurement_refused_before_any_solve() -> None:
    backend = FailingBackend(fail_on=set())
    ctrl = make(backend=backend)
    ref = reference()
    for field in ("angle", "p1", "p2"):
        kw = {"t": 0.0, "angle": 0.0, "p1": 1e5, "p2": 1e5, field: math.nan}
        with pytest.raises(InvalidInputError, match=f"state.{field}"):
            ctrl.step(JointState(**kw), ref.window(0.0, N, DT))
    assert backend.calls == 0


def test_unknown_or_bad_options_refused() -> None:
    with pytest.raises(InvalidInputError, match="options.bogus"):
        make(bogus=1)
    with pytest.raises(InvalidInputError, match="options.max_failures"):
        make(max_failures=0)
    with pytest.raises(InvalidInputError, match="options.backend"):
        make(backend="gurobi")
    with pytest.raises(InvalidInputError, match="options.mode"):
        make(Nmpc, mode="fast")
    with pytest.raises(InvalidInputError, match="horizon"):
        LtvMpc(P, rate_hz=RATE, horizon=1)


@settings(max_examples=15, deadline=None)
@given(
    fails=st.sets(st.integers(min_value=1, max_value=25), max_size=12),
    kind=st.sampled_from(
        [
            ("solved", "nan"),
            ("solved", "inf"),
            ("primal infeasible", "huge"),
            ("maximum iterations reached", "huge"),
            ("solved", "huge"),
        ]
    ),
)
def test_any_failure_pattern_gives_finite_bounded_commands(
    fails: set[int], kind: tuple[str, str]
) -> None:
    backend = FailingBackend(status=kind[0], x=kind[1], fail_on=fails)
    outs = run(make(backend=backend), reference(), 25)
    check_commands(outs)
    for i, o in enumerate(outs):
        assert o.fallback == (i + 1 in fails)


_SHARED: dict[str, LtvMpc] = {}


@settings(max_examples=40, deadline=None)
@given(
    angle=st.floats(-100.0, 100.0),
    k=st.floats(0.0, 0.9),
    th_meas=st.floats(-120.0, 120.0),
    p1=st.floats(0.0, 4e5),
    p2=st.floats(0.0, 4e5),
    steps=st.integers(1, 4),
)
def test_any_valid_input_gives_finite_bounded_commands(
    angle: float, k: float, th_meas: float, p1: float, p2: float, steps: int
) -> None:
    """Totality over the valid input ranges, including infeasible targets (beyond the
    envelope, K above what 0 kPa gives) and measurements outside the bounds."""
    ctrl = _SHARED.setdefault("ltv", make())
    ctrl.reset()
    t = np.arange(0.0, 1.0, DT)
    ref = Trajectory(t, np.full(t.size, math.radians(angle)), np.full(t.size, k))
    outs = []
    for i in range(steps):
        s = JointState(t=i * DT, angle=math.radians(th_meas), p1=p1, p2=p2)
        outs.append(ctrl.step(s, ref.window(i * DT, N, DT)))
    check_commands(outs)
