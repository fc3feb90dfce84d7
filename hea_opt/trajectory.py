"""Angle-stiffness trajectories: the planner's output and the controllers' reference.

CSV format (the planner writes it, ``hea-opt run --reference`` reads it):
``t_s,angle_deg,stiffness_nm_per_rad[,p1_kpa,p2_kpa][,torque_nm]``. Inside the
object everything is SI (rad, Pa) with time along the last axis.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.fileio import read_numeric_csv, write_csv_columns
from hea_opt.validation import finite_array

Array = NDArray[np.float64]

REQUIRED_COLUMNS = ("t_s", "angle_deg", "stiffness_nm_per_rad")
OPTIONAL_COLUMNS = ("p1_kpa", "p2_kpa", "torque_nm")


@dataclass(frozen=True)
class Trajectory:
    """A time series of angle [rad] and stiffness [N m/rad], with optional feedforward.

    ``p1``, ``p2`` [Pa] are the feedforward pressures that realise it (None if
    unknown); ``torque`` [N m] a known load (paper's sign), None meaning 0.
    """

    t: Array
    angle: Array
    stiffness: Array
    p1: Array | None = None
    p2: Array | None = None
    torque: Array | None = None

    def __post_init__(self) -> None:
        n: tuple[int, ...] = ()
        for name in ("t", "angle", "stiffness", "p1", "p2", "torque"):
            value = getattr(self, name)
            if value is None:
                if name in ("t", "angle", "stiffness"):
                    raise InvalidInputError(name, "required, got None")
                continue
            arr = finite_array(name, value, ndim=1)
            if name == "t":
                n = arr.shape
            elif arr.shape != n:
                raise InvalidInputError(name, f"expected shape {n}, got {arr.shape}")
            object.__setattr__(self, name, arr)
        if n[0] < 1:
            raise InvalidInputError("t", "trajectory is empty")
        if n[0] > 1 and np.any(np.diff(self.t) <= 0):
            raise InvalidInputError(
                "t",
                "time must be strictly increasing",
                index=int(np.argmax(np.diff(self.t) <= 0)) + 1,
            )
        if (self.p1 is None) != (self.p2 is None):
            raise InvalidInputError("p1", "p1 and p2 must be given together")

    @property
    def duration(self) -> float:
        return float(self.t[-1] - self.t[0])

    def sample(self, times: Array) -> Trajectory:
        """Linear interpolation at ``times`` [s], held constant outside the trajectory."""
        ts = np.asarray(times, dtype=float)

        def interp(v: Array | None) -> Array | None:
            return None if v is None else np.interp(ts, self.t, v)

        return Trajectory(
            ts,
            np.interp(ts, self.t, self.angle),
            np.interp(ts, self.t, self.stiffness),
            interp(self.p1),
            interp(self.p2),
            interp(self.torque),
        )

    def window(self, t0: float, n: int, dt: float) -> Trajectory:
        """The ``n + 1`` samples t0, t0 + dt, ..., t0 + n dt (a controller's horizon)."""
        return self.sample(np.asarray(t0 + dt * np.arange(n + 1), dtype=np.float64))

    # I/O ----------------------------------------------------------------
    def to_csv(self, path: str | Path) -> None:
        """Write atomically (a temporary file renamed into place): never a partial file."""
        cols = ["t_s", "angle_deg", "stiffness_nm_per_rad"]
        data = [self.t, np.degrees(self.angle), self.stiffness]
        if self.p1 is not None and self.p2 is not None:
            cols += ["p1_kpa", "p2_kpa"]
            data += [self.p1 / 1e3, self.p2 / 1e3]
        if self.torque is not None:
            cols.append("torque_nm")
            data.append(self.torque)
        write_csv_columns(path, cols, data)

    @classmethod
    def from_csv(cls, path: str | Path) -> Trajectory:
        """Read the CSV format above; a malformed row is refused naming its line number."""
        table = read_numeric_csv(path, "reference", REQUIRED_COLUMNS, OPTIONAL_COLUMNS)
        if ("p1_kpa" in table.header) != ("p2_kpa" in table.header):
            raise InvalidInputError(
                "reference", f"{table.path} line 1: p1_kpa and p2_kpa come together"
            )
        table.require_increasing("t_s", "reference")
        rows = table.columns
        t = rows["t_s"]
        has_p = "p1_kpa" in rows and "p2_kpa" in rows
        return cls(
            t=t,
            angle=np.radians(rows["angle_deg"]),
            stiffness=np.array(rows["stiffness_nm_per_rad"]),
            p1=np.array(rows["p1_kpa"]) * 1e3 if has_p else None,
            p2=np.array(rows["p2_kpa"]) * 1e3 if has_p else None,
            torque=np.array(rows["torque_nm"]) if "torque_nm" in rows else None,
        )
