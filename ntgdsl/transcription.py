r"""Transcription of a validated mission into one NLP over coefficients and durations.

Variables ``v``: for every segment g (see :mod:`ntgdsl.timeline`) the p x- and
p y-coefficients of its flat output, then all durations ``T`` [s]:

``v = [c_0^x, c_0^y, c_1^x, c_1^y, ..., T_0, ..., T_{G-1}]``.

The NLP is

.. math::

    \min_v \; \alpha_T \sum_g T_g^2 + \alpha_u \sum_g \frac{C_g^{x\,T} G C_g^x + C_g^{y\,T} G C_g^y}{T_g}
    \quad \text{s.t.} \quad l \le A v \le u, \quad c(v) \le 0

where the effort term is :math:`\int |dz/dt|^2 dt = \int_0^1 |z'(\tau)|^2 / T \, d\tau`
evaluated exactly with the Gram matrix G (:attr:`ntgdsl.bspline.SplineBasis.gram1`).
It is jointly convex in (C, T) for T > 0, so its exact Hessian is the SQP's
quadratic model. Linear rows: start positions, position continuity, model
rows (input bounds on derivative control points) and the temporal network.
Nonlinear rows ``c(v) <= 0`` come from the terms in :mod:`ntgdsl.terms`.

User terms of the Python modeling API (:class:`ntgdsl.model.Model`, compiled by CVXPY into
:class:`ntgdsl.user_terms.UserTerms`) enter as more of the same: their constraints as linear rows
built with the mission's own (label kind ``user:<name>``), their cost
:math:`\tfrac12 v^T P v + q^T v + r` added to the objective and to its exact Hessian.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass, field
from functools import cached_property, lru_cache
from typing import TYPE_CHECKING

import numpy as np
import scipy.sparse as sp

from ntgdsl.bspline import SplineBasis, spline_basis
from ntgdsl.dynamics import MODELS, LinearRows, SegmentColumns
from ntgdsl.hessian_pattern import HessianPattern, build_hessian_pattern, effort_pattern
from ntgdsl.mission import Mission
from ntgdsl.row_labels import RowLabels
from ntgdsl.temporal import TemporalNetwork, check_temporal
from ntgdsl.timeline import Timeline

if TYPE_CHECKING:
    from ntgdsl.dynamics.base import FlatModel
    from ntgdsl.mission_schema import Robot
    from ntgdsl.user_terms import QuadraticCost, UserTerms

log = logging.getLogger(__name__)


@lru_cache(maxsize=64)
def _segment_columns(p: int, n_segments: int) -> tuple[SegmentColumns, ...]:
    """:meth:`Layout.cols` of every segment, made once per layout shape (a re-solve every period asks again)."""
    out = []
    for g in range(n_segments):
        x, y = np.arange(2 * p * g, 2 * p * g + p), np.arange(2 * p * g + p, 2 * p * (g + 1))
        x.flags.writeable = y.flags.writeable = False
        out.append(SegmentColumns(x, y, n_segments * 2 * p + g))
    return tuple(out)


@dataclass
class Layout:
    """Where each segment's variables are in ``v``."""

    p: int
    n_segments: int

    @property
    def n(self) -> int:
        """Number of NLP variables."""
        return self.n_segments * (2 * self.p + 1)

    def cols(self, g: int) -> SegmentColumns:
        """Columns of segment g (shared, read only)."""
        return _segment_columns(self.p, self.n_segments)[g]

    def T(self, g: int) -> int:
        """Column of the duration of segment g."""
        return self.n_segments * 2 * self.p + g

    @property
    def T_slice(self) -> slice:
        """Slice of all durations in ``v``."""
        return slice(self.n_segments * 2 * self.p, self.n)

    def coefficients(self, v: np.ndarray) -> np.ndarray:
        """(G, 2, p) coefficients of all segments."""
        return v[: self.n_segments * 2 * self.p].reshape(self.n_segments, 2, self.p)


@dataclass
class Transcription:
    """The NLP of one mission: layout, cost, linear rows; nonlinear terms live in :mod:`ntgdsl.terms`."""

    mission: Mission
    network: TemporalNetwork
    basis: SplineBasis
    layout: Layout
    A: sp.csr_matrix
    lower: np.ndarray
    upper: np.ndarray
    labels: RowLabels
    terms: list = field(default_factory=list)
    speed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Speed bound of each robot [m/s]."""
    reference_durations: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Segment durations of the initial guess [s] (a re-solve's: those of the problem it continues): fixed scales
    that express nonlinear rows in metres."""
    user: UserTerms | None = None
    """Terms added in Python (:class:`ntgdsl.model.Model`): their rows are in ``A``, their cost in :meth:`cost`."""
    elapsed: np.ndarray = field(default_factory=lambda: np.zeros(0))
    """Per segment, time it had already run before t = 0 [s] (a re-solve from mid-mission, :mod:`ntgdsl.replan`):
    the time cost is on the whole duration, ``alpha_T (elapsed + T)^2``; empty: none."""
    guess_paths: dict[int, list[np.ndarray]] | None = None
    """Transit polylines of the initial guess [m], per segment id (:mod:`ntgdsl.initial_guess`; kept once made:
    the guess's durations and its coefficients both follow them)."""
    _pieces: tuple[np.ndarray, np.ndarray] | None = field(default=None, init=False, repr=False, compare=False)

    @cached_property
    def length_scale(self) -> float:
        """The mission's length [m] (:attr:`ntgdsl.mission.Mission.length_scale`; a median over its legs, read by
        every term's screen: computed once)."""
        return self.mission.length_scale

    @property
    def timeline(self) -> Timeline:
        """Segments and time points."""
        return self.network.timeline

    # ------------------------------------------------------------------ cost
    def cost(self, v: np.ndarray) -> float:
        """Objective value."""
        C = self.layout.coefficients(v)
        T = v[self.layout.T_slice]
        G = self.basis.gram1
        quad = np.einsum("gap,pq,gaq->g", C, G, C)
        w = self.mission.cost
        extra = self._user_cost.value(v) if self._user_cost is not None else 0.0
        return float(w.time * np.sum(self._whole(T)**2) + w.effort * np.sum(quad / T)) + extra

    @property
    def _user_cost(self) -> QuadraticCost | None:
        return self.user.cost if self.user is not None else None

    def _whole(self, T: np.ndarray) -> np.ndarray:
        """Whole segment durations [s]: T plus :attr:`elapsed`."""
        return T + self.elapsed if len(self.elapsed) else T

    def cost_derivatives(self, v: np.ndarray) -> tuple[float, np.ndarray, sp.csc_matrix]:
        """Cost, gradient and (exact, positive semidefinite) Hessian, upper triangle CSC.

        The Hessian's sparsity pattern is the same at every v (dense blocks per segment).
        """
        L, p = self.layout, self.basis.n_coefficients
        C = L.coefficients(v)
        T = v[L.T_slice]
        G = self.basis.gram1
        aT, au = self.mission.cost.time, self.mission.cost.effort
        GC = np.einsum("pq,gaq->gap", G, C)  # (G, 2, p)
        quad = np.einsum("gap,gap->g", C, GC)
        f = float(aT * np.sum(self._whole(T)**2) + au * np.sum(quad / T))
        grad = np.empty(L.n)
        grad[: L.n_segments * 2 * p] = (2 * au * GC / T[:, None, None]).ravel()
        grad[L.T_slice] = 2 * aT * self._whole(T) - au * quad / T**2
        if self._user_cost is not None:
            f += self._user_cost.value(v)
            grad += self._user_cost.gradient(v)
        # per segment block over [cx, cy, T]: [[2G/T, 0, -2Gcx/T^2], [0, 2G/T, -2Gcy/T^2], [., ., 2aT + 2q/T^3]]
        hp = self._hess_pattern()
        vals = np.zeros(hp.H.nnz)
        vals[hp.cc] = (2 * au * G[hp.pq[0], hp.pq[1]] / T[hp.cc_g])
        vals[hp.cT] = -2 * au * GC.reshape(L.n_segments, 2 * p)[hp.cT_g, hp.cT_i] / T[hp.cT_g] ** 2
        vals[hp.TT] = 2 * aT + 2 * au * quad / T**3
        if hp.user_val is not None:
            vals[hp.user] += hp.user_val  # the user's P on the same fixed pattern
        H = sp.csc_matrix((vals, hp.H.indices.copy(), hp.H.indptr.copy()), shape=hp.H.shape)
        return f, grad, H

    @property
    def hessian_pattern(self) -> sp.csc_matrix:
        """The (fixed) sparsity pattern of :meth:`cost_derivatives`' Hessian, upper triangle CSC, sorted indices."""
        return self._hess_pattern().H

    def _hess_pattern(self) -> HessianPattern:
        if not hasattr(self, "_H"):
            L, p = self.layout, self.basis.n_coefficients
            self._H = (effort_pattern(L.n_segments, p) if self._user_cost is None
                       else build_hessian_pattern(L.n_segments, p, self._user_cost.upper))
        return self._H

    # ------------------------------------------------------------------ evaluation
    def positions(self, v: np.ndarray, robot_index: int, t: np.ndarray) -> dict[str, np.ndarray]:
        """Position of a robot at absolute times ``t`` [s] and what it depends on.

        Returns a dict with ``p`` (K, 2) [m], ``dp`` (K, 2) tau-derivative [m], ``seg`` (K,)
        gid of the segment (the last one when parked), ``local`` (K,) its index among the robot's
        segments, ``tau`` (K,), ``parked`` (K,) bool (after the robot's last segment it stays at its
        final position), ``T`` and ``gids``: the robot's durations [s] and segment ids.
        """
        return self.positions_all(v, t, [robot_index])[0]

    def positions_all(self, v: np.ndarray, t: np.ndarray, robots: list[int] | None = None) -> list[dict[str, np.ndarray]]:
        """:meth:`positions` of several robots (all by default) at the same times, in one evaluation."""
        L = self.layout
        robots = range(len(self.mission.robots)) if robots is None else robots
        t = np.asarray(t, dtype=float)
        Tall = v[L.T_slice]
        out, segs, taus = [], [], []
        for r in robots:
            gids = np.asarray(self.timeline.robot_segments[r])
            T = Tall[gids]
            b = np.concatenate([[0.0], np.cumsum(T)])
            k = np.minimum(np.maximum(np.searchsorted(b, t, side="right") - 1, 0), len(gids) - 1)
            parked = t >= b[-1]
            tau = np.minimum(np.maximum(np.where(parked, 1.0, (t - b[k]) / T[k]), 0.0), 1.0)
            out.append({"seg": gids[k], "local": k, "tau": tau, "parked": parked, "T": T, "gids": gids})
            segs.append(gids[k])
            taus.append(tau)
        pieces = self.curve_pieces(v)
        pos, dp = self.basis.evaluate_pieces(pieces, np.concatenate(segs), np.concatenate(taus))
        for i, info in enumerate(out):
            info["p"] = pos[i * len(t):(i + 1) * len(t)]
            info["dp"] = dp[i * len(t):(i + 1) * len(t)]
            info["dp"][info["parked"]] = 0.0
        return out

    def curve_pieces(self, v: np.ndarray) -> np.ndarray:
        """Every segment's curves at v as polynomial pieces, (G, 2, l, k) (:meth:`SplineBasis.curve_pieces`); the
        last v's are kept (the terms evaluate one iterate several times)."""
        if self._pieces is None or not np.array_equal(self._pieces[0], v):
            self._pieces = (v.copy(), self.basis.curve_pieces(self.layout.coefficients(v)))
        return self._pieces[1]

    def linear_violation(self, v: np.ndarray) -> float:
        """Largest violation of the linear rows."""
        Av = self.A @ v
        return float(max(np.max(self.lower - Av, initial=0.0), np.max(Av - self.upper, initial=0.0)))

    def durations(self, v: np.ndarray) -> np.ndarray:
        """Segment durations [s]."""
        return v[self.layout.T_slice].copy()


@dataclass
class _Proxy:
    """What :func:`ntgdsl.terms.formation.formation_segments` needs, before the Transcription exists."""

    mission: Mission
    timeline: Timeline


@lru_cache(maxsize=16)
def polygon_slabs(facets: int) -> tuple[np.ndarray, bool]:
    """Facet normals of the regular ``facets``-gon with a facet facing +x, as rows for ``n . z <= a``.

    An even polygon is the intersection of ``facets / 2`` slabs ``-a <= n . z <= a``: one two-sided
    row per opposite pair (half the rows). The slab along x (and, when 4 divides ``facets``, the one
    along y) has a single nonzero, which the SQP turns into variable bounds. Returns (normals (k, 2),
    whether each row is a two-sided slab).
    """
    two_sided = facets % 2 == 0
    k = facets // 2 if two_sided else facets
    ang = 2 * np.pi * np.arange(k) / facets
    normals = np.stack([np.cos(ang), np.sin(ang)], axis=1)
    normals[np.abs(normals) < 1e-12] = 0.0  # cos(pi/2) is 6e-17: make the axis slabs single-entry rows
    normals.flags.writeable = False  # shared (made once per facet count)
    return normals, two_sided


_TEMPLATES: dict[tuple, list[tuple]] = {}
""":func:`_segment_template` by (model, robot without its name, start and activities, basis, facets): a re-solve
every period transcribes the same robots again."""


def _segment_template(model: type[FlatModel], robot: Robot, basis: SplineBasis, facets: int) -> list[tuple]:
    """The model's rows of one segment of ``robot`` on template columns (x: 0..p-1, y: p..2p-1, T: 2p), as
    (row, col, val, lower, upper, kind, tau) blocks (shared: not to be written to)."""
    key = (model, robot.model_dump_json(exclude={"name", "start", "activities"}), basis.order, basis.intervals,
           basis.smoothness, facets)
    if key in _TEMPLATES:
        return _TEMPLATES[key]
    p = basis.n_coefficients
    rows = LinearRows()
    model.segment_constraints(robot, basis, SegmentColumns(np.arange(p), np.arange(p, 2 * p), 2 * p), rows, facets)
    starts = np.cumsum([0] + rows.count)
    out = [(r - s0, c, v, lo, hi, k, tau) for r, s0, c, v, lo, hi, k, tau
           in zip(rows.row, starts, rows.col, rows.val, rows.lower, rows.upper, rows.kind, rows.tau)]
    for block in out:
        for a in block[:5] + block[6:]:
            a.flags.writeable = False
    if len(_TEMPLATES) > 256:
        _TEMPLATES.clear()
    _TEMPLATES[key] = out
    return out


def transcribe(mission: Mission, network: TemporalNetwork | None = None, user: UserTerms | None = None, *,
               elapsed: np.ndarray | None = None, reference_durations: np.ndarray | None = None) -> Transcription:
    """Build the NLP of a validated, temporally consistent mission (no solver involved).

    Parameters
    ----------
    mission
        The mission.
    network
        Its temporal network (default :func:`~ntgdsl.temporal.check_temporal` of the mission).
    user
        Terms compiled by :class:`ntgdsl.model.Model` over this mission's variable layout; their
        constraints become linear rows like the mission's own (kind ``user:<name>``), their cost is added.
    elapsed
        Per segment, time it had already run before t = 0 [s] (:attr:`Transcription.elapsed`); default none.
    reference_durations
        Segment durations [s] that scale the nonlinear rows (:attr:`Transcription.reference_durations`);
        default those of the initial guess (a re-solve passes the old problem's).
    """
    from ntgdsl.terms import build_terms

    network = network or check_temporal(mission)
    tl = network.timeline
    sp_ = mission.spline
    basis = spline_basis(sp_.order, sp_.intervals, sp_.smoothness)
    p = basis.n_coefficients
    L = Layout(p, tl.n_segments)
    rows = LinearRows()
    labels = RowLabels()

    def label_block(kind: str, robot: str, seg: str, taus) -> None:
        labels.add(kind, (robot,), seg, taus)

    for ri, robot in enumerate(mission.robots):
        model = MODELS[robot.dynamics]
        gids = tl.robot_segments[ri]
        g_ = np.asarray(gids)
        G, names = len(gids), [tl.segments[g].name for g in gids]
        # the start: the first coefficient of x, then of y, of the first segment
        start = np.asarray(robot.start, dtype=float)
        rows.add(np.arange(2), 2 * p * g_[0] + np.array([0, p]), np.ones(2), start, start, "start", np.zeros(2))
        labels.add("start", (robot.name,), names[0], np.zeros(2))
        # continuity at every boundary between two segments: x row, then y row (last coefficient = next first)
        if G > 1:
            last, nxt = 2 * p * g_[:-1, None] + np.array([p - 1, 2 * p - 1]), 2 * p * g_[1:, None] + np.array([0, p])
            rows.add(np.repeat(np.arange(2 * (G - 1)), 2), np.stack([last, nxt], axis=2).ravel(),
                     np.tile([1.0, -1.0], 2 * (G - 1)), np.zeros(2 * (G - 1)), np.zeros(2 * (G - 1)), "continuity",
                     np.ones(2 * (G - 1)))
            labels.add("continuity", (robot.name,), [f"{a}->{b}" for a, b in zip(names[:-1], names[1:])], np.ones(2))
        # a segment's model rows depend on its columns only: built once on template columns, then moved onto
        # every segment of the robot at once (block by block: a block's rows for its first segment, its second, ...)
        template = _segment_template(model, robot, basis, mission.solver.region_facets)
        where = np.column_stack([2 * p * g_[:, None] + np.arange(2 * p), L.T(0) + g_])  # (G, 2p + 1): template -> v
        for row, col, val, lo, hi, kind, tau in template:
            nb = len(lo)
            rows.add((row[None, :] + nb * np.arange(G)[:, None]).ravel(), where[:, col].ravel(),
                     np.concatenate([val] * G), np.concatenate([lo] * G), np.concatenate([hi] * G), kind,
                     np.concatenate([tau] * G))
            labels.add(kind, (robot.name,), names, tau)
        nb = len(rows.kind)
        model.robot_constraints(robot, basis, [L.cols(g) for g in gids], rows)
        for kind, tau in zip(rows.kind[nb:], rows.tau[nb:]):
            label_block(kind, robot.name, "", tau)
    # target regions: every control point of an action segment inside the inscribed regular polygon
    # (facets' apothem = radius cos(pi / N)); by the convex-hull property the whole curve stays in the disc
    nf = mission.solver.region_facets
    normals, two_sided = polygon_slabs(nf)
    nn = len(normals)
    targets = {t.name: t for t in mission.targets}
    i_idx, f_idx = (x.ravel() for x in np.meshgrid(np.arange(p), np.arange(nn), indexing="ij"))  # row (i, f)
    nr = len(i_idx)
    slab_rows = np.concatenate([np.arange(nr), np.arange(nr)])
    slab_vals = np.concatenate([normals[f_idx, 0], normals[f_idx, 1]])
    for robot, gids in zip(mission.robots, tl.robot_segments):
        acts = [tl.segments[g] for g in gids if tl.segments[g].kind == "action"]
        if not acts:
            continue
        # row (i, f) of each action segment: n_f . (C_i - g) <= apothem (and >= -apothem for a slab of an even polygon)
        g_ = np.array([s.gid for s in acts])
        pos = np.array([targets[s.target].position for s in acts], dtype=float)
        apothem = np.array([targets[s.target].radius for s in acts]) * np.cos(np.pi / nf)
        mid = np.concatenate([normals[f_idx] @ q for q in pos])  # per segment, as the checker rounds it
        hi = mid + np.repeat(apothem, nr)
        lb = mid - np.repeat(apothem, nr) if two_sided else np.full(len(mid), -np.inf)
        cx = 2 * p * g_[:, None] + i_idx
        rows.add((slab_rows[None, :] + nr * np.arange(len(acts))[:, None]).ravel(),
                 np.concatenate([cx, cx + p], axis=1).ravel(), np.concatenate([slab_vals] * len(acts)), lb, hi,
                 "target_region", np.concatenate([basis.greville[i_idx]] * len(acts)))
        labels.add("target_region", (robot.name,), [s.name for s in acts], basis.greville[i_idx])
    # formations with fixed offsets: member curves are translates of the first member's (equal timing
    # from the temporal network), i.e. C_j - C_0 = o_j - o_0 on every coefficient, both axes
    from ntgdsl.terms.formation import formation_segments

    for f in mission.formations:
        segs = formation_segments(_Proxy(mission, tl), f)
        if f.max_distance is not None:
            # relative control points C_i,k - C_j,k inside the polygon inscribed in the d_max circle
            apothem = f.max_distance * np.cos(np.pi / nf)
            for a in range(len(f.robots)):
                for b in range(a + 1, len(f.robots)):
                    for ga, gb in zip(segs[a], segs[b]):
                        ca, cb = L.cols(ga), L.cols(gb)
                        r_ = np.tile(np.arange(nr), 4)
                        c_ = np.concatenate([ca.x[i_idx], cb.x[i_idx], ca.y[i_idx], cb.y[i_idx]])
                        v_ = np.concatenate([normals[f_idx, 0], -normals[f_idx, 0], normals[f_idx, 1], -normals[f_idx, 1]])
                        rows.add(r_, c_, v_, np.full(nr, -apothem if two_sided else -np.inf), np.full(nr, apothem),
                                 "formation_max_distance", basis.greville[i_idx])
                        label_block("formation_max_distance", f"{f.robots[a]}", tl.segments[ga].name, basis.greville[i_idx])
        if f.offsets is None:
            continue
        for j in range(1, len(f.robots)):
            for g0, gj in zip(segs[0], segs[j]):
                a, b = L.cols(g0), L.cols(gj)
                for ax, (c0, cj) in enumerate(((a.x, b.x), (a.y, b.y))):
                    off = f.offsets[j][ax] - f.offsets[0][ax]
                    rows.add(np.repeat(np.arange(p), 2), np.stack([cj, c0], axis=1).ravel(),
                             np.tile([1.0, -1.0], p), np.full(p, off), np.full(p, off), "formation_offset",
                             basis.greville)
                    label_block("formation_offset", f.robots[j], tl.segments[gj].name, basis.greville)
    # temporal network rows (on durations only)
    At, lt, ut, tlabels = network.rows()
    r_idx, c_idx = np.nonzero(At)
    rows.add(r_idx, L.T_slice.start + c_idx, At[r_idx, c_idx], lt, ut, "temporal", np.zeros(len(lt)))
    labels.add("temporal", (), "", details=list(tlabels))
    # user constraints (ntgdsl.Model), compiled by CVXPY over this layout: linear rows like all of the above
    if user is not None and user.n != L.n:
        raise ValueError(f"user terms over {user.n} variables, but the mission has {L.n}: built for another mission")
    for block in user.constraints if user is not None else ():
        coo = block.A.tocoo()
        rows.add(coo.row, coo.col, coo.data, block.lower, block.upper, block.kind, np.zeros(block.n_rows))
        labels.add(block.kind, block.robots, ", ".join(block.segments), details=list(block.elements))

    A = sp.csr_matrix((np.concatenate(rows.val), (np.concatenate(rows.row), np.concatenate(rows.col))),
                      shape=(rows.n_rows, L.n))
    A.sum_duplicates()
    A.eliminate_zeros()
    assert len(labels) == rows.n_rows, (len(labels), rows.n_rows)
    speed = np.array([MODELS[r.dynamics].speed_bound(r) for r in mission.robots])
    tr = Transcription(mission, network, basis, L, A, np.concatenate(rows.lower), np.concatenate(rows.upper),
                       labels, speed=speed, user=user,
                       elapsed=np.zeros(0) if elapsed is None else np.asarray(elapsed, dtype=float))
    from ntgdsl.initial_guess import initial_durations

    tr.reference_durations = (initial_durations(tr) if reference_durations is None
                              else np.asarray(reference_durations, dtype=float).copy())
    tr.terms = build_terms(tr)
    log.debug("transcribed %s: %d variables, %d linear rows, %d terms", mission.name, L.n, A.shape[0], len(tr.terms))
    return tr
