"""DUNE/IMC: the vehicle backend over IMC (imcpy) and the simulator served as a DUNE-like IMC node.

The names below are imported on first use: importing a sub-module (a command's CLI) does not
load every dependency of the package."""

from __future__ import annotations

from pipeinspect.lazy import lazy_attributes

_WHERE = {
    "ImcBackend": "pipeinspect.imc.backend",
    "VehicleLinkError": "pipeinspect.imc.backend",
    "DISCOVERY_PORTS": "pipeinspect.imc.node",
    "LinkStats": "pipeinspect.imc.node",
    "ImcSimServer": "pipeinspect.imc.server",
}

__all__ = ["DISCOVERY_PORTS", "ImcBackend", "ImcSimServer", "LinkStats", "VehicleLinkError"]

__getattr__ = lazy_attributes(__name__, _WHERE)
