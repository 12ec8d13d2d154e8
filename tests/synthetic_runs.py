"""Synthetic comparison runs with known metrics, shared by the report tests."""

from __future__ import annotations

import math

from ntgdsl.report import Run

LIMIT = 10.0  # [s]


def ok(mission: str, backend: str, wall: float, cost: float, repeat: int = 1) -> Run:
    """A successful synthetic run."""
    return Run(
        mission,
        f"{mission}.toml",
        backend,
        repeat,
        "converged",
        success=True,
        converged=True,
        verified=True,
        wall_time=wall,
        sqp_time=0.9 * wall,
        build_time=0.3 * wall,
        qp_time=0.5 * wall,
        sqp_iterations=10,
        qp_iterations=100,
        cost=cost,
        sqp_violation=0.0,
        max_violation=0.0,
    )


def bad(
    mission: str, backend: str, status: str, wall: float = math.nan, cost: float = math.nan, repeat: int = 1
) -> Run:
    """A failed synthetic run."""
    return Run(
        mission,
        f"{mission}.toml",
        backend,
        repeat,
        status,
        wall_time=wall,
        cost=cost,
        max_violation=0.5 if math.isfinite(cost) else math.nan,
    )


def synthetic() -> list[Run]:
    """A: solves m1 in 0.1 s (median of 0.09, 0.1, 0.2) and m2 in 1 s; B: m1 in 0.05 s, fails m2; C unknown."""
    runs = [ok("m1", "A", w, 100.0, k) for k, w in enumerate((0.09, 0.1, 0.2), 1)]
    runs += [ok("m1", "B", 0.05, 101.0, k) for k in (1, 2, 3)]
    runs += [bad("m1", "C", "unknown_backend", repeat=k) for k in (1, 2, 3)]
    runs += [ok("m2", "A", 1.0, 200.0, k) for k in (1, 2, 3)]
    runs += [bad("m2", "B", "infeasible", wall=0.5, cost=50.0, repeat=k) for k in (1, 2, 3)]
    runs += [bad("m2", "C", "unknown_backend", repeat=k) for k in (1, 2, 3)]
    return runs
