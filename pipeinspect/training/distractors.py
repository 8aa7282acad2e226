"""Straight seabed features that are not pipes: the detector's hard negatives.

Trawl-door scars (a pair of parallel grooves), anchor-drag furrows (one groove between two
berms) and straight sediment boundaries cross real side-scan records as long lines, at any
angle, exactly where a pipe would. A groove is a *depression*: its near wall faces away from
the sonar (dark) and its far wall towards it (bright), the reverse of a pipe's highlight then
shadow; a boundary is a step in reflectivity with no relief and no shadow. Without them in
training a detector learns "long straight line = pipe".

They exist only in training worlds (:class:`FeatureTexture`), are never labelled, and are
drawn from their own generator, so a dataset with none is identical to one made before.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np
from numpy.typing import NDArray

from pipeinspect.config.scenario import Seabed
from pipeinspect.world.texture import SeabedSample, SeabedTexture

FeatureKind = Literal["scar_pair", "furrow", "boundary"]


@dataclass(frozen=True)
class LinearFeature:
    """An infinite straight feature through (north, east) along ``direction`` (rad from north).

    ``width``: a groove's half width or a boundary's transition length (m); ``depth``: a
    groove's depth (m); ``separation``: between the two grooves of a scar pair (m);
    ``contrast``: a boundary's log-reflectivity step (signed).
    """

    kind: FeatureKind
    north: float
    east: float
    direction: float
    width: float
    depth: float = 0.0
    separation: float = 0.0
    contrast: float = 0.0


def draw_linear_features(
    rng: np.random.Generator, heading: float, track_len: float, ground_range: float, p_any: float,
) -> tuple[LinearFeature, ...]:
    """0–3 features crossing a leg (heading, length along it, swath half width) with probability ``p_any``."""
    if p_any <= 0.0 or rng.random() >= p_any:
        return ()
    out = []
    ch, sh = math.cos(heading), math.sin(heading)
    for _ in range(int(rng.choice([1, 2, 3], p=[0.6, 0.3, 0.1]))):
        along, across = rng.uniform(0.0, 1.0) * track_len, rng.uniform(-0.95, 0.95) * ground_range
        north, east = along * ch - across * sh, along * sh + across * ch
        direction = float(rng.uniform(0.0, math.pi))
        kind: FeatureKind = ("scar_pair", "furrow", "boundary")[int(rng.choice(3, p=[0.4, 0.3, 0.3]))]
        if kind == "boundary":
            sign = 1.0 if rng.random() < 0.5 else -1.0
            out.append(LinearFeature(kind, north, east, direction, width=float(rng.uniform(0.2, 2.0)),
                                     contrast=sign * float(rng.uniform(0.15, 0.6))))
        else:
            out.append(LinearFeature(kind, north, east, direction, width=float(rng.uniform(0.25, 1.25)),
                                     depth=float(rng.uniform(0.04, 0.3)),
                                     separation=float(rng.uniform(8.0, 40.0)) if kind == "scar_pair" else 0.0))
    return tuple(out)


def _groove(x: NDArray[np.float64]) -> NDArray[np.float64]:
    """A groove's profile across it, in half widths: −1 at the axis, a low berm of spoil either side."""
    ax = np.abs(x)
    trough = np.where(ax < 1.0, -np.cos(0.5 * math.pi * np.minimum(ax, 1.0)) ** 2, 0.0)
    berm = np.where((ax >= 1.0) & (ax < 2.0), 0.3 * np.sin(math.pi * (ax - 1.0)) ** 2, 0.0)
    return trough + berm


class FeatureTexture(SeabedTexture):
    """:class:`SeabedTexture` with :class:`LinearFeature` s cut into the relief and reflectivity."""

    def __init__(self, seabed_spec: Seabed, seed: int, features: tuple[LinearFeature, ...]) -> None:
        super().__init__(seabed_spec, seed)
        self.features = features

    def _finish(self, n: NDArray[np.float64], e: NDArray[np.float64], sediment: NDArray[np.float32],
                warp: NDArray[np.float32]) -> SeabedSample:
        base = super()._finish(n, e, sediment, warp)
        relief = base.relief.astype(np.float64)
        log_refl = np.zeros(relief.shape)
        for f in self.features:
            across = (n - f.north) * -math.sin(f.direction) + (e - f.east) * math.cos(f.direction)
            if f.kind == "boundary":
                log_refl += f.contrast * np.tanh(across / f.width)
                continue
            offsets = (-0.5 * f.separation, 0.5 * f.separation) if f.kind == "scar_pair" else (0.0,)
            for off in offsets:
                relief += f.depth * _groove((across - off) / f.width)
        refl = base.reflectivity * np.exp(log_refl).astype(np.float32)
        return SeabedSample(relief.astype(np.float32), refl.astype(np.float32), base.label)
