"""Stay inside the target's radius during an action: on every control point of the segment."""

from __future__ import annotations

from typing import ClassVar

import numpy as np

from ntgdsl.terms.base import Linearization, Term


class TargetRegionTerm(Term):
    r"""``(|C_i - g|^2 - r^2) / (2 r) <= 0`` for every control point C_i of each action segment.

    By the convex-hull property of B-splines the whole curve then stays in the disc,
    at every tau, not just at samples. Rows are convex; near the boundary their
    value is the distance outside the disc [m].
    """

    kind: ClassVar[str] = "target_region"
    convex: ClassVar[bool] = True

    def __init__(self, tr) -> None:
        super().__init__(tr)
        p = tr.basis.n_coefficients
        targets = {t.name: t for t in tr.mission.targets}
        cx, cy, gx, gy, r, seg = [], [], [], [], [], []
        for s in tr.timeline.segments:
            if s.kind != "action":
                continue
            c = tr.layout.cols(s.gid)
            t = targets[s.target]
            cx.append(c.x); cy.append(c.y)
            gx.append(np.full(p, t.position[0])); gy.append(np.full(p, t.position[1]))
            r.append(np.full(p, t.radius)); seg.append(np.full(p, s.gid))
        cat = lambda a, dt=float: np.concatenate(a).astype(dt) if a else np.zeros(0, dt)  # noqa: E731
        self.cx, self.cy = cat(cx, int), cat(cy, int)
        self.gx, self.gy, self.r, self.seg = cat(gx), cat(gy), cat(r), cat(seg, int)
        self.ids = np.arange(len(self.cx))

    def _value(self, v, ids):
        dx = v[self.cx[ids]] - self.gx[ids]
        dy = v[self.cy[ids]] - self.gy[ids]
        return dx, dy, (dx**2 + dy**2 - self.r[ids] ** 2) / (2 * self.r[ids])

    def values(self, v):
        return self.ids, self._value(v, self.ids)[2]

    def linearize(self, v, ids):
        dx, dy, val = self._value(v, ids)
        n = len(ids)
        row = np.concatenate([np.arange(n), np.arange(n)])
        col = np.concatenate([self.cx[ids], self.cy[ids]])
        jac = np.concatenate([dx / self.r[ids], dy / self.r[ids]])
        return Linearization(ids, val, row, col, jac)

    def hessian(self, v, ids, weights):
        w = weights / self.r[ids]
        return (np.concatenate([self.cx[ids], self.cy[ids]]), np.concatenate([self.cx[ids], self.cy[ids]]),
                np.concatenate([w, w]))

    def describe(self, v, row_id, value):
        s = self.tr.timeline.segments[self.seg[row_id]]
        return (f"target region: {s.robot}.{s.activity} leaves target '{s.target}' "
                f"(control point {row_id % self.tr.basis.n_coefficients} is {value:.3g} m outside radius {self.r[row_id]:g} m)")
