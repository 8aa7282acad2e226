"""CI end to end: ``serve-imc`` in one process, ``run --backend imc`` in another, over loopback.

Lockstep: ``serve-imc --lockstep`` advances only when the client asks, so the run over IMC is
the in-process run whatever the load on the machine: the same metrics. ``make test`` flies a
short mission so; CI (slow marker) also flies the whole default one. The real-time path (40×, the backend learns the rate from the stamps) keeps a looser, slow test:
there a loaded client falls behind, and the run says so in its tick-lag metrics.
"""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path
from typing import Any

import pytest
import yaml

from pipeinspect.mission.run import simulator_seed
from tests.imc.conftest import free_udp_ports
from tests.imc.test_cli import ROOT, start_server, stop_server

SEED = 1
SPEEDUP = 40.0
MAX_TIME = 5000.0  # simulated seconds: bounds the IMC run to ~2 min wall at 40×


def _default_mission() -> dict[str, Any]:
    """scenarios/default.yaml as the mission tree flies it (without a fixed ``plan:`` if it has one)."""
    data: dict[str, Any] = yaml.safe_load((ROOT / "scenarios" / "default.yaml").read_text())
    data.pop("plan", None)
    return data


def _write(data: dict[str, Any], path: Path) -> Path:
    path.write_text(yaml.safe_dump(data))
    return path


def mission_scenario(tmp_path: Path) -> Path:
    return _write(_default_mission(), tmp_path / "default-mission.yaml")


def short_scenario(tmp_path: Path) -> Path:
    """The default site with a ~200 m pipe and no pop-up or long probes past the ends.

    Pacing and lockstep are about the link, not the mission's reach: a 1,400 s mission (35 s wall
    at 40x) shows what the whole 3,800 s one did, in a third of the suite's time.
    """
    data = _default_mission()
    data["pipelines"][0]["points"] = [[250.0, -175.0], [430.0, -95.0]]
    data["pipelines"][0].pop("buried", None)
    data["mission"].update(popup_at=[], local_search_probe=0.0, local_search_reach=40.0)
    return _write(data, tmp_path / "short-mission.yaml")


def run_mission(scenario: Path, out: Path, *backend: str) -> dict[str, Any]:
    cmd = [sys.executable, "-m", "pipeinspect", "run", str(scenario), "--seed", str(SEED), "--out", str(out),
           "--quiet", "--no-images", "--perception", "oracle", "--max-time", str(MAX_TIME), *backend]
    done = subprocess.run(cmd, cwd=ROOT, capture_output=True, text=True, timeout=400)
    assert done.returncode == 0, done.stdout + done.stderr
    metrics: dict[str, Any] = json.loads((out / "metrics.json").read_text())
    return metrics


# Not comparable between the two: the wall clock, and the energy, which the IMC backend
# integrates from the reported speed through the water (body surge, slightly above the
# simulator's horizontal speed while climbing or diving).
WALL_KEYS = {"wall_time_s", "realtime_factor", "wall_breakdown_s", "monitor_seconds"}
ENERGY_KEYS = {"energy_used_wh", "battery_end_pct"}


def test_a_short_mission_in_lockstep_equals_in_process(tmp_path: Path) -> None:
    assert_lockstep_equals_in_process(short_scenario(tmp_path), tmp_path)


@pytest.mark.slow
def test_default_mission_in_lockstep_equals_in_process(tmp_path: Path) -> None:
    assert_lockstep_equals_in_process(mission_scenario(tmp_path), tmp_path)


def assert_lockstep_equals_in_process(scenario: Path, tmp_path: Path) -> None:
    local = run_mission(scenario, tmp_path / "sim", "--backend", "sim")
    discovery = free_udp_ports(2)
    proc, port = start_server(scenario, discovery, 1.0, "--seed", str(simulator_seed(SEED)), "--lockstep")
    try:
        remote = run_mission(scenario, tmp_path / "imc", "--backend", "imc", "--imc-host", "127.0.0.1",
                             "--imc-port", str(port), "--imc-lockstep")
    finally:
        log = stop_server(proc)
    print({k: (local[k], remote.get(k)) for k in local if local[k] != remote.get(k)}, log.strip().splitlines()[-1])
    assert "malformed 0" in log
    assert remote["outcome"] == "completed" and remote["error"] is None
    # Equal up to the last rounded digit: IMC carries some fields as fp32, so a metric that sits
    # on a rounding boundary (inspection_offset_rms_m 3.275 vs 3.276) may round either way.
    same = {k: v for k, v in local.items() if k not in WALL_KEYS | ENERGY_KEYS}
    assert set(remote) - WALL_KEYS - ENERGY_KEYS == set(same)
    for k, v in same.items():
        if isinstance(v, float) and isinstance(remote[k], float):
            assert remote[k] == pytest.approx(v, rel=1e-3, abs=1e-3), k
        else:
            assert remote[k] == v, k
    assert remote["energy_used_wh"] == pytest.approx(local["energy_used_wh"], rel=0.01)
    assert remote["tick_lag_p99_s"] == 0.0 and remote["ticks_late_over_1s"] == 0  # the vehicle waited


@pytest.mark.slow
@pytest.mark.realtime
def test_a_mission_over_imc_in_real_time(tmp_path: Path) -> None:
    scenario = short_scenario(tmp_path)
    local = run_mission(scenario, tmp_path / "sim", "--backend", "sim")
    discovery = free_udp_ports(2)
    proc, port = start_server(scenario, discovery, SPEEDUP, "--seed", str(SEED))
    try:
        remote = run_mission(scenario, tmp_path / "imc", "--backend", "imc", "--imc-host", "127.0.0.1",
                             "--imc-port", str(port))
    finally:
        log = stop_server(proc)
    keys = ("sim_time_s", "wall_time_s", "imaged_fraction", "phases", "outcome", "detections", "tick_lag_p50_s",
            "tick_lag_p99_s", "ticks_late_over_1s")
    print({k: local.get(k) for k in keys}, {k: remote.get(k) for k in keys}, log.strip().splitlines()[-1])
    assert "malformed 0" in log
    assert remote["error"] is None, remote["error"]
    assert remote["outcome"] == local["outcome"] == "completed"
    assert set(remote["phases"]) == set(local["phases"])
    assert {"search", "track", "inspect", "end"} <= set(remote["phases"])
    assert remote["ended_surfaced_station_keeping"]
    assert abs(remote["imaged_fraction"] - local["imaged_fraction"]) <= 0.05, (remote, local)
    assert remote["tick_lag_p50_s"] is not None and remote["ticks_late_over_1s"] >= 0  # measured
