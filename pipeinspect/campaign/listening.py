"""Which TCP/UDP sockets this process and its descendants listen on (Linux ``/proc``).

Used to check that a local Ray node binds loopback only: Ray starts its GCS, raylet and agents
as child processes, so their sockets are found by walking the process tree from this one.
"""

from __future__ import annotations

import ipaddress
import os
import sys
from dataclasses import dataclass
from pathlib import Path

PROC = Path("/proc")
TCP_LISTEN = "0A"  # include/net/tcp_states.h
UDP_UNCONNECTED = "07"  # a bound UDP socket is TCP_CLOSE in /proc/net/udp


@dataclass(frozen=True)
class Listener:
    """One bound socket: its address, port, protocol and the process that holds it."""

    address: str
    port: int
    proto: str
    pid: int
    process: str

    @property
    def loopback(self) -> bool:
        ip = ipaddress.ip_address(self.address)
        mapped = ip.ipv4_mapped if isinstance(ip, ipaddress.IPv6Address) else None
        return (mapped or ip).is_loopback

    def __str__(self) -> str:
        host = f"[{self.address}]" if ":" in self.address else self.address
        return f"{self.process} (pid {self.pid}) {self.proto} {host}:{self.port}"


def _hex_address(text: str) -> tuple[str, int]:
    """``/proc/net/tcp``'s ``0100007F:1F90``: the address as 32-bit words in host byte order."""
    addr, port = text.split(":")
    raw = bytes.fromhex(addr)
    words = b"".join(raw[i:i + 4][::-1] for i in range(0, len(raw), 4)) if sys.byteorder == "little" else raw
    return str(ipaddress.ip_address(words)), int(port, 16)


def _descendants(root: int) -> set[int]:
    children: dict[int, list[int]] = {}
    for entry in PROC.iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / "stat").read_text()
        except OSError:  # the process ended meanwhile
            continue
        ppid = int(stat.rsplit(")", 1)[1].split()[1])  # the name in parentheses may hold spaces
        children.setdefault(ppid, []).append(int(entry.name))
    found, todo = {root}, [root]
    while todo:
        for child in children.get(todo.pop(), []):
            if child not in found:
                found.add(child)
                todo.append(child)
    return found


def _socket_owners(pids: set[int]) -> dict[int, tuple[int, str]]:
    owners: dict[int, tuple[int, str]] = {}
    for pid in pids:
        fd_dir = PROC / str(pid) / "fd"
        try:
            name = (PROC / str(pid) / "comm").read_text().strip()
            fds = list(fd_dir.iterdir())
        except OSError:
            continue
        for fd in fds:
            try:
                target = os.readlink(fd)
            except OSError:
                continue
            if target.startswith("socket:["):
                owners[int(target[8:-1])] = (pid, name)
    return owners


def listeners(root: int | None = None) -> list[Listener] | None:
    """The sockets listening (TCP) or bound (UDP) in ``root``'s process tree (default: this
    process); None where ``/proc`` cannot tell (not Linux)."""
    if not (PROC / "net" / "tcp").exists():
        return None
    owners = _socket_owners(_descendants(os.getpid() if root is None else root))
    found: list[Listener] = []
    for proto, state in (("tcp", TCP_LISTEN), ("tcp6", TCP_LISTEN), ("udp", UDP_UNCONNECTED),
                         ("udp6", UDP_UNCONNECTED)):
        try:
            lines = (PROC / "net" / proto).read_text().splitlines()[1:]
        except OSError:
            continue
        for line in lines:
            cols = line.split()
            if len(cols) < 10 or cols[3] != state or int(cols[9]) not in owners:
                continue
            address, port = _hex_address(cols[1])
            pid, name = owners[int(cols[9])]
            found.append(Listener(address, port, proto.rstrip("6"), pid, name))
    return found
