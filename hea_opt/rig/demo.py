"""The rig stack: a closed loop on SimDriver, then over UDP against the rig emulator."""

from __future__ import annotations

from pathlib import Path

import numpy as np


def demo_part(out: Path) -> None:
    """A 3 s feedforward run on the simulated joint (simulated time), then 1 s over loopback
    UDP against an in-process emulator; prints one line, writes ``rig_run.png``."""
    from hea_opt.control.base import FeedforwardController
    from hea_opt.fileio import save_figure
    from hea_opt.model.params import PRESETS
    from hea_opt.plotting.run import plot_run
    from hea_opt.rig.emulator import Emulator
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.sim_driver import SimDriver
    from hea_opt.rig.udp_driver import UdpDriver
    from hea_opt.trajectory import Trajectory

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    p = PRESETS["paper"]
    t = np.linspace(0.0, 3.0, 31)
    ref = Trajectory(t, np.radians(30.0 * np.sin(2.0 * t)), np.where(t < 1.5, 0.3, 0.15))
    from hea_opt.cli.cmd_run import start_pressures

    with SimDriver(p, initial_pressures=start_pressures(p, ref)) as sim:
        res = run_closed_loop(
            sim, FeedforwardController(p), ref, rate_hz=100.0, log_path=out / "rig_run_sim.csv"
        )
    save_figure(plot_run(res), out / "rig_run.png", dpi=110)
    safety = SafetyConfig.from_params(p, safe_state="hold")
    with Emulator(p, port=0) as emu, UdpDriver("127.0.0.1", emu.port, p, safety=safety) as udp:
        res_udp = run_closed_loop(udp, FeedforwardController(p), ref, rate_hz=100.0, duration=1.0)
    a, b = res.summary(), res_udp.summary()
    print(
        f"rig: sim {a['cycles']} cycles, angle rms {a['angle_rms_deg']:.2f} deg; "
        f"udp emulator {b['cycles']} cycles, overruns {b['overruns']}, "
        f"jitter p99 {b['jitter_ms_p99']:.3f} ms -> {out / 'rig_run.png'}"
    )
