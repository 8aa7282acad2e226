"""What a recording is made of: the open parameters (picklable, sent to the writer process) and the sinks."""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from pipeinspect.record.common import CameraInfo, Detection
from pipeinspect.record.mimir import MimirWriter
from pipeinspect.record.rosbag import BagWriter
from pipeinspect.vehicle.state import VehicleState

FORMATS = frozenset({"mimir", "rosbag", "xtf"})
FLUSH_INTERVAL_S = 0.5


class Sink(Protocol):
    """What a format writer implements (``MimirWriter``, ``BagWriter``); times are integer ns."""

    def camera(self, ns: int, rgb: NDArray[np.uint8], seg: NDArray[np.uint8], depth: NDArray[np.float32]) -> None:
        ...

    def imu(self, ns: int, accel: tuple[float, float, float], gyro: tuple[float, float, float]) -> None: ...
    def altimeter(self, ns: int, altitude: float, depth: float | None) -> None: ...
    def pose(self, ns: int, truth: VehicleState, estimate: VehicleState, lat: float, lon: float,
             origin_lat: float, origin_lon: float) -> None: ...
    def sss(self, ns: int, row: NDArray[Any], range_m: float, samples: int) -> None: ...
    def detections(self, ns: int, dets: list[Detection], ping_ns: list[int]) -> None: ...
    def tree(self, ns: int, statuses: dict[str, str]) -> None: ...
    def flush(self) -> None: ...
    def close(self) -> None: ...


@dataclass(frozen=True)
class Job:
    """One call of the recorder API, normalised: method name, stamp (ns), arguments for the sinks."""

    method: str
    ns: int
    args: tuple[Any, ...]


def existing_recording(out_dir: Path, formats: frozenset[str] | set[str], dataset: str, sequence: str, track: str,
                       vehicle: str) -> str | None:
    """What a recording of ``formats`` into ``out_dir`` would overwrite, in words (None: nothing).
    The paths are :class:`RecordingSpec`'s."""
    out_dir = Path(out_dir)
    bag, xtf = out_dir / "rosbag2", out_dir / "sidescan.xtf"
    if "rosbag" in formats and bag.exists():
        return f"bag {bag} exists already"
    if "xtf" in formats and xtf.exists():
        return f"XTF file {xtf} exists already"
    mimir = out_dir / "mimir" / dataset / sequence / track / vehicle
    if "mimir" in formats and mimir.exists() and (not mimir.is_dir() or any(mimir.iterdir())):
        return f"MIMIR folder {mimir} exists and is not empty"
    return None


@dataclass(frozen=True)
class RecordingSpec:
    """Everything needed to create the sinks; plain data so it can be pickled to the writer process."""

    out_dir: Path
    formats: frozenset[str]
    camera: CameraInfo
    dataset: str = "pipeinspect"
    sequence: str = "run"
    track: str = "seed0"
    vehicle: str = "lauv"
    imu_noise: dict[str, Any] = field(default_factory=dict)
    sss_info: dict[str, Any] = field(default_factory=dict)
    rates: dict[str, float] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)
    segmentation_labels: dict[str, int] = field(default_factory=dict)
    distro: str = "humble"

    @property
    def mimir_dir(self) -> Path | None:
        """The MIMIR vehicle folder ``out_dir/mimir/<dataset>/<sequence>/<track>/<vehicle>``."""
        if "mimir" not in self.formats:
            return None
        return self.out_dir / "mimir" / self.dataset / self.sequence / self.track / self.vehicle

    @property
    def bag_dir(self) -> Path | None:
        """The rosbag2 directory ``out_dir/rosbag2`` (holding ``rosbag2.mcap`` and ``metadata.yaml``)."""
        return self.out_dir / "rosbag2" if "rosbag" in self.formats else None

    @property
    def xtf_path(self) -> Path | None:
        """The XTF file ``out_dir/sidescan.xtf`` (side-scan pings with their navigation)."""
        return self.out_dir / "sidescan.xtf" if "xtf" in self.formats else None

    def check(self) -> None:
        """Fail early, on the caller's side, with the reason: bad formats or an existing recording."""
        unknown = set(self.formats) - FORMATS
        if unknown:
            raise ValueError(f"record formats must be among {sorted(FORMATS)}, got {sorted(unknown)}")
        if not self.formats:
            raise ValueError("record formats is empty: nothing to record")
        why = existing_recording(self.out_dir, self.formats, self.dataset, self.sequence, self.track, self.vehicle)
        if why is not None:
            raise FileExistsError(f"{why}, not overwriting")

    def make_sinks(self) -> list[Sink]:
        self.check()
        sinks: list[Sink] = []
        if "mimir" in self.formats:
            sinks.append(MimirWriter(self.out_dir / "mimir", self.dataset, self.sequence, self.track, self.vehicle,
                                     self.camera, self.imu_noise, self.sss_info, self.rates, self.config,
                                     self.segmentation_labels))
        if self.bag_dir is not None:
            custom = {"dataset": self.dataset, "sequence": self.sequence, "track": self.track,
                      "vehicle": self.vehicle}
            sinks.append(BagWriter(self.bag_dir, self.camera, self.distro, custom))
        if self.xtf_path is not None:
            from pipeinspect.record.xtf import XtfWriter  # pyxtf only when XTF is recorded

            sinks.append(XtfWriter(self.out_dir, self.sss_info, self.rates.get("sss", 10.0),
                                   note=f"{self.dataset} {self.sequence} {self.track}"))
        return sinks


def state_tuple(s: VehicleState) -> tuple[float, ...]:
    """A VehicleState's fields in constructor order (``VehicleState(*t)`` rebuilds it)."""
    return (s.t, s.north, s.east, s.depth, s.altitude, s.psi, s.u, s.w, s.r, s.phi, s.theta, s.vn, s.ve)


class SinkSet:
    """Runs jobs on every sink and flushes them at most every ``flush_interval``; one failure stops all.

    Jobs come in non-decreasing stamp order (the run loop is time-stepped), so after a flush every
    stamp below the latest one is complete on disk: that is ``flushed_ns``.

    A failed recording drops further data instead of raising: the mission must not crash because
    its recorder did; the error is kept and reported when the recording is closed.
    """

    def __init__(self, sinks: list[Sink], flush_interval: float = FLUSH_INTERVAL_S) -> None:
        self.sinks = sinks
        self.flush_interval = flush_interval
        self.error: str = ""
        self._current_ns = -1  # stamp of the latest job; jobs with this stamp may still be coming
        self._done_ns = -1  # every job stamped up to here has been written (time-ordered input)
        self.flushed_ns = -1
        self._last_flush = time.monotonic()

    def run(self, job: Job) -> None:
        if self.error:
            return
        try:
            if job.ns > self._current_ns:
                self._done_ns, self._current_ns = self._current_ns, job.ns
            args = job.args
            if job.method == "pose":  # states travel as plain tuples (5x cheaper to pickle)
                args = (VehicleState(*args[0]), VehicleState(*args[1]), *args[2:])
            for sink in self.sinks:
                getattr(sink, job.method)(job.ns, *args)
        except Exception as err:
            self.error = f"{job.method} at {job.ns} ns: {err!r}"

    def maybe_flush(self, force: bool = False) -> bool:
        """Flush when due (or ``force``); True when a flush happened."""
        now = time.monotonic()
        if self.error or (not force and now - self._last_flush < self.flush_interval):
            return False
        self._last_flush = now
        try:
            for sink in self.sinks:
                sink.flush()
        except Exception as err:
            self.error = f"flush: {err!r}"
            return False
        self.flushed_ns = self._done_ns
        return True

    def close(self) -> None:
        for sink in self.sinks:
            try:
                sink.close()
            except Exception as err:  # keep closing the others: each format is independent
                self.error = self.error or f"close: {err!r}"
