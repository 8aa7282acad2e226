"""A run that records an exception caught mid-mission (``metrics.error``) is a failed run:
``pipeinspect run`` exits 1 with the run folder complete, and a campaign counts it as an error."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from pipeinspect.campaign.worker import RunTask, build_row
from pipeinspect.cli import main
from pipeinspect.mission.perception_io import OracleDetections
from tests.conftest import ROOT

SHORT = ROOT / "tests" / "live" / "short.yaml"


def test_error_caught_mid_mission_exits_1_with_the_folder_complete(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    original = OracleDetections.on_step
    raised: list[float] = []

    def faulty(self: OracleDetections, truth: Any, est: Any) -> None:
        if truth.t >= 20.0 and not raised:  # one fault; the mission goes on past it
            raised.append(truth.t)
            raise OverflowError("injected perception fault")
        original(self, truth, est)

    monkeypatch.setattr(OracleDetections, "on_step", faulty)
    out = tmp_path / "run"
    code = main(["run", str(SHORT), "--seed", "1", "--out", str(out), "--quiet", "--no-images",
                 "--perception", "oracle", "--max-time", "60"])
    err = capsys.readouterr().err
    assert raised, "the fault was never injected"
    assert code == 1
    lines = [line for line in err.splitlines() if line.startswith("error:")]
    assert len(lines) == 1 and "OverflowError" in lines[0] and "Traceback" not in err
    metrics = json.loads((out / "metrics.json").read_text())
    assert "OverflowError" in metrics["error"] and metrics["sim_time_s"] > 50.0  # it flew on after the fault
    for name in ("trajectory.csv", "config.yaml", "tree_log.jsonl", "pipeline_estimate.csv", "errors.json"):
        assert (out / name).exists(), name


def test_clean_run_still_exits_0(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["run", str(SHORT), "--seed", "1", "--out", str(tmp_path / "run"), "--quiet", "--no-images",
                 "--perception", "oracle", "--max-time", "30"])
    assert code == 0, capsys.readouterr().err
    assert json.loads((tmp_path / "run" / "metrics.json").read_text())["error"] is None


def test_campaign_counts_a_run_with_metrics_error_as_an_error(tmp_path: Path) -> None:
    run_dir = tmp_path / "run"
    run_dir.mkdir()
    (run_dir / "metrics.json").write_text(json.dumps({
        "outcome": "completed", "error": "perception: OverflowError: x", "imaged_fraction": 1.0,
        "ended_surfaced_station_keeping": True, "sim_time_s": 100.0}))
    (run_dir / "errors.json").write_text(json.dumps([{"where": "perception", "t": 20.0, "traceback": "tb"}]))
    task = RunTask(index=0, seed=1, scenario_yaml=SHORT.read_text(), run_dir=str(run_dir), perception="oracle",
                   timeout_s=60.0, imaged_threshold=0.9, keep="all")
    row = build_row(task, run_dir, "ok", None, None, 1.0, 1.0)
    assert row["status"] == "error" and not row["success"]
    assert "OverflowError" in row["failure"] and "tb" in row["traceback"]


def test_record_into_an_earlier_recording_is_one_error_line_exit_2(tmp_path: Path,
                                                                   capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "run"
    argv = ["run", str(SHORT), "--seed", "1", "--out", str(out), "--quiet", "--no-images", "--perception", "oracle",
            "--max-time", "20", "--record", "rosbag"]
    assert main(argv) == 0, capsys.readouterr().err
    before = {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()}
    capsys.readouterr()
    assert main(argv) == 2
    err = capsys.readouterr().err
    lines = [line for line in err.splitlines() if line.strip()]
    assert len(lines) == 1 and lines[0].startswith("error: --record: bag ") and "rosbag2" in lines[0]
    assert "Traceback" not in err and "internal error" not in err
    # refused before the run wrote anything: the earlier run's files are untouched
    assert {p.name: p.stat().st_mtime_ns for p in out.iterdir() if p.is_file()} == before
