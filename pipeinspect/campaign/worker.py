"""One campaign run, in whatever process an engine gives it: fly, judge, return a result row.

The task carries the scenario as YAML text (a cluster node may not see the driver's disk) and
the worker writes it into the run folder first, then loads the run from that text, exactly as
``pipeinspect run OUT/runs/<i>/scenario.yaml`` would. Nothing the run does may escape as an
exception: every failure comes back as a row with its traceback.
"""

from __future__ import annotations

import csv
import json
import math
import signal
import threading
import time
import traceback
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import yaml

FAILSAFE_PROPERTY_PREFIXES = ("failsafe", "battery_", "zone_", "no_maneuver_after_failsafe")
BULKY_FILES = ("trajectory.csv", "tree_log.jsonl", "detections.csv", "pipeline_estimate.csv", "report.html")
SURFACED_DEPTH = 1.0  # m: the same threshold as the mission's ended_surfaced_station_keeping


class RunTimeout(BaseException):
    """Raised by the wall-clock alarm; a BaseException so the mission loop's handlers let it through."""


@dataclass(frozen=True)
class RunTask:
    index: int
    seed: int
    scenario_yaml: str
    run_dir: str
    perception: str
    timeout_s: float
    imaged_threshold: float
    keep: str
    params: dict[str, Any] = field(default_factory=dict)
    inject: str | None = None  # test hook: "raise" or "hang" (see campaign.runner.INJECT_ENV)
    plan: str = "adaptive"  # or "predefined": the baseline plan, flown by the same run loop
    max_time: float | None = None  # simulated-time limit (s); None = the scenario's max_mission_time
    detector_model: str | None = None  # perception "detector": the ONNX file (None: the packaged default)
    images: bool = False  # render the camera (its sightings from the segmentation, as a plain ``run`` does)

    @property
    def reproduce(self) -> str:
        extra = (" --plan predefined" if self.plan == "predefined" else "") + (
            f" --max-time {self.max_time:g}" if self.max_time is not None else "") + (
            f" --model {self.detector_model}" if self.detector_model else "")
        return (f"pipeinspect run {self.run_dir}/scenario.yaml --seed {self.seed} --out {self.run_dir}/reproduce "
                f"--perception {self.perception}{'' if self.images else ' --no-images'} --quiet{extra}")


def _alarm(_signum: int, _frame: Any) -> None:
    raise RunTimeout("run exceeded its wall-clock limit")


def execute_run(task: RunTask) -> dict[str, Any]:
    """Run one task and return its row (never raises, except KeyboardInterrupt)."""
    import py_trees

    from pipeinspect.config.loader import scenario_from_dict
    from pipeinspect.mission.run import RunOptions, mission_run

    wall0, cpu0 = time.perf_counter(), time.process_time()
    run_dir = Path(task.run_dir)
    run_dir.mkdir(parents=True, exist_ok=True)
    (run_dir / "scenario.yaml").write_text(task.scenario_yaml)
    for stale in ("metrics.json", "errors.json"):
        (run_dir / stale).unlink(missing_ok=True)
    status, failure, tb = "ok", None, None
    inspected: float | None = None
    on_main = threading.current_thread() is threading.main_thread()
    old = signal.signal(signal.SIGALRM, _alarm) if on_main else None
    try:
        if on_main:
            signal.setitimer(signal.ITIMER_REAL, task.timeout_s)
        py_trees.blackboard.Blackboard.clear()  # the storage is global: a worker must not accumulate runs
        scenario = scenario_from_dict(yaml.safe_load(task.scenario_yaml), str(run_dir / "scenario.yaml"))
        if task.inject == "raise":
            raise RuntimeError(f"injected failure in run {task.index} (campaign test hook)")
        if task.inject == "hang":
            while True:
                time.sleep(0.05)
        options = RunOptions(seed=task.seed, out=run_dir, perception=task.perception, images=task.images, progress=False,
                             plots=False, plan=task.plan, max_time=task.max_time,
                             detector_model=Path(task.detector_model) if task.detector_model else None)
        mission = mission_run(scenario, options)
        mission.run()
        inspected = _inspected_fraction(mission)
    except RunTimeout:
        status, failure, tb = "wall_timeout", f"exceeded the wall-clock limit of {task.timeout_s:g} s", traceback.format_exc()
    except Exception as err:  # noqa: BLE001 - a run's failure is data, the campaign goes on
        status, failure, tb = "error", f"{type(err).__name__}: {err}", traceback.format_exc()
    finally:
        if on_main:
            signal.setitimer(signal.ITIMER_REAL, 0.0)
            signal.signal(signal.SIGALRM, old)
        py_trees.blackboard.Blackboard.clear()
    row = build_row(task, run_dir, status, failure, tb, inspected, time.perf_counter() - wall0)
    row["run_cpu_s"] = round(time.process_time() - cpu0, 3)  # apart from other load on the machine
    return row


def _inspected_fraction(mission: Any) -> float | None:
    """Imaged fraction of the best-imaged pipe: with two pipes the mission inspects the one it found."""
    best: float | None = None
    for pipe in mission.world.pipelines:
        exposed = pipe.exposed_length()
        if exposed > 0:
            best = max(best or 0.0, mission.imaged.pipe_length(pipe) / exposed)
    return round(best, 4) if best is not None else None


def _timeline(run_dir: Path) -> dict[str, float | None]:
    """First times (s) of the fail-safe triggers and of the fail-safe itself, from tree_log.jsonl."""
    first: dict[str, float | None] = {"batteryLow": None, "zoneWarning": None, "failsafeFired": None}
    path = run_dir / "tree_log.jsonl"
    if not path.exists():
        return first
    with path.open() as f:
        for line in f:
            try:
                entry = json.loads(line)
            except json.JSONDecodeError:
                break
            for key, value in entry.get("vars", {}).items():
                if key in first and value is True and first[key] is None:
                    first[key] = float(entry["t"])
            if all(v is not None for v in first.values()):
                break
    return first


def _surfaced_after(run_dir: Path, t0: float) -> float | None:
    path = run_dir / "trajectory.csv"
    if not path.exists():
        return None
    with path.open(newline="") as f:
        for rec in csv.DictReader(f):
            try:
                t, depth = float(rec["time"]), float(rec["depth"])
            except (KeyError, TypeError, ValueError):
                return None
            if t >= t0 and depth < SURFACED_DEPTH:
                return t
    return None


def build_row(task: RunTask, run_dir: Path, status: str, failure: str | None, tb: str | None,
              inspected: float | None, wall: float) -> dict[str, Any]:
    metrics: dict[str, Any] = {}
    if (run_dir / "metrics.json").exists():
        metrics = json.loads((run_dir / "metrics.json").read_text())
    if status == "ok" and metrics.get("error"):
        status, failure = "error", str(metrics["error"])
        errors = run_dir / "errors.json"
        tb = errors.read_text() if errors.exists() else None
    elif status == "ok" and metrics.get("outcome") == "time limit":
        status, failure = "sim_timeout", f"simulated-time limit reached at {metrics.get('sim_time_s')} s"
    p = task.params
    kinds = set(filter(None, str(p.get("fault_kinds") or "").split(";")))
    scenario = yaml.safe_load(task.scenario_yaml)
    low = float(scenario.get("vehicle", {}).get("battery", {}).get("low_percent", 15.0))
    sim_end = float(metrics.get("sim_time_s") or 0.0)
    bt = p.get("battery_drop_time")
    expected = "battery_drop" in kinds and bt is not None and bt < sim_end and float(p["battery_drop_level"]) < low
    tl = _timeline(run_dir)
    fired_t = tl["failsafeFired"]
    triggers = [t for t in (tl["batteryLow"], tl["zoneWarning"]) if t is not None]
    trigger_t = min(triggers) if triggers else None
    fault_t = bt if (bt is not None and trigger_t is not None and bt <= trigger_t) else trigger_t
    surfaced_t = _surfaced_after(run_dir, fired_t) if fired_t is not None else None
    violations = metrics.get("monitor_violations") or []
    names = sorted({str(v.get("name")) for v in violations})
    fs_viol = [v for v in violations if str(v.get("name", "")).startswith(FAILSAFE_PROPERTY_PREFIXES)]
    fired = bool(metrics.get("failsafe"))
    surfaced = bool(metrics.get("ended_surfaced_station_keeping"))
    frac = inspected if inspected is not None else metrics.get("imaged_fraction")
    if status != "ok":
        success = False
    elif expected:
        success = fired and surfaced
    elif fired and "restricted_zone" in kinds:
        success = surfaced
    else:
        success = frac is not None and frac >= task.imaged_threshold and surfaced
    row: dict[str, Any] = {
        "index": task.index, "run_seed": task.seed, "status": status, "success": bool(success),
        "faulted": bool(kinds), "failsafe_expected": bool(expected), "inspected_fraction": frac,
        "violations": len(violations), "violation_names": ";".join(names), "failsafe_violations": len(fs_viol),
        "trigger_time_s": trigger_t, "failsafe_time_s": fired_t, "surfaced_time_s": surfaced_t,
        "failsafe_delay_s": _diff(fired_t, fault_t), "failsafe_response_s": _diff(surfaced_t, fault_t),
        "run_wall_s": round(wall, 3), "failure": failure, "traceback": tb, "run_dir": str(run_dir),
        "reproduce": task.reproduce,
    }
    row.update({f"p_{k}": v for k, v in p.items()})
    row["metrics"] = metrics
    if task.keep == "none" or (task.keep == "failed" and success):
        for name in BULKY_FILES:
            (run_dir / name).unlink(missing_ok=True)
    return row


def _diff(a: float | None, b: float | None) -> float | None:
    return None if a is None or b is None or not math.isfinite(a - b) else round(a - b, 2)


PR_SET_PDEATHSIG = 1  # linux/prctl.h


def die_with_parent(driver_pid: int, period: float = 0.5) -> None:
    """Pool initializer: this worker ends when the campaign driver does, even by SIGKILL.

    The kernel's parent-death signal covers the direct parent (the forkserver); a watchdog
    thread on the driver's pid covers the driver itself, whose death no signal reports.
    """
    import ctypes
    import os

    try:
        libc = ctypes.CDLL(None, use_errno=True)
        libc.prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
    except (OSError, AttributeError):  # not Linux: the watchdog alone does it
        pass

    def watch() -> None:
        while True:
            time.sleep(period)
            try:
                os.kill(driver_pid, 0)
            except ProcessLookupError:
                os._exit(1)
            except PermissionError:  # the pid was reused by another user's process: the driver is gone
                os._exit(1)
            if os.getppid() == 1:
                os._exit(1)

    threading.Thread(target=watch, name="campaign-lifeline", daemon=True).start()
