"""Maneuver leaves: each commands an IMC-style maneuver through the vehicle backend and watches it.

A maneuver is commanded on the leaf's first tick after (re)initialisation; the leaf then
returns RUNNING while it executes. ``maneuverDone``/``maneuverFailed`` only count from the
tick after the command, since the report read at the start of the commanding tick belongs to
the previous maneuver.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import ClassVar

import numpy as np
from py_trees.common import Status

from pipeinspect.guidance.maneuvers import (
    FollowPath,
    FollowReference,
    Goto,
    Maneuver,
    PopUp,
    Reference,
    Rows,
    StationKeeping,
    ZUnits,
)
from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.base import PHASE_VAR, REVERSED_VAR, STATUS_VAR, MissionLeaf
from pipeinspect.mission.budget import budget_short
from pipeinspect.mission.context import InspectionPass, MissionContext
from pipeinspect.mission.tracker import PipeTracker, extend_line, leg_intersection, near_polyline
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.verification.abstraction import Outcome, Value, Variable

REFERENCE_TIMEOUT = 5.0  # s: FollowReference fails without a Reference for this long
LOOKAHEAD = 25.0  # m ahead along the pipe for the tracking reference
RETARGET = 10.0  # m: re-command a Goto when its target moved this much
APPROACH_LEAD = 20.0  # m ahead along the pipe of the stand-off point the approach aims at


class ManeuverLeaf(MissionLeaf):
    READS: ClassVar[tuple[str, ...]] = (keys.NOW, keys.VEHICLE, keys.MANEUVER_DONE_IN, keys.MANEUVER_FAILED_IN)
    WRITES: ClassVar[tuple[str, ...]] = (keys.STATUS,)
    STATUS: ClassVar[keys.Status] = keys.Status.STEERING

    def initialise(self) -> None:
        self._commanded_at: float | None = None

    def now(self) -> float:
        return float(self.get(keys.NOW, 0.0))

    def vehicle(self) -> VehicleState | None:
        return self.get(keys.VEHICLE)

    def command(self, maneuver: Maneuver) -> None:
        self.ctx.command(maneuver)
        self._commanded_at = self.now()

    def _reported(self, key: str) -> bool:
        return self._commanded_at is not None and self._commanded_at < self.now() and bool(self.get(key, False))

    def done(self) -> bool:
        return self._reported(keys.MANEUVER_DONE_IN)

    def failed(self) -> bool:
        return self._reported(keys.MANEUVER_FAILED_IN)

    def running(self) -> Status:
        self.set(keys.STATUS, self.STATUS)
        return Status.RUNNING

    # model: by default a maneuver leaf is RUNNING forever
    def model_writes(self) -> tuple[Variable, ...]:
        return (STATUS_VAR,)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        return [(Status.RUNNING, {keys.STATUS: self.STATUS.value})]


class Surface(ManeuverLeaf):
    """Goto the surface straight ahead: RUNNING until shallower than 1 m, then SUCCESS.

    Reads ``surfaced``, ``vehicle_state``; writes ``status`` = m_surface. Never FAILURE: a
    failed Goto is commanded again.
    """

    READS = (*ManeuverLeaf.READS, keys.SURFACED_IN)
    STATUS = keys.Status.SURFACE
    AHEAD = 40.0  # m: the shortest Goto

    def update(self) -> Status:
        self.set(keys.STATUS, self.STATUS)
        if self.get(keys.SURFACED_IN, False):
            return Status.SUCCESS
        state = self.vehicle()
        if state is not None and (self._commanded_at is None or self.done() or self.failed()):
            v = self.ctx.scenario.vehicle
            # Far enough ahead for the whole climb: every new Goto costs DUNE's LAUV a few seconds of
            # headway at the plan start (measured against lauv-simulator-1).
            ahead = max(self.AHEAD, 1.2 * v.cruise_speed * state.depth / v.climb_rate(v.cruise_speed))
            lat, lon = self.ctx.latlon_rad(state.north + ahead * math.cos(state.psi), state.east + ahead * math.sin(state.psi))
            self.command(Goto(lat, lon, 0.0, ZUnits.DEPTH, v.cruise_speed))
        return Status.RUNNING

    def model_reads(self) -> tuple[str, ...]:
        return (keys.SURFACED_IN,)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        status = Status.SUCCESS if v[keys.SURFACED_IN] else Status.RUNNING
        return [(status, {keys.STATUS: self.STATUS.value})]


class KeepStation(ManeuverLeaf):
    """StationKeeping at the surface where the vehicle is: RUNNING forever (writes ``status`` = m_station).

    The surface brings a GPS fix: after ``popup_duration`` s up here, the error it revealed is
    spread back over the positions stored since the previous fix (the inspection's, mostly),
    as a pop-up's is. Reads ``tracker``.
    """

    READS = (*ManeuverLeaf.READS, keys.TRACKER)
    STATUS = keys.Status.STATION

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name, ctx)
        self.fix = NavigationFix(ctx, "surface")
        self._up_since: float | None = None

    def update(self) -> Status:
        state = self.vehicle()
        if state is not None and (self._commanded_at is None or self.failed()):
            lat, lon = self.ctx.latlon_rad(state.north, state.east)
            self.command(StationKeeping(lat, lon, 0.0, ZUnits.DEPTH, radius=20.0, duration=0.0,
                                        speed=self.ctx.scenario.vehicle.cruise_speed))
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        if state is not None and tracker is not None and self.fix.point not in tracker.fixes_done:
            if self._up_since is None:
                self._up_since = self.now()
                self.fix.begin(tracker.fix_before_surfacing, state)
            else:
                self.fix.watch(state)
                if self.now() - self._up_since >= self.ctx.params.popup_duration:
                    # The previous fix: the last before this surfacing (known once up here).
                    self.fix.finish(tracker, self.now(), True, tracker.fix_before_surfacing)
        return self.running()


class SurveyRows(ManeuverLeaf):
    """Rows over the survey area at survey altitude: RUNNING while it runs (``status`` = m_search).

    Resumes at the farthest row reached so far when re-entered (after a sighting that was
    lost, or after a pipe was inspected: the rows already flown are not flown again) — after
    an inspection, first by a Goto to each place where another pipe was seen crossing.
    A survey complete with no pipe found, its rows farther apart than the side-scan's ground
    range, is flown once more half a row across (``mission.survey_infill``): the strip under
    each row, in its nadir gap, was seen by no row.
    FAILURE (and ``phase`` = end) when the survey is complete, or when ``budgetShort`` says
    the budget no longer covers another pipe (then ``end_reason`` says why). Reads
    ``tracker``, ``budgetShort``, ``battery_pct``.
    """

    READS = (*ManeuverLeaf.READS, keys.TRACKER, keys.BUDGET_SHORT_IN, keys.BATTERY_PCT)
    WRITES = (keys.STATUS, keys.PHASE, keys.END_REASON)
    STATUS = keys.Status.SEARCH

    def __init__(self, name: str, ctx: MissionContext, infill: bool = True) -> None:
        super().__init__(name, ctx)
        self.infill = infill  # False: one lawnmower, whatever mission.survey_infill says (the predefined plan's)

    def initialise(self) -> None:
        super().initialise()
        self._to_crossing = False

    def update(self) -> Status:
        state = self.vehicle()
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        if self._to_crossing and tracker is not None and self.done():
            tracker.crossings.pop(0)  # been there: the survey goes on
            self._to_crossing = False
            self._commanded_at = None
        elif self.done() and self._infill_wanted(tracker):
            assert tracker is not None
            tracker.survey_offset, tracker.survey_row = 0.5 * self.ctx.params.survey_hstep, 0
            self._commanded_at = None
        elif self.done():
            self.set(keys.PHASE, keys.Phase.END)
            return Status.FAILURE
        if tracker is not None and tracker.search_since is None:
            tracker.search_since = self.now()
        if self.get(keys.BUDGET_SHORT_IN, False):  # another pipe found now could not be inspected and left
            reason = budget_short(self.ctx, tracker, self.now(), self.get(keys.BATTERY_PCT), state)
            self.set(keys.END_REASON, reason or "budget")
            self.set(keys.PHASE, keys.Phase.END)
            return Status.FAILURE
        if state is not None and (self._commanded_at is None or self.failed()):
            if tracker is not None and tracker.known and tracker.crossings:
                # Back to where another pipe was seen crossing an inspected one: flying along the
                # inspected pipe over the crossing, the side-scan sees the other on both sides.
                self._to_crossing = True
                lat, lon = self.ctx.latlon_rad(*tracker.crossings[0][:2])
                z, units = _survey_z(self.ctx.params.survey_depth, self.ctx.params.survey_altitude)
                self.command(Goto(lat, lon, z, units, self.ctx.scenario.vehicle.cruise_speed))
            else:
                row, offset = (tracker.survey_row, tracker.survey_offset) if tracker is not None else (0, 0.0)
                self.command(self._rows_from(row, offset))
        elif state is not None and tracker is not None and not self._to_crossing:
            tracker.survey_row = max(tracker.survey_row, self._row_at(state, tracker.survey_offset))
        return self.running()

    def _infill_wanted(self, tracker: PipeTracker | None) -> bool:
        """The survey just flown found no pipe and its rows leave the strip under each row unseen: the
        neighbouring rows' swaths do not reach it (with a tenth to spare, where the detector is weakest)."""
        p = self.ctx.params
        reach = swath_at(self.ctx.scenario.sensors.sidescan.range, p.survey_altitude if p.survey_depth <= 0.0 else 0.0)
        return (self.infill and p.survey_infill and tracker is not None and not tracker.known and tracker.survey_offset == 0.0
                and p.survey_hstep > 0.9 * reach and self.ctx.scenario.survey_area.width >= p.survey_hstep)

    def _row_at(self, state: VehicleState, offset: float) -> int:
        """The row the vehicle flies (or turns from) now, on rows shifted ``offset`` m across."""
        area, p = self.ctx.scenario.survey_area, self.ctx.params
        bearing = math.radians(area.bearing)
        across = -(state.north - area.north) * math.sin(bearing) + (state.east - area.east) * math.cos(bearing) - offset
        rows = int((area.width - offset) // p.survey_hstep)
        return min(max(int((across + 0.25 * p.survey_hstep) // p.survey_hstep), 0), rows)

    def _rows_from(self, row: int, offset: float) -> Rows:
        area, p = self.ctx.scenario.survey_area, self.ctx.params
        bearing = math.radians(area.bearing)
        right = (-math.sin(bearing), math.cos(bearing))
        across = offset + row * p.survey_hstep
        start_n, start_e = area.north + across * right[0], area.east + across * right[1]
        lat, lon = self.ctx.latlon_rad(start_n, start_e)
        z, units = _survey_z(p.survey_depth, p.survey_altitude)
        return Rows(lat, lon, bearing, max(area.width - across, p.survey_hstep), area.length,
                    p.survey_hstep, z, units, self.ctx.scenario.vehicle.cruise_speed, coff=15.0,
                    flags=Rows.FLG_CURVE_RIGHT)

    def model_reads(self) -> tuple[str, ...]:
        return (keys.MANEUVER_DONE_IN,)

    def model_writes(self) -> tuple[Variable, ...]:
        return (STATUS_VAR, PHASE_VAR)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        # ``budgetShort`` is read here only, at this one decision: in the model it is this leaf's
        # free choice to end the survey at any tick, not an environment input whose value every
        # later state would carry (that doubled the model).
        running = (Status.RUNNING, {keys.STATUS: self.STATUS.value})
        ended = (Status.FAILURE, {keys.PHASE: keys.Phase.END.value})
        if v[keys.MANEUVER_DONE_IN]:
            return [ended, running]  # the survey complete, or a crossing reached: the survey goes on
        return [running, ended]  # the budget no longer covers another pipe


def _survey_z(depth: float, altitude: float) -> tuple[float, ZUnits]:
    return (depth, ZUnits.DEPTH) if depth > 0.0 else (altitude, ZUnits.ALTITUDE)


class ApproachPipe(ManeuverLeaf):
    """Goto beside the last detection, ahead along the pipe: RUNNING (``status`` = m_steering) until within the tracking
    distance, then SUCCESS with ``phase`` = track. Reads ``nearPipe``, ``tracker``."""

    READS = (*ManeuverLeaf.READS, keys.NEAR_PIPE_IN, keys.TRACKER, keys.BATTERY_PCT)
    WRITES = (keys.STATUS, keys.PHASE)
    STATUS = keys.Status.STEERING

    def initialise(self) -> None:
        super().initialise()
        self._target: tuple[float, float] | None = None
        self._sign = 0.0

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        state = self.vehicle()
        if self.get(keys.NEAR_PIPE_IN, False):
            if tracker is not None and state is not None:
                tracker.start_tracking(state.north, state.east, state.psi)
            if tracker is not None and tracker.work_since is None:
                tracker.work_since = (self.now(), self.get(keys.BATTERY_PCT))
            self.set(keys.PHASE, keys.Phase.TRACK)
            self.set(keys.STATUS, keys.Status.TRACKING)
            return Status.SUCCESS
        here = (state.north, state.east) if state is not None else None
        target = tracker.standoff_point(here) if tracker is not None else None
        if target is not None and tracker is not None and tracker.direction is not None and state is not None:
            # Aim ahead along the pipe (the way the vehicle heads, chosen once), so the vehicle
            # arrives heading along it rather than along the survey row.
            d = tracker.direction
            if self._sign == 0.0:
                self._sign = 1.0 if math.cos(state.psi) * d[0] + math.sin(state.psi) * d[1] >= 0.0 else -1.0
            target = (target[0] + self._sign * APPROACH_LEAD * d[0], target[1] + self._sign * APPROACH_LEAD * d[1])
        if target is not None and (
            self._target is None or math.dist(target, self._target) > RETARGET or self.failed() or self.done()
        ):
            self._target = target
            lat, lon = self.ctx.latlon_rad(*target)
            z, units = _survey_z(self.ctx.params.survey_depth, self.ctx.params.tracking_altitude)
            self.command(Goto(lat, lon, z, units, self.ctx.scenario.vehicle.cruise_speed))
        return self.running()

    def model_reads(self) -> tuple[str, ...]:
        return (keys.NEAR_PIPE_IN,)

    def model_writes(self) -> tuple[Variable, ...]:
        return (STATUS_VAR, PHASE_VAR)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        if v[keys.NEAR_PIPE_IN]:
            return [(Status.SUCCESS, {keys.PHASE: keys.Phase.TRACK.value, keys.STATUS: keys.Status.TRACKING.value})]
        return [(Status.RUNNING, {keys.STATUS: self.STATUS.value})]


class TrackPipe(ManeuverLeaf):
    """FollowReference along the estimated pipe line at the stand-off: RUNNING (``status`` = m_tracking).

    Streams a Reference every tick, ``LOOKAHEAD`` m ahead. Reads ``tracker``; a failed
    FollowReference is started again. Never SUCCESS or FAILURE: the conditions above it decide.
    """

    READS = (*ManeuverLeaf.READS, keys.TRACKER)
    STATUS = keys.Status.TRACKING

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        state = self.vehicle()
        if state is None or tracker is None:
            return self.running()
        if tracker.side == 0.0 or tracker.direction is None:
            tracker.start_tracking(state.north, state.east, state.psi)
        if self._commanded_at is None or self.failed():
            self.command(FollowReference(timeout=REFERENCE_TIMEOUT))
        ref = tracker.reference(state.north, state.east, LOOKAHEAD) or tracker.standoff_point()
        if ref is not None:
            lat, lon = self.ctx.latlon_rad(*ref)
            z, units = _survey_z(self.ctx.params.survey_depth, self.ctx.params.tracking_altitude)
            self.ctx.reference(Reference(lat, lon, z, units, self.ctx.params.tracking_speed))
        return self.running()


class LocalSearch(ManeuverLeaf):
    """Arcs centred on the last fresh detection: RUNNING (``status`` = m_search).

    The continuation of a lost pipe leaves its last detection in some direction within
    ``local_search_sweep`` of the old one (a bend of up to 90° either way, an S-bend), maybe
    after a buried stretch of up to ``local_search_reach`` m. A closed-enough arc around the
    last detection crosses every such continuation, and the side-scan sees the crossing pipe
    across its whole swath, so rings spaced by about 1.6 swaths — the first close in, the
    last past the reach — cover every plausible continuation. One FollowPath flies them all;
    its end (or a deadline from its length) expires the search timer, so an end is declared
    only after the pattern is covered. Reads ``tracker``.
    """

    READS = (*ManeuverLeaf.READS, keys.TRACKER)
    STATUS = keys.Status.SEARCH

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        state = self.vehicle()
        if tracker is None or state is None or tracker.frontier is None:
            return self.running()
        if self._commanded_at is not None and self.done():
            tracker.search_deadline = self.now()  # the pattern is covered: nothing found
        elif self._commanded_at is None or self.failed():
            path, length = self._pattern(tracker, state)
            self.command(path)
            speed = self.ctx.scenario.vehicle.cruise_speed
            tracker.search_deadline = self.now() + 1.3 * length / speed + 60.0
        return self.running()

    def _pattern(self, tracker: PipeTracker, state: VehicleState) -> tuple[FollowPath, float]:
        p = self.ctx.params
        assert tracker.frontier is not None
        d = tracker.direction or (math.cos(state.psi), math.sin(state.psi))
        swath = search_swath(self.ctx)
        tracker.reach = search_radii(swath, p.local_search_reach)[-1] + swath
        pts = ring_points(tracker.frontier, d, tracker.side or 1.0, swath, p.local_search_reach, p.local_search_sweep,
                          p.local_search_probe, p.standoff)
        tracker.probe_reach = search_radii(swath, p.local_search_reach)[-1] + p.local_search_probe + 0.5 * swath \
            if p.local_search_probe > 0.0 else 0.0
        here = (state.north, state.east)
        length = math.dist(here, pts[0]) + sum(math.dist(a, b) for a, b in zip(pts, pts[1:], strict=False))
        z, units = _survey_z(p.survey_depth, p.tracking_altitude)
        return follow_path(self.ctx, pts, z, units, self.ctx.scenario.vehicle.cruise_speed), length


def ring_points(centre: tuple[float, float], direction: tuple[float, float], side: float, swath: float,
                reach: float, sweep_deg: float, probe: float = 0.0, standoff: float = 0.0) -> list[tuple[float, float]]:
    """The local search's arcs about ``centre`` (the last fresh detection), ``sweep_deg`` either
    side of ``direction``, the first on ``side`` (+1 right, -1 left), alternating; then, when
    ``probe`` > 0, a leg along the lost line from the last ring ``probe`` m on, ``standoff``
    beside it. An arc sees a straight continuation only where it crosses it, so a pipe buried
    (or too deeply covered for the detector) at both crossings would be missed: flown along,
    the side-scan sees it wherever it re-emerges on the leg."""
    fn, fe = centre
    d = direction
    right = (-d[1], d[0])
    sweep = math.radians(sweep_deg)
    n_pts = max(4, math.ceil(2 * sweep / math.radians(10.0)))
    pts: list[tuple[float, float]] = []
    radii = search_radii(swath, reach)
    for k, r in enumerate(radii):
        sign = side if k % 2 == 0 else -side  # start on the vehicle's side, alternate
        for j in range(n_pts + 1):
            a = sign * (sweep - 2 * sweep * j / n_pts)
            pts.append((fn + r * (math.cos(a) * d[0] + math.sin(a) * right[0]),
                        fe + r * (math.cos(a) * d[1] + math.sin(a) * right[1])))
    if probe > 0.0:
        last = radii[-1]
        s = math.copysign(1.0, (pts[-1][0] - fn) * right[0] + (pts[-1][1] - fe) * right[1])  # the side it ended on
        for along in (last, last + probe):
            pts.append((fn + along * d[0] + s * standoff * right[0], fe + along * d[1] + s * standoff * right[1]))
    return pts


def search_swath(ctx: MissionContext) -> float:
    """Ground range of the side-scan's swath edge at the tracking altitude (m)."""
    return swath_at(ctx.scenario.sensors.sidescan.range, ctx.params.tracking_altitude)


def swath_at(sidescan_range: float, altitude: float) -> float:
    """Ground range of a side-scan's swath edge at ``altitude`` (m)."""
    return math.sqrt(max(sidescan_range * sidescan_range - altitude * altitude, 1.0))


def search_radii(swath: float, reach: float) -> list[float]:
    """Ring radii about the last detection: the first close in (its inner side reaches the
    centre), then 1.6 swaths apart, until the rings' swaths reach ``reach`` + half a swath."""
    radii = [0.6 * swath]
    while radii[-1] + swath < reach + 0.5 * swath:
        radii.append(radii[-1] + 1.6 * swath)
    return radii


def follow_path(ctx: MissionContext, pts: Sequence[tuple[float, float]], z: float, units: ZUnits, speed: float) -> FollowPath:
    """One FollowPath through local (north, east) points, relative to the first."""
    lat, lon = ctx.latlon_rad(*pts[0])
    n0, e0 = pts[0]
    rel = tuple((n - n0, e - e0, 0.0) for n, e in pts)
    return FollowPath(lat, lon, z, rel, units, speed)


class ReturnToLastKnown(ManeuverLeaf):
    """First end reached: [a GPS pop-up, see :class:`NavigationFix`], then Goto beside the last
    known pipe position, then reverse the tracking. A sighting on the way resumes the tracking,
    except on the pass's MAX_RETURNS-th return (``tracker.returns``): that one is flown to its end.

    RUNNING (``status`` = m_steering) until the Goto is done, then SUCCESS with ``reversed``.
    Reads ``tracker``, ``maneuverDone``.
    """

    READS = (*ManeuverLeaf.READS, keys.TRACKER)
    WRITES = (keys.STATUS, keys.REVERSED)
    STATUS = keys.Status.STEERING

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name, ctx)
        self.fix = NavigationFix(ctx, "first_end")

    def initialise(self) -> None:
        super().initialise()
        self._fixing = False

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        state = self.vehicle()
        if self._fixing and tracker is not None and state is not None:
            self.fix.watch(state)
            if self.done() or self.failed():
                self.fix.finish(tracker, self.now(), self.done())
                self._fixing = False
                self._commanded_at = None
            else:
                return self.running()
        elif self.done():
            if tracker is not None:
                tracker.reverse(self.now())
            self.set(keys.REVERSED, True)
            return Status.SUCCESS
        if self._commanded_at is None and tracker is not None and state is not None and self.fix.wanted(tracker):
            self.command(self.fix.popup(tracker, state))
            self._fixing = True
            return self.running()
        target = tracker.standoff_point() if tracker is not None else None
        if target is not None and (self._commanded_at is None or self.failed()):
            if self._commanded_at is None and tracker is not None:
                tracker.returns += 1
            lat, lon = self.ctx.latlon_rad(*target)
            z, units = _survey_z(self.ctx.params.survey_depth, self.ctx.params.tracking_altitude)
            self.command(Goto(lat, lon, z, units, self.ctx.scenario.vehicle.cruise_speed))
        return self.running()

    def model_reads(self) -> tuple[str, ...]:
        return (keys.MANEUVER_DONE_IN,)

    def model_writes(self) -> tuple[Variable, ...]:
        return (STATUS_VAR, REVERSED_VAR)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        if v[keys.MANEUVER_DONE_IN]:
            return [(Status.SUCCESS, {keys.REVERSED: True}), (Status.RUNNING, {keys.STATUS: self.STATUS.value})]
        return [(Status.RUNNING, {keys.STATUS: self.STATUS.value})]


class NavigationFix:
    """A GPS pop-up (IMC PopUp) at one of the points the mission chooses, and the retroactive
    correction of the stored positions — a stage of the maneuver leaf that flies it (the
    return at the first end, the inspection), so the tree and its model stay as they are.

    ``point`` is ``first_end`` (where the vehicle is) or ``before_inspection`` (on the
    inspection route's approach, APPROACH m before its first point: the PopUp ends back at
    depth there, so the pass starts after a turn and a short level run). Wanted when the scenario's ``popup_at`` names the point and at least
    ``popup_min_distance`` m were travelled since the last fix, once per point. While the
    PopUp runs, the jump of the navigation estimate at the surface (its motion that its
    velocity does not explain) is the error the fix reveals; the tracker spreads it back
    along the track since the previous fix. A failed PopUp gives up the fix, not the mission.
    """

    APPROACH = 25.0  # m of level approach to the route on top of the dive

    def __init__(self, ctx: MissionContext, point: str) -> None:
        self.ctx = ctx
        self.point = point
        self._prev: VehicleState | None = None
        self._jump = (0.0, 0.0)
        self._readings: list[tuple[float, float]] = []  # the jump so far at each tick at the surface
        self._since = 0.0

    def wanted(self, tracker: PipeTracker | None) -> bool:
        p = self.ctx.params
        if tracker is None or self.point in tracker.fixes_done:
            return False
        if self.point not in p.popup_at or tracker.distance_since_fix() < p.popup_min_distance:
            tracker.fixes_done.add(self.point)
            return False
        return True

    def popup(self, tracker: PipeTracker, state: VehicleState, route: Sequence[tuple[float, float]] = ()) -> PopUp:
        """The PopUp to command now (and start watching the estimate)."""
        self.begin(tracker.last_fix_time, state)
        p = self.ctx.params
        speed = self.ctx.scenario.vehicle.cruise_speed
        timeout = 900.0
        if self.point == "before_inspection" and len(route) >= 2:
            (an, ae), (bn, be) = route[0], route[1]
            seg = math.hypot(bn - an, be - ae) or 1.0
            back = self.APPROACH  # the PopUp dives back to the route's depth itself, at its point
            target = (an - back * (bn - an) / seg, ae - back * (be - ae) / seg)
            lat, lon = self.ctx.latlon_rad(*target)
            timeout += math.dist(target, (state.north, state.east)) / speed
            z, units = p.inspection_altitude, ZUnits.ALTITUDE  # back down at camera altitude for the pass
            return PopUp(lat, lon, z, units, speed, duration=p.popup_duration, timeout=timeout, flags=0)
        lat, lon = self.ctx.latlon_rad(state.north, state.east)
        return PopUp(lat, lon, 0.0, ZUnits.DEPTH, speed, duration=p.popup_duration, timeout=timeout,
                     flags=PopUp.FLG_CURR_POS)

    def begin(self, since: float, state: VehicleState) -> None:
        """Start watching the estimate for the fix; the previous fix was at ``since``."""
        self._since = since
        self._prev = state.copy()
        self._jump = (0.0, 0.0)
        self._readings = []

    def watch(self, state: VehicleState) -> None:
        """Accumulate the estimate's jumps at the surface."""
        prev = self._prev
        self._prev = state.copy()
        if prev is None or state.depth > self.ctx.scenario.vehicle.navigation.gps_depth + 0.5:
            return
        dt = state.t - prev.t
        dn = state.north - prev.north - 0.5 * (state.vn + prev.vn) * dt
        de = state.east - prev.east - 0.5 * (state.ve + prev.ve) * dt
        self._jump = (self._jump[0] + dn, self._jump[1] + de)
        if state.depth <= self.ctx.scenario.vehicle.navigation.gps_depth:
            self._readings.append(self._jump)

    def frame_error(self) -> tuple[float, float]:
        """The error of the frame the last reading set, against the mean of the later half of the
        readings at the surface: one GPS reading is metres off, their mean much less (the later
        half: a navigation filter that converges on the fixes is nearest the truth at the end)."""
        later = self._readings[len(self._readings) // 2:]
        if not later:
            return (0.0, 0.0)
        return (self._jump[0] - sum(r[0] for r in later) / len(later),
                self._jump[1] - sum(r[1] for r in later) / len(later))

    def finish(self, tracker: PipeTracker, now: float, ok: bool, since: float | None = None) -> None:
        """The PopUp ended: correct the stored positions if it got its fix (the previous fix at
        ``since``, by default the one before the PopUp began)."""
        tracker.fixes_done.add(self.point)
        if ok:
            tracker.apply_fix(self._since if since is None else since, now, self._jump, self.ctx.frame.latlon,
                              self.frame_error())


def dive_distance(ctx: MissionContext, state: VehicleState) -> float:
    """Metres travelled at the inspection speed while descending from the surface to camera altitude."""
    v = ctx.scenario.vehicle
    depth = max(state.depth + state.altitude - ctx.params.inspection_altitude, 0.0)
    return 1.5 * depth / v.climb_rate(ctx.params.inspection_speed) * ctx.params.inspection_speed


class PipelineTracked(MissionLeaf):
    """Both ends reached: plan the inspection over the stored positions; SUCCESS with ``phase`` = inspect.

    Reads ``tracker``; writes ``phase``, ``inspection``.
    """

    READS = (keys.TRACKER, keys.VEHICLE)
    WRITES = (keys.PHASE, keys.INSPECTION)

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        state = self.get(keys.VEHICLE)
        here = (state.north, state.east) if state is not None else None
        waypoints = tracker.inspection_waypoints(self.ctx.params.inspection_spacing, here) if tracker else []
        if tracker is not None:
            tracker.end_to_end = True
        self.set(keys.INSPECTION, waypoints)
        self.set(keys.PHASE, keys.Phase.INSPECT)
        return Status.SUCCESS

    def model_writes(self) -> tuple[Variable, ...]:
        return (PHASE_VAR,)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        return [(Status.SUCCESS, {keys.PHASE: keys.Phase.INSPECT.value})]


class InspectSegments(ManeuverLeaf):
    """One FollowPath over the stored route at camera altitude, corrected by what it sees.

    The route was stored in the navigation frame of an hour ago; the frame has drifted since
    and the current pushes the vehicle off. The camera (and the side-scan, where the pipe
    leaves the footprint or lies under sand) says where the pipe is relative to the vehicle:
    its cross-track offset from the route, filtered, shifts the rest of the route
    (re-commanded at most every ``REISSUE_PERIOD``, ``REISSUE_URGENT`` when it is large), and each sighting is stored as a
    corrected pipe position. When a leg's first correction is large and comes within its first
    metres (at the route's start or past a bend), those metres lay beside the pipe, out of the
    camera's view: the leg is flown again from its start on the corrected line (at most
    MAX_RESTARTS a pass). A bend sharper than TURNABOUT_TURN is not turned on the route (the turn
    cuts the corner, out of the camera's view): the leg is flown OVERSHOOT past it and the next
    leg from its start, after a lead-in. Where the camera lost the pipe on ground the side-scan had mapped and
    no side-scan line comes, the pass sweeps the camera across the route. First, when wanted, a GPS pop-up on the route's approach
    (:class:`NavigationFix`) corrects the stored positions and the route is planned again. RUNNING (``status`` = m_inspect) while the path runs; SUCCESS
    with ``phase`` = end when it is done. Reads ``inspection``, ``new_detections``,
    ``tracker``, ``maneuverDone``.
    """

    READS = (*ManeuverLeaf.READS, keys.INSPECTION, keys.DETECTIONS, keys.TRACKER)
    WRITES = (keys.STATUS, keys.PHASE, keys.INSPECTION)
    STATUS = keys.Status.INSPECT
    REISSUE_PERIOD = 15.0  # s between route corrections (each restarts the FollowPath: few plan changes)
    URGENT_OFFSET = 1.2  # m: a filtered offset this large is corrected after only REISSUE_URGENT
    REISSUE_URGENT = 4.0  # s (the camera sees ±2.8 m: a kink of the stored route leaves it in ~10 m)
    MIN_SHIFT = 0.4  # m: smaller filtered offsets are left alone
    GAIN = 0.5  # weight of each new cross-track measurement in the filtered offset
    SONAR_GATE = 15.0  # m: sonar detections farther from the route are not this pipe
    SONAR_AGREE = 6.0  # m: … nor those this far from where the filtered offset puts it
    LEAD_IN = 25.0  # m of straight approach before the route's first point
    TURN_ROOM = 30.0  # m more of it when the vehicle must turn about to start the route
    ON_ROUTE = 12.0  # m: farther from the route, the vehicle is still joining it
    CAMERA_FRESH = 4.0  # s: the camera saw the pipe this recently: the side-scan is not needed
    SONAR_LEASH = 3.0  # m: the side-scan moves the route at most this far from where the camera last saw the pipe
    NADIR_GROUND = 1.5  # m: side-scan returns closer to the track than this are not measured (the camera sees them)
    ABEAM_BEHIND, ABEAM_AHEAD = 30.0, 15.0  # m of route behind / ahead of the vehicle a sighting is measured against
    LEASH_TURN = math.radians(30.0)  # a route turning more than this is a bend: past it, the side-scan is free again
    BEND_CONFIRM = 20.0  # m past a bend before a camera sighting confirms the new leg's line
    RESTART_OFFSET = 1.8  # m: a leg's first correction this large, made within RESTART_WITHIN of its start, …
    RESTART_WITHIN = 50.0  # m (the route's 20 m overrun + 30 m): … means the camera missed the leg's first metres: fly them again
    RESTART_MOVED = 2.4  # m: so do corrections adding up to this (the camera's half-width) within RESTART_WITHIN
    RESTART_FIRST_SEEN = 20.0  # m: … and a first one made this soon after the camera first saw the leg's pipe, …
    RESTART_BLIND = 10.0  # m: … when it had flown this much of the leg where the pipe shows without seeing it
    MAX_RESTARTS = 3  # per pass (each costs a turn about and a lead-in, ~3 min)
    SAME_LEG = 5.0  # m: a restart starting this close to an earlier one's start flies the same leg again
    TURNABOUT_TURN = math.radians(45.0)  # a bend sharper than this is not turned on the route: …
    OVERSHOOT = 20.0  # m … the leg is flown this far past it, then the next leg from its start, after a lead-in
    # Where the camera, following the pipe into a sharp bend, loses it says where the bend lies
    # along the leg: the one error of the frame the camera cannot see along a straight leg.
    CORNER_FOLLOWED = 15.0  # m of unbroken camera sightings (no gap over CORNER_GAP) up to where it lost the pipe
    CORNER_GAP = 3.0  # m
    CORNER_LAG = 1.0  # m the camera still sees the pipe past a bend of 90 degrees or more (its footprint's forward reach)
    CORNER_LAG_ACROSS = 2.0  # m: past a gentler bend the leaving pipe stays in the footprint LAG_ACROSS × cot(turn) longer
    CORNER_SLIP_MIN = 1.5  # m: a smaller slip is left alone
    CORNER_SHORT_MAX = 15.0  # m: the camera lost the pipe farther short of the bend than this: for another reason
    CORNER_NEXT_MIN = 40.0  # m of route past the bend, or it is a hook at the route's end (the camera lost the pipe's end)
    # END_EXTENDs more past the bend while the camera still sees the pipe near the overshoot's end (a farther
    # overshoot, the camera still on the pipe 42 m past a "bend" of a 3 %-drift route that was none, moved the next legs 40 m)
    CORNER_EXTENDS = 1
    ABOUT_ROOM = 25.0  # m more TURN_ROOM for a leg flown again or past a turnabout: the vehicle comes about ~180 degrees
    WEAVE_AFTER = 20.0  # m flown without a camera sighting (and no side-scan line) before the camera sweeps across
    WEAVE_AMPLITUDE = 4.0  # m each side of the route: with the ±2.4 m footprint, a pipe up to ~6 m off is seen
    WEAVE_WAVELENGTH = 48.0  # m along the route per sweep cycle
    WEAVE_SPACING = 8.0  # m between the weave's points
    WEAVE_LENGTH = 96.0  # m of route per weave (two cycles), then WEAVE_AFTER straight
    SUPPORT_STEP, SUPPORT_RADIUS = 5.0, 8.0  # m: a route point with a stored position this close is where the pipe shows
    LOST_AFTER = 60.0  # m flown where the pipe shows without a camera sighting: the camera's line is lost, …
    LOST_WINDOW, LOST_AGREE, LOST_RETURNS = 40.0, 1.5, 4  # … and side-scan returns over the last 40 m, 4 of them within 1.5 m, give the line
    END_SEEN = 8.0  # m: the camera saw the pipe this close to the route's end: the pipe goes on …
    END_EXTEND = 20.0  # m: … so the pass follows it on this much further along the last leg …
    MAX_EXTENDS = 25  # … at most this many times (500 m: a track that stopped at a buried stretch ended 150 m short)

    def __init__(self, name: str, ctx: MissionContext) -> None:
        super().__init__(name, ctx)
        self.fix = NavigationFix(ctx, "before_inspection")

    def initialise(self) -> None:
        super().initialise()
        self._fixing = False
        self._shift = (0.0, 0.0)
        self._camera_shift: tuple[float, float] | None = None  # the shift of the route on which the camera last saw the pipe
        self._camera_progress = 0.0  # … and how far along the route it was then
        self._followed_from = 0.0  # arc where the camera's current unbroken run of sightings began
        # (leg's arc, arc where the camera first saw the pipe on it, BEND_CONFIRM or more past its start)
        self._leg_seen: tuple[float, float] | None = None
        self._beyond: list[tuple[float, float]] = []  # (arc, offset): side-scan returns the gates kept out
        self._offset: float | None = None
        self._seen = 0
        self._route: list[tuple[float, float]] = []
        self._last_issue = -math.inf
        self._camera_at = -math.inf
        self._progress = 0.0  # m along the route flown so far
        self._lead_in = 0.0
        self._pass: InspectionPass | None = None
        # the (unshifted) leg starts flown again, and whether the camera saw the correction that did it
        self._restarted: list[tuple[tuple[float, float], bool]] = []
        self._leg_base: tuple[float, float, float] | None = None  # (leg's arc, the shift when its corrections began)
        self._leg_starts: list[float] = [0.0]
        self._leg_behind: list[tuple[float, float]] = []  # after a turnabout: the leg before the bend
        self._corrected_at = -math.inf
        self._weave_end: float | None = None  # arc where the weave being flown ends
        self._support: list[bool] | None = None  # per SUPPORT_STEP of route: stored positions near it
        self._straight_from = 0.0  # arc where the last weave ended
        self._extends = 0  # END_EXTENDs flown past the route's end
        self._planned: list[tuple[float, float]] = []  # the route as planned, past a turnabout too (lead-in first)
        self._after_turnabout: list[tuple[float, float]] = []  # the legs past the sharp bend this leg ends at
        self._bend_at = 0  # the index of that bend in the route …
        self._bend_arc = math.inf  # … and its arc (inf: the route ends at no sharp bend)
        self._overshoots = 0  # END_EXTENDs flown on past it
        self.ctx.camera_sightings.clear()

    def update(self) -> Status:
        waypoints: list[tuple[float, float]] = self.get(keys.INSPECTION) or []
        state = self.vehicle()
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        if self._fixing and state is not None and tracker is not None:
            self.fix.watch(state)
            if not (self.done() or self.failed()):
                return self.running()
            fixed = self.done()
            self.fix.finish(tracker, self.now(), fixed)
            self._fixing = False
            self._commanded_at = None
            if fixed:  # the stored positions moved: plan the route again from them
                waypoints = tracker.inspection_waypoints(self.ctx.params.inspection_spacing, (state.north, state.east))
                self.set(keys.INSPECTION, waypoints)
        elif (self._commanded_at is None and state is not None and tracker is not None and len(waypoints) >= 2
              and self.fix.wanted(tracker)):
            self.command(self.fix.popup(tracker, state, waypoints))
            self._fixing = True
            return self.running()
        if (state is not None and self._commanded_at is not None and self.done() and self._after_turnabout
                and not self._overshoot_on(state)):
            # Past the sharp bend: the next leg from its start. It was stored at another time, off
            # by another navigation error, so the camera's last line does not hold for it.
            next_legs, self._camera_shift = self._after_turnabout, None
            if self._pass is not None:
                self._pass.turnabouts += 1
            self._shift = self._past_corner_shift()
            behind = self._shifted_route()[:self._bend_at + 1]  # the leg flown, up to the bend
            self._start(state, next_legs, again=True)
            self._leg_behind = behind  # the leg's start is the bend: a sighting there confirms neither leg
            return self.running()
        if (state is not None and len(waypoints) >= 2 and self._commanded_at is not None and self.done()
                and self._extend_past_end(state)):
            return self.running()
        if len(waypoints) < 2 or (self._commanded_at is not None and self.done()):
            if self._pass is not None:
                self._pass.ended_at = self.now()
            self.ctx.camera_on = False
            self.set(keys.PHASE, keys.Phase.END)
            return Status.SUCCESS
        if state is None:
            return self.running()
        if self._commanded_at is None or self.failed():
            self._start(state, waypoints)
            return self.running()
        seen_before = self._camera_at
        self._measure(state)
        if self._progress > self._bend_arc:
            # On past a sharp bend the camera may see the next leg's pipe: corrected towards it,
            # the route chased it sideways (and the next leg started from that shift). The camera
            # only says how far on it still sees the pipe (:meth:`_past_corner_shift`).
            return self.running()
        if self._weave_end is not None and self._camera_at > seen_before:
            # The weave found the pipe again: back onto the line it showed (or the route, if on it).
            if self._offset is not None and abs(self._offset) >= self.MIN_SHIFT:
                self._correct(state)
            else:
                self._issue(state, self._progress + 3.0)
        elif (self._offset is not None and self._seen >= 3 and abs(self._offset) >= self.MIN_SHIFT
                and self.now() - self._last_issue >= (self.REISSUE_URGENT if abs(self._offset) >= self.URGENT_OFFSET
                                                      else self.REISSUE_PERIOD)):
            self._correct(state)
        elif (line := self._lost_line()) is not None:
            # The camera's line is lost and the side-scan keeps seeing the pipe off it, beyond the
            # leash (1 % drift over a long pass: 7 m off for 300 m, and no sweep reached it).
            self._offset, self._camera_shift, self._beyond = line, None, []
            self._correct(state)
        elif self._weave_end is None and self._blind() >= self.WEAVE_AFTER:
            self._weave(state)
        elif self._weave_end is not None and self._progress >= self._weave_end:
            self._weave_end, self._straight_from = None, self._progress  # a stretch straight again, then another weave
        return self.running()

    def _overshoot_on(self, state: VehicleState) -> bool:
        """The overshoot past a sharp bend ran out while the camera still saw the pipe near its end:
        the pipe's bend lies farther on (at 2 % drift, 23 m past the route's). Fly on END_EXTEND
        along it (at most CORNER_EXTENDS times), so that where the camera loses the pipe places
        the bend (:meth:`_past_corner_shift`). RUNNING (True) while it does."""
        if not self._fly_on(state, self._overshoots, self.CORNER_EXTENDS):
            return False
        self._overshoots += 1
        return True

    def _fly_on(self, state: VehicleState, flown: int, most: int) -> bool:
        """With fewer than ``most`` extensions ``flown`` and the camera's last sighting within END_SEEN
        of the route's end: the route extended END_EXTEND along its last leg and flown on (True)."""
        total = _length(self._route)
        if flown >= most or self._camera_progress < total - self.END_SEEN:
            return False
        self._route.append(extend_line(self._route[-2], self._route[-1], self.END_EXTEND))
        self._issue(state, max(self._progress, total - self.END_SEEN))
        return True

    def _extend_past_end(self, state: VehicleState) -> bool:
        """The route ran out while the camera still saw the pipe (the side-scan saw its last metres
        late, or a sharp bend ended the track): follow it on along the last leg, END_EXTEND at a
        time, while the camera keeps seeing it near the end (at most MAX_EXTENDS)."""
        if not self._fly_on(state, self._extends, self.MAX_EXTENDS):
            return False
        self._extends += 1
        if self._pass is not None:
            self._pass.extends += 1
            self._pass.route = (*self._pass.route, self._route[-1])
        return True

    def _blind(self, after: float | None = None) -> float:
        """Metres of the route flown, past the lead-in, since the camera last saw the pipe (or since the
        last weave; or since arc ``after``), counting only where side-scan positions were stored (the
        pipe shows there)."""
        if self._progress < self._lead_in:
            return 0.0
        since = max(self._camera_progress, self._straight_from, self._lead_in) if after is None else max(after, self._lead_in)
        if self._support is None:
            return self._progress - since
        step = self.SUPPORT_STEP  # only where the pipe is expected to show: a buried stretch is no loss of sight
        return step * sum(self._support[int(since // step) + 1:int(self._progress // step) + 1])

    def _lost_line(self) -> float | None:
        """Where the side-scan's kept-out returns place the pipe (a route offset), once LOST_AFTER
        metres were flown blind where it shows; else None (see :func:`_agreed_offset`)."""
        if self._blind(self._camera_progress) < self.LOST_AFTER:
            return None
        return _agreed_offset(self._beyond, self._progress - self.LOST_WINDOW, self.LOST_AGREE, self.LOST_RETURNS)

    def _weave(self, state: VehicleState) -> None:
        """Sweep the camera across the route (±WEAVE_AMPLITUDE): the pipe left the camera's view and
        the side-scan gives no line for it (near nadir, or the detector misses it there). SUCCESS of
        the search is a camera sighting; a buried stretch costs a few per cent more path."""
        route = self._shifted_route()
        total = _length(route)
        a0 = self._progress + 3.0
        length = min(self.WEAVE_LENGTH, total - a0 - self.WEAVE_SPACING)
        if length < 2.0 * self.WEAVE_SPACING:
            self._straight_from = self._progress  # too close to the end to sweep
            return
        pts = []
        for i in range(int(length // self.WEAVE_SPACING) + 1):
            s = i * self.WEAVE_SPACING
            (n, e), (rn, re) = _remaining(route, a0 + s)[0], _normal_at(route, a0 + s)
            w = self.WEAVE_AMPLITUDE * math.sin(2.0 * math.pi * s / self.WEAVE_WAVELENGTH)
            pts.append((n + w * rn, e + w * re))
        pts += _remaining(route, a0 + length + self.WEAVE_SPACING)
        self._follow(pts)
        self._weave_end = a0 + length
        if self._pass is not None:
            self._pass.weaves += 1

    def _start(self, state: VehicleState, waypoints: list[tuple[float, float]], again: bool = False) -> None:
        """Command the route from its first point (shifted by the correction so far), with a
        lead-in along the first leg: the vehicle is aligned with the pipe, at camera altitude
        and crabbing into the current by the time it reaches the first end."""
        # (A restart's waypoints may begin with a point twice: the leg's start, cut from the route.)
        (an, ae) = waypoints[0]
        (bn, be) = next((p for p in waypoints[1:] if math.dist(p, waypoints[0]) > 1.0), waypoints[-1])
        seg = math.hypot(bn - an, be - ae) or 1.0
        lead_in = self.LEAD_IN + (dive_distance(self.ctx, state) if state.depth < 2.0 else 0.0)  # after a pop-up
        sn, se = self._shift
        if ((state.north - an - sn) * (bn - an) + (state.east - ae - se) * (be - ae)) / seg > -lead_in:
            # Coming from beside or beyond the first end, the vehicle turns about at the lead
            # point: room to settle on the line after the turn, or the pipe's first metres pass unseen.
            lead_in += self.TURN_ROOM + (self.ABOUT_ROOM if again else 0.0)
        lead = (an - lead_in * (bn - an) / seg, ae - lead_in * (be - ae) / seg)
        self._planned = [lead, *waypoints]
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        positions = tracker.pipe_positions() if tracker is not None else None
        self._route, self._after_turnabout = _until_turnabout(self._planned, lead_in, self.TURNABOUT_TURN,
                                                              self.OVERSHOOT, positions=positions)
        self._bend_at, self._overshoots = len(self._route) - 2, 0
        self._bend_arc = _length(self._route[:self._bend_at + 1]) if self._after_turnabout else math.inf
        self._lead_in, self._progress = lead_in, 0.0
        self._leg_starts = [lead_in, *_bends(self._route, lead_in, self.LEASH_TURN)]
        self._leg_behind = []
        self._support = _support(self._route, positions,
                                 self.SUPPORT_STEP, self.SUPPORT_RADIUS)
        self._corrected_at = -math.inf
        self._leg_base = None
        self._camera_progress = self._straight_from = self._followed_from = 0.0
        self._leg_seen = None
        self._beyond = []
        if self._pass is None:  # a re-issue after a failure, or a restart, is the same pass
            self._pass = InspectionPass(self.now(), tuple(waypoints), self.ctx.params.inspection_speed)
            self.ctx.inspection_passes.append(self._pass)
        self._issue(state, 0.0)

    def _issue(self, state: VehicleState, from_arc: float) -> None:
        """Command the route from arc length ``from_arc`` on, shifted by the correction so far."""
        pts = [(n + self._shift[0], e + self._shift[1]) for n, e in _remaining(self._route, from_arc)]
        if len(pts) < 2:
            pts = [(state.north, state.east), *pts]
        self._follow(pts)
        self._weave_end = None

    def _follow(self, pts: list[tuple[float, float]]) -> None:
        """One FollowPath through ``pts`` at camera altitude, camera on; the filtered offset starts afresh."""
        p = self.ctx.params
        self.ctx.camera_on = True
        self.command(follow_path(self.ctx, pts, p.inspection_altitude, ZUnits.ALTITUDE, p.inspection_speed))
        self._last_issue = self.now()
        self._offset, self._seen = None, 0

    def _shifted_route(self) -> list[tuple[float, float]]:
        """The route (lead-in included) moved by the correction so far."""
        return [(n + self._shift[0], e + self._shift[1]) for n, e in self._route]

    def _measure(self, state: VehicleState) -> None:
        """Fold the new camera sightings and nearby sonar detections into the filtered offset —
        once the vehicle flies the route past its lead-in (its progress along the route only
        moves forward, so a pipe seen from the approach cannot make the route skip ahead)."""
        route = self._shifted_route()
        arc, _, dist = _project(route, (state.north, state.east), self._progress - 5.0, self._progress + 30.0)
        if dist > self.ON_ROUTE:
            self.ctx.camera_sightings.clear()
            return
        self._progress = max(self._progress, arc)
        if self._pass is not None and self._pass.started_at is None and self._progress >= self._lead_in:
            self._pass.started_at = self.now()  # the route's first point: the pass proper begins
        if self._progress < self._lead_in:
            self.ctx.camera_sightings.clear()
            return
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        cs, sn = math.cos(state.psi), math.sin(state.psi)
        seen: list[tuple[float, float, float]] = []
        # What the sensors see lies abeam of the vehicle (the side-scan's a little behind): near
        # a bend, the other leg's returns are within the gate of the other leg of the route,
        # and measured against it they said "on the line" while the vehicle flew metres off.
        window = (self._progress - self.ABEAM_BEHIND, self._progress + self.ABEAM_AHEAD)
        leg = self._leg_at(self._progress)
        for s in self.ctx.camera_sightings:
            seen.append((state.north + s.forward * cs - s.starboard * sn, state.east + s.forward * sn + s.starboard * cs, 1.0))
            if self._progress >= leg + self.BEND_CONFIRM and (self._leg_seen is None or self._leg_seen[0] != leg):
                self._leg_seen = (leg, self._progress)  # (in the bend it may be the last leg's pipe)
            self._camera_at = self.now()
            self._camera_shift = self._shift
            if self._progress - self._camera_progress > self.CORNER_GAP:
                self._followed_from = self._progress
            self._camera_progress = self._progress
        self.ctx.camera_sightings.clear()
        # The side-scan fills in where the camera does not see the pipe (it left the footprint,
        # or is under sand). Its false alarms must not pull the route: only detections close to
        # where the pipe is expected count, and none farther than SONAR_LEASH from the route the
        # camera last confirmed — a run of clutter each agreeing with the last (a canyon wall)
        # walked the route 30 m off the pipe, shift by shift.
        gate = self._sonar_gate()
        if self.now() - self._camera_at > self.CAMERA_FRESH:
            expected = self._offset or 0.0
            # (Before the camera has seen the pipe at all, the route may lie metres off it — the
            # navigation drifted since the positions were stored — and the side-scan alone finds it.)
            cam = self._leash()
            confirmed = [(n + cam[0], e + cam[1]) for n, e in self._route] if cam is not None else None
            leash = self._leash_m()
            # A leg come back to after a turnabout, not yet seen by the camera, may lie farther off
            # than SONAR_AGREE (stored at another time than the last leg): the gate alone holds.
            # So may any route the camera has not yet seen the pipe on, once the vehicle has flown
            # its first metres blind (a restart on the side-scan's correction, under 1 % drift, can
            # lie 8-10 m off: agreeing within SONAR_AGREE, neither the side-scan nor a sweep found it).
            unseen = self._camera_progress < self._lead_in and cam is None
            agree = gate if unseen and (self._leg_behind or self._blind() > 0.0) else self.SONAR_AGREE
            for d in self.get(keys.DETECTIONS) or []:
                if d.ground_range < self.NADIR_GROUND:
                    continue  # slant ≈ altitude: a small range error moves the position metres, to the track itself
                _, cross, dist = _project(route, (d.north, d.east), *window)
                if self._leg_behind and _project(self._leg_behind, (d.north, d.east))[2] < dist:
                    continue  # the leg before the bend, seen from this one's start
                if (dist <= gate and abs(cross - expected) <= agree
                        and (confirmed is None or _project(confirmed, (d.north, d.east))[2] <= leash)):
                    seen.append((d.north, d.east, d.score))
                elif dist <= gate:
                    self._beyond.append((self._progress, cross))
                    if len(self._beyond) > 256:  # (older than LOST_WINDOW, they count no more: the progress only grows)
                        self._beyond = [b for b in self._beyond if b[0] >= self._progress - self.LOST_WINDOW]
        for n, e, score in seen:
            _, cross, dist = _project(route, (n, e), *window)
            if dist > gate:
                continue
            self._offset = cross if self._offset is None else (1 - self.GAIN) * self._offset + self.GAIN * cross
            self._seen += 1
            if tracker is not None:
                tracker.store_corrected(self.now(), n, e, self.ctx.frame.latlon(n, e), score)

    def _past_corner_shift(self) -> tuple[float, float]:
        """The shift for the legs past a sharp bend: the last leg's, moved along that leg to where
        the camera, following the pipe into the bend, lost it (less the metres it sees past a bend).

        The camera measures the frame's error across each leg only. Along the leg before a bend of
        100 degrees, that error becomes the next leg's error across it: 5-10 m after an hour of
        tracking, and the next leg's first 50-70 m passed beside the camera. Unchanged when the
        camera did not follow the pipe into the bend, lost it well short of it, or still saw it
        near the overshoot's end (the waypoint counts as reached metres before it); when the route
        ends within CORNER_NEXT_MIN past the bend (a hook of stray positions at the pipe's end,
        which the camera lost at that end); or when no
        stored positions show the pipe from where the camera lost it to the next leg's first
        metres (a buried bend: the camera lost it where the sand began).
        """
        total = _length(self._route)
        corner, last = self._bend_arc, self._camera_progress
        if (last - self._followed_from < self.CORNER_FOLLOWED or last < corner - self.CORNER_SHORT_MAX
                or last > total - self.END_SEEN or _length(self._after_turnabout) < self.CORNER_NEXT_MIN):
            return self._shift
        step = self.SUPPORT_STEP
        if last < corner and self._support is not None and not all(
                self._support[int(last // step) + 1:int(corner // step) + 1]):
            return self._shift
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        ahead = _support(self._after_turnabout, tracker.pipe_positions() if tracker is not None else None,
                         step, self.SUPPORT_RADIUS)
        if ahead is not None and not all(ahead[:int(self.CORNER_FOLLOWED // step) + 1]):
            return self._shift  # the pipe is buried at the bend: where the camera lost it says nothing of the bend
        along = _slip_past_bend(self._route[:self._bend_at + 1], self._after_turnabout, last - corner,
                                self.CORNER_LAG, self.CORNER_LAG_ACROSS)
        if along is None or abs(along[0]) < self.CORNER_SLIP_MIN:
            return self._shift
        slip, (un, ue) = along
        return (self._shift[0] + slip * un, self._shift[1] + slip * ue)

    def _leash(self) -> tuple[float, float] | None:
        """The shift the side-scan is leashed to: the camera's last confirmed one, while the route
        has run straight since. Past a bend the leash is off: the next leg's positions were
        stored at another time, off by another navigation error, and only the side-scan can
        find that leg again (as before the camera's first sighting). A sighting in the bend
        itself (within BEND_CONFIRM after it) confirms neither leg."""
        if self._camera_shift is None:
            return None
        bends = self._leg_starts if self._leg_behind else self._leg_starts[1:]  # after a turnabout the start is one
        if any(self._camera_progress - self.BEND_CONFIRM <= b <= self._progress for b in bends):
            return None
        return self._camera_shift

    def _sonar_gate(self) -> float:
        """How far from the route a side-scan return may still be this pipe: SONAR_GATE, and the
        drift the navigation may have gathered since the last GPS fix (at 2 % a leg come back to
        after a turnabout, 900 m after the fix, lay 18 m off the route: every return of its pipe fell
        outside SONAR_GATE, and the leg was flown blind)."""
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        if tracker is None:
            return self.SONAR_GATE
        return self.SONAR_GATE + tracker.drift_rate * tracker.distance_since_fix()

    def _leash_m(self) -> float:
        """How far the side-scan may move the route from the camera's last line: SONAR_LEASH, and the
        drift the navigation may have gathered since (at 1 % over a 300 m stretch the camera lost,
        3 m more: held to SONAR_LEASH, the route fell behind the pipe and no sweep found it)."""
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        rate = tracker.drift_rate if tracker is not None else 0.0
        return self.SONAR_LEASH + rate * max(self._progress - self._camera_progress, 0.0)

    def _correct(self, state: VehicleState) -> None:
        assert self._offset is not None
        route = self._shifted_route()
        normal = _normal_at(route, self._progress)
        shift = (self._shift[0] + self._offset * normal[0], self._shift[1] + self._offset * normal[1])
        cam = self._leash()
        if cam is not None and self.now() - self._camera_at > self.CAMERA_FRESH:
            # The side-scan alone moved it: no farther than SONAR_LEASH from where the camera
            # last saw the pipe, however many corrections the side-scan makes in a row.
            dn, de = shift[0] - cam[0], shift[1] - cam[1]
            scale = min(1.0, self._leash_m() / max(math.hypot(dn, de), 1e-9))
            shift = (cam[0] + scale * dn, cam[1] + scale * de)
        leg = self._leg_at(self._progress)
        if self._leg_base is None or self._leg_base[0] != leg:
            self._leg_base = (leg, *self._shift)
        self._shift = shift
        first_on_leg, self._corrected_at = self._corrected_at < leg, self._progress
        # Within RESTART_WITHIN of the leg's start, or anywhere before the camera saw the pipe on
        # this leg (a sweep that fell just short, a side-scan line that came late): the metres
        # from the leg's start were all flown beside the pipe. So they were when several smaller
        # corrections early in the leg add up to RESTART_MOVED (a first one made near the bend, on
        # the other leg's pipe, then the side-scan's). So they were, too, when the camera first saw
        # the leg's pipe only now, far into it (a sweep found it past a turnabout's lead-in).
        unseen = self._camera_progress < leg or _seen_late(self._leg_seen, leg, self._progress, self._support,
                                                           self.SUPPORT_STEP, self.RESTART_FIRST_SEEN, self.RESTART_BLIND)
        early = self._progress - leg <= self.RESTART_WITHIN
        moved = math.hypot(shift[0] - self._leg_base[1], shift[1] - self._leg_base[2])
        if (first_on_leg and abs(self._offset) >= self.RESTART_OFFSET and (early or unseen)) or (
                early and moved >= self.RESTART_MOVED):
            start = _remaining(self._planned, leg)[0]
            by_camera = self.now() - self._camera_at <= self.CAMERA_FRESH
            # A leg flown again on the side-scan's correction may be flown once more on the camera's.
            # (Legs are told apart by their start: a rounded sharp bend is two turnabouts 15 m apart,
            # and the second's leg, 5 m off, was never flown again for lying within 50 m of the first.)
            if self._pass is not None and self._pass.restarts < self.MAX_RESTARTS and not any(
                    math.dist(start, done) < self.SAME_LEG and (seen or not by_camera)
                    for done, seen in self._restarted):
                # The leg's first metres lay beside the pipe, out of the camera's view (the
                # navigation drifted since they were stored; after a bend, by another error than
                # the last leg's): fly them again on the corrected line.
                self._restarted.append((start, by_camera))
                self._pass.restarts += 1
                if leg <= self._lead_in:
                    self._pass.started_at = None
                self._camera_shift = None  # the camera confirmed another leg
                self._start(state, _remaining(self._planned, leg), again=True)
                return
        self._issue(state, self._progress + 3.0)

    def _leg_at(self, arc: float) -> float:
        """The arc where the leg holding ``arc`` starts (the lead-in belongs to the first leg)."""
        return max(a for a in self._leg_starts if a <= max(arc, self._lead_in))

    def terminate(self, new_status: Status) -> None:
        if new_status == Status.INVALID:
            self.ctx.camera_on = False

    def model_reads(self) -> tuple[str, ...]:
        return (keys.MANEUVER_DONE_IN,)

    def model_writes(self) -> tuple[Variable, ...]:
        return (STATUS_VAR, PHASE_VAR)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        running = (Status.RUNNING, {keys.STATUS: self.STATUS.value})
        finished = (Status.SUCCESS, {keys.PHASE: keys.Phase.END.value})
        if v[keys.MANEUVER_DONE_IN]:
            return [finished, running]
        return [running, finished]  # finished at once: no stored segment to inspect


class NextPipe(MissionLeaf):
    """After an inspection: another pipe, if one is wanted and the budget covers it — else the end.

    A track that held no pipe (:meth:`PipeTracker.track_is_pipe`) is dropped and the survey
    resumes, whatever the policy: it was never a pipe inspected.

    ``mission.pipelines`` says how many pipes are wanted (``first``, ``all``: until the survey
    is complete, or N). Before another, the budget must cover one (:func:`budget_short`). Then the inspected pipe's line becomes known (its detections no longer
    start a track) and ``phase`` = search with ``reversed`` = False: the survey resumes where
    it was left. Otherwise the end stays, with ``end_reason`` saying why when it was the
    budget. Always SUCCESS. Reads ``tracker``, ``inspection``, ``battery_pct``, ``now``,
    ``vehicle_state``; writes ``phase``, ``reversed``, ``end_reason``.
    """

    READS = (keys.TRACKER, keys.INSPECTION, keys.BATTERY_PCT, keys.NOW, keys.VEHICLE)
    WRITES = (keys.PHASE, keys.REVERSED, keys.END_REASON)

    def update(self) -> Status:
        tracker: PipeTracker | None = self.get(keys.TRACKER)
        if tracker is not None and not tracker.track_is_pipe():
            tracker.drop_track()
            self.feedback_message = "the track held no pipe (false alarms): the survey resumes"
            self.set(keys.PHASE, keys.Phase.SEARCH)
            self.set(keys.REVERSED, False)
            return Status.SUCCESS
        if tracker is None or not self._wanted(tracker):
            return Status.SUCCESS
        now, pct = float(self.get(keys.NOW, 0.0)), self.get(keys.BATTERY_PCT)
        done = tracker.finish_pipe(self.get(keys.INSPECTION) or [], now, pct)
        short = budget_short(self.ctx, tracker, now, pct, self.get(keys.VEHICLE))
        if short is not None:
            self.set(keys.END_REASON, short)
            self.feedback_message = short
            return Status.SUCCESS
        self.feedback_message = f"pipe {len(tracker.known)} inspected ({done.work_pct or 0.0:.1f} %): next pipe"
        self.set(keys.PHASE, keys.Phase.SEARCH)
        self.set(keys.REVERSED, False)
        return Status.SUCCESS

    def _wanted(self, tracker: PipeTracker) -> bool:
        policy = self.ctx.params.pipelines
        inspected = len(tracker.known) + 1  # this one included
        return policy == "all" or (isinstance(policy, int) and inspected < policy)

    def model_writes(self) -> tuple[Variable, ...]:
        return (PHASE_VAR, REVERSED_VAR)

    def model_outcomes(self, v: Mapping[str, Value]) -> Sequence[Outcome]:
        # the end (no other pipe wanted, or over budget), or the survey again for another pipe
        return [(Status.SUCCESS, {}),
                (Status.SUCCESS, {keys.PHASE: keys.Phase.SEARCH.value, keys.REVERSED: False})]


def _project(route: Sequence[tuple[float, float]], p: tuple[float, float],
             lo: float = -math.inf, hi: float = math.inf) -> tuple[float, float, float]:
    """(arc length of the foot, signed cross-track (+: right of the route), distance) of ``p``,
    the foot taken between arc lengths ``lo`` and ``hi``."""
    best = (0.0, 0.0, math.inf)
    arc0 = 0.0
    for (an, ae), (bn, be) in zip(route, route[1:], strict=False):
        dn, de = bn - an, be - ae
        seg = math.hypot(dn, de)
        if seg < 1e-9:
            continue
        if arc0 > hi or arc0 + seg < lo:
            arc0 += seg
            continue
        un, ue = dn / seg, de / seg
        rn, re = p[0] - an, p[1] - ae
        t = min(max(rn * un + re * ue, max(lo - arc0, 0.0)), min(hi - arc0, seg))
        fn, fe = an + t * un, ae + t * ue
        dist = math.hypot(p[0] - fn, p[1] - fe)
        if dist < best[2]:
            best = (arc0 + t, -rn * ue + re * un, dist)
        arc0 += seg
    return best


def _agreed_offset(returns: Sequence[tuple[float, float]], since: float, agree: float, least: int) -> float | None:
    """The median offset of the ``returns`` (arc, offset) from arc ``since`` on, if ``least`` of them lie
    within ``agree`` of it; else None (too few, or scattered: clutter, not a line)."""
    recent = [c for a, c in returns if a >= since]
    if len(recent) < least:
        return None
    mid = float(np.median(recent))
    return mid if sum(abs(c - mid) <= agree for c in recent) >= least else None


def _seen_late(leg_seen: tuple[float, float] | None, leg: float, progress: float, support: list[bool] | None,
               step: float, within: float, blind: float) -> bool:
    """The camera first saw the pipe on the leg starting at arc ``leg`` (``leg_seen`` = (leg, arc of
    that sighting)) no more than ``within`` before ``progress``, after flying ``blind`` metres or more
    of the leg where the pipe shows (``support`` per ``step``; a buried stretch is no loss of sight)."""
    if leg_seen is None or leg_seen[0] != leg or progress - leg_seen[1] > within:
        return False
    first = leg_seen[1]
    if support is None:
        return first - leg >= blind
    return step * sum(support[int(leg // step) + 1:int(first // step)]) >= blind


def _support(route: Sequence[tuple[float, float]], positions: Sequence[tuple[float, float]] | None,
             step: float, radius: float) -> list[bool] | None:
    """Per ``step`` metres of ``route``: are two positions within ``radius``? (None without positions.)
    One alone is no sign that the pipe shows there: a stray return from a buried stretch made one
    look like exposed pipe, and the camera swept across it, off the line where the pipe came out."""
    if not positions:
        return None
    pts = np.asarray(positions, dtype=float)
    out = []
    for k in range(int(_length(route) // step) + 1):
        n, e = _remaining(route, k * step)[0]
        out.append(int(np.count_nonzero(np.hypot(pts[:, 0] - n, pts[:, 1] - e) <= radius)) >= 2)
    return out


def _length(route: Sequence[tuple[float, float]]) -> float:
    return sum(math.dist(a, b) for a, b in zip(route, route[1:], strict=False))


def _normal_at(route: Sequence[tuple[float, float]], arc: float) -> tuple[float, float]:
    """Unit vector to the right of the route at arc length ``arc``."""
    arc0 = 0.0
    un, ue = 1.0, 0.0
    for (an, ae), (bn, be) in zip(route, route[1:], strict=False):
        seg = math.hypot(bn - an, be - ae)
        if seg < 1e-9:
            continue
        un, ue = (bn - an) / seg, (be - ae) / seg
        if arc0 + seg >= arc:
            break
        arc0 += seg
    return (-ue, un)


def _bends(route: Sequence[tuple[float, float]], after: float, turn: float, chord: float = 15.0,
           rounded: float = 10.0) -> list[float]:
    """Arc lengths past ``after`` of the route's bends: the vertex turning most in each run of
    vertices whose ``chord`` before and after differ by more than ``turn`` (rad) — next to the
    vertex, or ``rounded`` metres either side of it (stored positions round a bend off over a
    few vertices: each turns less than the bend, the chords beyond them turn all of it)."""
    arcs, arc = [], 0.0
    for p, q in zip(route, route[1:], strict=False):
        arc += math.dist(p, q)
        arcs.append(arc)
    out: list[tuple[float, float]] = []  # (arc, turn)
    for a in arcs[:-1]:
        if a <= after + chord:
            continue
        t = _turn(route, a - chord, a + chord, chord)  # (which vertex of a run is the bend: the one turning most itself)
        wide = a - chord - rounded >= 0.0 and a + chord + rounded <= arcs[-1]
        if max(t, _turn(route, a - chord - rounded, a + chord + rounded, chord) if wide else 0.0) <= turn:
            continue
        if out and a - out[-1][0] <= 2.0 * chord:
            if t > out[-1][1]:
                out[-1] = (a, t)
        else:
            out.append((a, t))
    return [a for a, _ in out]


CORNER_FIT = 50.0  # m of route either side of a sharp bend (up to the next bend) whose stored positions place each leg's line, …
CORNER_SKIP = 15.0  # m: … leaving out this much either side of the bend's point (the route rounds it off there)
CORNER_BAND = 5.0  # m: positions this close to the route's stretch are the leg's
CORNER_INLIER = 1.5  # m: … and of those, the ones this close to the first line fitted through them
CORNER_POSITIONS, CORNER_SPAN = 6, 20.0  # at least this many of them, spanning this many metres, hold a leg's line
CORNER_OTHER_TURN = math.radians(20.0)  # a leg's line ends at a bend turning more than this
CORNER_REACH = 12.0  # m: lines meeting farther than this from the bend's point do not place its corner


def _until_turnabout(route: list[tuple[float, float]], after: float, turn: float, overshoot: float,
                     chord: float = 15.0, positions: Sequence[tuple[float, float]] | None = None,
                     ) -> tuple[list[tuple[float, float]], list[tuple[float, float]]]:
    """The route up to its first bend past ``after`` sharper than ``turn``, continued ``overshoot``
    metres straight on past it; and the route from the bend on (empty: no such bend).

    Turned on the route, a sharp bend is cut: the vehicle turns early and joins the next leg
    late, metres inside the corner, and the camera (±2.8 m) misses the metres on both sides of
    it. Flying past the bend and coming back along the next leg keeps both legs under the camera.
    The route rounds the corner off (its clusters near the bend hold positions of both legs), so
    where the lines of the stored ``positions`` along the two legs meet near the bend's point, the
    corner is put there, and both legs run straight to it.
    """
    sharp = _bends(route, after, turn, chord)
    if not sharp:
        return route, []
    arcs = np.concatenate([[0.0], np.cumsum([math.dist(a, b) for a, b in zip(route, route[1:], strict=False)])])
    k = int(np.argmin(np.abs(arcs - sharp[0])))  # the bend is one of the route's points
    corner = _corner(route, arcs, k, positions) if positions else None
    if corner is not None:
        (cn, ce), (vn, ve) = corner
        before = [p for p, a in zip(route, arcs, strict=True) if a < arcs[k] - CORNER_SKIP]
        past = [p for p, a in zip(route, arcs, strict=True) if a > arcs[k] + CORNER_SKIP]
        on_leg = (cn + CORNER_SKIP * vn, ce + CORNER_SKIP * ve)  # the next leg's lead-in heads along its line
        return [*before, (cn, ce), extend_line(before[-1], (cn, ce), overshoot)], [(cn, ce), on_leg, *past]
    approach = _remaining(route, arcs[k] - chord)[0]
    return [*route[:k + 1], extend_line(approach, route[k], overshoot)], route[k:]


def _slip_past_bend(route: Sequence[tuple[float, float]], next_legs: Sequence[tuple[float, float]], seen_past: float,
                    lag: float, lag_across: float) -> tuple[float, tuple[float, float]] | None:
    """How far along the leg into a bend the pipe's bend lies past the route's (negative: short of
    it), and that leg's direction; None for a degenerate route.

    ``route`` runs up to the bend and ``next_legs`` on from it; ``seen_past`` is how far past the bend
    the camera last saw the pipe. Past a bend of 90 degrees or more the camera still sees the
    pipe ``lag`` metres (its footprint's forward reach); past a gentler one the leaving pipe stays
    within ``lag_across`` of the track ``lag_across`` × cot(turn) metres longer.
    """
    if len(route) < 2 or len(next_legs) < 2:
        return None
    (cn, ce) = route[-1]
    (pn, pe) = _remaining(route, _length(route) - 15.0)[0]
    (bn, be) = next((p for p in next_legs[1:] if math.dist(p, next_legs[0]) > 5.0), next_legs[-1])
    un, ue = cn - pn, ce - pe
    vn, ve = bn - next_legs[0][0], be - next_legs[0][1]
    lu, lv = math.hypot(un, ue), math.hypot(vn, ve)
    if lu < 1.0 or lv < 1.0:
        return None
    un, ue = un / lu, ue / lu
    cos_turn = (un * vn + ue * ve) / lv
    sin_turn = math.sqrt(max(1.0 - cos_turn * cos_turn, 1e-6))
    return seen_past - lag - lag_across * max(cos_turn, 0.0) / sin_turn, (un, ue)


def _corner(route: list[tuple[float, float]], arcs: np.ndarray, k: int, positions: Sequence[tuple[float, float]],
            ) -> tuple[tuple[float, float], tuple[float, float]] | None:
    """The corner of the bend at the route's point ``k`` and the next leg's direction: where the
    lines of the stored positions along the route's CORNER_FIT metres either side of it (less
    CORNER_SKIP next to it) meet (where too few positions hold a leg's line, the route's chord
    there), if within CORNER_REACH of the point; else None."""
    others = [b for b in _bends(route, 0.0, CORNER_OTHER_TURN) if abs(b - arcs[k]) > CORNER_SKIP]
    lo = max([0.0, arcs[k] - CORNER_FIT, *(b + CORNER_SKIP for b in others if b < arcs[k])])
    hi = min([float(arcs[-1]), arcs[k] + CORNER_FIT, *(b - CORNER_SKIP for b in others if b > arcs[k])])
    if arcs[k] - CORNER_SKIP - lo < CORNER_SKIP or hi - arcs[k] - CORNER_SKIP < CORNER_SKIP:
        return None
    pts = np.asarray(positions, dtype=float).reshape(-1, 2)
    lines = []
    for a, b in ((lo, arcs[k] - CORNER_SKIP), (arcs[k] + CORNER_SKIP, hi)):
        stretch = np.array([_remaining(route, s)[0] for s in np.linspace(a, b, 8)])
        line = _fit_line(pts[near_polyline(pts, stretch, CORNER_BAND)], stretch)
        if line is None and b - a >= CORNER_SPAN:
            # Too few positions to fit (the detector stores them in clusters 15-30 m apart): the
            # route's own chord there, beyond where it rounds the bend off, holds the leg's line.
            line = np.array([stretch[0], stretch[-1]])
        if line is None:
            return None
        lines.append(line)
    x = leg_intersection(lines[0], lines[1], CORNER_SKIP + CORNER_REACH)
    if x is None or math.dist((float(x[0]), float(x[1])), route[k]) > CORNER_REACH:
        return None
    v = lines[1][1] - lines[1][0]
    v = v / float(np.hypot(*v))
    return (float(x[0]), float(x[1])), (float(v[0]), float(v[1]))


def _fit_line(pts: np.ndarray, stretch: np.ndarray) -> np.ndarray | None:
    """The line through ``pts`` (fitted, then refitted to the points within CORNER_INLIER of it), as
    its two points abeam of ``stretch``'s ends; None when fewer than CORNER_POSITIONS points, or
    points spanning less than CORNER_SPAN along it, hold it (a leg whose positions stop short of
    the bend: its line, from a few metres of them, can miss the corner by metres)."""
    for _ in range(2):
        if len(pts) < CORNER_POSITIONS:
            return None
        centre = pts.mean(axis=0)
        axis = np.linalg.svd(pts - centre, full_matrices=False)[2][0]
        if float(axis @ (stretch[-1] - stretch[0])) < 0.0:
            axis = -axis
        normal = np.array([-axis[1], axis[0]])
        pts = pts[np.abs((pts - centre) @ normal) <= CORNER_INLIER]
    if len(pts) < CORNER_POSITIONS or float(np.ptp((pts - centre) @ axis)) < CORNER_SPAN:
        return None
    return np.array([centre + float((e - centre) @ axis) * axis for e in (stretch[0], stretch[-1])])


def _turn(route: Sequence[tuple[float, float]], arc0: float, arc1: float, chord: float = 15.0) -> float:
    """How far the route's direction turned between arc lengths ``arc0`` and ``arc1`` (rad,
    0…π): the direction of the ``chord`` metres after ``arc0`` against that of the ``chord``
    metres before ``arc1`` (chords, not segments: 10 m segments of stored positions wobble)."""
    if arc1 - arc0 < 2.0 * chord:
        return 0.0
    (an, ae), (bn, be) = _remaining(route, arc0)[0], _remaining(route, arc0 + chord)[0]
    (cn, ce), (dn, de) = _remaining(route, arc1 - chord)[0], _remaining(route, arc1)[0]
    h0, h1 = math.atan2(be - ae, bn - an), math.atan2(de - ce, dn - cn)
    return abs((h1 - h0 + math.pi) % (2.0 * math.pi) - math.pi)


def _remaining(route: Sequence[tuple[float, float]], arc: float) -> list[tuple[float, float]]:
    """The route's points beyond arc length ``arc`` (the first one placed exactly at ``arc``)."""
    if arc <= 0.0:
        return list(route)
    arc0 = 0.0
    for i, ((an, ae), (bn, be)) in enumerate(zip(route, route[1:], strict=False)):
        seg = math.hypot(bn - an, be - ae)
        if arc0 + seg > arc and seg > 1e-9:
            t = (arc - arc0) / seg
            return [(an + t * (bn - an), ae + t * (be - ae)), *route[i + 1:]]
        arc0 += seg
    return [route[-1]]
