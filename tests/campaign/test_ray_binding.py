"""``--engine ray`` without ``--address``: the local Ray node binds loopback only, or is refused."""

from __future__ import annotations

import contextlib
import os
import socket
from collections.abc import Iterator
from typing import Any

import pytest

from pipeinspect.campaign import engines
from pipeinspect.campaign.engines import RayEngine
from pipeinspect.campaign.listening import listeners
from pipeinspect.config.errors import ConfigError

ray = pytest.importorskip("ray")


@pytest.fixture
def no_ray() -> Iterator[None]:
    if ray.is_initialized():
        ray.shutdown()
    yield
    if ray.is_initialized():
        ray.shutdown()


def test_listeners_sees_this_process_sockets() -> None:
    with socket.socket() as a, socket.socket(socket.AF_INET6) as b, \
            socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as c:
        a.bind(("127.0.0.1", 0))
        a.listen()
        b.bind(("::", 0))
        b.listen()
        c.bind(("0.0.0.0", 0))
        found = listeners()
        if found is None:
            pytest.skip("no /proc here")
        by_port = {(x.proto, x.port): x for x in found}
        assert by_port[("tcp", a.getsockname()[1])].loopback
        assert not by_port[("tcp", b.getsockname()[1])].loopback
        assert not by_port[("udp", c.getsockname()[1])].loopback


def test_local_ray_node_listens_on_loopback_only(no_ray: None) -> None:
    from ray._private import ray_constants

    before, env_before = ray_constants.ENABLE_RAY_CLUSTER, os.environ.get(engines.RAY_CLUSTER_ENV)
    RayEngine(workers=1)._start_local(ray)
    try:
        found = listeners()
        if found is None:
            pytest.skip("no /proc here")
        names = {x.process for x in found}
        assert "gcs_server" in names and "raylet" in names, names  # the check sees Ray's servers
        assert [str(x) for x in found if not x.loopback] == []

        @ray.remote
        def add(a: int, b: int) -> int:
            return a + b

        assert ray.get(add.remote(2, 3)) == 5  # and the node works
    finally:
        ray.shutdown()
    assert ray_constants.ENABLE_RAY_CLUSTER == before  # the switch is Ray's again after start-up
    assert os.environ.get(engines.RAY_CLUSTER_ENV) == env_before


def test_a_ray_that_binds_every_interface_is_refused(no_ray: None, monkeypatch: pytest.MonkeyPatch) -> None:
    from ray._private import services

    if services.get_node_ip_address() in ("127.0.0.1", "::1"):
        pytest.skip("this host has no address but loopback: Ray cannot bind beyond it")

    @contextlib.contextmanager
    def ray_default(_constants: Any) -> Iterator[None]:  # Ray as it starts without the switch
        yield

    monkeypatch.setattr(engines, "_loopback_node", ray_default)
    with pytest.raises(ConfigError, match="listens beyond loopback.*--engine local.*--allow-remote"):
        RayEngine(workers=1)._start_local(ray)
    assert not ray.is_initialized()
