"""Probabilistic verification: time and memory of the mission's Markov model, and predictions vs campaigns.

    python bench/bench_probabilistic.py
    python bench/bench_probabilistic.py --calibration CALIBRATION.yaml \\
        --campaign DIR_A campaigns/default.yaml --campaign DIR_B campaigns/harsh.yaml

The first form times `verify --probabilistic` on the mission (model + every property of
properties/mission.pctl). The second compares, for each finished campaign folder, the predicted
P(completed), P(success), P(failsafe) and E[mission time] with the measured values and their 95 %
intervals (Wilson for proportions, normal for the mean). The calibration's rates (per fault
class) are transferred to each spec; 'prior only' is the prediction from the specs alone.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import resource
import sys
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

from pipeinspect.campaign.prediction import PCTL, Calibration, _model, predict  # noqa: E402
from pipeinspect.campaign.results import read_results  # noqa: E402
from pipeinspect.config.loader import load_scenario  # noqa: E402
from pipeinspect.mission.rates import MISSION_SHAPE, rates_from_scenario  # noqa: E402
from pipeinspect.verification.probabilistic import PctlFile, check, load_pctl  # noqa: E402


def wilson(k: int, n: int, z: float = 1.96) -> tuple[float, float]:
    if n == 0:
        return (0.0, 1.0)
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def measured(folder: Path) -> dict[str, tuple[float, float, float]]:
    rows = [r for r in read_results(folder / "results.csv") if r.get("status") == "ok"]
    n = len(rows)
    # the tree's own end after an inspection (outcome 'partial' when the imaging fell short)
    completed = sum(1 for r in rows if r.get("outcome") in ("completed", "partial") and not r.get("failsafe")
                    and "inspect" in (r.get("phases") or []))
    success = sum(1 for r in rows if r.get("success") and not r.get("failsafe"))
    failsafe = sum(1 for r in rows if r.get("failsafe"))
    times = [float(r["mission_time_s"]) for r in rows if r.get("mission_time_s") is not None]
    mean = sum(times) / len(times)
    sd = math.sqrt(sum((t - mean) ** 2 for t in times) / max(len(times) - 1, 1))
    half = 1.96 * sd / math.sqrt(len(times))
    out = {}
    for name, k in (("p_completed", completed), ("p_success", success), ("p_failsafe", failsafe)):
        lo, hi = wilson(k, n)
        out[name] = (k / n, lo, hi)
    out["e_time_s"] = (mean, mean - half, mean + half)
    out["runs"] = (float(n), float(n), float(n))
    return out


def compare(pctl: PctlFile) -> None:
    """The model and every PCTL property, with the earlier abstraction (``budgetShort`` a latching
    environment input, never rising here) and with the current one, in this process."""
    from dataclasses import replace

    from bench.bench_verification import legacy_budget_input
    from pipeinspect.mission.verification_model import mission_tree_and_environment
    from pipeinspect.verification.model import build_model
    from pipeinspect.verification.probabilistic import Chain

    rates = rates_from_scenario(load_scenario(ROOT / "scenarios" / "default.yaml"))
    check(_model(), MISSION_SHAPE, rates, pctl)  # imports and first-call costs out of the way
    walls: dict[str, float] = {}
    for label, legacy in (("before: budgetShort input", True), ("after", False)):
        with legacy_budget_input() if legacy else contextlib.nullcontext() as extra:
            t0, cpu0 = time.perf_counter(), time.process_time()
            root, env, _ = mission_tree_and_environment()
            model = build_model(root, (*env, extra) if extra is not None else env)
            r = rates if extra is None else replace(rates, inputs={**rates.inputs, extra.name: {"*/*/*": Chain(0.0, 0.0)}})
            report = check(model, MISSION_SHAPE, r, pctl)
            walls[label] = time.perf_counter() - t0
            print(f"{label}: {report.model_states} model states -> {report.states} DTMC states; "
                  f"{walls[label]:.2f} s wall, {time.process_time() - cpu0:.2f} s CPU; "
                  + ", ".join(f"{x.name} {x.value:.4g}" for x in report.results if x.name in ("p_completed", "e_time_s")))
    print(f"  before/after wall: {walls['before: budgetShort input'] / walls['after']:.1f}x")


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--calibration", help="rates measured on the calibration campaign (campaign --calibrate)")
    ap.add_argument("--campaign", nargs=2, action="append", default=[], metavar=("DIR", "SPEC"))
    ap.add_argument("--draws", type=int, default=200)
    ap.add_argument("--compare", action="store_true",
                    help="before/after in this process: the tree with budgetShort as an environment input, and now")
    args = ap.parse_args()

    pctl = load_pctl(PCTL)
    if args.compare:
        compare(pctl)
        return 0
    for attempt in ("first (imports included)", "second"):
        t0 = time.perf_counter()
        cpu0 = time.process_time()
        model = _model()
        rates = rates_from_scenario(load_scenario(ROOT / "scenarios" / "default.yaml"))
        report = check(model, MISSION_SHAPE, rates, pctl)
        wall, cpu = time.perf_counter() - t0, time.process_time() - cpu0
        rss = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
        print(f"{attempt}: mission model + {len(report.results)} PCTL properties: {wall:.2f} s wall, {cpu:.2f} s CPU "
              f"(target <= 2 s), peak RSS {rss:.0f} MB; {report.model_states} model states -> {report.states} "
              f"DTMC states, {report.transitions} transitions")
    if not args.campaign:
        return 0
    calibration = Calibration.load(args.calibration) if args.calibration else None
    for folder, spec in args.campaign:
        t0 = time.perf_counter()
        pred = predict(model, pctl, spec, args.draws, calibration)
        prior = predict(model, pctl, spec, args.draws, None)
        meas = measured(Path(folder))
        print(f"\n{spec} ({int(meas['runs'][0])} runs in {folder}); calibration: {pred['calibration']}; "
              f"{len(pred['classes'])} fault classes, {time.perf_counter() - t0:.1f} s")
        print(f"{'quantity':<12} {'predicted':>10} {'prior only':>10} {'measured':>10} {'95% interval':>22}  inside")
        for name in ("p_completed", "p_success", "p_failsafe", "e_time_s"):
            value, lo, hi = meas[name]
            p = pred["values"][name]
            inside = "yes" if lo <= p <= hi else "NO"
            print(f"{name:<12} {p:>10.4g} {prior['values'][name]:>10.4g} {value:>10.4g} "
                  f"{f'[{lo:.4g}, {hi:.4g}]':>22}  {inside}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
