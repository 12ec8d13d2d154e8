"""Flat robot models, registered by their mission name (``dynamics = "..."``)."""

from __future__ import annotations

from ntgdsl.dynamics.base import FlatModel, LinearRows, SegmentColumns, SpeedBoundedModel
from ntgdsl.dynamics.double_integrator import DoubleIntegrator
from ntgdsl.dynamics.single_integrator import SingleIntegrator
from ntgdsl.dynamics.unicycle import Unicycle

MODELS: dict[str, type[FlatModel]] = {m.name: m for m in (SingleIntegrator, DoubleIntegrator, Unicycle)}
"""Models by mission name."""

__all__ = ["MODELS", "DoubleIntegrator", "FlatModel", "LinearRows", "SegmentColumns", "SingleIntegrator", "SpeedBoundedModel", "Unicycle"]
