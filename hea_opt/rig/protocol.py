"""The host-rig wire protocol, version 1 (``/work/shared/PROTOCOL.md``), as pure functions.

Fixed-size little-endian datagrams: a 48-byte command (host to rig) and an 80-byte
state (rig to host), each ending in the zlib CRC-32 of the bytes before it. Wire
units are kPa and rad; the drivers convert to SI (Pa) at their edge.
"""

from __future__ import annotations

import math
import struct
import zlib
from dataclasses import dataclass
from enum import IntEnum, IntFlag

from hea_opt.errors import HeaOptError

VERSION = 1
CMD_MAGIC = b"HEAC"
STATE_MAGIC = b"HEAS"
#: magic, version, mode, seq, watchdog_ms, t_host, p1_cmd, p2_cmd, safe_state (then crc)
CMD_BODY = struct.Struct("<4sHHIIdddI")
#: magic, version, flags, seq_echo, state_seq, t_rig, angle, p1, p2, f1, f2, p_max, fault
STATE_BODY = struct.Struct("<4sHHIIdddddddI")
CRC = struct.Struct("<I")
CMD_SIZE = CMD_BODY.size + CRC.size  # 48
STATE_SIZE = STATE_BODY.size + CRC.size  # 80
WATCHDOG_MS_MIN = 5
WATCHDOG_MS_MAX = 1000
SEQ_MOD = 1 << 32


class Mode(IntEnum):
    """Command mode."""

    VENT = 0
    RUN = 1
    HOLD = 2
    RESET = 3


class WireSafeState(IntEnum):
    """What the rig does when its watchdog trips."""

    VENT = 0
    HOLD = 1
    RAMP = 2


class Flags(IntFlag):
    """State flags."""

    RUNNING = 1
    FAULT_LATCHED = 2
    WATCHDOG = 4
    CLIPPED = 8
    SENSOR_FAULT = 16


class FaultCode(IntEnum):
    """The state's fault field."""

    NONE = 0
    WATCHDOG = 1
    BAD_DATAGRAM = 2
    OVER_PRESSURE = 3
    SENSOR = 4
    ESTOP = 5


class DatagramError(HeaOptError):
    """A datagram that is not valid; ``reason`` is one of size, magic, version, crc,
    pressure, watchdog_ms, mode, safe_state."""

    def __init__(self, reason: str, message: str) -> None:
        self.reason = reason
        super().__init__(f"{reason}: {message}")


@dataclass(frozen=True)
class Command:
    """A command datagram's fields (wire units)."""

    mode: int
    seq: int
    watchdog_ms: int
    t_host: float
    p1_kpa: float
    p2_kpa: float
    safe_state: int


@dataclass(frozen=True)
class State:
    """A state datagram's fields (wire units)."""

    flags: int
    seq_echo: int
    state_seq: int
    t_rig: float
    angle: float
    p1_kpa: float
    p2_kpa: float
    f1: float
    f2: float
    p_max_kpa: float
    fault: int


def crc32(data: bytes) -> int:
    """CRC-32 as zlib (IEEE 802.3) computes it."""
    return zlib.crc32(data) & 0xFFFFFFFF


def pack_command(cmd: Command) -> bytes:
    """The 48-byte datagram. Pure packing: the range checks live in the drivers' last
    function before the socket (:func:`hea_opt.rig.safety.check_outgoing`)."""
    body = CMD_BODY.pack(
        CMD_MAGIC,
        VERSION,
        int(cmd.mode),
        int(cmd.seq) % SEQ_MOD,
        int(cmd.watchdog_ms),
        float(cmd.t_host),
        float(cmd.p1_kpa),
        float(cmd.p2_kpa),
        int(cmd.safe_state),
    )
    return body + CRC.pack(crc32(body))


def _check_frame(data: bytes, size: int, magic: bytes) -> None:
    if len(data) != size:
        raise DatagramError("size", f"expected {size} bytes, got {len(data)}")
    if data[:4] != magic:
        raise DatagramError("magic", f"expected {magic!r}, got {bytes(data[:4])!r}")
    (version,) = struct.unpack_from("<H", data, 4)
    if version != VERSION:
        raise DatagramError("version", f"expected {VERSION}, got {version}")
    (crc,) = CRC.unpack_from(data, size - 4)
    if crc != crc32(bytes(data[: size - 4])):
        raise DatagramError("crc", "checksum mismatch")


def unpack_command(data: bytes) -> Command:
    """Parse and validate a command datagram (the rig side's rules); raises DatagramError."""
    _check_frame(data, CMD_SIZE, CMD_MAGIC)
    _, _, mode, seq, wd, t_host, p1, p2, safe = CMD_BODY.unpack_from(data, 0)
    if mode not in {m.value for m in Mode}:
        raise DatagramError("mode", f"unknown mode {mode}")
    if not (math.isfinite(p1) and math.isfinite(p2)):
        raise DatagramError("pressure", f"non-finite pressure ({p1}, {p2})")
    if not WATCHDOG_MS_MIN <= wd <= WATCHDOG_MS_MAX:
        raise DatagramError("watchdog_ms", f"must be in 5..1000, got {wd}")
    if safe not in {s.value for s in WireSafeState}:
        raise DatagramError("safe_state", f"unknown safe state {safe}")
    return Command(mode, seq, wd, t_host, p1, p2, safe)


def pack_state(st: State) -> bytes:
    """The 80-byte state datagram."""
    body = STATE_BODY.pack(
        STATE_MAGIC,
        VERSION,
        int(st.flags),
        int(st.seq_echo) % SEQ_MOD,
        int(st.state_seq) % SEQ_MOD,
        float(st.t_rig),
        float(st.angle),
        float(st.p1_kpa),
        float(st.p2_kpa),
        float(st.f1),
        float(st.f2),
        float(st.p_max_kpa),
        int(st.fault),
    )
    return body + CRC.pack(crc32(body))


def unpack_state(data: bytes) -> State:
    """Parse a state datagram; raises DatagramError on size, magic, version or crc."""
    _check_frame(data, STATE_SIZE, STATE_MAGIC)
    _, _, flags, seq_echo, state_seq, t, angle, p1, p2, f1, f2, pmax, fault = (
        STATE_BODY.unpack_from(data, 0)
    )
    return State(flags, seq_echo, state_seq, t, angle, p1, p2, f1, f2, pmax, fault)


def seq_newer(a: int, b: int) -> bool:
    """True if sequence number ``a`` is newer than ``b`` (RFC 1982, 32-bit serial numbers).

    Exactly half the circle apart is undefined in RFC 1982; it counts as not newer.
    """
    d = (int(a) - int(b)) % SEQ_MOD
    return 0 < d < (1 << 31)
