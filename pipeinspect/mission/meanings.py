"""What the mission's inputs and commands mean, and the harness that holds the topics2bb leaves to it.

The model sees neither: an input is free in it, and a maneuver leaf's abstraction says what
the leaf returns, not what it commands. Each meaning is written here from the vehicle's raw
report and the scenario, independently of the leaf's code
(:mod:`pipeinspect.mission.behaviours`), so a bug there shows as a mismatch:

* inputs (:func:`mission_input_meanings`, checked by
  :func:`pipeinspect.verification.inputs.check_inputs` through :class:`MissionInputHarness`).
  The pipe inputs are defined over the tracker's own record (its last fresh sighting, its search
  deadline), which is the tracker's business, not the leaf's; ``budgetShort`` over the budget
  model (:func:`pipeinspect.mission.budget.budget_short`), the mission's own arithmetic: the leaf's
  part is to ask it only while searching, with the reported time, fuel and position;
* commands (:func:`mission_command_meanings` and, for TrackPipe's References,
  :func:`mission_reference_meaning`, checked by the leaves' conformance test on every maneuver a
  leaf commands): the kind of maneuver, the depth or altitude and speed it flies at, and where it
  goes in the situation the leaf had (:class:`Situation`). The places are bounds a correct leaf
  keeps in flight too (``tests/verification/test_meanings_in_flight.py``): they catch a position
  in the wrong unit, frame or order, or aimed at the wrong thing, not a path a few metres off.
"""

from __future__ import annotations

import math
import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import py_trees
import shapely
from shapely.geometry import LineString, Point, Polygon

from pipeinspect.guidance.maneuvers import ManeuverStatus, PopUp, ZUnits
from pipeinspect.mission import keys
from pipeinspect.mission.behaviours.actions import (
    ApproachPipe,
    InspectSegments,
    KeepStation,
    LocalSearch,
    ReturnToLastKnown,
    Surface,
    SurveyRows,
    TrackPipe,
)
from pipeinspect.mission.budget import budget_short
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.tracker import KnownPipe, PipeTracker
from pipeinspect.sim.scripted import ScriptedBackend, ScriptedDetections
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.verification.inputs import InputMeaning

APPROACH_REACH = 50.0  # m: the inspection's GPS pop-up is on the route's approach, this close to its first point
ROUTE_REACH = 150.0  # m: an inspection path's lead-in, turnabouts and extensions stay this close to the stored route
LEAD_MIN = 10.0  # m: an approach aims this far along a pipe of known direction, at least (the leaf: 20 m)
SURFACED_M = 1.0  # m: shallower is surfaced (the campaign's ended-surfaced check uses the same depth)
_PHASES = (keys.Phase.SEARCH, keys.Phase.SEARCH, keys.Phase.TRACK, keys.Phase.TRACK, keys.Phase.TRACK,
           keys.Phase.INSPECT, keys.Phase.END)
_STEPS = (0.5, 1.0, 1.0, 1.0, 2.0, 5.0, 10.0, 10.5, 30.0, 60.0)  # s: exact in binary, so gaps hit timeouts exactly


@dataclass(frozen=True)
class Situation:
    """What a leaf had before it when it commanded: the reported state, the tracker and the inspection route."""

    state: VehicleState | None
    tracker: Any
    route: Sequence[tuple[float, float]]
    local: Callable[[float, float], tuple[float, float]]  # (lat, lon) in degrees -> (north, east) m

    def place(self, m: Any) -> tuple[float, float]:
        """Where a maneuver (IMC lat/lon in radians) is, in local metres (a PopUp flagged FLG_CURR_POS: where the
        vehicle is, whatever its lat/lon say)."""
        if getattr(m, "kind", "") == "popup" and m.flags & PopUp.FLG_CURR_POS and self.state is not None:
            return self.state.north, self.state.east
        return self.local(math.degrees(m.lat), math.degrees(m.lon))

    def path(self, m: Any) -> list[tuple[float, float]]:
        """A FollowPath's points in local metres."""
        n0, e0 = self.place(m)
        return [(n0 + x, e0 + y) for x, y, _ in m.points]


@dataclass(frozen=True)
class CommandMeaning:
    """What a maneuver leaf may command: ``holds(maneuver, situation)``; ``text`` says it in words."""

    text: str
    holds: Callable[[Any, Situation], bool]


@dataclass
class Observation:
    """One tick's raw inputs to the topics2bb leaves, and the tracker's record after it."""

    t: float
    fuel: float | None
    position: tuple[float, float, float] | None  # north, east, depth of the reported state (None: no report)
    link_lost: bool  # the backend's own verdict
    last_report: float | None  # when a state was last reported, this tick included
    maneuver: ManeuverStatus
    phase: keys.Phase
    fresh_before: float | None  # the tracker's last fresh sighting before the tick …
    tracker: Any  # … and the tracker after it
    lost_in_track_since: float | None  # since when the pipe has been lost, counted from its first tick lost in TRACK

    def __str__(self) -> str:
        pos = "no report" if self.position is None else "north {:.6g} east {:.6g} depth {:.10g}".format(*self.position)
        fresh = getattr(self.tracker, "last_fresh_time", None)
        return (f"t={self.t:g} s, fuel {self.fuel!r}, {pos}, backend link_lost={self.link_lost}, last report "
                f"{self.last_report}, maneuver {self.maneuver.value}, phase {self.phase.value}, last fresh sighting "
                f"{self.fresh_before} -> {fresh}")


def mission_input_meanings(ctx: MissionContext) -> tuple[InputMeaning, ...]:
    """The meaning of every input the topics2bb leaves write, for ``ctx``'s scenario."""
    sc = ctx.scenario
    low = sc.vehicle.battery.low_percent
    zones = [(Polygon([(e, n) for n, e in z.polygon]), z.warning_distance) for z in sc.restricted_zones]
    p = sc.mission

    def in_warning(o: Observation) -> bool:
        if o.position is None:
            return False
        pt = Point(o.position[1], o.position[0])
        return any(poly.contains(pt) or poly.exterior.distance(pt) <= warn for poly, warn in zones)

    def lost(o: Observation) -> bool:
        fresh = o.tracker.last_fresh_time
        return fresh is None or o.t - fresh > p.lost_timeout

    def expired(o: Observation) -> bool:
        if o.phase != keys.Phase.TRACK or not lost(o) or o.lost_in_track_since is None:
            return False
        deadline = o.tracker.search_deadline
        return o.t > deadline if deadline is not None else o.t - o.lost_in_track_since > p.search_timeout

    def short(o: Observation) -> bool:
        if o.phase != keys.Phase.SEARCH:
            return False
        state = None if o.position is None else VehicleState(t=o.t, north=o.position[0], east=o.position[1],
                                                               depth=o.position[2])
        return budget_short(ctx, o.tracker, o.t, o.fuel, state) is not None

    def near(o: Observation) -> bool:
        if o.position is None:
            return False
        target = o.tracker.standoff_point(o.position[:2])
        return target is not None and math.dist(target, o.position[:2]) <= p.tracking_distance

    return (
        InputMeaning(keys.BATTERY_LOW_IN, f"fuel level reported and at most {low:g} %",
                     lambda o: o.fuel is not None and o.fuel <= low),
        InputMeaning(keys.ZONE_WARNING_IN, "a reported position inside a restricted zone or within its warning distance",
                     in_warning),
        InputMeaning(keys.LINK_LOST_IN, f"the backend says the link is lost, or no state report for more than "
                     f"{ctx.stale_after:g} s", lambda o: o.link_lost or o.t - (o.last_report or 0.0) > ctx.stale_after),
        InputMeaning(keys.SURFACED_IN, f"a reported depth shallower than {SURFACED_M:g} m",
                     lambda o: o.position is not None and o.position[2] < SURFACED_M),
        InputMeaning(keys.MANEUVER_DONE_IN, "the maneuver reports done", lambda o: o.maneuver is ManeuverStatus.DONE),
        InputMeaning(keys.MANEUVER_FAILED_IN, "the maneuver reports an error",
                     lambda o: o.maneuver is ManeuverStatus.ERROR),
        InputMeaning(keys.PIPE_DETECTED_IN, "a detection this tick was a fresh sighting (searching or tracking)",
                     lambda o: o.phase in (keys.Phase.SEARCH, keys.Phase.TRACK)
                     and o.tracker.last_fresh_time == o.t and o.fresh_before != o.t),
        InputMeaning(keys.PIPE_LOST_IN, f"no fresh sighting for more than lost_timeout ({p.lost_timeout:g} s)", lost),
        InputMeaning(keys.SEARCH_EXPIRED_IN, f"tracking, lost, and the local search's deadline passed (or, before one, "
                     f"search_timeout ({p.search_timeout:g} s) since first lost while tracking)", expired),
        InputMeaning(keys.NEAR_PIPE_IN, f"a reported position within tracking_distance ({p.tracking_distance:g} m) "
                     "of the tracker's stand-off point", near),
        InputMeaning(keys.BUDGET_SHORT_IN, "searching, and the budget model finds that another pipe like those "
                     "inspected no longer fits, for the reported time, fuel and position", short),
    )


def _survey_or(p: Any, altitude: float) -> tuple[float, ZUnits]:
    """The survey depth when the mission sets one, else ``altitude``."""
    return (p.survey_depth, ZUnits.DEPTH) if p.survey_depth > 0.0 else (altitude, ZUnits.ALTITUDE)


def _route_distance(route: Sequence[tuple[float, float]], p: tuple[float, float]) -> float:
    """Distance from ``p`` to the polyline ``route`` (to its point when it has one)."""
    if len(route) == 1:
        return math.dist(route[0], p)
    return float(LineString(route).distance(Point(p))) if route else math.inf


def ground_range(slant_range: float, altitude: float | None) -> float:
    """How far across the seabed a side-scan of ``slant_range`` reaches at ``altitude`` (m); at a depth, where the
    altitude is not known (None), the range bounds it."""
    return slant_range if altitude is None else math.sqrt(max(slant_range**2 - altitude**2, 0.0))


def _sector_unseen(path: Sequence[tuple[float, float]], centre: tuple[float, float], direction: tuple[float, float],
                   sweep_deg: float, reach: float, swath: float) -> tuple[float, float] | None:
    """A point of the sector about ``centre`` (``sweep_deg`` either side of ``direction``, out to ``reach`` m)
    farther than ``swath`` from ``path``: where a continuation could lie unseen (None when there is none)."""
    if len(path) < 2:
        return centre
    heading = math.atan2(direction[1], direction[0])
    angles = heading + np.radians(np.linspace(-sweep_deg, sweep_deg, max(3, math.ceil(2 * sweep_deg / 5.0) + 1)))
    radii = np.linspace(0.0, reach, max(2, math.ceil(reach / 10.0) + 1))
    a, r = np.meshgrid(angles, radii)
    north, east = centre[0] + r * np.cos(a), centre[1] + r * np.sin(a)
    far = shapely.distance(LineString(path), shapely.points(north.ravel(), east.ravel())) > swath
    if not far.any():
        return None
    k = int(np.argmax(far))
    return float(north.ravel()[k]), float(east.ravel()[k])


def mission_command_meanings(ctx: MissionContext) -> dict[type, CommandMeaning]:
    """Per maneuver leaf class, what its commands must be for ``ctx``'s scenario: kind, z, speed and place."""
    sc, p = ctx.scenario, ctx.scenario.mission
    speed = sc.vehicle.cruise_speed
    area = sc.survey_area
    row_dir = (math.cos(math.radians(area.bearing)), math.sin(math.radians(area.bearing)))
    # A local search's rings reach past ``local_search_reach`` by about a swath; its probe leg beyond that.
    search_reach = p.local_search_reach + p.local_search_probe + 2.0 * sc.sensors.sidescan.range + p.standoff

    def at(z: float, units: ZUnits) -> Callable[[Any], bool]:
        return lambda m: m.z == z and m.z_units == units

    surface = at(0.0, ZUnits.DEPTH)
    survey_z, tracking_z = _survey_or(p, p.survey_altitude), _survey_or(p, p.tracking_altitude)
    survey, tracking = at(*survey_z), at(*tracking_z)
    camera = at(p.inspection_altitude, ZUnits.ALTITUDE)
    zs = (f"survey z ({survey_z[0]:g} m {survey_z[1].name.lower()})",
          f"tracking z ({tracking_z[0]:g} m {tracking_z[1].name.lower()})")

    def ahead(m: Any, s: Situation) -> bool:  # straight ahead of the reported pose, as far as a climb takes
        if s.state is None:
            return False
        n, e = s.place(m)
        d = math.hypot(n - s.state.north, e - s.state.east)
        off = abs(math.remainder(math.atan2(e - s.state.east, n - s.state.north) - s.state.psi, math.tau))
        return 20.0 <= d <= 5000.0 and off <= math.radians(2.0)

    def here(m: Any, s: Situation) -> bool:
        return s.state is not None and math.dist(s.place(m), (s.state.north, s.state.east)) <= 2.0

    def on_first_row_line(m: Any, s: Situation) -> bool:  # a row's start on the area's start edge, inside its width
        n, e = s.place(m)
        dn, de = n - area.north, e - area.east
        along, across = dn * row_dir[0] + de * row_dir[1], -dn * row_dir[1] + de * row_dir[0]
        return (abs(along) <= 1.0 and -1.0 <= across <= area.width + 1.0
                and abs(math.remainder(m.bearing - math.radians(area.bearing), math.tau)) <= 1e-9
                and m.length == area.length and m.hstep == p.survey_hstep and 0.0 < m.width <= area.width + 1e-9)

    def to_crossing(m: Any, s: Situation) -> bool:
        crossings = getattr(s.tracker, "crossings", None) or []
        return any(math.dist(s.place(m), c[:2]) <= 1.0 for c in crossings)

    def near_frontier(pt: tuple[float, float], s: Situation, limit: float) -> bool:
        frontier = getattr(s.tracker, "frontier", None)
        return frontier is not None and math.dist(pt, frontier) <= limit

    search_swath = ground_range(sc.sensors.sidescan.range, p.tracking_altitude if p.survey_depth <= 0.0 else None)

    def covers_the_sector(m: Any, s: Situation) -> bool:
        """The pattern passes within a swath of every place the lost pipe can go on from its last sighting: any
        direction within the sweep of its own (the vehicle's heading before one is known), out to the reach."""
        frontier = getattr(s.tracker, "frontier", None)
        if frontier is None or s.state is None:
            return False
        d = getattr(s.tracker, "direction", None) or (math.cos(s.state.psi), math.sin(s.state.psi))
        path = s.path(m)
        if _sector_unseen(path, frontier, d, p.local_search_sweep, p.local_search_reach, search_swath) is not None:
            return False
        # … and, past the reach, the lost line itself for local_search_probe m (a pipe buried at every ring)
        return p.local_search_probe <= 0.0 or _sector_unseen(
            path, (frontier[0] + p.local_search_reach * d[0], frontier[1] + p.local_search_reach * d[1]), d, 0.0,
            p.local_search_probe, search_swath) is None

    def near_route(pt: tuple[float, float], s: Situation) -> bool:
        return _route_distance(s.route, pt) <= ROUTE_REACH

    def on_the_approach(m: Any, s: Situation) -> bool:
        if len(s.route) < 2:
            return here(m, s)
        return math.dist(s.place(m), s.route[0]) <= APPROACH_REACH

    def along_the_pipe(pt: tuple[float, float], s: Situation) -> bool:
        """With the pipe's direction known, at least LEAD_MIN m along it from the stand-off point: the
        vehicle arrives heading along the pipe, not along the survey row it came on."""
        tracker, d = s.tracker, getattr(s.tracker, "direction", None)
        if d is None or s.state is None:
            return True
        standoff = tracker.standoff_point((s.state.north, s.state.east))
        if standoff is None:
            return True
        return abs((pt[0] - standoff[0]) * d[0] + (pt[1] - standoff[1]) * d[1]) >= LEAD_MIN

    return {
        Surface: CommandMeaning(
            f"a Goto to the surface (0 m depth) at cruise speed ({speed:g} m/s), straight ahead of the vehicle "
            "(within 2 degrees of its heading, 20 m to 5 km away)",
            lambda m, s: m.kind == "goto" and surface(m) and m.speed == speed and ahead(m, s)),
        KeepStation: CommandMeaning("StationKeeping at the surface (0 m depth) where the vehicle is (within 2 m)",
                                    lambda m, s: m.kind == "station_keeping" and surface(m) and here(m, s)),
        SurveyRows: CommandMeaning(
            f"Rows at the {zs[0]} along the survey area's bearing ({area.bearing:g} deg, in radians), its length "
            f"and row spacing, starting on its start edge; or a Goto at the {zs[0]} to a place the tracker saw "
            "another pipe cross",
            lambda m, s: survey(m) and ((m.kind == "rows" and on_first_row_line(m, s))
                                        or (m.kind == "goto" and to_crossing(m, s)))),
        ApproachPipe: CommandMeaning(
            f"a Goto at the {zs[1]} beside the last fresh sighting (within the stand-off + 25 m of the tracker's "
            f"frontier) and, once the pipe's direction is known, at least {LEAD_MIN:g} m along the pipe from the "
            "stand-off point",
            lambda m, s: m.kind == "goto" and tracking(m) and near_frontier(s.place(m), s, p.standoff + 25.0)
            and along_the_pipe(s.place(m), s)),
        LocalSearch: CommandMeaning(
            f"a FollowPath at the {zs[1]} about the last fresh sighting (every point within {search_reach:g} m of "
            f"the tracker's frontier) that passes within a swath ({search_swath:.1f} m) of every place within "
            f"{p.local_search_sweep:g} deg of the pipe's direction and {p.local_search_reach:g} m of the frontier, "
            f"and of the lost line {p.local_search_probe:g} m beyond",
            lambda m, s: m.kind == "follow_path" and tracking(m)
            and all(near_frontier(pt, s, search_reach) for pt in s.path(m)) and covers_the_sector(m, s)),
        TrackPipe: CommandMeaning("FollowReference (its References: mission_reference_meaning)",
                                  lambda m, s: m.kind == "follow_reference"),
        ReturnToLastKnown: CommandMeaning(
            f"a Goto at the {zs[1]} to the stand-off point of the last known position (within the stand-off + 1 m "
            "of the tracker's frontier), or a PopUp for a GPS fix where the vehicle is",
            lambda m, s: (m.kind == "popup" and here(m, s))
            or (m.kind == "goto" and tracking(m) and near_frontier(s.place(m), s, p.standoff + 1.0))),
        InspectSegments: CommandMeaning(
            f"a FollowPath at the camera altitude ({p.inspection_altitude:g} m) and inspection speed "
            f"({p.inspection_speed:g} m/s) along the stored route (every point within {ROUTE_REACH:g} m of it), "
            f"or a PopUp for a GPS fix on the route's approach (within {APPROACH_REACH:g} m of its first point; "
            "where the vehicle is, before a route of two points)",
            lambda m, s: (m.kind == "popup" and on_the_approach(m, s))
            or (m.kind == "follow_path" and camera(m) and m.speed == p.inspection_speed
                and all(near_route(pt, s) for pt in s.path(m)))),
    }


def mission_reference_meaning(ctx: MissionContext) -> CommandMeaning:
    """What TrackPipe's streamed References must be: the tracking z and speed, at the stand-off beside the
    tracker's pipe line, ahead of the vehicle along it by at most 50 m (at the frontier before a line)."""
    p = ctx.scenario.mission
    z, units = _survey_or(p, p.tracking_altitude)

    def placed(r: Any, s: Situation) -> bool:
        frontier, d = getattr(s.tracker, "frontier", None), getattr(s.tracker, "direction", None)
        if frontier is None:
            return False
        n, e = s.place(r)
        if d is None:
            return math.dist((n, e), frontier) <= p.standoff + 1.0
        dn, de = n - frontier[0], e - frontier[1]
        along, across = dn * d[0] + de * d[1], -dn * d[1] + de * d[0]
        if s.state is None:
            return abs(abs(across) - p.standoff) <= 0.5
        vehicle = (s.state.north - frontier[0]) * d[0] + (s.state.east - frontier[1]) * d[1]
        return abs(abs(across) - p.standoff) <= 0.5 and vehicle - 1.0 <= along <= max(vehicle, 0.0) + 50.0

    return CommandMeaning(
        f"a Reference at {z:g} m {units.name.lower()} and the tracking speed ({p.tracking_speed:g} m/s), the stand-off "
        f"({p.standoff:g} m) beside the tracker's pipe line and at most 50 m ahead of the vehicle along it",
        lambda r, s: r.z == z and r.z_units == units and r.speed == p.tracking_speed and placed(r, s))


@dataclass(frozen=True)
class NextPipeBefore:
    """What NextPipe decides on, as it stood before its tick."""

    tracker: Any
    track_is_pipe: bool
    inspected_before: int
    phase: keys.Phase


def next_pipe_decision(ctx: MissionContext) -> tuple[str, Callable[[NextPipeBefore, float, float | None, Any], bool]]:
    """What NextPipe must decide after an inspection: (the rule in words, ``another(before, now, pct, state)``,
    True when the survey resumes for another pipe). A track that held no pipe is dropped and the survey
    resumes; otherwise another pipe is wanted while fewer than ``mission.pipelines`` are inspected
    (``first``: one, ``all``: no limit), and only when the budget model finds that one still fits
    (judged on the tracker after the tick, this pipe's cost recorded)."""
    policy = ctx.params.pipelines

    def wanted(inspected: int) -> bool:
        return policy == "all" or (isinstance(policy, int) and inspected < policy)

    def another(before: NextPipeBefore, now: float, pct: float | None, state: Any) -> bool:
        if before.tracker is None:
            return False
        if not before.track_is_pipe:
            return True
        return wanted(before.inspected_before + 1) and budget_short(ctx, before.tracker, now, pct, state) is None

    return (f"the survey resumes for another pipe when the track held no pipe, or when fewer than "
            f"mission.pipelines ({policy}) are inspected and the budget covers another", another)


class MissionInputHarness:
    """Drives the real topics2bb leaves of a mission tree over random raw reports.

    Every tick the clock advances by one of a few exact steps (so a report gap lands exactly
    on the link timeout now and then) and the scripted backend reports: a fuel level (often
    exactly at, or a hair either side of, the low-battery percent), a state or none, with a
    depth about the surfaced depth and a position about the restricted zone (on its warning
    distance exactly, inside, near, far), a maneuver status and sometimes a lost link; the
    phase is random and detections come along a straight pipe near the vehicle. Every 150 ticks
    the tracker starts afresh on another pipe, with up to two inspected pipes of random cost. The scenario must have a restricted zone (the
    first one's bounding box and warning distance place the positions).
    """

    HISTORY = 150

    def __init__(self, root: py_trees.behaviour.Behaviour, ctx: MissionContext) -> None:
        self.ctx = ctx
        self.backend: ScriptedBackend = ctx.backend  # type: ignore[assignment]
        self.topics = [n for n in root.iterate() if n.name == "topics2bb"]
        if not self.topics:
            raise ValueError("the tree has no 'topics2bb' node: nothing writes the inputs")
        if not ctx.scenario.restricted_zones:
            raise ValueError("the inputs' check needs a scenario with a restricted zone to drive the vehicle about")
        zone = ctx.scenario.restricted_zones[0]
        north, east = [p[0] for p in zone.polygon], [p[1] for p in zone.polygon]
        self._box = (min(north), min(east), max(north), max(east))
        self._warning = zone.warning_distance
        ctx.overrides = {}  # the leaves compute every input themselves
        self._store = py_trees.blackboard.Blackboard.storage
        self._ns = ctx.namespace.rstrip("/") + "/"
        self._ticks = 0
        self._last_report: float | None = None
        self._lost_since: float | None = None
        self._pipe = (0.0, 0.0, 0.0, 0.0)  # north, east, heading, metres along it detected so far

    def observe(self, rng: random.Random) -> Observation:
        b = self.backend
        if self._ticks % self.HISTORY == 0:
            self._store[self._ns + keys.TRACKER] = self._fresh_tracker(rng)
            self._lost_since = None
            n0, e0, n1, e1 = self._box
            self._pipe = (rng.uniform(n0 - 200, n1 + 200), rng.uniform(e0 - 200, e1 + 200), rng.uniform(-math.pi, math.pi), 0.0)
        self._ticks += 1
        b.advance(rng.choice(_STEPS))
        low = self.ctx.scenario.vehicle.battery.low_percent
        b.fuel = rng.choice([None, low, low + 1e-9, low - 1e-9, rng.uniform(low - 2, low + 2), rng.uniform(0, 100)])
        b.link_lost = rng.random() < 0.05
        b.status = rng.choice(list(ManeuverStatus))
        position = None if rng.random() < 0.2 else self._position(rng)
        b.state = None if position is None else VehicleState(t=b.t, north=position[0], east=position[1],
                                                              depth=position[2], altitude=10.0)
        if position is not None:
            self._last_report = b.t
        phase = rng.choice(_PHASES)
        self._store[self._ns + keys.PHASE] = phase
        self._detections(rng)
        tracker = self._store.get(self._ns + keys.TRACKER)
        fresh_before = tracker.last_fresh_time if tracker is not None else None
        for node in self.topics:
            for _ in node.tick():
                pass
        tracker = self._store[self._ns + keys.TRACKER]
        fresh = tracker.last_fresh_time
        if fresh is not None and b.t - fresh <= self.ctx.scenario.mission.lost_timeout:
            self._lost_since = None
        elif self._lost_since is None and phase == keys.Phase.TRACK:
            self._lost_since = b.t
        return Observation(b.t, b.fuel, position, b.link_lost, self._last_report, b.status, phase, fresh_before,
                           tracker, self._lost_since)

    def read(self, names: Sequence[str]) -> dict[str, bool]:
        return {k: bool(self._store.get(self._ns + k, False)) for k in names}

    def _fresh_tracker(self, rng: random.Random) -> PipeTracker:
        """A new tracker; after about half the resets it has inspected pipes, with costs that the
        time left or the battery (near ``low_percent`` often) may not cover again."""
        tracker = PipeTracker(self.ctx.params)
        for k in range(rng.choice([0, 0, 1, 2])):
            far = -5000.0 - 200.0 * k  # far from where detections come: the known lines do not claim them
            tracker.known.append(KnownPipe(line=((far, far), (far, far + 100.0)),
                                           work_pct=rng.choice([None, rng.uniform(0.0, 40.0)]),
                                           work_s=rng.uniform(0.0, 6000.0), search_s=rng.choice([None, rng.uniform(0, 3000)])))
        return tracker

    def _position(self, rng: random.Random) -> tuple[float, float, float]:
        depth = rng.choice([0.0, SURFACED_M, SURFACED_M - 1e-9, SURFACED_M + 1e-9, rng.uniform(0, 3), rng.uniform(0, 50)])
        n0, e0, n1, e1 = self._box
        k = rng.random()
        if k < 0.3:  # exactly on the warning distance beyond the box's north or west edge
            if rng.random() < 0.5:
                return (n1 + self._warning, rng.uniform(e0, e1), depth)
            return (rng.uniform(n0, n1), e0 - self._warning, depth)
        if k < 0.8:  # about the zone: inside, in the warning band, outside it
            return (rng.uniform(n0 - 60, n1 + 60), rng.uniform(e0 - 60, e1 + 60), depth)
        north, east, heading, along = self._pipe  # near the pipe being detected
        return (north + along * math.cos(heading) + rng.uniform(-40, 40),
                east + along * math.sin(heading) + rng.uniform(-40, 40), depth)

    def _detections(self, rng: random.Random) -> None:
        if rng.random() > 0.5:
            return
        north, east, heading, along = self._pipe
        det = self.ctx.detections
        assert isinstance(det, ScriptedDetections)
        for _ in range(rng.randrange(1, 4)):
            along += rng.uniform(2.0, 12.0)
            side = rng.gauss(0.0, 0.5)
            det.push(self.backend.t, north + along * math.cos(heading) - side * math.sin(heading),
                     east + along * math.sin(heading) + side * math.cos(heading))
        self._pipe = (north, east, heading, along)
