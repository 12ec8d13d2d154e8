"""Copies of a mission that differ a little, for robustness checks (``ntg sweep``, ``benchmarks/bench_variants.py``).

:func:`shifted` moves targets and starts by seeded uniform amounts, :func:`rotated` turns the whole
scene about the centre of its targets, :func:`variant` draws either or both from one seed. The same
seed gives the same copy on every machine (numpy's PCG64 generator), whatever else is drawn: so a
copy that fails in a sweep can be made again alone from its seed. Every copy is validated like a
loaded file (:func:`ntgdsl.mission.mission_from_dict`, load-time contradictions included); its
``source`` names the base file and the seed.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from ntgdsl.errors import MissionError
from ntgdsl.mission.loading import mission_from_dict
from ntgdsl.mission.schema import Mission

MAX_DRAWS = 1000
"""Draws :func:`shifted` makes before it gives up on finding a valid copy."""


def _copy(d: dict, source: str) -> Mission:
    return mission_from_dict(d, source=source)


def shifted(
    base: Mission,
    seed: int | np.random.Generator,
    target_shift: float = 4.0,
    start_shift: float = 6.0,
    *,
    source: str | None = None,
) -> Mission:
    """Targets moved by up to ``target_shift`` [m] and starts by up to ``start_shift`` [m] along each axis
    (uniform, seeded), drawn again until the copy is valid and its starts are pairwise at least the
    largest required distance + 1 m apart (closer starts make a mission infeasible at t = 0, which
    says nothing about the solver).

    Raises
    ------
    ValueError
        No valid copy in :data:`MAX_DRAWS` draws, or a negative shift.
    """
    if target_shift < 0 or start_shift < 0:
        raise ValueError(f"shifts must be >= 0 [m], got {target_shift:g} and {start_shift:g}")
    rng = np.random.default_rng(seed)
    need = max([base.mission.separation] + [f.min_distance or 0.0 for f in base.formations]) + 1.0
    name = source or f"{base.source} (shifted, seed {seed})"
    last = ""
    for _ in range(MAX_DRAWS):
        d = base.model_dump()
        for t in d["targets"]:
            t["position"] = [x + rng.uniform(-target_shift, target_shift) for x in t["position"]]
        for r in d["robots"]:
            r["start"] = [x + rng.uniform(-start_shift, start_shift) for x in r["start"]]
        starts = np.array([r["start"] for r in d["robots"]])
        gaps = [np.hypot(*(starts[i] - starts[j])) for i in range(len(starts)) for j in range(i)]
        if min(gaps, default=np.inf) < need:
            last = f"starts closer than {need:g} m"
            continue
        try:
            return _copy(d, name)
        except MissionError as e:
            last = str(e).splitlines()[0]
    raise ValueError(f"{base.source}: no shifted copy in {MAX_DRAWS} draws is valid (last: {last})")


def rotated(base: Mission, degrees: float, *, source: str | None = None) -> Mission:
    """Every position (targets, zones, starts) rotated by ``degrees`` about the centre of the targets;
    headings too. Per-axis input bounds (``single_integrator``) do not turn, so a rotated copy is a
    genuinely different problem."""
    th = np.radians(degrees)
    R = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    c = np.mean([t.position for t in base.targets], axis=0) if base.targets else np.zeros(2)
    d = base.model_dump()

    def turn(p: Sequence[float]) -> list[float]:
        """The point ``p`` [m] rotated about ``c``."""
        return [float(x) for x in c + R @ (np.asarray(p, dtype=float) - c)]

    for t in d["targets"]:
        t["position"] = turn(t["position"])
    for z in d.get("zones", []):
        z["center"] = turn(z["center"])
    for r in d["robots"]:
        r["start"] = turn(r["start"])
        if r.get("start_heading") is not None:
            r["start_heading"] = float(r["start_heading"]) + th
    return _copy(d, source or f"{base.source} (rotated {degrees:g}°)")


def rotation_of(seed: int) -> float:
    """The rotation [deg] that :func:`variant` gives copy ``seed`` when it rotates: uniform in [0, 360)."""
    return float(np.random.default_rng(seed).uniform(0.0, 360.0))


def variant(base: Mission, seed: int, shift: float = 0.0, rotate: bool = False) -> tuple[Mission, float | None]:
    """The copy of ``base`` for ``seed``: rotated by an angle uniform in [0, 360) degrees if ``rotate``, then
    targets and starts moved by up to ``shift`` [m] along each axis if ``shift`` > 0 (:func:`shifted`).

    Returns
    -------
    tuple[Mission, float | None]
        The copy (``source``: ``<base source>#seed=<seed>``) and its rotation [deg] (None without ``rotate``).

    Raises
    ------
    ValueError
        Nothing varies (``shift`` 0 and no ``rotate``), a negative shift, or no valid copy (:func:`shifted`).
    MissionError
        The rotated copy is invalid.
    """
    if shift < 0:
        raise ValueError(f"shift must be >= 0 [m], got {shift:g}")
    if shift == 0 and not rotate:
        raise ValueError("nothing varies: give a shift > 0 [m] and/or rotate")
    rng = np.random.default_rng(seed)
    source = f"{base.source}#seed={seed}"
    m, angle = base, None
    if rotate:
        angle = float(rng.uniform(0.0, 360.0))  # the first draw: rotation_of(seed)
        m = rotated(m, angle, source=source)
    if shift > 0:
        m = shifted(m, rng, shift, shift, source=source)
    return m, angle
