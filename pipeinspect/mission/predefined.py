"""The baseline the paper argues against: a predefined plan.

A lawnmower over the whole survey area, then — after it — a Goto pass at camera altitude over
the pipe positions found in that survey, then surface and station keeping. It is flown by a
py_trees tree with the same topics2bb and fail-safe as the adaptive mission, so the two are
measured by the same run loop and metrics.
"""

from __future__ import annotations

import math

import numpy as np
import py_trees
from py_trees.common import Status
from py_trees.composites import Parallel, Selector, Sequence
from scipy.spatial import cKDTree

from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.actions import InspectSegments, KeepStation, Surface, SurveyRows
from pipeinspect.mission.behaviours.base import MissionLeaf
from pipeinspect.mission.behaviours.conditions import FailsafeNeeded, InPhase
from pipeinspect.mission.behaviours.topics import (
    Battery2BB,
    Detections2BB,
    Maneuver2BB,
    VehicleState2BB,
    Zones2BB,
)
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.tracker import PipeTracker
from pipeinspect.mission.tree import init_blackboard


class PlanPass(MissionLeaf):
    """After the survey: keep the positions confirmed by their neighbours (isolated ones are
    false alarms), order them along the pipe for the Goto pass; SUCCESS with ``phase`` =
    inspect. Reads ``tracker``, ``vehicle_state``; writes ``phase``, ``inspection``."""

    READS = (keys.TRACKER, keys.VEHICLE)
    WRITES = (keys.PHASE, keys.INSPECTION)

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        state = self.get(keys.VEHICLE)
        pts = confirmed([(p.north, p.east) for p in tracker.positions] if tracker else [])
        here = (state.north, state.east) if state is not None else (0.0, 0.0)
        self.set(keys.INSPECTION, chain(pts, here, self.ctx.params.inspection_spacing))
        self.set(keys.PHASE, keys.Phase.INSPECT)
        return Status.SUCCESS


def confirmed(points: list[tuple[float, float]], radius: float = 15.0, neighbours: int = 3) -> list[tuple[float, float]]:
    """Positions with at least ``neighbours`` others within ``radius`` m."""
    if len(points) <= neighbours:
        return []
    tree = cKDTree(np.array(points))
    counts = [len(tree.query_ball_point(p, radius)) - 1 for p in points]
    return [p for p, c in zip(points, counts, strict=True) if c >= neighbours]


def chain(points: list[tuple[float, float]], start: tuple[float, float], spacing: float) -> list[tuple[float, float]]:
    """Greedy nearest-neighbour order from ``start``, thinned to ``spacing``."""
    left = list(points)
    out: list[tuple[float, float]] = []
    here = start
    while left:
        k = min(range(len(left)), key=lambda i: math.dist(left[i], here))
        here = left.pop(k)
        if not out or math.dist(here, out[-1]) >= spacing:
            out.append(here)
    return out


def build_predefined_tree(ctx: MissionContext) -> py_trees.behaviour.Behaviour:
    init_blackboard(ctx)
    all_done = py_trees.common.ParallelPolicy.SuccessOnAll(synchronise=False)
    topics = Parallel("topics2bb", policy=all_done, children=[
        VehicleState2BB("vehicle_state2bb", ctx), Battery2BB("battery2bb", ctx), Zones2BB("zones2bb", ctx),
        Detections2BB("detections2bb", ctx), Maneuver2BB("maneuver_state2bb", ctx),
    ])
    failsafe = Sequence("failsafe_trigger", memory=False, children=[
        FailsafeNeeded("failsafe_needed", ctx), Surface("emergency_surface", ctx), KeepStation("stationKeepingTask", ctx),
    ])
    survey = Sequence("survey", memory=False, children=[InPhase("surveying", ctx, keys.Phase.SEARCH),
                                                          SurveyRows("RowsTask", ctx, infill=False)])
    plan = Sequence("plan_pass", memory=False, children=[InPhase("survey_done", ctx, keys.Phase.END),
                                                         _Once("pass_planned", ctx), PlanPass("order_positions", ctx)])
    inspect = Sequence("inspect_pipeline", memory=False, children=[InPhase("inspection_phase", ctx, keys.Phase.INSPECT),
                                                                   InspectSegments("goto_segments", ctx)])
    end = Sequence("end", memory=False, children=[Surface("end_surface", ctx), KeepStation("end_station_keeping", ctx)])
    priorities = Selector("priorities", memory=False, children=[failsafe, survey, plan, inspect, end])
    return Parallel("root", policy=all_done, children=[topics, priorities])


class _Once(MissionLeaf):
    """SUCCESS the first time it is ticked, FAILURE after: the pass is planned once."""

    def initialise(self) -> None:
        self._done = getattr(self, "_done", False)

    def update(self) -> Status:
        if self._done:
            return Status.FAILURE
        self._done = True
        return Status.SUCCESS

