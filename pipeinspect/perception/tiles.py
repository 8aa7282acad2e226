"""Cutting detector tiles out of side-scan data: one tile per side, nadir on the left.

Both sides are put in the same orientation (column 0 = nearest slant range, rows = pings,
oldest first) so that the detector learns one picture of a pipe: the bright near face with
its shadow to the right. The tile is an exact area-average resampling of the
(pings × samples) window to the model input, the same function for training and online use.
"""

from __future__ import annotations

from functools import lru_cache

import numpy as np
from numpy.typing import NDArray


@lru_cache(maxsize=64)
def _area_taps(n_in: int, n_out: int) -> tuple[NDArray[np.intp], NDArray[np.float32]]:
    """Exact area-average weights as K taps per output cell: (indices [n_out, K], weights [n_out, K]).

    Output cell j covers input [j·s, (j+1)·s), s = n_in / n_out; input pixel i weighs its
    overlap with that interval divided by s. A banded gather-multiply-add is ~10× faster
    than a cumulative-sum formulation on a 256 × 1000 window.
    """
    s = n_in / n_out
    lo = np.floor(np.arange(n_out) * s).astype(np.intp)
    k = int(np.ceil(s)) + 1
    idx = lo[:, None] + np.arange(k)[None, :]
    a = np.arange(n_out)[:, None] * s
    overlap = np.clip(np.minimum(idx + 1, a + s) - np.maximum(idx, a), 0.0, None) / s
    idx = np.minimum(idx, n_in - 1)
    return idx, overlap.astype(np.float32)


def _resample_axis(a: NDArray[np.float32], n_out: int, axis: int) -> NDArray[np.float32]:
    n_in = a.shape[axis]
    if n_in == n_out:
        return a
    idx, w = _area_taps(n_in, n_out)
    if axis == 1:
        out = a[:, idx[:, 0]] * w[:, 0]
        for k in range(1, idx.shape[1]):
            out += a[:, idx[:, k]] * w[:, k]
        return out
    out = a[idx[:, 0]] * w[:, 0, None]
    for k in range(1, idx.shape[1]):
        out += a[idx[:, k]] * w[:, k, None]
    return out


def area_resize(img: NDArray[np.generic], out_h: int, out_w: int) -> NDArray[np.float32]:
    """Resize a 2-D image by exact area averaging (downsampling) / box sampling (upsampling), float32."""
    a = np.asarray(img, dtype=np.float32)
    if a.ndim != 2:
        raise ValueError(f"area_resize expects a 2-D image, got shape {a.shape}")
    return _resample_axis(_resample_axis(a, out_h, 0), out_w, 1)


def make_tile(window: NDArray[np.generic], size: tuple[int, int] = (256, 256)) -> NDArray[np.uint8]:
    """A (pings × samples) side window, nadir at column 0, → a uint8 tile of ``size`` (rows, cols).

    uint8 windows are taken as 0…255, float windows as the sonar's 0…1 intensities.
    """
    a = np.asarray(window)
    scale = 1.0 if a.dtype == np.uint8 else 255.0
    return _grey(area_resize(a, size[0], size[1]) * scale)


def tile_rows(pings: NDArray[np.float32], cols: int) -> NDArray[np.uint8]:
    """Float pings (rows of 0…1 intensities) resampled across to ``cols``: the rows of
    :func:`make_tile` for a window of as many pings as the tile has rows, the same numbers (an
    online detector makes each ping's row once instead of once per window it falls in)."""
    return _grey(_resample_axis(np.asarray(pings, dtype=np.float32), cols, 1) * 255.0)


def _grey(a: NDArray[np.float32]) -> NDArray[np.uint8]:
    return np.clip(np.rint(a), 0, 255).astype(np.uint8)


def normalise_tile(tile: NDArray[np.uint8]) -> NDArray[np.float32]:
    """Robust per-tile normalisation: (grey − median) / (95th percentile − median), clipped to [−3, 6].

    Removes the overall gain (a scale) and the offset of log-compressed displays, so a tile
    from a sonar twice as bright, or half, reaches the detector the same; the pipe's highlight
    stays far above the seabed's speckle. Percentiles from the 256-bin histogram (~0.1 ms).
    """
    a = np.asarray(tile)
    if a.dtype != np.uint8:
        raise ValueError(f"normalise_tile expects a uint8 tile, got {a.dtype}")
    cum = np.cumsum(np.bincount(a.ravel(), minlength=256))
    total = float(cum[-1])
    p50, p95 = (float(np.searchsorted(cum, q * total)) for q in (0.5, 0.95))
    lut = np.clip((np.arange(256, dtype=np.float32) - p50) / max(p95 - p50, 2.0), -3.0, 6.0).astype(np.float32)
    return lut.take(a)
