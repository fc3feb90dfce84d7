"""The rig side (RigCore, the emulator's logic) on explicit time: PROTOCOL.md's rig rules."""

from __future__ import annotations

import math
import struct
import zlib

import pytest

from hea_opt.model.params import PRESETS
from hea_opt.rig.emulator import RigCore
from hea_opt.rig.protocol import Command, Flags, Mode, pack_command, unpack_state
from hea_opt.rig.testing import IdealPlant

P = PRESETS["paper"]


def cmd(
    seq: int, mode: int = 1, p1: float = 50.0, p2: float = 60.0, wd: int = 100, safe: int = 0
) -> bytes:
    return pack_command(Command(mode, seq, wd, 0.0, p1, p2, safe))


def recrc(body: bytes) -> bytes:
    return body + (zlib.crc32(body) & 0xFFFFFFFF).to_bytes(4, "little")


def make() -> RigCore:
    return RigCore(IdealPlant(P), p_max_kpa=300.0, ramp_rate_kpa_s=100.0)


def test_before_first_command_zero_and_not_running() -> None:
    core = make()
    assert core.applied == (0.0, 0.0)
    core.tick(10.0, 1e-3)  # no watchdog before the first valid command
    assert not core.latched
    st = unpack_state(core.reply(10.0))
    assert st.flags == 0 and st.fault == 0


def test_run_applies_and_answers_once() -> None:
    core = make()
    st = unpack_state(core.handle(cmd(1), 0.0) or b"")
    assert core.applied == (50.0, 60.0)
    assert st.flags & Flags.RUNNING and st.seq_echo == 1 and st.state_seq == 1
    assert st.p_max_kpa == 300.0


def _nan_pressure(seq: int) -> bytes:
    body = bytearray(cmd(seq)[:44])
    struct.pack_into("<d", body, 24, math.nan)
    return recrc(bytes(body))


INVALID = {
    "size_short": lambda s: cmd(s)[:47],
    "size_long": lambda s: cmd(s) + b"\0",
    "magic": lambda s: recrc(b"HEAX" + cmd(s)[4:44]),
    "version": lambda s: recrc(cmd(s)[:4] + b"\x02\x00" + cmd(s)[6:44]),
    "crc": lambda s: cmd(s)[:44] + b"\0\0\0\0",
    "nan_pressure": _nan_pressure,
    "watchdog_range": lambda s: cmd(s, wd=2000),
}


@pytest.mark.parametrize("kind", sorted(INVALID))
def test_invalid_dropped_no_reply_no_effect(kind: str) -> None:
    core = make()
    core.handle(cmd(1, p1=20.0, p2=30.0), 0.0)
    before = (core.applied, core.last_seq, core.last_valid_t, core.running, core.state_seq)
    bad = INVALID[kind](2)
    assert core.handle(bad, 0.01) is None
    assert core.dropped == 1
    assert (core.applied, core.last_seq, core.last_valid_t, core.running, core.state_seq) == before
    # and it does not feed the watchdog: 100 ms after the last *valid* command it trips
    core.tick(0.1005, 1e-3)
    assert core.latched and core.fault == 1


def test_stale_seq_answered_but_ignored() -> None:
    core = make()
    core.handle(cmd(10, p1=20.0, p2=30.0), 0.0)
    for old in (10, 9, 10 - 2**31 + 1):
        reply = core.handle(cmd(old % 2**32, p1=200.0, p2=200.0), 0.01)
        assert reply is not None
        assert unpack_state(reply).seq_echo == 10
    assert core.applied == (20.0, 30.0)
    assert core.stale == 3
    assert core.last_valid_t == 0.0  # stale commands do not feed the watchdog


def test_seq_wraps() -> None:
    core = make()
    core.handle(cmd(2**32 - 1, p1=10.0), 0.0)
    core.handle(cmd(0, p1=11.0), 0.01)
    assert core.applied[0] == 11.0 and core.stale == 0


def test_clipping_flag() -> None:
    core = make()
    st = unpack_state(core.handle(cmd(1, p1=-5.0, p2=400.0), 0.0) or b"")
    assert core.applied == (0.0, 300.0)
    assert st.flags & Flags.CLIPPED
    st = unpack_state(core.handle(cmd(2, p1=5.0, p2=40.0), 0.001) or b"")
    assert not st.flags & Flags.CLIPPED


@pytest.mark.parametrize(("safe", "expect"), [(0, (0.0, 0.0)), (1, (50.0, 60.0))])
def test_watchdog_trips_at_its_time_and_latches(safe: int, expect: tuple[float, float]) -> None:
    core = make()
    core.handle(cmd(1, wd=20, safe=safe), 1.0)
    core.tick(1.020, 1e-3)  # exactly 20 ms: not yet ("for longer than watchdog_ms")
    assert not core.latched
    core.tick(1.0201, 1e-3)
    assert core.latched and core.watchdog_tripped and core.fault == 1
    assert core.applied == expect
    # latched: run answered but not applied; hold does not un-latch
    st = unpack_state(core.handle(cmd(2, p1=150.0, p2=150.0), 1.03) or b"")
    assert st.flags & Flags.FAULT_LATCHED and st.flags & Flags.WATCHDOG and st.fault == 1
    assert not st.flags & Flags.RUNNING
    assert core.applied == expect
    core.handle(cmd(3, mode=Mode.HOLD), 1.031)
    assert core.latched
    # only reset clears; then hold, then run applies again
    st = unpack_state(core.handle(cmd(4, mode=Mode.RESET), 1.032) or b"")
    assert not core.latched and st.flags == 0 and st.fault == 0
    assert core.applied == expect
    core.handle(cmd(5, p1=70.0, p2=80.0), 1.033)
    assert core.applied == (70.0, 80.0)
    assert core.trips == 1


def test_watchdog_ramp_down() -> None:
    core = make()  # 100 kPa/s
    core.handle(cmd(1, p1=50.0, p2=20.0, wd=10, safe=2), 0.0)
    t = 0.0
    for _ in range(11):
        t += 1e-3
        core.tick(t, 1e-3)
    # tripped in the 11th tick (11 ms > 10 ms), which already ramps one step of 0.1 kPa
    assert core.latched
    assert core.applied == pytest.approx((49.9, 19.9))
    for _ in range(100):  # 100 more steps of 0.1 kPa
        t += 1e-3
        core.tick(t, 1e-3)
    assert core.applied == pytest.approx((39.9, 9.9))
    for _ in range(1000):
        t += 1e-3
        core.tick(t, 1e-3)
    assert core.applied == (0.0, 0.0)


def test_vent_applies_even_when_latched() -> None:
    core = make()
    core.handle(cmd(1, wd=5, safe=1), 0.0)
    core.tick(0.01, 1e-3)
    assert core.latched and core.applied == (50.0, 60.0)
    core.handle(cmd(2, mode=Mode.VENT), 0.011)
    assert core.applied == (0.0, 0.0) and core.latched


def test_sensor_fault_latches() -> None:
    core = make()
    core.handle(cmd(1), 0.0)
    core.plant.nan_sensors = True
    st = unpack_state(core.handle(cmd(2), 0.001) or b"")
    assert st.flags & Flags.SENSOR_FAULT and st.flags & Flags.FAULT_LATCHED and st.fault == 4
