"""The core CLI contract: JSON keys, exit codes, and every error path (one line, no traceback)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from hea_opt.cli.main import main

GOOD_TOML = """A1 = 5.8137e-8
A2 = 5.8137e-8
k1 = 1100.0
k2 = 1100.0
r = 0.019
x01 = 0.05969026041820607
x02 = 0.05969026041820607
a = 5.0
"""


def run(capsys: pytest.CaptureFixture[str], *argv: str) -> tuple[int, str, str]:
    code = main(list(argv))
    out, err = capsys.readouterr()
    return code, out, err


def test_solve_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, err = run(capsys, "solve", "--angle", "-30", "--stiffness", "0.2", "--json")
    assert code == 0 and err == ""
    obj = json.loads(out)
    assert set(obj) == {
        "status",
        "angle_deg",
        "stiffness_nm_per_rad",
        "torque_nm",
        "p1_kpa",
        "p2_kpa",
        "nearest",
        "params",
    }
    assert obj["status"] == "optimal" and obj["nearest"] is None and obj["params"] == "paper"
    assert obj["p1_kpa"] == pytest.approx(120.8, abs=0.05)
    assert obj["p2_kpa"] == pytest.approx(189.3, abs=0.05)


def test_solve_infeasible_exit_3_with_json(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys,
        "solve",
        "--angle",
        "-30",
        "--stiffness",
        "0.2",
        "--params",
        "paper-table1",
        "--json",
    )
    assert code == 3
    obj = json.loads(out)
    assert obj["status"] == "infeasible" and obj["p1_kpa"] is None and obj["p2_kpa"] is None
    assert set(obj["nearest"]) == {"angle_deg", "stiffness_nm_per_rad", "p1_kpa", "p2_kpa"}
    assert obj["nearest"]["angle_deg"] == pytest.approx(-10.92, abs=0.01)


def test_p_max_override(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(
        capsys, "solve", "--angle", "-30", "--stiffness", "0.2", "--p-max", "150", "--json"
    )
    assert code == 3 and json.loads(out)["nearest"]["p2_kpa"] == pytest.approx(150.0)


def test_solve_with_torque_and_file(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    f = tmp_path / "joint.toml"
    f.write_text(GOOD_TOML)
    code, out, _ = run(
        capsys,
        "solve",
        "--angle",
        "10",
        "--stiffness",
        "0.2",
        "--torque",
        "-0.05",
        "--params",
        str(f),
        "--json",
    )
    obj = json.loads(out)
    assert code == 0 and obj["params"] == str(f) and obj["torque_nm"] == -0.05


def test_envelope_negative_start_as_typed(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "envelope", "--angles", "-90:90:15", "--json")
    assert code == 0
    obj = json.loads(out)
    assert obj["angle_deg"] == [float(a) for a in range(-90, 91, 15)]
    assert len(obj["k_min"]) == len(obj["k_max"]) == 13
    assert obj["k_max"][6] == pytest.approx(0.7942, abs=1e-4)


def test_envelope_null_where_empty_and_files(
    capsys: pytest.CaptureFixture[str], tmp_path: Path
) -> None:
    png, csv = tmp_path / "env.png", tmp_path / "env.csv"
    code, out, _ = run(
        capsys,
        "envelope",
        "--angles",
        "-30:30:10",
        "--params",
        "paper-table1",
        "--json",
        "--plot",
        str(png),
        "--csv",
        str(csv),
    )
    obj = json.loads(out)
    assert code == 0
    assert obj["k_min"][0] is None and obj["k_max"][0] is None  # -30 deg is unreachable
    assert obj["k_min"][3] == pytest.approx(0.698, abs=5e-4)
    assert png.stat().st_size > 10_000
    lines = csv.read_text().splitlines()
    assert lines[0] == "angle_deg,k_min,k_max" and lines[1] == "-30,,"


def test_params_list_and_show(capsys: pytest.CaptureFixture[str]) -> None:
    code, out, _ = run(capsys, "params", "list")
    assert code == 0 and "paper-table1" in out and "paper " in out
    code, out, _ = run(capsys, "params", "show", "paper-table1", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["params"]["A1"] == 0.483e-8


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["solve", "--angle", "nan", "--stiffness", "0.2"], "angle"),
        (["solve", "--angle", "inf", "--stiffness", "0.2"], "angle"),
        (["solve", "--angle", "-inf", "--stiffness", "0.2"], "angle"),
        (["solve", "--angle", "abc", "--stiffness", "0.2"], "angle"),
        (["solve", "--angle", "1e308", "--stiffness", "0.2"], "angle"),
        (["solve", "--angle", "10", "--stiffness", "0.2", "--torque", "1e308"], "torque"),
        (["solve", "--angle", "10", "--stiffness", "NaN"], "stiffness"),
        (["solve", "--angle", "10", "--stiffness", "0.2", "--torque", "x"], "torque"),
        (["solve", "--angle", "10", "--stiffness", "0.2", "--p-max", "nan"], "p-max"),
        (["solve", "--angle", "10", "--stiffness", "0.2", "--p-max", "-5"], "p_max_kpa"),
        (["solve", "--angle", "10", "--stiffness", "0.2", "--params", "nope"], "params"),
        (["solve", "--stiffness", "0.2"], "--angle"),
        (["envelope", "--angles", "-90:90"], "angles"),
        (["envelope", "--angles", "-90:90:0"], "angles"),
        (["envelope", "--angles", "90:-90:5"], "angles"),
        (["envelope", "--angles", "a:b:c"], "angles"),
        (["envelope", "--angles", "-90:nan:5"], "angles"),
        (["envelope", "--torque", "inf"], "torque"),
        (["params", "show", "missing.toml"], "params"),
        (["frobnicate"], "frobnicate"),
    ],
)
def test_error_paths_exit_2_one_line(
    capsys: pytest.CaptureFixture[str], argv: list[str], field: str
) -> None:
    code, out, err = run(capsys, *argv)
    assert code == 2
    assert out == ""
    assert len(err.strip().splitlines()) == 1 and field in err
    assert "Traceback" not in err


@pytest.mark.parametrize(
    ("toml", "key"),
    [
        (GOOD_TOML + "bogus = 2.0\n", "bogus"),
        (GOOD_TOML.replace("k1 = 1100.0\n", ""), "k1"),
        (GOOD_TOML.replace("r = 0.019", "r = nan"), "r"),
        (GOOD_TOML.replace("r = 0.019", "r = -inf"), "r"),
        (GOOD_TOML.replace("a = 5.0", "a = 0.0"), "a"),
        (GOOD_TOML.replace("a = 5.0", 'a = "five"'), "a"),
    ],
)
def test_bad_param_files_exit_2(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, toml: str, key: str
) -> None:
    f = tmp_path / "j.toml"
    f.write_text(toml)
    for argv in (
        ["solve", "--angle", "0", "--stiffness", "0.2", "--params", str(f)],
        ["envelope", "--params", str(f)],
        ["params", "show", str(f)],
    ):
        code, out, err = run(capsys, *argv)
        assert code == 2 and out == ""
        assert f"j.toml.{key}" in err and len(err.strip().splitlines()) == 1


def test_console_script_never_shows_a_traceback(tmp_path: Path) -> None:
    for argv in (["solve", "--angle", "nan", "--stiffness", "0.1"], ["envelope", "--angles", "x"]):
        proc = subprocess.run(
            [sys.executable, "-m", "hea_opt.cli.main", *argv],
            capture_output=True,
            text=True,
            timeout=120,
        )
        assert proc.returncode == 2 and "Traceback" not in proc.stderr
        assert proc.stdout == ""


def test_reproduce_writes_figures(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    code, out, _ = run(capsys, "reproduce", "--out", str(tmp_path))
    assert code == 0
    assert "P1 = 1454.6 kPa, P2 = 2278.5 kPa" in out  # Table I literally
    assert "P1 = 120.8 kPa, P2 = 189.3 kPa" in out
    for name in (
        "fig6_pressures_paper.png",
        "envelope_paper.png",
        "fig6_pressures_paper_table1.png",
        "envelope_paper_table1.png",
    ):
        assert (tmp_path / name).stat().st_size > 10_000


def test_validation_does_not_rely_on_assert() -> None:
    # under python -O every assert is stripped; bad input must still be refused
    code = (
        "import math\n"
        "from hea_opt.model import PRESETS\n"
        "from hea_opt.model.solve import solve_pressures\n"
        "from hea_opt.errors import InvalidInputError\n"
        "try:\n"
        "    solve_pressures(PRESETS['paper'], math.nan, 0.2)\n"
        "except InvalidInputError as e:\n"
        "    print('refused', e.field)\n"
    )
    proc = subprocess.run(
        [sys.executable, "-O", "-c", code], capture_output=True, text=True, timeout=120
    )
    assert proc.stdout.strip() == "refused angle", proc.stderr
