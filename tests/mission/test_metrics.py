"""Mission metrics: true vs estimated frame, per pipe, offsets, outcomes; and the grid seabed."""

from __future__ import annotations

import csv
import json
import math
from pathlib import Path

import numpy as np
import pytest

from pipeinspect.config import load_scenario
from pipeinspect.config.loader import ConfigError
from pipeinspect.mission.context import InspectionPass
from pipeinspect.mission.metrics import (
    ImagedPipe,
    PathSample,
    StoredPoint,
    detected_length,
    inspection_passes,
    judge_outcome,
    nav_error,
    per_pipe,
    pipes_targeted,
    tracking_offset,
)
from pipeinspect.mission.run import MissionRun, RunOptions
from pipeinspect.report.timeline import Segment, durations, extend, phase_label
from pipeinspect.world.bathymetry import Bathymetry
from pipeinspect.world.world import World
from tests.conftest import make_scenario

ROOT = Path(__file__).resolve().parents[2]
PIPE = {"name": "p", "points": [[0.0, 0.0], [200.0, 0.0]], "buried": [{"start": 100.0, "end": 120.0}]}


def straight_world() -> World:
    return World(make_scenario(pipelines=[PIPE]))


def test_detected_length_is_measured_where_the_detections_really_were() -> None:
    world = straight_world()
    along = np.arange(0.0, 200.0, 2.0)
    # Navigation drifted 20 m east: stored positions sit 20 m off, their true positions on the pipe.
    stored = [StoredPoint(float(a), float(a), 20.0, float(a), 0.3) for a in along]
    est = np.array([(p.north, p.east) for p in stored])
    true = np.array([(p.true_north, p.true_east) for p in stored])
    assert detected_length(world, est) == 0.0  # the old, estimated-frame measure: nothing "detected"
    assert detected_length(world, true) == pytest.approx(180.0, abs=1.0)  # 200 m less the 20 m buried
    (pipe,) = per_pipe(world, stored, ImagedPipe())
    assert pipe["exposed_m"] == pytest.approx(180.0) and pipe["detected_fraction"] == pytest.approx(1.0, abs=0.01)
    assert pipe["track_rms_m"] == pytest.approx(20.0, abs=0.01)  # what a client gets: 20 m off
    assert pipe["found_time_s"] == 0.0 and pipe["stored_positions"] == len(stored)
    assert pipe["imaged_m"] == 0.0 and pipe["imaged_fraction"] == 0.0


def test_per_pipe_imaged_counts_only_exposed_bins_of_that_pipe() -> None:
    world = World(make_scenario(pipelines=[PIPE, {"name": "q", "points": [[0.0, 50.0], [100.0, 50.0]]}]))
    imaged = ImagedPipe()
    imaged.add("p", np.arange(90.0, 130.0, 0.25))  # 40 m of which 20 m are buried
    imaged.add("q", np.arange(0.0, 100.0, 0.25))
    p, q = per_pipe(world, [], imaged)
    assert p["imaged_m"] == pytest.approx(20.0) and q["imaged_fraction"] == pytest.approx(1.0)
    assert p["found_time_s"] is None and p["track_rms_m"] is None


def test_tracking_offset_is_the_true_distance_minus_the_standoff_beside_the_pipe() -> None:
    world = straight_world()
    path = [PathSample(float(t), float(t), 19.0, float(t) + 5.0, 25.0, "follow_reference", "track")
            for t in range(10, 190)]
    path += [PathSample(250.0, 250.0, 0.0, 250.0, 0.0, "follow_reference", "track")]  # past the end: left out
    path += [PathSample(300.0, 50.0, 80.0, 50.0, 80.0, "rows", "track")]  # local search: not tracking
    rms, mean = tracking_offset(world, path, standoff=18.0)
    assert rms == pytest.approx(1.0) and mean == pytest.approx(1.0)
    nav_rms, nav_max = nav_error(path[:-2])
    assert nav_rms == pytest.approx(math.hypot(5.0, 6.0)) and nav_max == pytest.approx(math.hypot(5.0, 6.0))


def _pipes(*fractions: float | None) -> list[dict]:
    return [{"name": f"p{i}", "exposed_m": 100.0, "imaged_fraction": f or 0.0, "found_time_s": None if f is None else 1.0}
            for i, f in enumerate(fractions)]


def test_outcomes_say_what_happened() -> None:
    assert judge_outcome("end", None, _pipes(None), ["p0"]).outcome == "no_pipeline_found"
    done = judge_outcome("end", None, _pipes(0.99, 0.95), ["p0", "p1"])
    assert (done.outcome, done.reason) == ("completed", None)
    part = judge_outcome("end", None, _pipes(0.99, 0.5, None), ["p0", "p1", "p2"])
    assert part.outcome == "partial" and "p1 imaged 0.50" in part.reason and "p2 never found" in part.reason
    assert judge_outcome("end", None, _pipes(0.99, None), ["p0"]).outcome == "completed"  # p1 not a target
    told = judge_outcome("end", None, _pipes(0.99, None), ["p0", "p1"], mission_reason="battery budget")
    assert told.outcome == "partial" and told.reason.startswith("battery budget")
    fs = judge_outcome("failsafe", "battery_low", _pipes(0.2), ["p0"])
    assert (fs.outcome, fs.reason) == ("failsafe", "fail-safe: battery_low")
    tl = judge_outcome("time limit", None, _pipes(0.99), ["p0"], detail="limit of 600 s")
    assert (tl.outcome, tl.reason) == ("time limit", "limit of 600 s")


def test_target_pipes_follow_the_mission_policy() -> None:
    found = {"a": 300.0, "b": None, "c": 100.0}
    assert pipes_targeted("all", found, ["a", "b", "c"]) == ["a", "b", "c"]
    assert pipes_targeted("first", found, ["a", "b", "c"]) == ["c"]
    assert pipes_targeted(2, found, ["a", "b", "c"]) == ["c", "a"]
    assert pipes_targeted(3, found, ["a", "b", "c"]) == ["c", "a", "b"]


def test_run_records_true_detection_positions_under_navigation_drift(tmp_path: Path) -> None:
    """1 % drift, a noiseless oracle: the true-frame positions sit on the pipe, the stored ones do not."""
    scenario = load_scenario(ROOT / "scenarios" / "default.yaml", {
        "vehicle": {"navigation": {"drift_fraction": 0.01, "random_walk": 0.0}},
        "perception": {"miss_rate": 0.0, "false_alarm_rate": 0.0, "position_noise": 0.0}})
    m = MissionRun(scenario, RunOptions(seed=3, out=tmp_path, perception="oracle", images=False, progress=False,
                                        plots=False, max_time=1500.0)).run()
    world = World(scenario)
    rows = list(csv.DictReader((tmp_path / "detections.csv").open()))
    assert len(rows) > 50
    est = np.array([(float(r["north"]), float(r["east"])) for r in rows])
    true = np.array([(float(r["true_north"]), float(r["true_east"])) for r in rows])
    (pipe,) = world.pipelines
    d_true = pipe.nearest_many(true[:, 0], true[:, 1])[0]
    d_est = pipe.nearest_many(est[:, 0], est[:, 1])[0]
    assert np.median(d_true) < 0.5  # the georeferencing itself is exact: only the pipe radius
    assert np.median(d_est) > 3.0 * np.median(d_true) + 1.0  # the navigation error moved the stored ones
    assert m["nav_error_rms_m"] > 2.0 and m["nav_error_max_m"] >= m["nav_error_rms_m"]
    assert m["track_rms_true_frame_m"] < m["track_rms_m"]
    assert m["pipes"][0]["found_time_s"] is not None and m["pipe_length_detected_m"] > 100.0
    assert m["outcome"] == "time limit" and "1500" in m["outcome_reason"]
    assert json.loads((tmp_path / "metrics.json").read_text())["pipes"] == m["pipes"]


def test_a_survey_that_finds_nothing_is_not_completed(tmp_path: Path) -> None:
    scenario = make_scenario(pipelines=[{"name": "elsewhere", "points": [[2000.0, 0.0], [2100.0, 0.0]]}],
                             mission={"survey_hstep": 80.0, "max_mission_time": 3000.0})
    m = MissionRun(scenario, RunOptions(seed=1, out=tmp_path, perception="oracle", images=False, progress=False,
                                        plots=False)).run()
    assert m["outcome"] == "no_pipeline_found" and m["ended_surfaced_station_keeping"] is True
    assert m["pipes"][0]["found_time_s"] is None and m["target_imaged_fraction"] == 0.0


def _write_grid(path: Path) -> None:
    north = np.arange(-200.0, 600.0 + 1e-9, 20.0)
    east = np.arange(-200.0, 500.0 + 1e-9, 20.0)
    n, e = np.meshgrid(north, east, indexing="ij")
    np.savez(path, north=north, east=east, depth=25.0 + 0.02 * n + 3.0 * np.sin(e / 60.0))


def test_grid_bathymetry_scalar_and_array_queries(tmp_path: Path) -> None:
    _write_grid(tmp_path / "g.npz")
    scenario = make_scenario(seabed={"kind": "grid", "grid_file": "g.npz"})
    bathy = Bathymetry(scenario.seabed, tmp_path)
    assert bathy.depth_at(100.0, 30.0) == pytest.approx(25.0 + 2.0 + 3.0 * math.sin(0.5), abs=0.05)
    assert bathy.depth(np.zeros((3, 4)), np.ones(4)).shape == (3, 4)
    assert bathy.depth_at(5000.0, 30.0) == pytest.approx(bathy.depth_at(600.0, 30.0))  # clamped at the edge


def test_a_bad_grid_file_is_a_clear_error(tmp_path: Path) -> None:
    np.savez(tmp_path / "bad.npz", north=np.array([0.0, -10.0]), east=np.array([0.0, 10.0]), depth=np.ones((2, 2)))
    scenario = make_scenario(seabed={"kind": "grid", "grid_file": "bad.npz"})
    with pytest.raises(ConfigError, match="strictly increasing"):
        Bathymetry(scenario.seabed, tmp_path)


def test_a_grid_seabed_runs_a_mission(tmp_path: Path) -> None:
    _write_grid(tmp_path / "seabed.npz")
    scenario = make_scenario(seabed={"kind": "grid", "grid_file": "seabed.npz"},
                             pipelines=[{"name": "p", "points": [[50.0, 40.0], [180.0, 120.0]]}])
    m = MissionRun(scenario, RunOptions(seed=1, out=tmp_path / "run", perception="oracle", images=False,
                                        progress=False, plots=False, max_time=600.0), base_dir=tmp_path).run()
    assert m["error"] is None and m["sim_time_s"] == pytest.approx(600.0, abs=1.0)
    rows = list(csv.DictReader((tmp_path / "run" / "trajectory.csv").open()))
    # survey, tracking and the local search fly at 8 m altitude: the vehicle follows the grid seabed
    assert scenario.mission.survey_altitude == scenario.mission.tracking_altitude
    alt = [float(r["altitude"]) for r in rows if r["maneuver"] in ("rows", "follow_reference", "follow_path") and float(r["time"]) > 200.0]
    assert alt and abs(float(np.median(alt)) - scenario.mission.survey_altitude) < 1.0


def test_phase_timeline_splits_the_pop_up_and_the_fail_safe_off() -> None:
    segs: list[Segment] = []
    for t, phase, kind, fired in ((1, "track", "follow_reference", False), (5, "inspect", "goto", False),
                                  (6, "inspect", "popup", False), (20, "inspect", "popup", False),
                                  (21, "inspect", "follow_path", False), (50, "inspect", "follow_path", True),
                                  (60, "end", "station_keeping", True)):
        extend(segs, t, phase_label(phase, kind, fired))
    assert [(s.value, s.t0, s.t1) for s in segs] == [
        ("track", 1, 5), ("inspect", 5, 6), ("popup", 6, 21), ("inspect", 21, 50), ("fail-safe", 50, 60)]
    assert durations(segs) == {"track": 4, "inspect": 30, "popup": 15, "fail-safe": 10}


def test_inspection_passes_against_the_straight_line() -> None:
    east = ((0.0, 0.0), (0.0, 150.0), (0.0, 300.0))  # 300 m due east
    north = ((0.0, 0.0), (200.0, 0.0))
    passes = [InspectionPass(100.0, east, 1.0, started_at=150.0, ended_at=480.0),
              InspectionPass(600.0, north, 0.8, started_at=640.0, ended_at=900.0),
              InspectionPass(1000.0, north, 1.0, started_at=1020.0)]  # interrupted: not in the totals
    m = inspection_passes(passes)
    assert m["inspection_pass_s"] == 330.0 + 260.0
    assert m["inspection_straight_line_s"] == 300.0 + 250.0
    assert m["inspection_pass_ratio"] == round(590.0 / 550.0, 3)
    assert m["inspection_with_current_s"] == m["inspection_straight_line_s"]  # no current
    assert m["inspection_lead_in_s"] == 50.0 + 40.0
    assert [p["pass_s"] for p in m["inspection_passes"]] == [330.0, 260.0, None]
    assert m["inspection_passes"][2]["lead_in_s"] == 20.0
    # 0.1 m/s east: along the first pass it adds to the speed; across the second the vehicle crabs
    c = inspection_passes(passes, current=(0.0, 0.1))["inspection_passes"]
    assert c[0]["with_current_s"] == round(300.0 / 1.1, 1)
    assert c[1]["with_current_s"] == round(200.0 / math.sqrt(0.8**2 - 0.1**2), 1)
    # a current stronger than the vehicle across a leg: that line cannot be held
    assert inspection_passes(passes[1:2], current=(0.0, 0.9))["inspection_with_current_s"] is None
    none = inspection_passes([])
    assert none["inspection_pass_s"] is None and none["inspection_pass_ratio"] is None


def test_imaged_fraction_never_exceeds_one_at_a_buried_stretchs_edges() -> None:
    """Bins count by their centres: a burial from 200.9 m to 222.1 m hides 21.0 m of bins but
    21.2 m of pipe, and a fully imaged pipe came out at 1.0004 of its exposed length."""
    from pipeinspect.config.scenario import Pipeline
    from pipeinspect.geo import LocalFrame
    from pipeinspect.mission.metrics import BIN, ImagedPipe
    from pipeinspect.world.pipeline import PipelineModel

    spec = Pipeline(name="p", points=[[0.0, 0.0], [0.0, 548.0]],
                    buried=[{"start": 200.9, "end": 222.1, "burial": 1.0}])
    pipe = PipelineModel(spec, LocalFrame(41.185, -8.7062))
    imaged = ImagedPipe()
    imaged.add("p", np.arange(0.0, 548.0, BIN / 2))
    assert imaged.pipe_length(pipe) == pytest.approx(pipe.exposed_length())
    assert imaged.pipe_length(pipe) <= pipe.exposed_length()
