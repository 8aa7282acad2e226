"""The command meanings hold for what the shipped mission really commands in flight.

The conformance harness checks maneuvers against :func:`mission_command_meanings` in made-up
situations; here the real mission flies simulated scenarios (a bend, drift, two pipes, an
inspection with a GPS pop-up) and every maneuver and tracking Reference it sends is held to
the same meanings, in the situation the leaf had: a meaning a correct leaf can break in flight
would make ``pipeinspect verify`` cry wolf.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path
from typing import Any

import py_trees
import pytest

from pipeinspect import resources
from pipeinspect.config.loader import load_scenario
from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.actions import ManeuverLeaf
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.meanings import Situation, mission_command_meanings, mission_reference_meaning
from pipeinspect.mission.options import RunOptions
from pipeinspect.mission.run import mission_run

SUITE = Path(resources.find("scenarios", "default")).parent / "suite"


def _situation(ctx: MissionContext) -> Situation:
    store, ns = py_trees.blackboard.Blackboard.storage, ctx.namespace.rstrip("/") + "/"
    return Situation(store.get(ns + keys.VEHICLE), store.get(ns + keys.TRACKER), store.get(ns + keys.INSPECTION) or [],
                     ctx.frame.ned)


@pytest.mark.parametrize("scenario", ["default", *(pytest.param(name, marks=pytest.mark.slow)
                                                  for name in ("bend_90_right", "drift_10", "crossing_two"))])
def test_every_command_in_flight_holds_to_its_meaning(scenario: str, tmp_path: Path,
                                                      monkeypatch: pytest.MonkeyPatch) -> None:
    path = resources.find("scenarios", scenario) if scenario == "default" else SUITE / f"{scenario}.yaml"
    checked: Counter[str] = Counter()
    broken: list[str] = []
    real_command, real_reference = ManeuverLeaf.command, MissionContext.reference

    def command(leaf: Any, maneuver: Any) -> None:
        meaning = mission_command_meanings(leaf.ctx).get(type(leaf))
        if meaning is not None:
            checked[type(leaf).__name__] += 1
            if not meaning.holds(maneuver, _situation(leaf.ctx)):
                broken.append(f"{leaf.name}: {maneuver!r}, not {meaning.text}")
        real_command(leaf, maneuver)

    def reference(ctx: MissionContext, ref: Any) -> None:
        meaning = mission_reference_meaning(ctx)
        checked["Reference"] += 1
        if not meaning.holds(ref, _situation(ctx)):
            broken.append(f"{ref!r}, not {meaning.text}")
        real_reference(ctx, ref)

    monkeypatch.setattr(ManeuverLeaf, "command", command)
    monkeypatch.setattr(MissionContext, "reference", reference)
    opts = RunOptions(seed=1, out=tmp_path, perception="oracle", images=False, progress=False, plots=False, report=False)
    metrics = mission_run(load_scenario(path, mission=True), opts).run()
    assert metrics["outcome"] == "completed" and not metrics["error"], metrics["outcome"]
    assert not broken, broken[:3]
    # The mission flew every stage: the meanings were put to the test, not skipped.
    assert {"SurveyRows", "TrackPipe", "Reference", "InspectSegments", "Surface", "KeepStation"} <= set(checked), checked
