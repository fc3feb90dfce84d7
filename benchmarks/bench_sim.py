"""Simulator speed: 10 s at 1 ms with every effect on (issue 3 asks a real-time factor >= 20).

Every effect: hysteresis (10-play PI), pressure-dependent regulator lag with dead time,
dead-band and rate limits, payload with gravity, an external torque function, and a
sensor read (encoder, noisy pressures, load cells) every step; the commands change
every 100 ms so the regulators and the hysteresis are always working.
"""

from __future__ import annotations

import math
import time

from hea_opt.model.params import PRESETS
from hea_opt.sim import Plant, PlantConfig


def _once(duration: float) -> float:
    cfg = PlantConfig().with_hysteresis(True).with_joint(payload_mass=0.02, gravity=9.81)
    plant = Plant(
        PRESETS["paper"], cfg, seed=1, external_torque=lambda t: 0.005 * math.sin(3.0 * t)
    )
    plant.reset(None, 150e3, 150e3)
    n = int(round(duration / cfg.dt))
    t0 = time.perf_counter()
    for k in range(n):
        phase = (k // 100) % 4
        p1 = 150e3 + 60e3 * (phase == 1) - 40e3 * (phase == 3)
        p2 = 150e3 - 50e3 * (phase == 1) + 30e3 * (phase == 3)
        plant.step(p1, p2)
        plant.read()
    return time.perf_counter() - t0


def run(quick: bool) -> dict[str, float | None]:
    duration = 10.0
    reps = 1 if quick else 5
    best = min(_once(duration) for _ in range(reps))
    return {"sim_realtime_factor": duration / best, "sim_step_us": best / (duration / 1e-3) * 1e6}
