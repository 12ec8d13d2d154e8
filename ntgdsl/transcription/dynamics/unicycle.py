"""Kinematic unicycle: x' = v cos(theta), y' = v sin(theta), theta' = omega."""

from __future__ import annotations

import math
from typing import ClassVar

import numpy as np

from ntgdsl.mission import UnicycleRobot
from ntgdsl.transcription.bspline import SplineBasis
from ntgdsl.transcription.dynamics.base import Bound, LinearRows, NonlinearBound, SegmentColumns, SpeedBoundedModel


class Unicycle(SpeedBoundedModel[UnicycleRobot]):
    r"""Kinematic unicycle with speed and turn-rate bounds.

    Flat output: position. Heading :math:`\theta = \operatorname{atan2}(\dot y, \dot x)`, speed
    :math:`v = |\dot z|`, turn rate :math:`\omega = (\dot x \ddot y - \dot y \ddot x) / v^2`.
    |v| <= ``max_speed`` is linear on the control points of z'; |omega| <= ``max_turn_rate`` is
    imposed as :math:`|x' y'' - y' x''| \le \omega_{max} T |z'|^2` at samples (nonlinear,
    :class:`ntgdsl.transcription.terms.turn_rate.TurnRateTerm`). The heading starts at ``start_heading``
    (z'(0) along it) and is continuous across segments (z' directions agree). The speed stays above
    ``min_speed`` (default 0.2 ``max_speed``) at the same samples, so the heading is always defined
    and the robot cannot stop and pivot: during an action it circles inside the target.
    """

    name: ClassVar[str] = "unicycle"
    continuous_derivatives: ClassVar[int] = 1

    @classmethod
    def departure(cls, robot: UnicycleRobot, towards: np.ndarray) -> list[np.ndarray]:
        """For a goal behind the start heading: an arc of one turning radius v_max / omega_max [m]
        from ``start_heading``, turning towards ``towards`` until aimed at it (at most half a circle),
        in steps of 15 degrees; nothing for a goal ahead.

        A straight line to the first target, projected onto the start-heading rows, starts at zero
        speed, where the min-speed rows linearise to 0 >= (v_min T)^2; and a sharp reversal asks the
        first knot interval for a turn no quintic can fly within the turn-rate bound.
        """
        assert robot.max_turn_rate is not None  # a required key of the model: validated before transcription
        th = robot.start_heading or 0.0
        R = robot.speed_bound() / float(robot.max_turn_rate)
        p0 = np.asarray(robot.start, dtype=float)
        h = np.array([math.cos(th), math.sin(th)])
        to = np.asarray(towards, dtype=float) - p0
        if h @ to > 0:  # the goal is ahead: the straight line projects onto the heading at a positive speed
            return []
        side = 1.0 if h[0] * to[1] - h[1] * to[0] >= 0 else -1.0  # turn left if the goal is on the left
        centre = p0 + side * R * np.array([-h[1], h[0]])
        step = math.pi / 12
        pts: list[np.ndarray] = []
        for i in range(1, 13):
            phi = th + side * i * step
            p = centre - side * R * np.array([-math.sin(phi), math.cos(phi)])
            goal = math.atan2(*(np.asarray(towards) - p)[::-1])
            miss = (goal - phi + math.pi) % (2 * math.pi) - math.pi  # signed, in (-pi, pi]
            if side * miss <= 0:  # aimed at the goal (or past it): leave the arc here
                break
            pts.append(p)
        return pts

    @classmethod
    def min_speed(cls, robot: UnicycleRobot) -> float:
        """Least speed [m/s]: ``min_speed``, default 0.2 ``max_speed``."""
        return float(robot.min_speed if robot.min_speed is not None else 0.2 * robot.speed_bound())

    @classmethod
    def robot_constraints(
        cls, robot: UnicycleRobot, basis: SplineBasis, cols: list[SegmentColumns], rows: LinearRows
    ) -> None:
        D = basis.derivative_control_map(1).toarray()
        th = robot.start_heading or 0.0
        c, s = math.cos(th), math.sin(th)
        first = cols[0]
        nz = np.flatnonzero(D[0])
        cc = np.concatenate([first.x[nz], first.y[nz]])
        # z'(0) along the heading: -sin x' + cos y' = 0, cos x' + sin y' >= 0
        rows.add(
            np.zeros(2 * len(nz), int),
            cc,
            np.concatenate([-s * D[0, nz], c * D[0, nz]]),
            np.zeros(1),
            np.zeros(1),
            "start_heading",
            np.zeros(1),
        )
        rows.add(
            np.zeros(2 * len(nz), int),
            cc,
            np.concatenate([c * D[0, nz], s * D[0, nz]]),
            np.zeros(1),
            np.full(1, np.inf),
            "start_heading",
            np.zeros(1),
        )

    @classmethod
    def nonlinear_bounds(cls, robot: UnicycleRobot, n_segments: int) -> tuple[NonlinearBound, ...]:
        assert robot.max_turn_rate is not None
        out = (
            NonlinearBound(Bound.TURN_RATE, float(robot.max_turn_rate)),
            NonlinearBound(Bound.MIN_SPEED, cls.min_speed(robot)),
        )
        return out + ((NonlinearBound(Bound.HEADING_CONTINUITY),) if n_segments > 1 else ())

    @classmethod
    def state(
        cls, robot: UnicycleRobot, basis: SplineBasis, cx: np.ndarray, cy: np.ndarray, T: float, tau: np.ndarray
    ) -> dict[str, np.ndarray]:
        B0, B1, B2 = (basis.collocation(tau, d) for d in range(3))
        x1, y1, x2, y2 = B1 @ cx, B1 @ cy, B2 @ cx, B2 @ cy
        sp2 = x1**2 + y1**2
        omega = np.where(sp2 > 1e-12, (x1 * y2 - y1 * x2) / np.maximum(sp2, 1e-12) / T, 0.0)
        return {
            "x": B0 @ cx,
            "y": B0 @ cy,
            "vx": x1 / T,
            "vy": y1 / T,
            "heading": np.arctan2(y1, x1),
            "turn_rate": omega,
        }
