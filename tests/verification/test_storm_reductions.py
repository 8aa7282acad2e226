"""What the Storm backend does to stay fast must not change a verdict: the bisimulation quotient,
fairness negations split into cases, invariant counterexamples without a product automaton."""

from __future__ import annotations

import random
from collections import deque

import numpy as np
import pytest
import stormpy
from py_trees import decorators

from pipeinspect import resources
from pipeinspect.mission.verification_model import mission_tree_and_environment
from pipeinspect.verification import smv_symbolic, storm
from pipeinspect.verification.lasso import find_lasso, prop_mask
from pipeinspect.verification.ltl import Atom, Unary, evaluate_lasso
from pipeinspect.verification.model import Model, build_model
from pipeinspect.verification.properties import load_properties, make_property
from pipeinspect.verification.random_trees import random_tree
from tests.verification.test_backends import _random_atom, _tree_kwargs

FAIR_TEMPLATES = (
    "(G F {a} -> G F {b}) -> F G {c}",
    "(G F {a} & F G {b} & (G F {c} -> G F {a})) -> G F {b}",
    "((G F {a} -> G F {b}) & (G F {b} -> G F {c})) -> G F {c}",
    "G F {a} -> G F {b}",
)


@pytest.fixture(scope="module")
def mission() -> Model:
    root, env, _ = mission_tree_and_environment()
    return build_model(root, env)


def test_quotient_keeps_every_value_of_the_mission_properties(mission: Model) -> None:
    props = [p for name in ("mission.ltl", "paper.ltl")
             for p in load_properties(resources.properties_file(name)) if p.name != "mission_ends"]
    labels: dict[bytes, str] = {}
    masks: dict[str, np.ndarray] = {}
    cache: dict[Atom, np.ndarray] = {}
    texts = [storm.label_propositions(mission, p.formula, labels, masks, cache) for p in props]
    identity = {Atom(n): n for n in masks}
    full = storm.build_mdp(mission, masks)
    small = storm.quotient(stormpy, full, masks)
    assert small.nr_states < mission.n_states // 10
    for p, f in zip(props, texts, strict=True):
        text = storm.storm_formula(f, identity)
        assert storm._pmin(stormpy, small, text) == storm._pmin(stormpy, full, text), p.name


def test_fairness_cases_equal_the_whole_formula_on_the_mission(mission: Model) -> None:
    [p] = [p for p in load_properties(resources.properties_file("mission.ltl")) if p.name == "mission_ends"]
    labels: dict[bytes, str] = {}
    masks: dict[str, np.ndarray] = {}
    f = storm.label_propositions(mission, p.formula, labels, masks, {})
    cases = storm.fairness_cases(mission, p.formula, labels, masks)
    assert cases is not None and 1 <= len(cases) <= 8  # three Streett pairs
    mdp = storm.quotient(stormpy, storm.build_mdp(mission, masks), masks)
    whole = storm._pmin(stormpy, mdp, storm.storm_formula(f, {Atom(n): n for n in masks}))
    assert storm._pmin_by_cases(stormpy, mdp, cases) == whole == 1.0


@pytest.mark.parametrize("seed", range(20))
def test_fairness_cases_agree_with_symbolic_nusmv_on_random_trees(seed: int) -> None:
    rng = random.Random(500 + seed)
    rt = random_tree(random.Random(seed), **_tree_kwargs(seed))
    if any(isinstance(n, decorators.OneShot) for n in rt.root.iterate()):
        pytest.skip("no OneShot in the symbolic encoding")
    model = build_model(rt.root, rt.environment)
    props = [make_property(f"f{k}", t.format(a=_random_atom(rng, model), b=_random_atom(rng, model),
                                               c=_random_atom(rng, model)))
             for k, t in enumerate(FAIR_TEMPLATES)]
    assert all(storm.fairness_cases(model, p.formula, {}, {}) is not None for p in props)
    s = storm.check(model, props)
    n = smv_symbolic.check(rt.root, rt.environment, props, model=model)
    assert [r.holds for r in s.properties] == [r.holds for r in n.properties], [p.text for p in props]
    for r in s.properties:
        if not r.holds:
            assert r.counterexample is not None
            assert not evaluate_lasso(make_property("x", r.counterexample.formula).formula,
                                      r.counterexample.snapshots(), r.counterexample.loop_start)


def _distance_to(model: Model, bad: np.ndarray) -> int:
    """Ticks to the nearest bad state (plain BFS over the model's successor lists)."""
    seen = {int(s): 0 for s in model.initial}
    queue = deque(seen)
    while queue:
        s = queue.popleft()
        if bad[s]:
            return seen[s]
        for t in model.successors(s):
            if int(t) not in seen:
                seen[int(t)] = seen[s] + 1
                queue.append(int(t))
    return -1


@pytest.mark.parametrize("seed", range(24))
def test_invariant_counterexamples_are_shortest_and_violate(seed: int) -> None:
    rng = random.Random(900 + seed)
    rt = random_tree(random.Random(seed), **_tree_kwargs(seed))
    model = build_model(rt.root, rt.environment)
    for _ in range(4):
        p = make_property("inv", f"G !({_random_atom(rng, model)} & {_random_atom(rng, model)})")
        bad = prop_mask(model, Unary("!", p.formula.arg))  # type: ignore[attr-defined]
        assert bad is not None
        lasso = find_lasso(model, Unary("!", p.formula))
        distance = _distance_to(model, bad)
        if lasso is None:
            assert distance < 0
            continue
        states, loop = lasso
        assert 0 <= loop < len(states)
        first_bad = next(k for k, s in enumerate(states) if bad[s])
        assert first_bad == distance  # the prefix to the violation is a shortest one
        steps = list(zip(states, states[1:] + [states[loop]], strict=True))
        assert all(t in model.successors(s) for s, t in steps)  # a lasso of the model
        assert not evaluate_lasso(p.formula, [model.snapshot(s) for s in states], loop)
