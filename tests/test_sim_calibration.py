"""Calibration recovers the parameters its synthetic data (from the plant) were made with."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from hea_opt.cli.main import main
from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import PRESETS, resolve_params
from hea_opt.sim import PaperForceLaw, Plant, PolynomialForceLaw, load_plant_config
from hea_opt.sim.calibration import (
    calibrated_params,
    fit_elongation,
    fit_spring,
    read_spring_csv,
    synthetic_elongation_log,
    synthetic_spring_data,
    write_csv,
)
from tests.tolerances import TOL

P = PRESETS["paper"]
CUBIC = (900.0, 3.0e3, 2.0e5)  # N/m, N/m^2, N/m^3: stiffening like rubber


def test_linear_fit_recovers_k_with_r2() -> None:
    law = PaperForceLaw(P.with_(k1=1.3e3, k2=1.3e3))
    d, f = synthetic_spring_data(law, noise_sd=0.02, seed=2)
    fit = fit_spring(d, f, order=1)
    assert fit.coeffs[0] == pytest.approx(1.3e3, rel=TOL["sim_calib_rel"])
    assert fit.r2 > 0.999


def test_exact_linear_data_has_r2_one() -> None:
    d = np.linspace(0.001, 0.1, 20)
    fit = fit_spring(d, 1100.0 * d, order=1)
    assert fit.coeffs[0] == pytest.approx(1100.0, rel=TOL["closed_form_rel"])
    assert fit.r2 == pytest.approx(1.0, abs=TOL["closed_form_rel"])


def test_third_order_fit_recovers_the_cubic_and_beats_the_linear_one() -> None:
    law = PolynomialForceLaw(P, CUBIC)
    d, f = synthetic_spring_data(law, noise_sd=0.02, seed=3)
    cubic = fit_spring(d, f, order=3)
    linear = fit_spring(d, f, order=1)
    for got, want in zip(cubic.coeffs, CUBIC, strict=True):
        assert got == pytest.approx(want, rel=TOL["sim_calib_rel"])
    assert cubic.r2 > linear.r2
    assert cubic.r2 > 0.9999


def test_elongation_fit_recovers_a_times_A_from_plant_logs() -> None:
    true = P.with_(A1=6.2e-8, A2=5.5e-8)  # the rig differs from the planner's Table I fit
    pairs = [
        tuple(float(x) for x in inverse_pressures(true, math.radians(a), k))
        for a in (-60, -30, 0, 30, 60)
        for k in (0.1, 0.3)
    ]
    p1, p2, th = synthetic_elongation_log(true, pairs, seed=4)  # encoder, noisy sensors
    fit = fit_elongation(P, p1, p2, th)
    assert fit.c1 == pytest.approx(true.c1, rel=TOL["sim_calib_rel"])
    assert fit.c2 == pytest.approx(true.c2, rel=TOL["sim_calib_rel"])
    same = fit_elongation(P, p1, p2, th, same=True)
    assert min(true.c1, true.c2) < same.c1 < max(true.c1, true.c2)
    params, _ = calibrated_params(P, elongation=fit)
    assert params.A1 == pytest.approx(6.2e-8, rel=TOL["sim_calib_rel"])


def test_cli_spring_writes_a_toml_both_planner_and_plant_accept(tmp_path: Path, capsys) -> None:
    d, f = synthetic_spring_data(PolynomialForceLaw(P, CUBIC), noise_sd=0.01, seed=5)
    csv_path = tmp_path / "spring.csv"
    write_csv(csv_path, ["displacement_mm", "force_n"], [d * 1e3, f])
    out = tmp_path / "fitted.toml"
    rc = main(
        ["calibrate", "spring", "--csv", str(csv_path), "--order", "3", "--out", str(out), "--json"]
    )
    assert rc == 0
    import json

    report = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert report["order"] == 3 and report["r2"] > 0.9999
    planner, _ = resolve_params(str(out))  # the core loader ignores [plant]
    plant_params, cfg = load_plant_config(out)
    assert planner == plant_params
    assert planner.k1 == pytest.approx(fit_spring(d, f, 1).linear_k)
    for got, want in zip(cfg.spring.force_poly, CUBIC, strict=True):
        assert got == pytest.approx(want, rel=TOL["sim_calib_rel"])
    plant = Plant(plant_params, cfg)
    assert isinstance(plant.force_law, PolynomialForceLaw)


def test_cli_elongation_round_trip(tmp_path: Path) -> None:
    true = P.with_(A1=6.0e-8, A2=6.0e-8)
    pairs = [
        tuple(float(x) for x in inverse_pressures(true, math.radians(a), 0.2))
        for a in (-45, -15, 15, 45)
    ]
    p1, p2, th = synthetic_elongation_log(true, pairs, seed=6)
    log = tmp_path / "log.csv"
    write_csv(log, ["p1_kpa", "p2_kpa", "angle_deg"], [p1 / 1e3, p2 / 1e3, np.degrees(th)])
    out = tmp_path / "c.toml"
    assert (
        main(["calibrate", "elongation", "--csv", str(log), "--params", "paper", "--out", str(out)])
        == 0
    )
    got, _ = load_plant_config(out)
    assert got.A1 == pytest.approx(6.0e-8, rel=TOL["sim_calib_rel"])
    assert got.A2 == pytest.approx(6.0e-8, rel=TOL["sim_calib_rel"])


def test_malformed_csv_row_names_its_line(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "bad.csv"
    bad.write_text("displacement_mm,force_n\n1,1.1\n2,2.2\n3,abc\n")
    rc = main(["calibrate", "spring", "--csv", str(bad)])
    err = capsys.readouterr().err
    assert rc == 2
    assert "line 4" in err and "force_n" in err
    with pytest.raises(InvalidInputError) as exc:
        read_spring_csv(bad)
    assert exc.value.field == "csv"


def test_bad_header_and_short_row_are_refused(tmp_path: Path, capsys) -> None:
    bad = tmp_path / "h.csv"
    bad.write_text("x,y\n1,2\n")
    assert main(["calibrate", "spring", "--csv", str(bad)]) == 2
    short = tmp_path / "s.csv"
    short.write_text("p1_kpa,p2_kpa,angle_deg\n1,2,3\n4,5\n")
    assert main(["calibrate", "elongation", "--csv", str(short)]) == 2
    assert "line 3" in capsys.readouterr().err


def test_fit_inputs_are_validated() -> None:
    with pytest.raises(InvalidInputError) as exc:
        fit_spring([0.01, math.nan, 0.03], [1.0, 2.0, 3.0])
    assert exc.value.field == "displacement" and exc.value.index == 1
    with pytest.raises(InvalidInputError) as exc:
        fit_spring([0.01, 0.02], [1.0, 2.0], order=2)
    assert exc.value.field == "order"


def test_base_file_plant_table_is_kept(tmp_path: Path) -> None:
    from hea_opt.sim import PlantConfig, plant_toml

    base = tmp_path / "base.toml"
    base.write_text(plant_toml(P, PlantConfig().with_regulator(dead_time=0.04)))
    d, f = synthetic_spring_data(PolynomialForceLaw(P, CUBIC), seed=7)
    csv_path = tmp_path / "s.csv"
    write_csv(csv_path, ["displacement_m", "force_n"], [d, f])
    out = tmp_path / "o.toml"
    assert (
        main(
            [
                "calibrate",
                "spring",
                "--csv",
                str(csv_path),
                "--order",
                "3",
                "--params",
                str(base),
                "--out",
                str(out),
            ]
        )
        == 0
    )
    _, cfg = load_plant_config(out)
    assert cfg.regulator.dead_time == 0.04
    assert cfg.spring.force_poly == pytest.approx(CUBIC, rel=TOL["sim_calib_noiseless_rel"])
