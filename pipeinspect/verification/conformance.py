"""Conformance of leaves to their abstractions: the real ``update()`` against ``model_outcomes()``.

Every verdict of the model checker assumes that each leaf's abstraction over-approximates the
leaf: for every valuation of the model variables, the status the real leaf returns and the
model variables it leaves behind are one of the outcomes its abstraction lists. This module
checks exactly that, generically over whatever leaves a tree has:

* **exhaustive**: every valuation of the variables a leaf declares it reads (``reads``), on a
  freshly (re)initialised leaf and again on a leaf that has already run one tick (so the
  "already commanded" state of a maneuver is covered); every other model variable random;
* **random histories**: runs of consecutive ticks with random valuations of *all* model
  variables (an undeclared read shows up as a mismatch), random preemptions (``stop(INVALID)``,
  as a composite does) between ticks, at least ``n_random`` ticks per leaf.

Concretisation — turning an abstract valuation into the real inputs of ``update()`` — is the
tree owner's: a :class:`Harness` writes the blackboard (and whatever world the leaf reads) so
the abstract valuation holds, and reads the model variables back after the tick.
"""

from __future__ import annotations

import contextlib
import itertools
import random
import signal
import threading
import time
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Protocol

import py_trees
from py_trees.common import Status

from .abstraction import EnvInput, LeafAbstraction, Value, Variable
from .model import CompiledTree

EXHAUSTIVE_LIMIT = 4096  # read valuations enumerated per leaf (beyond: random only)


class Harness(Protocol):
    """Concretisation of abstract valuations for one real tree."""

    def prepare(self, rng: random.Random, fresh: bool) -> None:
        """Advance/randomise the concrete context (clock, pose, detections …) before a tick;
        ``fresh``: the leaf starts a new history (it was just (re)initialised)."""

    def concretise(self, leaf: py_trees.behaviour.Behaviour, values: Mapping[str, Value]) -> None:
        """Make the real inputs of ``leaf`` agree with the abstract ``values`` (every model variable)."""

    def read(self, names: Sequence[str]) -> dict[str, Value]:
        """The abstract values of the model variables ``names`` now (after the tick)."""

    # Optional: ``command_problems(leaf) -> list[str]``, what was wrong with what ``leaf`` did during
    # the tick beyond its abstraction (the maneuvers it commanded, a decision the model leaves free);
    # ``flight_problems(leaf) -> list[str]``, what was wrong when the harness flew ``leaf`` through a
    # whole scripted task after its ticks (its state and the blackboard put back afterwards).


@dataclass
class Mismatch:
    """The real leaf did something its abstraction does not list."""

    leaf: str
    values: dict[str, Value]
    real_status: str
    real_updates: dict[str, Value]
    abstract: list[tuple[str, dict[str, Value]]]
    history: int  # ticks the leaf had run since its last (re)initialisation
    command: str = ""  # what was wrong beyond the abstraction (the harness's ``command_problems``)

    def __str__(self) -> str:
        ins = ", ".join(f"{k}={_fmt(v)}" for k, v in self.values.items())
        if self.real_status == "flight":
            return f"leaf '{self.leaf}' in a scripted flight: {self.command}"
        if self.command:
            return f"leaf '{self.leaf}' at {{{ins}}} (tick {self.history + 1} since initialise): {self.command}"
        ups = ", ".join(f"{k}={_fmt(v)}" for k, v in self.real_updates.items()) or "no change"
        outs = "; ".join(f"{s} {u or ''}".strip() for s, u in self.abstract)
        return (f"leaf '{self.leaf}' at {{{ins}}} (tick {self.history + 1} since initialise): real update() gave "
                f"{self.real_status} with {ups}; its abstraction allows only: {outs}")


@dataclass
class LeafReport:
    leaf: str
    ticks: int
    exhaustive: int
    mismatches: list[Mismatch] = field(default_factory=list)


@dataclass
class ConformanceReport:
    leaves: list[LeafReport]

    @property
    def ok(self) -> bool:
        return all(not r.mismatches for r in self.leaves)

    @property
    def ticks(self) -> int:
        return sum(r.ticks for r in self.leaves)

    def first_mismatches(self, k: int = 5) -> list[Mismatch]:
        return [m for r in self.leaves for m in r.mismatches][:k]


def _fmt(v: Value) -> str:
    return ("1" if v else "0") if isinstance(v, bool) else str(v)


def check_tree(
    root: py_trees.behaviour.Behaviour,
    environment: Sequence[EnvInput],
    harness: Harness,
    n_random: int = 10_000,
    seed: int = 0,
    max_mismatches: int = 20,
    only: Sequence[str] | None = None,
) -> ConformanceReport:
    """Check every leaf of ``root`` (or those named in ``only``), ticked one by one through ``harness``."""
    compiled = CompiledTree(root, environment)  # validates the abstractions, gives the domains
    lay = compiled.layout
    variables: list[Variable] = list(lay.variables)
    leaves = [n for n in root.iterate() if n.name in compiled.abstractions and (only is None or n.name in only)]
    reports = []
    for k, leaf in enumerate(leaves):
        rng = random.Random(seed * 7919 + k)
        reports.append(_check_leaf(leaf, compiled.abstractions[leaf.name], variables, harness, rng, n_random,
                                   max_mismatches))
    return ConformanceReport(reports)


def _check_leaf(
    leaf: py_trees.behaviour.Behaviour,
    abst: LeafAbstraction,
    variables: list[Variable],
    harness: Harness,
    rng: random.Random,
    n_random: int,
    max_mismatches: int,
) -> LeafReport:
    domains = {v.name: tuple(v.domain) for v in variables}
    bb_names = [v.name for v in variables if not isinstance(v, EnvInput)]
    report = LeafReport(leaf.name, 0, 0)
    command_problems = getattr(harness, "command_problems", None)

    def random_values() -> dict[str, Value]:
        return {v.name: rng.choice(domains[v.name]) for v in variables}

    def tick(values: dict[str, Value], history: int) -> None:
        try:
            harness.prepare(rng, history == 0)
            harness.concretise(leaf, values)
            for _ in leaf.tick():
                pass
        except Exception as err:  # the code under check raised: a finding about it, not a failure of the check
            report.ticks += 1
            report.mismatches.append(Mismatch(leaf.name, dict(values), "raised", {}, [], history,
                                              f"it raised {raised_where(err)}"))
            raise _LeafRaised from err
        report.ticks += 1
        after = harness.read(bb_names)
        outs = list(abst.outcomes({r: values[r] for r in abst.reads}))
        status = leaf.status
        problems = command_problems(leaf) if command_problems is not None else []
        listed = any(s == status and all(after[w] == ups.get(w, values[w]) for w in bb_names) for s, ups in outs)
        if listed and not problems:
            return
        if len(report.mismatches) < max_mismatches:
            changed = {w: after[w] for w in bb_names if after[w] != values[w]}
            report.mismatches.append(Mismatch(leaf.name, dict(values), status.name, changed,
                                              [(s.name, dict(u)) for s, u in outs], history,
                                              "; ".join(problems) if listed else ""))

    def fresh() -> None:
        if leaf.status != Status.INVALID:
            try:
                leaf.stop(Status.INVALID)
            except Exception as err:
                report.mismatches.append(Mismatch(leaf.name, {}, "raised", {}, [], 0, f"stopping it raised {raised_where(err)}"))
                raise _LeafRaised from err

    flight_problems = getattr(harness, "flight_problems", None)
    try:
        with deadline():
            _tick_histories(leaf, abst, domains, report, rng, n_random, tick, fresh, random_values)
            fresh()
            if flight_problems is not None:
                try:
                    flown = flight_problems(leaf)
                except Exception as err:
                    flown = [f"it raised {raised_where(err)}"]
                if flown and len(report.mismatches) < max_mismatches:
                    report.mismatches.append(Mismatch(leaf.name, {}, "flight", {}, [], 0, "; ".join(flown)))
    except _LeafRaised:
        return report  # the leaf's state is whatever the exception left: its check ends here
    return report


class _LeafRaised(Exception):
    pass


CHECK_DEADLINE = 60.0  # s for all the ticks of one leaf's check (a fraction of a second as a rule): past it, one never ended


class TickOverran(Exception):
    """The code under check did not return in time (an endless loop, a wait that never ends)."""


@contextlib.contextmanager
def deadline(seconds: float | None = None) -> Iterator[None]:
    """Raise :class:`TickOverran` wherever the code is after ``seconds`` (default CHECK_DEADLINE).

    SIGALRM, so the main thread only (elsewhere there is no limit). An alarm already set (pytest-timeout's, a
    campaign task's) is put back as it was, less the time spent here; one due sooner is left alone."""
    seconds = CHECK_DEADLINE if seconds is None else seconds
    if threading.current_thread() is not threading.main_thread() or not hasattr(signal, "setitimer"):
        yield
        return

    def overran(_signum: int, _frame: object) -> None:
        raise TickOverran(f"no return within {seconds:g} s")

    outer_handler = signal.signal(signal.SIGALRM, overran)
    outer_delay, outer_interval = signal.setitimer(signal.ITIMER_REAL, seconds)
    t0 = time.monotonic()
    if 0.0 < outer_delay <= seconds:  # the outer alarm comes first: it stays in charge
        signal.setitimer(signal.ITIMER_REAL, outer_delay, outer_interval)
        signal.signal(signal.SIGALRM, outer_handler)
        yield
        return
    try:
        yield
    finally:
        signal.setitimer(signal.ITIMER_REAL, 0.0)
        signal.signal(signal.SIGALRM, outer_handler)
        if outer_delay > 0.0:
            signal.setitimer(signal.ITIMER_REAL, max(outer_delay - (time.monotonic() - t0), 1e-3), outer_interval)


def raised_where(err: BaseException) -> str:
    """``TypeError: message (actions.py:123 in update)``: the exception and the innermost frame that raised it."""
    frames = [f for f in traceback.extract_tb(err.__traceback__) if f.filename != __file__]  # not the deadline's handler
    where = f" ({Path(frames[-1].filename).name}:{frames[-1].lineno} in {frames[-1].name})" if frames else ""
    return f"{type(err).__name__}: {err}{where}"


def _tick_histories(leaf: py_trees.behaviour.Behaviour, abst: LeafAbstraction, domains: dict[str, tuple[Value, ...]],
                    report: LeafReport, rng: random.Random, n_random: int, tick: Callable[[dict[str, Value], int], None],
                    fresh: Callable[[], None], random_values: Callable[[], dict[str, Value]]) -> None:
    """Every combination of the leaf's reads (fresh and warm), then ``n_random`` ticks of random histories."""
    combos = list(itertools.islice(itertools.product(*[domains[r] for r in abst.reads]), EXHAUSTIVE_LIMIT + 1))
    if len(combos) <= EXHAUSTIVE_LIMIT:
        for combo in combos:
            for warm in (False, True):
                fresh()
                if warm:  # one tick first: a maneuver leaf has commanded, a timer has started
                    tick(random_values(), 0)
                    if leaf.status != Status.RUNNING:
                        fresh()
                values = random_values()
                values.update(zip(abst.reads, combo, strict=True))
                tick(values, 1 if warm and leaf.status == Status.RUNNING else 0)
                report.exhaustive += 1
    history = 0
    fresh()
    start = report.ticks
    while report.ticks - start < n_random:
        if leaf.status != Status.RUNNING or rng.random() < 0.2:
            fresh()  # a leaf that finished is re-initialised on its next tick; a RUNNING one may be preempted
            history = 0
        tick(random_values(), history)
        history += 1
