"""What the mission's behaviours share: the vehicle backend, the detection source, the parameters."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from pipeinspect.backend import VehicleBackend
from pipeinspect.config.scenario import Scenario
from pipeinspect.geo import LocalFrame
from pipeinspect.guidance.maneuvers import Maneuver, Reference
from pipeinspect.mission.tracker import Detection
from pipeinspect.world.zones import RestrictedZones


class DetectionSource(Protocol):
    def poll(self) -> Sequence[Detection]:
        """Detections that arrived since the last call."""
        ...


class NoDetections:
    def poll(self) -> Sequence[Detection]:
        return ()


@dataclass
class InspectionPass:
    """One inspection pass (a FollowPath over a pipe's stored route), as the run accounts it:
    commanded at ``commanded_at``, the lead-in done when the vehicle reached the route's first
    point (``started_at``), ended at ``ended_at``; ``route`` flown at ``speed`` m/s commanded.
    A pass started again from its first point (``restarts``) begins when it reaches it again."""

    commanded_at: float
    route: tuple[tuple[float, float], ...]  # the route's points (local north, east m), lead-in excluded
    speed: float
    started_at: float | None = None
    ended_at: float | None = None
    restarts: int = 0
    weaves: int = 0  # camera sweeps across the route where the pipe was lost from view
    extends: int = 0  # times the pass followed the pipe on past the route's end (the camera still saw it)
    turnabouts: int = 0  # sharp bends flown past and come back to along the next leg

    @property
    def route_m(self) -> float:
        return sum(math.dist(a, b) for a, b in zip(self.route, self.route[1:], strict=False))


@dataclass
class MissionContext:
    """Everything a behaviour may use besides the blackboard.

    ``overrides`` replaces the computed boolean inputs (keys.INPUT_KEYS) — the model checker's
    counterexamples are replayed on the real tree this way.
    """

    backend: VehicleBackend
    scenario: Scenario
    detections: DetectionSource = field(default_factory=NoDetections)
    namespace: str = "/mission"
    overrides: dict[str, bool] | None = None
    commands: list[tuple[float, str, Maneuver]] = field(default_factory=list)
    camera_on: bool = False
    camera_sightings: list[Any] = field(default_factory=list)  # CameraSighting, appended by the run loop
    inspection_passes: list[InspectionPass] = field(default_factory=list)  # appended by the inspection leaf
    stale_after: float = 10.0  # s without a vehicle report → link lost

    def __post_init__(self) -> None:
        self.frame: LocalFrame = self.backend.frame
        self.zones = RestrictedZones(self.scenario.restricted_zones)
        self.params = self.scenario.mission

    def command(self, maneuver: Maneuver) -> None:
        self.commands.append((self.backend.time, type(maneuver).__name__, maneuver))
        self.backend.execute(maneuver)

    def reference(self, ref: Reference) -> None:
        self.backend.send_reference(ref)

    def latlon_rad(self, north: float, east: float) -> tuple[float, float]:
        lat, lon = self.frame.latlon(north, east)
        return math.radians(lat), math.radians(lon)
