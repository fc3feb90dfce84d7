"""Calibration from data: the actuator's force-displacement curve and the elongation per pressure.

* :func:`fit_spring`: F(d) through the origin, linear (the paper's F = k d) or third order
  (F = a1 d + a2 d^2 + a3 d^3, the paper's future work), by least squares, with R^2.
* :func:`fit_elongation`: c_i = a A_i [m/Pa] from logged static (P1, P2, angle) samples.
  Eq (2) with no load is linear in (c1, c2): (k1 + k2) r th = k1 c1 P1 - k2 c2 P2.
* :func:`calibrated_params` writes both into a params TOML the planner and the plant accept
  (a third-order curve goes into ``[plant.spring] force_poly``; the planner, whose model is
  linear, gets the first-order fit of the same data as k1 = k2).

CSV formats (header required, SI except the units in the names):
``displacement_mm,force_n`` (or ``displacement_m,force_n``) and ``p1_kpa,p2_kpa,angle_deg``.
A malformed row is refused naming its line number.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from hea_opt.errors import InvalidInputError
from hea_opt.fileio import read_numeric_csv, write_csv_columns
from hea_opt.model.params import JointParams
from hea_opt.sim.config import PlantConfig, SpringConfig, plant_toml
from hea_opt.sim.forcelaw import ForceLaw
from hea_opt.validation import finite_array

Array = NDArray[np.float64]


@dataclass(frozen=True)
class SpringFit:
    """Force-displacement fit through the origin.

    ``coeffs`` = (a1, ..., a_order) of F(d) = sum a_j d^j [N/m^j]; ``r2`` the coefficient of
    determination; ``linear_k`` the first-order fit of the same data [N/m].
    """

    order: int
    coeffs: tuple[float, ...]
    r2: float
    linear_k: float
    n: int

    def force(self, d: Array | float) -> Array:
        x = np.asarray(d, dtype=float)
        return sum(a * x ** (j + 1) for j, a in enumerate(self.coeffs))  # type: ignore[return-value]


@dataclass(frozen=True)
class ElongationFit:
    """Elongation per pressure c1, c2 [m/Pa], R^2 of the angle, RMS angle residual [rad]."""

    c1: float
    c2: float
    r2: float
    rms: float
    n: int


def _r2(y: Array, yhat: Array) -> float:
    ss_res = float(np.sum((y - yhat) ** 2))
    ss_tot = float(np.sum((y - np.mean(y)) ** 2))
    return 1.0 - ss_res / ss_tot if ss_tot > 0.0 else math.nan


def fit_spring(
    displacement: Sequence[float] | Array, force: Sequence[float] | Array, order: int = 1
) -> SpringFit:
    """Least-squares F(d) through the origin of order 1 or 3; d [m], F [N]."""
    if order not in (1, 3):
        raise InvalidInputError("order", f"must be 1 or 3, got {order!r}")
    d = finite_array("displacement", displacement, ndim=1)
    f = finite_array("force", force, ndim=1)
    if d.shape != f.shape:
        raise InvalidInputError("force", f"expected shape {d.shape}, got {f.shape}")
    if d.size < order + 1:
        raise InvalidInputError("displacement", f"need at least {order + 1} samples, got {d.size}")
    if np.all(d == 0.0):
        raise InvalidInputError("displacement", "all displacements are zero")
    k_lin = float(np.dot(d, f) / np.dot(d, d))
    if order == 1:
        coeffs: tuple[float, ...] = (k_lin,)
    else:
        # scale d to O(1) for conditioning, then undo
        s = float(np.max(np.abs(d)))
        X = np.column_stack([(d / s) ** j for j in (1, 2, 3)])
        sol, *_ = np.linalg.lstsq(X, f, rcond=None)
        coeffs = tuple(float(sol[j] / s ** (j + 1)) for j in range(3))
        if coeffs[0] <= 0.0:
            raise InvalidInputError("force", "fitted linear coefficient is not positive")
    fit = SpringFit(order, coeffs, math.nan, k_lin, int(d.size))
    return replace(fit, r2=_r2(f, fit.force(d)))


def fit_elongation(
    params: JointParams,
    p1: Sequence[float] | Array,
    p2: Sequence[float] | Array,
    theta: Sequence[float] | Array,
    same: bool = False,
) -> ElongationFit:
    """Least squares of eq (2) (no load) for c1, c2 [m/Pa]; pressures [Pa], angles [rad].

    ``same`` fits one c for both actuators (needed when P1 and P2 always move together).
    """
    a = finite_array("p1", p1, ndim=1)
    b = finite_array("p2", p2, ndim=1)
    th = finite_array("angle", theta, ndim=1)
    if not a.shape == b.shape == th.shape:
        raise InvalidInputError(
            "angle", f"p1, p2 and angle differ in length: {a.size}, {b.size}, {th.size}"
        )
    if a.size < 2:
        raise InvalidInputError("angle", f"need at least 2 samples, got {a.size}")
    y = (params.k1 + params.k2) * params.r * th
    if same:
        x = params.k1 * a - params.k2 * b
        if not np.any(x):
            raise InvalidInputError("p1", "no pressure difference in the data")
        c = float(np.dot(x, y) / np.dot(x, x))
        c1 = c2 = c
    else:
        X = np.column_stack([params.k1 * a, -params.k2 * b])
        if np.linalg.matrix_rank(X) < 2:
            raise InvalidInputError("p1", "P1 and P2 do not vary independently; use same=True")
        (c1, c2), *_ = np.linalg.lstsq(X, y, rcond=None)
        c1, c2 = float(c1), float(c2)
    if c1 <= 0.0 or c2 <= 0.0:
        raise InvalidInputError(
            "angle", f"fitted elongation per pressure is not positive ({c1}, {c2})"
        )
    pred = (params.k1 * c1 * a - params.k2 * c2 * b) / ((params.k1 + params.k2) * params.r)
    return ElongationFit(
        c1, c2, _r2(th, pred), float(np.sqrt(np.mean((th - pred) ** 2))), int(a.size)
    )


def calibrated_params(
    base: JointParams, spring: SpringFit | None = None, elongation: ElongationFit | None = None
) -> tuple[JointParams, PlantConfig]:
    """Base params with the fits applied: k1 = k2 = linear k; A_i = c_i / a; cubic -> plant."""
    p = base
    cfg = PlantConfig()
    if spring is not None:
        p = p.with_(k1=spring.linear_k, k2=spring.linear_k)
        if spring.order > 1:
            cfg = replace(cfg, spring=SpringConfig(force_poly=spring.coeffs))
    if elongation is not None:
        p = p.with_(A1=elongation.c1 / p.a, A2=elongation.c2 / p.a)
    return p, cfg


def calibrated_toml(
    base: JointParams,
    spring: SpringFit | None = None,
    elongation: ElongationFit | None = None,
    comment: str = "",
) -> str:
    """The TOML text of :func:`calibrated_params` (only ``[plant.spring]`` added, if any)."""
    p, cfg = calibrated_params(base, spring, elongation)
    return plant_toml(p, cfg, comment=comment, spring_only=True)


# CSV ---------------------------------------------------------------------------
def _read_columns(
    path: str | Path, field: str, allowed: Sequence[Sequence[str]]
) -> dict[str, Array]:
    """Read a numeric CSV whose header is one of ``allowed`` (order free)."""
    every = sorted({c for cols in allowed for c in cols})
    table = read_numeric_csv(path, field, (), every)
    if not any(sorted(cols) == sorted(table.header) for cols in allowed):
        wanted = " or ".join(",".join(c) for c in allowed)
        raise InvalidInputError(
            field, f"{table.path}: header must be {wanted}, got {','.join(table.header)}"
        )
    return table.columns


def read_spring_csv(path: str | Path) -> tuple[Array, Array]:
    """(displacement [m], force [N]) from ``displacement_mm|displacement_m,force_n``."""
    cols = _read_columns(
        path, "csv", [("displacement_mm", "force_n"), ("displacement_m", "force_n")]
    )
    d = cols["displacement_mm"] * 1e-3 if "displacement_mm" in cols else cols["displacement_m"]
    return d, cols["force_n"]


def read_elongation_csv(path: str | Path) -> tuple[Array, Array, Array]:
    """(P1 [Pa], P2 [Pa], angle [rad]) from ``p1_kpa,p2_kpa,angle_deg``."""
    cols = _read_columns(path, "csv", [("p1_kpa", "p2_kpa", "angle_deg")])
    return cols["p1_kpa"] * 1e3, cols["p2_kpa"] * 1e3, np.radians(cols["angle_deg"])


def write_csv(path: str | Path, header: Sequence[str], columns: Sequence[Array]) -> None:
    """Numeric columns as CSV, atomically (:func:`hea_opt.fileio.write_csv_columns`)."""
    write_csv_columns(path, list(header), list(columns))


# Synthetic data from the plant ----------------------------------------------------
def synthetic_spring_data(
    law: ForceLaw, max_displacement: float = 0.12, n: int = 60, noise_sd: float = 0.0, seed: int = 0
) -> tuple[Array, Array]:
    """A bench test of actuator 1 under ``law``: displacements 0..max [m], forces [N] + noise."""
    rng = random.Random(seed)
    d = np.linspace(max_displacement / n, max_displacement, n)
    f = np.array(
        [
            law.actuator_force(1, float(x)) + (rng.gauss(0.0, noise_sd) if noise_sd else 0.0)
            for x in d
        ]
    )
    return d, f


def synthetic_elongation_log(
    plant_params: JointParams,
    pairs: Sequence[tuple[float, float]],
    config: PlantConfig | None = None,
    seed: int = 0,
    settle: float = 2.0,
    window: float = 0.3,
) -> tuple[Array, Array, Array]:
    """Log static samples from the plant: command each (P1, P2) pair [Pa] in turn, let it
    settle, and average the sensors (measured pressures and encoder) over ``window`` [s]."""
    from hea_opt.sim.plant import Plant

    plant = Plant(plant_params, config, seed=seed)
    plant.reset(0.0, 0.0, 0.0)
    out = np.zeros((3, len(pairs)))
    for i, (a, b) in enumerate(pairs):
        plant.advance(a, b, settle)
        n = max(1, int(round(window / plant.dt)))
        acc = [0.0, 0.0, 0.0]
        for _ in range(n):
            plant.step(a, b)
            s = plant.read()
            acc[0] += s.p1
            acc[1] += s.p2
            acc[2] += s.angle
        out[:, i] = [v / n for v in acc]
    return out[0], out[1], out[2]
