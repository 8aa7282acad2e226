"""Subscriber leaves (``topics2bb``): copy what the vehicle and perception report into the blackboard.

Each runs first in every tick, always returns SUCCESS, and also computes the boolean inputs
the decisions use (keys.INPUT_KEYS). Missing data never raises: no vehicle state yet means
"not surfaced, link not yet lost", no battery report means "not low".
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import ClassVar

from py_trees.common import Status

from pipeinspect.guidance.maneuvers import ManeuverStatus
from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.base import MissionLeaf
from pipeinspect.mission.budget import budget_short
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.tracker import PipeTracker
from pipeinspect.verification.abstraction import Outcome, Value

SURFACED_DEPTH = 1.0  # m: shallower counts as surfaced (hysteresis against re-commanding)


class TopicLeaf(MissionLeaf):
    INPUTS: ClassVar[tuple[str, ...]] = ()

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name, ctx)
        self._written: dict[str, object] = {}

    def set_flag(self, key: str, value: bool) -> None:
        """Write a boolean input only when it changes: this leaf is its only writer."""
        if self._written.get(key) is not value:
            self.set(key, value)
            self._written[key] = value

    def _override(self) -> None:
        if self.ctx.overrides is not None:
            for key in self.INPUTS:
                if key in self.ctx.overrides:
                    self.set_flag(key, bool(self.ctx.overrides[key]))

    def update(self) -> Status:
        self.read()
        self._override()
        return Status.SUCCESS

    def read(self) -> None:
        raise NotImplementedError

    def model_outcomes(self, values: Mapping[str, Value]) -> Sequence[Outcome]:
        return [(Status.SUCCESS, {})]


class VehicleState2BB(TopicLeaf):
    """Writes ``now``, ``vehicle_state``, ``surfaced``, ``linkLost``. Always SUCCESS."""

    WRITES = (keys.NOW, keys.VEHICLE, keys.SURFACED_IN, keys.LINK_LOST_IN, keys.LINK_LOST)
    INPUTS = (keys.SURFACED_IN, keys.LINK_LOST_IN)

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name, ctx)
        self._last_report: float | None = None

    def read(self) -> None:
        backend = self.ctx.backend
        now = backend.time
        state = backend.estimated_state()
        self.set(keys.NOW, now)
        self.set(keys.VEHICLE, state)
        if state is not None:
            self._last_report = now
        silent = now - (self._last_report if self._last_report is not None else 0.0) > self.ctx.stale_after
        lost = backend.link_lost or silent
        self.set_flag(keys.LINK_LOST, bool(lost))
        self.set_flag(keys.LINK_LOST_IN, bool(lost))
        self.set_flag(keys.SURFACED_IN, bool(state is not None and state.depth < SURFACED_DEPTH))


class Battery2BB(TopicLeaf):
    """Writes ``battery_pct`` (FuelLevel) and ``batteryLow``. Always SUCCESS."""

    WRITES = (keys.BATTERY_PCT, keys.BATTERY_LOW, keys.BATTERY_LOW_IN)
    INPUTS = (keys.BATTERY_LOW_IN,)

    def read(self) -> None:
        pct = self.ctx.backend.fuel_level()
        low = pct is not None and pct <= self.ctx.scenario.vehicle.battery.low_percent
        self.set(keys.BATTERY_PCT, pct)
        self.set_flag(keys.BATTERY_LOW, bool(low))
        self.set_flag(keys.BATTERY_LOW_IN, bool(low))


class Zones2BB(TopicLeaf):
    """Reads ``vehicle_state``; writes ``zone_distance`` and ``zoneWarning``. Always SUCCESS."""

    READS = (keys.VEHICLE,)
    WRITES = (keys.ZONE_DISTANCE, keys.ZONE_WARNING, keys.ZONE_WARNING_IN)
    INPUTS = (keys.ZONE_WARNING_IN,)

    def read(self) -> None:
        state = self.get(keys.VEHICLE)
        if state is None:
            dist, warn = math.inf, False
        else:
            dist, name = self.ctx.zones.check(state.north, state.east)
            warn = name is not None
        self.set(keys.ZONE_DISTANCE, dist)
        self.set_flag(keys.ZONE_WARNING, bool(warn))
        self.set_flag(keys.ZONE_WARNING_IN, bool(warn))


class Maneuver2BB(TopicLeaf):
    """Writes ``maneuver_state``, ``maneuverDone``, ``maneuverFailed``. Always SUCCESS."""

    WRITES = (keys.MANEUVER, keys.MANEUVER_DONE_IN, keys.MANEUVER_FAILED_IN)
    INPUTS = (keys.MANEUVER_DONE_IN, keys.MANEUVER_FAILED_IN)

    def read(self) -> None:
        ms = self.ctx.backend.maneuver_state()
        self.set(keys.MANEUVER, ms)
        self.set_flag(keys.MANEUVER_DONE_IN, bool(ms.status is ManeuverStatus.DONE))
        self.set_flag(keys.MANEUVER_FAILED_IN, bool(ms.status is ManeuverStatus.ERROR))


class Detections2BB(TopicLeaf):
    """Stores new detections in the tracker and derives the pipe inputs. Always SUCCESS.

    Reads ``now``, ``vehicle_state``, ``phase``; writes ``new_detections``, ``tracker``,
    ``pipeDetected`` (a fresh detection arrived), ``pipeLostTimeout`` (none for
    ``lost_timeout``), ``searchExpired`` (lost for longer than ``search_timeout``) and
    ``nearPipe`` (within ``tracking_distance`` of the tracking start point) and, searching for
    another pipe, ``budgetShort`` (the budget no longer covers one: ``budget.budget_short``).
    """

    READS = (keys.NOW, keys.VEHICLE, keys.PHASE, keys.BATTERY_PCT)
    WRITES = (keys.DETECTIONS, keys.TRACKER, keys.PIPE_DETECTED_IN, keys.PIPE_LOST_IN, keys.SEARCH_EXPIRED_IN,
              keys.NEAR_PIPE_IN, keys.BUDGET_SHORT_IN)
    INPUTS = (keys.PIPE_DETECTED_IN, keys.PIPE_LOST_IN, keys.SEARCH_EXPIRED_IN, keys.NEAR_PIPE_IN,
              keys.BUDGET_SHORT_IN)

    def read(self) -> None:
        tracker = self.get(keys.TRACKER)
        if tracker is None:
            tracker = PipeTracker(self.ctx.params, drift_rate=self.ctx.scenario.vehicle.navigation.drift_fraction)
            self.set(keys.TRACKER, tracker)
        now = self.get(keys.NOW, 0.0)
        phase = self.get(keys.PHASE, keys.Phase.SEARCH)
        new = list(self.ctx.detections.poll())
        fresh = False
        tracker.surveying = phase == keys.Phase.SEARCH
        if phase in (keys.Phase.SEARCH, keys.Phase.TRACK):
            for det in new:  # a sighting confirmed by one of them ends the search for the rest
                fresh = tracker.add(det, now, searching=tracker.lost(now)) or fresh
        lost = tracker.lost(now)
        expired = False
        if lost and phase == keys.Phase.TRACK:
            expired = tracker.search_expired(now)
        elif not lost:
            tracker.search_started = None
        state = self.get(keys.VEHICLE)
        if state is not None:
            tracker.log_odometry(now, state.north, state.east, state.depth,
                                 self.ctx.scenario.vehicle.navigation.gps_depth)
        target = tracker.standoff_point((state.north, state.east) if state is not None else None)
        near = (
            state is not None and target is not None
            and math.hypot(target[0] - state.north, target[1] - state.east) <= self.ctx.params.tracking_distance
        )
        self.set(keys.DETECTIONS, new)
        self.set_flag(keys.PIPE_DETECTED_IN, bool(fresh))
        self.set_flag(keys.PIPE_LOST_IN, bool(lost))
        self.set_flag(keys.SEARCH_EXPIRED_IN, bool(expired))
        self.set_flag(keys.NEAR_PIPE_IN, bool(near))
        short = phase == keys.Phase.SEARCH and budget_short(self.ctx, tracker, now, self.get(keys.BATTERY_PCT), state)
        self.set_flag(keys.BUDGET_SHORT_IN, bool(short))
