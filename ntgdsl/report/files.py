"""Writing a comparison: ``results.csv``, ``results.json`` (one row per run), ``report.md`` and the
figures (:func:`write_report`), each written to a temporary file and renamed into place."""

from __future__ import annotations

import csv
import io
import json
import math
import re
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ntgdsl.io.atomic_file import atomic_file
from ntgdsl.io.json_safe import json_safe
from ntgdsl.mission import Mission
from ntgdsl.report.figures import plot_convergence, plot_runtime
from ntgdsl.report.markdown_text import markdown
from ntgdsl.report.metrics import QPBENCHMARK_SHIFT_S, SHIFT_MS, Summary, summarise
from ntgdsl.report.provenance import environment
from ntgdsl.report.run import CSV_COLUMNS, Run, mission_labels


def _write_text(path: Path, text: str) -> None:
    with atomic_file(path) as f:
        f.write(text.encode("utf-8"))


def csv_text(runs: Sequence[Run]) -> str:
    """``results.csv``: one row per run, columns :data:`CSV_COLUMNS`; NaN as an empty field."""
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=CSV_COLUMNS, lineterminator="\n")
    w.writeheader()
    for r in runs:
        row = r.row()
        w.writerow(
            {
                k: ("" if isinstance(v, float) and not math.isfinite(v) else ("" if v is None else v))
                for k, v in row.items()
            }
        )
    return buf.getvalue()


def json_text(runs: Sequence[Run], meta: dict[str, Any]) -> str:
    """``results.json``: ``{"meta": …, "runs": [one object per run, with its iteration history]}``; NaN as null."""
    return json.dumps(json_safe({"meta": meta, "runs": [r.to_dict() for r in runs]}), indent=1) + "\n"


def slug(text: str) -> str:
    """A file-name-safe form of a mission label."""
    s = re.sub(r"[^A-Za-z0-9._-]+", "-", text).strip("-.")
    return s or "mission"


@dataclass
class ReportFiles:
    """Paths of what :func:`write_report` wrote."""

    directory: Path
    markdown: Path
    csv: Path
    json: Path
    figures: list[Path]


def write_report(
    runs: Sequence[Run],
    directory: Path,
    settings: dict[str, Any],
    missions: Sequence[Mission] = (),
    env: dict[str, Any] | None = None,
) -> tuple[ReportFiles, Summary]:
    """Write report.md, results.csv, results.json and the figures into ``directory``.

    Parameters
    ----------
    runs
        From :func:`run_comparison`.
    directory
        Created if needed; existing report files in it are replaced.
    settings
        Shown in the header: ``command``, ``files``, ``backends``, ``repeats``, ``time_limit`` [s],
        ``hard_limit`` [s], ``isolate``, ``elapsed`` [s], ``interrupted``.
    missions
        The missions compared, for their solver settings and feasibility tolerance.
    env
        :func:`environment` as captured when the runs started (default: now).
    """
    directory = Path(directory)
    directory.mkdir(parents=True, exist_ok=True)
    summary = summarise(runs, settings.get("time_limit"))
    labels = mission_labels(list(missions)) if missions else []
    by_label = dict(zip(labels, missions, strict=True))
    solver_settings = {
        lab: (
            f"qp_tolerance {m.solver.qp_tolerance if m.solver.qp_tolerance is not None else 'backend default'}, "
            f"tolerance {m.solver.tolerance:g}, feasibility_tolerance "
            f"{m.solver_scales.feasibility_tolerance:g} m, max_iterations {m.solver.max_iterations}"
        )
        for lab, m in by_label.items()
    }
    meta = {
        "environment": env if env is not None else environment(),
        "settings": dict(settings),
        "solver_settings": solver_settings,
        "definitions": {
            "shift_ms": SHIFT_MS,
            "qpbenchmark_shift_s": QPBENCHMARK_SHIFT_S,
            "success": "converged and verify ok and wall_time <= time_limit",
        },
    }
    figures: dict[str, str] = {}
    paths: list[Path] = []
    import matplotlib

    matplotlib.rcParams.update({"font.size": 9})
    used: set[str] = set()
    for m in dict.fromkeys(c.mission for c in summary.cells):
        name = f"convergence-{slug(m)}.png"
        while name in used:
            name = name.replace(".png", "-1.png")
        used.add(name)
        tol = by_label[m].solver_scales.feasibility_tolerance if m in by_label else None
        paths.append(plot_convergence(summary, m, directory / name, tol))
        figures[m] = name
    if summary.cells:
        paths.append(plot_runtime(summary, directory / "runtime.png"))
        figures["runtime"] = "runtime.png"
    csv_path, json_path, md_path = directory / "results.csv", directory / "results.json", directory / "report.md"
    _write_text(csv_path, csv_text(runs))
    _write_text(json_path, json_text(runs, meta))
    _write_text(md_path, markdown(summary, meta, figures))
    return ReportFiles(directory, md_path, csv_path, json_path, paths), summary
