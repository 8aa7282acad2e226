"""Seabed depth (m, positive down) at any local (north, east): constant, planar slope or a grid."""

from __future__ import annotations

import bisect
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeinspect.config.loader import ConfigError
from pipeinspect.config.scenario import Seabed

if TYPE_CHECKING:
    from scipy.interpolate import RegularGridInterpolator


class Bathymetry:
    """Large-scale seabed depth. Small-scale relief (ripples, rocks) lives in :mod:`world.texture`."""

    def __init__(self, seabed: Seabed, base_dir: Path | None = None) -> None:
        self.spec = seabed
        self._grid: RegularGridInterpolator | None = None
        if seabed.kind == "grid":
            assert seabed.grid_file is not None
            path = Path(seabed.grid_file)
            if not path.is_absolute() and base_dir is not None:
                path = base_dir / path
            self._grid = _load_grid(path)
            # The vehicle asks for one point per step: as lists, a point costs microseconds, not
            # the interpolator's per-call array set-up (~50x more).
            self._north: list[float] = self._grid.grid[0].tolist()
            self._east: list[float] = self._grid.grid[1].tolist()
            self._depths: list[list[float]] = np.asarray(self._grid.values, dtype=float).tolist()

    @property
    def planar(self) -> bool:
        """Depth is linear in north and east (constant or a slope): along a straight line it is the
        chord between the line's ends."""
        return self._grid is None

    def depth(self, north: ArrayLike, east: ArrayLike) -> NDArray[np.float64]:
        n = np.asarray(north, dtype=float)
        e = np.asarray(east, dtype=float)
        if self._grid is not None:
            # The interpolator takes (M, 2) points and returns (M,): a scalar query is one
            # point, so flatten and give the result the inputs' broadcast shape back.
            # Outside the grid the edge value holds (a linear extrapolation could dig a hole or
            # raise the seabed above the surface a few hundred metres out).
            nb, eb = np.broadcast_arrays(n, e)
            (n0, n1), (e0, e1) = ((g[0], g[-1]) for g in self._grid.grid)
            pts = np.column_stack([np.clip(nb.ravel(), n0, n1), np.clip(eb.ravel(), e0, e1)])
            return np.asarray(self._grid(pts), dtype=float).reshape(nb.shape)
        s = self.spec
        return np.broadcast_to(s.depth + s.slope_north * n + s.slope_east * e, np.broadcast(n, e).shape).astype(float)

    def depth_at(self, north: float, east: float) -> float:
        """:meth:`depth` at one point, as a float: on a grid the interpolator's bilinear
        arithmetic (the same weights, in the same order, bit for bit), the edge value outside."""
        if self._grid is None:
            s = self.spec
            return s.depth + s.slope_north * north + s.slope_east * east
        ns, es, rows = self._north, self._east, self._depths
        n = min(max(float(north), ns[0]), ns[-1])
        e = min(max(float(east), es[0]), es[-1])
        i, j = _cell(ns, n), _cell(es, e)
        y0 = (n - ns[i]) / (ns[i + 1] - ns[i])
        y1 = (e - es[j]) / (es[j + 1] - es[j])
        r0, r1 = rows[i], rows[i + 1]
        return r0[j] * (1 - y0) * (1 - y1) + r0[j + 1] * (1 - y0) * y1 + r1[j] * y0 * (1 - y1) + r1[j + 1] * y0 * y1


def _cell(grid: list[float], x: float) -> int:
    """The grid interval holding ``x`` (the last one for ``x`` on the last node)."""
    i = bisect.bisect_right(grid, x) - 1
    return 0 if i < 0 else min(i, len(grid) - 2)


def _load_grid(path: Path) -> RegularGridInterpolator:
    try:
        data = np.load(path)
        north, east, depth = data["north"], data["east"], data["depth"]
    except (OSError, KeyError, ValueError) as err:
        raise ConfigError(
            f"seabed.grid_file: cannot load {path} as an .npz with arrays 'north' (N), 'east' (E) "
            f"and 'depth' (N x E): {err}"
        ) from None
    north, east, depth = (np.asarray(a, dtype=float) for a in (north, east, depth))
    if north.ndim != 1 or east.ndim != 1 or len(north) < 2 or len(east) < 2:
        raise ConfigError(f"seabed.grid_file: {path}: 'north' and 'east' must be 1-D with at least 2 values each")
    if np.any(np.diff(north) <= 0) or np.any(np.diff(east) <= 0):
        raise ConfigError(f"seabed.grid_file: {path}: 'north' and 'east' must be strictly increasing (metres)")
    if depth.shape != (len(north), len(east)):
        raise ConfigError(f"seabed.grid_file: {path}: depth has shape {depth.shape}, expected {(len(north), len(east))}")
    if not np.all(np.isfinite(depth)) or np.any(depth <= 0):
        raise ConfigError(f"seabed.grid_file: {path}: 'depth' must be finite and positive (metres, down)")
    # only for a grid: scipy.interpolate is slow to import
    from scipy.interpolate import RegularGridInterpolator

    return RegularGridInterpolator((north, east), depth, bounds_error=False, fill_value=None)
