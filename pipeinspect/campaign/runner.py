"""The campaign driver: draw runs, skip finished ones, feed an engine, record rows, summarise.

The output folder is the campaign's state: ``campaign.json`` (what is drawn), ``results.csv``
(what finished), ``runs/<i>/`` (each run's scenario and files). Re-running the same command
after an interrupt reads them back and runs only what is missing.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import yaml

from pipeinspect.campaign.engines import crashed_row, make_engine
from pipeinspect.campaign.results import ResultsWriter, read_state
from pipeinspect.campaign.sampling import draw_run
from pipeinspect.campaign.spec import CampaignSpec, load_spec, spec_digest
from pipeinspect.campaign.worker import RunTask
from pipeinspect.config.loader import ConfigError, scenario_from_dict

# Test hook: "3:raise,5:hang" makes run 3 raise and run 5 hang until its wall-clock limit;
# "5:hang@2" gives that run alone a limit of 2 s, so that a test need not make every run's limit
# short (a run that must finish then does, however loaded the machine).
INJECT_ENV = "PIPEINSPECT_CAMPAIGN_INJECT"


@dataclass(frozen=True)
class CampaignOptions:
    spec: Path
    out: Path
    runs: int | None = None
    workers: int = 2
    engine: str = "local"
    address: str | None = None
    allow_remote: bool = False  # a local Ray node on Ray's default binding (every interface)
    seed: int | None = None
    perception: str | None = None
    progress: bool = True
    keep_run_files: str | None = None  # overrides the spec's (calibration needs every run's tree log)
    detector_model: Path | None = None  # perception "detector": the ONNX file (None: the packaged default)


def _inject_map() -> dict[int, tuple[str, float | None]]:
    """Run index → (injected mode, that run's own wall-clock limit or None)."""
    out: dict[int, tuple[str, float | None]] = {}
    for item in filter(None, os.environ.get(INJECT_ENV, "").split(",")):
        idx, _, mode = item.partition(":")
        mode, _, limit_text = mode.partition("@")
        try:
            index, limit = int(idx), float(limit_text) if limit_text else None
            ok = mode in ("raise", "hang") and (limit is None or (mode == "hang" and limit > 0.0))
        except ValueError:
            ok = False
        if ok:
            out[index] = (mode, limit)
        else:
            raise ConfigError(f"{INJECT_ENV}: expected 'INDEX:raise', 'INDEX:hang' or 'INDEX:hang@SECONDS' items, "
                              f"got {item!r}")
    return out


def load_base(spec: CampaignSpec, spec_path: Path) -> dict[str, Any]:
    """The base scenario as a dict, validated with the spec's overrides, file paths made absolute."""
    from pipeinspect.config.loader import deep_merge
    from pipeinspect.config.strict_yaml import load_yaml_file

    path = (spec_path.parent / spec.base).resolve()
    try:
        data = load_yaml_file(path, "base scenario")
    except ConfigError as err:
        raise ConfigError(f"{spec_path}: base: {err}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{spec_path}: base: {path} is not a scenario (expected a mapping of scenario fields, "
                          f"got {type(data).__name__})")
    scenario_from_dict(deep_merge(data, spec.overrides), f"{path} (+ overrides of {spec_path})", mission=True)
    grid = data.get("seabed", {}).get("grid_file") if isinstance(data.get("seabed"), dict) else None
    if grid and not Path(grid).is_absolute():
        data["seabed"]["grid_file"] = str((path.parent / grid).resolve())
    return dict(data)


class Campaign:
    def __init__(self, opts: CampaignOptions) -> None:
        self.opts = opts
        self.spec = load_spec(opts.spec)
        if opts.perception:
            self.spec = self.spec.model_copy(update={"perception": opts.perception})
        if opts.keep_run_files:
            self.spec = self.spec.model_copy(update={"keep_run_files": opts.keep_run_files})
        self.model: Path | None = None
        if opts.detector_model is not None:  # onnxruntime only where a model is named
            from pipeinspect.perception.detector import chosen_model

            self.model = chosen_model(opts.detector_model, self.spec.perception, "detector perception")
        self.seed = self.spec.seed if opts.seed is None else opts.seed
        self.runs = opts.runs if opts.runs is not None else self.spec.runs
        if self.runs < 1:
            raise ConfigError(f"--runs: expected at least 1 (got {self.runs})")
        if opts.workers < 1:
            raise ConfigError(f"--workers: expected at least 1 (got {opts.workers})")
        self.base = load_base(self.spec, opts.spec)
        self.out = opts.out.resolve()
        self.inject = _inject_map()

    def _claim_folder(self) -> None:
        """Write campaign.json, or check that the folder holds this same campaign (resume)."""
        self.out.mkdir(parents=True, exist_ok=True)
        digest = spec_digest(self.spec, self.base)
        meta: dict[str, Any] = {"name": self.spec.name, "spec": str(self.opts.spec.resolve()), "seed": self.seed,
                                "digest": digest}
        if self.model is not None:  # another model is another campaign; without one, old folders still resume
            from pipeinspect.perception.detector import model_identity

            meta["detector_model"] = model_identity(self.model)
            meta["digest"] = hashlib.sha256(f"{digest}:{meta['detector_model']['sha256_16']}".encode()).hexdigest()[:16]
        path = self.out / "campaign.json"
        if path.exists():
            old = read_state(path, "campaign")
            if old.get("digest") != meta["digest"] or old.get("seed") != meta["seed"]:
                raise ConfigError(f"{self.out}: holds another campaign ({old.get('name')}, seed {old.get('seed')});"
                                  " to resume, run the same spec and --seed; otherwise use a new --out")
        (self.out / "campaign.json").write_text(json.dumps({**meta, "runs": self.runs}, indent=2))

    def _tasks(self, todo: list[int], on_row: Any) -> Iterator[RunTask]:
        for i in todo:
            drawn = draw_run(self.spec, self.base, i, self.seed)
            run_dir = self.out / "runs" / str(i)
            run_dir.mkdir(parents=True, exist_ok=True)
            try:
                scenario = scenario_from_dict(drawn.scenario, f"run {i}: drawn scenario")
            except ConfigError as err:  # a draw the schema refuses is this run's failure, not the campaign's
                text = yaml.safe_dump(drawn.scenario, sort_keys=False)
                (run_dir / "scenario.yaml").write_text(text)
                task = self._task(drawn.index, drawn.seed, text, run_dir, drawn.params)
                on_row(crashed_row(task, f"invalid drawn scenario: {err}"))
                continue
            text = yaml.safe_dump(scenario.model_dump(mode="json"), sort_keys=False)
            (run_dir / "scenario.yaml").write_text(text)
            yield self._task(drawn.index, drawn.seed, text, run_dir, drawn.params)

    def _task(self, index: int, seed: int, text: str, run_dir: Path, params: dict[str, Any]) -> RunTask:
        s = self.spec
        inject, limit = self.inject.get(index, (None, None))
        return RunTask(index=index, seed=seed, scenario_yaml=text, run_dir=str(run_dir), perception=s.perception,
                       timeout_s=limit or s.run_timeout_s, imaged_threshold=s.imaged_threshold, keep=s.keep_run_files,
                       params=params, inject=inject,
                       detector_model=str(self.model) if self.model is not None else None)

    def run(self) -> dict[str, Any]:
        """Run what is missing; returns the summary (also written when interrupted)."""
        from pipeinspect.campaign.progress import Progress
        from pipeinspect.campaign.report import write_report

        self._claim_folder()
        writer = ResultsWriter(self.out / "results.csv")
        todo = [i for i in range(self.runs) if i not in writer.rows]
        done_before = self.runs - len(todo)
        bar = Progress(self.runs, done_before, enabled=self.opts.progress)
        for row in writer.rows.values():
            if row["index"] < self.runs:
                bar.seen(row)

        def on_row(row: dict[str, Any]) -> None:
            bar.update(writer.append(row))

        engine = make_engine(self.opts.engine, self.opts.workers, self.opts.address, self.opts.allow_remote)
        try:
            engine.run(self._tasks(todo, on_row), on_row)
        finally:
            bar.close()
            writer.close()
            rows = sorted((r for r in writer.rows.values() if r["index"] < self.runs), key=lambda r: r["index"])
            summary = write_report(self.out, rows, self.runs, self.spec, self.seed, bar.elapsed())
        return summary


def run_campaign(opts: CampaignOptions) -> dict[str, Any]:
    return Campaign(opts).run()
