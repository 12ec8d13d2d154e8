"""Keep-out zones, for every robot at all times."""

from __future__ import annotations

from functools import lru_cache

import numpy as np

from ntgdsl.mission.polygon import grid_distance, padded_pieces, pieces_distance
from ntgdsl.mission.zones import AnyZone, PolygonZone, Zone
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import REFINE, Linearization, StepBox, Term, segment_rows, segment_time


@lru_cache(maxsize=256)
def _grid(basis: SplineBasis, M: int, refined: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A segment's samples: tau (M regular, refined geometrically after tau = 0 for a robot's first segment),
    the half of the larger gap next to each, and the basis values there (a (len, p) array). Shared: not to be
    written to."""
    tau = np.linspace(0.0, 1.0, M)
    if refined:
        tau = np.concatenate([[0.0], tau[1] * 2.0 ** -np.arange(REFINE, 0, -1), tau[1:]])  # 1/2**REFINE ... 1/2
    gaps = np.diff(tau)
    half_gap = np.maximum(np.concatenate(([0.0], gaps)), np.concatenate((gaps, [0.0]))) / 2
    out = tau, half_gap, basis.collocation(tau, 0).toarray()
    for a in out:
        a.flags.writeable = False
    return out


def _pieces(zone: AnyZone) -> list[np.ndarray | None]:
    """What a zone's rows keep out of: a disc once (None), a polygon's convex pieces."""
    return list(zone.pieces) if isinstance(zone, PolygonZone) else [None]


class KeepOutTerm(Term):
    r"""``R_z + kappa T_g - |p_g(tau_q) - z| <= 0`` at M samples tau_q of every segment g.

    The robot moves at most at its speed bound v, so a sample whose neighbours lie
    (in tau) h_l and h_r away covers the times within half a gap of it with the
    margin ``kappa_q T_g``, ``kappa_q = v max(h_l, h_r) / 2``: the constraint then
    holds *between* samples as well. Samples are regular, 1 / (M - 1) apart, except
    towards tau = 0 of a robot's first segment, where the position is fixed (its
    start): there the grid is refined geometrically (REFINE halvings), so that a
    robot starting just outside a zone is not held to a full sampling margin at a
    point it cannot move. The linearization is the half-plane tangent to the
    inflated circle through the current point's direction (a convex inner
    approximation). A parked robot sits at tau = 1 of its last segment, a sample.

    A polygon zone has one row per sample and convex piece (:attr:`ntgdsl.mission.zones.PolygonZone.pieces`, which
    cover it exactly): ``r_S + kappa T_g - sd_k(p) <= 0`` with sd_k the signed distance to piece k, a convex function
    of the position, so the row is concave and its linearization (the half-plane through the nearest point of the
    piece, or along the nearest edge from inside) is again an inner approximation; sd_k is 1-Lipschitz, so the
    sampling margin covers the times between samples as it does for a disc.
    """

    kind: str = "keep_out"

    def __init__(self, tr: Discretization) -> None:
        super().__init__(tr)
        s_ = tr.mission.solver
        zones = tr.mission.zones
        G = tr.timeline.n_segments
        # samples per segment: at least samples_per_segment, and about separation_rate per second of the
        # segment's expected duration (1.5 x its lower bound), so the margin stays small on long segments
        lo = tr.network.min_duration
        M = np.maximum(s_.samples_per_segment, np.ceil(s_.separation_rate * 1.5 * lo).astype(int) + 1)
        grids = [_grid(tr.basis, int(M[g]), seg.index == 0) for g, seg in enumerate(tr.timeline.segments)]
        Ks = sum(len(t) for t, _, _ in grids)
        g_s = np.repeat(np.arange(G), [len(t) for t, _, _ in grids]) if G else np.zeros(0, int)
        tau_s = np.concatenate([t for t, _, _ in grids]) if G else np.zeros(0)
        half_gap = np.concatenate([h for _, h, _ in grids]) if G else np.zeros(0)
        p = tr.basis.n_coefficients
        self._blocks = [B for _, _, B in grids]
        self._Bs = np.concatenate(self._blocks) if G else np.zeros((0, p))  # basis values at every sample
        # what a row keeps out of: a disc zone, or one convex piece of a polygon zone; row id = sample * Z + item
        items = [(zi, None) if isinstance(zn, Zone) else (zi, pc) for zi, zn in enumerate(zones) for pc in _pieces(zn)]
        Z = len(items)
        self._Z = Z
        polys = [pc for _, pc in items if pc is not None]
        self._padded = padded_pieces(polys)  # every convex piece's edges, in one array
        self._piece_of = np.cumsum([pc is not None for _, pc in items]) - 1  # item -> its piece (polygon items)
        self._disc_items = np.array([pc is None for _, pc in items], dtype=bool)
        self.g = np.repeat(g_s, Z)
        self.item = np.tile(np.arange(Z), Ks)
        self.z = np.array([zi for zi, _ in items], dtype=int)[self.item] if Z else np.zeros(0, int)
        self.disc = np.array([pc is None for _, pc in items], dtype=bool)[self.item] if Z else np.zeros(0, bool)
        self.tau = np.repeat(tau_s, Z)
        self.center = np.array([zones[zi].disc()[0] for zi, _ in items]).reshape(-1, 2)
        # each robot keeps its own safety radius r_S from the zone boundary
        r_s = np.array([tr.mission.robots[s.robot_index].safety_radius for s in tr.timeline.segments])
        radius = np.array([zones[zi].radius if pc is None else 0.0 for zi, pc in items])  # type: ignore[union-attr]
        self.r_s = r_s[self.g] if G else np.zeros(0)
        self.R = radius[self.item] + self.r_s if Z else np.zeros(0)
        speed = tr.speed[[s.robot_index for s in tr.timeline.segments]] if G else np.zeros(0)
        self.kappa = speed[self.g] * np.repeat(half_gap, Z) if G else np.zeros(0)
        self.ids = np.arange(len(self.g))
        self._last_positions: tuple[np.ndarray, np.ndarray] | None = None

    def _positions(self, v: np.ndarray) -> np.ndarray:
        """(samples, 2) positions [m] of every sample at v, segment by segment; the last v's are kept (the merit and
        then the QP's rows read one iterate)."""
        if self._last_positions is None or not np.array_equal(self._last_positions[0], v):
            C = self.tr.layout.coefficients(v)
            pos = np.concatenate([B @ C[g].T for g, B in enumerate(self._blocks)]) if self._blocks else np.zeros((0, 2))
            self._last_positions = (np.array(v, dtype=float), pos)
        return self._last_positions[1]

    def _geom(self, v: np.ndarray, ids: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(segment, ids, value, outward unit normal at the position) of rows ``ids`` at v."""
        g, item = self.g[ids], self.item[ids]
        pos = self._positions(v)[ids // self._Z]
        d = pos - self.center[item]
        dist = np.hypot(d[:, 0], d[:, 1])
        T = v[self.tr.layout.T_slice][g]
        val = self.R[ids] + self.kappa[ids] * T - dist
        nrm = np.where(dist[:, None] > 1e-12, d / np.maximum(dist, 1e-12)[:, None], np.array([1.0, 0.0]))
        on = np.flatnonzero(~self.disc[ids])  # polygon pieces: their signed distance and its gradient
        if len(on):
            sd, grad = pieces_distance(pos[on], self._padded, self._piece_of[item[on]])
            val[on] = self.R[ids[on]] + self.kappa[ids[on]] * T[on] - sd
            nrm[on] = grad
        return g, ids, val, nrm

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Every row's value at v, all samples against all items at once (no per-row gathers: a field of 5 octagons,
        :mod:`benchmarks.bench_polygons`, spent a quarter of its solve in the rows' values)."""
        if not len(self.ids):
            return self.ids, np.zeros(0)
        pos = self._positions(v)  # (samples, 2)
        clearance = np.empty((len(pos), self._Z))
        disc = self._disc_items
        d = pos[:, None, :] - self.center[disc][None]
        clearance[:, disc] = np.hypot(d[..., 0], d[..., 1])
        clearance[:, ~disc] = grid_distance(pos, self._padded)  # pieces in item order
        T = v[self.tr.layout.T_slice][self.g]
        return self.ids, self.R + self.kappa * T - clearance.ravel()

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        g, rid, val, nrm = self._geom(v, ids)
        B = self._Bs[rid // self._Z]
        # only the k basis functions alive at the sample carry entries
        return segment_rows(self.tr, ids, val, g, -nrm[:, :1] * B, -nrm[:, 1:] * B, self.kappa[rid], B != 0)

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        s = self.tr.timeline.segments[self.g[row_id]]
        zone = self.tr.mission.zones[self.z[row_id]]
        t = float(segment_time(self.tr, v, s.gid, self.tau[row_id]))
        r_s = float(self.r_s[row_id])
        margin = self.kappa[row_id] * v[self.tr.layout.T_slice][s.gid]
        dist = self.R[row_id] + margin - value
        if isinstance(zone, PolygonZone):
            return (
                f"keep-out: {s.robot} in {s.name} at t = {t:.2f} s: {dist:.3g} m from zone '{zone.name}' (a polygon; "
                f"negative: inside) < safety_radius {r_s:g} m + {margin:.2g} m sampling margin"
            )
        return (
            f"keep-out: {s.robot} in {s.name} at t = {t:.2f} s: {dist:.3g} m from the centre of zone "
            f"'{zone.name}' < radius {zone.radius:g} m + safety_radius {r_s:g} m + {margin:.2g} m sampling margin"
        )
