"""Benchmark keep-out polygons against discs: one mission with N zones as discs, and the same with each zone an
octagon (or any vertex count) round the same centre, both timed in one run with the paper mission as the yardstick.

Usage: python benchmarks/bench_polygons.py [--zones 5] [--vertices 8] [--repeats 5] [--robots 3]

The mission: ``--robots`` robots cross a field of ``--zones`` zones placed on a ring round the middle, each robot
from the field's left edge to a target on its right edge, so most straight lines meet a zone. A polygon is the
regular ``--vertices``-gon circumscribed about the disc (it holds the disc, so its rows are at least as tight).
Prints per variant: median wall time [ms] over ``--repeats`` solves after one warm-up, SQP iterations, the
rows of its largest QP, cost, whether the plan verifies, and the time as a multiple of the disc variant's and of the
paper mission's.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.mission import Mission, loads_mission

PAPER = Path(__file__).resolve().parents[1] / "missions" / "lian_murray_2003.toml"


def field(zones: int, robots: int, vertices: int | None) -> Mission:
    """The crossing mission with discs (``vertices`` None) or circumscribed regular polygons."""
    lines = ['[mission]\nname = "zone_field"\nseparation = 3.0\n']
    for k in range(zones):
        a = 2 * math.pi * k / zones
        cx, cy, r = 100.0 + 40.0 * math.cos(a), 100.0 + 40.0 * math.sin(a), 12.0
        if vertices is None:
            lines.append(f'[[zones]]\nname = "z{k}"\ncenter = [{cx:.3f}, {cy:.3f}]\nradius = {r}\n')
        else:
            R = r / math.cos(math.pi / vertices)  # circumscribed: the polygon holds the disc
            ring = [
                [
                    round(cx + R * math.cos(a + 2 * math.pi * i / vertices), 3),
                    round(cy + R * math.sin(a + 2 * math.pi * i / vertices), 3),
                ]
                for i in range(vertices)
            ]
            lines.append(f'[[zones]]\nname = "z{k}"\npolygon = {ring}\n')
    for i in range(robots):
        y = 40.0 + 120.0 * i / max(robots - 1, 1)
        lines.append(f'[[targets]]\nname = "t{i}"\nposition = [200.0, {220.0 - y:.1f}]\nradius = 4.0\n')
        lines.append(
            f'[[robots]]\nname = "r{i}"\nstart = [0.0, {y:.1f}]\nmax_input = [10.0, 10.0]\nsafety_radius = 2.0\n'
            f'activities = [{{ name = "look", target = "t{i}", min_duration = 1.0 }}]\n'
        )
    return loads_mission("\n".join(lines), source="<zone_field>")


def timed(mission: Mission, repeats: int) -> tuple[float, ntgdsl.Solution]:
    """(median wall time [s], the last solution) over ``repeats`` solves after one warm-up."""
    ntgdsl.solve(mission)
    times, sol = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        sol = ntgdsl.solve(mission)
        times.append(time.perf_counter() - t0)
    assert sol is not None
    return statistics.median(times), sol


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--zones", type=int, default=5)
    ap.add_argument("--vertices", type=int, default=8)
    ap.add_argument("--robots", type=int, default=3)
    ap.add_argument("--repeats", type=int, default=5)
    args = ap.parse_args()
    paper, _ = timed(ntgdsl.load_mission(PAPER), args.repeats)
    table = Table(title=f"{args.zones} zones, {args.robots} robots: discs against {args.vertices}-gons")
    for col in ("zones", "status", "median [ms]", "SQP it", "QP rows", "cost", "verified", "x discs", "x paper"):
        table.add_column(col, justify="left" if col in ("zones", "status") else "right")
    base = None
    for label, vertices in (("discs", None), (f"{args.vertices}-gons", args.vertices)):
        t, sol = timed(field(args.zones, args.robots, vertices), args.repeats)
        base = base or t
        rows = max((i.rows for i in sol.result.history), default=0)
        table.add_row(
            label,
            sol.status.value,
            f"{1e3 * t:.1f}",
            str(sol.iterations),
            str(rows),
            f"{sol.cost:.6g}",
            str(sol.converged and ntgdsl.verify(sol).ok),
            f"{t / base:.2f}",
            f"{t / paper:.1f}",
        )
    Console(width=140).print(table)
    Console().print(f"paper mission: {1e3 * paper:.1f} ms (median of {args.repeats}, the yardstick)")


if __name__ == "__main__":
    main()
