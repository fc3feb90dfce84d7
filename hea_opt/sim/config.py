"""Configuration of the simulated joint: frozen dataclasses and the ``[plant]`` TOML table.

Every number is SI. Defaults describe a realistic rig (``/work/shared/MODEL.md``,
"Numbers for a realistic simulated rig"); each is a parameter. Load a params TOML
with an optional ``[plant]`` table (sub-tables ``[plant.joint]``,
``[plant.regulator]``, ``[plant.hysteresis]``, ``[plant.sensor]``,
``[plant.spring]`` and the key ``dt``) with :func:`load_plant_config`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Any

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams, params_from_mapping, read_toml
from hea_opt.validation import finite_scalar


def _check_nonneg(owner: str, obj: Any, names: tuple[str, ...]) -> None:
    for name in names:
        v = finite_scalar(f"{owner}.{name}", getattr(obj, name))
        if v < 0.0:
            raise InvalidInputError(f"{owner}.{name}", f"must be >= 0, got {v}")
        object.__setattr__(obj, name, v)


def _check_pos(owner: str, obj: Any, names: tuple[str, ...]) -> None:
    for name in names:
        v = finite_scalar(f"{owner}.{name}", getattr(obj, name))
        if v <= 0.0:
            raise InvalidInputError(f"{owner}.{name}", f"must be > 0, got {v}")
        object.__setattr__(obj, name, v)


def _rate(owner: str, obj: Any, name: str) -> None:
    """A rate limit: > 0, ``inf`` meaning unlimited (NaN refused)."""
    raw = getattr(obj, name)
    if isinstance(raw, bool | str) or raw is None:
        raise InvalidInputError(f"{owner}.{name}", f"expected a number, got {raw!r}")
    v = float(raw)
    if math.isnan(v) or v <= 0.0:
        raise InvalidInputError(f"{owner}.{name}", f"must be > 0 (inf = unlimited), got {v}")
    object.__setattr__(obj, name, v)


@dataclass(frozen=True)
class JointDynamicsConfig:
    """Mechanics of the arm.

    Attributes
    ----------
    inertia
        Arm, pulley, actuator and encoder inertia about the joint [kg m^2] (MODEL.md: 2.3e-5).
    damping
        Viscous damping [N m s/rad]. 3e-4 gives a damping ratio of about 0.1 at 0.1 Nm/rad
        (MODEL.md: 1.5e-4 to 1e-3).
    payload_mass
        Point mass at ``payload_radius`` [kg]; adds ``m r^2`` to the inertia.
    payload_radius
        Distance of the payload from the axis [m]; default the arm length 0.06 m.
    arm_mass_moment
        Arm's own first mass moment m_arm * l_cm [kg m], used only for gravity.
    gravity
        Gravity component in the plane of motion [m/s^2]; 0 = joint axis vertical (default).
    gravity_down_angle
        Joint angle at which the arm hangs straight down [rad].
    theta_limit
        Hard stops at +-theta_limit [rad] (inelastic); default 120 deg.
    """

    inertia: float = 2.3e-5
    damping: float = 3e-4
    payload_mass: float = 0.0
    payload_radius: float = 0.06
    arm_mass_moment: float = 0.0
    gravity: float = 0.0
    gravity_down_angle: float = 0.0
    theta_limit: float = math.radians(120.0)

    def __post_init__(self) -> None:
        _check_pos("plant.joint", self, ("inertia", "theta_limit"))
        _check_nonneg(
            "plant.joint",
            self,
            ("damping", "payload_mass", "payload_radius", "arm_mass_moment", "gravity"),
        )
        object.__setattr__(
            self,
            "gravity_down_angle",
            finite_scalar("plant.joint.gravity_down_angle", self.gravity_down_angle),
        )

    @property
    def total_inertia(self) -> float:
        """Inertia including the payload [kg m^2]."""
        return self.inertia + self.payload_mass * self.payload_radius**2

    @property
    def gravity_moment(self) -> float:
        """Peak gravity torque g (m_p r_p + m_arm l_cm) [N m]."""
        return self.gravity * (self.payload_mass * self.payload_radius + self.arm_mass_moment)


@dataclass(frozen=True)
class RegulatorConfig:
    """One electro-pneumatic regulator channel (SMC ITV2050-like); both channels share it.

    The command is clamped to [0, p_hw_max], delayed by ``dead_time``, then the output
    follows a first-order lag with time constant ``tau + tau_per_pa * p`` (slower when
    the actuator is fuller), limited to ``fill_rate`` / ``exhaust_rate``. Dead-band: a
    command within ``deadband`` of the last accepted setpoint is ignored (the valve
    keeps its setpoint); a larger change is accepted and followed to the end.

    Attributes
    ----------
    dead_time
        Transport delay [s] (MODEL.md: 20-45 ms). Rounded to whole steps.
    tau
        Lag time constant at zero pressure [s] (MODEL.md: 40-130 ms).
    tau_per_pa
        Rise of the time constant with output pressure [s/Pa]; default 3e-7
        (40 ms at 0 kPa, 130 ms at 300 kPa).
    deadband
        Valve dead-band on the setpoint [Pa]: the output can rest up to this far from
        the command (after command changes smaller than it; 0.44 deg per kPa on one
        side), never after a larger step. Default 200 Pa; real ITV2050s reach about
        20 kPa (:meth:`realistic`).
    fill_rate, exhaust_rate
        Largest rise / fall rate of the output [Pa/s] (orifice flow); ``inf`` = unlimited.
    p_hw_max
        Hardware ceiling [Pa] (ITV2050 full scale 0.9 MPa). Commands are clamped to it.
    """

    dead_time: float = 0.030
    tau: float = 0.040
    tau_per_pa: float = 3e-7
    deadband: float = 200.0
    fill_rate: float = 3.0e6
    exhaust_rate: float = 4.0e6
    p_hw_max: float = 0.9e6

    def __post_init__(self) -> None:
        _check_nonneg("plant.regulator", self, ("dead_time", "tau_per_pa", "deadband"))
        _check_pos("plant.regulator", self, ("tau", "p_hw_max"))
        _rate("plant.regulator", self, "fill_rate")
        _rate("plant.regulator", self, "exhaust_rate")

    def time_constant(self, p: float) -> float:
        """Lag time constant at output pressure ``p`` [Pa] -> [s]."""
        return self.tau + self.tau_per_pa * max(p, 0.0)

    @classmethod
    def ideal(cls, dead_time: float = 0.0, tau: float = 0.040) -> RegulatorConfig:
        """A pure dead time + constant first-order lag: no dead-band, no rate limits."""
        return cls(
            dead_time=dead_time,
            tau=tau,
            tau_per_pa=0.0,
            deadband=0.0,
            fill_rate=math.inf,
            exhaust_rate=math.inf,
        )

    @classmethod
    def realistic(cls) -> RegulatorConfig:
        """The pessimistic end of MODEL.md: 45 ms dead time, 20 kPa dead-band, slower lag."""
        return cls(dead_time=0.045, tau=0.060, tau_per_pa=2.3e-7, deadband=20e3)


@dataclass(frozen=True)
class HysteresisConfig:
    """Rubber hysteresis on the pressure-to-elongation map, off by default.

    The actuator's free elongation is ``c_i * H(P_i)`` with the Prandtl-Ishlinskii
    operator ``H(P) = (1 - weight) P + (weight / n) sum_k play_{r_k}(P)``, thresholds
    ``r_k = max_threshold * k / n`` (k = 1..n). ``n_operators = 1`` is a single play
    (backlash) of half-width ``max_threshold``. A monotone pressure change of size D
    from a relaxed state leaves the elongation behind by ``c * weight * mean(min(r_k, D))``.

    Defaults (10 plays up to 100 kPa, weight 0.1) give step-test misses at 0.1 Nm/rad of
    about 3 deg at 30 deg growing to about 5 deg at 90 deg, as in the paper's Fig. 7.

    Attributes
    ----------
    enabled
        Apply the operator.
    max_threshold
        Largest play half-width [Pa].
    n_operators
        Number of play operators (1 = backlash).
    weight
        Fraction of the elongation that goes through the plays [-], in [0, 1].
    """

    enabled: bool = False
    max_threshold: float = 100e3
    n_operators: int = 10
    weight: float = 0.1

    def __post_init__(self) -> None:
        if not isinstance(self.enabled, bool):
            raise InvalidInputError(
                "plant.hysteresis.enabled", f"expected true/false, got {self.enabled!r}"
            )
        _check_pos("plant.hysteresis", self, ("max_threshold",))
        n = self.n_operators
        if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= 1000:
            raise InvalidInputError(
                "plant.hysteresis.n_operators", f"expected an integer in [1, 1000], got {n!r}"
            )
        w = finite_scalar("plant.hysteresis.weight", self.weight)
        if not 0.0 <= w <= 1.0:
            raise InvalidInputError("plant.hysteresis.weight", f"must be in [0, 1], got {w}")
        object.__setattr__(self, "weight", w)

    @property
    def thresholds(self) -> tuple[float, ...]:
        """Play half-widths r_k [Pa]."""
        n = self.n_operators
        return tuple(self.max_threshold * (k + 1) / n for k in range(n))

    @property
    def loop_width(self) -> float:
        """Full width of the major loop in pressure, 2 sum w_k r_k [Pa].

        It is the gap between the rising and falling branches of H at the same pressure
        once the input swings by more than ``2 * max_threshold``.
        """
        if not self.enabled:
            return 0.0
        return 2.0 * self.weight * sum(self.thresholds) / self.n_operators


@dataclass(frozen=True)
class SensorConfig:
    """What the rig measures.

    Attributes
    ----------
    pulses_per_rev
        Encoder pulses per revolution (E6B2-CWZ6C: 10-2000); x4 decoding.
    gear_ratio
        Encoder revolutions per joint revolution [-].
    pressure_noise_sd
        Gaussian noise on each pressure reading [Pa].
    force_noise_sd
        Gaussian noise on each load-cell reading [N] (Table II's F' spreads 0.005-0.06 N).
    """

    pulses_per_rev: int = 2000
    gear_ratio: float = 1.0
    pressure_noise_sd: float = 500.0
    force_noise_sd: float = 0.005

    def __post_init__(self) -> None:
        n = self.pulses_per_rev
        if isinstance(n, bool) or not isinstance(n, int) or n < 1:
            raise InvalidInputError(
                "plant.sensor.pulses_per_rev", f"expected a positive integer, got {n!r}"
            )
        _check_pos("plant.sensor", self, ("gear_ratio",))
        _check_nonneg("plant.sensor", self, ("pressure_noise_sd", "force_noise_sd"))

    @property
    def resolution(self) -> float:
        """Encoder resolution at the joint, 2 pi / (4 P/R gear) [rad]."""
        return 2.0 * math.pi / (4.0 * self.pulses_per_rev * self.gear_ratio)

    def noiseless(self) -> SensorConfig:
        """The same encoder, no pressure or force noise."""
        return replace(self, pressure_noise_sd=0.0, force_noise_sd=0.0)


@dataclass(frozen=True)
class SpringConfig:
    """The actuator force law the plant uses.

    ``force_poly`` empty (default) = the paper's linear springs k1, k2 from the params.
    Otherwise the coefficients (a1, a2, a3, ...) of F(d) = a1 d + a2 d^2 + a3 d^3 + ...
    [N/m, N/m^2, N/m^3, ...] for both actuators, d = stretch beyond free length [m]
    (what ``hea-opt calibrate spring --order 3`` writes).
    """

    force_poly: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        coeffs = tuple(self.force_poly)
        for i, c in enumerate(coeffs):
            finite_scalar(f"plant.spring.force_poly[{i}]", c)
        if coeffs and float(coeffs[0]) <= 0.0:
            raise InvalidInputError(
                "plant.spring.force_poly", "first (linear) coefficient must be > 0", index=0
            )
        object.__setattr__(self, "force_poly", tuple(float(c) for c in coeffs))


@dataclass(frozen=True)
class PlantConfig:
    """Everything about the simulated joint except the :class:`JointParams`.

    Attributes
    ----------
    joint, regulator, hysteresis, sensor, spring
        Sub-configs, see their classes.
    dt
        Sampling step [s] in [1e-6, 0.02]; default 1 ms. The plant integrates each step
        in as many RK4 sub-steps as keep |lambda| h <= 0.5 for its fastest mode (see
        :class:`hea_opt.sim.Plant`), so a coarse dt stays stable and accurate.
    """

    joint: JointDynamicsConfig = field(default_factory=JointDynamicsConfig)
    regulator: RegulatorConfig = field(default_factory=RegulatorConfig)
    hysteresis: HysteresisConfig = field(default_factory=HysteresisConfig)
    sensor: SensorConfig = field(default_factory=SensorConfig)
    spring: SpringConfig = field(default_factory=SpringConfig)
    dt: float = 1e-3

    def __post_init__(self) -> None:
        for name, cls in (
            ("joint", JointDynamicsConfig),
            ("regulator", RegulatorConfig),
            ("hysteresis", HysteresisConfig),
            ("sensor", SensorConfig),
            ("spring", SpringConfig),
        ):
            if not isinstance(getattr(self, name), cls):
                raise InvalidInputError(f"plant.{name}", f"expected {cls.__name__}")
        dt = finite_scalar("plant.dt", self.dt)
        if not 1e-6 <= dt <= 0.02:
            raise InvalidInputError("plant.dt", f"must be in [1e-6, 0.02] s, got {dt}")
        object.__setattr__(self, "dt", dt)

    # Convenience builders ---------------------------------------------------
    def with_hysteresis(self, enabled: bool = True, **changes: Any) -> PlantConfig:
        """A copy with hysteresis switched on/off (and any HysteresisConfig field changed)."""
        return replace(self, hysteresis=replace(self.hysteresis, enabled=enabled, **changes))

    def with_regulator(self, **changes: Any) -> PlantConfig:
        """A copy with RegulatorConfig fields changed, e.g. ``dead_time=0.03, tau=0.08``.

        Giving ``tau`` without ``tau_per_pa`` makes the lag constant (tau_per_pa = 0).
        """
        if "tau" in changes and "tau_per_pa" not in changes:
            changes["tau_per_pa"] = 0.0
        return replace(self, regulator=_replace_checked(self.regulator, "plant.regulator", changes))

    def with_joint(self, **changes: Any) -> PlantConfig:
        """A copy with JointDynamicsConfig fields changed."""
        return replace(self, joint=_replace_checked(self.joint, "plant.joint", changes))

    def with_sensor(self, **changes: Any) -> PlantConfig:
        """A copy with SensorConfig fields changed."""
        return replace(self, sensor=_replace_checked(self.sensor, "plant.sensor", changes))

    def ideal(self) -> PlantConfig:
        """Instant regulators (1 ns lag), no hysteresis, no sensor noise; same joint and encoder."""
        return replace(
            self,
            regulator=RegulatorConfig.ideal(0.0, 1e-9),
            hysteresis=replace(self.hysteresis, enabled=False),
            sensor=self.sensor.noiseless(),
        )

    def to_mapping(self) -> dict[str, Any]:
        """The config as a ``[plant]`` table (TOML-ready mapping)."""
        out: dict[str, Any] = {"dt": self.dt}
        for name in ("joint", "regulator", "hysteresis", "sensor", "spring"):
            sub = getattr(self, name)
            out[name] = {f.name: getattr(sub, f.name) for f in fields(sub)}
        out["spring"]["force_poly"] = list(self.spring.force_poly)
        return out


def _replace_checked(obj: Any, owner: str, changes: dict[str, Any]) -> Any:
    known = {f.name for f in fields(obj)}
    for key in changes:
        if key not in known:
            raise InvalidInputError(f"{owner}.{key}", "unknown parameter")
    return replace(obj, **changes)


_SUBTABLES: dict[str, type] = {
    "joint": JointDynamicsConfig,
    "regulator": RegulatorConfig,
    "hysteresis": HysteresisConfig,
    "sensor": SensorConfig,
    "spring": SpringConfig,
}


def _check_toml_type(name: str, default: Any, value: Any) -> None:
    """Refuse a value of the wrong TOML type, naming the key (before the dataclass sees it)."""
    if isinstance(default, bool):
        if not isinstance(value, bool):
            raise InvalidInputError(name, f"expected true or false, got {value!r}")
    elif isinstance(default, int):
        if isinstance(value, bool) or not isinstance(value, int):
            raise InvalidInputError(name, f"expected an integer, got {value!r}")
    elif isinstance(default, float):
        if isinstance(value, bool) or not isinstance(value, int | float):
            raise InvalidInputError(name, f"expected a number, got {value!r}")


def plant_config_from_mapping(data: dict[str, Any], source: str = "plant") -> PlantConfig:
    """Build a :class:`PlantConfig` from a ``[plant]`` mapping; unknown keys refused by name."""
    if not isinstance(data, dict):
        raise InvalidInputError(source, "expected a table")
    kwargs: dict[str, Any] = {}
    for key, value in data.items():
        if key == "dt":
            _check_toml_type(f"{source}.dt", 1e-3, value)
            kwargs["dt"] = finite_scalar(f"{source}.dt", value)
            continue
        cls = _SUBTABLES.get(key)
        if cls is None:
            raise InvalidInputError(f"{source}.{key}", "unknown parameter")
        if not isinstance(value, dict):
            raise InvalidInputError(f"{source}.{key}", "expected a table")
        known = {f.name for f in fields(cls)}
        for sub in value:
            if sub not in known:
                raise InvalidInputError(f"{source}.{key}.{sub}", "unknown parameter")
        sub_kwargs = dict(value)
        if key == "spring" and "force_poly" in sub_kwargs:
            raw = sub_kwargs["force_poly"]
            if not isinstance(raw, list | tuple):
                raise InvalidInputError(f"{source}.spring.force_poly", "expected a list of numbers")
            for i, c in enumerate(raw):
                if isinstance(c, bool) or not isinstance(c, int | float):
                    raise InvalidInputError(
                        f"{source}.spring.force_poly", f"expected a number, got {c!r}", index=i
                    )
            sub_kwargs["force_poly"] = tuple(raw)
        for f in fields(cls):
            if f.name in sub_kwargs and f.name != "force_poly":
                _check_toml_type(f"{source}.{key}.{f.name}", f.default, sub_kwargs[f.name])
        try:
            kwargs[key] = cls(**sub_kwargs)
        except InvalidInputError as exc:
            raise InvalidInputError(
                exc.field.replace("plant.", f"{source}.", 1), exc.detail, index=exc.index
            ) from None
        except TypeError as exc:
            raise InvalidInputError(f"{source}.{key}", str(exc)) from None
    try:
        return PlantConfig(**kwargs)
    except InvalidInputError as exc:
        raise InvalidInputError(
            exc.field.replace("plant.", f"{source}.", 1), exc.detail, index=exc.index
        ) from None


def load_plant_config(path: str | Path) -> tuple[JointParams, PlantConfig]:
    """Read a core params TOML plus its optional ``[plant]`` table.

    Returns the joint parameters and the plant config (defaults where the table is absent).
    Unknown top-level tables and unknown keys anywhere raise :class:`InvalidInputError`
    naming the key.
    """
    data = read_toml(path)
    name = Path(path).name
    for key, value in data.items():
        if isinstance(value, dict) and key != "plant":
            raise InvalidInputError(f"{name}.{key}", "unknown table")
    params = params_from_mapping(data, source=name)
    plant = data.get("plant", {})
    cfg = plant_config_from_mapping(plant, source=f"{name}.plant")
    return params, cfg


def plant_toml(
    params: JointParams,
    config: PlantConfig | None = None,
    comment: str = "",
    spring_only: bool = False,
) -> str:
    """A params TOML document (core keys, then an optional ``[plant...]`` section).

    With ``spring_only`` only ``[plant.spring]`` is written (when it has coefficients).
    """
    text = params.to_toml(comment)
    if config is None:
        return text
    mapping = config.to_mapping()
    lines: list[str] = []
    if not spring_only:
        lines += ["", "[plant]", f"dt = {mapping['dt']!r}"]
    for sub in ("joint", "regulator", "hysteresis", "sensor", "spring"):
        if spring_only and sub != "spring":
            continue
        table = mapping[sub]
        if sub == "spring" and not table["force_poly"]:
            continue
        lines += ["", f"[plant.{sub}]"]
        for key, value in table.items():
            lines.append(f"{key} = {_toml_value(value)}")
    return text + "\n".join(lines) + ("\n" if lines else "")


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, float):
        if math.isinf(v):
            return "inf" if v > 0 else "-inf"
        return repr(v)
    if isinstance(v, int):
        return str(v)
    if isinstance(v, list | tuple):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(type(v))
