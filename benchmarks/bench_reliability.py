"""Reliability figures: bad inputs refused, faults injected, a long emulator run.

Figures (RELIABILITY.md, "Figures the project should be able to show"):

* ``bad_inputs_tried``, ``bad_inputs_refused_named``, ``bad_inputs_failed``: a
  systematic list of bad inputs to the public API (must raise ``InvalidInputError``
  whose field names the culprit) and to every CLI subcommand (``main(argv)`` in
  process: exit 2, exactly one stderr line naming the option, no traceback, no
  output file written).
* ``faults_injected``, ``fault_kinds``, ``faults_safe_and_logged``: faults injected
  inside ``run_closed_loop`` with a log, on SimDriver and on UdpDriver over a
  FakeTransport / FakeClock, plus real loopback runs against an in-thread Emulator.
  Each must end in the configured safe state, latch the fault where it is a rig
  fault, never let a non-finite or out-of-range command through, and leave the log
  whole (every row parses, rows == cycles completed).
* ``emulator_run_s``, ``emulator_constraint_violations``, ``emulator_overrun_pct``:
  ``hea-opt rig-emulator --port 0`` in a subprocess, LTV-MPC at 200 Hz over UDP on the
  monotonic clock for 120 s (20 s with --quick); violations counted from the log.

Run alone: ``python benchmarks/bench_reliability.py [--quick]``.
"""

from __future__ import annotations

import contextlib
import io
import math
import subprocess
import sys
import tempfile
import threading
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

from hea_opt.rig.testing import start_emulator_process


def _say(msg: str) -> None:
    print(f"[reliability] {msg}", file=sys.stderr, flush=True)


# ---------------------------------------------------------------------------
# Part 1: bad inputs
# ---------------------------------------------------------------------------
NAN, INF = math.nan, math.inf
#: bad scalars: non-finite, wrong type, wrong shape, empty
BAD_SCALARS: list[tuple[str, Any]] = [
    ("nan", NAN),
    ("+inf", INF),
    ("-inf", -INF),
    ("str", "1.0"),
    ("None", None),
    ("bool", True),
    ("list2", [0.1, 0.2]),
    ("empty", np.array([])),
    ("2x2", np.zeros((2, 2))),
    ("complex", 1 + 0j),
]
#: bad 1-d arrays
BAD_ARRAYS: list[tuple[str, Any]] = [
    ("[nan]", [0.0, NAN]),
    ("[inf]", [0.0, INF]),
    ("[-inf]", [-INF, 0.0]),
    ("str", "abc"),
    ("None", None),
    ("2d", [[0.1, 0.2]]),
    ("empty", []),
    ("[str]", ["a", "b"]),
]


class Case:
    def __init__(self, name: str, kind: str, fields: tuple[str, ...]) -> None:
        self.name, self.kind, self.fields = name, kind, fields


def _api_cases(tmp: Path) -> list[tuple[str, Callable[[], Any], tuple[str, ...]]]:
    """(name, call, acceptable field substrings) for the public API."""
    from hea_opt.control.registry import make_controller
    from hea_opt.model.envelope import envelope
    from hea_opt.model.params import PRESETS, load_params, params_from_mapping, resolve_params
    from hea_opt.model.solve import solve_pressures
    from hea_opt.planner import plan, read_waypoints
    from hea_opt.planner.waypoints import Waypoints
    from hea_opt.rig.clock import FakeClock
    from hea_opt.rig.factory import make_driver
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.safety import CommandFilter, SafetyConfig, check_outgoing
    from hea_opt.rig.sim_driver import SimDriver
    from hea_opt.rig.udp_driver import parse_udp_url
    from hea_opt.sim import Plant
    from hea_opt.sim.config import plant_config_from_mapping
    from hea_opt.trajectory import Trajectory
    from hea_opt.types import PressureCommand

    P = PRESETS["paper"]
    cases: list[tuple[str, Callable[[], Any], tuple[str, ...]]] = []

    def add(name: str, fn: Callable[[], Any], *fields: str) -> None:
        cases.append((name, fn, fields))

    good = {"angle": 0.3, "stiffness": 0.3, "torque": 0.0}
    for arg in ("angle", "stiffness", "torque"):
        for label, v in BAD_SCALARS + [("out-of-range", 1e9)]:
            kw = dict(good, **{arg: v})
            add(
                f"solve_pressures {arg}={label}",
                lambda kw=kw: solve_pressures(P, kw["angle"], kw["stiffness"], kw["torque"]),
                arg,
            )
    add(
        "solve_pressures method=bogus",
        lambda: solve_pressures(P, 0.1, 0.3, method="bogus"),
        "method",
    )
    for label, v in BAD_ARRAYS:
        add(f"envelope angles={label}", lambda v=v: envelope(P, v, method="closed"), "angles")
    for label, v in BAD_SCALARS:
        add(
            f"envelope torque={label}",
            lambda v=v: envelope(P, [0.0, 0.1], v, method="closed"),
            "torque",
        )
    add("envelope method=bogus", lambda: envelope(P, [0.0], method="bogus"), "method")

    # trajectories and waypoints
    t2, a2, k2 = [0.0, 1.0], [0.0, 0.1], [0.3, 0.3]
    for col in ("t", "angle", "stiffness"):
        for label, v in BAD_ARRAYS:
            if label in ("empty", "None") and col != "t":
                continue  # None is "not given" only for optional columns; skip ambiguous
            args = {"t": t2, "angle": a2, "stiffness": k2, col: v}
            add(
                f"Trajectory {col}={label}",
                lambda a=args: Trajectory(a["t"], a["angle"], a["stiffness"]),
                col,
                "t",
            )
    add("Trajectory t not increasing", lambda: Trajectory([0.0, 0.0], a2, k2), "t")
    add("Trajectory p1 without p2", lambda: Trajectory(t2, a2, k2, p1=[1e3, 1e3]), "p1", "p2")
    add("Trajectory p1 nan", lambda: Trajectory(t2, a2, k2, p1=[NAN, 1.0], p2=[1.0, 1.0]), "p1")
    for col in ("t", "angle", "stiffness", "torque"):
        for label, v in BAD_ARRAYS:
            if label == "None" and col == "torque":
                continue  # None torque means zero load: valid
            args = {"t": t2, "angle": a2, "stiffness": k2, "torque": None, col: v}
            add(
                f"Waypoints {col}={label}",
                lambda a=args: Waypoints(
                    np.asarray(a["t"], dtype=object) if a["t"] is None else a["t"],
                    a["angle"],
                    a["stiffness"],
                    a["torque"],
                ),
                "waypoints",
            )
    add("Waypoints single", lambda: Waypoints([0.0], [0.0], [0.3]), "waypoints")
    add("Waypoints.from_degrees nan", lambda: Waypoints.from_degrees(t2, [0.0, NAN], k2), "angle")
    add("plan waypoints=str", lambda: plan(P, "wp.csv"), "waypoints")  # type: ignore[arg-type]
    add("plan params=None", lambda: plan(None, Waypoints(t2, a2, k2)), "params")  # type: ignore

    # malformed CSV files: waypoints and references
    wp_bad = {
        "missing column": "t_s,angle_deg\n0,0\n1,10\n",
        "unknown column": "t_s,angle_deg,stiffness_nm_per_rad,foo\n0,0,0.3,1\n1,1,0.3,1\n",
        "repeated column": "t_s,angle_deg,stiffness_nm_per_rad,t_s\n0,0,0.3,0\n1,1,0.3,1\n",
        "not a number": "t_s,angle_deg,stiffness_nm_per_rad\n0,zero,0.3\n1,10,0.3\n",
        "nan": "t_s,angle_deg,stiffness_nm_per_rad\n0,nan,0.3\n1,10,0.3\n",
        "inf": "t_s,angle_deg,stiffness_nm_per_rad\n0,0,inf\n1,10,0.3\n",
        "short row": "t_s,angle_deg,stiffness_nm_per_rad\n0,0\n1,10,0.3\n",
        "long row": "t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3,9\n1,10,0.3\n",
        "one row": "t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n",
        "time backwards": "t_s,angle_deg,stiffness_nm_per_rad\n1,0,0.3\n0,10,0.3\n",
        "empty file": "",
        "quote garbage": 't_s,angle_deg,stiffness_nm_per_rad\n0,"0,0.3\n1,10,0.3\n',
    }
    ref_bad = {
        "missing column": "t_s,angle_deg\n0,0\n1,10\n",
        "unknown column": "t_s,angle_deg,stiffness_nm_per_rad,foo\n0,0,0.3,1\n1,1,0.3,1\n",
        "not a number": "t_s,angle_deg,stiffness_nm_per_rad\n0,zero,0.3\n1,10,0.3\n",
        "nan": "t_s,angle_deg,stiffness_nm_per_rad\n0,nan,0.3\n1,10,0.3\n",
        "-inf": "t_s,angle_deg,stiffness_nm_per_rad\n0,0,-inf\n1,10,0.3\n",
        "short row": "t_s,angle_deg,stiffness_nm_per_rad\n0,0\n1,10,0.3\n",
        "time backwards": "t_s,angle_deg,stiffness_nm_per_rad\n1,0,0.3\n0,10,0.3\n",
        "p1 without p2": "t_s,angle_deg,stiffness_nm_per_rad,p1_kpa\n0,0,0.3,1\n1,1,0.3,1\n",
        "empty file": "",
        "header only": "t_s,angle_deg,stiffness_nm_per_rad\n",
    }
    files: dict[str, Path] = {}
    for kind, table in (("wp", wp_bad), ("ref", ref_bad)):
        for i, (label, text) in enumerate(table.items()):
            f = tmp / f"bad_{kind}_{i}.csv"
            f.write_text(text)
            files[f"{kind}:{label}"] = f
    for label in wp_bad:
        f = files[f"wp:{label}"]
        add(f"read_waypoints {label}", lambda f=f: read_waypoints(f), "waypoints")
    add("read_waypoints missing file", lambda: read_waypoints(tmp / "nope.csv"), "waypoints")
    for label in ref_bad:
        f = files[f"ref:{label}"]
        add(f"Trajectory.from_csv {label}", lambda f=f: Trajectory.from_csv(f), "reference")
    add(
        "Trajectory.from_csv missing file",
        lambda: Trajectory.from_csv(tmp / "nope.csv"),
        "reference",
    )

    # parameters and TOML
    base = P.to_dict()
    add(
        "params_from_mapping unknown key",
        lambda: params_from_mapping(dict(base, bogus=1.0)),
        "bogus",
    )
    first = next(iter(base))
    add(
        "params_from_mapping missing key",
        lambda: params_from_mapping({k: v for k, v in base.items() if k != first}),
        first,
    )
    add(
        "params_from_mapping unknown table",
        lambda: params_from_mapping(dict(base, extra={"a": 1})),
        "extra",
    )
    for label, v in [
        ("nan", NAN),
        ("inf", INF),
        ("str", "1"),
        ("bool", True),
        ("None", None),
        ("list", [1.0]),
    ]:
        add(
            f"params_from_mapping {first}={label}",
            lambda v=v: params_from_mapping(dict(base, **{first: v})),
            first,
        )
    add("params p_max_kpa negative", lambda: P.with_(p_max_kpa=-1.0), "p_max")
    add("params p_max_kpa nan", lambda: P.with_(p_max_kpa=NAN), "p_max")
    add("resolve_params unknown preset", lambda: resolve_params("no-such-preset"), "params")
    toml_bad = {
        "unknown key": P.to_toml() + "bogus = 1.0\n",
        "syntax": "k1 = = 3\n",
        "unknown table": P.to_toml() + "\n[nonsense]\na = 1\n",
        "plant unknown key": P.to_toml() + "\n[plant]\nbogus = 1\n",
    }
    for i, (label, text) in enumerate(toml_bad.items()):
        f = tmp / f"bad_{i}.toml"
        f.write_text(text)
        files[f"toml:{label}"] = f
        field = {
            "unknown key": "bogus",
            "syntax": "params",
            "unknown table": "nonsense",
            "plant unknown key": "bogus",
        }[label]
        if label.startswith("plant"):
            from hea_opt.sim.config import load_plant_config

            add(f"load_plant_config {label}", lambda f=f: load_plant_config(f), field)
        else:
            add(f"load_params {label}", lambda f=f: load_params(f), field)
    add("load_params missing file", lambda: load_params(tmp / "nope.toml"), "params")
    add(
        "plant_config_from_mapping unknown key",
        lambda: plant_config_from_mapping({"bogus": 1}),
        "bogus",
    )
    add("plant_config_from_mapping dt=str", lambda: plant_config_from_mapping({"dt": "x"}), "dt")

    # the simulated plant
    plant = Plant(P)
    for label, v in BAD_SCALARS:
        add(f"Plant.step p1={label}", lambda v=v: plant.step(v, 0.0), "p1_cmd")
        add(f"Plant.step p2={label}", lambda v=v: plant.step(0.0, v), "p2_cmd")
    add("Plant params=str", lambda: Plant("paper"), "params")  # type: ignore[arg-type]
    add("Plant seed=1.5", lambda: Plant(P, seed=1.5), "seed")  # type: ignore[arg-type]
    add("Plant.advance duration=-1", lambda: plant.advance(0.0, 0.0, -1.0), "duration")
    add("Plant.advance duration=nan", lambda: plant.advance(0.0, 0.0, NAN), "duration")

    # the safety layer
    for label, v in BAD_SCALARS + [("above p_max", 4e5), ("below p_min", -1.0)]:
        add(f"check_outgoing p1={label}", lambda v=v: check_outgoing(v, 0.0, 0.0, 3e5), "p1_cmd")
        add(f"check_outgoing p2={label}", lambda v=v: check_outgoing(0.0, v, 0.0, 3e5), "p2_cmd")
    cf = CommandFilter(SafetyConfig())
    for label, v in [("nan", NAN), ("inf", INF), ("str", "1"), ("None", None)]:
        add(
            f"CommandFilter.apply p1={label}",
            lambda v=v: cf.apply(PressureCommand(v, 0.0), 0.0),
            "p1_cmd",
        )
        add(
            f"CommandFilter.apply p2={label}",
            lambda v=v: cf.apply(PressureCommand(0.0, v), 0.0),
            "p2_cmd",
        )
    for fld in ("p_min", "p_max", "timeout", "ramp_rate", "ramp_step"):
        for label, v in [("nan", NAN), ("inf", INF), ("str", "x"), ("None", None)]:
            if fld == "p_min" and label == "inf":
                continue  # p_max <= p_min is caught as p_max
            add(
                f"SafetyConfig {fld}={label}",
                lambda f=fld, v=v: SafetyConfig(**{f: v}),
                f"safety.{fld}",
                "safety.p_max",
            )
    add("SafetyConfig p_min<0", lambda: SafetyConfig(p_min=-1.0), "safety.p_min")
    add("SafetyConfig p_max<=p_min", lambda: SafetyConfig(p_min=1e5, p_max=1e5), "safety.p_max")
    add("SafetyConfig slew nan", lambda: SafetyConfig(slew_rate=NAN), "slew_rate")
    add("SafetyConfig slew 0", lambda: SafetyConfig(slew_rate=0.0), "slew_rate")
    add("SafetyConfig timeout 0", lambda: SafetyConfig(timeout=0.0), "timeout")
    add("SafetyConfig safe_state bogus", lambda: SafetyConfig(safe_state="limp"), "safe_state")
    for label, v in [("2 ms", 2), ("5000 ms", 5000), ("float", 100.0), ("bool", True)]:
        add(
            f"SafetyConfig rig_watchdog_ms={label}",
            lambda v=v: SafetyConfig(rig_watchdog_ms=v),
            "rig_watchdog_ms",
        )

    # URLs and drivers
    for url in [
        "http://127.0.0.1:5000",
        "udp://127.0.0.1",
        "udp://:5000",
        "udp://h:0",
        "udp://h:70000",
        "udp://h:abc",
        "",
        "sim://",
        "udp//h:1",
    ]:
        add(f"make_driver url={url!r}", lambda u=url: make_driver(u, P), "driver")
        if url.startswith("udp"):
            add(f"parse_udp_url {url!r}", lambda u=url: parse_udp_url(u), "driver")
    add(
        "SimDriver initial_pressures nan",
        lambda: SimDriver(P, initial_pressures=(NAN, 0.0)),
        "p1_cmd",
    )
    add(
        "SimDriver initial_pressures above p_max",
        lambda: SimDriver(P, initial_pressures=(0.0, 1e6)),
        "p2_cmd",
    )

    # controllers and the loop
    add(
        "make_controller name bogus",
        lambda: make_controller("pid", P, rate_hz=100.0, horizon=10),
        "controller",
    )
    for label, v in [("nan", NAN), ("0", 0.0), ("-1", -1.0), ("inf", INF), ("str", "100")]:
        add(
            f"make_controller ltv rate_hz={label}",
            lambda v=v: make_controller("ltv", P, rate_hz=v, horizon=10, jit=False),
            "rate",
        )
    for label, v in [("0", 0), ("1", 1), ("1.5", 1.5), ("bool", True), ("str", "10")]:
        add(
            f"make_controller ltv horizon={label}",
            lambda v=v: make_controller("ltv", P, rate_hz=100.0, horizon=v, jit=False),
            "horizon",
        )
    add(
        "make_controller ltv unknown option",
        lambda: make_controller("ltv", P, rate_hz=100.0, horizon=10, bogus=1),
        "bogus",
    )
    add(
        "make_controller ltv backend bogus",
        lambda: make_controller("ltv", P, rate_hz=100.0, horizon=10, backend="gurobi", jit=False),
        "backend",
    )
    add(
        "make_controller ltv max_failures=0",
        lambda: make_controller("ltv", P, rate_hz=100.0, horizon=10, max_failures=0, jit=False),
        "max_failures",
    )
    add(
        "make_controller ltv w_angle=nan",
        lambda: make_controller("ltv", P, rate_hz=100.0, horizon=10, w_angle=NAN, jit=False),
        "w_angle",
    )

    from hea_opt.control.base import FeedforwardController

    ref = Trajectory(np.array(t2), np.array(a2), np.array(k2))
    for label, v in [
        ("nan", NAN),
        ("0", 0.0),
        ("-1", -1.0),
        ("inf", INF),
        ("str", "100"),
        ("None", None),
    ]:
        add(
            f"run_closed_loop rate_hz={label}",
            lambda v=v: run_closed_loop(SimDriver(P), FeedforwardController(P), ref, rate_hz=v),
            "rate",
        )
    for label, v in [("nan", NAN), ("0", 0.0), ("-1", -1.0), ("inf", INF), ("str", "1")]:
        add(
            f"run_closed_loop duration={label}",
            lambda v=v: run_closed_loop(
                SimDriver(P), FeedforwardController(P), ref, rate_hz=100.0, duration=v
            ),
            "duration",
        )
    for label, v in [("0", 0), ("1.5", 1.5), ("bool", True), ("str", "5")]:
        add(
            f"run_closed_loop horizon={label}",
            lambda v=v: run_closed_loop(
                SimDriver(P), FeedforwardController(P), ref, rate_hz=100.0, horizon=v
            ),
            "horizon",
        )
    add(
        "run_closed_loop log in a missing folder",
        lambda: run_closed_loop(
            SimDriver(P),
            FeedforwardController(P),
            ref,
            rate_hz=100.0,
            log_path=tmp / "no" / "such" / "run.csv",
        ),
        "log",
    )
    clk = FakeClock()
    add("FakeClock t0 nan", lambda: FakeClock(NAN), "t0")
    add("FakeClock advance -1", lambda: clk.advance(-1.0), "dt")
    add("FakeClock advance nan", lambda: clk.advance(NAN), "dt")
    return cases


def _check_api(name: str, fn: Callable[[], Any], fields: tuple[str, ...]) -> str | None:
    """None if refused with InvalidInputError naming a field; else why not."""
    from hea_opt.errors import InvalidInputError

    try:
        fn()
    except InvalidInputError as exc:
        where = f"{exc.field}" if exc.index is None else f"{exc.field}[{exc.index}]"
        text = f"{where} {exc}".lower()
        if any(f.lower() in text for f in fields):
            return None
        return f"InvalidInputError names {exc.field!r}, expected one of {fields}: {exc}"
    except BaseException as exc:  # noqa: BLE001 - a figure: report any other outcome
        return f"raised {type(exc).__name__}: {exc}"
    return "accepted (no exception)"


def _cli_cases(tmp: Path) -> list[tuple[str, list[str], tuple[str, ...], list[Path]]]:
    """(name, argv, acceptable field substrings, output files that must not appear)."""
    from hea_opt.model.params import PRESETS

    P = PRESETS["paper"]
    good_wp = tmp / "good_wp.csv"
    good_wp.write_text("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n1,20,0.3\n")
    good_ref = tmp / "good_ref.csv"
    good_ref.write_text("t_s,angle_deg,stiffness_nm_per_rad\n0,0,0.3\n0.2,5,0.3\n")
    tomls = {
        "unknown key": (P.to_toml() + "bogus = 1.0\n", "bogus"),
        "missing key": (
            "\n".join(line for line in P.to_toml().splitlines() if not line.startswith("k1"))
            + "\n",
            "k1",
        ),
        "nan value": (P.to_toml().replace("k1 =", "k1 = nan #", 1), "k1"),
        "string value": (P.to_toml().replace("k1 =", 'k1 = "x" #', 1), "k1"),
        "unknown table": (P.to_toml() + "\n[nonsense]\na = 1\n", "nonsense"),
        "syntax": ("k1 = = 3\n", "params"),
    }
    toml_files = {}
    for i, (label, (text, field)) in enumerate(tomls.items()):
        f = tmp / f"cli_bad_{i}.toml"
        f.write_text(text)
        toml_files[label] = (f, field)
    plant_bad = tmp / "plant_bad.toml"
    plant_bad.write_text(P.to_toml() + "\n[plant]\nbogus = 1\n")
    plant_bad_type = tmp / "plant_bad_type.toml"
    plant_bad_type.write_text(P.to_toml() + '\n[plant]\ndt = "fast"\n')
    bad_csv = {
        "missing column": "t_s,angle_deg\n0,0\n1,10\n",
        "nan": "t_s,angle_deg,stiffness_nm_per_rad\n0,nan,0.3\n1,10,0.3\n",
        "not a number": "t_s,angle_deg,stiffness_nm_per_rad\n0,x,0.3\n1,10,0.3\n",
        "short row": "t_s,angle_deg,stiffness_nm_per_rad\n0,0\n1,10,0.3\n",
        "time backwards": "t_s,angle_deg,stiffness_nm_per_rad\n1,0,0.3\n0,10,0.3\n",
        "empty": "",
    }
    csv_files = {}
    for i, (label, text) in enumerate(bad_csv.items()):
        f = tmp / f"cli_bad_{i}.csv"
        f.write_text(text)
        csv_files[label] = f

    cases: list[tuple[str, list[str], tuple[str, ...], list[Path]]] = []
    counter = [0]

    def outs(*names: str) -> tuple[list[str], list[Path]]:
        counter[0] += 1
        args: list[str] = []
        paths: list[Path] = []
        for opt, ext in names:  # type: ignore[misc]
            p = tmp / f"out{counter[0]}_{opt.strip('-')}.{ext}"
            args += [opt, str(p)]
            paths.append(p)
        return args, paths

    def add(
        cmd: list[str],
        base: list[str],
        bad: list[str],
        fields: tuple[str, ...],
        out_opts: tuple[tuple[str, str], ...] = (),
    ) -> None:
        extra, paths = outs(*out_opts)  # type: ignore[arg-type]
        argv = cmd + base + bad + extra
        name = " ".join(cmd + bad).replace(str(tmp), "<tmp>")
        cases.append((name, argv, fields, paths))

    bad_numbers = [("nan", "nan"), ("inf", "inf"), ("-inf", "-inf"), ("word", "abc"), ("empty", "")]
    params_bad: list[tuple[list[str], tuple[str, ...]]] = [
        (["--params", "no-such-preset"], ("params",)),
        (["--params", str(tmp / "nope.toml")], ("params",)),
    ] + [(["--params", str(f)], (field,)) for f, field in toml_files.values()]
    pmax_bad = [(["--p-max", v], ("p-max", "p_max")) for _, v in bad_numbers] + [
        (["--p-max", "-10"], ("p-max", "p_max")),
        (["--p-max", "0"], ("p-max", "p_max")),
    ]
    plant_params_bad = [
        (["--plant-params", str(plant_bad)], ("bogus",)),
        (["--plant-params", str(plant_bad_type)], ("dt",)),
        (["--plant-params", str(tmp / "nope.toml")], ("params", "plant")),
        (["--plant-params", str(toml_files["unknown key"][0])], ("bogus",)),
        (["--hysteresis", "maybe"], ("hysteresis",)),
    ]
    seed_bad = [(["--seed", v], ("seed",)) for v in ("abc", "1.5", "nan")]
    json_outs: tuple[tuple[str, str], ...] = ()

    # solve
    solve = ["solve"]
    sbase = {"--angle": "10", "--stiffness": "0.3"}
    for opt, field in (("--angle", "angle"), ("--stiffness", "stiffness"), ("--torque", "torque")):
        for _, v in bad_numbers + [("huge", "1e9")]:
            b = dict(sbase, **{opt: v})
            add(solve, [], [x for kv in b.items() for x in kv], (field,))
    add(solve, ["--stiffness", "0.3"], [], ("angle",))  # missing required
    add(solve, ["--angle", "10", "--stiffness", "0.3"], ["--method", "magic"], ("method",))
    add(solve, ["--angle", "10", "--stiffness", "0.3"], ["--bogus-option"], ("bogus",))
    for bad, fields in params_bad + pmax_bad:
        add(solve, ["--angle", "10", "--stiffness", "0.3"], bad, fields)

    # envelope
    env = ["envelope"]
    eo = (("--plot", "png"), ("--csv", "csv"))
    for v in [
        "nan:10:1",
        "0:inf:1",
        "0:10:0",
        "0:10:-1",
        "10:0:1",
        "a:b:c",
        "0:10",
        "",
        "0:1e12:1e-6",
    ]:
        add(env, [], ["--angles", v], ("angles",), eo)
    for _, v in bad_numbers:
        add(env, [], ["--torque", v], ("torque",), eo)
    add(env, [], ["--method", "magic"], ("method",), eo)
    for bad, fields in params_bad + pmax_bad:
        add(env, [], bad, fields, eo)

    # params show
    for bad, fields in params_bad:
        add(["params", "show"], [], bad[1:], fields)
    add(["params"], [], ["frobnicate"], ("frobnicate", "command", "invalid choice"))

    # simulate
    sim = ["simulate"]
    so = (("--log", "csv"), ("--plot", "png"))
    sbase2 = {"--p1": "100", "--p2": "100", "--duration": "0.1"}
    for opt, field in (
        ("--p1", "p1"),
        ("--p2", "p2"),
        ("--duration", "duration"),
        ("--theta0", "theta0"),
    ):
        # (a command above p_max is accepted and reported as applied clamped: by design)
        vals = bad_numbers + ([("negative", "-5")] if opt != "--theta0" else [("huge", "1e6")])
        if opt == "--duration":
            vals = bad_numbers + [("negative", "-1"), ("huge", "1e9")]
        for _, v in vals:
            b = dict(sbase2, **{opt: v})
            add(sim, [], [x for kv in b.items() for x in kv], (field,), so)
    sargs = [x for kv in sbase2.items() for x in kv]
    for bad, fields in params_bad + pmax_bad + plant_params_bad + seed_bad:
        add(sim, sargs, bad, fields, so)

    # push-test
    push = ["push-test"]
    po = (("--plot", "png"),)
    for v in ["nan", "inf", "abc", "", "0.3,", "0.3,nan", "-0.3", "1e9"]:
        add(push, [], ["--stiffness", v], ("stiffness",), po)
    for v in ["nan", "abc", "", "1e9"]:
        add(push, ["--stiffness", "0.3"], ["--push-deg", v], ("push-deg", "push_deg"), po)
    for v in ["0", "-1", "1.5", "abc", "nan"]:
        add(push, ["--stiffness", "0.3"], ["--trials", v], ("trials",), po)
    for bad, fields in params_bad + pmax_bad + plant_params_bad + seed_bad:
        add(push, ["--stiffness", "0.3"], bad, fields, po)

    # step-test
    step = ["step-test"]
    for v in ["nan", "inf", "abc", "", "-0.3", "1e9"]:
        add(step, ["--angles", "20"], ["--stiffness", v], ("stiffness",), po)
    for v in ["nan", "abc", "", "20,", "1e9"]:
        add(step, ["--stiffness", "0.3"], ["--angles", v], ("angles",), po)
    for v in ["0", "-1", "1.5", "abc"]:
        add(step, ["--stiffness", "0.3", "--angles", "20"], ["--trials", v], ("trials",), po)
    for bad, fields in params_bad + pmax_bad + plant_params_bad + seed_bad:
        add(step, ["--stiffness", "0.3", "--angles", "20"], bad, fields, po)

    # plan
    pl = ["plan"]
    plo = (("--out", "csv"), ("--plot", "png"))
    for _label, f in csv_files.items():
        add(pl, [str(f)], [], ("waypoints",), plo)
    add(pl, [str(tmp / "nope.csv")], [], ("waypoints",), plo)
    wpa = [str(good_wp)]
    for _, v in bad_numbers + [("zero", "0"), ("negative", "-0.01")]:
        add(pl, wpa, ["--dt", v], ("dt",), plo)
    add(pl, wpa, ["--objective", "fastest"], ("objective",), plo)
    for _, v in bad_numbers + [("zero", "0"), ("negative", "-5")]:
        add(pl, wpa, ["--slew", v], ("slew",), plo)
    for opt in ("--k-max", "--k-min"):
        for v in ["0:1", "0:1:nan", "1:0:0.3", "a:b:c", "0:inf:0.3", ""]:
            add(pl, wpa, [opt, v], (opt.strip("-"), opt.strip("-").replace("-", "_")), plo)
    for _, v in bad_numbers + [("negative", "-1")]:
        add(pl, wpa, ["--angle-tol", v], ("angle-tol", "angle_tol"), plo)
        add(pl, wpa, ["--k-tol", v], ("k-tol", "k_tol", "stiffness_tol"), plo)
    for v in ["10:-10", "nan:10", "-90", "a:b", "-200:200", ""]:
        add(pl, wpa, ["--angle-limits", v], ("angle-limits", "angle_limits"), plo)
    add(pl, wpa, ["--hold", "cubic"], ("hold",), plo)
    for bad, fields in params_bad + pmax_bad:
        add(pl, wpa, bad, fields, plo)
    add(pl, wpa, [], ("out",))  # --out missing

    # run
    rn = ["run"]
    ro = (("--log", "csv"), ("--plot", "png"))
    refa = ["--reference", str(good_ref)]
    for _label, f in csv_files.items():
        add(rn, ["--reference", str(f)], [], ("reference",), ro)
    add(rn, ["--reference", str(tmp / "nope.csv")], [], ("reference",), ro)
    add(rn, [], [], ("reference",), ro)
    add(rn, refa, ["--controller", "pid"], ("controller",), ro)
    for url in [
        "http://127.0.0.1:5000",
        "udp://127.0.0.1",
        "udp://h:0",
        "udp://h:70000",
        "udp://h:abc",
        "",
        "simulator",
    ]:
        add(rn, refa, ["--driver", url], ("driver",), ro)
    for opt, field, extra in (
        ("--duration", "duration", ["0", "-1"]),
        ("--rate", "rate", ["0", "-100"]),
        ("--horizon", "horizon", ["0", "1.5", "-3"]),
        ("--ramp-kpa-s", "ramp", ["0", "-5"]),
        ("--slew-kpa-s", "slew", ["0", "-5"]),
        ("--timeout-ms", "timeout", ["0", "-5"]),
        ("--rig-watchdog-ms", "watchdog", ["0", "2", "5000", "1.5"]),
    ):
        for v in [b for _, b in bad_numbers] + extra:
            add(rn, refa, [opt, v], (field,), ro)
    add(rn, refa, ["--safe-state", "limp"], ("safe-state", "safe_state"), ro)
    for bad, fields in params_bad + pmax_bad + plant_params_bad + seed_bad:
        add(rn, refa, bad, fields, ro)

    # rig-emulator (a valid call would serve forever: run under a timeout)
    em = ["rig-emulator"]
    for v in ["-1", "70000", "abc", "1.5", "nan"]:
        add(em, [], ["--port", v], ("port",))
    for v in ["0", "-5", "nan", "inf", "abc", "1e9"]:
        add(em, ["--port", "0"], ["--rate", v], ("rate",))
    for v in ["0", "-5", "nan", "abc"]:
        add(em, ["--port", "0"], ["--ramp-kpa-s", v], ("ramp",))
    for v in ["abc", "1.5"]:
        add(em, ["--port", "0"], ["--seed", v], ("seed",))
    add(em, ["--port", "0"], ["--host", "999.1.1.1"], ("host",))
    for bad, fields in plant_params_bad:
        add(em, ["--port", "0"], bad, fields)

    # rig selftest
    st = ["rig", "selftest"]
    for url in ["http://127.0.0.1:5000", "udp://127.0.0.1", "udp://h:0", "", "simulator"]:
        add(st, [], ["--driver", url], ("driver",))
    add(st, [], [], ("driver",))
    for opt, field in (
        ("--pressure-kpa", "pressure"),
        ("--watchdog-ms", "watchdog"),
        ("--timeout-ms", "timeout"),
    ):
        for v in (
            [b for _, b in bad_numbers] + ["-5", "0"] + (["1e9"] if opt == "--pressure-kpa" else [])
        ):
            add(st, ["--driver", "sim"], [opt, v], (field,))
    for bad, fields in params_bad:
        add(st, ["--driver", "sim"], bad, fields)
    add(["rig"], [], ["frobnicate"], ("frobnicate", "invalid choice"))
    add([], [], ["frobnicate"], ("frobnicate", "invalid choice"))
    del json_outs
    return cases


def _run_cli(argv: list[str], timeout: float | None = None) -> tuple[int | None, str, str]:
    """main(argv) in process with stdout/stderr captured.

    ``timeout`` None: in this thread (``run`` installs signal handlers, which only the
    main thread may). Otherwise in a daemon thread, (None, ...) if it has not returned
    by then (``rig-emulator`` would serve forever if it accepted its input).
    """
    from hea_opt.cli.main import main

    out, err = io.StringIO(), io.StringIO()
    box: dict[str, Any] = {}
    if timeout is None:
        with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
            try:
                rc0: Any = main(argv)
            except SystemExit as exc:
                rc0 = f"SystemExit({exc.code})"
            except Exception as exc:  # noqa: BLE001
                rc0 = f"{type(exc).__name__}: {exc}"
        if isinstance(rc0, int):
            return rc0, out.getvalue(), err.getvalue()
        return -1, out.getvalue(), err.getvalue() + f"\n<escaped: {rc0}>"

    def target() -> None:
        try:
            box["rc"] = main(argv)
        except SystemExit as exc:  # main should never let one out
            box["rc"] = f"SystemExit({exc.code})"
        except BaseException as exc:  # noqa: BLE001
            box["rc"] = f"{type(exc).__name__}: {exc}"

    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        th = threading.Thread(target=target, daemon=True)
        th.start()
        th.join(timeout)
    if th.is_alive():  # left running as a daemon thread; reported as not refused
        return None, out.getvalue(), err.getvalue()
    rc = box.get("rc")
    return (
        rc if isinstance(rc, int) else -1,
        out.getvalue(),
        err.getvalue() + ("" if isinstance(rc, int) else f"\n<escaped: {rc}>"),
    )


def _check_cli(
    argv: list[str], fields: tuple[str, ...], paths: list[Path], timeout: float | None
) -> str | None:
    rc, _out, err = _run_cli(argv, timeout)
    why = []
    if rc is None:
        why.append(f"did not return within {timeout:g} s (accepted?)")
    elif rc != 2:
        why.append(f"exit {rc}")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    if len(lines) != 1:
        why.append(f"{len(lines)} stderr lines")
    if "Traceback" in err:
        why.append("traceback")
    if lines and not any(f.lower() in lines[0].lower() for f in fields):
        why.append(f"stderr does not name {fields}")
    written = [p.name for p in paths if p.exists()]
    if written:
        why.append(f"wrote {written}")
    if why:
        return "; ".join(why) + f" | stderr: {err.strip()[:300]!r}"
    return None


def bad_inputs(
    quick: bool = True,
    *,
    only: set[str] | None = None,
    skip: set[str] | frozenset[str] = frozenset(),
) -> dict[str, Any]:
    """Try every bad input (or those named in ``only``, minus ``skip``).

    Case names are ``"API <call>"`` and ``"CLI <command and bad option>"`` (temporary
    paths shown as ``<tmp>``); ``bad_inputs_failed`` holds ``"<name>: <why>"``.
    """
    failed: list[str] = []
    tried = ok = 0

    def wanted(name: str) -> bool:
        return (only is None or name in only) and name not in skip

    with tempfile.TemporaryDirectory(prefix="hea_rel_bad_") as d:
        tmp = Path(d)
        api = _api_cases(tmp)
        for name, fn, fields in api:
            key = f"API {name}"
            if not wanted(key):
                continue
            tried += 1
            why = _check_api(name, fn, fields)
            if why is None:
                ok += 1
            else:
                failed.append(f"{key}: {why}")
        cli = _cli_cases(tmp)
        for name, argv, fields, paths in cli:
            key = f"CLI {name}"
            if not wanted(key):
                continue
            tried += 1
            timeout = 5.0 if argv[:1] == ["rig-emulator"] else None
            why = _check_cli(argv, fields, paths, timeout)
            if why is None:
                ok += 1
            else:
                failed.append(f"{key}: {why}")
        _say(
            f"bad inputs: {tried} tried ({len(api)} API, {len(cli)} CLI cases defined), "
            f"{ok} refused naming the field"
        )
    for f in failed:
        print(f"[reliability] NOT REFUSED AS PROMISED: {f}", file=sys.stderr)
    return {"bad_inputs_tried": tried, "bad_inputs_refused_named": ok, "bad_inputs_failed": failed}


# ---------------------------------------------------------------------------
# Part 2: faults inside the control loop
# ---------------------------------------------------------------------------
def _parse_log(path: Path) -> tuple[int, str | None]:
    """(rows, problem): every row parses (10 numbers, a status) and the file ends whole."""
    from hea_opt.rig.log import COLUMNS, read_run_log

    text = path.read_text()
    if not text.endswith("\n"):
        return -1, "log does not end with a newline"
    try:
        data = read_run_log(path)
    except Exception as exc:  # noqa: BLE001
        return -1, f"read_run_log: {exc}"
    n = len(data["t_s"])
    body = text.splitlines()[1:]
    if len(body) != n:
        return n, f"{len(body)} lines but {n} rows parsed"
    for c in COLUMNS[:-1]:
        for v in data[c]:
            try:
                float(v)
            except ValueError:
                return n, f"column {c}: {v!r} is not a number"
    if any(not s for s in data["status"]):
        return n, "empty status"
    return n, None


class _Injecting:
    """Wraps a controller; at cycle ``at`` runs ``inject()`` or replaces the output."""

    def __init__(
        self,
        inner: Any,
        at: int,
        inject: Callable[[], None] | None = None,
        output: Callable[[Any], Any] | None = None,
        every: bool = False,
    ) -> None:
        self.inner, self.at, self.inject, self.output, self.every = inner, at, inject, output, every
        self.k = 0

    def reset(self) -> None:
        self.inner.reset()

    def step(self, state: Any, ref: Any) -> Any:
        k = self.k
        self.k += 1
        out = self.inner.step(state, ref)
        if k == self.at or (self.every and k >= self.at):
            if self.inject is not None:
                self.inject()
            if self.output is not None:
                out = self.output(out)
        return out


def _reference(duration: float) -> Any:
    from hea_opt.trajectory import Trajectory

    t = np.linspace(0.0, duration, int(duration * 20) + 1)
    return Trajectory(
        t, np.radians(40.0 * np.sin(2 * np.pi * t / 2.0)), 0.25 + 0.1 * np.sin(2 * np.pi * t / 3.0)
    )


def _controller_faults() -> dict[str, Any]:
    """Controller-side fault injections: name -> (wrap(inner) -> controller, expected)."""
    from hea_opt.control.base import ControlOutput
    from hea_opt.status import Status

    def out_of_range(out: Any) -> Any:
        return ControlOutput(5e5, -2e5, Status.OPTIMAL, stiffness_est=out.stiffness_est)

    def nan_out(out: Any) -> Any:
        return ControlOutput(math.nan, out.p2, Status.OPTIMAL)

    def boom() -> None:
        raise RuntimeError("injected controller exception")

    return {
        "controller out-of-range pressure": (
            lambda c: _Injecting(c, 10, output=out_of_range, every=True),
            "complete",
        ),
        "controller exception": (lambda c: _Injecting(c, 10, inject=boom), "raise"),
        "controller NaN output": (lambda c: _Injecting(c, 10, output=nan_out), "raise"),
    }


def _fault_cases() -> list[tuple[str, Callable[[Path], str | None]]]:
    """Each case builds its run and returns None if safe and logged, else the reason."""
    from hea_opt.control.backends import FailingBackend
    from hea_opt.control.base import FeedforwardController
    from hea_opt.control.registry import make_controller
    from hea_opt.errors import RigFault
    from hea_opt.model.params import PRESETS
    from hea_opt.rig.clock import FakeClock
    from hea_opt.rig.driver import DriverState
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.protocol import Mode, pack_state, unpack_state
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.sim_driver import SimDriver
    from hea_opt.rig.testing import FakeTransport, IdealPlant
    from hea_opt.rig.udp_driver import UdpDriver

    P = PRESETS["paper"]
    REF = _reference(1.0)
    RATE = 100.0

    class FlakySim(SimDriver):
        """SimDriver whose link can be cut (no state) or whose writes can fail."""

        frames_stop = False
        write_error = False

        def _fetch(self, mode, p1, p2, timeout):  # type: ignore[no-untyped-def]
            if self.frames_stop:
                self.clock.sleep_until(self.clock.now() + timeout)
                return None
            return super()._fetch(mode, p1, p2, timeout)

        def _transmit(self, mode, p1, p2, watchdog_ms=None):  # type: ignore[no-untyped-def]
            if self.write_error:
                raise OSError("injected write error")
            super()._transmit(mode, p1, p2, watchdog_ms)

    def run_case(
        driver: Any,
        controller: Any,
        log: Path,
        expect: str,
        commands: Callable[[], list[tuple[float, float]]],
        safe: Callable[[], str | None],
        latched: bool,
    ) -> str | None:
        done = [0]

        def progress(i: int, n: int) -> None:
            done[0] = i

        why: list[str] = []
        res = None
        try:
            res = run_closed_loop(
                driver, controller, REF, rate_hz=RATE, horizon=10, log_path=log, progress=progress
            )
            if expect == "raise":
                why.append("the run completed; the fault was not seen")
            elif expect != res.outcome:
                why.append(f"outcome {res.outcome}, expected {expect}")
        except BaseException as exc:  # noqa: BLE001
            res = getattr(exc, "run_result", None)
            if expect != "raise":
                why.append(f"raised {type(exc).__name__}: {exc}")
            if res is None:
                why.append("no run_result on the exception")
            if latched and not isinstance(exc, RigFault):
                why.append(f"expected a RigFault, got {type(exc).__name__}")
        rows, problem = _parse_log(log)
        if problem:
            why.append(problem)
        if res is not None and rows != res.cycles:
            why.append(f"log rows {rows} != cycles {res.cycles}")
        if rows != done[0]:
            why.append(f"log rows {rows} != cycles completed {done[0]}")
        if done[0] < 5:
            why.append(f"only {done[0]} cycles before the fault")
        bad = [
            c
            for c in commands()
            if not all(math.isfinite(v) and P.p_min <= v <= P.p_max for v in c)
        ]
        if bad:
            why.append(f"{len(bad)} commands non-finite or out of range reached the plant/rig")
        s = safe()
        if s:
            why.append(s)
        if latched:
            if driver.state is not DriverState.FAULT or driver.fault is None:
                why.append(f"fault not latched (state {driver.state.value})")
            else:
                try:
                    driver.read()
                    why.append("read() after the fault did not raise")
                except RigFault:
                    pass
                if driver.fault_safe_states != 1:
                    why.append(f"fault safe state taken {driver.fault_safe_states} times, not 1")
        elif driver.state is DriverState.FAULT:
            why.append("driver latched a fault for a controller-side fault")
        return "; ".join(why) or None

    cases: list[tuple[str, Callable[[Path], str | None]]] = []

    # -- SimDriver on simulated time ------------------------------------------------
    def sim_case(kind: str, policy: str) -> Callable[[Path], str | None]:
        def go(log: Path) -> str | None:
            plant = IdealPlant(P)
            d = FlakySim(
                P,
                plant=plant,
                clock=FakeClock(5.0),
                safety=SafetyConfig.from_params(P, safe_state=policy),
            )
            ctl: Any = FeedforwardController(P)
            latched, expect = True, "raise"
            seen_before: list[tuple[float, float]] = []
            if kind == "frames stop":
                ctl = _Injecting(ctl, 20, inject=lambda: setattr(d, "frames_stop", True))
            elif kind == "NaN sensors":
                ctl = _Injecting(ctl, 20, inject=lambda: setattr(plant, "nan_sensors", True))
            elif kind == "write errors":

                def cut() -> None:
                    seen_before.append(d.command)
                    d.write_error = True

                ctl = _Injecting(ctl, 20, inject=cut)
            elif kind in _controller_faults():
                wrap, expect = _controller_faults()[kind]
                ctl, latched = wrap(ctl), False
            elif kind.startswith("solver failure"):
                status, x = ("solved", "nan") if "NaN" in kind else ("primal infeasible", "huge")
                ctl = make_controller(
                    "ltv",
                    P,
                    rate_hz=RATE,
                    horizon=10,
                    jit=False,
                    backend=FailingBackend(status=status, x=x, fail_on=lambda i: i > 10),
                )
                latched, expect = False, "controller-fault"

            def safe() -> str | None:
                want_vent = (P.p_min, P.p_min)
                if kind == "write errors":
                    # nothing can reach the simulated plant any more (it has no watchdog of
                    # its own): it must still hold the last command that got through
                    return (
                        None
                        if d.command == seen_before[-1]
                        else (f"plant commanded {d.command}, not {seen_before[-1]}")
                    )
                if policy == "vent" and d.command != want_vent:
                    return f"plant commanded {d.command}, not vented"
                if policy == "hold" and d.command != (d._applied or want_vent):
                    return f"plant commanded {d.command}, not the held {d._applied}"
                return None

            return run_case(d, ctl, log, expect, lambda: list(plant.commands), safe, latched)

        return go

    sim_kinds = [
        "frames stop",
        "NaN sensors",
        "write errors",
        *_controller_faults(),
        "solver failure (solved with NaN)",
        "solver failure (infeasible, huge x)",
    ]
    for kind in sim_kinds:
        cases.append((f"sim/vent: {kind}", sim_case(kind, "vent")))
    for kind in ("frames stop", "controller exception"):
        cases.append((f"sim/hold: {kind}", sim_case(kind, "hold")))

    # -- UdpDriver on a FakeTransport / FakeClock ---------------------------------
    def udp_case(kind: str, policy: str) -> Callable[[Path], str | None]:
        def go(log: Path) -> str | None:
            clock = FakeClock(100.0)
            tr = FakeTransport(P, clock)
            d = UdpDriver(
                "fake",
                1,
                P,
                clock=clock,
                transport=tr,
                safety=SafetyConfig.from_params(P, safe_state=policy),
            )
            ctl: Any = FeedforwardController(P)
            latched, expect = True, "raise"

            def stale(reply: bytes) -> bytes:
                import dataclasses

                st = unpack_state(reply)
                return pack_state(dataclasses.replace(st, seq_echo=max(st.seq_echo - 3, 0)))

            if kind == "frames stop":
                ctl = _Injecting(ctl, 20, inject=lambda: setattr(tr, "replying", False))
            elif kind == "NaN sensors":
                ctl = _Injecting(ctl, 20, inject=lambda: setattr(tr.plant, "nan_sensors", True))
            elif kind == "stale sequence numbers":
                ctl = _Injecting(ctl, 20, inject=lambda: setattr(tr, "mutate", stale))
            elif kind == "write errors":
                ctl = _Injecting(
                    ctl, 20, inject=lambda: setattr(tr, "write_error", OSError("ENETDOWN"))
                )
            elif kind in _controller_faults():
                wrap, expect = _controller_faults()[kind]
                ctl, latched = wrap(ctl), False
            elif kind.startswith("solver failure"):
                ctl = make_controller(
                    "ltv",
                    P,
                    rate_hz=RATE,
                    horizon=10,
                    jit=False,
                    backend=FailingBackend(status="solved", x="nan", fail_on=lambda i: i > 10),
                )
                latched, expect = False, "controller-fault"

            def commands() -> list[tuple[float, float]]:
                return [(c.p1_kpa * 1e3, c.p2_kpa * 1e3) for c in tr.commands()]

            def safe() -> str | None:
                # let the rig side run on (its own watchdog acts if the link is gone)
                clock.advance(3.0)
                tr._advance_rig()
                a = tr.core.applied
                if policy in ("vent", "ramp") and a != (0.0, 0.0):
                    return f"rig applies {a} kPa 3 s later, not {policy}ed to 0"
                if policy == "hold":
                    last = tr.commands()[-1]
                    if Mode(last.mode) not in (Mode.HOLD, Mode.VENT) and not tr.core.latched:
                        return f"last command {Mode(last.mode).name}, rig not latched"
                return None

            return run_case(d, ctl, log, expect, commands, safe, latched)

        return go

    udp_kinds = [
        "frames stop",
        "NaN sensors",
        "stale sequence numbers",
        "write errors",
        *_controller_faults(),
        "solver failure (solved with NaN)",
    ]
    for kind in udp_kinds:
        cases.append((f"udp-fake/ramp: {kind}", udp_case(kind, "ramp")))
    for kind in ("frames stop", "NaN sensors", "controller exception"):
        cases.append((f"udp-fake/vent: {kind}", udp_case(kind, "vent")))

    # -- real loopback against an in-thread Emulator ------------------------------
    def loopback_case(kind: str) -> Callable[[Path], str | None]:
        def go(log: Path) -> str | None:
            from hea_opt.rig.emulator import Emulator

            plant = IdealPlant(P)
            emu = Emulator(P, plant=plant, port=0).start()
            try:
                d = UdpDriver(
                    "127.0.0.1", emu.port, P, safety=SafetyConfig.from_params(P, safe_state="vent")
                )
                sent: list[tuple[float, float]] = []
                ctl: Any = FeedforwardController(P)
                if kind == "NaN sensors":
                    ctl = _Injecting(ctl, 20, inject=lambda: setattr(plant, "nan_sensors", True))
                    latched, expect = True, "raise"
                elif kind == "frames stop":
                    # the rig's state datagrams stop arriving (commands still get through)
                    orig = d.transport.recv
                    lost = [False]

                    def recv(timeout: float) -> bytes | None:
                        if lost[0]:
                            time.sleep(max(timeout, 0.0))
                            return None
                        return orig(timeout)

                    d.transport.recv = recv  # type: ignore[method-assign]
                    ctl = _Injecting(ctl, 20, inject=lambda: lost.__setitem__(0, True))
                    latched, expect = True, "raise"
                else:
                    wrap, expect = _controller_faults()[kind]
                    ctl, latched = wrap(ctl), False

                def commands() -> list[tuple[float, float]]:
                    return list(plant.commands) + sent

                def safe() -> str | None:
                    time.sleep(0.3)  # the rig's watchdog (100 ms) acts if the link is gone
                    a = emu.core.applied
                    if a != (0.0, 0.0):
                        return f"emulator applies {a} kPa, not vented"
                    return None

                with d:
                    return run_case(d, ctl, log, expect, commands, safe, latched)
            finally:
                emu.stop()

        return go

    for kind in ("NaN sensors", "frames stop", "controller exception"):
        cases.append((f"udp-loopback/vent: {kind}", loopback_case(kind)))
    return cases


def faults(quick: bool = True) -> dict[str, Any]:
    import logging

    logging.getLogger("hea_opt").setLevel(logging.CRITICAL)  # the faults log errors on purpose
    cases = _fault_cases()
    ok = 0
    kinds: list[str] = []
    failed: list[str] = []
    with tempfile.TemporaryDirectory(prefix="hea_rel_fault_") as d:
        for i, (name, go) in enumerate(cases):
            kind = name.split(": ", 1)[1]
            if kind not in kinds:
                kinds.append(kind)
            try:
                why = go(Path(d) / f"run{i}.csv")
            except Exception as exc:  # noqa: BLE001
                why = f"the check itself failed: {type(exc).__name__}: {exc}"
            if why is None:
                ok += 1
            else:
                failed.append(f"{name}: {why}")
                print(f"[reliability] FAULT NOT SAFE/LOGGED: {name}: {why}", file=sys.stderr)
    logging.getLogger("hea_opt").setLevel(logging.NOTSET)
    _say(f"faults: {ok}/{len(cases)} safe and logged")
    return {
        "faults_injected": len(cases),
        "fault_kinds": kinds,
        "faults_safe_and_logged": ok,
        "faults_failed": failed,
    }


# ---------------------------------------------------------------------------
# Part 3: the long emulator run
# ---------------------------------------------------------------------------


def _long_reference(duration: float) -> Any:
    """Closed form through -60..60 deg and 0.1..0.4 N m/rad, 12 s period, repeated."""
    from hea_opt.trajectory import Trajectory

    t = np.arange(0.0, duration + 1e-9, 0.01)
    angle = np.radians(60.0 * np.sin(2 * np.pi * t / 12.0))
    stiffness = 0.25 + 0.15 * np.sin(2 * np.pi * t / 8.0 + 0.5)
    return Trajectory(t, angle, stiffness)


def emulator_run(quick: bool) -> dict[str, Any]:
    from hea_opt.control.registry import make_controller
    from hea_opt.errors import RigFault
    from hea_opt.model.params import PRESETS
    from hea_opt.rig.log import read_run_log
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.udp_driver import UdpDriver

    P = PRESETS["paper"]
    duration = 20.0 if quick else 120.0
    rate = 200.0
    horizon = 20
    # jit=False: compiling the QP Function costs ~30 s here and the interpreted one
    # solves in well under a period at N = 20 (median ~0.2 ms).
    ctl = make_controller("ltv", P, rate_hz=rate, horizon=horizon, jit=False)
    # A soak run on a shared VM: the emulator process can be descheduled for 50 ms and
    # more, which the default 50 ms host timeout rightly reports as a missing rig (that
    # detection is measured in bench_rig). Here the point is what the stack commands over
    # minutes, so the timeouts are wider; a fault still ends the run and is reported.
    safety = SafetyConfig.from_params(P, rig_watchdog_ms=500, timeout=0.2)
    proc, port = start_emulator_process()
    _say(
        f"long run: emulator on port {port}, LTV-MPC N={horizon} at {rate:g} Hz for {duration:g} s"
    )
    try:
        with tempfile.TemporaryDirectory(prefix="hea_rel_long_") as d:
            log = Path(d) / "long.csv"
            drv = UdpDriver("127.0.0.1", port, P, safety=safety)
            t0 = time.perf_counter()
            outcome = "complete"
            with drv:
                try:
                    res = run_closed_loop(
                        drv,
                        ctl,
                        _long_reference(duration),
                        rate_hz=rate,
                        duration=duration,
                        horizon=horizon,
                        log_path=log,
                    )
                except RigFault as exc:
                    res = getattr(exc, "run_result", None)
                    if res is None:
                        raise
                    outcome = f"ended by a fault: {exc}"
                    _say(f"long run: {outcome}")
            wall = time.perf_counter() - t0
            data = read_run_log(log)
    finally:
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    t = np.array(data["t_s"], dtype=float)
    p1 = np.array(data["p1_cmd_kpa"], dtype=float) * 1e3
    p2 = np.array(data["p2_cmd_kpa"], dtype=float) * 1e3
    # The slew limit is a rate in real time: the filter limits each step by the time
    # since the previous write, which the run records (t_sent). The log's t_s is the
    # scheduled cycle time; against it a late cycle looks like a violation, so that
    # count is reported too, separately.
    if res.t_sent is None:
        raise RuntimeError("run result without send times")
    n = min(t.size, res.t_sent.size)
    t_write = res.t_sent[:n]
    lo, hi = safety.p_min, safety.p_max
    tol = 1e-6 * hi  # the log holds 9 significant digits
    violations = 0
    over_schedule = 0
    for p in (p1, p2):
        violations += int(np.sum(~np.isfinite(p)))
        violations += int(np.sum((p < lo - tol) | (p > hi + tol)))
        dp = np.abs(np.diff(p[:n]))
        violations += int(np.sum(dp > safety.slew_rate * np.diff(t_write) + tol))
        over_schedule += int(np.sum(dp > safety.slew_rate * np.diff(t[:n]) + tol))
    s = res.summary()
    _say(
        f"long run: {res.cycles} cycles in {wall:.1f} s wall, outcome {res.outcome}, "
        f"{violations} violations, overruns {s['overrun_pct']:.3f} %, "
        f"solve median {s['solve_ms_median']:.3f} ms, fallbacks {res.fallbacks}"
    )
    return {
        "emulator_run_s": float(t[-1] + 1.0 / rate) if t.size else 0.0,
        "emulator_constraint_violations": violations,
        "emulator_outcome": outcome,
        "emulator_slew_steps_over_schedule": over_schedule,
        "emulator_overrun_pct": float(s["overrun_pct"]),
        "emulator_cycles": res.cycles,
        "emulator_controller": f"ltv (N={horizon}, jit off)",
        "emulator_fallbacks": res.fallbacks,
    }


def run(quick: bool) -> dict[str, Any]:
    t0 = time.perf_counter()
    out: dict[str, Any] = {}
    out.update(bad_inputs(quick))
    _say(f"bad inputs done in {time.perf_counter() - t0:.1f} s")
    out.update(faults(quick))
    _say(f"faults done in {time.perf_counter() - t0:.1f} s")
    out.update(emulator_run(quick))
    return out


if __name__ == "__main__":
    for key, value in run(quick="--quick" in sys.argv).items():
        print(f"{key}  {value}")
