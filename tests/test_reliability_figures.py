"""The reliability figures (benchmarks/bench_reliability.py), parts 1 and 2, as a test.

Every bad input must be refused naming its field and every injected fault must end
in the safe state with the log whole. Inputs the package does not yet handle as
promised are listed in KNOWN_BAD: each runs on its own as a strict xfail (it turns
into a failure once fixed, so the entry gets removed), and the main test checks all
the others.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_reliability.py"
_spec = importlib.util.spec_from_file_location("bench_reliability", _PATH)
assert _spec is not None and _spec.loader is not None
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)

#: bad input -> what the package does instead of refusing it naming the field
KNOWN_BAD = {
    "API Trajectory t=str": "ValueError from np.asarray, not InvalidInputError",
    "API Trajectory t=[str]": "ValueError from np.asarray, not InvalidInputError",
    "API Trajectory angle=str": "ValueError from np.asarray, not InvalidInputError",
    "API Trajectory angle=[str]": "ValueError from np.asarray, not InvalidInputError",
    "API Trajectory stiffness=str": "ValueError from np.asarray, not InvalidInputError",
    "API Trajectory stiffness=[str]": "ValueError from np.asarray, not InvalidInputError",
    "API Waypoints angle=None": "a required field given as None is accepted",
    "API Waypoints stiffness=None": "a required field given as None is accepted",
    "API Trajectory.from_csv p1 without p2": "a p1_kpa column without p2_kpa is silently dropped",
    "CLI step-test --stiffness 1e9": "refused naming angles[0], not stiffness",
    "CLI rig-emulator --host 999.1.1.1": "refused naming port, not host",
}


@pytest.mark.slow
def test_reliability_figures_bad_inputs_and_faults() -> None:
    bad = bench.bad_inputs(quick=True, skip=set(KNOWN_BAD))
    assert bad["bad_inputs_tried"] > 600
    assert bad["bad_inputs_failed"] == []
    assert bad["bad_inputs_refused_named"] == bad["bad_inputs_tried"]
    faults = bench.faults(quick=True)
    assert faults["faults_failed"] == []
    assert faults["faults_safe_and_logged"] == faults["faults_injected"]
    assert len(faults["fault_kinds"]) >= 9


@pytest.mark.parametrize(
    "name",
    [pytest.param(n, marks=pytest.mark.xfail(strict=True, reason=r)) for n, r in KNOWN_BAD.items()],
)
def test_known_bad_input_is_refused_naming_the_field(name: str) -> None:
    r = bench.bad_inputs(quick=True, only={name})
    assert r["bad_inputs_tried"] == 1  # the case exists under this name
    assert r["bad_inputs_refused_named"] == 1, r["bad_inputs_failed"]
