"""Phase transitions of the mission tree, driven by scripted detections and maneuver reports."""

from __future__ import annotations

import math

import py_trees
import pytest

from pipeinspect.geo import LocalFrame
from pipeinspect.guidance.maneuvers import ManeuverStatus
from pipeinspect.mission import keys
from pipeinspect.mission.context import MissionContext
from pipeinspect.mission.tree import build_mission_tree
from pipeinspect.sim.scripted import ScriptedBackend, ScriptedDetections
from tests.conftest import make_scenario

FRAME = LocalFrame(41.185, -8.7062)


class Harness:
    def __init__(self, **scenario_fields) -> None:
        fields = {"mission": {"lost_timeout": 10.0, "search_timeout": 30.0}, **scenario_fields}
        self.scenario = make_scenario(**fields)
        self.backend = ScriptedBackend(FRAME)
        self.detections = ScriptedDetections()
        self.ctx = MissionContext(self.backend, self.scenario, detections=self.detections,
                                  namespace=f"/test_{id(self)}")
        self.root = build_mission_tree(self.ctx)
        self.bb = py_trees.blackboard.Client(name="test", namespace=self.ctx.namespace)
        for k in keys.ALL_KEYS:
            self.bb.register_key(k, access=py_trees.common.Access.READ)

    def tick(self, n: int = 1, dt: float = 0.5) -> None:
        for _ in range(n):
            self.backend.advance(dt)
            self.root.tick_once()

    def phase(self) -> keys.Phase:
        return self.bb.get(keys.PHASE)

    def node(self, name: str) -> py_trees.behaviour.Behaviour:
        return next(n for n in self.root.iterate() if n.name == name)

    def running(self, name: str) -> bool:
        return self.node(name).status == py_trees.common.Status.RUNNING

    def see_pipe_at(self, north: float, east: float) -> None:
        self.detections.push(self.backend.t, north, east)

    def track_along(self, n0: float, e0: float, bearing: float, metres: float, step: float = 4.0) -> tuple[float, float]:
        """Move the vehicle beside a straight pipe and report detections along it."""
        d = (math.cos(bearing), math.sin(bearing))
        n, e = n0, e0
        for k in range(int(metres / step)):
            n, e = n0 + k * step * d[0], e0 + k * step * d[1]
            self.backend.move_to(n - 18.0 * d[1], e + 18.0 * d[0], bearing)
            self.see_pipe_at(n, e)
            self.tick(2)
        return n, e

    def finish_maneuver(self) -> None:
        self.backend.status = ManeuverStatus.DONE


def test_search_then_found_approach_track():
    h = Harness()
    h.tick(2)
    assert h.phase() == keys.Phase.SEARCH and h.running("RowsTask") and h.backend.last_kind() == "rows"
    # One detection alone may be a false alarm: the survey goes on.
    h.see_pipe_at(100.0, 0.0)
    h.tick()
    assert h.running("RowsTask") and h.backend.last_kind() == "rows"
    # Confirmed by three more along a line 100 m away: approach with a Goto.
    for east in (7.0, 14.0, 20.0):
        h.see_pipe_at(100.0, east)
    h.tick()
    assert h.running("GotoTask") and h.backend.last_kind() == "goto"
    assert h.bb.get(keys.STATUS) == keys.Status.STEERING
    # Close enough: tracking with FollowReference and a Reference stream.
    h.backend.move_to(95.0, 10.0, 0.0)
    h.see_pipe_at(100.0, 25.0)
    h.tick(3)
    assert h.phase() == keys.Phase.TRACK
    assert h.running("TrackingTask") and h.backend.last_kind() == "follow_reference"
    refs = len(h.backend.references)
    h.track_along(100.0, 30.0, math.pi / 2, 40.0)
    assert len(h.backend.references) > refs
    assert h.bb.get(keys.STATUS) == keys.Status.TRACKING and h.bb.get(keys.PIPE_LOST) is False


def start_tracking(h: Harness) -> tuple[float, float]:
    h.tick()
    h.backend.move_to(-18.0, 0.0, math.pi / 2)
    for east in (0.0, 3.0, 6.0, 8.0):
        h.see_pipe_at(0.0, east)
    h.tick(2)
    assert h.phase() == keys.Phase.TRACK
    return h.track_along(0.0, 10.0, math.pi / 2, 60.0)


def test_lost_local_search_redetect_track_on():
    h = Harness()
    n, e = start_tracking(h)
    h.tick(int(11 / 0.5))  # lost_timeout 10 s without detections
    assert h.running("local_search_rows") and h.backend.last_kind() == "follow_path"
    assert h.bb.get(keys.PIPE_LOST) is True and h.bb.get(keys.STATUS) == keys.Status.SEARCH
    # A detection behind the frontier is the part already tracked: it does not end the search.
    h.see_pipe_at(n, e - 40.0)
    h.tick()
    assert h.running("local_search_rows")
    # So does a single (possibly false) detection ahead; confirmed continuation beyond the gap does.
    h.see_pipe_at(n, e + 45.0)
    h.tick()
    assert h.running("local_search_rows")
    for de in (50.0, 53.0, 56.0):
        h.see_pipe_at(n, e + de)
    h.tick()
    assert h.running("TrackingTask") and h.backend.last_kind() == "follow_reference"


@pytest.mark.parametrize("pipelines", ["first", "all"])
def test_timer_expiry_reverses_then_second_expiry_inspects_and_ends(pipelines):
    h = Harness(mission={"lost_timeout": 10.0, "search_timeout": 30.0, "pipelines": pipelines})
    n_end, e_end = start_tracking(h)
    h.tick(int(11 / 0.5))  # lost: the local search pattern runs
    assert h.running("local_search_rows") and not h.bb.get(keys.SEARCH_EXPIRED_IN)
    h.finish_maneuver()  # … and is flown without a sighting: the search timer expires
    h.tick(2)
    assert h.running("goto_last_known") and h.backend.last_kind() == "goto"
    assert not h.bb.get(keys.REVERSED)
    h.tick()
    h.finish_maneuver()
    h.tick()
    assert h.bb.get(keys.REVERSED) is True
    tracker = h.bb.get(keys.TRACKER)
    assert tracker.pass_index == 1 and tracker.direction[1] < 0  # tracking back westwards
    h.tick()
    assert h.running("TrackingTask")
    h.track_along(n_end, e_end, -math.pi / 2, 70.0)
    h.tick(int(11 / 0.5))
    h.finish_maneuver()
    h.tick(3)
    assert h.phase() == keys.Phase.INSPECT
    assert h.running("goto_segments") and h.backend.last_kind() == "follow_path"
    waypoints = h.bb.get(keys.INSPECTION)
    assert len(waypoints) >= 5
    path = h.backend.executed[-1]  # one FollowPath over the whole stored route
    assert path.z == h.scenario.mission.inspection_altitude and path.z_units.name == "ALTITUDE"
    assert len(path.points) == len(waypoints) + 1  # a lead-in point before the route
    assert h.ctx.camera_on
    h.tick(2)
    h.finish_maneuver()
    h.tick(2)
    if pipelines == "all":  # another pipe is wanted: the survey resumes, this pipe is known
        assert h.phase() == keys.Phase.SEARCH and not h.ctx.camera_on
        assert h.running("RowsTask") and h.backend.last_kind() == "rows"
        tracker = h.bb.get(keys.TRACKER)
        assert len(tracker.known) == 1 and tracker.frontier is None and not h.bb.get(keys.REVERSED)
        for k in range(6):  # the inspected pipe seen again from the survey: no new track
            h.see_pipe_at(n_end, e_end - 8.0 * k)
            h.tick()
        assert h.running("RowsTask") and tracker.frontier is None
        h.finish_maneuver()  # the survey is complete: the end
        h.tick(2)
    assert h.phase() == keys.Phase.END and not h.ctx.camera_on
    assert h.running("end_surface")
    h.backend.state.depth = 0.2
    h.tick(2)
    assert h.running("end_station_keeping") and h.backend.last_kind() == "station_keeping"
    assert h.bb.get(keys.STATUS) == keys.Status.STATION


def drive_to(h: Harness, phase: str) -> None:
    if phase == "search":
        h.tick(2)
    elif phase == "approach":
        h.tick()
        for k in range(4):
            h.see_pipe_at(300.0, 5.0 * k)
        h.tick()
        assert h.running("GotoTask")
    elif phase == "track":
        start_tracking(h)
    elif phase == "local_search":
        start_tracking(h)
        h.tick(int(11 / 0.5))
        assert h.running("local_search_rows")
    elif phase == "inspect":
        n, e = start_tracking(h)
        h.tick(int(11 / 0.5))
        h.finish_maneuver()  # the search pattern
        h.tick(2)
        h.finish_maneuver()  # the return to the last known position
        h.tick(2)
        h.track_along(n, e, -math.pi / 2, 40.0)
        h.tick(int(11 / 0.5))
        h.finish_maneuver()
        h.tick(3)
        assert h.running("goto_segments")


@pytest.mark.parametrize("phase", ["search", "approach", "track", "local_search", "inspect"])
@pytest.mark.parametrize("fault", ["battery", "zone"])
def test_failsafe_preempts_every_phase_and_never_resumes(phase, fault):
    zone = [{"name": "z", "polygon": [[1000.0, 1000.0], [1000.0, 1100.0], [1100.0, 1100.0]], "warning_distance": 30.0}]
    h = Harness(restricted_zones=zone)
    drive_to(h, phase)
    if fault == "battery":
        h.backend.fuel = 10.0
    else:
        h.backend.move_to(990.0, 1050.0)
    h.tick()
    assert h.running("emergency_surface") and h.backend.last_kind() == "goto"
    assert h.backend.executed[-1].z == 0.0
    assert h.bb.get(keys.FAILSAFE) == ("battery_low" if fault == "battery" else "restricted_zone")
    # The cause goes away (zone left, battery reading recovers): the mission stays stopped.
    h.backend.fuel = 90.0
    h.backend.move_to(0.0, 0.0)
    h.backend.state.depth = 0.3
    h.see_pipe_at(10.0, 10.0)
    h.tick(4)
    assert h.running("stationKeepingTask") and h.backend.last_kind() == "station_keeping"
    kinds_after = [m.kind for m in h.backend.executed[-2:]]
    h.tick(20)
    assert [m.kind for m in h.backend.executed[-2:]] == kinds_after
    for name in ("RowsTask", "GotoTask", "TrackingTask", "local_search_rows", "goto_segments"):
        assert not h.running(name)


def test_no_crash_on_missing_data():
    h = Harness()
    h.backend.state = None
    h.backend.fuel = None
    h.tick(5)
    assert h.phase() == keys.Phase.SEARCH  # nothing commanded without a state, nothing raised
    assert h.backend.executed == []
    h.detections.push(1.0, 50.0, 50.0)
    h.tick(3)
    # Silent for longer than stale_after: the link-lost fail-safe fires.
    h.tick(int(12 / 0.5))
    assert h.bb.get(keys.FAILSAFE) == "link_lost"


def _rows_start_across(h: Harness) -> float:
    """How far across the survey area (m, from its start edge's corner) the last Rows starts."""
    rows = h.backend.executed[-1]
    assert rows.kind == "rows"
    n, e = FRAME.ned(math.degrees(rows.lat), math.degrees(rows.lon))
    bearing = math.radians(h.scenario.survey_area.bearing)
    return -(n - h.scenario.survey_area.north) * math.sin(bearing) + (e - h.scenario.survey_area.east) * math.cos(bearing)


def test_a_survey_that_found_nothing_flies_its_nadir_gaps_then_ends():
    """Rows 80 m apart, a side-scan reaching ~49 m: no row sees the strip under its neighbour. With
    nothing found, the survey is flown again half a row across (the infill), then the mission ends."""
    h = Harness(mission={"lost_timeout": 10.0, "search_timeout": 30.0, "survey_hstep": 80.0})
    h.tick(2)
    assert h.running("RowsTask") and _rows_start_across(h) == pytest.approx(0.0, abs=1e-6)
    h.finish_maneuver()
    h.tick(2)
    assert h.running("RowsTask") and h.phase() == keys.Phase.SEARCH
    assert _rows_start_across(h) == pytest.approx(40.0, abs=1e-6)
    assert h.backend.executed[-1].width == pytest.approx(160.0) and h.backend.executed[-1].hstep == 80.0
    h.finish_maneuver()
    h.tick(2)
    assert h.phase() == keys.Phase.END and not h.running("RowsTask")


@pytest.mark.parametrize("mission", [{"survey_hstep": 40.0}, {"survey_hstep": 80.0, "survey_infill": False}])
def test_no_infill_when_the_rows_see_each_others_nadir_or_it_is_turned_off(mission):
    h = Harness(mission={"lost_timeout": 10.0, "search_timeout": 30.0, **mission})
    h.tick(2)
    h.finish_maneuver()
    h.tick(2)
    assert h.phase() == keys.Phase.END and sum(m.kind == "rows" for m in h.backend.executed) == 1
