"""Violations of the nonlinear terms (ntgdsl.transcription.terms) described in mission terms: robot, segment, time,
units.

Each test builds an iterate that violates one term in a known way (straight lines, a parabola, a stop)
and checks the message of its worst row, numbers included, against values computed here.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pytest

import missions as small
import ntgdsl
from ntgdsl.mission import loads_mission
from ntgdsl.sqp.result import Status
from ntgdsl.transcription.dynamics import Unicycle
from ntgdsl.transcription.initial_guess import initial_guess
from ntgdsl.transcription.terms.acceleration import AccelerationTerm
from ntgdsl.transcription.terms.boundary import HeadingContinuityTerm, VelocityContinuityTerm
from ntgdsl.transcription.terms.keep_out import KeepOutTerm
from ntgdsl.transcription.terms.turn_rate import MinSpeedTerm, TurnRateTerm
from ntgdsl.transcription.transcription import Transcription, transcribe
from ntgdsl.verify import verify

NUM = r"([-+0-9.e]+)"


def setup(name: str) -> tuple[Transcription, np.ndarray]:
    tr = transcribe(small.load(name))
    return tr, initial_guess(tr).copy()


def gid(tr: Transcription, name: str) -> int:
    return next(s.gid for s in tr.timeline.segments if s.name == name)


def put(tr: Transcription, v: np.ndarray, g: int, fx, fy) -> None:
    """Segment g's coefficients to the spline (exact for polynomials of degree < order) through x = fx(tau), y =
    fy(tau)."""
    tau = np.linspace(0.0, 1.0, 41)
    B = tr.basis.collocation_dense(tau, 0)
    cols = tr.layout.cols(g)
    v[cols.x] = np.linalg.lstsq(B, fx(tau), rcond=None)[0]
    v[cols.y] = np.linalg.lstsq(B, fy(tau), rcond=None)[0]


def line(tr: Transcription, v: np.ndarray, g: int, p0, p1) -> None:
    """Segment g's coefficients to the straight line from p0 to p1 [m] at constant speed (exact: Greville)."""
    cols, gr = tr.layout.cols(g), tr.basis.greville
    v[cols.x] = p0[0] + (p1[0] - p0[0]) * gr
    v[cols.y] = p0[1] + (p1[1] - p0[1]) * gr


def start_of(tr: Transcription, v: np.ndarray, g: int) -> float:
    s = tr.timeline.segments[g]
    T = v[tr.layout.T_slice]
    return float(sum(T[h] for h in tr.timeline.robot_segments[s.robot_index][: s.index]))


def worst(term, v: np.ndarray, rows=None) -> str:
    """The message of the term's most violated row (of those where ``rows(ids)`` holds), which must be violated."""
    ids, c = term.values(v)
    if rows is not None:
        keep = rows(ids)
        ids, c = ids[keep], c[keep]
    i = int(np.argmax(c))
    assert c[i] > 0
    return term.describe(v, int(ids[i]), float(c[i]))


def at_pair(term, g: int, h: int):
    """Rows of a boundary term on the boundary between segments g and h."""
    k = term.pairs.index((g, h))
    return lambda ids: ids // term.rows_per_pair == k


def only(tr: Transcription, cls) -> object:
    return next(t for t in tr.terms if type(t) is cls)


def test_keep_out_names_robot_segment_time_and_distance() -> None:
    """A straight flight through zone z1's centre at tau = 1/2 is reported at that time, 0 m from the centre."""
    tr, v = setup("one_robot_keep_out")
    g = gid(tr, "to_look2")
    line(tr, v, g, (0.0, 20.0), (30.0, 20.0))  # t1 -> t2 through the zone's centre (15, 20)
    term = only(tr, KeepOutTerm)
    msg = worst(term, v, lambda ids: term.g[ids] == g)
    t = start_of(tr, v, g) + 0.5 * v[tr.layout.T_slice][g]
    assert re.fullmatch(
        rf"keep-out: r1 in to_look2 at t = {t:.2f} s: {NUM} m from the centre of zone 'z1' < "
        rf"radius 6 m \+ safety_radius 0 m \+ {NUM} m sampling margin",
        msg,
    ), msg
    assert abs(float(re.search(r": ([-0-9.e]+) m from", msg).group(1))) < 1e-6


def test_keep_out_margins_cover_every_instant_of_each_segment() -> None:
    """Each sample's margin kappa_q T_g is v T_g times half its larger tau gap, so the samples' reach
    (margin / v, in time) covers [0, T_g] of every segment; at a robot's fixed start it is tiny."""
    tr, v = setup("one_robot_keep_out")
    term = only(tr, KeepOutTerm)
    T = v[tr.layout.T_slice]
    speed = tr.speed[0]
    for seg in tr.timeline.segments:
        rows = np.flatnonzero((term.g == seg.gid) & (term.z == 0))
        t = term.tau[rows] * T[seg.gid]
        reach = term.kappa[rows] * T[seg.gid] / speed
        assert t[0] == 0.0 and t[-1] == pytest.approx(T[seg.gid]) and np.all(np.diff(t) > 0)
        # consecutive samples' reaches meet: no instant is farther than its reach from a sample
        assert np.all(t[:-1] + reach[:-1] + reach[1:] >= t[1:] - 1e-12)
        if seg.index == 0:
            assert reach[0] <= t[1] and t[1] < 1e-3 * T[seg.gid]


def test_keep_out_values_are_the_distances_to_each_zone_at_each_sample() -> None:
    """Each row is R + kappa T - |p(tau) - z| with p the segment's curve at the row's tau (its own evaluation:
    scipy's B-spline), for two zones; the values kept for the last point are the values at the point it holds
    now, even after it changed in place, and the SQP cannot write to them."""
    text = small.one_robot_keep_out().replace(
        "[[zones]]", '[[zones]]\nname = "z2"\ncenter = [5.0, 10.0]\nradius = 2.0\n\n[[zones]]', 1
    )
    tr = transcribe(loads_mission(text))
    v = initial_guess(tr)
    term = only(tr, KeepOutTerm)
    assert len(tr.mission.zones) == 2 and set(term.z) == {0, 1}

    def expected(v):
        from scipy.interpolate import BSpline

        T = v[tr.layout.T_slice]
        C = tr.layout.coefficients(v)
        out = np.empty(len(term.g))
        for i, (g, z, tau) in enumerate(zip(term.g, term.z, term.tau, strict=True)):
            k = tr.basis.order - 1
            p = [BSpline(tr.basis.knots, C[g, a], k)(tau) for a in (0, 1)]
            zone = tr.mission.zones[z]
            out[i] = term.R[i] + term.kappa[i] * T[g] - math.hypot(p[0] - zone.center[0], p[1] - zone.center[1])
        return out

    ids, c = term.values_within(v, 10.0)
    assert np.array_equal(ids, np.arange(len(term.g))) and np.allclose(c, expected(v), atol=1e-9)
    with pytest.raises(ValueError):
        c[0] = 0.0
    v[: tr.layout.T_slice.start] += np.random.default_rng(3).normal(scale=0.5, size=tr.layout.T_slice.start)
    _, c2 = term.values_within(v, 10.0)
    assert np.allclose(c2, expected(v), atol=1e-9) and not np.allclose(c2, c)


@pytest.mark.parametrize("clearance", [0.02, 0.1])
def test_start_just_outside_a_keep_out_zone_solves(clearance) -> None:
    """A robot starting clearance [m] outside zone z1 (radius 6 m) is not held to a sampling margin at its
    fixed start: the SQP converges and the sampled trajectory keeps out of the zone."""
    text = small.one_robot_keep_out().replace("start = [0.0, 0.0]", f"start = [{15.0 - 6.0 - clearance!r}, 20.0]")
    sol = ntgdsl.solve(loads_mission(text))
    assert sol.status is Status.CONVERGED
    rep = verify(sol)
    assert rep["keep_out"].ok, rep["keep_out"].detail


def test_turn_rate_names_robot_segment_time_and_rad_per_s() -> None:
    """A quarter circle of radius 10 m flown in pi/2 s turns at about 1 rad/s (twice the bound); the message
    gives the fastest turn rate on the bounded stretch, as the unicycle's own state() computes it, and its time."""
    tr, v = setup("unicycle_heading")
    g = gid(tr, "to_look1")
    v[tr.layout.T_slice.start + g] = math.pi / 2
    put(tr, v, g, lambda s: 10.0 - 10.0 * np.cos(math.pi / 2 * s), lambda s: 10.0 * np.sin(math.pi / 2 * s))
    term = only(tr, TurnRateTerm)
    ids, c = term.values(v)
    c = np.where(term.g[ids] == g, c, -np.inf)
    row = int(ids[np.argmax(c)])
    msg = term.describe(v, row, float(c.max()))
    m = re.fullmatch(
        rf"turn rate: r1 in to_look1 at t = {NUM} s: turns at {NUM} rad/s > max_turn_rate 0\.5 rad/s "
        rf"\(the fastest between t = {NUM} and {NUM} s\)",
        msg,
    )
    assert m, msg
    L, j = tr.basis.intervals, term.j[row]
    tau = np.linspace(j / L, (j + 1) / L, 17)
    cols, T = tr.layout.cols(g), v[tr.layout.T_slice][g]
    rate = np.abs(Unicycle.state(tr.mission.robots[0], tr.basis, v[cols.x], v[cols.y], T, tau)["turn_rate"])
    assert float(m.group(2)) == pytest.approx(rate.max(), rel=2e-3) and rate.max() == pytest.approx(1.0, abs=0.02)
    assert float(m.group(1)) == pytest.approx(tau[np.argmax(rate)] * T, abs=0.006)
    assert (float(m.group(3)), float(m.group(4))) == pytest.approx((tau[0] * T, tau[-1] * T), abs=0.006)


def test_min_speed_names_robot_segment_time_and_speed() -> None:
    """A transit flown at a crawl (a straight line at 0.1 m/s) is reported with that speed and the bound."""
    tr, v = setup("unicycle_heading")
    g = gid(tr, "to_look2")
    T = v[tr.layout.T_slice][g]
    line(tr, v, g, (10.0, 10.0), (10.0 + 0.1 * T, 10.0))
    term = only(tr, MinSpeedTerm)
    msg = worst(term, v, lambda ids: term.g[ids] == g)
    vmin = Unicycle.min_speed(tr.mission.robots[0])
    assert re.fullmatch(
        rf"min speed: r1 in to_look2 at t = {NUM} s: speed 0\.1 m/s < min_speed {vmin:g} m/s "
        rf"\(the slowest between t = {NUM} and {NUM} s\)",
        msg,
    ), msg


def test_acceleration_names_robot_segment_time_and_m_per_s2() -> None:
    """A transit x = a tau^2 accelerates at 2a / T^2 everywhere: that |a| and the excess on the inscribed
    polygon, (2a / T^2 - a_max) cos(pi/N), are in the message."""
    tr, v = setup("di_two_targets")
    g = gid(tr, "to_look1")
    T = v[tr.layout.T_slice][g]
    put(tr, v, g, lambda s: 3.0 * T**2 * s**2, lambda s: 0.0 * s)  # 6 m/s^2 along +x
    term = only(tr, AccelerationTerm)
    msg = worst(term, v, lambda ids: term.g[ids] == g)
    over = (6.0 - 2.0) * math.cos(math.pi / tr.mission.solver.region_facets)
    assert re.fullmatch(
        rf"acceleration: r1 in to_look1 at t = {NUM} s: \|a\| = 6 m/s\^2 > max_accel 2 m/s\^2 "
        rf"\(its conservative bound is over by {over:.3g} m/s\^2\)",
        msg,
    ), msg


def test_velocity_continuity_names_the_jump_in_m_per_s() -> None:
    """A transit flown straight at constant velocity into an action that holds still jumps by that velocity."""
    tr, v = setup("di_two_targets")
    g, h = gid(tr, "to_look1"), gid(tr, "look1")
    Tg = v[tr.layout.T_slice][g]
    line(tr, v, g, (0.0, 0.0), (15.0, 5.0))  # to t1
    line(tr, v, h, (15.0, 5.0), (15.0, 5.0))
    term = only(tr, VelocityContinuityTerm)
    msg = worst(term, v, at_pair(term, g, h))
    vx, vy = 15.0 / Tg, 5.0 / Tg
    assert msg == (
        f"velocity continuity: r1 at t = {Tg:.2f} s, from to_look1 into look1: velocity jumps by "
        f"{math.hypot(vx, vy):.3g} m/s, from [{vx:.3g}, {vy:.3g}] to [0, 0] m/s; it must be continuous"
    )


def test_heading_continuity_names_the_jump_in_rad() -> None:
    """Arriving heading north-east and leaving heading east is a jump of pi/4 rad at the boundary time."""
    tr, v = setup("unicycle_heading")
    g, h = gid(tr, "to_look1"), gid(tr, "look1")
    Tg, Th = v[tr.layout.T_slice][g], v[tr.layout.T_slice][h]
    line(tr, v, g, (0.0, 0.0), (10.0, 10.0))  # to t1, heading pi/4
    line(tr, v, h, (10.0, 10.0), (11.0, 10.0))  # east at 1 m per unit tau
    term = only(tr, HeadingContinuityTerm)
    msg = worst(term, v, at_pair(term, g, h))
    assert msg == (
        f"heading continuity: r1 at t = {Tg:.2f} s, from to_look1 into look1: heading jumps by "
        f"{math.pi / 4:.3g} rad, from {math.pi / 4:.3g} to 0 rad, at speeds "
        f"{math.hypot(10, 10) / Tg:.3g} and {1 / Th:.3g} m/s; it must be continuous"
    )


@pytest.mark.parametrize("name", ["unicycle_heading", "di_two_targets", "one_robot_keep_out"])
def test_no_message_speaks_of_spline_internals(name) -> None:
    """At a random iterate, no term's message names knot intervals, Bernstein coefficients or control point indices."""
    tr, v = setup(name)
    rng = np.random.default_rng(1)
    v[: tr.layout.T_slice.start] += rng.normal(0.0, 3.0, tr.layout.T_slice.start)
    for term in tr.terms:
        ids, c = term.values(v)
        for i in np.flatnonzero(c > 0)[:20]:
            msg = term.describe(v, int(ids[i]), float(c[i]))
            assert not re.search(r"knot interval|Bernstein|control point \d", msg), msg
            assert re.search(r"at t = \d+\.\d\d s", msg), msg


@pytest.mark.parametrize("chunk", [7, 1000])
def test_separation_values_leave_out_exactly_the_rows_below_far_in_chunks_of_any_size(chunk) -> None:
    """At a swap's first guess (every robot crossing the centre) and a point near it, ``values`` holds every row
    above ``-far`` with the value its own geometry gives, whatever the chunk its geometry is computed in, and no
    row below ``-far`` (the Term contract allows leaving those out: no merit, never screened into a QP)."""
    from ntgdsl.mission import scenarios

    tr = transcribe(scenarios.swap(6))
    term = next(b for b in tr.blocks if b.kind == "separation")
    v = initial_guess(tr)
    rng = np.random.default_rng(chunk)
    for x in (v, v + np.where(np.arange(len(v)) < tr.layout.T_slice.start, rng.normal(0.0, 2.0, len(v)), 0.0)):
        every = term._all_ids(x, np.inf)
        value = term._value(term._geometry(x, every))
        term._cache, term.chunk = None, chunk
        ids, c = term.values(x)
        want = value > -term.far
        assert want.sum() < len(every)  # the instance has far rows to leave out
        assert np.array_equal(ids, every[want])
        np.testing.assert_allclose(c, value[want], rtol=0, atol=1e-12)
