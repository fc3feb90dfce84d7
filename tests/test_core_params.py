"""Parameters: presets, the fit of A, TOML loading and its refusals."""

from __future__ import annotations

import math
from pathlib import Path

import pytest

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import (
    PAPER_A,
    PRESETS,
    TABLE1,
    JointParams,
    fit_area_to_worked_example,
    load_params,
    resolve_params,
)

GOOD = """A1 = 5.8e-8
A2 = 5.8e-8
k1 = 1100.0
k2 = 1100.0
r = 0.019
x01 = 0.0597
x02 = 0.0597
a = 5.0
"""


def test_table1_is_the_paper_as_printed() -> None:
    assert TABLE1.A1 == TABLE1.A2 == 0.483e-8
    assert TABLE1.k1 == TABLE1.k2 == 1.1e3
    assert TABLE1.r == 0.019
    assert TABLE1.x01 == TABLE1.x02 == 0.019 * math.pi
    assert TABLE1.a == 5.0
    assert (TABLE1.p_min_kpa, TABLE1.p_max_kpa, TABLE1.k_floor) == (0.0, 300.0, 0.0)


def test_paper_preset_is_the_least_squares_fit() -> None:
    # MODEL.md: fitting A in kPa to both quoted pressures gives 5.81e-8
    fitted = fit_area_to_worked_example(TABLE1)
    assert fitted == pytest.approx(5.81e-8, rel=1e-3)
    assert PAPER_A == pytest.approx(fitted, rel=1e-4)
    assert PRESETS["paper"].A1 == PRESETS["paper"].A2 == PAPER_A


def test_zero_pressure_stiffness_is_2kr2() -> None:
    assert PRESETS["paper"].k_zero_pressure == pytest.approx(0.7942, rel=1e-12)


def test_toml_round_trip(tmp_path: Path) -> None:
    f = tmp_path / "p.toml"
    f.write_text(PRESETS["paper"].to_toml("round trip"))
    assert load_params(f) == PRESETS["paper"]


def test_toml_with_plant_table_is_accepted_by_the_core(tmp_path: Path) -> None:
    f = tmp_path / "p.toml"
    f.write_text(GOOD + "\n[plant]\ninertia = 2.3e-5\n")
    assert load_params(f).k1 == 1100.0


@pytest.mark.parametrize(
    ("text", "field"),
    [
        (GOOD + "bogus = 1.0\n", "bogus"),
        (GOOD.replace("k2 = 1100.0\n", ""), "k2"),
        (GOOD.replace("r = 0.019", "r = nan"), "r"),
        (GOOD.replace("r = 0.019", "r = inf"), "r"),
        (GOOD.replace("a = 5.0", "a = -5.0"), "a"),
        (GOOD.replace("x01 = 0.0597", "x01 = 0.0"), "x01"),
        (GOOD.replace("k1 = 1100.0", 'k1 = "stiff"'), "k1"),
        (GOOD + "p_max_kpa = -1.0\n", "p_max_kpa"),
        (GOOD + "k_floor = -0.1\n", "k_floor"),
    ],
)
def test_bad_toml_is_refused_naming_the_key(tmp_path: Path, text: str, field: str) -> None:
    f = tmp_path / "bad.toml"
    f.write_text(text)
    with pytest.raises(InvalidInputError) as exc:
        load_params(f)
    assert exc.value.field == f"bad.toml.{field}"
    assert field in str(exc.value)


def test_unknown_tables_are_refused(tmp_path: Path) -> None:
    f = tmp_path / "t.toml"
    f.write_text(GOOD + "\n[plnt]\nfoo = 1\n")
    with pytest.raises(InvalidInputError) as exc:
        load_params(f)
    assert exc.value.field == "t.toml.plnt"


def test_invalid_toml_syntax_and_missing_file(tmp_path: Path) -> None:
    f = tmp_path / "broken.toml"
    f.write_text("A1 = = 3\n")
    with pytest.raises(InvalidInputError, match="invalid TOML"):
        load_params(f)
    with pytest.raises(InvalidInputError, match="not found"):
        load_params(tmp_path / "nope.toml")


def test_constructor_validates() -> None:
    with pytest.raises(InvalidInputError, match="params.k1"):
        TABLE1.with_(k1=float("nan"))
    with pytest.raises(InvalidInputError, match="params.p_max_kpa"):
        TABLE1.with_(p_max_kpa=0.0)
    with pytest.raises(InvalidInputError, match="params.nope"):
        TABLE1.with_(nope=1.0)
    with pytest.raises(InvalidInputError, match="params.A1"):
        JointParams(A1=True, A2=1e-8, k1=1, k2=1, r=1, x01=1, x02=1, a=1)  # type: ignore[arg-type]


def test_resolve_params_names_and_unknown() -> None:
    assert resolve_params(None) == (PRESETS["paper"], "paper")
    assert resolve_params("paper-table1")[0] is TABLE1
    with pytest.raises(InvalidInputError, match="unknown preset"):
        resolve_params("no-such-preset")
