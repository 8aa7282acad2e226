"""``pipeinspect evaluate`` on a 2-scenario mini suite: table, JSON, plot, goals, expectations, resume."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
import yaml

from pipeinspect.campaign.results import read_results
from pipeinspect.cli import main

TINY = {
    "name": "tiny", "origin": {"lat": 41.185, "lon": -8.7062}, "seabed": {"kind": "constant", "depth": 20.0},
    "pipelines": [{"name": "stub", "points": [[80.0, 60.0], [230.0, 110.0]]}],
    "survey_area": {"north": 0.0, "east": 0.0, "length": 300.0, "width": 250.0},
    "vehicle": {"start": [0.0, 0.0], "navigation": {"drift_fraction": 0.001, "random_walk": 0.01, "gps_sigma": 1.0}},
    "mission": {"survey_hstep": 60.0, "search_timeout": 60.0, "max_mission_time": 4000.0},
}


@pytest.fixture(scope="module")
def mini_suite(tmp_path_factory: pytest.TempPathFactory) -> Path:
    suite = tmp_path_factory.mktemp("suite")
    (suite / "tiny.yaml").write_text(yaml.safe_dump(TINY))
    lost = {**TINY, "name": "lost", "pipelines": [{"name": "outside", "points": [[900.0, 0.0], [1000.0, 0.0]]}]}
    (suite / "lost.yaml").write_text(yaml.safe_dump(lost))
    (suite / "_expect.yaml").write_text(yaml.safe_dump({"lost": {"outcome": "no_pipeline_found"}}))
    return suite


def test_evaluate_mini_suite(mini_suite: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "eval"
    args = ["evaluate", str(mini_suite), "--seeds", "1", "--workers", "2", "--max-time", "3000", "--out", str(out),
            "--quiet"]
    assert main(args) == 0
    printed = capsys.readouterr().out
    s = json.loads((out / "summary.json").read_text())
    assert s["complete"] and s["tasks"] == 4 and s["runs"] == 2 and s["crashed"] == 0  # 2 scenarios x (1 seed + baseline)
    by = {c["scenario"]: c for c in s["scenarios"]}
    assert sorted(by) == ["lost", "tiny"]
    tiny, lost = by["tiny"], by["lost"]
    assert tiny["outcomes"] == {"completed": 1} and tiny["ended_ok"] == 1.0 and tiny["violations"] == 0
    assert tiny["target_imaged_min"] > 0.9 and tiny["track_rms_max_m"] < 1.5
    assert tiny["predefined"]["status"] == "ok" and tiny["predefined"]["mission_time_s"] > 0
    assert tiny["time_ratio_vs_predefined"] == pytest.approx(
        tiny["mission_time_mean_s"] / tiny["predefined"]["mission_time_s"], abs=1e-3)
    # Nothing to find: honestly reported, and it is what this scenario expects; the imaged goal still fails.
    assert lost["outcomes"] == {"no_pipeline_found": 1} and lost["outcome_ok"] == 1.0 and lost["imaged_ok"] == 0.0
    assert s["goals"]["imaged"]["value"] <= 0.5 and not s["goals"]["imaged"]["met"] and not s["all_goals_met"]
    assert s["goals"]["monitor_violations"]["met"] and s["goals"]["expected_outcome"]["met"]
    md = (out / "summary.md").read_text()
    assert md.strip() in printed
    assert "| tiny |" in md and "| lost (expect no_pipeline_found) |" in md and "## Runs missing a goal" in md
    assert (out / "summary.png").stat().st_size > 1000
    rows = read_results(out / "results.csv")
    assert len(rows) == 4 and all(r["status"] == "ok" for r in rows)
    assert {r["run_dir"].split("/runs/")[1] for r in rows} == {
        "tiny/adaptive-seed1", "tiny/predefined-seed1", "lost/adaptive-seed1", "lost/predefined-seed1"}
    # The same command again: everything is there, nothing re-runs, the summary is the same.
    assert main(args) == 0
    again = json.loads((out / "summary.json").read_text())
    assert again["scenarios"] == s["scenarios"]


def test_evaluate_bad_input_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["evaluate", str(tmp_path / "nope"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: ") and "no such suite" in err and "Traceback" not in err
    (tmp_path / "s").mkdir()
    (tmp_path / "s" / "broken.yaml").write_text("name: x\nsurvey_area: {north: 0}\n")
    assert main(["evaluate", str(tmp_path / "s"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "broken.yaml" in capsys.readouterr().err
    (tmp_path / "s" / "broken.yaml").write_text(yaml.safe_dump(TINY))
    (tmp_path / "s" / "_expect.yaml").write_text("broken: {outcome: finished}\n")
    assert main(["evaluate", str(tmp_path / "s"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "broken.outcome: expected one of completed" in capsys.readouterr().err
    (tmp_path / "s" / "_expect.yaml").write_text("brokn: {outcome: partial}\n")
    assert main(["evaluate", str(tmp_path / "s"), "--out", str(tmp_path / "o"), "--quiet"]) == 2
    assert "brokn: no scenario file brokn.yaml" in capsys.readouterr().err
    with pytest.raises(SystemExit) as exit_:  # 0 workers is refused, not read as "one per CPU"
        main(["evaluate", str(tmp_path / "s"), "--workers", "0", "--out", str(tmp_path / "o"), "--quiet"])
    assert exit_.value.code == 2 and "argument --workers: expected an integer in 1..512, got 0" in capsys.readouterr().err


@pytest.mark.parametrize("content", [b"", b"{", bytes(range(256)), b"null", None])
def test_a_damaged_evaluation_json_is_one_error_line_and_nothing_runs(
    tmp_path: Path, capsys: pytest.CaptureFixture[str], content: bytes | None,
) -> None:
    out = tmp_path / "o"
    out.mkdir()
    if content is None:
        (out / "evaluation.json").mkdir()
    else:
        (out / "evaluation.json").write_bytes(content)
    scenario = Path(__file__).resolve().parents[2] / "scenarios" / "default.yaml"
    assert main(["evaluate", str(scenario), "--seeds", "1", "--no-baseline", "--workers", "1", "--quiet",
                 "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {out / 'evaluation.json'}: ") and "--out" in err[0], err
    assert not (out / "runs").exists()


@pytest.mark.slow  # four short missions with the camera: ~10 s
def test_evaluate_with_images_renders_the_camera_says_so_and_is_another_evaluation(
        mini_suite: Path, tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]) -> None:
    """``--images`` flies every run with the camera rendered (the full-fidelity path a plain ``run``
    takes, which ``--no-images`` evaluations never exercised: grid_canyon imaged 0.33 that way). The
    runs' reproduce lines keep the images, and the folder is another evaluation than one without."""
    from pipeinspect.campaign.worker import RunTask, execute_run
    from pipeinspect.sensors.camera import DownwardCamera

    out = tmp_path / "eval"
    base = ["evaluate", str(mini_suite / "tiny.yaml"), "--seeds", "1", "--workers", "1", "--max-time", "3000",
            "--no-baseline", "--out", str(out), "--quiet", "--keep", "all"]
    assert main([*base, "--images"]) == 0
    meta = json.loads((out / "evaluation.json").read_text())
    assert meta["images"] is True
    rows = read_results(out / "results.csv")
    assert len(rows) == 1 and rows[0]["status"] == "ok" and "--no-images" not in rows[0]["reproduce"]
    capsys.readouterr()
    assert main(base) == 2  # the same folder without --images: refused, not mixed
    assert "holds another evaluation" in capsys.readouterr().err
    # In the run itself the camera renders frames with --images and never without.
    rendered: list[float] = []
    real = DownwardCamera.render
    monkeypatch.setattr(DownwardCamera, "render", lambda self, pose: rendered.append(pose.t) or real(self, pose))
    for images in (False, True):
        task = RunTask(index=0, seed=1, scenario_yaml=(mini_suite / "tiny.yaml").read_text(),
                       run_dir=str(tmp_path / f"run-{images}"), perception="oracle", timeout_s=600.0,
                       imaged_threshold=0.98, keep="none", max_time=3000.0, images=images)
        rendered.clear()
        row = execute_run(task)
        assert row["status"] == "ok" and (len(rendered) > 50) == images, (images, len(rendered))
