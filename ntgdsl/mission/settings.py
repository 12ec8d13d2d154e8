"""The settings tables of a mission: ``[spline]``, ``[cost]``, ``[solver]``, and the solver's lengths."""

from __future__ import annotations

from typing import Literal, NamedTuple

from pydantic import Field

from ntgdsl.mission.base import Table

REFERENCE_LENGTH = 100.0
"""[m] The length scale at which the solver's defaults in metres hold as written (the paper mission's)."""


class SolverScales(NamedTuple):
    """The solver settings that are lengths, resolved for one mission (:attr:`Mission.solver_scales`)."""

    trust_radius: float
    """Initial trust radius [m]."""
    penalty: float
    """Initial l1 penalty weight [cost/m]."""
    feasibility_tolerance: float
    """Largest violation accepted as feasible [m]."""


class SplineSettings(Table):
    """The ``[spline]`` table: the paper's k, l, m."""

    order: int = Field(default=6, description="B-spline order k (degree k-1).")
    intervals: int = Field(default=4, description="Number of uniform knot intervals l per segment.")
    smoothness: int = Field(default=3, description="Smoothness conditions m at interior breakpoints (C^(m-1)).")

    @property
    def coefficients(self) -> int:
        """Coefficients per flat output, p = l(k - m) + m."""
        return self.intervals * (self.order - self.smoothness) + self.smoothness


class CostWeights(Table):
    """The ``[cost]`` table."""

    time: float = Field(default=1.0, description="alpha_T, weight on the sum of squared segment durations [1/s^2].")
    effort: float = Field(default=0.1, description="alpha_u, weight on the sum of integral |u|^2 dt.")


POSITIVE_SOLVER_KEYS = (
    "tolerance",
    "stall_tolerance",
    "feasibility_tolerance",
    "qp_tolerance",
    "trust_radius",
    "penalty",
    "separation_rate",
)
"""The ``[solver]`` numbers that must be > 0 when given (checked by :mod:`ntgdsl.mission.checks`, stated by
:mod:`ntgdsl.mission.json_schema`; ``time_limit`` too, checked with its unit)."""


class SolverSettings(Table):
    """The ``[solver]`` table: the trust-region SQP and its QP backend."""

    backend: str = Field(
        default="piqp", description="QP backend (see `ntg backends`); piqp by default, see README for why not osqp."
    )
    max_iterations: int = Field(
        default=200, description="SQP iteration limit (unicycle missions take tens to ~150 iterations)."
    )
    tolerance: float = Field(default=1e-6, description="Relative tolerance on the step and on the merit decrease.")
    feasibility_tolerance: float | None = Field(
        default=None,
        description="Largest constraint violation accepted as feasible [m]; default 1e-4 m per 100 m of the "
        "mission's length scale (the median leg of its routes).",
    )
    trust_radius: float | None = Field(
        default=None,
        description="Initial trust radius on coefficient steps [m]; "
        "default 20 m per 100 m of the mission's length scale.",
    )
    penalty: float | None = Field(
        default=None,
        description="Initial l1 penalty weight on constraint violation [cost/m]; default 100 for a length scale of "
        "100 m, inversely proportional to it (multipliers are cost per length).",
    )
    stall_tolerance: float = Field(
        default=3e-4,
        description="A feasible plan whose merit fell by less than this (relative) over the last 3 accepted SQP "
        "steps has converged. Many robots in contact converge linearly: against 1e-4, 3e-4 saves 20-45 % of the "
        "iterations of 16-32 crossing robots for 0.02-0.08 % of cost.",
    )
    qp_tolerance: float | None = Field(
        default=None,
        description="Absolute and relative tolerance of each QP solve; default the backend's own (1e-7, osqp 1e-5).",
    )
    region_facets: int = Field(
        default=16,
        description="Facets of the regular polygon inscribed in each target circle that every control point "
        "of an action must lie in (the curve then stays in the circle at all times).",
    )
    samples_per_segment: int = Field(
        default=16,
        description="Least number of keep-out samples per segment "
        "(more on long segments: about separation_rate per second).",
    )
    separation_rate: float = Field(
        default=20.0, description="Least separation / range samples per second of a segment [Hz]."
    )
    time_limit: float | None = Field(
        default=None,
        description="Wall-clock limit on one solve [s] (with disjunctive relations: on the whole branch and bound).",
    )
    margin: float = Field(
        default=0.0,
        description="How far [m] a robot may stray from its plan and still keep the zones and the separation: the "
        "plan keeps this much more from keep-out zones and twice it more separation (and less communication "
        "range). For position noise of sigma [m] per tick in `ntg simulate`, about 3 sigma.",
    )
    mode: Literal["centralized", "distributed"] = Field(
        default="centralized",
        description="centralized: one NLP over every robot; distributed: one NTG module per robot (formation "
        "members share one) and a coordinator that makes their coupled times and separation agree in rounds.",
    )
    max_rounds: int = Field(default=100, description="Distributed mode: the most rounds of the coordinator.")
    max_branches: int = Field(
        default=100,
        description="With disjunctive relations: the most problems the branch and bound hands to the SQP "
        "(relaxations, and choices of one relation per disjunctive statement).",
    )
