"""A second detector backend: a standard YOLOX ONNX export (e.g. a YOLOX trained on SubPipe).

YOLOX's ``tools/export_onnx.py`` gives one output ``[1, N, 5 + classes]``, one row per anchor
point; anchor points run over the head's strides (8, 16, 32 by default, plus 64 for a P6
model), each grid row-major with ``h // stride`` rows. Columns 4… (objectness, class
probabilities) are already sigmoid; columns 0…3 depend on the export:

- default (raw): box regression (x, y, log w, log h) per anchor point, decoded here as YOLOX's
  ``demo_postprocess`` does: xy = (raw_xy + grid) · stride, wh = exp(raw_wh) · stride;
- ``--decode_in_inference``: the graph did that decoding already, the columns are the box
  centre and size in input pixels. Decoding again would throw every box off the image.

``decoded="auto"`` tells the two apart from the first output (:func:`looks_decoded`): decoded
centres lie within a cell or two of their anchor's cell, raw offsets lie near 0…1 whatever
the anchor. Then score = obj · cls and NMS.

Pre-processing is YOLOX's ``preproc``: ratio r = min(H / h, W / w), bilinear resize (OpenCV's
``INTER_LINEAR``: half-pixel centres, edge clamped, its fixed-point rounding) to (int(h·r), int(w·r)),
placed top-left on an H × W canvas of 114; grey replicated to 3 channels; values 0…255.
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from functools import lru_cache
from itertools import combinations
from pathlib import Path
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from pipeinspect.perception.boxes import Box, nms, to_boxes
from pipeinspect.perception.detector import check_tile, first_line, make_session

log = logging.getLogger(__name__)

DEFAULT_STRIDES = (8, 16, 32)
KNOWN_STRIDES = (8, 16, 32, 64)


def yolox_grids(input_size: tuple[int, int], strides: Sequence[int]) -> tuple[NDArray[np.float32], NDArray[np.float32]]:
    """(grid xy [N, 2], stride [N, 1]) in YOLOX's anchor order."""
    grids, expanded = [], []
    h, w = input_size
    for s in strides:
        hs, ws = h // s, w // s
        xv, yv = np.meshgrid(np.arange(ws), np.arange(hs))
        grids.append(np.stack((xv, yv), 2).reshape(-1, 2))
        expanded.append(np.full((hs * ws, 1), s))
    return np.concatenate(grids).astype(np.float32), np.concatenate(expanded).astype(np.float32)


def anchor_count(input_size: tuple[int, int], strides: Sequence[int]) -> int:
    return sum((input_size[0] // s) * (input_size[1] // s) for s in strides)


@lru_cache(maxsize=32)
def _linear_taps(n_in: int, n_out: int) -> tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.int64], NDArray[np.int64]]:
    """OpenCV INTER_LINEAR along one axis: source i0, i1 and their fixed-point weights (sum 2048).

    As OpenCV: src = (dst + 0.5)·(n_in / n_out) − 0.5 in float32, clamped to the edge pixels,
    weights rounded to 11 fractional bits.
    """
    f = ((np.arange(n_out, dtype=np.float64) + 0.5) * (n_in / n_out) - 0.5).astype(np.float32)
    i0 = np.floor(f).astype(np.intp)
    f = f - i0.astype(np.float32)
    low, high = i0 < 0, i0 >= n_in - 1
    f[low | high] = 0.0
    i0 = np.clip(i0, 0, n_in - 1)
    i1 = np.minimum(i0 + 1, n_in - 1)
    return i0, i1, np.rint((1.0 - f) * 2048).astype(np.int64), np.rint(f * 2048).astype(np.int64)


def bilinear_resize(img: NDArray[np.uint8], out_h: int, out_w: int) -> NDArray[np.uint8]:
    """Resize as OpenCV's ``cv2.resize(..., INTER_LINEAR)`` does for 8-bit images (no anti-aliasing).

    The same fixed-point arithmetic as OpenCV's vectorised path (11-bit weights, a horizontal
    pass in integers, then the vertical blend with its shifts and rounding): equal to OpenCV on
    all but a fraction of a percent of pixels, which differ by one grey level.
    """
    a = np.asarray(img)
    if a.shape == (out_h, out_w):
        return np.asarray(a, dtype=np.uint8)
    c0, c1, ca0, ca1 = _linear_taps(a.shape[1], out_w)
    r0, r1, rb0, rb1 = _linear_taps(a.shape[0], out_h)
    x = a.astype(np.int64)
    rows = x[:, c0] * ca0 + x[:, c1] * ca1  # horizontal pass, weights ×2048
    b0, b1 = rb0[:, None], rb1[:, None]
    out = (((b0 * (rows[r0] >> 4)) >> 16) + ((b1 * (rows[r1] >> 4)) >> 16) + 2) >> 2
    return np.clip(out, 0, 255).astype(np.uint8)


def letterbox(tile: NDArray[np.uint8], size: tuple[int, int], pad_value: float = 114.0) -> tuple[NDArray[np.float32], float]:
    """YOLOX's ``preproc`` for a grey tile: (H × W float32 canvas, ratio r)."""
    h, w = size
    r = min(h / tile.shape[0], w / tile.shape[1])
    nh, nw = int(tile.shape[0] * r), int(tile.shape[1] * r)
    canvas = np.full((h, w), pad_value, dtype=np.float32)
    if nh > 0 and nw > 0:
        canvas[:nh, :nw] = bilinear_resize(tile, nh, nw)
    return canvas, r


def looks_decoded(out: NDArray[np.float32], grids: NDArray[np.float32], strides: NDArray[np.float32]) -> bool:
    """Whether box columns 0…1 are already decoded centres (pixels) rather than raw per-cell offsets.

    Decoded: xy / stride − grid stays near 0…1 for every anchor. Raw: xy itself stays near 0…1,
    so xy / stride − grid spreads with the grid index. Whichever hypothesis fits better wins.
    """
    xy = out[:, :2].astype(np.float64)
    as_decoded = np.median(np.abs(xy / strides - grids - 0.5))
    as_raw = np.median(np.abs(xy - 0.5))
    return bool(as_decoded < as_raw)


def suggest_strides(n: int, input_size: tuple[int, int]) -> list[tuple[int, ...]]:
    """Stride sets (from 8, 16, 32, 64) that give ``n`` anchor points at ``input_size``."""
    found = []
    for k in range(1, len(KNOWN_STRIDES) + 1):
        for combo in combinations(KNOWN_STRIDES, k):
            if anchor_count(input_size, combo) == n:
                found.append(combo)
    return found


class YoloxDetector:
    """``detect(tile)`` → boxes in tile pixels, from a YOLOX ONNX export (raw or decoded)."""

    def __init__(
        self, path: str | Path, input_size: tuple[int, int] | None = None, strides: Sequence[int] = DEFAULT_STRIDES,
        score_threshold: float = 0.3, nms_threshold: float = 0.45, class_id: int | None = None,
        threads: int = 1, pad_value: float = 114.0, decoded: bool | Literal["auto"] = "auto",
    ) -> None:
        self.path = Path(path)
        strides = tuple(int(s) for s in strides)
        if not strides or any(s < 1 for s in strides) or list(strides) != sorted(set(strides)):
            raise ValueError(f"strides must be increasing positive integers such as 8,16,32 (or 8,16,32,64), got {strides}")
        try:
            self.session = make_session(self.path, threads)
        except Exception as err:  # noqa: BLE001 - onnxruntime's own errors (not ONNX, truncated), a missing file
            raise ValueError(f"not a loadable ONNX model ({type(err).__name__}: {first_line(err)})") from None
        inp = self.session.get_inputs()[0]
        self.input_name = inp.name
        shape = list(inp.shape)
        if len(shape) != 4:
            raise ValueError(f"{self.path}: YOLOX input must be [1, C, H, W], got {shape}")
        self.channels = shape[1] if isinstance(shape[1], int) else 3
        if input_size is None:
            if not (isinstance(shape[2], int) and isinstance(shape[3], int)):
                raise ValueError(f"{self.path}: the model has a dynamic input size {shape}; pass input_size=(H, W)")
            input_size = (shape[2], shape[3])
        self.input_size = (int(input_size[0]), int(input_size[1]))
        if min(self.input_size) < max(strides):
            raise ValueError(f"input size {self.input_size} is smaller than the largest stride {max(strides)}")
        self.strides = strides
        self.grids, self.expanded_strides = yolox_grids(self.input_size, self.strides)
        self.score_threshold = score_threshold
        self.nms_threshold = nms_threshold
        self.class_id = class_id
        self.pad_value = pad_value
        if decoded not in (True, False, "auto"):
            raise ValueError(f"decoded must be True, False or 'auto', got {decoded!r}")
        self.decoded: bool | None = None if decoded == "auto" else bool(decoded)
        self._check_output()

    def _check_output(self) -> None:
        """Run a blank canvas once so that a wrong output shape or stride set fails at load, not mid-run."""
        blank = np.full((1, self.channels, *self.input_size), self.pad_value, np.float32)
        out = np.asarray(self.session.run(None, {self.input_name: blank})[0])
        self._check_shape(out)

    def _check_shape(self, out: NDArray[np.float32]) -> None:
        if out.ndim != 3 or out.shape[0] != 1 or out.shape[2] < 6:
            raise ValueError(f"{self.path}: YOLOX output must be [1, N, 5 + classes], got {list(out.shape)}")
        n = out.shape[1]
        if n != self.grids.shape[0]:
            hint = suggest_strides(n, self.input_size)
            tip = f"; strides {','.join(map(str, hint[0]))} would fit" if hint else ""
            raise ValueError(
                f"{self.path}: YOLOX output has {n} anchor points; input {self.input_size} with strides "
                f"{self.strides} gives {self.grids.shape[0]}{tip}"
            )

    def preprocess(self, tile: NDArray[np.uint8]) -> tuple[NDArray[np.float32], float]:
        canvas, r = letterbox(check_tile(tile), self.input_size, self.pad_value)
        return np.broadcast_to(canvas, (self.channels, *self.input_size)).astype(np.float32)[None], r

    def detect(self, tile: NDArray[np.uint8]) -> list[Box]:
        x, r = self.preprocess(tile)
        (out,) = self.session.run(None, {self.input_name: x})[:1]
        return self.decode(np.asarray(out, dtype=np.float32), r)

    def detect_batch(self, tiles: list[NDArray[np.uint8]]) -> list[list[Box]]:
        return [self.detect(t) for t in tiles]

    def decode(self, out: NDArray[np.float32], ratio: float = 1.0) -> list[Box]:
        """YOLOX output [1, N, 5 + C] → NMS'd boxes in tile pixels (divided by the letterbox ratio)."""
        self._check_shape(out)
        p = out[0]
        if self.decoded is None:
            self.decoded = looks_decoded(p, self.grids, self.expanded_strides)
            log.info("%s: YOLOX export %s", self.path, "decoded in the graph" if self.decoded else "with raw outputs")
        if self.decoded:
            xy, wh = p[:, :2], p[:, 2:4]
        else:
            xy = (p[:, :2] + self.grids) * self.expanded_strides
            wh = np.exp(np.clip(p[:, 2:4], -20.0, 20.0)) * self.expanded_strides
        cls = p[:, 5:]
        cls_score = cls.max(axis=1) if self.class_id is None else cls[:, self.class_id]
        scores = p[:, 4] * cls_score
        sel = scores >= self.score_threshold
        if not np.any(sel):
            return []
        xy, wh, scores = xy[sel], wh[sel], scores[sel].astype(float)
        xyxy = np.concatenate([xy - wh / 2, xy + wh / 2], axis=1).astype(float) / ratio
        keep = nms(xyxy, scores, self.nms_threshold)
        return to_boxes(xyxy[keep], scores[keep])
