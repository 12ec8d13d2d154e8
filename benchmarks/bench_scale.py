"""How the solver scales with the team: antipodal swaps and random crossings of N robots.

Usage: python benchmarks/bench_scale.py [--swap 4,8,16,32,64] [--crossings 8,16,32] [--seed 1]
                                        [--backend piqp] [--repeats 1]

Scenarios from :mod:`ntgdsl.mission.scenarios`: ``swap(N)`` (N robots on a circle, each to the opposite
point: everyone crosses the centre) and ``crossings(N, seed)`` (robots enter a square from two edges,
two visits each, ``before`` relations between random pairs). For each N it prints the NLP size, the
robot pairs (all, and those the separation's broad phase keeps at the final plan), the rows of the
largest QP, SQP iterations and rejected steps, the wall time (median over ``--repeats``, imports and
mission generation excluded), the share spent inside the QP solver, the cost and the independent
checker's largest violation. Figures only: no targets are asserted here.
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.mission import scenarios
from ntgdsl.transcription.terms import SeparationTerm
from ntgdsl.verify import verify

_BIG = 10_000_000


def row(name: str, mission: ntgdsl.Mission, backend: str, repeats: int) -> list[str]:
    """One table row: solve ``repeats`` times, report the last solve and the median wall time."""
    times, sol = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = ntgdsl.solve(mission, backend)
        times.append(time.perf_counter() - t0)
    tr, h = sol.transcription, sol.result.history
    n = len(mission.robots)
    sep = next((t for t in tr.terms if isinstance(t, SeparationTerm)), None)
    near = len(np.unique(sep.values(sol.v)[0] // _BIG)) if sep is not None else 0
    share = sol.result.qp_time / sol.solve_time if sol.solve_time else 0.0
    return [
        name,
        str(tr.layout.n),
        str(n * (n - 1) // 2),
        str(near),
        str(max((i.rows for i in h), default=0)),
        sol.status.value,
        str(sol.iterations),
        str(sum(not (i.accepted or i.stopped) for i in h)),
        f"{statistics.median(times):.2f}",
        f"{share:.0%}",
        f"{sol.cost:.1f}",
        f"{verify(sol).max_violation:.1e}",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--swap", default="4,8,16,32,64")
    ap.add_argument("--crossings", default="8,16,32")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--backend", default="piqp")
    ap.add_argument("--repeats", type=int, default=1)
    args = ap.parse_args()
    table = Table(title=f"ntg scaling with the team ({args.backend}, median of {args.repeats})")
    for col in (
        "scenario",
        "variables",
        "pairs",
        "pairs near",
        "largest QP rows",
        "status",
        "SQP it",
        "rejected",
        "wall [s]",
        "QP share",
        "cost",
        "max violation",
    ):
        table.add_column(col, justify="left" if col in ("scenario", "status") else "right")
    console = Console(width=200)
    cases = [(f"swap {n}", scenarios.swap(int(n))) for n in args.swap.split(",") if n]
    cases += [
        (f"crossings {n} (seed {args.seed})", scenarios.crossings(int(n), args.seed))
        for n in args.crossings.split(",")
        if n
    ]
    for name, mission in cases:
        table.add_row(*row(name, mission, args.backend, args.repeats))
        console.log(f"{name} done")
    console.print(table)


if __name__ == "__main__":
    main()
