"""A vehicle backend whose reports are set by hand.

Used where no vehicle exists: replaying a model checker's counterexample on the real mission
tree, and unit tests of the tree's phase logic. Detections likewise come from a queue.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from pipeinspect.backend import FaultSchedule, ManeuverState, VehicleBackend
from pipeinspect.geo import LocalFrame
from pipeinspect.guidance.maneuvers import Maneuver, ManeuverStatus, Reference
from pipeinspect.vehicle.state import VehicleState


class ScriptedBackend(VehicleBackend):
    """A VehicleBackend whose state, maneuver status and fuel the test sets by hand."""

    link_lost = False  # set by hand too (an attribute, where the IMC backend computes it)

    def __init__(self, frame: LocalFrame) -> None:
        self.frame = frame
        self.t = 0.0
        self.state: VehicleState | None = VehicleState(depth=5.0, altitude=25.0)
        self.fuel: float | None = 90.0
        self.status = ManeuverStatus.IDLE
        self.kind = "none"
        self.executed: list[Maneuver] = []
        self.references: list[Reference] = []
        self.faults = FaultSchedule()

    @property
    def time(self) -> float:
        return self.t

    def execute(self, maneuver: Maneuver) -> None:
        self.executed.append(maneuver)
        self.kind = maneuver.kind
        self.status = ManeuverStatus.RUNNING

    def send_reference(self, ref: Reference) -> None:
        self.references.append(ref)

    def stop(self) -> None:
        self.status = ManeuverStatus.IDLE

    def advance(self, duration: float) -> None:
        self.t += duration
        if self.state is not None:
            self.state.t = self.t

    def estimated_state(self) -> VehicleState | None:
        return self.state

    def sensor_pose(self) -> VehicleState | None:
        return self.state

    def maneuver_state(self) -> ManeuverState:
        return ManeuverState(self.status, self.kind)

    def fuel_level(self) -> float | None:
        return self.fuel

    # helpers
    def move_to(self, north: float, east: float, psi: float | None = None) -> None:
        assert self.state is not None
        self.state.north, self.state.east = north, east
        if psi is not None:
            self.state.psi = psi

    def last_kind(self) -> str:
        return self.executed[-1].kind if self.executed else "none"


@dataclass
class ScriptedDetection:
    t: float
    north: float
    east: float
    lat: float = 0.0
    lon: float = 0.0
    score: float = 0.9
    ground_range: float = 20.0  # m across the seabed from the track (the side-scan's, for the inspection's gate)


@dataclass
class ScriptedDetections:
    queue: list[ScriptedDetection] = field(default_factory=list)

    def push(self, t: float, north: float, east: float) -> None:
        self.queue.append(ScriptedDetection(t, north, east))

    def poll(self) -> list[ScriptedDetection]:
        out, self.queue = self.queue, []
        return out
