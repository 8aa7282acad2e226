"""The run folder's streaming files: trajectory, detections, tree log and the recorder, opened together.

They are entered in one :class:`contextlib.ExitStack`, so whatever way the run ends (the mission's
end, a time limit, an exception, Ctrl-C) every file is flushed and closed, in reverse order of
opening, and one that fails to open closes those opened before it.
"""

from __future__ import annotations

import csv
import json
from collections.abc import Callable, Sequence
from contextlib import ExitStack
from pathlib import Path
from types import TracebackType
from typing import Any, Self

from pipeinspect.geo import LocalFrame
from pipeinspect.record.trajectory import TrajectoryWriter

DETECTION_COLUMNS = ["time", "side", "slant_range", "ground_range", "north", "east", "lat", "lon", "score",
                     "x0", "y0", "x1", "y1", "true_north", "true_east"]
ESTIMATE_COLUMNS = ["time", "north", "east", "lat", "lon", "score", "pass", "fresh", "in_track"]


class RunOutputs:
    """``trajectory.csv``, ``detections.csv``, ``tree_log.jsonl`` and the optional recorder of one run.

    ``open_recorder`` (or None) opens the recorder; a recorder whose ``close`` raises is reported to
    ``on_error`` with the traceback, and the other files are closed all the same."""

    def __init__(self, out: Path, frame: LocalFrame, open_recorder: Callable[[], Any] | None = None,
                 on_error: Callable[[str], None] | None = None) -> None:
        self._on_error = on_error
        with ExitStack() as stack:
            self.recorder: Any = open_recorder() if open_recorder is not None else None
            stack.callback(self._close_recorder)
            self.trajectory = stack.enter_context(TrajectoryWriter(out / "trajectory.csv", frame))
            det_file = stack.enter_context((out / "detections.csv").open("w", newline=""))
            self._detections = csv.writer(det_file)
            self._detections.writerow(DETECTION_COLUMNS)
            self._tree_log = stack.enter_context((out / "tree_log.jsonl").open("w"))
            self._stack = stack.pop_all()  # all open: from here on close() closes them

    def drop_recorder(self) -> None:
        """Stop recording (after a write failed): the recorder is left as it is, not closed."""
        self.recorder = None

    def _close_recorder(self) -> None:
        if self.recorder is None:
            return
        try:
            self.recorder.close()
        except Exception:  # a recorder that fails to close must not keep the run folder from its summary
            if self._on_error is None:
                raise
            import traceback

            self._on_error(traceback.format_exc())

    def detection(self, det: Any, true_north: float, true_east: float) -> None:
        """One row of ``detections.csv``: the detection as stored, and where it truly was."""
        box = getattr(det, "box", None)
        self._detections.writerow([
            f"{det.t:.2f}", getattr(det, "side", ""), f"{getattr(det, 'slant_range', 0.0):.2f}",
            f"{getattr(det, 'ground_range', 0.0):.2f}", f"{det.north:.2f}", f"{det.east:.2f}",
            f"{det.lat:.8f}", f"{det.lon:.8f}", f"{det.score:.3f}",
            *([f"{box.x0:.1f}", f"{box.y0:.1f}", f"{box.x1:.1f}", f"{box.y1:.1f}"] if box else ["", "", "", ""]),
            f"{true_north:.2f}", f"{true_east:.2f}"])

    def tree_entry(self, entry: dict[str, Any]) -> None:
        """One line of ``tree_log.jsonl``."""
        self._tree_log.write(json.dumps(entry) + "\n")

    def close(self) -> None:
        self._stack.close()

    def __enter__(self) -> Self:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()


def write_pipeline_estimate(path: Path, positions: Any, in_track: Sequence[bool]) -> None:
    """``pipeline_estimate.csv``: every position the mission stored (fresh or superseded), where the
    survey puts it (GPS-corrected); ``in_track`` marks the survey's pipe track (the metrics' positions)."""
    with path.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(ESTIMATE_COLUMNS)
        for p, t in zip(positions, in_track, strict=True):
            w.writerow([f"{p.t:.2f}", f"{p.north:.2f}", f"{p.east:.2f}", f"{p.lat:.8f}", f"{p.lon:.8f}",
                        f"{p.score:.3f}", p.pass_index, int(p.fresh), int(t)])
