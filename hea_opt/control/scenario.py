"""The MPC acceptance scenario of issue 5, shared by the benchmark, the slow test and the demo.

A planner trajectory through -60..60 deg and 0.1..0.4 N m/rad, followed at 100 Hz
with N = 50 on the simulated joint with hysteresis on, 10 % error in k and in a*A
(the plant's, against the controller's model), 30 ms dead time and an 80 ms lag,
through the rig's closed loop (:func:`hea_opt.rig.loop.run_closed_loop` on a
:class:`~hea_opt.rig.sim_driver.SimDriver`, simulated time).

The driver starts vented (0 kPa), as the rig does; the trajectory holds its first
point for ``SETTLE`` seconds and the figures are taken after it. "Steady state" is
the final hold (the last second).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import Any

import numpy as np

from hea_opt.control.base import Controller, FeedforwardController
from hea_opt.control.prediction import ModelConfig
from hea_opt.model.params import JointParams, get_preset
from hea_opt.trajectory import Trajectory

RATE_HZ = 100.0
HORIZON = 50
SETTLE = 1.0  # [s]
STEADY = 1.0  # [s] at the end
ERROR = 0.10  # relative error of the plant's k and a*A
DEAD_TIME = 0.030
LAG = 0.080

#: (t [s], angle [deg], stiffness [N m/rad]) of the planner's waypoints.
WAYPOINTS = (
    (0.0, 0.0, 0.3),
    (SETTLE, 0.0, 0.3),
    (2.5, 60.0, 0.1),
    (4.0, -60.0, 0.4),
    (5.5, 30.0, 0.25),
    (7.0, -30.0, 0.15),
    (8.5, 0.0, 0.3),
    (10.0, 0.0, 0.3),
)


def plant_setup(params: JointParams) -> tuple[JointParams, Any]:
    """The plant's parameters (10 % off) and its config (hysteresis, 30 ms, 80 ms)."""
    from hea_opt.sim import PlantConfig

    plant_params = params.with_(
        k1=params.k1 * (1 + ERROR), k2=params.k2 * (1 + ERROR), a=params.a * (1 + ERROR)
    )
    cfg = (
        PlantConfig()
        .with_hysteresis(True)
        .with_regulator(dead_time=DEAD_TIME, tau=LAG, tau_per_pa=0.0)
    )
    return plant_params, cfg


def controller_model() -> ModelConfig:
    """What the controllers know of the regulators (the nominal 30 ms and 80 ms)."""
    return ModelConfig(lag=LAG, lag_per_pa=0.0, dead_time=DEAD_TIME)


def reference(params: JointParams, quick: bool = False) -> Trajectory:
    """The planner's trajectory through :data:`WAYPOINTS` (planned on the nominal model)."""
    from hea_opt.planner.core import PlanConfig, plan
    from hea_opt.planner.waypoints import Waypoints

    _, cfg = plant_setup(params)
    wps = WAYPOINTS[:5] + ((7.0, 30.0, 0.25),) if quick else WAYPOINTS
    t, a, k = (np.array(c, dtype=float) for c in zip(*wps, strict=True))
    result = plan(params, Waypoints.from_degrees(t, a, k), PlanConfig(plant=cfg))
    return result.trajectory


def make(name: str, params: JointParams, **options: Any) -> Controller:
    """A controller of the scenario by name ("feedforward", "ltv", "nmpc")."""
    from hea_opt.control.registry import make_controller

    if name == "feedforward":
        return FeedforwardController(params)
    return make_controller(
        name, params, rate_hz=RATE_HZ, horizon=HORIZON, model=controller_model(), **options
    )


def metrics(res: Any, params: JointParams, outputs: list[Any] | None = None) -> dict[str, Any]:
    """The acceptance figures of one run (``res`` a RunResult)."""
    t = res.t
    tracking = t >= SETTLE - 1e-9
    steady = t >= t[-1] - STEADY + 1e-9
    err = np.degrees(res.angle - res.angle_ref)
    kerr = res.stiffness_est - res.stiffness_ref
    sent = np.vstack([res.p1_cmd, res.p2_cmd])
    bad = _violations(sent, params)
    if outputs is not None:
        bad += _violations(np.array([[o.p1, o.p2] for o in outputs]).T, params)
    st = res.solve_time * 1e3
    return {
        "angle_rms_deg": float(np.sqrt(np.mean(err[tracking] ** 2))),
        "angle_rms_steady_deg": float(np.sqrt(np.mean(err[steady] ** 2))),
        "angle_max_deg": float(np.max(np.abs(err[tracking]))),
        "stiffness_rms": float(np.sqrt(np.mean(kerr[tracking] ** 2))),
        # the same over the whole run, the vented start included
        "angle_rms_full_deg": float(np.sqrt(np.mean(err**2))),
        "stiffness_rms_full": float(np.sqrt(np.mean(kerr[np.isfinite(kerr)] ** 2))),
        "pressure_violations": bad,
        "step_ms_median": float(np.median(st)),
        "step_ms_p99": float(np.percentile(st, 99)),
        "fallbacks": int(res.fallbacks),
        "overruns": int(res.overruns),
        "faults": int(res.faults),
        "cycles": int(res.cycles),
    }


def _violations(p: Any, params: JointParams) -> int:
    """Entries that are non-finite or outside [p_min, p_max] (NaN fails every comparison)."""
    ok = np.isfinite(p) & (p >= params.p_min) & (p <= params.p_max)
    return int(np.sum(~ok))


def run_one(
    name: str,
    params: JointParams,
    ref: Trajectory,
    seed: int = 0,
    controller: Controller | None = None,
) -> tuple[dict[str, Any], Any]:
    """Run one controller through the rig loop; returns (metrics, RunResult)."""
    from hea_opt.rig.loop import run_closed_loop
    from hea_opt.rig.sim_driver import SimDriver

    plant_params, cfg = plant_setup(params)
    ctrl = controller if controller is not None else make(name, params)
    outputs: list[Any] = []

    class _Recorder:
        def reset(self) -> None:
            ctrl.reset()

        def step(self, state: Any, window: Trajectory) -> Any:
            out = ctrl.step(state, window)
            outputs.append(out)
            return out

    driver = SimDriver(plant_params, plant_config=cfg, seed=seed)
    res = run_closed_loop(driver, _Recorder(), ref, rate_hz=RATE_HZ, horizon=HORIZON)
    return metrics(res, params, outputs), res


def acceptance_run(
    controllers: Iterable[str] = ("ltv", "nmpc"),
    params: JointParams | None = None,
    quick: bool = False,
) -> dict[str, dict[str, Any]]:
    """Feedforward and each MPC on the scenario; figures by controller name."""
    par = params or get_preset("paper")
    ref = reference(par, quick=quick)
    out: dict[str, dict[str, Any]] = {}
    for name in ("feedforward", *controllers):
        out[name], _ = run_one(name, par, ref)
    ff = out["feedforward"]["angle_rms_deg"]
    for name in controllers:
        r = out[name]
        r["improvement_over_ff"] = ff / r["angle_rms_deg"] if r["angle_rms_deg"] > 0 else math.inf
    return out
