"""Runtime monitors: the property language evaluated on a run's finite trace of tree snapshots.

Semantics (3-valued, sound for every infinite continuation of the run):

* ``violated``  — the trace is a *bad prefix*: evaluating the property with every unknown future
  value optimistic (true) still gives false, so no continuation can satisfy it
  (e.g. ``G(batteryLow -> stationKeepingTask.active)`` after a tick with battery low and
  station keeping not ticked).
* ``satisfied`` — a *good prefix*: even with every unknown future value false it holds
  (e.g. ``F status = m_station`` once ``status = m_station`` was seen).
* ``pending``   — neither (e.g. ``G p`` that has held so far, ``F p`` not yet seen).

Only ``violated`` is reported by ``violations()``, with the first tick at which the prefix
became bad. A snapshot maps ``node.active``/``node.status`` and variable names to values.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping, Sequence
from dataclasses import dataclass

import py_trees

from .abstraction import Value
from .counterexample import real_tree_snapshot
from .ltl import Atom, atoms, evaluate_prefix, prefix_verdict
from .properties import Property, parse_properties


@dataclass(frozen=True)
class Violation:
    """A property violated by the observed run, first at ``tick``."""

    name: str
    formula: str
    tick: int

    def to_json(self) -> dict[str, object]:
        return {"name": self.name, "formula": self.formula, "tick": self.tick}


class Monitor:
    """``Monitor(properties)``; ``observe(snapshot)`` per tick; ``violations()`` at the end."""

    def __init__(self, properties: Sequence[Property] | str) -> None:
        self.properties = parse_properties(properties, "monitor") if isinstance(properties, str) else list(properties)
        self._names = sorted({a.name for p in self.properties for a in atoms(p.formula)})
        self._trace: list[dict[str, Value]] = []

    def observe(self, snapshot: Mapping[str, Value]) -> None:
        """Record one tick's snapshot (only the names the properties use are kept)."""
        missing = [n for n in self._names if n not in snapshot]
        if missing:
            raise KeyError(f"snapshot lacks {missing[:5]} used by the monitored properties")
        self._trace.append({n: snapshot[n] for n in self._names})

    @property
    def ticks(self) -> int:
        return len(self._trace)

    def verdicts(self) -> dict[str, str]:
        """``violated`` / ``satisfied`` / ``pending`` per property (``pending`` for an empty trace)."""
        if not self._trace:
            return {p.name: "pending" for p in self.properties}
        return {p.name: prefix_verdict(p.formula, self._trace) for p in self.properties}

    def violations(self) -> list[Violation]:
        """The violated properties, each with the first tick whose prefix is bad."""
        out = []
        columns: dict[Atom, list[bool]] = {}

        def column(atom: Atom) -> list[bool]:  # properties share atoms: each is evaluated on the trace once
            if atom not in columns:
                columns[atom] = [atom.holds(s) for s in self._trace]
            return columns[atom]

        for p in self.properties:
            if not self._trace or evaluate_prefix(p.formula, self._trace, beyond=True, column=column):
                continue
            lo, hi = 1, len(self._trace)  # bad prefixes are closed under extension: binary search
            while lo < hi:
                mid = (lo + hi) // 2
                if evaluate_prefix(p.formula, self._trace[:mid], beyond=True, column=_prefix_of(column, mid)):
                    lo = mid + 1
                else:
                    hi = mid
            out.append(Violation(p.name, p.text, lo - 1))
        return out


def _prefix_of(column: Callable[[Atom], list[bool]], n: int) -> Callable[[Atom], list[bool]]:
    return lambda atom: column(atom)[:n]


class TickRecorder(py_trees.visitors.VisitorBase):
    """A py_trees visitor (``BehaviourTree.visitors.append``) recording the nodes ticked in a tick."""

    def __init__(self) -> None:
        super().__init__(full=False)
        self.active: set[str] = set()

    def initialise(self) -> None:
        self.active = set()

    def run(self, behaviour: py_trees.behaviour.Behaviour) -> None:
        self.active.add(behaviour.name)


def tick_and_snapshot(root: py_trees.behaviour.Behaviour, variables: Mapping[str, Value]) -> dict[str, Value]:
    """Tick ``root`` once (like ``tick_once``) and return the snapshot (``variables`` read after)."""
    active = {node.name for node in root.tick()}
    return real_tree_snapshot(root, active, variables)


def snapshot(
    root: py_trees.behaviour.Behaviour, active: Iterable[str], variables: Mapping[str, Value]
) -> dict[str, Value]:
    """The snapshot of a tree just ticked, given the names of the nodes ticked (e.g. a TickRecorder)."""
    return real_tree_snapshot(root, set(active), variables)
