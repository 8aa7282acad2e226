"""An evaluation's ``summary.json``, ``summary.md`` and ``summary.png``, from the results rows alone.

Per run (adaptive mission) the goals are judged from its metrics:
- imaged: every target pipe imaged >= ``Goals.imaged_fraction`` of its exposed length (a scenario
  whose expectation says ``imaged_pipes_min: N``: at least N pipes);
- track: ``track_rms_m`` <= ``Goals.track_rms_m`` (a run that stored nothing fails it);
- ended surfaced in station keeping; no runtime-monitor violation; the expected outcome, if any.
Per scenario and over the suite: the fraction of runs meeting each goal, and mission time against
the predefined plan's on the same scenario.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pipeinspect.campaign.report import _stats

if TYPE_CHECKING:
    from pipeinspect.campaign.evaluate import EvaluateOptions, Goals, SuiteEntry, TaskKey


def metric(row: dict[str, Any], key: str) -> Any:
    """A metric from a results row: its own column, or the JSON of metrics the table has no column for."""
    if row.get(key) is not None:
        return row[key]
    return (row.get("metrics_extra") or {}).get(key)


def judge_run(row: dict[str, Any], goals: Goals, expect_outcome: str | None, imaged_pipes_min: int | None) -> dict[str, Any]:
    pipes = metric(row, "pipes") or []
    targets = [p for p in pipes if p.get("target", True) and (p.get("exposed_m") or 0.0) > 0]
    good = [p for p in pipes if (p.get("imaged_fraction") or 0.0) >= goals.imaged_fraction]
    fractions = sorted(((p.get("imaged_fraction") or 0.0) for p in pipes), reverse=True)
    if imaged_pipes_min is not None:  # judged on the N-th best-imaged pipe
        imaged_ok = len(good) >= imaged_pipes_min
        judged = fractions[imaged_pipes_min - 1] if 0 < imaged_pipes_min <= len(fractions) else None
    else:  # judged on the worst-imaged target pipe
        imaged_ok = bool(targets) and all((p.get("imaged_fraction") or 0.0) >= goals.imaged_fraction for p in targets)
        judged = min(((p.get("imaged_fraction") or 0.0) for p in targets), default=None)
    rms = metric(row, "track_rms_m")
    violations = metric(row, "monitor_violations") or []
    outcome = metric(row, "outcome")
    return {
        "index": row["index"], "status": row["status"], "seed": row.get("run_seed"),
        "outcome": outcome, "outcome_reason": metric(row, "outcome_reason"),
        "target_imaged_min": judged,
        "pipes_imaged": len(good), "pipes": len(pipes),
        "imaged_ok": row["status"] == "ok" and imaged_ok,
        "track_rms_m": rms, "track_ok": rms is not None and rms <= goals.track_rms_m,
        "tracking_offset_rms_m": metric(row, "tracking_offset_rms_m"),
        "inspection_offset_rms_m": metric(row, "inspection_offset_rms_m"),
        "nav_error_rms_m": metric(row, "nav_error_rms_m"),
        "ended_ok": bool(metric(row, "ended_surfaced_station_keeping")),
        "violations": len(violations), "violation_names": sorted({str(v.get("name")) for v in violations}),
        "outcome_ok": expect_outcome is None or outcome == expect_outcome,
        "mission_time_s": metric(row, "mission_time_s"),
        "failure": row.get("failure"), "reproduce": row.get("reproduce"),
    }


def _rate(flags: list[bool]) -> float | None:
    return round(sum(flags) / len(flags), 4) if flags else None


def _mean(values: list[Any]) -> float | None:
    v = [float(x) for x in values if x is not None and math.isfinite(float(x))]
    return round(sum(v) / len(v), 3) if v else None


def _max(values: list[Any]) -> float | None:
    v = [float(x) for x in values if x is not None]
    return round(max(v), 3) if v else None


def summarise(entries: list[SuiteEntry], keys: list[TaskKey], rows: dict[int, dict[str, Any]], opts: EvaluateOptions,
              goals: Goals, wall: float) -> dict[str, Any]:
    scenarios = []
    runs_all: list[dict[str, Any]] = []
    for e in entries:
        mine = [k for k in keys if k.stem == e.stem]
        adaptive = [judge_run(rows[k.index], goals, e.expect.outcome, e.expect.imaged_pipes_min)
                    for k in mine if k.plan == "adaptive" and k.index in rows]
        for r in adaptive:
            r["scenario"] = e.stem
        runs_all += adaptive
        base = [rows[k.index] for k in mine if k.plan == "predefined" and k.index in rows]
        b = base[0] if base else None
        t_adaptive = _mean([r["mission_time_s"] for r in adaptive if r["status"] == "ok"])
        t_base = metric(b, "mission_time_s") if b is not None and b["status"] == "ok" else None
        outcomes: dict[str, int] = {}
        for r in adaptive:
            name = str(r["outcome"] if r["status"] == "ok" else r["status"])
            outcomes[name] = outcomes.get(name, 0) + 1
        scenarios.append({
            "scenario": e.stem, "name": e.scenario.name, "pipes": [p.name for p in e.scenario.pipelines],
            "expect": {"outcome": e.expect.outcome, "imaged_pipes_min": e.expect.imaged_pipes_min},
            "runs": len(adaptive), "expected_runs": sum(1 for k in mine if k.plan == "adaptive"),
            "imaged_ok": _rate([r["imaged_ok"] for r in adaptive]),
            "target_imaged_min": min((r["target_imaged_min"] for r in adaptive if r["target_imaged_min"] is not None),
                                     default=None),
            "target_imaged_mean": _mean([r["target_imaged_min"] for r in adaptive]),
            "track_ok": _rate([r["track_ok"] for r in adaptive]),
            "track_rms_mean_m": _mean([r["track_rms_m"] for r in adaptive]),
            "track_rms_max_m": _max([r["track_rms_m"] for r in adaptive]),
            "tracking_offset_rms_mean_m": _mean([r["tracking_offset_rms_m"] for r in adaptive]),
            "inspection_offset_rms_mean_m": _mean([r["inspection_offset_rms_m"] for r in adaptive]),
            "nav_error_rms_mean_m": _mean([r["nav_error_rms_m"] for r in adaptive]),
            "ended_ok": _rate([r["ended_ok"] for r in adaptive]),
            "violations": sum(r["violations"] for r in adaptive),
            "outcome_ok": _rate([r["outcome_ok"] for r in adaptive]),
            "outcomes": outcomes,
            "mission_time_mean_s": t_adaptive,
            "predefined": None if b is None else {
                "status": b["status"], "mission_time_s": t_base, "imaged_fraction": metric(b, "imaged_fraction"),
                "outcome": metric(b, "outcome")},
            "time_ratio_vs_predefined": round(t_adaptive / t_base, 3) if t_adaptive and t_base else None,
            "runs_detail": adaptive,
        })
    imaged_rate = _rate([r["imaged_ok"] for r in runs_all])
    track_rate = _rate([r["track_ok"] for r in runs_all])
    ended_rate = _rate([r["ended_ok"] for r in runs_all])
    violations = sum(r["violations"] for r in runs_all)
    crashed = sum(1 for r in rows.values() if r["status"] in ("error", "wall_timeout"))
    verdicts = {
        "imaged": {"goal": f">= {goals.imaged_fraction} of every target pipe in >= {goals.imaged_runs:.0%} of runs",
                   "value": imaged_rate, "met": imaged_rate is not None and imaged_rate >= goals.imaged_runs},
        "track_rms": {"goal": f"track_rms_m <= {goals.track_rms_m} m in every run", "value": track_rate,
                      "met": track_rate == 1.0},
        "ended_surfaced_station_keeping": {"goal": f"{goals.ended_runs:.0%} of runs", "value": ended_rate,
                                           "met": ended_rate is not None and ended_rate >= goals.ended_runs},
        "monitor_violations": {"goal": f"{goals.monitor_violations}", "value": violations,
                               "met": violations <= goals.monitor_violations},
        "expected_outcome": {"goal": "scenarios with an expected outcome end with it",
                             "value": _rate([r["outcome_ok"] for r in runs_all]),
                             "met": all(r["outcome_ok"] for r in runs_all)},
    }
    ratios = [s["time_ratio_vs_predefined"] for s in scenarios if s["time_ratio_vs_predefined"] is not None]
    return {
        "suite": str(opts.suite), "perception": opts.perception, "seeds": opts.seeds, "max_time": opts.max_time,
        "detector_model": str(opts.detector_model) if opts.detector_model else None,
        "engine": opts.engine, "workers": opts.workers, "wall_s": round(wall, 1),
        "tasks": len(keys), "finished": len(rows), "complete": len(rows) == len(keys), "crashed": crashed,
        "runs": len(runs_all), "goal_values": asdict(goals), "goals": verdicts, "all_goals_met": all(v["met"] for v in verdicts.values()),
        "time_ratio_vs_predefined": _stats(ratios), "scenarios": scenarios,
    }


def _f(x: Any, digits: int = 2) -> str:
    return "–" if x is None else f"{x:.{digits}f}" if isinstance(x, float) else str(x)


def markdown(s: dict[str, Any]) -> str:
    lines = [f"# Evaluation of {s['suite']}", "",
             f"{s['runs']} mission runs ({s['seeds']} seed(s) per scenario, perception {s['perception']}"
             + (f", model {s['detector_model']}" if s.get("detector_model") else "")
             + (f", max time {s['max_time']:g} s" if s["max_time"] else "") + f"), {s['finished']}/{s['tasks']} "
             f"tasks finished (baseline included), {s['crashed']} crashed, {s['wall_s']} s wall (this session).", "",
             "| goal | target | value | met |", "|---|---|---|---|"]
    for name, v in s["goals"].items():
        lines.append(f"| {name} | {v['goal']} | {_f(v['value'], 3)} | {'yes' if v['met'] else '**no**'} |")
    lines += ["", "Per scenario (adaptive mission; imaged = the worst target pipe's imaged fraction, or the N-th best "
              "pipe's where the scenario expects N; times in s; "
              "ratio = adaptive / predefined mission time):", "",
              "| scenario | runs | imaged ≥ goal | imaged min / mean | track RMS mean / max (m) | tracking offset RMS (m) "
              "| inspection offset RMS (m) | nav error RMS (m) | surfaced + SK | violations | outcomes | mission time "
              "| predefined time (imaged) | ratio |",
              "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for c in s["scenarios"]:
        pre = c["predefined"] or {}
        outcomes = ", ".join(f"{k} {v}" for k, v in sorted(c["outcomes"].items()))
        exp = f" (expect {c['expect']['outcome']})" if c["expect"]["outcome"] else ""
        lines.append(
            f"| {c['scenario']}{exp} | {c['runs']}/{c['expected_runs']} | {_f(c['imaged_ok'])} | "
            f"{_f(c['target_imaged_min'], 3)} / {_f(c['target_imaged_mean'], 3)} | "
            f"{_f(c['track_rms_mean_m'])} / {_f(c['track_rms_max_m'])} | {_f(c['tracking_offset_rms_mean_m'])} | "
            f"{_f(c['inspection_offset_rms_mean_m'])} | {_f(c['nav_error_rms_mean_m'])} | {_f(c['ended_ok'])} | "
            f"{c['violations']} | {outcomes} | {_f(c['mission_time_mean_s'], 0)} | "
            f"{_f(pre.get('mission_time_s'), 0)} ({_f(pre.get('imaged_fraction'), 3)}) | "
            f"{_f(c['time_ratio_vs_predefined'], 3)} |")
    failing = [(c["scenario"], r) for c in s["scenarios"] for r in c["runs_detail"]
               if not (r["imaged_ok"] and r["track_ok"] and r["ended_ok"] and not r["violations"] and r["outcome_ok"])]
    if failing:
        lines += ["", "## Runs missing a goal", ""]
        for stem, r in failing:
            why = []
            if r["status"] != "ok":
                why.append(f"{r['status']}: {r['failure']}")
            if not r["imaged_ok"]:
                why.append(f"imaged {_f(r['target_imaged_min'], 3)} ({r['pipes_imaged']}/{r['pipes']} pipes ≥ goal)")
            if not r["track_ok"]:
                why.append(f"track RMS {_f(r['track_rms_m'])} m")
            if not r["ended_ok"]:
                why.append("not ended surfaced in station keeping")
            if r["violations"]:
                why.append(f"monitor: {', '.join(r['violation_names'])}")
            if not r["outcome_ok"]:
                why.append(f"outcome {r['outcome']} not the expected one")
            reason = f" — {r['outcome_reason']}" if r.get("outcome_reason") else ""
            lines += [f"- {stem} seed {r['seed']}: outcome {r['outcome']}{reason}; {'; '.join(why)}",
                      f"  `{r['reproduce']}`"]
    lines += ["", "![summary](summary.png)"]
    return "\n".join(lines) + "\n"


def plot(s: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    names = [c["scenario"] for c in s["scenarios"]]
    y = list(range(len(names)))
    fig, axes = plt.subplots(1, 3, figsize=(15, 0.45 * len(names) + 2.0), sharey=True)
    g = s["goal_values"]
    panels = [("target_imaged_min", "imaged fraction, worst target pipe", g["imaged_fraction"]),
              ("track_rms_m", "track RMS (m), stored vs true pipe", g["track_rms_m"])]
    for ax, (key, label, goal) in zip(axes[:2], panels, strict=True):
        for i, c in enumerate(s["scenarios"]):
            vals = [r[key] for r in c["runs_detail"] if r[key] is not None]
            colours = ["#2ca02c" if (r["imaged_ok"] if key == "target_imaged_min" else r["track_ok"]) else "#d62728"
                       for r in c["runs_detail"] if r[key] is not None]
            ax.scatter(vals, [i] * len(vals), c=colours, s=28, zorder=3)
        ax.axvline(goal, color="k", ls="--", lw=1, label=f"goal {goal}")
        values = [r[key] for c in s["scenarios"] for r in c["runs_detail"] if r[key] is not None]
        if key == "track_rms_m":  # metres to a hundred metres (drift): linear to 2 m, logarithmic beyond
            ax.set_xscale("symlog", linthresh=2.0)
            right = max([goal * 1.3, *values]) * 1.1
            ax.set_xlim(0.0, right)
            ax.set_xticks([t for t in (0.0, 0.5, 1.0, 1.5, 2.0, 5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0) if t <= right])
            ax.xaxis.set_major_formatter(matplotlib.ticker.FormatStrFormatter("%g"))
        else:  # most runs sit at 0.98-1.0: start the axis just below the worst one, not at 0
            ax.set_xlim(min([goal - 0.05, *values]) - 0.02, 1.005)
        ax.set_xlabel(label)
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8, loc="lower left")
    ratios = [c["time_ratio_vs_predefined"] or 0.0 for c in s["scenarios"]]
    axes[2].barh(y, ratios, color="#3a7ca5")
    axes[2].axvline(1.0, color="k", ls="--", lw=1)
    axes[2].set_xlabel("mission time / predefined plan's")
    axes[2].grid(alpha=0.3)
    axes[0].set_yticks(y, names, fontsize=8)
    axes[0].invert_yaxis()
    fig.suptitle(f"{s['suite']}: {s['runs']} runs, perception {s['perception']} (green: goal met, red: missed)")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)


def write_evaluation(out: Path, entries: list[SuiteEntry], keys: list[TaskKey], rows: dict[int, dict[str, Any]],
                     opts: EvaluateOptions, goals: Goals, wall: float) -> dict[str, Any]:
    summary = summarise(entries, keys, rows, opts, goals, wall)
    try:
        plot(summary, out / "summary.png")
    except Exception as err:  # noqa: BLE001 - the plot is a convenience; the numbers must still be written
        summary["plot_error"] = f"{type(err).__name__}: {err}"
    (out / "summary.json").write_text(json.dumps(summary, indent=2))
    (out / "summary.md").write_text(markdown(summary))
    return summary
