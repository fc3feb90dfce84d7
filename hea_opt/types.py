"""Value types shared across layers (simulator, controllers, drivers). SI units."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class JointState:
    """What a rig (or the simulated joint) measures at one instant.

    Attributes
    ----------
    t
        Time stamp of the measurement [s] (rig or simulation clock).
    angle
        Joint angle from the encoder [rad], positive toward actuator 2.
    p1, p2
        Measured pressures [Pa].
    f1, f2
        Wire tensions from the load cells [N] (NaN when not measured).
    flags, fault
        Protocol flags and fault code (PROTOCOL.md); 0 for the simulator.
    seq
        Sequence number of the state (state_seq on the wire; step count in simulation).
    """

    t: float
    angle: float
    p1: float
    p2: float
    f1: float = math.nan
    f2: float = math.nan
    flags: int = 0
    fault: int = 0
    seq: int = 0


@dataclass(frozen=True)
class PressureCommand:
    """Pressures to apply [Pa]."""

    p1: float
    p2: float
