"""The simulated joint: arm dynamics, two regulator channels, hysteresis, sensors.

Dynamics (paper's sign of the load torque, see ``docs/simulator.md``)::

    J th'' = -K*(P) (th - th*(P)) - b th' - tau_ext(t) - tau_probe(th, th', t) - G sin(th - th_down)

with (th*, K*) from the force law's forward map of the effective free elongations
xP_i = c_i H(p_i) (H: hysteresis, identity by default; p_i: regulator outputs).
A constant tau_ext therefore deflects the arm statically by -tau_ext / K*
(positive tau pushes toward negative angles, as in eq (2)).

Slack wires: a wire cannot push. The spring torque is r (T2 - T1) with the wire
tensions T1 = max(T0 + K (th - th*) / (2 r), 0), T2 = max(T0 - K (th - th*) / (2 r), 0),
K = max(K*, 0), T0 the common tension at the equilibrium. While both wires are taut this
is exactly -K* (th - th*); with K* <= 0 (MODEL.md: exactly where the wires go slack)
there is no spring torque at all, only damping, gravity and external torques; past
|th - th*| = 2 r T0 / K one wire is slack and only the other one pulls (half the
stiffness). The load cells read these same tensions, so eq (7), F' r / theta with
F' = change of T1 - T2, gives K* on a push.

Integration: classical RK4 of (th, th') with the pressures held over each step
(zero-order hold: the regulators are discrete at dt), in ``substeps`` equal sub-steps
h = dt / n, n the smallest integer with |lambda_max| h <= 0.5 (:data:`SAFE_LAMBDA_H`),
|lambda_max| the fastest mode of the stiffest spring (K at zero pressure, plus gravity
and an attached probe's contact). tau_ext is sampled at each sub-step's t, t + h/2,
t + h. Fourth order in h for smooth inputs.
"""

from __future__ import annotations

import math
import numbers
import random
from collections.abc import Callable
from dataclasses import dataclass

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.sim.config import PlantConfig
from hea_opt.sim.forcelaw import ForceLaw, make_force_law
from hea_opt.sim.hysteresis import PrandtlIshlinskii
from hea_opt.sim.regulator import RegulatorChannel
from hea_opt.types import JointState
from hea_opt.validation import finite_scalar

TorqueFn = Callable[[float], float]

#: Largest |lambda| h per RK4 sub-step: RK4 is stable to about 2.8 on both axes, and at
#: 0.5 its per-step amplitude error on an oscillator is (w h)^6 / 144 = 1e-4.
SAFE_LAMBDA_H = 0.5
#: More sub-steps than this per dt means a dt far too coarse for the joint: refused.
MAX_SUBSTEPS = 1000


def _fastest_rate(stiffness: float, damping: float, inertia: float) -> float:
    """|lambda| of the fastest mode of J x'' + b x' + K x = 0 [1/s]."""
    wn = math.sqrt(max(stiffness, 0.0) / inertia)
    beta = 0.5 * damping / inertia
    if beta <= wn:
        return wn
    return beta + math.sqrt(beta * beta - wn * wn)


def _command(name: str, value: object) -> float:
    """A pressure command as a finite float; anything else refused naming ``name``."""
    if type(value) is float:
        if math.isfinite(value):
            return value
        raise InvalidInputError(name, f"must be finite, got {value}")
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        raise InvalidInputError(name, f"expected a real number [Pa], got {value!r}")
    x = float(value)
    if not math.isfinite(x):
        raise InvalidInputError(name, f"must be finite, got {x}")
    return x


@dataclass(frozen=True)
class Probe:
    """A position-controlled pusher touching the arm on one side (a one-sided spring-damper).

    Its position ramps linearly from ``start`` to ``target`` [rad] over ``ramp_time`` [s]
    beginning at ``t0`` [s]. ``target > start`` pushes toward positive angles. The contact
    force is k_c (x_p - th) + b_c (v_p - th') in the pushing direction, never pulling.
    Defaults: k_c = 20 N m/rad (the arm stops within 1.5 % of the probe at K <= 0.3),
    b_c = 0.03 N m s/rad (damping ratio about 0.7 with the default inertia); the
    contact mode (about 950 rad/s, 150 Hz) makes the plant integrate in 2 sub-steps
    per 1 ms while the probe is attached.
    """

    start: float
    target: float
    t0: float
    ramp_time: float = 0.5
    stiffness: float = 20.0
    damping: float = 0.03

    def __post_init__(self) -> None:
        for name in ("start", "target", "t0"):
            finite_scalar(f"probe.{name}", getattr(self, name))
        for name in ("ramp_time", "stiffness"):
            if finite_scalar(f"probe.{name}", getattr(self, name)) <= 0.0:
                raise InvalidInputError(f"probe.{name}", "must be > 0")
        if finite_scalar("probe.damping", self.damping) < 0.0:
            raise InvalidInputError("probe.damping", "must be >= 0")


class Plant:
    """The simulated antagonistic HEA joint, stepped at ``config.dt``.

    Parameters
    ----------
    params
        The plant's joint parameters (may differ from the planner's: model mismatch).
    config
        Dynamics, regulators, hysteresis, sensors, force law, dt. Default :class:`PlantConfig`.
    seed
        Seed of the sensor noise; the same seed and calls give identical runs.
    external_torque
        ``t [s] -> tau [N m]``, paper's sign (positive pushes toward negative angles).
    force_law
        Overrides the law built from ``config.spring`` (any :class:`ForceLaw`).

    The plant starts with :meth:`reset` at zero pressures. Each ``dt`` is integrated in
    :attr:`substeps` RK4 sub-steps (1 for the default joint at 1 ms); a config needing
    more than :data:`MAX_SUBSTEPS` is refused naming ``plant.dt``.
    """

    def __init__(
        self,
        params: JointParams,
        config: PlantConfig | None = None,
        seed: int = 0,
        external_torque: TorqueFn | None = None,
        force_law: ForceLaw | None = None,
    ) -> None:
        if not isinstance(params, JointParams):
            raise InvalidInputError("params", f"expected JointParams, got {type(params).__name__}")
        cfg = PlantConfig() if config is None else config
        if not isinstance(cfg, PlantConfig):
            raise InvalidInputError("config", f"expected PlantConfig, got {type(cfg).__name__}")
        if isinstance(seed, bool) or not isinstance(seed, int):
            raise InvalidInputError("seed", f"expected an integer, got {seed!r}")
        if external_torque is not None and not callable(external_torque):
            raise InvalidInputError("external_torque", "expected a callable t -> torque or None")
        self.params = params
        self.config = cfg
        self.seed = seed
        self.external_torque = external_torque
        self.force_law: ForceLaw = (
            force_law if force_law is not None else make_force_law(params, cfg.spring.force_poly)
        )
        self.probe: Probe | None = None
        self._dt = cfg.dt
        j = cfg.joint
        self._J = j.total_inertia
        self._b = j.damping
        self._G = j.gravity_moment
        self._thd = j.gravity_down_angle
        self._lim = j.theta_limit
        self._c1 = params.c1
        self._c2 = params.c2
        self._r = params.r
        self._res = cfg.sensor.resolution
        self._sd_p = cfg.sensor.pressure_noise_sd
        self._sd_f = cfg.sensor.force_noise_sd
        self._reg1 = RegulatorChannel(cfg.regulator, cfg.dt)
        self._reg2 = RegulatorChannel(cfg.regulator, cfg.dt)
        self._h1 = PrandtlIshlinskii(cfg.hysteresis)
        self._h2 = PrandtlIshlinskii(cfg.hysteresis)
        # stiffest spring: zero free elongation (pressure lengthens and softens the HEAs)
        k_lin = (params.k1 + params.k2) * params.r**2
        self._kmax = max(k_lin, self.force_law.equilibrium(0.0, 0.0)[1]) + self._G
        self._nsub_free = self._substeps_for(self._kmax, self._b)
        self._nsub = self._nsub_free
        self.reset()

    def _substeps_for(self, stiffness: float, damping: float) -> int:
        rate = _fastest_rate(stiffness, damping, self._J)
        n = max(1, math.ceil(rate * self._dt / SAFE_LAMBDA_H - 1e-12))
        if n > MAX_SUBSTEPS:
            raise InvalidInputError(
                "plant.dt",
                f"{self._dt} s is too coarse: the fastest mode ({rate:.4g} rad/s) needs "
                f"{n} RK4 sub-steps per step (at most {MAX_SUBSTEPS})",
            )
        return n

    @property
    def substeps(self) -> int:
        """RK4 sub-steps per dt now (more while a stiff probe is attached)."""
        return self._nsub

    # State ----------------------------------------------------------------
    def reset(self, theta: float | None = None, p1: float = 0.0, p2: float = 0.0) -> None:
        """At rest at t = 0 with regulators settled at ``p1``, ``p2`` [Pa] (clamped to hardware).

        ``theta`` [rad] None puts the arm at the static equilibrium of those pressures
        (including a constant part of ``external_torque`` evaluated at t = 0, and gravity).
        Hysteresis is relaxed at the reset pressures; the noise generator is re-seeded.
        """
        p1 = finite_scalar("p1", p1)
        p2 = finite_scalar("p2", p2)
        self._rng = random.Random(self.seed)
        self._reg1.reset(p1)
        self._reg2.reset(p2)
        self.t = 0.0
        self.steps = 0
        self.omega = 0.0
        self._h1.reset(self._reg1.p)
        self._h2.reset(self._reg2.p)
        self._update_spring()
        if theta is None:
            self.theta = self._static_angle()
        else:
            th = finite_scalar("theta", theta)
            if abs(th) > self._lim:
                raise InvalidInputError("theta", f"must be within +-{self._lim} rad, got {th}")
            self.theta = th

    def _static_angle(self) -> float:
        tau = float(self.external_torque(0.0)) if self.external_torque is not None else 0.0
        k = self._ke
        th = self._ths
        if k > 0.0:
            d = -tau / k  # both wires taut
            if d > self._dsl:  # wire 2 slack: -(K/2)(d + dsl) = tau
                d = -2.0 * tau / k - self._dsl
            elif d < -self._dsl:
                d = -2.0 * tau / k + self._dsl
            th += d
        if self._G:
            for _ in range(50):  # Newton on K (th - th*) + tau + G sin(th - th_d) = 0
                f = k * (th - self._ths) + tau + self._G * math.sin(th - self._thd)
                g = k + self._G * math.cos(th - self._thd)
                if g <= 0:
                    break
                d = f / g
                th -= d
                if abs(d) < 1e-14:
                    break
        return max(-self._lim, min(self._lim, th))

    def _update_spring(self) -> None:
        self._xp1 = self._c1 * self._h1(self._reg1.p)
        self._xp2 = self._c2 * self._h2(self._reg2.p)
        self._ths, self._k = self.force_law.equilibrium(self._xp1, self._xp2)
        # slack wires carry nothing: no anti-spring for K* <= 0
        self._ke = self._k if self._k > 0.0 else 0.0
        self._t0 = self.force_law.tension(self._ths, self._xp1, self._xp2)
        self._dsl = 2.0 * self._r * self._t0 / self._ke if self._ke > 0.0 else math.inf

    @property
    def p1(self) -> float:
        """Regulator 1 output pressure [Pa] (true)."""
        return self._reg1.p

    @property
    def p2(self) -> float:
        """Regulator 2 output pressure [Pa] (true)."""
        return self._reg2.p

    @property
    def theta_star(self) -> float:
        """Equilibrium angle th*(P) of the current pressures [rad]."""
        return self._ths

    @property
    def stiffness(self) -> float:
        """Joint stiffness K*(P) of the current pressures [N m/rad] (secant, eqs (3)-(4)).

        The model's value, <= 0 where the wires are slack; the spring uses
        :attr:`effective_stiffness`.
        """
        return self._k

    @property
    def effective_stiffness(self) -> float:
        """max(K*, 0) [N m/rad]: the restoring stiffness while both wires are taut."""
        return self._ke

    @property
    def slack(self) -> bool:
        """True when K* <= 0: both wires slack at the equilibrium, no restoring spring."""
        return self._k <= 0.0

    @property
    def dt(self) -> float:
        return self._dt

    def _spring(self, th: float) -> float:
        """r (T2 - T1) at angle ``th`` with slack wires carrying nothing [N m]."""
        d = th - self._ths
        dsl = self._dsl
        if d > dsl:
            return -0.5 * self._ke * (d + dsl)
        if d < -dsl:
            return -0.5 * self._ke * (d - dsl)
        return -self._ke * d

    def spring_torque(self) -> float:
        """r (T2 - T1) [N m], positive toward positive angles: -K* (th - th*) while both
        wires are taut, 0 when they are slack (K* <= 0)."""
        return self._spring(self.theta)

    def tensions(self) -> tuple[float, float]:
        """True wire tensions T1, T2 [N], each >= 0 (a slack wire carries nothing);
        r (T2 - T1) = :meth:`spring_torque`."""
        t0 = self._t0
        half = 0.5 * self._ke * (self.theta - self._ths) / self._r
        t1 = t0 + half
        t2 = t0 - half
        return (t1 if t1 > 0.0 else 0.0, t2 if t2 > 0.0 else 0.0)

    def energy(self) -> float:
        """Kinetic plus spring energy [J] (no gravity term): 1/2 J w^2 + 1/2 K (th - th*)^2
        while both wires are taut (K = max(K*, 0)), the integral of the torque past a slack
        point."""
        d = abs(self.theta - self._ths)
        k = self._ke
        dsl = self._dsl
        if d <= dsl:
            pot = 0.5 * k * d * d
        else:
            pot = 0.5 * k * dsl * dsl + 0.25 * k * ((d * d - dsl * dsl) + 2.0 * dsl * (d - dsl))
        return 0.5 * self._J * self.omega**2 + pot

    def set_probe(self, probe: Probe | None) -> None:
        """Attach (or with None remove) a position-controlled pusher."""
        if probe is not None and not isinstance(probe, Probe):
            raise InvalidInputError("probe", "expected a Probe or None")
        if probe is None:
            self._nsub = self._nsub_free
        else:
            self._nsub = max(
                self._nsub_free,
                self._substeps_for(self._kmax + probe.stiffness, self._b + probe.damping),
            )
        self.probe = probe

    def probe_torque(self, theta: float, omega: float, t: float) -> float:
        """Torque of the probe on the arm, paper's sign [N m] (0 without contact)."""
        pr = self.probe
        if pr is None:
            return 0.0
        s = (t - pr.t0) / pr.ramp_time
        if s <= 0.0:
            x, v = pr.start, 0.0
        elif s >= 1.0:
            x, v = pr.target, 0.0
        else:
            x = pr.start + (pr.target - pr.start) * s
            v = (pr.target - pr.start) / pr.ramp_time
        direction = 1.0 if pr.target >= pr.start else -1.0
        push = direction * (pr.stiffness * (x - theta) + pr.damping * (v - omega))
        if push <= 0.0:
            return 0.0
        return -direction * push

    # Stepping ---------------------------------------------------------------
    def _acc(self, th: float, om: float, t: float) -> float:
        tau = self._spring(th) - self._b * om
        if self.external_torque is not None:
            tau -= self.external_torque(t)
        if self.probe is not None:
            tau -= self.probe_torque(th, om, t)
        if self._G:
            tau -= self._G * math.sin(th - self._thd)
        return tau / self._J

    def step(self, p1_cmd: float, p2_cmd: float) -> None:
        """Advance one dt with the commands [Pa] held.

        Anything but a finite real number (NaN, inf, str, None, bool, complex, arrays)
        raises :class:`InvalidInputError` naming ``p1_cmd`` / ``p2_cmd``; nothing moves.
        """
        if not (
            type(p1_cmd) is float
            and type(p2_cmd) is float
            and math.isfinite(p1_cmd)
            and math.isfinite(p2_cmd)
        ):
            p1_cmd = _command("p1_cmd", p1_cmd)
            p2_cmd = _command("p2_cmd", p2_cmd)
        n = self._nsub
        h = self._dt / n
        t0 = self.t
        th = self.theta
        om = self.omega
        lim = self._lim
        general = self.external_torque is not None or self.probe is not None or bool(self._G)
        w2 = self._ke / self._J
        beta = self._b / self._J
        ths = self._ths
        dsl = self._dsl
        for i in range(n):
            t = t0 + i * h
            linear = not general
            if linear:
                # fast path while both wires stay taut: a = -w2 (th - th*) - beta om
                a1 = -w2 * (th - ths) - beta * om
                th2 = th + 0.5 * h * om
                om2 = om + 0.5 * h * a1
                a2 = -w2 * (th2 - ths) - beta * om2
                th3 = th + 0.5 * h * om2
                om3 = om + 0.5 * h * a2
                a3 = -w2 * (th3 - ths) - beta * om3
                th4 = th + h * om3
                om4 = om + h * a3
                a4 = -w2 * (th4 - ths) - beta * om4
                linear = (
                    abs(th - ths) <= dsl
                    and abs(th2 - ths) <= dsl
                    and abs(th3 - ths) <= dsl
                    and abs(th4 - ths) <= dsl
                )
            if not linear:
                acc = self._acc
                tm = t + 0.5 * h
                a1 = acc(th, om, t)
                th2 = th + 0.5 * h * om
                om2 = om + 0.5 * h * a1
                a2 = acc(th2, om2, tm)
                th3 = th + 0.5 * h * om2
                om3 = om + 0.5 * h * a2
                a3 = acc(th3, om3, tm)
                th4 = th + h * om3
                om4 = om + h * a3
                a4 = acc(th4, om4, t + h)
            th = th + h / 6.0 * (om + 2.0 * om2 + 2.0 * om3 + om4)
            om = om + h / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
            if th > lim:
                th = lim
                om = om if om < 0.0 else 0.0
            elif th < -lim:
                th = -lim
                om = om if om > 0.0 else 0.0
        self.theta = th
        self.omega = om
        p1_old = self._reg1.p
        p2_old = self._reg2.p
        self._reg1.step(p1_cmd)
        self._reg2.step(p2_cmd)
        if self._reg1.p != p1_old or self._reg2.p != p2_old or self._h1.enabled:
            self._update_spring()
        self.steps += 1
        self.t = self.steps * self._dt

    def advance(self, p1_cmd: float, p2_cmd: float, duration: float) -> None:
        """``round(duration / dt)`` steps with the commands [Pa] held."""
        duration = finite_scalar("duration", duration)
        if duration < 0.0:
            raise InvalidInputError("duration", f"must be >= 0, got {duration}")
        p1_cmd = _command("p1_cmd", p1_cmd)
        p2_cmd = _command("p2_cmd", p2_cmd)
        for _ in range(int(round(duration / self._dt))):
            self.step(p1_cmd, p2_cmd)

    # Sensors ----------------------------------------------------------------
    def read(self) -> JointState:
        """The sensor view now: quantised encoder angle, noisy pressures and load-cell tensions."""
        res = self._res
        lim = self._lim
        angle = round(self.theta / res) * res
        # the quantised count can round past the stop; the encoder cannot read beyond it
        angle = lim if angle > lim else (-lim if angle < -lim else angle)
        g = self._rng.gauss
        p1 = self._reg1.p + (g(0.0, self._sd_p) if self._sd_p else 0.0)
        p2 = self._reg2.p + (g(0.0, self._sd_p) if self._sd_p else 0.0)
        t1, t2 = self.tensions()
        if self._sd_f:
            t1 += g(0.0, self._sd_f)
            t2 += g(0.0, self._sd_f)
        return JointState(t=self.t, angle=angle, p1=p1, p2=p2, f1=t1, f2=t2, seq=self.steps)
