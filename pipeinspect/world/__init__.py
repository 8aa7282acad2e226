"""The physical world: seabed depth, pipelines (exposed or buried), restricted zones, current.

The names below are imported on first use: importing a sub-module (a command's CLI) does not
load every dependency of the package."""

from __future__ import annotations

import importlib
from typing import Any

_WHERE = {
    "Bathymetry": "pipeinspect.world.bathymetry",
    "PipelineModel": "pipeinspect.world.pipeline",
    "PipeQuery": "pipeinspect.world.pipeline",
    "World": "pipeinspect.world.world",
    "RestrictedZones": "pipeinspect.world.zones",
}

__all__ = ["Bathymetry", "PipeQuery", "PipelineModel", "RestrictedZones", "World"]


def __getattr__(name: str) -> Any:
    if name not in _WHERE:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    return getattr(importlib.import_module(_WHERE[name]), name)
