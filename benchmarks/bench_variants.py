"""How the SQP's iteration count spreads over copies of one mission that differ a little.

Usage: python benchmarks/bench_variants.py [MISSION.toml] [--shifted 10] [--rotated 10] [--backend piqp]

Copies: ``--shifted`` with every target moved by up to 4 m and every start by up to 6 m (seeded),
``--rotated`` with the whole scene rotated about its centre by 0, 90/n, 2 * 90/n, ... degrees (per-axis
input bounds make rotations genuinely different problems). Each copy is solved once and checked by
the independent verifier. One number per copy shows whether a change helps in general or only on the
mission it was tuned on: iteration counts of one mission move by several with small changes.
The copies come from :mod:`ntgdsl.mission.variants`, as those of ``ntg sweep`` (which draws shift and
rotation from one seed per copy and can run them in parallel).
"""

from __future__ import annotations

import argparse
import statistics
import time
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.mission.variants import rotated, shifted
from ntgdsl.verify import verify


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("mission", nargs="?", type=Path, default=Path("missions/lian_murray_2003.toml"))
    ap.add_argument("--shifted", type=int, default=10)
    ap.add_argument("--rotated", type=int, default=10)
    ap.add_argument("--backend", default="piqp")
    args = ap.parse_args()
    base = ntgdsl.load_mission(args.mission)
    copies = [(f"shifted #{k}", shifted(base, k)) for k in range(args.shifted)]
    copies += [(f"rotated {a:g}°", rotated(base, a)) for a in np.arange(args.rotated) * 90.0 / max(args.rotated, 1)]
    table = Table(title=f"{base.name}: {len(copies)} copies, backend {args.backend}")
    for col in ("copy", "status", "SQP it", "time [ms]", "cost", "verified"):
        table.add_column(col, justify="left" if col in ("copy", "status") else "right")
    ntgdsl.solve(base, args.backend)  # warm-up
    its, times, failed = [], [], 0
    for name, m in copies:
        t0 = time.perf_counter()
        sol = ntgdsl.solve(m, args.backend)
        el = time.perf_counter() - t0
        ok = sol.converged and verify(sol).ok
        failed += not ok
        its.append(sol.iterations)
        times.append(el)
        table.add_row(
            name, sol.status.value, str(sol.iterations), f"{el * 1e3:.0f}", f"{sol.cost:.3f}", "yes" if ok else "NO"
        )
    console = Console(width=120)
    console.print(table)
    console.print(
        f"SQP iterations: total {sum(its)}, median {statistics.median(its):g}, max {max(its)}; "
        f"time: median {statistics.median(times) * 1e3:.0f} ms, max {max(times) * 1e3:.0f} ms; "
        f"not converged or not verified: {failed}"
    )


if __name__ == "__main__":
    main()
