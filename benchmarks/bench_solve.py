"""Benchmark full solves: median wall time over repeats, SQP iterations, QP share, cost, violation.

Usage: python benchmarks/bench_solve.py [MISSION.toml ...] [--backends piqp,osqp,cvxpy] [--repeats 5]

Imports and file reading are excluded; one warm-up solve per (mission, backend) is not timed.
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.verify import verify


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("missions", nargs="*", type=Path, default=sorted(Path("missions").glob("*.toml")))
    ap.add_argument("--backends", default="piqp,osqp,cvxpy")
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    table = Table(title=f"ntg solve benchmark (median of {args.repeats} after 1 warm-up)")
    for col in (
        "mission",
        "backend",
        "status",
        "median [ms]",
        "min–max [ms]",
        "SQP it",
        "QP share",
        "cost",
        "max violation",
    ):
        table.add_column(col, justify="left" if col in ("mission", "backend", "status") else "right")
    for path in args.missions:
        mission = ntgdsl.load_mission(path)
        for backend in args.backends.split(","):
            ntgdsl.solve(mission, backend)  # warm-up
            times, sols = [], []
            for _ in range(args.repeats):
                t0 = time.perf_counter()
                sol = ntgdsl.solve(mission, backend)
                times.append(time.perf_counter() - t0)
                sols.append(sol)
            sol = sols[-1]
            qp_share = sol.result.qp_time / sol.solve_time if sol.solve_time else 0.0
            table.add_row(
                mission.name,
                backend,
                sol.status.value,
                f"{statistics.median(times) * 1e3:.1f}",
                f"{min(times) * 1e3:.0f}–{max(times) * 1e3:.0f}",
                str(sol.iterations),
                f"{qp_share:.0%}",
                f"{sol.cost:.6f}",
                f"{verify(sol).max_violation:.1e}",
            )
    Console(width=180).print(table)


if __name__ == "__main__":
    main()
