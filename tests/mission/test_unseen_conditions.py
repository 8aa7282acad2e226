"""The mission on conditions the shipped scenarios do not show: steep crossings, sharp bends,
navigation drift, cross currents (oracle perception, no images, small scenarios built here).

Each test names the figure the mission reached before this behaviour existed (the same
scenario and seed run on the code without it), so it is known to fail there.
"""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from pipeinspect.config import scenario_from_dict
from pipeinspect.mission.run import MissionRun, RunOptions
from pipeinspect.world.world import World

SUITE = Path(__file__).resolve().parents[2] / "scenarios" / "suite"


def scenario(**fields: Any) -> Any:
    data: dict[str, Any] = {
        "name": "unseen",
        "origin": {"lat": 41.185, "lon": -8.7062},
        "seabed": {"kind": "constant", "depth": 25.0},
        "vehicle": {"navigation": {"drift_fraction": 0.001, "random_walk": 0.01, "gps_sigma": 1.0}},
    }
    data.update(fields)
    return scenario_from_dict(data)


def suite_site(name: str, drift: float) -> Any:
    """A suite scenario as shipped, with its INS drifting ``drift`` of the distance travelled."""
    data = yaml.safe_load((SUITE / f"{name}.yaml").read_text())
    data["vehicle"]["navigation"]["drift_fraction"] = drift
    return scenario_from_dict(data)


def random_site(latlon: tuple[float, float], depth: float, pipe: dict[str, Any], area: tuple[float, ...],
                current: tuple[float, float], start: tuple[float, float], drift: float, **mission: Any) -> Any:
    """A site as ``scripts/random_sites.py`` wrote it: the fields it draws given, the ones it fixes as it
    fixes them (flat seabed, rows 80 m apart, the vehicle heading along the rows). ``area`` is (north,
    east, bearing, length, width)."""
    north, east, bearing, length, width = area
    return scenario(
        origin={"lat": latlon[0], "lon": latlon[1]},
        seabed={"kind": "constant", "depth": depth},
        pipelines=[{"name": "pipe", **pipe}],
        survey_area={"north": north, "east": east, "bearing": bearing, "length": length, "width": width},
        current={"north": current[0], "east": current[1]},
        vehicle={"start": list(start), "start_heading": bearing,
                 "navigation": {"drift_fraction": drift, "random_walk": 0.01, "gps_sigma": 1.0}},
        mission={"survey_hstep": 80.0, "max_mission_time": 30000.0, **mission},
    )


def run(sc: Any, out: Path, seed: int = 1, max_time: float | None = None, perception: str = "oracle") -> dict[str, Any]:
    opts = RunOptions(seed=seed, out=out, perception=perception, images=False, progress=False, plots=False,
                      max_time=max_time)
    return MissionRun(sc, opts).run()


def phase_time(out: Path, phase: str) -> float | None:
    for line in (out / "tree_log.jsonl").open():
        entry = json.loads(line)
        if entry.get("vars", {}).get("phase") == phase:
            return float(entry["t"])
    return None


def phase_after(out: Path, t0: float) -> float | None:
    """When the phase first changed after ``t0``."""
    for line in (out / "tree_log.jsonl").open():
        entry = json.loads(line)
        if float(entry["t"]) > t0 and "phase" in entry.get("vars", {}):
            return float(entry["t"])
    return None


def first_true_detection(out: Path, sc: Any) -> float:
    """When the side-scan first saw the real pipe (a detection within 6 m of it)."""
    pipe = World(sc).pipelines[0]
    for row in csv.DictReader((out / "detections.csv").open()):
        if pipe.nearest(float(row["north"]), float(row["east"])).distance < 6.0:
            return float(row["time"])
    raise AssertionError("the pipe was never seen")


def inspection_offsets(out: Path, sc: Any) -> np.ndarray:
    """True distance of the vehicle from the pipe during the inspection, from the moment it first
    flew over the pipe, away from the pipe's ends."""
    t0 = phase_time(out, "inspect")
    assert t0 is not None
    t1 = phase_after(out, t0)  # the end, or the survey resumed for another pipe
    assert t1 is not None
    pipe = World(sc).pipelines[0]
    rows = [r for r in csv.DictReader((out / "trajectory.csv").open()) if t0 <= float(r["time"]) <= t1]
    n = np.array([float(r["true_north"]) for r in rows])
    e = np.array([float(r["true_east"]) for r in rows])
    dist, along = pipe.nearest_many(n, e)
    first = int(np.argmax(dist < 3.0))
    inside = (along > 10.0) & (along < pipe.length - 10.0)
    return dist[first:][inside[first:]]


def test_a_perpendicular_survey_crossing_confirms_on_the_first_crossing(tmp_path: Path) -> None:
    """Survey rows across the pipe at 90°: one pass confirms (the detections' pipe direction).

    Before: no sighting was ever confirmed (tracking never started; the ping-line oracle did
    not even see a perpendicular pipe)."""
    sc = scenario(
        pipelines=[{"points": [[100.0, 0.0], [400.0, 0.0]], "diameter": 0.5}],
        survey_area={"north": 350.0, "east": -250.0, "bearing": 90.0, "length": 500.0, "width": 300.0},
        vehicle={"start": [350.0, -250.0], "start_heading": 90.0,
                 "navigation": {"drift_fraction": 0.001, "random_walk": 0.01, "gps_sigma": 1.0}},
    )
    for seed in (1, 2, 3):
        out = tmp_path / f"s{seed}"
        run(sc, out, seed, max_time=420.0)
        seen, tracking = first_true_detection(out, sc), phase_time(out, "track")
        assert tracking is not None, f"seed {seed}: never tracked"
        assert tracking - seen <= 40.0, f"seed {seed}: seen at {seen:.0f} s, tracking from {tracking:.0f} s"


BEND = {"pipelines": [{"points": [[100.0, 0.0], [260.0, 0.0], [287.8, 157.6]], "diameter": 0.5}],
        "survey_area": {"north": 0.0, "east": -150.0, "bearing": 45.0, "length": 300.0, "width": 250.0},
        "mission": {"survey_hstep": 80.0, "max_mission_time": 5000.0}}


@pytest.mark.parametrize("turn", [80.0, -90.0])
def test_a_sharp_bend_is_tracked_past_the_bend(tmp_path: Path, turn: float) -> None:
    """A pipe turning 80° right or 90° left after 160 m: the local search finds the second leg.

    Before: the bend was taken for the first end and the second leg was never tracked
    (imaged 0.56 with the 80° bend, 0.50 with the 90° one, seed 1)."""
    a = math.radians(turn)
    bend = {**BEND, "pipelines": [{"points": [[100.0, 0.0], [260.0, 0.0],
                                             [260.0 + 160.0 * math.cos(a), 160.0 * math.sin(a)]], "diameter": 0.5}]}
    sc = scenario(**bend, vehicle={"start": [0.0, -150.0], "start_heading": 45.0,
                                   "navigation": {"drift_fraction": 0.001, "random_walk": 0.01, "gps_sigma": 1.0}})
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.95, m["imaged_fraction"]


@pytest.mark.parametrize("probe", [110.0, 0.0])
def test_a_buried_stretch_longer_than_the_rings_is_crossed_by_the_probe(tmp_path: Path, probe: float) -> None:
    """A straight 500 m pipe buried for 150 m halfway (longer than the rings' reach, as a long
    burial, or partial burial the detector cannot see, makes it): the leg along the lost line
    finds where it re-emerges. Without it (``local_search_probe: 0``, the code before) the
    buried stretch is taken for the first end and the far part is never seen (imaged 0.51, seed 1; 1.00 with it)."""
    sc = scenario(pipelines=[{"points": [[100.0, 0.0], [600.0, 0.0]], "diameter": 0.5,
                              "buried": [{"start": 180.0, "end": 330.0, "burial": 1.0}]}],
                  survey_area={"north": 0.0, "east": -150.0, "bearing": 0.0, "length": 300.0, "width": 300.0},
                  mission={"survey_hstep": 80.0, "max_mission_time": 9000.0, "local_search_probe": probe},
                  vehicle={"start": [0.0, -150.0], "start_heading": 0.0,
                           "navigation": {"drift_fraction": 0.001, "random_walk": 0.01, "gps_sigma": 1.0}})
    m = run(sc, tmp_path, seed=1)
    assert m["ended_surfaced_station_keeping"]
    if probe:
        assert m["outcome"] == "completed"
        assert m["imaged_fraction"] >= 0.95, m["imaged_fraction"]
    else:  # the shortfall the probe removes: this test fails if the probe does nothing
        assert m["imaged_fraction"] < 0.8, m["imaged_fraction"]


def test_drift_with_popups_keeps_the_inspection_over_the_pipe(tmp_path: Path) -> None:
    """A 0.5 % INS on a 670 m pipe: a GPS pop-up before the inspection, the stored positions
    corrected back along the track, the pass corrected by the camera.

    Before (no pop-up, one Goto per stored waypoint): imaged 0.21, the pass a median 2.7 m
    beside the pipe, track RMS 5.3 m (seed 1)."""
    sc = scenario(
        pipelines=[{"points": [[150.0, -100.0], [450.0, 0.0], [750.0, 150.0]], "diameter": 0.5}],
        survey_area={"north": 0.0, "east": -250.0, "bearing": 0.0, "length": 900.0, "width": 500.0},
        vehicle={"start": [0.0, -250.0], "navigation": {"drift_fraction": 0.005, "random_walk": 0.01, "gps_sigma": 1.0}},
        mission={"survey_hstep": 80.0, "max_mission_time": 9000.0},
    )
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.95, m["imaged_fraction"]
    assert float(np.median(inspection_offsets(tmp_path, sc))) < 1.0
    popups = [line for line in (tmp_path / "trajectory.csv").open() if ",popup," in line]
    assert popups, "no GPS pop-up was flown"
    assert m["track_rms_m"] is not None and m["track_rms_m"] <= 1.5, m["track_rms_m"]


@pytest.mark.slow  # a whole mission at 3 % drift (beyond the 0.1-1 % asked for): 7-10 s
def test_at_three_percent_drift_the_tracking_ends_and_the_vehicle_surfaces(tmp_path: Path) -> None:
    """The suite's 70° bend with an INS drifting 3 % of the distance (no DVL). Each search at the
    pipe's end lasted long enough for the frame to drift past the end's stored position, so the
    end seen again counted as new pipe: tracking went on past the same end for 8 h, never
    surfacing, and the navigation error reached 1.2 km.

    Before: ``time limit`` at 28,800 s in the tracking phase, not surfaced (seed 1). Now the third
    return in the pass is flown to its end (``tracker.MAX_RETURNS``), the tracking reverses and
    ends, the pipe is inspected (imaged 0.98, mission 11,196 s) and the vehicle ends surfaced in
    station keeping."""
    sc = suite_site("bend_70_left", drift=0.03)
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] != "time limit", m["outcome_reason"]
    assert m["ended_surfaced_station_keeping"]
    assert m["mission_time_s"] is not None and m["mission_time_s"] < 15000.0, m["mission_time_s"]
    assert m["imaged_fraction"] > 0.9, m["imaged_fraction"]


def test_at_two_percent_drift_the_side_scan_finds_the_leg_past_a_turnabout(tmp_path: Path) -> None:
    """The suite's m_bend80r (an 80° bend) with a 2 % INS. The pass turns about at the bend and
    comes back for the first leg 900 m after the GPS fix: the navigation had drifted 18 m across it,
    so every side-scan return of its pipe lay outside the 15 m gate and the leg was flown blind.
    The gate now widens by the drift possible since the last fix.

    Before: imaged 0.484, ``partial``, the first leg never seen (seed 1). Now 0.876."""
    sc = suite_site("m_bend80r", drift=0.02)
    m = run(sc, tmp_path, seed=1)
    assert m["imaged_fraction"] >= 0.8, m["imaged_fraction"]
    assert m["ended_surfaced_station_keeping"]


def test_a_cross_current_leaves_no_steady_offset_on_the_inspection(tmp_path: Path) -> None:
    """0.6 m/s straight across the pipe: the inspection flies over it.

    Before: median true offset 1.44 m during the inspection (one Goto per waypoint, each leg
    drawn from wherever the current had pushed the vehicle)."""
    sc = scenario(
        pipelines=[{"points": [[150.0, 0.0], [450.0, 0.0]], "diameter": 0.5}],
        survey_area={"north": 0.0, "east": -250.0, "bearing": 60.0, "length": 500.0, "width": 350.0},
        current={"north": 0.0, "east": 0.6},
        vehicle={"start": [0.0, -250.0], "start_heading": 60.0,
                 "navigation": {"drift_fraction": 0.001, "random_walk": 0.01, "gps_sigma": 1.0}},
        mission={"survey_hstep": 80.0, "max_mission_time": 9000.0},
    )
    m = run(sc, tmp_path, seed=1)
    offsets = inspection_offsets(tmp_path, sc)
    assert float(np.median(offsets)) < 0.5, float(np.median(offsets))
    assert m["imaged_fraction"] >= 0.95, m["imaged_fraction"]


@pytest.mark.slow  # a whole mission of 1-2 h simulated: 10-20 s
def test_at_one_percent_drift_the_side_scan_finds_the_pipe_before_the_camera_does(tmp_path: Path) -> None:
    """drift_10, seed 5: the inspection route starts metres off the pipe and only the side-scan
    can pull it over. A leash of the side-scan to the planned route, before the camera had seen
    the pipe once, kept it off for the whole pass (imaged 0.00)."""
    from pipeinspect import resources
    from pipeinspect.config.loader import load_scenario

    path = resources.data_path("scenarios") / "suite" / "drift_10.yaml"
    sc = load_scenario(path, mission=True)
    opts = RunOptions(seed=5, out=tmp_path, perception="oracle", images=False, progress=False, plots=False)
    m = MissionRun(sc, opts, path.parent).run()
    assert m["imaged_fraction"] >= 0.98, m["imaged_fraction"]


@pytest.mark.slow  # a whole mission of 1-2 h simulated: 10-20 s
def test_a_pass_that_began_beside_the_pipe_starts_again_on_the_corrected_line(tmp_path: Path) -> None:
    """drift_10, seed 1: after an hour at 1 % drift the route's first metres lie 4 m beside the
    pipe, outside the camera's ±2.8 m. The side-scan corrects the route at the pipe's first
    end, and the vehicle took 19 m more to close onto it: the pipe's first 19 m were never
    imaged (0.966). Now the pass is flown again from its first point on the corrected line."""
    from pipeinspect import resources
    from pipeinspect.config.loader import load_scenario

    path = resources.data_path("scenarios") / "suite" / "drift_10.yaml"
    sc = load_scenario(path, mission=True)
    opts = RunOptions(seed=1, out=tmp_path, perception="oracle", images=False, progress=False, plots=False)
    m = MissionRun(sc, opts, path.parent).run()
    # Once at the first end; a second time where the corrections early in a leg add up (0.9934 → 0.9995).
    assert len(m["inspection_passes"]) == 1 and 1 <= m["inspection_passes"][0]["restarts"] <= 2
    assert m["imaged_fraction"] >= 0.99, m["imaged_fraction"]
    assert m["outcome"] == "completed"


@pytest.mark.slow  # a whole mission of 1-2 h simulated: 10-20 s
def test_past_a_bend_the_inspection_finds_the_next_leg_with_the_side_scan(tmp_path: Path) -> None:
    """An 85-degree bend at 0.5 % drift (a random site, not one of the suite's): the leg after the
    bend was stored with another navigation error than the one before, 2.5-3 m off the route.
    The side-scan's returns from the other leg (measured against that leg of the route) and from
    near nadir said "on the line", and the camera's sighting at the bend leashed the side-scan
    to the old leg's line: the leg's first 49 m went unimaged (0.91). Now those returns are not
    measured, the leash is off past the bend, and the leg's first metres are flown again."""
    sc = random_site((-9.47976175310658, 165.20577418477518), 54.9,
                     {"points": [[0.0, 0.0], [-12.7, 242.2], [290.4, 283.6]], "diameter": 0.62},
                     (-103.2, -134.8, 7.6, 565.2, 483.0), (0.024, 0.203), (-162.6, -142.6), 0.005)
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.98, m["imaged_fraction"]
    assert sum(p["restarts"] for p in m["inspection_passes"]) >= 1


def test_a_sharp_bend_is_flown_past_and_come_back_to() -> None:
    from pipeinspect.mission.behaviours.actions import _until_turnabout

    leg1 = [(0.0, 10.0 * i) for i in range(31)]  # 300 m east
    leg2 = [(10.0 * i, 300.0 + 3.0 * i) for i in range(1, 21)]  # then about north: a 73-degree turn
    head, rest = _until_turnabout(leg1 + leg2, 0.0, math.radians(45.0), 12.0)
    assert head[:-1] == leg1 and head[-1] == pytest.approx((0.0, 312.0))  # on past the bend
    assert rest == leg1[-1:] + leg2  # the next leg from the bend
    gentle = leg1 + [(3.0 * i, 300.0 + 10.0 * i) for i in range(1, 21)]  # a 17-degree turn is turned on the route
    assert _until_turnabout(gentle, 0.0, math.radians(45.0), 12.0) == (gentle, [])


def test_where_the_camera_lost_the_pipe_in_a_sharp_bend_places_the_bend_along_the_leg() -> None:
    """Past a 100-degree bend the camera sees the pipe about CORNER_LAG on; past a 45-degree one,
    CORNER_LAG_ACROSS × cot(45°) longer. What the camera saw beyond that is the bend's slip along
    the leg into it (the frame's error along that leg, which the camera never measures there)."""
    from pipeinspect.mission.behaviours.actions import InspectSegments, _slip_past_bend, _until_turnabout

    lag, across = InspectSegments.CORNER_LAG, InspectSegments.CORNER_LAG_ACROSS
    leg1 = [(0.0, 10.0 * i) for i in range(31)]  # 300 m east
    back = [(10.0 * i * math.cos(math.radians(10.0)), 300.0 - 10.0 * i * math.sin(math.radians(10.0)))
            for i in range(1, 21)]  # then north and a little back west: a 100-degree turn
    head, rest = _until_turnabout(leg1 + back, 0.0, InspectSegments.TURNABOUT_TURN, InspectSegments.OVERSHOOT)
    slip, direction = _slip_past_bend(head[:-1], rest, 5.0 + lag, lag, across) or (math.nan, (0.0, 0.0))
    assert slip == pytest.approx(5.0) and direction == pytest.approx((0.0, 1.0))
    slip, _ = _slip_past_bend(head[:-1], rest, lag - 4.0, lag, across) or (math.nan, (0.0, 0.0))
    assert slip == pytest.approx(-4.0)  # lost short of the route's bend: the pipe's bend lies before it
    gentle = leg1 + [(10.0 * i, 300.0 + 10.0 * i) for i in range(1, 21)]  # 45 degrees
    head, rest = _until_turnabout(gentle, 0.0, math.radians(40.0), InspectSegments.OVERSHOOT)
    slip, _ = _slip_past_bend(head[:-1], rest, lag + across, lag, across) or (math.nan, (0.0, 0.0))
    assert slip == pytest.approx(0.0, abs=1e-6)
    assert _slip_past_bend(head[-2:-1], rest, 3.0, lag, across) is None  # no leg before the bend


@pytest.mark.slow  # detector in the loop over a whole mission: about a minute of CPU
def test_with_the_detector_the_leg_past_a_turnabout_starts_where_the_camera_placed_the_bend(tmp_path: Path) -> None:
    """Random hard site 1003 (a 100-degree bend in 16 m of water, 0.6 % drift), detector in the loop:
    the camera followed the pipe 5.5 m past the route's bend (the frame had slipped 4.8 m along the
    leg, an error the camera cannot see along it). Past the turnabout that slip lay across the next
    leg: its first 55 m went unimaged (0.904). The next leg now starts from the shift moved along
    the last leg by that slip."""
    sc = random_site((57.2231477870648, -139.73891713873266), 15.6,
                     {"points": [[0.0, 0.0], [-220.3, -139.3], [-346.0, 163.5]], "diameter": 0.71,
                      "buried": [{"start": 187.8, "end": 203.4, "burial": 1.0}]},
                     (-282.9, -297.1, 23.4, 497.5, 567.9), (0.03, 0.113), (-338.0, -320.9), 0.006, pipelines="first")
    m = run(sc, tmp_path, seed=1, perception="detector")
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.98, m["imaged_fraction"]
    assert sum(p["turnabouts"] for p in m["inspection_passes"]) == 1


@pytest.mark.slow  # a whole mission, 3 h simulated: ~15 s
def test_where_the_sand_covers_a_sharp_bend_the_camera_losing_the_pipe_moves_nothing(tmp_path: Path) -> None:
    """Random hard site 518 (a 55-degree bend under 36 m of sand from 5 m before it): the camera lost
    the pipe where the sand began, not at the bend. Read as the bend's place, it moved the next
    legs 4 m the wrong way (0.987 → 0.914 imaged). No stored position shows the pipe in the next
    leg's first metres, so the shift is left as it was."""
    sc = random_site((-38.509399024425974, 14.149379222877627), 28.9,
                     {"points": [[0.0, 0.0], [187.1, 11.3], [383.6, -254.2], [366.1, -462.4]], "diameter": 0.53,
                      "buried": [{"start": 182.3, "end": 218.3, "burial": 1.0}]},
                     (667.4, -64.0, 156.8, 758.6, 604.9), (0.154, -0.047), (722.5, -87.7), 0.006)
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.98, m["imaged_fraction"]


def test_a_sharp_bends_corner_is_put_where_the_stored_legs_meet() -> None:
    """Random hard sites 500, 516 and 517 with the detector in the loop: the route rounded each sharp
    bend off (its clusters near the corner held positions of both legs), 4-6 m inside it. The leg
    was flown on past that rounded corner, the next leg begun from it, and 13-58 m on either side
    went unimaged (0.920, 0.973, 0.976; 0.985, 1.000, 0.986 since). Now both legs run straight to
    where the lines of their stored positions meet."""
    from pipeinspect.mission.behaviours.actions import _until_turnabout

    rng = np.random.default_rng(3)
    turn = math.radians(110.0)
    leg2_dir = (math.sin(turn), math.cos(turn))  # east, then 110 degrees to the left
    true_leg1 = [(0.0, float(e)) for e in np.arange(0.0, 300.0, 1.0)]
    true_leg2 = [(s * leg2_dir[0], 300.0 + s * leg2_dir[1]) for s in np.arange(1.0, 200.0, 1.0)]
    positions = [(n + rng.normal(0, 0.5), e + rng.normal(0, 0.5)) for n, e in true_leg1 + true_leg2]
    cut = 6.0  # the route's corner lies 6 m back along the first leg, 3 m inside it
    route = [(0.0, 10.0 * i) for i in range(29)] + [(3.0, 300.0 - cut)]
    route += [(s * leg2_dir[0], 300.0 + s * leg2_dir[1]) for s in np.arange(15.0, 200.0, 10.0)]
    head, rest = _until_turnabout(route, 0.0, math.radians(45.0), 20.0, positions=positions)
    corner = head[-2]
    assert math.dist(corner, (0.0, 300.0)) < 1.0, corner
    assert head[-1][0] == pytest.approx(0.0, abs=1.0) and head[-1][1] == pytest.approx(320.0, abs=1.0)  # on along leg 1
    assert rest[0] == corner
    heading = math.atan2(rest[1][1] - rest[0][1], rest[1][0] - rest[0][0])
    assert abs(heading - math.atan2(leg2_dir[1], leg2_dir[0])) < math.radians(3.0)  # the lead-in along leg 2
    # Without stored positions the rounded corner stands.
    head, rest = _until_turnabout(route, 0.0, math.radians(45.0), 20.0, positions=None)
    assert head[-2] == (3.0, 294.0) and rest[0] == (3.0, 294.0)
    # With too few near a leg to fit its line (the detector stores them in clusters 15-30 m apart:
    # random hard site 102, where the rounded 93-degree bend was flown as two turnabouts 15 m apart),
    # the route's own chords past the rounding place it.
    clusters = [p for p in positions if min(abs(p[1] - e) for e in (230.0, 262.0)) < 1.0 and p[1] < 299.0]
    for stored in (clusters, [(500.0, 500.0)] * 10):
        head, rest = _until_turnabout(route, 0.0, math.radians(45.0), 20.0, positions=stored)
        assert math.dist(head[-2], (0.0, 300.0)) < 1.0 and rest[0] == head[-2], head[-2]


def test_a_leg_whose_pipe_the_camera_first_saw_far_into_it_counts_as_flown_beside_it() -> None:
    """Random hard site 500 with the detector in the loop: past a turnabout the camera first saw the
    next leg's pipe 48 m into it (a sweep found it) and the correction it made, 4.9 m, restarted
    nothing, since it came after the RESTART_WITHIN metres; the 48 m went unimaged (0.920; 0.968
    with this rule alone). A first sighting that late, on ground where the pipe shows, now lets the
    leg be flown again."""
    from pipeinspect.mission.behaviours.actions import InspectSegments, _seen_late

    c = InspectSegments
    args = (c.SUPPORT_STEP, c.RESTART_FIRST_SEEN, c.RESTART_BLIND)
    shows = [True] * 60  # 300 m of route where stored positions show the pipe
    assert _seen_late((80.0, 128.0), 80.0, 137.0, shows, *args)  # seen first 48 m in, corrected 9 m later
    assert not _seen_late((80.0, 128.0), 80.0, 160.0, shows, *args)  # corrected long after that first sighting
    assert not _seen_late((80.0, 128.0), 200.0, 137.0, shows, *args)  # the sighting was on another leg
    assert not _seen_late(None, 80.0, 137.0, shows, *args)  # the camera has not seen this leg
    buried = [i * 5.0 < 80.0 or i * 5.0 >= 125.0 for i in range(60)]  # the pipe is under sand from 80 to 125 m
    assert not _seen_late((80.0, 128.0), 80.0, 137.0, buried, *args)
    assert _seen_late((80.0, 128.0), 80.0, 137.0, None, *args)  # no stored positions: every metre counts


@pytest.mark.slow  # a whole mission, 70 min simulated: ~10 s
def test_both_sides_of_a_sharp_bend_are_imaged(tmp_path: Path) -> None:
    """Random hard site 112 (an 84-degree bend at 0.6 % drift): turned on the route, the bend was
    cut, 3-4 m inside the corner, and the pipe's 16 m around it were never imaged (0.951)."""
    sc = random_site((2.1701564374329436, 116.48311153636308), 51.8,
                     {"points": [[0.0, 0.0], [148.7, -177.8], [62.2, -268.2]], "diameter": 0.7,
                      "buried": [{"start": 182.4, "end": 199.6, "burial": 1.0}]},
                     (327.0, -279.0, 114.6, 509.8, 356.2), (0.282, -0.095), (351.9, -333.6), 0.006, pipelines="first")
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.98, m["imaged_fraction"]
    assert sum(p["turnabouts"] for p in m["inspection_passes"]) == 1


@pytest.mark.slow  # a whole mission, 2 h simulated: ~10 s
def test_a_leg_flown_again_on_the_side_scans_correction_is_flown_again_on_the_cameras(
        tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Random hard site 511 (a 94-degree bend at 0.6 % drift): past the turnabout the side-scan moved
    the next leg 2 m and it was flown again, but the pipe lay 3 m further; the camera found it 12 m
    into the leg after three small corrections, none large enough alone, and the leg was not flown
    again a second time: 9 m unimaged (0.978; 0.999 since). The turnabout's corner is left where the
    route rounded it, as when the stored positions cannot place it, and the next legs are not moved
    along the leg to where the camera lost the pipe in the bend: with either, this leg needs one
    restart only."""
    from pipeinspect.mission.behaviours import actions

    monkeypatch.setattr(actions, "CORNER_REACH", 0.0)
    monkeypatch.setattr(actions.InspectSegments, "CORNER_SLIP_MIN", math.inf)
    sc = random_site((-36.48701907353636, 153.75715996867632), 59.9,
                     {"points": [[0.0, 0.0], [70.3, -200.4], [191.3, -149.3]], "diameter": 0.46},
                     (175.5, -405.3, 58.6, 374.3, 481.1), (-0.096, 0.059), (144.3, -456.5), 0.006)
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.99, m["imaged_fraction"]
    assert sum(p["restarts"] for p in m["inspection_passes"]) >= 2


@pytest.mark.slow  # a whole mission, 2.5 h simulated: ~10 s
def test_the_camera_does_not_sweep_off_the_line_where_a_buried_pipe_comes_out(tmp_path: Path) -> None:
    """Random hard site 517 (a 29 m buried stretch between two sharp bends): one stray survey return
    on the buried stretch made it look like exposed pipe the camera had lost, so the camera swept
    across the route from the middle of it and was 3-5 m off the line just where the pipe came out:
    17 m unimaged (0.975; 0.998 since)."""
    sc = random_site((-8.067321676592655, 96.18430850243374), 42.9,
                     {"points": [[0.0, 0.0], [114.5, 165.9], [209.6, 66.7], [-65.2, -61.5]], "diameter": 0.54,
                      "buried": [{"start": 130.2, "end": 159.5, "burial": 1.0}]},
                     (-170.0, -195.1, 6.9, 528.2, 444.2), (0.13, 0.058), (-229.5, -202.3), 0.003)
    m = run(sc, tmp_path, seed=1)
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.99, m["imaged_fraction"]


def test_a_lone_position_on_a_buried_stretch_is_no_sign_the_pipe_shows_there() -> None:
    from pipeinspect.mission.behaviours.actions import _support

    route = [(0.0, 10.0 * i) for i in range(11)]  # 100 m east
    stray = [(0.5, 50.0)]  # one return in the middle of a buried stretch
    pipe = [(0.0, float(e)) for e in range(0, 30, 2)] + [(0.0, float(e)) for e in range(72, 101, 2)]
    support = _support(route, pipe + stray, 5.0, 8.0)
    assert support is not None and not any(support[8:13])  # 40-60 m: nothing but the stray
    assert all(support[:6]) and all(support[15:])
    assert all(_support(route, pipe + stray + [(-0.5, 52.0)], 5.0, 8.0)[9:12])  # two returns: the pipe shows


def test_a_route_bend_is_found_once_at_its_vertex() -> None:
    from pipeinspect.mission.behaviours.actions import _bends

    leg1 = [(0.0, 10.0 * i) for i in range(31)]  # 300 m east
    leg2 = [(10.0 * i, 300.0 + 3.0 * i) for i in range(1, 21)]  # then about north: a 73-degree turn
    wobble = [(n + (0.4 if i % 2 else -0.4), e) for i, (n, e) in enumerate(leg1)]  # stored positions wobble
    assert _bends(wobble + leg2, 0.0, math.radians(30.0)) == [pytest.approx(300.0, abs=1.0)]
    assert _bends(wobble, 0.0, math.radians(30.0)) == []
    assert _bends(wobble + leg2, 310.0, math.radians(30.0)) == []  # only past ``after``


def test_a_bend_the_stored_positions_round_off_is_still_a_bend() -> None:
    """Random hard site 509: a 35-degree bend whose route turned 28 degrees at its vertex and the rest
    at the next one, 12 m on: no bend, so the leg after it was neither restarted nor freed from the
    camera's leash, and 48 m beside it went unimaged (0.948; 1.000 since)."""
    from pipeinspect.mission.behaviours.actions import _bends

    leg1 = [(0.0, 10.0 * i) for i in range(31)]  # 300 m east
    turn = math.radians(35.0)
    mid = (6.0 * math.sin(turn / 2), 300.0 + 6.0 * math.cos(turn / 2))  # half the turn at each of two vertices 6 m apart
    leg2 = [(mid[0] + 10.0 * i * math.sin(turn), mid[1] + 10.0 * i * math.cos(turn)) for i in range(1, 21)]
    route = leg1 + [mid] + leg2
    assert _bends(route, 0.0, math.radians(30.0), rounded=0.0) == []  # each vertex alone turns less than 30
    found = _bends(route, 0.0, math.radians(30.0))
    assert len(found) == 1 and found[0] == pytest.approx(300.0, abs=7.0)
    gentle = leg1 + [(10.0 * i * math.sin(math.radians(20.0)), 300.0 + 10.0 * i * math.cos(math.radians(20.0)))
                     for i in range(1, 21)]
    assert _bends(gentle, 0.0, math.radians(30.0)) == []  # a 20-degree turn is none, however it is measured


@pytest.mark.slow  # detector in the loop over a whole mission: about a minute of CPU
def test_the_camera_sweeps_across_the_route_where_the_detector_gives_no_line(tmp_path: Path) -> None:
    """A random three-leg site at 0.8 % drift, detector in the loop: the route's first leg lay
    4.3-4.7 m beside the pipe, outside the camera's view, and the detector saw nothing that
    close to the track (near nadir): 158 m of pipe went unimaged (0.75). The pass now sweeps the
    camera across the route where it lost sight of the pipe on a stretch the side-scan had
    stored positions for, and finds it."""
    # pipelines first: the sweep is in the one inspection; with the default (all) the detector would
    # survey the rest of the box after it, three times the CPU (175 s against 55 s)
    sc = random_site((-1.0143741921220197, -59.60574010260869), 52.1,
                     {"points": [[0.0, 0.0], [126.3, 134.7], [430.5, 158.6], [693.1, 282.0]], "diameter": 0.98},
                     (272.7, -392.1, 49.4, 905.4, 582.3), (0.062, 0.016), (233.6, -437.7), 0.008, pipelines="first")
    m = run(sc, tmp_path, seed=1, perception="detector")
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.95, m["imaged_fraction"]
    assert sum(p["weaves"] for p in m["inspection_passes"]) >= 1


@pytest.mark.slow  # detector in the loop over a whole mission: about a minute of CPU
def test_with_the_detector_the_last_metres_before_a_sharp_bend_are_imaged(tmp_path: Path) -> None:
    """Random hard site 516 (a 69-degree bend), detector in the loop: the route rounded the bend's
    corner off, 4 m inside it; the leg was flown on past that corner and its last 13 m before the
    bend went unimaged (0.973). The corner is now put where the two legs' stored lines meet."""
    sc = random_site((-35.14630656624995, 41.92750882848742), 25.9,
                     {"points": [[0.0, 0.0], [-181.3, -7.2], [-312.6, 297.4]], "diameter": 0.71},
                     (22.7, -234.9, 65.0, 460.3, 649.1), (0.019, -0.309), (-2.7, -289.3), 0.003, pipelines="first")
    m = run(sc, tmp_path, seed=1, perception="detector")
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.99, m["imaged_fraction"]
    assert sum(p["turnabouts"] for p in m["inspection_passes"]) >= 1


@pytest.mark.slow  # detector in the loop over a whole mission: about a minute of CPU
def test_with_the_detector_a_pass_that_lost_the_camera_follows_the_side_scans_line(tmp_path: Path) -> None:
    """Random hard site 108 (1 % drift), detector in the loop: past a turnabout, the pass's last leg
    lay 7-9 m beside the pipe after a 2,000 s pass. The side-scan saw the pipe there all along, but
    its returns lay beyond the gates (6 m from the expected offset, 3 m from the camera's last
    line) and the sweeps (±4 m) never reached it: the whole 300 m leg went unimaged (0.608). Once
    the camera has been blind 60 m where the pipe shows, the side-scan's agreeing returns move the
    route onto the pipe."""
    sc = random_site((-2.486140971914054, -137.89198609654025), 22.9,
                     {"points": [[0.0, 0.0], [-133.1, -274.2], [-476.9, -323.7], [-549.2, -395.6]], "diameter": 0.72},
                     (191.8, -382.1, 100.4, 530.4, 851.4), (0.175, -0.184), (202.6, -441.1), 0.01, pipelines="first")
    m = run(sc, tmp_path, seed=1, perception="detector")
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.9, m["imaged_fraction"]


@pytest.mark.slow  # detector in the loop over a whole mission: about a minute of CPU
def test_with_the_detector_a_rounded_sharp_bend_is_one_turnabout_and_its_next_leg_is_flown_again(tmp_path: Path) -> None:
    """Random hard site 102 (a 93-degree bend), detector in the loop: the detector's positions near
    the bend were too few to fit the legs' lines, the route rounded the bend over two points 15 m
    apart, and it was flown as two turnabouts. The second's leg lay 5 m beside the pipe and was
    never flown again, its start lying within 50 m of the first's restarted leg: 34 m went
    unimaged (0.941). Now the route's own legs place the corner (one turnabout), and a restart is
    refused only for the same leg."""
    sc = random_site((57.286642444046805, 155.1864895345791), 20.1,
                     {"points": [[0.0, 0.0], [280.4, 186.6], [330.0, 344.8], [656.3, 223.5]], "diameter": 0.55,
                      "buried": [{"start": 272.2, "end": 298.0, "burial": 1.0}]},
                     (693.1, -247.3, 79.8, 638.0, 846.1), (0.184, -0.113), (682.5, -306.3), 0.003, pipelines="first")
    m = run(sc, tmp_path, seed=1, perception="detector")
    assert m["outcome"] == "completed"
    assert m["imaged_fraction"] >= 0.98, m["imaged_fraction"]
    assert sum(p["turnabouts"] for p in m["inspection_passes"]) == 1


def test_a_line_of_side_scan_returns_is_told_from_scattered_clutter() -> None:
    from pipeinspect.mission.behaviours.actions import _agreed_offset

    line = [(100.0 + 5.0 * i, -7.0 + (0.3 if i % 2 else -0.3)) for i in range(8)]  # 7 m off, over 35 m
    assert _agreed_offset(line, 100.0, 1.5, 4) == pytest.approx(-7.0, abs=0.3)
    assert _agreed_offset(line, 125.0, 1.5, 4) is None  # only 3 returns since arc 125
    clutter = [(100.0 + 5.0 * i, c) for i, c in enumerate([-9.0, 4.0, -2.0, 11.0, -13.0, 6.5, 0.5, -5.0])]
    assert _agreed_offset(clutter, 100.0, 1.5, 4) is None


def default_with_sonar_out(start: float, end: float) -> Any:
    """The default scenario with the side-scan out (a dropout) from ``start`` to ``end`` s."""
    import yaml

    from pipeinspect import resources

    data = yaml.safe_load(resources.scenario("default").read_text())
    data["faults"] = [{"kind": "sonar_dropout", "time": start, "end": end}]
    return scenario_from_dict(data)


def test_the_inspection_follows_the_pipe_past_the_end_the_tracking_stored(tmp_path: Path) -> None:
    """The side-scan is out (a dropout) while the tracking reaches the last 80 m of the default
    pipe, both ways: the stored positions, and so the route, end 80 m short. The camera still
    sees the pipe at the route's end, so the pass follows it on, 20 m at a time, to its real end
    (imaged 0.86, outcome partial, before)."""
    m = run(default_with_sonar_out(680.0, 1700.0), tmp_path)
    (p,) = m["inspection_passes"]
    assert p["extends"] >= 3
    assert m["outcome"] == "completed" and m["imaged_fraction"] >= 0.98


def test_the_inspection_follows_the_pipe_hundreds_of_metres_past_the_stored_end(tmp_path: Path) -> None:
    """The same with the side-scan out from earlier on: the route ends some 250 m short of the
    pipe's end. Following it on at most 6 times (120 m), the pass stopped short (imaged 0.78,
    outcome partial, before); with the detector, a track that stopped at a buried stretch near a
    bend ended 150 m short the same way (random hard site 107: 0.965)."""
    m = run(default_with_sonar_out(560.0, 1700.0), tmp_path)
    (p,) = m["inspection_passes"]
    assert p["extends"] > 6
    assert m["outcome"] == "completed" and m["imaged_fraction"] >= 0.98
