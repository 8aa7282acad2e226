"""SubPipe's side-scan images as published, cut into one-side detector tiles.

Layout (SubPipe's README, "The dataset structure")::

    <root>/[DATA/]Chunk<N>/SSS_HF_images/Image/<ts>.pbm                high frequency, 5000 × 500
                                       /YOLO_Annotation/<ts>.txt       one YOLO file per image
                                       /COCO_Annotation/coco_format.json   one COCO file per chunk and band
                          /SSS_LF_images/...                            low frequency, 2500 × 500

An image is a two-sided waterfall: 500 rows of pings (a new image every 20 pings), columns
across track with port on the left, the nadir in the middle and starboard on the right. The
detector sees one side at a time with the nadir on its left (:mod:`pipeinspect.perception.tiles`),
so each image is split at its middle column into a port side (mirrored) and a starboard side,
each side is optionally cut into tiles, and every label box is mapped into each side and tile
it overlaps (a box over the nadir lands on both sides).

Labels: ``labels="auto"`` takes the YOLO file of an image when the band has a
``YOLO_Annotation/`` folder (an image without a file has no pipe, as in YOLO), else the
chunk's COCO file. Values a hair outside [0, 1] are clipped and counted. Every problem
(missing folders, unreadable images, malformed label lines, COCO sizes that disagree with
the image) is collected while the tree is scanned and raised as one :class:`SubPipeError`.

Pixels are decoded lazily, when a tile is asked for (the full set is ~12 GB decoded): the
scan reads only image headers and labels.
"""

from __future__ import annotations

import math
import os
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal, overload

import numpy as np
from numpy.typing import NDArray
from PIL import Image

from pipeinspect.training.labels import LabeledTile, LabelError, entry_kind, read_coco, read_yolo_clipped
from pipeinspect.training.netpbm import NetpbmError, read_netpbm, too_large

Band = Literal["HF", "LF"]
LabelSource = Literal["auto", "yolo", "coco"]
SideName = Literal["port", "starboard"]
IMAGE_DIRS: dict[Band, str] = {"HF": "SSS_HF_images", "LF": "SSS_LF_images"}
IMAGE_EXTS = (".pbm", ".pgm")
LAYOUT = "DATA/Chunk<N>/SSS_{HF,LF}_images/Image/<ts>.pbm"
MAX_LISTED = 5


class SubPipeError(ValueError):
    """Everything wrong with a SubPipe tree, as one message (the first problems, then a count)."""

    def __init__(self, problems: Sequence[str]) -> None:
        self.problems = list(problems)
        shown = "; ".join(self.problems[:MAX_LISTED])
        more = len(self.problems) - MAX_LISTED
        super().__init__(shown + (f"; and {more} more problem(s)" if more > 0 else ""))


@dataclass(frozen=True)
class _Image:
    path: Path
    chunk: str
    band: Band
    width: int
    height: int


@dataclass(frozen=True)
class _TileRef:
    image: int  # index into SubPipeSet.images
    side: SideName
    row0: int
    col0: int  # in side coordinates (0 = nadir)
    rows: int
    cols: int
    boxes: NDArray[np.float64]
    name: str


def axis_starts(n: int, size: int) -> list[int]:
    """Tile starts covering ``[0, n)`` with tiles of ``size``: the fewest tiles, overlap spread evenly."""
    if size >= n:
        return [0]
    k = math.ceil(n / size)
    return [round(i * (n - size) / (k - 1)) for i in range(k)]


def side_boxes(boxes: NDArray[np.float64], width: int) -> dict[SideName, NDArray[np.float64]]:
    """Full-width image boxes → boxes in each side's coordinates (x = distance from the nadir column).

    Port is columns ``[0, half)`` mirrored; starboard is ``[width - half, width)`` (an odd width
    leaves the middle column, the nadir, out of both).
    """
    half = width // 2
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    out: dict[SideName, NDArray[np.float64]] = {}
    x0p, x1p = np.minimum(b[:, 0], half), np.minimum(b[:, 2], half)
    port = np.stack([half - x1p, b[:, 1], half - x0p, b[:, 3]], axis=1)
    out["port"] = port[port[:, 2] > port[:, 0]]
    s0 = width - half
    x0s, x1s = np.maximum(b[:, 0], s0), np.maximum(b[:, 2], s0)
    stbd = np.stack([x0s - s0, b[:, 1], x1s - s0, b[:, 3]], axis=1)
    out["starboard"] = stbd[stbd[:, 2] > stbd[:, 0]]
    return out


def crop_boxes(
    boxes: NDArray[np.float64], row0: int, col0: int, rows: int, cols: int, min_visible: float,
) -> tuple[NDArray[np.float64], int]:
    """Boxes cut to a tile, in tile pixels; (kept, number dropped as too little of them shows).

    A cut box is kept when, on each axis, its visible length is at least ``min_visible`` of the
    smaller of its own length and the tile's: a long pipe box cut by the tile edge stays, a
    corner of a box peeking into the tile goes.
    """
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    c = np.stack([np.clip(b[:, 0] - col0, 0, cols), np.clip(b[:, 1] - row0, 0, rows),
                  np.clip(b[:, 2] - col0, 0, cols), np.clip(b[:, 3] - row0, 0, rows)], axis=1)
    vis_w, vis_h = c[:, 2] - c[:, 0], c[:, 3] - c[:, 1]
    full_w, full_h = b[:, 2] - b[:, 0], b[:, 3] - b[:, 1]
    overlaps = (vis_w > 0) & (vis_h > 0)
    keep = overlaps & (vis_w >= min_visible * np.minimum(full_w, cols) - 1e-9) \
        & (vis_h >= min_visible * np.minimum(full_h, rows) - 1e-9)
    return c[keep], int((overlaps & ~keep).sum())


def split_side(img: NDArray[np.uint8], side: SideName) -> NDArray[np.uint8]:
    """One side of a full-width image, nadir at column 0 (port mirrored)."""
    half = img.shape[1] // 2
    if side == "port":
        return np.ascontiguousarray(img[:, :half][:, ::-1])
    return np.ascontiguousarray(img[:, img.shape[1] - half:])


@dataclass
class SubPipeSet(Sequence[LabeledTile]):
    """The tiles of a SubPipe tree (a sequence; pixels decoded on access) and what loading did."""

    root: Path
    images: list[_Image] = field(default_factory=list)
    refs: list[_TileRef] = field(default_factory=list)
    labels: dict[str, int] = field(default_factory=dict)  # boxes per label source
    clipped: int = 0  # label lines / COCO boxes clipped into the image
    dropped: int = 0  # box parts left out of a tile (too little of the box inside it)
    _cache: tuple[int, NDArray[np.uint8]] | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.refs)

    @overload
    def __getitem__(self, i: int) -> LabeledTile: ...

    @overload
    def __getitem__(self, i: slice) -> list[LabeledTile]: ...

    def __getitem__(self, i: int | slice) -> LabeledTile | list[LabeledTile]:
        if isinstance(i, slice):
            return [self[k] for k in range(*i.indices(len(self)))]
        ref = self.refs[i]
        img = self._pixels(ref.image)
        side = split_side(img, ref.side)
        tile = np.ascontiguousarray(side[ref.row0:ref.row0 + ref.rows, ref.col0:ref.col0 + ref.cols])
        src = self.images[ref.image]
        meta: dict[str, Any] = {"band": src.band, "chunk": src.chunk, "path": str(src.path), "side": ref.side,
                                "row0": ref.row0, "col0": ref.col0, "image_width": src.width}
        return LabeledTile(ref.name, tile, ref.boxes.copy(), meta)

    def __iter__(self) -> Iterator[LabeledTile]:
        for k in range(len(self)):
            yield self[k]

    def _pixels(self, index: int) -> NDArray[np.uint8]:
        if self._cache is not None and self._cache[0] == index:
            return self._cache[1]
        src = self.images[index]
        try:
            img = read_netpbm(src.path)
        except NetpbmError as err:
            raise SubPipeError([str(err)]) from None
        if img.shape != (src.height, src.width):
            raise SubPipeError([f"{src.path}: {img.shape[1]}×{img.shape[0]} pixels, its header said "
                                f"{src.width}×{src.height}"])
        self._cache = (index, img)
        return img

    def summary(self) -> dict[str, Any]:
        bands: dict[str, int] = {}
        for im in self.images:
            bands[im.band] = bands.get(im.band, 0) + 1
        return {"images": len(self.images), "tiles": len(self.refs), "images_per_band": bands,
                "boxes_per_label_source": dict(self.labels), "labels_clipped": self.clipped,
                "box_parts_dropped": self.dropped}


def _band_dirs(root: Path, bands: Sequence[Band], problems: list[str]) -> list[tuple[Band, Path]]:
    """The band folders under ``root``; an entry with a band folder's name that is no folder (a symlink
    loop, a broken link, a file) is a problem: skipping it would drop its images without a word."""
    found: list[tuple[Band, Path]] = []
    for band in bands:
        name = IMAGE_DIRS[band]
        if root.name == name:
            found.append((band, root))
            continue
        dirs = []
        # os.walk, not rglob: rglob passes over an entry it cannot follow; links are not descended into
        for top, dirnames, others in os.walk(root):
            if name in dirnames:
                dirs.append(Path(top) / name)
            if name in others:
                p = Path(top) / name
                problems.append(f"{p}: {entry_kind(p)}, not a folder (expected {LAYOUT})")
        found.extend((band, d) for d in sorted(dirs))
    return found


def _header(path: Path) -> tuple[int, int]:
    """(width, height) from the image header, without decoding the pixels."""
    with path.open("rb") as f:
        magic = f.read(2)
    if magic not in (b"P1", b"P2", b"P4", b"P5"):
        raise NetpbmError(f"{path}: not a netpbm grey/bit image (magic {magic!r}; expected P1, P2, P4 or P5)")
    try:
        with Image.open(path) as im:
            w, h = im.size
    except Image.DecompressionBombError as err:
        raise NetpbmError(f"{path}: {too_large(err)}") from None
    except (OSError, ValueError, SyntaxError) as err:
        raise NetpbmError(f"{path}: not a readable netpbm image: {err}") from None
    if w < 2 or h < 1:
        raise NetpbmError(f"{path}: {w}×{h} pixels; a two-sided image needs at least 2 columns")
    return w, h


def _coco(folder: Path, problems: list[str]) -> dict[str, tuple[dict[str, Any], NDArray[np.float64]]] | None:
    path = folder / "COCO_Annotation" / "coco_format.json"
    if not path.is_file():
        return None
    try:
        return {Path(k).name: v for k, v in read_coco(path).items()}
    except LabelError as err:
        problems.append(str(err))
        return {}


def _clip_pixels(boxes: NDArray[np.float64], w: int, h: int, tol: float) -> tuple[NDArray[np.float64], int, bool]:
    """COCO boxes clipped to the image: (boxes, how many were clipped, whether all lay within tolerance)."""
    b = np.asarray(boxes, dtype=float).reshape(-1, 4)
    lo_x, lo_y, hi_x, hi_y = -tol * w, -tol * h, w * (1 + tol), h * (1 + tol)
    ok = bool(np.all((b[:, 0] >= lo_x) & (b[:, 1] >= lo_y) & (b[:, 2] <= hi_x) & (b[:, 3] <= hi_y)))
    c = np.stack([np.clip(b[:, 0], 0, w), np.clip(b[:, 1], 0, h), np.clip(b[:, 2], 0, w), np.clip(b[:, 3], 0, h)], 1)
    changed = int(np.any(np.abs(c - b) > 1e-9, axis=1).sum())
    return c[(c[:, 2] > c[:, 0]) & (c[:, 3] > c[:, 1])], changed, ok


def read_subpipe(
    root: str | Path, bands: Sequence[Band] = ("HF", "LF"), labels: LabelSource = "auto",
    tile: tuple[int, int] | None = None, min_visible: float = 0.5, clip_tolerance: float = 0.01,
) -> SubPipeSet:
    """Scan a SubPipe tree (the dataset root, its ``DATA/``, a chunk or one ``SSS_*_images`` folder).

    ``tile`` = (rows, cols) cuts each side into tiles of at most that size (None: one tile per
    side). Raises :class:`SubPipeError` naming every problem found.
    """
    root = Path(root)
    if not root.is_dir():
        raise SubPipeError([f"{root}: not a folder (expected a SubPipe tree, {LAYOUT})"])
    unknown = [b for b in bands if b not in IMAGE_DIRS]
    if unknown or not bands:
        raise SubPipeError([f"bands: expected HF and/or LF, got {list(bands)}"])
    if labels not in ("auto", "yolo", "coco"):
        raise SubPipeError([f"labels: expected auto, yolo or coco, got {labels!r}"])
    if tile is not None and (tile[0] < 1 or tile[1] < 1):
        raise SubPipeError([f"tile: expected positive ROWS COLS, got {tile}"])
    problems: list[str] = []
    dirs = _band_dirs(root, bands, problems)
    if not dirs and not problems:
        raise SubPipeError([f"{root}: no {' or '.join(IMAGE_DIRS[b] for b in bands)} folder (expected {LAYOUT})"])
    out = SubPipeSet(root)
    for band, folder in dirs:
        image_dir = folder / "Image"
        if not image_dir.is_dir():
            problems.append(f"{folder}: no Image/ folder (expected {LAYOUT})")
            continue
        yolo_dir = folder / "YOLO_Annotation"
        source = labels if labels != "auto" else ("yolo" if yolo_dir.is_dir() else "coco")
        coco = _coco(folder, problems) if source == "coco" else None
        if source == "yolo" and not yolo_dir.is_dir():
            problems.append(f"{folder}: no YOLO_Annotation/ folder beside Image/")
            continue
        if source == "coco" and coco is None:
            problems.append(f"{folder}: no labels: neither YOLO_Annotation/<ts>.txt nor "
                            "COCO_Annotation/coco_format.json beside Image/")
            continue
        named = sorted(p for p in image_dir.iterdir() if p.suffix.lower() in IMAGE_EXTS)
        # an image's name on a link loop or a folder: skipped, its labels would go unread without a word
        problems.extend(f"{p}: {entry_kind(p)}, not an image file (expected {LAYOUT})" for p in named if not p.is_file())
        paths = [p for p in named if p.is_file()]
        if not paths:
            problems.append(f"{image_dir}: no .pbm images")
            continue
        chunk = folder.parent.relative_to(root).as_posix() if folder != root else "."
        for path in paths:
            try:
                w, h = _header(path)
            except NetpbmError as err:
                problems.append(str(err))
                continue
            try:
                boxes = _labels(path, w, h, source, yolo_dir, coco, clip_tolerance, out)
            except LabelError as err:
                problems.append(str(err))
                continue
            out.labels[source] = out.labels.get(source, 0) + len(boxes)
            index = len(out.images)
            out.images.append(_Image(path, chunk, band, w, h))
            _add_tiles(out, index, boxes, tile, min_visible)
    if problems:
        raise SubPipeError(problems)
    return out


def _labels(
    path: Path, w: int, h: int, source: str, yolo_dir: Path,
    coco: dict[str, tuple[dict[str, Any], NDArray[np.float64]]] | None, tol: float, out: SubPipeSet,
) -> NDArray[np.float64]:
    if source == "yolo":
        label = yolo_dir / f"{path.stem}.txt"
        if not label.is_file():
            return np.zeros((0, 4))
        boxes, clipped = read_yolo_clipped(label, w, h, tol)
        out.clipped += clipped
        return boxes
    assert coco is not None
    if path.name not in coco:
        return np.zeros((0, 4))
    entry, boxes = coco[path.name]
    cw, ch = entry.get("width"), entry.get("height")
    if (cw is not None and int(cw) != w) or (ch is not None and int(ch) != h):
        raise LabelError(f"{path}: {w}×{h} pixels, its COCO entry says {cw}×{ch}")
    boxes, clipped, ok = _clip_pixels(boxes, w, h, tol)
    if not ok:
        raise LabelError(f"{path}: a COCO box lies more than {tol:g} of the image outside it")
    out.clipped += clipped
    return boxes


def _add_tiles(out: SubPipeSet, index: int, boxes: NDArray[np.float64], tile: tuple[int, int] | None,
               min_visible: float) -> None:
    src = out.images[index]
    half = src.width // 2
    rows, cols = tile if tile is not None else (src.height, half)
    rows, cols = min(rows, src.height), min(cols, half)
    for side, sboxes in side_boxes(boxes, src.width).items():
        for r0 in axis_starts(src.height, rows):
            for c0 in axis_starts(half, cols):
                kept, dropped = crop_boxes(sboxes, r0, c0, rows, cols, min_visible)
                out.dropped += dropped
                name = f"{src.chunk}/{src.band}/{src.path.stem}/{side}"
                if tile is not None:
                    name += f"/r{r0}c{c0}"
                out.refs.append(_TileRef(index, side, r0, c0, rows, cols, kept, name))
