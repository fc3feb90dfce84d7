"""The driver interface: a ros2_control-like lifecycle around one safety layer.

Lifecycle (SI units at the API, pressures in Pa)::

    UNCONFIGURED --configure()--> INACTIVE --activate()--> ACTIVE
    ACTIVE --deactivate() / safe_stop()--> INACTIVE --close()--> CLOSED
    any --fault (timeout, rig fault, e-stop)--> FAULT --reset()--> INACTIVE

* ``configure()`` opens the transport and sends nothing.
* ``activate()`` reads the rig and arms it; its first run command equals the
  measured pressures (no jump), and later commands are slew-limited from there.
* ``read()`` exchanges one keep-alive with the rig (the current command again, or
  ``hold`` when not armed) and returns the fresh :class:`~hea_opt.types.JointState`.
* ``write(cmd)`` filters (finite, clamp, slew), then sends a run command.
* The host watchdog: a reply missing for longer than ``safety.timeout`` puts the rig
  in the configured safe state *exactly once* and latches a :class:`RigTimeout`;
  every later call raises the latched fault until ``reset()``.
* Leaving ``with driver:`` by any path leaves the rig in its safe state and closes it.

Backends implement four hooks: ``_open``, ``_close``, ``_transmit`` (send one
command; its last step is :func:`hea_opt.rig.safety.check_outgoing`) and ``_fetch``
(send a command and wait for the state that answers it).
"""

from __future__ import annotations

import logging
import math
from abc import ABC, abstractmethod
from collections import deque
from enum import StrEnum
from types import TracebackType
from typing import NoReturn

from hea_opt.errors import HeaOptError, RigFault, RigTimeout
from hea_opt.rig.clock import Clock
from hea_opt.rig.protocol import FaultCode, Flags, Mode
from hea_opt.rig.safety import CommandFilter, SafeState, SafetyConfig
from hea_opt.types import JointState, PressureCommand

log = logging.getLogger(__name__)


class DriverState(StrEnum):
    UNCONFIGURED = "unconfigured"
    INACTIVE = "inactive"
    ACTIVE = "active"
    FAULT = "fault"
    CLOSED = "closed"


class DriverStateError(HeaOptError, RuntimeError):
    """A lifecycle call in the wrong state (e.g. ``write()`` before ``activate()``)."""


class Driver(ABC):
    """Base class of every backend: lifecycle, safety filter, watchdog and safe states.

    Parameters
    ----------
    safety
        Limits, host timeout and the safe-state policy.
    clock
        Time source of the watchdog and of the ramp-down.
    """

    #: a short name for messages
    kind = "driver"

    def __init__(self, safety: SafetyConfig, clock: Clock) -> None:
        self.safety = safety
        self.clock = clock
        self.state = DriverState.UNCONFIGURED
        self.last_state: JointState | None = None
        self.recent_states: deque[JointState] = deque(maxlen=50)
        #: safe-state actions taken because of a fault (timeout, rig or sensor fault)
        self.fault_safe_states = 0
        self._filter = CommandFilter(safety)
        self._applied: tuple[float, float] | None = None
        self._ramping = False
        self._latched: RigFault | None = None
        #: before the first activate(), a rig watchdog latch is the one the previous session
        #: left when it stopped talking: read() reports it, activate() clears it.
        #: Other faults, and any latch after arming, raise and need reset().
        self.clear_stale_watchdog = True
        #: True when activate() found such a latch and reset it (reported in a run's summary)
        self.stale_latch_cleared = False
        self._armed = False
        #: the driver clock's time [s] at which the safety filter took the last command
        self.last_write_time = math.nan

    # -- hooks ----------------------------------------------------------------
    @abstractmethod
    def _open(self) -> None:
        """Open the transport; no actuation."""

    @abstractmethod
    def _close(self) -> None:
        """Release the transport (idempotent)."""

    @abstractmethod
    def _transmit(self, mode: Mode, p1: float, p2: float, watchdog_ms: int | None = None) -> None:
        """Send one command [Pa]; must call ``check_outgoing`` as its last check."""

    @abstractmethod
    def _fetch(self, mode: Mode, p1: float, p2: float, timeout: float) -> JointState | None:
        """Send one command and return the state answering it, or None after ``timeout`` [s]."""

    # -- lifecycle ------------------------------------------------------------
    def configure(self) -> None:
        """Open the transport. Sends nothing."""
        if self.state is DriverState.INACTIVE:
            return
        self._require(DriverState.UNCONFIGURED)
        self._open()
        self.state = DriverState.INACTIVE

    def activate(self) -> JointState:
        """Arm: read the rig, then command exactly the measured pressures. Returns that state.

        A latched rig watchdog found before this session ever armed (the latch every
        session leaves when it stops talking) is reset first, unless
        ``clear_stale_watchdog`` is False; any other latched fault raises.
        """
        self._require(DriverState.INACTIVE)
        st = self.read()
        if st.flags & Flags.FAULT_LATCHED:  # only a previous session's watchdog gets here
            log.info("clearing the watchdog latch left on the rig by a previous session")
            st = self.reset()
            self.stale_latch_cleared = True
        c = self.safety
        p1 = min(max(st.p1, c.p_min), c.p_max)
        p2 = min(max(st.p2, c.p_min), c.p_max)
        self._filter.reset(p1, p2, self.clock.now())
        self._send(Mode.RUN, p1, p2)
        self._applied = (p1, p2)
        self.state = DriverState.ACTIVE
        self._armed = True
        return st

    def read(self) -> JointState:
        """Exchange one keep-alive with the rig and return the state [SI]."""
        self._require(DriverState.ACTIVE, DriverState.INACTIVE)
        mode, p1, p2 = self._keepalive()
        try:
            st = self._fetch(mode, p1, p2, self.safety.timeout)
        except OSError as exc:
            self._trip(RigFault(f"{self.kind}: transport error: {exc}", self._states()))
        if st is None:
            self._trip(
                RigTimeout(
                    f"{self.kind}: no valid state within the host timeout of "
                    f"{self.safety.timeout * 1e3:g} ms",
                    self._states(),
                )
            )
        return self._accept(st)

    def write(self, cmd: PressureCommand) -> tuple[float, float]:
        """Filter and send a pressure command [Pa]; returns what was sent [Pa]."""
        self._require(DriverState.ACTIVE)
        now = self.clock.now()
        p1, p2 = self._filter.apply(cmd, now)
        self.last_write_time = now
        self._send(Mode.RUN, p1, p2)
        self._applied = (p1, p2)
        return p1, p2

    def safe_stop(self, policy: SafeState | str | None = None) -> None:
        """Put the rig in a safe state by ``policy`` (default: the configured one); disarm.

        A no-op when latched in a fault (the safe state was taken then) or not configured.
        """
        if self.state not in (DriverState.ACTIVE, DriverState.INACTIVE):
            return
        chosen = self.safety.safe_state if policy is None else SafeState.parse(policy)
        c = self.safety
        try:
            if chosen is SafeState.RAMP:
                self._ramp_down()
                self._send(Mode.HOLD, *self._fields())
            elif chosen is SafeState.VENT:
                self._send(Mode.VENT, c.p_min, c.p_min)
                self._applied = (c.p_min, c.p_min)
            else:
                self._send(Mode.HOLD, *self._fields())
        finally:
            self._ramping = False
            if self.state is DriverState.ACTIVE:
                self.state = DriverState.INACTIVE

    def estop(self) -> None:
        """Vent both actuators now and latch an e-stop fault until ``reset()``."""
        if self.state in (DriverState.UNCONFIGURED, DriverState.CLOSED):
            return
        try:
            self._transmit(Mode.VENT, self.safety.p_min, self.safety.p_min)
        except (OSError, HeaOptError) as exc:
            log.warning("e-stop command failed: %s", exc)
        self._applied = (self.safety.p_min, self.safety.p_min)
        self._latched = RigFault(f"{self.kind}: e-stop", self._states(), code=FaultCode.ESTOP)
        self.state = DriverState.FAULT

    def reset(self) -> JointState:
        """Clear a latched fault (host and rig side) and return to INACTIVE."""
        if self.state in (DriverState.UNCONFIGURED, DriverState.CLOSED):
            raise DriverStateError(f"reset() needs a configured driver (state {self.state.value})")
        self._latched = None
        self._ramping = False
        self.state = DriverState.INACTIVE
        p1, p2 = self._fields()
        st = self._fetch(Mode.RESET, p1, p2, self.safety.timeout)
        if st is None:
            self._trip(
                RigTimeout(
                    f"{self.kind}: no reply to reset within the host timeout of "
                    f"{self.safety.timeout * 1e3:g} ms",
                    self._states(),
                )
            )
        return self._accept(st)

    def deactivate(self) -> None:
        """Safe stop (configured policy) and disarm; the transport stays open."""
        if self.state is DriverState.ACTIVE:
            self.safe_stop()

    def close(self) -> None:
        """Safe stop if armed, then release the transport. Idempotent."""
        if self.state is DriverState.CLOSED:
            return
        try:
            if self.state is DriverState.ACTIVE:
                self.safe_stop()
        finally:
            if self.state is not DriverState.UNCONFIGURED:
                self._close()
            self.state = DriverState.CLOSED

    @property
    def fault(self) -> RigFault | None:
        """The latched fault, if any."""
        return self._latched

    def __enter__(self) -> Driver:
        if self.state is DriverState.UNCONFIGURED:
            self.configure()
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        try:
            self.ensure_safe()
        except BaseException as second:
            if exc is None:
                raise
            log.error("safe stop on exit failed: %s", second)
        finally:
            if self.state is not DriverState.CLOSED:
                self._close()
                self.state = DriverState.CLOSED

    def ensure_safe(self) -> None:
        """Leave the rig in its safe state from wherever we are (used on every way out).

        A normal safe stop if possible; if that fails, the one-shot fault safe state.
        """
        if self.state is DriverState.ACTIVE or (
            self.state is DriverState.INACTIVE and self._ramping
        ):
            try:
                self.safe_stop()
            except RigFault:
                raise
            except BaseException:
                self._fault_safe_state()
                raise

    # -- internals ------------------------------------------------------------
    def _require(self, *states: DriverState) -> None:
        if self.state is DriverState.FAULT and self._latched is not None:
            raise self._latched
        if self.state not in states:
            want = " or ".join(s.value for s in states)
            raise DriverStateError(f"{self.kind}: needs state {want}, is {self.state.value}")

    def _states(self) -> list[JointState]:
        return list(self.recent_states)

    def _fields(self) -> tuple[float, float]:
        """Pressure fields for commands whose pressures the rig ignores (always in range)."""
        c = self.safety
        if self._applied is None:
            return c.p_min, c.p_min
        a, b = self._applied
        return min(max(a, c.p_min), c.p_max), min(max(b, c.p_min), c.p_max)

    def _keepalive(self) -> tuple[Mode, float, float]:
        p1, p2 = self._fields()
        if self.state is DriverState.ACTIVE or self._ramping:
            return Mode.RUN, p1, p2
        return Mode.HOLD, p1, p2

    def _send(self, mode: Mode, p1: float, p2: float) -> None:
        try:
            self._transmit(mode, p1, p2)
        except OSError as exc:
            self._trip(RigFault(f"{self.kind}: transport write failed: {exc}", self._states()))

    def _accept(self, st: JointState) -> JointState:
        if not (math.isfinite(st.angle) and math.isfinite(st.p1) and math.isfinite(st.p2)):
            self._trip(
                RigFault(f"{self.kind}: sensor fault: non-finite state", self._states(), code=4)
            )
        self.last_state = st
        self.recent_states.append(st)
        if st.flags & Flags.FAULT_LATCHED:
            if (
                st.fault == FaultCode.WATCHDOG
                and self.clear_stale_watchdog
                and not self._armed
                and self.state is DriverState.INACTIVE
            ):
                # Not caused by this session (it never armed): the latch a previous session
                # left when it went quiet. Reported in the state; activate() clears it.
                return st
            try:
                name = FaultCode(st.fault).name.lower().replace("_", "-")
            except ValueError:
                name = f"code {st.fault}"
            # The rig took its own safe state when it latched: nothing to send.
            self._latch(
                RigFault(
                    f"{self.kind}: rig reports a latched fault: {name}",
                    self._states(),
                    code=st.fault,
                )
            )
        if st.flags & Flags.SENSOR_FAULT:
            self._trip(RigFault(f"{self.kind}: rig reports a sensor fault", self._states(), code=4))
        return st

    def _latch(self, exc: RigFault) -> NoReturn:
        self._latched = exc
        self._ramping = False
        self.state = DriverState.FAULT
        raise exc

    def _trip(self, exc: RigFault) -> NoReturn:
        """Fault: the safe state exactly once (only if not latched yet), latch, raise."""
        if self._latched is None:
            self._fault_safe_state()
        self._latch(exc)

    def _fault_safe_state(self) -> None:
        """One best-effort command putting the rig in the policy's safe state.

        With ``ramp`` the link may be gone, so the rig is asked to hold with a 5 ms
        watchdog: its own watchdog then trips into the ramp named in the command.
        """
        self.fault_safe_states += 1
        c = self.safety
        p1, p2 = self._fields()
        try:
            if c.safe_state is SafeState.VENT:
                self._transmit(Mode.VENT, c.p_min, c.p_min)
            elif c.safe_state is SafeState.HOLD:
                self._transmit(Mode.HOLD, p1, p2)
            else:
                self._transmit(Mode.HOLD, p1, p2, watchdog_ms=5)
        except (OSError, HeaOptError) as exc:
            log.warning("fault safe-state command failed: %s", exc)

    def _ramp_down(self) -> None:
        c = self.safety
        if self._applied is None:
            st = self.last_state
            start = (c.p_min, c.p_min) if st is None else (st.p1, st.p2)
            self._applied = (
                min(max(start[0], c.p_min), c.p_max),
                min(max(start[1], c.p_min), c.p_max),
            )
        self._ramping = True
        step = c.ramp_rate * c.ramp_step
        t = self.clock.now()
        a, b = self._applied
        while a > c.p_min or b > c.p_min:
            t += c.ramp_step
            self.clock.sleep_until(t)
            a, b = max(a - step, c.p_min), max(b - step, c.p_min)
            self._applied = (a, b)
            self.read()  # sends the ramp point as the keep-alive, checks the watchdog
        self._ramping = False
