"""Driver lifecycle, host watchdog and safe states, exactly, on a fake clock and fake rig."""

from __future__ import annotations

import math

import pytest

from hea_opt.errors import InvalidInputError, RigFault, RigTimeout
from hea_opt.model.params import PRESETS
from hea_opt.rig.clock import FakeClock
from hea_opt.rig.driver import DriverState, DriverStateError
from hea_opt.rig.protocol import Mode, WireSafeState, pack_state, unpack_state
from hea_opt.rig.safety import SafetyConfig
from hea_opt.rig.testing import FakeTransport
from hea_opt.rig.udp_driver import UdpDriver, parse_udp_url
from hea_opt.types import PressureCommand

P = PRESETS["paper"]


def rig(policy: str = "hold", timeout: float = 0.05, wd: int = 100, **kw: object):  # type: ignore[no-untyped-def]
    clock = FakeClock(100.0)
    tr = FakeTransport(P, clock)
    tr.core.t0 = 100.0
    safety = SafetyConfig.from_params(
        P, safe_state=policy, timeout=timeout, rig_watchdog_ms=wd, **kw
    )
    return UdpDriver("127.0.0.1", 9, P, safety=safety, clock=clock, transport=tr), tr, clock


def test_configure_sends_nothing_activate_starts_from_measured() -> None:
    d, tr, clock = rig()
    d.configure()
    assert tr.opened and tr.sent == []
    # the rig already holds 40 / 70 kPa (e.g. left by an earlier session)
    tr.core.applied = (40.0, 70.0)
    tr.plant.step(40e3, 70e3)
    st = d.activate()
    assert (st.p1, st.p2) == (40e3, 70e3)
    cmds = tr.commands()
    assert [c.mode for c in cmds] == [Mode.HOLD, Mode.RUN]
    assert (cmds[-1].p1_kpa, cmds[-1].p2_kpa) == (40.0, 70.0)
    assert d.state is DriverState.ACTIVE


def test_watchdog_ms_and_safe_state_in_every_command() -> None:
    d, tr, clock = rig(policy="ramp", wd=37)
    with d:
        d.activate()
        for k in range(5):
            clock.advance(0.01)
            d.read()
            d.write(PressureCommand(10e3 * k, 5e3 * k))
    cmds = tr.commands()
    assert len(cmds) > 10
    assert all(c.watchdog_ms == 37 for c in cmds)
    assert all(c.safe_state == WireSafeState.RAMP for c in cmds)
    seqs = [c.seq for c in cmds]
    assert seqs == list(range(1, len(seqs) + 1))


def test_write_before_activate_refused() -> None:
    d, tr, _ = rig()
    d.configure()
    with pytest.raises(DriverStateError):
        d.write(PressureCommand(1e3, 1e3))
    assert tr.sent == []


@pytest.mark.parametrize(
    ("policy", "mode", "wd"),
    [("hold", Mode.HOLD, 100), ("vent", Mode.VENT, 100), ("ramp", Mode.HOLD, 5)],
)
def test_host_watchdog_fires_exactly_once(policy: str, mode: Mode, wd: int) -> None:
    d, tr, clock = rig(policy=policy, timeout=0.05)
    d.configure()
    d.activate()
    clock.advance(0.01)
    d.read()
    n_before = len(tr.sent)
    tr.replying = False
    t0 = clock.now()
    with pytest.raises(RigTimeout) as info:
        d.read()
    assert clock.now() - t0 == pytest.approx(0.05, abs=1e-12)  # exactly the timeout
    assert "50 ms" in str(info.value) and "timeout" in str(info.value)
    after = tr.commands()[n_before:]
    # the keep-alive, its re-sends (same seq), then exactly one safe-state command
    keep = after[0]
    assert all(c.seq == keep.seq for c in after[:-1])
    safe = after[-1]
    assert safe.seq == keep.seq + 1 and safe.mode == mode and safe.watchdog_ms == wd
    assert d.fault_safe_states == 1 and d.state is DriverState.FAULT
    # latched: every call raises without sending anything more
    sent = len(tr.sent)
    for call in (d.read, lambda: d.write(PressureCommand(1e3, 1e3)), d.activate):
        with pytest.raises(RigTimeout):
            call()
    d.safe_stop()
    assert len(tr.sent) == sent and d.fault_safe_states == 1
    # reset() clears the latch once the rig answers again
    tr.replying = True
    d.reset()
    assert d.state is DriverState.INACTIVE and d.fault is None
    d.activate()


def test_single_lost_reply_is_recovered_by_resend() -> None:
    d, tr, clock = rig()
    d.configure()
    d.activate()
    drop = {"n": 1}

    def lose_first(reply: bytes) -> bytes | None:
        if drop["n"]:
            drop["n"] -= 1
            return None
        return reply

    tr.mutate = lose_first
    t0 = clock.now()
    st = d.read()
    assert clock.now() - t0 == pytest.approx(d.retry_interval)
    assert d.stats["retransmits"] == 1 and d.state is DriverState.ACTIVE
    assert st.seq == tr.core.state_seq
    assert tr.core.stale == 1  # the duplicate was answered as stale, not applied twice


def test_corrupt_reply_dropped_and_counted() -> None:
    d, tr, clock = rig()
    d.configure()
    d.activate()
    replies: list[bytes] = []

    def corrupt_first(reply: bytes) -> bytes | None:
        replies.append(reply)
        if len(replies) == 1:
            return reply[:-1] + bytes([reply[-1] ^ 0xFF])  # bad crc
        return reply

    tr.mutate = corrupt_first
    st = d.read()  # the corrupt answer is dropped; the re-send's (stale) answer is taken
    assert d.stats["invalid"] == 1 and d.stats["retransmits"] == 1
    assert st.seq == unpack_state(replies[-1]).state_seq


def test_old_reply_does_not_count_as_answer() -> None:
    d, tr, clock = rig()
    d.configure()
    d.activate()
    old = tr.core.reply(clock.now())  # answers seq 2, the activate command
    d.write(PressureCommand(1e3, 1e3))  # seq 3; its reply is queued
    tr._queue.appendleft(old)
    st = d.read()  # seq 4
    assert d.stats["old_replies"] >= 2  # the injected one and the reply to seq 3
    assert unpack_state(pack_state(unpack_state(old))).seq_echo == 2
    assert st.seq == tr.core.state_seq


def test_write_error_puts_rig_safe_and_latches() -> None:
    d, tr, clock = rig(policy="vent")
    d.configure()
    d.activate()
    tr.write_error = OSError("network is unreachable")
    with pytest.raises(RigFault) as info:
        d.write(PressureCommand(10e3, 10e3))
    assert "write failed" in str(info.value)
    assert d.state is DriverState.FAULT and d.fault_safe_states == 1


def test_nan_sensor_is_a_fault() -> None:
    d, tr, clock = rig()
    d.configure()
    d.activate()
    tr.plant.nan_sensors = True
    with pytest.raises(RigFault) as info:
        d.read()
    assert info.value.code == 4 and d.state is DriverState.FAULT


def test_rig_watchdog_latch_reported_then_reset() -> None:
    d, tr, clock = rig(wd=20)
    d.configure()
    d.activate()
    clock.advance(0.03)  # host silent for 30 ms > 20 ms: the rig trips
    with pytest.raises(RigFault) as info:
        d.read()
    assert info.value.code == 1 and "watchdog" in str(info.value)
    assert d.fault_safe_states == 0  # the rig took its own safe state; nothing was sent for it
    st = d.reset()
    assert st.flags == 0


def test_new_session_resyncs_seq_and_clears_stale_watchdog() -> None:
    d, tr, clock = rig(wd=20)
    d.configure()
    d.activate()
    for _ in range(10):
        clock.advance(0.01)
        d.read()
    d.close()
    clock.advance(1.0)  # the session went quiet: the rig's watchdog latched
    tr.core.check(clock.now())
    assert tr.core.latched
    d2 = UdpDriver("127.0.0.1", 9, P, safety=d.safety, clock=clock, transport=tr)
    d2.configure()
    d2.activate()
    assert d2.stats["resyncs"] == 1 and not tr.core.latched and tr.core.running


def test_estop_vents_and_latches() -> None:
    d, tr, clock = rig(policy="hold")
    d.configure()
    d.activate()
    d.estop()
    assert tr.commands()[-1].mode == Mode.VENT
    assert tr.core.applied == (0.0, 0.0)
    with pytest.raises(RigFault) as info:
        d.write(PressureCommand(1e3, 1e3))
    assert info.value.code == 5


def test_ramp_safe_stop_is_rate_limited_and_ends_at_p_min() -> None:
    d, tr, clock = rig(policy="ramp", ramp_rate=100e3, ramp_step=0.01, slew_rate=math.inf)
    d.configure()
    d.activate()
    clock.advance(0.01)
    d.write(PressureCommand(50e3, 20e3))
    t0 = clock.now()
    d.safe_stop()
    runs = [c for c in tr.commands() if c.mode == Mode.RUN][2:]
    p1 = [c.p1_kpa for c in runs]
    assert p1[0] == pytest.approx(49.0) and p1[-1] == 0.0
    assert all(a - b <= 1.0 + 1e-9 for a, b in zip(p1, p1[1:], strict=False))
    assert clock.now() - t0 == pytest.approx(0.5)  # 50 kPa at 100 kPa/s
    assert tr.commands()[-1].mode == Mode.HOLD and d.state is DriverState.INACTIVE


def test_context_exit_on_exception_leaves_rig_safe() -> None:
    d, tr, clock = rig(policy="vent")
    with pytest.raises(ZeroDivisionError), d:
        d.activate()
        clock.advance(0.05)
        d.write(PressureCommand(30e3, 30e3))
        1 / 0  # noqa: B018
    assert tr.commands()[-1].mode == Mode.VENT
    assert tr.core.applied == (0.0, 0.0)
    assert d.state is DriverState.CLOSED and tr.closed


def test_non_finite_command_refused_before_anything_is_sent() -> None:
    d, tr, clock = rig()
    d.configure()
    d.activate()
    n = len(tr.sent)
    with pytest.raises(InvalidInputError) as info:
        d.write(PressureCommand(math.nan, 1e3))
    assert info.value.field == "p1_cmd" and len(tr.sent) == n


def test_clamp_and_slew_limit() -> None:
    d, tr, clock = rig(slew_rate=1e6)  # 1000 kPa/s: 10 kPa per 10 ms
    d.configure()
    d.activate()
    clock.advance(0.01)
    assert d.write(PressureCommand(400e3, -5e3)) == pytest.approx((10e3, 0.0))
    clock.advance(1.0)
    assert d.write(PressureCommand(400e3, -5e3)) == pytest.approx((300e3, 0.0))


@pytest.mark.parametrize(
    "url", ["udp://host", "udp://:80", "tcp://a:1", "udp://a:0", "udp://a:70000"]
)
def test_bad_urls(url: str) -> None:
    with pytest.raises(InvalidInputError) as info:
        parse_udp_url(url)
    assert info.value.field == "driver"


def _latched_by_a_previous_session():  # type: ignore[no-untyped-def]
    d, tr, clock = rig(wd=20)
    d.configure()
    d.activate()
    d.close()
    clock.advance(1.0)
    tr.core.check(clock.now())
    assert tr.core.latched and tr.core.fault == 1
    return UdpDriver("127.0.0.1", 9, P, safety=d.safety, clock=clock, transport=tr), tr


def test_previous_sessions_latch_is_reported_not_raised_before_arming() -> None:
    d2, tr = _latched_by_a_previous_session()
    d2.configure()
    st = d2.read()  # a session that only looks sees the latch in the flags
    assert st.fault == 1 and d2.state is DriverState.INACTIVE
    assert tr.core.latched  # and nothing cleared it


def test_previous_sessions_latch_raises_when_auto_clear_is_off() -> None:
    d2, tr = _latched_by_a_previous_session()
    d2.clear_stale_watchdog = False
    d2.configure()
    with pytest.raises(RigFault) as info:
        d2.activate()
    assert info.value.code == 1 and tr.core.latched
    assert all(c.mode != Mode.RESET for c in tr.commands())


def test_latch_after_arming_always_raises() -> None:
    d, tr, clock = rig(wd=20)
    d.configure()
    d.activate()
    d.safe_stop()  # disarmed, but this session armed: a later latch is ours
    clock.advance(0.05)
    with pytest.raises(RigFault) as info:
        d.read()
    assert info.value.code == 1 and d.state is DriverState.FAULT
