"""``pipeinspect evaluate SUITE --seeds N --out DIR``: every scenario of a suite × seed, against the goals.

Built on the campaign engine: the same :class:`RunTask`, worker, engines (local processes or
Ray), results table and progress bar; only what is run (the suite's scenarios, as they are,
plus the predefined plan as a baseline) and how it is judged differ. The output folder is the
evaluation's state, like a campaign's: ``evaluation.json`` (the task list), ``results.csv``,
``runs/<scenario>/<plan>-seed<N>/``; re-running the same command resumes.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import os
import signal
import sys
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pipeinspect.campaign.engines import make_engine
from pipeinspect.campaign.results import ResultsWriter, read_state
from pipeinspect.campaign.worker import RunTask
from pipeinspect.config import flags
from pipeinspect.config.loader import ConfigError, load_scenario
from pipeinspect.config.scenario import Scenario

EXPECT_FILE = "_expect.yaml"  # optional: per-scenario expectations where the default goals do not apply
OUTCOMES = ("completed", "partial", "no_pipeline_found", "failsafe", "time limit", "error")


@dataclass(frozen=True)
class Goals:
    """What a suite run must show (stated once; the report prints them)."""

    imaged_fraction: float = 0.98  # of the exposed length of every target pipe ...
    imaged_runs: float = 0.95  # ... in at least this fraction of the runs
    track_rms_m: float = 1.5  # stored positions vs the true pipe (estimated frame: what a client gets)
    ended_runs: float = 1.0  # end surfaced in station keeping
    monitor_violations: int = 0


@dataclass(frozen=True)
class Expectation:
    """A scenario's own expectation (from ``_expect.yaml``): an outcome, and how many pipes must meet the
    imaged goal when not all can (a battery that cannot cover every pipe)."""

    outcome: str | None = None
    imaged_pipes_min: int | None = None


@dataclass(frozen=True)
class EvaluateOptions:
    suite: Path
    out: Path
    seeds: int = 1
    perception: str = "oracle"
    engine: str = "local"
    workers: int = 2
    address: str | None = None
    max_time: float | None = None
    baseline: bool = True
    run_timeout_s: float = 1800.0
    keep: str = "failed"
    progress: bool = True
    detector_model: Path | None = None  # perception "detector": the ONNX file (None: the packaged default)
    images: bool = False  # render the camera in every run (full fidelity), as a plain ``pipeinspect run`` does


@dataclass(frozen=True)
class SuiteEntry:
    stem: str
    path: Path
    scenario: Scenario
    text: str  # the resolved scenario, as a run folder holds it
    expect: Expectation


def suite_files(suite: Path) -> list[Path]:
    """The scenarios of a suite: a folder's ``*.yaml`` (not ``_*.yaml``), or one scenario file."""
    if suite.is_file():
        return [suite]
    if not suite.is_dir():
        raise ConfigError(f"{suite}: no such suite (expected a folder of scenario YAML files or one scenario file)")
    files = sorted(p for p in suite.glob("*.yaml") if not p.name.startswith("_"))
    if not files:
        raise ConfigError(f"{suite}: no scenario files (*.yaml) in this folder")
    return files


def _expectations(suite: Path, stems: set[str]) -> dict[str, Expectation]:
    path = suite / EXPECT_FILE if suite.is_dir() else suite.parent / EXPECT_FILE
    if not path.exists():
        return {}
    try:
        data = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as err:
        raise ConfigError(f"{path}: not valid YAML: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a mapping scenario-file-stem -> {{outcome, imaged_pipes_min}}")
    out: dict[str, Expectation] = {}
    for stem, spec in data.items():
        if not isinstance(spec, dict) or set(spec) - {"outcome", "imaged_pipes_min"}:
            raise ConfigError(f"{path}: {stem}: expected {{outcome: NAME, imaged_pipes_min: N}} (got {spec!r})")
        if stem not in stems:
            if suite.is_dir():  # a misspelt name would silently drop its expectation
                raise ConfigError(f"{path}: {stem}: no scenario file {stem}.yaml in {suite}")
            continue
        n = spec.get("imaged_pipes_min")
        if n is not None and (not isinstance(n, int) or n < 0):
            raise ConfigError(f"{path}: {stem}.imaged_pipes_min: expected a whole number >= 0 (got {n!r})")
        outcome = spec.get("outcome")
        if outcome is not None and outcome not in OUTCOMES:
            raise ConfigError(f"{path}: {stem}.outcome: expected one of {', '.join(OUTCOMES)} (got {outcome!r})")
        out[str(stem)] = Expectation(outcome, n)
    return out


def load_suite(suite: Path) -> list[SuiteEntry]:
    files = suite_files(suite)
    expect = _expectations(suite, {p.stem for p in files})
    entries = []
    for path in files:
        scenario = load_scenario(path)
        grid = scenario.seabed.grid_file
        if grid and not Path(grid).is_absolute():  # the run folder is elsewhere: make the grid path absolute
            seabed = scenario.seabed.model_copy(update={"grid_file": str((path.parent / grid).resolve())})
            scenario = scenario.model_copy(update={"seabed": seabed})
        if scenario.plan:
            raise ConfigError(f"{path}: a fixed maneuver list ('plan:') has no mission to evaluate")
        text = yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False)
        entries.append(SuiteEntry(path.stem, path, scenario, text, expect.get(path.stem, Expectation())))
    return entries


@dataclass(frozen=True)
class TaskKey:
    index: int
    stem: str
    plan: str
    seed: int

    @property
    def folder(self) -> str:
        return f"{self.stem}/{self.plan}-seed{self.seed}"


def task_keys(entries: list[SuiteEntry], seeds: int, baseline: bool) -> list[TaskKey]:
    """Scenario × seed (1..N) with the adaptive mission; one predefined-plan run per scenario (seed 1:
    a lawnmower's mission time hardly depends on the seed)."""
    keys: list[TaskKey] = []
    for e in entries:
        keys += [TaskKey(len(keys) + i, e.stem, "adaptive", s) for i, s in enumerate(range(1, seeds + 1))]
        if baseline:
            keys.append(TaskKey(len(keys), e.stem, "predefined", 1))
    return keys


class Evaluation:
    def __init__(self, opts: EvaluateOptions) -> None:
        if opts.seeds < 1:
            raise ConfigError(f"--seeds: expected at least 1 (got {opts.seeds})")
        if opts.workers < 1:
            raise ConfigError(f"--workers: expected at least 1 (got {opts.workers})")
        if opts.perception not in ("oracle", "detector"):
            raise ConfigError(f"--perception: expected oracle or detector (got {opts.perception!r})")
        if opts.detector_model is not None:
            from pipeinspect.perception.detector import chosen_model

            opts = dataclasses.replace(opts, detector_model=chosen_model(opts.detector_model, opts.perception,
                                                                         "--perception detector"))
        self.opts = opts
        self.entries = load_suite(opts.suite)
        self.by_stem = {e.stem: e for e in self.entries}
        self.keys = task_keys(self.entries, opts.seeds, opts.baseline)
        self.out = opts.out.resolve()

    def _digest(self) -> str:
        blob = json.dumps({"scenarios": {e.stem: e.text for e in self.entries}, "perception": self.opts.perception,
                           "max_time": self.opts.max_time, "seeds": self.opts.seeds, "baseline": self.opts.baseline,
                           **self._model_key(), **self._images_key()}, sort_keys=True)
        return hashlib.sha256(blob.encode()).hexdigest()[:16]

    def _model_key(self) -> dict[str, Any]:
        """The detector model's digest, where one is chosen: resuming with another model is another evaluation."""
        if self.opts.detector_model is None:
            return {}  # the packaged default: digests made before --model existed stay valid
        from pipeinspect.perception.detector import model_identity

        return {"detector_model": model_identity(self.opts.detector_model)}

    def _images_key(self) -> dict[str, Any]:
        """With camera images it is another evaluation; without, digests made before ``--images`` stay valid."""
        return {"images": True} if self.opts.images else {}

    def _claim_folder(self) -> None:
        self.out.mkdir(parents=True, exist_ok=True)
        path = self.out / "evaluation.json"
        meta = {"suite": str(self.opts.suite.resolve()), "digest": self._digest(), "perception": self.opts.perception,
                "seeds": self.opts.seeds, "max_time": self.opts.max_time, **self._model_key(), **self._images_key(),
                "tasks": [{"index": k.index, "scenario": k.stem, "plan": k.plan, "seed": k.seed} for k in self.keys]}
        if path.exists():
            old = read_state(path, "evaluation")
            if old.get("digest") != meta["digest"]:
                raise ConfigError(f"{self.out}: holds another evaluation (other scenarios or options); "
                                  "to resume, run the same command; otherwise use a new --out")
        path.write_text(json.dumps(meta, indent=2))

    def _task(self, key: TaskKey) -> RunTask:
        run_dir = self.out / "runs" / key.folder
        return RunTask(index=key.index, seed=key.seed, scenario_yaml=self.by_stem[key.stem].text, run_dir=str(run_dir),
                       perception=self.opts.perception, timeout_s=self.opts.run_timeout_s,
                       imaged_threshold=Goals().imaged_fraction, keep=self.opts.keep, plan=key.plan,
                       max_time=self.opts.max_time,
                       detector_model=str(self.opts.detector_model) if self.opts.detector_model else None,
                       images=self.opts.images)

    def _tasks(self, todo: list[TaskKey]) -> Iterator[RunTask]:
        for key in todo:
            yield self._task(key)

    def run(self) -> dict[str, Any]:
        from pipeinspect.campaign.evaluation_report import write_evaluation
        from pipeinspect.campaign.progress import Progress

        self._claim_folder()
        writer = ResultsWriter(self.out / "results.csv")
        todo = [k for k in self.keys if k.index not in writer.rows]
        bar = Progress(len(self.keys), len(self.keys) - len(todo), enabled=self.opts.progress, desc="evaluate")
        for row in writer.rows.values():
            bar.seen(row)

        def on_row(row: dict[str, Any]) -> None:
            bar.update(writer.append(row))

        engine = make_engine(self.opts.engine, self.opts.workers, self.opts.address)
        try:
            engine.run(self._tasks(todo), on_row)
        finally:
            bar.close()
            writer.close()
            rows = {int(r["index"]): r for r in writer.rows.values()}
            summary = write_evaluation(self.out, self.entries, self.keys, rows, self.opts, Goals(), bar.elapsed())
        return summary


def run_evaluation(opts: EvaluateOptions) -> dict[str, Any]:
    return Evaluation(opts).run()


# -- command line -----------------------------------------------------------------------------------
def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("evaluate", help="fly every scenario of a suite x seed and judge it against the goals")
    p.add_argument("suite", help="folder of scenario YAML files (e.g. scenarios/suite) or one scenario")
    p.add_argument("--seeds", type=int, default=1, help="seeds 1..N per scenario")
    p.add_argument("--perception", choices=["oracle", "detector"], default="oracle")
    p.add_argument("--model", default=None, dest="detector_model",
                   help="detector ONNX model for --perception detector (default: the packaged one)")
    p.add_argument("--engine", choices=["local", "ray"], default="local")
    p.add_argument("--workers", type=flags.integer(1, 512), default=None, help="parallel runs (default: CPU count)")
    p.add_argument("--address", default=None, help="Ray cluster address ('auto' = this node's cluster)")
    p.add_argument("--max-time", type=float, default=None, help="simulated-time limit per run (s)")
    p.add_argument("--no-baseline", action="store_true", help="skip the predefined-plan runs")
    p.add_argument("--images", action="store_true",
                   help="render the camera in every run, its sightings from the images (full fidelity, as a plain "
                        "`pipeinspect run`; ~2-4 ms per frame more); default: the camera's geometry only")
    p.add_argument("--run-timeout", type=float, default=1800.0, help="wall-clock limit per run (s)")
    p.add_argument("--keep", choices=["all", "failed", "none"], default="failed",
                   help="which runs keep their bulky files (trajectory, tree log)")
    p.add_argument("--out", required=True, help="evaluation folder (re-run the same command to resume)")
    p.add_argument("--quiet", action="store_true", help="no progress bar")
    p.set_defaults(func=_cli)


def _stop(_signum: int, _frame: Any) -> None:
    raise KeyboardInterrupt


def _cli(args: argparse.Namespace) -> int:
    if args.max_time is not None and args.max_time <= 0:
        raise ConfigError(f"--max-time: expected a positive number of seconds (got {args.max_time:g})")
    if args.run_timeout <= 0:
        raise ConfigError(f"--run-timeout: expected a positive number of seconds (got {args.run_timeout:g})")
    opts = EvaluateOptions(suite=Path(args.suite), out=Path(args.out), seeds=args.seeds, perception=args.perception,
                           engine=args.engine, workers=args.workers or os.cpu_count() or 1, address=args.address,
                           max_time=args.max_time, baseline=not args.no_baseline, run_timeout_s=args.run_timeout,
                           keep=args.keep, progress=not args.quiet,
                           detector_model=Path(args.detector_model) if args.detector_model else None,
                           images=args.images)
    previous = signal.signal(signal.SIGTERM, _stop)
    try:
        s = run_evaluation(opts)
    except KeyboardInterrupt:
        print(f"\ninterrupted: finished runs are in {args.out}/results.csv; run the same command to resume",
              file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)
    print((Path(args.out) / "summary.md").read_text())
    # Like a campaign: 0 when every task finished without a crash; the goals are the table's verdict.
    return 0 if s["complete"] and s["crashed"] == 0 else 1
