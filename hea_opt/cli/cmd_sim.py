"""CLI of the simulated joint: ``simulate``, ``push-test``, ``step-test``, ``calibrate``.

Wherever the plant runs, ``--params`` are the planner's parameters (feedforward,
eqs (5)-(6)) and ``--plant-params FILE`` the plant's (a params TOML with an optional
``[plant]`` table); without it the plant uses ``--params`` and the default PlantConfig.
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path
from typing import Any

from hea_opt.cli.common import (
    add_params_option,
    integer,
    number,
    number_list,
    params_from_args,
    print_json,
)
from hea_opt.errors import InvalidInputError
from hea_opt.fileio import save_figure, write_text
from hea_opt.model.params import JointParams, read_toml, resolve_params


def register(sub: Any) -> None:
    s = sub.add_parser("simulate", help="open-loop run of the simulated joint")
    s.add_argument("--p1", required=True, metavar="KPA", help="pressure command 1 [kPa]")
    s.add_argument("--p2", required=True, metavar="KPA", help="pressure command 2 [kPa]")
    s.add_argument("--duration", required=True, metavar="S", help="length of the run [s]")
    s.add_argument("--theta0", default="0", metavar="DEG", help="initial angle [deg] (at rest)")
    _plant_options(s)
    s.add_argument("--log", metavar="FILE.csv", default=None, help="write every step as CSV")
    s.add_argument("--plot", metavar="FILE.png", default=None)
    s.add_argument("--json", action="store_true", help="one JSON object on stdout")
    s.set_defaults(func=cmd_simulate)

    p = sub.add_parser(
        "push-test",
        help="the paper's push test (Table II) on the plant",
        description="The paper's push test (Table II) on the plant. --json prints one "
        'object {"stiffness_cmd", "p1_kpa", "p2_kpa", "rows": [...]} for one --stiffness, '
        'and {"results": [that object per stiffness, in order]} for several.',
    )
    p.add_argument(
        "--stiffness",
        required=True,
        metavar="K[,K...]",
        help='command [Nm/rad]; several give --json {"results": [...]}',
    )
    p.add_argument("--push-deg", default="5,10,15", metavar="LIST", help="push angles [deg]")
    p.add_argument("--trials", default="5", metavar="N")
    _plant_options(p)
    p.add_argument("--plot", metavar="FILE.png", default=None)
    p.add_argument("--json", action="store_true", help="one JSON object on stdout")
    p.set_defaults(func=cmd_push_test)

    t = sub.add_parser("step-test", help="the paper's 0 -> angle -> 0 test (Fig. 7) on the plant")
    t.add_argument("--stiffness", required=True, metavar="K", help="command [Nm/rad]")
    t.add_argument("--angles", required=True, metavar="LIST", help="commanded angles [deg]")
    t.add_argument("--trials", default="5", metavar="N")
    _plant_options(t)
    t.add_argument("--plot", metavar="FILE.png", default=None)
    t.add_argument("--json", action="store_true", help="one JSON object on stdout")
    t.set_defaults(func=cmd_step_test)

    c = sub.add_parser("calibrate", help="fit spring or elongation parameters from a CSV")
    csub = c.add_subparsers(dest="what", metavar="WHAT", parser_class=type(c))
    csub.required = True
    cs = csub.add_parser("spring", help="force-displacement curve (displacement_mm,force_n)")
    cs.add_argument("--csv", required=True, metavar="FILE.csv")
    cs.add_argument("--order", default="1", choices=("1", "3"), help="polynomial order")
    cs.add_argument("--params", default=None, metavar="NAME|FILE", help="base parameters")
    cs.add_argument("--out", default=None, metavar="P.toml", help="write the params TOML")
    cs.add_argument("--json", action="store_true")
    cs.set_defaults(func=cmd_calibrate_spring)
    ce = csub.add_parser("elongation", help="a*A from a static log (p1_kpa,p2_kpa,angle_deg)")
    ce.add_argument("--csv", required=True, metavar="FILE.csv")
    ce.add_argument("--params", default=None, metavar="NAME|FILE", help="base parameters")
    ce.add_argument("--same", action="store_true", help="fit one a*A for both actuators")
    ce.add_argument("--out", default=None, metavar="P.toml", help="write the params TOML")
    ce.add_argument("--json", action="store_true")
    ce.set_defaults(func=cmd_calibrate_elongation)


def _plant_options(p: argparse.ArgumentParser) -> None:
    add_params_option(p)
    p.add_argument(
        "--plant-params",
        default=None,
        metavar="FILE",
        help="params TOML of the plant, with an optional [plant] table",
    )
    p.add_argument(
        "--hysteresis",
        default=None,
        choices=("on", "off"),
        help="override the plant's hysteresis (default: off / the file's)",
    )
    p.add_argument("--seed", default="0", metavar="N", help="sensor noise seed")


def _plant_setup(args: argparse.Namespace, planner: JointParams) -> tuple[JointParams, Any]:
    from hea_opt.sim import PlantConfig, load_plant_config

    if args.plant_params is not None:
        plant_params, cfg = load_plant_config(args.plant_params)
    else:
        plant_params, cfg = planner, PlantConfig()
    if args.hysteresis is not None:
        cfg = cfg.with_hysteresis(args.hysteresis == "on")
    return plant_params, cfg


def _save(fig: Any, path: str) -> None:
    try:
        save_figure(fig, path, dpi=120)
    except (OSError, ValueError) as exc:
        raise InvalidInputError("plot", f"cannot write {path}: {exc}") from None


# simulate -----------------------------------------------------------------------
def cmd_simulate(args: argparse.Namespace) -> int:
    from hea_opt.sim import Plant
    from hea_opt.sim.experiments import simulate

    params, label = params_from_args(args)
    p1 = number("p1", args.p1) * 1e3
    p2 = number("p2", args.p2) * 1e3
    duration = number("duration", args.duration)
    theta0 = math.radians(number("theta0", args.theta0))
    seed = integer("seed", args.seed, 0, 2**31 - 1)
    plant_params, cfg = _plant_setup(args, params)
    if args.log is not None:
        _writable("log", args.log)
    res = simulate(plant_params, p1, p2, duration, config=cfg, seed=seed, theta0=theta0)
    # the plant's own equilibrium under its force law at the applied (clamped) pressures
    settled = Plant(plant_params, cfg, seed=seed)
    settled.reset(None, p1, p2)
    th_star, k_star = settled.theta_star, settled.stiffness
    if args.log is not None:
        res.to_csv(args.log)
    if args.plot is not None:
        from hea_opt.plotting.sim import plot_simulation

        _save(plot_simulation(res), args.plot)
    summary = {
        "p1_kpa": p1 / 1e3,
        "p2_kpa": p2 / 1e3,
        "applied_p1_kpa": settled.p1 / 1e3,
        "applied_p2_kpa": settled.p2 / 1e3,
        "duration_s": float(res.t[-1]),
        "steps": int(res.t.size - 1),
        "final_angle_deg": math.degrees(float(res.theta[-1])),
        "final_encoder_deg": math.degrees(float(res.angle[-1])),
        "equilibrium_angle_deg": math.degrees(th_star),
        "stiffness_nm_per_rad": k_star,
        "effective_stiffness_nm_per_rad": settled.effective_stiffness,
        "final_p1_kpa": float(res.p1[-1]) / 1e3,
        "final_p2_kpa": float(res.p2[-1]) / 1e3,
        "final_f1_n": float(res.f1[-1]),
        "final_f2_n": float(res.f2[-1]),
        "hysteresis": cfg.hysteresis.enabled,
    }
    if args.json:
        print_json(summary)
    else:
        print(
            f"simulated {summary['duration_s']:g} s at dt = {cfg.dt * 1e3:g} ms "
            f"(params {args.plant_params or label})"
        )
        print(
            f"commands      p1 = {p1 / 1e3:.1f} kPa, p2 = {p2 / 1e3:.1f} kPa (applied "
            f"{summary['applied_p1_kpa']:.1f} / {summary['applied_p2_kpa']:.1f} kPa)"
        )
        slack = "  (K* <= 0: wires slack, no restoring spring)" if settled.slack else ""
        print(
            f"final angle   {summary['final_angle_deg']:.3f} deg (encoder "
            f"{summary['final_encoder_deg']:.3f}); plant th* = "
            f"{summary['equilibrium_angle_deg']:.3f} deg, K* = {k_star:.4f} Nm/rad{slack}"
        )
        print(
            f"final output  p1 = {summary['final_p1_kpa']:.2f} kPa, "
            f"p2 = {summary['final_p2_kpa']:.2f} kPa; tensions "
            f"{summary['final_f1_n']:.3f} / {summary['final_f2_n']:.3f} N"
        )
    return 0


def _writable(field: str, path: str) -> None:
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise InvalidInputError(field, f"folder does not exist: {parent}")


# push-test / step-test -----------------------------------------------------------
def cmd_push_test(args: argparse.Namespace) -> int:
    from hea_opt.sim.experiments import push_test

    params, _ = params_from_args(args)
    ks = number_list("stiffness", args.stiffness)
    pushes = number_list("push-deg", args.push_deg)
    trials = integer("trials", args.trials, 1, 1000)
    seed = integer("seed", args.seed, 0, 2**31 - 1)
    plant_params, cfg = _plant_setup(args, params)
    results = []
    for i, k in enumerate(ks):
        if not k > 0.0:
            raise InvalidInputError("stiffness", f"must be > 0, got {k}", index=i)
        try:
            results.append(push_test(k, pushes, trials, seed, params, plant_params, cfg))
        except InvalidInputError as exc:
            if exc.field == "push_deg":  # the option's name
                raise InvalidInputError("push-deg", exc.detail, index=exc.index) from None
            raise
    if args.plot is not None:
        from hea_opt.plotting.sim import plot_push_test

        _save(plot_push_test(results), args.plot)
    if args.json:
        if len(results) == 1:
            print_json(results[0].to_dict())
        else:
            print_json({"results": [r.to_dict() for r in results]})
        return 0
    for res in results:
        print(
            f"K_jd = {res.stiffness_cmd:g} Nm/rad  (P1 = {res.p1 / 1e3:.1f} kPa, "
            f"P2 = {res.p2 / 1e3:.1f} kPa, {trials} trials)"
        )
        print(f"  {'push [deg]':>10}  {'F mean [N]':>10}  {'F SD':>8}  {'K mean':>8}  {'K SD':>8}")
        for r in res.rows:
            print(
                f"  {r.push_deg:>10g}  {r.force_n_mean:>10.3f}  {r.force_n_sd:>8.4f}  "
                f"{r.stiffness_mean:>8.4f}  {r.stiffness_sd:>8.5f}"
            )
    return 0


def cmd_step_test(args: argparse.Namespace) -> int:
    from hea_opt.sim.experiments import step_test

    params, _ = params_from_args(args)
    k = number("stiffness", args.stiffness)
    angles = number_list("angles", args.angles)
    trials = integer("trials", args.trials, 1, 1000)
    seed = integer("seed", args.seed, 0, 2**31 - 1)
    plant_params, cfg = _plant_setup(args, params)
    res = step_test(k, angles, trials, None, seed, params, plant_params, cfg)
    if args.plot is not None:
        from hea_opt.plotting.sim import plot_step_test

        _save(plot_step_test([res]), args.plot)
    if args.json:
        print_json(res.to_dict())
        return 0
    print(f"K = {k:g} Nm/rad, hysteresis {'on' if res.hysteresis else 'off'}, {trials} trials")
    print(f"  {'cmd [deg]':>9}  {'meas [deg]':>10}  {'SD':>6}  {'miss':>6}  {'back to 0':>9}")
    for r in res.rows:
        print(
            f"  {r.cmd_deg:>9g}  {r.measured_deg_mean:>10.2f}  {r.measured_deg_sd:>6.3f}  "
            f"{r.measured_deg_mean - r.cmd_deg:>6.2f}  {r.return_deg_mean:>9.2f}"
        )
    return 0


# calibrate ----------------------------------------------------------------------
def _base(spec: str | None) -> tuple[JointParams, Any]:
    """Base params and, when ``spec`` is a TOML with a [plant] table, its PlantConfig."""
    params, _ = resolve_params(spec)
    cfg = None
    if spec is not None and Path(spec).is_file() and "plant" in read_toml(spec):
        from hea_opt.sim import load_plant_config

        params, cfg = load_plant_config(spec)
    return params, cfg


def _write_out(path: str, text: str) -> None:
    _writable("out", path)
    try:
        write_text(path, text)
    except OSError as exc:
        raise InvalidInputError("out", f"cannot write {path}: {exc}") from None


def _calibrated_text(base: JointParams, base_cfg: Any, spring: Any, elong: Any, note: str) -> str:
    from dataclasses import replace

    from hea_opt.sim.calibration import calibrated_params
    from hea_opt.sim.config import plant_toml

    p, cfg = calibrated_params(base, spring, elong)
    if base_cfg is None:
        return plant_toml(p, cfg, comment=note, spring_only=True)
    # keep the base file's [plant] table; a spring fit replaces its force law
    merged = base_cfg if spring is None else replace(base_cfg, spring=cfg.spring)
    return plant_toml(p, merged, comment=note)


def cmd_calibrate_spring(args: argparse.Namespace) -> int:
    from hea_opt.sim.calibration import fit_spring, read_spring_csv

    d, f = read_spring_csv(args.csv)
    fit = fit_spring(d, f, int(args.order))
    base, base_cfg = _base(args.params)
    if args.out is not None:
        note = (
            f"calibrated by hea-opt calibrate spring --order {fit.order} from {args.csv}\n"
            f"R^2 = {fit.r2:.6f}; k1 = k2 = first-order fit through the origin"
        )
        _write_out(args.out, _calibrated_text(base, base_cfg, fit, None, note))
    out = {
        "order": fit.order,
        "coeffs": list(fit.coeffs),
        "k_n_per_m": fit.linear_k,
        "r2": fit.r2,
        "n": fit.n,
        "out": args.out,
    }
    if args.json:
        print_json(out)
    else:
        terms = " + ".join(f"{a:.6g} d^{j + 1}" for j, a in enumerate(fit.coeffs))
        print(f"F(d) = {terms}   [N, d in m]   R^2 = {fit.r2:.5f}  ({fit.n} samples)")
        print(f"linear k = {fit.linear_k:.6g} N/m ({fit.linear_k / 1e3:.4g} N/mm)")
        if args.out:
            print(f"wrote {args.out}")
    return 0


def cmd_calibrate_elongation(args: argparse.Namespace) -> int:
    from hea_opt.sim.calibration import fit_elongation, read_elongation_csv

    p1, p2, th = read_elongation_csv(args.csv)
    base, base_cfg = _base(args.params)
    fit = fit_elongation(base, p1, p2, th, same=args.same)
    if args.out is not None:
        note = (
            f"calibrated by hea-opt calibrate elongation from {args.csv}\n"
            f"c_i = a A_i: {fit.c1:.6g}, {fit.c2:.6g} m/Pa; R^2 = {fit.r2:.6f}"
        )
        _write_out(args.out, _calibrated_text(base, base_cfg, None, fit, note))
    out = {
        "c1_m_per_pa": fit.c1,
        "c2_m_per_pa": fit.c2,
        "A1": fit.c1 / base.a,
        "A2": fit.c2 / base.a,
        "r2": fit.r2,
        "rms_deg": math.degrees(fit.rms),
        "n": fit.n,
        "out": args.out,
    }
    if args.json:
        print_json(out)
    else:
        print(
            f"a*A1 = {fit.c1:.6g} m/Pa, a*A2 = {fit.c2:.6g} m/Pa  (a = {base.a:g}: "
            f"A1 = {fit.c1 / base.a:.5g}, A2 = {fit.c2 / base.a:.5g} m^2)"
        )
        print(f"R^2 = {fit.r2:.6f}, RMS residual {math.degrees(fit.rms):.3f} deg ({fit.n} samples)")
        if args.out:
            print(f"wrote {args.out}")
    return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit("use: hea-opt simulate | push-test | step-test | calibrate")
