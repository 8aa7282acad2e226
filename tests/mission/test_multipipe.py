"""Several pipes: which are wanted, known pipes filter detections, neighbours and crossings, the budget."""

from __future__ import annotations

import math
from dataclasses import dataclass

import pytest

from pipeinspect.config.loader import ConfigError
from pipeinspect.config.scenario import Mission
from pipeinspect.mission.tracker import PipeTracker
from tests.conftest import make_scenario


@dataclass(frozen=True)
class Det:
    t: float
    north: float
    east: float
    pipe_bearing: float | None = None
    score: float = 1.0
    lat: float = 0.0
    lon: float = 0.0


def _track_east(tr: PipeTracker, north: float = 0.0, n: int = 30, t0: float = 0.0) -> None:
    """Detections of a pipe running east along ``north``, one per second, 4 m apart."""
    for k in range(n):
        tr.add(Det(t0 + k, north, 4.0 * k, math.pi / 2), t0 + k)


@pytest.mark.parametrize("value", ["first", "all", 1, 3])
def test_pipelines_setting_accepts_first_all_or_a_count(value: object) -> None:
    assert make_scenario(mission={"pipelines": value}).mission.pipelines == value


@pytest.mark.parametrize("value", [0, -1, "two", True, 2.0, "ALL"])
def test_pipelines_setting_rejects_anything_else_naming_the_field(value: object) -> None:
    with pytest.raises(ConfigError, match="mission.pipelines"):
        make_scenario(mission={"pipelines": value})


def test_default_is_every_pipe_of_the_area() -> None:
    """A user's site says nothing of how many pipes it holds: the mission looks for all of them
    (the whole missions below fly the default); ``first`` is the paper's one-pipe mission."""
    assert Mission().pipelines == "all"


def test_an_inspected_pipe_is_known_and_a_new_one_starts_a_new_track() -> None:
    tr = PipeTracker(Mission())
    _track_east(tr)
    assert tr.frontier is not None
    first_positions = len([p for p in tr.positions if p.fresh])
    tr.finish_pipe([(0.0, -8.0), (0.0, 124.0)], now=30.0, battery_pct=80.0)
    assert tr.frontier is None and tr.direction is None and tr.side == 0.0 and len(tr.known) == 1
    # The inspected pipe seen again from the survey: on record, never fresh, never a track.
    for k in range(10):
        assert not tr.add(Det(100.0 + k, 1.5, 10.0 * k, math.pi / 2), 100.0 + k, searching=True)
    assert tr.frontier is None
    # A pipe crossing it (its detections near the old line too, but at 60°) and a parallel one 100 m
    # away: both are new; the parallel one confirms a new track, on a fresh pass.
    assert not tr.on_known(0.0, 60.0, math.radians(60.0))
    assert tr.on_known(0.0, 60.0, math.radians(92.0))
    _track_east(tr, north=100.0, n=6, t0=200.0)
    assert tr.frontier is not None and abs(tr.frontier[0] - 100.0) < 1.0
    assert tr.pass_index == tr.pipe_first_pass > 0
    # Its inspection route is its own, not the first pipe's.
    route = tr.inspection_waypoints(10.0)
    assert all(abs(n - 100.0) < 10.0 for n, _ in route)
    assert len([p for p in tr.positions if p.fresh]) > first_positions  # the first pipe's positions stay


def test_beside_a_bends_vertex_the_inspected_pipe_is_known_by_its_other_leg() -> None:
    """A detection of the leg after a bend, a few metres from the vertex, lies nearest the leg before
    it; its direction is the second leg's, and the pipe is still the inspected one."""
    tr = PipeTracker(Mission())
    tr.finish_pipe([(0.0, 0.0), (0.0, 100.0), (100.0, 100.0)], now=0.0, battery_pct=None)
    # 2 m beside the first leg, 6 m from the second leg, running north like the second leg.
    assert tr.known[0].distance(2.0, 94.0, 0.0) == pytest.approx(6.0)
    assert tr.on_known(2.0, 94.0, 0.0)
    # A pipe crossing there (running at 45°) is not the inspected one.
    assert not tr.on_known(2.0, 94.0, math.radians(45.0))


def test_the_known_pipes_gate_widens_with_the_drift_since_the_last_fix() -> None:
    """The inspected pipe's line was stored in the frame of its inspection; kilometres of search later
    the vehicle's frame has drifted from it, and the pipe seen again lies that far off its line."""
    tr = PipeTracker(Mission(), drift_rate=0.005)
    tr.log_odometry(0.0, 0.0, 0.0, depth=0.0)  # a fix at the surface
    tr.finish_pipe([(0.0, 0.0), (0.0, 500.0)], now=0.0, battery_pct=None)
    assert tr.known_gate(tr.known[0]) == pytest.approx(12.0)
    assert not tr.on_known(20.0, 250.0, math.pi / 2)
    for k in range(1, 41):  # 4 km submerged: up to 20 m of drift
        tr.log_odometry(float(k), 0.0, 100.0 * k, depth=10.0)
    assert tr.known_gate(tr.known[0]) == pytest.approx(32.0)
    assert tr.on_known(20.0, 250.0, math.pi / 2)
    for k in range(41, 200):  # never wider than KNOWN_GATE_MAX: a pipe 40 m beside is another one
        tr.log_odometry(float(k), 0.0, 100.0 * k, depth=10.0)
    assert tr.known_gate(tr.known[0]) == pytest.approx(40.0)
    assert not tr.on_known(45.0, 250.0, math.pi / 2)


def test_the_fixes_raise_the_drift_rate_to_what_they_measured() -> None:
    tr = PipeTracker(Mission(), drift_rate=0.001)
    tr.log_odometry(0.0, 0.0, 0.0, depth=0.0)
    for k in range(1, 11):
        tr.log_odometry(float(k), 0.0, 100.0 * k, depth=10.0)
    tr.apply_fix(since=0.0, at=10.0, jump=(6.0, 8.0))  # 10 m of error after 1 km
    assert tr.drift_rate == pytest.approx(0.01)
    tr.apply_fix(since=10.0, at=10.0, jump=(50.0, 0.0))  # no distance between: measures nothing
    assert tr.drift_rate == pytest.approx(0.01)


def test_while_tracking_a_crossing_pipe_does_not_pull_and_is_remembered() -> None:
    tr = PipeTracker(Mission())
    _track_east(tr, n=20)
    frontier = tr.frontier
    # A cable crossing at 65° near east = 90: its detections lie on or beside the tracked line.
    bearing = math.pi / 2 - math.radians(65.0)
    for k, (n, e) in enumerate([(-7.0, 86.7), (-5.0, 87.7), (5.0, 92.3), (7.0, 93.3)]):
        assert not tr.add(Det(20.0 + k * 0.2, n, e, bearing), 20.0)
    assert tr.frontier == frontier  # still on its pipe
    assert tr.direction is not None and abs(tr.direction[0]) < 0.1  # still heading east
    assert len(tr.crossings) == 1 and math.dist(tr.crossings[0][:2], (0.0, 90.0)) < 10.0
    tr.finish_pipe([(0.0, 0.0), (0.0, 90.0)], now=30.0, battery_pct=None)
    assert len(tr.crossings) == 1  # the crossing pipe is not the inspected one: a place to come back to


def test_a_local_search_does_not_take_a_parallel_neighbour_for_the_continuation() -> None:
    tr = PipeTracker(Mission())
    _track_east(tr, n=30)
    tr.surveying = False  # the tracking phase's local search
    # Lost at east = 116: a search sees a parallel pipe 100 m to the north (it is not this one) …
    t = 60.0
    for k in range(6):
        assert not tr.add(Det(t + k, 100.0, 130.0 + 6.0 * k, math.pi / 2), t + k, searching=True)
    # … and then the continuation on the pipe's own line after a buried gap.
    assert any(tr.add(Det(t + 10 + k, 0.5, 200.0 + 6.0 * k, math.pi / 2), t + 10 + k, searching=True)
               for k in range(6))
    assert tr.frontier is not None and abs(tr.frontier[0]) < 2.0


# -- whole missions (simulator, oracle perception, no images): short synthetic sites -------------

LINES = {
    "parallel": [[[150.0, 20.0], [170.0, 280.0]], [[250.0, 20.0], [270.0, 280.0]]],  # 100 m apart
    "crossing": [[[100.0, 20.0], [300.0, 280.0]], [[300.0, 20.0], [100.0, 280.0]]],  # at about 75°
    "three": [[[150.0, 20.0], [170.0, 280.0]], [[250.0, 20.0], [270.0, 280.0]], [[350.0, 20.0], [370.0, 280.0]]],
}


def _fly(tmp_path, lines, mission=None, battery=None, seed=1):
    from pipeinspect.mission.run import MissionRun, RunOptions

    vehicle = {"start": [0.0, 10.0], **({"battery": battery} if battery else {})}
    sc = make_scenario(
        survey_area={"north": 0.0, "east": 0.0, "length": 450.0, "width": 300.0}, vehicle=vehicle,
        pipelines=[{"name": f"p{i}", "points": pts, "diameter": 0.6} for i, pts in enumerate(lines)],
        mission={"survey_hstep": 80.0, "local_search_reach": 40.0, "max_mission_time": 20000.0,
                 **(mission or {})},
    )
    opts = RunOptions(seed=seed, out=tmp_path, perception="oracle", images=False, progress=False, plots=False,
                      report=False)
    return MissionRun(sc, opts).run()


@pytest.mark.parametrize("site", ["parallel", "crossing"])
def test_every_pipe_of_the_area_is_inspected(tmp_path, site) -> None:
    m = _fly(tmp_path, LINES[site])
    assert m["outcome"] == "completed" and m["ended_surfaced_station_keeping"]
    assert m["target_pipes"] == ["p0", "p1"]
    assert [p["imaged_fraction"] >= 0.95 for p in m["pipes"]] == [True, True], m["pipes"]
    assert m["phases"].count("inspect") >= 2 and m["phases"][-1] == "end"


def test_first_inspects_one_pipe_and_ends(tmp_path) -> None:
    m = _fly(tmp_path, LINES["parallel"], mission={"pipelines": "first"})
    assert m["outcome"] == "completed" and m["phases"].count("inspect") == 1
    (target,) = m["target_pipes"]
    imaged = {p["name"]: p["imaged_fraction"] for p in m["pipes"]}
    assert imaged[target] >= 0.95 and min(imaged.values()) < 0.5


def test_a_battery_short_of_three_pipes_ends_partial_saying_why(tmp_path) -> None:
    # 400 Wh at 35 % with the fail-safe at 15 %: about two of these pipes, not three.
    m = _fly(tmp_path, LINES["three"], battery={"capacity_wh": 400.0, "initial_percent": 35.0, "low_percent": 15.0})
    assert m["failsafe"] is None and m["ended_surfaced_station_keeping"]
    assert m["outcome"] == "partial" and "battery budget" in m["outcome_reason"]
    imaged = sorted(p["imaged_fraction"] for p in m["pipes"])
    assert imaged[-1] >= 0.95 and imaged[0] < 0.5  # what the budget allowed, not all three
