"""A mission leaf's blackboard reads and writes: straight to the storage, with the client's rules."""

from __future__ import annotations

from types import SimpleNamespace
from typing import Any

import pytest
from py_trees.blackboard import Blackboard, Client
from py_trees.common import Access, Status

from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.base import MissionLeaf

NAMESPACE = "/leaf_blackboard_test"


class Probe(MissionLeaf):
    READS = (keys.NOW,)
    WRITES = (keys.PHASE,)

    def update(self) -> Status:
        return Status.SUCCESS


def probe() -> Probe:
    ctx: Any = SimpleNamespace(namespace=NAMESPACE)
    return Probe("probe", ctx)


def client(key: str, access: Access) -> Client:
    c = Client(name="other", namespace=NAMESPACE)
    c.register_key(key, access=access)
    return c


def test_reads_and_writes_are_those_of_the_blackboard() -> None:
    leaf = probe()
    Blackboard.storage.pop(f"{NAMESPACE}/{keys.NOW}", None)
    assert leaf.get(keys.NOW, "unset") == "unset"  # not written yet: the default
    client(keys.NOW, Access.WRITE).set(keys.NOW, 12.5)
    assert leaf.get(keys.NOW) == 12.5
    leaf.set(keys.PHASE, "track")
    assert client(keys.PHASE, Access.READ).get(keys.PHASE) == "track"


def test_an_undeclared_write_is_refused_as_the_client_refuses_it() -> None:
    leaf = probe()
    with pytest.raises(AttributeError, match="write access"):
        leaf.set(keys.NOW, 1.0)  # declared as read only
    with pytest.raises(AttributeError):
        leaf.set(keys.TRACKER, None)  # not declared at all


def test_with_the_activity_stream_on_every_access_is_in_it() -> None:
    leaf = probe()
    client(keys.NOW, Access.WRITE).set(keys.NOW, 3.0)
    Blackboard.enable_activity_stream(maximum_size=100)
    try:
        leaf.set(keys.PHASE, "inspect")
        assert leaf.get(keys.NOW) == 3.0
        assert Blackboard.activity_stream is not None
        mine = [(item.key, item.activity_type) for item in Blackboard.activity_stream.data
                if item.client_name == "probe"]
    finally:
        Blackboard.disable_activity_stream()
    assert [k for k, _ in mine] == [f"{NAMESPACE}/{keys.PHASE}", f"{NAMESPACE}/{keys.NOW}"]
    assert client(keys.PHASE, Access.READ).get(keys.PHASE) == "inspect"
