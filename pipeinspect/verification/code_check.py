"""The code against the model: what ``pipeinspect verify`` checks beside the properties.

A verdict of the model checker is about the abstractions; it carries over to the tree only if
every leaf's ``update()`` does what its abstraction lists (:mod:`.conformance`) and every
input means what the properties take it to mean (:mod:`.inputs`). A tree module offers the
harnesses for that as ``conformance_subject()`` and ``input_subject()`` (the mission's are in
:mod:`pipeinspect.mission.verification_model`); a tree without them is not checked, and the
report says so. Neither sees how well a leaf flies; a module may also offer
``acceptance_flights()`` (a list of :class:`FlightResult`): the tree flown on
short scenarios and held to what it must achieve there (the mission's:
:mod:`pipeinspect.mission.acceptance`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from types import ModuleType
from typing import Any

from .conformance import ConformanceReport, check_tree
from .inputs import InputReport, check_inputs


@dataclass
class FlightResult:
    """One acceptance flight: its name, what it did not achieve (empty: it passed), a summary of the run."""

    name: str
    problems: list[str] = field(default_factory=list)
    summary: dict[str, Any] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        return not self.problems

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "ok": self.ok, "problems": self.problems, **self.summary}


@dataclass
class CodeReport:
    leaves: ConformanceReport | None
    inputs: InputReport | None
    seconds: float
    notes: list[str] = field(default_factory=list)
    flights: list[FlightResult] | None = None

    @property
    def ok(self) -> bool:
        return ((self.leaves is None or self.leaves.ok) and (self.inputs is None or self.inputs.ok)
                and all(f.ok for f in self.flights or []))

    def lines(self) -> list[str]:
        out = []
        if self.leaves is not None:
            bad = [r.leaf for r in self.leaves.leaves if r.mismatches]
            out.append(f"leaves against their abstractions: {len(self.leaves.leaves)} leaves, {self.leaves.ticks} ticks: "
                       + ("all conform" if not bad else f"DO NOT CONFORM: {', '.join(bad)}"))
            out += [f"  {m}" for m in self.leaves.first_mismatches(3)]
        if self.inputs is not None:
            keys = sorted({m.key for m in self.inputs.mismatches})
            verdict = "all as meant" if self.inputs.ok else f"WRONG: {', '.join(keys) or 'the leaves raised'}"
            out.append(f"inputs against their meanings: {len(self.inputs.true_counts)} inputs, {self.inputs.ticks} ticks: "
                       + verdict)
            out += [f"  {m}" for m in self.inputs.mismatches[:3]]
            if self.inputs.raised is not None:
                out.append(f"  the topics2bb leaves raised at {self.inputs.raised}")
        if self.flights is not None:
            bad = [f.name for f in self.flights if not f.ok]
            out.append(f"acceptance flights: {len(self.flights)} flown: "
                       + ("all as expected" if not bad else f"FAILED: {', '.join(bad)}"))
            out += [f"  {f.name}: {p}" for f in self.flights for p in f.problems]
        return out + [f"note: {n}" for n in self.notes]

    def to_json(self) -> dict[str, Any]:
        data: dict[str, Any] = {"ok": self.ok, "seconds": round(self.seconds, 3), "notes": self.notes}
        if self.leaves is not None:
            data["leaves"] = {"ok": self.leaves.ok, "leaves": len(self.leaves.leaves), "ticks": self.leaves.ticks,
                              "mismatches": [str(m) for m in self.leaves.first_mismatches(20)]}
        if self.inputs is not None:
            data["inputs"] = {"ok": self.inputs.ok, "inputs": sorted(self.inputs.true_counts), "ticks": self.inputs.ticks,
                              "unexercised": self.inputs.unexercised(),
                              "mismatches": [str(m) for m in self.inputs.mismatches], "raised": self.inputs.raised}
        if self.flights is not None:
            data["flights"] = [f.to_json() for f in self.flights]
        return data


def check_code(module: ModuleType, ticks: int, seed: int = 0, flights: bool = True) -> CodeReport:
    """Conformance (``ticks`` random ticks per leaf, after the exhaustive part), the inputs'
    meanings (``ticks`` observations) and (``flights``) the acceptance flights, with what ``module`` offers."""
    t0 = time.perf_counter()
    notes = []
    leaves = inputs = None
    conformance_subject = getattr(module, "conformance_subject", None)
    if conformance_subject is not None:
        root, env, harness = conformance_subject()
        leaves = check_tree(root, env, harness, n_random=ticks, seed=seed)
    else:
        notes.append(f"{module.__name__} has no conformance_subject(): the leaves were not checked against their abstractions")
    input_subject = getattr(module, "input_subject", None)
    if input_subject is not None:
        harness, meanings = input_subject()
        inputs = check_inputs(harness, meanings, n=ticks, seed=seed)
        if inputs.raised is None and inputs.unexercised():
            notes.append(f"inputs whose meaning never changed in the check (weakly checked): {inputs.unexercised()}")
    else:
        notes.append(f"{module.__name__} has no input_subject(): the inputs were not checked against their meanings")
    flown = None
    offered = getattr(module, "acceptance_flights", None)
    if flights and offered is not None:
        try:
            flown = list(offered())
        except Exception as err:  # the tree module's own flights broke: a finding, not verify's crash
            flown = [FlightResult("acceptance_flights", [f"raised {type(err).__name__}: {err}"])]
    elif flights:
        notes.append(f"{module.__name__} has no acceptance_flights(): the tree was not flown")
    return CodeReport(leaves, inputs, time.perf_counter() - t0, notes, flown)
