"""Box labels in the two formats SubPipe ships: YOLO ``.txt`` per image and COCO ``.json``.

YOLO: one line per box, ``class cx cy w h`` normalised to [0, 1] by image width/height.
COCO: ``images`` (id, file_name, width, height), ``annotations`` (image_id, category_id,
bbox = [x, y, w, h] in pixels), ``categories``.
"""

from __future__ import annotations

import errno
import json
import math
import os
import stat
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, TypeGuard

import numpy as np
from numpy.typing import NDArray

from pipeinspect.config.errors import short_repr

CATEGORY = {"id": 1, "name": "pipeline"}


class LabelError(ValueError):
    pass


@dataclass
class LabeledTile:
    """A grey image with its pipe boxes (pixels, x0 y0 x1 y1) and optional sonar metadata."""

    name: str
    image: NDArray[np.uint8]
    boxes: NDArray[np.float64]
    meta: dict[str, Any] = field(default_factory=dict)


def read_yolo(path: Path, width: int, height: int, classes: Sequence[int] | None = None) -> NDArray[np.float64]:
    """Boxes (pixels, xyxy) from a YOLO label file; a malformed line names the file and line."""
    return _read_yolo(path, width, height, classes, None)[0]


def read_yolo_clipped(
    path: Path, width: int, height: int, tolerance: float = 0.01, classes: Sequence[int] | None = None,
) -> tuple[NDArray[np.float64], int]:
    """Like :func:`read_yolo`, but values up to ``tolerance`` outside [0, 1] are accepted and every box is
    clipped to the image; returns (boxes, number of label lines that needed clipping).

    Annotation tools round (``0 0.5 0.5 1.000001 0.2``) or let a box stick out of the image by a
    pixel; such a line is a real label, not a malformed one.
    """
    return _read_yolo(path, width, height, classes, tolerance)


def _read_yolo(
    path: Path, width: int, height: int, classes: Sequence[int] | None, tolerance: float | None,
) -> tuple[NDArray[np.float64], int]:
    boxes = []
    clipped = 0
    try:
        text_all = path.read_text()
    except (OSError, UnicodeDecodeError) as err:
        raise LabelError(f"{path}: unreadable YOLO label file ({err})") from None
    lo, hi = (0.0, 1.0) if tolerance is None else (-tolerance, 1.0 + tolerance)
    for lineno, line in enumerate(text_all.splitlines(), start=1):
        text = line.strip()
        if not text or text.startswith("#"):
            continue
        parts = text.split()
        if len(parts) != 5:
            raise LabelError(f"{path}:{lineno}: expected 'class cx cy w h' (5 fields), got {len(parts)}: {text!r}")
        # ASCII digits only: int() would also take '-1', '+0', '1_0' and other scripts' digits
        if not (parts[0].isascii() and parts[0].isdigit()):
            raise LabelError(f"{path}:{lineno}: class id must be a non-negative integer (0, 1, ...), "
                             f"got {short_repr(parts[0])} in {text!r}")
        try:
            cls = int(parts[0])
            cx, cy, w, h = (float(p) for p in parts[1:])
        except ValueError:
            raise LabelError(f"{path}:{lineno}: non-numeric field in {text!r}") from None
        if not all(lo <= v <= hi for v in (cx, cy)) or not (0.0 < w <= hi and 0.0 < h <= hi):
            within = "[0, 1]" if tolerance is None else f"[0, 1] (±{tolerance:g})"
            raise LabelError(f"{path}:{lineno}: values must be normalised to {within} (w, h > 0), got {text!r}")
        if classes is not None and cls not in classes:
            continue
        box = [cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]
        if tolerance is not None:
            inside = [min(max(v, 0.0), 1.0) for v in box]
            if inside != box or not all(0.0 <= v <= 1.0 for v in (cx, cy, w, h)):
                clipped += 1
            if inside[2] <= inside[0] or inside[3] <= inside[1]:
                raise LabelError(f"{path}:{lineno}: the box lies outside the image: {text!r}")
            box = inside
        boxes.append([box[0] * width, box[1] * height, box[2] * width, box[3] * height])
    return np.asarray(boxes, dtype=float).reshape(-1, 4), clipped


def yolo_lines(boxes: NDArray[np.float64], width: int, height: int, cls: int = 0) -> str:
    lines = []
    for x0, y0, x1, y1 in np.asarray(boxes, dtype=float).reshape(-1, 4):
        cx, cy = (x0 + x1) / 2 / width, (y0 + y1) / 2 / height
        w, h = (x1 - x0) / width, (y1 - y0) / height
        lines.append(f"{cls} {cx:.6f} {cy:.6f} {w:.6f} {h:.6f}")
    return "\n".join(lines) + ("\n" if lines else "")


def coco_document(tiles: Sequence[LabeledTile], file_names: Sequence[str]) -> dict[str, Any]:
    images: list[dict[str, Any]] = []
    annotations: list[dict[str, Any]] = []
    for i, (tile, fname) in enumerate(zip(tiles, file_names, strict=True), start=1):
        h, w = tile.image.shape
        entry: dict[str, Any] = {"id": i, "file_name": fname, "width": w, "height": h}
        if tile.meta:
            entry["sonar"] = tile.meta
        images.append(entry)
        for x0, y0, x1, y1 in tile.boxes:
            bw, bh = float(x1 - x0), float(y1 - y0)
            annotations.append({
                "id": len(annotations) + 1, "image_id": i, "category_id": CATEGORY["id"],
                "bbox": [round(float(x0), 3), round(float(y0), 3), round(bw, 3), round(bh, 3)],
                "area": round(bw * bh, 3), "iscrowd": 0,
            })
    return {"images": images, "annotations": annotations, "categories": [CATEGORY]}


def entry_kind(path: Path) -> str:
    """What ``path`` is, in words, for an error about a file that is not a regular one."""
    try:
        mode = os.stat(path).st_mode
    except OSError as err:
        if err.errno == errno.ELOOP:
            return "a symlink loop"
        return "a broken symlink" if os.path.islink(path) else "missing"
    for test, what in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a fifo"), (stat.S_ISSOCK, "a socket"),
                       (stat.S_ISCHR, "a device"), (stat.S_ISBLK, "a device"), (stat.S_ISREG, "a regular file")):
        if test(mode):
            return what
    return "not a regular file"


def is_finite_number(v: Any) -> bool:
    """A JSON number (not a boolean) that is finite."""
    return isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v)


def _is_int(v: Any) -> TypeGuard[int]:
    return isinstance(v, int) and not isinstance(v, bool)


def read_coco(path: Path) -> dict[str, tuple[dict[str, Any], NDArray[np.float64]]]:
    """file_name → (image entry, boxes xyxy) for every image in a COCO file; :class:`LabelError` naming the
    file and the entry for anything else (a missing key, a value of the wrong type, an id used twice)."""
    try:
        doc = json.loads(path.read_text())
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise LabelError(f"{path}: not a COCO detection file ({type(err).__name__}: {err})") from None
    if not isinstance(doc, dict) or not isinstance(doc.get("images"), list):
        raise LabelError(f"{path}: not a COCO detection file (expected a JSON object with an 'images' list, "
                         f"got {short_repr(doc if not isinstance(doc, dict) else doc.get('images'))})")
    images: dict[int, dict[str, Any]] = {}
    names: set[str] = set()
    for k, im in enumerate(doc["images"]):
        where = f"{path}: images[{k}]"
        if not isinstance(im, dict):
            raise LabelError(f"{where}: expected an object with 'id' and 'file_name', got {short_repr(im)}")
        iid, fname = im.get("id"), im.get("file_name")
        if not _is_int(iid):
            raise LabelError(f"{where}: 'id' must be an integer, got {short_repr(iid)}")
        if not isinstance(fname, str) or not fname:
            raise LabelError(f"{where}: 'file_name' must be a non-empty string, got {short_repr(fname)}")
        if iid in images:
            raise LabelError(f"{where}: id {iid} is used twice")
        if fname in names:
            raise LabelError(f"{where}: file_name {fname!r} is listed twice")
        for key in ("width", "height"):
            v = im.get(key)
            if v is not None and not (_is_int(v) and v > 0):
                raise LabelError(f"{where}: '{key}' must be a positive integer (pixels), got {short_repr(v)}")
        images[iid] = im
        names.add(fname)
    anns = doc.get("annotations", [])
    if not isinstance(anns, list):
        raise LabelError(f"{path}: 'annotations' must be a list, got {short_repr(anns)}")
    per: dict[int, list[list[float]]] = {i: [] for i in images}
    for k, ann in enumerate(anns):
        where = f"{path}: annotations[{k}]"
        if not isinstance(ann, dict):
            raise LabelError(f"{where}: expected an object with 'image_id' and 'bbox', got {short_repr(ann)}")
        bbox, iid = ann.get("bbox"), ann.get("image_id")
        if not isinstance(bbox, list) or len(bbox) != 4 or not all(is_finite_number(v) for v in bbox):
            raise LabelError(f"{where}: 'bbox' must be [x, y, w, h], 4 finite numbers, got {short_repr(bbox)}")
        x, y, w, h = (float(v) for v in bbox)
        if w < 0 or h < 0:
            raise LabelError(f"{where}: 'bbox' [x, y, w, h] must have w, h >= 0, got {short_repr(bbox)}")
        if not _is_int(iid) or iid not in per:
            raise LabelError(f"{where} refers to unknown image_id {short_repr(iid)}")
        per[iid].append([x, y, x + w, y + h])
    return {
        str(im["file_name"]): (im, np.asarray(per[i], dtype=float).reshape(-1, 4)) for i, im in images.items()
    }
