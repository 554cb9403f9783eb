"""MAVLink 2 over UDP: one bound socket, the peers it talks to, and the link faults.

Like PX4 SITL's offboard link, a link sends to a fixed peer (e.g. 127.0.0.1:14540, where a
client listens with ``udpin://``) and also answers whoever sends to its own port (clients
using ``udpout://``). Every datagram in and out passes the fault state: a link cut drops
it, ``loss`` drops it at random, ``latency_ms`` delays it. Bad bytes never raise: the
parser runs in robust mode and anything it cannot decode is counted and dropped.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections import OrderedDict
from collections.abc import Callable
from typing import Any

import numpy as np
from pymavlink.dialects.v20 import development as mavlink

from sim.sitl.clock import SimClock
from sim.sitl.faults import FaultState

log = logging.getLogger(__name__)

Address = tuple[str, int]
MessageHandler = Callable[[Any, "UdpLink", Address], None]

_MAX_PEERS = 8
_PEER_STALE_S = 15.0
_MAX_PARSERS = 32


class UdpLink(asyncio.DatagramProtocol):
    """A MAVLink endpoint on one UDP socket (source system/component 1/1)."""

    def __init__(
        self,
        name: str,
        on_message: MessageHandler,
        faults: FaultState,
        clock: SimClock,
        rng: np.random.Generator,
        default_peer: Address | None,
    ) -> None:
        self.name = name
        self._on_message = on_message
        self._faults = faults
        self._clock = clock
        self._rng = rng
        self.default_peer = default_peer
        self._mav = mavlink.MAVLink(None, srcSystem=1, srcComponent=1)
        self._parsers: OrderedDict[Address, mavlink.MAVLink] = OrderedDict()
        self._peers: OrderedDict[Address, float] = OrderedDict()
        self._transport: asyncio.DatagramTransport | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.local_address: Address | None = None
        self.rx_datagrams = 0  # datagrams that reached this link (before any fault)
        self.rx_messages = 0
        self.rx_bad = 0
        self.tx_datagrams = 0
        self.dropped = 0

    async def open(self, host: str, port: int) -> None:
        self._loop = asyncio.get_running_loop()
        transport, _ = await self._loop.create_datagram_endpoint(
            lambda: self, local_addr=(host, port)
        )
        self._transport = transport
        sock = transport.get_extra_info("sockname")
        self.local_address = (str(sock[0]), int(sock[1]))

    def close(self) -> None:
        if self._transport is not None:
            self._transport.close()
            self._transport = None

    # ---------------------------------------------------------------- sending
    def peers(self) -> list[Address]:
        now = time.monotonic()
        for addr in [a for a, seen in self._peers.items() if now - seen > _PEER_STALE_S]:
            del self._peers[addr]
        out = [] if self.default_peer is None else [self.default_peer]
        out.extend(a for a in self._peers if a not in out)
        return out

    def send(self, msg: Any) -> None:
        """Pack (this link's sequence numbers) and send to every peer."""
        if self._transport is None:
            return
        data = msg.pack(self._mav)
        # pack() stamps the link's sequence number but only send() would count it on: a
        # real autopilot's numbers run on per message (a receiver counts its losses by them)
        self._mav.seq = (self._mav.seq + 1) % 256
        for addr in self.peers():
            self._emit(data, addr)

    def _emit(self, data: bytes, addr: Address) -> None:
        if self._blocked():
            return
        latency_s = self._faults.latency_ms / 1000.0
        if latency_s > 0.0 and self._loop is not None:
            self._loop.call_later(latency_s, self._sendto, data, addr)
        else:
            self._sendto(data, addr)

    def _sendto(self, data: bytes, addr: Address) -> None:
        if self._transport is None:
            return
        try:
            self._transport.sendto(data, addr)
            self.tx_datagrams += 1
        except OSError as exc:  # e.g. no route; UDP is best effort
            log.debug("%s: sendto %s failed: %s", self.name, addr, exc)

    def _blocked(self) -> bool:
        if self._faults.link_cut(self._clock.sim_s()) or self._faults.drop_datagram(self._rng):
            self.dropped += 1
            return True
        return False

    # ---------------------------------------------------------------- receiving
    def datagram_received(self, data: bytes, addr: tuple[Any, ...]) -> None:
        address: Address = (str(addr[0]), int(addr[1]))
        self.rx_datagrams += 1
        if self._blocked():
            return
        latency_s = self._faults.latency_ms / 1000.0
        if latency_s > 0.0 and self._loop is not None:
            self._loop.call_later(latency_s, self._deliver, data, address)
        else:
            self._deliver(data, address)

    def _deliver(self, data: bytes, addr: Address) -> None:
        try:
            messages = self._parser(addr).parse_buffer(data) or []
        except Exception as exc:  # pymavlink raises assorted errors on hostile input
            self.rx_bad += 1
            log.debug("%s: undecodable datagram from %s: %s", self.name, addr, exc)
            self._parsers.pop(addr, None)  # start clean on the next datagram
            return
        for msg in messages:
            if msg is None or msg.get_type() == "BAD_DATA":
                self.rx_bad += 1
                continue
            if msg.get_srcSystem() == 0:
                continue  # MAVLink: system id 0 is not a valid sender
            self.rx_messages += 1
            self._learn(addr)
            try:
                self._on_message(msg, self, addr)
            except Exception:  # a handler bug must not take the link down
                log.exception("%s: handling %s failed", self.name, msg.get_type())

    def _parser(self, addr: Address) -> mavlink.MAVLink:
        parser = self._parsers.get(addr)
        if parser is None:
            parser = mavlink.MAVLink(None)
            parser.robust_parsing = True
            self._parsers[addr] = parser
            while len(self._parsers) > _MAX_PARSERS:
                self._parsers.popitem(last=False)
        return parser

    def _learn(self, addr: Address) -> None:
        if addr == self.default_peer:
            return
        self._peers[addr] = time.monotonic()
        self._peers.move_to_end(addr)
        while len(self._peers) > _MAX_PEERS:
            self._peers.popitem(last=False)

    def error_received(self, exc: Exception) -> None:
        log.debug("%s: socket error %s", self.name, exc)
