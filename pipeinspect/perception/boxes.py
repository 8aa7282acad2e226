"""Axis-aligned boxes in tile pixels, IoU and greedy non-maximum suppression."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray


@dataclass(frozen=True, slots=True)
class Box:
    """A detection in tile pixels: corners (x0, y0) top-left, (x1, y1) bottom-right, and a score.

    Pixel ``i`` covers ``[i, i + 1)``, so the centre of a box over pixel columns 3..5 is 4.5.
    ``angle``, when the detector gives it, is the direction of the pipe's streak in the same
    pixels: radians from the +x (column) axis towards +y (rows, downwards), modulo π.
    """

    x0: float
    y0: float
    x1: float
    y1: float
    score: float = 1.0
    angle: float | None = None

    @property
    def cx(self) -> float:
        return 0.5 * (self.x0 + self.x1)

    @property
    def cy(self) -> float:
        return 0.5 * (self.y0 + self.y1)

    @property
    def width(self) -> float:
        return self.x1 - self.x0

    @property
    def height(self) -> float:
        return self.y1 - self.y0

    def scaled(self, sx: float, sy: float, dx: float = 0.0, dy: float = 0.0) -> Box:
        """The box mapped by x → x·sx + dx, y → y·sy + dy (tile ↔ waterfall coordinates).

        The streak direction follows the (possibly anisotropic) scaling.
        """
        angle = None
        if self.angle is not None:
            angle = math.atan2(math.sin(self.angle) * sy, math.cos(self.angle) * sx) % math.pi
        return Box(self.x0 * sx + dx, self.y0 * sy + dy, self.x1 * sx + dx, self.y1 * sy + dy, self.score, angle)


def iou_matrix(a: NDArray[np.float64], b: NDArray[np.float64]) -> NDArray[np.float64]:
    """IoU of every box in ``a`` (M×4, x0 y0 x1 y1) with every box in ``b`` (K×4)."""
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    ix0 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy0 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix1 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy1 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix1 - ix0, 0.0, None) * np.clip(iy1 - iy0, 0.0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    return np.where(union > 0.0, inter / np.where(union > 0.0, union, 1.0), 0.0)


def nms(
    boxes: NDArray[np.float64], scores: NDArray[np.float64], iou_threshold: float,
    angles: NDArray[np.float64] | None = None, min_angle_diff: float = math.radians(30.0),
) -> NDArray[np.intp]:
    """Greedy NMS: indices of the kept boxes, highest score first.

    With ``angles`` (streak directions, modulo π) a box suppresses only boxes that overlap it
    *and* run within ``min_angle_diff`` of its direction: two pipes crossing in one tile have
    heavily overlapping boxes (IoU 0.4 is common) but different directions.
    """
    boxes = np.asarray(boxes, dtype=float).reshape(-1, 4)
    order = np.argsort(-np.asarray(scores, dtype=float), kind="stable")
    keep: list[int] = []
    while order.size:
        i = int(order[0])
        keep.append(i)
        if order.size == 1:
            break
        rest = order[1:]
        suppress = iou_matrix(boxes[i : i + 1], boxes[rest])[0] > iou_threshold
        if angles is not None:
            d = np.abs(np.asarray(angles, dtype=float)[rest] - float(angles[i])) % math.pi
            suppress &= np.minimum(d, math.pi - d) < min_angle_diff
        order = rest[~suppress]
    return np.asarray(keep, dtype=np.intp)


def to_boxes(
    xyxy: NDArray[np.float64], scores: NDArray[np.float64], angles: NDArray[np.float64] | None = None,
) -> list[Box]:
    if angles is None:
        return [Box(float(b[0]), float(b[1]), float(b[2]), float(b[3]), float(s)) for b, s in zip(xyxy, scores, strict=True)]
    return [Box(float(b[0]), float(b[1]), float(b[2]), float(b[3]), float(s), float(a))
            for b, s, a in zip(xyxy, scores, angles, strict=True)]
