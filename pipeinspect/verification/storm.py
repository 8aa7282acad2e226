"""Storm backend (stormpy): the explicit model as an MDP, LTL checked as ``Pmin=? [phi]``.

Every transition of the model is its own action with probability 1, so the minimum over all
schedulers of the probability of ``phi`` is 1 exactly when every path satisfies ``phi`` and 0
otherwise. Counterexamples come from ``lasso.find_lasso`` on the same explicit graph (Storm's
LTL schedulers have memory and are not turned into witnesses), and are checked to violate the
property with the exact lasso semantics.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from typing import Any

import numpy as np

from .counterexample import from_lasso
from .lasso import find_lasso, prop_mask, split_fairness
from .ltl import Atom, Binary, Const, Formula, Unary, check_names, evaluate_lasso
from .model import Model
from .properties import Property, checked_text
from .result import PropertyResult, Report

TOLERANCE = 1e-6


def storm_formula(f: Formula, label: dict[Atom, str]) -> str:
    """Storm's LTL syntax (no ``->``: ``a -> b`` is written ``!a | b``)."""
    if isinstance(f, Const):
        return "true" if f.value else "false"
    if isinstance(f, Atom):
        return f'"{label[f]}"'
    if isinstance(f, Unary):
        return f"{f.op}({storm_formula(f.arg, label)})"
    assert isinstance(f, Binary)
    a, b = storm_formula(f.left, label), storm_formula(f.right, label)
    if f.op == "->":
        return f"(!({a}) | ({b}))"
    if f.op == "R":
        return f"!((!({a})) U (!({b})))"
    return f"(({a}) {f.op} ({b}))"


def build_mdp(model: Model, masks: dict[str, np.ndarray]) -> object:
    """The stormpy sparse MDP of ``model`` with one label per mask (name -> states where it holds)."""
    import stormpy.datastructures as ds
    import stormpy.models as sm

    n = model.n_states
    m = model.n_transitions
    builder = ds.SparseMatrixBuilder(
        rows=m, columns=n, entries=m, force_dimensions=False, has_custom_row_grouping=True, row_groups=n
    )
    rows = np.arange(m, dtype=np.int64)
    builder.add_next_values(rows.tolist(), model.targets.tolist(), [1.0] * m, model.offsets[:-1].tolist())
    matrix = builder.build()
    labeling = sm.StateLabeling(n)
    labeling.add_label("init")
    labeling.set_states("init", ds.BitVector(n, list(model.initial)))
    for name, mask in masks.items():
        labeling.add_label(name)
        labeling.set_states(name, ds.BitVector(n, np.flatnonzero(mask).tolist()))
    components = sm.SparseModelComponents(transition_matrix=matrix, state_labeling=labeling)
    return sm.SparseMdp(components)


def label_propositions(model: Model, f: Formula, labels: dict[bytes, str], masks: dict[str, np.ndarray],
                       cache: dict[Atom, np.ndarray]) -> Formula:
    """``f`` with every maximal propositional subformula replaced by one labelled atom.

    ``G(a -> b)`` becomes ``G "l"`` with ``l`` = the states where ``a -> b`` holds: Storm checks
    such a formula as a PCTL path formula, without building an automaton, and every LTL
    formula gets a smaller alphabet. Equal masks share a label.
    """
    mask = prop_mask(model, f, cache)
    if mask is not None:
        key = np.packbits(mask).tobytes()
        if key not in labels:
            labels[key] = f"ap{len(labels)}"
            masks[labels[key]] = mask
        return Atom(labels[key])
    if isinstance(f, Unary):
        return Unary(f.op, label_propositions(model, f.arg, labels, masks, cache))
    assert isinstance(f, Binary)
    return Binary(f.op, label_propositions(model, f.left, labels, masks, cache),
                  label_propositions(model, f.right, labels, masks, cache))


def check(model: Model, properties: Sequence[Property], counterexamples: bool = True, reduce: bool = True) -> Report:
    """Check every property with Storm; violated ones get a counterexample.

    ``reduce=False`` turns off what makes it fast (the bisimulation quotient, the fairness
    cases, invariant counterexamples without a product automaton): the same verdicts, for
    ``bench/bench_verification.py --compare``.
    """
    import stormpy

    t0 = time.perf_counter()
    observables = model.layout.observables()
    labels: dict[bytes, str] = {}
    masks: dict[str, np.ndarray] = {}
    cache: dict[Atom, np.ndarray] = {}
    labelled: list[Formula] = []
    for p in properties:
        check_names(p.formula, observables)
        labelled.append(label_propositions(model, p.formula, labels, masks, cache))
    # Invariants (G "l") are settled in groups: G "l1 & … & lk" holds iff each G "li" holds, so
    # one Storm call settles a group that holds and a violated group is split in halves. The
    # groups' labels (a balanced binary partition) are made before the MDP, which is built once.
    invariant = [k for k, f in enumerate(labelled)
                 if isinstance(f, Unary) and f.op == "G" and isinstance(f.arg, Atom)]
    groups: dict[tuple[int, int], str] = {}

    def label_groups(lo: int, hi: int) -> None:
        if hi - lo < 2:
            return
        name = f"g{lo}_{hi}"
        masks[name] = np.logical_and.reduce([masks[labelled[k].arg.name] for k in invariant[lo:hi]])  # type: ignore[attr-defined]
        groups[(lo, hi)] = name
        mid = (lo + hi) // 2
        label_groups(lo, mid)
        label_groups(mid, hi)

    label_groups(0, len(invariant))
    fairness = {k: combos for k, p in enumerate(properties)
                if reduce and k not in invariant
                and (combos := fairness_cases(model, p.formula, labels, masks)) is not None}
    mdp = build_mdp(model, masks)
    if reduce:
        mdp = quotient(stormpy, mdp, masks)
    identity = {Atom(name): name for name in masks}
    settled: dict[int, tuple[float, float]] = {}  # property index -> (value, seconds)

    def settle(lo: int, hi: int) -> None:
        if (lo, hi) not in groups:
            return
        t = time.perf_counter()
        value = _pmin(stormpy, mdp, f'G "{groups[(lo, hi)]}"')
        if value >= 1 - TOLERANCE:
            share = (time.perf_counter() - t) / (hi - lo)
            settled.update({invariant[k]: (value, share) for k in range(lo, hi)})
            return
        mid = (lo + hi) // 2
        settle(lo, mid)
        settle(mid, hi)

    settle(0, len(invariant))
    results = []
    for k, (p, f) in enumerate(zip(properties, labelled, strict=True)):
        t1 = time.perf_counter()
        if isinstance(p.formula, Const):  # e.g. every atom named a node the tree does not have
            value = 1.0 if p.formula.value else 0.0
        elif k in settled:
            value, share = settled[k]
            t1 -= share
        elif k in fairness:
            by_cases = _pmin_by_cases(stormpy, mdp, fairness[k])
            # None: Storm refused a case's automaton; the whole formula then
            value = by_cases if by_cases is not None else _pmin(stormpy, mdp, storm_formula(f, identity))
        else:
            value = _pmin(stormpy, mdp, storm_formula(f, identity))
        holds = value >= 1 - TOLERANCE
        cex = None
        t2 = time.perf_counter()
        if not holds and counterexamples:
            cex = counterexample_for(model, p, fast_invariants=reduce)
        t3 = time.perf_counter()
        results.append(PropertyResult(p.name, p.text, holds, t3 - t1, cex, value, t3 - t2))
    return Report("storm", model.n_states, model.n_transitions, time.perf_counter() - t0 + model.seconds, results)


def quotient(stormpy: Any, mdp: Any, masks: dict[str, np.ndarray]) -> Any:
    """The strong-bisimulation quotient of ``mdp`` respecting every label: it satisfies the same
    PCTL* (hence LTL) formulas over those labels, and is far smaller (the mission's 2,796 states
    and 574,496 choices become tens of states: the labels see a few variables, the model carries
    every node's status). Every property is checked on it; counterexamples come from the
    explicit model."""
    from stormpy.transformations import BisimulationType, perform_bisimulation

    if not masks:  # no label to respect (no property uses Storm)
        return mdp
    # several formulas: with a single one Storm would also make its target states absorbing
    formulas = stormpy.parse_properties(";".join(f'Pmin=? [G "{name}"]' for name in ("init", *masks)))
    return perform_bisimulation(mdp, formulas, bisimulation_type=BisimulationType.STRONG)


def _pmin(stormpy: Any, mdp: Any, formula: str) -> float:
    prop = stormpy.parse_properties(f"Pmin=? [{formula}]")[0]
    res = stormpy.model_checking(mdp, prop, only_initial_states=True)
    return float(min(res.get_value(s) for s in mdp.initial_states))


MAX_CASES = 64


def fairness_cases(model: Model, formula: Formula, labels: dict[bytes, str],
                   masks: dict[str, np.ndarray]) -> list[str] | None:
    """``!formula`` as a disjunction of Storm formulas ``F G "l" & G F "b1" & …``, when it is a
    conjunction of fairness conjuncts over propositions (``G F p``, ``F G p``, ``F G p | G F q``);
    None otherwise (or for more than ``MAX_CASES`` cases).

    ``F G p | G F q`` is a Streett pair: the cases pick one side of each pair, and the ``F G``
    sides of a case merge into one label (``F G a & F G b`` = ``F G (a & b)``). Each case is a
    generalised Büchi objective with a one-state automaton, where Storm's automaton of the
    whole formula grows exponentially with the pairs (three pairs in ``mission_ends``: ~1 s for
    the automaton alone). A case whose ``F G`` label holds nowhere is unsatisfiable and left out.
    """
    fair = split_fairness(model, Unary("!", formula))
    if fair.residual != Const(True) or not (fair.buchi or fair.streett) or 1 << len(fair.streett) > MAX_CASES:
        return None

    def label(mask: np.ndarray) -> str:
        key = np.packbits(mask).tobytes()
        if key not in labels:
            labels[key] = f"ap{len(labels)}"
            masks[labels[key]] = mask
        return labels[key]

    cases: list[str] = []
    for pick in range(1 << len(fair.streett)):
        stay = fair.cobuchi.copy()
        visit = list(fair.buchi)
        for i, (c, d) in enumerate(fair.streett):
            if pick >> i & 1:
                stay &= ~c  # F G !c
            else:
                visit.append(d)  # G F d
        if not stay.any():
            continue
        # F G first: the installed Storm's HOA parser rejects some generalised acceptances in other orders
        parts = ([] if stay.all() else [f'F G "{label(stay)}"']) + [f'G F "{label(v)}"' for v in visit]
        cases.append(" & ".join(parts) if parts else "true")
    return cases


def _pmin_by_cases(stormpy: Any, mdp: Any, cases: Sequence[str]) -> float | None:
    """``Pmin [phi]`` from the cases of ``!phi``: 1 - the largest ``Pmax [case]`` (None if Storm
    cannot build a case's automaton)."""
    worst = 0.0
    for case in cases:
        prop = stormpy.parse_properties(f"Pmax=? [{case}]")[0]
        try:
            res = stormpy.model_checking(mdp, prop, only_initial_states=True)
        except RuntimeError:
            return None
        worst = max(worst, float(max(res.get_value(s) for s in mdp.initial_states)))
        if worst >= 1 - TOLERANCE:
            break
    return 1.0 - worst


def counterexample_for(model: Model, p: Property, fast_invariants: bool = True):  # type: ignore[no-untyped-def]
    """A lasso violating ``p`` (checked with the exact lasso semantics)."""
    lasso = find_lasso(model, Unary("!", p.formula), fast_invariants)
    if lasso is None:
        raise RuntimeError(f"the checker reports '{p.name}' violated but no violating lasso was found")
    states, loop = lasso
    cex = from_lasso(model, p.name, p.formula, states, loop)
    if evaluate_lasso(p.formula, cex.snapshots(), loop):
        raise RuntimeError(f"internal error: the lasso found for '{p.name}' satisfies it")
    cex.formula = checked_text(p)
    return cex
