"""The base of every mission leaf: blackboard access declared per class, an abstraction for the model checker."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any, ClassVar

import py_trees
from py_trees.blackboard import Blackboard
from py_trees.common import Access, Status

from pipeinspect.mission import keys
from pipeinspect.mission.context import MissionContext
from pipeinspect.verification.abstraction import LeafAbstraction, Outcome, Value, Variable

PHASES: tuple[Value, ...] = tuple(p.value for p in keys.Phase)
STATUSES: tuple[Value, ...] = ("none", *(s.value for s in keys.Status))
BOOL: tuple[Value, ...] = (False, True)

# The abstract blackboard: the variables leaves write, with their finite domains.
PHASE_VAR = Variable(keys.PHASE, PHASES, keys.Phase.SEARCH.value)
STATUS_VAR = Variable(keys.STATUS, STATUSES, "none")
FAILSAFE_VAR = Variable(keys.FAILSAFE_FIRED, BOOL, False)
REVERSED_VAR = Variable(keys.REVERSED, BOOL, False)
PIPE_LOST_VAR = Variable(keys.PIPE_LOST, BOOL, True)


class MissionLeaf(py_trees.behaviour.Behaviour):
    """A leaf with declared blackboard keys (``READS``/``WRITES``) and a model abstraction."""

    READS: ClassVar[tuple[str, ...]] = ()
    WRITES: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name)
        self.ctx = ctx
        self.bb = self.attach_blackboard_client(name=name, namespace=ctx.namespace)
        for key in self.READS:
            self.bb.register_key(key, access=Access.READ)
        for key in self.WRITES:
            self.bb.register_key(key, access=Access.WRITE)
        # Leaves read and write the blackboard several times a tick, and the client's checks are
        # static (which keys, which access): they were done here, by the registration, so a
        # declared key's read or write is one dict operation on its storage name.
        self._storage_name = {key: str(self.bb.remappings[Blackboard.absolute_name(self.bb.namespace, key)])
                              for key in (*self.READS, *self.WRITES)}

    def get(self, key: str, default: Any = None) -> Any:
        """The value of a declared key (``default`` before its first write)."""
        name = self._storage_name.get(key)
        if name is None or Blackboard.activity_stream is not None:  # the client's path: it checks and logs
            try:
                return self.bb.get(key)
            except KeyError:  # not written yet (e.g. no vehicle report so far)
                return default
        return Blackboard.storage.get(name, default)

    def set(self, key: str, value: Any) -> None:
        """Write a key declared in ``WRITES`` (any other raises, as the blackboard client does)."""
        if key not in self.WRITES or Blackboard.activity_stream is not None:
            self.bb.set(key, value, overwrite=True)
            return
        Blackboard.storage[self._storage_name[key]] = value

    # -- model ---------------------------------------------------------------------------
    def abstraction(self) -> LeafAbstraction:
        return LeafAbstraction(reads=self.model_reads(), writes=self.model_writes(), outcomes=self.model_outcomes)

    def model_reads(self) -> tuple[str, ...]:
        return ()

    def model_writes(self) -> tuple[Variable, ...]:
        return ()

    def model_outcomes(self, values: Mapping[str, Value]) -> Sequence[Outcome]:
        return [(Status.SUCCESS, {})]
