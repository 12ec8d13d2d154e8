"""The B-spline basis of one flat output on one segment (ntgdsl.transcription.bspline.SplineBasis)."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from hypothesis.extra import numpy as hnp
from scipy import integrate
from scipy.interpolate import BSpline, PPoly

from ntgdsl.transcription.bspline import SplineBasis


@st.composite
def basis_settings(draw) -> tuple[int, int, int]:
    """(k, l, m) with k in 2..8, l in 1..6, m in 1..k-1."""
    k = draw(st.integers(2, 8))
    return k, draw(st.integers(1, 6)), draw(st.integers(1, k - 1))


@st.composite
def basis_and_coefficients(draw):
    k, l, m = draw(basis_settings())
    b = SplineBasis(k, l, m)
    c = draw(hnp.arrays(np.float64, b.n_coefficients, elements=st.floats(-10, 10, allow_nan=False, width=64)))
    return b, c


def interior_points(b: SplineBasis, per_interval: int = 7) -> np.ndarray:
    """Points strictly inside every knot interval (away from breakpoints)."""
    br = np.linspace(0.0, 1.0, b.intervals + 1)
    f = (np.arange(per_interval) + 0.5) / per_interval
    return (br[:-1, None] + (br[1:] - br[:-1])[:, None] * f[None, :]).ravel()


def scale(c: np.ndarray, b: SplineBasis, d: int) -> float:
    """Rough size of the d-th derivative: max|C| (2 k l)^d, for tolerances."""
    return (1.0 + np.abs(c).max()) * (2.0 * b.order * b.intervals) ** d


@pytest.mark.parametrize(("k", "l", "m"), [(6, 4, 3), (2, 1, 1), (4, 1, 2), (3, 5, 1), (8, 6, 7), (5, 3, 4), (7, 2, 1)])
def test_coefficient_count_and_knots(k: int, l: int, m: int) -> None:
    """p = l(k - m) + m; clamped knots: k zeros, k ones, interior breaks with multiplicity k - m."""
    b = SplineBasis(k, l, m)
    assert b.n_coefficients == l * (k - m) + m
    assert b.degree == k - 1
    assert len(b.knots) == b.n_coefficients + k
    assert np.all(b.knots[:k] == 0.0) and np.all(b.knots[-k:] == 1.0)
    interior = b.knots[k:-k]
    for j in range(1, l):
        assert np.sum(np.isclose(interior, j / l)) == k - m
    assert len(interior) == (l - 1) * (k - m)
    assert np.all(np.diff(b.knots) >= 0)


@given(bs=basis_settings(), tau=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=20))
def test_partition_of_unity(bs, tau) -> None:
    """The basis functions are >= 0 and sum to 1 at every tau in [0, 1]."""
    b = SplineBasis(*bs)
    B = b.collocation(np.array(tau)).toarray()
    assert B.shape == (len(tau), b.n_coefficients)
    assert np.all(B >= -1e-14)
    np.testing.assert_allclose(B.sum(axis=1), 1.0, atol=1e-12)
    assert np.all((np.abs(B) > 0).sum(axis=1) <= b.order)  # local support: at most k nonzero


@given(bc=basis_and_coefficients())
def test_value_matches_scipy(bc) -> None:
    """evaluate(d=0) equals scipy's BSpline on the same knots and coefficients."""
    b, c = bc
    tau = np.linspace(0.0, 1.0, 57)
    ref = BSpline(b.knots, c, b.order - 1)(tau)
    np.testing.assert_allclose(b.evaluate(c, tau), ref, atol=1e-12 * scale(c, b, 0))


@pytest.mark.slow
@settings(deadline=None)
@given(bc=basis_and_coefficients())
def test_derivatives_match_scipy_derivative(bc) -> None:
    """collocation(tau, d) C equals scipy BSpline.derivative(d) for d = 1..m (scipy's limit with repeated knots)."""
    b, c = bc
    ref_spline = BSpline(b.knots, c, b.order - 1)
    tau = np.linspace(0.0, 1.0, 41)
    top = b.smoothness if b.intervals > 1 else b.order - 1
    for d in range(1, top + 1):
        ref = ref_spline.derivative(d)(tau)
        got = b.collocation(tau, d) @ c
        np.testing.assert_allclose(got, ref, atol=1e-10 * scale(c, b, d), err_msg=f"d={d}")


@pytest.mark.slow
@settings(deadline=None)
@given(bc=basis_and_coefficients())
def test_all_derivatives_match_piecewise_polynomials(bc) -> None:
    """Inside each knot interval, derivatives d = 1..k-1 equal those of the polynomial pieces (PPoly)."""
    b, c = bc
    pp = PPoly.from_spline(BSpline(b.knots, c, b.order - 1))
    tau = interior_points(b)
    for d in range(1, b.order):
        np.testing.assert_allclose(
            b.evaluate(c, tau, d), pp.derivative(d)(tau), atol=1e-9 * scale(c, b, d), err_msg=f"d={d}"
        )
    assert np.all(b.evaluate(c, tau, b.order) == 0.0)  # order k: the pieces are of degree k-1


@pytest.mark.slow
@settings(deadline=None)
@given(bc=basis_and_coefficients())
def test_derivatives_match_finite_differences(bc) -> None:
    """The d-th derivative equals the central difference of the (d-1)-th, inside knot intervals."""
    b, c = bc
    tau = interior_points(b, 3)
    h = 1e-6 / b.intervals
    for d in range(1, b.order):
        fd = (b.evaluate(c, tau + h, d - 1) - b.evaluate(c, tau - h, d - 1)) / (2 * h)
        np.testing.assert_allclose(b.evaluate(c, tau, d), fd, atol=1e-5 * scale(c, b, d), err_msg=f"d={d}")


@given(bc=basis_and_coefficients())
def test_derivative_control_map_gives_derivative_spline(bc) -> None:
    """D1 C are the coefficients of z' as a spline of order k-1 on knots[1:-1]; same for D2 and z''."""
    b, c = bc
    tau = interior_points(b, 5)
    for d in range(1, min(3, b.order)):
        D = b.derivative_control_map(d)
        assert D.shape == (b.n_coefficients - d, b.n_coefficients)
        dc = D @ c
        spl = BSpline(b.knots[d:-d], dc, b.order - 1 - d)
        ref = PPoly.from_spline(BSpline(b.knots, c, b.order - 1)).derivative(d)(tau)
        np.testing.assert_allclose(spl(tau), ref, atol=1e-9 * scale(c, b, d), err_msg=f"d={d}")


@given(bc=basis_and_coefficients())
def test_derivative_convex_hull(bc) -> None:
    """z'(tau) lies within [min, max] of the control points D1 C on a fine grid (convex-hull property)."""
    b, c = bc
    dc = b.derivative_control_map(1) @ c
    zp = b.evaluate(c, np.linspace(0.0, 1.0, 501), 1)
    tol = 1e-9 * scale(c, b, 1)
    assert zp.min() >= dc.min() - tol
    assert zp.max() <= dc.max() + tol


@pytest.mark.slow
@given(bc=basis_and_coefficients())
def test_value_convex_hull(bc) -> None:
    """z(tau) lies within [min, max] of the coefficients."""
    b, c = bc
    z = b.evaluate(c, np.linspace(0.0, 1.0, 301))
    assert z.min() >= c.min() - 1e-12 * scale(c, b, 0)
    assert z.max() <= c.max() + 1e-12 * scale(c, b, 0)


@given(bs=basis_settings(), a=st.floats(-100, 100), slope=st.floats(-100, 100))
def test_greville_reproduces_lines(bs, a: float, slope: float) -> None:
    """Coefficients a + b * greville give the line a + b tau (and its derivative b)."""
    b = SplineBasis(*bs)
    g = b.greville
    assert len(g) == b.n_coefficients and g[0] == 0.0 and g[-1] == 1.0 and np.all(np.diff(g) >= 0)
    tau = np.linspace(0.0, 1.0, 33)
    c = a + slope * g
    np.testing.assert_allclose(b.evaluate(c, tau), a + slope * tau, atol=1e-10 * (1 + abs(a) + abs(slope)))
    np.testing.assert_allclose(b.evaluate(c, tau, 1), slope, atol=1e-8 * (1 + abs(slope)) * b.order * b.intervals)


@given(bs=basis_settings())
def test_derivative_greville_reproduce_lines(bs) -> None:
    """The Greville abscissae of the d-th derivative spline reproduce lines with that spline's knots."""
    b = SplineBasis(*bs)
    for d in range(1, b.order - 1):  # degree >= 1
        g = b.derivative_greville(d)
        t = b.knots[d:-d]
        assert len(g) == b.n_coefficients - d
        tau = np.linspace(0.0, 1.0, 17)
        np.testing.assert_allclose(BSpline(t, 2.0 - 3.0 * g, b.order - 1 - d)(tau), 2.0 - 3.0 * tau, atol=1e-10)


@pytest.mark.slow
@settings(deadline=None)
@given(bc=basis_and_coefficients())
def test_gram1_matches_quadrature(bc) -> None:
    """C^T gram1 C equals the integral of z'(tau)^2 over [0, 1] (scipy quad with the breakpoints)."""
    b, c = bc
    G = b.gram1
    assert G.shape == (b.n_coefficients, b.n_coefficients)
    np.testing.assert_allclose(G, G.T, atol=1e-12 * np.abs(G).max())
    dz = BSpline(b.knots, c, b.order - 1).derivative(1)
    br = np.linspace(0.0, 1.0, b.intervals + 1)
    val = sum(
        integrate.quad(lambda t: dz(t) ** 2, lo, hi, epsabs=0, epsrel=1e-12, limit=200)[0]
        for lo, hi in zip(br[:-1], br[1:], strict=True)
    )
    assert c @ G @ c == pytest.approx(val, rel=1e-9, abs=1e-9 * scale(c, b, 1) ** 2)
    assert c @ G @ c >= -1e-9 * scale(c, b, 1) ** 2  # positive semidefinite along C


@pytest.mark.slow
@given(bs=basis_settings())
def test_gram1_kills_constants_only(bs) -> None:
    """gram1 annihilates constant coefficients (z' = 0) and gives slope^2 for a line."""
    b = SplineBasis(*bs)
    G = b.gram1
    np.testing.assert_allclose(G @ np.ones(b.n_coefficients), 0.0, atol=1e-9 * np.abs(G).max())
    line = 4.0 * b.greville
    assert line @ G @ line == pytest.approx(16.0, rel=1e-10)


@given(bc=basis_and_coefficients())
def test_clamped_ends(bc) -> None:
    """z(0) = C_0 and z(1) = C_{p-1}."""
    b, c = bc
    z = b.evaluate(c, np.array([0.0, 1.0]))
    assert z[0] == pytest.approx(c[0], abs=1e-12 * scale(c, b, 0))
    assert z[1] == pytest.approx(c[-1], abs=1e-12 * scale(c, b, 0))


@given(bc=basis_and_coefficients())
def test_end_derivatives(bc) -> None:
    """z'(0) = (k-1) l (C_1 - C_0) and z'(1) = (k-1) l (C_{p-1} - C_{p-2}) (first knot span 1/l)."""
    b, c = bc
    zp = b.evaluate(c, np.array([0.0, 1.0]), 1)
    step = 1.0 / b.intervals  # knots t_1 = ... = t_{k-1} = 0, t_k = 1/l (= 1 when l = 1); mirrored at 1
    assert zp[0] == pytest.approx((b.order - 1) * (c[1] - c[0]) / step, abs=1e-9 * scale(c, b, 1))
    assert zp[1] == pytest.approx((b.order - 1) * (c[-1] - c[-2]) / step, abs=1e-9 * scale(c, b, 1))


@pytest.mark.slow
@given(bc=basis_and_coefficients())
def test_continuity_at_breakpoints(bc) -> None:
    """Derivatives 0..m-1 are continuous at interior breakpoints (left and right polynomial pieces agree)."""
    b, c = bc
    pp = PPoly.from_spline(BSpline(b.knots, c, b.order - 1))
    breaks = np.unique(b.knots[b.order : -b.order])  # the interior breakpoints, as stored
    assert len(breaks) == b.intervals - 1
    h = 1e-9
    for brk in breaks:
        for d in range(b.smoothness):
            left = _piece_value(pp, brk, d, side="left")
            right = _piece_value(pp, brk, d, side="right")
            assert left == pytest.approx(right, abs=1e-9 * scale(c, b, d)), (brk, d)
            # the library's own evaluation approaches that limit from both sides (|z^(d+1)| bounds the slope)
            lib = b.evaluate(c, np.array([brk - h, brk, brk + h]), d)
            np.testing.assert_allclose(lib, right, atol=2 * h * scale(c, b, d + 1) + 1e-9 * scale(c, b, d))


def _piece_value(pp: PPoly, x: float, d: int, side: str) -> float:
    """d-th derivative of the polynomial piece just left (or right) of breakpoint x, evaluated at x."""
    xs = pp.x
    if side == "left":
        i = int(np.searchsorted(xs, x, side="left")) - 1  # xs[i] < x <= xs[i+1]
    else:
        i = int(np.searchsorted(xs, x, side="right")) - 1  # xs[i] <= x < xs[i+1]
    assert xs[i + 1] > xs[i]
    poly = np.poly1d(pp.c[:, i])  # local coordinate x - xs[i], highest power first
    return float(np.polyder(poly, d)(x - xs[i])) if d else float(poly(x - xs[i]))


def test_higher_derivative_jumps_are_allowed() -> None:
    """The m-th derivative may jump at a breakpoint: the knots do not over-constrain the spline."""
    b = SplineBasis(4, 2, 2)  # C^1 cubic; z'' may jump at 1/2
    c = np.zeros(b.n_coefficients)
    c[2] = 1.0
    pp = PPoly.from_spline(BSpline(b.knots, c, b.order - 1))
    assert abs(_piece_value(pp, b.knots[4], 2, "left") - _piece_value(pp, b.knots[4], 2, "right")) > 1.0


@settings(deadline=None)
@given(bc=basis_and_coefficients(), tau=st.lists(st.floats(-0.2, 1.2, allow_nan=False), min_size=1, max_size=40))
# found by hypothesis: 0.6 * 5 rounds to 3.0 but 0.6 < linspace(0, 1, 6)[3] = 0.6000000000000001, so
# floor(tau * l) and de Boor picked different sides of a breakpoint where z' jumps
@pytest.mark.slow
@example(bc=(SplineBasis(2, 5, 1), np.zeros(6)), tau=[0.6, 0.6000000000000001, 0.6 - 1e-16])
def test_dense_collocation_matches_de_boor(bc, tau) -> None:
    """collocation_dense() (polynomial pieces, the sampling fast path) equals collocation() (scipy's de Boor)
    for every derivative order, at arbitrary tau including breakpoints, ends and clipped values."""
    b, c = bc
    br = np.linspace(0.0, 1.0, b.intervals + 1)
    t = np.concatenate([tau, br, [0.0, 1.0]])
    for d in range(b.order + 1):
        B = b.collocation_dense(t, d)
        ref = b.collocation(t, d).toarray()
        assert B.shape == ref.shape
        np.testing.assert_allclose(B, ref, atol=1e-9 * (2.0 * b.order * b.intervals) ** d, err_msg=f"d={d}")
        np.testing.assert_allclose(B @ c, ref @ c, atol=1e-9 * scale(c, b, d), err_msg=f"d={d}")


@pytest.mark.slow
@settings(deadline=None)
@given(bc=basis_and_coefficients(), tau=st.lists(st.floats(0.0, 1.0, allow_nan=False), min_size=1, max_size=30))
def test_curve_pieces_evaluate_like_scipy(bc, tau) -> None:
    """curve_pieces + evaluate_pieces (the merit's sampling path) give scipy's value and derivative for
    several curves at once, each sample on its own curve, breakpoints and ends included."""
    b, c = bc
    curves = np.stack([c, 2.0 * c[::-1] - 1.0, np.roll(c, 1)])  # three curves (G = 3)
    t = np.concatenate([tau, np.linspace(0.0, 1.0, b.intervals + 1)])
    seg = np.arange(len(t)) % 3
    val, der = b.evaluate_pieces(b.curve_pieces(curves), seg, t)
    for g in range(3):
        ref = BSpline(b.knots, curves[g], b.order - 1)
        sel = seg == g
        np.testing.assert_allclose(val[sel], ref(t[sel]), atol=1e-10 * scale(curves[g], b, 0))
        np.testing.assert_allclose(der[sel], ref.derivative()(t[sel]), atol=1e-9 * scale(curves[g], b, 1))


def test_tau_is_clipped() -> None:
    """collocation clips tau to [0, 1]."""
    b = SplineBasis()
    np.testing.assert_array_equal(b.collocation([-0.5, 1.5]).toarray(), b.collocation([0.0, 1.0]).toarray())


def test_to_scipy_is_the_same_curve() -> None:
    """to_scipy(C) evaluates like evaluate(C)."""
    b = SplineBasis(5, 3, 2)
    c = np.arange(b.n_coefficients, dtype=float) ** 1.5
    tau = np.linspace(0.0, 1.0, 23)
    np.testing.assert_allclose(b.to_scipy(c)(tau), b.evaluate(c, tau), atol=1e-12)


@pytest.mark.parametrize(
    ("args", "message"),
    [
        ((1, 4, 1), "order must be >= 2, got 1"),
        ((0, 4, 1), "order must be >= 2, got 0"),
        ((6, 0, 3), "intervals must be >= 1, got 0"),
        ((6, -1, 3), "intervals must be >= 1, got -1"),
        ((6, 4, 6), "smoothness must be in [1, order) = [1, 6), got 6"),
        ((6, 4, 7), "smoothness must be in [1, order) = [1, 6), got 7"),
        ((3, 4, 0), "smoothness must be in [1, order) = [1, 3), got 0"),
    ],
)
def test_invalid_settings(args: tuple[int, int, int], message: str) -> None:
    """Invalid (k, l, m) raise ValueError naming the setting, the valid range and the value."""
    import re

    with pytest.raises(ValueError, match="^" + re.escape(message) + "$"):
        SplineBasis(*args)
