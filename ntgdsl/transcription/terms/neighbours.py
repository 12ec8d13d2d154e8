r"""Separation from robots that other modules plan (distributed planning, :mod:`ntgdsl.distributed.coordinator`).

Two robots a and b planned by different modules each keep to their own side of a plane between them, so
that both may move in the same round: with the unit normal :math:`n(t)` from b to a and the midpoint
:math:`m(t)` of their last broadcast plans,

.. math:: n \cdot (p_a - m) \ge d / 2, \qquad -n \cdot (p_b - m) \ge d / 2
   \;\Longrightarrow\; |p_a - p_b| \ge n \cdot (p_a - p_b) \ge d.

If the broadcast plans keep the separation, each robot's own plan meets all its halves: every module starts
feasible. The normal (:func:`normals`) is the direction between the two plans, bent where they come closer
than d (both modules compute the same normal from the same broadcasts). :func:`split_planes` tabulates both
halves on a fine grid, :func:`full_plane` the whole separation from a plan that stays fixed (a first,
prioritized round makes the broadcasts keep the separation); :class:`NeighbourTerm` imposes a robot's planes
at its samples.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.terms.base import Linearization, StepBox, Term

MEET = 0.1
"""Plans closer than this fraction of the separation at their closest approach count as meeting: their normal is
their relative velocity turned right (their direction there is noise)."""


@dataclass(frozen=True)
class Planes:
    """One robot's share of the separation from one neighbour: ``n(t) . p(t) >= o(t)``, tabulated.

    Attributes
    ----------
    neighbour
        The other robot's name.
    dt
        Grid step [s]; sample k is at t = k dt (past the last sample, its values hold).
    n
        (K, 2) unit normals, pointing away from the neighbour.
    o
        (K,) offsets [m].
    drift
        Fastest the plane moves [m/s] (for the sampling margin): half the two speed bounds for a shared
        separation, the neighbour's speed bound against its fixed plan.
    """

    neighbour: str
    dt: float
    n: np.ndarray
    o: np.ndarray
    drift: float


def normals(pa: np.ndarray, pb: np.ndarray, va: np.ndarray, vb: np.ndarray, d: float) -> np.ndarray:
    """(K, 2) unit normals from robot b to robot a for their plans' positions and velocities at the same times.

    The direction between the plans; where they come closer than d, that of the plans pushed apart there to d,
    so that the normal turns from the approach to the departure direction at the robots' own pace (one that kept
    the direction of plans that pass through each other would flip within the instant they meet). Pushed along
    their direction at the closest approach or, where they (nearly) meet, along their relative velocity turned
    right, so that they pass each other on the left.
    """
    diff = pa - pb
    dist = np.hypot(diff[:, 0], diff[:, 1])
    k = int(np.argmin(dist))
    if dist[k] < d:
        if dist[k] >= MEET * d:
            e = diff[k] / dist[k]
        else:
            rel = va[k] - vb[k]
            speed = float(np.hypot(*rel))
            e = np.array([rel[1], -rel[0]]) / speed if speed > 1e-9 else np.array([1.0, 0.0])
        diff = diff + (d - dist[k]) * e
        dist = np.hypot(diff[:, 0], diff[:, 1])
    return diff / np.maximum(dist, 1e-300)[:, None]


def split_planes(
    pa: np.ndarray,
    pb: np.ndarray,
    va: np.ndarray,
    vb: np.ndarray,
    d: float,
    dt: float,
    names: tuple[str, str],
    speeds: tuple[float, float],
    push: float = np.inf,
    favour: np.ndarray | float = 0.0,
) -> tuple[Planes, Planes]:
    """Both halves of the separation ``d`` [m] between robots a and b from their plans sampled every ``dt`` [s].

    Parameters
    ----------
    pa, pb
        (K, 2) positions [m] at t = k dt.
    va, vb
        (K, 2) velocities [m/s] there.
    d
        Separation [m].
    dt
        Step [s].
    names, speeds
        The robots' names and speed bounds [m/s], (a, b).
    push
        How much further apart [m] the two must move where their plans keep less than the separation (each half
        of it; default all the way): plans that keep less than d miss their halves by at most that much, so
        several robots crowded together can still meet all their halves near their plans.
    favour
        How far [m] (per sample, or one value) the split moves from the midpoint towards b: a gets that much more
        room and b must keep that much further off (a robot that cannot give way, in an action at its target
        while the other passes by); negative: towards a. The two halves still add up to the separation.

    Returns
    -------
    (Planes, Planes)
        a's half (against b), b's half (against a): the planes on either side of the split point.
    """
    n = normals(pa, pb, va, vb, d)
    nm = np.einsum("ka,ka->k", n, 0.5 * (pa + pb)) - favour
    half = 0.5 * np.minimum(d, np.einsum("ka,ka->k", n, pa - pb) + 2.0 * push)
    drift = 0.5 * (speeds[0] + speeds[1])
    return Planes(names[1], dt, n, nm + half, drift), Planes(names[0], dt, -n, -nm + half, drift)


def full_plane(
    pa: np.ndarray, pb: np.ndarray, va: np.ndarray, vb: np.ndarray, d: float, dt: float, name_b: str, speed_b: float
) -> Planes:
    """Robot a's plane that keeps the whole separation ``d`` [m] from robot b's fixed plan (arguments as
    :func:`split_planes`): the plane d off b's position, facing a's plan."""
    n = normals(pa, pb, va, vb, d)
    return Planes(name_b, dt, n, np.einsum("ka,ka->k", n, pb) + d, speed_b)


def _at(tab: np.ndarray, dt: float, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Values of a table sampled every ``dt`` at times t (linear between samples, constant past either end) and
    their time derivatives."""
    K = tab.shape[0]
    x = np.clip(t / dt, 0.0, K - 1.0)
    k = np.minimum(x.astype(int), K - 2) if K > 1 else np.zeros(len(t), int)
    w = x - k
    lo, hi = tab[k], tab[np.minimum(k + 1, K - 1)]
    inside = ((t > 0.0) & (t < (K - 1) * dt)).astype(float)
    if tab.ndim > 1:
        w, inside = w[:, None], inside[:, None]
    return lo + w * (hi - lo), inside * (hi - lo) / dt


class NeighbourTerm(Term):
    r"""``o(t) + kappa - n(t) . p(t) <= 0``: each robot of a module on its side of every neighbour planned elsewhere.

    Rows are at fixed tau on each segment (about ``separation_rate`` per second of the reference duration) and,
    after the robot's last segment, at fixed times after its end up to ``horizon`` (the robot parked at its end).
    A sample's time is its segment's start plus ``tau T``: the planes move with the robot's own durations, and the
    rows' derivatives in those durations follow them. The sampling margin ``kappa`` covers the half-gap to the next
    sample at the robot's speed bound plus the plane's (:attr:`Planes.drift`).
    """

    kind: str = "neighbours"

    def __init__(self, tr: Discretization, planes: dict[int, list[Planes]], horizon: float) -> None:
        super().__init__(tr)
        self.planes = planes
        s_ = tr.mission.solver
        rate = s_.separation_rate
        p = tr.basis.n_coefficients
        rows: dict[str, list[np.ndarray]] = {k: [] for k in ("g", "tau", "after", "plane", "kappa_T", "kappa", "robot")}
        self._tables: list[Planes] = []
        for r, plist in sorted(planes.items()):
            gids = tr.timeline.robot_segments[r]
            g_parts: list[np.ndarray] = []
            tau_parts: list[np.ndarray] = []
            half_parts: list[np.ndarray] = []
            for g in gids:
                M = max(s_.samples_per_segment, int(np.ceil(rate * tr.reference_durations[g])) + 1)
                tau = np.linspace(0.0, 1.0, M)
                tau = tau if g == gids[0] else tau[1:]
                g_parts.append(np.full(len(tau), g))
                tau_parts.append(tau)
                half_parts.append(np.full(len(tau), 0.5 / (M - 1)))
            end = float(np.sum(tr.reference_durations[list(gids)]))
            n_after = int(np.ceil(max(horizon - 0.5 * end, 0.0) * rate)) + 1
            after = np.arange(1, n_after + 1) / rate
            g_parts.append(np.full(n_after, gids[-1]))
            tau_parts.append(np.ones(n_after))
            half_parts.append(np.zeros(n_after))
            g_s, tau_s, half = np.concatenate(g_parts), np.concatenate(tau_parts), np.concatenate(half_parts)
            after_s = np.r_[np.zeros(len(g_s) - n_after), after]
            S = len(g_s)
            for pl in plist:
                v_mid = tr.speed[r] + pl.drift
                rows["g"].append(g_s)
                rows["tau"].append(tau_s)
                rows["after"].append(after_s)
                rows["plane"].append(np.full(S, len(self._tables)))
                rows["kappa_T"].append(v_mid * half)
                rows["kappa"].append(np.where(after_s > 0, v_mid * 0.5 / rate, 0.0))
                rows["robot"].append(np.full(S, r))
                self._tables.append(pl)
        cat = {k: (np.concatenate(v) if v else np.zeros(0)) for k, v in rows.items()}
        self.g = cat["g"].astype(int)
        self.tau = cat["tau"]
        self.after = cat["after"]
        self.plane = cat["plane"].astype(int)
        self.kappa_T = cat["kappa_T"]
        self.kappa = cat["kappa"]
        self.robot = cat["robot"].astype(int)
        self.ids = np.arange(len(self.g))
        self.B = tr.basis.collocation(self.tau, 0).toarray() if len(self.g) else np.zeros((0, p))
        # each row's segment's place in its robot's timeline: the durations before it move the row's time
        local = np.array([s.index for s in tr.timeline.segments])
        self._local = local[self.g] if len(self.g) else np.zeros(0, int)

    def _geom(
        self, v: np.ndarray, ids: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        tr = self.tr
        T = v[tr.layout.T_slice]
        C = tr.layout.coefficients(v)
        g = self.g[ids]
        starts = np.zeros(tr.timeline.n_segments)
        for gids in tr.timeline.robot_segments:
            starts[list(gids)] = np.r_[0.0, np.cumsum(T[list(gids)])[:-1]]
        t = starts[g] + self.tau[ids] * T[g] + self.after[ids]
        pos = np.einsum("kp,kap->ka", self.B[ids], C[g])
        n = np.zeros((len(ids), 2))
        dn = np.zeros((len(ids), 2))
        o = np.zeros(len(ids))
        do = np.zeros(len(ids))
        pl = self.plane[ids]
        for k in np.unique(pl):
            sel = pl == k
            tab = self._tables[k]
            n[sel], dn[sel] = _at(tab.n, tab.dt, t[sel])
            o[sel], do[sel] = _at(tab.o, tab.dt, t[sel])
        val = o + self.kappa_T[ids] * T[g] + self.kappa[ids] - np.einsum("ka,ka->k", n, pos)
        dc_dt = do - np.einsum("ka,ka->k", dn, pos)
        return g, t, pos, n, val, dc_dt

    def values(self, v: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        if not len(self.ids):
            return self.ids, np.zeros(0)
        return self.ids, self._geom(v, self.ids)[4]

    def linearize(self, v: np.ndarray, ids: np.ndarray, box: StepBox | None = None) -> Linearization:
        tr = self.tr
        ids = np.asarray(ids, dtype=int)
        g, _, _, n, val, dc_dt = self._geom(v, ids)
        p = tr.basis.n_coefficients
        B = self.B[ids]
        alive = B != 0
        base = (g * 2 * p)[:, None]
        r_c = np.broadcast_to(np.arange(len(ids))[:, None], alive.shape)
        rows = [r_c[alive], r_c[alive]]
        cols = [(base + np.arange(p))[alive], (base + p + np.arange(p))[alive]]
        vals = [(-n[:, :1] * B)[alive], (-n[:, 1:] * B)[alive]]
        # durations: every earlier segment of the robot moves the row's time by dT, its own by tau dT (after the
        # end: by dT too) and its margin by kappa_T dT
        T0 = tr.layout.T_slice.start
        local = self._local[ids]
        for r in np.unique(self.robot[ids]):
            gids = np.asarray(tr.timeline.robot_segments[r])
            sel = np.flatnonzero(self.robot[ids] == r)
            j = np.arange(len(gids))[None, :]
            l = local[sel][:, None]
            after = (self.after[ids][sel] > 0)[:, None]
            own = (
                np.where(after, 1.0, self.tau[ids][sel][:, None]) * dc_dt[sel][:, None]
                + self.kappa_T[ids][sel][:, None]
            )
            D = np.where(j < l, dc_dt[sel][:, None], 0.0) + np.where(j == l, own, 0.0)
            nz = np.nonzero(D)
            rows.append(sel[nz[0]])
            cols.append(T0 + gids[nz[1]])
            vals.append(D[nz])
        return Linearization(ids, val, np.concatenate(rows), np.concatenate(cols), np.concatenate(vals))

    def misses(self, v: np.ndarray, tol: float) -> list[tuple[int, str, np.ndarray, np.ndarray]]:
        """Where v misses its planes by more than ``tol`` [m]: per (robot, neighbour) with a miss, the robot's index
        in the module, the neighbour's name, and the rows' times [s] and amounts [m] (sampling margins included)."""
        if not len(self.ids):
            return []
        _, t, _, _, val, _ = self._geom(v, self.ids)
        out = []
        for k, tab in enumerate(self._tables):
            sel = (self.plane == k) & (val > tol)
            if sel.any():
                out.append((int(self.robot[sel][0]), tab.neighbour, t[sel], val[sel]))
        return out

    def describe(self, v: np.ndarray, row_id: int, value: float) -> str:
        g, t, _, _, _, _ = self._geom(v, np.array([row_id]))
        s = self.tr.timeline.segments[int(g[0])]
        other = self._tables[self.plane[row_id]].neighbour
        where = "after its end" if self.after[row_id] > 0 else f"in {s.name}"
        return (
            f"neighbours: {s.robot} {where} at t = {float(t[0]):.2f} s is {value:.3g} m over its side of the "
            f"separation from {other} (planned by another module)"
        )
