"""Solver comparison across QP backends: the runs, their metrics, and the report of ``ntg compare``.

Three parts, usable on their own:

1. **Runs** (:mod:`~ntgdsl.report.runner`, records in :mod:`~ntgdsl.report.run`). :func:`run_once`
   solves one mission with one backend and checks the result with the independent
   :func:`ntgdsl.verify.verify`; it never raises for a backend's sake: an unknown backend, an
   exception or a time-out becomes a :class:`Run` with that status. :func:`run_comparison` runs
   every (mission, backend, repeat) through :func:`ntgdsl.batch.tasks.run_tasks`: by default in a worker
   process that is killed (and replaced) when a solve overruns its time limit by far; on several
   worker processes or a Dask cluster, one solve per process at a time.
2. **Metrics** (:mod:`~ntgdsl.report.metrics`, :func:`summarise`), following qpbenchmark's
   definitions: success, per-cell medians and gaps to the best cost, per-backend success rate and
   shifted geometric mean of the runtimes.
3. **Writing** (:mod:`~ntgdsl.report.files`, :func:`write_report`): ``report.md``
   (:mod:`~ntgdsl.report.markdown_text`), ``results.csv`` and ``results.json`` (one row per run)
   and PNG figures (:mod:`~ntgdsl.report.figures`: convergence per mission, runtime bars), each
   written to a temporary file and renamed into place; the header's machine and package versions
   come from :mod:`~ntgdsl.report.provenance`.

Times are wall-clock seconds from :func:`time.perf_counter` unless a name says ``_ms``.
"""

from ntgdsl.report.figures import plot_convergence, plot_runtime
from ntgdsl.report.files import ReportFiles, csv_text, json_text, slug, write_report
from ntgdsl.report.markdown_text import markdown
from ntgdsl.report.metrics import (
    QPBENCHMARK_SHIFT_S,
    SHIFT_MS,
    BackendSummary,
    Cell,
    Summary,
    normalised_by_best,
    relative_gap,
    shifted_geometric_mean,
    summarise,
)
from ntgdsl.report.provenance import PACKAGES, cpu_model, environment, package_versions, source_revision
from ntgdsl.report.run import CRASHED, CSV_COLUMNS, TIME_LIMIT, UNKNOWN_BACKEND, Run, mission_labels
from ntgdsl.report.runner import (
    HARD_LIMIT_FACTOR,
    HARD_LIMIT_GRACE,
    command_line,
    prime_backend,
    run_comparison,
    run_once,
    with_time_limit,
)

__all__ = [
    "BackendSummary",
    "CRASHED",
    "CSV_COLUMNS",
    "Cell",
    "HARD_LIMIT_FACTOR",
    "HARD_LIMIT_GRACE",
    "PACKAGES",
    "QPBENCHMARK_SHIFT_S",
    "ReportFiles",
    "Run",
    "SHIFT_MS",
    "Summary",
    "TIME_LIMIT",
    "UNKNOWN_BACKEND",
    "command_line",
    "cpu_model",
    "csv_text",
    "environment",
    "json_text",
    "markdown",
    "mission_labels",
    "normalised_by_best",
    "package_versions",
    "plot_convergence",
    "plot_runtime",
    "prime_backend",
    "relative_gap",
    "run_comparison",
    "run_once",
    "shifted_geometric_mean",
    "slug",
    "source_revision",
    "summarise",
    "with_time_limit",
    "write_report",
]
