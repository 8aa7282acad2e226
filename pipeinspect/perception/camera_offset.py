"""Where the downward camera sees the pipe, relative to the vehicle: the inspection's cross-track cue.

From a rendered frame: the pipe pixels of the segmentation, back-projected with their planar
depth. Without images (``--no-images``): the visible pipe the camera computes anyway
(along-pipe distances in view), placed on the pipe's geometry. Either way the result is a
body-frame offset (forward, starboard) of the visible pipe's centre — a camera measurement,
independent of the navigation estimate, so the mission can place it on its own estimate.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from pipeinspect.vehicle.state import VehicleState
from pipeinspect.world.world import World

PIPE_LABEL = 1  # sensors.camera.LABELS["pipe"]
MIN_PIXELS = 30  # fewer pipe pixels than this is no sighting (a sliver at the frame edge)


@dataclass(frozen=True)
class CameraSighting:
    """The visible pipe's centre in the body frame at time ``t`` (m forward, m starboard)."""

    t: float
    forward: float
    starboard: float
    pipe: str = ""


def sighting_from_segmentation(t: float, segmentation: NDArray[np.uint8], depth: NDArray[np.float32],
                               K: NDArray[np.float64], mount_forward: float) -> CameraSighting | None:
    """Back-project the segmentation's pipe pixels (camera x = starboard, y = aft, z = down)."""
    v, u = np.nonzero(segmentation == PIPE_LABEL)
    return sighting_from_pixels(t, v, u, depth[v, u], K, mount_forward)


def sighting_from_pixels(t: float, v: NDArray[np.intp], u: NDArray[np.intp], z: NDArray[np.float32],
                         K: NDArray[np.float64], mount_forward: float) -> CameraSighting | None:
    """:func:`sighting_from_segmentation` from the pipe pixels themselves (rows ``v``, columns ``u``
    in row-major order, planar depths ``z``): a frame knows them without computing every pixel."""
    if len(v) < MIN_PIXELS:
        return None
    zf = np.asarray(z).astype(np.float64)
    x = (u + 0.5 - K[0, 2]) / K[0, 0] * zf
    y = (v + 0.5 - K[1, 2]) / K[1, 1] * zf
    return CameraSighting(t, mount_forward - float(np.median(y)), float(np.median(x)))


def sighting_from_visible(world: World, pose: VehicleState, along: dict[str, NDArray[np.float64]],
                          mount_forward: float) -> CameraSighting | None:
    """The same measurement from the camera's visibility computation (no rendered image)."""
    best: CameraSighting | None = None
    best_n = 0
    cs, sn = math.cos(pose.psi), math.sin(pose.psi)
    for pipe in world.pipelines:
        a = along.get(pipe.name)
        if a is None or a.size < 5 or a.size <= best_n:
            continue
        i = np.clip(np.searchsorted(pipe.cum, a, side="right") - 1, 0, len(pipe.seg_len) - 1)
        s = a - pipe.cum[i]
        pn = pipe.points[i, 0] + s * pipe.seg_dir[i, 0] - pose.north
        pe = pipe.points[i, 1] + s * pipe.seg_dir[i, 1] - pose.east
        fwd = pn * cs + pe * sn
        stbd = -pn * sn + pe * cs
        best = CameraSighting(pose.t, float(np.median(fwd)), float(np.median(stbd)), pipe.name)
        best_n = a.size
    return best
