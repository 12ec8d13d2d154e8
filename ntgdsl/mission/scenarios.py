"""Standard multi-robot stress missions, generated for any team size.

Two scenarios that multi-robot planners are measured on, as validated :class:`Mission` objects
(``mission.text`` holds their TOML, so they can be written out and solved with ``ntg solve``):

* :func:`swap` -- the antipodal swap: N robots evenly on a circle, each must reach the opposite
  point, so everyone crosses the centre at once.
* :func:`crossings` -- random crossings: robots enter a square from its west and south edges and
  each visits two random targets inside it, with ``before`` relations between random pairs.
* :func:`grid_swap` -- N robots on a square grid, each to the grid point mirrored through the centre: rows
  and columns cross at once, in lanes one grid step apart.
* :func:`formation_change` -- N robots in a line abreast change into a circle ahead of them, each to the
  circle point of its rank (no two paths need cross, but neighbours crowd in the middle).
* :func:`pond_patrol` -- unicycles (speed and turn-rate limits) visit random waypoints around a pond, in
  order and within time windows.

All but :func:`pond_patrol` use single integrators with ``|u_x|, |u_y| <= 10`` [m/s] and a separation of 3 [m].
"""

from __future__ import annotations

import math

import numpy as np

from ntgdsl.mission.loading import loads_mission
from ntgdsl.mission.schema import Mission


def _toml(
    name: str,
    description: str,
    separation: float,
    targets: list[tuple[str, float, float, float]],
    robots: list[tuple[str, float, float, list[tuple[str, str, float]]]],
    relations: list[tuple[str, str, str]],
    max_iterations: int = 200,
) -> str:
    out = [
        f'[mission]\nname = "{name}"\ndescription = "{description}"\nseparation = {separation!r}\n',
        f"[solver]\nmax_iterations = {max_iterations}\n",
    ]
    for tn, x, y, r in targets:
        out.append(f'[[targets]]\nname = "{tn}"\nposition = [{x:.4f}, {y:.4f}]\nradius = {r!r}\n')
    for rn, x, y, acts in robots:
        body = ",\n".join(f'  {{ name = "{an}", target = "{tg}", min_duration = {d!r} }}' for an, tg, d in acts)
        out.append(
            f'[[robots]]\nname = "{rn}"\nstart = [{x:.4f}, {y:.4f}]\nmax_input = [10.0, 10.0]\n'
            f"activities = [\n{body},\n]\n"
        )
    for a, rel, b in relations:
        out.append(f'[[relations]]\nfirst = "{a}"\nrelation = "{rel}"\nsecond = "{b}"\n')
    return "\n".join(out)


def swap(n: int, separation: float = 3.0, hold: float = 1.0) -> Mission:
    """The antipodal swap of ``n`` robots.

    Robot i starts at angle 2 pi i / n on a circle of radius max(30, 2.5 n) [m] around the
    origin and must reach the opposite point (a target of radius 1 [m]) and hold there for
    ``hold`` [s]; the robots keep ``separation`` [m] apart.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    R = max(30.0, 2.5 * n)
    targets, robots = [], []
    for i in range(n):
        a = 2 * math.pi * i / n
        targets.append((f"g{i}", -R * math.cos(a), -R * math.sin(a), 1.0))
        robots.append((f"r{i}", R * math.cos(a), R * math.sin(a), [("goal", f"g{i}", hold)]))
    text = _toml(
        f"swap_{n}", f"antipodal swap of {n} robots on a circle of radius {R:g} m", separation, targets, robots, []
    )
    return loads_mission(text, source=f"<swap_{n}>")


def crossings(n: int, seed: int = 0, separation: float = 3.0, hold: float = 1.0) -> Mission:
    """Random crossings of ``n`` robots in a square of side 40 + 20 sqrt(n) [m].

    Robots ``r0, r2, ...`` start evenly on the west edge, ``r1, r3, ...`` on the south edge; each
    visits two targets (radius 2 [m], ``hold`` [s] each) drawn at random in the square's inner
    70 % at least 2 radii + separation + 1 [m] apart, so no two robots are forced into one place;
    ``n // 2`` random pairs (a, b) get ``a.v1 before b.v2``. The same ``seed`` gives the same mission.
    """
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    rng = np.random.default_rng(seed)
    side = 40.0 + 20.0 * math.sqrt(n)
    radius = 2.0
    gap = 2 * radius + separation + 1.0
    points: list[np.ndarray] = []
    while len(points) < 2 * n:
        for _ in range(10_000):
            p = rng.uniform(0.15 * side, 0.85 * side, 2)
            if all(np.hypot(*(p - q)) >= gap for q in points):
                points.append(p)
                break
        else:  # the square is full: start over with a fresh draw (never seen at the default sizes)
            points = []
    west = [i for i in range(n) if i % 2 == 0]
    south = [i for i in range(n) if i % 2 == 1]
    starts = {}
    for edge, members in ((0, west), (1, south)):
        for k, i in enumerate(members):
            s = side * (k + 1) / (len(members) + 1)
            starts[i] = (0.0, s) if edge == 0 else (s, 0.0)
    targets = [(f"t{k}", float(p[0]), float(p[1]), radius) for k, p in enumerate(points)]
    robots = [(f"r{i}", *starts[i], [("v1", f"t{2 * i}", hold), ("v2", f"t{2 * i + 1}", hold)]) for i in range(n)]
    relations = []
    for _ in range(n // 2):
        a, b = rng.choice(n, 2, replace=False)
        relations.append((f"r{a}.v1", "before", f"r{b}.v2"))
    text = _toml(
        f"crossings_{n}_s{seed}",
        f"{n} robots crossing a {side:.0f} m square (seed {seed})",
        separation,
        targets,
        robots,
        relations,
    )
    return loads_mission(text, source=f"<crossings_{n}_s{seed}>")


def grid_swap(n: int, spacing: float = 8.0, separation: float = 3.0, hold: float = 1.0) -> Mission:
    """``n`` robots on a square grid (``ceil(sqrt(n))`` per row, ``spacing`` [m] apart), each to the grid point
    mirrored through the grid's centre (targets of radius 1 [m], ``hold`` [s]); an odd centre robot stays."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    side = math.ceil(math.sqrt(n))
    cells = [(i % side, i // side) for i in range(n)]
    cx = (side - 1) / 2.0
    cy = (max(c[1] for c in cells)) / 2.0
    targets, robots = [], []
    for i, (a, b) in enumerate(cells):
        x, y = spacing * (a - cx), spacing * (b - cy)
        targets.append((f"g{i}", -x, -y, 1.0))
        robots.append((f"r{i}", x, y, [("goal", f"g{i}", hold)]))
    text = _toml(
        f"grid_swap_{n}",
        f"{n} robots on a {side}-wide grid, {spacing:g} m apart, each to its mirror point",
        separation,
        targets,
        robots,
        [],
    )
    return loads_mission(text, source=f"<grid_swap_{n}>")


def formation_change(n: int, separation: float = 3.0, hold: float = 1.0) -> Mission:
    """``n`` robots in a line abreast along y = 0 (``2 separation`` [m] apart) change into a circle of
    circumference ``2.5 separation n`` [m] centred ahead of them at y = 40 + the circle's radius; robot i of
    the line takes the i-th circle point counted clockwise from its west end (targets of radius 1 [m])."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    step = 2.0 * separation
    R = max(2.5 * separation * n / (2 * math.pi), 2.0 * separation)
    cy = 40.0 + R
    targets, robots = [], []
    for i in range(n):
        x0 = step * (i - (n - 1) / 2.0)
        a = math.pi - 2 * math.pi * (i + 0.5) / n  # from the west, clockwise
        targets.append((f"f{i}", R * math.cos(a), cy + R * math.sin(a), 1.0))
        robots.append((f"r{i}", x0, 0.0, [("slot", f"f{i}", hold)]))
    text = _toml(
        f"formation_change_{n}",
        f"{n} robots from a line abreast into a circle of radius {R:.1f} m",
        separation,
        targets,
        robots,
        [],
    )
    return loads_mission(text, source=f"<formation_change_{n}>")


def pond_patrol(n: int = 3, seed: int = 0, waypoints: int = 3) -> Mission:
    """``n`` unicycles (``|v| <= 8`` [m/s], ``|turn rate| <= 0.5`` [rad/s]) around a pond.

    The pond is a keep-out circle of radius 25 [m] at the origin; robot i starts 100 [m] out at angle
    2 pi i / n, heading along the shore (counter-clockwise), and visits ``waypoints`` waypoints in order (targets
    of radius 4 [m], 2 [s] each) drawn on a ring of radius 40-60 [m], each at most a quarter turn on from the last.
    Every visit has a time window: with c the time to fly the straight legs to it so far at 6 [m/s], it may start
    no earlier than 0.6 c and must end by 1.8 c plus 2 [s] per visit so far plus 2 [s] (the windows bind, but leave
    room for the detour round the pond and the turns). Separation 5 [m]. The same ``seed`` gives the same mission.
    """
    if n < 1 or waypoints < 1:
        raise ValueError(f"n and waypoints must be >= 1, got {n} and {waypoints}")
    rng = np.random.default_rng(seed)
    out = [
        f'[mission]\nname = "pond_patrol_{n}_s{seed}"\n'
        f'description = "{n} unicycles visit waypoints round a pond in order, within time windows (seed {seed})"\n'
        "separation = 5.0\n",
        "[solver]\nmax_iterations = 200\n",
        '[[zones]]\nname = "pond"\ncenter = [0.0, 0.0]\nradius = 25.0\n',
    ]
    robots = []
    for i in range(n):
        a0 = 2.0 * math.pi * i / n
        start = np.array([100.0 * math.cos(a0), 100.0 * math.sin(a0)])
        here, angle, clock, acts = start, a0, 0.0, []
        for k in range(waypoints):
            angle += rng.uniform(0.15, 0.5) * math.pi
            w = rng.uniform(40.0, 60.0) * np.array([math.cos(angle), math.sin(angle)])
            clock += float(np.hypot(*(w - here))) / 6.0
            name = f"w{i}_{k}"
            out.append(f'[[targets]]\nname = "{name}"\nposition = [{w[0]:.4f}, {w[1]:.4f}]\nradius = 4.0\n')
            acts.append(
                f'  {{ name = "visit{k}", target = "{name}", min_duration = 2.0, '
                f"earliest_start = {0.6 * clock:.2f}, latest_end = {2.0 + 1.8 * clock + 2.0 * (k + 1):.2f} }}"
            )
            here = w
        robots.append(
            f'[[robots]]\nname = "u{i}"\ndynamics = "unicycle"\nstart = [{start[0]:.4f}, {start[1]:.4f}]\n'
            f"start_heading = {a0 + math.pi / 2:.6f}\nmax_speed = 8.0\nmax_turn_rate = 0.5\n"
            "activities = [\n" + ",\n".join(acts) + ",\n]\n"
        )
    return loads_mission("\n".join(out + robots), source=f"<pond_patrol_{n}_s{seed}>")
