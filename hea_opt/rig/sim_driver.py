"""SimDriver: the simulated joint (:class:`hea_opt.sim.Plant`) behind the driver interface.

The plant is advanced to the driver's clock at every exchange, with the command in
force, in steps of the plant's ``dt``. With the default :class:`FakeClock` the
control loop runs on simulated time, as fast as it computes; with a
:class:`MonotonicClock` the same driver runs in real time. The timing is the rig's:
``read()`` returns the state now, ``write()`` applies from now on.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from hea_opt.model.params import JointParams
from hea_opt.rig.clock import Clock, FakeClock
from hea_opt.rig.driver import Driver
from hea_opt.rig.protocol import Mode
from hea_opt.rig.safety import SafetyConfig, check_outgoing
from hea_opt.types import JointState


class SimDriver(Driver):
    """The simulated joint as a driver.

    Parameters
    ----------
    params
        The plant's joint parameters (may differ from the controller's model).
    plant_config
        :class:`hea_opt.sim.PlantConfig` (default: its defaults).
    seed
        Seed of the plant's sensor noise.
    external_torque
        Passed to the plant (a load, paper's sign).
    clock
        Default: a :class:`FakeClock` (simulated time).
    safety
        Default: :meth:`SafetyConfig.from_params` of ``params``.
    plant
        An already built plant (anything with the Plant API); overrides the above.
    initial_pressures
        Pressures [Pa] the joint has settled at when the driver is configured (an
        operator pre-pressurising the rig before a run). Default: 0 kPa, at rest.
    """

    kind = "sim"

    def __init__(
        self,
        params: JointParams,
        *,
        plant_config: Any = None,
        seed: int = 0,
        external_torque: Callable[[float], float] | None = None,
        clock: Clock | None = None,
        safety: SafetyConfig | None = None,
        plant: Any = None,
        initial_pressures: tuple[float, float] | None = None,
    ) -> None:
        super().__init__(safety or SafetyConfig.from_params(params), clock or FakeClock())
        self.params = params
        self.plant_config = plant_config
        self.seed = seed
        self.external_torque = external_torque
        self.plant = plant
        if initial_pressures is None:
            self._p0 = (0.0, 0.0)
        else:
            self._p0 = check_outgoing(
                float(initial_pressures[0]),
                float(initial_pressures[1]),
                self.safety.p_min,
                self.safety.p_max,
            )
        self._cmd = (0.0, 0.0)
        self._self_ramp = False
        self._t0 = 0.0
        self._n = 0
        self.commands: int = 0

    @property
    def command(self) -> tuple[float, float]:
        """The pressures the plant's regulators are being commanded now [Pa]."""
        return self._cmd

    def _open(self) -> None:
        if self.plant is None:
            from hea_opt.sim import Plant, PlantConfig

            cfg = self.plant_config if self.plant_config is not None else PlantConfig()
            self.plant = Plant(
                self.params, config=cfg, seed=self.seed, external_torque=self.external_torque
            )
        self.plant.reset(theta=None, p1=self._p0[0], p2=self._p0[1])
        self._cmd = self._p0  # like the rig: what it applied before the first command
        self._t0 = self.clock.now() - float(self.plant.t)

    def _close(self) -> None:
        pass

    def _dt(self) -> float:
        return float(self.plant.dt)

    def _advance(self) -> None:
        """Step the plant up to the clock's time with the command in force."""
        dt = self._dt()
        target = self.clock.now() - self._t0
        n = int(math.floor((target - float(self.plant.t)) / dt + 1e-6))
        ramp = self.safety.ramp_rate * dt
        for _ in range(max(n, 0)):
            if self._self_ramp:
                self._cmd = (max(self._cmd[0] - ramp, 0.0), max(self._cmd[1] - ramp, 0.0))
            self.plant.step(*self._cmd)

    def _apply(self, mode: Mode, p1: float, p2: float, watchdog_ms: int | None) -> None:
        self.commands += 1
        if mode is Mode.RUN:
            self._cmd = (p1, p2)
            self._self_ramp = False
        elif mode is Mode.VENT:
            self._cmd = (0.0, 0.0)
            self._self_ramp = False
        elif mode is Mode.RESET:
            self._self_ramp = False
        elif watchdog_ms is not None and watchdog_ms <= 5:
            # The rig's watchdog would trip right after this hold and ramp down.
            self._self_ramp = True

    def _transmit(self, mode: Mode, p1: float, p2: float, watchdog_ms: int | None = None) -> None:
        self._advance()
        p1, p2 = check_outgoing(p1, p2, self.safety.p_min, self.safety.p_max)
        self._apply(mode, p1, p2, watchdog_ms)

    def _fetch(self, mode: Mode, p1: float, p2: float, timeout: float) -> JointState | None:
        self._transmit(mode, p1, p2)
        st: JointState = self.plant.read()
        self._n += 1
        return st
