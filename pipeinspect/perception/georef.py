"""Bounding box in the side-scan waterfall → pipeline position (DESIGN.md "Detection geometry").

column → side and slant range (range setting, samples per side) → row → ping timestamp →
the vehicle's ESTIMATED state at that time (from a :class:`StateHistory`: SSS data lags) →
ground range √(r² − (altitude − pipe radius)²) → displaced perpendicular to the heading
(starboard = heading + 90°, port = heading − 90°) → WGS84.

Waterfall coordinates are continuous pixel coordinates: column ``c`` covers ``[c, c+1)``.
Columns ``0 … N-1`` are port samples reversed (column N-1 is the nearest port sample),
columns ``N … 2N-1`` are starboard samples (column N is the nearest). Sample ``i`` lies at
slant range ``(i + 0.5) · range / N``, so a continuous side coordinate ``x`` (sample ``i``
covering ``[i, i+1)``) is at slant range ``x · range / N``.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal, Protocol

from pipeinspect.geo import LocalFrame
from pipeinspect.perception.boxes import Box
from pipeinspect.perception.history import StateHistory
from pipeinspect.vehicle.state import VehicleState

Side = Literal["port", "starboard"]
SIDES: tuple[Side, Side] = ("port", "starboard")
NADIR_ZONE = 1.15  # slant range / altitude below which a detection is taken for the first bottom return


def in_nadir_zone(slant_range: float, ground_range: float) -> bool:
    """The first bottom return is a bright line along the track, the classic side-scan false
    positive: reject boxes whose slant range is within 15 % of the altitude."""
    altitude = math.sqrt(max(slant_range**2 - ground_range**2, 0.0))
    return slant_range < NADIR_ZONE * altitude


@dataclass(frozen=True, slots=True)
class PipeDetection:
    """A georeferenced pipeline detection (local metres and WGS84) at the ping's time ``t``.

    ``pipe_bearing`` is the direction of the pipe's axis at the detection (radians from north,
    local estimated frame, defined modulo π), when the detector can tell it; None otherwise.
    ``yaw_rate`` is the vehicle's (rad/s) at the ping: in a hard turn a small error in the ping's
    time moves the position by yaw rate × range × that error.
    """

    t: float
    side: Side
    slant_range: float
    ground_range: float
    north: float
    east: float
    lat: float
    lon: float
    score: float
    box: Box | None
    ping_index: int
    pipe_bearing: float | None = None
    yaw_rate: float = 0.0


class _HasTime(Protocol):
    @property
    def t(self) -> float: ...


class _PingLike(Protocol):
    @property
    def t(self) -> float: ...

    @property
    def slant_range_max(self) -> float: ...

    @property
    def samples_per_side(self) -> int: ...


@dataclass(frozen=True)
class WaterfallMeta:
    """What georeferencing needs of a waterfall: row timestamps and the range geometry.

    ``times[k]`` is the timestamp of waterfall row ``k``; ``first_index`` is the global ping
    index of row 0 (so a detection can name its ping).
    """

    times: Sequence[float]
    range: float
    samples_per_side: int
    first_index: int = 0

    def __post_init__(self) -> None:
        if self.range <= 0.0 or self.samples_per_side < 1:
            raise ValueError(f"WaterfallMeta: range ({self.range}) and samples_per_side ({self.samples_per_side}) must be positive")
        if len(self.times) == 0:
            raise ValueError("WaterfallMeta: no ping timestamps")

    @classmethod
    def from_pings(cls, pings: Sequence[_HasTime], range_m: float, samples_per_side: int, first_index: int = 0) -> WaterfallMeta:
        return cls([float(p.t) for p in pings], range_m, samples_per_side, first_index)


def column_to_side(col: float, samples_per_side: int) -> tuple[Side, float]:
    """Waterfall column → (side, continuous sample coordinate from nadir)."""
    n = samples_per_side
    if not 0.0 <= col <= 2 * n:
        raise ValueError(f"waterfall column {col} is outside [0, {2 * n}]")
    if col < n:
        return "port", n - col
    return "starboard", col - n


def ground_range(slant: float, altitude: float, pipe_radius: float = 0.0) -> float:
    """Horizontal distance to a pipe whose axis is ``pipe_radius`` above the seabed (0 inside the nadir)."""
    h = altitude - pipe_radius
    return math.sqrt(max(slant * slant - h * h, 0.0))


def axis_bearing(
    angle: float, side: Side, slant: float, height: float, sample_size: float, m_per_row: float, psi: float,
    yaw_per_row: float = 0.0,
) -> float | None:
    """A streak's direction in (side sample, waterfall row) coordinates → the pipe's ground bearing.

    ``angle`` is radians from the +sample axis (away from the nadir) towards +row (later
    pings, i.e. forward along ``psi``). One sample is ``sample_size`` metres of slant range,
    i.e. ``sample_size · slant / ground`` metres of ground range at ``slant`` (``height``:
    the sonar above the pipe axis; the stretch is capped at 5 near the nadir); one row is
    ``m_per_row`` metres along track.
    Starboard samples run to the right of the heading, port samples to the left. The result
    is radians from north, modulo π (an axis has no direction).

    In a turn (``yaw_per_row`` radians of heading per row, + to starboard) the swath fans out: a
    point ``g`` m abeam moves ``m_per_row ∓ g·yaw_per_row`` along per row (less on the inside,
    backwards inside the turning radius). None where that is under a quarter of ``m_per_row``:
    the footprint all but stands still there and a streak's angle says nothing of the pipe's.
    """
    g = math.sqrt(max(slant * slant - height * height, 0.0))
    stretch = min(slant / g, 5.0) if g > 0.0 else 5.0
    sign = 1.0 if side == "starboard" else -1.0
    across = math.cos(angle) * sample_size * stretch * sign
    step = m_per_row - sign * g * yaw_per_row
    if abs(step) < 0.25 * m_per_row:
        return None
    along = math.sin(angle) * step
    return (psi + math.atan2(across, along)) % math.pi


class Georeferencer:
    """:func:`georeference` with the frame's lat/lon conversion prepared once (fast, for online use)."""

    def __init__(self, frame: LocalFrame) -> None:
        self.frame = frame
        self._latlon = frame.latlon  # the scalar fast path (~1 µs)

    def from_sample(
        self, sample: float, row: float, side: Side, meta: WaterfallMeta, history: StateHistory,
        pipe_radius: float = 0.0, score: float = 1.0, box: Box | None = None, m_per_row: float | None = None,
    ) -> PipeDetection:
        """Georeference a continuous (side sample from nadir, waterfall row) position.

        With ``box.angle`` (the streak direction in these coordinates) and the along-track
        metres per row, the detection also gets the pipe's ground bearing.
        """
        if side not in SIDES:
            raise ValueError(f"side must be 'port' or 'starboard', got {side!r}")
        k = int(min(max(math.floor(row), 0), len(meta.times) - 1))
        t = float(meta.times[k])
        slant = sample * meta.range / meta.samples_per_side
        state = history.at(t)
        bearing = None
        if box is not None and box.angle is not None and m_per_row is not None and m_per_row > 0.0:
            n = len(meta.times)
            dt_row = (float(meta.times[-1]) - float(meta.times[0])) / (n - 1) if n > 1 else 0.0
            bearing = axis_bearing(box.angle, side, slant, state.altitude - pipe_radius,
                                   meta.range / meta.samples_per_side, m_per_row, state.psi, state.r * dt_row)
        return self.from_state(slant, side, state, pipe_radius, score, box, meta.first_index + k,
                               pipe_bearing=bearing)

    def from_state(
        self, slant: float, side: Side, state: VehicleState, pipe_radius: float = 0.0, score: float = 1.0,
        box: Box | None = None, ping_index: int = -1, along_offset: float = 0.0,
        pipe_bearing: float | None = None,
    ) -> PipeDetection:
        """Place a return at ``slant`` on ``side`` of an (estimated) state; ``along_offset`` moves it along the heading."""
        g = ground_range(slant, state.altitude, pipe_radius)
        bearing = state.psi + (math.pi / 2 if side == "starboard" else -math.pi / 2)
        north = state.north + g * math.cos(bearing) + along_offset * math.cos(state.psi)
        east = state.east + g * math.sin(bearing) + along_offset * math.sin(state.psi)
        lat, lon = self._latlon(north, east)
        return PipeDetection(state.t, side, slant, g, north, east, lat, lon, score, box, ping_index, pipe_bearing,
                             state.r)

    def __call__(
        self, box_centre_col: float, box_centre_row: float, side: Side | None, meta: WaterfallMeta,
        history: StateHistory, pipe_radius: float = 0.0, score: float = 1.0, box: Box | None = None,
    ) -> PipeDetection:
        col_side, sample = column_to_side(box_centre_col, meta.samples_per_side)
        if side is not None and side != col_side:
            raise ValueError(f"waterfall column {box_centre_col} is on the {col_side} side, not {side}")
        return self.from_sample(sample, box_centre_row, col_side, meta, history, pipe_radius, score, box)


def georeference(
    box_centre_col: float,
    box_centre_row: float,
    side: Side | None,
    pings: WaterfallMeta | Sequence[_PingLike],
    history: StateHistory,
    frame: LocalFrame,
    pipe_radius: float = 0.0,
    score: float = 1.0,
    box: Box | None = None,
) -> PipeDetection:
    """A box centre in waterfall pixels → :class:`PipeDetection`.

    ``side`` may be None (taken from the column) or given, and then must match the column.
    The row selects the ping whose row contains it (row ``k`` covers ``[k, k+1)``).
    ``pings`` is a :class:`WaterfallMeta` or the waterfall's pings themselves (row 0 first).
    """
    if not isinstance(pings, WaterfallMeta):
        if len(pings) == 0:
            raise ValueError("georeference: no pings")
        pings = WaterfallMeta.from_pings(pings, pings[0].slant_range_max, pings[0].samples_per_side)
    return Georeferencer(frame)(box_centre_col, box_centre_row, side, pings, history, pipe_radius, score, box)
