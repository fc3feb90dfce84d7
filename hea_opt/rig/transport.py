"""Datagram transports for :class:`~hea_opt.rig.udp_driver.UdpDriver`.

A transport sends whole datagrams to the rig and receives whole datagrams from it.
:class:`UdpTransport` is the real one; :mod:`hea_opt.rig.testing` has a fake.
"""

from __future__ import annotations

import select
import socket
import time
from typing import Protocol


class Transport(Protocol):
    def open(self) -> None:
        """Bind/connect; no datagram sent."""

    def sendto(self, data: bytes) -> None:
        """Send one datagram to the rig (raises OSError on failure)."""

    def recv(self, timeout: float) -> bytes | None:
        """One datagram from the rig, or None if none arrived within ``timeout`` [s]."""

    def close(self) -> None:
        """Release the socket (idempotent)."""


class UdpTransport:
    """A UDP socket talking to ``(host, port)``; datagrams from other sources are ignored."""

    def __init__(self, host: str, port: int, local_host: str = "", local_port: int = 0) -> None:
        self.address = (host, port)
        self.local = (local_host, local_port)
        self.sock: socket.socket | None = None
        self.foreign = 0

    def open(self) -> None:
        infos = socket.getaddrinfo(
            self.address[0], self.address[1], socket.AF_INET, socket.SOCK_DGRAM
        )
        self.address = (str(infos[0][4][0]), int(infos[0][4][1]))
        s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        s.bind(self.local)
        s.setblocking(False)
        self.sock = s

    def sendto(self, data: bytes) -> None:
        if self.sock is None:
            raise OSError("transport is not open")
        self.sock.sendto(data, self.address)

    def recv(self, timeout: float) -> bytes | None:
        if self.sock is None:
            raise OSError("transport is not open")
        deadline = time.perf_counter() + max(timeout, 0.0)
        while True:
            try:
                data, addr = self.sock.recvfrom(2048)
            except (BlockingIOError, ConnectionRefusedError):
                # (ConnectionRefused: an ICMP port-unreachable from an earlier send.)
                remaining = deadline - time.perf_counter()
                if remaining <= 0.0:
                    return None
                select.select([self.sock], [], [], remaining)
                continue
            if addr[:2] != self.address:
                self.foreign += 1
                continue
            return data

    def close(self) -> None:
        if self.sock is not None:
            self.sock.close()
            self.sock = None
