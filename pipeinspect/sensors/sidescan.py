"""Side-scan sonar: per-ping slant-range returns from the true pose over the textured seabed.

Each side's ping is simulated in its across-track vertical plane. Seabed points are laid
out at jittered, stratified slant ranges (``oversample`` per bin, nominal flat seabed) and
displaced along-track within the horizontal beam footprint (Monte-Carlo beam integration,
footprint = range × wavelength / array length). At each point the height above the sonar
comes from the bathymetry, the texture relief and any pipe (a cylinder whose centre sinks
with burial). Then:

* occlusion: a point is lit only if its depression angle is not larger than that of any
  nearer point (height-field shadowing along the ray fan) — shadows behind rocks, ripple
  crests and the pipe fall out of it;
* backscatter: reflectivity × (Lambert cos² of the *local* incidence + a narrow specular
  lobe) × vertical beam pattern (Gaussian about tilt ± roll) × ground width of the point;
* the energy is binned by the point's *true* slant range, so layover/foreshortening and the
  nadir water-column gap (no return before the first bottom echo at r = altitude) follow
  from geometry; TVG removes spreading and the flat-seabed Lambert trend but leaves a
  linear-in-dB residual (``gain_slope_db``);
* speckle is multiplicative Gamma intensity (``1/(4 noise²)`` looks: ``noise`` ≈ the amplitude's
  coefficient of variation) plus an additive noise floor.

Convention (perception depends on it): ``port[i]`` / ``starboard[i]`` covers slant range
``[i·Δr, (i+1)·Δr)`` with centre ``(i + 0.5)·Δr``, ``Δr = slant_range_max / samples_per_side``;
index 0 is nearest the vehicle. Ground range of sample i is ``sqrt(((i+0.5)Δr)² − altitude²)``.
"""

from __future__ import annotations

import math
from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from pipeinspect.config.scenario import SideScan
from pipeinspect.geo import LocalFrame
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.pipeline import PipelineModel
from pipeinspect.world.texture import SeabedTexture
from pipeinspect.world.world import World

SOUND_SPEED = 1500.0  # m/s
SIDES = ("port", "starboard")
_BLOCK = 32  # pings simulated together (vectorisation over the block)
_SECTION = np.linspace(0.0, 2.0 * math.pi, 181)  # the pipe's cross-section, sampled for its near face
_SECTION_COS, _SECTION_SIN = np.cos(_SECTION), np.sin(_SECTION)
_NEAREST_CHUNK = 16384  # sonar points per nearest-pipe-point query
_PIPE_REFLECTIVITY = 3.0  # coated steel vs sand
_SPECULAR = 4.0  # weight of the specular lobe relative to Lambert
_SPECULAR_WIDTH = 0.12  # rad
_SIDELOBE = 0.04  # beam pattern floor (power)
_WATER_VOLUME = 0.03  # water-column volume scattering, normalised intensity
_NOISE_FLOOR = 0.003  # electronic noise at the far end, normalised intensity
_SURFACE = 0.02  # sea-surface echo strength through the side lobes
_DISPLAY_GAIN = 0.42  # amplitude of a flat reflectivity-1 seabed in the output


@dataclass(frozen=True)
class PipeTruth:
    """Where the exposed pipe is in one side's ping (ground truth for training tiles)."""

    sample: int  # slant sample of the pipe's near-face return
    slant_range: float  # m, of the near face
    ground_range: float  # m, horizontal, vehicle to the pipe axis along the across-track line
    north: float  # pipe axis crossing point, local m
    east: float
    burial: float
    pipeline_name: str
    along: float  # along-pipe distance of the crossing (m)
    frame: LocalFrame = field(repr=False, compare=False)

    @property
    def lat(self) -> float:
        """Latitude (deg) of the crossing point; converted when read (the mission never reads it)."""
        return self.frame.latlon(self.north, self.east)[0]

    @property
    def lon(self) -> float:
        return self.frame.latlon(self.north, self.east)[1]


@dataclass
class Ping:
    """One ping, both sides. See the module docstring for the sample ↔ range convention."""

    t: float
    port: NDArray[np.float32]
    starboard: NDArray[np.float32]
    slant_range_max: float
    samples_per_side: int
    true_pose: VehicleState
    est_pose: VehicleState | None
    truth: dict[str, PipeTruth | None] = field(default_factory=dict)

    @property
    def sample_size(self) -> float:
        return self.slant_range_max / self.samples_per_side

    def slant_range(self, sample: float) -> float:
        """Centre slant range (m) of a (possibly fractional) sample index."""
        return (sample + 0.5) * self.sample_size

    def ground_range(self, sample: float, altitude: float) -> float:
        r = self.slant_range(sample)
        return math.sqrt(max(r * r - altitude * altitude, 0.0))


class Waterfall:
    """Pings stacked into an image: rows = pings (oldest first), columns = port reversed | starboard."""

    def __init__(self, max_pings: int | None = None) -> None:
        self.max_pings = max_pings
        self.pings: deque[Ping] = deque(maxlen=max_pings)

    def append(self, ping: Ping) -> None:
        self.pings.append(ping)

    def extend(self, pings: Sequence[Ping]) -> None:
        self.pings.extend(pings)

    def __len__(self) -> int:
        return len(self.pings)

    def image(self, dtype: type = np.float32) -> NDArray[np.generic]:
        """(pings, 2 × samples) array; column ``samples - 1 - i`` is port sample i, ``samples + i`` starboard i."""
        if not self.pings:
            return np.zeros((0, 0), dtype)
        rows = np.stack([np.concatenate([p.port[::-1], p.starboard]) for p in self.pings])
        if np.dtype(dtype) == np.uint8:
            return np.round(np.clip(rows, 0.0, 1.0) * 255.0).astype(np.uint8)
        return rows.astype(dtype)


class PingBuffer:
    """Collect poses ping by ping and simulate them in blocks (≈ 2× cheaper per ping).

    ``add`` returns the pings completed by this pose (an empty list until a block is full),
    so consumers see sonar data with up to ``block`` pings of latency — as real side-scan
    data arrives late too. ``flush`` simulates whatever is pending.
    """

    def __init__(self, sonar: SideScanSonar, block: int = 16) -> None:
        self.sonar = sonar
        self.block = block
        self._poses: list[VehicleState] = []
        self._ests: list[VehicleState | None] = []

    def add(self, pose: VehicleState, est: VehicleState | None = None) -> list[Ping]:
        self._poses.append(pose.copy())
        self._ests.append(None if est is None else est.copy())
        return self.flush() if len(self._poses) >= self.block else []

    def flush(self) -> list[Ping]:
        if not self._poses:
            return []
        out = self.sonar.pings(self._poses, self._ests, copy=False)  # add() made the copies
        self._poses, self._ests = [], []
        return out


class SideScanSonar:
    """A two-sided side-scan sonar on the vehicle, simulated from the true pose."""

    def __init__(self, world: World, spec: SideScan, texture: SeabedTexture, rng: np.random.Generator) -> None:
        self.world = world
        self.spec = spec
        self.texture = texture
        self.rng = rng
        self.n = spec.samples_per_side
        self.range = spec.range
        self.dr = spec.range / spec.samples_per_side
        self.wavelength = SOUND_SPEED / (spec.frequency_khz * 1e3)
        self.beam_along = self.wavelength / spec.array_length_m  # rad, -3 dB along-track width
        self.tilt = math.radians(spec.tilt_deg)
        self.beam_vertical = math.radians(spec.vertical_beam_deg)
        # ``noise`` is the amplitude's coefficient of variation; Gamma-intensity looks L give ≈ 1/(2√L).
        rc = ((np.arange(self.n) + 0.5) * self.dr)[None, :]
        self._rc = rc.astype(np.float32)
        frac = rc / self.range
        self._residual = (10.0 ** (spec.gain_slope_db * (frac - 0.5) / 10.0)).astype(np.float32)
        self._noise_scale = (_NOISE_FLOOR * frac * frac).astype(np.float32)
        self.looks = 1.0 / (4.0 * spec.noise**2) if spec.noise > 0.0 else math.inf

    # -- rate --------------------------------------------------------------------------
    @property
    def max_ping_rate(self) -> float:
        """Two-way travel time to the maximum range bounds the ping rate: c / (2 R)."""
        return SOUND_SPEED / (2.0 * self.range)

    @property
    def ping_rate(self) -> float:
        """The configured rate, limited to :attr:`max_ping_rate`."""
        return min(self.spec.ping_rate_hz, self.max_ping_rate)

    # -- pings -------------------------------------------------------------------------
    def ping(self, pose: VehicleState, est: VehicleState | None = None) -> Ping:
        return self.pings([pose], [est])[0]

    def pings(self, poses: Sequence[VehicleState], ests: Sequence[VehicleState | None] | None = None,
              copy: bool = True) -> list[Ping]:
        """Simulate many pings at once (faster per ping); ``ests`` only become metadata.

        Each ping keeps a copy of its pose and estimate; ``copy=False`` keeps the objects given,
        for callers that pass snapshots no one changes afterwards."""
        est_list: Sequence[VehicleState | None] = ests if ests is not None else [None] * len(poses)
        if len(est_list) != len(poses):
            raise ValueError(f"pings: {len(poses)} poses but {len(est_list)} estimates")
        out: list[Ping] = []
        for i in range(0, len(poses), _BLOCK):
            out.extend(self._block(poses[i : i + _BLOCK], est_list[i : i + _BLOCK], copy))
        return out

    def _block(self, poses: Sequence[VehicleState], ests: Sequence[VehicleState | None], copy: bool) -> list[Ping]:
        p = len(poses)
        n_bins = self.n
        g = self.n * self.spec.oversample
        rng = self.rng
        north = np.array([q.north for q in poses])
        east = np.array([q.east for q in poses])
        depth = np.array([q.depth for q in poses])
        alt = np.maximum(np.array([q.altitude for q in poses]), 0.3)
        psi = np.array([q.psi for q in poses])
        phi = np.array([q.phi for q in poses])
        # Rows: port pings then starboard pings; side = -1 port, +1 starboard.
        side = np.repeat([-1.0, 1.0], p)
        north2, east2, depth2, alt2 = (np.tile(v, 2) for v in (north, east, depth, alt))
        psi2, phi2 = np.tile(psi, 2), np.tile(phi, 2)
        f32 = np.float32
        a = np.minimum(alt2, self.range * 0.98)[:, None]
        af = a.astype(f32)
        # Stratified slant ranges on a nominal flat seabed, from the first echo to the range end.
        step = ((self.range - a) / g).astype(f32)
        k = np.arange(g, dtype=f32)[None, :]
        r_nom = af + (k + rng.random((2 * p, g), dtype=f32)) * step
        y = np.sqrt(np.maximum(r_nom * r_nom - af * af, f32(0.0)))
        edges = af + np.arange(g + 1, dtype=f32)[None, :] * step
        y_edges = np.sqrt(np.maximum(edges * edges - af * af, f32(0.0)))
        width = np.diff(y_edges, axis=1)  # ground width represented by each point
        # Across-track direction (starboard = right of heading) and along-track jitter.
        dn = (-np.sin(psi2) * side)[:, None]
        de = (np.cos(psi2) * side)[:, None]
        cn, ce = np.cos(psi2)[:, None], np.sin(psi2)[:, None]
        jit = (rng.random((2 * p, g), dtype=f32) - f32(0.5)) * (r_nom * f32(self.beam_along))
        pn = north2[:, None] + y * dn + jit * cn
        pe = east2[:, None] + y * de + jit * ce
        tex = self.texture.sample_lines(pn, pe)
        up = tex.relief
        refl = tex.reflectivity
        seabed = self.world.bathymetry.depth(pn, pe)
        truths: list[PipeTruth | None] = [None] * (2 * p)
        for pipe in self.world.pipelines:
            self._add_pipe(pipe, pn, pe, y, up, refl, north2, east2, dn, de, a[:, 0], depth2, truths)
        h = np.maximum((seabed - depth2[:, None]).astype(f32) - up, f32(1e-3))  # sonar height above each point (m)
        yf = y
        # Height-field occlusion: tan(depression) must not exceed any nearer point's.
        tan_dep = h / np.maximum(yf, f32(1e-6))
        lit = tan_dep <= np.minimum.accumulate(tan_dep, axis=1)
        r = np.sqrt(yf * yf + h * h)
        # Local incidence from the across-track slope of the surface (central differences).
        slope = np.empty_like(h)
        slope[:, 1:-1] = (h[:, :-2] - h[:, 2:]) / np.maximum(yf[:, 2:] - yf[:, :-2], f32(1e-6))
        slope[:, 0] = slope[:, 1]
        slope[:, -1] = slope[:, -2]
        cos_inc = np.clip((yf * slope + h) / (r * np.sqrt(f32(1.0) + slope * slope)), f32(0.0), f32(1.0))
        cos2 = cos_inc * cos_inc
        bs = refl * (cos2 + f32(_SPECULAR) * np.exp((cos2 - f32(1.0)) * f32(1.0 / _SPECULAR_WIDTH**2)))
        dep = np.arctan(tan_dep)
        axis = (self.tilt + side * phi2)[:, None].astype(f32)
        q = (dep - axis) * f32(1.0 / self.beam_vertical)
        beam = np.exp(f32(-4.0 * math.log(2.0)) * q * q) + f32(_SIDELOBE)
        energy = bs * beam * width * lit
        # Echoes beyond the range fall into one extra bin per row, dropped after summing (the same
        # sums, in the same order, as leaving them out first).
        bins = np.minimum((r / self.dr).astype(np.int64), n_bins)
        bins += np.arange(2 * p)[:, None] * (n_bins + 1)
        flat = np.bincount(bins.ravel(), weights=energy.ravel(), minlength=2 * p * (n_bins + 1))
        img = self._receiver(flat.reshape(2 * p, n_bins + 1)[:, :n_bins], a[:, 0], depth2, side, phi2)
        out = []
        for i, pose in enumerate(poses):
            truth = {"port": truths[i], "starboard": truths[p + i]}
            est = ests[i]
            if copy:
                pose, est = pose.copy(), _copy(est)
            out.append(Ping(pose.t, img[i], img[p + i], self.range, self.n, pose, est, truth))
        return out

    def _receiver(
        self, energy: NDArray[Any], a: NDArray[np.float64], depth: NDArray[np.float64],
        side: NDArray[np.float64], phi: NDArray[np.float64],
    ) -> NDArray[np.float32]:
        """TVG, residual gain, water column, surface echo, speckle, noise, display mapping."""
        f32 = np.float32
        rc = self._rc
        ac = a[:, None].astype(f32)
        # Flat-seabed reference per bin (what an ideal TVG+Lambert correction divides out).
        cos_nom = np.clip(ac / rc, f32(1e-3), f32(1.0))
        ref = cos_nom * cos_nom * f32(self.dr) * rc / np.sqrt(np.maximum(rc * rc - ac * ac, f32((0.5 * self.dr) ** 2)))
        inten = energy.astype(f32) / ref
        # Water column: weak volume scattering inside the beam; sea-surface echo via side lobes.
        q = (np.arcsin(cos_nom) - (self.tilt + side * phi)[:, None].astype(f32)) * f32(1.0 / self.beam_vertical)
        inten += f32(_WATER_VOLUME) * np.exp(f32(-4.0 * math.log(2.0)) * q * q)
        d = depth[:, None].astype(f32)
        inten += np.where((rc >= d) & (d > 0.5), f32(_SURFACE) * np.exp((d - rc) * f32(0.5)), f32(0.0))
        if math.isfinite(self.looks):
            inten *= self.rng.standard_gamma(self.looks, size=inten.shape, dtype=f32) * f32(1.0 / self.looks)
        noise = self._noise_scale * self.rng.standard_exponential(size=inten.shape, dtype=f32)
        amp = np.sqrt(inten * self._residual + noise) * f32(_DISPLAY_GAIN)
        # Soft knee: strong targets saturate smoothly instead of clipping hard.
        return np.where(amp < 0.7, amp, f32(0.7) + f32(0.3) * np.tanh((amp - f32(0.7)) * f32(2.0))).astype(f32)

    def _add_pipe(
        self, pipe: PipelineModel, pn: NDArray[np.float64], pe: NDArray[np.float64], y: NDArray[np.float32],
        up: NDArray[np.float32], refl: NDArray[np.float32], north: NDArray[np.float64], east: NDArray[np.float64],
        dn: NDArray[np.float64], de: NDArray[np.float64], alt: NDArray[np.float64], depth: NDArray[np.float64],
        truths: list[PipeTruth | None],
    ) -> None:
        """Raise the height field where the pipe lies (in place) and record ground truth."""
        rho = 0.5 * pipe.diameter
        y_max = y[:, -1].astype(np.float64)
        dist = _segment_polyline_distance(north, east, dn[:, 0], de[:, 0], y_max, pipe)
        margin = rho + 0.5 * y_max * self.beam_along + 0.1
        # Where each candidate row can touch the pipe; then one nearest-point query for all of them
        # (element-wise, so the same numbers as row by row) instead of one per row.
        plan: list[tuple[int, int, int, tuple[float, float, float] | None]] = []
        rows = np.nonzero(dist < margin)[0]
        crossings = _crossings(north[rows], east[rows], dn[rows, 0], de[rows, 0], y_max[rows], pipe)
        for row, cross in zip((int(r) for r in rows), crossings, strict=True):
            # Only the stretch of the line near a clean crossing can touch the pipe.
            lo, hi = 0, y.shape[1]
            if cross is not None and cross[2] > 0.2:
                cot = math.sqrt(1.0 - cross[2] ** 2) / cross[2]
                half = rho / cross[2] + 0.5 * cross[0] * self.beam_along * cot + 0.05
                lo, hi = np.searchsorted(y[row], [cross[0] - half, cross[0] + half])
            plan.append((row, int(lo), int(hi), cross))
        if not plan:
            return
        # Every candidate point of every row at once (rows are unique, so no write overlaps another).
        plan_rows = np.array([r for r, _, _, _ in plan], dtype=np.intp)
        starts = np.array([j0 for _, j0, _, _ in plan], dtype=np.intp)
        counts = np.array([j1 - j0 for _, j0, j1, _ in plan], dtype=np.intp)
        rr = np.repeat(plan_rows, counts)
        cc = np.arange(int(counts.sum()), dtype=np.intp) + np.repeat(starts - (np.cumsum(counts) - counts), counts)
        qn, qe = pn[rr, cc], pe[rr, cc]
        d_all, along_all = np.empty_like(qn), np.empty_like(qn)
        for c in range(0, qn.size, _NEAREST_CHUNK):  # bounds the (points × segments) temporaries
            d_all[c : c + _NEAREST_CHUNK], along_all[c : c + _NEAREST_CHUNK] = pipe.nearest_many(
                qn[c : c + _NEAREST_CHUNK], qe[c : c + _NEAREST_CHUNK])
        b_all = pipe.burial_at(along_all)
        zc = rho * (1.0 - 2.0 * b_all)
        top = zc + np.sqrt(np.maximum(rho * rho - d_all * d_all, 0.0))
        up_q, refl_q = up[rr, cc], refl[rr, cc]
        on = (d_all < rho) & (b_all < 1.0) & (top > up_q)  # fully buried: under the sand, no geometry
        up[rr, cc] = np.where(on, top, up_q)
        # A partly buried pipe carries a sediment veneer: its reflectivity falls toward the seabed's.
        refl[rr, cc] = np.where(on, refl_q + (_PIPE_REFLECTIVITY - refl_q) * (1.0 - b_all), refl_q)
        crossed = [(row, cross) for row, _, _, cross in plan if cross is not None]
        if not crossed:
            return
        burials = pipe.burial_at(np.array([cross[1] for _, cross in crossed]))
        truth_rows: list[tuple[int, tuple[float, float, float], float, float]] = []
        for (row, (yc, along_c, sin_a)), burial in zip(crossed, burials.tolist(), strict=True):
            if burial >= 1.0:
                continue
            prev = truths[row]
            if prev is not None and prev.ground_range <= yc:
                continue
            seabed = self.world.bathymetry.depth_at(north[row] + yc * dn[row, 0], east[row] + yc * de[row, 0])
            truth_rows.append((row, (yc, along_c, sin_a), burial, seabed - depth[row]))  # sonar height above the seabed
        if not truth_rows:
            return
        # Near face: closest point of the pipe's section in each ping plane (an ellipse).
        yc_a = np.array([c[0] for _, c, _, _ in truth_rows])
        stretch = np.array([rho / max(c[2], 0.05) for _, c, _, _ in truth_rows])
        zc_c = np.array([rho * (1.0 - 2.0 * burial) for _, _, burial, _ in truth_rows])
        hc = np.array([h for _, _, _, h in truth_rows])
        sy = yc_a[:, None] + stretch[:, None] * _SECTION_COS
        sz = zc_c[:, None] + rho * _SECTION_SIN
        r_near_all = np.where(sz >= 0.0, np.hypot(sy, hc[:, None] - sz), np.inf).min(axis=1)
        for (row, (yc, along_c, _), burial, _), r_near in zip(truth_rows, r_near_all.tolist(), strict=True):
            if r_near >= self.range:
                continue
            truths[row] = PipeTruth(
                sample=int(r_near / self.dr), slant_range=r_near, ground_range=float(yc),
                north=float(north[row] + yc * dn[row, 0]), east=float(east[row] + yc * de[row, 0]),
                burial=burial, pipeline_name=pipe.name, along=float(along_c), frame=self.world.frame,
            )


def _copy(s: VehicleState | None) -> VehicleState | None:
    return None if s is None else s.copy()


def _crossings(
    n0: NDArray[np.float64], e0: NDArray[np.float64], dn: NDArray[np.float64], de: NDArray[np.float64],
    length: NDArray[np.float64], pipe: PipelineModel,
) -> list[tuple[float, float, float] | None]:
    """Per row, the nearest crossing of the ray (n0,e0)+t(dn,de), 0≤t≤length, with the pipe polyline.

    Each is (t, along-pipe distance, |sin| of the crossing angle), or None.
    """
    if not len(n0):
        return []
    p0 = pipe.points[:-1][None, :, :]
    sd = pipe.seg_dir[None, :, :]
    wn = p0[..., 0] - n0[:, None]
    we = p0[..., 1] - e0[:, None]
    dn, de = dn[:, None], de[:, None]
    den = dn * sd[..., 1] - de * sd[..., 0]  # cross(ray, seg)
    with np.errstate(divide="ignore", invalid="ignore"):
        t = (wn * sd[..., 1] - we * sd[..., 0]) / den
        s = (wn * de - we * dn) / den
    ok = (np.abs(den) > 1e-9) & (t >= 0.0) & (t <= length[:, None]) & (s >= 0.0) & (s <= pipe.seg_len[None, :])
    first = np.argmin(np.where(ok, t, np.inf), axis=1)
    return [(float(t[r, i]), float(pipe.cum[i] + s[r, i]), float(abs(den[r, i]))) if ok[r, i] else None
            for r, i in enumerate(first.tolist())]


def _segment_polyline_distance(
    n0: NDArray[np.float64], e0: NDArray[np.float64], dn: NDArray[np.float64], de: NDArray[np.float64],
    length: NDArray[np.float64], pipe: PipelineModel,
) -> NDArray[np.float64]:
    """Per row, the distance between the across-track segment and the pipe polyline."""
    a0 = np.stack([n0, e0], -1)[:, None, :]  # (R,1,2)
    a1 = a0 + (np.stack([dn, de], -1) * length[:, None])[:, None, :]
    b0 = pipe.points[None, :-1, :]
    b1 = pipe.points[None, 1:, :]
    d = np.minimum.reduce([
        _point_seg(a0, b0, b1), _point_seg(a1, b0, b1), _point_seg(b0, a0, a1), _point_seg(b1, a0, a1)
    ])
    # Proper intersections have distance 0.
    def orient(p: NDArray[np.float64], q: NDArray[np.float64], r: NDArray[np.float64]) -> NDArray[np.float64]:
        return (q[..., 0] - p[..., 0]) * (r[..., 1] - p[..., 1]) - (q[..., 1] - p[..., 1]) * (r[..., 0] - p[..., 0])

    x = (orient(a0, a1, b0) * orient(a0, a1, b1) < 0) & (orient(b0, b1, a0) * orient(b0, b1, a1) < 0)
    d = np.where(x, 0.0, d)
    return np.asarray(d.min(axis=1))


def _point_seg(p: NDArray[np.float64], s0: NDArray[np.float64], s1: NDArray[np.float64]) -> NDArray[np.float64]:
    v = s1 - s0
    w = p - s0
    t = np.clip(np.sum(w * v, -1) / np.maximum(np.sum(v * v, -1), 1e-12), 0.0, 1.0)
    f = s0 + t[..., None] * v
    return np.asarray(np.sqrt(np.sum((p - f) ** 2, -1)))
