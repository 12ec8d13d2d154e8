"""The user's constraints (:meth:`ntgdsl.model.model.Model.add_constraint`), checked by name at the plan.

Independent of the compiled rows in the transcription's matrix: the NLP variables are rebuilt from
the plan's own spline pieces (:meth:`ntgdsl.solution.solution.Solution.spline_pieces`: every segment's
coefficients and duration, placed by robot and segment name), assigned to the model's CVXPY
variable, and each constraint's expression is evaluated by CVXPY itself (``lhs - rhs`` for an
inequality, so the room left shows as a negative excess; ``|lhs - rhs|`` for an equality). One
:class:`~ntgdsl.verify.report.Check` per named constraint, ``user:<name>``, in the unit of its
expression, with tolerance :data:`~ntgdsl.verify.tolerances.USER_TOL`.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ntgdsl.solution.solution import Solution
from ntgdsl.verify.plan import VerifiablePlan
from ntgdsl.verify.report import Check, Worst
from ntgdsl.verify.tolerances import USER_TOL


def user_checks(solution: VerifiablePlan) -> list[Check]:
    """One check per user constraint of the solution's model (none for a mission solved without one, nor for a plan
    read back from a log: its log names the terms, which a re-check would have to compile again)."""
    if not isinstance(solution, Solution):
        return []
    user = solution.transcription.user
    if user is None or not user.constraints:
        return []
    v = plan_variables(solution)
    variable = user.variable
    old = variable.value
    variable.value = v
    try:
        out = []
        for rows in user.constraints:
            w = Worst(rows.kind, "", USER_TOL)
            several = len(rows.constraints) > 1
            for i, c in enumerate(rows.constraints):
                excess, what = signed_excess(c)
                flat = excess.ravel(order="F")
                k = int(np.argmax(flat))
                label = f"{rows.name}[{i}]" if several else rows.name
                where = label + (
                    f"[{', '.join(str(int(j)) for j in np.unravel_index(k, excess.shape, order='F'))}]"
                    if excess.size > 1
                    else ""
                )
                w.offer(
                    float(flat[k]),
                    f"{where}: {what} = {flat[k]:+.3g} at the plan ({', '.join(rows.segments)})",
                    rows.robots,
                    where,
                )
            out.append(w.check())
        return out
    finally:
        variable.value = old


def plan_variables(solution: Solution) -> np.ndarray:
    """The NLP variables v rebuilt from the plan's spline pieces, placed by (robot, segment) name.

    Raises
    ------
    ValueError
        If the solution has no model's terms (:attr:`ntgdsl.transcription.transcription.Transcription.user`)
        to place them by, or its pieces do not cover the model's variables.
    """
    user = solution.transcription.user
    if user is None:
        raise ValueError("the solution's transcription has no user terms: no model's variables to rebuild")
    v = np.full(user.n, np.nan)
    for ri, robot in enumerate(solution.mission.robots):
        for name, _start, duration, cx, cy in solution.spline_pieces(ri):
            cols = user.columns[(robot.name, name)]
            v[cols.x], v[cols.y], v[cols.T] = cx, cy, duration
    if np.isnan(v).any():
        raise ValueError("the plan's spline pieces do not cover the model's variables")
    return v


def signed_excess(c: Any) -> tuple[np.ndarray, str]:
    """CVXPY's value of a constraint's excess at the variables' values, elementwise (positive: violated), and
    what it is: ``lhs - rhs`` for ``lhs <= rhs`` (negative: the room left), ``|lhs - rhs|`` for ``lhs == rhs``.

    ``c`` is a CVXPY constraint (``Equality``, ``Zero``, ``NonNeg``, ``Inequality`` or ``NonPos``; CVXPY has no
    type hints, and this module does not import it)."""
    kind = type(c).__name__
    if kind in ("Equality", "Zero"):
        e = c.expr if kind == "Equality" else c.args[0]
        return np.atleast_1d(np.abs(np.asarray(e.value, dtype=float))), "|lhs - rhs|"
    if kind == "NonNeg":
        return np.atleast_1d(-np.asarray(c.args[0].value, dtype=float)), "-expr"
    e = c.expr if kind == "Inequality" else c.args[0]
    return np.atleast_1d(np.asarray(e.value, dtype=float)), "lhs - rhs"
