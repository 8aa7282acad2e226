"""Fixtures for the IMC tests: a DUNE-like server and a raw IMC peer, all on loopback free ports.

Every test gets its own discovery ports (free ones, not 30100-30104) so IMC tests can run
alongside each other and alongside a real DUNE on the same host.
"""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator

import imcpy
import pytest

from pipeinspect.config import Scenario
from pipeinspect.imc.backend import ImcBackend
from pipeinspect.imc.server import ImcSimServer
from tests.conftest import make_scenario

SPEEDUP = 40.0
PEER_ID = 0x4242


def free_udp_ports(n: int) -> list[int]:
    socks = [socket.socket(socket.AF_INET, socket.SOCK_DGRAM) for _ in range(n)]
    try:
        for s in socks:
            s.bind(("127.0.0.1", 0))
        return [s.getsockname()[1] for s in socks]
    finally:
        for s in socks:
            s.close()


def wait_until(cond: Callable[[], bool], limit: float = 20.0, step: float = 0.02) -> bool:
    """Poll ``cond`` (a generous bound: it is a hang guard, never a timing assertion)."""
    end = time.monotonic() + limit
    while time.monotonic() < end:
        if cond():
            return True
        time.sleep(step)
    return cond()


@pytest.fixture
def scenario() -> Scenario:
    return make_scenario(vehicle={"start": [0.0, 0.0], "start_heading": 0.0},
                         current={"north": 0.0, "east": 0.0})


@pytest.fixture
def discovery() -> list[int]:
    return free_udp_ports(3)


@pytest.fixture(params=[pytest.param("lockstep"),
                        pytest.param("realtime", marks=[pytest.mark.slow, pytest.mark.realtime])])
def pacing(request: pytest.FixtureRequest) -> str:
    """Lockstep by default (the vehicle waits for the client: no test depends on the machine's
    load); the same tests at SPEEDUP times real time run with the slow ones (CI). A test about
    real-time behaviour itself (silence, timeouts, lag) says ``REALTIME_ONLY``."""
    return str(request.param)


REALTIME_ONLY = pytest.mark.parametrize("pacing", [pytest.param("realtime", marks=pytest.mark.realtime)])


@pytest.fixture
def server(scenario: Scenario, discovery: list[int], pacing: str) -> Iterator[ImcSimServer]:
    srv = ImcSimServer(scenario, seed=3, port=0, speedup=SPEEDUP, announce_ports=discovery,
                       announce_period=0.2, client_timeout=30.0, lockstep=pacing == "lockstep")
    with srv:
        yield srv


@pytest.fixture
def backend(server: ImcSimServer, scenario: Scenario, discovery: list[int]) -> Iterator[ImcBackend]:
    be = ImcBackend("127.0.0.1", server.port, server.sim.frame, scenario.vehicle.battery,
                    announce_ports=discovery, silence_timeout=1.0, timeout=20.0,
                    seabed_depth=server.sim.world.seabed_depth, lockstep=server.lockstep)
    with be:
        be.wait_ready()
        yield be


class Peer:
    """A bare IMC peer on a plain UDP socket: sends exactly what a test says, records what comes."""

    def __init__(self, imc_id: int = PEER_ID) -> None:
        self.imc_id = imc_id
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.settimeout(0.05)
        self.port = self.sock.getsockname()[1]
        self.inbox: list[imcpy.Message] = []

    def close(self) -> None:
        self.sock.close()

    def send(self, msg: imcpy.Message, port: int, dst: int = 0xFFFF) -> None:
        msg.src, msg.dst = self.imc_id, dst
        msg.set_timestamp_now()
        self.sock.sendto(imcpy.Packet.serialize(msg), ("127.0.0.1", port))

    def send_raw(self, data: bytes, port: int) -> None:
        self.sock.sendto(data, ("127.0.0.1", port))

    def announce(self, ports: list[int]) -> None:
        a = imcpy.Announce()
        a.sys_name, a.sys_type, a.owner = "test-peer", imcpy.SystemType.CCU, 0xFFFF
        a.services = f"imc+udp://127.0.0.1:{self.port}/"
        for p in ports:
            self.send(a, p)

    def pump(self, duration: float) -> list[imcpy.Message]:
        """Receive for ``duration`` wall seconds; returns (and keeps) what arrived."""
        got: list[imcpy.Message] = []
        end = time.monotonic() + duration
        while time.monotonic() < end:
            try:
                data = self.sock.recv(65536)
            except TimeoutError:
                continue
            got.append(imcpy.Packet.deserialize(data))
        self.inbox.extend(got)
        return got

    def wait_for(self, pred: Callable[[imcpy.Message], bool], limit: float = 20.0) -> imcpy.Message:
        for m in self.inbox:
            if pred(m):
                return m
        end = time.monotonic() + limit
        while time.monotonic() < end:
            for m in self.pump(0.05):
                if pred(m):
                    return m
        raise AssertionError("expected message never arrived")


@pytest.fixture
def peer() -> Iterator[Peer]:
    p = Peer()
    yield p
    p.close()


@pytest.fixture(autouse=True)
def no_leftover_nodes() -> Iterator[None]:
    """Every IMC node a test starts is closed by its end (loop thread joined, sockets closed)."""
    import threading

    yield
    left = [t.name for t in threading.enumerate() if t.name.startswith("imc-")]
    assert not left, f"IMC node threads still running: {left}"
