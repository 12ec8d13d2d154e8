"""How the pipeline scales with the team size: synthetic missions of N robots.

Usage: python benchmarks/bench_scale.py [--robots 3,6,12,24] [--solve-up-to 12] [--backend piqp]

Mission of N robots: bases on a line (spacing 15 m), 2N targets on a ring of radius
40 + 4N m around the bases' centre, each robot visits two of them (2 s each); consecutive
robots' first visits are chained by ``before``, robots 0 and 1 share their second target
with ``equals``. For each N it prints the transcription size and time, the first QP's
size and build time (no solver), and, up to ``--solve-up-to`` robots, a full solve
(status, SQP iterations, wall time, share in the QP solver, the independent checker's
largest violation). Figures only: no targets.
"""

from __future__ import annotations

import argparse
import math
import time

from rich.console import Console
from rich.table import Table

import ntgdsl
from ntgdsl.initial_guess import initial_guess
from ntgdsl.sqp import Sqp
from ntgdsl.verify import verify


def mission_text(n: int) -> str:
    """TOML of the synthetic N-robot mission described in the module docstring."""
    ring = 40.0 + 4.0 * n
    cx = 15.0 * (n - 1) / 2
    lines = [f'[mission]\nname = "team_{n}"\nseparation = 3.0\n']
    for k in range(2 * n):
        a = 2 * math.pi * k / (2 * n)
        lines.append(f'[[targets]]\nname = "t{k}"\nposition = [{cx + ring * math.cos(a):.3f}, '
                     f'{ring * math.sin(a):.3f}]\nradius = 4.0\n')
    for r in range(n):
        second = 1 if r == 1 else (2 * r + 1) % (2 * n)
        lines.append(f'[[robots]]\nname = "r{r}"\nstart = [{15.0 * r:.1f}, 0.0]\nmax_input = [10.0, 10.0]\n'
                     f'activities = [\n  {{ name = "a", target = "t{2 * r}", min_duration = 2.0 }},\n'
                     f'  {{ name = "b", target = "t{second}", min_duration = 2.0 }},\n]\n')
    for r in range(n - 1):
        lines.append(f'[[relations]]\nfirst = "r{r}.a"\nrelation = "before"\nsecond = "r{r + 1}.a"\n')
    if n >= 2:
        lines.append('[[relations]]\nfirst = "r0.b"\nrelation = "equals"\nsecond = "r1.b"\n')
    lines.append("[solver]\nmax_iterations = 100\n")
    return "\n".join(lines)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--robots", default="3,6,12,24")
    ap.add_argument("--solve-up-to", type=int, default=12)
    ap.add_argument("--backend", default="piqp")
    args = ap.parse_args()
    table = Table(title="ntg scaling with the team size (synthetic missions)")
    for col in ("robots", "variables", "linear rows", "transcribe [ms]", "first QP rows", "QP nnz(A)",
                "build QP [ms]", "status", "SQP it", "solve [s]", "QP share", "max violation"):
        table.add_column(col, justify="right")
    for n in (int(x) for x in args.robots.split(",")):
        mission = ntgdsl.loads_mission(mission_text(n), source=f"<team_{n}>")
        t0 = time.perf_counter()
        tr = ntgdsl.transcribe(mission)
        t_tr = time.perf_counter() - t0
        sqp = Sqp(tr)
        v0 = sqp.project(initial_guess(tr)) if tr.linear_violation(initial_guess(tr)) > 1e-9 else initial_guess(tr)
        t0 = time.perf_counter()
        qp, _ = sqp.build_qp(v0)
        t_qp = time.perf_counter() - t0
        row = [str(n), str(tr.layout.n), str(tr.A.shape[0]), f"{t_tr * 1e3:.1f}", str(qp.m), str(qp.A.nnz),
               f"{t_qp * 1e3:.1f}"]
        if n <= args.solve_up_to:
            sol = ntgdsl.solve(mission, args.backend)
            share = sol.result.qp_time / sol.solve_time if sol.solve_time else 0.0
            row += [sol.status.value, str(sol.iterations), f"{sol.solve_time:.2f}", f"{share:.0%}",
                    f"{verify(sol).max_violation:.1e}"]
        else:
            row += ["-"] * 5
        table.add_row(*row)
    Console(width=180).print(table)


if __name__ == "__main__":
    main()
