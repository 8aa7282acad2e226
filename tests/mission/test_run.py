"""End-to-end mission runs in the simulator with oracle perception (fast, no sonar images)."""

from __future__ import annotations

import csv
import json
from pathlib import Path

import pytest

from pipeinspect.cli import main
from pipeinspect.config import load_scenario
from pipeinspect.mission.run import MissionRun, RunOptions

ROOT = Path(__file__).resolve().parents[2]


def run(name: str, out: Path, seed: int = 1, **kw) -> dict:
    scenario = load_scenario(ROOT / "scenarios" / f"{name}.yaml")
    opts = RunOptions(seed=seed, out=out, perception="oracle", images=False, progress=False, plots=kw.pop("plots", False), **kw)
    return MissionRun(scenario, opts).run()


@pytest.fixture(scope="module")
def default_run(tmp_path_factory) -> tuple[Path, dict]:
    out = tmp_path_factory.mktemp("default")
    return out, run("default", out, plots=True)


def test_default_mission_inspects_the_pipe_end_to_end(default_run):
    out, m = default_run
    assert m["outcome"] == "completed" and m["ended_surfaced_station_keeping"] is True and m["failsafe"] is None
    # One pipe in the area; every pipe is wanted, so after it the survey resumes (and finds no other).
    assert m["phases"][:3] == ["search", "track", "inspect"] and m["phases"][-1] == "end"
    assert m["phases"].count("inspect") == 1
    assert m["imaged_fraction"] >= 0.9
    assert m["pipe_length_detected_m"] >= 0.95 * m["pipe_length_exposed_m"]
    assert m["track_rms_m"] < 3.0
    assert m["monitor_violations"] == []
    for name in ("config.yaml", "trajectory.csv", "detections.csv", "pipeline_estimate.csv", "tree_log.jsonl",
                 "metrics.json", "mission_map.png"):
        assert (out / name).stat().st_size > 0, name


def test_pop_up_is_its_own_phase_and_the_pass_is_timed_against_the_straight_line(default_run):
    out, m = default_run
    timeline, durations = m["phase_timeline"], m["phase_durations_s"]
    # The default scenario pops up before the inspection: inside the tree's inspect phase.
    labels = [seg[0] for seg in timeline]
    assert "popup" in labels and labels.index("popup") > labels.index("inspect")
    assert all(a[2] == b[1] for a, b in zip(timeline, timeline[1:], strict=False))  # contiguous, no gap
    assert sum(durations.values()) == pytest.approx(timeline[-1][2] - timeline[0][1], abs=0.1)
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    popup_s = sum(1 for r in rows if r["maneuver"] == "popup")  # 1 Hz rows
    assert durations["popup"] == pytest.approx(popup_s, abs=3.0)
    # The pass (first route point to end) against route length / commanded speed; the lead-in apart.
    (p,) = m["inspection_passes"]
    assert p["pass_s"] == m["inspection_pass_s"] and p["straight_line_s"] == m["inspection_straight_line_s"]
    assert p["speed_mps"] == load_scenario(out / "config.yaml").mission.inspection_speed
    assert p["route_m"] >= 0.95 * m["pipes"][0]["length_m"]
    assert 0.9 <= m["inspection_pass_ratio"] <= 1.1
    assert 0.97 <= m["inspection_pass_ratio_current"] <= 1.03  # the current explains the rest
    follow_path_s = sum(1 for r in rows if r["maneuver"] == "follow_path" and float(r["time"]) > timeline[0][1]
                        and any(seg[0] == "inspect" and seg[1] <= float(r["time"]) < seg[2] for seg in timeline))
    assert p["lead_in_s"] + p["pass_s"] == pytest.approx(follow_path_s, abs=3.0)
    assert durations["inspect"] + durations["popup"] == pytest.approx(
        sum(seg[2] - seg[1] for seg in timeline if seg[0] in ("inspect", "popup")), abs=0.1)


def test_run_folder_contents_are_consistent(default_run):
    out, m = default_run
    assert json.loads((out / "metrics.json").read_text()) == m
    assert load_scenario(out / "config.yaml").name == "leixoes-default"  # the resolved scenario reloads
    rows = list(csv.DictReader((out / "trajectory.csv").open()))
    assert abs(float(rows[-1]["time"]) - m["sim_time_s"]) <= 1.0
    assert {r["maneuver"] for r in rows} >= {"rows", "goto", "follow_reference", "station_keeping"}
    estimate = list(csv.DictReader((out / "pipeline_estimate.csv").open()))
    assert sum(int(r["in_track"]) for r in estimate) == m["stored_positions"]  # the survey's track
    assert all(r["fresh"] == "1" for r in estimate if r["in_track"] == "1")
    ticks = [json.loads(line) for line in (out / "tree_log.jsonl").open()]
    assert ticks[0]["tick"] == 1 and all("status" in t or "vars" in t or "active_on" in t for t in ticks)
    assert len(ticks) < m["ticks"] / 3  # compact: only ticks where something changed


def test_same_seed_same_run(tmp_path):
    a = run("default", tmp_path / "a", max_time=600.0)
    b = run("default", tmp_path / "b", max_time=600.0)
    for m in (a, b):
        m.pop("wall_time_s"), m.pop("realtime_factor"), m.pop("wall_breakdown_s"), m.pop("monitor_seconds")
    assert a == b
    assert (tmp_path / "a" / "trajectory.csv").read_bytes() == (tmp_path / "b" / "trajectory.csv").read_bytes()


@pytest.mark.parametrize(("name", "reason"), [("battery_fault", "battery_low"), ("restricted_zone", "restricted_zone")])
def test_fault_scenarios_end_surfaced_station_keeping(tmp_path, name, reason):
    m = run(name, tmp_path)
    assert m["failsafe"] == reason
    assert m["outcome"] == "failsafe" and m["ended_surfaced_station_keeping"] is True
    assert m["monitor_violations"] == []
    rows = list(csv.DictReader((tmp_path / "trajectory.csv").open()))
    assert float(rows[-1]["depth"]) < 1.0


def test_cli_run_and_bad_record_option(tmp_path, capsys):
    assert main(["run", str(ROOT / "scenarios" / "default.yaml"), "--seed", "2", "--out", str(tmp_path / "r"),
                 "--perception", "oracle", "--no-images", "--quiet", "--max-time", "120"]) == 0
    assert json.loads((tmp_path / "r" / "metrics.json").read_text())["sim_time_s"] == pytest.approx(120.0, abs=1.0)
    assert main(["run", str(ROOT / "scenarios" / "default.yaml"), "--out", str(tmp_path / "x"), "--record", "video"]) == 2
    assert "--record" in capsys.readouterr().err


def test_run_records_mimir_and_rosbag(tmp_path):
    from rosbags.highlevel import AnyReader

    m = run("default", tmp_path, max_time=300.0, record=frozenset({"mimir", "rosbag"}))
    assert m["error"] is None
    with AnyReader([tmp_path / "rosbag2"]) as reader:
        counts: dict[str, int] = {}
        for conn in reader.connections:
            counts[conn.topic] = counts.get(conn.topic, 0) + conn.msgcount
        est = next(c for c in reader.connections if c.topic == "/from_imc/estimated_state")
        first = next(reader.messages(connections=[est]))
        msg = reader.deserialize(first[2], est.msgtype)
    steps = round(m["sim_time_s"] / 0.1)
    assert abs(counts["/imu/Imu"] - steps) <= 2 and abs(counts["/from_imc/estimated_state"] - steps) <= 2
    assert counts["/tree/status"] >= 1 and counts["/pipeline/detections"] >= 1
    assert abs(msg.lat - 0.71881) < 1e-4  # IMC EstimatedState: the origin in radians, offsets in x/y
    base = tmp_path / "mimir" / "pipeinspect" / "leixoes-default" / "seed1" / "lauv"
    rows = list(csv.reader((base / "imu0" / "data.csv").open()))
    assert len(rows) - 1 == counts["/imu/Imu"]
    stamps = [int(r[0]) for r in rows[1:]]
    assert stamps == sorted(stamps)
