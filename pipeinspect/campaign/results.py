"""``results.csv``: one row per finished run, appended and fsync'ed as runs finish.

A fixed, typed header (a CSV file cannot grow columns) so the table reads in any tool at any
moment; ``read_results`` turns cells back into Python values exactly (floats as ``repr``).
Metrics this version does not know land in ``metrics_extra`` as JSON rather than being lost.
"""

from __future__ import annotations

import csv
import json
import os
from pathlib import Path
from typing import Any, TextIO

from pipeinspect.campaign.sampling import PARAM_KEYS

csv.field_size_limit(1 << 26)

_PARAM_TYPES = {"geometry": "s", "n_pipes": "i", "buried_gaps": "i", "fault_kinds": "s", "sonar_dropouts": "i",
                "zone": "s"}

HEAD: list[tuple[str, str]] = [
    ("index", "i"), ("run_seed", "i"), ("status", "s"), ("success", "b"), ("faulted", "b"),
    ("failsafe_expected", "b"), ("inspected_fraction", "f"), ("violations", "i"), ("violation_names", "s"),
    ("failsafe_violations", "i"), ("trigger_time_s", "f"), ("failsafe_time_s", "f"), ("surfaced_time_s", "f"),
    ("failsafe_delay_s", "f"), ("failsafe_response_s", "f"), ("run_wall_s", "f"), ("run_cpu_s", "f"),
]
PARAMS: list[tuple[str, str]] = [(f"p_{k}", _PARAM_TYPES.get(k, "f")) for k in PARAM_KEYS]
METRICS: list[tuple[str, str]] = [
    ("sim_time_s", "f"), ("wall_time_s", "f"), ("realtime_factor", "f"), ("energy_used_wh", "f"),
    ("battery_end_pct", "f"), ("mission_time_s", "f"), ("pipe_length_exposed_m", "f"),
    ("pipe_length_detected_m", "f"), ("pipe_length_imaged_m", "f"), ("imaged_fraction", "f"),
    ("track_rms_m", "f"), ("ended_surfaced_station_keeping", "b"), ("failsafe", "s"), ("outcome", "s"),
    ("phases", "j"), ("stored_positions", "i"), ("detections", "i"), ("ticks", "i"), ("perception", "s"),
    ("plan", "s"), ("seed", "i"), ("nav_error_end_m", "f"), ("wall_breakdown_s", "j"), ("error", "s"),
    ("first_fault_time_s", "f"), ("monitor_violations", "j"), ("monitor_seconds", "f"), ("monitor_error", "s"),
]
TAIL: list[tuple[str, str]] = [("metrics_extra", "j"), ("failure", "s"), ("traceback", "s"), ("run_dir", "s"),
                               ("reproduce", "s")]
COLUMNS: list[tuple[str, str]] = HEAD + PARAMS + METRICS + TAIL
NAMES = [n for n, _ in COLUMNS]
METRIC_NAMES = {n for n, _ in METRICS}
# Metrics that measure the machine, not the run: they differ between two runs of the same seed.
WALL_METRICS = frozenset({"wall_time_s", "realtime_factor", "wall_breakdown_s", "monitor_seconds", "run_cpu_s"})


def _cell(value: Any, kind: str) -> str:
    if value is None:
        return ""
    if kind == "f":
        return repr(float(value))
    if kind == "i":
        return str(int(value))
    if kind == "b":
        return "true" if value else "false"
    if kind == "j":
        return json.dumps(value, sort_keys=True)
    return str(value)


def _parse(text: str, kind: str) -> Any:
    if text == "":
        return None
    if kind == "f":
        return float(text)
    if kind == "i":
        return int(text)
    if kind == "b":
        if text not in ("true", "false"):
            raise ValueError(f"not a boolean: {text!r}")
        return text == "true"
    if kind == "j":
        return json.loads(text)
    return text


def flatten(row: dict[str, Any]) -> dict[str, Any]:
    """A worker's row (metrics nested) → the table's flat columns."""
    flat = {k: v for k, v in row.items() if k != "metrics"}
    metrics = dict(row.get("metrics") or {})
    extra = {k: metrics.pop(k) for k in list(metrics) if k not in METRIC_NAMES}
    flat.update(metrics)
    flat["metrics_extra"] = extra or None
    return flat


def read_state(path: Path, what: str) -> dict[str, Any]:
    """A folder's state file (``campaign.json``, ``evaluation.json``) as its JSON object; a damaged one is a
    :class:`ConfigError` naming it (the folder cannot be resumed: use a new --out, or remove the file)."""
    from pipeinspect.config.errors import ConfigError

    try:
        data = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, ValueError, RecursionError) as err:
        raise ConfigError(f"{path}: not a readable {what} state file ({type(err).__name__}: {err}); this folder "
                          f"cannot be resumed: use a new --out, or remove {path.name} to start it afresh") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: not a {what} state file (a JSON object), got a {type(data).__name__}; this folder "
                          f"cannot be resumed: use a new --out, or remove {path.name} to start it afresh")
    return data


def read_results(path: Path) -> list[dict[str, Any]]:
    """Every complete row (a row torn by a kill mid-write is dropped: that run is simply re-run)."""
    if not path.exists():
        return []
    rows: list[dict[str, Any]] = []
    try:
        with path.open(newline="") as f:
            reader = csv.reader(f)
            header = next(reader, None)
            if header != NAMES:
                return rows if header is None else _foreign(path, header)
            for cells in reader:
                if len(cells) != len(COLUMNS) or not cells[-1]:
                    continue
                try:
                    rows.append({n: _parse(c, k) for (n, k), c in zip(COLUMNS, cells, strict=True)})
                except (ValueError, json.JSONDecodeError):
                    continue
    except (UnicodeDecodeError, csv.Error, IsADirectoryError) as err:
        from pipeinspect.config.errors import ConfigError

        raise ConfigError(f"{path}: not a readable results table ({type(err).__name__}: {err}); "
                          "use a new --out folder") from None
    return rows


def _foreign(path: Path, header: list[str]) -> list[dict[str, Any]]:
    from pipeinspect.config.loader import ConfigError

    raise ConfigError(f"{path}: a results table with other columns ({len(header)}); use a new --out folder")


class ResultsWriter:
    """Appends rows; on open rewrites the file with only its complete rows so appends start clean."""

    def __init__(self, path: Path) -> None:
        self.path = path
        kept = read_results(path)
        tmp = path.with_suffix(".csv.tmp")
        with tmp.open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(NAMES)
            for row in kept:
                w.writerow([_cell(row.get(n), k) for n, k in COLUMNS])
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
        self.rows = {int(r["index"]): r for r in kept}
        self._file: TextIO = path.open("a", newline="")
        self._csv = csv.writer(self._file)

    def append(self, row: dict[str, Any]) -> dict[str, Any]:
        flat = flatten(row)
        self._csv.writerow([_cell(flat.get(n), k) for n, k in COLUMNS])
        self._file.flush()
        os.fsync(self._file.fileno())
        parsed = {n: _parse(_cell(flat.get(n), k), k) for n, k in COLUMNS}
        self.rows[int(parsed["index"])] = parsed
        return parsed

    def close(self) -> None:
        self._file.close()
