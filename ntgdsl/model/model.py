r"""The Python modeling API: a mission's NLP variables as CVXPY expressions, user terms added to the SQP.

:class:`Model` exposes the transcription of a mission (:mod:`ntgdsl.transcription.transcription`) as CVXPY
expressions affine in its variables v (every segment's B-spline coefficients [m] and durations
[s]): positions, tau-derivatives and control points of a segment's flat output, a segment's
duration, start and end times. Constraints and costs written with them are compiled once, when
added (:mod:`ntgdsl.model.compile`), into linear rows and a quadratic cost over ntg's variable
layout; :meth:`Model.solve` plans the mission with them, the SQP holding the rows exactly and hard
in every QP and the cost in its exact Hessian, and the independent checker reports every user
constraint by its name (``user:<name>``, :mod:`ntgdsl.verify.user`).

Taken: affine equalities and inequalities (elementwise), affine or convex quadratic scalar costs.
Refused, with the reason: non-DCP terms, cone constraints, convex terms that are not quadratic
(norms, ``abs``, ``max``), convex quadratic constraints, parameters and foreign variables.

Example (a corridor for one transit, a cost on one action's length)::

    import numpy as np
    import ntgdsl

    model = ntgdsl.Model(ntgdsl.load_mission("missions/lian_murray_2003.toml"))
    p = model.position("uav3", "to_strike_c", np.linspace(0.0, 0.5, 11))   # (11, 2) [m]
    model.add_constraint(p[:, 0] <= 60.0, name="valley")
    model.add_cost(0.5 * (model.duration("uav1", "look_b") - 5.0) ** 2)
    solution = model.solve()
"""

from __future__ import annotations

import os
from collections.abc import Callable, Iterable
from typing import Any

import cvxpy as cp
import numpy as np
import scipy.sparse as sp

from ntgdsl.errors import ModelError
from ntgdsl.mission import Mission
from ntgdsl.mission.loading import as_mission
from ntgdsl.model.compile import compile_constraint, compile_cost
from ntgdsl.solution.solution import Solution
from ntgdsl.sqp.result import Iteration
from ntgdsl.temporal.network import check_temporal
from ntgdsl.transcription.bspline import spline_basis
from ntgdsl.transcription.transcription import Layout, Transcription, transcribe
from ntgdsl.transcription.user_terms import QuadraticCost, UserRows, UserTerms


class Model:
    """The NLP of one mission as CVXPY expressions, with constraints and costs added in Python.

    Parameters
    ----------
    mission
        A mission, loaded (:func:`ntgdsl.load_mission`) or built from the pydantic models of
        :mod:`ntgdsl.mission`; it is validated here.

    Raises
    ------
    MissionError
        The mission is invalid (every problem is listed).
    TemporalInconsistency
        Its timing statements contradict each other.

    Attributes
    ----------
    mission
        The mission.
    variable
        The CVXPY variable of all NLP variables v, in ntg's layout (each segment's x then y
        coefficients [m], then every duration [s]); every expression of the model is affine in it.
    """

    def __init__(self, mission: Mission | str | os.PathLike[str]) -> None:
        mission = as_mission(mission, "ntgdsl.Model")
        self.mission = mission
        self.network = check_temporal(mission)
        sp_ = mission.spline
        self.basis = spline_basis(sp_.order, sp_.intervals, sp_.smoothness)
        self.timeline = self.network.timeline
        self.layout = Layout(self.basis.n_coefficients, self.timeline.n_segments)
        self.variable = cp.Variable(self.layout.n, name="v")
        self._gid: dict[str, dict[str, int]] = {r.name: {} for r in mission.robots}
        for s in self.timeline.segments:
            self._gid[s.robot][s.name] = s.gid
        columns = {(s.robot, s.name): self.layout.cols(s.gid) for s in self.timeline.segments}
        self._user = UserTerms(self.variable, columns, self.layout.n)
        self._cost_names: list[str] = []

    # ------------------------------------------------------------------ names
    @property
    def robots(self) -> list[str]:
        """The robots' names, in mission order."""
        return [r.name for r in self.mission.robots]

    def segments(self, robot: str) -> list[str]:
        """A robot's segments in timeline order: ``to_<activity>`` (transit), ``<activity>`` (action), …

        Raises
        ------
        ModelError
            Unknown robot (the message lists the robots).
        """
        return list(self._robot(robot))

    def _robot(self, robot: str) -> dict[str, int]:
        if robot not in self._gid:
            raise ModelError(f"unknown robot {robot!r} (robots: {', '.join(self._gid)})")
        return self._gid[robot]

    def _segment(self, robot: str, segment: str) -> int:
        segs = self._robot(robot)
        if segment not in segs:
            raise ModelError(f"unknown segment {segment!r} of robot {robot!r} (its segments: {', '.join(segs)})")
        return segs[segment]

    # ------------------------------------------------------------------ expressions
    def position(self, robot: str, segment: str, tau: Any) -> cp.Expression:
        """Position z(tau) [m] of a robot on one of its segments, at rescaled times tau in [0, 1].

        Parameters
        ----------
        robot, segment
            Names as in the plan (``uav1``, ``to_look_b`` / ``look_b``).
        tau
            A number or 1-D array of rescaled times in [0, 1] (tau = (t - start) / duration).

        Returns
        -------
        cvxpy.Expression
            (len(tau), 2): row k is the position (x, y) [m] at tau[k]; affine in the coefficients.
        """
        return self.derivative(robot, segment, tau, 0)

    def derivative(self, robot: str, segment: str, tau: Any, order: int = 1) -> cp.Expression:
        """The tau-derivative d^k z / dtau^k [m] at rescaled times tau, not scaled by the duration.

        In physical time the k-th derivative is this divided by T^k (T: :meth:`duration`), which is not
        affine; a bound such as |dx/dt| <= v_max is affine as ``-v_max T <= dx/dtau <= v_max T``.

        Returns
        -------
        cvxpy.Expression
            (len(tau), 2), affine in the coefficients.

        Raises
        ------
        ModelError
            Unknown robot or segment, tau outside [0, 1], or an order outside [0, k - 1].
        """
        g = self._segment(robot, segment)
        k = self.basis.order
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order < k:
            raise ModelError(
                f"order must be an integer in [0, {k - 1}] (the splines have order k = {k}; higher "
                f"derivatives vanish), got {order!r}"
            )
        return self._curve(g, self.basis.collocation_dense(self._tau(tau), int(order)))

    def control_points(self, robot: str, segment: str, order: int = 0) -> cp.Expression:
        """The B-spline coefficients of d^k z / dtau^k on a segment [m]: (p - k, 2), affine.

        The curve (or its k-th tau-derivative) lies in the convex hull of these points, so an affine
        inequality on all of them holds at every instant of the segment, not only at sampled tau.
        """
        g = self._segment(robot, segment)
        k = self.basis.order
        if isinstance(order, bool) or not isinstance(order, (int, np.integer)) or not 0 <= order < k:
            raise ModelError(
                f"order must be an integer in [0, {k - 1}] (the splines have order k = {k}), got {order!r}"
            )
        return self._curve(g, self.basis.derivative_control_map(int(order)).toarray())

    def duration(self, robot: str, segment: str) -> cp.Expression:
        """The segment's duration T [s] (a scalar variable of the NLP)."""
        return self.variable[self.layout.T(self._segment(robot, segment))]

    def start(self, robot: str, segment: str) -> cp.Expression:
        """When the segment starts [s]: the sum of the robot's earlier durations (0 for its first segment)."""
        g = self._segment(robot, segment)
        s = self.timeline.segments[g]
        return self._time(self.timeline.robot_segments[s.robot_index][: s.index])

    def end(self, robot: str, segment: str) -> cp.Expression:
        """When the segment ends [s]: the sum of the robot's durations up to and including it."""
        g = self._segment(robot, segment)
        s = self.timeline.segments[g]
        return self._time(self.timeline.robot_segments[s.robot_index][: s.index + 1])

    def _tau(self, tau: Any) -> np.ndarray:
        t = np.atleast_1d(np.asarray(tau, dtype=float))
        if t.ndim != 1 or not len(t):
            raise ModelError(
                f"tau must be a number or a non-empty 1-D array of rescaled times in [0, 1], got shape {t.shape}"
            )
        bad = t[~(np.isfinite(t) & (t >= 0.0) & (t <= 1.0))]
        if len(bad):
            raise ModelError(
                f"tau must lie in [0, 1] (rescaled time on the segment), got {', '.join(f'{x:g}' for x in bad[:5])}"
            )
        return t

    def _curve(self, g: int, B: np.ndarray) -> cp.Expression:
        """(K, 2) expression whose row k is B[k] applied to segment g's x and y coefficients."""
        c = self.layout.cols(g)
        K, p = B.shape
        r, j = np.nonzero(B)
        S = sp.csr_matrix(
            (np.concatenate([B[r, j], B[r, j]]), (np.concatenate([r, r + K]), np.concatenate([c.x[j], c.y[j]]))),
            shape=(2 * K, self.layout.n),
        )
        return cp.reshape(S @ self.variable, (K, 2), order="F")

    def _time(self, gids: Iterable[int]) -> cp.Expression:
        cols = [self.layout.T(g) for g in gids]
        if not cols:
            return cp.Constant(0.0)
        row = np.zeros(self.layout.n)
        row[cols] = 1.0
        return row @ self.variable

    def __repr__(self) -> str:
        names = ", ".join(c.name for c in self._user.constraints) or "none"
        costs = ", ".join(self._cost_names) or "none"
        text = f"Model({self.mission.name!r}, {len(self.mission.robots)} robots, constraints: {names}, costs: {costs})"
        return text if len(text) < 200 else text[:195] + "...)"

    # ------------------------------------------------------------------ user terms
    @property
    def constraints(self) -> list[UserRows]:
        """The user constraints added so far, compiled (name, rows, bounds, the CVXPY constraints)."""
        return list(self._user.constraints)

    @property
    def cost(self) -> QuadraticCost | None:
        """The sum of the user costs added so far, compiled (None: none)."""
        return self._user.cost

    def add_constraint(self, constraint: Any, name: str | None = None) -> UserRows:
        """Add a constraint (or a list of them, under one name), compiled now into exact linear rows.

        Parameters
        ----------
        constraint
            A CVXPY constraint between expressions of this model: ``a <= b``, ``a >= b`` or ``a == b``,
            both sides affine (elementwise for arrays); or a list of such constraints.
        name
            How the plan's checks and row labels name it (``user:<name>``); default ``constraint_<i>``.

        Returns
        -------
        UserRows
            The compiled rows.

        Raises
        ------
        ModelError
            The name is taken or empty, or a constraint is not affine in this model's expressions
            (non-DCP, a cone, a norm, a convex quadratic: the message says why).
        """
        name = self._name(name, f"constraint_{len(self._user.constraints)}", [c.name for c in self._user.constraints])
        items = list(constraint) if isinstance(constraint, (list, tuple)) else [constraint]
        if not items:
            raise ModelError(f"{name}: no constraint given (an empty list)")
        parts = [
            compile_constraint(c, self.variable, name if len(items) == 1 else f"{name}[{i}]")
            for i, c in enumerate(items)
        ]
        A = sp.vstack([p[0] for p in parts], format="csr")
        robots, segments = self._owners(A)
        rows = UserRows(
            name,
            A,
            np.concatenate([p[1] for p in parts]),
            np.concatenate([p[2] for p in parts]),
            tuple(e for p in parts for e in p[3]),
            robots,
            segments,
            tuple(items),
        )
        self._user.constraints.append(rows)
        return rows

    def add_cost(self, expr: Any, name: str | None = None) -> QuadraticCost:
        """Add an affine or convex quadratic scalar cost to the mission's (same units as its cost).

        Parameters
        ----------
        expr
            A scalar CVXPY expression of this model, DCP convex and quadratic (``sum_squares``, ``square``,
            ``quad_form`` of affine expressions, plus affine terms).
        name
            For messages; default ``cost_<i>``.

        Returns
        -------
        QuadraticCost
            The compiled term ``0.5 v'Pv + q'v + r``.

        Raises
        ------
        ModelError
            Not scalar, not DCP, concave, or convex but not quadratic (norms, abs, max, huber).
        """
        name = self._name(name, f"cost_{len(self._cost_names)}", self._cost_names)
        term = compile_cost(expr, self.variable, name)
        self._cost_names.append(name)
        self._user.cost = term if self._user.cost is None else self._user.cost + term
        return term

    def _name(self, name: str | None, default: str, taken: list[str]) -> str:
        if name is None:
            return default
        if not isinstance(name, str) or not name.strip():
            raise ModelError(f"a name must be a non-empty string, got {name!r}")
        if name in taken:
            raise ModelError(f"the name {name!r} is taken (names so far: {', '.join(taken)})")
        return name

    def _owners(self, A: sp.csr_matrix) -> tuple[tuple[str, ...], tuple[str, ...]]:
        """The robots (mission order) and segments (``robot.segment``) whose variables rows A use."""
        cols = np.unique(A.indices)
        L = self.layout
        start = L.T_slice.start
        gids = sorted({int(c // (2 * L.p)) if c < start else int(c - start) for c in cols})
        segs = [self.timeline.segments[g] for g in gids]
        robots = tuple(r for r in self.robots if any(s.robot == r for s in segs))
        return robots, tuple(f"{s.robot}.{s.name}" for s in segs)

    # ------------------------------------------------------------------ solving
    def user_terms(self) -> UserTerms:
        """A snapshot of the compiled user terms (what :meth:`solve` adds to the mission's NLP)."""
        u = self._user
        return UserTerms(u.variable, u.columns, u.n, list(u.constraints), u.cost)

    def transcription(self) -> Transcription:
        """The mission's NLP with the user terms (rows ``user:<name>`` in ``A``, the cost in ``cost``)."""
        return transcribe(self.mission, self.network, self.user_terms())

    def solve(self, backend: str | None = None, on_iteration: Callable[[Iteration], None] | None = None) -> Solution:
        """Plan the mission with the user terms (:func:`ntgdsl.solve`; MCAP, plot, verify work as for any plan).

        Parameters
        ----------
        backend
            QP backend name; default: the mission's ``[solver] backend``.
        on_iteration
            Called with each SQP iteration as it ends.
        """
        from ntgdsl.solve import solve

        return solve(self.mission, backend, on_iteration, user=self.user_terms())
