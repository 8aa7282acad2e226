"""What the mission knows about the pipe: stored positions, the tracking frontier and the timers.

Pure logic, no py_trees: the behaviours call it, and the tests drive it with scripted
detections. Positions are local metres in the *estimated* navigation frame — the only frame
the vehicle has.
"""

from __future__ import annotations

import bisect
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field, replace
from typing import Protocol

import numpy as np
from numpy.typing import NDArray
from scipy.sparse.csgraph import minimum_spanning_tree, shortest_path
from scipy.spatial import cKDTree

from pipeinspect.config.scenario import Mission


class Detection(Protocol):
    """What the mission needs of a pipeline detection (perception's PipeDetection)."""

    @property
    def t(self) -> float: ...
    @property
    def north(self) -> float: ...
    @property
    def east(self) -> float: ...
    @property
    def lat(self) -> float: ...
    @property
    def lon(self) -> float: ...
    @property
    def score(self) -> float: ...


@dataclass(frozen=True)
class StoredPosition:
    t: float
    north: float
    east: float
    lat: float
    lon: float
    score: float
    pass_index: int
    fresh: bool
    bearing: float | None = None  # the pipe's axis direction reported with the detection (rad, mod π)
    # The error of the navigation frame this position is kept in, as the GPS fixes around it
    # measured it (None until a fix corrected it): the surveyed position is (north, east) minus it.
    nav_offset: tuple[float, float] | None = None
    inspected: bool = False  # seen by the inspection pass, low over the pipe (not by the tracking side-scan)
    turning: bool = False  # detected while the vehicle turned faster than TURNING_RATE (a search ring)


ALONG_MARGIN = 15.0  # m behind the frontier a detection may lie and still count as progress
TURNING_RATE = math.radians(4.0)  # rad/s: detections made turning faster are placed metres off (ping timing × yaw × range)
TURNING_SUPERSEDED = 15.0  # m: … and leave the route to positions detected on a straight run this near
AHEAD_MARGIN = 8.0  # m beyond the frontier a detection must lie to end a local search
CROSS_TRACKING = 8.0  # m off the pipe line a detection may lie while tracking
CROSS_SEARCHING = 40.0  # … and while searching for the continuation (pipes bend under sand)
MIN_TRACK_POSITIONS = 10  # fresh positions a track needs to be a pipe when the inspection saw nothing of it
SUPERSEDED = 6.0  # m: a tracking position this near an inspection position was measured again, better
ISOLATED = 10.0  # m: a stored position with fewer than two others this near is not on a pipe track
ROUTE_TOLERANCE = 1.5  # m an inspection leg may pass beside the positions it skips
BEND_ANGLE = math.radians(20.0)  # legs turning more than this either side of a gap in the positions meet at a bend
ON_LINE = 5.0  # m: a stored position this far from the line of its neighbours is an outlier
END_HINT = 10.0  # m: a cluster this close to where the tracking ended may start the route …
END_FAR = 30.0  # m: … where the one its geometry gives lies this far from both ends (a loop's gap) …
END_FINISH = 60.0  # m: … and the chain grown from there finishes this close to the other end
STRAIGHT_WINDOW = 50.0  # m of route either side of a cluster that say whether the pipe runs straight there
STRAIGHT_SPREAD = 1.5  # m: the median distance of those clusters, each side, from their common line when it does
STRAIGHT_INLIER = 2.0  # m: … and those within this of it fix the line
STRAIGHT_MOVE = 0.8  # m: a cluster farther than this off that line is put back on it
STRAY_END_GAP = 50.0  # m: an end of the chain this far from the rest …
STRAY_END_POSITIONS = 10  # … holding fewer positions than this …
STRAY_END_OFF = 10.0  # … and this far off the line of the chain's next clusters is clutter, not the pipe
OFF_ROUTE = 20.0  # m: a tracking position this far from every inspection route is not on a pipe the mission inspected
NEIGHBOURHOOD = 15.0  # m of arc either side that define that line
END_OVERSHOOT = 20.0  # m the inspection runs past each end of the stored positions (the detector sees the last metres of a pipe late or not at all)
FIT_POINTS = 60  # at most this many recent positions enter the fit
REORDER_SLACK = 30.0  # s: how far out of time order positions may be stored
FIT_WINDOW = 50.0  # m of recent positions used to fit the pipe line
CONFIRM_COUNT = 4  # consistent detections within CONFIRM_RADIUS and CONFIRM_TIME confirm a sighting
CONFIRM_RADIUS = 60.0
CONFIRM_TIME = 20.0
CONFIRM_SPAN = 6.0  # m: … and how far along that line they must spread
CONFIRM_SCORE = 0.5  # mean detector score a confirming set needs
CONFIRM_LINE = 3.0  # m: how far from their common line confirming detections may lie
# With a direction per detection (pipe_bearing) two detections confirm: each lies on the other's
# pipe line and the directions agree — one pass over the pipe at any angle is enough, while a
# lone false alarm (a rock, a seam: random or no direction) still confirms nothing.
BEARING_TOL = math.radians(15.0)  # how far the directions of confirming detections may disagree
BEARING_RADIUS = 110.0  # m: the two sides of one steep crossing may lie this far apart
BEARING_LINE_SLOPE = 0.08  # m of extra line tolerance per m of separation (direction noise)
SEARCH_EXCLUDE = 12.0  # m: while searching, a detection this close to the pass's track is old pipe
# Returns to the last known position (the first end) in one pass after which a sighting no longer
# resumes the tracking: at 3 % drift each return found the end "further on" in the drifted frame,
# tracked it, lost it, returned, for 8 h (bend_70_left), never reversing or surfacing.
MAX_RETURNS = 3
KNOWN_GATE = 12.0  # m: a detection this close to an inspected pipe's line is that pipe, plus the drift below
KNOWN_GATE_MAX = 40.0  # m: never wider (PARALLEL_OFFSET: a pipe beside an inspected one this far off is another pipe)
DRIFT_SPAN_MIN = 200.0  # m submerged between two fixes for their jump to measure the navigation's drift rate
KNOWN_BEARING = math.radians(25.0)  # … when its direction (if reported) agrees with the line's this well
CROSSING_ANGLE = math.radians(40.0)  # a detection this far off the tracked direction is another pipe crossing
CROSSING_MERGE = 40.0  # m: crossings closer than this are one place
CROSSING_NEAR = 3.0  # m: a steep detection closer to the tracked line than this is at the crossing point itself
CONTINUATION_LINE = 20.0  # m: a continuation's line passes this close to where the pipe was lost,
CONTINUATION_SLOPE = 0.5  # … plus this much per m of distance (its direction, from a few detections, is noisy)
PARALLEL_ANGLE = math.radians(20.0)  # a re-sighting this close to the lost direction runs parallel to it
PARALLEL_OFFSET = 40.0  # m: … and this far beside the lost pipe's line it is a neighbouring pipe


@dataclass(frozen=True)
class KnownPipe:
    """An inspected pipe: its line (the inspection route, estimated frame) and how much it cost."""

    line: tuple[tuple[float, float], ...]
    work_pct: float | None  # battery percent its tracking and inspection used (from the approach's end)
    work_s: float | None  # … and the time they took
    search_s: float | None  # the time the search that found it took
    # m the navigation frame the line was stored in may have drifted by then (the drift rate × the
    # distance submerged since the fix before): a later fix resets the vehicle's frame, not the line's.
    drift_m: float = 0.0

    def distance(self, n: float, e: float, bearing: float | None = None) -> float:
        """Distance of (n, e) to the line; with a reported ``bearing``, to its segments running that way
        (inf when none does). Not the nearest segment's direction alone: beside a bend's vertex the
        nearest segment may be the other leg."""
        best = math.inf
        for (an, ae), (bn, be) in zip(self.line, self.line[1:], strict=False):
            dn, de = bn - an, be - ae
            seg = math.hypot(dn, de)
            if seg < 1e-9 or (bearing is not None and abs(_axial_diff(bearing, math.atan2(de, dn))) > KNOWN_BEARING):
                continue
            t = min(max(((n - an) * dn + (e - ae) * de) / seg, 0.0), seg)
            best = min(best, math.hypot(n - an - t * dn / seg, e - ae - t * de / seg))
        return best


@dataclass
class PipeTracker:
    params: Mission
    positions: list[StoredPosition] = field(default_factory=list)
    pass_index: int = 0
    direction: tuple[float, float] | None = None
    frontier: tuple[float, float] | None = None
    last_fresh_time: float | None = None
    search_started: float | None = None
    side: float = 0.0  # +1: vehicle tracks on the pipe's right (of direction), -1 left, 0 undecided
    end_to_end: bool = False
    search_deadline: float | None = None  # set by the local search: when its pattern is over
    returns: int = 0  # returns to the last known position begun in this pass (see MAX_RETURNS)
    reach: float = 160.0  # m from the frontier within which a search may find the continuation
    probe_reach: float = 0.0  # … and m ahead along the lost line (within CROSS_SEARCHING of it): the search's probe leg
    surveying: bool = True  # the survey is running (set per tick from the phase)
    leg_since: float = -math.inf  # only positions detected after this enter the line fit (a bend starts a new leg)
    odometry: list[tuple[float, float]] = field(default_factory=list)  # (t, distance travelled, m)
    last_fix_time: float = 0.0  # last time at the surface (a GPS fix)
    fixes_done: set[str] = field(default_factory=set)  # the pop-up points already flown
    fix_log: list[tuple[float, float, float]] = field(default_factory=list)  # (t, north, east) error each fix revealed
    frame_error: tuple[float, float] = (0.0, 0.0)  # the navigation frame's error at the last fix (vs the mean of its GPS fixes)
    # Several pipes: the inspected ones (their lines filter detections), where this pipe began,
    # where other pipes were seen crossing it, and the survey's progress to resume it from.
    known: list[KnownPipe] = field(default_factory=list)
    pipe_first_pass: int = 0  # the first pass index of the current pipe
    crossings: list[tuple[float, float, float]] = field(default_factory=list)  # (north, east, other pipe's bearing)
    survey_row: int = 0  # the farthest survey row reached
    survey_offset: float = 0.0  # m across the area the rows are shifted: half a row on the infill pass
    search_since: float | None = None  # when the search for this pipe began
    work_since: tuple[float, float | None] | None = None  # (time, battery %) when tracking this pipe began
    routes: dict[int, list[tuple[float, float]]] = field(default_factory=dict)  # each pipe's latest inspection route, by its first pass
    # The navigation's error growth per metre submerged: the vehicle's stated one (its navigation
    # spec), raised to the largest the GPS fixes measured.
    drift_rate: float = 0.0

    # -- detections ---------------------------------------------------------------------
    def add(self, det: Detection, now: float, searching: bool = False) -> bool:
        """Store a detection; return whether it counts as progress along the pipe (fresh)."""
        bearing = getattr(det, "pipe_bearing", None)
        if self.on_known(det.north, det.east, bearing):
            # An inspected pipe seen again (or met at a crossing): kept on record, never a new track.
            self.positions.append(StoredPosition(det.t, det.north, det.east, det.lat, det.lon, det.score, -1, False,
                                                 bearing))
            return False
        fresh = self._is_fresh(det.north, det.east, searching)
        if not searching and bearing is not None and self._crossing(det.north, det.east, bearing):
            # Another pipe crossing this one: it must not pull the track; remember the place.
            fresh = False
            if all(math.hypot(det.north - cn, det.east - ce) > CROSSING_MERGE for cn, ce, _ in self.crossings):
                self.crossings.append((det.north, det.east, bearing))
        confirmed: list[int] = []
        if fresh and (self.frontier is None or searching):
            confirmed = self._confirm(det, searching, bearing)
            fresh = bool(confirmed)
            if confirmed and (self._parallel_neighbour(confirmed, det, bearing) or self._off_continuation(confirmed, det)):
                for i in confirmed:  # a neighbouring parallel pipe, or clutter: not this one's continuation
                    self.positions[i] = replace(self.positions[i], fresh=False)
                confirmed, fresh = [], False
        self.positions.append(
            StoredPosition(det.t, det.north, det.east, det.lat, det.lon, det.score, self.pass_index, fresh, bearing,
                           turning=abs(getattr(det, "yaw_rate", 0.0)) > TURNING_RATE)
        )
        if fresh:
            self.last_fresh_time = now
            if confirmed:
                self._sighted([*confirmed, len(self.positions) - 1], resighting=self.frontier is not None)
            elif self.direction is None or self._along(det.north, det.east) >= 0.0:
                self.frontier = (det.north, det.east)
            self.search_started = None
            self.search_deadline = None
            self._refit()
        return fresh

    def on_known(self, n: float, e: float, bearing: float | None = None) -> bool:
        """Whether (n, e) lies on an inspected pipe's line (with a matching direction, if reported),
        within its :meth:`known_gate`."""
        return any(k.distance(n, e, bearing) <= self.known_gate(k) for k in self.known)

    def known_gate(self, pipe: KnownPipe) -> float:
        """How far off an inspected pipe's line a detection of it may lie: KNOWN_GATE, plus what the
        line's frame had drifted when it was stored, plus what the vehicle's frame may have drifted
        since its last fix (hours of search after an inspection put the old pipe tens of metres off)."""
        return min(KNOWN_GATE + pipe.drift_m + self.drift_rate * self.distance_since_fix(), KNOWN_GATE_MAX)

    def _parallel_neighbour(self, idx: list[int], det: Detection, bearing: float | None) -> bool:
        """A re-sighting that runs parallel to the lost pipe but on a line farther than
        PARALLEL_OFFSET from it is another pipe beside this one (a continuation after a gap lies
        on the pipe's line, one after a bend turns)."""
        if self.frontier is None or self.direction is None or self.surveying:
            return False
        bearings = [b for i in idx if (b := self.positions[i].bearing) is not None]
        if bearing is not None:
            bearings.append(bearing)
        axis = _axial_mean(bearings)
        if axis is None:
            return False
        if abs(_axial_diff(math.atan2(axis[1], axis[0]), math.atan2(self.direction[1], self.direction[0]))) > PARALLEL_ANGLE:
            return False
        pts = [(self.positions[i].north, self.positions[i].east) for i in idx] + [(det.north, det.east)]
        cross = sum(self._cross(n, e) for n, e in pts) / len(pts)
        return abs(cross) > PARALLEL_OFFSET

    def _off_continuation(self, idx: list[int], det: Detection) -> bool:
        """A re-sighting during the local search whose line passes farther than CONTINUATION_LINE
        (+ CONTINUATION_SLOPE per m away) from where the pipe was lost: the continuation of a pipe starts there (its line runs
        through the frontier after a gap, through a bend's vertex just beyond it after a bend),
        while a linear feature elsewhere — a canyon wall, a sand wave — crosses the rings anywhere."""
        if self.frontier is None or self.direction is None or self.surveying:
            return False
        pts = np.array([(self.positions[i].north, self.positions[i].east) for i in idx] + [(det.north, det.east)])
        axis = _axial_mean([b for i in idx if (b := self.positions[i].bearing) is not None]
                           + ([b] if (b := getattr(det, "pipe_bearing", None)) is not None else []))
        if axis is None:
            if np.ptp(pts, axis=0).max() < 5.0:
                return False
            _, _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
            axis = (float(vt[0, 0]), float(vt[0, 1]))
        c = pts.mean(axis=0)
        rn, re = self.frontier[0] - c[0], self.frontier[1] - c[1]
        return abs(rn * axis[1] - re * axis[0]) > CONTINUATION_LINE + CONTINUATION_SLOPE * math.hypot(rn, re)

    def _crossing(self, n: float, e: float, bearing: float) -> bool:
        """While tracking: a detection beside the tracked line whose direction is steep to it is another
        pipe (on the line itself it is harmless: the crossing point is on this pipe too)."""
        if self.direction is None or self.frontier is None or not CROSSING_NEAR < abs(self._cross(n, e)) <= 3 * CROSS_TRACKING:
            return False
        return abs(_axial_diff(bearing, math.atan2(self.direction[1], self.direction[0]))) >= CROSSING_ANGLE

    def finish_pipe(self, line: list[tuple[float, float]], now: float, battery_pct: float | None) -> KnownPipe:
        """The current pipe is inspected: remember its line (and what it cost), forget the track.

        The stored positions stay (they are the survey's result); a new pipe starts on fresh
        pass indices so the fit, the confirmation and the inspection see only its own."""
        work_pct = work_s = search_s = None
        if self.work_since is not None:
            t0, pct0 = self.work_since
            work_s = now - t0
            if pct0 is not None and battery_pct is not None:
                work_pct = max(pct0 - battery_pct, 0.0)
            if self.search_since is not None:
                search_s = t0 - self.search_since
        pipe = KnownPipe(tuple(line), work_pct, work_s, search_s, self.drift_rate * self.distance_since_fix())
        self.known.append(pipe)
        self.crossings = [c for c in self.crossings if not self.on_known(*c)]  # that other pipe is inspected
        self._next_track()
        self.search_since, self.work_since = now, None
        return pipe

    def track_is_pipe(self) -> bool:
        """Whether the track just flown end to end holds a pipe: the inspection saw it, or the
        tracking stored MIN_TRACK_POSITIONS fresh positions of it. A pair of false alarms that
        happened to confirm each other (hours of survey make it likely) leaves a track that is
        lost at once at both ends and that the camera never sees."""
        mine = [p for p in self.positions if p.fresh and p.pass_index >= self.pipe_first_pass]
        return any(p.inspected for p in mine) or len(mine) >= MIN_TRACK_POSITIONS

    def drop_track(self) -> None:
        """The track was no pipe: its positions stop counting and the search goes on for a real one."""
        for i, p in enumerate(self.positions):
            if p.fresh and p.pass_index >= self.pipe_first_pass:
                self.positions[i] = replace(p, fresh=False)
        self._next_track()
        self.work_since = None

    def _next_track(self) -> None:
        """A new track starts on fresh pass indices, so the fit, the confirmation and the
        inspection see only its own positions."""
        self.pass_index += 2  # (the inspection stored on pass_index + 1)
        self.pipe_first_pass = self.pass_index
        self.direction = self.frontier = self.last_fresh_time = None
        self.search_started = self.search_deadline = None
        self.returns = 0
        self.side = 0.0
        self.end_to_end = False
        self.leg_since = -math.inf
        self.fixes_done = set()

    def _sighted(self, idx: list[int], resighting: bool) -> None:
        """A confirmed (re-)sighting: the pipe's direction from the detections' bearings (or their
        line), pointing away from where it was lost; the frontier at the sighting nearest to
        that point, so tracking resumes from there — wherever the continuation turned."""
        pts = np.array([(self.positions[i].north, self.positions[i].east) for i in idx])
        axis = _axial_mean([b for i in idx if (b := self.positions[i].bearing) is not None])
        if axis is None and np.ptp(pts, axis=0).max() >= 5.0:
            _, _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
            axis = (float(vt[0, 0]), float(vt[0, 1]))
        if not resighting or self.frontier is None:
            if axis is not None:
                self.direction = axis
            self.frontier = (float(pts[-1, 0]), float(pts[-1, 1]))
            self.leg_since = min(self.positions[i].t for i in idx)
            return
        old = self.frontier
        old_dir = self.direction
        if old_dir is not None and self._on_own_line(pts, axis):
            # The pipe just lost, seen again on its own line — most often behind the frontier,
            # where the vehicle turned back to it: the same stretch, travelled the same way.
            # ("Away from where it was lost" would turn the track round and declare an end.)
            if axis is not None and axis[0] * old_dir[0] + axis[1] * old_dir[1] < 0.0:
                axis = (-axis[0], -axis[1])
            self.direction = axis or old_dir
            ahead = [(a, i) for i, (n, e) in enumerate(pts) if (a := self._along(float(n), float(e))) > 0.0]
            if ahead:  # past a buried stretch: resume from the first of it beyond the frontier
                k = min(ahead)[1]
                self.frontier = (float(pts[k, 0]), float(pts[k, 1]))
            return
        away = pts.mean(axis=0) - np.array(old)
        if axis is None:
            norm = float(np.hypot(*away))
            axis = (float(away[0] / norm), float(away[1] / norm)) if norm > 1e-6 else self.direction
        if axis is not None and float(away @ np.array(axis)) < 0.0:
            axis = (-axis[0], -axis[1])
        self.direction = axis
        k = int(np.argmin(np.hypot(pts[:, 0] - old[0], pts[:, 1] - old[1])))
        self.frontier = (float(pts[k, 0]), float(pts[k, 1]))
        if axis is not None and old_dir is not None and axis[0] * old_dir[0] + axis[1] * old_dir[1] < math.cos(math.radians(30.0)):
            self.leg_since = min(self.positions[i].t for i in idx)  # a bend: fit the new leg alone

    def _on_own_line(self, pts: NDArray, axis: tuple[float, float] | None) -> bool:
        """Whether a re-sighting lies on the lost pipe's line (within CROSS_TRACKING of it, in
        its direction where one was measured), not on a continuation that turned."""
        assert self.direction is not None
        if axis is not None and abs(axis[0] * self.direction[0] + axis[1] * self.direction[1]) < math.cos(PARALLEL_ANGLE):
            return False
        return all(abs(self._cross(float(n), float(e))) <= CROSS_TRACKING for n, e in pts)

    def _confirm(self, det: Detection, searching: bool, bearing: float | None = None) -> list[int]:
        """A first sighting, or a re-sighting after the pipe was lost, needs CONFIRM_COUNT
        consistent detections — one false alarm must not send the vehicle after a phantom or
        keep resetting the search timer; the earlier ones become fresh with it. Returns the
        indices of the earlier ones (empty: not confirmed)."""
        if bearing is not None:
            pair = self._confirm_bearing(det, searching, bearing)
            if pair:
                return pair
        near = [
            i for i in self._recent(det.t - CONFIRM_TIME)
            if (p := self.positions[i]).pass_index == self.pass_index and not p.fresh
            and math.hypot(p.north - det.north, p.east - det.east) <= CONFIRM_RADIUS
            and self._is_fresh(p.north, p.east, searching)
        ]
        near = self._collinear(near, det)
        if len(near) + 1 < CONFIRM_COUNT:
            return []
        scores = [self.positions[i].score for i in near] + [det.score]
        if sum(scores) / len(scores) < CONFIRM_SCORE:  # a run of weak boxes is seabed clutter
            return []
        for i in near:
            self.positions[i] = replace(self.positions[i], fresh=True)
        return near

    def _confirm_bearing(self, det: Detection, searching: bool, bearing: float) -> list[int]:
        """Earlier detections that, with ``det``, show one straight pipe: directions within
        BEARING_TOL, each on the other's line, spread along it, strong enough together."""
        u = (math.cos(bearing), math.sin(bearing))
        near = []
        for i in self._recent(det.t - CONFIRM_TIME):
            p = self.positions[i]
            if p.pass_index != self.pass_index or p.fresh or p.bearing is None:
                continue
            dn, de = p.north - det.north, p.east - det.east
            dist = math.hypot(dn, de)
            if dist > BEARING_RADIUS or not self._is_fresh(p.north, p.east, searching):
                continue
            if abs(_axial_diff(p.bearing, bearing)) > BEARING_TOL:
                continue
            v = (math.cos(p.bearing), math.sin(p.bearing))
            tol = CONFIRM_LINE + BEARING_LINE_SLOPE * dist
            if abs(-dn * u[1] + de * u[0]) > tol or abs(-dn * v[1] + de * v[0]) > tol:
                continue
            if abs(dn * u[0] + de * u[1]) < CONFIRM_SPAN:
                continue
            near.append(i)
        if not near:
            return []
        scores = [self.positions[i].score for i in near] + [det.score]
        if sum(scores) / len(scores) < CONFIRM_SCORE:
            return []
        for i in near:
            self.positions[i] = replace(self.positions[i], fresh=True)
        return near

    def _collinear(self, candidates: list[int], det: Detection) -> list[int]:
        """The candidates that lie on one line with ``det`` (a pipe is a line; false alarms are not),
        and, where they report directions, on the line through them in their mean direction."""
        keep = list(candidates)
        while len(keep) + 1 >= CONFIRM_COUNT:
            xy = np.array([(self.positions[i].north, self.positions[i].east) for i in keep] + [(det.north, det.east)])
            centred = xy - xy.mean(axis=0)
            _, _, vt = np.linalg.svd(centred, full_matrices=False)
            residual = np.abs(centred @ vt[1])
            if residual.max() <= CONFIRM_LINE:
                # A pipe sighting spreads along the pipe; repeated hits on one rock do not.
                if np.ptp(centred @ vt[0]) < CONFIRM_SPAN:
                    return []
                # Two clusters always lie on "a line": hits circling one spot of the pipe and one
                # stray return 50 m away confirmed a sighting and moved the frontier off the pipe.
                bearings = [b for i in keep if (b := self.positions[i].bearing) is not None]
                if (b := getattr(det, "pipe_bearing", None)) is not None:
                    bearings.append(b)
                axis = _axial_mean(bearings)
                if axis is not None:
                    along = centred @ np.array(axis)
                    off = np.abs(centred @ np.array((-axis[1], axis[0])))
                    if off.max() > CONFIRM_LINE + BEARING_LINE_SLOPE * float(np.ptp(along)):
                        return []
                return keep
            worst = int(np.argmax(residual[:-1]))
            keep.pop(worst)
        return []

    _odo_pos: tuple[float, float] = (0.0, 0.0)
    _at_surface: bool = True
    fix_before_surfacing: float = 0.0  # the last fix before the vehicle last came up

    def _along(self, n: float, e: float) -> float:
        assert self.frontier is not None and self.direction is not None
        return (n - self.frontier[0]) * self.direction[0] + (e - self.frontier[1]) * self.direction[1]

    def _cross(self, n: float, e: float) -> float:
        assert self.frontier is not None and self.direction is not None
        return -(n - self.frontier[0]) * self.direction[1] + (e - self.frontier[1]) * self.direction[0]

    def _is_fresh(self, n: float, e: float, searching: bool) -> bool:
        if self.frontier is None or self.direction is None:
            return True
        if searching and not self.surveying and self.returns >= MAX_RETURNS:
            return False  # the end was returned to MAX_RETURNS times: this return is flown to its end
        if searching:
            # The continuation may leave the last detection in any direction (a bend, an S-bend,
            # after a buried stretch): anything within reach that is not the pipe this pass has
            # already tracked may be it — the confirmation rule decides.
            if (not self.surveying and math.hypot(n - self.frontier[0], e - self.frontier[1]) > self.reach
                    and not (0.0 <= self._along(n, e) <= self.probe_reach and abs(self._cross(n, e)) <= CROSS_SEARCHING)):
                # Beyond the rings only the probe's corridor along the lost line counts: a wider
                # circle would let clutter far to the side (a canyon wall) start a phantom track.
                return False  # (the survey, back after a sighting was lost, searches everywhere)
            return self._track_distance(n, e) > SEARCH_EXCLUDE
        return self._along(n, e) >= -ALONG_MARGIN and abs(self._cross(n, e)) <= CROSS_TRACKING

    def _track_distance(self, n: float, e: float) -> float:
        """Distance to the nearest fresh position of this pass (the pipe already tracked)."""
        pts = [(p.north, p.east) for p in self.positions if p.fresh and p.pass_index == self.pass_index]
        if not pts:
            return math.inf
        xy = np.asarray(pts)
        return float(np.min(np.hypot(xy[:, 0] - n, xy[:, 1] - e)))

    def _recent(self, since: float) -> list[int]:
        """Indices of the positions detected after ``since`` (they are stored about in time order;
        sonar lag reorders them by a few seconds at most)."""
        out = []
        for i in range(len(self.positions) - 1, -1, -1):
            t = self.positions[i].t
            if t < since - REORDER_SLACK:
                break
            if t >= since:
                out.append(i)
        return out

    def _refit(self) -> None:
        pts = []
        for p in reversed(self.positions):  # the most recent fresh positions of this pass
            if p.pass_index == self.pass_index and p.fresh and p.t >= self.leg_since:
                pts.append(p)
                if len(pts) >= FIT_POINTS:
                    break
        if self.frontier is None or len(pts) < 2:
            return
        xy = np.array([(p.north, p.east) for p in pts])
        recent = xy[np.hypot(xy[:, 0] - self.frontier[0], xy[:, 1] - self.frontier[1]) <= FIT_WINDOW]
        if len(recent) < 2 or np.ptp(recent, axis=0).max() < 5.0:
            return
        centred = recent - recent.mean(axis=0)
        _, _, vt = np.linalg.svd(centred, full_matrices=False)
        d = (float(vt[0, 0]), float(vt[0, 1]))
        if self.direction is not None and d[0] * self.direction[0] + d[1] * self.direction[1] < 0.0:
            d = (-d[0], -d[1])
        if self.direction is None:
            self.direction = d
        else:
            # Turn gradually: a single noisy fit must not swing the reference line.
            mixed = (0.6 * self.direction[0] + 0.4 * d[0], 0.6 * self.direction[1] + 0.4 * d[1])
            norm = math.hypot(*mixed)
            self.direction = (mixed[0] / norm, mixed[1] / norm)

    def pass_positions(self, fresh_only: bool = False) -> list[StoredPosition]:
        return [p for p in self.positions if p.pass_index == self.pass_index and (p.fresh or not fresh_only)]

    # -- tracking geometry --------------------------------------------------------------
    def start_tracking(self, vehicle_north: float, vehicle_east: float, heading: float) -> None:
        """Pick the travel direction (the one closest to the vehicle's heading) and the side."""
        if self.direction is None:
            self._initial_direction()
        if self.direction is None or self.frontier is None:
            return
        if self.pass_index == self.pipe_first_pass and self.side == 0.0:
            h = (math.cos(heading), math.sin(heading))
            if h[0] * self.direction[0] + h[1] * self.direction[1] < 0.0:
                self.direction = (-self.direction[0], -self.direction[1])
        if self.side == 0.0:
            cross = self._cross(vehicle_north, vehicle_east)
            self.side = 1.0 if cross >= 0.0 else -1.0

    def _initial_direction(self) -> None:
        pts = self.pass_positions(fresh_only=True)
        if len(pts) >= 2:
            xy = np.array([(p.north, p.east) for p in pts])
            if np.ptp(xy, axis=0).max() >= 5.0:
                _, _, vt = np.linalg.svd(xy - xy.mean(axis=0), full_matrices=False)
                self.direction = (float(vt[0, 0]), float(vt[0, 1]))

    def reference(self, vehicle_north: float, vehicle_east: float, lookahead: float) -> tuple[float, float] | None:
        """The tracking reference: ``lookahead`` m ahead along the pipe line, at the stand-off."""
        if self.direction is None or self.frontier is None:
            return None
        d = self.direction
        along = self._along(vehicle_north, vehicle_east)
        ahead = max(along, -lookahead) + lookahead
        right = (-d[1], d[0])
        s = self.side or 1.0
        off = self.params.standoff * s
        return (
            self.frontier[0] + ahead * d[0] + off * right[0],
            self.frontier[1] + ahead * d[1] + off * right[1],
        )

    def standoff_point(self, near: tuple[float, float] | None = None) -> tuple[float, float] | None:
        """Where to start tracking from the frontier: beside the last fresh position, on the
        tracking side — or, before that is chosen, on the side of ``near`` (the vehicle)."""
        if self.frontier is None:
            return None
        if self.direction is None:
            return self.frontier
        right = (-self.direction[1], self.direction[0])
        s = self.side
        if s == 0.0:
            s = -1.0 if near is not None and self._cross(*near) < 0.0 else 1.0
        return (self.frontier[0] + self.params.standoff * s * right[0], self.frontier[1] + self.params.standoff * s * right[1])

    # -- timers -------------------------------------------------------------------------
    def lost(self, now: float) -> bool:
        return self.last_fresh_time is None or now - self.last_fresh_time > self.params.lost_timeout

    def search_expired(self, now: float) -> bool:
        """The local search is over: its pattern's deadline passed (set by the search when it
        commands the pattern, and to now when the pattern is flown), or — before a pattern
        was commanded — ``search_timeout`` since the pipe was lost."""
        if self.search_started is None:
            self.search_started = now
        if self.search_deadline is not None:
            return now > self.search_deadline
        return now - self.search_started > self.params.search_timeout

    def reverse(self, now: float) -> None:
        """First end reached: track back over the whole pipe on a new pass."""
        self.pass_index += 1
        if self.direction is not None:
            self.direction = (-self.direction[0], -self.direction[1])
        self.side = -self.side  # same physical side of the pipe
        self.last_fresh_time = now
        self.search_started = None
        self.search_deadline = None
        self.leg_since = -math.inf
        self.returns = 0

    # -- navigation fixes ---------------------------------------------------------------
    def log_odometry(self, t: float, north: float, east: float, depth: float, surface_depth: float = 0.5) -> None:
        """Distance travelled (estimated positions, once a tick) and the last time at the surface."""
        if self.odometry:
            t0, d0 = self.odometry[-1]
            n0, e0 = self._odo_pos
            self.odometry.append((t, d0 + math.hypot(north - n0, east - e0)))
        else:
            self.odometry.append((t, 0.0))
        self._odo_pos = (north, east)
        if depth <= surface_depth:
            if not self._at_surface:
                self.fix_before_surfacing = self.last_fix_time
            self.last_fix_time = t
        self._at_surface = depth <= surface_depth

    def distance_since_fix(self) -> float:
        """Distance travelled since the last surface fix (m)."""
        if not self.odometry:
            return 0.0
        return self.odometry[-1][1] - self._distance_at(self.last_fix_time)

    def _distance_at(self, t: float) -> float:
        """The odometry at time ``t``, linear between its samples (``np.interp``'s arithmetic,
        by bisection: a fix corrects every stored position with it)."""
        odo = self.odometry
        if not odo:
            return 0.0
        j = bisect.bisect_right(odo, t, key=_first) - 1
        if j < 0:
            return odo[0][1]
        if j >= len(odo) - 1 or odo[j][0] == t:
            return odo[j][1]
        (t0, d0), (t1, d1) = odo[j], odo[j + 1]
        return (d1 - d0) / (t1 - t0) * (t - t0) + d0

    def apply_fix(self, since: float, at: float, jump: tuple[float, float],
                  latlon: Callable[[float, float], tuple[float, float]] | None = None,
                  frame_error: tuple[float, float] = (0.0, 0.0)) -> None:
        """A fix at ``at`` moved the estimate by ``jump``: the error it reveals grew since the
        previous fix (``since``) with the distance travelled, so each position stored between
        the two is corrected by its share of the jump (linear in distance), later ones by all
        of it; the frontier moves with the estimate.

        The positions stay in the navigation frame the vehicle flies in (the one the last GPS
        reading at the surface set), so routes planned from them fit the vehicle. That frame is
        off by one reading's noise, ``frame_error`` (the last reading against the mean of the
        readings at the surface); each corrected position keeps its share of the frame errors
        of the fixes on either side, so :meth:`surveyed` gives it in the averaged frame."""
        d0, d1 = self._distance_at(since), self._distance_at(at)
        span = max(d1 - d0, 1e-6)
        if span >= DRIFT_SPAN_MIN:
            self.drift_rate = max(self.drift_rate, math.hypot(*jump) / span)
        (r0n, r0e), (r1n, r1e) = self.frame_error, frame_error
        for i, p in enumerate(self.positions):
            if p.t <= since:
                continue
            frac = min(max((self._distance_at(p.t) - d0) / span, 0.0), 1.0)
            n, e = p.north + frac * jump[0], p.east + frac * jump[1]
            off = ((1.0 - frac) * r0n + frac * r1n, (1.0 - frac) * r0e + frac * r1e)
            lat, lon = latlon(n - off[0], e - off[1]) if latlon is not None else (p.lat, p.lon)
            self.positions[i] = replace(p, north=n, east=e, lat=lat, lon=lon, nav_offset=off)
        if self.frontier is not None:
            self.frontier = (self.frontier[0] + jump[0], self.frontier[1] + jump[1])
        self.frame_error = frame_error
        self.fix_log.append((at, -jump[0], -jump[1]))

    def surveyed(self, p: StoredPosition) -> tuple[float, float]:
        """Where the survey puts a stored position: its navigation-frame position less that frame's error."""
        off = p.nav_offset if p.nav_offset is not None else self.frame_error
        return p.north - off[0], p.east - off[1]

    def surveyed_positions(self, latlon: Callable[[float, float], tuple[float, float]] | None = None) -> list[StoredPosition]:
        """Every stored position where the survey puts it (:meth:`surveyed`): the deliverable."""
        out = []
        for p in self.positions:
            n, e = self.surveyed(p)
            if p.nav_offset is None and latlon is not None and (n, e) != (p.north, p.east):
                p = replace(p, lat=latlon(n, e)[0], lon=latlon(n, e)[1])
            out.append(replace(p, north=n, east=e))
        return out

    def survey_result(self) -> list[StoredPosition]:
        """The pipe track the survey delivers: the fresh positions where the survey puts them, less
        the tracking positions the inspection measured again (a pass low over the pipe beats a
        side-scan return from the stand-off), isolated ones (a false alarm that passed the
        gates has no neighbours: along a tracked pipe positions lie a metre or two apart) and,
        once a route was planned, those OFF_ROUTE from every route (clutter the route left out
        as not on the pipe). As stored (navigation frame): :meth:`surveyed` places each."""
        pos = [p for p in self.positions if p.fresh]
        if not pos:
            return []
        xy = np.array([self.surveyed(p) for p in pos], dtype=float)
        tree = cKDTree(xy)
        inspected = np.array([p.inspected for p in pos])
        keep = np.array([len(n) > 2 for n in tree.query_ball_point(xy, ISOLATED)])
        if inspected.any():
            d, _ = cKDTree(xy[inspected]).query(xy[~inspected], distance_upper_bound=SUPERSEDED)
            keep[~inspected] &= ~np.isfinite(d)
        if self.routes:
            raw = np.array([(p.north, p.east) for p in pos], dtype=float)
            near = np.zeros(len(pos), dtype=bool)
            for route in self.routes.values():
                near |= near_polyline(raw, np.asarray(route, dtype=float).reshape(-1, 2), OFF_ROUTE)
            unrouted = self.pipe_first_pass not in self.routes  # the current pipe's route is not planned yet
            keep &= near | inspected | np.array([unrouted and p.pass_index >= self.pipe_first_pass for p in pos])
        return [p for p, k in zip(pos, keep, strict=True) if k]

    # -- inspection ---------------------------------------------------------------------
    def store_corrected(self, t: float, north: float, east: float, latlon: tuple[float, float], score: float) -> None:
        """A pipe position seen during the inspection (camera or side-scan), stored on its own pass."""
        self.positions.append(StoredPosition(t, north, east, latlon[0], latlon[1], score, self.pass_index + 1, True,
                                             inspected=True))

    def pipe_positions(self) -> list[tuple[float, float]]:
        """The current pipe's fresh positions (navigation frame), in time order: what its route is made of.

        A search ring's detections (``turning``) count only where no straight run saw the pipe
        within TURNING_SUPERSEDED: they found the continuation, but lie metres off it."""
        mine = [p for p in sorted(self.positions, key=lambda p: p.t) if p.fresh and p.pass_index >= self.pipe_first_pass]
        straight = np.array([(p.north, p.east) for p in mine if not p.turning], dtype=float).reshape(-1, 2)
        if len(straight) == 0 or len(straight) == len(mine):
            return [(p.north, p.east) for p in mine]
        tree = cKDTree(straight)
        return [(p.north, p.east) for p in mine
                if not p.turning or not np.isfinite(tree.query((p.north, p.east), distance_upper_bound=TURNING_SUPERSEDED)[0])]

    def inspection_waypoints(self, spacing: float, start: tuple[float, float] | None = None) -> list[tuple[float, float]]:
        """Waypoints along the whole pipe, about ``spacing`` apart, from the end nearest ``start``.

        All fresh positions, every pass: grouped into clusters ``spacing`` / 2 across, the
        clusters chained end to end by nearest neighbour (so bends, S-bends and positions
        stored out of order by a search all fall into place), stray clusters off the chain's
        line dropped, then thinned to ``spacing``.
        """
        out = _chain(self.pipe_positions(), spacing, self.tracked_ends())
        self.routes[self.pipe_first_pass] = out
        if start is not None and len(out) > 1 and math.dist(out[-1], start) < math.dist(out[0], start):
            out.reverse()
        if len(out) >= 2:  # run past both ends: the last detections lag the true ends
            out.insert(0, extend_line(out[1], out[0], END_OVERSHOOT))
            out.append(extend_line(out[-2], out[-1], END_OVERSHOOT))
        return out

    def tracked_ends(self) -> list[tuple[float, float]]:
        """Where the tracking ended, in each direction: the last fresh position of the current pipe's
        first pass (the first end, before it turned back) and of its second (the other end)."""
        ends = []
        for k in (self.pipe_first_pass, self.pipe_first_pass + 1):
            last = max((p for p in self.positions if p.fresh and p.pass_index == k), key=lambda p: p.t, default=None)
            if last is not None:
                ends.append((last.north, last.east))
        return ends


def _first(sample: tuple[float, float]) -> float:
    return sample[0]


def _chain(points: list[tuple[float, float]], spacing: float,
           ends: Sequence[tuple[float, float]] = ()) -> list[tuple[float, float]]:
    """Order scattered positions along the pipe they lie on (see ``inspection_waypoints``). ``ends``:
    where the tracking ended in each direction (both, or none)."""
    if len(points) < 2:
        return list(points)
    xy = np.asarray(points, dtype=float)
    radius = 0.5 * spacing
    centres: list[NDArray] = []
    members: list[list[int]] = []
    for i, p in enumerate(xy):
        if centres:
            c = np.asarray(centres)
            d = np.hypot(c[:, 0] - p[0], c[:, 1] - p[1])
            k = int(np.argmin(d))
            if d[k] <= radius:
                members[k].append(i)
                continue
        centres.append(p)
        members.append([i])
    # A cluster of one or two positions where the pipe's clusters hold many is a stray (a
    # false alarm inside the tracking gate): chained, it would send the route back and forth.
    counts = np.array([len(m) for m in members])
    floor = min(3.0, 0.2 * float(np.median(counts)))
    members = [m for m, c in zip(members, counts, strict=True) if c >= floor] or members
    med = np.array([np.median(xy[m], axis=0) for m in members])
    sizes = np.array([len(m) for m in members])
    if len(med) < 2:
        return [(float(med[0, 0]), float(med[0, 1]))]
    # Where the pipe's two ends lie near each other (a Z, a U; or brought together by the
    # navigation's drift), the clusters close into a loop, its geometry alone puts the chain's start
    # at the loop's widest gap (a bend in mid-pipe) and the route jumps from one end to the other.
    # The tracking knows where it ended: where the geometry's start lies far from both of its
    # ends, a chain grown from one of them to the other is kept if its length plus how far its
    # two ends lie from the tracking's is less. (Before a GPS fix the two directions' positions
    # can lie apart, side by side, and neither chain is clean: the fix's replanning decides.)
    def cost(order: list[int]) -> float:
        first, last = med[order[0]], med[order[-1]]
        a, b = ends[0], ends[1]
        miss = min(math.dist(first, a) + math.dist(last, b), math.dist(first, b) + math.dist(last, a))
        return _length(med[order]) + miss

    order = _greedy_chain(med, _chain_end(med))
    loop = len(ends) == 2 and min(math.dist(med[order[0]], e) for e in ends) > END_FAR
    for end, far_end in ((ends[0], ends[1]), (ends[1], ends[0])) if loop else ():
        gap = np.hypot(med[:, 0] - end[0], med[:, 1] - end[1])
        if float(gap.min()) <= END_HINT:
            other = _greedy_chain(med, int(np.argmin(gap)))
            # … and only a chain that runs from one of the tracking's ends to the other
            if math.dist(med[other[-1]], far_end) <= END_FINISH and cost(other) < cost(order) - END_HINT:
                order = other
    chain = _drop_stray_ends(med[order], sizes[order])  # before the 2-opt, which would fold the route towards them
    chain = chain[_untangle(chain, list(range(len(chain))))]
    # Stray clusters (a false alarm inside the tracking gate): off the line of the two chain
    # neighbours before them and off the line of the two after. A cluster on either line is
    # kept: an end cluster lies on its neighbours' extension, the vertex of a sharp bend on
    # the leg it ends (one line through both legs would cut the corner off).
    keep = []
    for j in range(len(chain)):
        sides = [nb for nb in (chain[max(0, j - 2): j], chain[j + 1: j + 3]) if len(nb) == 2]
        keep.append(not sides or min(_off_line(chain[j], nb[0], nb[1]) for nb in sides) <= ON_LINE)
    if sum(keep) >= 2:  # a few clusters lying on no line at all (a short track of clutter) are no strays of one
        chain = chain[np.array(keep)]
    chain = _bend_vertices(_straighten(chain), spacing)
    # Thinned to ``spacing``, but never so that a leg of the route passes farther than
    # ROUTE_TOLERANCE from a cluster it skips (the corner of a sharp bend).
    kept = [0]
    for j in range(1, len(chain)):
        k = kept[-1]
        if j - k > 1 and max(_off_segment(chain[i], chain[k], chain[j]) for i in range(k + 1, j)) > ROUTE_TOLERANCE:
            kept.append(j - 1)
        if math.dist(chain[kept[-1]], chain[j]) >= spacing:
            kept.append(j)
    if kept[-1] != len(chain) - 1:
        kept.append(len(chain) - 1)
    return [(float(chain[i, 0]), float(chain[i, 1])) for i in kept]


def _greedy_chain(med: NDArray, first: int) -> list[int]:
    """The clusters in the order a walk from ``first`` to the nearest one not yet visited takes."""
    order = [first]
    left = set(range(len(med))) - {first}
    while left:
        last = med[order[-1]]
        idx = np.fromiter(left, int)
        d = np.hypot(med[idx, 0] - last[0], med[idx, 1] - last[1])
        nxt = int(idx[int(np.argmin(d))])
        order.append(nxt)
        left.discard(nxt)
    return order


def _length(points: NDArray) -> float:
    return float(np.hypot(*np.diff(points, axis=0).T).sum()) if len(points) > 1 else 0.0


def _chain_end(med: NDArray) -> int:
    """An end of the pipe the clusters lie on, where the chain starts (then it grows greedily): an
    end of the longest path through their minimum spanning tree. The cluster farthest from an
    arbitrary one is an end only where the pipe runs roughly straight: on a pipe that bends back
    on itself (a hairpin, a U) the farthest can be a corner, and a chain grown from there jumps
    from one leg's end to the middle of another."""
    d = np.hypot(med[:, None, 0] - med[None, :, 0], med[:, None, 1] - med[None, :, 1])
    d[d == 0.0] = 1e-9  # coincident medians would read as "no edge" in the dense graph: a hair apart
    np.fill_diagonal(d, 0.0)
    tree = minimum_spanning_tree(d)
    # in a tree the node farthest from any node ends a longest path (on a straight pipe, the
    # cluster farthest from the first, as before)
    return int(np.argmax(shortest_path(tree, directed=False, indices=0)))


def _untangle(pts: NDArray, order: list[int], window: int = 8) -> list[int]:
    """The greedy chain with its local tangles undone: a sub-path of up to ``window`` clusters is
    reversed wherever that shortens the route (2-opt on an open path). Across a gap in the
    stored positions — the first metres of a bend's second leg, seen only by the search — the
    nearest cluster can be one a few metres down the other leg: the route then cuts the corner
    and doubles back along the leg, and the camera misses both."""
    order = list(order)
    n = len(order)

    def d(a: int, b: int) -> float:
        return math.dist(pts[order[a]], pts[order[b]])

    improved, rounds = True, 0
    while improved and rounds < 10:
        improved, rounds = False, rounds + 1
        # The first clusters too (i = -1: the path's start moves): the chain begins at the
        # cluster farthest from an arbitrary one, which can lie a few metres in from the end.
        for i in range(-1, n - 2):
            for k in range(i + 2, min(i + 1 + window, n)):
                before = (d(i, i + 1) if i >= 0 else 0.0) + (d(k, k + 1) if k + 1 < n else 0.0)
                after = (d(i, k) if i >= 0 else 0.0) + (d(i + 1, k + 1) if k + 1 < n else 0.0)
                if after < before - 1e-6:
                    order[i + 1: k + 1] = order[i + 1: k + 1][::-1]
                    improved = True
    return order


def _drop_stray_ends(chain: NDArray, sizes: NDArray) -> NDArray:
    """``chain`` without an end group that is clutter: a few positions (fewer than
    STRAY_END_POSITIONS in all), STRAY_END_GAP or more from the rest of the chain and
    STRAY_END_OFF off the line of the next clusters. A false sighting confirmed near a pipe's
    end (deep water: 130 m away) otherwise heads the route, and the inspection flies to it."""
    for _ in range(2):
        links = np.hypot(*np.diff(chain, axis=0).T)
        for j, link in enumerate(links):
            if link >= STRAY_END_GAP and sizes[: j + 1].sum() < STRAY_END_POSITIONS and len(chain) - j - 1 >= 2:
                rest = chain[j + 1: j + 5]
                if min(_off_line(p, rest[0], rest[-1]) for p in chain[: j + 1]) > STRAY_END_OFF:
                    chain, sizes = chain[j + 1:], sizes[j + 1:]
                break
            if sizes[: j + 1].sum() >= STRAY_END_POSITIONS:
                break
        chain, sizes = chain[::-1], sizes[::-1]  # then the other end
    return chain


def _straighten(chain: NDArray) -> NDArray:
    """``chain`` with clusters that stick out of a straight stretch put back on its line.

    The detector's errors come in bursts (one window of pings, one misplaced streak: five
    positions 4.5 m off), and one such cluster on the route bends it out of the camera's
    ±2.8 m footprint for a few metres. Where the clusters within STRAIGHT_WINDOW before *and*
    after a cluster lie on one line (least median of squares over the pairs of them, each
    side's median distance within STRAIGHT_SPREAD) the pipe runs straight there, and the
    cluster is moved onto that line. At a bend the two sides lie on different lines: nothing
    moves."""
    n = len(chain)
    if n < 5:
        return chain
    arc = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(chain, axis=0).T))])
    out = chain.copy()
    for j in range(1, n - 1):
        idx = np.flatnonzero((np.abs(arc - arc[j]) <= STRAIGHT_WINDOW) & (np.arange(n) != j))
        before = int((idx < j).sum())
        if before < 2 or len(idx) - before < 2:
            continue
        pts = chain[idx]
        a, b = np.triu_indices(len(pts), 1)
        d = pts[b] - pts[a]
        length = np.hypot(d[:, 0], d[:, 1])
        ok = length >= 3.0
        if not ok.any():
            continue
        a, d, length = a[ok], d[ok], length[ok]
        normal = np.stack([-d[:, 1], d[:, 0]], axis=1) / length[:, None]
        resid = np.abs(np.einsum("lk,pk->lp", normal, pts) - np.einsum("lk,lk->l", normal, pts[a])[:, None])
        best = int(np.argmin(np.median(resid, axis=1)))
        r = resid[best]
        if np.median(r[:before]) > STRAIGHT_SPREAD or np.median(r[before:]) > STRAIGHT_SPREAD:
            continue
        inliers = pts[r <= STRAIGHT_INLIER]
        if len(inliers) < 3:
            continue
        centre = inliers.mean(axis=0)
        axis = np.linalg.svd(inliers - centre, full_matrices=False)[2][0]
        nrm = np.array([-axis[1], axis[0]])
        off = float((chain[j] - centre) @ nrm)
        if abs(off) > STRAIGHT_MOVE:
            out[j] = chain[j] - off * nrm
    return out


def _bend_vertices(chain: NDArray, spacing: float, legs: int = 4) -> NDArray:
    """``chain`` with the vertex of a bend put back where the stored positions leave a gap at it.

    A search often picks the second leg up some way past the bend, so the positions jump from
    the first leg's end to a point down the second: the straight route between them cuts the
    corner by metres (the camera sees ±2.8 m). Where the lines of the ``legs`` clusters before
    and after such a gap turn by more than BEND_ANGLE, their intersection — if it lies ahead of
    the one and behind the other, within the gap's length — is the vertex."""
    if len(chain) < 2 * legs:
        return chain
    out = [chain[0]]
    for j in range(len(chain) - 1):
        a, b = chain[j], chain[j + 1]
        gap = math.dist(a, b)
        if gap > 1.5 * spacing and j + 1 >= legs and j + 1 + legs <= len(chain):
            x = leg_intersection(chain[j + 1 - legs: j + 1], chain[j + 1: j + 1 + legs], gap)
            if x is not None:
                out.append(x)
        out.append(b)
    return np.asarray(out)


def leg_intersection(before: NDArray, after: NDArray, gap: float) -> NDArray | None:
    """Where the line through ``before`` (ending at its last point) meets the line through
    ``after`` (starting at its first), when they turn by more than BEND_ANGLE and meet within
    ``gap`` of both ends; else None."""
    u, v = _leg_direction(before), _leg_direction(after)
    if u is None or v is None:
        return None
    cross = float(u[0] * v[1] - u[1] * v[0])
    if abs(cross) < math.sin(BEND_ANGLE):
        return None
    a, b = before[-1], after[0]
    w = b - a
    t = float(w[0] * v[1] - w[1] * v[0]) / cross  # a + t u = b + s v
    s = float(w[0] * u[1] - w[1] * u[0]) / cross
    if not (0.0 <= t <= gap and -gap <= s <= 0.0):
        return None
    return a + t * u


def _leg_direction(pts: NDArray) -> NDArray | None:
    """Unit direction of the line fitted through ``pts``, pointing from the first to the last."""
    span = pts[-1] - pts[0]
    if float(np.hypot(*span)) < 1e-6:
        return None
    _, _, vt = np.linalg.svd(pts - pts.mean(axis=0), full_matrices=False)
    d = vt[0]
    return d if float(d @ span) >= 0.0 else -d


def _off_line(p: NDArray, a: NDArray, b: NDArray) -> float:
    """Distance of ``p`` from the line through ``a`` and ``b`` (from ``a`` when they coincide)."""
    d = b - a
    n = math.hypot(float(d[0]), float(d[1]))
    if n < 1e-9:
        return math.hypot(float(p[0] - a[0]), float(p[1] - a[1]))
    return abs(float(d[0] * (p[1] - a[1]) - d[1] * (p[0] - a[0]))) / n


def near_polyline(pts: NDArray, line: NDArray, within: float) -> NDArray:
    """Which of ``pts`` lie within ``within`` of the polyline ``line`` (a single point: of it; none: nothing)."""
    if len(line) == 0:
        return np.zeros(len(pts), dtype=bool)
    if len(line) == 1:
        return np.hypot(*(pts - line[0]).T) <= within
    a, b = line[:-1], line[1:]
    d = b - a
    n2 = np.maximum(np.einsum("sk,sk->s", d, d), 1e-18)
    t = np.clip(np.einsum("psk,sk->ps", pts[:, None, :] - a[None], d) / n2, 0.0, 1.0)
    gap = pts[:, None, :] - a[None] - t[..., None] * d[None]
    return (np.hypot(gap[..., 0], gap[..., 1]) <= within).any(axis=1)


def _off_segment(p: NDArray, a: NDArray, b: NDArray) -> float:
    """Distance of ``p`` from the segment from ``a`` to ``b``."""
    d = b - a
    n2 = float(d @ d)
    t = 0.0 if n2 < 1e-18 else min(max(float((p - a) @ d) / n2, 0.0), 1.0)
    return math.hypot(float(p[0] - a[0] - t * d[0]), float(p[1] - a[1] - t * d[1]))


def _order_along(backbone: list[tuple[float, float]], extra: list[tuple[float, float]], spacing: float) -> list[tuple[float, float]]:
    """Order points by arc length along ``backbone`` (a pass in time order, so already along the
    pipe), placing ``extra`` points by their projection on it — beyond its ends too."""
    if len(backbone) < 2:
        return list(backbone)
    b = np.array(backbone)
    seg = np.diff(b, axis=0)
    length = np.hypot(seg[:, 0], seg[:, 1])
    keep = length > 1e-6
    b0, seg, length = b[:-1][keep], seg[keep], length[keep]
    if not len(length):
        return [backbone[0]]
    unit = seg / length[:, None]
    cum = np.concatenate([[0.0], np.cumsum(length)])[:-1]
    pts = np.array(backbone + extra)
    rel = pts[:, None, :] - b0[None, :, :]
    t = np.einsum("msk,sk->ms", rel, unit)
    tc = np.clip(t, 0.0, length[None, :])
    tc[:, 0] = np.minimum(t[:, 0], length[0])  # before the first segment: negative arc length
    tc[:, -1] = np.maximum(t[:, -1], 0.0 if len(length) > 1 else t[:, -1])  # beyond the last
    foot = b0[None] + tc[..., None] * unit[None]
    d2 = np.sum((pts[:, None, :] - foot) ** 2, axis=-1)
    nearest = np.argmin(d2, axis=1)
    arc = cum[nearest] + tc[np.arange(len(pts)), nearest]
    keep_pt = np.ones(len(pts), bool)
    keep_pt[len(backbone):] = np.sqrt(d2[np.arange(len(pts)), nearest][len(backbone):]) <= ON_LINE
    pts, arc = pts[keep_pt], arc[keep_pt]
    # Outliers among the stored positions themselves (a false alarm inside the tracking gate):
    # farther than ON_LINE from the median of the positions within ±NEIGHBOURHOOD of arc.
    near = np.abs(arc[:, None] - arc[None, :]) <= NEIGHBOURHOOD
    med = np.array([np.median(pts[row], axis=0) for row in near])
    inlier = np.hypot(*(pts - med).T) <= ON_LINE
    pts, arc = pts[inlier], arc[inlier]
    # One waypoint per ``spacing`` of arc: the median of the positions there, so a stray
    # false alarm or a noisy fix does not pull the camera off the pipe.
    bins = np.floor((arc - arc.min()) / spacing).astype(int)
    out: list[tuple[float, float]] = []
    for b in np.unique(bins):
        sel = pts[bins == b]
        out.append((float(np.median(sel[:, 0])), float(np.median(sel[:, 1]))))
    return out


def _axial_diff(a: float, b: float) -> float:
    """Difference of two axis directions (modulo π), in [-π/2, π/2)."""
    return (a - b + math.pi / 2) % math.pi - math.pi / 2


def _axial_mean(bearings: list[float]) -> tuple[float, float] | None:
    """Mean axis of directions defined modulo π, as a unit vector (None without any)."""
    if not bearings:
        return None
    c = sum(math.cos(2 * b) for b in bearings)
    s = sum(math.sin(2 * b) for b in bearings)
    if math.hypot(c, s) < 1e-9:
        return None
    m = 0.5 * math.atan2(s, c)
    return (math.cos(m), math.sin(m))


def extend_line(a: tuple[float, float], b: tuple[float, float], by: float) -> tuple[float, float]:
    """The point ``by`` metres beyond ``b`` on the line from ``a``."""
    d = math.hypot(b[0] - a[0], b[1] - a[1]) or 1.0
    return (b[0] + by * (b[0] - a[0]) / d, b[1] + by * (b[1] - a[1]) / d)
