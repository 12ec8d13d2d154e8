"""Closed loop under noise: every shipped mission (and pond patrols of three unicycles) simulated with position
noise, the plans made with the margin the docs advise (3 sigma, ``[solver] margin``) and without one.

Usage: python benchmarks/bench_noise.py [--noise 0.05] [--seeds 1-3] [--pond 3]

Per mission and seed: the verdict (completed, or failed with its first violation), re-solves, the least distance
between robots [m] and the closest approach to a keep-out zone [m] (beyond its radius and the robot's safety
radius; negative: inside). The runs with the margin are what the docs promise: every one completes.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from bench_scale import int_list
from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.mission import scenarios
from ntgdsl.mission.schema import Mission

MISSIONS = Path(__file__).resolve().parents[1] / "missions"


def _with_margin(m: Mission, margin: float) -> Mission:
    return m.model_copy(update={"solver": m.solver.model_copy(update={"margin": margin})})


def _fmt(x: float) -> str:
    return "-" if not math.isfinite(x) else f"{x:.3f}"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--noise", type=float, default=0.05, help="position noise per tick, standard deviation [m]")
    ap.add_argument("--seeds", default="1-3")
    ap.add_argument("--pond", default="3", help="seeds of pond patrols of three unicycles (three waypoints each)")
    args = ap.parse_args()
    missions = [(f.stem, ntgdsl.load_mission(f)) for f in sorted(MISSIONS.glob("*.toml"))]
    missions += [(f"pond_patrol_3_s{s}", scenarios.pond_patrol(3, s, 3)) for s in int_list(args.pond)]
    table = Table(title=f"ntg simulate with noise {args.noise:g} m per tick")
    columns = ("mission", "margin [m]", "seed", "verdict", "re-solves", "least separation [m]", "closest to a zone [m]")
    for col in columns:
        table.add_column(col)
    advised = 3.0 * args.noise
    failed_with_advice = 0
    for name, m in missions:
        for margin in (0.0, advised):
            for seed in int_list(args.seeds):
                sim = ntgdsl.simulate(_with_margin(m, margin), noise=args.noise, seed=seed)
                verdict = sim.status.value if not sim.violations else f"{sim.status.value}: {sim.violations[0]}"
                failed_with_advice += margin > 0 and sim.status.value != "completed"
                table.add_row(
                    name,
                    f"{margin:g}",
                    str(seed),
                    verdict,
                    str(len(sim.replans) - 1),
                    _fmt(sim.min_separation),
                    _fmt(sim.min_zone_clearance),
                )
    console = Console(width=180)
    console.print(table)
    console.print(f"runs with the advised margin ({advised:g} m) that did not complete: {failed_with_advice}")


if __name__ == "__main__":
    main()
