"""The ``--probabilistic`` options of ``pipeinspect verify``, apart from :mod:`.prediction` so that
building the command line does not load the rates' dependencies (the world model, scipy)."""

from __future__ import annotations

import argparse

from pipeinspect import resources

PCTL = resources.properties_file("mission.pctl")


def configure(p: argparse.ArgumentParser) -> None:
    """The ``--probabilistic`` options of ``pipeinspect verify``."""
    g = p.add_argument_group("probabilistic verification (--probabilistic)")
    g.add_argument("--probabilistic", action="store_true", help="check the PCTL properties on the Markov model")
    g.add_argument("--scenario", metavar="FILE",
                   help="derive the environment rates from this scenario (file or packaged name)")
    g.add_argument("--campaign", metavar="SPEC",
                   help="predict this campaign spec (file or packaged name) from runs drawn from it")
    g.add_argument("--rates", metavar="FILE", help="a rates file for --scenario (see docs/probabilistic.md)")
    g.add_argument("--calibration", metavar="FILE",
                   help="rates measured on a flown campaign (pipeinspect campaign … --calibrate FILE), for --campaign")
    g.add_argument("--pctl", metavar="FILE", help=f"PCTL property file (default {PCTL.name})")
    g.add_argument("--sweep", metavar="FIELD=LOW:HIGH:STEP", help="e.g. mission.search_timeout=60:600:30")
    g.add_argument("--draws", type=int, default=200, help="runs drawn from a campaign spec to derive its rates")
