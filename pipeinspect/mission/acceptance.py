"""Acceptance flights: the mission tree flown in the built-in simulator on short scenarios, each
checked against what the mission must achieve there.

Model checking proves the tree's logic on the leaves' abstractions, and the conformance check
holds every leaf to its abstraction; neither sees *how well* a leaf flies (how far a correction
moves the route, where a search ring lies, which way a turnabout comes round). A bug there
leaves every property true and the pipe unimaged. These flights are where ``pipeinspect verify``
sees it: a straight pipe under navigation drift with a buried stretch (survey, tracking, local
search, both ends, GPS pop-up, inspection), a 100° bend past which the second leg is buried (the
inspection's turnabout, the search on round the bend), and a battery lost while tracking (the
fail-safe surfaces where the vehicle is and keeps station). Oracle perception, no camera images:
about a second of CPU each. The bounds leave a wide margin over what the mission does on them
(imaged 0.999, track RMS 0.2–0.5 m, passes 1.1–1.6× their straight-line time), so a change that
flies a little differently passes and one that breaks a behaviour does not.
"""

from __future__ import annotations

import math
import tempfile
import traceback
from collections.abc import Callable
from pathlib import Path
from typing import Any

from pipeinspect import resources
from pipeinspect.verification.code_check import FlightResult

FOLDER = "acceptance"
SEED = 1
MIN_IMAGED = 0.95  # of the exposed pipe
MAX_TRACK_RMS = 1.5  # m: the stored positions against the pipe
MAX_PASS_RATIO = 3.0  # inspection pass time / its route flown straight
FAILSAFE_WITHIN = 120.0  # s from the fault to the fail-safe's end state
# m the vehicle may end from where the fail-safe fired: the surfacing Goto runs straight ahead far
# enough for the climb (~55 m from 20 m depth), then station keeping holds it within 20 m
FAILSAFE_DRIFT = 100.0


def _completes(m: dict[str, Any], run: Any) -> list[str]:
    """A pipe mission: completed, the pipe imaged and tracked, a sane pass, surfaced in station keeping."""
    out = []
    if m["outcome"] != "completed":
        out.append(f"outcome {m['outcome']} ({m.get('outcome_reason') or m.get('error')}), expected completed")
    if (m.get("target_imaged_min_fraction") or 0.0) < MIN_IMAGED:
        out.append(f"imaged {m.get('target_imaged_min_fraction') or 0.0:.3f} of the pipe, expected >= {MIN_IMAGED}")
    rms = m.get("track_rms_m")
    if rms is None or rms > MAX_TRACK_RMS:
        out.append(f"track RMS {rms} m, expected <= {MAX_TRACK_RMS} m")
    for k, p in enumerate(m.get("inspection_passes") or []):
        ratio = p["pass_s"] / max(p["straight_line_s"], 1e-9)
        if ratio > MAX_PASS_RATIO:
            out.append(f"inspection pass {k + 1} took {ratio:.1f}x its straight-line time, expected <= {MAX_PASS_RATIO}")
    return out


def _fails_safe(m: dict[str, Any], run: Any) -> list[str]:
    """A battery lost while tracking: the battery fail-safe, soon, ending surfaced near where it fired."""
    out = []
    if m["outcome"] != "failsafe" or m.get("failsafe") != "battery_low":
        out.append(f"outcome {m['outcome']} (fail-safe {m.get('failsafe')}), expected the battery_low fail-safe")
        return out
    fault = m.get("first_fault_time_s") or 0.0
    if m["mission_time_s"] is None or m["mission_time_s"] > fault + FAILSAFE_WITHIN:
        out.append(f"the fail-safe ended at {m['mission_time_s']} s, expected within {FAILSAFE_WITHIN:.0f} s of the "
                   f"fault at {fault:.0f} s")
    fired = next((p for p in run.path if p.t >= fault), None)
    if fired is not None and run.path:
        moved = math.hypot(run.path[-1].north - fired.north, run.path[-1].east - fired.east)
        if moved > FAILSAFE_DRIFT:
            out.append(f"the vehicle kept station {moved:.0f} m from where the fail-safe fired, expected <= "
                       f"{FAILSAFE_DRIFT:.0f} m")
    return out


FLIGHTS: dict[str, Callable[[dict[str, Any], Any], list[str]]] = {
    "straight_drift": _completes,
    "sharp_bend": _completes,
    "battery_low": _fails_safe,
}


def fly(name: str, seed: int = SEED) -> FlightResult:
    """One acceptance flight: its scenario flown to the end, then its checks (never raises)."""
    from pipeinspect.config import load_scenario
    from pipeinspect.mission.run import MissionRun, RunOptions

    result = FlightResult(name)
    try:
        scenario = load_scenario(resources.data_path("scenarios", FOLDER, f"{name}.yaml"))
        with tempfile.TemporaryDirectory(prefix="pipeinspect-flight-") as tmp:
            run = MissionRun(scenario, RunOptions(seed=seed, out=Path(tmp), perception="oracle", images=False,
                                                  progress=False, plots=False, report=False))
            m = run.run()
    except Exception:  # a leaf that raises outside the tree's own guard, a broken build: the flight failed
        result.problems.append("raised: " + traceback.format_exc().strip().splitlines()[-1])
        return result
    result.summary = {k: m.get(k) for k in ("outcome", "mission_time_s", "target_imaged_min_fraction", "track_rms_m")}
    if m.get("error"):
        result.problems.append(f"error: {m['error']}")
    if m.get("monitor_violations"):
        result.problems.append(f"runtime monitor: {', '.join(map(str, m['monitor_violations']))} violated")
    if not m.get("ended_surfaced_station_keeping"):
        result.problems.append("did not end surfaced in station keeping")
    result.problems += FLIGHTS[name](m, run)
    return result


def acceptance_flights(seed: int = SEED) -> list[FlightResult]:
    """Every acceptance flight of the mission, in order."""
    return [fly(name, seed) for name in FLIGHTS]
