"""Colours of a plan's pictures, shared by :mod:`ntgdsl.plot.picture` and the MCAP scene (:mod:`ntgdsl.io.mcap_`).

Targets are green and keep-out zones red everywhere, so no robot colour is a red or a green:
:data:`ROBOT_COLORS` holds eight well-separated colours for teams of up to eight robots, and
:func:`robot_colors` spreads a larger team over the hues that are neither red nor green (two
lightness levels, consecutive robots far apart on the hue circle, so neighbours in a swap or a
row of bases differ).
"""

from __future__ import annotations

import colorsys
import math
from collections.abc import Sequence

TARGET_COLOR = "#2ca02c"
"""Fill and outline of targets (green)."""
TARGET_TEXT_COLOR = "#1a6b1a"
"""Target names."""
ZONE_COLOR = "#d62728"
"""Outline and hatch of keep-out zones (red)."""
ZONE_TEXT_COLOR = "#a01010"
"""Zone names."""
VIOLATION_COLOR = "#ffd400"
"""Face of the marks of an infeasible plan's worst violations (yellow, edged black)."""
FORMATION_COLOR = "#2f3b4c"
"""Links between the members of a formation (dark slate)."""

ROBOT_COLORS: tuple[str, ...] = (
    "#1f77b4",
    "#ff7f0e",
    "#9467bd",
    "#8c564b",
    "#e377c2",
    "#17becf",
    "#393b79",
    "#7f7f7f",
)
"""Colour of robot i for teams of up to eight (cycled beyond, by the MCAP scene): blue, orange,
purple, brown, pink, cyan, indigo, grey; no red (zones), no green (targets), no yellow (violations)."""

_HUE_BANDS: tuple[tuple[float, float], ...] = ((25.0, 45.0), (165.0, 335.0))
"""Hues [deg] a large team is spread over: orange, then cyan through blue and purple to magenta
(red is 335-25, yellow and green 45-165)."""


def robot_colors(names: Sequence[str]) -> dict[str, str]:
    """Colour of each robot, as ``#rrggbb``.

    Up to ``len(ROBOT_COLORS)`` robots get :data:`ROBOT_COLORS` in order; a larger team gets one
    colour per robot from :data:`_HUE_BANDS`, visited with a stride near n / golden ratio so
    robots i and i + 1 sit far apart in hue, alternately darker and lighter.
    """
    n = len(names)
    if n <= len(ROBOT_COLORS):
        return {r: ROBOT_COLORS[i] for i, r in enumerate(names)}
    total = sum(b - a for a, b in _HUE_BANDS)
    stride = max(1, round(n / 1.618))
    while math.gcd(stride, n) != 1:
        stride += 1
    out = {}
    for i, r in enumerate(names):
        pos = (i * stride % n + 0.5) / n * total
        for a, b in _HUE_BANDS:
            if pos <= b - a:
                hue = a + pos
                break
            pos -= b - a
        value = 0.62 if i % 2 else 0.88
        red, green, blue = colorsys.hsv_to_rgb(hue / 360.0, 0.85, value)
        out[r] = f"#{round(red * 255):02x}{round(green * 255):02x}{round(blue * 255):02x}"
    return out


LABEL_LUMINANCE = 0.6
"""Least viewer luminance (:func:`viewer_luminance`) of a label's text: above the viewers' 0.5, with a margin."""


def _rgb(color: str) -> tuple[float, float, float]:
    h = color.lstrip("#")
    return int(h[0:2], 16) / 255, int(h[2:4], 16) / 255, int(h[4:6], 16) / 255


def viewer_luminance(color: str) -> float:
    """The luminance by which Foxglove and Lichtblick choose a text's box: ``hypot(0.5468 r, 0.7662 g, 0.3376 b)``
    of its sRGB components in [0, 1]; a text below 0.5 is drawn on a white box, any other on a black one."""
    r, g, b = _rgb(color)
    return math.hypot(0.5468 * r, 0.7662 * g, 0.3376 * b)


def label_color(color: str) -> str:
    """``color`` mixed with as little white as brings its viewer luminance to :data:`LABEL_LUMINANCE`, as
    ``#rrggbb``: every label of the map then sits on a black box in its robot's hue (a dark robot colour got a white
    box, the others a black one)."""
    rgb = _rgb(color)
    lo, hi = 0.0, 1.0
    if viewer_luminance(color) >= LABEL_LUMINANCE:
        return color
    for _ in range(30):  # bisection on the share of white; luminance rises with it
        mid = (lo + hi) / 2
        mixed = "#" + "".join(f"{round((c + mid * (1 - c)) * 255):02x}" for c in rgb)
        lo, hi = (lo, mid) if viewer_luminance(mixed) >= LABEL_LUMINANCE else (mid, hi)
    return "#" + "".join(f"{round((c + hi * (1 - c)) * 255):02x}" for c in rgb)
