"""Wire protocol v1: byte-exact packing against hand-written vectors, validation, seq arithmetic."""

from __future__ import annotations

import math
import struct
import zlib

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hea_opt.rig.protocol import (
    CMD_SIZE,
    STATE_SIZE,
    Command,
    DatagramError,
    State,
    pack_command,
    pack_state,
    seq_newer,
    unpack_command,
    unpack_state,
)


def _crc_le(body: bytes) -> bytes:
    return (zlib.crc32(body) & 0xFFFFFFFF).to_bytes(4, "little")


# Hand-written: mode 1 (run), seq 7, watchdog 100 ms, t_host 1.5 s, p1 100 kPa, p2 250 kPa, ramp.
CMD_BODY_HEX = (
    "48454143"  # HEAC
    "0100"  # version 1
    "0100"  # mode 1
    "07000000"  # seq 7
    "64000000"  # watchdog_ms 100
    "000000000000f83f"  # 1.5
    "0000000000005940"  # 100.0
    "0000000000406f40"  # 250.0
    "02000000"  # safe_state 2 (ramp)
)
# flags 9 (running | clipped), seq_echo 7, state_seq 42, t 2.0, angle -0.5, p1 100, p2 250,
# f1 3.0, f2 0.25, p_max 300.0, fault 0.
STATE_BODY_HEX = (
    "48454153"  # HEAS
    "0100"
    "0900"
    "07000000"
    "2a000000"
    "0000000000000040"  # 2.0
    "000000000000e0bf"  # -0.5
    "0000000000005940"  # 100.0
    "0000000000406f40"  # 250.0
    "0000000000000840"  # 3.0
    "000000000000d03f"  # 0.25
    "0000000000c07240"  # 300.0
    "00000000"
)

CMD = Command(mode=1, seq=7, watchdog_ms=100, t_host=1.5, p1_kpa=100.0, p2_kpa=250.0, safe_state=2)
STATE = State(
    flags=9,
    seq_echo=7,
    state_seq=42,
    t_rig=2.0,
    angle=-0.5,
    p1_kpa=100.0,
    p2_kpa=250.0,
    f1=3.0,
    f2=0.25,
    p_max_kpa=300.0,
    fault=0,
)


def test_command_bytes_exact() -> None:
    body = bytes.fromhex(CMD_BODY_HEX)
    assert len(body) == 44
    expected = body + _crc_le(body)
    assert CMD_SIZE == 48
    assert pack_command(CMD) == expected
    assert unpack_command(expected) == CMD


def test_state_bytes_exact() -> None:
    body = bytes.fromhex(STATE_BODY_HEX)
    assert len(body) == 76
    expected = body + _crc_le(body)
    assert STATE_SIZE == 80
    assert pack_state(STATE) == expected
    assert unpack_state(expected) == STATE


def test_known_crc_value() -> None:
    # The CRC-32 check value of the IEEE polynomial: crc("123456789") = 0xCBF43926.
    from hea_opt.rig.protocol import crc32

    assert crc32(b"123456789") == 0xCBF43926


def _cmd_with(offset: int, fmt: str, value: object) -> bytes:
    """A command with one field overwritten and the CRC made valid again."""
    body = bytearray(bytes.fromhex(CMD_BODY_HEX))
    struct.pack_into(fmt, body, offset, value)
    return bytes(body) + _crc_le(bytes(body))


@pytest.mark.parametrize(
    ("data", "reason"),
    [
        (bytes.fromhex(CMD_BODY_HEX), "size"),
        (pack_command(CMD) + b"\0", "size"),
        (b"XEAC" + pack_command(CMD)[4:], "magic"),
        (_cmd_with(4, "<H", 2), "version"),
        (pack_command(CMD)[:-1] + bytes([pack_command(CMD)[-1] ^ 1]), "crc"),
        (_cmd_with(24, "<d", math.nan), "pressure"),
        (_cmd_with(32, "<d", math.inf), "pressure"),
        (_cmd_with(12, "<I", 4), "watchdog_ms"),
        (_cmd_with(12, "<I", 1001), "watchdog_ms"),
        (_cmd_with(6, "<H", 9), "mode"),
    ],
)
def test_invalid_commands_named(data: bytes, reason: str) -> None:
    with pytest.raises(DatagramError) as info:
        unpack_command(data)
    assert info.value.reason == reason


def test_invalid_state_crc() -> None:
    good = pack_state(STATE)
    with pytest.raises(DatagramError) as info:
        unpack_state(good[:40] + bytes([good[40] ^ 0x80]) + good[41:])
    assert info.value.reason == "crc"


@pytest.mark.parametrize(
    ("a", "b", "newer"),
    [
        (1, 0, True),
        (0, 1, False),
        (5, 5, False),
        (0, 2**32 - 1, True),  # wrap
        (2**32 - 1, 0, False),
        (2**31 - 1, 0, True),
        (2**31, 0, False),  # exactly half: undefined in RFC 1982, not newer
        (2**31 + 1, 0, False),
    ],
)
def test_seq_newer_rfc1982(a: int, b: int, newer: bool) -> None:
    assert seq_newer(a, b) is newer


finite = st.floats(allow_nan=False, allow_infinity=False, width=64)
u32 = st.integers(0, 2**32 - 1)


@given(
    mode=st.integers(0, 3),
    seq=u32,
    wd=st.integers(5, 1000),
    t=finite,
    p1=finite,
    p2=finite,
    safe=st.integers(0, 2),
)
def test_command_round_trip(
    mode: int, seq: int, wd: int, t: float, p1: float, p2: float, safe: int
) -> None:
    cmd = Command(mode, seq, wd, t, p1, p2, safe)
    data = pack_command(cmd)
    assert len(data) == 48
    assert data[-4:] == _crc_le(data[:-4])
    assert unpack_command(data) == cmd


@given(seq=u32, n=st.integers(1, 2**31 - 1))
def test_seq_newer_by_any_step_under_half(seq: int, n: int) -> None:
    assert seq_newer((seq + n) % 2**32, seq)
    assert not seq_newer(seq, (seq + n) % 2**32)
