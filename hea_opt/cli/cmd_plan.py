"""``plan``: a feasible angle-stiffness trajectory from a waypoint CSV (issue 4)."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from hea_opt.cli.common import add_params_option, number, params_from_args, print_json
from hea_opt.errors import InvalidInputError
from hea_opt.fileio import save_figure
from hea_opt.sim.config import PlantConfig

EXIT_OK = 0
EXIT_MOVED = 3


def register(sub: argparse._SubParsersAction) -> None:
    p = sub.add_parser(
        "plan",
        help="plan a feasible trajectory from waypoints",
        description=(
            "Plan pressures that make the joint follow angle-stiffness waypoints "
            "(CSV t_s,angle_deg,stiffness_nm_per_rad[,torque_nm]). Exit 0 if every "
            "waypoint was feasible and met, 3 if some were moved or missed (the plan "
            "is still written), 2 on bad input."
        ),
    )
    p.add_argument("waypoints", metavar="WAYPOINTS.csv")
    p.add_argument("--out", required=True, metavar="TRAJ.csv", help="trajectory CSV to write")
    p.add_argument("--dt", default="0.01", metavar="S", help="output interval [s] (default 0.01)")
    p.add_argument(
        "--objective",
        default="track",
        choices=("track", "energy", "time"),
        help="track (default), energy (low pressures) or time (earliest arrival)",
    )
    p.add_argument(
        "--slew",
        default=None,
        metavar="KPA_PER_S",
        help="pressure slew limit [kPa/s] (default: the regulators' fill/exhaust rate)",
    )
    p.add_argument(
        "--k-max",
        action="append",
        default=[],
        metavar="T0:T1:K",
        help="stiffness ceiling K [Nm/rad] between T0 and T1 [s] (repeatable)",
    )
    p.add_argument(
        "--k-min",
        action="append",
        default=[],
        metavar="T0:T1:K",
        help="stiffness floor K [Nm/rad] between T0 and T1 [s] (repeatable)",
    )
    p.add_argument(
        "--angle-tol",
        default="0.5",
        metavar="DEG",
        help="waypoint angle tolerance [deg] (default 0.5)",
    )
    p.add_argument(
        "--k-tol",
        default="0.02",
        metavar="NM_PER_RAD",
        help="waypoint stiffness tolerance [Nm/rad] (default 0.02)",
    )
    p.add_argument(
        "--angle-limits",
        default="-90:90",
        metavar="LO:HI",
        help="allowed angles [deg] (default -90:90)",
    )
    p.add_argument(
        "--hold",
        default="zoh",
        choices=("zoh", "linear"),
        help="how the commands will be replayed between samples: held for dt "
        "(zoh, default: a controller at the plan's dt) or interpolated",
    )
    add_params_option(p)
    p.add_argument("--plot", default=None, metavar="FILE.png", help="write the plan's figure")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=cmd_plan)


def _plant_config(spec: str | None) -> PlantConfig:
    """The ``[plant]`` table of a params TOML file, else the default plant config."""
    from hea_opt.sim.config import load_plant_config

    if spec is not None and (spec.endswith(".toml") or Path(spec).is_file()):
        return load_plant_config(spec)[1]
    return PlantConfig()


def cmd_plan(args: argparse.Namespace) -> int:
    from hea_opt.errors import PlanningError
    from hea_opt.planner import Corridor, PlanConfig, plan, read_waypoints

    params, label = params_from_args(args)
    dt = number("dt", args.dt)
    slew = None if args.slew is None else number("slew", args.slew)
    parts = str(args.angle_limits).split(":")
    if len(parts) != 2:
        raise InvalidInputError("angle-limits", f"expected LO:HI, got {args.angle_limits!r}")
    limits = (number("angle-limits", parts[0]), number("angle-limits", parts[1]))
    corridors = tuple(Corridor.parse("k_max", s) for s in args.k_max) + tuple(
        Corridor.parse("k_min", s) for s in args.k_min
    )
    out = Path(args.out)
    if not out.parent.exists():
        raise InvalidInputError("out", f"folder does not exist: {out.parent}")
    config = PlanConfig(
        dt=dt,
        objective=args.objective,
        slew_kpa_per_s=slew,
        angle_limits_deg=limits,
        corridors=corridors,
        angle_tol_deg=number("angle-tol", args.angle_tol),
        stiffness_tol=number("k-tol", args.k_tol),
        plant=_plant_config(args.params),
        hold=args.hold,
    )
    wp = read_waypoints(args.waypoints)
    try:
        result = plan(params, wp, config)
    except PlanningError as exc:
        raise PlanningError(f"no plan written: {exc}", exc.result) from exc
    result.trajectory.to_csv(out)
    summary = result.summary()
    summary["params"] = label
    summary["out"] = str(out)
    if args.plot:
        from hea_opt.plotting.planner import plot_plan

        fig = plot_plan(result)
        save_figure(fig, args.plot, dpi=120)
        summary["plot"] = str(args.plot)
    if args.json:
        print_json(summary)
    else:
        ok = "feasible" if result.feasible else "NOT as asked"
        print(f"plan ({result.objective}, params {label}): {ok}; wrote {out}")
        for m in result.moved:
            print(
                f"  waypoint {m.index} moved ({m.reason}): "
                f"{math.degrees(m.angle_from):.2f} deg, {m.stiffness_from:.3f} Nm/rad -> "
                f"{math.degrees(m.angle_to):.2f} deg, {m.stiffness_to:.3f} Nm/rad"
            )
        for i in result.missed:
            print(f"  waypoint {i} not met within tolerance (out of reach in time)")
        print(
            f"  duration {summary['duration_s']:.2f} s, arrival {summary['arrival_s']:.2f} s, "
            f"peak {summary['peak_pressure_kpa']:.1f} kPa, peak slew "
            f"{summary['peak_slew_kpa_per_s']:.0f} kPa/s, pressure-time integral "
            f"{summary['pressure_time_integral_kpa_s']:.1f} kPa s, solved in "
            f"{summary['solve_s']:.2f} s"
        )
    return EXIT_OK if result.feasible else EXIT_MOVED
