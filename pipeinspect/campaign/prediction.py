"""Predicting campaigns: ``pipeinspect verify --probabilistic`` and ``campaign --calibrate``.

Rates come from a scenario (:func:`~pipeinspect.mission.rates.rates_from_scenario`), from a
campaign spec (the scenario-derived rates averaged over runs drawn from it, faults included),
and optionally from a calibration file measured on a flown campaign (``pipeinspect campaign …
--calibrate``). A calibration measured on campaign A predicts campaign B by *transfer*: every
measured rate is scaled by how B's derived rate differs from A's.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from collections.abc import Sequence
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from pipeinspect import resources
from pipeinspect.campaign.prediction_options import PCTL, configure  # noqa: F401 (configure: re-exported)
from pipeinspect.campaign.runner import load_base
from pipeinspect.campaign.sampling import draw_run
from pipeinspect.campaign.spec import load_spec
from pipeinspect.config.loader import ConfigError, deep_merge, load_scenario, scenario_from_dict
from pipeinspect.config.scenario import Scenario
from pipeinspect.config.strict_yaml import load_yaml_file
from pipeinspect.mission.rates import MISSION_SHAPE, rates_from_scenario
from pipeinspect.verification.probabilistic import (
    Chain,
    PctlFile,
    ProbabilisticReport,
    Rates,
    check,
    load_pctl,
)

SUMMARY = ("p_completed", "p_success", "p_failsafe", "e_time_s")


def average_rates(rates: Sequence[Rates]) -> Rates:
    """The chain-wise mean of several rate sets (same structure: all derived by one function)."""
    if not rates:
        raise ValueError("no rates to average")
    first = rates[0]
    inputs: dict[str, dict[str, Chain]] = {}
    for name, table in first.inputs.items():
        inputs[name] = {}
        for ctx in table:
            chains = [r.inputs.get(name, {}).get(ctx) for r in rates]
            got = [c for c in chains if c is not None]
            inputs[name][ctx] = Chain(float(np.mean([c.rise for c in got])), float(np.mean([c.stay for c in got])))
    outcomes = {leaf: {s: float(np.mean([r.outcomes.get(leaf, {}).get(s, w) for r in rates])) for s, w in table.items()}
                for leaf, table in first.outcomes.items()}
    power = {ctx: float(np.mean([r.power_w.get(ctx, w) for r in rates])) for ctx, w in first.power_w.items()}
    return replace(first, inputs=inputs, outcomes=outcomes, power_w=power,
                   gap_fraction=float(np.mean([r.gap_fraction for r in rates])),
                   gap_redetect=float(np.mean([r.gap_redetect for r in rates])),
                   end_redetect=float(np.mean([r.end_redetect for r in rates])),
                   source=f"mean of {len(rates)} draws ({first.source})")


def _scaled(measured: float, base: float, new: float) -> float:
    """``measured`` × new/base for a probability; where the base is 0 the new prior stands."""
    if base <= 0.0:
        return new
    return min(max(measured * new / base, 0.0), 1.0)


def transfer(calibrated: Rates, derived_from: Rates, derived_to: Rates) -> Rates:
    """Calibrated rates of campaign A carried to campaign B (scaled by B's derived / A's derived)."""
    # an input the calibration never saw (the tree gained it since) keeps the new derived rates
    inputs: dict[str, dict[str, Chain]] = {n: dict(t) for n, t in derived_to.inputs.items() if n not in calibrated.inputs}
    for name, table in calibrated.inputs.items():
        inputs[name] = {}
        for ctx, ch in table.items():
            phase, status, rev = (ctx.split("/") + ["*", "*", "*"])[:3]
            a = derived_from.chain(name, phase, status, rev == "1") or ch
            b = derived_to.chain(name, phase, status, rev == "1") or ch
            stay = 1.0 - _scaled(1.0 - ch.stay, 1.0 - a.stay, 1.0 - b.stay)
            inputs[name][ctx] = Chain(_scaled(ch.rise, a.rise, b.rise), stay)
    return replace(
        calibrated, inputs=inputs, outcomes={**derived_to.outcomes, **calibrated.outcomes},
        gap_fraction=_scaled(calibrated.gap_fraction, derived_from.gap_fraction, derived_to.gap_fraction),
        gap_redetect=_scaled(calibrated.gap_redetect, derived_from.gap_redetect, derived_to.gap_redetect),
        source=f"{calibrated.source}, transferred to {derived_to.source}",
    )


FAULTS = ("battery_drop", "sonar_dropout", "restricted_zone")
MIN_CLASS_RUNS = 10  # runs of one fault class before its own calibration is used


def fault_class(kinds: Sequence[str] | str | None) -> str:
    """A run's fault class: the sorted fault kinds it had, '+'-joined ('none' without faults)."""
    if isinstance(kinds, str) or kinds is None:
        kinds = [k for k in str(kinds or "").split(";") if k]
    return "+".join(sorted(set(kinds))) or "none"


def class_probabilities(spec: Any) -> dict[str, float]:
    """The probability of each fault class: the spec draws each fault independently."""
    f = spec.faults
    probs = {"battery_drop": f.battery_drop.probability, "sonar_dropout": f.sonar_dropout.probability,
             "restricted_zone": f.restricted_zone.probability}
    out: dict[str, float] = {}
    for mask in range(1 << len(FAULTS)):
        kinds = [k for i, k in enumerate(FAULTS) if mask >> i & 1]
        p = 1.0
        for i, k in enumerate(FAULTS):
            p *= probs[k] if mask >> i & 1 else 1.0 - probs[k]
        if p > 0.0:
            out[fault_class(kinds)] = p
    return out


def derived_classes(spec_path: str | Path, draws: int) -> dict[str, Rates]:
    """Scenario-derived rates per fault class, averaged over runs drawn from the spec."""
    spec_path = resources.find("campaigns", spec_path)
    spec = load_spec(spec_path)
    base = load_base(spec, spec_path)
    groups: dict[str, list[Rates]] = {}
    for i in range(draws):
        drawn = draw_run(spec, base, i, spec.seed)
        try:
            scenario = scenario_from_dict(drawn.scenario, f"run {i}")
        except ConfigError:
            continue
        groups.setdefault(fault_class(drawn.params.get("fault_kinds")), []).append(rates_from_scenario(scenario))
    if not groups:
        raise ConfigError(f"{spec_path}: no valid scenario could be drawn")
    return {c: replace(average_rates(r), source=f"{Path(spec_path).name} [{c}] ({len(r)} draws)")
            for c, r in groups.items()}


def campaign_rates(spec_path: str | Path, draws: int = 40) -> Rates:
    """One rate set for a whole campaign (every draw averaged): for sweeps, not for predictions."""
    classes = derived_classes(spec_path, draws)
    return replace(average_rates(list(classes.values())), source=f"campaign {Path(spec_path).name}")


@dataclass
class Calibration:
    """Rates measured on a flown campaign, per fault class (with how many runs each came from)."""

    spec: str
    classes: dict[str, Rates]
    runs: dict[str, int]
    # P(imaged >= the campaign's threshold | completed): imaging quality is outside the tree's abstraction
    imaging: dict[str, float] = field(default_factory=dict)

    def write(self, path: str | Path) -> None:
        data = {"spec": self.spec, "runs": self.runs, "imaging": self.imaging,
                "classes": {c: r.to_dict() for c, r in self.classes.items()}}
        Path(path).write_text(yaml.safe_dump(data, sort_keys=False))

    @classmethod
    def load(cls, path: str | Path) -> Calibration:
        p = Path(path)
        data = load_yaml_file(p, "calibration file")
        if not isinstance(data, dict) or not isinstance(data.get("classes"), dict):
            raise ConfigError(f"{p}: a calibration file has 'spec', 'runs' and 'classes' (from campaign --calibrate)")
        try:
            classes = {str(c): Rates.from_dict(r, f"{p}: classes.{c}") for c, r in data["classes"].items()}
        except ValueError as err:
            raise ConfigError(str(err)) from None
        return cls(str(data.get("spec", "")), classes, {str(k): int(v) for k, v in dict(data.get("runs", {})).items()},
                   {str(k): float(v) for k, v in dict(data.get("imaging", {})).items()})


def predict(model: Any, pctl: PctlFile, spec_path: str | Path, draws: int,
            calibration: Calibration | None = None) -> dict[str, Any]:
    """Every property's value for a campaign: the fault-class mixture of the model's values.

    With a calibration measured on campaign A, each class uses A's measured rates for that class
    (or A's fault-free rates where A flew too few runs of it), transferred to this spec by the
    ratio of derived rates; without one, the derived rates alone.
    """
    spec = load_spec(resources.find("campaigns", spec_path))
    weights = class_probabilities(spec)
    derived = derived_classes(spec_path, draws)
    derived_a = derived_classes(calibration.spec, draws) if calibration else {}
    values: dict[str, float] = {}
    per_class: dict[str, dict[str, float]] = {}
    mass = sum(w for c, w in weights.items() if c in derived)
    for c, w in weights.items():
        if c not in derived:
            continue
        rates = derived[c]
        key = None
        if calibration is not None:
            own = calibration.runs.get(c, 0) >= MIN_CLASS_RUNS and c in calibration.classes and c in derived_a
            key = c if own else "none"
            if key in calibration.classes and key in derived_a:
                rates = transfer(calibration.classes[key], derived_a[key], derived[c])
        rep = check(model, MISSION_SHAPE, rates, pctl)
        got = {r.name: r.value for r in rep.results}
        if key is not None and key in calibration.imaging and "p_completed" in got:  # type: ignore[union-attr]
            got["p_success"] = got["p_completed"] * calibration.imaging[key]  # type: ignore[union-attr]
        per_class[c] = {"weight": w / mass, **got}
        for name, value in got.items():
            values[name] = values.get(name, 0.0) + w / mass * value
    return {"spec": str(spec_path), "calibration": calibration.spec if calibration else None,
            "values": values, "classes": per_class}


@dataclass
class Sweep:
    path: str
    values: list[float]


def parse_sweep(text: str) -> Sweep:
    """``section.field=LOW:HIGH:STEP`` (a scenario field) → the values to try."""
    name, eq, rng = text.partition("=")
    parts = rng.split(":")
    try:
        low, high, step = (float(x) for x in parts)
    except ValueError:
        raise ConfigError(f"--sweep: expected 'section.field=LOW:HIGH:STEP', got {text!r}") from None
    if not name or not eq or not all(math.isfinite(v) for v in (low, high, step)) or step <= 0 or high < low:
        raise ConfigError(f"--sweep: expected 'section.field=LOW:HIGH:STEP' with STEP > 0 and HIGH >= LOW, got {text!r}")
    n = int(math.floor((high - low) / step + 1e-9)) + 1
    if n > 200:
        raise ConfigError(f"--sweep: {n} values; at most 200")
    return Sweep(name.strip(), [round(low + k * step, 9) for k in range(n)])


def with_field(scenario: Scenario, path: str, value: float) -> Scenario:
    keys = path.split(".")
    patch: dict[str, Any] = {keys[-1]: value}
    for k in reversed(keys[:-1]):
        patch = {k: patch}
    return scenario_from_dict(deep_merge(scenario.model_dump(mode="json"), patch), f"--sweep {path}={value}")


def _model() -> Any:
    from pipeinspect.mission.verification_model import mission_tree_and_environment
    from pipeinspect.verification.model import build_model

    root, env, _ = mission_tree_and_environment()
    return build_model(root, env)


def _rates(args: argparse.Namespace, scenario: Scenario | None) -> Rates:
    if scenario is None:
        scenario = load_scenario(resources.scenario("default"))
    if args.rates:
        return load_rates_file(args.rates)
    return rates_from_scenario(scenario)


def run(args: argparse.Namespace) -> int:
    try:
        pctl: PctlFile = load_pctl(args.pctl or PCTL)
        scenario = load_scenario(resources.find("scenarios", args.scenario)) if args.scenario else None
        if args.calibration and not args.campaign:  # it calibrates a campaign's prediction: alone it would be ignored
            raise ConfigError("--calibration: applies with --campaign SPEC only (the rates of the plain check come "
                              "from --scenario or --rates)")
        model = _model()
        if args.sweep:
            return _sweep(args, model, pctl, scenario)
        if args.campaign:
            calibration = Calibration.load(args.calibration) if args.calibration else None
            result = predict(model, pctl, args.campaign, args.draws, calibration)
            print(json.dumps(result, indent=2) if args.json else _prediction_text(result))
            return 0
        report = check(model, MISSION_SHAPE, _rates(args, scenario), pctl)
    except (ConfigError, ValueError, OSError, RuntimeError) as err:
        print(f"error: {err}", file=sys.stderr)
        return 2
    if args.json:
        print(json.dumps(report.to_json(), indent=2))
    else:
        _print(report)
    return 0


def _prediction_text(result: dict[str, Any]) -> str:
    lines = [f"campaign {result['spec']}" + (f", calibrated on {result['calibration']}" if result["calibration"] else "")]
    lines += [f"  {k}: {v:.4g}" for k, v in result["values"].items()]
    lines.append("  by fault class (weight: P(completed), P(failsafe), E[time] s):")
    for c, v in result["classes"].items():
        lines.append(f"    {c}: {v['weight']:.3f}: {v.get('p_completed', float('nan')):.3f}, "
                     f"{v.get('p_failsafe', float('nan')):.3f}, {v.get('e_time_s', float('nan')):.0f}")
    return "\n".join(lines)


def _print(report: ProbabilisticReport) -> None:
    from rich.console import Console
    from rich.table import Table

    table = Table(title=f"probabilistic verification: {report.states} states, {report.transitions} transitions "
                        f"(from {report.model_states} model states), {report.seconds:.2f} s; rates: {report.rates_source}")
    for col in ("property", "value", "seconds"):
        table.add_column(col)
    for r in report.results:
        table.add_row(f"{r.name}: {r.text}", f"{r.value:.4g}", f"{r.seconds:.3f}")
    Console(width=160).print(table)


def _sweep(args: argparse.Namespace, model: Any, pctl: PctlFile, scenario: Scenario | None) -> int:
    sweep = parse_sweep(args.sweep)
    base = scenario or load_scenario(resources.scenario("default"))
    rows = []
    calibrated = Rates.load(args.rates) if args.rates else None
    base_rates = rates_from_scenario(base)
    for v in sweep.values:
        derived = rates_from_scenario(with_field(base, sweep.path, v))
        rates = transfer(calibrated, base_rates, derived) if calibrated is not None else derived
        rep = check(model, MISSION_SHAPE, rates, pctl)
        rows.append({sweep.path: v, **{r.name: r.value for r in rep.results}})
    out = Path(args.out) if args.out else None
    if out is not None:
        out.mkdir(parents=True, exist_ok=True)
        (out / "sweep.json").write_text(json.dumps(rows, indent=2))
        plot_sweep(rows, sweep.path, out / "sweep.png")
    if args.json:
        print(json.dumps(rows, indent=2))
    else:
        names = [k for k in rows[0] if k != sweep.path]
        print("\t".join([sweep.path, *names]))
        for r in rows:
            print("\t".join([f"{r[sweep.path]:g}", *(f"{r[k]:.4g}" for k in names)]))
        if out is not None:
            print(f"plot: {out / 'sweep.png'}")
    return 0


def plot_sweep(rows: list[dict[str, float]], param: str, path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    x = [r[param] for r in rows]
    fig, ax = plt.subplots(figsize=(7, 4))
    for name, style in (("p_success", "-"), ("p_completed", "--"), ("p_partial", ":")):
        if name in rows[0]:
            ax.plot(x, [r[name] for r in rows], style, label=name.replace("p_", "P(") + ")")
    ax.set_xlabel(param)
    ax.set_ylabel("probability")
    ax.set_ylim(0, 1.02)
    ax.grid(alpha=0.3)
    if "e_time_s" in rows[0]:
        ax2 = ax.twinx()
        ax2.plot(x, [r["e_time_s"] for r in rows], "k-.", alpha=0.6, label="E[time] (s)")
        ax2.set_ylabel("expected mission time (s)")
        ax2.legend(loc="lower right")
    ax.legend(loc="lower left")
    ax.set_title(f"mission success vs {param} (Storm, probabilistic model of the tree)")
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


def calibrate_campaign(spec_path: Path, out: Path, runs: int, draws: int = 200) -> Calibration:
    """Rates measured from the tree logs of a finished campaign, per fault class (prior: the spec's
    derived rates for that class)."""
    from pipeinspect.campaign.results import read_results
    from pipeinspect.mission.rates import calibrate
    from pipeinspect.mission.verification_model import mission_environment

    rows = {int(r["index"]): r for r in read_results(out / "results.csv") if r.get("status") == "ok"}
    by_class: dict[str, list[Path]] = {}
    for i, row in rows.items():
        log = out / "runs" / str(i) / "tree_log.jsonl"
        if i < runs and log.exists():
            by_class.setdefault(fault_class(row.get("p_fault_kinds")), []).append(log)
    if not by_class:
        raise ConfigError(f"{out}: no tree_log.jsonl in runs/*/: nothing to calibrate from")
    priors = derived_classes(spec_path, draws)
    env = [e.name for e in mission_environment()]
    classes, counts, imaging = {}, {}, {}
    for c, logs in by_class.items():
        prior = priors.get(c) or priors.get("none") or next(iter(priors.values()))
        classes[c] = calibrate(logs, prior, env, prior.outcomes)
        counts[c] = len(logs)
        done = [r for r in rows.values() if fault_class(r.get("p_fault_kinds")) == c
                and r.get("outcome") in ("completed", "partial") and not r.get("failsafe")
                and "inspect" in (r.get("phases") or [])]
        if done:
            imaging[c] = sum(1 for r in done if r.get("success")) / len(done)
    return Calibration(str(spec_path), classes, counts, imaging)


def load_rates_file(path: str | Path) -> Rates:
    try:
        return Rates.load(path)
    except ValueError as err:
        raise ConfigError(str(err)) from None


def dump(rates: Rates) -> str:
    return yaml.safe_dump(rates.to_dict(), sort_keys=False)
