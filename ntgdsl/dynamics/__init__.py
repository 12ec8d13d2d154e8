"""Flat robot models, registered by their mission name (``dynamics = "..."``)."""

from __future__ import annotations

from ntgdsl.dynamics.base import FlatModel, LinearRows, SegmentColumns
from ntgdsl.dynamics.single_integrator import SingleIntegrator

MODELS: dict[str, type[FlatModel]] = {m.name: m for m in (SingleIntegrator,)}
"""Models by mission name."""

__all__ = ["MODELS", "FlatModel", "LinearRows", "SegmentColumns", "SingleIntegrator"]
