"""Benchmark re-solves (ntgdsl.replanning.replan): the paper mission replanned every period, warm, against cold solves.

Usage: python benchmarks/bench_replan.py [MISSION.toml] [--period 1.0] [--repeats 5] [--zone X,Y,R] [--at 5.0]
                                          [--stages T]

Two runs of the closed loop without noise (each re-solve starts from the plan the previous one left):

* no change: a re-solve every ``period`` s; the targets are 1 SQP iteration each;
* pop-up zone: the same, with a keep-out zone appearing at ``--at`` (the issue's (90, 160) m, radius 10 m on
  the paper mission); each warm re-solve is timed against a cold one of the same remaining problem (its
  initial guess instead of the old plan). Targets: warm median <= 10 ms and <= 0.3 x cold, max <= 50 ms.

``--stages T`` instead profiles 50 re-solves at T [s] with nothing changed (cProfile: every time inflated by its
overhead, the shares are what to read) and prints where a re-solve's time goes, stage by stage.

Each time is the median of ``--repeats`` runs of that re-solve after one warm-up run (imports, file reading and
the first solve excluded); the wall time of a re-solve covers the remaining mission, its temporal network,
transcription, the SQP and stitching. The machine's load average is printed: other processes slow it.
"""

from __future__ import annotations

import argparse
import cProfile
import os
import pstats
import statistics
import time
from pathlib import Path

from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.mission import Zone


def timed(plan, at: float, mission, warm: bool, repeats: int):
    """(median wall time [s], the re-solve) of ``replan(plan, at, mission, warm=warm)``."""
    ntgdsl.replan(plan, at, mission, warm=warm)  # warm-up
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = ntgdsl.replan(plan, at, mission, warm=warm)
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


def run(mission, period: float, repeats: int, zone: Zone | None, at_zone: float, cold: bool) -> list[dict]:
    """One closed loop: a re-solve every period (the zone from ``at_zone`` on); one row per re-solve."""
    plan = ntgdsl.solve(mission)
    rows = []
    k = 1
    while k * period < plan.horizon:
        at = k * period
        world = (
            mission.model_copy(update={"zones": [*mission.zones, zone]})
            if zone is not None and at >= at_zone
            else mission
        )
        warm_t, new = timed(plan, at, world, True, repeats)
        row = {
            "t": at,
            "event": zone is not None and abs(at - at_zone) < 1e-9,
            "warm_ms": 1e3 * warm_t,
            "iterations": new.iterations,
            "status": new.status.value,
        }
        if cold:
            cold_t, c = timed(plan, at, world, False, repeats)
            row.update(cold_ms=1e3 * cold_t, cold_iterations=c.iterations, ratio=warm_t / cold_t)
        rows.append(row)
        plan = new
        k += 1
    return rows


STAGES = (  # (label, module file, function): the pipeline of one re-solve, outer stages first
    ("re-solve", "replan.py", "replan"),
    ("remaining mission", "remaining.py", "remaining_mission"),
    ("transcription", "transcription.py", "transcribe"),
    ("  its nonlinear terms", "__init__.py", "build_terms"),
    ("SQP set-up", "trust_region.py", "__init__"),
    ("SQP", "trust_region.py", "solve"),
    ("  merit evaluations", "trust_region.py", "merit"),
    ("  screened rows, linearized", "qp_model.py", "rows"),
    ("  QP assembly", "qp_model.py", "assemble"),
    ("  QP solves (scaling and backend)", "trust_region.py", "solve_qp"),
    ("  final check", "trust_region.py", "_finish"),
    ("history and re-solve stitched", "replan.py", "stitch"),
)


def stages(plan, at: float, mission, console: Console, n: int = 50) -> None:
    """Print where ``n`` re-solves of ``plan`` at ``at`` (nothing changed) spend their time, stage by stage."""
    ntgdsl.replan(plan, at, mission)  # warm-up
    prof = cProfile.Profile()
    prof.enable()
    for _ in range(n):
        out = ntgdsl.replan(plan, at, mission)
    prof.disable()
    stats = pstats.Stats(
        prof
    ).stats  # (file, line, function) -> (calls, primitive calls, own time, cumulative, callers)
    table = Table(
        title=f"one re-solve at t = {at:g} s, nothing changed ({out.iterations} SQP iteration(s)), "
        f"mean of {n} under cProfile"
    )
    for col in ("stage", "calls", "ms", "share"):
        table.add_column(col, justify="left" if col == "stage" else "right")
    total = None
    for label, file, func in STAGES:
        hits = [v for (f, _, name), v in stats.items() if name == func and f.endswith(os.sep + file) and "ntgdsl" in f]
        calls, cum = sum(h[1] for h in hits), sum(h[3] for h in hits)
        total = total or cum
        table.add_row(label, f"{calls / n:g}", f"{1e3 * cum / n:.2f}", f"{cum / total:.0%}" if total else "")
    console.print(table)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("mission", nargs="?", type=Path, default=Path("missions/lian_murray_2003.toml"))
    ap.add_argument("--period", type=float, default=1.0)
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--zone", default="90,160,10", help="pop-up zone x,y,radius [m]")
    ap.add_argument("--at", type=float, default=5.0, help="when the zone pops up [s]")
    ap.add_argument(
        "--stages",
        type=float,
        default=None,
        metavar="T",
        help="instead: where a re-solve at T [s] with nothing changed spends its time",
    )
    args = ap.parse_args()
    mission = ntgdsl.load_mission(args.mission)
    x, y, r = (float(v) for v in args.zone.split(","))
    zone = Zone(name="popup", center=(x, y), radius=r)
    console = Console(width=150)
    load = os.getloadavg()
    console.print(
        f"{mission.name}: re-solve every {args.period:g} s, median of {args.repeats} runs each; "
        f"load average {load[0]:.2f} {load[1]:.2f} {load[2]:.2f} on {os.cpu_count()} cores"
    )

    if args.stages is not None:
        stages(ntgdsl.solve(mission), args.stages, mission, console)
        return
    same = run(mission, args.period, args.repeats, None, args.at, cold=False)
    its = [r["iterations"] for r in same]
    warm = [r["warm_ms"] for r in same]
    console.print(
        f"no change: {len(same)} re-solves, SQP iterations {sorted(set(its))} "
        f"({sum(i == 1 for i in its)} of {len(its)} with 1), warm median {statistics.median(warm):.1f} ms, "
        f"max {max(warm):.1f} ms"
    )

    pop = run(mission, args.period, args.repeats, zone, args.at, cold=True)
    table = Table(title=f"pop-up zone at t = {args.at:g} s, center ({x:g}, {y:g}) m, radius {r:g} m")
    for col in ("t [s]", "SQP it (warm)", "warm [ms]", "SQP it (cold)", "cold [ms]", "warm / cold", "status"):
        table.add_column(col, justify="right")
    for row in pop:
        table.add_row(
            f"{row['t']:g}" + (" (zone)" if row["event"] else ""),
            str(row["iterations"]),
            f"{row['warm_ms']:.1f}",
            str(row["cold_iterations"]),
            f"{row['cold_ms']:.1f}",
            f"{row['ratio']:.2f}",
            row["status"],
        )
    console.print(table)
    w = [r["warm_ms"] for r in pop]
    ratio = [r["ratio"] for r in pop]
    event = next(r for r in pop if r["event"])
    console.print(
        f"pop-up zone: warm median {statistics.median(w):.1f} ms (target <= 10), max {max(w):.1f} ms "
        f"(target <= 50; the re-solve at the event: {event['warm_ms']:.1f} ms, {event['iterations']} SQP "
        f"iterations, cold {event['cold_ms']:.1f} ms), warm / cold median {statistics.median(ratio):.2f} "
        f"(target <= 0.3), at the event {event['ratio']:.2f}"
    )


if __name__ == "__main__":
    main()
