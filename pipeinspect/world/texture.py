"""Small-scale seabed: sand ripples, rocks and reflectivity patches as continuous fields.

Every field is a pure function of world (north, east) and the seed: hashed value noise on
integer lattices and hashed per-cell rocks, never per-tile random arrays. A sensor that
evaluates two adjacent blocks separately therefore gets exactly the values it would get
evaluating them together, so crossing tile borders shows no seams.

Heights are metres *above* the large-scale bathymetry (positive up); reflectivity is a
dimensionless backscatter multiplier about 1 (mud < sand < gravel < rock).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from pipeinspect.config.scenario import Seabed

F32 = NDArray[np.float32]
F64 = NDArray[np.float64]

LABEL_SEABED = 0
LABEL_ROCK = 2

_ROCK_CELL = 6.0  # m: at most one rock per cell, kept inside it, so cells never interact
_ROCK_R_MIN = 0.25
_ROCK_R_MAX = 1.1
_SMOOTH_STEP = 0.4  # m: the line sampler's knot spacing for the smooth fields


@dataclass(frozen=True)
class SeabedSample:
    """All texture fields at a set of points, from one pass (sensors need all three)."""

    relief: F32
    reflectivity: F32
    label: NDArray[np.uint8]


def lattice_hash(ix: NDArray[np.int64], iy: NDArray[np.int64], salt: int) -> NDArray[np.uint32]:
    """A 32-bit integer hash of lattice coordinates (xorshift-multiply, good avalanche)."""
    h = ix.astype(np.uint32) * np.uint32(0x8DA6B343)
    h ^= iy.astype(np.uint32) * np.uint32(0xD8163841)
    h ^= np.uint32(salt & 0xFFFFFFFF)
    h ^= h >> np.uint32(16)
    h *= np.uint32(0x7FEB352D)
    h ^= h >> np.uint32(15)
    h *= np.uint32(0x846CA68B)
    h ^= h >> np.uint32(16)
    return h


def hash_unit(h: NDArray[np.uint32]) -> F32:
    """A :func:`lattice_hash` as a float in [0, 1) (its top 24 bits)."""
    return (h >> np.uint32(8)).astype(np.float32) * np.float32(1.0 / (1 << 24))


def lattice_table(iu: NDArray[np.int64], iv: NDArray[np.int64], pad: int) -> tuple[NDArray[np.int64], NDArray[np.int64], int, NDArray[np.intp]] | None:
    """The lattice cells that points fall in, as a small table: (cell u, cell v, row length, each
    point's flat index), over the points' bounding box grown by ``pad`` cells up in u and v.

    A field that is a function of the cell alone (a hash of it) is then computed once per cell
    and gathered, the same numbers as computing it per point. None where the table would not be
    much smaller than the points (spread-out points, few of them).
    """
    if iu.size < 64:
        return None
    u0, v0 = int(iu.min()), int(iv.min())
    nu, nv = int(iu.max()) - u0 + 1 + pad, int(iv.max()) - v0 + 1 + pad
    if nu * nv * 4 > iu.size:
        return None
    cu = np.repeat(np.arange(u0, u0 + nu, dtype=np.int64), nv)
    cv = np.tile(np.arange(v0, v0 + nv, dtype=np.int64), nu)
    return cu, cv, nv, ((iu - u0) * nv + (iv - v0)).astype(np.intp)


def cell_hash(iu: NDArray[np.int64], iv: NDArray[np.int64], salt: int) -> NDArray[np.uint32]:
    """:func:`lattice_hash` of each point's cell, hashing each cell once where the points pack into few."""
    table = lattice_table(iu, iv, 0)
    if table is None:
        return lattice_hash(iu, iv, salt)
    cu, cv, _, at = table
    return lattice_hash(cu, cv, salt).take(at)


def value_noise(x: F64, y: F64, scale: float, salt: int) -> F32:
    """Smooth value noise in [-1, 1] with feature size ``scale`` metres, continuous everywhere."""
    u = x * (1.0 / scale)
    v = y * (1.0 / scale)
    fu = np.floor(u)
    fv = np.floor(v)
    iu = fu.astype(np.int64)
    iv = fv.astype(np.int64)
    tu = (u - fu).astype(np.float32)
    tv = (v - fv).astype(np.float32)
    su = tu * tu * (3.0 - 2.0 * tu)
    sv = tv * tv * (3.0 - 2.0 * tv)
    table = lattice_table(iu, iv, 1)
    if table is None:
        c00 = hash_unit(lattice_hash(iu, iv, salt))
        c10 = hash_unit(lattice_hash(iu + 1, iv, salt))
        c01 = hash_unit(lattice_hash(iu, iv + 1, salt))
        c11 = hash_unit(lattice_hash(iu + 1, iv + 1, salt))
    else:  # the corners' hashes once per lattice cell, gathered (a block of points spans few cells)
        cu, cv, nv, at = table
        corner = hash_unit(lattice_hash(cu, cv, salt))
        c00, c10, c01, c11 = corner.take(at), corner.take(at + nv), corner.take(at + 1), corner.take(at + nv + 1)
    a = c00 + su * (c10 - c00)
    b = c01 + su * (c11 - c01)
    return (a + sv * (b - a)) * np.float32(2.0) - np.float32(1.0)


class SeabedTexture:
    """Seamless small-scale seabed for one scenario: same seed → same seabed everywhere."""

    def __init__(self, seabed_spec: Seabed, seed: int) -> None:
        self.spec = seabed_spec
        self.seed = int(seed)
        rng = np.random.default_rng([self.seed, 0x5EAB])
        self._salts = [int(s) for s in rng.integers(0, 2**32, size=8)]
        # Ripple crests run across the dominant current: one direction per site, gently warped.
        self.ripple_dir = float(rng.uniform(0.0, math.pi))
        self.ripple_wavelength = seabed_spec.sand_ripple_wavelength
        self.ripple_height = seabed_spec.sand_ripple_height
        area = _ROCK_CELL * _ROCK_CELL
        self.rock_prob = 1.0 - math.exp(-seabed_spec.rock_density * area)

    # -- public fields ---------------------------------------------------------------
    def relief(self, north: ArrayLike, east: ArrayLike) -> F32:
        """Height (m, up) above the bathymetry: ripples plus rocks."""
        return self.sample(north, east).relief

    def reflectivity(self, north: ArrayLike, east: ArrayLike) -> F32:
        """Backscatter multiplier (~0.5 mud … ~1.5 gravel, ~2.5 rock)."""
        return self.sample(north, east).reflectivity

    def label(self, north: ArrayLike, east: ArrayLike) -> NDArray[np.uint8]:
        """0 = seabed, 2 = rock (1 = pipe is decided by the sensors from the pipelines)."""
        return self.sample(north, east).label

    def sample(self, north: ArrayLike, east: ArrayLike) -> SeabedSample:
        n = np.asarray(north, dtype=np.float64)
        e = np.asarray(east, dtype=np.float64)
        n, e = np.broadcast_arrays(n, e)
        shape = n.shape
        n, e = n.reshape(-1), e.reshape(-1)  # ≥ 1-d: uint32 hashing wraps silently only on arrays
        sediment, warp = self._smooth(n, e)
        out = self._finish(n, e, sediment, warp)
        return SeabedSample(out.relief.reshape(shape), out.reflectivity.reshape(shape), out.label.reshape(shape))

    def sample_lines(self, north: F64, east: F64, stride: int = 16) -> SeabedSample:
        """:meth:`sample` for rows of evenly spaced points (sonar ping lines), faster.

        The smooth fields (feature size ≥ 9 m) are evaluated every ``stride`` points, at most
        every 0.4 m, and interpolated linearly along each row (relative error < 1e-3).
        Ripples and rocks are evaluated at every point.
        """
        return self._lines(north, east, None, stride)

    def sample_lines_at(self, north: F64, east: F64, at: NDArray[np.intp], stride: int = 16) -> SeabedSample:
        """``sample_lines(north, east)`` at the points ``at`` (indices into the flattened rows),
        the same numbers bit for bit, computing only those points and their rows' knots (1-D)."""
        return self._lines(north, east, np.asarray(at, dtype=np.intp), stride)

    def _lines(self, north: F64, east: F64, at: NDArray[np.intp] | None, stride: int) -> SeabedSample:
        n = np.asarray(north, dtype=np.float64)
        e = np.asarray(east, dtype=np.float64)
        if n.ndim == 2 and n.shape[1] >= 4:
            spacing = math.hypot(n[0, -1] - n[0, 0], e[0, -1] - e[0, 0]) / (n.shape[1] - 1)  # mean, row 0
            stride = int(min(stride, max(1.0, _SMOOTH_STEP / max(spacing, 1e-6))))
        if n.ndim != 2 or n.shape[1] < 4 or stride <= 1 or n.shape[1] <= 2 * stride:
            return self.sample(n, e) if at is None else self.sample(n.ravel()[at], e.ravel()[at])
        cols = np.arange(0, n.shape[1], stride)
        if cols[-1] != n.shape[1] - 1:
            cols = np.append(cols, n.shape[1] - 1)
        seg = np.minimum(np.arange(n.shape[1]) // stride, len(cols) - 2)
        lo, hi = cols[seg], cols[seg + 1]
        w = ((np.arange(n.shape[1]) - lo) / (hi - lo)).astype(np.float32)
        if at is None:
            sed_c, warp_c = self._smooth(n[:, cols], e[:, cols])
            # ``seg`` runs in steps: repeating each knot value (and difference) its count of points is
            # ``a[seg] + w·(a[seg + 1] − a[seg])`` with the same numbers, without gathering every point.
            counts = np.bincount(seg, minlength=len(cols) - 1)
            sediment = np.repeat(sed_c[:, :-1], counts, axis=-1) + w * np.repeat(np.diff(sed_c, axis=-1), counts, axis=-1)
            warp = np.repeat(warp_c[..., :-1], counts, axis=-1) + w * np.repeat(np.diff(warp_c, axis=-1), counts, axis=-1)
            return self._finish(n, e, sediment, warp)
        # Only the knots either side of the points, each once (the smooth fields are pointwise).
        row, col = np.divmod(at, n.shape[1])
        left = row * len(cols) + seg[col]
        needed = np.zeros(n.shape[0] * len(cols), bool)
        needed[left] = needed[left + 1] = True
        knots = np.flatnonzero(needed)
        slot = np.cumsum(needed) - 1  # knot id → its place in ``knots``
        kr, kc = np.divmod(knots, len(cols))
        sed_k, warp_k = self._smooth(n[kr, cols[kc]], e[kr, cols[kc]])
        a, b, wk = slot[left], slot[left + 1], w[col]
        sediment = sed_k[a] + wk * (sed_k[b] - sed_k[a])
        warp = warp_k[:, a] + wk * (warp_k[:, b] - warp_k[:, a])
        return self._finish(n.ravel()[at], e.ravel()[at], sediment, warp)

    def _smooth(self, n: F64, e: F64) -> tuple[F32, F32]:
        s = self._salts
        # Sediment patches: two octaves; tanh sharpens them into areas with edges.
        patch = value_noise(n, e, 35.0, s[0]) + np.float32(0.5) * value_noise(n, e, 11.0, s[1])
        sediment = np.tanh(np.float32(2.2) * patch)  # -1 mud … +1 coarse sand / gravel
        if self.ripple_height > 0.0:
            warp = value_noise(n, e, 9.0, s[2])
            # Ripple strength: patchy, strongest on sand, fading out on mud.
            field = value_noise(n, e, 22.0, s[7])
            strength = np.clip(np.float32(0.7) + np.float32(0.9) * field, 0.0, 1.0) * (
                np.float32(0.65) + np.float32(0.35) * sediment)
        else:
            warp = strength = np.zeros(n.shape, np.float32)
        return sediment.astype(np.float32), np.stack([warp, strength.astype(np.float32)])

    def _finish(self, n: F64, e: F64, sediment: F32, warp: F32) -> SeabedSample:
        refl = np.exp(np.float32(0.45) * sediment).astype(np.float32)
        relief = self._ripples(n, e, sediment, warp)
        rock_h, rock_mask = self._rocks(n, e)
        relief = np.maximum(relief, rock_h)
        refl = np.where(rock_mask, np.float32(2.5), refl)
        label = np.where(rock_mask, np.uint8(LABEL_ROCK), np.uint8(LABEL_SEABED)).astype(np.uint8)
        return SeabedSample(relief.astype(np.float32), refl.astype(np.float32), label)

    # -- components ------------------------------------------------------------------
    def _ripples(self, n: F64, e: F64, sediment: F32, warp: F32) -> F32:
        """Asymmetric sand ripples; crests meander and bifurcate, amplitude is patchy.

        ``warp`` stacks the phase warp and the strength field (both smooth, see :meth:`_smooth`).
        """
        if self.ripple_height <= 0.0:
            return np.zeros(n.shape, np.float32)
        c, s = math.cos(self.ripple_dir), math.sin(self.ripple_dir)
        k = 2.0 * math.pi / self.ripple_wavelength
        phase = ((n * c + e * s) * k).astype(np.float32) + np.float32(4.0) * warp[0]
        # Stoss/lee asymmetry from a second harmonic: gentle upstream, steeper downstream face.
        prof = np.sin(phase) + np.float32(0.25) * np.sin(np.float32(2.0) * phase)
        # A weaker, shorter family at an angle: interference gives the ladder-like pattern.
        c2, s2 = math.cos(self.ripple_dir + 1.1), math.sin(self.ripple_dir + 1.1)
        phase2 = ((n * c2 + e * s2) * (1.6 * k)).astype(np.float32) - np.float32(3.0) * warp[0]
        prof = prof + np.float32(0.3) * np.sin(phase2)
        amp = np.float32(self.ripple_height / 2.2) * warp[1]  # crest-to-trough = height where fully developed
        return (amp * prof).astype(np.float32)

    def _rocks(self, n: F64, e: F64) -> tuple[F32, NDArray[np.bool_]]:
        """One rock at most per hashed cell, fully inside it: a lumpy dome."""
        if self.rock_prob <= 0.0:
            return np.full(n.shape, -np.inf, np.float32), np.zeros(n.shape, bool)
        fu = np.floor(n * (1.0 / _ROCK_CELL))
        fv = np.floor(e * (1.0 / _ROCK_CELL))
        iu = fu.astype(np.int64)
        iv = fv.astype(np.int64)
        present = hash_unit(cell_hash(iu, iv, self._salts[3])) < np.float32(self.rock_prob)
        height = np.full(n.shape, -np.inf, np.float32)
        inside = np.zeros(n.shape, bool)
        idx = np.nonzero(present)
        if idx[0].size == 0:
            return height, inside
        iu, iv, fu, fv = iu[idx], iv[idx], fu[idx], fv[idx]
        h2 = cell_hash(iu, iv, self._salts[4])
        radius = np.float32(_ROCK_R_MIN) + np.float32(_ROCK_R_MAX - _ROCK_R_MIN) * hash_unit(h2) ** 2
        free = np.float32(_ROCK_CELL - 2.0 * _ROCK_R_MAX)
        cu = np.float32(_ROCK_R_MAX) + free * hash_unit(cell_hash(iu, iv, self._salts[5]))
        cv = np.float32(_ROCK_R_MAX) + free * hash_unit(cell_hash(iu, iv, self._salts[6]))
        ph = np.float32(2.0 * math.pi) * hash_unit(h2 ^ np.uint32(0x9E3779B9))
        du = (n[idx] - fu * _ROCK_CELL).astype(np.float32) - cu
        dv = (e[idx] - fv * _ROCK_CELL).astype(np.float32) - cv
        d2 = (du * du + dv * dv) / (radius * radius)
        # Lumpiness: azimuthal harmonics with a per-rock phase.
        ang = np.arctan2(dv, du)
        d2 = d2 * (np.float32(1.0) + np.float32(0.18) * np.sin(np.float32(3.0) * ang + ph))
        ins = d2 < 1.0
        # Only points on a rock get its surface (most of a rock's cell is bare seabed).
        on = np.nonzero(ins)[0]
        n_on, e_on = n[idx][on], e[idx][on]
        radius, d2 = radius[on], d2[on]
        dome = np.float32(0.55) * radius * np.sqrt(np.maximum(np.float32(1.0) - d2, np.float32(0.0)))
        # Knobbly surface: small-scale noise, fading to zero at the rim so the edge stays continuous.
        knob = value_noise(n_on, e_on, 0.18, self._salts[6] ^ 0x5A5A) + np.float32(0.5) * value_noise(
            n_on, e_on, 0.07, self._salts[5] ^ 0xA5A5)
        dome = dome + np.float32(0.05) * radius * knob * np.sqrt(np.maximum(np.float32(1.0) - d2, np.float32(0.0)))
        rock_idx = tuple(i[on] for i in idx)
        height[rock_idx] = dome
        inside[rock_idx] = True
        return height, inside
