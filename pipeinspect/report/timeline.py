"""A run's timeline: stretches of simulated time during which one value held (a phase, a
maneuver, a branch), and the phase label the timeline and the metrics use.

The tree's ``phase`` is the formal model's (search, track, inspect, end); the timeline splits
off what a phase contains but is not its work: a GPS pop-up (a PopUp maneuver, in whichever
phase it flies) is its own segment, and once the fail-safe fired the rest is ``fail-safe``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

POPUP = "popup"
FAILSAFE = "fail-safe"


@dataclass
class Segment:
    """A stretch of simulated time during which ``value`` held."""

    t0: float
    t1: float
    value: str


def phase_label(phase: str, maneuver_kind: str, failsafe_fired: bool) -> str:
    """What the timeline calls this tick: ``fail-safe``, ``popup`` or the tree's phase."""
    if failsafe_fired:
        return FAILSAFE
    if maneuver_kind == POPUP:
        return POPUP
    return phase


def extend(segs: list[Segment], t: float, value: str) -> None:
    """``value`` holds at ``t``: lengthen the last segment, or close it and start a new one."""
    if segs and segs[-1].value == value:
        segs[-1].t1 = t
    else:
        if segs:
            segs[-1].t1 = t
        segs.append(Segment(t, t, value))


def durations(segs: Sequence[Segment]) -> dict[str, float]:
    """Total seconds per value, in order of first appearance."""
    out: dict[str, float] = {}
    for s in segs:
        out[s.value] = out.get(s.value, 0.0) + (s.t1 - s.t0)
    return {k: round(v, 2) for k, v in out.items()}
