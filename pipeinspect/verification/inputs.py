"""The environment inputs against what they mean: the leaves that compute them, checked.

The model leaves every environment input free (``batteryLow``, ``zoneWarning`` … may take
any value at any tick), so its verdicts hold whatever the inputs are — *if* each input means
what the properties take it to mean. That is the one assumption model checking and leaf
conformance cannot see: a leaf that computes ``batteryLow`` against the wrong threshold writes
a value the model accepts as any other. This module checks it: the tree owner declares, per
input, its meaning over the raw observation the vehicle reports (:class:`InputMeaning`: "the
fuel level is at or below the low-battery percent"), and a harness drives the real writer
leaves through random observations rich in boundary values (a fuel level exactly at the
threshold, a depth a hair below the surfaced depth, a report gap exactly the timeout). After
each tick every declared input must hold the value its meaning gives for that observation.
"""

from __future__ import annotations

import random
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any, Protocol

from .conformance import TickOverran, deadline, raised_where


@dataclass(frozen=True)
class InputMeaning:
    """What one input stands for: ``holds(observation)`` is its correct value; ``text`` says it in words."""

    key: str
    text: str
    holds: Callable[[Any], bool]


class InputHarness(Protocol):
    """Drives the leaves that write the inputs, one observation at a time."""

    def observe(self, rng: random.Random) -> Any:
        """Set a new raw observation (vehicle report, clock, detections …) and tick the writer
        leaves on it; return the observation as the meanings read it (its ``str`` goes in reports)."""

    def read(self, keys: Sequence[str]) -> dict[str, bool]:
        """The inputs as the leaves wrote them."""


@dataclass
class InputMismatch:
    key: str
    text: str
    observation: str
    written: bool
    meant: bool
    tick: int

    def __str__(self) -> str:
        return (f"input '{self.key}' ({self.text}) was written {int(self.written)} but means {int(self.meant)} "
                f"at tick {self.tick}: {self.observation}")


@dataclass
class InputReport:
    ticks: int
    true_counts: dict[str, int]  # per input, the ticks at which its meaning held (both values must be seen)
    mismatches: list[InputMismatch] = field(default_factory=list)
    raised: str | None = None  # the leaves raised at this tick (``raised_where``'s text): the check ended there

    @property
    def ok(self) -> bool:
        return not self.mismatches and self.raised is None

    def unexercised(self) -> list[str]:
        """Inputs whose meaning was always true or always false over the run: not really checked."""
        return [k for k, n in self.true_counts.items() if n in (0, self.ticks)]


def check_inputs(
    harness: InputHarness, meanings: Sequence[InputMeaning], n: int = 2000, seed: int = 0, max_mismatches: int = 20,
) -> InputReport:
    """``n`` random observations through ``harness``; every meaning compared after each."""
    rng = random.Random(seed)
    keys = [m.key for m in meanings]
    report = InputReport(0, dict.fromkeys(keys, 0))
    try:
        with deadline():
            _observe(harness, meanings, n, rng, report, max_mismatches)
    except TickOverran as err:
        report.raised = f"tick {report.ticks}: {raised_where(err)}"
    return report


def _observe(harness: InputHarness, meanings: Sequence[InputMeaning], n: int, rng: random.Random, report: InputReport,
             max_mismatches: int) -> None:
    keys = [m.key for m in meanings]
    for tick in range(n):
        try:
            obs = harness.observe(rng)
        except Exception as err:  # the leaves under check raised: a finding about them, not a failure of the check
            report.raised = f"tick {tick}: {raised_where(err)}"
            return
        written = harness.read(keys)
        report.ticks += 1
        for m in meanings:
            meant = bool(m.holds(obs))
            report.true_counts[m.key] += meant
            if bool(written[m.key]) != meant and len(report.mismatches) < max_mismatches:
                report.mismatches.append(InputMismatch(m.key, m.text, str(obs), bool(written[m.key]), meant, tick))
