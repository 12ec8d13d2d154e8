"""The linear rows of a mission's NLP, ``lower <= A v <= upper``, each block labelled in mission terms
(:class:`~ntgdsl.transcription.row_labels.RowLabels`), in this order: per robot its start, the continuity of its
segments, its model's rows on every segment and on the robot as a whole; the target regions of actions;
formation distances and offsets; the temporal network (on durations); the user's constraints (``ntgdsl.Model``).
"""

from __future__ import annotations

from functools import lru_cache
from typing import Any

import numpy as np
import scipy.sparse as sp

from ntgdsl.mission import Formation, Mission
from ntgdsl.mission.schema import Robot
from ntgdsl.temporal.network import TemporalNetwork
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.transcription.discretization import Layout
from ntgdsl.transcription.dynamics import MODELS, LinearRows, SegmentColumns
from ntgdsl.transcription.dynamics.base import FlatModel
from ntgdsl.transcription.row_labels import RowLabels
from ntgdsl.transcription.terms.formation import formation_segments
from ntgdsl.transcription.user_terms import UserTerms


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


RowBlock = tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, str, np.ndarray]
"""A block of a model's rows: local row indices, columns, values, lower and upper bounds, kind, tau."""

_TEMPLATES: dict[tuple[object, ...], list[RowBlock]] = {}
""":func:`_segment_template` by (model, robot without its name, start and activities, basis, facets): a re-solve
every period transcribes the same robots again."""


def _segment_template(model: type[FlatModel[Any]], robot: Robot, basis: SplineBasis, facets: int) -> list[RowBlock]:
    """The model's rows of one segment of ``robot`` on template columns (x: 0..p-1, y: p..2p-1, T: 2p), as
    (row, col, val, lower, upper, kind, tau) blocks (shared: not to be written to)."""
    key = (
        model,
        robot.model_dump_json(exclude={"name", "start", "activities"}),
        basis.order,
        basis.intervals,
        basis.smoothness,
        facets,
    )
    if key in _TEMPLATES:
        return _TEMPLATES[key]
    p = basis.n_coefficients
    rows = LinearRows()
    model.segment_constraints(robot, basis, SegmentColumns(np.arange(p), np.arange(p, 2 * p), 2 * p), rows, facets)
    starts = np.cumsum([0] + rows.count)
    out: list[RowBlock] = [
        (r - s0, c, v, lo, hi, k, tau)
        for r, s0, c, v, lo, hi, k, tau in zip(
            rows.row, starts[:-1], rows.col, rows.val, rows.lower, rows.upper, rows.kind, rows.tau, strict=True
        )
    ]
    for block in out:
        for a in block[:5] + block[6:]:
            a.flags.writeable = False
    if len(_TEMPLATES) > 256:
        _TEMPLATES.clear()
    _TEMPLATES[key] = out
    return out


class LinearRowBuilder:
    """The linear rows of one mission over its layout, block by block (see the module docstring)."""

    def __init__(self, mission: Mission, network: TemporalNetwork, basis: SplineBasis, L: Layout) -> None:
        self.mission, self.network, self.basis, self.L = mission, network, basis, L
        self.tl = network.timeline
        self.rows = LinearRows()
        self.labels = RowLabels()
        self.nf = mission.solver.region_facets
        self.normals, self.two_sided = polygon_slabs(self.nf)
        p, nn = basis.n_coefficients, len(self.normals)
        # row (i, f): control point i, facet f
        self.i_idx, self.f_idx = (x.ravel() for x in np.meshgrid(np.arange(p), np.arange(nn), indexing="ij"))

    def build(self, user: UserTerms | None) -> tuple[sp.csr_matrix, np.ndarray, np.ndarray, RowLabels]:
        """Every block in order; the matrix (canonical CSR), its bounds and the labels."""
        for ri, robot in enumerate(self.mission.robots):
            self.robot(ri, robot)
        self.target_regions()
        for f in self.mission.formations:
            self.formation(f)
        self.temporal()
        if user is not None and user.n != self.L.n:
            raise ValueError(
                f"user terms over {user.n} variables, but the mission has {self.L.n}: built for another mission"
            )
        for block in user.constraints if user is not None else ():
            coo = block.A.tocoo()
            self.rows.add(coo.row, coo.col, coo.data, block.lower, block.upper, block.kind, np.zeros(block.n_rows))
            self.labels.add(block.kind, block.robots, ", ".join(block.segments), details=list(block.elements))
        rows = self.rows
        A = sp.csr_matrix(
            (np.concatenate(rows.val), (np.concatenate(rows.row), np.concatenate(rows.col))),
            shape=(rows.n_rows, self.L.n),
        )
        A.sum_duplicates()
        A.eliminate_zeros()
        assert len(self.labels) == rows.n_rows, (len(self.labels), rows.n_rows)
        return A, np.concatenate(rows.lower), np.concatenate(rows.upper), self.labels

    def robot(self, ri: int, robot: Robot) -> None:
        """A robot's start, the continuity of its segments, its model's rows."""
        rows, labels, tl, p = self.rows, self.labels, self.tl, self.basis.n_coefficients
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
            n2 = 2 * (G - 1)
            rows.add(
                np.repeat(np.arange(n2), 2),
                np.stack([last, nxt], axis=2).ravel(),
                np.tile([1.0, -1.0], n2),
                np.zeros(n2),
                np.zeros(n2),
                "continuity",
                np.ones(n2),
            )
            pairs = [f"{a}->{b}" for a, b in zip(names[:-1], names[1:], strict=True)]
            labels.add("continuity", (robot.name,), pairs, np.ones(2))
        # a segment's model rows depend on its columns only: built once on template columns, then moved onto
        # every segment of the robot at once (block by block: a block's rows for its first segment, its second, ...)
        template = _segment_template(model, robot, self.basis, self.nf)
        where = np.column_stack([2 * p * g_[:, None] + np.arange(2 * p), self.L.T(0) + g_])  # (G, 2p + 1)
        for row, col, val, lo, hi, kind, tau in template:
            nb = len(lo)
            rows.add(
                (row[None, :] + nb * np.arange(G)[:, None]).ravel(),
                where[:, col].ravel(),
                np.concatenate([val] * G),
                np.concatenate([lo] * G),
                np.concatenate([hi] * G),
                kind,
                np.concatenate([tau] * G),
            )
            labels.add(kind, (robot.name,), names, tau)
        nb = len(rows.kind)
        model.robot_constraints(robot, self.basis, [self.L.cols(g) for g in gids], rows)
        for kind, tau in zip(rows.kind[nb:], rows.tau[nb:], strict=True):
            labels.add(kind, (robot.name,), "", tau)

    def target_regions(self) -> None:
        """Every control point of an action segment inside the inscribed regular polygon (facets' apothem =
        radius cos(pi / N)); by the convex-hull property the whole curve stays in the disc."""
        tl, p, normals, i_idx, f_idx = self.tl, self.basis.n_coefficients, self.normals, self.i_idx, self.f_idx
        targets = {t.name: t for t in self.mission.targets}
        nr = len(i_idx)
        slab_rows = np.concatenate([np.arange(nr), np.arange(nr)])
        slab_vals = np.concatenate([normals[f_idx, 0], normals[f_idx, 1]])
        greville = self.basis.greville[i_idx]
        for robot, gids in zip(self.mission.robots, tl.robot_segments, strict=True):
            acts = [tl.segments[g] for g in gids if tl.segments[g].kind == "action"]
            if not acts:
                continue
            # row (i, f) of each action segment: n_f . (C_i - g) <= apothem (>= -apothem for a slab of an even polygon)
            g_ = np.array([s.gid for s in acts])
            pos = np.array([targets[s.target].position for s in acts], dtype=float)
            apothem = np.array([targets[s.target].radius for s in acts]) * np.cos(np.pi / self.nf)
            mid = np.concatenate([normals[f_idx] @ q for q in pos])  # per segment, as the checker rounds it
            hi = mid + np.repeat(apothem, nr)
            lb = mid - np.repeat(apothem, nr) if self.two_sided else np.full(len(mid), -np.inf)
            cx = 2 * p * g_[:, None] + i_idx
            self.rows.add(
                (slab_rows[None, :] + nr * np.arange(len(acts))[:, None]).ravel(),
                np.concatenate([cx, cx + p], axis=1).ravel(),
                np.concatenate([slab_vals] * len(acts)),
                lb,
                hi,
                "target_region",
                np.concatenate([greville] * len(acts)),
            )
            self.labels.add("target_region", (robot.name,), [s.name for s in acts], greville)

    def formation(self, f: Formation) -> None:
        """Its members' relative control points within the d_max polygon; with fixed offsets, member curves as
        translates of the first member's (equal timing from the temporal network): C_j - C_0 = o_j - o_0 on every
        coefficient, both axes."""
        tl, L, normals, i_idx, f_idx = self.tl, self.L, self.normals, self.i_idx, self.f_idx
        segs = formation_segments(self.mission, tl, f)
        nr, greville = len(i_idx), self.basis.greville
        if f.max_distance is not None:
            apothem = f.max_distance * np.cos(np.pi / self.nf)
            v_ = np.concatenate([normals[f_idx, 0], -normals[f_idx, 0], normals[f_idx, 1], -normals[f_idx, 1]])
            for a in range(len(f.robots)):
                for b in range(a + 1, len(f.robots)):
                    for ga, gb in zip(segs[a], segs[b], strict=True):
                        ca, cb = L.cols(ga), L.cols(gb)
                        c_ = np.concatenate([ca.x[i_idx], cb.x[i_idx], ca.y[i_idx], cb.y[i_idx]])
                        self.rows.add(
                            np.tile(np.arange(nr), 4),
                            c_,
                            v_,
                            np.full(nr, -apothem if self.two_sided else -np.inf),
                            np.full(nr, apothem),
                            "formation_max_distance",
                            greville[i_idx],
                        )
                        self.labels.add(
                            "formation_max_distance", (f"{f.robots[a]}",), tl.segments[ga].name, greville[i_idx]
                        )
        if f.offsets is None:
            return
        p = self.basis.n_coefficients
        for j in range(1, len(f.robots)):
            for g0, gj in zip(segs[0], segs[j], strict=True):
                a_, b_ = L.cols(g0), L.cols(gj)
                for ax, (c0, cj) in enumerate(((a_.x, b_.x), (a_.y, b_.y))):
                    off = f.offsets[j][ax] - f.offsets[0][ax]
                    self.rows.add(
                        np.repeat(np.arange(p), 2),
                        np.stack([cj, c0], axis=1).ravel(),
                        np.tile([1.0, -1.0], p),
                        np.full(p, off),
                        np.full(p, off),
                        "formation_offset",
                        greville,
                    )
                    self.labels.add("formation_offset", (f.robots[j],), tl.segments[gj].name, greville)

    def temporal(self) -> None:
        """The temporal network's rows, on durations only."""
        At, lt, ut, tlabels = self.network.rows()
        r_idx, c_idx = np.nonzero(At)
        self.rows.add(r_idx, self.L.T_slice.start + c_idx, At[r_idx, c_idx], lt, ut, "temporal", np.zeros(len(lt)))
        self.labels.add("temporal", (), "", details=list(tlabels))
