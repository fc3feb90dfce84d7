"""``solve``, ``envelope``, ``params``, ``reproduce`` and ``demo``."""

from __future__ import annotations

import argparse
import csv
import importlib
import math
import sys
from pathlib import Path
from typing import Any

import numpy as np

from hea_opt.cli.common import (
    add_params_option,
    number,
    number_range,
    params_from_args,
    print_json,
)
from hea_opt.fileio import atomic_write, save_figure
from hea_opt.model.params import PRESET_DOCS, PRESETS, JointParams, resolve_params

EXIT_INFEASIBLE = 3


def register(sub: Any) -> None:
    p = sub.add_parser("solve", help="pressures for a target angle and stiffness")
    p.add_argument("--angle", required=True, metavar="DEG", help="target angle [deg]")
    p.add_argument("--stiffness", required=True, metavar="NM_PER_RAD", help="target [Nm/rad]")
    p.add_argument("--torque", default="0", metavar="NM", help="load torque [Nm], paper's sign")
    p.add_argument("--method", choices=("casadi", "closed"), default="casadi")
    add_params_option(p)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=cmd_solve)

    e = sub.add_parser("envelope", help="feasible stiffness band per angle")
    e.add_argument("--angles", default="-90:90:1", metavar="START:STOP:STEP", help="[deg]")
    e.add_argument("--torque", default="0", metavar="NM", help="load torque [Nm], paper's sign")
    e.add_argument("--method", choices=("casadi", "closed"), default="casadi")
    add_params_option(e)
    e.add_argument("--json", action="store_true")
    e.add_argument("--plot", metavar="FILE.png", default=None)
    e.add_argument("--csv", metavar="FILE", default=None)
    e.set_defaults(func=cmd_envelope)

    pp = sub.add_parser("params", help="list or show parameter sets")
    psub = pp.add_subparsers(
        dest="params_command", metavar="list|show", parser_class=sub._parser_class
    )
    psub.required = True
    pl = psub.add_parser("list", help="the named presets")
    pl.set_defaults(func=cmd_params_list)
    ps = psub.add_parser("show", help="one preset or TOML file")
    ps.add_argument("spec", nargs="?", default=None, metavar="NAME|FILE")
    ps.add_argument("--json", action="store_true")
    ps.set_defaults(func=cmd_params_show)

    r = sub.add_parser("reproduce", help="check the paper's numbers and write its figures")
    r.add_argument("--out", default="reproduce", metavar="DIR")
    r.set_defaults(func=cmd_reproduce)

    d = sub.add_parser("demo", help="the main job on the paper's joint, simulated")
    d.add_argument("--out", default="hea_opt_demo", metavar="DIR")
    d.set_defaults(func=cmd_demo)


# solve ----------------------------------------------------------------------
def cmd_solve(args: argparse.Namespace) -> int:
    from hea_opt.model.solve import solve_pressures

    angle_deg = number("angle", args.angle)
    stiffness = number("stiffness", args.stiffness)
    torque = number("torque", args.torque)
    params, label = params_from_args(args)
    sol = solve_pressures(params, math.radians(angle_deg), stiffness, torque, method=args.method)
    nearest = None
    if sol.nearest is not None:
        nearest = {
            "angle_deg": math.degrees(sol.nearest.angle),
            "stiffness_nm_per_rad": sol.nearest.stiffness,
            "p1_kpa": sol.nearest.p1 / 1e3,
            "p2_kpa": sol.nearest.p2 / 1e3,
        }
    out = {
        "status": sol.status.value,
        "angle_deg": angle_deg,
        "stiffness_nm_per_rad": stiffness,
        "torque_nm": torque,
        "p1_kpa": None if sol.p1 is None else sol.p1 / 1e3,
        "p2_kpa": None if sol.p2 is None else sol.p2 / 1e3,
        "nearest": nearest,
        "params": label,
    }
    if args.json:
        print_json(out)
    else:
        print(f"target   {angle_deg:g} deg, {stiffness:g} Nm/rad, torque {torque:g} Nm [{label}]")
        if sol.found:
            print(
                f"status   optimal\n"
                f"P1       {out['p1_kpa']:.2f} kPa\n"
                f"P2       {out['p2_kpa']:.2f} kPa"
            )
        else:
            print("status   infeasible")
            if nearest is None:
                print("nearest  none: nothing is feasible with these parameters")
            else:
                print(
                    f"nearest  {nearest['angle_deg']:.3f} deg, "
                    f"{nearest['stiffness_nm_per_rad']:.4f}"
                    f" Nm/rad: P1 {nearest['p1_kpa']:.2f} kPa, P2 {nearest['p2_kpa']:.2f} kPa"
                )
    return 0 if sol.found else EXIT_INFEASIBLE


# envelope -------------------------------------------------------------------
def cmd_envelope(args: argparse.Namespace) -> int:
    from hea_opt.model.envelope import envelope, workspace_map

    angles_deg = number_range("angles", args.angles)
    torque = number("torque", args.torque)
    params, label = params_from_args(args)
    env = envelope(params, np.radians(angles_deg), torque, method=args.method)

    def nullable(a: np.ndarray) -> list[float | None]:
        return [float(v) if math.isfinite(v) else None for v in a]

    if args.csv:

        def write_csv(tmp: Path) -> None:
            with tmp.open("w", newline="") as fh:
                w = csv.writer(fh)
                w.writerow(["angle_deg", "k_min", "k_max"])
                for d, lo, hi in zip(angles_deg, env.k_min, env.k_max, strict=True):
                    w.writerow(
                        [
                            f"{d:.9g}",
                            "" if math.isnan(lo) else f"{lo:.9g}",
                            "" if math.isnan(hi) else f"{hi:.9g}",
                        ]
                    )

        atomic_write(Path(args.csv), write_csv)
    if args.plot:
        from hea_opt.plotting.model import plot_envelope

        ws = workspace_map(
            params,
            np.radians(np.linspace(angles_deg[0], angles_deg[-1], 181)),
            np.linspace(
                0.0, max(0.05, float(np.nanmax(env.k_max)) if env.feasible.any() else 0.8), 121
            ),
            torque,
        )
        save_figure(plot_envelope(env, ws), args.plot)
    if args.json:
        print_json(
            {
                "angle_deg": angles_deg,
                "k_min": nullable(env.k_min),
                "k_max": nullable(env.k_max),
                "torque_nm": torque,
                "params": label,
            }
        )
    else:
        print(
            f"envelope [{label}], torque {torque:g} Nm, "
            f"{params.p_min_kpa:g}-{params.p_max_kpa:g} kPa,"
            f" floor {params.k_floor:g} Nm/rad"
        )
        print(f"{'angle_deg':>10} {'k_min':>10} {'k_max':>10}")
        for d, lo, hi in zip(angles_deg, env.k_min, env.k_max, strict=True):
            if math.isnan(lo):
                print(f"{d:10.3f} {'empty':>10} {'':>10}")
            else:
                print(f"{d:10.3f} {lo:10.4f} {hi:10.4f}")
    return 0


# params ---------------------------------------------------------------------
def cmd_params_list(args: argparse.Namespace) -> int:
    for name in sorted(PRESETS):
        print(f"{name:14s} {PRESET_DOCS[name]}")
    return 0


def cmd_params_show(args: argparse.Namespace) -> int:
    params, label = resolve_params(args.spec)
    data: dict[str, Any] = params.to_dict()
    derived = {
        "c1_m_per_pa": params.c1,
        "c2_m_per_pa": params.c2,
        "k_zero_pressure_nm_per_rad": params.k_zero_pressure,
    }
    if args.json:
        print_json({"name": label, "params": data, "derived": derived})
    else:
        print(f"# {label}: {PRESET_DOCS.get(label, 'from file')}")
        for k, v in {**data, **derived}.items():
            print(f"{k:28s} {v:.6g}")
    return 0


# reproduce ------------------------------------------------------------------
def write_model_figures(params: JointParams, out: Path, suffix: str) -> list[Path]:
    from hea_opt.model.envelope import envelope, workspace_map
    from hea_opt.plotting.model import plot_envelope, plot_pressure_map

    th = np.radians(np.linspace(-90.0, 90.0, 181))
    env = envelope(params, th)
    ws = workspace_map(params, th, np.linspace(0.0, 0.8, 161))
    paths = [out / f"fig6_pressures_{suffix}.png", out / f"envelope_{suffix}.png"]
    save_figure(plot_pressure_map(params), paths[0])
    save_figure(plot_envelope(env, ws), paths[1])
    return paths


def cmd_reproduce(args: argparse.Namespace) -> int:
    from hea_opt.model.reproduce import all_checks

    out = Path(args.out)
    checks = all_checks()
    print("The paper's numbers, quoted vs computed")
    for c in checks:
        print(f"[{'holds' if c.holds else 'FAILS'}] {c.name}")
        print(f"        paper:    {c.quoted}")
        print(f"        computed: {c.computed}")
        if c.note:
            print(f"        {c.note}")
    written = []
    for name in ("paper", "paper-table1"):
        written += write_model_figures(PRESETS[name], out, name.replace("-", "_"))
    print("figures: " + ", ".join(str(p) for p in written))
    return 0


# demo -----------------------------------------------------------------------
DEMO_PARTS = (
    "hea_opt.sim.demo",
    "hea_opt.planner.demo",
    "hea_opt.control.demo",
    "hea_opt.rig.demo",
)


def cmd_demo(args: argparse.Namespace) -> int:
    from hea_opt.model.solve import solve_pressures

    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    params = PRESETS["paper"]
    print("== hea_opt demo: the paper's joint (preset 'paper'), simulated ==")
    print("[1] worked example: -30 deg at 0.2 Nm/rad (the paper quotes P1 = 126, P2 = 186 kPa)")
    sol = solve_pressures(params, math.radians(-30.0), 0.2)
    if sol.p1 is not None and sol.p2 is not None:
        print(
            f"    CasADi solve: P1 = {sol.p1 / 1e3:.1f} kPa, P2 = {sol.p2 / 1e3:.1f} kPa "
            f"(first call, incl. building the CasADi functions: {sol.solve_time * 1e3:.1f} ms)"
        )
    print("[2] feasible envelope and pressure map")
    for p in write_model_figures(params, out, "paper"):
        print(f"    wrote {p}")
    step = 3
    for module_name in DEMO_PARTS:
        try:
            module = importlib.import_module(module_name)
        except ModuleNotFoundError:
            continue
        title = module.__doc__.strip().splitlines()[0] if module.__doc__ else module_name
        print(f"[{step}] {title.replace('``', '')}")
        sys.stdout.flush()
        module.demo_part(out)
        step += 1
    print(f"done: figures in {out}/")
    return 0
