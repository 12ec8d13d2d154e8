"""The log's time base: mission time t = 0 is logged at :data:`EPOCH_NS`; state ticks and message stamps."""

from __future__ import annotations

import math

import numpy as np

EPOCH_NS: int = 1_767_225_600 * 1_000_000_000
"""Log time of mission time t = 0: 2026-01-01T00:00:00Z [ns since the Unix epoch]."""

ITERATION_STEP_NS: int = 1_000
"""Spacing of ``/solver/iterations`` messages: iteration i is logged at EPOCH_NS + i µs [ns]."""


def mission_time_ns(t: float) -> int:
    """Log time of mission time t [s] -> [ns since the Unix epoch]."""
    return EPOCH_NS + int(round(t * 1e9))


def timestamp(ns: int) -> dict[str, int]:
    """A message ``timestamp``: ``{sec, nsec}`` of log time ``ns`` [ns since the Unix epoch]."""
    return {"sec": ns // 1_000_000_000, "nsec": ns % 1_000_000_000}


def tick_times_ns(horizon: float, rate: float) -> np.ndarray:
    """Log times [ns] of the state ticks: k / rate [s] for k = 0 … floor(horizon * rate), plus the horizon."""
    end = mission_time_ns(horizon) - EPOCH_NS
    n = int(math.floor(end * rate / 1e9 + 1e-9))
    ticks = [int(round(k * 1e9 / rate)) for k in range(n + 1)]
    ticks = [t for t in ticks if t <= end]
    if ticks[-1] < end:
        ticks.append(end)
    return EPOCH_NS + np.asarray(ticks, dtype=np.int64)
