"""XTF: what the recorder writes, read back with pyxtf itself and with our reader; bad files refused."""

from __future__ import annotations

import math
import re
import struct
from pathlib import Path

import numpy as np
import pytest
import pyxtf

from pipeinspect.cli import main
from pipeinspect.geo import LocalFrame
from pipeinspect.record import CameraInfo, Recorder
from pipeinspect.record.xtf import XTF_EPOCH, XtfError, read_xtf
from pipeinspect.vehicle.state import VehicleState

ORIGIN = (41.185, -8.7062)
N = 16  # samples per side


def record(out: Path, pings: int = 40, late_block: int = 8, range_change_at: int | None = None,
           water_column: bool = False) -> LocalFrame:
    """Poses every 0.05 s moving north-east at 1 m/s; pings every 0.1 s (between steps), handed over in blocks
    of ``late_block`` after the poses of their time, as the run does."""
    cam = CameraInfo(4, 4, np.eye(3), np.eye(4), 1.0)
    rec = Recorder.open(out, {"xtf"}, camera=cam, sss_info={"range_m": 30.0, "samples_per_side": N,
                                                             "frequency_khz": 450.0}, rates={"sss": 10.0}, mode="inline")
    frame = LocalFrame(*ORIGIN)
    block: list[tuple[float, np.ndarray, np.ndarray, float]] = []
    for k in range(2 * pings + 2):
        t = k * 0.05
        s = VehicleState(t, north=t * math.cos(0.7), east=t * math.sin(0.7), depth=20.0, altitude=5.0 + t,
                         psi=0.7, vn=math.cos(0.7), ve=math.sin(0.7))
        rec.pose(t, s, s, *frame.latlon(s.north, s.east), *ORIGIN)
        if k % 2 == 1 and len(block) + (k // 2) < pings + len(block):
            i = k // 2
            rng = 40.0 if range_change_at is not None and i >= range_change_at else 30.0
            near_to_far = np.linspace(0.0, 1.0, N, dtype=np.float32)
            if water_column:  # dark until the first bottom return at the altitude, then seabed
                near_to_far = np.where(np.arange(N) + 0.5 >= s.altitude / 30.0 * N, 0.6, 0.01).astype(np.float32)
            block.append((t - 0.025, near_to_far, (near_to_far if water_column else near_to_far[::-1]).copy(), rng))
        if len(block) >= late_block:
            for b in block:
                rec.sss(*b)
            block.clear()
    for b in block:
        rec.sss(*b)
    rec.close()
    return frame


def test_pyxtf_reads_what_we_write(tmp_path: Path) -> None:
    record(tmp_path)
    fh, packets = pyxtf.xtf_read(str(tmp_path / "sidescan.xtf"))
    pings = packets[pyxtf.XTFHeaderType.sonar]
    assert len(pings) == 40 and fh.NumberOfSonarChannels == 2 and fh.NavUnits == 3
    assert [fh.ChanInfo[i].TypeOfChannel for i in range(2)] == [pyxtf.XTFChannelType.port, pyxtf.XTFChannelType.stbd]
    p = pings[3]
    # port is stored far → near: the near-to-far ramp comes back reversed; starboard as is
    assert p.data[0][0] == 65535 and p.data[0][-1] == 0 and p.data[1][0] == 65535
    assert p.ping_chan_headers[0].SlantRange == 30.0 and p.ping_chan_headers[1].NumSamples == N
    assert p.SensorHeading == pytest.approx(math.degrees(0.7), abs=1e-4)
    t = p.get_time() - np.datetime64(XTF_EPOCH.replace(tzinfo=None))
    assert t / np.timedelta64(1, "ms") == pytest.approx(325.0, abs=10)  # 1/100 s resolution
    assert p.PingNumber == 3
    # the waterfall pyxtf builds has the nadir in the middle
    port = pyxtf.concatenate_channel(pings, fh, 0)
    assert port.shape == (40, N)


def test_navigation_is_interpolated_at_each_ping_even_when_pings_come_late(tmp_path: Path) -> None:
    frame = record(tmp_path, late_block=16)
    f = read_xtf(tmp_path / "sidescan.xtf")
    seg = f.segments[0]
    assert f.pings == len(seg) == 40 and f.scale.startswith("1/65535")
    north, east = frame.to_ned(seg.lat, seg.lon)
    t_ping = 0.1 * np.arange(40) + 0.025  # the true ping times (the file rounds them down to 1/100 s)
    assert np.allclose(north, t_ping * math.cos(0.7), atol=1e-3)
    assert np.allclose(east, t_ping * math.sin(0.7), atol=1e-3)
    assert np.allclose(seg.altitude, 5.0 + t_ping, atol=1e-4)
    assert np.allclose(seg.heading, math.degrees(0.7), atol=1e-4)
    assert np.allclose(seg.times, np.floor(t_ping * 100) / 100, atol=1e-6)
    # sides come back near → far on both sides, 0…1
    assert seg.port[0, 0] == 0.0 and seg.port[0, -1] == 1.0 and seg.starboard[0, 0] == 1.0


def test_heading_and_altitude_fall_back_to_course_and_bottom_track(tmp_path: Path) -> None:
    """Files whose pings carry no heading or altitude: course over ground, first bottom return."""
    record(tmp_path, water_column=True)
    path = tmp_path / "sidescan.xtf"
    data = bytearray(path.read_bytes())
    size = 256 + 2 * (64 + 2 * N)
    for pos in range(1024, len(data), size):
        for name in ("SensorHeading", "ShipGyro", "SensorPrimaryAltitude", "SensorAuxAltitude"):
            off = pos + getattr(pyxtf.XTFPingHeader, name).offset
            data[off:off + 4] = struct.pack("<f", 0.0)
    path.write_bytes(bytes(data))
    seg = read_xtf(path).segments[0]
    assert (seg.heading_source, seg.altitude_source) == ("course over ground", "first bottom return")
    assert np.allclose(seg.heading, math.degrees(0.7), atol=0.5)
    true_alt = 5.0 + 0.1 * np.arange(40) + 0.025
    assert np.abs(seg.altitude - true_alt).max() <= 30.0 / N  # within one sample


def test_writers_conventions_for_no_altitude_and_sound_velocity_are_read(tmp_path: Path) -> None:
    """A negative altitude means none (the bottom is tracked); SoundVelocity 0, half or full speed all read."""
    record(tmp_path, water_column=True)
    good = (tmp_path / "sidescan.xtf").read_bytes()
    P = pyxtf.XTFPingHeader
    no_alt = _set_every_ping(_set_every_ping(good, P.SensorPrimaryAltitude.offset, "<f", -1.0),
                             P.SensorAuxAltitude.offset, "<f", -9999.0)
    path = tmp_path / "no_altitude.xtf"
    path.write_bytes(no_alt)
    f = read_xtf(path)
    assert f.segments[0].altitude_source == "first bottom return" and f.pings_without_altitude == 40
    for v in (0.0, 750.0, 1500.0):
        path.write_bytes(_set_every_ping(good, P.SoundVelocity.offset, "<f", v))
        assert read_xtf(path).pings == 40, v


def test_a_range_change_starts_a_new_segment(tmp_path: Path) -> None:
    record(tmp_path, range_change_at=25)
    f = read_xtf(tmp_path / "sidescan.xtf")
    assert [(s.first_ping, len(s), s.slant_range) for s in f.segments] == [(0, 25, 30.0), (25, 15, 40.0)]


def test_other_programs_files_are_scaled_by_their_own_levels(tmp_path: Path) -> None:
    record(tmp_path)
    path = tmp_path / "sidescan.xtf"
    data = bytearray(path.read_bytes())
    data[2:10] = b"Other\0\0\0"  # RecordingProgramName
    path.write_bytes(bytes(data))
    f = read_xtf(path)
    assert "percentile" in f.scale and f.segments[0].port.max() == pytest.approx(1.0)


def test_a_file_cut_short_keeps_its_complete_pings(tmp_path: Path) -> None:
    record(tmp_path)
    path = tmp_path / "sidescan.xtf"
    size = 256 + 2 * (64 + 2 * N)  # one ping packet
    path.write_bytes(path.read_bytes()[: 1024 + 10 * size + 100])
    f = read_xtf(path)
    assert f.pings == 10 and "after ping 10" in f.truncated


def test_recording_refuses_to_overwrite(tmp_path: Path) -> None:
    record(tmp_path)
    with pytest.raises(FileExistsError, match="sidescan.xtf exists"):
        record(tmp_path)


def test_bad_xtf_input_is_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    record(tmp_path)
    good = (tmp_path / "sidescan.xtf").read_bytes()
    cases = {
        "missing.xtf": None,
        "empty.xtf": b"",
        "noise.xtf": bytes(range(256)) * 8,
        "header_only.xtf": good[:1024],
        "truncated.xtf": good[: 1024 + 300],
    }
    projected = bytearray(good)
    projected[164:166] = struct.pack("<H", 0)  # NavUnits: metres
    cases["projected.xtf"] = bytes(projected)
    expected = {"missing.xtf": "no such file", "empty.xtf": "not a readable XTF", "noise.xtf": "not (a readable|an) XTF",
                "header_only.xtf": "no sonar ping packets", "truncated.xtf": "not a readable XTF",
                "projected.xtf": "projected metres"}
    for name, content in cases.items():
        path = tmp_path / name
        if content is not None:
            path.write_bytes(content)
        with pytest.raises(XtfError, match=expected[name]):
            read_xtf(path)
        assert main(["detector", "run", str(path), "--out", str(tmp_path / "out")]) == 2
        err = capsys.readouterr().err.strip().splitlines()
        assert len(err) == 1 and err[0].startswith("error: ") and name in err[0], (name, err)


def _set_every_ping(data: bytes, offset: int, fmt: str, value: object, pings: int = 40) -> bytes:
    b = bytearray(data)
    size = 256 + 2 * (64 + 2 * N)
    for k in range(pings):
        struct.pack_into(fmt, b, 1024 + k * size + offset, value)
    return bytes(b)


@pytest.mark.parametrize("field, offset, fmt, value, expected", [
    ("Weight", 256 + pyxtf.XTFPingChanHeader.Weight.offset, "<h", -2000, "channel Weight"),
    ("Month", pyxtf.XTFPingHeader.Month.offset, "<B", 13, "is not a date"),
    ("Year", pyxtf.XTFPingHeader.Year.offset, "<H", 0, "is not a date"),
    ("SensorHeading", pyxtf.XTFPingHeader.SensorHeading.offset, "<f", float("nan"), "SensorHeading is nan"),
    ("SensorPrimaryAltitude", pyxtf.XTFPingHeader.SensorPrimaryAltitude.offset, "<f", float("inf"),
     "SensorPrimaryAltitude is inf"),
    ("SensorDepth", pyxtf.XTFPingHeader.SensorDepth.offset, "<f", -1e30, "SensorDepth"),
    ("SensorPrimaryAltitude -1e30", pyxtf.XTFPingHeader.SensorPrimaryAltitude.offset, "<f", -1e30,
     "SensorPrimaryAltitude -1.0000000150474662e+30 m; expected an altitude up to 12000 m"),
    ("SensorAuxAltitude 1e30", pyxtf.XTFPingHeader.SensorAuxAltitude.offset, "<f", 1e30, "SensorAuxAltitude 1.0000000150474662e+30"),
    ("SoundVelocity NaN", pyxtf.XTFPingHeader.SoundVelocity.offset, "<f", float("nan"), "SoundVelocity nan m/s; expected 650…850"),
    ("SoundVelocity 5000", pyxtf.XTFPingHeader.SoundVelocity.offset, "<f", 5000.0, "SoundVelocity 5000.0 m/s"),
    ("SensorHeading -1e30", pyxtf.XTFPingHeader.SensorHeading.offset, "<f", -1e30, "SensorHeading -1.0000000150474662e+30°"),
    ("ShipGyro 1000", pyxtf.XTFPingHeader.ShipGyro.offset, "<f", 1000.0, "ShipGyro 1000.0°; expected a heading"),
    ("SlantRange", 256 + 64 + 2 * N + pyxtf.XTFPingChanHeader.SlantRange.offset, "<f", float("inf"), "slant range inf"),
])
def test_nonsense_ping_fields_are_one_error_line(tmp_path: Path, capsys: pytest.CaptureFixture[str], field: str,
                                                 offset: int, fmt: str, value: object, expected: str) -> None:
    record(tmp_path)
    path = tmp_path / f"{field}.xtf"
    path.write_bytes(_set_every_ping((tmp_path / "sidescan.xtf").read_bytes(), offset, fmt, value))
    with pytest.raises(XtfError, match=re.escape(expected)):
        read_xtf(path)
    assert main(["detector", "run", str(path), "--out", str(tmp_path / "out")]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and err[0].startswith("error: ") and path.name in err[0] and "ping 0" in err[0], err


def test_a_file_cut_inside_the_last_ping_keeps_the_complete_ones(tmp_path: Path) -> None:
    record(tmp_path)
    path = tmp_path / "sidescan.xtf"
    size = 256 + 2 * (64 + 2 * N)
    path.write_bytes(path.read_bytes()[: 1024 + 10 * size + 256 + 64 + 2 * N + 64 + 6])  # into the starboard samples
    f = read_xtf(path)
    assert f.pings == 10 and "after ping 10" in f.truncated
