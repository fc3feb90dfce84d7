"""UdpDriver: the host side of the wire protocol (``PROTOCOL.md``) behind the driver interface.

Every command carries the rig watchdog (``safety.rig_watchdog_ms``) and the
safe-state policy, so the rig can act on its own when the host goes quiet. The
last function before the socket, :meth:`UdpDriver._sendto`, refuses anything
non-finite or outside [p_min, p_max]. A read waits for the state answering its
command; while waiting it re-sends the *same* datagram every ``retry_interval``
(the rig answers a duplicate as stale, so a single lost datagram costs nothing),
and after ``safety.timeout`` with no answer the host watchdog trips.

A new session starts at seq 1; if the rig answers with a higher ``seq_echo`` (it
accepted higher numbers from an earlier session, so our command was stale) the
driver continues from there, so the rig never has to be restarted between sessions.
"""

from __future__ import annotations

import logging
import math
from urllib.parse import urlparse

from hea_opt.errors import InvalidInputError
from hea_opt.model.params import JointParams
from hea_opt.rig.clock import Clock, MonotonicClock
from hea_opt.rig.driver import Driver
from hea_opt.rig.protocol import (
    Command,
    DatagramError,
    Mode,
    WireSafeState,
    pack_command,
    seq_newer,
    unpack_state,
)
from hea_opt.rig.safety import SafeState, SafetyConfig, check_outgoing
from hea_opt.rig.transport import Transport, UdpTransport
from hea_opt.types import JointState

log = logging.getLogger(__name__)

_WIRE_SAFE = {
    SafeState.VENT: WireSafeState.VENT,
    SafeState.HOLD: WireSafeState.HOLD,
    SafeState.RAMP: WireSafeState.RAMP,
}


def parse_udp_url(url: str) -> tuple[str, int]:
    """``udp://HOST:PORT`` -> (host, port); anything else is refused naming ``driver``."""
    u = urlparse(url)
    try:
        port = u.port
    except ValueError:
        port = None
    if u.scheme != "udp" or not u.hostname or port is None or not 0 < port < 65536:
        raise InvalidInputError("driver", f"expected udp://HOST:PORT, got {url!r}")
    return u.hostname, port


class UdpDriver(Driver):
    """The rig over UDP.

    Parameters
    ----------
    host, port
        The rig's (or emulator's) address.
    params
        Joint parameters; give the default pressure bounds when ``safety`` is None.
    safety
        Limits, timeouts, safe state.
    clock
        Default: :class:`MonotonicClock`.
    transport
        Default: :class:`UdpTransport` to ``(host, port)``.
    retry_interval
        Re-send period of an unanswered command while waiting [s].
    """

    kind = "udp"

    def __init__(
        self,
        host: str,
        port: int,
        params: JointParams | None = None,
        *,
        safety: SafetyConfig | None = None,
        clock: Clock | None = None,
        transport: Transport | None = None,
        retry_interval: float = 0.01,
    ) -> None:
        if safety is None:
            safety = SafetyConfig() if params is None else SafetyConfig.from_params(params)
        super().__init__(safety, clock or MonotonicClock())
        self.host, self.port = host, port
        self.transport: Transport = transport or UdpTransport(host, port)
        self.retry_interval = retry_interval
        self.seq = 0
        self.rig_p_max_kpa = math.nan
        #: how long the last unanswered command was waited for [s] (>= safety.timeout)
        self.last_timeout_wait = math.nan
        self.stats = {
            "sent": 0,
            "received": 0,
            "invalid": 0,
            "old_replies": 0,
            "retransmits": 0,
            "timeouts": 0,
            "resyncs": 0,
        }

    @classmethod
    def from_url(cls, url: str, params: JointParams | None = None, **kw: object) -> UdpDriver:
        host, port = parse_udp_url(url)
        return cls(host, port, params, **kw)  # type: ignore[arg-type]

    # hooks -----------------------------------------------------------------
    def _open(self) -> None:
        self.transport.open()

    def _close(self) -> None:
        self.transport.close()

    def _sendto(
        self, mode: Mode, p1: float, p2: float, watchdog_ms: int | None = None
    ) -> tuple[int, bytes]:
        """The last function before the socket: check, pack, send. Returns (seq, datagram)."""
        c = self.safety
        p1, p2 = check_outgoing(p1, p2, c.p_min, c.p_max)
        seq = (self.seq + 1) % (1 << 32)
        data = pack_command(
            Command(
                mode=int(mode),
                seq=seq,
                watchdog_ms=c.rig_watchdog_ms if watchdog_ms is None else watchdog_ms,
                t_host=self.clock.now(),
                p1_kpa=p1 / 1e3,
                p2_kpa=p2 / 1e3,
                safe_state=int(_WIRE_SAFE[c.safe_state]),
            )
        )
        self.transport.sendto(data)
        self.seq = seq
        self.stats["sent"] += 1
        return seq, data

    def _transmit(self, mode: Mode, p1: float, p2: float, watchdog_ms: int | None = None) -> None:
        self._sendto(mode, p1, p2, watchdog_ms)

    def _fetch(self, mode: Mode, p1: float, p2: float, timeout: float) -> JointState | None:
        t0 = self.clock.now()
        seq, data = self._sendto(mode, p1, p2)
        deadline = t0 + timeout
        next_retry = t0 + self.retry_interval
        while True:
            now = self.clock.now()
            if now >= deadline:
                self.stats["timeouts"] += 1
                self.last_timeout_wait = now - t0
                return None
            if now >= next_retry:
                self.transport.sendto(data)
                self.stats["retransmits"] += 1
                next_retry += self.retry_interval
                continue
            raw = self.transport.recv(min(deadline, next_retry) - now)
            if raw is None:
                continue
            try:
                st = unpack_state(raw)
            except DatagramError as exc:
                self.stats["invalid"] += 1
                log.debug("dropped an invalid state datagram: %s", exc)
                continue
            if st.seq_echo != seq and not seq_newer(st.seq_echo, seq):
                self.stats["old_replies"] += 1  # answers an earlier command
                continue
            if seq_newer(st.seq_echo, seq):
                # The rig accepted higher numbers from an earlier session, so this command
                # was stale: resynchronise, the next one is newer (PROTOCOL.md, stale rule).
                log.info("resynchronising seq %d -> %d to the rig", seq, st.seq_echo)
                self.seq = st.seq_echo
                self.stats["resyncs"] += 1
            self.stats["received"] += 1
            if math.isnan(self.rig_p_max_kpa):
                self.rig_p_max_kpa = st.p_max_kpa
                if st.p_max_kpa * 1e3 < self.safety.p_max:
                    log.warning(
                        "the rig's ceiling %.1f kPa is below the host's %.1f kPa",
                        st.p_max_kpa,
                        self.safety.p_max / 1e3,
                    )
            return JointState(
                t=st.t_rig,
                angle=st.angle,
                p1=st.p1_kpa * 1e3,
                p2=st.p2_kpa * 1e3,
                f1=st.f1,
                f2=st.f2,
                flags=st.flags,
                fault=st.fault,
                seq=st.state_seq,
            )
