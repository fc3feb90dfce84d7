"""Whole-product smoke runs: the quickstart's demo and the benchmark script's quick mode."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_demo_runs_and_writes_figures(tmp_path: Path) -> None:
    out = tmp_path / "demo"
    proc = subprocess.run(
        [sys.executable, "-m", "hea_opt.cli.main", "demo", "--out", str(out)],
        capture_output=True,
        text=True,
        timeout=900,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    assert "P1 = 120.8 kPa, P2 = 189.3 kPa" in proc.stdout
    pngs = sorted(p.name for p in out.glob("*.png"))
    assert "envelope_paper.png" in pngs and "fig6_pressures_paper.png" in pngs
    assert all((out / p).stat().st_size > 5000 for p in pngs)


@pytest.mark.slow
def test_benchmarks_quick_prints_every_figure_as_json() -> None:
    proc = subprocess.run(
        [sys.executable, str(ROOT / "benchmarks" / "run.py"), "--quick", "--json"],
        capture_output=True,
        text=True,
        timeout=900,
        env=dict(os.environ, MPLBACKEND="Agg"),
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    figures = json.loads(proc.stdout.strip().splitlines()[-1])
    expected = {
        "closed_form_points_per_s",
        "casadi_solve_us_median",
        "casadi_envelope_181_ms",
        "scipy_solve_us_median",
        "scipy_over_casadi_solve_ratio",
        "sim_realtime_factor",
        "plan_500_s",
        "plan_energy_saving_pct",
        "nmpc_step_ms_median",
        "nmpc_step_ms_p99",
        "ltv_step_ms_median",
        "dompc_step_ms_median",
        "dompc_over_nmpc_step_ratio",
        "loop_200hz_overrun_pct",
        "loop_200hz_jitter_ms_p99",
        "loop_1khz_overrun_pct",
    }
    missing = expected - set(figures)
    assert not missing, f"benchmark keys missing: {sorted(missing)}"
    for key in expected - {"dompc_step_ms_median", "dompc_over_nmpc_step_ratio"}:
        value = figures[key]
        assert isinstance(value, int | float) and value == value, f"{key} = {value!r}"
