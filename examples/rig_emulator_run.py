"""Run the full host stack against the rig emulator over loopback UDP, headless.

Starts the emulator (the simulated joint served over the wire protocol) in this
process on 127.0.0.1 with a free port, runs the feedforward controller on a short
angle/stiffness reference at 100 Hz through a UdpDriver, and writes the run log
and its figure into the output folder (``sys.argv[1]``, default ``./out``).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

from hea_opt.control.registry import make_controller
from hea_opt.model.params import PRESETS
from hea_opt.plotting.run import plot_run
from hea_opt.rig.emulator import Emulator
from hea_opt.rig.loop import run_closed_loop
from hea_opt.rig.safety import SafetyConfig
from hea_opt.rig.udp_driver import UdpDriver
from hea_opt.trajectory import Trajectory


def main(out: Path) -> None:
    out.mkdir(parents=True, exist_ok=True)
    params = PRESETS["paper"]
    t = np.linspace(0.0, 3.0, 31)
    reference = Trajectory(t, np.radians(30.0 * np.sin(2.0 * t)), np.where(t < 1.5, 0.3, 0.15))
    safety = SafetyConfig.from_params(params, safe_state="ramp", ramp_rate=1e6)
    with Emulator(params, port=0) as emu:
        driver = UdpDriver("127.0.0.1", emu.port, params, safety=safety)
        with driver:
            controller = make_controller("feedforward", params, rate_hz=100.0, horizon=10)
            result = run_closed_loop(
                driver, controller, reference, rate_hz=100.0, log_path=out / "rig_run.csv"
            )
        counters = emu.counters()
    plot_run(result).savefig(out / "rig_run.png", dpi=110)
    s = result.summary()
    print(
        f"{emu.url}: {s['cycles']} cycles, angle rms {s['angle_rms_deg']:.2f} deg, "
        f"overruns {s['overruns']}, jitter p99 {s['jitter_ms_p99']:.3f} ms; "
        f"emulator accepted {counters['accepted']}, dropped {counters['dropped']}"
    )


if __name__ == "__main__":
    main(Path(sys.argv[1]) if len(sys.argv) > 1 else Path("out"))
