"""The scenario schema: site, world, vehicle, sensors, mission parameters and scheduled faults.

Positions are local north/east metres about ``origin`` unless a field says lat/lon. Angles
are degrees at this edge and radians everywhere inside the package.
"""

from __future__ import annotations

import math
from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator
from pydantic import Strict as StrictType

from pipeinspect.config import limits as L

# Numbers are finite (no NaN/inf: ``allow_inf_nan=False`` below) and strict: a YAML ``true``
# or ``yes`` is a boolean, never 1.0; every quantity has a physical upper bound.
Real = Annotated[float, StrictType(), Field(ge=-L.MAX_VALUE, le=L.MAX_VALUE)]
Int = Annotated[int, StrictType(), Field(ge=-L.MAX_INT, le=L.MAX_INT)]
NonNeg = Annotated[float, StrictType(), Field(ge=0.0, le=L.MAX_VALUE)]
Pos = Annotated[float, StrictType(), Field(gt=0.0, le=L.MAX_VALUE)]
Coord = Annotated[float, StrictType(), Field(ge=-L.MAX_EXTENT_M, le=L.MAX_EXTENT_M, description="local metres")]
Point = tuple[Coord, Coord]
LatLon = tuple[Annotated[float, StrictType(), Field(ge=-90.0, le=90.0)],
               Annotated[float, StrictType(), Field(ge=-180.0, le=180.0)]]
Name = Annotated[str, StrictType(), Field(min_length=1, max_length=L.MAX_NAME)]
Percent = Annotated[float, StrictType(), Field(ge=0.0, le=100.0)]
Angle = Annotated[float, StrictType(), Field(ge=-720.0, le=720.0, description="degrees")]
Speed = Annotated[float, StrictType(), Field(gt=0.0, le=L.MAX_SPEED)]
Distance = Annotated[float, StrictType(), Field(gt=0.0, le=L.MAX_EXTENT_M)]
Duration = Annotated[float, StrictType(), Field(ge=0.0, le=L.MAX_DURATION_S)]
Rate = Annotated[float, StrictType(), Field(gt=0.0, le=L.MAX_RATE_HZ)]


class Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True, allow_inf_nan=False)


class Origin(Strict):
    lat: float = Field(ge=-L.MAX_LAT_ORIGIN, le=L.MAX_LAT_ORIGIN, strict=True,
                       description="degrees (not within 5 degrees of a pole)")
    lon: float = Field(ge=-180.0, le=180.0, strict=True, description="degrees")


class BuriedInterval(Strict):
    """Along-pipe distance range [start, end] (m) where the pipe is under sand.

    ``burial`` is the fraction of the diameter below the seabed: 1 = invisible to sonar,
    0.5 = half buried (weaker return, shorter shadow).
    """

    start: Annotated[float, StrictType(), Field(ge=0.0, le=L.MAX_VALUE)]
    end: Annotated[float, StrictType(), Field(ge=0.0, le=L.MAX_VALUE)]
    burial: float = Field(default=1.0, ge=0.0, le=1.0, strict=True)

    @model_validator(mode="after")
    def _ordered(self) -> BuriedInterval:
        if self.end <= self.start:
            raise ValueError(f"end ({self.end}) must be greater than start ({self.start})")
        return self


class Pipeline(Strict):
    name: Name = "pipeline"
    points: list[Point] | None = Field(default=None, max_length=L.MAX_POINTS,
                                       description="polyline, local [north, east] metres")
    points_latlon: list[LatLon] | None = Field(default=None, max_length=L.MAX_POINTS,
                                               description="polyline, [lat, lon] degrees")
    diameter: float = Field(default=0.5, gt=0.0, le=10.0, strict=True)
    buried: list[BuriedInterval] = Field(default=[], max_length=L.MAX_ITEMS)

    @model_validator(mode="after")
    def _one_geometry(self) -> Pipeline:
        given = [p for p in (self.points, self.points_latlon) if p is not None]
        if len(given) != 1:
            raise ValueError("give exactly one of 'points' (north/east m) or 'points_latlon' (lat/lon deg)")
        if len(given[0]) < 2:
            raise ValueError("a pipeline polyline needs at least 2 points")
        return self


class Seabed(Strict):
    """Seabed depth: ``constant`` (depth), ``slope`` (depth + gradient) or ``grid`` (a .npz/.csv file)."""

    kind: Literal["constant", "slope", "grid"] = "constant"
    depth: float = Field(default=30.0, gt=0.0, le=L.MAX_DEPTH_M, strict=True)
    slope_north: float = Field(default=0.0, ge=-L.MAX_SLOPE, le=L.MAX_SLOPE, strict=True)  # m depth per m north
    slope_east: float = Field(default=0.0, ge=-L.MAX_SLOPE, le=L.MAX_SLOPE, strict=True)
    grid_file: Annotated[str, Field(max_length=4096)] | None = None
    sand_ripple_wavelength: float = Field(default=1.2, gt=0.0, le=1000.0, strict=True)
    sand_ripple_height: float = Field(default=0.03, ge=0.0, le=10.0, strict=True)
    rock_density: float = Field(default=0.002, ge=0.0, le=10.0, strict=True, description="rocks per square metre")
    texture_seed: Annotated[int, StrictType(), Field(ge=0, le=2**32 - 1)] = 7

    @model_validator(mode="after")
    def _grid_needs_file(self) -> Seabed:
        if self.kind == "grid" and not self.grid_file:
            raise ValueError("kind 'grid' needs 'grid_file' (an .npz with north, east, depth arrays)")
        return self

    def depth_at(self, north: float, east: float) -> float | None:
        """Depth of a constant or sloping seabed (None for a grid: known once the file is read)."""
        if self.kind == "grid":
            return None
        if self.kind == "constant":
            return self.depth
        return self.depth + self.slope_north * north + self.slope_east * east


class Area(Strict):
    """A rectangle: corner at (north, east), extending ``length`` along ``bearing`` and ``width`` to its right."""

    north: Coord
    east: Coord
    bearing: Angle = Field(default=0.0, description="degrees from north")
    length: float = Field(ge=L.MIN_AREA_SIDE_M, le=L.MAX_EXTENT_M, strict=True)
    width: float = Field(ge=L.MIN_AREA_SIDE_M, le=L.MAX_EXTENT_M, strict=True)

    def corners(self) -> list[tuple[float, float]]:
        """The four (north, east) corners, in order."""
        b = math.radians(self.bearing)
        along, right = (math.cos(b), math.sin(b)), (-math.sin(b), math.cos(b))
        return [(self.north + a * along[0] + w * right[0], self.east + a * along[1] + w * right[1])
                for a, w in ((0.0, 0.0), (self.length, 0.0), (self.length, self.width), (0.0, self.width))]


class RestrictedZone(Strict):
    name: Name = "zone"
    polygon: list[Point] = Field(min_length=3, max_length=L.MAX_POINTS, description="local [north, east] metres")
    warning_distance: float = Field(default=20.0, ge=0.0, le=10_000.0, strict=True)

    @model_validator(mode="after")
    def _simple_polygon(self) -> RestrictedZone:
        from shapely.geometry import Polygon
        from shapely.validation import explain_validity

        pts = [tuple(p) for p in self.polygon]
        if pts[0] == pts[-1]:
            pts = pts[:-1]  # an explicitly closed ring is fine
        if len(set(pts)) != len(pts):
            raise ValueError("polygon has a repeated vertex; give each corner once")
        poly = Polygon([(e, n) for n, e in pts])
        if not poly.is_valid:
            raise ValueError(f"polygon is not a simple polygon ({explain_validity(poly)[:80]})")
        if poly.area < 1.0:
            raise ValueError("polygon has no area (collinear vertices?): expected at least 1 m^2")
        return self


class Current(Strict):
    north: float = Field(default=0.0, ge=-L.MAX_CURRENT, le=L.MAX_CURRENT, strict=True)  # m/s
    east: float = Field(default=0.0, ge=-L.MAX_CURRENT, le=L.MAX_CURRENT, strict=True)


class Battery(Strict):
    capacity_wh: float = Field(default=1400.0, gt=0.0, le=1e6, strict=True)
    initial_percent: Percent = 100.0
    low_percent: Percent = 15.0
    hotel_w: float = Field(default=30.0, ge=0.0, le=1e5, strict=True)
    propulsion_w_per_ms3: float = Field(default=15.0, ge=0.0, le=1e5, strict=True)  # power = k * u^3

    @model_validator(mode="after")
    def _threshold_below_charge(self) -> Battery:
        if self.low_percent >= self.initial_percent:
            raise ValueError(f"low_percent ({self.low_percent}) must be below initial_percent "
                             f"({self.initial_percent}): the fail-safe would fire at the start")
        return self


class Navigation(Strict):
    drift_fraction: float = Field(default=0.005, ge=0.0, le=1.0, strict=True)  # error growth per metre
    random_walk: float = Field(default=0.02, ge=0.0, le=100.0, strict=True)  # m / sqrt(s)
    gps_sigma: float = Field(default=1.5, ge=0.0, le=1000.0, strict=True)  # m, fix at the surface
    gps_depth: float = Field(default=0.5, ge=0.0, le=100.0, strict=True)  # a GPS fix is possible above this


class Vehicle(Strict):
    start: Point = (0.0, 0.0)
    start_heading: Angle = 0.0  # degrees
    start_depth: float = Field(default=0.0, ge=0.0, le=L.MAX_DEPTH_M, strict=True)
    cruise_speed: float = Field(default=1.5, ge=0.3, le=2.0, strict=True)
    max_speed: float = Field(default=1.8, gt=0.0, le=2.5, strict=True)
    speed_time_constant: float = Field(default=2.0, gt=0.0, le=1000.0, strict=True)
    max_yaw_rate: float = Field(default=12.0, gt=0.0, le=360.0, strict=True)  # degrees / s
    max_vertical_speed: float = Field(default=0.5, gt=0.0, le=L.MAX_SPEED, strict=True)  # m / s
    depth_time_constant: float = Field(default=3.0, gt=0.0, le=1000.0, strict=True)
    # Depth through pitch, as DUNE's LAUV (etc/auv/control.ini: Depth PID Gains 0.6, 0, 0.7;
    # Maximum Pitch Reference 15 deg): the climb rate grows with speed, up to max_vertical_speed.
    # Damping and the pitch lag are fitted to lauv-simulator-1's depth traces (DUNE f8080c0f7bfc:
    # dives and climbs at 1.0 and 1.5 m/s, depth RMS 0.46 m; docs/imc.md), not DUNE's gains.
    max_pitch: float = Field(default=15.0, gt=0.0, le=45.0, strict=True, description="pitch reference limit, degrees")
    depth_pitch_gain: float = Field(default=0.6, gt=0.0, le=100.0, strict=True,
                                    description="pitch reference per metre of depth error, rad/m")
    depth_pitch_damping: float = Field(default=2.0, ge=0.0, le=100.0, strict=True,
                                       description="pitch reference per m/s of vertical speed, rad s/m")
    pitch_time_constant: float = Field(default=6.0, gt=0.0, le=100.0, strict=True)
    hull_lift: float = Field(default=0.0, ge=0.0, le=10.0, strict=True,
                             description="extra climb per u*sin(pitch): the hull's lift at an angle "
                                         "of attack (DUNE's LAUV: none, it climbs along its pitch)")
    battery: Battery = Battery()
    navigation: Navigation = Navigation()

    def climb_rate(self, speed: float) -> float:
        """Steady climb or dive rate at ``speed`` m/s: along the limited pitch, within
        ``max_vertical_speed`` (what :class:`~pipeinspect.vehicle.dynamics.LauvDynamics` settles at)."""
        rate = (1.0 + self.hull_lift) * speed * math.sin(math.radians(self.max_pitch))
        return max(min(rate, self.max_vertical_speed), 1e-3)

    @model_validator(mode="after")
    def _cruise_within_max(self) -> Vehicle:
        if self.cruise_speed > self.max_speed:
            raise ValueError(f"cruise_speed ({self.cruise_speed}) is above max_speed ({self.max_speed})")
        return self


class SideScan(Strict):
    range: float = Field(default=50.0, ge=10.0, le=150.0, strict=True)
    samples_per_side: int = Field(default=500, ge=64, le=4096, strict=True)
    frequency_khz: float = Field(default=450.0, ge=10.0, le=5000.0, strict=True)
    ping_rate_hz: float = Field(default=10.0, gt=0.0, le=100.0, strict=True)
    tilt_deg: float = Field(default=20.0, ge=-90.0, le=90.0, strict=True)
    vertical_beam_deg: float = Field(default=50.0, gt=0.0, le=180.0, strict=True)
    noise: float = Field(default=0.35, ge=0.0, le=10.0, strict=True)  # speckle: coefficient of variation
    array_length_m: float = Field(default=0.5, gt=0.0, le=10.0, strict=True,
                                  description="transducer length: along-track beam = wavelength / length")
    gain_slope_db: float = Field(default=-3.0, ge=-100.0, le=100.0, strict=True,
                                 description="residual TVG gain across the range (far minus near, dB)")
    oversample: int = Field(default=2, ge=1, le=8, strict=True, description="seabed samples per slant bin")


class Camera(Strict):
    width: int = Field(default=320, ge=16, le=4096, strict=True)
    height: int = Field(default=240, ge=16, le=4096, strict=True)
    hfov_deg: float = Field(default=70.0, gt=1.0, lt=170.0, strict=True)
    rate_hz: float = Field(default=1.0, gt=0.0, le=100.0, strict=True)  # at 3 m altitude, 1 m/s: 3x overlap
    visibility_m: float = Field(default=8.0, gt=0.0, le=1000.0, strict=True)
    mount_forward_m: float = Field(default=0.3, ge=-10.0, le=10.0, strict=True,
                                   description="camera position ahead of the body origin")
    mount_down_m: float = Field(default=0.08, ge=0.0, le=10.0, strict=True,
                                description="camera below the body origin (under the hull)")
    noise_sigma: float = Field(default=1.5, ge=0.0, le=255.0, strict=True, description="sensor noise, 8-bit counts")


class Sensors(Strict):
    sidescan: SideScan = SideScan()
    camera: Camera = Camera()
    imu_rate_hz: Rate = 50.0
    altimeter_sigma: NonNeg = 0.05
    # IMU noise, Kalibr / MIMIR sensor.yaml units (continuous-time densities)
    accel_noise_density: NonNeg = 2.0e-3  # m/s^2/sqrt(Hz)
    accel_random_walk: NonNeg = 3.0e-4  # m/s^3/sqrt(Hz)
    gyro_noise_density: NonNeg = 1.7e-4  # rad/s/sqrt(Hz)
    gyro_random_walk: NonNeg = 2.0e-5  # rad/s^2/sqrt(Hz)
    accel_bias_sigma: NonNeg = 0.02  # m/s^2, turn-on bias
    gyro_bias_sigma: NonNeg = 5.0e-4  # rad/s, turn-on bias


class Perception(Strict):
    """The oracle detector's error model (``--perception oracle``)."""

    miss_rate: float = Field(default=0.1, ge=0.0, le=1.0, strict=True)
    false_alarm_rate: float = Field(default=0.01, ge=0.0, le=1.0, strict=True)  # per observation
    position_noise: float = Field(default=0.5, ge=0.0, le=1000.0, strict=True)  # m, 1-sigma, ground range
    # 1-sigma error of the reported pipe direction (pipe_bearing), degrees
    bearing_noise_deg: float = Field(default=5.0, ge=0.0, le=90.0, strict=True)
    rate_hz: Rate = 1.0


class Mission(Strict):
    tick_rate_hz: float = Field(default=1.0, ge=0.05, le=100.0, strict=True)  # a tick at least every 20 s
    survey_depth: float = Field(default=0.0, ge=0.0, le=L.MAX_DEPTH_M, strict=True)
    survey_altitude: float = Field(default=8.0, gt=0.0, le=1000.0, strict=True)
    survey_hstep: Distance = 70.0
    # A survey that found nothing, with rows farther apart than the side-scan's ground range (so no
    # row sees the strip under its neighbour, the nadir gap), is flown again offset by half a row.
    survey_infill: bool = Field(default=True, strict=True)
    tracking_altitude: float = Field(default=8.0, gt=0.0, le=1000.0, strict=True)
    tracking_speed: Speed = 1.3
    tracking_distance: Distance = 30.0  # within this ground range of the pipe, approach becomes tracking
    standoff: Distance = 18.0  # lateral stand-off: pipe at the best part of the swath
    lost_timeout: Annotated[Duration, Field(gt=0.0)] = 25.0
    search_timeout: Annotated[Duration, Field(gt=0.0)] = 150.0
    local_search_width: Distance = 120.0  # (the former Rows local search: kept so older files load)
    local_search_length: Distance = 120.0
    local_search_hstep: Distance = 30.0
    local_search_reach: Distance = 110.0  # m: the local search finds a continuation this far away (buried stretches)
    local_search_sweep: float = Field(default=105.0, gt=0.0, le=180.0, strict=True)  # degrees either side of the lost direction
    # m flown along the lost line past the last ring (0: none): a pipe buried, or covered too deep
    # for the detector, for longer than the reach re-emerges straight ahead
    local_search_probe: float = Field(default=110.0, ge=0.0, le=L.MAX_EXTENT_M, strict=True)
    inspection_altitude: float = Field(default=4.0, gt=0.0, le=1000.0, strict=True)  # camera ±2.8 m at 70°
    inspection_speed: Speed = 1.0
    inspection_spacing: Distance = 10.0  # min distance between inspection waypoints
    goto_radius: Distance = 5.0
    # GPS pop-ups (IMC PopUp) at the points the mission chooses: at the first end, between the
    # passes ("first_end"), and at the start of the inspection ("before_inspection"); each only
    # when at least popup_min_distance m were travelled submerged since the last fix.
    popup_at: list[Literal["first_end", "before_inspection"]] = Field(default=["before_inspection"], max_length=2)
    popup_min_distance: float = Field(default=400.0, ge=0.0, le=1e6, strict=True)
    popup_duration: Annotated[Duration, Field(gt=0.0)] = 10.0  # s at the surface for the fix
    max_mission_time: Annotated[Duration, Field(gt=0.0)] = 4 * 3600.0
    # Which pipes to inspect: every one in the survey area (after each, the survey resumes where it
    # was left), the first one found (then home: the paper's mission), or the first N.
    pipelines: Literal["first", "all"] | Annotated[int, StrictType(), Field(ge=1, le=L.MAX_ITEMS)] = "all"

    @model_validator(mode="after")
    def _bounded_patterns(self) -> Mission:
        rows = self.local_search_width / self.local_search_hstep
        if rows > L.MAX_ROWS:
            raise ValueError(f"local_search_width / local_search_hstep = {rows:.3g} rows, more than {L.MAX_ROWS}")
        return self


class Fault(Strict):
    """A scheduled fault: ``battery_drop`` (to ``level`` % at ``time``) or ``sonar_dropout`` [time, end]."""

    kind: Literal["battery_drop", "sonar_dropout", "navigation_jump"]
    time: Duration
    end: Duration | None = None
    level: float | None = Field(default=None, ge=0.0, le=100.0, strict=True)
    offset: tuple[Annotated[float, StrictType(), Field(ge=-10_000.0, le=10_000.0)],
                  Annotated[float, StrictType(), Field(ge=-10_000.0, le=10_000.0)]] | None = None

    @model_validator(mode="after")
    def _fields_for_kind(self) -> Fault:
        if self.kind == "battery_drop" and self.level is None:
            raise ValueError("a battery_drop fault needs 'level' (percent, 0-100)")
        if self.kind == "sonar_dropout" and (self.end is None or self.end <= self.time):
            raise ValueError("a sonar_dropout fault needs 'end' (seconds) greater than 'time'")
        if self.kind == "navigation_jump" and self.offset is None:
            raise ValueError("a navigation_jump fault needs 'offset' [north, east] metres")
        return self


class ManeuverSpec(Strict):
    """A fixed maneuver for ``plan: list`` scenarios (no mission tree): IMC field names."""

    type: Literal["goto", "rows", "station_keeping"]
    lat: float | None = Field(default=None, ge=-90.0, le=90.0, strict=True)
    lon: float | None = Field(default=None, ge=-180.0, le=180.0, strict=True)
    north: Coord | None = None
    east: Coord | None = None
    z: float = Field(default=0.0, ge=0.0, le=L.MAX_DEPTH_M, strict=True)
    z_units: Literal["depth", "altitude"] = "depth"
    speed: Speed = 1.5
    bearing: Angle = 0.0  # degrees
    width: Distance = 100.0
    length: Distance = 100.0
    hstep: Distance = 20.0
    alternation: float = Field(default=100.0, ge=0.0, le=200.0, strict=True)
    coff: float = Field(default=10.0, ge=0.0, le=255.0, strict=True)
    flags: int = Field(default=0, ge=0, le=255, strict=True)
    radius: Distance = 10.0
    duration: Duration = 60.0

    @model_validator(mode="after")
    def _position(self) -> ManeuverSpec:
        has_ll = self.lat is not None and self.lon is not None
        has_ne = self.north is not None and self.east is not None
        if has_ll == has_ne:
            raise ValueError("give exactly one position: 'lat'+'lon' (deg) or 'north'+'east' (m)")
        if self.type == "rows" and self.width / self.hstep > L.MAX_ROWS:
            raise ValueError(f"width / hstep = {self.width / self.hstep:.3g} rows, more than {L.MAX_ROWS}")
        return self


class Scenario(Strict):
    name: Name = "scenario"
    origin: Origin
    seabed: Seabed = Seabed()
    pipelines: list[Pipeline] = Field(default_factory=list, max_length=L.MAX_ITEMS)
    survey_area: Area
    restricted_zones: list[RestrictedZone] = Field(default=[], max_length=L.MAX_ITEMS)
    current: Current = Current()
    vehicle: Vehicle = Vehicle()
    sensors: Sensors = Sensors()
    mission: Mission = Mission()
    perception: Perception = Perception()
    faults: list[Fault] = Field(default=[], max_length=L.MAX_ITEMS)
    time_step: float = Field(default=0.1, ge=L.MIN_TIME_STEP, le=1.0, strict=True)
    plan: list[ManeuverSpec] = Field(default_factory=list, max_length=L.MAX_ITEMS,
                                     description="fixed maneuver list (no tree)")

    @model_validator(mode="after")
    def _consistent(self) -> Scenario:
        from pipeinspect.config.consistency import scenario_problems

        problems = scenario_problems(self)
        if problems:
            raise ValueError("\n".join(problems))
        return self
