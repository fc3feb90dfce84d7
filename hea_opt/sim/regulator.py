"""One regulator channel: clamp, dead time, dead-band, pressure-dependent lag, rate limits.

Discrete at the plant step dt. A command given at step k becomes the valve's target
at step k + n_d, n_d = round(dead_time / dt).

Dead-band (a setpoint band, as in a proportional regulator's sensitivity): the valve
keeps an *accepted* setpoint s. A delayed command u replaces it only when
|u - s| > deadband; a change of at most the dead-band from the last accepted setpoint
is ignored. The output p then follows s: each step it moves by the exact first-order
increment (s - p)(1 - exp(-dt / tau(p))), tau(p) = tau + tau_per_pa p, clipped to
[-exhaust_rate dt, fill_rate dt]. So a step larger than the dead-band is followed all
the way (no offset), a slow ramp is followed in stairs of about one dead-band, and the
steady-state error is at most one dead-band (only after command changes smaller than it).
For a step command P from 0 (no rate limit, constant tau, P > deadband):
p(Td + m dt) = P (1 - exp(-m dt / tau)) exactly.
"""

from __future__ import annotations

import math

from hea_opt.sim.config import RegulatorConfig


class RegulatorChannel:
    """State and update of one channel (plain floats, a ring buffer for the dead time)."""

    __slots__ = (
        "p",
        "setpoint",
        "_buf",
        "_idx",
        "_n",
        "_dt",
        "_tau0",
        "_taup",
        "_db",
        "_up",
        "_down",
        "_pmax",
        "_alpha0",
    )

    def __init__(self, cfg: RegulatorConfig, dt: float) -> None:
        self._n = int(round(cfg.dead_time / dt))
        self._dt = dt
        self._tau0 = cfg.tau
        self._taup = cfg.tau_per_pa
        self._db = cfg.deadband
        self._up = cfg.fill_rate * dt
        self._down = cfg.exhaust_rate * dt
        self._pmax = cfg.p_hw_max
        self._alpha0 = 1.0 - math.exp(-dt / cfg.tau)
        self._buf = [0.0] * max(self._n, 1)
        self._idx = 0
        self.p = 0.0
        self.setpoint = 0.0

    @property
    def delay_steps(self) -> int:
        """Dead time in whole steps."""
        return self._n

    def clamp(self, cmd: float) -> float:
        """Command clamped to the hardware range [0, p_hw_max] [Pa]."""
        return 0.0 if cmd < 0.0 else (self._pmax if cmd > self._pmax else cmd)

    def reset(self, p: float) -> None:
        """Settled at ``p`` [Pa]: output and every queued command equal to it (clamped)."""
        p = self.clamp(p)
        self.p = p
        self.setpoint = p
        self._buf = [p] * max(self._n, 1)
        self._idx = 0

    def step(self, cmd: float) -> float:
        """Advance one dt with command ``cmd`` [Pa]; returns the new output pressure [Pa]."""
        cmd = 0.0 if cmd < 0.0 else (self._pmax if cmd > self._pmax else cmd)
        if self._n:
            i = self._idx
            target = self._buf[i]
            self._buf[i] = cmd
            i += 1
            self._idx = 0 if i == self._n else i
        else:
            target = cmd
        sp = self.setpoint
        d = target - sp
        if d > self._db or -d > self._db:
            sp = target
            self.setpoint = sp
        p = self.p
        e = sp - p
        if e != 0.0:
            if self._taup:
                alpha = 1.0 - math.exp(
                    -self._dt / (self._tau0 + self._taup * (p if p > 0.0 else 0.0))
                )
            else:
                alpha = self._alpha0
            dp = e * alpha
            if dp > self._up:
                dp = self._up
            elif dp < -self._down:
                dp = -self._down
            p += dp
            self.p = p
        return p
