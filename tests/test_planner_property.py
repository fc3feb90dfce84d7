"""Hypothesis over the waypoint space: every plan is within the limits and honest."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import stiffness_band
from hea_opt.model.params import PRESETS
from hea_opt.planner import PlanConfig, Waypoints, plan

PARAMS = PRESETS["paper"]

waypoint = st.tuples(
    st.floats(-100.0, 100.0),  # deg: outside the default limits sometimes
    st.floats(0.0, 1.0),  # N m/rad: above the top edge sometimes
)


@settings(max_examples=8, deadline=None)
@given(st.lists(waypoint, min_size=2, max_size=4), st.sampled_from([300.0, 1500.0, 3000.0]))
def test_any_waypoints_give_a_sound_plan(points: list[tuple[float, float]], slew: float) -> None:
    n = len(points)
    t = 0.4 * np.arange(n)
    wp = Waypoints.from_degrees(t, [p[0] for p in points], [p[1] for p in points])
    r = plan(PARAMS, wp, PlanConfig(slew_kpa_per_s=slew))
    tr = r.trajectory
    assert tr.p1 is not None and tr.p2 is not None
    for p in (tr.p1, tr.p2):
        assert np.all(np.isfinite(p))
        assert p.min() >= PARAMS.p_min and p.max() <= PARAMS.p_max
        assert np.all(np.abs(np.diff(p)) <= slew * 1e3 * np.diff(tr.t))
    assert np.degrees(tr.angle).max() <= 90.0 + 1e-6
    assert np.degrees(tr.angle).min() >= -90.0 - 1e-6
    moved = {m.index for m in r.moved}
    for i, (a, k) in enumerate(points):
        lo, hi = stiffness_band(PARAMS, math.radians(a))
        inside = abs(a) <= 90.0 and bool(np.isfinite(lo)) and lo - 1e-9 <= k <= hi + 1e-9
        # a waypoint outside the envelope or the limits is always reported as moved
        if not inside:
            assert i in moved
    # everything not moved or missed is met within its band at its node
    for i in range(n):
        if i in r.missed:
            continue
        j = int(np.argmin(np.abs(tr.t - r.waypoints.t[i])))
        assert abs(tr.angle[j] - r.waypoints.angle[i]) <= math.radians(0.5) * (1 + 1e-3)
        assert abs(tr.stiffness[j] - r.waypoints.stiffness[i]) <= 0.02 * (1 + 1e-3)
    assert r.feasible == (not r.moved and not r.missed)


@settings(max_examples=30, deadline=None)
@given(
    st.lists(st.floats(allow_nan=True, allow_infinity=True), min_size=6, max_size=6),
    st.integers(0, 5),
    st.sampled_from([math.nan, math.inf, -math.inf]),
)
def test_non_finite_waypoints_always_refused(values: list[float], where: int, bad: float) -> None:
    values = list(values)
    values[where] = bad
    try:
        Waypoints.from_degrees([0.0, 1.0], values[0:2], values[2:4], values[4:6])
    except InvalidInputError:
        return
    raise AssertionError("a non-finite waypoint was accepted")
