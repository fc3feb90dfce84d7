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
from tests.tolerances import TOL

P = PRESETS["paper"]


def _json(capsys) -> dict:
    return json.loads(capsys.readouterr().out.strip().splitlines()[-1])


def test_push_test_json(capsys) -> None:
    assert (
        main(["push-test", "--stiffness", "0.2", "--trials", "2", "--push-deg", "5,15", "--json"])
        == 0
    )
    out = _json(capsys)
    assert out["stiffness_cmd"] == 0.2
    assert [r["push_deg"] for r in out["rows"]] == [5.0, 15.0]
    for row in out["rows"]:
        assert set(row) >= {
            "push_deg",
            "force_n_mean",
            "force_n_sd",
            "stiffness_mean",
            "stiffness_sd",
        }
        assert row["stiffness_mean"] == pytest.approx(0.2, rel=TOL["sim_push_rel"])


def test_step_test_takes_negative_lists_as_typed(capsys, tmp_path: Path) -> None:
    png = tmp_path / "fig7.png"
    assert (
        main(
            [
                "step-test",
                "--stiffness",
                "0.1",
                "--angles",
                "-90,-60,30",
                "--trials",
                "1",
                "--json",
                "--plot",
                str(png),
            ]
        )
        == 0
    )
    out = _json(capsys)
    assert [r["cmd_deg"] for r in out["rows"]] == [-90.0, -60.0, 30.0]
    for row in out["rows"]:
        assert set(row) >= {"cmd_deg", "measured_deg_mean", "measured_deg_sd"}
        assert abs(row["measured_deg_mean"] - row["cmd_deg"]) < TOL["sim_step_miss_deg"]
    assert png.stat().st_size > 0


def test_step_test_table_and_hysteresis_flag(capsys) -> None:
    assert (
        main(
            [
                "step-test",
                "--stiffness",
                "0.1",
                "--angles",
                "90",
                "--trials",
                "1",
                "--hysteresis",
                "on",
            ]
        )
        == 0
    )
    text = capsys.readouterr().out
    assert "hysteresis on" in text and "90" in text


def test_simulate_writes_log_and_plot(capsys, tmp_path: Path) -> None:
    log, png = tmp_path / "run.csv", tmp_path / "run.png"
    assert (
        main(
            [
                "simulate",
                "--p1",
                "200",
                "--p2",
                "100",
                "--duration",
                "0.5",
                "--log",
                str(log),
                "--plot",
                str(png),
                "--json",
            ]
        )
        == 0
    )
    out = _json(capsys)
    assert out["steps"] == 500
    lines = log.read_text().splitlines()
    assert lines[0].startswith("t_s,angle_deg") and len(lines) == 502
    assert png.stat().st_size > 0


def test_plant_params_file_changes_the_plant(capsys, tmp_path: Path) -> None:
    cfg = PlantConfig().with_regulator(dead_time=0.0, tau=0.01, deadband=0.0)
    f = tmp_path / "rig.toml"
    f.write_text(plant_toml(P.with_(A1=6.5e-8, A2=6.5e-8), cfg))
    assert (
        main(
            [
                "simulate",
                "--p1",
                "150",
                "--p2",
                "100",
                "--duration",
                "2",
                "--json",
                "--plant-params",
                str(f),
            ]
        )
        == 0
    )
    out = _json(capsys)
    th = (1.1e3 * 6.5e-8 * 5 * 50e3) / (2.2e3 * 0.019)  # eq (2): k c (P1 - P2) / (2 k r)
    assert out["final_angle_deg"] == pytest.approx(math.degrees(th), abs=TOL["sim_settle_2s_deg"])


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
def test_unknown_or_bad_plant_keys_are_refused_by_name(
    tmp_path: Path, capsys, table: str, field: str
) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(P.to_toml() + "\n" + table)
    with pytest.raises(InvalidInputError) as exc:
        load_plant_config(f)
    assert exc.value.field == f"bad.toml.{field}"
    assert main(["push-test", "--stiffness", "0.1", "--trials", "1", "--plant-params", str(f)]) == 2
    assert field in capsys.readouterr().err


@pytest.mark.parametrize(
    ("argv", "field"),
    [
        (["push-test", "--stiffness", "nan"], "stiffness[0]"),
        (["push-test", "--stiffness", "0.1", "--trials", "0"], "trials"),
        (["push-test", "--stiffness", "-0.1"], "stiffness[0]"),
        (["push-test", "--stiffness", "0.1", "--push-deg", "70"], "push-deg[0]"),
        (["push-test", "--stiffness", "0.1", "--push-deg", "5,x"], "push-deg[1]"),
        (["push-test", "--stiffness", "0.1", "--seed", "-1"], "seed"),
        (["step-test", "--stiffness", "0.1", "--angles", "30,,60"], "angles"),
        (["step-test", "--stiffness", "0.0001", "--angles", "30,90"], "angles[1]"),
        (["simulate", "--p1", "-5", "--p2", "0", "--duration", "1"], "p1"),
        (["simulate", "--p1", "5", "--p2", "0", "--duration", "inf"], "duration"),
        (["simulate", "--p1", "5", "--p2", "0", "--duration", "1e-5"], "duration"),
        (["simulate", "--p1", "5", "--p2", "0", "--duration", "1", "--theta0", "200"], "theta0"),
        (["simulate", "--p1", "5", "--p2", "x", "--duration", "1"], "p2"),
    ],
)
def test_bad_cli_input_exits_2_naming_the_field(argv: list[str], field: str, capsys) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err
    assert f"{field}:" in err


def test_wrong_type_in_a_plant_subtable_names_the_key(tmp_path: Path, capsys) -> None:
    """B2: `fill_rate = [1]` named the table and leaked Python's float() wording."""
    for table, key in (
        ("[plant.regulator]\nfill_rate = [1]\n", "plant.regulator.fill_rate"),
        ('[plant.regulator]\ntau = "fast"\n', "plant.regulator.tau"),
        ("[plant.joint]\ninertia = true\n", "plant.joint.inertia"),
        ("[plant.hysteresis]\nenabled = 1\n", "plant.hysteresis.enabled"),
        ("[plant.sensor]\npulses_per_rev = 2000.5\n", "plant.sensor.pulses_per_rev"),
        ('[plant]\ndt = "1ms"\n', "plant.dt"),
    ):
        f = tmp_path / "file.toml"
        f.write_text(P.to_toml() + "\n" + table)
        with pytest.raises(InvalidInputError) as exc:
            load_plant_config(f)
        assert exc.value.field == f"file.toml.{key}"
        assert "argument" not in str(exc.value)
    f.write_text(P.to_toml() + '\n[plant.spring]\nforce_poly = [900.0, "x"]\n')
    with pytest.raises(InvalidInputError) as exc:
        load_plant_config(f)
    assert (exc.value.field, exc.value.index) == ("file.toml.plant.spring.force_poly", 1)


def test_simulate_reports_the_plants_equilibrium_at_the_applied_pressures(capsys) -> None:
    """C1: `--p1 5000` is clamped to the 0.9 MPa ceiling; th* and K* are the plant's at the
    applied pressures (before: the linear law of the unclamped 5000 kPa, th* = 2191 deg)."""
    from hea_opt.model.equilibrium import forward

    assert main(["simulate", "--p1", "5000", "--p2", "0", "--duration", "0.1", "--json"]) == 0
    out = _json(capsys)
    th, k = forward(P, 900e3, 0.0)
    assert out["applied_p1_kpa"] == 900.0 and out["applied_p2_kpa"] == 0.0
    assert out["equilibrium_angle_deg"] == pytest.approx(math.degrees(float(th)), rel=1e-12)
    assert out["stiffness_nm_per_rad"] == pytest.approx(float(k), rel=1e-12)
    # the slack case: K* < 0, reported as such, and the spring that acts is 0
    assert (
        main(
            ["simulate", "--p1", "300", "--p2", "300", "--theta0", "1", "--duration", "1", "--json"]
        )
        == 0
    )
    out = _json(capsys)
    assert out["stiffness_nm_per_rad"] < 0.0 and out["effective_stiffness_nm_per_rad"] == 0.0
    assert abs(out["final_angle_deg"]) <= 1.0
    assert out["final_f1_n"] == pytest.approx(0.0, abs=5 * 0.005)  # load-cell noise only


def test_push_test_json_with_several_stiffnesses(capsys) -> None:
    """C2: one K gives issue 3's object; several give {"results": [that object, ...]}."""
    assert (
        main(["push-test", "--stiffness", "0.1,0.3", "--trials", "1", "--push-deg", "10", "--json"])
        == 0
    )
    out = _json(capsys)
    assert list(out) == ["results"]
    assert [r["stiffness_cmd"] for r in out["results"]] == [0.1, 0.3]
    for r in out["results"]:
        assert r["rows"][0]["push_deg"] == 10.0
