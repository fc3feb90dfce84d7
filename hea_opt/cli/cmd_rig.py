"""``hea-opt rig-emulator`` (the simulated joint over UDP) and ``hea-opt rig selftest``."""

from __future__ import annotations

import argparse
import errno
import json
import signal
import socket
import sys
from types import FrameType
from typing import Any

from hea_opt.cli.common import (
    add_params_option,
    integer,
    number,
    params_from_args,
    print_json,
)
from hea_opt.errors import InvalidInputError


def register(sub: Any) -> None:
    e = sub.add_parser(
        "rig-emulator",
        help="serve the simulated joint over the rig protocol (UDP, real time)",
        description="Serve the simulated joint over PROTOCOL.md, rig side, in real time. "
        "Prints the bound port; stops cleanly on SIGINT/SIGTERM.",
    )
    e.add_argument("--port", default="0", help="UDP port (0: any free port, printed)")
    e.add_argument("--host", default="127.0.0.1", help="address to bind; default 127.0.0.1")
    e.add_argument(
        "--plant-params",
        metavar="FILE",
        default=None,
        help="params TOML with an optional [plant] table; default the paper preset",
    )
    e.add_argument("--hysteresis", choices=("on", "off"), default="off")
    e.add_argument("--rate", metavar="HZ", default="1000", help="plant step rate; default 1000")
    e.add_argument("--seed", default="0", help="plant noise seed")
    e.add_argument("--ramp-kpa-s", default="200", help="the rig's ramp-down rate [kPa/s]")
    e.set_defaults(func=emulator)

    r = sub.add_parser("rig", help="rig utilities (selftest)")
    rs = r.add_subparsers(dest="rig_command", metavar="SUBCOMMAND", parser_class=sub._parser_class)
    rs.required = True
    st = rs.add_parser("selftest", help="bring-up checks at low pressure")
    st.add_argument("--driver", required=True, metavar="udp://HOST:PORT|sim")
    add_params_option(st, p_max=False)
    st.add_argument("--pressure-kpa", default="30", help="test pressure [kPa]; default 30")
    st.add_argument("--watchdog-ms", default="50", help="rig watchdog used for the trip test")
    st.add_argument("--timeout-ms", default="50", help="host timeout [ms]")
    st.add_argument("--json", action="store_true", help="print the report as one JSON object")
    st.set_defaults(func=selftest)


def emulator(args: argparse.Namespace) -> int:
    from hea_opt.model.params import PRESETS
    from hea_opt.rig.emulator import Emulator
    from hea_opt.sim import PlantConfig, load_plant_config

    port = integer("port", args.port, 0, 65535)
    rate = number("rate", args.rate)
    if not 50.0 <= rate <= 100_000.0:
        raise InvalidInputError("rate", f"must be in [50, 100000] Hz, got {args.rate!r}")
    if args.plant_params is not None:
        params, cfg = load_plant_config(args.plant_params)
    else:
        params, cfg = PRESETS["paper"], PlantConfig()
    cfg = cfg.with_hysteresis(args.hysteresis == "on")
    ramp = number("ramp-kpa-s", args.ramp_kpa_s)
    if ramp <= 0:
        raise InvalidInputError("ramp-kpa-s", f"must be > 0, got {args.ramp_kpa_s!r}")
    emu = Emulator(
        params,
        cfg,
        host=args.host,
        port=port,
        rate_hz=rate,
        seed=integer("seed", args.seed, 0, 2**31 - 1),
        ramp_rate_kpa_s=ramp,
    )
    try:
        emu.start()
    except OSError as exc:
        # an address that does not resolve or is not this machine's is the host's fault
        bad_host = isinstance(exc, socket.gaierror) or exc.errno == errno.EADDRNOTAVAIL
        raise InvalidInputError(
            "host" if bad_host else "port", f"cannot bind {args.host}:{port}: {exc}"
        ) from exc

    def stop(signum: int, frame: FrameType | None) -> None:
        emu.request_stop()

    old = {s: signal.signal(s, stop) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        sys.stdout.write(f"rig emulator listening on {emu.url} (port {emu.port})\n")
        sys.stdout.flush()
        while not emu.wait(0.2):
            pass
    finally:
        emu.stop()
        for s, h in old.items():
            signal.signal(s, h)
    sys.stdout.write(f"rig emulator stopped: {json.dumps(emu.counters())}\n")
    sys.stdout.flush()
    return 0


def selftest(args: argparse.Namespace) -> int:
    from hea_opt.rig.factory import make_driver
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.selftest import run_selftest

    params, _ = params_from_args(args)
    pressure = number("pressure-kpa", args.pressure_kpa)
    if not 0.0 < pressure <= min(100.0, params.p_max_kpa):
        raise InvalidInputError(
            "pressure-kpa", f"must be in (0, 100] kPa, got {args.pressure_kpa!r}"
        )
    wd = integer("watchdog-ms", args.watchdog_ms, 5, 1000)
    timeout = number("timeout-ms", args.timeout_ms)
    if timeout <= 0:
        raise InvalidInputError("timeout-ms", f"must be > 0, got {args.timeout_ms!r}")
    safety = SafetyConfig.from_params(
        params, timeout=timeout / 1e3, safe_state="vent", rig_watchdog_ms=wd
    )
    driver = make_driver(str(args.driver), params, safety=safety)
    report = run_selftest(driver, pressure_kpa=pressure)
    if args.json:
        print_json(report.to_dict())
    else:
        for check in report.checks:
            mark = "skip" if check.skipped else ("ok  " if check.passed else "FAIL")
            sys.stdout.write(f"{mark} {check.name}: {check.detail}\n")
        sys.stdout.write("selftest passed\n" if report.passed else "selftest FAILED\n")
    return 0 if report.passed else 4
