"""The scale benchmark: how the solver does as the team grows, on instances no parameter was tuned on.

Usage: python benchmarks/bench_scale.py [--swap 8,16,32,64] [--crossings 16,32] [--seeds 1-10] [--grid 16]
                                        [--formation 16,64] [--pond 3] [--backend piqp]
                                        [--plot docs/figures/scale.png] [--json out.json]

Instances from :mod:`ntgdsl.mission.scenarios`: ``swap(N)`` (N robots on a circle, each to the opposite point:
everyone crosses the centre), ``crossings(N, seed)`` (robots enter a square from two edges and visit two
random targets each; every seed a different instance), ``grid_swap(N)`` (a grid, each robot to its mirror
point), ``formation_change(N)`` (a line abreast into a circle) and ``pond_patrol(N, seed, 5)`` (unicycles
visiting five waypoints each round a pond, in order and within time windows; every seed a different instance).
Each instance is solved once in a fresh worker process (so its peak resident memory is its own: the figure
includes the interpreter and the imported libraries, about 100 MB) and checked by the independent verifier. The
paper mission is timed in the same run (median of five solves before the instances and five after) and every time is
also given as a multiple of it: this machine is shared and noisy, and the ratio is what compares between runs.

Per instance: robots, SQP iterations, rejected steps, largest QP (rows), wall time [s] and its ratio to the
paper mission, the QP backend's share of it, cost, verified, peak memory [MB]. Per group (swap, or crossings of
one N): median and worst iterations and time ratio. ``--plot`` saves wall time against N on log-log axes.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing as mp
import resource
import statistics
import time
from dataclasses import asdict, dataclass
from pathlib import Path

from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.mission import scenarios
from ntgdsl.verify import verify

PAPER = Path(__file__).resolve().parents[1] / "missions" / "lian_murray_2003.toml"


@dataclass
class Outcome:
    """One instance's figures."""

    group: str
    name: str
    robots: int
    status: str
    iterations: int
    rejected: int
    rows: int
    wall: float
    qp_share: float
    cost: float
    verified: bool
    peak_mb: float


def _solve(spec: tuple[str, str, int, int, str]) -> Outcome:
    """In a fresh process: build the instance, solve it, verify it; its figures."""
    group, name, n, seed, backend = spec
    kind = group.split()[0]
    mission = (
        scenarios.swap(n)
        if kind == "swap"
        else scenarios.grid_swap(n)
        if kind == "grid"
        else scenarios.formation_change(n)
        if kind == "formation"
        else scenarios.pond_patrol(n, seed, 5)
        if kind == "pond"
        else scenarios.crossings(n, seed)
    )
    t0 = time.perf_counter()
    sol = ntgdsl.solve(mission, backend)
    wall = time.perf_counter() - t0
    h = sol.result.history
    return Outcome(
        group,
        name,
        n,
        sol.status.value,
        sol.iterations,
        sum(not (i.accepted or i.stopped) for i in h),
        max((i.rows for i in h), default=0),
        wall,
        sol.result.qp_time / wall if wall else 0.0,
        sol.cost,
        sol.converged and verify(sol).ok,
        resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
    )


def paper_time(backend: str, runs: int = 5) -> float:
    """Median wall time [s] of the paper mission's solve (after one warm-up)."""
    mission = ntgdsl.load_mission(PAPER)
    ntgdsl.solve(mission, backend)
    times = []
    for _ in range(runs):
        t0 = time.perf_counter()
        ntgdsl.solve(mission, backend)
        times.append(time.perf_counter() - t0)
    return statistics.median(times)


def int_list(text: str) -> list[int]:
    """``"8,16"`` or ``"1-10"`` (or a mix) as integers."""
    out: list[int] = []
    for part in filter(None, text.split(",")):
        lo, _, hi = part.partition("-")
        out += list(range(int(lo), int(hi or lo) + 1))
    return out


def specs(args: argparse.Namespace) -> list[tuple[str, str, int, int, str]]:
    """Every instance to run, as (group, name, robots, seed, backend)."""
    out = [(f"swap {n}", f"swap {n}", n, 0, args.backend) for n in int_list(args.swap)]
    out += [(f"grid {n}", f"grid swap {n}", n, 0, args.backend) for n in int_list(args.grid)]
    out += [(f"formation {n}", f"formation change {n}", n, 0, args.backend) for n in int_list(args.formation)]
    for n in int_list(args.crossings):
        out += [(f"crossings {n}", f"crossings {n} s{s}", n, s, args.backend) for s in int_list(args.seeds)]
    for n in int_list(args.pond):
        out += [(f"pond {n}", f"pond patrol {n} s{s}", n, s, args.backend) for s in int_list(args.seeds)]
    return out


def table(outcomes: list[Outcome], paper: float) -> Table:
    """One row per instance."""
    t = Table(title=f"instances (paper mission {paper * 1e3:.0f} ms in the same run)")
    cols = ("instance", "N", "status", "SQP it", "rejected", "rows", "wall \\[s]", "x paper", "QP", "cost", "ok", "MB")
    for col in cols:
        t.add_column(col, justify="left" if col in ("instance", "status") else "right")
    for o in outcomes:
        t.add_row(
            o.name,
            str(o.robots),
            o.status,
            str(o.iterations),
            str(o.rejected),
            str(o.rows),
            f"{o.wall:.2f}",
            f"{o.wall / paper:.0f}",
            f"{o.qp_share:.0%}",
            f"{o.cost:.1f}",
            "yes" if o.verified else "NO",
            f"{o.peak_mb:.0f}",
        )
    return t


def summary(outcomes: list[Outcome], paper: float) -> Table:
    """Median and worst per group."""
    t = Table(title="per group: median / worst")
    for col in ("group", "instances", "verified", "SQP it", "x paper", "wall \\[s]", "peak MB"):
        t.add_column(col, justify="left" if col == "group" else "right")
    groups: dict[str, list[Outcome]] = {}
    for o in outcomes:
        groups.setdefault(o.group, []).append(o)
    for g, os_ in groups.items():
        its, ratio, wall = [o.iterations for o in os_], [o.wall / paper for o in os_], [o.wall for o in os_]
        t.add_row(
            g,
            str(len(os_)),
            f"{sum(o.verified for o in os_)}/{len(os_)}",
            f"{statistics.median(its):g} / {max(its)}",
            f"{statistics.median(ratio):.0f} / {max(ratio):.0f}",
            f"{statistics.median(wall):.2f} / {max(wall):.2f}",
            f"{max(o.peak_mb for o in os_):.0f}",
        )
    return t


def plot(outcomes: list[Outcome], path: Path) -> None:
    """Wall time against N on log-log axes, one series per kind of instance (median over seeds)."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), layout="constrained")
    for kind in ("swap", "crossings", "grid", "formation"):
        by_n: dict[int, list[float]] = {}
        for o in outcomes:
            if o.group.startswith(kind):
                by_n.setdefault(o.robots, []).append(o.wall)
        if by_n:
            ns = sorted(by_n)
            ax.loglog(ns, [statistics.median(by_n[n]) for n in ns], "o-", label=f"{kind} (median)")
    ns_all = sorted({o.robots for o in outcomes})
    ax.set_xticks(ns_all, [str(n) for n in ns_all])
    ax.minorticks_off()
    ax.set_xlabel("robots N")
    ax.set_ylabel("wall time [s]")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend()
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(".tmp.png")
    fig.savefig(tmp, dpi=120)
    tmp.replace(path)
    plt.close(fig)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--swap", default="8,16,32,64")
    ap.add_argument("--crossings", default="16,32")
    ap.add_argument("--grid", default="16", help="grid swaps of these sizes")
    ap.add_argument("--formation", default="16,64", help="formation changes of these sizes")
    ap.add_argument("--pond", default="3", help="pond patrols of these team sizes (unicycles, five waypoints each)")
    ap.add_argument("--seeds", default="1-10")
    ap.add_argument("--backend", default="piqp")
    ap.add_argument("--plot", type=Path, default=None, help="save wall time against N (log-log) here")
    ap.add_argument("--json", type=Path, default=None, help="write every instance's figures here")
    args = ap.parse_args()
    console = Console(width=160)
    before = paper_time(args.backend)
    outcomes = []
    ctx = mp.get_context("spawn")
    for spec in specs(args):
        with ctx.Pool(1, maxtasksperchild=1) as pool:
            o = pool.apply(_solve, (spec,))
        outcomes.append(o)
        console.log(f"{o.name}: {o.status}, {o.iterations} it, {o.wall:.2f} s, {o.peak_mb:.0f} MB")
    paper = 0.5 * (before + paper_time(args.backend))
    console.print(table(outcomes, paper))
    console.print(summary(outcomes, paper))
    console.print(f"paper mission: {before * 1e3:.0f} ms before the instances, {paper * 1e3:.0f} ms on average")
    if args.plot is not None:
        plot(outcomes, args.plot)
    if args.json is not None:
        args.json.write_text(json.dumps({"paper_s": paper, "instances": [asdict(o) for o in outcomes]}, indent=1))


if __name__ == "__main__":
    main()
