"""The mutation suite: every mutant of the mission tree is killed by a property of
properties/mission.ltl (model checking, counterexample replayed on the mutated real tree) or by
the conformance test of its leaves or by the inputs' check. Prints the kill table and rate."""

from __future__ import annotations

import pytest

from pipeinspect import resources
from pipeinspect.mission.mutants import mission_mutants
from pipeinspect.mission.verification_model import (
    conformance_subject,
    input_subject,
    mission_tree_and_environment,
)
from pipeinspect.verification.mutation import KillResult, evaluate, original_variables, table
from pipeinspect.verification.properties import load_properties

PROPS = load_properties(resources.data_path("properties") / "mission.ltl")
MUTANTS = mission_mutants()
RESULTS: dict[str, KillResult] = {}


@pytest.fixture(scope="module")
def initial_values() -> dict[str, object]:
    return original_variables(mission_tree_and_environment)  # type: ignore[return-value]


def _evaluate(name: str, initial_values: dict[str, object]) -> KillResult:
    if name not in RESULTS:
        mutant = next(m for m in MUTANTS if m.name == name)
        RESULTS[name] = evaluate(mutant, mission_tree_and_environment, PROPS, initial_values,  # type: ignore[arg-type]
                                 conformance_subject, n_conformance=300, input_subject=input_subject)
    return RESULTS[name]


def test_there_are_enough_mutants() -> None:
    names = {m.name for m in MUTANTS}
    assert len(MUTANTS) >= 12
    for required in ("swap:failsafe_trigger/detect_pipeline", "remove:stationKeepingTask", "end_skips_surfacing",
                     "battery_never_triggers", "battery_never_triggers_in_update", "failsafe_no_latch",
                     "drop:search_timer_running", "drop:pipe_in_sight", "remove:end", "battery_low_strict",
                     "link_never_stale", "search_expires_in_any_phase"):
        assert required in names


@pytest.mark.slow
@pytest.mark.parametrize("name", [m.name for m in MUTANTS])
def test_mutant_is_killed(name: str, initial_values: dict[str, object]) -> None:
    r = _evaluate(name, initial_values)
    assert r.killed, f"{name} survived: a property is missing from properties/mission.ltl"
    for c in r.counterexamples:  # each violated property has a counterexample that replays or is reported
        assert c.ticks >= 1 and (c.replay == "reproduced" or c.replay.startswith("mismatch: tick"))
    if r.killed_by == ["conformance"]:
        assert r.conformance.startswith("leaf '")
    if r.killed_by == ["inputs"]:
        assert r.inputs.startswith("input '")


@pytest.mark.slow
def test_kill_rate(initial_values: dict[str, object], capsys: pytest.CaptureFixture[str]) -> None:
    results = [_evaluate(m.name, initial_values) for m in MUTANTS]
    with capsys.disabled():
        print("\nmutation suite (properties/mission.ltl + conformance + inputs):\n" + table(results))
    assert all(r.killed for r in results)
