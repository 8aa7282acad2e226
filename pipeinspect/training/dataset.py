"""Synthetic side-scan training tiles from the sonar simulator, labelled as YOLO .txt and COCO .json.

Domain-randomised so that the detector learns *pipes*, not this renderer's look. Each
*track* is a fresh random world and sonar: range 30–150 m, 400–1000 samples per side,
altitude 3–15 m, frequency (along-track beam), tilt, vertical beam, speckle from about one
look to many, seabed (depth, slope, ripples of 0.4–6 m wavelength or none, rocks, mud and
gravel patches), a straight leg (speed, heading, yaw/roll/altitude wobble) and 0–2 pipelines
crossing it at any angle 0–90° (a perpendicular crossing is a short streak across the whole
range lasting a few pings), diameter 0.2–1.2 m, buried 0–100 % (uniformly and in sections).
The pings then go through a random display chain (:mod:`pipeinspect.training.display`):
linear / square-root / log mapping, with or without TVG, gain ×0.3–3, black / noisy /
bright-first-return nadir, seams and reflectivity patches. The leg is cut into overlapping
windows (128–384 pings, so the along-track resolution varies too); a window gives either one
tile per side (nadir left, :func:`pipeinspect.perception.tiles.make_tile`) or one two-sided
tile (port reversed | starboard, nadir in the middle, as full-width SubPipe images).

Labels come from the exact geometry (:func:`footprint`): every (ping, sample) cell whose
slant range and along-track beam footprint touch the axis strip of an exposed pipe (burial
below :data:`VISIBLE_BURIAL`). Each connected run of cells becomes one box — centred across
on the pipe *axis*, so that :mod:`pipeinspect.perception.georef` with ``pipe_radius =
diameter/2`` maps the box centre back onto the pipe — with the streak's direction in the tile
(second moments of its cells), its crossing angle, burial and ground range in the tile's
metadata. Held-out data (``split="test"``) draws its seabed texture seeds from a range
training never uses.
"""

from __future__ import annotations

import json
import math
import os
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Literal

import numpy as np
from numpy.typing import NDArray
from scipy import ndimage

from pipeinspect.config.errors import short_repr
from pipeinspect.config.scenario import Scenario, SideScan
from pipeinspect.perception.georef import SIDES, Side
from pipeinspect.perception.tiles import make_tile
from pipeinspect.sensors.sidescan import SOUND_SPEED, Ping, SideScanSonar
from pipeinspect.training.display import DisplayChain, apply_display, draw_display
from pipeinspect.training.distractors import FeatureTexture, LinearFeature, draw_linear_features
from pipeinspect.training.labels import (
    LabeledTile,
    LabelError,
    coco_document,
    entry_kind,
    is_finite_number,
    read_coco,
    read_yolo,
    yolo_lines,
)
from pipeinspect.training.netpbm import read_netpbm, write_pgm
from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.texture import SeabedTexture
from pipeinspect.world.world import World

Split = Literal["train", "test"]
_TEXTURE_SEEDS = {"train": (0, 2**30), "test": (2**30, 2**31 - 1)}
VISIBLE_BURIAL = 0.9  # a pipe buried deeper shows (almost) nothing above the sand: not labelled
BOX_KEYS = ("box_theta", "box_crossing_deg", "box_burial", "box_ground_range", "box_rel_bearing", "box_side")


@dataclass(frozen=True)
class DatasetConfig:
    tiles: int = 2400
    seed: int = 0
    split: Split = "train"
    tile_size: tuple[int, int] = (256, 256)
    window_pings: int = 256
    window_stride: int = 128
    track_pings: int = 512
    window_scales: tuple[float, ...] = (0.5, 0.75, 1.0, 1.0, 1.5)  # along-track resolution of a tile
    two_sided_fraction: float = 0.35  # windows given as one two-sided tile instead of two one-sided
    pipes_per_track: tuple[float, float, float] = (0.12, 0.6, 0.28)  # P(0, 1, 2 pipes)
    max_crossing_deg: float = 90.0  # pipes cross the leg at 0…this angle
    display_chains: bool = True  # False: the simulator's own display (its look only)
    box_pad_px: tuple[float, float] = (3.0, 1.5)  # tile pixels added around the pipe's footprint (x, y)
    min_box_px: float = 8.0  # a footprint shorter than this in both directions is not labelled
    # A box is at least this many tile pixels (1.5 stride-8 cells) across in both directions, about
    # the footprint's centre: a perpendicular crossing lasts a few pings and a near-parallel pipe a
    # few samples, and at 6–8 px a 2 px error already fails IoU 0.5 although the centre is on the pipe.
    min_box_side_px: float = 12.0
    linear_features: float = 0.4  # P(a leg crosses trawl scars, furrows or sediment boundaries: hard negatives)


@dataclass(frozen=True)
class TrackParams:
    scenario: Scenario
    texture_seed: int
    altitude: float
    speed: float
    heading: float
    wobble: tuple[float, float, float, float]  # yaw amplitude (rad), yaw period (s), roll amp (rad), alt amp (m)
    display: DisplayChain | None = None
    window: int = 256
    features: tuple[LinearFeature, ...] = ()


def _log_uniform(rng: np.random.Generator, lo: float, hi: float) -> float:
    return float(math.exp(rng.uniform(math.log(lo), math.log(hi))))


def _draw_pipe(rng: np.random.Generator, rng_max: float, altitude: float, heading: float,
               track_len: float, name: str, max_crossing_deg: float = 90.0) -> dict[str, Any]:
    """A straight pipe crossing the leg at 0–``max_crossing_deg`` through a random point of the swath."""
    beta = math.radians(rng.uniform(0.0, max_crossing_deg)) * (1.0 if rng.random() < 0.5 else -1.0)
    gmax = math.sqrt(max(rng_max**2 - altitude**2, 1.0))
    cx, cy = rng.uniform(0.1, 0.9) * track_len, rng.uniform(-0.95, 0.95) * gmax  # track frame: x along, y stbd
    half = 400.0
    d = (math.cos(beta), math.sin(beta))
    pts_tf = [(cx - half * d[0], cy - half * d[1]), (cx + half * d[0], cy + half * d[1])]
    ch, sh = math.cos(heading), math.sin(heading)
    pts = [[x * ch - y * sh, x * sh + y * ch] for x, y in pts_tf]
    seen = max(track_len, 2.0 * gmax)  # the stretch of pipe the leg can see, about the centre
    buried = []
    if rng.random() < 0.35:
        buried.append({"start": 0.0, "end": 2 * half, "burial": float(rng.uniform(0.0, 0.95))})
    for _ in range(int(rng.choice(4, p=[0.45, 0.3, 0.15, 0.1]))):
        start = max(half + rng.uniform(-0.6, 0.6) * seen, 0.0)
        level = 1.0 if rng.random() < 0.4 else float(rng.uniform(0.2, 1.0))
        buried.append({"start": start, "end": start + rng.uniform(3.0, 40.0), "burial": level})
    return {"name": name, "points": pts, "diameter": float(rng.uniform(0.2, 1.2)), "buried": _disjoint([{**b, "end": min(b["end"], 2 * half)} for b in buried if b["start"] < 2 * half])}


def _disjoint(intervals: list[dict[str, float]]) -> list[dict[str, float]]:
    """Overlapping burial intervals as the disjoint pieces a scenario takes (the deepest burial
    wins where they overlap, as the world's ``burial_at`` would read them)."""
    edges = sorted({x for b in intervals for x in (b["start"], b["end"])})
    out: list[dict[str, float]] = []
    for a, b in zip(edges, edges[1:], strict=False):
        level = max((iv["burial"] for iv in intervals if iv["start"] <= a and iv["end"] >= b), default=0.0)
        if level <= 0.0 or b - a <= 1e-6:
            continue
        if out and abs(out[-1]["end"] - a) < 1e-9 and out[-1]["burial"] == level:
            out[-1]["end"] = b
        else:
            out.append({"start": a, "end": b, "burial": level})
    return out


def draw_track(rng: np.random.Generator, cfg: DatasetConfig) -> TrackParams:
    rmax = float(rng.uniform(30.0, 150.0))
    altitude = float(rng.uniform(3.0, min(15.0, 0.3 * rmax)))
    speed = float(rng.uniform(0.8, 2.2))
    heading = float(rng.uniform(-math.pi, math.pi))
    window = max(32, int(round(cfg.window_pings * float(rng.choice(cfg.window_scales)))))
    rate = min(10.0, SOUND_SPEED / (2.0 * rmax))
    track_len = max(cfg.track_pings, window) * speed / rate
    n_pipes = int(rng.choice(3, p=list(cfg.pipes_per_track)))
    pipes = [_draw_pipe(rng, rmax, altitude, heading, track_len, f"pipe_{i}", cfg.max_crossing_deg)
             for i in range(n_pipes)]
    lo, hi = _TEXTURE_SEEDS[cfg.split]
    texture_seed = int(rng.integers(lo, hi))
    sonar = {
        "range": rmax, "samples_per_side": int(rng.choice([400, 500, 640, 800, 1000])),
        "frequency_khz": float(rng.uniform(200.0, 900.0)), "ping_rate_hz": 10.0,
        "tilt_deg": float(rng.uniform(5.0, 30.0)), "vertical_beam_deg": float(rng.uniform(30.0, 70.0)),
        "noise": float(rng.uniform(0.1, 0.55)), "gain_slope_db": float(rng.uniform(-6.0, 2.0)),
    }
    rippled = rng.random() < 0.75
    seabed = {
        "depth": float(rng.uniform(altitude + 5.0, 80.0)), "slope_north": float(rng.uniform(-0.03, 0.03)),
        "slope_east": float(rng.uniform(-0.03, 0.03)), "sand_ripple_wavelength": _log_uniform(rng, 0.4, 6.0),
        "sand_ripple_height": float(rng.uniform(0.01, 0.15)) if rippled else 0.0,
        "rock_density": _log_uniform(rng, 1e-4, 0.03) if rng.random() < 0.7 else 0.0,
        "texture_seed": texture_seed,
    }
    scenario = Scenario.model_validate({
        "name": "dataset-track", "origin": {"lat": 41.18, "lon": -8.70}, "seabed": seabed, "pipelines": pipes,
        "survey_area": {"north": -100.0, "east": -100.0, "length": 200.0, "width": 200.0},
        "sensors": {"sidescan": sonar},
    })
    wobble = (math.radians(rng.uniform(0.0, 3.0)), float(rng.uniform(20.0, 60.0)),
              math.radians(rng.uniform(0.0, 2.0)), float(rng.uniform(0.0, 1.0)))
    display = draw_display(rng)  # drawn either way: the same seed gives the same worlds with or without
    # Their own generator: the rest of the leg is the same with or without them.
    features = draw_linear_features(np.random.default_rng([texture_seed, 0x11AE]), heading, track_len,
                                    math.sqrt(max(rmax**2 - altitude**2, 1.0)), cfg.linear_features)
    return TrackParams(scenario, texture_seed, altitude, speed, heading, wobble,
                       display if cfg.display_chains else None, window, features)


def fly_track(params: TrackParams, n_pings: int, rng: np.random.Generator) -> tuple[World, list[Ping]]:
    """A straight leg at constant altitude (with wobble) over the track's world: its pings."""
    sc = params.scenario
    world = World(sc)
    spec: SideScan = sc.sensors.sidescan
    texture = (FeatureTexture(sc.seabed, params.texture_seed, params.features) if params.features
               else SeabedTexture(sc.seabed, params.texture_seed))
    sonar = SideScanSonar(world, spec, texture, rng)
    rate = sonar.ping_rate
    yaw_a, yaw_p, roll_a, alt_a = params.wobble
    ph = rng.uniform(0.0, 2 * math.pi, 3)
    poses = []
    n = e = 0.0
    for k in range(n_pings):
        t = k / rate
        psi = params.heading + yaw_a * math.sin(2 * math.pi * t / yaw_p + ph[0])
        if k:
            n += params.speed / rate * math.cos(psi)
            e += params.speed / rate * math.sin(psi)
        alt = params.altitude + alt_a * math.sin(2 * math.pi * t / 30.0 + ph[1])
        depth = world.seabed_depth(n, e) - alt
        roll = roll_a * math.sin(2 * math.pi * t / 7.0 + ph[2])
        poses.append(VehicleState(t=t, north=n, east=e, depth=depth, altitude=alt, psi=psi, u=params.speed, phi=roll))
    return world, sonar.pings(poses, poses)


@dataclass
class Footprint:
    """Where one pipe shows in one side's (pings × samples) data: cells and their burial."""

    pipe: int
    side: Side
    mask: NDArray[np.bool_]
    burial: NDArray[np.float32]
    direction: float  # the pipe's bearing (rad)


def footprint(world: World, pings: list[Ping], side: Side, idx: int) -> Footprint:
    """The (ping, sample) cells whose across-track line meets pipe ``idx``'s visible axis strip.

    A cell at slant range r lies at ground range √(r² − (h − z)²) (h: height above the local
    seabed, z: the axis height above it, lower when buried); it is on the pipe when its
    distance to the axis is within the radius plus half the along-track beam footprint
    (r·λ/L, projected on the pipe's normal).
    """
    pipe = world.pipelines[idx]
    spec = world.scenario.sensors.sidescan
    n = pings[0].samples_per_side
    dr = pings[0].sample_size
    beam = SOUND_SPEED / (spec.frequency_khz * 1e3) / spec.array_length_m
    sgn = 1.0 if side == "starboard" else -1.0
    poses = [p.true_pose for p in pings]
    pn = np.array([q.north for q in poses])[:, None]
    pe = np.array([q.east for q in poses])[:, None]
    pd = np.array([q.depth for q in poses])[:, None]
    psi = np.array([q.psi for q in poses])[:, None]
    alt = np.array([q.altitude for q in poses])[:, None]
    dn, de = -np.sin(psi) * sgn, np.cos(psi) * sgn  # across-track unit vector of this side
    r = ((np.arange(n) + 0.5) * dr)[None, :]
    rho = 0.5 * pipe.diameter
    mask = np.zeros((len(pings), n), bool)
    burial = np.zeros((len(pings), n), np.float32)
    a = pipe.points[0]
    u = pipe.seg_dir[0]
    for s in range(len(pipe.seg_len)):
        a, u = pipe.points[s], pipe.seg_dir[s]
        nv = (-u[1], u[0])
        y = np.sqrt(np.maximum(r * r - alt * alt, 0.0))
        for _ in range(2):  # ground range ← local seabed height and the axis height (burial)
            qn, qe = pn + y * dn, pe + y * de
            t = (qn - a[0]) * u[0] + (qe - a[1]) * u[1]
            b = pipe.burial_at(pipe.cum[s] + t)
            h = world.bathymetry.depth(qn, qe) - pd - rho * (1.0 - 2.0 * b)
            y = np.sqrt(np.maximum(r * r - h * h, 0.0))
        c = (qn - a[0]) * nv[0] + (qe - a[1]) * nv[1]
        track_on_normal = np.abs(np.cos(psi) * nv[0] + np.sin(psi) * nv[1])
        on = (np.abs(c) <= rho + 0.5 * beam * r * track_on_normal) & (t >= 0.0) & (t <= pipe.seg_len[s])
        on &= (r > h + 0.5 * dr) & (b < VISIBLE_BURIAL)
        burial = np.where(on & ~mask, b.astype(np.float32), burial)
        mask |= on
    return Footprint(idx, side, mask, burial, float(math.atan2(u[1], u[0])))


def side_boxes(world: World, pings: list[Ping], side: Side, cfg: DatasetConfig) -> list[tuple[float, float, float, float]]:
    """Boxes in (side sample, ping) coordinates — x from nadir in samples, y in pings — for one side."""
    n = pings[0].samples_per_side
    sx, sy = cfg.tile_size[1] / n, cfg.tile_size[0] / len(pings)
    out = []
    for i in range(len(world.pipelines)):
        for obj in _objects(footprint(world, pings, side, i), sx, sy, cfg, 0.0, False):
            x0, y0, x1, y1 = obj["box"]
            out.append((x0 / sx, y0 / sy, x1 / sx, y1 / sy))
    return out


def _objects(fp: Footprint, sx: float, sy: float, cfg: DatasetConfig, heading: float,
             two_sided: bool) -> Iterator[dict[str, Any]]:
    """Connected runs of a footprint → boxes (tile pixels) with direction, burial, crossing angle.

    ``sx``, ``sy``: tile pixels per sample and per ping; in a two-sided tile the port side
    is mirrored to the left of the nadir column ``n·sx``.
    """
    if not fp.mask.any():
        return
    p, n = fp.mask.shape
    # Pings a few apart still belong to one crossing (speckle-thin stretches, ping wobble).
    grown = ndimage.binary_dilation(fp.mask, structure=np.ones((5, 1), bool))
    lab, count = ndimage.label(grown, structure=np.ones((3, 3), bool))
    lab = np.where(fp.mask, lab, 0)
    rel = (fp.direction - heading) % math.pi
    crossing = math.degrees(min(rel, math.pi - rel))
    pad_x, pad_y = cfg.box_pad_px
    for k in range(1, count + 1):
        rows, cols = np.nonzero(lab == k)
        if rows.size == 0:
            continue
        x = (cols + 0.5) * sx
        if two_sided:
            x = n * sx - x if fp.side == "port" else n * sx + x
        y = (rows + 0.5) * sy
        x0, x1 = float(x.min()) - 0.5 * sx, float(x.max()) + 0.5 * sx
        y0, y1 = float(y.min()) - 0.5 * sy, float(y.max()) + 0.5 * sy
        if max(x1 - x0, y1 - y0) < cfg.min_box_px:
            continue
        cxx, cyy = float(np.var(x)) + sx * sx / 12, float(np.var(y)) + sy * sy / 12
        cxy = float(np.mean((x - x.mean()) * (y - y.mean())))
        theta = 0.5 * math.atan2(2 * cxy, cxx - cyy) % math.pi
        width = 2 * n * sx if two_sided else n * sx
        x0, x1 = _at_least(x0 - pad_x, x1 + pad_x, cfg.min_box_side_px)
        y0, y1 = _at_least(y0 - pad_y, y1 + pad_y, cfg.min_box_side_px)
        box = (max(x0, 0.0), max(y0, 0.0), min(x1, width), min(y1, p * sy))
        g = float(np.median(cols)) + 0.5
        yield {"box": box, "box_theta": theta, "box_crossing_deg": crossing,
               "box_burial": float(fp.burial[rows, cols].mean()), "box_ground_range": g,
               "box_rel_bearing": rel, "box_side": fp.side}


def _at_least(lo: float, hi: float, side: float) -> tuple[float, float]:
    """The interval [lo, hi] widened symmetrically to at least ``side``."""
    grow = max(0.0, side - (hi - lo)) / 2
    return lo - grow, hi + grow


def _tile_objects(world: World, fps: list[Footprint], start: int, window: int, n: int, dr: float,
                  altitude: float, heading: float, sides: tuple[Side, ...], two_sided: bool,
                  cfg: DatasetConfig) -> tuple[NDArray[np.float64], dict[str, list[Any]]]:
    th, tw = cfg.tile_size
    sx = tw / (2 * n) if two_sided else tw / n
    sy = th / window
    boxes: list[tuple[float, float, float, float]] = []
    attrs: dict[str, list[Any]] = {k: [] for k in BOX_KEYS}
    for fp in fps:
        if fp.side not in sides:
            continue
        win = Footprint(fp.pipe, fp.side, fp.mask[start : start + window], fp.burial[start : start + window], fp.direction)
        for obj in _objects(win, sx, sy, cfg, heading, two_sided):
            boxes.append(obj["box"])
            slant = obj["box_ground_range"] * dr  # (median sample → slant → ground range)
            obj["box_ground_range"] = math.sqrt(max(slant * slant - altitude * altitude, 0.0))
            for key in BOX_KEYS:
                attrs[key].append(obj[key])
    return np.asarray(boxes, dtype=float).reshape(-1, 4), attrs


def track_tiles(params: TrackParams, cfg: DatasetConfig, rng: np.random.Generator, track_id: int) -> Iterator[LabeledTile]:
    window = params.window
    stride = max(1, window * cfg.window_stride // cfg.window_pings)
    n_pings = max(cfg.track_pings, window)
    world, pings = fly_track(params, n_pings, rng)
    n = pings[0].samples_per_side
    dr = pings[0].sample_size
    alt = np.array([p.true_pose.altitude for p in pings])
    rows = {side: np.stack([getattr(p, side) for p in pings]) for side in SIDES}
    if params.display is not None:
        rows = {side: apply_display(rows[side], alt, pings[0].slant_range_max, params.display, rng) for side in SIDES}
    fps = [footprint(world, pings, side, i) for side in SIDES for i in range(len(world.pipelines))]
    rate = 1.0 / (pings[1].t - pings[0].t) if len(pings) > 1 else 10.0
    for start in range(0, n_pings - window + 1, stride):
        sl = slice(start, start + window)
        heading = float(np.angle(np.mean(np.exp(1j * np.array([p.true_pose.psi for p in pings[sl]])))))
        altitude = float(np.mean(alt[sl]))
        meta = {
            "range": pings[0].slant_range_max, "samples_per_side": n, "window_pings": window,
            "altitude": altitude, "m_per_ping": params.speed / rate, "track": track_id,
            "first_ping": start, "texture_seed": params.texture_seed, "split": cfg.split,
            "display": None if params.display is None else params.display.mapping,
            "linear_features": [f.kind for f in params.features],
        }
        layouts: list[tuple[str, tuple[Side, ...], bool]]
        if rng.random() < cfg.two_sided_fraction:
            layouts = [("both", SIDES, True)]
        else:
            layouts = [(side, (side,), False) for side in SIDES]
        for name, sides, two in layouts:
            if two:
                img = np.concatenate([rows["port"][sl, ::-1], rows["starboard"][sl]], axis=1)
            else:
                img = rows[sides[0]][sl]
            boxes, attrs = _tile_objects(world, fps, start, window, n, dr, altitude, heading, sides, two, cfg)
            yield LabeledTile(f"t{track_id:05d}_{start:04d}_{name}", make_tile(img, cfg.tile_size), boxes,
                              meta | {"side": name, "two_sided": two} | attrs)


def generate(cfg: DatasetConfig, progress: Callable[[int, int], None] | None = None) -> list[LabeledTile]:
    """``cfg.tiles`` labelled tiles, a pure function of ``cfg`` (seeded numpy Generators only)."""
    master = np.random.default_rng([cfg.seed, 0 if cfg.split == "train" else 1])
    out: list[LabeledTile] = []
    track = 0
    while len(out) < cfg.tiles:
        trng = np.random.default_rng(master.integers(2**63))
        params = draw_track(trng, cfg)
        out.extend(track_tiles(params, cfg, trng, track))
        track += 1
        if progress is not None:
            progress(min(len(out), cfg.tiles), cfg.tiles)
    return out[: cfg.tiles]


def generate_with_bar(cfg: DatasetConfig, what: str = "tiles") -> list[LabeledTile]:
    """:func:`generate` with a tqdm bar on stderr: thousands of tiles take minutes."""
    from tqdm import tqdm

    with tqdm(total=cfg.tiles, unit="tile", desc=f"generating {what}", dynamic_ncols=True, leave=False) as bar:
        return generate(cfg, progress=lambda done, _total: bar.update(done - bar.n))


def write_dataset(tiles: list[LabeledTile], root: Path) -> None:
    """``images/*.pgm``, ``labels/*.txt`` (YOLO) and ``annotations.json`` (COCO, with sonar metadata)."""
    (root / "images").mkdir(parents=True, exist_ok=True)
    (root / "labels").mkdir(parents=True, exist_ok=True)
    names = []
    for t in tiles:
        h, w = t.image.shape
        write_pgm(root / "images" / f"{t.name}.pgm", t.image)
        (root / "labels" / f"{t.name}.txt").write_text(yolo_lines(t.boxes, w, h))
        names.append(f"images/{t.name}.pgm")
    (root / "annotations.json").write_text(json.dumps(coco_document(tiles, names)))


# the sonar metadata the evaluation computes with: key → (what it must be, the check)
_SONAR_NUMBERS = {"range": "a positive number (m)", "samples_per_side": "a positive integer",
                  "window_pings": "a positive integer", "m_per_ping": "a positive number (m)",
                  "altitude": "a number >= 0 (m)"}
_BOX_NUMBERS = ("box_theta", "box_crossing_deg", "box_burial", "box_ground_range", "box_rel_bearing")


def check_sonar_meta(meta: Any, boxes: int, where: str) -> dict[str, Any]:
    """An image's ``sonar`` metadata as the evaluation reads it, or a :class:`LabelError` naming ``where``,
    the key and what it must be (the per-box lists must have one entry per label box)."""
    if not isinstance(meta, dict):
        raise LabelError(f"{where}: 'sonar' must be an object (range, samples_per_side, …), got {short_repr(meta)}")
    for key, what in _SONAR_NUMBERS.items():
        if key not in meta:
            continue
        v = meta[key]
        ok = is_finite_number(v) and (v >= 0 if key == "altitude" else v > 0)
        if ok and "integer" in what:
            ok = float(v).is_integer()
        if not ok:
            raise LabelError(f"{where}: sonar.{key} must be {what}, got {short_repr(v)}")
    if "two_sided" in meta and not isinstance(meta["two_sided"], bool):
        raise LabelError(f"{where}: sonar.two_sided must be true or false, got {short_repr(meta['two_sided'])}")
    if "side" in meta and not isinstance(meta["side"], str):
        raise LabelError(f"{where}: sonar.side must be a string (port, starboard, both), got {short_repr(meta['side'])}")
    for key in BOX_KEYS:
        if key not in meta:
            continue
        v = meta[key]
        if not isinstance(v, list) or len(v) != boxes:
            raise LabelError(f"{where}: sonar.{key} must be a list with one entry per label box ({boxes}), "
                             f"got {short_repr(v)}")
        if key in _BOX_NUMBERS and not all(is_finite_number(x) for x in v):
            raise LabelError(f"{where}: sonar.{key} must hold finite numbers, got {short_repr(v)}")
        if key == "box_side" and not all(isinstance(x, str) for x in v):
            raise LabelError(f"{where}: sonar.{key} must hold strings (port, starboard), got {short_repr(v)}")
    return dict(meta)


def read_dataset(root: Path) -> list[LabeledTile]:
    """Read a folder written by :func:`write_dataset` (YOLO labels, sonar metadata from the COCO file).

    Anything damaged (an unreadable image, a malformed label line, a COCO entry or its sonar metadata of
    the wrong form, a file name outside the folder) raises :class:`LabelError` or
    :class:`~pipeinspect.training.netpbm.NetpbmError`, naming the file and what was expected.
    """
    coco_path = root / "annotations.json"
    if os.path.lexists(coco_path) and not coco_path.is_file():  # a fifo would block the read, a folder fail it
        raise LabelError(f"{coco_path}: {entry_kind(coco_path)}, not a regular file "
                         "(expected the dataset's COCO JSON file)")
    if not coco_path.is_file():
        raise FileNotFoundError(f"{root}: no annotations.json (not a dataset written by pipeinspect)")
    entries = read_coco(coco_path)
    if not entries:
        raise LabelError(f"{coco_path}: lists no images")
    inside = Path(os.path.realpath(root))
    tiles = []
    for fname, (entry, _) in sorted(entries.items()):
        path = root / fname
        if Path(fname).is_absolute() or not Path(os.path.realpath(path)).is_relative_to(inside):
            raise LabelError(f"{coco_path}: file_name {fname!r} must be a path inside the dataset folder")
        img = read_netpbm(path)
        label = root / "labels" / (Path(fname).stem + ".txt")
        boxes = read_yolo(label, img.shape[1], img.shape[0]) if label.is_file() else np.zeros((0, 4))
        meta = check_sonar_meta(entry.get("sonar", {}), len(boxes), f"{coco_path}: image {fname!r}")
        tiles.append(LabeledTile(Path(fname).stem, img, boxes, meta))
    return tiles
