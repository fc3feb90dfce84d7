"""The simulator's CLI and the params TOML with a [plant] table."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from hea_opt.cli.main import main
from hea_opt.errors import InvalidInputError
from hea_opt.model.params import PRESETS
from hea_opt.sim import PlantConfig, load_plant_config, plant_toml

P = PRESETS["paper"]


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_push_test_json(capsys) -> None:
    assert main(["push-test", "--stiffness", "0.2", "--trials", "2", "--push-deg", "5,15",
                 "--json"]) == 0
    out = _json(capsys)
    assert out["stiffness_cmd"] == 0.2
    assert [r["push_deg"] for r in out["rows"]] == [5.0, 15.0]
    for row in out["rows"]:
        assert set(row) >= {"push_deg", "force_n_mean", "force_n_sd", "stiffness_mean",
                            "stiffness_sd"}
        assert row["stiffness_mean"] == pytest.approx(0.2, rel=0.03)


def test_step_test_takes_negative_lists_as_typed(capsys, tmp_path: Path) -> None:
    png = tmp_path / "fig7.png"
    assert main(["step-test", "--stiffness", "0.1", "--angles", "-90,-60,30", "--trials", "1",
                 "--json", "--plot", str(png)]) == 0
    out = _json(capsys)
    assert [r["cmd_deg"] for r in out["rows"]] == [-90.0, -60.0, 30.0]
    for row in out["rows"]:
        assert set(row) >= {"cmd_deg", "measured_deg_mean", "measured_deg_sd"}
        assert abs(row["measured_deg_mean"] - row["cmd_deg"]) < 0.5
    assert png.stat().st_size > 0


def test_step_test_table_and_hysteresis_flag(capsys) -> None:
    assert main(["step-test", "--stiffness", "0.1", "--angles", "90", "--trials", "1",
                 "--hysteresis", "on"]) == 0
    text = capsys.readouterr().out
    assert "hysteresis on" in text and "90" in text


def test_simulate_writes_log_and_plot(capsys, tmp_path: Path) -> None:
    log, png = tmp_path / "run.csv", tmp_path / "run.png"
    assert main(["simulate", "--p1", "200", "--p2", "100", "--duration", "0.5", "--log",
                 str(log), "--plot", str(png), "--json"]) == 0
    out = _json(capsys)
    assert out["steps"] == 500
    lines = log.read_text().splitlines()
    assert lines[0].startswith("t_s,angle_deg") and len(lines) == 502
    assert png.stat().st_size > 0


def test_plant_params_file_changes_the_plant(capsys, tmp_path: Path) -> None:
    cfg = PlantConfig().with_regulator(dead_time=0.0, tau=0.01, deadband=0.0)
    f = tmp_path / "rig.toml"
    f.write_text(plant_toml(P.with_(A1=6.5e-8, A2=6.5e-8), cfg))
    assert main(["simulate", "--p1", "150", "--p2", "100", "--duration", "2", "--json",
                 "--plant-params", str(f)]) == 0
    out = _json(capsys)
    th = (1.1e3 * 6.5e-8 * 5 * 50e3) / (2.2e3 * 0.019)  # eq (2): k c (P1 - P2) / (2 k r)
    assert out["final_angle_deg"] == pytest.approx(math.degrees(th), abs=1e-3)


def test_plant_toml_round_trip(tmp_path: Path) -> None:
    cfg = PlantConfig(dt=5e-4).with_hysteresis(True, weight=0.2).with_joint(payload_mass=0.05)
    f = tmp_path / "p.toml"
    f.write_text(plant_toml(P, cfg))
    params, got = load_plant_config(f)
    assert params == P
    assert got == cfg


@pytest.mark.parametrize(
    ("table", "field"),
    [
        ("[plant]\nfoo = 1\n", "plant.foo"),
        ("[plant.regulator]\ndead_tim = 0.03\n", "plant.regulator.dead_tim"),
        ("[plant.regulator]\ntau = -1.0\n", "plant.regulator.tau"),
        ("[other]\nx = 1\n", "other"),
    ],
)
def test_unknown_or_bad_plant_keys_are_refused_by_name(tmp_path: Path, capsys, table: str,
                                                       field: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(P.to_toml() + "\n" + table)
    with pytest.raises(InvalidInputError) as exc:
        load_plant_config(f)
    assert exc.value.field == f"bad.toml.{field}"
    assert main(["push-test", "--stiffness", "0.1", "--trials", "1", "--plant-params",
                 str(f)]) == 2
    assert field in capsys.readouterr().err


@pytest.mark.parametrize(
    "argv",
    [
        ["push-test", "--stiffness", "nan"],
        ["push-test", "--stiffness", "0.1", "--trials", "0"],
        ["push-test", "--stiffness", "-0.1"],
        ["step-test", "--stiffness", "0.1", "--angles", "30,,60"],
        ["simulate", "--p1", "-5", "--p2", "0", "--duration", "1"],
        ["simulate", "--p1", "5", "--p2", "0", "--duration", "inf"],
    ],
)
def test_bad_cli_input_exits_2(argv: list[str], capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
