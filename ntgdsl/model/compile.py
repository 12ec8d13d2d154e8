r"""CVXPY terms -> linear rows and quadratic costs over ntg's variable layout, or a clear refusal.

What is taken, and how:

* **Affine constraints** (``==``, ``<=``, ``>=`` between affine expressions, elementwise): an
  affine map :math:`e(v) = J v + b` is exactly its value and Jacobian at any point, so ``b`` is
  CVXPY's value at v = 0 and ``J`` CVXPY's own gradient (:attr:`cvxpy.Expression.grad`, which
  CVXPY computes by its coefficient extraction of affine atoms). Rows ``J v <= -b`` (or ``== -b``).
* **Affine or convex quadratic costs** (scalar, DCP convex, :meth:`~cvxpy.Expression.is_quadratic`):
  :math:`f(v) = \tfrac12 v^T P v + q^T v + r` has the affine gradient ``P v + q``; ``r`` and ``q``
  are the value and gradient at 0, and column j of P is the gradient at the unit vector e_j minus q,
  for every j the gradient depends on (found from two random points: the support of ``P x``).

Why not :meth:`cvxpy.Problem.get_problem_data`: its QP form is over CVXPY's own variable vector,
with auxiliary variables (a ``sum_squares`` becomes a new variable tied by equality rows) in an
order that CVXPY chooses, and the map back to the user's variable is not public API. Value and
gradient are public, exact for these terms, and need no solver.

Every compiled term is then compared with CVXPY's own evaluation of the expression at random points
(:func:`_self_check`); a term that CVXPY calls quadratic but is only piecewise so (``huber``) fails
that comparison and is refused.

Refused, with the reason: anything that is not DCP (a product of two expressions of the model);
cone constraints (SOC, PSD, exponential); convex terms that are not quadratic (norms, ``abs``,
``max``: CVXPY would need cones or auxiliary variables); convex quadratic *constraints* (see
:data:`QUADRATIC_CONSTRAINT_REASON`); parameters, other variables, and constant terms.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ntgdsl.errors import ModelError
from ntgdsl.transcription.user_terms import QuadraticCost

QUADRATIC_CONSTRAINT_REASON = (
    "a convex quadratic constraint is not supported: user constraints are kept as exact, hard linear rows in "
    "every QP, while a quadratic one would have to be linearized at each iterate (its tangent plane, an outer "
    "approximation that lets every step cut into it) and given a scale in metres for the SQP's feasibility "
    "test; write it as affine constraints instead, e.g. a disc as its inscribed polygon on the control points "
    "(Model.control_points: by the convex-hull property it then holds at every instant)"
)
"""Why :func:`compile_constraint` refuses convex quadratic inequalities."""

_QUADRATIC_ATOMS = {"quad_over_lin", "power", "QuadForm", "SymbolicQuadForm", "quad_form"}
_SELF_CHECK_RTOL = 1e-8


def compile_constraint(
    constraint: Any, variable: cp.Variable, label: str
) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray, list[str]]:
    """One CVXPY constraint as rows ``lower <= A v <= upper``.

    Parameters
    ----------
    constraint
        ``expr <= expr``, ``expr >= expr``, ``expr == expr`` (or CVXPY's ``NonPos``, ``NonNeg``, ``Zero``)
        between expressions affine in ``variable``.
    variable
        The model's variable (the NLP variables v).
    label
        How the constraint is named in messages and row labels, e.g. ``"bridge"`` or ``"bridge[1]"``.

    Returns
    -------
    A, lower, upper, elements
        (m, n) rows, their bounds, and each row's element of the expression (``"label[i, j]"``).

    Raises
    ------
    ModelError
        The constraint is not affine (the message says why), or not built from the model's expressions.
    """
    if not isinstance(constraint, cp.constraints.constraint.Constraint):
        raise ModelError(
            f"{label}: expected a CVXPY constraint (expr <= b, expr >= b or expr == b), got {_describe(constraint)}"
        )
    _check_leaves(constraint, variable, label)
    equality = isinstance(constraint, (cp.constraints.Equality, cp.constraints.Zero))
    if isinstance(constraint, (cp.constraints.Inequality, cp.constraints.Equality)):
        lhs, rhs = constraint.args
        expr = constraint.expr  # lhs - rhs, <= 0 or == 0
    elif isinstance(constraint, (cp.constraints.NonPos, cp.constraints.Zero)):
        lhs, rhs = constraint.args[0], cp.Constant(0.0)
        expr = constraint.args[0]
    elif isinstance(constraint, cp.constraints.NonNeg):
        lhs, rhs = cp.Constant(0.0), constraint.args[0]
        expr = -constraint.args[0]
    else:
        raise ModelError(
            f"{label}: {type(constraint).__name__} constraints are not supported: ntg's SQP takes affine "
            "equalities and inequalities as exact linear rows, not cone constraints (SOC, PSD, "
            "exponential, power cones)"
        )
    op = "==" if equality else "<="
    if expr.is_constant():
        raise ModelError(
            f"{label}: the constraint does not depend on the model's variables (a constant {op} a constant)"
        )
    if not expr.is_affine():
        raise ModelError(f"{label}: {_why_not_affine(constraint, lhs, rhs, equality)}")
    J, b = affine_map(expr, variable)
    constant = np.flatnonzero(np.diff(J.indptr) == 0)
    elements = _element_names(expr.shape, label)
    if len(constant):
        raise ModelError(
            f"{label}: element{'s' * (len(constant) > 1)} {', '.join(elements[i] for i in constant[:5])} "
            "of the constraint do not depend on the model's variables (a constant row)"
        )
    if not np.all(np.isfinite(b)):
        raise ModelError(f"{label}: the constraint's constants must be finite numbers")
    _self_check(expr, variable, lambda x: J @ x + b, label)
    upper = -b
    lower = upper.copy() if equality else np.full(len(b), -np.inf)
    return J, lower, upper, elements


def compile_cost(expr: Any, variable: cp.Variable, label: str = "cost") -> QuadraticCost:
    r"""An affine or convex quadratic scalar CVXPY expression as :math:`\tfrac12 v^T P v + q^T v + r`.

    Raises
    ------
    ModelError
        Not a scalar CVXPY expression of the model's variables, not DCP, concave, or convex but not
        quadratic (the message says why).
    """
    if not isinstance(expr, cp.Expression):
        raise ModelError(
            f"{label}: expected a CVXPY expression built from the model's expressions, got {_describe(expr)}"
        )
    _check_leaves(expr, variable, label)
    if expr.size != 1:
        raise ModelError(
            f"{label}: a cost must be a scalar, got an expression of shape {expr.shape} (sum it, e.g. "
            "cp.sum(...) or cp.sum_squares(...))"
        )
    if expr.is_constant():
        raise ModelError(f"{label}: the cost does not depend on the model's variables (a constant moves no optimum)")
    if not expr.is_dcp():
        raise ModelError(
            f"{label}: not DCP: CVXPY cannot tell the cost's curvature ({expr.curvature}), e.g. a product "
            "of two expressions of the model (position * duration); ntg takes affine or convex quadratic "
            "costs"
        )
    if not expr.is_convex():
        raise ModelError(
            f"{label}: the cost is {expr.curvature.lower()}: ntg minimizes, and a concave term has no "
            "minimum in a convex QP; add_cost takes affine or convex quadratic costs"
        )
    if not expr.is_quadratic():
        raise ModelError(f"{label}: {_not_quadratic(expr)}")
    n = variable.size
    with _at(variable, np.zeros(n)):
        r = float(np.asarray(expr.value, dtype=float).ravel()[0])
        q = _gradient(expr, variable)
    rng = np.random.default_rng(0)
    support = set()
    for _ in range(2):
        x = rng.standard_normal(n)
        with _at(variable, x):
            support |= set(np.flatnonzero(np.abs(_gradient(expr, variable) - q) > 0).tolist())
    rows, cols, vals = [], [], []
    for j in sorted(support):
        e = np.zeros(n)
        e[j] = 1.0
        with _at(variable, e):
            col = _gradient(expr, variable) - q
        nz = np.flatnonzero(col)
        rows.append(nz)
        cols.append(np.full(len(nz), j))
        vals.append(col[nz])
    P = sp.csc_matrix(
        (
            np.concatenate(vals) if vals else np.zeros(0),
            (np.concatenate(rows) if rows else np.zeros(0, int), np.concatenate(cols) if cols else np.zeros(0, int)),
        ),
        shape=(n, n),
    )
    P = sp.csc_matrix(0.5 * (P + P.T))
    P.eliminate_zeros()
    cost = QuadraticCost(P, q, r)
    _self_check(expr, variable, lambda x: np.array([cost.value(x)]), label)
    return cost


def affine_map(expr: cp.Expression, variable: cp.Variable) -> tuple[sp.csr_matrix, np.ndarray]:
    """(J, b) with ``expr(v) = J v + b``, elements in column-major order (CVXPY's vectorization)."""
    n = variable.size
    with _at(variable, np.zeros(n)):
        b = np.asarray(expr.value, dtype=float).ravel(order="F")
        g = expr.grad.get(variable)
    J = sp.csr_matrix((b.size, n)) if g is None else sp.csr_matrix(sp.csc_matrix(g).T)
    J.sum_duplicates()
    J.eliminate_zeros()
    return J, b


# --------------------------------------------------------------------------- helpers


class _at:
    """Context: ``variable.value`` set to x, then put back."""

    def __init__(self, variable: cp.Variable, x: np.ndarray) -> None:
        self.variable, self.x = variable, x

    def __enter__(self) -> None:
        self.old = self.variable.value
        self.variable.value = self.x

    def __exit__(self, *exc: object) -> None:
        self.variable.value = self.old


def _gradient(expr: cp.Expression, variable: cp.Variable) -> np.ndarray:
    g = expr.grad.get(variable)
    return np.zeros(variable.size) if g is None else np.asarray(sp.csc_matrix(g).toarray()).ravel()


def _self_check(
    expr: cp.Expression, variable: cp.Variable, compiled: Callable[[np.ndarray], np.ndarray], label: str
) -> None:
    """The compiled form against CVXPY's own value of ``expr`` at random points of growing size, each with its
    mirror image (a piecewise term, such as huber, shows its other pieces at one of them)."""
    rng = np.random.default_rng(1)
    points = [s * rng.standard_normal(variable.size) for s in (1.0, 1e2, 1e4, 1e6)]
    for x in points + [-x for x in points]:
        with _at(variable, x):
            want = np.asarray(expr.value, dtype=float).ravel(order="F")
        got = np.asarray(compiled(x), dtype=float).ravel()
        if not np.allclose(
            got, want, rtol=_SELF_CHECK_RTOL, atol=_SELF_CHECK_RTOL * max(1.0, float(np.abs(want).max()))
        ):
            raise ModelError(
                f"{label}: CVXPY calls the term quadratic, but its values are not those of one quadratic "
                "(a piecewise quadratic such as huber, whose pieces need auxiliary variables); ntg takes "
                "affine or convex quadratic terms"
            )


def _check_leaves(obj: Any, variable: cp.Variable, label: str) -> None:
    others = [x for x in obj.variables() if x.id != variable.id]
    if others:
        raise ModelError(
            f"{label}: uses variable{'s' * (len(others) > 1)} {', '.join(sorted({x.name() for x in others}))} "
            "that are not this model's: build terms from Model.position, derivative, control_points, "
            "duration, start and end of the same Model (auxiliary variables are not supported)"
        )
    if obj.parameters():
        names = ", ".join(sorted({p.name() for p in obj.parameters()}))
        raise ModelError(
            f"{label}: uses CVXPY parameters ({names}): a term is compiled once, when added, so its "
            "data must be constants (numbers or numpy arrays)"
        )


def _why_not_affine(constraint: Any, lhs: cp.Expression, rhs: cp.Expression, equality: bool) -> str:
    if equality:
        return (
            f"an equality needs both sides affine, got {lhs.curvature.lower()} == {rhs.curvature.lower()} "
            "(the set where a nonlinear expression equals a value is not convex)"
        )
    expr = lhs - rhs
    if not constraint.is_dcp():
        return (
            f"not DCP: {lhs.curvature.lower()} <= {rhs.curvature.lower()} (DCP needs convex <= concave; a product "
            "of two expressions of the model, such as position * duration, has no known curvature)"
        )
    if expr.is_quadratic():
        return QUADRATIC_CONSTRAINT_REASON
    return _not_quadratic(expr, constraint=True)


def _not_quadratic(expr: cp.Expression, constraint: bool = False) -> str:
    atoms = sorted(
        {
            _atom_name(n)
            for n in _nodes(expr)
            if hasattr(n, "is_atom_affine") and not n.is_atom_affine() and type(n).__name__ not in _QUADRATIC_ATOMS
        }
    )
    what = f"it uses {', '.join(atoms)}" if atoms else "it is not quadratic"
    if constraint:
        hint = (
            "; write |e| <= t as the two affine constraints -t <= e, e <= t"
            if "abs" in atoms
            else "; only affine constraints are taken: write it with affine rows, e.g. a norm ball as its inscribed "
            "polygon on the control points (Model.control_points)"
        )
    else:
        hint = "; use sum_squares, square or quad_form for a quadratic"
    return (
        f"convex but not quadratic: {what}, which CVXPY represents with cones or auxiliary variables (SOC, "
        f"epigraph rows), while ntg's QP holds affine rows and a quadratic cost only{hint}"
    )


def _atom_name(node: Any) -> str:
    name = type(node).__name__
    return "norm" if name.lower().startswith(("pnorm", "norm")) else name


def _nodes(expr: Any) -> Iterator[Any]:
    yield expr
    for a in getattr(expr, "args", []):
        yield from _nodes(a)


def _element_names(shape: tuple[int, ...], label: str) -> list[str]:
    """Each element of an expression of ``shape``, in column-major order, as ``label[i, j]``."""
    if not shape:
        return [label]
    size = int(np.prod(shape))
    idx = np.unravel_index(np.arange(size), shape, order="F")
    return [f"{label}[{', '.join(str(int(i[k])) for i in idx)}]" for k in range(size)]


def _describe(obj: Any) -> str:
    if isinstance(obj, (bool, np.bool_)) or (isinstance(obj, np.ndarray) and obj.dtype == bool):
        return (
            f"{obj!r} (a comparison of two constants, e.g. numpy arrays: one side must be an expression of the model)"
        )
    return f"{type(obj).__name__} {obj!r}"[:200]
