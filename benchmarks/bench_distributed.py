"""Distributed planning (one NTG module per robot) against the centralized solve, mission by mission.

Usage: python benchmarks/bench_distributed.py [--missions missions/*.toml] [--swap 4,8,16,32] [--crossings 8,16,32]
                                              [--seed 1] [--workers 2] [--skip-over S]

For every shipped mission and the scale benchmark's scenarios (``ntgdsl.mission.scenarios``: swap, random crossings with
a seed) it solves both modes and prints: robots, modules, the centralized cost, SQP iterations and wall time,
the distributed status, cost gap to the centralized plan, rounds, module SQP iterations, wall time (modules on
``--workers`` processes), and the independent checker's verdict on the joint plan. ``--skip-over S`` leaves
out the distributed solve of a scenario whose previous (smaller) one took more than S seconds. Figures only:
no targets are asserted here.
"""

from __future__ import annotations

import argparse
import glob
import os
import time

from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.batch.executors import make_executor
from ntgdsl.distributed.planner import solve_distributed
from ntgdsl.distributed.runners import ExecutorRunner, serial
from ntgdsl.mission import scenarios
from ntgdsl.verify import verify


def row(name: str, mission: ntgdsl.Mission, workers: int, skip: bool) -> list[str]:
    t0 = time.perf_counter()
    c = ntgdsl.solve(mission)
    tc = time.perf_counter() - t0
    head = [name, str(len(mission.robots)), f"{c.cost:.1f}", str(c.iterations), f"{tc:.2f}"]
    if skip:
        return head + ["skipped"] + [""] * 6
    t0 = time.perf_counter()
    if workers > 1:
        with make_executor(workers) as executor:
            d = solve_distributed(mission, runner=ExecutorRunner(executor))
    else:
        d = solve_distributed(mission, runner=serial)
    td = time.perf_counter() - t0
    report = verify(d)
    return head + [
        d.status.value,
        str(len(d.modules)),
        f"{100 * (d.cost / c.cost - 1):+.2f} %",
        str(len(d.rounds) - 1),
        str(d.iterations),
        f"{td:.2f}",
        "yes" if report.ok else f"no ({report.max_violation:.2g})",
    ]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--missions", default="missions/*.toml")
    ap.add_argument("--swap", default="4,8,16,32")
    ap.add_argument("--crossings", default="8,16,32")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--skip-over", type=float, default=float("inf"))
    args = ap.parse_args()
    console = Console(width=160)
    load = os.getloadavg()
    console.print(f"modules on {args.workers} process(es); load average {load[0]:.2f} on {os.cpu_count()} cores")
    table = Table(title="centralized vs distributed (one NTG module per robot)")
    for col in (
        "mission",
        "robots",
        "central cost",
        "SQP it",
        "central [s]",
        "distributed",
        "modules",
        "cost gap",
        "rounds",
        "module SQP it",
        "distributed [s]",
        "verified",
    ):
        table.add_column(col, justify="left" if col in ("mission", "distributed", "verified") else "right")
    cases: list[tuple[str, ntgdsl.Mission]] = [
        (os.path.basename(p)[:-5], ntgdsl.load_mission(p)) for p in sorted(glob.glob(args.missions))
    ]
    cases += [(f"swap {n}", scenarios.swap(n)) for n in map(int, filter(None, args.swap.split(",")))]
    cases += [
        (f"crossings {n} (seed {args.seed})", scenarios.crossings(n, args.seed))
        for n in map(int, filter(None, args.crossings.split(",")))
    ]
    last: dict[str, float] = {}
    for name, mission in cases:
        family = name.split(" ")[0]
        cells = row(name, mission, args.workers, last.get(family, 0.0) > args.skip_over)
        if cells[5] != "skipped":
            last[family] = float(cells[10])
        table.add_row(*cells)
        console.print(" | ".join(cells))
    console.print(table)


if __name__ == "__main__":
    main()
