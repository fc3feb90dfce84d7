"""The plant against closed forms: static equilibrium, energy, convergence order, load cells."""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest
from hypothesis import assume, given
from hypothesis import strategies as st

from hea_opt.errors import InvalidInputError
from hea_opt.model.equilibrium import forward, inverse_pressures, wire_tensions
from hea_opt.model.params import PRESETS
from hea_opt.sim import (
    PaperForceLaw,
    Plant,
    PlantConfig,
    PolynomialForceLaw,
    RegulatorConfig,
)
from tests.tolerances import TOL

P = PRESETS["paper"]
KPA = 1e3


def _quiet() -> PlantConfig:
    """Noise-free sensors; regulators irrelevant when commands equal the settled pressures."""
    return PlantConfig().with_sensor(pressure_noise_sd=0.0, force_noise_sd=0.0)


pressures = st.floats(0.0, 300.0 * KPA)


@given(pressures, pressures)
def test_reset_equilibrium_is_the_forward_map(p1: float, p2: float) -> None:
    th, k = forward(P, p1, p2)
    # inside the hard stops, with a restoring spring (K* > 0)
    assume(abs(float(th)) < PlantConfig().joint.theta_limit and float(k) > 0.0)
    plant = Plant(P, _quiet())
    plant.reset(None, p1, p2)
    assert plant.theta == pytest.approx(float(th), abs=1e-12)
    assert plant.stiffness == pytest.approx(float(k), rel=TOL["closed_form_rel"], abs=1e-14)


@pytest.mark.parametrize(("angle_deg", "stiff"), [(-75.0, 0.1), (0.0, 0.3), (40.0, 0.2)])
def test_settles_from_rest_at_the_forward_map(angle_deg: float, stiff: float) -> None:
    p1, p2 = (float(x) for x in inverse_pressures(P, math.radians(angle_deg), stiff))
    th, _ = forward(P, p1, p2)
    plant = Plant(P, _quiet())
    plant.reset(0.0, p1, p2)
    plant.advance(p1, p2, 4.0)
    assert plant.theta == pytest.approx(float(th), abs=TOL["sim_static_abs"])
    assert plant.theta == pytest.approx(math.radians(angle_deg), abs=TOL["sim_static_abs"])


def test_constant_external_torque_deflects_by_tau_over_k() -> None:
    tau = 0.01  # paper's sign: positive pushes toward negative angles
    p1, p2 = (float(x) for x in inverse_pressures(P, 0.0, 0.2))
    plant = Plant(P, _quiet(), external_torque=lambda t: tau)
    plant.reset(0.0, p1, p2)
    plant.advance(p1, p2, 4.0)
    assert plant.theta == pytest.approx(-tau / 0.2, abs=TOL["sim_static_abs"])
    # the model's eq (2) with the same tau gives the same angle at the same pressures
    # only in the linear-spring reading; the joint law's statics are -tau/K*:
    t1, t2 = plant.tensions()
    assert P.r * (t2 - t1) == pytest.approx(tau, rel=1e-6)
    # reset(theta=None) includes the constant external torque
    plant.reset(None, p1, p2)
    assert plant.theta == pytest.approx(-tau / 0.2, rel=1e-12)


def test_unloaded_tensions_equal_linear_spring_model() -> None:
    p1, p2 = (float(x) for x in inverse_pressures(P, math.radians(30), 0.2))
    plant = Plant(P, _quiet())
    plant.reset(None, p1, p2)
    t1, t2 = plant.tensions()
    m1, m2 = wire_tensions(P, plant.theta, p1, p2)
    assert t1 == pytest.approx(float(m1), rel=1e-9)
    assert t2 == pytest.approx(float(m2), rel=1e-9)


def _rk4_energy_ratio(w: float, h: float, zeta_free_steps: int) -> float:
    """|R(i w h)|^(2 n) of classical RK4 for the undamped oscillator (closed form)."""
    z = w * h
    amp2 = 1.0 - z**6 / 72.0 + z**8 / 576.0
    return amp2**zeta_free_steps


@pytest.mark.parametrize("stiff", [0.1, 0.8])
def test_energy_conserved_without_damping_to_rk4_accuracy(stiff: float) -> None:
    cfg = _quiet().with_joint(damping=0.0)
    p1, p2 = (float(x) for x in inverse_pressures(P, 0.0, stiff)) if stiff < 0.79 else (0.0, 0.0)
    plant = Plant(P, cfg)
    plant.reset(math.radians(10.0), p1, p2)
    k = plant.stiffness
    e0 = plant.energy()
    n = 5000
    plant.advance(p1, p2, n * cfg.dt)
    w = math.sqrt(k / cfg.joint.total_inertia)
    expected = _rk4_energy_ratio(w, cfg.dt, n)
    assert plant.energy() / e0 == pytest.approx(expected, rel=TOL["sim_energy_rel"])
    # and that is small: per period, far below what the lightest damping of MODEL.md
    # (zeta = 0.05) removes, 1 - exp(-4 pi 0.05) = 47 %
    periods = n * cfg.dt * w / (2 * math.pi)
    assert abs(plant.energy() / e0 - 1.0) / periods < 1e-4


def test_energy_decays_with_damping_like_the_closed_form() -> None:
    cfg = _quiet()
    p1, p2 = (float(x) for x in inverse_pressures(P, 0.0, 0.1))
    plant = Plant(P, cfg)
    th0 = math.radians(10.0)
    plant.reset(th0, p1, p2)
    J, b, k = cfg.joint.total_inertia, cfg.joint.damping, plant.stiffness
    wn = math.sqrt(k / J)
    zeta = b / (2 * math.sqrt(k * J))
    wd = wn * math.sqrt(1 - zeta**2)
    energies = [plant.energy()]
    for _ in range(1000):
        plant.step(p1, p2)
        energies.append(plant.energy())
    assert np.all(np.diff(energies) <= 1e-18)
    t = plant.t
    exact = th0 * math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta * wn / wd * math.sin(wd * t))
    assert plant.theta == pytest.approx(exact, abs=1e-6 * th0)


def _run_forced(dt: float, duration: float = 0.5) -> float:
    cfg = PlantConfig(dt=dt).with_sensor(pressure_noise_sd=0.0, force_noise_sd=0.0)
    p1, p2 = 0.0, 0.0  # 0.794 Nm/rad: about 30 Hz, the top of the envelope
    plant = Plant(P, cfg, external_torque=lambda t: 0.02 * math.sin(40.0 * t))
    plant.reset(math.radians(5.0), p1, p2)
    plant.advance(p1, p2, duration)
    return plant.theta


def test_integrator_is_fourth_order() -> None:
    # dt where one RK4 step per dt is within the safe |lambda| h <= 0.5 (186 rad/s at 0 Pa)
    for dt in (2e-3, 1e-3, 5e-4):
        assert Plant(P, PlantConfig(dt=dt)).substeps == 1
    ref = _run_forced(6.25e-5)
    errs = [abs(_run_forced(dt) - ref) for dt in (2e-3, 1e-3, 5e-4)]
    orders = [math.log2(errs[i] / errs[i + 1]) for i in range(2)]
    for order in orders:
        assert order == pytest.approx(4.0, abs=TOL["sim_order_abs"])
    # accurate at 1 ms at 30 Hz: 100x finer than the default encoder's resolution
    assert errs[-1] < PlantConfig().sensor.resolution / 100


def test_encoder_quantisation() -> None:
    cfg = _quiet().with_sensor(pulses_per_rev=500, gear_ratio=2.0)
    res = 2 * math.pi / (4 * 500 * 2.0)
    plant = Plant(P, cfg)
    for th in np.linspace(-1.2, 1.2, 37):
        plant.reset(float(th), 0.0, 0.0)
        a = plant.read().angle
        assert abs(a - th) <= res / 2 + 1e-15
        assert abs(a / res - round(a / res)) < 1e-9


def test_same_seed_same_run_and_different_seed_differs() -> None:
    def run(seed: int) -> list[tuple[float, ...]]:
        cfg = PlantConfig().with_hysteresis(True)
        plant = Plant(P, cfg, seed=seed, external_torque=lambda t: 1e-3 * math.sin(t))
        plant.reset(None, 150 * KPA, 150 * KPA)
        out = []
        for i in range(300):
            plant.step(150 * KPA + 100 * KPA * (i > 50), 150 * KPA)
            s = plant.read()
            out.append((s.t, s.angle, s.p1, s.p2, s.f1, s.f2))
        return out

    assert run(3) == run(3)
    assert run(3) != run(4)


def test_same_seed_in_a_fresh_process() -> None:
    code = (
        "from hea_opt.sim import Plant; from hea_opt.model.params import PRESETS\n"
        "p = Plant(PRESETS['paper'], seed=7); p.reset(None, 1e5, 2e5)\n"
        "p.advance(2e5, 1e5, 0.2); s = p.read(); print(repr((s.angle, s.p1, s.f1)))\n"
    )
    outs = [
        subprocess.run(
            [sys.executable, "-c", code], capture_output=True, text=True, check=True
        ).stdout
        for _ in range(2)
    ]
    plant = Plant(P, seed=7)
    plant.reset(None, 1e5, 2e5)
    plant.advance(2e5, 1e5, 0.2)
    s = plant.read()
    assert outs[0] == outs[1] == repr((s.angle, s.p1, s.f1)) + "\n"


def test_polynomial_law_reduces_to_the_paper_law() -> None:
    lin = PolynomialForceLaw(P, (P.k1,))
    paper = PaperForceLaw(P)
    for xp1, xp2 in [(0.0, 0.0), (0.02, 0.01), (0.005, 0.04)]:
        a, b = lin.equilibrium(xp1, xp2)
        c, d = paper.equilibrium(xp1, xp2)
        assert a == pytest.approx(c, abs=1e-12)
        assert b == pytest.approx(d, rel=1e-10)


def test_cubic_law_equilibrium_balances_forces() -> None:
    coeffs = (900.0, 2.0e3, 1.5e5)
    law = PolynomialForceLaw(P, coeffs)
    xp1, xp2 = 0.03, 0.01
    th, k = law.equilibrium(xp1, xp2)
    s1, s2 = P.x01 + P.r * th, P.x02 - P.r * th
    f = lambda d: sum(a * d ** (j + 1) for j, a in enumerate(coeffs))  # noqa: E731
    assert f(s1 - xp1) == pytest.approx(f(s2 - xp2), rel=1e-10)
    assert k == pytest.approx(P.r**2 * (f(s1 - xp1) / s1 + f(s2 - xp2) / s2), rel=1e-10)


def test_step_refuses_non_finite_commands() -> None:
    plant = Plant(P)
    for bad in (math.nan, math.inf):
        with pytest.raises(InvalidInputError) as err:
            plant.step(bad, 0.0)
        assert err.value.field == "p1_cmd"
        with pytest.raises(InvalidInputError) as err:
            plant.step(0.0, bad)
        assert err.value.field == "p2_cmd"


def test_config_validation_names_the_field() -> None:
    with pytest.raises(InvalidInputError) as err:
        RegulatorConfig(tau=-1.0)
    assert err.value.field == "plant.regulator.tau"
    with pytest.raises(InvalidInputError) as err:
        PlantConfig(dt=math.nan)
    assert err.value.field == "plant.dt"
    with pytest.raises(InvalidInputError) as err:
        PlantConfig().with_regulator(dead_tme=0.03)
    assert err.value.field == "plant.regulator.dead_tme"


def test_with_regulator_builds_the_mpc_engineers_channel() -> None:
    cfg = PlantConfig().with_regulator(dead_time=0.03, tau=0.08)
    assert cfg.regulator.dead_time == 0.03
    assert cfg.regulator.time_constant(0.0) == cfg.regulator.time_constant(3e5) == 0.08


def test_hard_stop_holds_the_arm() -> None:
    plant = Plant(P, _quiet(), external_torque=lambda t: -5.0)
    plant.reset(0.0, 0.0, 0.0)
    plant.advance(0.0, 0.0, 0.5)
    assert plant.theta == pytest.approx(PlantConfig().joint.theta_limit)


@given(
    st.lists(st.tuples(st.floats(-2e6, 3e6), st.floats(-2e6, 3e6)), min_size=1, max_size=40),
    st.booleans(),
)
def test_any_finite_commands_keep_the_physics(cmds: list[tuple[float, float]], hyst: bool) -> None:
    """Total over finite input, including out-of-range and K* <= 0 (slack) pressures, and
    physical: wires only pull (T >= 0), the load cells carry the spring torque
    (r (T2 - T1) = spring torque), a slack joint (K* <= 0) has no spring torque and no
    tension, and the spring never pushes the arm away from th* (no anti-spring)."""
    cfg = _quiet().with_hysteresis(hyst)
    plant = Plant(P, cfg, seed=1)
    plant.reset(None, 100e3, 100e3)
    for a, b in cmds:
        for _ in range(25):
            plant.step(a, b)
        s = plant.read()
        values = (s.angle, s.p1, s.p2, s.f1, s.f2, plant.theta, plant.omega)
        assert all(math.isfinite(v) for v in values)
        assert 0.0 <= plant.p1 <= cfg.regulator.p_hw_max
        assert abs(plant.theta) <= cfg.joint.theta_limit
        assert abs(s.angle) <= cfg.joint.theta_limit
        assert s.f1 >= 0.0 and s.f2 >= 0.0
        tau = plant.spring_torque()
        assert P.r * (s.f2 - s.f1) == pytest.approx(tau, abs=1e-12)
        assert tau * (plant.theta - plant.theta_star) <= 0.0
        if plant.stiffness <= 0.0:
            assert s.f1 == 0.0 and s.f2 == 0.0 and tau == 0.0


def test_slack_wires_are_not_an_anti_spring() -> None:
    """F1: at P1 = P2 = 300 kPa, K* = -0.37 < 0: both wires slack. From rest at 1 deg the
    arm stays there (no spring torque, nothing else acts), the load cells read 0; before, it
    flew to the 120 deg stop in 60 ms with 20 N on one wire."""
    th0 = math.radians(1.0)
    _, k = forward(P, 300e3, 300e3)
    assert float(k) < 0.0
    plant = Plant(P, _quiet())
    plant.reset(th0, 300e3, 300e3)
    assert plant.slack and plant.effective_stiffness == 0.0
    plant.advance(300e3, 300e3, 1.0)
    assert plant.theta == th0 and plant.omega == 0.0
    assert plant.tensions() == (0.0, 0.0)
    assert plant.spring_torque() == 0.0
    # a push on a slack joint meets only damping: J w' = -tau - b w, w -> -tau / b
    tau = 1e-4
    plant = Plant(P, _quiet(), external_torque=lambda t: tau)
    plant.reset(th0, 300e3, 300e3)
    plant.advance(300e3, 300e3, 0.05)
    J, b = plant.config.joint.total_inertia, plant.config.joint.damping
    t = plant.t
    w_exact = -tau / b * (1.0 - math.exp(-b * t / J))
    assert plant.omega == pytest.approx(w_exact, rel=1e-9)


def test_venting_into_slack_from_one_degree_does_not_run_to_the_stop() -> None:
    """The CLI case `simulate --p1 300 --p2 300 --theta0 1`: the regulators rise from 0, the
    spring (K* > 0 on the way) pulls the arm toward th* = 0, then the wires go slack and the
    arm coasts, damped; it never gets beyond where it started, and ends with no tension."""
    from hea_opt.sim.experiments import simulate

    res = simulate(P, 300e3, 300e3, 1.0, config=_quiet(), theta0=math.radians(1.0))
    assert np.max(np.abs(res.theta)) <= math.radians(1.0)
    assert res.f1[-1] == 0.0 and res.f2[-1] == 0.0


def test_one_slack_wire_only_the_other_pulls() -> None:
    """`--p1 5000 --p2 0`: the command is clamped to the 0.9 MPa hardware ceiling, actuator 1
    is longer than its wire (slack, T1 = 0) and actuator 2 pulls the arm to the +120 deg
    stop; th* is the forward map of the *applied* pressure (eq (2)), beyond the stop."""
    cfg = _quiet()
    plant = Plant(P, cfg)
    plant.reset(0.0, 0.0, 0.0)
    plant.advance(5000e3, 0.0, 8.0)  # 25 lags of 0.31 s at 0.9 MPa
    assert plant.p1 == pytest.approx(cfg.regulator.p_hw_max, rel=TOL["sim_regulator_rel"])
    th_star, _ = forward(P, plant.p1, 0.0)
    assert plant.theta_star == pytest.approx(float(th_star), rel=TOL["closed_form_rel"])
    assert plant.theta == cfg.joint.theta_limit
    t1, t2 = plant.tensions()
    assert t1 == 0.0 and t2 > 0.0
    assert P.r * t2 == pytest.approx(plant.spring_torque(), rel=1e-12)


def test_coarse_dt_is_sub_stepped_and_matches_the_closed_form() -> None:
    """F2: at 0 Pa (0.794 Nm/rad, 186 rad/s) one RK4 step of 20 ms is unstable
    (w dt = 3.7 > 2.8); the plant splits each dt into sub-steps with |lambda| h <= 0.5 and
    follows the damped oscillator's closed form."""
    cfg = PlantConfig(dt=0.02).with_sensor(pressure_noise_sd=0.0, force_noise_sd=0.0)
    plant = Plant(P, cfg)
    J, b = cfg.joint.total_inertia, cfg.joint.damping
    k = (P.k1 + P.k2) * P.r**2
    wn = math.sqrt(k / J)
    assert plant.substeps == math.ceil(wn * 0.02 / 0.5) == 8
    th0 = math.radians(10.0)
    plant.reset(th0, 0.0, 0.0)
    plant.advance(0.0, 0.0, 0.5)
    zeta = b / (2 * math.sqrt(k * J))
    wd = wn * math.sqrt(1 - zeta**2)
    t = plant.t
    exact = th0 * math.exp(-zeta * wn * t) * (math.cos(wd * t) + zeta * wn / wd * math.sin(wd * t))
    # RK4's phase error is (w h)^5 / 120 per sub-step: over n sub-steps the angle is off by
    # at most the envelope times that phase (0.036 rad here); unstable before (|R| = 4.6)
    h = 0.02 / plant.substeps
    envelope = th0 * math.exp(-zeta * wn * t)
    phase = (t / h) * (wn * h) ** 5 / 120
    assert plant.theta == pytest.approx(exact, abs=1.1 * envelope * phase)
    # the default needs no sub-steps (speed), the probe's 20 N m/rad contact needs 2 at 1 ms
    plant = Plant(P)
    assert plant.substeps == 1
    from hea_opt.sim import Probe

    plant.set_probe(Probe(start=0.0, target=0.1, t0=0.0))
    assert plant.substeps == 2
    plant.set_probe(None)
    assert plant.substeps == 1


def test_a_dt_too_coarse_even_for_sub_steps_is_refused_naming_dt() -> None:
    cfg = PlantConfig(dt=0.02).with_joint(inertia=1e-12)
    with pytest.raises(InvalidInputError) as err:
        Plant(P, cfg)
    assert err.value.field == "plant.dt"
    Plant(P, PlantConfig())  # the default is accepted


def test_encoder_reads_the_stop_not_past_it() -> None:
    """F6: 120 deg is 2666.67 counts at 0.045 deg; rounding gave 120.015 deg."""
    lim = PlantConfig().joint.theta_limit
    plant = Plant(P, _quiet(), external_torque=lambda t: -5.0)
    plant.reset(0.0, 0.0, 0.0)
    plant.advance(0.0, 0.0, 0.5)
    assert plant.theta == lim
    assert plant.read().angle == lim
    plant = Plant(P, _quiet(), external_torque=lambda t: 5.0)
    plant.reset(0.0, 0.0, 0.0)
    plant.advance(0.0, 0.0, 0.5)
    assert plant.read().angle == -lim


@pytest.mark.parametrize(
    "bad", ["1", None, 1 + 0j, np.array([1.0]), np.zeros(()), True, False, [1.0], b"1"]
)
@pytest.mark.parametrize("first", [True, False])
def test_step_refuses_non_numbers_naming_the_command(bad: object, first: bool) -> None:
    """B3: str, None, complex, arrays, bool -> InvalidInputError naming p1_cmd / p2_cmd."""
    plant = Plant(P)
    plant.reset(None, 1e5, 1e5)
    before = (plant.theta, plant.p1, plant.p2, plant.t)
    args = (bad, 1e5) if first else (1e5, bad)
    for call in (lambda: plant.step(*args), lambda: plant.advance(*args, 0.01)):
        with pytest.raises(InvalidInputError) as err:
            call()
        assert err.value.field == ("p1_cmd" if first else "p2_cmd")
    assert (plant.theta, plant.p1, plant.p2, plant.t) == before


def test_step_accepts_ints_and_numpy_floats() -> None:
    a, b = Plant(P), Plant(P)
    a.step(100000, np.float64(5e4))
    b.step(1e5, 5e4)
    assert (a.theta, a.p1, a.p2) == (b.theta, b.p1, b.p2)


@given(st.sampled_from([math.nan, math.inf, -math.inf]), st.booleans())
def test_non_finite_commands_are_always_refused(bad: float, first: bool) -> None:
    plant = Plant(P)
    plant.reset(None, 1e5, 1e5)
    before = (plant.theta, plant.p1, plant.p2, plant.t)
    args = (bad, 1e5) if first else (1e5, bad)
    with pytest.raises(InvalidInputError):
        plant.step(*args)
    with pytest.raises(InvalidInputError):
        plant.advance(*args, 0.01)
    assert (plant.theta, plant.p1, plant.p2, plant.t) == before


def test_payload_gravity_statics_and_frequency() -> None:
    """Gravity: K (th - th*) + G sin(th - th_d) = 0 at rest; payload: w^2 = K / (J + m r^2)."""
    m, rp, g = 0.05, 0.06, 9.81
    cfg = _quiet().with_joint(
        payload_mass=m, payload_radius=rp, gravity=g, gravity_down_angle=0.0, damping=0.0
    )
    p1, p2 = (float(x) for x in inverse_pressures(P, math.radians(40.0), 0.2))
    plant = Plant(P, cfg)
    plant.reset(None, p1, p2)
    G = m * g * rp
    th = plant.theta
    assert 0.2 * (th - math.radians(40.0)) + G * math.sin(th) == pytest.approx(0.0, abs=1e-12)
    assert th < math.radians(40.0)  # gravity pulls toward th_down = 0
    # small oscillation about it: w^2 = (K + G cos th) / (J + m r^2); count zero crossings
    plant.reset(th + 1e-4, p1, p2)
    crossings = []
    prev = plant.theta - th
    for _ in range(3000):
        plant.step(p1, p2)
        cur = plant.theta - th
        if prev > 0.0 >= cur:
            crossings.append(plant.t)
        prev = cur
    period = (crossings[-1] - crossings[0]) / (len(crossings) - 1)
    w = math.sqrt((0.2 + G * math.cos(th)) / (cfg.joint.inertia + m * rp**2))
    assert period == pytest.approx(2 * math.pi / w, rel=TOL["sim_period_rel"])
