"""The inputs the topics2bb leaves compute and the maneuvers the leaves command, against what
they mean; and ``pipeinspect verify`` failing on a bug the model cannot see (in a leaf's
update() only, an input computed wrongly, a maneuver at the wrong depth)."""

from __future__ import annotations

import json
import sys
import textwrap
from pathlib import Path

import pytest

from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.actions import NextPipe
from pipeinspect.mission.mutants import COMMAND_MUTANTS, DECISION_MUTANTS, INPUT_MUTANTS, mission_mutants
from pipeinspect.mission.verification_model import conformance_subject, input_subject
from pipeinspect.verification.cli import main
from pipeinspect.verification.conformance import check_tree
from pipeinspect.verification.inputs import check_inputs

MUTANTS = {m.name: m for m in mission_mutants()}
INPUTS_OF = {"battery_low_strict": keys.BATTERY_LOW_IN, "surfaced_at_5m": keys.SURFACED_IN,
             "link_never_stale": keys.LINK_LOST_IN, "zone_warning_inside_only": keys.ZONE_WARNING_IN,
             "pipe_lost_after_twice_the_timeout": keys.PIPE_LOST_IN,
             "search_expires_in_any_phase": keys.SEARCH_EXPIRED_IN, "budget_short_in_any_phase": keys.BUDGET_SHORT_IN,
             "budget_short_ignores_battery": keys.BUDGET_SHORT_IN}


def test_the_shipped_leaves_write_every_input_as_meant_and_every_meaning_is_seen_both_ways() -> None:
    harness, meanings = input_subject()
    report = check_inputs(harness, meanings, n=2000, seed=3)
    assert report.ok, "\n".join(map(str, report.mismatches[:3]))
    assert report.ticks == 2000 and not report.unexercised(), report.true_counts
    assert {m.key for m in meanings} == set(keys.INPUT_KEYS)


@pytest.mark.parametrize("name", [n for n, *_ in INPUT_MUTANTS])
def test_an_input_computed_wrongly_is_caught_and_named(name: str) -> None:
    harness, meanings = input_subject(MUTANTS[name].apply)
    report = check_inputs(harness, meanings, n=600, seed=0)
    assert not report.ok
    assert {m.key for m in report.mismatches} == {INPUTS_OF[name]}, [str(m) for m in report.mismatches[:2]]
    assert str(report.mismatches[0]).startswith(f"input '{INPUTS_OF[name]}' (")


@pytest.mark.parametrize(("name", "cls"), [(n, c) for n, _, c, _ in COMMAND_MUTANTS])
def test_a_maneuver_commanded_wrongly_is_caught_by_conformance(name: str, cls: type) -> None:
    """At the wrong depth, to the wrong place (lat/lon swapped or in degrees, the origin, behind the vehicle), or
    not at all after the last one failed; an inspection whose corrections do not bring it onto the pipe (a whole
    scripted pass)."""
    root, env, harness = conformance_subject(MUTANTS[name].apply)
    leaf = next(n for n in root.iterate() if isinstance(n, cls))
    report = check_tree(root, env, harness, n_random=300, only=[leaf.name])
    assert not report.ok
    text = str(report.first_mismatches(1)[0])
    assert text.startswith((f"leaf '{leaf.name}' at {{", f"leaf '{leaf.name}' in a scripted flight: ")), text
    assert "but it must" in text or "commanded nothing" in text, text


@pytest.mark.parametrize("name", [n for n, *_ in DECISION_MUTANTS])
def test_a_wrong_decision_for_another_pipe_is_caught_by_conformance(name: str) -> None:
    """The budget ignored, a track of false alarms kept, more pipes than mission.pipelines."""
    root, env, harness = conformance_subject(MUTANTS[name].apply)
    leaf = next(n for n in root.iterate() if isinstance(n, NextPipe))
    report = check_tree(root, env, harness, n_random=300, only=[leaf.name])
    assert not report.ok
    text = str(report.first_mismatches(1)[0])
    assert text.startswith(f"leaf '{leaf.name}' at {{") and "the survey resumes for another pipe when" in text, text


def test_the_shipped_leaves_command_what_they_mean_and_every_maneuver_leaf_commands() -> None:
    root, env, harness = conformance_subject()
    commanded: dict[str, int] = {}
    real = harness.command_problems

    def counting(leaf: object) -> list[str]:
        name = type(leaf).__name__
        commanded[name] = commanded.get(name, 0) + len(harness.backend.executed) - harness._executed
        return real(leaf)  # type: ignore[arg-type]

    harness.command_problems = counting  # type: ignore[method-assign]
    report = check_tree(root, env, harness, n_random=300, seed=2)
    assert report.ok, "\n".join(map(str, report.first_mismatches(3)))
    meant = {c.__name__ for c in harness._commands}
    assert meant <= {n for n, k in commanded.items() if k > 0}, commanded


def _tree_module(tmp_path: Path, mutant: str | None) -> str:
    """A tree module for ``--tree``: the mission with ``mutant`` applied to every tree it hands out."""
    module = f"mission_with_{mutant or 'no_mutant'}"  # a module name per mutant: imports are cached
    (tmp_path / f"{module}.py").write_text(textwrap.dedent(f"""
        from pipeinspect.mission import verification_model as vm
        from pipeinspect.mission.mutants import mission_mutants

        M = next((m.apply for m in mission_mutants() if m.name == {mutant!r}), None)

        def mission_tree_and_environment():
            return vm.mission_tree_and_environment(M)

        def conformance_subject():
            return vm.conformance_subject(M)

        def input_subject():
            return vm.input_subject(M)
    """))
    return f"{module}:mission_tree_and_environment"


WHAT_IS_SAID = {"battery_never_triggers_in_update": "batteryLow=1", "battery_low_strict": "input 'batteryLow'",
                "surface_goes_to_5m": "must command a Goto to the surface"}


@pytest.mark.parametrize(("mutant", "part"), [(None, None), ("battery_never_triggers_in_update", "leaves"),
                                              ("battery_low_strict", "inputs"), ("surface_goes_to_5m", "leaves")])
def test_verify_fails_when_the_code_does_not_match_the_model(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str],
        mutant: str | None, part: str | None) -> None:
    """Every property holds on these mutants' model (their abstractions are the original's);
    only the check of the code sees the bug, and verify exits 1 naming it."""
    monkeypatch.setattr(sys, "path", [str(tmp_path), *sys.path])
    tree = _tree_module(tmp_path, mutant)
    code = main(["--tree", tree, "--json", "--code-ticks", "300"])
    data = json.loads(capsys.readouterr().out)
    assert all(p["holds"] for p in data["properties"])
    checked = data["code"]
    if part is None:
        assert code == 0 and checked["ok"] and checked["leaves"]["ok"] and checked["inputs"]["ok"]
        return
    assert code == 1 and not checked["ok"] and not checked[part]["ok"]
    other = {"leaves": "inputs", "inputs": "leaves"}[part]
    assert checked[other]["ok"]
    assert mutant is not None and WHAT_IS_SAID[mutant] in checked[part]["mismatches"][0]


def test_code_ticks_zero_is_model_checking_only_and_a_negative_count_is_refused(
        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["--json", "--code-ticks", "0", "--property", "G !(stationKeepingTask.active & !surfaced)"]) == 0
    assert "code" not in json.loads(capsys.readouterr().out)
    assert main(["--code-ticks", "-1"]) == 2
    assert "--code-ticks: expected a count >= 0, got -1" in capsys.readouterr().err


def test_the_shipped_inspection_flies_onto_the_pipe_in_every_scripted_pass_and_the_check_puts_things_back(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """The scripted passes of the inspection (straight, bent, sharply bent, the pipe beyond the camera with no side-scan
    line; the frame slipped along the leg before a sharp bend): the shipped leaf ends every pass and flies its last leg
    (its last 40 %, or all of it past the slip) on the pipe (well inside the 1 m the
    check allows); the blackboard, the vehicle and the camera are as they were after."""
    import statistics

    from pipeinspect.mission import verification_model as vm
    from pipeinspect.mission.behaviours.actions import InspectSegments

    root, _, harness = conformance_subject()
    leaf = next(n for n in root.iterate() if isinstance(n, InspectSegments))
    ns = harness._ns
    before = {k: harness._store.get(ns + k) for k in keys.ALL_KEYS}
    state = harness.backend.state.copy()
    medians: list[float] = []
    real = statistics.median
    monkeypatch.setattr(vm.statistics, "median", lambda xs: medians.append(real(xs)) or medians[-1])
    assert harness.flight_problems(leaf) == []
    assert len(medians) == len(vm.INSPECTION_PASSES) and max(medians) < 0.2, medians
    assert any(not p.sonar for p in vm.INSPECTION_PASSES) and any(len(p.legs) > 1 for p in vm.INSPECTION_PASSES)
    assert {k: harness._store.get(ns + k) for k in keys.ALL_KEYS} == before
    assert (harness.backend.state.north, harness.backend.state.east) == (state.north, state.east)
    assert not harness.ctx.camera_on and leaf.status.name == "INVALID"


@pytest.mark.parametrize("slip", ["none", "reversed"])
def test_a_leg_past_a_sharp_bend_started_without_the_slip_along_the_last_leg_fails_its_scripted_pass(
        monkeypatch: pytest.MonkeyPatch, slip: str) -> None:
    """Past a 100-degree bend the frame's slip along the last leg moves the next leg across: with the slip left
    out or turned the wrong way, restarts still find the leg 40-50 m on (the last-leg median passes), but the
    camera loses the pipe 10-40 m into it, and the check says so."""
    from pipeinspect.mission.behaviours import actions

    real = actions._slip_past_bend

    def wrong(*args: object, **kw: object) -> object:
        along = real(*args, **kw)  # type: ignore[arg-type]
        if along is None:
            return None
        return (0.0, along[1]) if slip == "none" else (-along[0], along[1])

    monkeypatch.setattr(actions, "_slip_past_bend", wrong)
    root, _, harness = conformance_subject()
    leaf = next(n for n in root.iterate() if isinstance(n, actions.InspectSegments))
    problems = harness.flight_problems(leaf)
    assert problems and "10-40 m into the route's last leg" in problems[0], problems


def test_the_shipped_survey_resumes_where_it_was_and_covers_the_area_in_its_scripted_flight() -> None:
    """The scripted survey (interrupted twice, nothing found): the shipped leaf comes back on the row it was flying
    and, its rows 70 m apart against a ~49 m ground range, flies the infill pass half a row across before it ends."""
    import math

    from pipeinspect.mission.behaviours.actions import SurveyRows

    root, _, harness = conformance_subject()
    leaf = next(n for n in root.iterate() if isinstance(n, SurveyRows))
    executed = len(harness.backend.executed)
    assert harness.flight_problems(leaf) == []
    rows = [m for m in harness.backend.executed[executed:] if m.kind == "rows"]
    area = harness.ctx.scenario.survey_area
    b = math.radians(area.bearing)

    def across(m: object) -> float:
        n, e = harness.ctx.frame.ned(math.degrees(m.lat), math.degrees(m.lon))  # type: ignore[attr-defined]
        return -(n - area.north) * math.sin(b) + (e - area.east) * math.cos(b)

    starts = [round(across(m), 6) + 0.0 for m in rows]
    hstep = harness.ctx.params.survey_hstep
    assert len(rows) == 4 and starts[0] == 0.0 and starts[-1] == pytest.approx(hstep / 2), starts
