"""The reliability figures (benchmarks/bench_reliability.py), parts 1 and 2, as a test.

Every bad input must be refused naming its field and every injected fault must end
in the safe state with the log whole.
"""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

_PATH = Path(__file__).resolve().parents[1] / "benchmarks" / "bench_reliability.py"
_spec = importlib.util.spec_from_file_location("bench_reliability", _PATH)
if _spec is None or _spec.loader is None:
    raise ImportError(_PATH)
bench = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(bench)


@pytest.mark.slow
def test_reliability_figures_bad_inputs_and_faults() -> None:
    bad = bench.bad_inputs(quick=True)
    assert bad["bad_inputs_tried"] > 600
    assert bad["bad_inputs_failed"] == []
    assert bad["bad_inputs_refused_named"] == bad["bad_inputs_tried"]
    faults = bench.faults(quick=True)
    assert faults["faults_failed"] == []
    assert faults["faults_safe_and_logged"] == faults["faults_injected"]
    assert len(faults["fault_kinds"]) >= 9
