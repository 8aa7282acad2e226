"""Verification benchmark: the mission with every property of both files (counterexamples
included) on Storm and on NuSMV's symbolic encoding, against NuSMV on the enumerated-state
encoding; counterexample time and memory on every mutant; scaling to ~1e6 states.

Usage: python bench/bench_verification.py [--quick] [--explicit] [--mutants] [--no-nusmv] [--big K M] [--compare]

``--compare`` measures, in this one process, the Storm path before and after the cost work:
the tree with ``budgetShort`` as a state-carrying environment input (the earlier abstraction,
reproduced by :func:`legacy_budget_input`) checked without the reductions, the current tree
without them, and the current tree with them (bisimulation quotient, fairness cases, invariant
counterexamples without a product automaton).

Wall seconds depend on the machine's load; CPU seconds (this process + NuSMV children) are
printed beside them.
"""

from __future__ import annotations

import argparse
import contextlib
import os
import resource
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

from pipeinspect.verification import nusmv, smv_symbolic, storm
from pipeinspect.verification.model import build_model
from pipeinspect.verification.properties import load_properties, make_property
from pipeinspect.verification.random_trees import counter_tree

PROPS = Path(__file__).resolve().parents[1] / "properties"


def _cpu() -> float:
    own, kids = resource.getrusage(resource.RUSAGE_SELF), resource.getrusage(resource.RUSAGE_CHILDREN)
    return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime


def _rss_mb() -> tuple[float, float]:
    return (resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
            resource.getrusage(resource.RUSAGE_CHILDREN).ru_maxrss / 1024)


def _row(label: str, report: Any, wall: float, cpu: float) -> None:
    violated = [r for r in report.properties if not r.holds]
    cex = max((r.counterexample_seconds for r in violated), default=0.0)
    own, kids = _rss_mb()
    print(f"{label:<40} {report.backend:<6} {len(report.properties):>3} properties ({len(violated)} violated, "
          f"{sum(r.counterexample is not None for r in violated)} counterexamples)  wall {wall:6.2f} s  "
          f"cpu {cpu:6.2f} s  slowest counterexample {cex:5.2f} s  peak RSS {own:6.0f} MB (NuSMV {kids:5.0f} MB)")


def mission(with_nusmv: bool, explicit: bool) -> None:
    from pipeinspect.mission.verification_model import mission_tree_and_environment

    props = load_properties(PROPS / "mission.ltl") + load_properties(PROPS / "paper.ltl")
    walls: dict[str, float] = {}
    for name in ("storm", "nusmv-symbolic", "nusmv-explicit"):
        if name != "storm" and not with_nusmv or name == "nusmv-explicit" and not explicit:
            continue
        root, env, _ = mission_tree_and_environment()
        t0, c0 = time.perf_counter(), _cpu()
        model = build_model(root, env)  # every backend reports the explicit state counts
        if name == "storm":
            report = storm.check(model, props)
        elif name == "nusmv-symbolic":
            report = smv_symbolic.check(root, env, props, model=model)
        else:
            report = nusmv.check(model, props)
        walls[name] = time.perf_counter() - t0
        _row(f"mission, {name} ({model.n_states} states)", report, walls[name], _cpu() - c0)
    if "nusmv-explicit" in walls:
        print(f"  NuSMV explicit / symbolic wall ratio: {walls['nusmv-explicit'] / walls['nusmv-symbolic']:.1f}x")
    if "nusmv-symbolic" in walls:
        print(f"  NuSMV symbolic / Storm wall ratio: {walls['nusmv-symbolic'] / walls['storm']:.1f}x")


@contextlib.contextmanager
def legacy_budget_input() -> Iterator[Any]:
    """The earlier abstraction, for comparison: ``budgetShort`` a latching environment input that
    the survey leaf reads (it ends the survey at once), so every later state carries its value.
    Yields the extra input to append to the environment."""
    from py_trees.common import Status

    from pipeinspect.mission import keys
    from pipeinspect.mission.behaviours.actions import SurveyRows
    from pipeinspect.verification.abstraction import boolean_input

    def reads(self: SurveyRows) -> tuple[str, ...]:
        return (keys.MANEUVER_DONE_IN, keys.BUDGET_SHORT_IN)

    def outcomes(self: SurveyRows, v: Any) -> Any:
        running = (Status.RUNNING, {keys.STATUS: self.STATUS.value})
        ended = (Status.FAILURE, {keys.PHASE: keys.Phase.END.value})
        if v[keys.BUDGET_SHORT_IN]:
            return [ended]
        return [ended, running] if v[keys.MANEUVER_DONE_IN] else [running]

    saved = SurveyRows.model_reads, SurveyRows.model_outcomes
    SurveyRows.model_reads, SurveyRows.model_outcomes = reads, outcomes  # type: ignore[method-assign]
    try:
        yield boolean_input(keys.BUDGET_SHORT_IN, latch=True)
    finally:
        SurveyRows.model_reads, SurveyRows.model_outcomes = saved  # type: ignore[method-assign]


def compare() -> None:
    """Before/after of the Storm path on the mission, in this process (both files, counterexamples)."""
    import stormpy  # noqa: F401  (imported before the first timing)

    from pipeinspect.mission.verification_model import mission_tree_and_environment

    props = load_properties(PROPS / "mission.ltl") + load_properties(PROPS / "paper.ltl")
    rows: dict[str, tuple[float, float, list[bool]]] = {}

    def run(label: str, reduce: bool, legacy: bool) -> None:
        with legacy_budget_input() if legacy else contextlib.nullcontext() as extra:
            root, env, _ = mission_tree_and_environment()
            t0, c0 = time.perf_counter(), _cpu()
            model = build_model(root, (*env, extra) if extra is not None else env)
            report = storm.check(model, props, reduce=reduce)
            wall, cpu = time.perf_counter() - t0, _cpu() - c0
        rows[label] = (wall, cpu, [r.holds for r in report.properties])
        _row(f"{label} ({model.n_states} states)", report, wall, cpu)

    run("before: budgetShort input, no reductions", reduce=False, legacy=True)
    run("current tree, no reductions", reduce=False, legacy=False)
    run("after: current tree, reductions", reduce=True, legacy=False)
    verdicts = {tuple(v) for _, _, v in rows.values()}
    before, after = rows["before: budgetShort input, no reductions"], rows["after: current tree, reductions"]
    print(f"  same verdicts: {len(verdicts) == 1}; before/after: wall {before[0] / after[0]:.1f}x, "
          f"CPU {before[1] / after[1]:.1f}x")


def mutants() -> None:
    """Every violated property of every mutant gets a counterexample: the slowest, and the memory."""
    from pipeinspect.mission.mutants import mission_mutants
    from pipeinspect.mission.verification_model import mission_tree_and_environment
    from pipeinspect.verification.properties import resolve_absent_nodes

    props = load_properties(PROPS / "mission.ltl")
    root, env, _ = mission_tree_and_environment()
    initial = {v.name: v.initial for v in build_model(root, env).layout.variables}
    slowest, where, count = 0.0, "", 0
    t0 = time.perf_counter()
    for m in mission_mutants():
        mroot, menv, _ = mission_tree_and_environment(m.apply)
        model = build_model(mroot, menv)
        checked, _ = resolve_absent_nodes(props, model.layout.observables(), initial)
        for r in storm.check(model, checked).properties:
            if not r.holds:
                count += 1
                if r.counterexample_seconds > slowest:
                    slowest, where = r.counterexample_seconds, f"{m.name} / {r.name}"
    own, _ = _rss_mb()
    print(f"mutants: {count} counterexamples in {time.perf_counter() - t0:.1f} s; slowest {slowest:.2f} s "
          f"({where}); peak RSS {own:.0f} MB")


def scaled(k: int, m: int, with_nusmv: bool) -> None:
    rt = counter_tree(k, m)
    t0, c0 = time.perf_counter(), _cpu()
    model = build_model(rt.root, rt.environment, max_states=5_000_000)
    props = [make_property("wraps", "G F c0 = 0"), make_property("safe", "G(step0.active -> which = 0)")]
    s = storm.check(model, props, counterexamples=False)
    _row(f"counter_tree(k={k}, m={m}) {model.n_states} states", s, time.perf_counter() - t0, _cpu() - c0)
    if with_nusmv:
        t0, c0 = time.perf_counter(), _cpu()
        n = smv_symbolic.check(rt.root, rt.environment, props, model=model)
        _row(f"counter_tree(k={k}, m={m}) symbolic", n, time.perf_counter() - t0 + model.seconds, _cpu() - c0)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--quick", action="store_true", help="skip the ~1e6-state model")
    ap.add_argument("--no-nusmv", action="store_true")
    ap.add_argument("--explicit", action="store_true", help="also NuSMV on the enumerated-state encoding (minutes)")
    ap.add_argument("--mutants", action="store_true", help="counterexamples on every mutant")
    ap.add_argument("--big", nargs=2, type=int, default=(5, 12), metavar=("K", "M"))
    ap.add_argument("--compare", action="store_true", help="before/after of the Storm path, in this process")
    args = ap.parse_args()
    print(f"cores: {os.cpu_count()}, load average: {os.getloadavg()[0]:.1f}")
    if args.compare:
        compare()
        return
    mission(not args.no_nusmv, args.explicit)
    if args.mutants:
        mutants()
    for k, m in ((3, 6), (4, 8), (4, 16)):
        scaled(k, m, not args.no_nusmv)
    if not args.quick:
        scaled(args.big[0], args.big[1], False)


if __name__ == "__main__":
    main()
