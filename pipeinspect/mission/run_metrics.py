"""metrics.json of a finished mission run: the helpers of :mod:`pipeinspect.mission.metrics` applied
to what the run kept (its backend's last state, the tracker, the imaged bins, the path, the outcome)."""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Any

import numpy as np

from pipeinspect.mission import keys
from pipeinspect.mission.metrics import (
    detected_length,
    inspection_offset,
    inspection_passes,
    judge_outcome,
    nav_error,
    per_pipe,
    pipes_targeted,
    track_rms,
    tracking_offset,
)
from pipeinspect.report import timeline

if TYPE_CHECKING:
    from pipeinspect.mission.run import MissionRun


def _detector_model(perception: Any) -> dict[str, str] | None:
    """The model the run's detector loaded (None with the oracle)."""
    online = getattr(perception, "online", None)
    if online is None:
        return None
    from pipeinspect.perception.detector import model_identity  # onnxruntime: only where the detector flies

    return model_identity(online.detector.path)


def run_metrics(run: MissionRun, wall: float, ticks: int) -> dict[str, Any]:
    """The run's metrics after ``ticks`` ticks in ``wall`` seconds (the monitor's verdict included)."""
    backend, world, scenario, opt = run.backend, run.world, run.scenario, run.opt
    est = backend.estimated_state()
    truth = backend.sensor_pose()
    positions = run.stored_positions()
    stored = run.stored_points()
    true_pos = np.array([(p.true_north, p.true_east) for p in stored], dtype=float).reshape(-1, 2)
    exposed = sum(p.exposed_length() for p in world.pipelines)
    imaged = run.imaged.length(world)
    ms = backend.maneuver_state()
    sim_time = backend.time
    energy = backend.energy_used_wh()
    rms = track_rms(world, positions)
    rms_true = track_rms(world, true_pos)
    # Ended surfaced in station keeping: by the mission's end or by the fail-safe, not by a limit.
    ended = (
        run.outcome in ("end", "failsafe")
        and ms.kind == "station_keeping"
        and truth is not None and truth.depth < 1.0
    )
    failsafe = run.bb.get(keys.FAILSAFE) if run.bb.exists(keys.FAILSAFE) else None
    pipes = per_pipe(world, stored, run.imaged)
    names = [p.name for p in world.pipelines]
    targets = pipes_targeted(getattr(scenario.mission, "pipelines", "all"),
                             {p["name"]: p["found_time_s"] for p in pipes}, names)
    for p in pipes:
        p["target"] = p["name"] in targets
    tgt = [p for p in pipes if p["target"] and p["exposed_m"] > 0]
    tgt_exposed = sum(p["exposed_m"] for p in tgt)
    limit = opt.time_limit(scenario)
    phases = run.phases_seen
    detail = (f"simulated-time limit of {limit:g} s reached in phase {phases[-1] if phases else '?'}"
              if run.outcome == "time limit" else run.error if run.outcome == "error" else None)
    judged = judge_outcome(run.outcome, failsafe, pipes, targets, run.mission_reason(), detail)
    track_off, track_off_mean = tracking_offset(world, run.path, scenario.mission.standoff)
    nav_rms, nav_max = nav_error(run.path)
    insp_off = inspection_offset(world, run.path)
    t = run.timers
    metrics: dict[str, Any] = {
        "sim_time_s": round(sim_time, 2),
        "wall_time_s": round(wall, 3),
        "realtime_factor": round(sim_time / wall, 1) if wall > 0 else None,
        "energy_used_wh": round(energy, 3) if energy is not None else None,
        "battery_end_pct": round(backend.fuel_level() or 0.0, 2),
        "mission_time_s": round(run.mission_time if run.mission_time is not None else sim_time, 2),
        "pipe_length_exposed_m": round(exposed, 2),
        "pipe_length_detected_m": round(detected_length(world, true_pos), 2),
        "pipe_length_imaged_m": round(imaged, 2),
        "imaged_fraction": round(imaged / exposed, 4) if exposed > 0 else None,
        "target_pipes": targets,
        "target_imaged_fraction": round(sum(p["imaged_m"] for p in tgt) / tgt_exposed, 4) if tgt_exposed else None,
        "target_imaged_min_fraction": min((p["imaged_fraction"] for p in tgt), default=None),
        "track_rms_m": _round(rms, 3),
        "track_rms_true_frame_m": _round(rms_true, 3),
        "tracking_offset_rms_m": _round(track_off, 3),
        "tracking_offset_mean_m": _round(track_off_mean, 3),
        "inspection_offset_rms_m": _round(insp_off, 3),
        "nav_error_rms_m": _round(nav_rms, 3),
        "nav_error_max_m": _round(nav_max, 3),
        "pipes": pipes,
        "ended_surfaced_station_keeping": bool(ended),
        "failsafe": failsafe,
        "outcome": judged.outcome,
        "outcome_reason": judged.reason,
        "phases": phases,
        # The phases over time, a GPS pop-up its own segment (whichever phase it flew in).
        "phase_timeline": [[s.value, round(s.t0, 2), round(s.t1, 2)] for s in run.phase_timeline],
        "phase_durations_s": timeline.durations(run.phase_timeline),
        "stored_positions": int(len(positions)),
        "detections": len(run.perception.all_detections),
        "ticks": ticks,
        "perception": opt.perception,
        "detector_model": _detector_model(run.perception),
        "plan": opt.plan,
        "seed": opt.seed,
        "nav_error_end_m": round(math.hypot(est.north - truth.north, est.east - truth.east), 2) if est and truth else None,
        "wall_breakdown_s": {"backend": round(t.backend, 3), "perception": round(t.perception, 3),
                              "camera": round(t.camera, 3), "tree": round(t.tree, 3)},
        "error": run.error,
    }
    metrics.update(inspection_passes(run.ctx.inspection_passes, (scenario.current.north, scenario.current.east)))
    metrics.update(run.lag.metrics())
    if run.faults is not None:
        metrics["first_fault_time_s"] = run.faults.first_fault_time()
    monitor = run.monitor
    if monitor is not None:
        a = time.perf_counter()
        metrics["monitor_violations"] = monitor.violation_names()
        metrics.update(monitor.status())
        metrics["monitor_seconds"] = round(time.perf_counter() - a, 3)
        if monitor.errors:
            metrics["monitor_error"] = monitor.errors[0]
    return metrics


def _round(x: float | None, digits: int) -> float | None:
    return round(x, digits) if x is not None else None
