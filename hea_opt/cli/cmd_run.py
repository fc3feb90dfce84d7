"""``hea-opt run``: a controller against the simulated joint, the emulator or the rig."""

from __future__ import annotations

import argparse
import math
import signal
import sys
from pathlib import Path
from types import FrameType
from typing import Any

from hea_opt.cli.common import (
    add_params_option,
    integer,
    params_from_args,
    positive,
    print_json,
)
from hea_opt.errors import InvalidInputError
from hea_opt.fileio import save_figure

EXIT_RIG = 4


def register(sub: Any) -> None:
    p = sub.add_parser(
        "run",
        help="run a controller in closed loop (simulated joint, emulator or rig)",
        description="Run a controller in closed loop against --driver sim or udp://HOST:PORT.",
    )
    p.add_argument(
        "--reference",
        required=True,
        metavar="TRAJ.csv",
        help="reference trajectory (the planner's CSV)",
    )
    p.add_argument(
        "--controller",
        default="feedforward",
        choices=("mpc", "nmpc", "ltv", "feedforward"),
        help="default: feedforward",
    )
    p.add_argument(
        "--driver",
        default="sim",
        metavar="sim|udp://HOST:PORT",
        help="default: sim (simulated time)",
    )
    add_params_option(p)
    p.add_argument(
        "--plant-params",
        metavar="FILE",
        default=None,
        help="params TOML for the simulated plant (sim only); default: --params",
    )
    p.add_argument(
        "--hysteresis",
        choices=("on", "off"),
        default="off",
        help="plant hysteresis (sim only); default off",
    )
    p.add_argument("--seed", default="0", help="plant noise seed (sim only)")
    p.add_argument(
        "--duration", metavar="S", default=None, help="run length [s]; default the reference's"
    )
    p.add_argument("--rate", metavar="HZ", default="100", help="control rate [Hz]; default 100")
    p.add_argument("--horizon", metavar="N", default="50", help="MPC horizon [steps]; default 50")
    p.add_argument(
        "--safe-state",
        choices=("ramp", "hold", "vent"),
        default="ramp",
        help="safe state on stop, fault and lost link; default ramp",
    )
    p.add_argument(
        "--ramp-kpa-s",
        metavar="KPA_S",
        default="200",
        help="ramp-down rate of the ramp safe state [kPa/s]; default 200",
    )
    p.add_argument(
        "--slew-kpa-s",
        metavar="KPA_S",
        default=None,
        help="command slew limit [kPa/s] of the safety layer and, for an MPC, of its hard "
        "constraint; default: the safety layer 3000, the MPC its own 2000",
    )
    p.add_argument(
        "--keep-latch",
        action="store_true",
        help="refuse to start when the rig shows a watchdog latch an earlier session left "
        "(default: reset it at activation and report rig_latch_cleared in the summary)",
    )
    p.add_argument(
        "--timeout-ms",
        metavar="MS",
        default="50",
        help="host timeout for a missing state reply [ms]; default 50",
    )
    p.add_argument(
        "--rig-watchdog-ms",
        metavar="MS",
        default=None,
        help="rig-side watchdog sent in every command [ms]; default max(100, 3 control periods)",
    )
    p.add_argument("--log", metavar="RUN.csv", default=None, help="per-cycle CSV log")
    p.add_argument("--plot", metavar="RUN.png", default=None, help="write the run figure")
    p.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    p.set_defaults(func=run)


def start_pressures(params: Any, reference: Any) -> tuple[float, float]:
    """Where a simulated run starts: settled at the reference's first feedforward [Pa].

    The reference's own pressures when it carries them, else eqs (5)-(6) for its
    first sample; clipped to the bounds.
    """
    if reference.p1 is not None and reference.p2 is not None:
        p1, p2 = float(reference.p1[0]), float(reference.p2[0])
    else:
        from hea_opt.model.equilibrium import inverse_pressures

        tau = 0.0 if reference.torque is None else float(reference.torque[0])
        a, b = inverse_pressures(
            params, float(reference.angle[0]), float(reference.stiffness[0]), tau
        )
        p1, p2 = float(a), float(b)
    clip = lambda x: min(max(x, params.p_min), params.p_max)  # noqa: E731
    return clip(p1), clip(p2)


def build_driver(args: argparse.Namespace, params: Any, rate: float, reference: Any = None) -> Any:
    """The driver and its safety config from the CLI options.

    With ``--driver sim`` and a reference, the simulated joint starts settled at the
    reference's first feedforward pressures, as an operator would pre-pressurise the rig.
    """
    from hea_opt.rig.safety import SafetyConfig

    timeout = positive("timeout-ms", args.timeout_ms) / 1e3
    if args.rig_watchdog_ms is None:
        wd = max(100, int(math.ceil(3e3 / rate)))
        if wd > 1000:
            raise InvalidInputError(
                "rate", f"{rate} Hz is too slow for the rig watchdog (at most 1000 ms; use >= 3 Hz)"
            )
    else:
        wd = integer("rig-watchdog-ms", args.rig_watchdog_ms, 5, 1000)
    safety = SafetyConfig.from_params(
        params,
        timeout=timeout,
        safe_state=args.safe_state,
        ramp_rate=positive("ramp-kpa-s", args.ramp_kpa_s) * 1e3,
        rig_watchdog_ms=wd,
        **(
            {}
            if args.slew_kpa_s is None
            else {"slew_rate": positive("slew-kpa-s", args.slew_kpa_s) * 1e3}
        ),
    )
    url = str(args.driver)
    if url == "sim":
        from hea_opt.rig.sim_driver import SimDriver
        from hea_opt.sim import PlantConfig, load_plant_config

        if args.plant_params is not None:
            plant_params, cfg = load_plant_config(args.plant_params)
        else:
            plant_params, cfg = params, PlantConfig()
        cfg = cfg.with_hysteresis(args.hysteresis == "on")
        seed = integer("seed", args.seed, 0, 2**31 - 1)
        p0 = None if reference is None else start_pressures(params, reference)
        return SimDriver(
            plant_params, plant_config=cfg, seed=seed, safety=safety, initial_pressures=p0
        )
    if args.plant_params is not None:
        raise InvalidInputError("plant-params", "only with --driver sim")
    if args.hysteresis == "on":
        raise InvalidInputError("hysteresis", "only with --driver sim")
    from hea_opt.rig.factory import make_driver

    return make_driver(url, params, safety=safety)


class _Terminated(KeyboardInterrupt):
    """SIGTERM, handled like Ctrl-C: safe stop, closed log."""


def _on_sigterm(signum: int, frame: FrameType | None) -> None:
    raise _Terminated()


def run(args: argparse.Namespace) -> int:
    from hea_opt.control.registry import make_controller
    from hea_opt.errors import RigFault
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.trajectory import Trajectory

    params, _ = params_from_args(args)
    reference = Trajectory.from_csv(args.reference)
    rate = positive("rate", args.rate)
    horizon = integer("horizon", args.horizon, 1, 100_000)
    duration = None if args.duration is None else positive("duration", args.duration)
    if args.log is not None and not Path(args.log).parent.exists():
        raise InvalidInputError("log", f"folder does not exist: {Path(args.log).parent}")
    if args.plot is not None and not Path(args.plot).parent.exists():
        raise InvalidInputError("plot", f"folder does not exist: {Path(args.plot).parent}")
    driver = build_driver(args, params, rate, reference)
    driver.clear_stale_watchdog = not args.keep_latch
    options: dict[str, Any] = {}
    if args.slew_kpa_s is not None and args.controller != "feedforward":
        # the MPC's hard slew constraint and the safety layer's limit are the same number
        options["slew"] = positive("slew-kpa-s", args.slew_kpa_s) * 1e3
    controller = make_controller(args.controller, params, rate_hz=rate, horizon=horizon, **options)

    previous = signal.signal(signal.SIGTERM, _on_sigterm)
    result = None
    runtime_refusal: str | None = None
    try:
        with driver:
            try:
                result = run_closed_loop(
                    driver,
                    controller,
                    reference,
                    rate_hz=rate,
                    duration=duration,
                    horizon=horizon,
                    log_path=args.log,
                )
            except (RigFault, KeyboardInterrupt) as exc:
                result = getattr(exc, "run_result", None)
                raise
            except InvalidInputError as exc:
                result = getattr(exc, "run_result", None)
                if result is None:
                    raise  # refused before the loop started: bad input, exit 2
                # refused once running (a controller's output or a measurement the
                # safety layer would not pass): the rig is already safe-stopped
                runtime_refusal = str(exc)
            finally:
                if result is not None:
                    _outputs(args, result)
    finally:
        signal.signal(signal.SIGTERM, previous)
    if runtime_refusal is not None:
        sys.stderr.write(f"hea-opt run: fault: stopped safely: {runtime_refusal}\n")
        return EXIT_RIG
    if result.outcome == "controller-fault":
        sys.stderr.write(f"hea-opt run: fault: {result.error}\n")
        return EXIT_RIG
    return 0


def _outputs(args: argparse.Namespace, result: Any) -> None:
    if args.plot is not None and result.cycles:
        from hea_opt.plotting.run import plot_run

        save_figure(plot_run(result), args.plot, dpi=110)
    summary = result.summary()
    if args.log is not None:
        summary["log"] = str(args.log)
    if args.json:
        print_json(summary)
    else:
        sys.stdout.write(
            f"{result.outcome}: {result.cycles} cycles at {result.rate_hz:g} Hz, angle rms "
            f"{summary['angle_rms_deg']:.3f} deg (max {summary['angle_max_deg']:.3f}), stiffness "
            f"rms {summary['stiffness_rms']:.4f} N m/rad, overruns {summary['overruns']}, "
            f"fallbacks {summary['fallbacks']}, faults {summary['faults']}\n"
        )
