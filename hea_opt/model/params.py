"""Joint parameters: the paper's Table I names, presets, and TOML loading.

Units are SI throughout except the pressure bounds, whose unit is in their name.
"""

from __future__ import annotations

import math
import tomllib
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Any

from hea_opt.errors import InvalidInputError
from hea_opt.validation import finite_scalar

#: Quoted in the paper for theta = -30 deg, K = 0.2 Nm/rad (read off its Fig. 6) [kPa].
WORKED_EXAMPLE = {"angle_deg": -30.0, "stiffness": 0.2, "p1_kpa": 126.0, "p2_kpa": 186.0}

_REQUIRED = ("A1", "A2", "k1", "k2", "r", "x01", "x02", "a")
_OPTIONAL = ("p_min_kpa", "p_max_kpa", "k_floor")
#: sub-tables a params file may hold; the core leaves them to their owners
_TABLES = ("plant",)


@dataclass(frozen=True)
class JointParams:
    """Parameters of the antagonistic HEA joint (paper's Table I names).

    Attributes
    ----------
    A1, A2
        Actuator cross-sections [m^2]. Only the product ``a * A_i`` (free
        elongation per pascal, [m/Pa]) is identifiable from eqs (5)-(6).
    k1, k2
        Actuator spring rates [N/m].
    r
        Pulley radius [m].
    x01, x02
        Initial (pre-stretch) elongations of the actuators at 0 rad [m].
    a
        The paper's adjustment coefficient [-].
    p_min_kpa, p_max_kpa
        Pressure bounds [kPa]; default 0 and 300.
    k_floor
        Lowest usable joint stiffness [Nm/rad]; default 0. Below 0 the wires go slack.
    """

    A1: float
    A2: float
    k1: float
    k2: float
    r: float
    x01: float
    x02: float
    a: float
    p_min_kpa: float = 0.0
    p_max_kpa: float = 300.0
    k_floor: float = 0.0

    def __post_init__(self) -> None:
        for f in fields(self):
            value = finite_scalar(f"params.{f.name}", getattr(self, f.name))
            object.__setattr__(self, f.name, value)
        for name in _REQUIRED:
            if getattr(self, name) <= 0.0:
                raise InvalidInputError(f"params.{name}", f"must be > 0, got {getattr(self, name)}")
        if self.p_min_kpa < 0.0:
            raise InvalidInputError("params.p_min_kpa", f"must be >= 0, got {self.p_min_kpa}")
        if self.p_max_kpa <= self.p_min_kpa:
            raise InvalidInputError(
                "params.p_max_kpa",
                f"must be > p_min_kpa ({self.p_min_kpa}), got {self.p_max_kpa}",
            )
        if self.k_floor < 0.0:
            raise InvalidInputError("params.k_floor", f"must be >= 0, got {self.k_floor}")

    # Derived quantities --------------------------------------------------
    @property
    def c1(self) -> float:
        """Free elongation of actuator 1 per pascal, ``a * A1`` [m/Pa]."""
        return self.a * self.A1

    @property
    def c2(self) -> float:
        """Free elongation of actuator 2 per pascal, ``a * A2`` [m/Pa]."""
        return self.a * self.A2

    @property
    def p_min(self) -> float:
        """Lower pressure bound [Pa]."""
        return self.p_min_kpa * 1e3

    @property
    def p_max(self) -> float:
        """Upper pressure bound [Pa]."""
        return self.p_max_kpa * 1e3

    @property
    def k_zero_pressure(self) -> float:
        """Tangent (and secant) joint stiffness at 0 rad with no pressure [Nm/rad]."""
        return (self.k1 + self.k2) * self.r**2

    def with_(self, **changes: Any) -> JointParams:
        """A copy with some fields changed (validated again)."""
        unknown = set(changes) - {f.name for f in fields(self)}
        if unknown:
            key = sorted(unknown)[0]
            raise InvalidInputError(f"params.{key}", "unknown parameter")
        return replace(self, **changes)

    def to_dict(self) -> dict[str, float]:
        return asdict(self)

    def to_toml(self, comment: str = "") -> str:
        """The parameters as a TOML document that :func:`load_params` reads back."""
        lines = [f"# {line}" for line in comment.splitlines()] if comment else []
        for key, value in self.to_dict().items():
            lines.append(f"{key} = {value!r}")
        return "\n".join(lines) + "\n"


def fit_area_to_worked_example(base: JointParams) -> float:
    """Least-squares fit of A (= A1 = A2) to the paper's worked example, in kPa.

    Eqs (5)-(6) give P_i = g_i / A with g_i independent of A, so minimising
    sum_i (g_i / A - q_i)^2 over u = 1/A is linear: u = sum g_i q_i / sum g_i^2.
    For Table I this gives A = 5.8137e-8 m^2 (P = 120.8 / 189.3 kPa against the
    quoted 126 / 186 kPa).
    """
    from hea_opt.model.equilibrium import inverse_pressures

    unit = replace(base, A1=1.0, A2=1.0)
    p1, p2 = inverse_pressures(
        unit, math.radians(WORKED_EXAMPLE["angle_deg"]), WORKED_EXAMPLE["stiffness"], 0.0
    )
    g = (float(p1) / 1e3, float(p2) / 1e3)  # P in kPa for A = 1 m^2
    q = (WORKED_EXAMPLE["p1_kpa"], WORKED_EXAMPLE["p2_kpa"])
    u = (g[0] * q[0] + g[1] * q[1]) / (g[0] ** 2 + g[1] ** 2)
    return 1.0 / u


TABLE1 = JointParams(
    A1=0.483e-8,
    A2=0.483e-8,
    k1=1.1e3,
    k2=1.1e3,
    r=0.019,
    x01=0.019 * math.pi,
    x02=0.019 * math.pi,
    a=5.0,
)

#: A fitted to the worked example (see :func:`fit_area_to_worked_example`), 5 significant digits.
PAPER_A = 5.8137e-8

PRESETS: dict[str, JointParams] = {
    "paper": replace(TABLE1, A1=PAPER_A, A2=PAPER_A),
    "paper-table1": TABLE1,
}

PRESET_DOCS: dict[str, str] = {
    "paper": (
        "Table I with A1 = A2 = 5.8137e-8 m^2, the least-squares fit (in kPa) of eqs (5)-(6) "
        "to the worked example (-30 deg, 0.2 Nm/rad -> 126 / 186 kPa). Default."
    ),
    "paper-table1": (
        "Table I exactly as printed (A = 0.483e-8 m^2). Inconsistent with the paper's own "
        "results (A about 12x too small): 0-300 kPa then reaches only |angle| <= 10.9 deg at "
        "K >= 0.698 Nm/rad, none of the paper's targets."
    ),
}

DEFAULT_PRESET = "paper"


def get_preset(name: str) -> JointParams:
    """A named preset; unknown names are refused listing the known ones."""
    try:
        return PRESETS[name]
    except KeyError as exc:
        known = ", ".join(sorted(PRESETS))
        raise InvalidInputError("params", f"unknown preset {name!r} (known: {known})") from exc


def params_from_mapping(data: dict[str, Any], source: str = "params") -> JointParams:
    """Build :class:`JointParams` from a mapping with exactly the known keys.

    The one sub-table allowed is ``[plant]`` (plant-only keys, read and
    validated by the simulator); any other table is refused.
    """
    for key, value in data.items():
        if isinstance(value, dict) and key not in _TABLES:
            raise InvalidInputError(f"{source}.{key}", "unknown table (known: [plant])")
    flat = {k: v for k, v in data.items() if not isinstance(v, dict)}
    known = set(_REQUIRED) | set(_OPTIONAL)
    for key in flat:
        if key not in known:
            raise InvalidInputError(f"{source}.{key}", "unknown parameter")
    for key in _REQUIRED:
        if key not in flat:
            raise InvalidInputError(f"{source}.{key}", "missing parameter")
    values: dict[str, float] = {}
    for key, raw in flat.items():
        values[key] = finite_scalar(f"{source}.{key}", raw)
    try:
        return JointParams(**values)
    except InvalidInputError as exc:
        field = exc.field.replace("params.", f"{source}.", 1)
        raise InvalidInputError(field, exc.detail) from None


def read_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning I/O and syntax errors into :class:`InvalidInputError`."""
    p = Path(path)
    try:
        with p.open("rb") as fh:
            return tomllib.load(fh)
    except FileNotFoundError as exc:
        raise InvalidInputError("params", f"file not found: {p}") from exc
    except OSError as exc:
        raise InvalidInputError("params", f"cannot read {p}: {exc}") from exc
    except tomllib.TOMLDecodeError as exc:
        raise InvalidInputError("params", f"{p}: invalid TOML: {exc}") from exc


def load_params(path: str | Path) -> JointParams:
    """Load parameters from a TOML file; unknown, missing or bad keys are refused."""
    return params_from_mapping(read_toml(path), source=Path(path).name)


def resolve_params(spec: str | None) -> tuple[JointParams, str]:
    """A preset name or a TOML path -> (params, label). ``None`` gives the default preset."""
    if spec is None:
        return PRESETS[DEFAULT_PRESET], DEFAULT_PRESET
    if spec in PRESETS:
        return PRESETS[spec], spec
    if spec.endswith(".toml") or Path(spec).exists():
        return load_params(spec), spec
    return get_preset(spec), spec
