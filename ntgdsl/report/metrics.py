r"""Metrics of a comparison (:func:`summarise`), following qpbenchmark's definitions.

* a run *succeeds* when the SQP converged, :func:`~ntgdsl.verify.verify` passes, and it
  finished within the time limit;
* per (mission, backend) *cell*: median wall time [s] and its min–max over the repeats,
  the time split, the final cost and its relative gap to the lowest cost any backend reached
  with a successful run on that mission, the largest violation the checker found;
* per backend: success rate over all runs, and the shifted geometric mean of the runtime

  .. math::

      \mathrm{sgm}_b = \exp\Big(\frac1M \sum_{i=1}^M \log(t_{b,i} + s)\Big) - s

  over the M missions, where :math:`t_{b,i}` is the median over the repeats of the wall time
  [ms] (a failed run counts as the time limit), with shift s = 10 ms, divided by the best
  backend's: 1.0 is the fastest, 2.0 twice as slow. qpbenchmark uses seconds with shift
  10 s; here most solves take well under a second, so a 10 s shift would rate every backend
  about 1.0, and milliseconds keep the comparison informative. The 10 s variant is reported
  too, for comparison with qpbenchmark's tables.
"""

from __future__ import annotations

import math
import statistics
from collections import Counter
from collections.abc import Iterable, Sequence
from dataclasses import dataclass

from ntgdsl.report.run import Run

SHIFT_MS = 10.0
"""Shift of the shifted geometric mean of runtimes [ms]."""
QPBENCHMARK_SHIFT_S = 10.0
"""qpbenchmark's shift [s], for the secondary runtime column."""


def shifted_geometric_mean(values: Iterable[float], shift: float = SHIFT_MS) -> float:
    r"""``exp(mean(log(v + shift))) - shift`` of non-negative values (qpbenchmark's ``shgeom``).

    Raises
    ------
    ValueError
        A value is negative or NaN, ``shift`` < 1, or there are no values.
    """
    v = [float(x) for x in values]
    if not v:
        raise ValueError("shifted geometric mean of no values")
    if any(not (x >= 0) for x in v):
        raise ValueError(f"shifted geometric mean needs non-negative values, got {[x for x in v if not x >= 0]}")
    if shift < 1.0:
        raise ValueError(f"shift must be >= 1, got {shift}")
    return math.exp(sum(math.log(x + shift) for x in v) / len(v)) - shift


def normalised_by_best(means: dict[str, float]) -> dict[str, float]:
    """Each value divided by the smallest (1.0 = best); all 1.0 when the smallest is 0."""
    if not means:
        return {}
    best = min(means.values())
    return {k: (v / best if best > 0 else 1.0) for k, v in means.items()}


def relative_gap(cost: float, best: float) -> float:
    """(cost - best) / |best| (absolute difference when |best| < 1e-12); NaN when either is NaN."""
    if not (math.isfinite(cost) and math.isfinite(best)):
        return math.nan
    return (cost - best) / abs(best) if abs(best) >= 1e-12 else cost - best


def _median(xs: Iterable[float]) -> float:
    v = [x for x in xs if isinstance(x, (int, float)) and math.isfinite(x)]
    return float(statistics.median(v)) if v else math.nan


def _quartiles(xs: list[float]) -> tuple[float, float]:
    v = sorted(x for x in xs if math.isfinite(x))
    if not v:
        return math.nan, math.nan
    if len(v) < 2:
        return v[0], v[0]
    q = statistics.quantiles(v, n=4, method="inclusive")
    return q[0], q[2]


@dataclass
class Cell:
    """All repeats of one (mission, backend); times [s], medians over the timed repeats."""

    mission: str
    source: str
    backend: str
    runs: list[Run]
    status: str
    successes: int
    wall_median: float
    wall_min: float
    wall_max: float
    wall_q1: float
    wall_q3: float
    build: float
    qp: float
    rest: float
    pre: float
    sqp_iterations: float
    qp_iterations: float
    cost: float
    gap: float
    max_violation: float
    runtime: float
    """Median over the repeats of (wall time if the run succeeded, else the time limit) [s]: the value
    entering the shifted geometric mean."""

    @property
    def success(self) -> bool:
        """Every repeat succeeded."""
        return self.successes == len(self.runs)


@dataclass
class BackendSummary:
    """One backend over all missions."""

    backend: str
    runs: int
    successes: int
    missions: int
    missions_solved: int
    sgm_ms: float
    """Shifted geometric mean over missions of the cell runtimes [ms], shift :data:`SHIFT_MS`."""
    sgm_normalised: float
    """``sgm_ms`` divided by the best backend's."""
    sgm_s10_normalised: float
    """The same with runtimes in seconds and shift 10 s (qpbenchmark's convention), normalised."""

    @property
    def success_rate(self) -> float:
        """Successful runs / runs."""
        return self.successes / self.runs if self.runs else 0.0


@dataclass
class Summary:
    """Cells in (mission, backend) order and per-backend summaries in backend order."""

    cells: list[Cell]
    backends: list[BackendSummary]
    best_cost: dict[str, float]
    """Per mission, the lowest cost of a successful run (NaN when none succeeded)."""
    time_limit: float | None

    def cell(self, mission: str, backend: str) -> Cell:
        """The cell of a (mission, backend)."""
        for c in self.cells:
            if c.mission == mission and c.backend == backend:
                return c
        raise KeyError(f"no results for mission '{mission}' with backend '{backend}'")

    def backend(self, name: str) -> BackendSummary:
        """The summary of a backend."""
        for b in self.backends:
            if b.backend == name:
                return b
        raise KeyError(f"no backend '{name}' (compared: {', '.join(b.backend for b in self.backends)})")


def _cell_status(runs: list[Run]) -> str:
    counts = Counter(r.status for r in runs)
    if len(counts) == 1:
        return runs[0].status
    return "mixed: " + ", ".join(f"{s} ×{n}" for s, n in counts.most_common())


def summarise(runs: Sequence[Run], time_limit: float | None, shift_ms: float = SHIFT_MS) -> Summary:
    """Per-cell and per-backend metrics of a comparison (see the module docstring for the definitions).

    Parameters
    ----------
    runs
        The runs, any order; every backend should have been run on every mission.
    time_limit
        The per-solve limit [s]: a failed run counts as this in the runtime mean. Without one,
        failures count as the slowest run seen (at least 1 s).
    shift_ms
        Shift of the shifted geometric mean [ms].
    """
    missions = list(dict.fromkeys(r.mission for r in runs))
    backends = list(dict.fromkeys(r.backend for r in runs))
    penalty = time_limit
    if penalty is None:
        penalty = max([r.wall_time for r in runs if math.isfinite(r.wall_time)] + [1.0])
    best_cost: dict[str, float] = {}
    for m in missions:
        ok = [r.cost for r in runs if r.mission == m and r.success and math.isfinite(r.cost)]
        best_cost[m] = min(ok) if ok else math.nan
    cells: list[Cell] = []
    for m in missions:
        for b in backends:
            rs = [r for r in runs if r.mission == m and r.backend == b]
            if not rs:
                continue
            timed = [r for r in rs if not r.skipped and math.isfinite(r.wall_time)]
            walls = [r.wall_time for r in timed]
            q1, q3 = _quartiles(walls)
            solved = [r for r in timed if math.isfinite(r.sqp_time)]
            cost = _median(r.cost for r in rs)
            viol = [r.max_violation for r in rs if math.isfinite(r.max_violation)]
            cells.append(
                Cell(
                    mission=m,
                    source=rs[0].source,
                    backend=b,
                    runs=rs,
                    status=_cell_status(rs),
                    successes=sum(r.success for r in rs),
                    wall_median=_median(walls),
                    wall_min=min(walls, default=math.nan),
                    wall_max=max(walls, default=math.nan),
                    wall_q1=q1,
                    wall_q3=q3,
                    build=_median(r.build_time for r in solved),
                    qp=_median(r.qp_time for r in solved),
                    rest=_median(r.rest_time for r in solved),
                    pre=_median(r.pre_time for r in solved),
                    sqp_iterations=_median(r.sqp_iterations for r in solved),
                    qp_iterations=_median(r.qp_iterations for r in solved),
                    cost=cost,
                    gap=relative_gap(cost, best_cost[m]),
                    max_violation=max(viol) if viol else math.nan,
                    runtime=float(statistics.median([r.wall_time if r.success else penalty for r in rs])),
                )
            )
    sgm = {b: shifted_geometric_mean([c.runtime * 1e3 for c in cells if c.backend == b], shift_ms) for b in backends}
    sgm_s = {
        b: shifted_geometric_mean([c.runtime for c in cells if c.backend == b], QPBENCHMARK_SHIFT_S) for b in backends
    }
    norm, norm_s = normalised_by_best(sgm), normalised_by_best(sgm_s)
    summaries = []
    for b in backends:
        rs = [r for r in runs if r.backend == b]
        bc = [c for c in cells if c.backend == b]
        summaries.append(
            BackendSummary(
                b, len(rs), sum(r.success for r in rs), len(bc), sum(c.success for c in bc), sgm[b], norm[b], norm_s[b]
            )
        )
    return Summary(cells, summaries, best_cost, time_limit)
