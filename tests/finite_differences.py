"""Finite-difference helpers of the Jacobian tests (terms, costs, distributed modules)."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from typing import Any

import numpy as np

H = 1e-6
"""Central-difference step."""
RTOL = 1e-5
"""Relative tolerance of a derivative against its central difference."""


def close(a: np.ndarray, b: np.ndarray, rtol: float = RTOL) -> None:
    """|a - b| <= rtol * max(1, |b|) elementwise, with the worst entry in the message."""
    a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
    assert a.shape == b.shape
    if not a.size:
        return
    err = np.abs(a - b) / np.maximum(1.0, np.abs(b))
    k = np.unravel_index(int(np.argmax(err)), err.shape)
    assert err[k] <= rtol, f"worst at {k}: {a[k]} vs {b[k]} (rel {err[k]:.2e})"


def fd_jacobian(
    f: Callable[[np.ndarray], np.ndarray], v: np.ndarray, h: float = H, columns: Iterable[int] | None = None
) -> np.ndarray:
    """Central differences of a vector function (fixed output size), for all or the given columns."""
    cols = []
    for j in range(len(v)) if columns is None else columns:
        e = np.zeros_like(v)
        e[j] = h
        cols.append((f(v + e) - f(v - e)) / (2 * h))
    return np.stack(cols, axis=1)


def term_fd(term: Any, v: np.ndarray, ids: np.ndarray, h: float = H, values: Any = None) -> np.ndarray:
    """Central differences of ``term.values`` (or of ``values(x)``, another such (ids, values) function) for the
    rows ``ids`` (matched by id; grids may change length)."""

    def at(x: np.ndarray) -> np.ndarray:
        rid, val = term.values(x) if values is None else values(x)
        pos = {int(i): k for k, i in enumerate(rid)}
        sel = [pos.get(int(i)) for i in ids]
        assert all(s is not None for s in sel), "a row disappeared under a tiny perturbation"
        return val[np.array(sel, dtype=int)]

    return fd_jacobian(at, v, h)


def dense(lin: Any, n: int) -> np.ndarray:
    """The Jacobian of a linearization as a dense (rows, n) array."""
    J = np.zeros((len(lin.ids), n))
    np.add.at(J, (lin.row, lin.col), lin.val)
    return J
