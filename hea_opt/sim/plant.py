"""The simulated joint: arm dynamics, two regulator channels, hysteresis, sensors.

Dynamics (paper's sign of the load torque, see ``docs/simulator.md``)::

    J th'' = -K*(P) (th - th*(P)) - b th' - tau_ext(t) - tau_probe(th, th', t) - G sin(th - th_down)

with (th*, K*) from the force law's forward map of the effective free elongations
xP_i = c_i H(p_i) (H: hysteresis, identity by default; p_i: regulator outputs).
A constant tau_ext therefore deflects the arm statically by -tau_ext / K*
(positive tau pushes toward negative angles, as in eq (2)).

Integration: classical RK4 of (th, th') over each step with the pressures held
(zero-order hold: the regulators are discrete at dt); tau_ext is sampled at
t, t + dt/2, t + dt. Fourth order in dt for smooth inputs.

Load cells: the spring torque is r (T2 - T1), split symmetrically about the
common tension T0 at the equilibrium: T1 = T0 + K* (th - th*) / (2 r),
T2 = T0 - K* (th - th*) / (2 r), each >= 0 (a slack wire reads 0). So eq (7),
F' r / theta with F' = change of T1 - T2, gives K* on a push.
"""

from __future__ import annotations

import math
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


@dataclass(frozen=True)
class Probe:
    """A position-controlled pusher touching the arm on one side (a one-sided spring-damper).

    Its position ramps linearly from ``start`` to ``target`` [rad] over ``ramp_time`` [s]
    beginning at ``t0`` [s]. ``target > start`` pushes toward positive angles. The contact
    force is k_c (x_p - th) + b_c (v_p - th') in the pushing direction, never pulling.
    Defaults: k_c = 20 N m/rad (the arm stops within 1.5 % of the probe at K <= 0.3),
    b_c = 0.03 N m s/rad (damping ratio about 0.7 with the default inertia); the
    contact mode (about 150 Hz) is well inside RK4's stability limit at 1 ms.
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

    The plant starts with :meth:`reset` at zero pressures.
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
        self.reset()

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
        th = self._ths - tau / self._k if self._k > 0 else self._ths
        if self._G:
            for _ in range(50):  # Newton on K (th - th*) + tau + G sin(th - th_d) = 0
                f = self._k * (th - self._ths) + tau + self._G * math.sin(th - self._thd)
                g = self._k + self._G * math.cos(th - self._thd)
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
        """Joint stiffness K*(P) of the current pressures [N m/rad] (secant, eqs (3)-(4))."""
        return self._k

    @property
    def dt(self) -> float:
        return self._dt

    def spring_torque(self) -> float:
        """-K* (th - th*) [N m], positive toward positive angles."""
        return -self._k * (self.theta - self._ths)

    def tensions(self) -> tuple[float, float]:
        """True wire tensions T1, T2 [N] (>= 0); T1 - T2 = K* (th - th*) / r."""
        t0 = self.force_law.tension(self._ths, self._xp1, self._xp2)
        half = 0.5 * self._k * (self.theta - self._ths) / self._r
        t1 = t0 + half
        t2 = t0 - half
        return (t1 if t1 > 0.0 else 0.0, t2 if t2 > 0.0 else 0.0)

    def energy(self) -> float:
        """Kinetic plus spring energy 1/2 J w^2 + 1/2 K* (th - th*)^2 [J] (no gravity term)."""
        d = self.theta - self._ths
        return 0.5 * self._J * self.omega**2 + 0.5 * self._k * d * d

    def set_probe(self, probe: Probe | None) -> None:
        """Attach (or with None remove) a position-controlled pusher."""
        if probe is not None and not isinstance(probe, Probe):
            raise InvalidInputError("probe", "expected a Probe or None")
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
        tau = -self._k * (th - self._ths) - self._b * om
        if self.external_torque is not None:
            tau -= self.external_torque(t)
        if self.probe is not None:
            tau -= self.probe_torque(th, om, t)
        if self._G:
            tau -= self._G * math.sin(th - self._thd)
        return tau / self._J

    def step(self, p1_cmd: float, p2_cmd: float) -> None:
        """Advance one dt with the commands [Pa] held (non-finite commands refused)."""
        if not (math.isfinite(p1_cmd) and math.isfinite(p2_cmd)):
            bad = "p1_cmd" if not math.isfinite(p1_cmd) else "p2_cmd"
            raise InvalidInputError(bad, "must be finite")
        dt = self._dt
        t = self.t
        th = self.theta
        om = self.omega
        if self.external_torque is None and self.probe is None and not self._G:
            # linear fast path: a = -w2 (th - th*) - beta om
            w2 = self._k / self._J
            beta = self._b / self._J
            ths = self._ths
            a1 = -w2 * (th - ths) - beta * om
            th2 = th + 0.5 * dt * om
            om2 = om + 0.5 * dt * a1
            a2 = -w2 * (th2 - ths) - beta * om2
            th3 = th + 0.5 * dt * om2
            om3 = om + 0.5 * dt * a2
            a3 = -w2 * (th3 - ths) - beta * om3
            th4 = th + dt * om3
            om4 = om + dt * a3
            a4 = -w2 * (th4 - ths) - beta * om4
        else:
            acc = self._acc
            h = t + 0.5 * dt
            a1 = acc(th, om, t)
            th2 = th + 0.5 * dt * om
            om2 = om + 0.5 * dt * a1
            a2 = acc(th2, om2, h)
            th3 = th + 0.5 * dt * om2
            om3 = om + 0.5 * dt * a2
            a3 = acc(th3, om3, h)
            th4 = th + dt * om3
            om4 = om + dt * a3
            a4 = acc(th4, om4, t + dt)
        th = th + dt / 6.0 * (om + 2.0 * om2 + 2.0 * om3 + om4)
        om = om + dt / 6.0 * (a1 + 2.0 * a2 + 2.0 * a3 + a4)
        lim = self._lim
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
        self.t = self.steps * dt

    def advance(self, p1_cmd: float, p2_cmd: float, duration: float) -> None:
        """``round(duration / dt)`` steps with the commands [Pa] held."""
        duration = finite_scalar("duration", duration)
        if duration < 0.0:
            raise InvalidInputError("duration", f"must be >= 0, got {duration}")
        p1_cmd = finite_scalar("p1_cmd", p1_cmd)
        p2_cmd = finite_scalar("p2_cmd", p2_cmd)
        for _ in range(int(round(duration / self._dt))):
            self.step(p1_cmd, p2_cmd)

    # Sensors ----------------------------------------------------------------
    def read(self) -> JointState:
        """The sensor view now: quantised encoder angle, noisy pressures and load-cell tensions."""
        res = self._res
        angle = round(self.theta / res) * res
        g = self._rng.gauss
        p1 = self._reg1.p + (g(0.0, self._sd_p) if self._sd_p else 0.0)
        p2 = self._reg2.p + (g(0.0, self._sd_p) if self._sd_p else 0.0)
        t1, t2 = self.tensions()
        if self._sd_f:
            t1 += g(0.0, self._sd_f)
            t2 += g(0.0, self._sd_f)
        return JointState(t=self.t, angle=angle, p1=p1, p2=p2, f1=t1, f2=t2, seq=self.steps)
