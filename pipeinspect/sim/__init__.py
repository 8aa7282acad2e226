"""The stepped simulator (a :class:`~pipeinspect.backend.VehicleBackend`) and the scripted backend.

``Simulator`` is imported on first use: the scripted backend (the model checker's replay) does
not need the world model and its scipy dependencies."""

from __future__ import annotations

import importlib
from typing import Any

__all__ = ["Simulator"]


def __getattr__(name: str) -> Any:
    if name != "Simulator":
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return importlib.import_module("pipeinspect.sim.simulator").Simulator
