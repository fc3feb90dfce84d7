"""Core model figures: closed-form throughput, CasADi solve and envelope, scipy baseline."""

from __future__ import annotations

import math
import sys
import time

import numpy as np

from hea_opt.model.envelope import envelope
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import PRESETS
from hea_opt.model.solve import solve_pressures

PARAMS = PRESETS["paper"]


def _targets(n: int, seed: int = 0) -> list[tuple[float, float]]:
    rng = np.random.default_rng(seed)
    angles = rng.uniform(-80, 80, n)
    ks = rng.uniform(0.1, 0.3, n)
    return [(math.radians(a), k) for a, k in zip(angles, ks, strict=True)]


def closed_form_points_per_s(repeats: int) -> float:
    th = np.radians(np.linspace(-90, 90, 1000))
    K = np.linspace(0.0, 0.3, 1000)
    TH, KK = np.meshgrid(th, K)  # 1e6 points
    best = math.inf
    for _ in range(repeats):
        t0 = time.perf_counter()
        inverse_pressures(PARAMS, TH, KK, 0.0)
        best = min(best, time.perf_counter() - t0)
    return TH.size / best


def casadi_solve_us(n: int) -> float:
    targets = _targets(n)
    solve_pressures(PARAMS, *targets[0])  # build and warm the functions
    times = []
    for th, k in targets:
        t0 = time.perf_counter()
        sol = solve_pressures(PARAMS, th, k)
        times.append(time.perf_counter() - t0)
        if not sol.found:
            raise RuntimeError("benchmark target infeasible")
    return float(np.median(times) * 1e6)


def casadi_envelope_ms(repeats: int) -> float:
    th = np.radians(np.linspace(-90, 90, 181))
    envelope(PARAMS, th)
    times = []
    for _ in range(repeats):
        t0 = time.perf_counter()
        envelope(PARAMS, th)
        times.append(time.perf_counter() - t0)
    return float(np.median(times) * 1e3)


def scipy_solve_us(n: int) -> float | None:
    """The same problem by hand: scipy.optimize.least_squares on eqs (2), (4) under bounds."""
    try:
        from scipy.optimize import least_squares
    except ImportError:
        print("[bench] scipy not installed: pip install -e '.[bench]'", file=sys.stderr)
        return None
    p = PARAMS

    def residual(x: np.ndarray, th: float, K: float, tau: float) -> np.ndarray:
        xp1, xp2 = p.c1 * x[0] * 1e3, p.c2 * x[1] * 1e3
        s1, s2 = p.x01 + p.r * th, p.x02 - p.r * th
        eq2 = ((p.k1 + p.k2) * p.r * th + tau / p.r - (p.k1 * xp1 - p.k2 * xp2)) / (
            (p.k1 + p.k2) * p.x01
        )
        eq4 = ((p.k1 - p.k1 * xp1 / s1 + p.k2 - p.k2 * xp2 / s2) * p.r**2 - K) / (
            (p.k1 + p.k2) * p.r**2
        )
        return np.array([eq2, eq4])

    times = []
    for th, k in _targets(n):
        t0 = time.perf_counter()
        res = least_squares(
            residual,
            x0=[150.0, 150.0],
            bounds=([0.0, 0.0], [300.0, 300.0]),
            args=(th, k, 0.0),
            xtol=1e-12,
            ftol=1e-12,
            gtol=1e-12,
        )
        times.append(time.perf_counter() - t0)
        ref = inverse_pressures(p, th, k)
        if not (res.success and abs(res.x[0] * 1e3 - float(ref[0])) < 1.0):
            raise RuntimeError("scipy baseline did not converge")
    return float(np.median(times) * 1e6)


def run(quick: bool) -> dict[str, float | None]:
    n = 100 if quick else 1000
    cf = closed_form_points_per_s(3 if quick else 10)
    cs = casadi_solve_us(n)
    env = casadi_envelope_ms(5 if quick else 50)
    sp = scipy_solve_us(n // 2 if quick else 1000)
    return {
        "closed_form_points_per_s": cf,
        "casadi_solve_us_median": cs,
        "casadi_envelope_181_ms": env,
        "scipy_solve_us_median": sp,
        "scipy_over_casadi_solve_ratio": None if sp is None else sp / cs,
    }
