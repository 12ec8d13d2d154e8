"""The text of ``report.md``: header, summary per backend, a table per mission, failures, files."""

from __future__ import annotations

import math
import statistics
from typing import Any

from ntgdsl.report.formatting import first_line, number
from ntgdsl.report.metrics import SHIFT_MS, Cell, Summary
from ntgdsl.report.run import CSV_COLUMNS


def _ms(v: float) -> str:
    if v is None or not math.isfinite(v):
        return "—"
    ms = v * 1e3
    return f"{ms:.0f}" if abs(ms) >= 100 else f"{ms:.1f}" if abs(ms) >= 1 else f"{ms:.2f}"


def _span(lo: float, hi: float) -> str:
    return "—" if not (math.isfinite(lo) and math.isfinite(hi)) else f"{_ms(lo)}–{_ms(hi)}"


def _md_escape(text: str) -> str:
    return text.replace("|", "\\|").replace("\n", " ")


def _gap(c: Cell) -> str:
    if not math.isfinite(c.gap):
        return "—"
    if c.gap == 0:
        return "0 (best)"
    return f"{c.gap:+.2e}"


def _parallel(st: dict[str, Any]) -> str:
    n = int(st.get("parallel", 1) or 1)
    where = st.get("executor", "")
    if n <= 1:
        return f"1 solve at a time ({where})" if where else "1 solve at a time"
    return (
        f"up to {n} solves at a time, one per worker process ({where}): on a shared machine parallel solves "
        "perturb each other's timings (memory bandwidth, caches, turbo clocks)"
    )


def markdown(summary: Summary, meta: dict[str, Any], figures: dict[str, str]) -> str:
    """The text of ``report.md``; ``figures`` maps a mission label (or ``"runtime"``) to a PNG file name."""
    L: list[str] = ["# ntg solver comparison across QP backends", ""]
    L += _header(meta.get("environment", {}), meta.get("settings", {}))
    L += _backend_summary(summary)
    missions = list(dict.fromkeys(c.mission for c in summary.cells))
    solver_settings = meta.get("solver_settings", {})
    L += ["## Per mission", ""]
    for m in missions:
        L += _mission_section(summary, m, solver_settings, figures)
    L += [COLUMNS_NOTE, ""]
    if "runtime" in figures:
        L += ["## Runtime", "", f"![runtime per mission and backend]({figures['runtime']})", ""]
    L += _failures(summary)
    L += [
        "## Files",
        "",
        "- `results.csv`: one row per run (" + ", ".join(f"`{c}`" for c in CSV_COLUMNS) + "); times in seconds.",
        "- `results.json`: the same runs with each SQP iteration's merit, violation, penalty, trust radius, "
        "QP status, iterations and times, and this header as `meta`.",
        "- `*.png`: the figures above.",
        "",
    ]
    return "\n".join(L)


def _header(env: dict[str, Any], st: dict[str, Any]) -> list[str]:
    """The table at the top: when, where and how the comparison ran (``env``: the environment, ``st``: the
    settings of ``ntg compare``)."""
    pk = env.get("packages", {})
    hard_stop = {
        "kill": f"; a worker process is killed after {number(st.get('hard_limit'), 'g')} s |",
        "drop": f"; a solve's result is dropped after {number(st.get('hard_limit'), 'g')} s (Dask cannot stop "
        "a running task) |",
        None: "; solved in the calling process (no hard stop) |",
    }[st.get("hard_stop", "kill" if st.get("isolate") else None)]
    return [
        "| | |",
        "|---|---|",
        f"| date | {env.get('date', '')} |",
        f"| CPU | {_md_escape(str(env.get('cpu', '')))} ({env.get('cores', '?')} logical cores) |",
        f"| platform | {env.get('platform', '')} |",
        f"| Python | {env.get('python_implementation', '')} {env.get('python', '')} |",
        f"| packages | {', '.join(f'{k} {v}' for k, v in pk.items())} |",
        f"| ntg source | {env.get('source') or 'not a git checkout'} |",
        f"| command | `{st.get('command', '')}` |",
        f"| missions | {', '.join(f'`{s}`' for s in st.get('files', []))} |",
        f"| backends | {', '.join(st.get('backends', []))} |",
        f"| repeats | {st.get('repeats', '')} per (mission, backend), run one after the other; "
        "no untimed warm-up solve (the solver's modules are imported before timing) |",
        f"| time limit | {number(st.get('time_limit'), 'g', 'none')} s per solve (the mission's `[solver] time_limit`, "
        "checked by the SQP between iterations)" + hard_stop,
        f"| in parallel | {_parallel(st)} |",
        f"| elapsed | {number(st.get('elapsed'), '.1f')} s for the whole comparison"
        + ("; **interrupted**: partial results |" if st.get("interrupted") else " |"),
        "",
    ]


def _backend_summary(summary: Summary) -> list[str]:
    """``## Summary per backend``: success and shifted geometric means, fastest first, and their definitions."""
    L = [
        "## Summary per backend",
        "",
        "| backend | success rate | missions solved | shifted geo. mean [ms] | relative (shift 10 ms) | "
        "relative (shift 10 s, qpbenchmark) |",
        "|---|---:|---:|---:|---:|---:|",
    ]
    for b in sorted(summary.backends, key=lambda b: (b.sgm_normalised, b.backend)):
        L.append(
            f"| {b.backend} | {b.success_rate:.0%} ({b.successes}/{b.runs}) | {b.missions_solved}/{b.missions} | "
            f"{b.sgm_ms:.1f} | {b.sgm_normalised:.2f} | {b.sgm_s10_normalised:.3f} |"
        )
    return L + [
        "",
        "*Success*: the SQP converged, the independent checker (`ntgdsl.verify`) passed, and the solve finished "
        "within the time limit. *Shifted geometric mean* (qpbenchmark's definition): "
        "exp(mean over missions of log(t + s)) − s, with t the median over the repeats of the wall time of one "
        f"solve in milliseconds, a failed run counting as the time limit, and shift s = {SHIFT_MS:g} ms; "
        "*relative* divides it by the best backend's (1.00 = fastest, 2.00 = twice as slow). qpbenchmark uses "
        "seconds with a 10 s shift, which for solves well under a second rates every backend close to 1.0; "
        "that variant is the last column.",
        "",
    ]


def _mission_section(summary: Summary, m: str, solver_settings: dict[str, str], figures: dict[str, str]) -> list[str]:
    """``### <mission>``: its file, solver settings and best cost, a row per backend, the distributed rounds and
    messages, its convergence figure."""
    cells = [c for c in summary.cells if c.mission == m]
    L = [
        f"### {m}",
        "",
        f"File `{cells[0].source}`. "
        + (f"Solver settings: {solver_settings[m]}. " if m in solver_settings else "")
        + (
            f"Best cost {summary.best_cost[m]:.10g}."
            if math.isfinite(summary.best_cost.get(m, math.nan))
            else "No backend succeeded: no best cost."
        ),
        "",
        "| backend | status | success | SQP it | QP it | median [ms] | min–max [ms] | IQR [ms] | build [ms] | "
        "QP [ms] | rest SQP [ms] | before SQP [ms] | cost | gap to best | max violation |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for c in cells:
        qp_it = "n/a" if c.qp_iterations == 0 and c.sqp_iterations > 0 else number(c.qp_iterations, ".0f")
        L.append(
            f"| {c.backend} | {_md_escape(c.status)} | {c.successes}/{len(c.runs)} | "
            f"{number(c.sqp_iterations, '.0f')} | "
            f"{qp_it} | {_ms(c.wall_median)} | {_span(c.wall_min, c.wall_max)} | "
            f"{_span(c.wall_q1, c.wall_q3)} | {_ms(c.build)} | {_ms(c.qp)} | {_ms(c.rest)} | {_ms(c.pre)} | "
            f"{number(c.cost, '.8g')} | {_gap(c)} | {number(c.max_violation, '.2g')} |"
        )
    L.append("")
    rounds = [
        f"{c.backend}: {statistics.median(r.rounds for r in c.runs):g} rounds, "
        f"{statistics.median(r.messages for r in c.runs):g} messages"
        for c in cells
        if c.runs and c.runs[0].mode == "distributed"
    ]
    if rounds:
        L += [
            "Distributed (one NTG module per robot; SQP it: all modules'; median over the repeats): "
            + "; ".join(rounds)
            + ".",
            "",
        ]
    if m in figures:
        L += [f"![convergence of {m}]({figures[m]})", ""]
    return L


COLUMNS_NOTE = (
    "Columns: *SQP it*, *QP it* (solver iterations summed over the SQP; n/a when the backend does not report "
    "them) and times are medians over the timed repeats. *build*: screening, linearizing and assembling each "
    "QP plus the backend's setup or update; *QP*: inside the solver; *rest SQP*: merit evaluations and step "
    "acceptance; *before SQP*: backend creation, temporal check, transcription and initial guess. *gap to "
    "best*: (cost − best) / |best|, best = the lowest cost of a successful run of any backend on the mission. "
    "*max violation*: the checker's largest excess over a bound, in that check's unit (m, m/s, m/s², s; "
    "see the failures below), 0 when every check passes."
)
"""The paragraph after the per-mission tables that explains their columns."""


def _failures(summary: Summary) -> list[str]:
    """``## Failures``: per cell that did not always succeed, the repeats that failed and why (nothing when every
    cell succeeded)."""
    failed = [c for c in summary.cells if not c.success]
    if not failed:
        return []
    L = ["## Failures", ""]
    for c in failed:
        bad = [r for r in c.runs if not r.success and not r.skipped]
        msgs = list(dict.fromkeys(f"{r.status}: {r.message}" if r.message else r.status for r in bad))
        skipped = [r.repeat for r in c.runs if r.skipped]
        line = (
            f"- **{c.mission} / {c.backend}** (repeat{'s' * (len(bad) != 1)} "
            f"{', '.join(str(r.repeat) for r in bad)}): " + "; ".join(_md_escape(first_line(x, 400)) for x in msgs)
        )
        if skipped:
            line += f" (repeat{'s' * (len(skipped) != 1)} {', '.join(map(str, skipped))} not run)"
        L.append(line)
    L.append("")
    return L
