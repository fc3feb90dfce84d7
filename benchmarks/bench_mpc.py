"""Issue 5: MPC step times (LTV-MPC, NMPC, do-mpc) and the closed-loop acceptance figures.

One closed-loop scenario (hea_opt.control.scenario: a planner trajectory through
-60..60 deg and 0.1..0.4 N m/rad at 100 Hz, N = 50; hysteresis on, 10 % error in k
and a*A, 30 ms dead time, 80 ms lag) is run with feedforward, the LTV-MPC, the NMPC
(RTI) and, if the optional ``bench`` extra is installed, do-mpc 5 on the identical
model, horizon, cost and bounds (IPOPT, its default). Step times are wall times of
one ``controller.step`` as the rig loop measures them (``make_step`` alone for
do-mpc), over the same run (the MPCs: pooled over 3 interleaved repetitions of it;
do-mpc: over its first 4 s). The machine may be shared: the figures are as measured.

Keys (units in the name): ltv_step_ms_median, ltv_step_ms_p99, nmpc_step_ms_median,
nmpc_step_ms_p99, dompc_step_ms_median, dompc_over_nmpc_step_ratio, mpc_angle_rms_deg,
mpc_angle_rms_steady_deg, mpc_angle_max_deg, feedforward_angle_rms_deg,
mpc_over_ff_improvement, mpc_stiffness_rms, mpc_pressure_violations, and the same
closed-loop figures for the NMPC (nmpc_angle_rms_deg, ...). "mpc" is the LTV-MPC
(the recommended controller).
"""

from __future__ import annotations

import math
import sys
import time
from collections import deque
from typing import Any

import numpy as np

from hea_opt.control.base import ControlOutput
from hea_opt.control.estimator import OffsetEstimator
from hea_opt.control.prediction import NU, NX, U_SCALE, PredictionModel, k_star_float, k_star_sym
from hea_opt.control.qp import QpWeights
from hea_opt.control.scenario import (
    HORIZON,
    RATE_HZ,
    controller_model,
    make,
    reference,
    run_one,
)
from hea_opt.model.equilibrium import inverse_pressures
from hea_opt.model.params import JointParams, get_preset
from hea_opt.status import Status
from hea_opt.trajectory import Trajectory
from hea_opt.types import JointState

#: Interleaved repetitions of the LTV-MPC and NMPC runs whose step times are pooled.
REPEATS = 3


class DompcController:
    """do-mpc on the same problem as the MPCs: discrete model F (the same CasADi
    expression), N = 50, the same tracking cost on theta and K*(p), input-move and
    feedforward weights, pressure bounds and soft angle / stiffness-floor constraints,
    IPOPT (do-mpc's default). Differences: no move blocking (do-mpc optimises all 2N
    inputs) and no hard slew constraint (do-mpc has none; the move penalty remains).
    The same EKF and dead-time prediction feed it."""

    def __init__(self, params: JointParams) -> None:
        import do_mpc

        self.params = params
        dt = 1.0 / RATE_HZ
        self.model_p = PredictionModel(params, dt, controller_model())
        self.estimator = OffsetEstimator(self.model_p)
        self.D = self.model_p.delay_steps
        w = QpWeights(k_floor=params.k_floor, p_min=params.p_min, p_max=params.p_max)
        self.w = w
        m = do_mpc.model.Model("discrete")
        x = m.set_variable("_x", "x", (NX, 1))
        u = m.set_variable("_u", "u", (NU, 1))  # [bar]
        d = m.set_variable("_tvp", "d", (3, 1))
        yref = m.set_variable("_tvp", "yref", (2, 1))
        uff = m.set_variable("_tvp", "uff", (NU, 1))
        m.set_rhs("x", self.model_p.F(x, u * U_SCALE, d))
        K = k_star_sym(params, x[2], x[3])
        m.set_expression("K", K)
        m.setup()
        # after setup do-mpc's own symbols must be used
        x, u = m.x["x"], m.u["u"]
        yref, uff = m.tvp["yref"], m.tvp["uff"]
        K = m.aux["K"]
        mpc = do_mpc.controller.MPC(m)
        mpc.settings.n_horizon = HORIZON
        mpc.settings.t_step = dt
        mpc.settings.store_full_solution = False
        mpc.settings.nlpsol_opts = {"ipopt.print_level": 0, "print_time": 0, "ipopt.sb": "yes"}
        track = w.w_angle * (x[0] - yref[0]) ** 2 + w.w_stiffness * (K - yref[1]) ** 2
        lterm = track + w.w_ff * ((u[0] - uff[0] / U_SCALE) ** 2 + (u[1] - uff[1] / U_SCALE) ** 2)
        mpc.set_objective(lterm=lterm / HORIZON, mterm=track / HORIZON)
        mpc.set_rterm(u=w.w_rate / HORIZON)
        mpc.bounds["lower", "_u", "u"] = w.p_min / U_SCALE
        mpc.bounds["upper", "_u", "u"] = w.p_max / U_SCALE
        pen = w.soft_penalty / HORIZON
        mpc.set_nl_cons("th_hi", x[0], ub=w.angle_max, soft_constraint=True, penalty_term_cons=pen)
        mpc.set_nl_cons(
            "th_lo", -x[0], ub=-w.angle_min, soft_constraint=True, penalty_term_cons=pen
        )
        mpc.set_nl_cons("k_floor", -K, ub=-w.k_floor, soft_constraint=True, penalty_term_cons=pen)
        self._tvp = mpc.get_tvp_template()
        mpc.set_tvp_fun(lambda t_now: self._tvp)
        mpc.setup()
        self.mpc = mpc
        self.make_step_times: list[float] = []
        self.reset()

    def reset(self) -> None:
        self.estimator.reset()
        self._sent: deque[np.ndarray] = deque(maxlen=self.D + 1)
        self._first = True

    def step(self, state: JointState, ref: Trajectory) -> ControlOutput:
        p = self.params
        t0 = time.perf_counter()
        if not self._sent:
            first = np.clip([state.p1, state.p2], self.w.p_min, self.w.p_max)
            for _ in range(self.D + 1):
                self._sent.append(first)
            applied = None
        else:
            applied = self._sent[0]
        z = self.estimator.update(state.angle, state.p1, state.p2, applied)
        x = z[:NX].copy()
        for j in range(1, self.D + 1):
            x = self.model_p.step(x, self._sent[j], z[NX:])
        u_ff = (
            np.vstack([ref.p1, ref.p2])
            if ref.p1 is not None and ref.p2 is not None
            else np.vstack(inverse_pressures(p, ref.angle, ref.stiffness))
        )
        n = ref.t.size - 1
        for k in range(HORIZON + 1):
            i = min(self.D + k, n)
            self._tvp["_tvp", k, "d"] = z[NX:]
            self._tvp["_tvp", k, "yref"] = np.array([ref.angle[i], ref.stiffness[i]])
            self._tvp["_tvp", k, "uff"] = u_ff[:, min(k, n)]
        if self._first:
            self.mpc.x0 = x
            self.mpc.set_initial_guess()
            self._first = False
        ts = time.perf_counter()
        u = np.asarray(self.mpc.make_step(x)).ravel() * U_SCALE
        self.make_step_times.append(time.perf_counter() - ts)
        ok = bool(self.mpc.solver_stats.get("success", False)) and np.all(np.isfinite(u))
        if not ok:
            u = np.clip(u_ff[:, 0], self.w.p_min, self.w.p_max)
        u = np.clip(u, self.w.p_min, self.w.p_max)
        self._sent.append(u)
        return ControlOutput(
            p1=float(u[0]),
            p2=float(u[1]),
            status=Status.OPTIMAL if ok else Status.NUMERICAL_ERROR,
            solve_time=time.perf_counter() - t0,
            angle_est=float(z[0]),
            stiffness_est=k_star_float(p, float(z[2]), float(z[3])),
            fallback=not ok,
        )


def _dompc(params: JointParams, ref: Trajectory) -> dict[str, Any] | None:
    try:
        import do_mpc  # noqa: F401
    except ImportError as exc:
        print(
            f"[bench_mpc] do-mpc not installed ({exc}); pip install 'hea-opt[bench]'",
            file=sys.stderr,
        )
        return None
    ctrl = DompcController(params)
    m, _ = run_one("dompc", params, ref, controller=ctrl)  # type: ignore[arg-type]
    times = np.array(ctrl.make_step_times) * 1e3
    m["make_step_ms_median"] = float(np.median(times))
    m["make_step_ms_p99"] = float(np.percentile(times, 99))
    return m


def run(quick: bool = False) -> dict[str, float | None]:
    params = get_preset("paper")
    t0 = time.perf_counter()
    ref = reference(params, quick=quick)
    print(
        f"[bench_mpc] planned the reference in {time.perf_counter() - t0:.1f} s "
        f"({ref.t.size} samples)",
        file=sys.stderr,
    )
    res: dict[str, dict[str, Any]] = {}
    times: dict[str, list[np.ndarray]] = {"ltv": [], "nmpc": []}
    # the machine may be shared: the MPCs run interleaved, REPEATS times each, and their
    # step times are pooled (the closed-loop figures are those of the first run; the
    # runs are deterministic unless a deadline is overrun)
    repeats = 1 if quick else REPEATS
    controllers = {name: make(name, params) for name in ("ltv", "nmpc")}
    res["feedforward"], _ = run_one("feedforward", params, ref)
    for rep in range(repeats):
        for name, ctrl in controllers.items():
            t0 = time.perf_counter()
            m, run_res = run_one(name, params, ref, controller=ctrl)
            times[name].append(run_res.solve_time * 1e3)
            if rep == 0:
                res[name] = m
            print(
                f"[bench_mpc] {name} run {rep + 1}/{repeats}: {time.perf_counter() - t0:.1f} s, "
                f"median step {m['step_ms_median']:.3f} ms",
                file=sys.stderr,
            )
    for name in ("ltv", "nmpc"):
        pooled = np.concatenate(times[name])
        res[name]["step_ms_median"] = float(np.median(pooled))
        res[name]["step_ms_p99"] = float(np.percentile(pooled, 99))
    dompc_ref = ref
    if not quick:
        # do-mpc costs about 10 ms a step: time it over the first 4 s of the same run
        keep = ref.t <= ref.t[0] + 4.0
        dompc_ref = Trajectory(
            ref.t[keep],
            ref.angle[keep],
            ref.stiffness[keep],
            None if ref.p1 is None else ref.p1[keep],
            None if ref.p2 is None else ref.p2[keep],
        )
    t0 = time.perf_counter()
    dm = _dompc(params, dompc_ref)
    print(f"[bench_mpc] do-mpc: {time.perf_counter() - t0:.1f} s", file=sys.stderr)
    ltv, nmpc, ff = res["ltv"], res["nmpc"], res["feedforward"]
    out: dict[str, float | None] = {
        "ltv_step_ms_median": ltv["step_ms_median"],
        "ltv_step_ms_p99": ltv["step_ms_p99"],
        "nmpc_step_ms_median": nmpc["step_ms_median"],
        "nmpc_step_ms_p99": nmpc["step_ms_p99"],
        "dompc_step_ms_median": None if dm is None else dm["make_step_ms_median"],
        "dompc_step_ms_p99": None if dm is None else dm["make_step_ms_p99"],
        "dompc_over_nmpc_step_ratio": (
            None if dm is None else dm["make_step_ms_median"] / nmpc["step_ms_median"]
        ),
        "mpc_angle_rms_deg": ltv["angle_rms_deg"],
        "mpc_angle_rms_steady_deg": ltv["angle_rms_steady_deg"],
        "mpc_angle_max_deg": ltv["angle_max_deg"],
        "feedforward_angle_rms_deg": ff["angle_rms_deg"],
        "mpc_over_ff_improvement": ff["angle_rms_deg"] / ltv["angle_rms_deg"],
        "mpc_stiffness_rms": ltv["stiffness_rms"],
        # over the whole run, the first second from the vented start included
        "mpc_angle_rms_full_deg": ltv["angle_rms_full_deg"],
        "mpc_stiffness_rms_full": ltv["stiffness_rms_full"],
        "feedforward_angle_rms_full_deg": ff["angle_rms_full_deg"],
        "mpc_pressure_violations": float(ltv["pressure_violations"]),
        "mpc_fallbacks": float(ltv["fallbacks"]),
        "nmpc_angle_rms_deg": nmpc["angle_rms_deg"],
        "nmpc_angle_rms_steady_deg": nmpc["angle_rms_steady_deg"],
        "nmpc_over_ff_improvement": ff["angle_rms_deg"] / nmpc["angle_rms_deg"],
        "nmpc_stiffness_rms": nmpc["stiffness_rms"],
        "nmpc_pressure_violations": float(nmpc["pressure_violations"]),
        "nmpc_fallbacks": float(nmpc["fallbacks"]),
        "dompc_angle_rms_deg": None if dm is None else dm["angle_rms_deg"],
    }
    for k, v in out.items():
        if isinstance(v, float) and not math.isfinite(v):
            out[k] = None
    return out


if __name__ == "__main__":
    import json

    print(json.dumps(run(quick="--quick" in sys.argv)))
