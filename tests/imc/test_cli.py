"""``pipeinspect serve-imc`` as a process, flown through ImcBackend from this one."""

from __future__ import annotations

import math
import re
import subprocess
import sys
from pathlib import Path

import pytest
import yaml

from pipeinspect.config import Scenario, load_scenario
from pipeinspect.guidance.maneuvers import Goto, ManeuverStatus
from pipeinspect.imc.backend import ImcBackend
from tests.imc.conftest import free_udp_ports

ROOT = Path(__file__).resolve().parents[2]


def start_server(scenario_file: Path, discovery: list[int], speedup: float, *extra: str) -> tuple[subprocess.Popen[str], int]:
    """``serve-imc`` on a free port; returns the process and the port it printed."""
    cmd = [sys.executable, "-m", "pipeinspect", "serve-imc", str(scenario_file), "--port", "0",
           "--speedup", str(speedup), "--announce-ports", ",".join(map(str, discovery)),
           "--announce-period", "0.5", *extra]
    proc = subprocess.Popen(cmd, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    assert proc.stdout is not None
    line = proc.stdout.readline()
    match = re.search(r"on 127\.0\.0\.1:(\d+)", line)
    if match is None:
        proc.kill()
        rest = proc.communicate(timeout=10)[0]
        raise AssertionError(f"serve-imc did not start: {line}{rest}")
    return proc, int(match.group(1))


def stop_server(proc: subprocess.Popen[str]) -> str:
    proc.terminate()
    try:
        out = proc.communicate(timeout=20)[0]
    except subprocess.TimeoutExpired:
        proc.kill()
        out = proc.communicate()[0]
        raise AssertionError("serve-imc did not stop on SIGTERM") from None
    assert proc.returncode == 0, out
    return out


@pytest.fixture
def scenario_file(tmp_path: Path, scenario: Scenario) -> Path:
    path = tmp_path / "scenario.yaml"
    path.write_text(yaml.safe_dump(scenario.model_dump(mode="json")))
    return path


def test_serve_imc_process_flies_a_goto(scenario_file: Path) -> None:
    discovery = free_udp_ports(2)
    proc, port = start_server(scenario_file, discovery, 40.0)
    try:
        sc = load_scenario(scenario_file)
        with ImcBackend.for_scenario(sc, "127.0.0.1", port, announce_ports=discovery, timeout=30.0) as be:
            lat, lon = be.frame.latlon(30.0, 0.0)
            be.execute(Goto(math.radians(lat), math.radians(lon), 2.0))
            end = be.time + 300.0
            while be.time < end and be.maneuver_state().status is ManeuverStatus.RUNNING:
                be.advance(2.0)
            assert be.maneuver_state().status is ManeuverStatus.DONE
            s = be.estimated_state()
            assert s is not None and math.hypot(s.north - 30.0, s.east) < 6.0
    finally:
        out = stop_server(proc)
    assert "stopped at sim" in out and "malformed 0" in out


def test_run_with_no_vehicle_says_what_it_waits_for_and_fails_in_time(tmp_path: Path) -> None:
    """Nobody on the port: the run says at once what it waits for, then fails with one error line
    after ``--imc-timeout`` (not the 60 s default) — exit 2, no traceback."""
    (port,) = free_udp_ports(1)
    done = subprocess.run([sys.executable, "-m", "pipeinspect", "run", "default", "--backend", "imc",
                           "--imc-port", str(port), "--imc-timeout", "1", "--out", str(tmp_path / "run")],
                          cwd=ROOT, capture_output=True, text=True, timeout=120)
    assert done.returncode == 2, done.stderr
    assert f"waiting up to 1 s for the vehicle's EstimatedState from 127.0.0.1:{port}" in done.stderr
    assert f"error: no EstimatedState from 127.0.0.1:{port} within 1 s" in done.stderr
    assert "Traceback" not in done.stderr
