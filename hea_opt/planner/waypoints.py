"""Waypoints (angle and stiffness in time) and stiffness corridors: the planner's input.

Waypoint CSV: ``t_s,angle_deg,stiffness_nm_per_rad[,torque_nm]`` (header first, one
waypoint a row, time strictly increasing). Inside the objects everything is SI.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.fileio import read_numeric_csv, write_csv_columns
from hea_opt.validation import finite_array, finite_scalar

Array = NDArray[np.float64]

WAYPOINT_COLUMNS = ("t_s", "angle_deg", "stiffness_nm_per_rad")
WAYPOINT_OPTIONAL = ("torque_nm",)


@dataclass(frozen=True)
class Waypoints:
    """Targets in time.

    Attributes
    ----------
    t
        Times [s], strictly increasing, at least two.
    angle
        Target angles [rad].
    stiffness
        Target stiffness [N m/rad].
    torque
        Known load torque [N m] (paper's sign: positive moves the equilibrium to
        negative angles), linear between waypoints; None means 0.
    """

    t: Array
    angle: Array
    stiffness: Array
    torque: Array | None = None

    def __post_init__(self) -> None:
        t = finite_array("waypoints.t", self.t, ndim=1)
        n = t.shape
        if n[0] < 2:
            raise InvalidInputError("waypoints", f"need at least 2 waypoints, got {n[0]}")
        d = np.diff(t)
        if np.any(d <= 0):
            raise InvalidInputError(
                "waypoints.t", "time must be strictly increasing", index=int(np.argmax(d <= 0)) + 1
            )
        object.__setattr__(self, "t", t)
        for name in ("angle", "stiffness", "torque"):
            value = getattr(self, name)
            if value is None:
                if name == "torque":
                    continue
                raise InvalidInputError(f"waypoints.{name}", "required, got None")
            arr = finite_array(f"waypoints.{name}", value, ndim=1)
            if arr.shape != n:
                raise InvalidInputError(f"waypoints.{name}", f"expected shape {n}, got {arr.shape}")
            object.__setattr__(self, name, arr)

    def __len__(self) -> int:
        return int(self.t.shape[0])

    @property
    def torque_or_zero(self) -> Array:
        return np.zeros_like(self.t) if self.torque is None else self.torque

    @classmethod
    def from_degrees(
        cls,
        t_s: Any,
        angle_deg: Any,
        stiffness_nm_per_rad: Any,
        torque_nm: Any = None,
    ) -> Waypoints:
        """The CSV's units (s, deg, N m/rad, N m) from Python."""
        ang = finite_array("waypoints.angle_deg", angle_deg, ndim=1)
        return cls(
            t=np.asarray(t_s, dtype=float),
            angle=np.radians(ang),
            stiffness=np.asarray(stiffness_nm_per_rad, dtype=float),
            torque=None if torque_nm is None else np.asarray(torque_nm, dtype=float),
        )

    def to_csv(self, path: str | Path) -> None:
        """Write the waypoint CSV (the format :func:`read_waypoints` reads), atomically."""
        cols = list(WAYPOINT_COLUMNS)
        data = [self.t, np.degrees(self.angle), self.stiffness]
        if self.torque is not None:
            cols.append("torque_nm")
            data.append(self.torque)
        write_csv_columns(path, cols, data)


def read_waypoints(path: str | Path) -> Waypoints:
    """Read the waypoint CSV; a malformed row is refused naming its line number."""
    table = read_numeric_csv(path, "waypoints", WAYPOINT_COLUMNS, WAYPOINT_OPTIONAL)
    if table.lines.size < 2:
        raise InvalidInputError(
            "waypoints", f"{table.path}: need at least 2 waypoint rows, got {table.lines.size}"
        )
    table.require_increasing("t_s", "waypoints")
    rows = table.columns
    return Waypoints(
        t=rows["t_s"],
        angle=np.radians(rows["angle_deg"]),
        stiffness=rows["stiffness_nm_per_rad"],
        torque=rows.get("torque_nm"),
    )


@dataclass(frozen=True)
class Corridor:
    """A stiffness bound over a time window: ``kind`` is ``"k_max"`` or ``"k_min"``.

    Attributes
    ----------
    kind
        ``"k_max"`` (stay at or below ``value``) or ``"k_min"`` (at or above).
    t0, t1
        Window [s], inclusive, in the waypoints' clock.
    value
        Stiffness bound [N m/rad].
    """

    kind: str
    t0: float
    t1: float
    value: float

    def __post_init__(self) -> None:
        if self.kind not in ("k_max", "k_min"):
            raise InvalidInputError(
                "corridor.kind", f"expected 'k_max' or 'k_min', got {self.kind!r}"
            )
        t0 = finite_scalar("corridor.t0", self.t0)
        t1 = finite_scalar("corridor.t1", self.t1)
        v = finite_scalar("corridor.value", self.value)
        if t1 < t0:
            raise InvalidInputError("corridor.t1", f"must be >= t0 ({t0}), got {t1}")
        if v < 0:
            raise InvalidInputError("corridor.value", f"must be >= 0, got {v}")
        object.__setattr__(self, "t0", t0)
        object.__setattr__(self, "t1", t1)
        object.__setattr__(self, "value", v)

    @classmethod
    def parse(cls, kind: str, spec: str) -> Corridor:
        """``"T0:T1:K"`` (s, s, N m/rad) -> Corridor; the error names the option."""
        field = kind.replace("_", "-")
        parts = str(spec).split(":")
        if len(parts) != 3:
            raise InvalidInputError(field, f"expected T0:T1:K, got {spec!r}")
        vals = []
        for s in parts:
            try:
                vals.append(float(s))
            except ValueError:
                raise InvalidInputError(field, f"expected T0:T1:K numbers, got {spec!r}") from None
        try:
            return cls(kind, vals[0], vals[1], vals[2])
        except InvalidInputError as exc:
            raise InvalidInputError(field, exc.detail) from None
