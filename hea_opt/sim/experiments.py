"""The paper's experiments on the plant: push test (Table II), step test (Fig. 7), open-loop runs.

All functions take the *planner's* parameters (which compute the feedforward
pressures from eqs (5)-(6)) and, separately, the *plant's* parameters and config
(model mismatch). Angles in the results are in degrees, as in the paper's tables.
"""

from __future__ import annotations

import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.fileio import write_csv_columns
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import DEFAULT_PRESET, PRESETS, JointParams
from hea_opt.sim.config import PlantConfig
from hea_opt.sim.plant import Plant, Probe, TorqueFn
from hea_opt.validation import finite_scalar

Array = NDArray[np.float64]


def _sd(values: Sequence[float]) -> float:
    return statistics.stdev(values) if len(values) > 1 else 0.0


def feedforward(
    params: JointParams,
    angle: float,
    stiffness: float,
    field: str = "angle",
    index: int | None = None,
) -> tuple[float, float]:
    """Eqs (5)-(6): pressures [Pa] for ``angle`` [rad] and ``stiffness`` [N m/rad].

    Refused (naming ``field``) when a pressure falls outside [p_min, p_max] of ``params``.
    """
    p1, p2 = (float(x) for x in inverse_pressures(params, angle, stiffness, 0.0))
    for name, p in (("P1", p1), ("P2", p2)):
        if not params.p_min - 1e-6 <= p <= params.p_max + 1e-6:
            raise InvalidInputError(
                field,
                f"{math.degrees(angle):g} deg at {stiffness:g} Nm/rad needs {name} = "
                f"{p / 1e3:.1f} kPa, outside [{params.p_min_kpa:g}, {params.p_max_kpa:g}] kPa",
                index=index,
            )
    return p1, p2


def _check_common(stiffness: float, trials: int) -> float:
    k = finite_scalar("stiffness", stiffness)
    if k <= 0.0:
        raise InvalidInputError("stiffness", f"must be > 0, got {k}")
    if isinstance(trials, bool) or not isinstance(trials, int) or not 1 <= trials <= 1000:
        raise InvalidInputError("trials", f"expected an integer in [1, 1000], got {trials!r}")
    return k


def _window(plant: Plant, p1: float, p2: float, duration: float) -> tuple[float, float]:
    """Hold the commands for ``duration`` and return the means of (encoder angle, f1 - f2)."""
    n = max(1, int(round(duration / plant.dt)))
    sa = 0.0
    sf = 0.0
    for _ in range(n):
        plant.step(p1, p2)
        s = plant.read()
        sa += s.angle
        sf += s.f1 - s.f2
    return sa / n, sf / n


# Push test ---------------------------------------------------------------------
@dataclass(frozen=True)
class PushRow:
    """One push angle of the push test (Table II's row).

    ``force_n_*``: F' = change of T1 - T2 [N]; ``stiffness_*``: eq (7) [N m/rad];
    ``angle_deg_mean``: the encoder's deflection at the hold [deg].
    """

    push_deg: float
    force_n_mean: float
    force_n_sd: float
    stiffness_mean: float
    stiffness_sd: float
    angle_deg_mean: float
    forces_n: tuple[float, ...]
    stiffnesses: tuple[float, ...]


@dataclass(frozen=True)
class PushTestResult:
    """Result of :func:`push_test`; ``p1``, ``p2`` the feedforward pressures [Pa],
    ``pulley_radius`` the r of eq (7) [m]."""

    stiffness_cmd: float
    p1: float
    p2: float
    rows: tuple[PushRow, ...]
    pulley_radius: float

    def to_dict(self) -> dict[str, object]:
        return {
            "stiffness_cmd": self.stiffness_cmd,
            "p1_kpa": self.p1 / 1e3,
            "p2_kpa": self.p2 / 1e3,
            "rows": [
                {
                    "push_deg": r.push_deg,
                    "force_n_mean": r.force_n_mean,
                    "force_n_sd": r.force_n_sd,
                    "stiffness_mean": r.stiffness_mean,
                    "stiffness_sd": r.stiffness_sd,
                    "angle_deg_mean": r.angle_deg_mean,
                }
                for r in self.rows
            ],
        }


def push_test(
    stiffness: float,
    push_deg: Sequence[float] = (5.0, 10.0, 15.0),
    trials: int = 5,
    seed: int = 0,
    params: JointParams | None = None,
    plant_params: JointParams | None = None,
    config: PlantConfig | None = None,
    settle: float = 1.5,
    hold: float = 1.0,
) -> PushTestResult:
    """Table II on the plant: settle at 0 deg with the feedforward pressures for ``stiffness``,
    push the arm tip to each push angle (toward positive angles), measure F' from the load
    cells and K = F' r / theta (eq (7)), theta the encoder's deflection.

    Each push angle gets a fresh plant (seed ``seed + i``) that starts vented at 0 deg,
    is commanded the feedforward pressures and settles for ``settle`` [s]; each trial
    then reads a 0.3 s baseline, ramps the probe in over 0.5 s, holds ``hold`` [s]
    (averaging its last 40 %), retracts and settles again.
    """
    k_cmd = _check_common(stiffness, trials)
    planner = PRESETS[DEFAULT_PRESET] if params is None else params
    plant_p = planner if plant_params is None else plant_params
    pushes = [finite_scalar("push_deg", v) for v in push_deg]
    for i, v in enumerate(pushes):
        if not 0.0 < abs(v) <= 60.0:
            raise InvalidInputError("push_deg", f"must be in (0, 60] deg in size, got {v}", index=i)
    p1, p2 = feedforward(planner, 0.0, k_cmd, field="stiffness")
    r = plant_p.r
    rows = []
    for i, push in enumerate(pushes):
        plant = Plant(plant_p, config, seed=seed + i)
        plant.reset(0.0, 0.0, 0.0)
        plant.advance(p1, p2, settle)
        forces = []
        stiffs = []
        angles = []
        for _ in range(trials):
            a0, f0 = _window(plant, p1, p2, 0.3)
            th0 = plant.theta
            probe = Probe(start=th0, target=th0 + math.radians(push), t0=plant.t)
            plant.set_probe(probe)
            plant.advance(p1, p2, probe.ramp_time + 0.6 * hold)
            a1, f1 = _window(plant, p1, p2, 0.4 * hold)
            plant.set_probe(None)
            plant.advance(p1, p2, settle)
            d_force = f1 - f0
            d_angle = a1 - a0
            forces.append(d_force)
            angles.append(math.degrees(d_angle))
            stiffs.append(d_force * r / d_angle if d_angle != 0.0 else math.nan)
        rows.append(
            PushRow(
                push_deg=push,
                force_n_mean=statistics.fmean(forces),
                force_n_sd=_sd(forces),
                stiffness_mean=statistics.fmean(stiffs),
                stiffness_sd=_sd(stiffs),
                angle_deg_mean=statistics.fmean(angles),
                forces_n=tuple(forces),
                stiffnesses=tuple(stiffs),
            )
        )
    return PushTestResult(k_cmd, p1, p2, tuple(rows), r)


# Step test ---------------------------------------------------------------------
@dataclass(frozen=True)
class StepRow:
    """One commanded angle of the step test (Fig. 7's point): encoder means over trials [deg]."""

    cmd_deg: float
    measured_deg_mean: float
    measured_deg_sd: float
    return_deg_mean: float
    return_deg_sd: float
    measured_deg: tuple[float, ...]


@dataclass(frozen=True)
class StepTestResult:
    """Result of :func:`step_test`."""

    stiffness_cmd: float
    hysteresis: bool
    rows: tuple[StepRow, ...]

    @property
    def max_miss_deg(self) -> float:
        """Largest |measured mean - command| [deg]."""
        return max(abs(r.measured_deg_mean - r.cmd_deg) for r in self.rows)

    def to_dict(self) -> dict[str, object]:
        return {
            "stiffness_cmd": self.stiffness_cmd,
            "hysteresis": self.hysteresis,
            "rows": [
                {
                    "cmd_deg": r.cmd_deg,
                    "measured_deg_mean": r.measured_deg_mean,
                    "measured_deg_sd": r.measured_deg_sd,
                    "return_deg_mean": r.return_deg_mean,
                    "return_deg_sd": r.return_deg_sd,
                }
                for r in self.rows
            ],
        }


def step_test(
    stiffness: float,
    angles_deg: Sequence[float],
    trials: int = 5,
    hysteresis: bool | None = None,
    seed: int = 0,
    params: JointParams | None = None,
    plant_params: JointParams | None = None,
    config: PlantConfig | None = None,
    hold: float = 2.0,
) -> StepTestResult:
    """Fig. 7 on the plant: 0 -> angle -> 0 deg with feedforward pressures, ``trials`` times.

    Each angle gets a fresh plant (seed ``seed + i``) reset at rest at 0 deg with the
    feedforward pressures for 0 deg (hysteresis relaxed there). Each trial holds the
    angle's pressures for ``hold`` [s] and then 0 deg's for ``hold``; the encoder is
    averaged over the last 0.2 s of each hold. ``hysteresis`` None keeps the config's
    setting, True / False overrides it.
    """
    k_cmd = _check_common(stiffness, trials)
    planner = PRESETS[DEFAULT_PRESET] if params is None else params
    plant_p = planner if plant_params is None else plant_params
    cfg = PlantConfig() if config is None else config
    if hysteresis is not None:
        cfg = cfg.with_hysteresis(bool(hysteresis))
    angles = [finite_scalar("angles", a) for a in angles_deg]
    if not angles:
        raise InvalidInputError("angles", "at least one angle is needed")
    # the stiffness first: if it is out of reach at 0 deg the stiffness is at fault, not an angle
    p10, p20 = feedforward(planner, 0.0, k_cmd, field="stiffness")
    ff = [feedforward(planner, math.radians(a), k_cmd, "angles", i) for i, a in enumerate(angles)]
    hold = finite_scalar("hold", hold)
    if hold < 0.25:
        raise InvalidInputError("hold", f"must be >= 0.25 s, got {hold}")
    rows = []
    for i, (angle, (p1, p2)) in enumerate(zip(angles, ff, strict=True)):
        plant = Plant(plant_p, cfg, seed=seed + i)
        plant.reset(0.0, p10, p20)
        there = []
        back = []
        for _ in range(trials):
            plant.advance(p1, p2, hold - 0.2)
            there.append(math.degrees(_window(plant, p1, p2, 0.2)[0]))
            plant.advance(p10, p20, hold - 0.2)
            back.append(math.degrees(_window(plant, p10, p20, 0.2)[0]))
        rows.append(
            StepRow(
                cmd_deg=angle,
                measured_deg_mean=statistics.fmean(there),
                measured_deg_sd=_sd(there),
                return_deg_mean=statistics.fmean(back),
                return_deg_sd=_sd(back),
                measured_deg=tuple(there),
            )
        )
    return StepTestResult(k_cmd, cfg.hysteresis.enabled, tuple(rows))


# Open loop ---------------------------------------------------------------------
@dataclass(frozen=True)
class SimulationResult:
    """An open-loop run; arrays along time, SI units.

    ``theta`` true angle [rad], ``angle`` encoder [rad], ``p1``/``p2`` true regulator
    outputs [Pa], ``p1_meas``/``p2_meas`` sensor readings [Pa], ``f1``/``f2`` load cells [N],
    ``p1_cmd``/``p2_cmd`` the commands [Pa].
    """

    t: Array
    theta: Array
    angle: Array
    p1: Array
    p2: Array
    p1_meas: Array
    p2_meas: Array
    f1: Array
    f2: Array
    p1_cmd: float
    p2_cmd: float

    COLUMNS = (
        "t_s",
        "angle_deg",
        "angle_meas_deg",
        "p1_kpa",
        "p2_kpa",
        "p1_meas_kpa",
        "p2_meas_kpa",
        "f1_n",
        "f2_n",
    )

    def to_csv(self, path: str) -> None:
        """Write the run as CSV (degrees, kPa, N), atomically."""
        from pathlib import Path

        target = Path(path)
        data = [
            self.t,
            np.degrees(self.theta),
            np.degrees(self.angle),
            self.p1 / 1e3,
            self.p2 / 1e3,
            self.p1_meas / 1e3,
            self.p2_meas / 1e3,
            self.f1,
            self.f2,
        ]
        write_csv_columns(target, list(self.COLUMNS), data)


def simulate(
    params: JointParams,
    p1: float,
    p2: float,
    duration: float,
    config: PlantConfig | None = None,
    seed: int = 0,
    external_torque: TorqueFn | None = None,
    theta0: float = 0.0,
    p1_start: float = 0.0,
    p2_start: float = 0.0,
) -> SimulationResult:
    """Open loop: from rest at ``theta0`` [rad] with regulators settled at the start pressures
    [Pa], hold commands ``p1``, ``p2`` [Pa] for ``duration`` [s]; one sample per step
    (the first at t = 0). ``duration`` shorter than one dt is refused (``round(duration /
    dt)`` steps are run)."""
    p1 = finite_scalar("p1", p1)
    p2 = finite_scalar("p2", p2)
    duration = finite_scalar("duration", duration)
    if not 0.0 < duration <= 3600.0:
        raise InvalidInputError("duration", f"must be in (0, 3600] s, got {duration}")
    for name, v in (("p1", p1), ("p2", p2)):
        if v < 0.0:
            raise InvalidInputError(name, f"must be >= 0, got {v}")
    plant = Plant(params, config, seed=seed, external_torque=external_torque)
    if duration < plant.dt:
        raise InvalidInputError(
            "duration", f"must be at least one step (dt = {plant.dt:g} s), got {duration:g} s"
        )
    try:
        plant.reset(theta0, p1_start, p2_start)
    except InvalidInputError as exc:
        if exc.field == "theta":
            raise InvalidInputError("theta0", exc.detail) from None
        raise
    n = int(round(duration / plant.dt))
    cols = np.empty((9, n + 1))
    for k in range(n + 1):
        if k:
            plant.step(p1, p2)
        s = plant.read()
        cols[0, k] = plant.t
        cols[1, k] = plant.theta
        cols[2, k] = s.angle
        cols[3, k] = plant.p1
        cols[4, k] = plant.p2
        cols[5, k] = s.p1
        cols[6, k] = s.p2
        cols[7, k] = s.f1
        cols[8, k] = s.f2
    return SimulationResult(
        t=cols[0],
        theta=cols[1],
        angle=cols[2],
        p1=cols[3],
        p2=cols[4],
        p1_meas=cols[5],
        p2_meas=cols[6],
        f1=cols[7],
        f2=cols[8],
        p1_cmd=p1,
        p2_cmd=p2,
    )
