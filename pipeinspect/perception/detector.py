"""The shipped pipeline detector: a small anchor-free (CenterNet-style) model run with ONNX Runtime.

The graph (exported by :mod:`pipeinspect.training.train`) takes ``tile`` [B, 1, H, W]
float32 in [0, 1] and returns, on a grid of stride ``s``:

- ``heat`` [B, 1, H/s, W/s] — pipe-centre probability per cell,
- ``peak`` [B, 1, H/s, W/s] — 3×3 max-pool of ``heat`` (a cell is a peak where they are equal),
- ``reg``  [B, 4, H/s, W/s] — centre offset in the cell (cells) and log box size (cells),
- ``orient`` [B, 2, H/s, W/s] — (v2 models) the streak direction θ in the tile as
  (cos 2θ, sin 2θ): a pipe's axis is defined modulo π.

v2 models take the robust-normalised tile (:func:`normalise_tile`, metadata ``input_norm``)
instead of grey / 255, so the absolute brightness of foreign imagery matters less.
Decoding here is numpy only: peaks above the score threshold → boxes → NMS. With
``flip_average`` each tile is also run with its ping order reversed (flying the other way, a
view the model was trained on) and the two sets of maps are averaged, cell for cell, before
decoding: on held-out tiles and on two foreign renderers' imagery AP50 rose by 0.01–0.05 at
twice the inference cost (docs/perception.md).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path
from typing import Protocol

import numpy as np
import onnxruntime as ort
from numpy.typing import NDArray
from scipy.ndimage import maximum_filter

from pipeinspect import resources
from pipeinspect.perception.boxes import Box, nms, to_boxes
from pipeinspect.perception.tiles import area_resize, normalise_tile

FORMAT = "pipeinspect-centernet-v1"
FORMAT_V2 = "pipeinspect-centernet-v2"
INPUT_NORM = "median-p95"
MAX_INPUT = 8192  # pixels: the largest model input side accepted from a model's metadata


def default_model_path() -> Path:
    """The model the mission and the CLI use: the domain-randomised one (see docs/perception.md)."""
    return randomised_model_path()


def randomised_model_path() -> Path:
    """The domain-randomised model with the orientation output (v6: trained with hard negatives too)."""
    return resources.model_file("pipe_detector_dr.onnx")


def narrow_model_path() -> Path:
    """The first model (v1), trained on the narrow generator (crossings within 45°, the renderer's look)."""
    return resources.model_file("pipe_detector.onnx")


class Detector(Protocol):
    """What the online detector needs of a backend."""

    input_size: tuple[int, int]

    def detect(self, tile: NDArray[np.uint8]) -> list[Box]: ...

    def detect_batch(self, tiles: list[NDArray[np.uint8]]) -> list[list[Box]]: ...


def model_identity(path: str | Path | None = None) -> dict[str, str]:
    """Which model a run flies (file and content digest), for its metrics: a run is repeatable only with it."""
    p = Path(path) if path is not None else default_model_path()
    digest = hashlib.sha256(p.read_bytes()).hexdigest()[:16]
    return {"file": str(p.resolve()), "sha256_16": digest}


def check_model(path: str | Path, flag: str = "--model") -> Path:
    """``path`` as a usable detector model, or a :class:`ConfigError` naming ``flag`` and what is wrong."""
    from pipeinspect.config.errors import ConfigError

    p = Path(path)
    if not p.is_file():
        raise ConfigError(f"{flag} {p}: no such file (expected a pipeinspect detector ONNX file)")
    try:
        read_info(make_session(p, 1), p)
    except ValueError as err:
        raise ConfigError(f"{flag} {err}") from None
    except Exception as err:  # noqa: BLE001 - onnxruntime's own errors (not ONNX, truncated, unknown ops)
        raise ConfigError(f"{flag} {p}: not a loadable ONNX model ({type(err).__name__}: {first_line(err)})") from None
    return p


def first_line(err: BaseException) -> str:
    """The first non-empty line of an error (onnxruntime's run over several)."""
    lines = [line.strip() for line in str(err).splitlines() if line.strip()]
    return lines[0] if lines else "no detail"


def chosen_model(path: str | Path | None, perception: str, needs: str) -> Path | None:
    """``--model`` as the absolute path of a usable detector, None when not given; refused (naming
    ``needs``, how to fly the detector) where the run's perception is not the detector."""
    if path is None:
        return None
    if perception != "detector":
        from pipeinspect.config.errors import ConfigError

        raise ConfigError(f"--model: applies to {needs} only (got {perception} perception)")
    return check_model(path).resolve()


def make_session(path: Path, threads: int) -> ort.InferenceSession:
    if not path.is_file():
        raise FileNotFoundError(f"detector model not found: {path}")
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
    opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
    opts.log_severity_level = 3
    return ort.InferenceSession(str(path), sess_options=opts, providers=["CPUExecutionProvider"])


def check_tile(tile: NDArray[np.generic]) -> NDArray[np.uint8]:
    a = np.asarray(tile)
    if a.ndim != 2 or a.size == 0:
        raise ValueError(f"a detector tile must be a non-empty 2-D grey image (H×W), got shape {a.shape}")
    if a.dtype != np.uint8:
        raise ValueError(f"a detector tile must be uint8, got {a.dtype}")
    return a


@dataclass(frozen=True)
class ModelInfo:
    input_size: tuple[int, int]
    stride: int
    input_norm: str | None = None  # None: grey / 255
    orientation: bool = False
    score_threshold: float | None = None  # the model's operating point, where its metadata gives one


def read_info(session: ort.InferenceSession, path: Path) -> ModelInfo:
    meta = session.get_modelmeta().custom_metadata_map
    if meta.get("format") not in (FORMAT, FORMAT_V2):
        raise ValueError(f"{path}: not a pipeinspect detector (metadata format {meta.get('format')!r}, "
                         f"expected {FORMAT!r} or {FORMAT_V2!r})")
    norm = meta.get("input_norm")
    if norm not in (None, INPUT_NORM):
        raise ValueError(f"{path}: unknown input normalisation {norm!r} (expected {INPUT_NORM!r})")
    for key in ("input_size", "stride"):
        if key not in meta:
            raise ValueError(f"{path}: metadata has no {key!r} (a pipeinspect detector export names it)")
    try:
        size = json.loads(meta["input_size"])
        stride = int(meta["stride"])
    except ValueError:
        raise ValueError(f"{path}: metadata input_size must be [H, W] and stride an integer, got "
                         f"{meta['input_size']!r} and {meta['stride']!r}") from None
    if (not isinstance(size, list) or len(size) != 2 or not all(isinstance(v, int) and 8 <= v <= MAX_INPUT for v in size)
            or not 1 <= stride <= min(size)):
        raise ValueError(f"{path}: metadata input_size must be [H, W] with 8 <= H, W <= {MAX_INPUT} and stride an "
                         f"integer in [1, min(H, W)], got {meta['input_size']!r} and {meta['stride']!r}")
    outputs = {o.name for o in session.get_outputs()}
    _check_graph(session, path, (size[0], size[1]), stride)
    thr = meta.get("score_threshold")
    try:
        threshold = None if thr is None else float(thr)
    except ValueError:
        raise ValueError(f"{path}: metadata score_threshold must be a number, got {thr!r}") from None
    if threshold is not None and not 0.0 < threshold <= 1.0:
        raise ValueError(f"{path}: metadata score_threshold must lie in (0, 1], got {threshold}")
    return ModelInfo((int(size[0]), int(size[1])), stride, norm, "orient" in outputs, threshold)


def _check_graph(session: ort.InferenceSession, path: Path, size: tuple[int, int], stride: int) -> None:
    """The graph's input and outputs are those of the detector its metadata claims (where the graph fixes them)."""
    inputs = session.get_inputs()
    if [i.name for i in inputs] != ["tile"]:
        raise ValueError(f"{path}: the graph's inputs are {[i.name for i in inputs]}; a pipeinspect detector takes "
                         "one input 'tile' [B, 1, H, W]")

    def fits(shape: list[object], want: list[int | None]) -> bool:
        return len(shape) == len(want) and all(w is None or not isinstance(d, int) or d == w
                                               for d, w in zip(shape, want, strict=True))

    h, w = size
    if not fits(list(inputs[0].shape), [None, 1, h, w]):
        raise ValueError(f"{path}: input 'tile' has shape {inputs[0].shape}; expected [B, 1, {h}, {w}] "
                         "(the metadata's input_size)")
    shapes = {o.name: list(o.shape) for o in session.get_outputs()}
    channels = {"heat": 1, "peak": 1, "reg": 4, "orient": 2}
    missing = [name for name in ("heat", "peak", "reg") if name not in shapes]
    if missing:
        raise ValueError(f"{path}: the graph has no output {', '.join(missing)} (outputs: {sorted(shapes)}); "
                         "a pipeinspect detector gives heat, peak, reg [B, C, H/stride, W/stride]")
    for name, c in channels.items():
        if name in shapes and not fits(shapes[name], [None, c, h // stride, w // stride]):
            raise ValueError(f"{path}: output {name!r} has shape {shapes[name]}; expected "
                             f"[B, {c}, {h // stride}, {w // stride}] (input_size / stride)")


class OnnxDetector:
    """The project's detector: ``detect(tile)`` → boxes in the tile's pixels."""

    def __init__(
        self, path: str | Path | None = None, threads: int = 1, score_threshold: float | None = None,
        nms_threshold: float = 0.3, max_detections: int = 20, flip_average: bool = False,
    ) -> None:
        """``score_threshold`` None: the model's operating point from its metadata, else 0.3.
        ``flip_average``: average the maps of each tile and of its ping order reversed."""
        self.path = Path(path) if path is not None else default_model_path()
        self.session = make_session(self.path, threads)
        info = read_info(self.session, self.path)
        self.input_size = info.input_size
        self.stride = info.stride
        self.input_norm = info.input_norm
        self.outputs = ["heat", "peak", "reg"] + (["orient"] if info.orientation else [])
        if score_threshold is None:
            score_threshold = info.score_threshold if info.score_threshold is not None else 0.3
        self.score_threshold = score_threshold
        self.nms_threshold = nms_threshold
        self.max_detections = max_detections
        # (a row flip maps each grid cell onto another only when the rows fill whole cells)
        self.flip_average = flip_average and self.input_size[0] % self.stride == 0

    def preprocess(self, tile: NDArray[np.uint8]) -> NDArray[np.float32]:
        a = check_tile(tile)
        h, w = self.input_size
        x: NDArray[np.float32]
        if self.input_norm is not None:
            x = normalise_tile(a)  # before resizing: the percentiles of the tile as the sonar gave it
        else:
            x = np.asarray(a, dtype=np.float32) * np.float32(1.0 / 255.0)
        if x.shape != (h, w):
            x = area_resize(x, h, w)
        return x[None]

    def detect(self, tile: NDArray[np.uint8]) -> list[Box]:
        return self.detect_batch([tile])[0]

    def detect_batch(self, tiles: list[NDArray[np.uint8]]) -> list[list[Box]]:
        """One inference call for several tiles (the two sides of a window)."""
        if not tiles:
            return []
        x = np.stack([self.preprocess(t) for t in tiles])
        if self.flip_average:
            heat, peak, reg, orient = self._flip_averaged(x)
        else:
            res = self.session.run(self.outputs, {"tile": x})
            heat, peak, reg = res[:3]
            orient = res[3] if len(res) > 3 else None
        out = []
        for i, t in enumerate(tiles):
            sy = t.shape[0] / self.input_size[0]
            sx = t.shape[1] / self.input_size[1]
            boxes = self.decode(heat[i, 0], peak[i, 0], reg[i], None if orient is None else orient[i])
            out.append([b.scaled(sx, sy) for b in boxes])
        return out

    def _flip_averaged(self, x: NDArray[np.float32]) -> tuple[NDArray[np.float32], NDArray[np.float32],
                                                              NDArray[np.float32], NDArray[np.float32] | None]:
        """The maps of tiles ``x`` [B, 1, H, W] averaged with those of the tiles with their ping order
        reversed, mapped back (the cell rows reversed, the offset in the cell mirrored, the streak
        angle negated); the peaks found again on the averaged heat."""
        b = x.shape[0]
        res = self.session.run(self.outputs, {"tile": np.concatenate([x, x[:, :, ::-1, :]])})
        heat = 0.5 * (res[0][:b] + res[0][b:, :, ::-1, :])
        flipped = res[2][b:, :, ::-1, :].copy()
        flipped[:, 1] = 1.0 - flipped[:, 1]
        reg = 0.5 * (res[2][:b] + flipped)
        orient = None
        if len(res) > 3:
            o = res[3][b:, :, ::-1, :].copy()
            o[:, 1] = -o[:, 1]
            orient = 0.5 * (res[3][:b] + o)
        peak = maximum_filter(heat, size=(1, 1, 3, 3), mode="constant", cval=-1.0)
        return heat, peak, reg, orient

    def decode(
        self, heat: NDArray[np.float32], peak: NDArray[np.float32], reg: NDArray[np.float32],
        orient: NDArray[np.float32] | None = None,
    ) -> list[Box]:
        """Peaks of one heat map → boxes in model-input pixels (with the streak angle, given ``orient``)."""
        mask = (heat >= peak) & (heat >= self.score_threshold)
        ys, xs = np.nonzero(mask)
        if ys.size == 0:
            return []
        scores = heat[ys, xs].astype(float)
        if scores.size > self.max_detections * 4:
            top = np.argsort(-scores)[: self.max_detections * 4]
            ys, xs, scores = ys[top], xs[top], scores[top]
        s = float(self.stride)
        cx = (xs + reg[0, ys, xs]) * s
        cy = (ys + reg[1, ys, xs]) * s
        w = np.exp(np.clip(reg[2, ys, xs], -8.0, 8.0)) * s
        h = np.exp(np.clip(reg[3, ys, xs], -8.0, 8.0)) * s
        hh, ww = self.input_size
        xyxy = np.stack([
            np.clip(cx - w / 2, 0, ww), np.clip(cy - h / 2, 0, hh), np.clip(cx + w / 2, 0, ww), np.clip(cy + h / 2, 0, hh)
        ], axis=1)
        if orient is None:
            keep = nms(xyxy, scores, self.nms_threshold)[: self.max_detections]
            return to_boxes(xyxy[keep], scores[keep])
        angles = (0.5 * np.arctan2(orient[1, ys, xs], orient[0, ys, xs])) % np.pi
        keep = nms(xyxy, scores, self.nms_threshold, angles)[: self.max_detections]
        return to_boxes(xyxy[keep], scores[keep], angles[keep])
