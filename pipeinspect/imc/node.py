"""An imcpy node bound to one host: IMCBase's event loop, ``@Subscribe`` dispatch and node table,
on sockets we bind ourselves.

Stock imcpy binds every interface and announces by multicast on all of them; a loopback test
must never send a datagram off the host, so this node binds ``host`` (127.0.0.1 by default),
announces by unicast to a configurable list of discovery ports and sends only to loopback
services when it is bound to loopback. It runs its asyncio loop in a thread of its own so a
synchronous caller (the mission's run loop) can use it.
"""

from __future__ import annotations

import asyncio
import ipaddress
import logging
import socket
import struct
import threading
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass
from typing import Any
from urllib.parse import urlparse

import imcpy
from imcpy.actors.base import IMCBase

from pipeinspect.imc.ports import DISCOVERY_PORTS
from pipeinspect.imc.validate import stamp_ok

log = logging.getLogger(__name__)

BROADCAST_ID = 0xFFFF
_SYNC = 0xFE54
_HEADER = struct.Struct("<HHHdHBHB")  # sync, mgid, size, timestamp, src, src_ent, dst, dst_ent


@dataclass
class LinkStats:
    """Datagram counters: nothing received is ever fatal, everything odd is counted."""

    received: int = 0
    sent: int = 0
    malformed: int = 0  # not an IMC packet (bad sync, size or CRC)
    unknown: int = 0  # a valid packet of a message type imcpy has no binding for
    dropped: int = 0  # well-formed but refused (unknown system, not for us, ...)
    echoes: int = 0  # our own requests echoed back (DUNE does this)
    handler_errors: int = 0
    send_errors: int = 0
    bad_stamps: int = 0  # a NaN, infinite or absurd timestamp: dropped before any handler
    bad_fields: int = 0  # a handler refused a message whose numbers cannot be used


def crc16(data: bytes) -> int:
    """IMC's CRC-16 (IBM polynomial, reflected, initial 0)."""
    crc = 0
    for byte in data:
        crc ^= byte
        for _ in range(8):
            crc = (crc >> 1) ^ 0xA001 if crc & 1 else crc >> 1
    return crc


def decode(data: bytes) -> tuple[imcpy.Message | None, str]:
    """A datagram → (message, "ok") or (None, "malformed" | "unknown")."""
    try:
        msg = imcpy.Packet.deserialize(data)
    except (RuntimeError, ValueError, TypeError):
        return None, _classify(data)
    if msg is None:
        return None, "malformed"
    if type(msg) is imcpy.Message:
        return None, "unknown"
    return msg, "ok"


def _classify(data: bytes) -> str:
    """Why imcpy refused ``data``: a sound packet of an unknown type, or garbage."""
    if len(data) < _HEADER.size + 2:
        return "malformed"
    sync, _mgid, size = struct.unpack_from("<HHH", data)
    if sync != _SYNC or len(data) != _HEADER.size + size + 2:
        return "malformed"
    (crc,) = struct.unpack_from("<H", data, len(data) - 2)
    return "unknown" if crc == crc16(data[:-2]) else "malformed"


def is_loopback(host: str) -> bool:
    try:
        return ipaddress.ip_address(host).is_loopback
    except ValueError:
        return host == "localhost"


def udp_services(services: str) -> list[tuple[str, int]]:
    """``imc+udp://HOST:PORT/`` entries of an Announce's service list."""
    out: list[tuple[str, int]] = []
    for entry in services.split(";"):
        if not entry.startswith("imc+udp://"):
            continue
        try:
            url = urlparse(entry)
            if url.hostname and url.port:
                out.append((url.hostname, url.port))
        except ValueError:
            continue
    return out


def bind_udp(host: str, port: int) -> socket.socket:
    sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    try:
        sock.bind((host, port))
    except OSError:
        sock.close()
        raise
    sock.setblocking(False)
    return sock


def bind_first_free(host: str, ports: Iterable[int]) -> socket.socket | None:
    """The discovery socket: the first free port of ``ports`` (as DUNE and imcpy do), or None."""
    for p in ports:
        try:
            return bind_udp(host, p)
        except OSError:
            continue
    return None


class _Datagrams(asyncio.DatagramProtocol):
    def __init__(self, node: LoopbackNode, channel: str) -> None:
        self.node = node
        self.channel = channel

    def datagram_received(self, data: bytes, addr: tuple[str | Any, int]) -> None:
        self.node._on_datagram(data, (str(addr[0]), int(addr[1])), self.channel)

    def error_received(self, exc: Exception) -> None:
        self.node.stats.send_errors += 1
        log.debug("socket error: %s", exc)


class LoopbackNode(IMCBase):
    """IMCBase on a socket bound to ``host:port`` plus a discovery socket; runs in its own thread.

    Subclasses add ``@Subscribe`` handlers, override :meth:`accept` (which datagrams to take)
    and :meth:`on_started` (their own coroutines), and send with :meth:`send_to` from the loop
    thread (or :meth:`call` from any thread).
    """

    def __init__(
        self,
        imc_id: int,
        sys_name: str,
        sys_type: imcpy.SystemType,
        host: str = "127.0.0.1",
        port: int = 0,
        announce_ports: Iterable[int] = DISCOVERY_PORTS,
        listen_ports: Iterable[int] | None = None,
    ) -> None:
        super().__init__(imc_id=imc_id)
        self.announce.sys_name = sys_name
        self.announce.sys_type = sys_type
        self.host = host
        self.port = port
        self.announce_ports = tuple(announce_ports)
        self.listen_ports = tuple(self.announce_ports if listen_ports is None else listen_ports)
        self.discovery_port: int | None = None
        self.stats = LinkStats()
        self._socks: list[tuple[socket.socket, str]] = []
        self._transports: list[asyncio.DatagramTransport] = []
        self._imc: asyncio.DatagramTransport | None = None
        self._thread: threading.Thread | None = None
        self._closed = False

    # -- lifecycle ------------------------------------------------------------------------
    def start(self) -> None:
        """Bind (errors raise here, in the caller) and start the loop thread. Idempotent."""
        if self._thread is not None:
            return
        imc_sock = bind_udp(self.host, self.port)
        self.port = imc_sock.getsockname()[1]
        self._socks = [(imc_sock, "imc")]
        disc = bind_first_free(self.host, self.listen_ports)
        if disc is not None:
            self.discovery_port = disc.getsockname()[1]
            self._socks.append((disc, "discovery"))
        else:
            log.warning("no free discovery port in %s: learning peers from their traffic only",
                        self.listen_ports)
        self.announce.services = f"imc+udp://{self.service_host}:{self.port}/"
        self._loop = asyncio.new_event_loop()
        ready = threading.Event()
        self._thread = threading.Thread(target=self._thread_main, args=(ready,), daemon=True,
                                        name=f"imc-{self.announce.sys_name}")
        self._thread.start()
        if not ready.wait(10.0):
            raise RuntimeError("IMC node loop did not start")

    def close(self) -> None:
        """Stop the loop, close every socket, join the thread. Idempotent."""
        if self._closed:
            return
        self._closed = True
        loop, thread = self._loop, self._thread
        if loop is not None and thread is not None and thread.is_alive():
            loop.call_soon_threadsafe(self._shutdown)
            thread.join(10.0)
        for sock, _ in self._socks:
            sock.close()

    def __enter__(self) -> LoopbackNode:
        self.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    @property
    def service_host(self) -> str:
        return "127.0.0.1" if self.host in ("", "0.0.0.0") else self.host

    def call(self, fn: Callable[..., Any], *args: Any) -> None:
        """Run ``fn(*args)`` in the loop thread (thread-safe)."""
        if self._loop is not None and not self._closed:
            self._loop.call_soon_threadsafe(fn, *args)

    def _thread_main(self, ready: threading.Event) -> None:
        assert self._loop is not None
        loop = self._loop
        asyncio.set_event_loop(loop)
        try:
            self._setup_event_loop()
            self.on_started()
        finally:
            ready.set()
        try:
            loop.run_forever()
        finally:
            pending = asyncio.all_tasks(loop)
            for task in pending:
                task.cancel()
            loop.run_until_complete(asyncio.gather(*pending, return_exceptions=True))
            loop.close()

    def _shutdown(self) -> None:
        for tr in self._transports:
            tr.close()
        assert self._loop is not None
        for task in asyncio.all_tasks(self._loop):
            task.cancel()
        self._loop.stop()

    def _start_subscriptions(self) -> None:
        """Replaces IMCBase's: our own bound sockets, no multicast membership."""
        assert self._loop is not None
        for sock, channel in self._socks:
            coro = self._loop.create_datagram_endpoint(
                lambda ch=channel: _Datagrams(self, ch), sock=sock)  # type: ignore[misc]
            transport, _ = self._loop.run_until_complete(coro)
            self._transports.append(transport)
            if channel == "imc":
                self._imc = transport

    def on_started(self) -> None:
        """Hook: create the subclass's tasks (runs in the loop thread before it runs)."""

    # -- receiving ------------------------------------------------------------------------
    def _on_datagram(self, data: bytes, addr: tuple[str, int], channel: str) -> None:
        try:
            self.stats.received += 1
            msg, why = decode(data)
            if msg is None:
                if why == "unknown":
                    self.stats.unknown += 1
                else:
                    self.stats.malformed += 1
                return
            if not stamp_ok(msg.timestamp):
                self.stats.bad_stamps += 1
                return
            if not self.accept(msg, addr, channel):
                self.stats.dropped += 1
                log.debug("%s: dropped %s from 0x%04X at %s", self.announce.sys_name, msg.msg_name, msg.src, addr)
                return
            self.post_message(msg)
        except Exception:  # a bad datagram must never stop the node
            self.stats.handler_errors += 1
            log.exception("error handling a datagram from %s", addr)

    def accept(self, msg: imcpy.Message, addr: tuple[str, int], channel: str) -> bool:
        """Whether to dispatch ``msg`` to the subscribers."""
        return True

    def on_exception(self, loc: str, exc: Exception) -> None:
        self.stats.handler_errors += 1
        log.error("error in %s: %s: %s", loc, type(exc).__name__, exc)

    def on_connect(self, node_id: object) -> None:
        log.info("%s: new node %s", self.announce.sys_name, node_id)

    def on_disconnect(self, node_id: object) -> None:
        log.info("%s: node %s timed out", self.announce.sys_name, node_id)

    def on_first_heartbeat(self, node_id: object) -> None:
        pass

    # -- sending --------------------------------------------------------------------------
    def allowed(self, host: str) -> bool:
        """Bound to loopback → send to loopback only, whatever a peer announces."""
        return is_loopback(host) or not is_loopback(self.service_host)

    def send_to(self, msg: imcpy.Message, addr: tuple[str, int], dst: int | None = BROADCAST_ID,
                stamp: float | None = None, keep_src: bool = False) -> None:
        """Serialize and send from our bound IMC socket (loop thread only)."""
        if self._imc is None or not self.allowed(addr[0]):
            self.stats.send_errors += 1
            return
        if not keep_src:
            msg.src = self.imc_id
            msg.src_ent = 0
            if dst is not None:
                msg.dst = dst
            msg.timestamp = time.time() if stamp is None else stamp
        try:
            self._imc.sendto(imcpy.Packet.serialize(msg), addr)
            self.stats.sent += 1
        except (OSError, RuntimeError) as err:
            self.stats.send_errors += 1
            log.debug("send to %s failed: %s", addr, err)

    def send_announce(self, stamp: float | None = None) -> None:
        """Unicast our Announce to the discovery ports on the service host (never multicast)."""
        self.announce.src = self.imc_id
        host = self.service_host
        for p in self.announce_ports:
            if p != self.discovery_port:
                self.send_to(self.announce, (host, p), dst=BROADCAST_ID, stamp=stamp)
