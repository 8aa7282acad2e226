"""Mutation analysis: is each mutant killed by a property (model checking), by the conformance
test or by the inputs' check?

A mutant is *killed* when a property that holds on the original tree is violated on the mutant
(with a counterexample that replays on the mutated real tree, or is reported as a model/tree
mismatch), when the mutated tree's leaves do not conform to their abstractions, or when an
input its leaves compute does not mean what it should. A mutant whose model cannot be built at
all is killed with that error as its verdict.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

from .abstraction import Value
from .conformance import check_tree
from .counterexample import replay
from .inputs import InputMeaning, check_inputs
from .model import ModelError, build_model
from .mutants import Mutant, Mutation
from .properties import Property, resolve_absent_nodes

Subject = Callable[[Mutation | None], tuple[Any, Any, Callable[[], Any]]]
ConformanceSubject = Callable[[Mutation | None], tuple[Any, Any, Any]]
InputSubject = Callable[[Mutation | None], tuple[Any, Sequence[InputMeaning]]]


@dataclass
class CounterexampleInfo:
    property: str
    ticks: int
    seconds: float
    replay: str  # "reproduced" or "mismatch: …"


@dataclass
class KillResult:
    mutant: Mutant
    killed_by: list[str] = field(default_factory=list)  # property names, "conformance", "inputs", "model error"
    notes: list[str] = field(default_factory=list)
    counterexamples: list[CounterexampleInfo] = field(default_factory=list)
    conformance: str = ""
    inputs: str = ""
    seconds: float = 0.0

    @property
    def killed(self) -> bool:
        return bool(self.killed_by)


def original_variables(subject: Subject) -> dict[str, Value]:
    """Initial values of every model variable of the unmutated tree."""
    root, env, _ = subject(None)
    model = build_model(root, env)
    return {v.name: v.initial for v in model.layout.variables}


def evaluate(
    mutant: Mutant,
    subject: Subject,
    properties: Sequence[Property],
    initial_values: dict[str, Value],
    conformance_subject: ConformanceSubject | None = None,
    n_conformance: int = 300,
    backend: str = "storm",
    always_conformance: bool = False,
    input_subject: InputSubject | None = None,
) -> KillResult:
    """Model-check ``mutant`` against ``properties`` (all hold on the original); test its leaves'
    conformance when no property kills it (or ``always_conformance``), then its inputs'
    meanings when nothing has killed it yet."""
    t0 = time.perf_counter()
    res = KillResult(mutant)
    try:
        root, env, make_tree = subject(mutant.apply)
        model = build_model(root, env)
    except ModelError as err:
        res.killed_by.append("model error")
        res.notes.append(str(err))
        res.seconds = time.perf_counter() - t0
        return res
    props, res.notes = resolve_absent_nodes(properties, model.layout.observables(), initial_values)
    if backend == "storm":
        from . import storm

        report = storm.check(model, props)
    else:
        from . import smv_symbolic

        report = smv_symbolic.check(root, env, props, model=model)
    for r in report.properties:
        if r.holds:
            continue
        res.killed_by.append(r.name)
        cex = r.counterexample
        assert cex is not None, r.name
        rep = replay(cex, make_tree)
        verdict = "reproduced" if rep.reproduced else "mismatch: " + "; ".join(rep.mismatches[:2])
        res.counterexamples.append(CounterexampleInfo(r.name, len(cex.steps), r.seconds, verdict))
    if conformance_subject is not None and (always_conformance or not res.killed_by):
        croot, cenv, harness = conformance_subject(mutant.apply)
        conf = check_tree(croot, cenv, harness, n_random=n_conformance)
        if not conf.ok:
            res.killed_by.append("conformance")
            res.conformance = str(conf.first_mismatches(1)[0])
    if input_subject is not None and (always_conformance or not res.killed_by):
        harness, meanings = input_subject(mutant.apply)
        inputs = check_inputs(harness, meanings, n=n_conformance * 2)
        if not inputs.ok:
            res.killed_by.append("inputs")
            res.inputs = str(inputs.mismatches[0])
    res.seconds = time.perf_counter() - t0
    return res


def table(results: Sequence[KillResult]) -> str:
    """One line per mutant: killed or SURVIVED, and by what."""
    lines = []
    for r in results:
        what = ", ".join(r.killed_by) if r.killed else "SURVIVED"
        lines.append(f"{r.mutant.name:<40} {'killed ' if r.killed else 'ALIVE  '} {r.seconds:6.2f} s  {what}")
    killed = sum(r.killed for r in results)
    lines.append(f"kill rate: {killed}/{len(results)} = {100.0 * killed / max(len(results), 1):.0f} %")
    return "\n".join(lines)
