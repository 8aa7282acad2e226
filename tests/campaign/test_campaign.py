"""Tiny campaigns end to end: failures recorded, interrupt and resume, reproduction, Ray = local."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import pytest
import yaml

from pipeinspect.campaign.results import METRIC_NAMES, WALL_METRICS, read_results
from pipeinspect.campaign.runner import INJECT_ENV, CampaignOptions, run_campaign
from pipeinspect.cli import main as cli_main
from pipeinspect.config.loader import ConfigError

ROOT = Path(__file__).resolve().parents[2]
SMOKE = ROOT / "campaigns" / "smoke.yaml"


def write_spec(tmp: Path, **fields: Any) -> Path:
    spec = yaml.safe_load(SMOKE.read_text())
    spec["base"] = str(ROOT / "scenarios" / "default.yaml")
    spec.update(fields)
    path = tmp / "spec.yaml"
    path.write_text(yaml.safe_dump(spec))
    return path


def rows_by_index(out: Path) -> dict[int, dict[str, Any]]:
    return {r["index"]: r for r in read_results(out / "results.csv")}


def test_failing_and_hanging_runs_are_recorded_and_the_campaign_goes_on(tmp_path: Path,
                                                                        monkeypatch: pytest.MonkeyPatch) -> None:
    spec = write_spec(tmp_path)  # the smoke spec's 60 s limit: run 2 finishes however loaded the machine
    monkeypatch.setenv(INJECT_ENV, "0:hang@2,1:raise")
    summary = run_campaign(CampaignOptions(spec, tmp_path / "out", runs=3, workers=2, progress=False))
    rows = rows_by_index(tmp_path / "out")
    assert sorted(rows) == [0, 1, 2]
    assert rows[0]["status"] == "wall_timeout" and "RunTimeout" in rows[0]["traceback"]
    assert rows[1]["status"] == "error" and "injected failure in run 1" in rows[1]["traceback"]
    assert rows[1]["failure"].startswith("RuntimeError")
    assert rows[2]["status"] != "error" and rows[2]["sim_time_s"] > 0
    assert not rows[0]["success"] and not rows[1]["success"]
    assert summary["crashed"] == 2 and summary["complete"]
    failed = {f["index"]: f for f in summary["failed"]}
    assert f"--seed {rows[1]['run_seed']}" in failed[1]["reproduce"]
    report = (tmp_path / "out" / "report.md").read_text()
    assert "run 1 (error)" in report and rows[1]["reproduce"] in report


def _default_sigint() -> None:
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_interrupt_then_same_command_resumes(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    out = tmp_path / "out"
    cmd = [sys.executable, "-m", "pipeinspect", "campaign", str(spec), "--runs", "4", "--workers", "1",
           "--out", str(out), "--quiet"]
    env = {**os.environ, INJECT_ENV: "3:hang"}  # run 3 hangs: the interrupt surely comes mid-campaign
    # Ctrl-C as at a terminal: a test run started as a background job (`make test &`) hands its
    # children SIGINT ignored, and the campaign then never saw the interrupt.
    proc = subprocess.Popen(cmd, env=env, start_new_session=True, stdout=subprocess.PIPE, stderr=subprocess.STDOUT,
                            preexec_fn=_default_sigint)
    deadline = time.monotonic() + 600  # a hang guard only: on a loaded machine three runs took over 60 s
    while len(read_results(out / "results.csv")) < 3 and time.monotonic() < deadline and proc.poll() is None:
        time.sleep(0.2)
    os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the driver and its workers
    text = proc.communicate(timeout=300)[0].decode()  # a hang guard: a loaded machine took over 60 s to wind down
    assert proc.returncode == 130, text
    before = rows_by_index(out)
    assert sorted(before) == [0, 1, 2]
    with (out / "results.csv").open("a") as f:  # a row torn by a kill mid-write
        f.write('3,123,ok,true,"half a row')
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)  # a hang guard only
    assert done.returncode in (0, 1), done.stdout + done.stderr
    after = rows_by_index(out)
    assert sorted(after) == [0, 1, 2, 3] and after[3]["status"] != "error"
    for i in (0, 1, 2):  # finished runs were skipped, not run again
        assert after[i] == before[i]
    assert json.loads((out / "summary.json").read_text())["finished"] == 4


def test_a_folder_holding_another_campaign_is_refused(tmp_path: Path) -> None:
    spec = write_spec(tmp_path)
    out = tmp_path / "out"
    run_campaign(CampaignOptions(spec, out, runs=1, workers=1, progress=False))
    with pytest.raises(ConfigError, match="holds another campaign"):
        run_campaign(CampaignOptions(spec, out, runs=1, workers=1, seed=99, progress=False))


def _comparable(row: dict[str, Any]) -> dict[str, Any]:
    skip = WALL_METRICS | {"run_wall_s", "run_dir", "reproduce"}
    return {k: v for k, v in row.items() if k not in skip}


@pytest.mark.slow  # starting a local Ray node takes ~20 s
def test_ray_matches_local(tmp_path: Path) -> None:

    import ray  # noqa: F401

    spec = write_spec(tmp_path)
    local = run_campaign(CampaignOptions(spec, tmp_path / "local", runs=4, workers=2, progress=False))
    on_ray = run_campaign(CampaignOptions(spec, tmp_path / "ray", runs=4, workers=2, engine="ray", progress=False))
    assert local["finished"] == on_ray["finished"] == 4
    a, b = rows_by_index(tmp_path / "local"), rows_by_index(tmp_path / "ray")
    assert [_comparable(a[i]) for i in range(4)] == [_comparable(b[i]) for i in range(4)]
    assert len({r["p_fault_kinds"] for r in a.values()}) > 1  # the draws differ between runs


def test_reproduced_run_matches_its_row(tmp_path: Path) -> None:
    spec = write_spec(tmp_path, keep_run_files="all")
    local = run_campaign(CampaignOptions(spec, tmp_path / "local", runs=4, workers=2, progress=False))
    assert local["finished"] == 4
    a = rows_by_index(tmp_path / "local")

    # Reproduce a fault run alone with the printed command; its metrics equal the campaign row.
    row = next(r for r in a.values() if r["p_fault_kinds"])
    args = row["reproduce"].split()[2:]
    assert args[1] == "--seed" and args[2] == str(row["run_seed"])
    assert cli_main(["run", *args]) == 0
    metrics = json.loads((Path(row["run_dir"]) / "reproduce" / "metrics.json").read_text())
    for key in METRIC_NAMES - WALL_METRICS:
        assert metrics.get(key) == row[key], key
    assert metrics["seed"] == row["run_seed"] and metrics["sim_time_s"] > 0


@pytest.mark.parametrize("state, content", [
    ("campaign.json", b""), ("campaign.json", b"{not json"), ("campaign.json", bytes(range(256))),
    ("campaign.json", b"[1, 2]"), ("campaign.json", None), ("results.csv", bytes(range(256))),
])
def test_a_damaged_state_file_is_one_error_line_and_nothing_runs(tmp_path: Path, capsys: pytest.CaptureFixture[str],
                                                                 state: str, content: bytes | None) -> None:
    out = tmp_path / "out"
    out.mkdir()
    if content is None:
        (out / state).mkdir()
    else:
        (out / state).write_bytes(content)
    assert cli_main(["campaign", str(write_spec(tmp_path)), "--runs", "1", "--workers", "1", "--quiet",
                     "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith(f"error: {out / state}: not a") and "--out" in err[0], err
    assert not (out / "runs").exists()
