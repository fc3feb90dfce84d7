"""Check the paper's numbers: the worked example, the headline claim, Table II vs eq (7).

Every check returns a :class:`Check` with the quoted and computed values, so
the CLI can print them and the tests can hold them against the paper.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from hea_opt.model.envelope import envelope
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import PRESETS, WORKED_EXAMPLE, JointParams

#: Table II of the paper: K_cmd -> rows of
#: (push angle [deg], F' mean [N], K_j mean [Nm/rad], K_j SD [Nm/rad]).
TABLE_II: dict[float, tuple[tuple[float, float, float, float], ...]] = {
    0.1: ((5.0, 0.47, 0.103, 0.00099), (10.0, 0.92, 0.101, 0.00044), (15.0, 1.40, 0.102, 0.00032)),
    0.2: ((5.0, 0.94, 0.201, 0.0061), (10.0, 1.85, 0.202, 0.0024), (15.0, 2.76, 0.200, 0.0015)),
    0.3: ((5.0, 1.35, 0.296, 0.0045), (10.0, 2.79, 0.303, 0.0030), (15.0, 4.23, 0.306, 0.0034)),
}


def table2_rounding_bound(push_deg: float, r: float) -> float:
    """Largest |eq (7) - quoted K| explained by rounding alone [Nm/rad].

    F' is quoted to 0.01 N (error <= 0.005 N) and K to 0.001 Nm/rad (<= 0.0005).
    """
    return r / math.radians(push_deg) * 0.005 + 0.0005


@dataclass(frozen=True)
class Check:
    """One reproduced number: what the paper says and what we compute."""

    name: str
    quoted: str
    computed: str
    holds: bool
    note: str = ""


def eq7_stiffness(force_n: float, push_deg: float, r: float) -> float:
    """Eq (7): K_j = F' r / theta [N m/rad], theta the push angle."""
    return force_n * r / math.radians(push_deg)


def worked_example(params: JointParams, label: str) -> Check:
    th = math.radians(WORKED_EXAMPLE["angle_deg"])
    p1, p2 = inverse_pressures(params, th, WORKED_EXAMPLE["stiffness"], 0.0)
    q1, q2 = WORKED_EXAMPLE["p1_kpa"], WORKED_EXAMPLE["p2_kpa"]
    c1, c2 = float(p1) / 1e3, float(p2) / 1e3
    err = max(abs(c1 - q1) / q1, abs(c2 - q2) / q2)
    return Check(
        f"worked example -30 deg, 0.2 Nm/rad [{label}]",
        f"P1 = {q1:.0f} kPa, P2 = {q2:.0f} kPa",
        f"P1 = {c1:.1f} kPa, P2 = {c2:.1f} kPa",
        err < 0.05,
        f"largest relative error {100 * err:.1f} % "
        "(holds: within 5 %, the reading accuracy of Fig. 6)",
    )


def pressure_ratio(params: JointParams) -> Check:
    th = math.radians(WORKED_EXAMPLE["angle_deg"])
    p1, p2 = inverse_pressures(params, th, WORKED_EXAMPLE["stiffness"], 0.0)
    ratio = float(p2 / p1)
    quoted = WORKED_EXAMPLE["p2_kpa"] / WORKED_EXAMPLE["p1_kpa"]
    return Check(
        "P2/P1 at the worked example (independent of A)",
        f"{quoted:.3f}",
        f"{ratio:.3f}",
        abs(ratio - quoted) < 0.01,
        "no single A reproduces both quoted pressures",
    )


def headline(params: JointParams, label: str) -> Check:
    """0..p_max covers -90..90 deg for 0.1..0.3 Nm/rad."""
    th = np.radians(np.linspace(-90.0, 90.0, 181))
    env = envelope(params, th, method="closed")
    covered = env.feasible & (env.k_min <= 0.1 + 1e-12) & (env.k_max >= 0.3 - 1e-12)
    p_hi = 0.0
    for k in (0.1, 0.2, 0.3):
        a, b = inverse_pressures(params, th, k, 0.0)
        p_hi = max(p_hi, float(np.max(a)), float(np.max(b)))
    return Check(
        f"headline: {params.p_min_kpa:g}-{params.p_max_kpa:g} kPa covers -90..90 deg "
        f"for 0.1-0.3 Nm/rad [{label}]",
        "covered",
        f"covered at {int(covered.sum())}/{covered.size} angles; largest pressure "
        f"{p_hi / 1e3:.1f} kPa",
        bool(covered.all()),
    )


def zero_stiffness_at_90(params: JointParams) -> Check:
    a, b = inverse_pressures(params, math.radians(90.0), 0.0, 0.0)
    need = max(float(a), float(b)) / 1e3
    return Check(
        "K = 0 at +-90 deg [paper]",
        "Fig. 6 draws K = 0 within 0-300 kPa",
        f"needs {need:.1f} kPa",
        need <= params.p_max_kpa,
        "not reachable under 300 kPa",
    )


def table2(r: float) -> list[Check]:
    """Eq (7) on each quoted mean force against the quoted mean stiffness.

    A row holds when the difference is within rounding, or within rounding
    plus one of the paper's own standard deviations (then the note says so).
    """
    out = []
    for k_cmd, rows in TABLE_II.items():
        for push, force, k_quoted, k_sd in rows:
            k = eq7_stiffness(force, push, r)
            diff = abs(k - k_quoted)
            bound = table2_rounding_bound(push, r)
            note = ""
            if diff > bound:
                note = (
                    f"off by {diff:.4f}, more than rounding ({bound:.4f}) but within the "
                    f"paper's SD ({k_sd})"
                    if diff <= bound + k_sd
                    else f"off by {diff:.4f}: beyond rounding and the paper's SD"
                )
            out.append(
                Check(
                    f"Table II K={k_cmd:g}, push {push:g} deg: eq (7) from F' = {force} N",
                    f"{k_quoted:.3f} Nm/rad",
                    f"{k:.4f} Nm/rad",
                    diff <= bound + k_sd,
                    note,
                )
            )
    return out


def all_checks() -> list[Check]:
    paper = PRESETS["paper"]
    t1 = PRESETS["paper-table1"]
    checks = [
        worked_example(t1, "paper-table1"),
        worked_example(paper, "paper"),
        pressure_ratio(paper),
        headline(t1, "paper-table1"),
        headline(paper, "paper"),
        zero_stiffness_at_90(paper),
    ]
    checks += table2(paper.r)
    return checks
