"""Nothing non-finite or out of [p_min, p_max] ever reaches the socket or the plant.

The properties bypass the upstream filter (clamp, slew, finite check) so that only
the last gate before the transport stands between the value and the wire.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import PRESETS
from hea_opt.rig.clock import FakeClock
from hea_opt.rig.protocol import Mode, unpack_command
from hea_opt.rig.safety import CommandFilter, SafetyConfig, check_outgoing
from hea_opt.rig.sim_driver import SimDriver
from hea_opt.rig.testing import FakeTransport, IdealPlant
from hea_opt.rig.udp_driver import UdpDriver
from hea_opt.types import PressureCommand

P = PRESETS["paper"].with_(p_min_kpa=10.0, p_max_kpa=250.0)
LO, HI = P.p_min, P.p_max

anything = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.floats(-1e7, 1e7),
    st.sampled_from([math.nan, math.inf, -math.inf, LO, HI, LO - 1e-9, HI + 1e-9, 0.0, -0.0]),
)


def _bypass(driver: Any) -> None:
    driver._filter.apply = lambda cmd, t: (cmd.p1, cmd.p2)  # upstream safety switched off


def _udp() -> tuple[UdpDriver, FakeTransport]:
    clock = FakeClock()
    tr = FakeTransport(P, clock)
    d = UdpDriver(
        "127.0.0.1",
        9,
        P,
        safety=SafetyConfig.from_params(P, safe_state="hold"),
        clock=clock,
        transport=tr,
    )
    d.configure()
    d.activate()
    _bypass(d)
    return d, tr


@given(values=st.lists(st.tuples(anything, anything), min_size=1, max_size=20))
def test_udp_socket_never_sees_bad_pressure(values: list[tuple[float, float]]) -> None:
    d, tr = _udp()
    for p1, p2 in values:
        n = len(tr.sent)
        ok = all(math.isfinite(v) and LO <= v <= HI for v in (p1, p2))
        if ok:
            d.write(PressureCommand(p1, p2))
            assert len(tr.sent) == n + 1
        else:
            with pytest.raises(InvalidInputError):
                d.write(PressureCommand(p1, p2))
            assert len(tr.sent) == n  # refused: nothing sent
        d.read()
    for raw in tr.sent:
        c = unpack_command(raw)
        for v in (c.p1_kpa * 1e3, c.p2_kpa * 1e3):
            # what the wire holds is the refused-or-passed value in kPa: finite, in range
            assert math.isfinite(v) and LO * (1 - 1e-12) <= v <= HI * (1 + 1e-12)


@given(p1=anything, p2=anything, mode=st.sampled_from(list(Mode)))
def test_last_function_before_sendto_refuses(p1: float, p2: float, mode: Mode) -> None:
    d, tr = _udp()
    n = len(tr.sent)
    try:
        d._sendto(mode, p1, p2)
    except InvalidInputError:
        assert len(tr.sent) == n
        assert not all(math.isfinite(v) and LO <= v <= HI for v in (p1, p2))
    else:
        c = unpack_command(tr.sent[-1])
        assert math.isfinite(c.p1_kpa) and math.isfinite(c.p2_kpa)
        assert LO <= p1 <= HI and LO <= p2 <= HI


@given(values=st.lists(st.tuples(anything, anything), min_size=1, max_size=20))
def test_plant_never_sees_bad_pressure(values: list[tuple[float, float]]) -> None:
    plant = IdealPlant(P)
    d = SimDriver(P, plant=plant, safety=SafetyConfig.from_params(P, safe_state="hold"))
    d.configure()
    d.activate()
    _bypass(d)
    armed = len(plant.commands)  # from here on every plant step runs a command in force
    for p1, p2 in values:
        if all(math.isfinite(v) and LO <= v <= HI for v in (p1, p2)):
            d.write(PressureCommand(p1, p2))
        else:
            # the gate refuses it, even with the upstream filter switched off
            with pytest.raises(InvalidInputError):
                d.write(PressureCommand(p1, p2))
        d.clock.advance(0.005)  # type: ignore[attr-defined]
        d.read()
    ran = plant.commands[armed:]
    assert ran, "the plant was never stepped with a command in force"
    for a, b in ran:
        assert LO <= a <= HI and LO <= b <= HI


@given(p1=anything, p2=anything)
def test_check_outgoing_total(p1: float, p2: float) -> None:
    good = all(math.isfinite(v) and LO <= v <= HI for v in (p1, p2))
    if good:
        assert check_outgoing(p1, p2, LO, HI) == (p1, p2)
    else:
        with pytest.raises(InvalidInputError) as info:
            check_outgoing(p1, p2, LO, HI)
        assert info.value.field in ("p1_cmd", "p2_cmd")


finite = st.floats(-1e7, 1e7)


@given(cmds=st.lists(st.tuples(finite, finite, st.floats(0.0, 0.1)), min_size=1, max_size=30))
def test_filter_clamps_and_slews(cmds: list[tuple[float, float, float]]) -> None:
    cfg = SafetyConfig.from_params(P, slew_rate=1e6)
    f = CommandFilter(cfg)
    f.reset(LO, LO, 0.0)
    t = 0.0
    last = (LO, LO)
    for p1, p2, dt in cmds:
        t += dt
        out = f.apply(PressureCommand(p1, p2), t)
        for i in range(2):
            assert LO <= out[i] <= HI
            assert abs(out[i] - last[i]) <= 1e6 * dt * (1 + 1e-12) + 1e-9
        last = out


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf])
def test_filter_refuses_non_finite(bad: float) -> None:
    f = CommandFilter(SafetyConfig.from_params(P))
    with pytest.raises(InvalidInputError) as info:
        f.apply(PressureCommand(1e3, bad), 0.0)
    assert info.value.field == "p2_cmd"


@pytest.mark.parametrize(
    ("field", "kw"),
    [
        ("safety.p_max", {"p_min": 1.0, "p_max": 1.0}),
        ("safety.timeout", {"timeout": 0.0}),
        ("safety.timeout", {"timeout": math.nan}),
        ("safety.rig_watchdog_ms", {"rig_watchdog_ms": 4}),
        ("safety.rig_watchdog_ms", {"rig_watchdog_ms": 1001}),
        ("safety.slew_rate", {"slew_rate": math.nan}),
        ("safe_state", {"safe_state": "limp"}),
    ],
)
def test_safety_config_refuses(field: str, kw: dict[str, Any]) -> None:
    with pytest.raises(InvalidInputError) as info:
        SafetyConfig(**kw)
    assert info.value.field == field
