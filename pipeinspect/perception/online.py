"""Online detection on the live waterfall: every ``stride`` pings, detect on the latest window.

The window (``window_pings`` × samples per side) of each side becomes one tile (nadir left,
resized to the model input, the same :func:`make_tile` as training), both sides go through
the detector in one call, and every box is georeferenced at the ping of its centre row with
the estimated state of that time (:class:`StateHistory`). A box with a streak direction also
gives the pipe's ground bearing (along-track metres per row from the estimated track over the
window, across-track metres per sample from the range geometry). At 10 pings/s and the default
stride of 20 pings this is one two-tile inference per 2 s of mission.
"""

from __future__ import annotations

import numpy as np

from pipeinspect.config.scenario import SideScan
from pipeinspect.geo import LocalFrame
from pipeinspect.perception.detector import Detector
from pipeinspect.perception.georef import SIDES, Georeferencer, PipeDetection, WaterfallMeta
from pipeinspect.perception.history import StateHistory
from pipeinspect.perception.tiles import make_tile, tile_rows
from pipeinspect.sensors.sidescan import Ping


class OnlineDetector:
    def __init__(
        self, detector: Detector, sidescan_spec: SideScan, frame: LocalFrame, history: StateHistory,
        window_pings: int = 256, stride_pings: int = 20, pipe_radius: float = 0.0, min_pings: int | None = None,
    ) -> None:
        if window_pings < 8 or stride_pings < 1:
            raise ValueError(f"window_pings ({window_pings}) must be >= 8 and stride_pings ({stride_pings}) >= 1")
        self.detector = detector
        self.spec = sidescan_spec
        self.history = history
        self.georef = Georeferencer(frame)
        self.window = window_pings
        self.stride = stride_pings
        self.min_pings = window_pings if min_pings is None else min_pings
        self.pipe_radius = pipe_radius
        n = sidescan_spec.samples_per_side
        self._rows = {side: np.zeros((window_pings, n), np.float32) for side in SIDES}
        self._times = np.zeros(window_pings)
        self._count = 0  # pings received
        self._last_run = -(10**9)
        # A window as tall as the tile: its tile is its pings' rows resampled across, each made once.
        rows, cols = detector.input_size
        self._tile_rows = ({side: np.zeros((window_pings, cols), np.uint8) for side in SIDES}
                           if rows == window_pings else None)
        self._rows_made = 0  # pings whose tile rows are made

    @property
    def pings_received(self) -> int:
        return self._count

    def add_ping(self, ping: Ping) -> None:
        n = self.spec.samples_per_side
        if ping.samples_per_side != n or len(ping.port) != n or len(ping.starboard) != n:
            raise ValueError(f"ping has {len(ping.port)}/{len(ping.starboard)} samples per side, the sonar spec {n}")
        i = self._count % self.window
        self._rows["port"][i] = ping.port
        self._rows["starboard"][i] = ping.starboard
        self._times[i] = ping.t
        self._count += 1

    def _ordered(self, a: np.ndarray, filled: int) -> np.ndarray:
        if filled < self.window:
            return a[:filled]
        i = self._count % self.window
        return np.concatenate([a[i:], a[:i]]) if i else a

    def poll(self) -> list[PipeDetection]:
        """Detections from the latest window, if ``stride`` pings arrived since the last run; else []."""
        if self._count < self.min_pings or self._count - self._last_run < self.stride:
            return []
        self._last_run = self._count
        filled = min(self._count, self.window)
        times = self._ordered(self._times, filled)
        meta = WaterfallMeta(times.tolist(), self.spec.range, self.spec.samples_per_side, self._count - filled)
        size = self.detector.input_size
        if self._tile_rows is not None and filled == self.window:
            self._make_rows()
            tiles = [self._ordered(self._tile_rows[side], filled) for side in SIDES]
        else:
            tiles = [make_tile(self._ordered(self._rows[side], filled), size) for side in SIDES]
        n = self.spec.samples_per_side
        m_per_row = self._m_per_row(times)
        out: list[PipeDetection] = []
        for side, boxes in zip(SIDES, self.detector.detect_batch(tiles), strict=True):
            sx, sy = n / size[1], filled / size[0]
            for b in boxes:
                wb = b.scaled(sx, sy)  # → (side sample from nadir, window row)
                out.append(self.georef.from_sample(wb.cx, wb.cy, side, meta, self.history, self.pipe_radius, b.score,
                                                   wb, m_per_row=m_per_row))
        return out

    def _make_rows(self) -> None:
        """The tile rows of the pings received since the last time (those still in the window)."""
        assert self._tile_rows is not None
        first = max(self._rows_made, self._count - self.window)
        if first < self._count:
            at = np.arange(first, self._count) % self.window
            for side in SIDES:
                self._tile_rows[side][at] = tile_rows(self._rows[side][at], self.detector.input_size[1])
        self._rows_made = self._count

    def _m_per_row(self, times: np.ndarray) -> float | None:
        """Along-track metres per ping over the window, from the estimated track (None if it stood still)."""
        if len(times) < 2:
            return None
        a, b = self.history.at(float(times[0])), self.history.at(float(times[-1]))
        d = float(np.hypot(b.north - a.north, b.east - a.east)) / (len(times) - 1)
        return d if d > 1e-4 else None
