"""Rig loop timing over loopback UDP against the emulator (a subprocess), and timeout detection.

Figures: ``loop_200hz_overrun_pct``, ``loop_200hz_jitter_ms_p99`` (60 s; 10 s with
--quick), ``loop_1khz_overrun_pct``, ``loop_1khz_jitter_ms_p99`` (10 s; 3 s quick),
``rig_timeout_detect_ms_max`` (from sending the unanswered command to giving up) and
``rig_timeout_detected_pct`` (the emulator is frozen with SIGSTOP mid-run, 10 times;
5 quick; host timeout 50 ms).
"""

from __future__ import annotations

import signal
import subprocess
import sys
import time

import numpy as np

from hea_opt.rig.testing import start_emulator_process


def _loop(port: int, rate: float, duration: float) -> dict[str, float]:
    from hea_opt.control.base import FeedforwardController
    from hea_opt.model.params import PRESETS
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.udp_driver import UdpDriver
    from hea_opt.trajectory import Trajectory

    p = PRESETS["paper"]
    t = np.linspace(0.0, duration, int(duration * 10) + 1)
    ref = Trajectory(t, np.radians(30.0 * np.sin(0.5 * t)), np.full(t.size, 0.25))
    d = UdpDriver("127.0.0.1", port, p, safety=SafetyConfig.from_params(p, safe_state="hold"))
    with d:
        res = run_closed_loop(d, FeedforwardController(p), ref, rate_hz=rate)
    s = res.summary()
    return {"overrun_pct": s["overrun_pct"], "jitter_ms_p99": s["jitter_ms_p99"]}


def _timeouts(proc: subprocess.Popen[str], port: int, trials: int) -> tuple[float, float]:
    from hea_opt.errors import RigTimeout
    from hea_opt.model.params import PRESETS
    from hea_opt.rig.safety import SafetyConfig
    from hea_opt.rig.udp_driver import UdpDriver
    from hea_opt.types import PressureCommand

    p = PRESETS["paper"]
    d = UdpDriver(
        "127.0.0.1", port, p, safety=SafetyConfig.from_params(p, safe_state="hold", timeout=0.05)
    )
    worst, caught = 0.0, 0
    with d:
        for _ in range(trials):
            d.activate()
            for _ in range(20):
                time.sleep(0.005)
                d.read()
                d.write(PressureCommand(20e3, 20e3))
            proc.send_signal(signal.SIGSTOP)
            t0 = time.perf_counter()
            try:
                while time.perf_counter() - t0 < 1.0:
                    d.read()
            except RigTimeout:
                caught += 1
                worst = max(worst, d.last_timeout_wait)
            finally:
                proc.send_signal(signal.SIGCONT)
            time.sleep(0.2)
            d.reset()
    return worst * 1e3, 100.0 * caught / trials


def run(quick: bool) -> dict[str, float | None]:
    proc, port = start_emulator_process()
    try:
        a = _loop(port, 200.0, 10.0 if quick else 60.0)
        b = _loop(port, 1000.0, 3.0 if quick else 10.0)
        worst, pct = _timeouts(proc, port, 5 if quick else 10)
    finally:
        proc.send_signal(signal.SIGCONT)
        proc.terminate()
        try:
            proc.wait(timeout=10)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()
    return {
        "loop_200hz_overrun_pct": a["overrun_pct"],
        "loop_200hz_jitter_ms_p99": a["jitter_ms_p99"],
        "loop_1khz_overrun_pct": b["overrun_pct"],
        "loop_1khz_jitter_ms_p99": b["jitter_ms_p99"],
        "rig_timeout_detect_ms_max": worst,
        "rig_timeout_detected_pct": pct,
    }


if __name__ == "__main__":
    print(run(quick="--quick" in sys.argv))
