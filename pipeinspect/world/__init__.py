"""The physical world: seabed depth, pipelines (exposed or buried), restricted zones, current.

The names below are imported on first use: importing a sub-module (a command's CLI) does not
load every dependency of the package."""

from __future__ import annotations

from pipeinspect.lazy import lazy_attributes

_WHERE = {
    "Bathymetry": "pipeinspect.world.bathymetry",
    "PipelineModel": "pipeinspect.world.pipeline",
    "PipeQuery": "pipeinspect.world.pipeline",
    "World": "pipeinspect.world.world",
    "RestrictedZones": "pipeinspect.world.zones",
}

__all__ = ["Bathymetry", "PipeQuery", "PipelineModel", "RestrictedZones", "World"]

__getattr__ = lazy_attributes(__name__, _WHERE)
