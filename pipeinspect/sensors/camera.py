"""Downward-looking camera under the hull: RGB, segmentation and planar depth by ray casting.

Each pixel ray is intersected with the local seabed plane (bathymetry and its gradient at
nadir), corrected by the texture relief at the hit point (one Newton step), and with every
nearby pipe segment as a cylinder whose axis sinks with burial (the part under the sand is
behind the seabed surface, so a fully buried pipe is never hit).

RGB is an underwater image-formation model (Jaffe–McGlamery, simplified), per channel c:
``I = albedo · (E_lamp · cosθ / d² · e^{−β_c d} + E_amb,c) · e^{−β_c d} + B_c (1 − e^{−2 β_c d})``
— the lamp beside the lens lights the scene along the same path the camera sees it (two-way
attenuation), down-welling daylight is already filtered by the water above, and the lit
water column adds a blue-green backscatter veil. ``β`` scales with ``1/visibility_m`` so that
beyond the visibility limit the direct signal is below one 8-bit count; those pixels are
labelled ``water`` in the segmentation.

Frames: body FRD (x forward, y starboard, z down); camera optical (x image right, y image
down, z optical axis) with image-up = forward. ``T_BS`` maps body points to sensor points.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from pipeinspect.config.scenario import Camera
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.pipeline import PipelineModel
from pipeinspect.world.texture import (
    LABEL_ROCK,
    SeabedSample,
    SeabedTexture,
    cell_hash,
    hash_unit,
    value_noise,
)
from pipeinspect.world.world import World

LABELS = {"seabed": 0, "pipe": 1, "rock": LABEL_ROCK, "water": 3}
ALONG_RES = 0.05  # m: along-pipe distances of imaged pipe are reported on this grid

_BETA_SHAPE = np.array([1.1, 0.7, 0.8], np.float32)  # coastal water: red goes first
_BETA_SCALE = 4.5  # β_c = shape_c · scale / visibility
_K_DOWN = np.array([0.35, 0.07, 0.09], np.float32)  # down-welling diffuse attenuation (1/m)
_SUN = np.array([0.9, 1.0, 1.0], np.float32)
_AMBIENT = 0.15  # surface daylight relative to the lamp at 1 m (overcast, turbid coastal water)
_VEIL = np.array([0.02, 0.09, 0.11], np.float32)
_SAND = np.array([0.78, 0.70, 0.52], np.float32)
_MUD = np.array([0.52, 0.50, 0.40], np.float32)
_ROCK = np.array([0.42, 0.41, 0.38], np.float32)
_PIPE = np.array([0.60, 0.60, 0.52], np.float32)  # concrete weight coating
_GROWTH = np.array([0.35, 0.45, 0.25], np.float32)  # marine growth patches on the pipe
_EXPOSURE = 24.0  # lamp → linear image scale (seabed at 3 m ≈ mid-grey after gamma)


_WHITE_BALANCE = np.array([1.9, 1.0, 1.05], np.float32)  # fixed camera WB for the lamp at ~3 m
_BLOCK_PX = 16  # pixels a side of the blocks a pipe's candidate pixels are first looked for in
_GRAIN = 0.025  # m: sand grain / shell-hash cell size for the albedo detail
_GAIN = (np.float32(_EXPOSURE) * _WHITE_BALANCE).astype(np.float32)
_LUT_SIZE = 8192
_GAMMA_LUT = np.round(np.linspace(0.0, 1.0, _LUT_SIZE) ** (1.0 / 2.2) * 255.0).astype(np.uint8)  # display gamma


def rotation_nb(phi: float, theta: float, psi: float) -> NDArray[np.float64]:
    """Body (FRD) to NED rotation from roll, pitch, yaw (ZYX)."""
    cf, sf, ct, st, cp, sp = math.cos(phi), math.sin(phi), math.cos(theta), math.sin(theta), math.cos(psi), math.sin(psi)
    return np.array([
        [ct * cp, sf * st * cp - cf * sp, cf * st * cp + sf * sp],
        [ct * sp, sf * st * sp + cf * cp, cf * st * sp - sf * cp],
        [-st, sf * ct, cf * ct],
    ])


R_BS = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # columns: camera axes in body


@dataclass
class CameraFrame:
    """One rendered frame; ``pipe_along`` maps pipeline name → imaged along-pipe distances (m).

    The pixels are computed when first read: the seabed under every pixel (``segmentation``,
    ``depth``) and the colour image (``rgb``). The mission itself needs only where the pipe is in
    the image (:attr:`pipe_pixels`, found at render time), so a run with no recorder or report
    reading the pixels never pays for them. They are the same whenever they are read (pure
    functions of what the frame holds; the sensor noise is drawn when the frame is made).
    """

    t: float
    K: NDArray[np.float64]
    T_BS: NDArray[np.float64]
    pose: VehicleState
    pipe_along: dict[str, NDArray[np.float64]]
    pipe_pixels: tuple[NDArray[np.intp], NDArray[np.intp], NDArray[np.float32]]  # (row, col, depth) labelled pipe
    surface: Callable[[], tuple[NDArray[np.uint8], NDArray[np.float32]]] = field(repr=False, compare=False)  # cached
    shade: Callable[[], NDArray[np.uint8]] = field(repr=False, compare=False)  # cached

    @property
    def segmentation(self) -> NDArray[np.uint8]:
        """(H, W) uint8 labels (:data:`LABELS`)."""
        return self.surface()[0]

    @property
    def depth(self) -> NDArray[np.float32]:
        """(H, W) float32 planar depth (m, along the optical axis)."""
        return self.surface()[1]

    @property
    def rgb(self) -> NDArray[np.uint8]:
        """(H, W, 3) uint8 colour image."""
        return self.shade()


class DownwardCamera:
    """A bottom-facing pinhole camera with a co-located lamp."""

    def __init__(self, world: World, spec: Camera, texture: SeabedTexture, rng: np.random.Generator | None = None) -> None:
        self.world = world
        self.spec = spec
        self.texture = texture
        self.rng = rng
        w, h = spec.width, spec.height
        self.f = (w / 2.0) / math.tan(math.radians(spec.hfov_deg) / 2.0)
        self.K = np.array([[self.f, 0.0, w / 2.0], [0.0, self.f, h / 2.0], [0.0, 0.0, 1.0]])
        self.t_B = np.array([spec.mount_forward_m, 0.0, spec.mount_down_m])
        self.T_BS = np.eye(4)
        self.T_BS[:3, :3] = R_BS.T
        self.T_BS[:3, 3] = -R_BS.T @ self.t_B
        u = (np.arange(w) + 0.5 - w / 2.0) / self.f
        v = (np.arange(h) + 0.5 - h / 2.0) / self.f
        uu, vv = np.meshgrid(u, v)
        self._rays_c = np.stack([uu, vv, np.ones_like(uu)], axis=-1).astype(np.float32)  # z = 1: t is planar depth
        self._norm = np.linalg.norm(self._rays_c, axis=-1).astype(np.float32)
        self.beta = _BETA_SHAPE * np.float32(_BETA_SCALE / spec.visibility_m)
        half_diag = math.hypot(w, h) / 2.0 / self.f
        self._tan_half_diag = half_diag
        self._bank: NDArray[np.float32] | None = None
        # Off-axis slope of each pixel's ray plus margin for roll/pitch: bounds crown-to-seabed parallax.
        self._off_axis = (np.hypot(uu, vv).ravel() + 0.2).astype(np.float32)
        # Blocks of pixels: each block's seabed footprint is the quadrilateral of its corner pixels'
        # (the image of a rectangle under the ray-plane map, a projective one), so a pipe whose
        # axis is far from all four corners' quadrilateral has no pixel of the block near it.
        r0, c0 = np.arange(0, h, _BLOCK_PX), np.arange(0, w, _BLOCK_PX)
        r1, c1 = np.minimum(r0 + _BLOCK_PX, h) - 1, np.minimum(c0 + _BLOCK_PX, w) - 1
        self._block_corners = np.stack([(ra[:, None] * w + ca[None, :]).ravel()
                                        for ra, ca in ((r0, c0), (r0, c1), (r1, c0), (r1, c1))])
        rows, cols = np.divmod(np.arange(h * w), w)
        self._block_of_pixel = (rows // _BLOCK_PX) * len(c0) + cols // _BLOCK_PX
        self._block_off_axis = np.zeros(len(r0) * len(c0), np.float32)
        np.maximum.at(self._block_off_axis, self._block_of_pixel, self._off_axis)

    # -- geometry ----------------------------------------------------------------------
    def pose_of(self, pose: VehicleState) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """(camera position NED, R_NS camera-to-NED rotation)."""
        r_nb = rotation_nb(pose.phi, pose.theta, pose.psi)
        c = np.array([pose.north, pose.east, pose.depth]) + r_nb @ self.t_B
        return c, r_nb @ R_BS

    def _plane(self, c: NDArray[np.float64]) -> tuple[float, float, float]:
        """Seabed depth and gradient (d/dnorth, d/deast) under the camera."""
        b = self.world.bathymetry
        d0 = b.depth_at(c[0], c[1])
        gn = b.depth_at(c[0] + 1.0, c[1]) - d0
        ge = b.depth_at(c[0], c[1] + 1.0) - d0
        return d0, gn, ge

    # -- rendering ---------------------------------------------------------------------
    def render(self, pose: VehicleState) -> CameraFrame:
        frame = self._render(pose, True)
        assert isinstance(frame, CameraFrame)
        return frame

    def pipe_seen(self, pose: VehicleState) -> dict[str, NDArray[np.float64]]:
        """``render(pose).pipe_along``, the same arrays, without colouring or shading the image:
        for runs where nothing consumes the frames (the seabed relief still occludes the pipe)."""
        along = self._render(pose, False)
        assert isinstance(along, dict)
        return along

    def _render(self, pose: VehicleState, image: bool) -> CameraFrame | dict[str, NDArray[np.float64]]:
        c, r_ns = self.pose_of(pose)
        d = self._rays_c @ r_ns.T.astype(np.float32)  # (H, W, 3) NED directions, camera z = 1
        d0, gn, ge = self._plane(c)
        denom = d[..., 2] - np.float32(gn) * d[..., 0] - np.float32(ge) * d[..., 1]
        valid = denom > 1e-6
        all_valid = bool(valid.all())
        denom = np.where(valid, denom, np.float32(1.0))
        t = np.where(valid, np.float32(d0 - c[2]) / denom, np.float32(1e4))
        pn = c[0] + (t * d[..., 0]).astype(np.float64)
        pe = c[1] + (t * d[..., 1]).astype(np.float64)
        # The seabed's relief only where a pipe might show (it may hide the pipe); under every pixel
        # only when the frame's pixels are read. ``surface`` is ``relief`` above the plane.
        flat_t, flat_denom = t.ravel(), denom.ravel()
        depth = np.zeros(t.size, np.float32)
        known = np.zeros(t.size, bool)
        pipe_along: dict[str, NDArray[np.float64]] = {}
        pipe_pixels: list[tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float32]]] = []  # (flat index, along, depth)
        for pipe in self.world.pipelines:
            hit = self._pipe_hits(pipe, c, d, pn, pe, all_valid)
            if hit is None:
                continue
            idx, hit_t, along = hit
            new = idx[~known[idx]]
            if new.size:
                relief = self.texture.sample_lines_at(pn, pe, new).relief
                depth[new] = (flat_t[new] - relief / flat_denom[new]).astype(np.float32)
                known[new] = True
            on = hit_t < depth[idx]
            if not on.any():
                continue
            idx, hit_t, along = idx[on], hit_t[on], along[on]
            depth[idx] = hit_t
            pipe_pixels.append((idx, along, hit_t))
            seen = hit_t * self._norm.ravel()[idx] <= self.spec.visibility_m
            if seen.any():
                pipe_along[pipe.name] = np.unique(np.round(along[seen] / ALONG_RES)) * ALONG_RES
        if not image:
            return pipe_along
        noise = self._noise(t.size * 3) if self.rng is not None and self.spec.noise_sigma > 0.0 else None
        pix = (np.zeros(0, np.intp) if not pipe_pixels else pipe_pixels[0][0] if len(pipe_pixels) == 1
               else np.unique(np.concatenate([p[0] for p in pipe_pixels])))  # one pipe's: in order, each once
        pix = pix[~(depth[pix] * self._norm.ravel()[pix] > self.spec.visibility_m)]  # beyond it: water
        w = self.spec.width

        @functools.cache
        def surface_and_texture() -> tuple[NDArray[np.uint8], NDArray[np.float32], NDArray[np.float32], SeabedSample]:
            tex = self.texture.sample_lines(pn, pe)
            full = (t - tex.relief / denom).astype(np.float32)
            label = tex.label.copy()
            for idx, _, hit_t in pipe_pixels:
                full.ravel()[idx] = hit_t
                label.ravel()[idx] = LABELS["pipe"]
            rng_m = full * self._norm
            label[rng_m > self.spec.visibility_m] = LABELS["water"]
            return label, full, rng_m, tex

        def surface() -> tuple[NDArray[np.uint8], NDArray[np.float32]]:
            label, full, _, _ = surface_and_texture()
            return label, full

        @functools.cache
        def shade() -> NDArray[np.uint8]:
            _, full, rng_m, tex = surface_and_texture()
            albedo = self._albedo(tex.reflectivity, pn, pe, tex.label == LABEL_ROCK, pipe_pixels)
            return self._shade(full, rng_m, albedo, d0, noise)

        return CameraFrame(pose.t, self.K.copy(), self.T_BS.copy(), pose.copy(), pipe_along,
                           (pix // w, pix % w, depth[pix]), surface, shade)

    def _albedo(self, refl: NDArray[np.float32], pn: NDArray[np.float64], pe: NDArray[np.float64],
                rock: NDArray[np.bool_],
                pipe_pixels: list[tuple[NDArray[np.intp], NDArray[np.float64], NDArray[np.float32]]]) -> NDArray[np.float32]:
        """Per-pixel colour before lighting: sediment, mottled rocks, the pipes' coating and growth."""
        albedo = self._seabed_albedo(refl, pn, pe)
        if rock.any():
            rn, re = pn[rock], pe[rock]
            mottle = value_noise(rn, re, 0.12, self.texture.seed ^ 0x70CC) + np.float32(0.5) * value_noise(
                rn, re, 0.035, self.texture.seed ^ 0x0C07)
            albedo[rock] = _ROCK * (np.float32(0.95) + np.float32(0.3) * mottle)[:, None]
        for idx, along, _ in pipe_pixels:  # (flat index, along, depth)
            growth = self._growth(along)
            albedo.reshape(-1, 3)[idx] = _PIPE * (1.0 - growth[:, None]) + _GROWTH * growth[:, None]
        return albedo

    def _seabed_albedo(self, refl: NDArray[np.float32], pn: NDArray[np.float64], pe: NDArray[np.float64]) -> NDArray[np.float32]:
        """Sediment colour from the reflectivity patches, with hashed grain detail (world-fixed)."""
        s = np.clip((refl - 0.64) / (1.57 - 0.64), 0.0, 1.0)[..., None]
        base = _MUD + (_SAND - _MUD) * s
        g = hash_unit(cell_hash(np.floor(pn * (1.0 / _GRAIN)).astype(np.int64), np.floor(pe * (1.0 / _GRAIN)).astype(np.int64),
                                self.texture.seed ^ 0x51AB))
        detail = np.float32(0.8) + np.float32(0.4) * g
        return (base * detail[..., None]).astype(np.float32)

    def _growth(self, along: NDArray[np.float64]) -> NDArray[np.float32]:
        x = np.asarray(along, np.float64)
        g = np.sin(x * 1.7 + 0.5 * np.sin(x * 0.37)) * 0.5 + 0.5
        return (0.45 * g * g).astype(np.float32)

    def _shade(self, depth: NDArray[np.float32], rng_m: NDArray[np.float32], albedo: NDArray[np.float32],
               seabed_depth: float, noise: NDArray[np.float32] | None = None) -> NDArray[np.uint8]:
        """Lambert under the lamp, two-way attenuation, down-welling light, backscatter veil."""
        f32 = np.float32
        # Surface normal from the depth image: slope = depth change per metre of footprint.
        gx = np.empty_like(depth)
        gy = np.empty_like(depth)
        gx[:, 1:-1] = depth[:, 2:] - depth[:, :-2]
        gx[:, 0], gx[:, -1] = gx[:, 1], gx[:, -2]
        gy[1:-1] = depth[2:] - depth[:-2]
        gy[0], gy[-1] = gy[1], gy[-2]
        scale = f32(self.f / 2.0) / np.maximum(depth, f32(1e-3))
        gx *= scale
        gy *= scale
        np.clip(gx, -20.0, 20.0, out=gx)
        np.clip(gy, -20.0, 20.0, out=gy)
        x, y = self._rays_c[..., 0], self._rays_c[..., 1]
        cos_l = (f32(1.0) - gx * x - gy * y) / (np.sqrt(f32(1.0) + gx * gx + gy * gy) * self._norm)
        cos_l = np.clip(cos_l, f32(0.05), f32(1.0))
        r = rng_m[..., None]
        att = np.exp(-self.beta * r)  # one-way transmittance per channel
        # Daylight reaching the seabed, already filtered by the water column above it.
        ambient = f32(_AMBIENT * 0.2) * _SUN * np.exp(-_K_DOWN * f32(max(seabed_depth, 0.0)))
        inv_r2 = (f32(1.0) / np.maximum(rng_m * rng_m, f32(0.25)))[..., None]
        # lin = gain·albedo·cosθ·att·(att/r² + ambient) + veil·(1 − att²), in place to spare allocations.
        lin = att * inv_r2
        lin += ambient
        lin *= att
        lin *= albedo
        lin *= cos_l[..., None]
        lin *= _GAIN
        att *= att
        np.subtract(f32(1.0), att, out=att)
        att *= _VEIL
        lin += att
        if noise is not None:
            lin += noise.reshape(lin.shape)
        lin *= f32(_LUT_SIZE - 1)
        np.clip(lin, 0.0, _LUT_SIZE - 1, out=lin)
        return _GAMMA_LUT[lin.astype(np.int32)]

    def _near_blocks(self, fn: NDArray[np.float64], fe: NDArray[np.float64], p0: NDArray[np.float64],
                     sd: NDArray[np.float64], seg_len: float, rho: float, diameter: float, slack: float) -> NDArray[np.intp]:
        """The pixels (flat, in order) of the blocks whose footprint may hold a pipe candidate of
        the segment from ``p0`` along ``sd``: a superset of :meth:`_pipe_hits`' candidates.

        Across and along the axis are linear in the seabed point, so over a block's footprint
        (a convex quadrilateral) they range between their values at its corners (1 mm margin for
        the rounding of the pixels' own points)."""
        rel_n, rel_e = fn[self._block_corners] - p0[0], fe[self._block_corners] - p0[1]  # (4, blocks)
        across = rel_n * sd[1] - rel_e * sd[0]
        along = rel_n * sd[0] + rel_e * sd[1]
        lo, hi = across.min(axis=0), across.max(axis=0)
        nearest = np.where((lo < 0.0) & (hi > 0.0), 0.0, np.minimum(np.abs(lo), np.abs(hi)))
        margin = 1e-3
        keep = ((nearest < (rho + 0.05) + diameter * self._block_off_axis + margin)
                & (along.max(axis=0) > -slack - margin) & (along.min(axis=0) < seg_len + slack + margin))
        return np.flatnonzero(keep[self._block_of_pixel])

    def _pipe_hits(
        self, pipe: PipelineModel, c: NDArray[np.float64], d: NDArray[np.float32], pn: NDArray[np.float64],
        pe: NDArray[np.float64], all_valid: bool,
    ) -> tuple[NDArray[np.intp], NDArray[np.float32], NDArray[np.float64]] | None:
        """Pixels whose ray meets an exposed stretch of the pipe: (flat index, planar depth, along).

        ``all_valid``: every ray meets the seabed plane (its footprint is then a projective image
        of the pixel grid, and far blocks of pixels are skipped)."""
        rho = 0.5 * pipe.diameter
        # A ray can only hit the pipe (crown ≤ 2ρ above the seabed) if its seabed hit is close to the axis.
        slack = rho + pipe.diameter * (self._tan_half_diag + 0.2) + 0.05
        slack_px = (rho + 0.05) + pipe.diameter * self._off_axis  # crown parallax, per pixel (level camera)
        levels = sorted({0.0} | {b for _, _, b in pipe.buried if b < 1.0})
        bathy = self.world.bathymetry
        fn, fe = pn.ravel(), pe.ravel()
        dflat = d.reshape(-1, 3)
        corners = np.hypot(pn[[0, 0, -1, -1], [0, -1, 0, -1]] - c[0], pe[[0, 0, -1, -1], [0, -1, 0, -1]] - c[1])
        reach = float(corners.max()) + slack  # the footprint's corners bound it (plane, level-ish camera)
        out_i: list[NDArray[np.intp]] = []
        out_t: list[NDArray[np.float32]] = []
        out_a: list[NDArray[np.float64]] = []
        for i in range(len(pipe.seg_len)):
            p0, p1 = pipe.points[i], pipe.points[i + 1]
            sd = pipe.seg_dir[i]
            if _point_segment_distance(c[:2], p0, p1) > reach:
                continue
            px = self._near_blocks(fn, fe, p0, sd, float(pipe.seg_len[i]), rho, pipe.diameter, slack) if all_valid else None
            if px is not None and px.size == 0:
                continue
            tested: slice | NDArray[np.intp] = slice(None) if px is None else px
            rel_n, rel_e = fn[tested] - p0[0], fe[tested] - p0[1]
            perp = np.abs(rel_n * sd[1] - rel_e * sd[0])
            s_h = rel_n * sd[0] + rel_e * sd[1]
            near = (perp < slack_px[tested]) & (s_h > -slack) & (s_h < pipe.seg_len[i] + slack)
            cand = np.flatnonzero(near) if px is None else px[near]
            if cand.size == 0:
                continue
            dc = dflat[cand]
            # The pipe lies on the seabed: on a planar one its axis is the segment's chord; on any
            # other (a grid) the chord can lie metres above or below the seabed between the
            # segment's ends, so the axis is the chord of the seabed over the stretch in view.
            if bathy.planar:
                s0, s1, q0, q1 = 0.0, float(pipe.seg_len[i]), p0, p1
            else:
                s_near = s_h[near]
                s0 = max(float(s_near.min()) - slack, 0.0)
                s1 = min(float(s_near.max()) + slack, float(pipe.seg_len[i]))
                q0, q1 = p0 + s0 * sd, p0 + s1 * sd
            z0, z1 = bathy.depth_at(q0[0], q0[1]), bathy.depth_at(q1[0], q1[1])
            best_t = np.full(cand.size, np.inf)
            best_a = np.zeros(cand.size)
            for lvl in levels:
                zc = rho * (1.0 - 2.0 * lvl)  # axis height above the seabed
                a0 = np.array([q0[0], q0[1], z0 - zc])
                axis = np.array([q1[0], q1[1], z1 - zc]) - a0
                length = float(np.linalg.norm(axis))
                ax = (axis / length).astype(np.float32)
                wv = (c - a0).astype(np.float32)
                dd = dc @ ax
                dperp = dc - dd[:, None] * ax
                wa = float(wv @ ax)
                wperp = wv - wa * ax
                qa = np.einsum("ij,ij->i", dperp, dperp)
                qb = 2.0 * (dperp @ wperp)
                qc = float(wperp @ wperp) - rho * rho
                disc = qb * qb - 4.0 * qa * qc
                ok = (disc > 0.0) & (qa > 1e-12)
                tt = (-qb - np.sqrt(np.where(ok, disc, 0.0))) / np.where(ok, 2.0 * qa, 1.0)
                s = wa + tt * dd
                along = pipe.cum[i] + s0 + s * ((s1 - s0) / length)
                good = ok & (tt > 0.0) & (s >= 0.0) & (s <= length)
                if not good.any():
                    continue
                good &= np.abs(pipe.burial_at(np.where(good, along, 0.0)) - lvl) < 1e-9
                better = good & (tt < best_t)
                best_t = np.where(better, tt, best_t)
                best_a = np.where(better, along, best_a)
            for a_cap, lvl in _caps(pipe, i):
                zc = rho * (1.0 - 2.0 * lvl)
                sd3 = np.array([q1[0] - q0[0], q1[1] - q0[1], z1 - z0])
                frac = (a_cap - pipe.cum[i] - s0) / (s1 - s0)
                centre = np.array([q0[0], q0[1], z0 - zc]) + frac * sd3
                if math.hypot(centre[0] - c[0], centre[1] - c[1]) > reach:
                    continue
                ax = sd3 / np.linalg.norm(sd3)
                dn = dc @ ax.astype(np.float32)
                ok = np.abs(dn) > 1e-6
                tt = float((centre - c) @ ax) / np.where(ok, dn, 1.0)
                hitp = c + tt[:, None] * dc - centre
                inside = ok & (tt > 0.0) & (np.einsum("ij,ij->i", hitp, hitp) < rho * rho) & (tt < best_t)
                best_t = np.where(inside, tt, best_t)
                best_a = np.where(inside, a_cap, best_a)
            hit = np.isfinite(best_t)
            if hit.any():
                out_i.append(cand[hit])
                out_t.append(best_t[hit].astype(np.float32))
                out_a.append(best_a[hit])
        if not out_i:
            return None
        if len(out_i) == 1:  # one segment's pixels: already in order, each once
            return out_i[0], out_t[0], out_a[0]
        idx = np.concatenate(out_i)
        tt_all = np.concatenate(out_t)
        aa = np.concatenate(out_a)
        # A pixel seen by two segments (at a bend) keeps the nearer hit.
        order = np.lexsort((tt_all, idx))
        idx, tt_all, aa = idx[order], tt_all[order], aa[order]
        first = np.ones(idx.size, bool)
        first[1:] = idx[1:] != idx[:-1]
        return idx[first], tt_all[first], aa[first]

    def _noise(self, size: int) -> NDArray[np.float32]:
        """Sensor noise: a window at a random offset into a seeded bank (drawing 230k normals per
        frame would cost more than the rest of the shading)."""
        assert self.rng is not None
        if self._bank is None:
            self._bank = self.rng.standard_normal(4 * size + 1, dtype=np.float32) * np.float32(
                self.spec.noise_sigma / 255.0)
        start = int(self.rng.integers(0, self._bank.size - size))
        return self._bank[start : start + size]

    # -- cheap visibility (no images) --------------------------------------------------
    def visible_pipe(self, pose: VehicleState) -> dict[str, NDArray[np.float64]]:
        """Along-pipe distances (``ALONG_RES`` grid) of exposed pipe inside the view and visibility.

        The pipe's crown line is projected into the image; occlusion by the seabed is
        implied by burial (exposed crowns are above it), so no image is rendered.
        """
        c, r_ns = self.pose_of(pose)
        alt = max(self.world.bathymetry.depth_at(c[0], c[1]) - c[2], 0.05)
        reach = min(alt * self._tan_half_diag, self.spec.visibility_m) + 1.0
        out: dict[str, NDArray[np.float64]] = {}
        w, h = self.spec.width, self.spec.height
        for pipe in self.world.pipelines:
            alongs = []
            for i in range(len(pipe.seg_len)):
                p0 = pipe.points[i]
                dv = pipe.seg_dir[i]
                rel = c[:2] - p0
                s0 = float(rel @ dv)
                perp = abs(float(rel[0] * dv[1] - rel[1] * dv[0]))
                if perp > reach:
                    continue
                half = math.sqrt(reach * reach - perp * perp)
                lo = max(0.0, s0 - half)
                hi = min(pipe.seg_len[i], s0 + half)
                if hi <= lo:
                    continue
                k0, k1 = math.ceil((pipe.cum[i] + lo) / ALONG_RES), math.floor((pipe.cum[i] + hi) / ALONG_RES)
                if k1 < k0:
                    continue
                a = np.arange(k0, k1 + 1) * ALONG_RES
                s = a - pipe.cum[i]
                bur = pipe.burial_at(a)
                keep = bur < 1.0
                if not keep.any():
                    continue
                a, s, bur = a[keep], s[keep], bur[keep]
                pn = p0[0] + s * dv[0]
                pe = p0[1] + s * dv[1]
                crown = self.world.bathymetry.depth(pn, pe) - pipe.diameter * (1.0 - bur)
                pts = np.stack([pn, pe, crown], -1) - c
                pc = pts @ r_ns  # NED → camera
                z = pc[:, 2]
                front = z > 1e-3
                u = self.f * pc[:, 0] / np.where(front, z, 1.0) + w / 2.0
                v = self.f * pc[:, 1] / np.where(front, z, 1.0) + h / 2.0
                dist = np.linalg.norm(pts, axis=1)
                inside = front & (u >= 0) & (u < w) & (v >= 0) & (v < h) & (dist <= self.spec.visibility_m)
                alongs.append(np.round(a[inside] / ALONG_RES) * ALONG_RES)
            if alongs:
                arr = np.unique(np.concatenate(alongs))
                if arr.size:
                    out[pipe.name] = arr
        return out


def _caps(pipe: PipelineModel, seg: int) -> list[tuple[float, float]]:
    """End discs inside segment ``seg``: (along, burial level of the exposed side) where burial steps up.

    Where the burial changes, the less-buried stretch ends in a disc standing above the other;
    pipeline ends are discs too. Without them a ray would see through the pipe's open end.
    """
    lo, hi = float(pipe.cum[seg]), float(pipe.cum[seg + 1])
    marks = {0.0, pipe.length} | {a for s, e, _ in pipe.buried for a in (s, e)}
    out = []
    eps = 1e-6
    for a in sorted(m for m in marks if lo <= m <= hi):
        left = float(pipe.burial_at(a - eps)) if a > eps else 1.0
        right = float(pipe.burial_at(a + eps)) if a < pipe.length - eps else 1.0
        exposed = min(left, right)
        if exposed < 1.0 and abs(left - right) > 1e-9:
            out.append((a, exposed))
    return out


def _point_segment_distance(p: NDArray[np.float64], a: NDArray[np.float64], b: NDArray[np.float64]) -> float:
    v = b - a
    t = float(np.clip((p - a) @ v / max(float(v @ v), 1e-12), 0.0, 1.0))
    return float(np.linalg.norm(p - (a + t * v)))


def labels_json() -> str:
    """The segmentation label ids, as written to a dataset's ``segmentation.json``."""
    import json

    return json.dumps({"labels": LABELS, "unlabelled_beyond_visibility": "water"}, indent=2)
