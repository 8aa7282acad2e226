"""XTF (eXtended Triton Format), the industry's side-scan exchange format, written and read with pyxtf.

Writing (``--record xtf``, :class:`XtfWriter`): ``out_dir/sidescan.xtf`` holds a file header
with two sonar channels (port, starboard; 16-bit samples) and one sonar ping packet per ping:
time (UTC, 1/100 s), ping number, the vehicle's *navigation* at the ping (lat/lon in degrees,
``NavUnits`` = lat/lon, interpolated between the run's poses), heading, pitch, roll, depth,
altitude, speed, and per channel the slant range, ground range of the far sample, ping period
and sample count. It records the navigation estimate, not the simulator's truth, because that
is what a vehicle logs: detections from the file carry the navigation error as the mission's do.

Sample order as in XTF files (and pyxtf's ``concatenate_channel``): port far → near, starboard
near → far, so the two channels side by side are the usual waterfall with the nadir in the
middle. Intensities 0…1 are stored ×65535 (8-bit rows ×257).

Simulated time ``t`` is stamped as ``XTF_EPOCH + t``: scenarios carry no date.

Reading (:func:`read_xtf`): any XTF file with a port and a starboard sonar channel and
lat/lon navigation → :class:`XtfSegment` s of consecutive pings with the same range and
sample count (a sonar's range setting can change mid-file), near → far on both sides. Missing
heading falls back to the gyro, then the course over ground; missing altitude (0 or negative, as
writers mark it) to the first bottom return tracked in the data. Values no vehicle or water gives (an
altitude or depth beyond 12 km, a heading outside −360…720°, a SoundVelocity outside 650…850 or
1300…1700 m/s) are refused.
"""

from __future__ import annotations

import bisect
import ctypes
import math
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import UTC, datetime, timedelta
from pathlib import Path
from typing import Any, BinaryIO

import numpy as np
import pyxtf
from numpy.typing import NDArray

from pipeinspect.geo import LocalFrame
from pipeinspect.record.common import Detection
from pipeinspect.vehicle.state import VehicleState

XTF_EPOCH = datetime(2024, 1, 1, tzinfo=UTC)
PROGRAM = b"pipeinsp"  # RecordingProgramName (8 bytes): marks files whose sample scale is known
FILE_NAME = "sidescan.xtf"
SCALE16 = 65535.0
SOUND_SPEED = 1500.0
SOUND_SPEED_RANGE = (1300.0, 1700.0)  # m/s: a margin around any water's 1400…1600
KNOTS = 1.0 / 0.514444
NAV_KEEP = 4096  # poses kept for interpolation (~200 s at 20 steps/s)
MAX_SLANT = 20_000.0  # m: no side-scan sonar reaches further
MAX_DEPTH = 12_000.0  # m: deeper than any ocean
HEADING_RANGE = (-360.0, 720.0)  # degrees a writer may store a heading in (-180…180, 0…360, unwrapped a turn)
MAX_WEIGHT = 32  # |channel Weight| read: samples are scaled by 2^-Weight
NAV_FIELDS = ("SensorHeading", "ShipGyro", "SensorDepth", "SensorPrimaryAltitude", "SensorAuxAltitude",
              "SensorPitch", "SensorRoll")  # a ping's navigation besides its position: finite where given


class XtfError(ValueError):
    """A file that is not usable XTF side-scan data; the message names the file and what is wrong."""


@dataclass(frozen=True)
class NavSample:
    """The navigation written with a ping (degrees for lat/lon/heading/pitch/roll, metres, m/s)."""

    ns: int
    lat: float
    lon: float
    heading: float
    pitch: float
    roll: float
    depth: float
    altitude: float
    speed: float

    def lerp(self, other: NavSample, ns: int) -> NavSample:
        """Linear interpolation at ``ns`` (heading on the short arc)."""
        if other.ns == self.ns:
            return other
        f = min(max((ns - self.ns) / (other.ns - self.ns), 0.0), 1.0)
        dh = (other.heading - self.heading + 180.0) % 360.0 - 180.0
        return NavSample(
            ns, self.lat + f * (other.lat - self.lat), self.lon + f * (other.lon - self.lon),
            (self.heading + f * dh) % 360.0, self.pitch + f * (other.pitch - self.pitch),
            self.roll + f * (other.roll - self.roll), self.depth + f * (other.depth - self.depth),
            self.altitude + f * (other.altitude - self.altitude), self.speed + f * (other.speed - self.speed))


def to_utc(ns: int) -> datetime:
    return XTF_EPOCH + timedelta(microseconds=ns / 1000.0)


def _scaled16(row: NDArray[Any]) -> NDArray[np.uint16]:
    if row.dtype == np.uint8:
        return row.astype(np.uint16) * np.uint16(257)
    return np.rint(np.clip(np.asarray(row, dtype=np.float64), 0.0, 1.0) * SCALE16).astype(np.uint16)


class XtfWriter:
    """A recorder sink (see :class:`pipeinspect.record.sinks.Sink`) writing ``sidescan.xtf``.

    The run hands pings over in blocks, seconds after the poses of their time, and a ping may
    also come before the pose of its step: recent poses are kept, a ping waits until a pose at or
    after its stamp exists, and its navigation is interpolated between the two poses around it.
    """

    def __init__(self, out_dir: Path, sss_info: dict[str, Any], ping_rate_hz: float, sonar_name: str = "pipeinspect-sim",
                 note: str = "") -> None:
        self.path = Path(out_dir) / FILE_NAME
        if self.path.exists():
            raise FileExistsError(f"XTF file {self.path} exists already, not overwriting")
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self.range = float(sss_info.get("range_m", 50.0))
        self.samples = int(sss_info.get("samples_per_side", 500))
        self.frequency_khz = float(sss_info.get("frequency_khz", 450.0))
        self.period = 1.0 / ping_rate_hz if ping_rate_hz > 0 else 0.1
        self._f: BinaryIO = self.path.open("wb")
        self._f.write(self._file_header(sonar_name, note).to_bytes())
        self._frame: LocalFrame | None = None
        self._nav: list[NavSample] = []  # recent poses, time-ordered
        self._nav_ns: list[int] = []
        self._pending: list[tuple[int, NDArray[Any], float, int]] = []
        self.pings = 0

    def _file_header(self, sonar_name: str, note: str) -> pyxtf.XTFFileHeader:
        fh = pyxtf.XTFFileHeader()
        fh.RecordingProgramName = PROGRAM
        fh.SonarName = sonar_name.encode()[:15]
        fh.SonarType = 0
        fh.NoteString = note.encode()[:63]
        fh.ThisFileName = FILE_NAME.encode()
        fh.NavUnits = pyxtf.XTFNavUnits.latlon.value
        fh.NumberOfSonarChannels = 2
        for i, (kind, name) in enumerate(((pyxtf.XTFChannelType.port, b"port"), (pyxtf.XTFChannelType.stbd, b"starboard"))):
            ch = fh.ChanInfo[i]
            ch.TypeOfChannel = int(kind)
            ch.SubChannelNumber = i
            ch.BytesPerSample = 2
            ch.SampleFormat = pyxtf.XTFSampleFormat.word.value
            ch.UniPolar = 1
            ch.ChannelName = name
            ch.Frequency = self.frequency_khz * 1000.0
        return fh

    # -- the sink API: only poses and pings matter to XTF ---------------------------------------
    def camera(self, ns: int, rgb: NDArray[np.uint8], seg: NDArray[np.uint8], depth: NDArray[np.float32]) -> None:
        pass

    def imu(self, ns: int, accel: tuple[float, float, float], gyro: tuple[float, float, float]) -> None:
        pass

    def altimeter(self, ns: int, altitude: float, depth: float | None) -> None:
        pass

    def detections(self, ns: int, dets: list[Detection], ping_ns: list[int]) -> None:
        pass

    def tree(self, ns: int, statuses: dict[str, str]) -> None:
        pass

    def pose(self, ns: int, truth: VehicleState, estimate: VehicleState, lat: float, lon: float,
             origin_lat: float, origin_lon: float) -> None:
        if self._frame is None:
            self._frame = LocalFrame(origin_lat, origin_lon)
        e = estimate
        elat, elon = self._frame.latlon(e.north, e.east)
        speed = math.hypot(e.vn, e.ve) if (e.vn or e.ve) else abs(e.u)
        nav = NavSample(ns, elat, elon, math.degrees(e.psi) % 360.0, math.degrees(e.theta), math.degrees(e.phi),
                        e.depth, e.altitude, speed)
        if self._nav_ns and ns <= self._nav_ns[-1]:  # same stamp again: the newer pose wins
            self._nav[-1], self._nav_ns[-1] = nav, ns
        else:
            self._nav.append(nav)
            self._nav_ns.append(ns)
        self._write_ready(final=False)

    def sss(self, ns: int, row: NDArray[Any], range_m: float, samples: int) -> None:
        self._pending.append((ns, row, range_m, samples))
        self._write_ready(final=False)

    def flush(self) -> None:
        self._f.flush()

    def close(self) -> None:
        if self._f.closed:
            return
        try:
            self._write_ready(final=True)
        finally:
            self._f.close()

    # -- packets -----------------------------------------------------------------------------------
    def _write_ready(self, final: bool) -> None:
        if not self._nav:
            if final:
                self._pending.clear()  # pings without any navigation cannot be georeferenced
            return
        last = self._nav[-1]
        while self._pending and (final or self._pending[0][0] <= last.ns):
            ns, row, range_m, samples = self._pending.pop(0)
            self._f.write(self._ping(ns, row, range_m, samples, self._nav_at(ns)))
        if len(self._nav) > 2 * NAV_KEEP:  # trim in bulk; pings lag the poses by a few seconds at most
            del self._nav[:-NAV_KEEP]
            self._nav_ns = self._nav_ns[-NAV_KEEP:]

    def _nav_at(self, ns: int) -> NavSample:
        """Navigation at ``ns``, interpolated between the poses around it (pings arrive in blocks, late)."""
        j = bisect.bisect_left(self._nav_ns, ns)
        if j <= 0:
            return self._nav[0]
        if j >= len(self._nav):
            return self._nav[-1]
        return self._nav[j - 1].lerp(self._nav[j], ns)

    def _ping(self, ns: int, row: NDArray[Any], range_m: float, samples: int, nav: NavSample) -> bytes:
        t = to_utc(ns)
        p = pyxtf.XTFPingHeader()
        p.SubChannelNumber = 0
        p.NumChansToFollow = 2
        p.Year, p.Month, p.Day = t.year, t.month, t.day
        p.Hour, p.Minute, p.Second, p.HSeconds = t.hour, t.minute, t.second, t.microsecond // 10000
        p.JulianDay = t.timetuple().tm_yday
        p.PingNumber = self.pings
        p.EventNumber = self.pings
        p.SoundVelocity = SOUND_SPEED / 2.0  # XTF stores the one-way speed
        p.SensorYcoordinate = p.ShipYcoordinate = nav.lat
        p.SensorXcoordinate = p.ShipXcoordinate = nav.lon
        p.SensorHeading = p.ShipGyro = nav.heading
        p.SensorPitch, p.SensorRoll = nav.pitch, nav.roll
        p.SensorDepth = nav.depth
        p.SensorPrimaryAltitude = nav.altitude
        p.SensorSpeed = p.ShipSpeed = nav.speed * KNOTS
        p.AttitudeTimeTag = p.NavFixMilliseconds = int(ns // 1_000_000) & 0xFFFFFFFF
        p.ComputerClockHour, p.ComputerClockMinute, p.ComputerClockSecond = t.hour, t.minute, t.second
        p.ComputerClockHsec = t.microsecond // 10000
        far_ground = math.sqrt(max(range_m**2 - nav.altitude**2, 0.0))
        data = [_scaled16(row[:samples]), _scaled16(row[samples:])]
        chans = []
        for i in range(2):
            c = pyxtf.XTFPingChanHeader()
            c.ChannelNumber = i
            c.SlantRange = range_m
            c.GroundRange = far_ground
            c.TimeDuration = 2.0 * range_m / SOUND_SPEED
            c.SecondsPerPing = self.period
            c.Frequency = int(round(self.frequency_khz))
            c.NumSamples = samples
            chans.append(c)
        p.ping_chan_headers = chans
        p.data = data
        p.NumBytesThisRecord = ctypes.sizeof(p) + sum(ctypes.sizeof(c) + d.nbytes for c, d in zip(chans, data, strict=True))
        self.pings += 1
        return bytes(p.to_bytes())


# -- reading -----------------------------------------------------------------------------------------
@dataclass
class XtfSegment:
    """Consecutive pings with one range setting and sample count; sides near → far, float 0…1."""

    times: NDArray[np.float64]  # UTC seconds since XTF_EPOCH
    port: NDArray[np.float32]  # pings × samples
    starboard: NDArray[np.float32]
    slant_range: float
    lat: NDArray[np.float64]
    lon: NDArray[np.float64]
    heading: NDArray[np.float64]  # degrees from north
    altitude: NDArray[np.float64]
    depth: NDArray[np.float64]
    first_ping: int = 0
    heading_source: str = "SensorHeading"
    altitude_source: str = "SensorPrimaryAltitude"

    @property
    def samples_per_side(self) -> int:
        return int(self.port.shape[1])

    def __len__(self) -> int:
        return int(self.port.shape[0])


@dataclass
class XtfFile:
    path: Path
    segments: list[XtfSegment] = field(default_factory=list)
    pings: int = 0
    program: str = ""
    scale: str = ""  # how intensities were brought to 0…1
    pings_without_altitude: int = 0
    truncated: str = ""  # why reading stopped before the end of the file, if it did


def _channel_indices(fh: Any, path: Path) -> tuple[int, int]:
    """Indices (among a ping's sonar channels) of the port and starboard channels."""
    n = int(fh.NumberOfSonarChannels)
    types = [int(fh.ChanInfo[i].TypeOfChannel) for i in range(min(n, 6))]
    port = [i for i, k in enumerate(types) if k == int(pyxtf.XTFChannelType.port)]
    stbd = [i for i, k in enumerate(types) if k == int(pyxtf.XTFChannelType.stbd)]
    if not port or not stbd:
        raise XtfError(f"{path}: needs a port and a starboard sonar channel; the file header's sonar channels are "
                       f"of types {types} (1 = port, 2 = starboard)")
    return port[0], stbd[0]


def read_xtf(path: str | Path) -> XtfFile:
    """The side-scan pings of any XTF file, by segment; :class:`XtfError` for anything unusable."""
    path = Path(path)
    if not path.is_file():
        raise XtfError(f"{path}: no such file")
    pings: list[Any] = []
    truncated = ""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # packet types pyxtf does not implement: skipped, not fatal
        try:
            gen = pyxtf.xtf_read_gen(str(path), types=[pyxtf.XTFHeaderType.sonar])
            fh = next(gen)
        except (RuntimeError, ValueError, OSError, EOFError, NotImplementedError, KeyError, IndexError,
                StopIteration) as err:
            raise XtfError(f"{path}: not a readable XTF file ({type(err).__name__}: {err})") from None
        try:
            for packet in gen:
                if int(packet.HeaderType) == int(pyxtf.XTFHeaderType.sonar):
                    pings.append(packet)
        except (RuntimeError, ValueError, OSError, EOFError, KeyError, IndexError) as err:
            # a recording cut short (killed, disk full) keeps its complete pings
            if not pings:
                raise XtfError(f"{path}: not a readable XTF file ({type(err).__name__}: {err})") from None
            truncated = f"read stopped after ping {len(pings)}: {err}"
    if int(fh.FileFormat) != 0x7B:
        raise XtfError(f"{path}: not an XTF file (file format byte {int(fh.FileFormat):#x}, expected 0x7b)")
    if not pings:
        raise XtfError(f"{path}: no sonar ping packets")
    if int(fh.NavUnits) != int(pyxtf.XTFNavUnits.latlon):
        raise XtfError(f"{path}: navigation is in projected metres (NavUnits {int(fh.NavUnits)}); "
                       "only lat/lon navigation (NavUnits 3) can be georeferenced")
    ip, is_ = _channel_indices(fh, path)
    out = XtfFile(path, program=bytes(fh.RecordingProgramName).rstrip(b"\0").decode(errors="replace"),
                  truncated=truncated)
    own = bytes(fh.RecordingProgramName).rstrip(b"\0") == PROGRAM
    rows: list[tuple[float, NDArray[np.float64], NDArray[np.float64], float, Any]] = []
    for k, ping in enumerate(pings):
        if len(ping.data) <= max(ip, is_):
            raise XtfError(f"{path}: ping {k} has {len(ping.data)} channels, the header names {int(fh.NumberOfSonarChannels)}")
        ch_p, ch_s = ping.ping_chan_headers[ip], ping.ping_chan_headers[is_]
        weights = (int(ch_p.Weight), int(ch_s.Weight))
        if not all(-MAX_WEIGHT <= w <= MAX_WEIGHT for w in weights):
            raise XtfError(f"{path}: ping {k}: channel Weight {weights}; expected a sample scale exponent within "
                           f"±{MAX_WEIGHT} (samples are × 2^-Weight)")
        port = np.asarray(ping.data[ip], dtype=np.float64) * 2.0 ** -weights[0]
        stbd = np.asarray(ping.data[is_], dtype=np.float64) * 2.0 ** -weights[1]
        if port.size != stbd.size or port.size == 0:
            short = port.size != int(ch_p.NumSamples) or stbd.size != int(ch_s.NumSamples)
            if k == len(pings) - 1 and rows and short:
                # the last packet cut short (a recording killed mid-write): keep the complete pings
                truncated = truncated or f"read stopped after ping {k}: its data is incomplete"
                break
            raise XtfError(f"{path}: ping {k}: port has {port.size} samples, starboard {stbd.size}; need equal, > 0")
        lat, lon = float(ping.SensorYcoordinate), float(ping.SensorXcoordinate)
        if not (-90.0 <= lat <= 90.0 and -180.0 <= lon <= 180.0) or (lat == 0.0 and lon == 0.0):
            raise XtfError(f"{path}: ping {k}: sensor position lat {lat}, lon {lon} is not a lat/lon position")
        for name in NAV_FIELDS:
            if not math.isfinite(float(getattr(ping, name))):
                raise XtfError(f"{path}: ping {k}: {name} is {float(getattr(ping, name))}; expected a finite number")
        if not abs(float(ping.SensorDepth)) <= MAX_DEPTH:
            raise XtfError(f"{path}: ping {k}: SensorDepth {float(ping.SensorDepth)} m; expected within ±{MAX_DEPTH:g} m")
        for name in ("SensorPrimaryAltitude", "SensorAuxAltitude"):
            # <= 0 is how writers say "no altitude" (kept: the bottom is then tracked in the data); a magnitude
            # no ocean has is a damaged header, not a missing value
            if not abs(float(getattr(ping, name))) <= MAX_DEPTH:
                raise XtfError(f"{path}: ping {k}: {name} {float(getattr(ping, name))} m; expected an altitude up to "
                               f"{MAX_DEPTH:g} m, or 0 or a negative value down to -{MAX_DEPTH:g} for none")
        for name in ("SensorHeading", "ShipGyro"):
            h = float(getattr(ping, name))
            if not HEADING_RANGE[0] <= h <= HEADING_RANGE[1]:  # wrapped into 0…360 it would read as a heading
                raise XtfError(f"{path}: ping {k}: {name} {h}°; expected a heading in degrees "
                               f"({HEADING_RANGE[0]:g}…{HEADING_RANGE[1]:g})")
        _check_sound_velocity(float(ping.SoundVelocity), path, k)
        slant = float(ch_s.SlantRange or ch_p.SlantRange)
        if not 0.0 < slant <= MAX_SLANT:
            raise XtfError(f"{path}: ping {k}: slant range {slant} m; the channel headers must give the range "
                           f"(> 0, at most {MAX_SLANT:g} m)")
        try:
            t = (ping.get_time() - np.datetime64(XTF_EPOCH.replace(tzinfo=None))) / np.timedelta64(1, "s")
        except (ValueError, OverflowError) as err:
            raise XtfError(f"{path}: ping {k}: time stamp {int(ping.Year)}-{int(ping.Month)}-{int(ping.Day)} "
                           f"{int(ping.Hour)}:{int(ping.Minute)}:{int(ping.Second)} is not a date ({err})") from None
        rows.append((float(t), port[::-1], stbd, slant, ping))  # port stored far → near
    out.truncated = truncated
    rows.sort(key=lambda r: r[0])  # pyxtf's own convention too: pings by time
    out.pings = len(rows)
    bps = min(max(int(fh.ChanInfo[ip].BytesPerSample), 1), 2)
    top = 2.0 ** (8 * bps) - 1.0
    if own:
        scale = np.float64(1.0 / SCALE16)
        out.scale = "1/65535 (written by pipeinspect)"
    else:
        levels = np.concatenate([np.concatenate([r[1], r[2]]) for r in rows[:: max(1, len(rows) // 200)]])
        ref = float(np.percentile(levels, 99.5)) if levels.size else top
        scale = np.float64(1.0 / ref if ref > 0 else 1.0 / top)
        out.scale = f"1/{ref:.6g} (99.5th percentile of the file)"
    start = 0
    for k in range(1, len(rows) + 1):
        if k == len(rows) or rows[k][3] != rows[start][3] or rows[k][1].size != rows[start][1].size:
            out.segments.append(_segment(rows[start:k], scale, start))
            start = k
    out.pings_without_altitude = sum(1 for r in rows if not float(r[4].SensorPrimaryAltitude) > 0.0)
    return out


def _check_sound_velocity(v: float, path: Path, k: int) -> None:
    """SoundVelocity 0 (not recorded), half the speed of sound (XTF's convention, range = it × two-way time,
    as :class:`XtfWriter` writes it) or the full speed some writers store; else :class:`XtfError`.

    The reader takes the range from the channel headers, not from this field, so either convention is fine.
    """
    if v == 0.0:
        return
    lo, hi = SOUND_SPEED_RANGE
    if not (lo / 2 <= v <= hi / 2 or lo <= v <= hi):
        raise XtfError(f"{path}: ping {k}: SoundVelocity {v} m/s; expected {lo / 2:g}…{hi / 2:g} (half the speed of "
                       f"sound, XTF's convention) or {lo:g}…{hi:g} m/s (the full speed), or 0 (not recorded)")


def _segment(rows: Sequence[tuple[float, NDArray[np.float64], NDArray[np.float64], float, Any]], scale: np.float64,
             first: int) -> XtfSegment:
    pings = [r[4] for r in rows]
    port = np.clip(np.stack([r[1] for r in rows]) * scale, 0.0, 1.0).astype(np.float32)
    stbd = np.clip(np.stack([r[2] for r in rows]) * scale, 0.0, 1.0).astype(np.float32)
    lat = np.array([float(p.SensorYcoordinate) for p in pings])
    lon = np.array([float(p.SensorXcoordinate) for p in pings])
    slant = rows[0][3]
    heading, heading_source = _heading(pings, lat, lon)
    altitude, altitude_source = _altitude(pings, port, stbd, slant)
    return XtfSegment(
        times=np.array([r[0] for r in rows]), port=port, starboard=stbd, slant_range=slant, lat=lat, lon=lon,
        heading=heading, altitude=altitude, depth=np.array([float(p.SensorDepth) for p in pings]), first_ping=first,
        heading_source=heading_source, altitude_source=altitude_source,
    )


def _heading(pings: Sequence[Any], lat: NDArray[np.float64], lon: NDArray[np.float64]) -> tuple[NDArray[np.float64], str]:
    """Sensor heading, else the ship's gyro, else the course over ground of the positions (degrees)."""
    for name in ("SensorHeading", "ShipGyro"):
        h = np.array([float(getattr(p, name)) for p in pings])
        if np.any(h != 0.0):
            return h % 360.0, name
    if len(lat) < 2:
        return np.zeros(len(lat)), "none"
    frame = LocalFrame(float(lat[0]), float(lon[0]))
    north, east = frame.to_ned(lat, lon)
    k = 10  # pings either side: positions are coarser than the ping spacing
    idx = np.arange(len(lat))
    a, b = np.clip(idx - k, 0, len(lat) - 1), np.clip(idx + k, 0, len(lat) - 1)
    return np.degrees(np.arctan2(east[b] - east[a], north[b] - north[a])) % 360.0, "course over ground"


def _altitude(pings: Sequence[Any], port: NDArray[np.float32], stbd: NDArray[np.float32],
              slant: float) -> tuple[NDArray[np.float64], str]:
    """Sensor altitude (primary, then auxiliary), else the first bottom return tracked in the data (m)."""
    for name in ("SensorPrimaryAltitude", "SensorAuxAltitude"):
        a = np.array([max(float(getattr(p, name)), 0.0) for p in pings])
        if np.any(a > 0.0):
            return a, name
    return bottom_track(port, stbd, slant), "first bottom return"


def bottom_track(port: NDArray[np.float32], stbd: NDArray[np.float32], slant: float) -> NDArray[np.float64]:
    """Altitude per ping from the water column: the first sample where both sides' echo rises past a
    quarter of the ping's bright level (its 90th percentile), median-filtered over 11 pings."""
    both = 0.5 * (port.astype(np.float64) + stbd.astype(np.float64))
    smooth = (both + np.roll(both, 1, axis=1) + np.roll(both, -1, axis=1)) / 3.0
    smooth[:, 0], smooth[:, -1] = both[:, 0], both[:, -1]
    thr = 0.25 * np.percentile(smooth, 90, axis=1, keepdims=True)
    first = np.argmax(smooth > np.maximum(thr, 1e-6), axis=1)
    alt = (first + 0.5) * slant / both.shape[1]
    k = 5
    padded = np.pad(alt, k, mode="edge")
    return np.array([np.median(padded[i:i + 2 * k + 1]) for i in range(len(alt))])
