"""The SQP's starting point: durations from the temporal network, straight-line paths.

Transit durations are first asked to allow the straight line at a fraction of the
speed bound; if the network cannot accommodate that, its bare earliest schedule
is used. Either way the schedule is the earliest-time solution of a consistent
STN, so every timing relation holds at the start. Action segments stay put at a
point inside the target (offset per robot, so robots sharing a target do not
start on top of each other). Paths are polylines around keep-out zones; a model with a
prescribed start direction first flies its :meth:`~ntgdsl.transcription.dynamics.base.FlatModel.departure`
(a unicycle whose first target is behind it turns on an arc).
"""

from __future__ import annotations

import logging

import numpy as np

from ntgdsl.mission import Mission, PolygonZone
from ntgdsl.temporal.network import Edge, negative_cycle, shortest_paths
from ntgdsl.transcription.discretization import Discretization
from ntgdsl.transcription.dynamics import MODELS
from ntgdsl.transcription.guess_routes import crosses, visible_route

log = logging.getLogger(__name__)

GUESS_MARGIN = 0.02
"""How far the guess keeps off keep-out zones beyond a robot's safety radius, per metre of the mission's length
scale (2 m for 100 m legs)."""


def _places(tr: Discretization) -> dict[int, tuple[np.ndarray, np.ndarray]]:
    """Entry and exit point [m] of each action segment in the initial guess.

    Robots that hover hold one point (entry = exit); models that must keep moving
    (:attr:`ntgdsl.mission.schema.Robot.moves_in_actions`) pass through the target along the line from the
    previous place to the next one.
    """
    m = tr.mission
    targets = {t.name: t for t in m.targets}
    n = max(len(m.robots), 1)
    centre = {}
    for s in tr.timeline.segments:
        if s.kind == "action":
            t = targets[s.target]
            ang = 2 * np.pi * s.robot_index / n + 0.3
            centre[s.gid] = np.asarray(t.position) + 0.5 * t.radius * np.array([np.cos(ang), np.sin(ang)])
    out = {}
    for ri, robot in enumerate(m.robots):
        acts = [g for g in tr.timeline.robot_segments[ri] if g in centre]
        moving = robot.moves_in_actions
        prev = np.asarray(robot.start, dtype=float)
        for k, g in enumerate(acts):
            c = centre[g]
            if not moving:
                out[g] = (c, c)
                continue
            nxt = centre[acts[k + 1]] if k + 1 < len(acts) else c + (c - prev)
            d = nxt - prev
            d = d / np.hypot(*d) if np.hypot(*d) > 1e-9 else np.array([1.0, 0.0])
            h = 0.3 * targets[tr.timeline.segments[g].target].radius
            out[g] = (c - h * d, c + h * d)
            prev = c
    return out


def detour(a: np.ndarray, b: np.ndarray, zones: list[tuple[np.ndarray, float]], depth: int = 0) -> list[np.ndarray]:
    """A polyline from a to b [m] that passes keep-out circles (centre, radius) on their near side."""
    if depth > 6:
        return [a, b]
    ab = b - a
    L2 = float(ab @ ab)
    worst, best = 0.0, None
    for c, r in zones:
        s = 0.0 if L2 == 0 else float(np.clip((c - a) @ ab / L2, 0.0, 1.0))
        closest = a + s * ab
        gap = float(np.hypot(*(closest - c)))
        if gap < r and 0.0 < s < 1.0 and r - gap > worst:
            worst, best = r - gap, (c, r, closest, gap)
    if best is None:
        return [a, b]
    c, r, closest, gap = best
    side = (closest - c) / gap if gap > 1e-9 else np.array([-ab[1], ab[0]]) / np.sqrt(L2)
    via = c + side * r * 1.25
    left = detour(a, via, zones, depth + 1)
    return left[:-1] + detour(via, b, zones, depth + 1)


def _paths(tr: Discretization) -> dict[int, list[np.ndarray]]:
    """Initial polyline of every transit segment: around the keep-out zones, passing other robots on the right
    (made once per transcription, :attr:`Discretization.guess_paths`)."""
    if tr.guess_paths is None:
        paths = zone_paths(tr)
        if tr.mission.mission.separation > 0 and len(tr.mission.robots) > 1:
            paths = keep_right(tr, paths)
        tr.guess_paths = paths
    return tr.guess_paths


def zone_paths(tr: Discretization) -> dict[int, list[np.ndarray]]:
    """Initial polyline of every transit segment, around the keep-out zones.

    Members of a formation fly to its activity on one polyline, shifted by each member's offset
    from the group's mean start: on their own, two members on either side of the line through a
    zone's centre would pass it on opposite sides and tear the formation apart.
    """
    m = tr.mission
    places = _places(tr)
    out = {}
    ends = {}  # transit gid -> (where its straight part starts, its entry point, departure points before that)
    for ri, robot in enumerate(m.robots):
        zones = _zones(m, robot.safety_radius)
        here = np.asarray(robot.start, dtype=float)
        for k, g in enumerate(tr.timeline.robot_segments[ri]):
            if tr.timeline.segments[g].kind == "transit":
                entry, exit_ = places[g + 1]
                # leave the start as the model must (a unicycle along its heading), then go straight
                lead = MODELS[robot.dynamics].departure(robot, entry) if k == 0 else []
                out[g] = [here] + lead[:-1] + detour(lead[-1], entry, zones) if lead else detour(here, entry, zones)
                out[g] = _past_polygons(m, robot.safety_radius, out[g], len(lead[:-1]) + 1 if lead else 0)
                ends[g] = (lead[-1] if lead else here, entry, [here] + lead[:-1] if lead else [])
                here = exit_
    for f in m.formations:
        members = [next(i for i, r in enumerate(m.robots) if r.name == name) for name in f.robots]
        found = [
            next(
                (
                    g
                    for g in tr.timeline.robot_segments[ri]
                    if tr.timeline.segments[g].kind == "transit" and tr.timeline.segments[g].activity == f.activity
                ),
                None,
            )
            for ri in members
        ]
        if None in found or not m.zones:
            continue
        group = [g for g in found if g is not None]  # all of them (checked above)
        a = np.array([ends[g][0] for g in group])
        b = np.array([ends[g][1] for g in group])
        zones = _zones(m, max(m.robots[ri].safety_radius for ri in members))
        via = detour(a.mean(axis=0), b.mean(axis=0), zones)[1:-1]
        for g, ai, bi in zip(group, a, b, strict=True):
            shift = ai - a.mean(axis=0)
            out[g] = ends[g][2] + [ai] + [p + shift for p in via] + [bi]
    return out


KEEP_RIGHT_ROUNDS = 10
"""Rounds of :func:`keep_right`: each widens, by half, the offset of every transit still in a jam."""
JAM = 2
"""Other robots that must come at a robot at once (within 1.5 separations, headings more than 90 degrees
apart) for :func:`keep_right` to move its transit. Two robots meeting head-on are left to the SQP: on
random crossings (8 and 16 robots, 9 seeds) moving them too changed the local optimum found by up to
1.7 % of the cost, either way, and saved no iterations."""


def keep_right(tr: Discretization, paths: dict[int, list[np.ndarray]]) -> dict[int, list[np.ndarray]]:
    """Transit polylines that pass other robots on the right where the straight guess jams them together.

    Straight-line guesses of crossing robots meet (an antipodal swap puts every robot at the centre at
    once), and the SQP then spends its early iterations untangling them, many steps rejected. Here, on the
    guess's own schedule, a transit is *jammed* when, in the middle 80 % of it, at least :data:`JAM` other
    robots come at its robot at once (closer than 1.5 separations, headings more than 90 degrees apart).
    Each jammed transit gets one waypoint at its worst instant, moved to the right of the direction of
    travel by one separation, then by half as much again every round in which that widening took it further
    from the others (up to 0.3 of its length): robots that all keep right turn about one another as on a
    roundabout. The polylines with the least total shortfall are kept. Formation transits stay as they are.

    On the antipodal swap this took the SQP from 15 / 34 / 46 iterations (8 / 16 / 32 robots) to
    10 / 18 / 16, to optima 1.8 / 2.6 / 3.3 % cheaper; random crossings, which jam rarely, kept theirs.
    """
    m, tl = tr.mission, tr.timeline
    sep = m.mission.separation
    need = 1.5 * sep
    in_formation = {(r, f.activity) for f in m.formations for r in f.robots}
    movable = {g for g in paths if (tl.segments[g].robot, tl.segments[g].activity) not in in_formation}
    if not movable:
        return paths
    places = _places(tr)
    T = _durations(tr, paths)
    start = _segment_starts(tr, T)
    horizon = float(max(start[g] + T[g] for g in range(len(T)))) if len(T) else 0.0
    vmax = max(r.speed_bound() for r in m.robots)
    dt = sep / (2.0 * vmax) if vmax > 0 else horizon / 200.0
    times = np.linspace(0.0, horizon, int(min(max(np.ceil(horizon / dt), 50), 2000)) + 1)
    where: dict[int, tuple[float, float]] = {}  # gid -> (arc-length fraction of its waypoint, offset [m])
    frozen: set[int] = set()  # transits whose last widening did not bring them further from the others
    last: dict[int, float] = {}
    best, best_bad = paths, np.inf
    current = paths
    for _ in range(KEEP_RIGHT_ROUNDS):
        pos, seg_at = _positions(tr, current, places, start, T, times)
        bad = {g: kg for g, kg in _conflicts(tr, pos, seg_at, need).items() if g in movable}
        # conflicts at a transit's ends (a shared start or target) are the timing's: no offset mends them
        frac = {g: (times[k] - start[g]) / T[g] if T[g] > 0 else 0.5 for g, (k, _) in bad.items()}
        bad = {g: kg for g, kg in bad.items() if 0.1 <= frac[g] <= 0.9 or g in where}
        total = sum(need - gap for _, gap in bad.values())
        if total < best_bad:
            best, best_bad = current, total
        if not bad:
            break
        grew = False
        for g, (_k, gap) in bad.items():
            if g in frozen:
                continue
            if g not in where:
                where[g], grew = (float(frac[g]), sep), True
            elif gap > last.get(g, -np.inf) + 1e-3 * sep and 1.5 * where[g][1] <= 0.3 * _arc(paths[g])[2]:
                where[g], grew = (where[g][0], 1.5 * where[g][1]), True
            else:
                frozen.add(g)
            last[g] = gap
        if not grew:
            break
        current = dict(paths)
        for g, (f, off) in where.items():
            current[g] = _with_offset(paths[g], f, off, _zones(m, m.robots[tl.segments[g].robot_index].safety_radius))
    if best is not paths:
        log.info(
            "initial guess: transits moved to pass other robots on the right (%d tried); conflicts left %.3g m in all",
            len(where),
            best_bad,
        )
    return best


def guess_positions(tr: Discretization, paths: dict[int, list[np.ndarray]], times: np.ndarray) -> np.ndarray:
    """Every robot's position [m] at ``times`` [s] (R, K, 2) when it flies ``paths`` (transit polylines) at
    constant speed on the guess's schedule for them, holding or crossing its targets in between."""
    T = _durations(tr, paths)
    return _positions(tr, paths, _places(tr), _segment_starts(tr, T), T, np.asarray(times, dtype=float))[0]


def _segment_starts(tr: Discretization, T: np.ndarray) -> np.ndarray:
    """Start time [s] of every segment when each robot's segments follow one another from t = 0."""
    start = np.zeros(len(T))
    for gids in tr.timeline.robot_segments:
        t = 0.0
        for g in gids:
            start[g] = t
            t += T[g]
    return start


def _arc(path: list[np.ndarray]) -> tuple[np.ndarray, np.ndarray, float]:
    """A polyline's points (N, 2) [m], the fraction of its arc length at each (0 … 1; evenly spaced for a
    polyline of length 0) and its length [m]."""
    P = np.array(path, dtype=float)
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(P, axis=0).T))])
    return P, (s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(P))), float(s[-1])


def _point_at(path: list[np.ndarray], frac: np.ndarray) -> np.ndarray:
    """Points [m] at fractions of a polyline's arc length (constant speed along it)."""
    P, s, _ = _arc(path)
    return np.stack([np.interp(frac, s, P[:, 0]), np.interp(frac, s, P[:, 1])], axis=-1)


def _positions(
    tr: Discretization,
    paths: dict[int, list[np.ndarray]],
    places: dict[int, tuple[np.ndarray, np.ndarray]],
    start: np.ndarray,
    T: np.ndarray,
    times: np.ndarray,
) -> tuple[np.ndarray, np.ndarray]:
    """Every robot's guessed position [m] at ``times`` (R, K, 2), and the segment it is in (R, K; -1 before
    its first and after its last segment, where it stands at its start or end)."""
    R, K = len(tr.mission.robots), len(times)
    pos = np.zeros((R, K, 2))
    seg_at = np.full((R, K), -1)
    for ri, robot in enumerate(tr.mission.robots):
        pos[ri] = np.asarray(robot.start, dtype=float)
        for g in tr.timeline.robot_segments[ri]:
            sel = (times >= start[g]) & (times <= start[g] + T[g])
            frac = (times[sel] - start[g]) / T[g] if T[g] > 0 else np.zeros(sel.sum())
            if g in paths:
                pos[ri, sel] = _point_at(paths[g], frac)
            else:
                a, b = places[g]
                pos[ri, sel] = a + frac[:, None] * (b - a)
            seg_at[ri, sel] = g
            pos[ri, times > start[g] + T[g]] = pos[ri, sel][-1] if sel.any() else pos[ri, 0]
    return pos, seg_at


def _conflicts(tr: Discretization, pos: np.ndarray, seg_at: np.ndarray, need: float) -> dict[int, tuple[int, float]]:
    """Jammed transit segments (see :func:`keep_right`; fellow members of a formation do not count), each with the
    sample index of its robot's closest approach and the distance [m] there."""
    names = [r.name for r in tr.mission.robots]
    # only robots that come at each other (headings more than 90 degrees apart): passing on the right
    # mends those; robots crossing at an angle or following each other are the timing's to part
    vel = np.gradient(pos, axis=1)
    u = vel / np.maximum(np.linalg.norm(vel, axis=-1, keepdims=True), 1e-12)
    apart = np.eye(len(names), dtype=bool)  # pairs that never count: a robot and itself, a formation's members
    for f in tr.mission.formations:
        members = [names.index(r) for r in f.robots]
        apart[np.ix_(members, members)] = True
    gap = np.full(pos.shape[:2], np.inf)  # (R, K): distance to the nearest other robot
    crowd = np.zeros(pos.shape[:2], dtype=int)  # (R, K): robots that near
    for i in range(len(names)):  # one robot at a time: (R, K) at once, not (R, R, K) (1.4 GB for 256 robots)
        d = np.linalg.norm(pos[i][None] - pos, axis=-1)
        d[(np.einsum("kc,jkc->jk", u[i], u) >= 0.0) | apart[i][:, None]] = np.inf
        gap[i], crowd[i] = d.min(axis=0), (d < need).sum(axis=0)
    gap = np.where(crowd >= JAM, gap, np.inf)
    out: dict[int, tuple[int, float]] = {}
    segs = tr.timeline.segments
    for ri in range(len(names)):
        for k in np.flatnonzero(gap[ri] < need):
            g = int(seg_at[ri, k])
            if g >= 0 and segs[g].kind == "transit" and gap[ri, k] < out.get(g, (0, np.inf))[1]:
                out[g] = (int(k), float(gap[ri, k]))
    return out


def _with_offset(
    path: list[np.ndarray], frac: float, offset: float, zones: list[tuple[np.ndarray, float]]
) -> list[np.ndarray]:
    """``path`` through one more point: the one at ``frac`` of its arc length moved ``offset`` [m] to the right
    of the direction of travel there, between the polyline's points before and after it (a unicycle's
    departure arc and the detours elsewhere stay), the two new legs around the zones."""
    p = _point_at(path, np.array([frac - 1e-3, frac, frac + 1e-3]))
    d = p[2] - p[0]
    n = np.hypot(*d)
    if n < 1e-12:
        return path
    via = p[1] + offset * np.array([d[1], -d[0]]) / n
    if any(np.hypot(*(via - c)) < r for c, r in zones):
        return path
    P, s, _ = _arc(path)
    i = int(np.clip(np.searchsorted(s, frac, side="right"), 1, len(P) - 1))  # P[:i] come before it
    head, tail = list(P[:i]), list(P[i:])
    return head[:-1] + detour(head[-1], via, zones)[:-1] + detour(via, tail[0], zones) + tail[1:]


def _past_polygons(m: Mission, safety_radius: float, path: list[np.ndarray], head: int) -> list[np.ndarray]:
    """``path`` (its first ``head`` points a departure to keep), or, where it cuts a polygon zone, the shortest route
    past every zone from its last kept point (:func:`~ntgdsl.transcription.guess_routes.visible_route`)."""
    if not crosses(path, [z.shape() for z in m.zones if isinstance(z, PolygonZone)], safety_radius):
        return path
    areas = [z.shape() for z in m.zones]
    route = visible_route(path[head], path[-1], areas, safety_radius + GUESS_MARGIN * m.length_scale)
    return path if route is None else path[:head] + route


def _zones(m: Mission, safety_radius: float) -> list[tuple[np.ndarray, float]]:
    """Keep-out circles (centre, radius) the initial guess stays out of: each zone's disc (a polygon's holds it),
    safety radius and 2 m (for 100 m legs: it scales with the mission's length)."""
    margin = GUESS_MARGIN * m.length_scale
    discs = [z.disc() for z in m.zones]
    return [(np.asarray(c, dtype=float), r + safety_radius + margin) for c, r in discs]


def _length(path: list[np.ndarray]) -> np.ndarray:
    """Displacement-equivalent of a polyline for travel-time bounds (its length along x and y)."""
    steps = np.abs(np.diff(np.array(path), axis=0))
    return steps.sum(axis=0)


def initial_durations(tr: Discretization) -> np.ndarray:
    """Durations [s] of a schedule satisfying the temporal network."""
    return _durations(tr, _paths(tr))


def _durations(tr: Discretization, paths: dict[int, list[np.ndarray]]) -> np.ndarray:
    """Durations [s] of the earliest schedule satisfying the temporal network that lets every transit fly its
    polyline at the model's initial speed fraction (or of the bare earliest schedule if none does)."""
    net = tr.network
    tl = tr.timeline
    m = tr.mission
    pref = net.min_duration.copy()
    for ri, robot in enumerate(m.robots):
        model = MODELS[robot.dynamics]
        for g in tl.robot_segments[ri]:
            if tl.segments[g].kind == "transit":
                need = robot.min_travel_time(_length(paths[g]), 0.0) / model.initial_speed_fraction()
                pref[g] = max(pref[g], need, _cheapest_time(m, _arc(paths[g])[2]))
    edges = list(net.edges) + [Edge(s.end_node, s.start_node, -pref[s.gid], "initial guess") for s in tl.segments]
    if negative_cycle(tl.n_nodes, edges) is None:
        D = shortest_paths(tl.n_nodes, edges)
    else:
        log.info("preferred transit times do not fit the timing; starting from the earliest schedule")
        D = net.distance
    earliest = -D[:, 0]
    return np.array([earliest[s.end_node] - earliest[s.start_node] for s in tl.segments])


def _cheapest_time(m: Mission, length: float) -> float:
    """The duration [s] that minimizes the cost of flying ``length`` [m] straight at constant speed,
    ``alpha_T T^2 + alpha_u length^2 / T``: ``(alpha_u length^2 / (2 alpha_T))^(1/3)`` (0 without a time weight:
    then only the speed bound sets it)."""
    if m.cost.time <= 0.0:
        return 0.0
    return float((m.cost.effort * length**2 / (2.0 * m.cost.time)) ** (1.0 / 3.0))


def initial_guess(tr: Discretization) -> np.ndarray:
    """NLP variables ``v`` of the starting point."""
    L, basis = tr.layout, tr.basis
    v = np.zeros(L.n)
    v[L.T_slice] = tr.reference_durations if len(tr.reference_durations) else initial_durations(tr)
    places = _places(tr)
    paths = _paths(tr)
    gr = basis.greville
    for ri in range(len(tr.mission.robots)):
        for g in tr.timeline.robot_segments[ri]:
            c = L.cols(g)
            if g in places:  # action: hold the point, or pass from entry to exit
                (ax, ay), (bx, by) = places[g]
                v[c.x] = ax + (bx - ax) * gr
                v[c.y] = ay + (by - ay) * gr
                continue
            # transit: control points on the polyline, at Greville abscissae of its arc length
            P, s, _ = _arc(paths[g])
            v[c.x] = np.interp(gr, s, P[:, 0])
            v[c.y] = np.interp(gr, s, P[:, 1])
    return v
