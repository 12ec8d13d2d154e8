"""Tolerances of the independent checker, and the few model defaults it restates."""

POSITION_TOL = 1e-5
"""Absolute tolerance on positions and distances [m]."""
SPEED_RTOL = 1e-6
"""Relative tolerance on input (speed) bounds [-]."""
TIME_TOL = 1e-6
"""Absolute tolerance on times and durations [s]."""
ACCEL_RTOL = 1e-6
"""Relative tolerance on the acceleration bound [-] (times max(max_accel, 1 m/s^2))."""
TURN_RATE_RTOL = 1e-6
"""Relative tolerance on the turn-rate bound [-] (times max_turn_rate). Strict on purpose: the
library imposes the turn rate at samples only, and this check is meant to show what happens between them."""
VELOCITY_TOL = 1e-3
"""Absolute tolerance on velocity equalities [m/s]: continuity across segments, start velocity, end at rest.

The SQP accepts a violation of 1e-4 in its own row units; velocity continuity is the bilinear row
``z'_g(1) T_h - z'_h(0) T_g = 0`` [m s], so a row error e is a velocity jump e / (T_g T_h), 1e-4 m/s
for one-second segments. 1e-3 m/s leaves room for that and still catches any physical jump."""
HEADING_TOL = 1e-3
"""Absolute tolerance on heading equalities [rad]: heading continuity and start heading."""
MOVING_SPEED = 1e-3
"""Speed [m/s] above which a heading is defined, for heading continuity."""
MOVING_FRACTION = 1e-3
"""Fraction of max_speed above which the turn rate is checked [-] (below it the heading is ill-defined)."""
MIN_SPEED_FRACTION = 0.2
"""A unicycle's ``min_speed`` when the mission does not set it, as a fraction of its max_speed [-]
(the schema's documented default)."""
DENSE_PER_INTERVAL = 64
"""Points per knot interval of every segment added to the time grid for the dynamics checks."""
USER_TOL = 1e-6
"""Absolute tolerance on a user constraint (:meth:`ntgdsl.model.model.Model.add_constraint`), in the unit of its
expression (metres for positions, seconds for times). The SQP holds user rows as hard linear rows, and a
converged plan off them by more than 1e-7 m (1e-3 of the default feasibility tolerance) is projected back."""
