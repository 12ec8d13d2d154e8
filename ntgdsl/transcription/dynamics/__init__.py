"""Flat robot models, registered by their mission name (``dynamics = "..."``)."""

from __future__ import annotations

from typing import Any

from ntgdsl.transcription.dynamics.base import (
    Bound,
    FlatModel,
    LinearRows,
    NonlinearBound,
    SegmentColumns,
    SpeedBoundedModel,
)
from ntgdsl.transcription.dynamics.double_integrator import DoubleIntegrator
from ntgdsl.transcription.dynamics.single_integrator import SingleIntegrator
from ntgdsl.transcription.dynamics.unicycle import Unicycle

MODELS: dict[str, type[FlatModel[Any]]] = {m.name: m for m in (SingleIntegrator, DoubleIntegrator, Unicycle)}
"""Models by mission name."""

__all__ = [
    "MODELS",
    "Bound",
    "NonlinearBound",
    "DoubleIntegrator",
    "FlatModel",
    "LinearRows",
    "SegmentColumns",
    "SingleIntegrator",
    "SpeedBoundedModel",
    "Unicycle",
]
