"""Writing a sweep (``ntg sweep``): ``report.md``, ``results.csv``, ``results.json`` (one row per copy) and
the figures (:func:`write_sweep_report`), each written to a temporary file and renamed into place."""

from __future__ import annotations

import csv
import io
import json
import math
import statistics
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ntgdsl.io.json_safe import json_safe
from ntgdsl.report.files import _write_text
from ntgdsl.report.formatting import first_line, number
from ntgdsl.report.markdown_text import _md_escape
from ntgdsl.report.sweep import CSV_COLUMNS, VariantRun
from ntgdsl.report.sweep_figures import plot_cost_spread, plot_iterations, plot_slowest

ROWS_IN_MARKDOWN = 200
"""Copies listed one by one in ``report.md`` (all of them are in the CSV and JSON files)."""


@dataclass
class SweepFiles:
    """Paths of what :func:`write_sweep_report` wrote."""

    directory: Path
    markdown: Path
    csv: Path
    json: Path
    figures: list[Path]


def sweep_csv(runs: Sequence[VariantRun]) -> str:
    """``results.csv``: one row per copy, columns :data:`ntgdsl.report.sweep.CSV_COLUMNS`; NaN and None as empty
    fields."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in runs:
        w.writerow(
            {
                k: "" if v is None or (isinstance(v, float) and not math.isfinite(v)) else v
                for k, v in r.to_dict().items()
            }
        )
    return buf.getvalue()


def _stats(values: Sequence[float], fmt: str) -> str:
    if not values:
        return "—"
    return f"{format(min(values), fmt)} / {format(statistics.median(values), fmt)} / {format(max(values), fmt)}"


def _angle(r: VariantRun) -> str:
    return "—" if r.angle is None else f"{r.angle:.1f}"


def sweep_markdown(runs: Sequence[VariantRun], meta: dict[str, Any], figures: dict[str, str]) -> str:
    """The text of ``report.md``; ``figures`` maps ``iterations``, ``cost``, ``slowest`` to PNG file names."""
    st = meta.get("settings", {})
    L = _sweep_header(runs, meta.get("environment", {}), st)
    for key, caption in (
        ("iterations", "SQP iterations per copy"),
        ("cost", "cost per copy"),
        ("slowest", "slowest copies"),
    ):
        if key in figures:
            L += [f"![{caption}]({figures[key]})", ""]
    L += _sweep_failures([r for r in runs if not r.success], str(st.get("rerun", "")))
    L += _sweep_copies(runs)
    L += [
        "",
        "## Files",
        "",
        "`results.csv` and `results.json`: one row per copy (columns: "
        + ", ".join(f"`{c}`" for c in CSV_COLUMNS)
        + "); times in seconds, rotation in degrees.",
        "",
    ]
    return "\n".join(L)


def _sweep_header(runs: Sequence[VariantRun], env: dict[str, Any], st: dict[str, Any]) -> list[str]:
    """The title, the table of when, where and how the sweep ran (``env``: the environment, ``st``: the settings
    of ``ntg sweep``), and ``## Summary``: how many copies succeeded, their iterations, cost and solve time."""
    ok = [r for r in runs if r.success]
    failed = len(runs) - len(ok)
    shift = st.get("shift", 0.0)
    varies = ([f"targets and starts moved by up to {shift:g} m along each axis (uniform)"] if shift else []) + (
        ["the scene rotated about the centre of its targets by an angle uniform in [0, 360)°"]
        if st.get("rotate")
        else []
    )
    return [
        f"# ntg sweep: {st.get('mission_name', '')}",
        "",
        "| | |",
        "|---|---|",
        f"| date | {env.get('date', '')} |",
        f"| CPU | {_md_escape(str(env.get('cpu', '')))} ({env.get('cores', '?')} logical cores) |",
        f"| Python | {env.get('python_implementation', '')} {env.get('python', '')} |",
        f"| ntg source | {env.get('source') or 'not a git checkout'} |",
        f"| command | `{st.get('command', '')}` |",
        f"| mission | `{st.get('mission', '')}` |",
        f"| copies | {len(runs)}, seeds {_md_escape(st.get('seeds_text', ''))}: {'; '.join(varies)} |",
        f"| backend | {st.get('backend') or 'the mission’s'} |",
        f"| in parallel | {st.get('parallel', 1)} solve(s) at a time ({st.get('executor', '')}) |",
        f"| elapsed | {number(st.get('elapsed'), '.1f')} s"
        + ("; **interrupted**: partial results |" if st.get("interrupted") else " |"),
        "",
        "## Summary",
        "",
        f"**{len(ok)} of {len(runs)}** copies converged and passed the independent check (`ntgdsl.verify`); "
        f"{failed} failed.",
        "",
        "| over the successful copies | min / median / max |",
        "|---|---|",
        f"| SQP iterations | {_stats([r.iterations for r in ok], 'g')} |",
        f"| cost | {_stats([r.cost for r in ok], '.6g')} |",
        f"| solve time [s] | {_stats([r.solve_time for r in ok], '.3g')} |",
        "",
    ]


def _sweep_failures(failed: Sequence[VariantRun], rerun: str) -> list[str]:
    """``## Failures``: a row per failed copy with the command (``rerun --only SEED``) that solves it again alone."""
    L = ["## Failures", ""]
    if not failed:
        return L + ["None."]
    L += [
        "Each line re-runs that copy alone (same seed, same copy).",
        "",
        "| seed | rotation [°] | status | SQP it | message | re-run |",
        "|---:|---:|---|---:|---|---|",
    ]
    for r in failed:
        L.append(
            f"| {r.seed} | {_angle(r)} | {_md_escape(r.status)} | {r.iterations} | "
            f"{_md_escape(first_line(r.message, 200))} | `{rerun} --only {r.seed}` |"
        )
    return L


def _sweep_copies(runs: Sequence[VariantRun]) -> list[str]:
    """``## Copies``: a row per copy, the first :data:`ROWS_IN_MARKDOWN` of them."""
    L = [
        "",
        f"## Copies{' (the first ' + str(ROWS_IN_MARKDOWN) + ')' if len(runs) > ROWS_IN_MARKDOWN else ''}",
        "",
        "| seed | rotation [°] | status | SQP it | cost | solve time [s] | verified |",
        "|---:|---:|---|---:|---:|---:|---|",
    ]
    for r in runs[:ROWS_IN_MARKDOWN]:
        L.append(
            f"| {r.seed} | {_angle(r)} | {_md_escape(r.status)} | {r.iterations} | {number(r.cost, '.6g')} | "
            f"{number(r.solve_time, '.3g')} | {'—' if r.verified is None else 'yes' if r.verified else 'no'} |"
        )
    return L


def write_sweep_report(
    runs: Sequence[VariantRun], directory: Path, settings: dict[str, Any], env: dict[str, Any] | None = None
) -> SweepFiles:
    """Write report.md, results.csv, results.json and three figures into ``directory`` (created if needed).

    Parameters
    ----------
    runs
        From :func:`ntgdsl.report.sweep.run_sweep`.
    settings
        Shown in the header: ``command``, ``rerun`` (the command less ``--only``), ``mission``,
        ``mission_name``, ``seeds_text``, ``shift`` [m], ``rotate``, ``backend``, ``parallel``,
        ``executor``, ``elapsed`` [s], ``interrupted``.
    env
        :func:`ntgdsl.report.provenance.environment` as captured when the runs started (default: now).
    """
    from ntgdsl.report.provenance import environment

    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    meta = {"environment": env if env is not None else environment(), "settings": dict(settings)}
    import matplotlib

    matplotlib.rcParams.update({"font.size": 9})
    title = str(settings.get("mission_name", ""))
    paths = [
        plot_iterations(runs, directory / "iterations.png", title),
        plot_cost_spread(runs, directory / "cost.png", title),
        plot_slowest(runs, directory / "slowest.png", title),
    ]
    figures = {"iterations": "iterations.png", "cost": "cost.png", "slowest": "slowest.png"}
    csv_path, json_path, md_path = directory / "results.csv", directory / "results.json", directory / "report.md"
    _write_text(csv_path, sweep_csv(runs))
    _write_text(
        json_path, json.dumps(json_safe({"meta": meta, "variants": [r.to_dict() for r in runs]}), indent=1) + "\n"
    )
    _write_text(md_path, sweep_markdown(runs, meta, figures))
    return SweepFiles(directory, md_path, csv_path, json_path, paths)
