"""Detector evaluation: AP50, recall and precision, centre error in metres, orientation, latency;
AP50 per condition.

The centre error goes through the sonar geometry of each tile (its range, samples per side,
altitude and metres per ping; one- or two-sided): a box centre → (slant range → ground range,
ping → along track distance), so it is the error of the position a georeferenced detection
would have. The orientation error is that of the pipe's ground direction the detection gives
(:func:`pipeinspect.perception.georef.axis_bearing`), against the true one, modulo 180°.
The cross-pipe error is the part of the centre error across the true pipe: how far the position a
detection gives lies off the pipe. Where along the pipe a box ends (the tile's edge, the nadir, a
buried stretch) moves its centre along the pipe, which the mission's track does not mind.
Tiles without sonar metadata (e.g. SubPipe) get AP/recall/precision only.

AP50 per bin (:data:`BINS`): crossing angle, burial and ground range are properties of each
true pipe (from the generator's metadata): a bin counts its own pipes; a detection matched
to a pipe of another bin is ignored (COCO's rule for area ranges); an unmatched detection is
a false alarm in the bin of its own predicted crossing angle / ground range, and in every
burial bin (burial cannot be seen from a false alarm). One- vs two-sided bins take whole tiles.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeinspect.perception.boxes import Box, iou_matrix
from pipeinspect.perception.detector import Detector
from pipeinspect.perception.georef import axis_bearing
from pipeinspect.training.labels import LabeledTile

GEOMETRY_KEYS = frozenset({"range", "samples_per_side", "altitude", "window_pings", "m_per_ping"})
# condition → (metadata key per true box, scale to the bin's unit, bins [lo, hi])
BINS: dict[str, tuple[str, float, tuple[tuple[float, float], ...]]] = {
    "crossing_deg": ("box_crossing_deg", 1.0, ((0, 15), (15, 45), (45, 75), (75, 90))),
    "burial_pct": ("box_burial", 100.0, ((0, 25), (25, 75), (75, 100))),
    "ground_range_m": ("box_ground_range", 1.0, ((0, 25), (25, 50), (50, 100), (100, 150))),
}


@dataclass(frozen=True)
class EvalResult:
    ap50: float
    recall: float
    precision: float
    center_error_m_median: float | None
    latency_ms_p50: float
    tiles: int
    objects: int
    score_threshold: float
    orientation_error_deg_median: float | None = None
    orientation_error_deg_p90: float | None = None
    bins: dict[str, dict[str, dict[str, float | int | None]]] | None = None
    # AP at IoU 0.1: was each pipe found at all, wherever its box ends. Other sources label a pipe
    # their own way (one box per fragment where its echo fades, say), which costs IoU, not finding.
    ap10: float | None = None
    cross_error_m_median: float | None = None  # the centre error across the true pipe (the module docstring)

    def as_dict(self) -> dict[str, Any]:
        return asdict(self)


def greedy_match(
    preds: Sequence[Sequence[Box]], gts: Sequence[NDArray[np.float64]], iou_threshold: float = 0.5,
) -> list[tuple[float, int, int, int]]:
    """Every detection, highest score first, as (score, image, detection, matched truth or −1)."""
    records: list[tuple[float, int, int]] = []  # (score, image, index)
    for i, ps in enumerate(preds):
        records.extend((b.score, i, j) for j, b in enumerate(ps))
    records.sort(key=lambda r: -r[0])
    used = [np.zeros(len(g), bool) for g in gts]
    out = []
    for score, i, j in records:
        g = np.asarray(gts[i]).reshape(-1, 4)
        m = -1
        if len(g):
            b = preds[i][j]
            ious = iou_matrix(np.array([[b.x0, b.y0, b.x1, b.y1]]), g)[0]
            ious[used[i]] = -1.0
            best = int(np.argmax(ious))
            if ious[best] >= iou_threshold:
                used[i][best] = True
                m = best
        out.append((score, i, j, m))
    return out


def ap_from_flags(tp: NDArray[np.float64], n_gt: int) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """VOC all-point AP from TP flags of the detections in score order."""
    if n_gt == 0:
        return (1.0 if not len(tp) else 0.0), np.zeros(0), np.zeros(0)
    ctp = np.cumsum(tp)
    recall = ctp / n_gt
    precision = ctp / np.arange(1, len(tp) + 1)
    mrec = np.concatenate([[0.0], recall, [1.0]])
    mpre = np.concatenate([[1.0], precision, [0.0]])
    mpre = np.maximum.accumulate(mpre[::-1])[::-1]
    idx = np.nonzero(mrec[1:] != mrec[:-1])[0]
    return float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1])), recall, precision


def average_precision(
    preds: Sequence[Sequence[Box]], gts: Sequence[NDArray[np.float64]], iou_threshold: float = 0.5,
) -> tuple[float, NDArray[np.float64], NDArray[np.float64]]:
    """VOC-style all-point AP over a set of images (greedy matching, highest score first).

    Returns (AP, recall curve, precision curve).
    """
    n_gt = int(sum(len(g) for g in gts))
    tp = np.array([1.0 if m >= 0 else 0.0 for *_, m in greedy_match(preds, gts, iou_threshold)])
    return ap_from_flags(tp, n_gt)


def _side_sample(meta: dict[str, Any], tile_shape: tuple[int, int], cx: float) -> tuple[str, float, float]:
    """Tile column → (side, sample from nadir, samples per tile pixel, signed: port mirrored in two-sided tiles)."""
    n = meta["samples_per_side"]
    if meta.get("two_sided"):
        scale = 2 * n / tile_shape[1]
        col = cx * scale
        return ("port", n - col, -scale) if col < n else ("starboard", col - n, scale)
    return str(meta.get("side", "starboard")), cx * n / tile_shape[1], n / tile_shape[1]


def centre_metres(meta: dict[str, Any], tile_shape: tuple[int, int], cx: float, cy: float) -> tuple[float, float]:
    """Tile-pixel centre → (ground range, along-track) metres with the tile's sonar geometry."""
    n = meta["samples_per_side"]
    slant = _side_sample(meta, tile_shape, cx)[1] * meta["range"] / n
    ground = math.sqrt(max(slant * slant - meta["altitude"] ** 2, 0.0))
    along = cy * meta["window_pings"] / tile_shape[0] * meta["m_per_ping"]
    return ground, along


def ground_axis(meta: dict[str, Any], tile_shape: tuple[int, int], box: Box) -> float | None:
    """The pipe direction a detection gives, relative to the track (rad, modulo π); None without one."""
    if box.angle is None or not GEOMETRY_KEYS <= meta.keys():
        return None
    side, sample, sx = _side_sample(meta, tile_shape, box.cx)
    sb = box.scaled(sx, meta["window_pings"] / tile_shape[0])
    assert sb.angle is not None
    n = meta["samples_per_side"]
    dr = meta["range"] / n
    return axis_bearing(sb.angle, "port" if side == "port" else "starboard", sample * dr, meta["altitude"], dr,
                        meta["m_per_ping"], 0.0)


def _angle_diff_deg(a: float, b: float) -> float:
    d = (a - b) % math.pi
    return math.degrees(min(d, math.pi - d))


def match_at_threshold(
    preds: Sequence[Sequence[Box]], tiles: Sequence[LabeledTile], threshold: float, iou_threshold: float = 0.5,
) -> tuple[int, int, int, list[float]]:
    """(TP, FP, FN, centre errors of the TPs in metres) at a score threshold."""
    m = _match_at_threshold(preds, tiles, threshold, iou_threshold)
    return m.tp, m.fp, m.fn, m.errors


@dataclass
class _Matches:
    tp: int = 0
    fp: int = 0
    fn: int = 0
    errors: list[float] = field(default_factory=list)  # centre errors of the TPs (m)
    cross: list[float] = field(default_factory=list)  # … their part across the true pipe (m)
    orient: list[float] = field(default_factory=list)  # orientation errors (degrees)


def _match_at_threshold(
    preds: Sequence[Sequence[Box]], tiles: Sequence[LabeledTile], threshold: float, iou_threshold: float = 0.5,
) -> _Matches:
    out = _Matches()
    for ps, tile in zip(preds, tiles, strict=True):
        kept = sorted((b for b in ps if b.score >= threshold), key=lambda b: -b.score)
        g = tile.boxes.reshape(-1, 4)
        used = np.zeros(len(g), bool)
        for b in kept:
            if len(g) == 0:
                out.fp += 1
                continue
            ious = iou_matrix(np.array([[b.x0, b.y0, b.x1, b.y1]]), g)[0]
            ious[used] = -1.0
            m = int(np.argmax(ious))
            if ious[m] >= iou_threshold:
                used[m] = True
                out.tp += 1
                if GEOMETRY_KEYS <= tile.meta.keys():
                    shape = (tile.image.shape[0], tile.image.shape[1])
                    p = centre_metres(tile.meta, shape, b.cx, b.cy)
                    gx, gy = (g[m, 0] + g[m, 2]) / 2, (g[m, 1] + g[m, 3]) / 2
                    q = centre_metres(tile.meta, shape, gx, gy)
                    out.errors.append(math.hypot(p[0] - q[0], p[1] - q[1]))
                    truth = tile.meta.get("box_rel_bearing")
                    if truth is not None:
                        out.cross.append(_across_pipe(p, q, float(truth[m]), _side_sample(tile.meta, shape, gx)[0]))
                    pred = ground_axis(tile.meta, shape, b)
                    if truth is not None and pred is not None:
                        out.orient.append(_angle_diff_deg(pred, float(truth[m])))
            else:
                out.fp += 1
        out.fn += int((~used).sum())
    return out


def _across_pipe(p: tuple[float, float], q: tuple[float, float], rel_bearing: float, side: str) -> float:
    """Distance of ``p`` from the pipe through ``q`` (both (ground range, along-track) metres) running
    ``rel_bearing`` radians clockwise from the track: ground range grows to starboard on that side,
    to port on the other."""
    across = math.sin(rel_bearing) * (1.0 if side == "starboard" else -1.0)
    return abs((p[0] - q[0]) * math.cos(rel_bearing) - (p[1] - q[1]) * across)


def _in(value: float, lo: float, hi: float, last: bool) -> bool:
    return lo <= value < hi or (last and value == hi)


def ap_by_bin(
    preds: Sequence[Sequence[Box]], tiles: Sequence[LabeledTile], iou_threshold: float = 0.5,
) -> dict[str, dict[str, dict[str, float | int | None]]]:
    """AP50 and the number of true pipes per condition bin (None: no pipe in the bin; see the module docstring)."""
    gts = [t.boxes.reshape(-1, 4) for t in tiles]
    matches = greedy_match(preds, gts, iou_threshold)
    out: dict[str, dict[str, dict[str, float | int | None]]] = {}
    for cond, (key, scale, bins) in BINS.items():
        if not all(key in t.meta for t in tiles if len(t.boxes)):
            continue
        res: dict[str, dict[str, float | int | None]] = {}
        for b_i, (lo, hi) in enumerate(bins):
            last = b_i == len(bins) - 1
            n_gt = sum(sum(_in(float(v) * scale, lo, hi, last) for v in t.meta.get(key, [])) for t in tiles)
            flags = []
            for _, i, j, m in matches:
                meta = tiles[i].meta
                if m >= 0:
                    if _in(float(meta[key][m]) * scale, lo, hi, last):
                        flags.append(1.0)
                    continue
                own = _pred_attr(cond, meta, tiles[i].image.shape, preds[i][j])
                if own is None or _in(own, lo, hi, last):
                    flags.append(0.0)
            ap, _, _ = ap_from_flags(np.array(flags), n_gt)
            res[f"{lo:g}-{hi:g}"] = {"ap50": round(ap, 4) if n_gt else None, "objects": int(n_gt)}
        out[cond] = res
    sided: dict[str, dict[str, float | int | None]] = {}
    for name, two in (("one-sided", False), ("two-sided", True)):
        idx = [i for i, t in enumerate(tiles) if bool(t.meta.get("two_sided", False)) == two]
        if idx:
            ap, _, _ = average_precision([preds[i] for i in idx], [gts[i] for i in idx], iou_threshold)
            sided[name] = {"ap50": round(ap, 4), "objects": int(sum(len(gts[i]) for i in idx))}
    out["sides"] = sided
    return out


def _pred_attr(cond: str, meta: dict[str, Any], shape: tuple[int, ...], box: Box) -> float | None:
    """A false alarm's own value of a condition, where the detection shows it."""
    if not GEOMETRY_KEYS <= meta.keys():
        return None
    tile_shape = (int(shape[0]), int(shape[1]))
    if cond == "crossing_deg":
        rel = ground_axis(meta, tile_shape, box)
        return None if rel is None else math.degrees(min(rel, math.pi - rel))
    if cond == "ground_range_m":
        return centre_metres(meta, tile_shape, box.cx, box.cy)[0]
    return None


def evaluate(detector: Detector, tiles: Sequence[LabeledTile], score_threshold: float = 0.3) -> EvalResult:
    """Run ``detector`` (with a low internal threshold, for the AP curve) on every tile."""
    preds: list[list[Box]] = []
    times: list[float] = []
    for tile in tiles:
        t0 = time.perf_counter()
        preds.append(detector.detect(tile.image))
        times.append(time.perf_counter() - t0)
    ap, _, _ = average_precision(preds, [t.boxes for t in tiles])
    ap10, _, _ = average_precision(preds, [t.boxes for t in tiles], iou_threshold=0.1)
    mt = _match_at_threshold(preds, tiles, score_threshold)
    return EvalResult(
        ap50=round(ap, 4),
        recall=round(mt.tp / max(mt.tp + mt.fn, 1), 4),
        precision=round(mt.tp / max(mt.tp + mt.fp, 1), 4),
        center_error_m_median=round(float(np.median(mt.errors)), 3) if mt.errors else None,
        latency_ms_p50=round(float(np.median(times)) * 1e3, 3) if times else 0.0,
        tiles=len(tiles),
        objects=int(sum(len(t.boxes) for t in tiles)),
        score_threshold=score_threshold,
        orientation_error_deg_median=round(float(np.median(mt.orient)), 2) if mt.orient else None,
        orientation_error_deg_p90=round(float(np.percentile(mt.orient, 90)), 2) if mt.orient else None,
        bins=ap_by_bin(preds, tiles),
        ap10=round(ap10, 4),
        cross_error_m_median=round(float(np.median(mt.cross)), 3) if mt.cross else None,
    )


def plot_bins(bins: dict[str, dict[str, dict[str, float | int | None]]], path: Any, title: str = "") -> None:
    """A bar chart of AP50 per bin, one group per condition, with the 0.90 target line."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    groups = [(c, b) for c, b in bins.items() if b]
    fig, axs = plt.subplots(1, len(groups), figsize=(3.2 * len(groups) + 1, 3.6), sharey=True, squeeze=False)
    for ax, (cond, res) in zip(axs[0], groups, strict=True):
        names = list(res)
        aps = [float(res[n]["ap50"] or 0.0) for n in names]
        bars = ax.bar(range(len(names)), aps, color="tab:blue")
        for bar, n in zip(bars, names, strict=True):
            ap = res[n]["ap50"]
            label = "—" if ap is None else f"{float(ap):.2f}"
            ax.text(bar.get_x() + bar.get_width() / 2, bar.get_height() + 0.01, f"{label}\nn={res[n]['objects']}",
                    ha="center", va="bottom", fontsize=7)
        ax.axhline(0.9, color="tab:red", lw=0.8, ls="--")
        ax.set_xticks(range(len(names)), names, fontsize=8, rotation=20)
        ax.set_title(cond, fontsize=9)
        ax.set_ylim(0.0, 1.15)
    axs[0][0].set_ylabel("AP50")
    if title:
        fig.suptitle(title, fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
