"""``hea-opt plan``: exit codes, the files it writes, and the waypoint CSV reader."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from hea_opt.cli.main import main
from hea_opt.errors import InvalidInputError
from hea_opt.model.params import PRESETS
from hea_opt.planner import Corridor, Waypoints, read_waypoints
from hea_opt.trajectory import Trajectory

PARAMS = PRESETS["paper"]


def write(path: Path, text: str) -> Path:
    path.write_text(text)
    return path


GOOD = "t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n0.5,15,0.3\n1.0,15,0.2\n"


def test_plan_feasible_exit_0_and_csv(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    wp = write(tmp_path / "wp.csv", GOOD)
    out = tmp_path / "traj.csv"
    png = tmp_path / "plan.png"
    rc = main(["plan", str(wp), "--out", str(out), "--json", "--plot", str(png)])
    assert rc == 0
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["feasible"] is True and summary["moved"] == []
    for key in (
        "peak_slew_kpa_per_s",
        "peak_pressure_kpa",
        "pressure_time_integral_kpa_s",
        "duration_s",
        "solve_s",
        "status",
        "objective",
    ):
        assert key in summary
    header = out.read_text().splitlines()[0]
    assert header == "t_s,angle_deg,stiffness_nm_per_rad,p1_kpa,p2_kpa"
    tr = Trajectory.from_csv(out)
    np.testing.assert_allclose(np.diff(tr.t), 0.01, rtol=1e-6)
    assert tr.t[0] == 0.0 and tr.t[-1] == pytest.approx(1.0)
    assert tr.p1 is not None and tr.p2 is not None
    # the summary's peak pressure is the CSV's
    assert summary["peak_pressure_kpa"] == pytest.approx(
        max(tr.p1.max(), tr.p2.max()) / 1e3, rel=1e-6
    )
    assert png.stat().st_size > 10_000


def test_plan_moved_exit_3_still_writes(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    wp = write(
        tmp_path / "wp.csv", "t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n0.5,0,0.95\n1,0,0.3\n"
    )
    out = tmp_path / "traj.csv"
    rc = main(["plan", str(wp), "--out", str(out)])
    assert rc == 3
    text = capsys.readouterr().out
    assert "waypoint 1 moved" in text
    assert out.exists() and len(out.read_text().splitlines()) == 102


def test_plan_options(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    wp = write(tmp_path / "wp.csv", GOOD)
    out = tmp_path / "traj.csv"
    rc = main(
        [
            "plan",
            str(wp),
            "--out",
            str(out),
            "--dt",
            "0.02",
            "--objective",
            "energy",
            "--slew",
            "500",
            "--k-max",
            "0.6:1.0:0.25",
            "--json",
        ]
    )
    assert rc == 0  # the corridor [0.6, 1.0] s leaves every waypoint feasible
    summary = json.loads(capsys.readouterr().out.strip().splitlines()[-1])
    assert summary["objective"] == "energy" and summary["dt_s"] == pytest.approx(0.02)
    tr = Trajectory.from_csv(out)
    np.testing.assert_allclose(np.diff(tr.t), 0.02, rtol=1e-6)
    assert tr.p1 is not None and tr.p2 is not None
    for p in (tr.p1, tr.p2):
        assert np.all(np.abs(np.diff(p)) <= 500e3 * 0.02 * (1 + 1e-6))
    inside = (tr.t >= 0.6) & (tr.t <= 1.0)
    assert tr.stiffness[inside].max() <= 0.25 + 1e-6


def test_bad_csv_row_names_its_line(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    wp = write(tmp_path / "wp.csv", "t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n0.5,abc,0.3\n")
    out = tmp_path / "traj.csv"
    rc = main(["plan", str(wp), "--out", str(out)])
    assert rc == 2
    err = capsys.readouterr().err
    assert "line 3" in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("t_s,angle_deg\n0,0\n1,0\n", "missing column"),
        ("t_s,angle_deg,stiffness_nm_per_rad,foo\n0,0,0.3,1\n1,0,0.3,1\n", "unknown column"),
        ("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n1,0\n", "line 3"),
        ("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n1,0,nan\n", "line 3"),
        ("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n\n1,0,0.3\n0.5,0,0.3\n", "line 5"),
        ("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n", "at least 2"),
        ("", "empty"),
    ],
)
def test_reader_refuses(tmp_path: Path, text: str, needle: str) -> None:
    p = write(tmp_path / "wp.csv", text)
    with pytest.raises(InvalidInputError) as info:
        read_waypoints(p)
    assert needle in str(info.value)
    assert info.value.field == "waypoints"


def test_reader_round_trip_with_torque(tmp_path: Path) -> None:
    wp = Waypoints.from_degrees([0, 1, 2.5], [0, -30, 45], [0.3, 0.1, 0.25], [0.0, 0.01, -0.02])
    p = tmp_path / "wp.csv"
    wp.to_csv(p)
    back = read_waypoints(p)
    np.testing.assert_allclose(back.t, wp.t)
    np.testing.assert_allclose(back.angle, wp.angle, rtol=1e-8)
    np.testing.assert_allclose(back.stiffness, wp.stiffness)
    assert back.torque is not None
    np.testing.assert_allclose(back.torque, [0.0, 0.01, -0.02])
    assert math.isclose(math.degrees(back.angle[1]), -30.0, rel_tol=1e-9)


def test_corridor_parse() -> None:
    c = Corridor.parse("k_max", "1:2.5:0.2")
    assert (c.kind, c.t0, c.t1, c.value) == ("k_max", 1.0, 2.5, 0.2)
    for bad in ("1:2", "a:b:c", "2:1:0.2", "0:1:-0.1", "0:1:nan"):
        with pytest.raises(InvalidInputError) as info:
            Corridor.parse("k_max", bad)
        assert info.value.field == "k-max"


def test_bad_options_exit_2(tmp_path: Path, capsys: pytest.CaptureFixture) -> None:
    wp = write(tmp_path / "wp.csv", GOOD)
    out = tmp_path / "traj.csv"
    for extra in (
        ["--dt", "nan"],
        ["--slew", "-5"],
        ["--objective", "fast"],
        ["--k-max", "1:2"],
        ["--params", "nope"],
        ["--angle-limits", "5"],
    ):
        rc = main(["plan", str(wp), "--out", str(out), *extra])
        assert rc == 2, extra
    assert not out.exists()
    err = capsys.readouterr().err.strip().splitlines()
    assert all("Traceback" not in line for line in err)


def test_failed_solve_exit_1_writes_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture
) -> None:
    from hea_opt.planner import ocp as ocp_mod

    class FailingSolver:
        def __call__(self, **kw):  # type: ignore[no-untyped-def]
            return {"x": np.zeros(kw["lbx"].size)}

        def stats(self) -> dict:
            return {"success": False, "return_status": "Restoration_Failed", "iter_count": 7}

    real = ocp_mod.get_ocp

    def fake_get_ocp(*a, **kw):  # type: ignore[no-untyped-def]
        o = real(*a, **kw)
        monkeypatch.setattr(o, "solver", FailingSolver())
        return o

    monkeypatch.setattr("hea_opt.planner.core.get_ocp", fake_get_ocp)
    wp = write(tmp_path / "wp.csv", GOOD)
    out = tmp_path / "traj.csv"
    rc = main(["plan", str(wp), "--out", str(out)])
    ocp_mod._CACHE.clear()
    assert rc == 1
    assert not out.exists()
    err = capsys.readouterr().err
    assert "Restoration_Failed" in err and len(err.strip().splitlines()) == 1
