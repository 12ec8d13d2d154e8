"""The outcome of the checks: one :class:`Check` per kind, a :class:`Report` per solution, and the
:class:`Worst` case that a check collects while it runs."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from html import escape

import numpy as np


@dataclass(frozen=True)
class Check:
    """The outcome of one kind of check over the whole solution.

    Attributes
    ----------
    name
        What was checked, e.g. ``"separation"``.
    ok
        Whether it holds within its tolerance.
    worst
        Largest signed excess over the bound, in ``unit``; positive means violated.
        ``-inf`` when there was nothing to compare.
    detail
        The worst case in mission terms: robot(s), segment or activity, time.
    unit
        Unit of ``worst``: ``"m"``, ``"m/s"``, ``"m/s^2"``, ``"rad"``, ``"rad/s"`` or ``"s"``; ``""`` for a
        user constraint (``user:<name>``), whose unit is its expression's.
    robots
        The robot(s) of the worst case.
    where
        Segment, activity or relation of the worst case.
    time
        Absolute time of the worst case [s], when it has one.
    skipped
        True when the check could not be carried out (e.g. dynamics without a checker).
    """

    name: str
    ok: bool
    worst: float
    detail: str
    unit: str = "m"
    robots: tuple[str, ...] = ()
    where: str = ""
    time: float | None = None
    skipped: bool = False


@dataclass
class Report:
    """All checks of one solution.

    Attributes
    ----------
    mission
        Name of the mission.
    checks
        One :class:`Check` per kind of check (and per robot for skipped input checks).
    """

    mission: str
    checks: list[Check] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """Whether every check passed."""
        return all(c.ok for c in self.checks)

    @property
    def max_violation(self) -> float:
        """Largest excess of a failed check (in that check's unit); 0 when all pass."""
        return max([c.worst for c in self.checks if not c.ok] + [0.0])

    @property
    def failed(self) -> list[Check]:
        """The checks that did not pass."""
        return [c for c in self.checks if not c.ok]

    def check(self, name: str) -> Check:
        """The check called ``name`` (the first one, if several robots skipped it).

        Raises
        ------
        KeyError
            No check of that name was run (e.g. ``keep_out`` without zones).
        """
        for c in self.checks:
            if c.name == name:
                return c
        raise KeyError(f"no check '{name}' (ran: {', '.join(c.name for c in self.checks)})")

    def __getitem__(self, name: str) -> Check:
        return self.check(name)

    def __contains__(self, name: object) -> bool:
        return any(c.name == name for c in self.checks)

    def __repr__(self) -> str:
        verdict = "OK" if self.ok else f"FAILED, max violation {self.max_violation:.3g}"
        passed = len(self.checks) - len(self.failed)
        return f"Report({self.mission!r}, {verdict}, {passed}/{len(self.checks)} checks passed)"

    def _repr_html_(self) -> str:
        """A notebook's view: one row per check, its verdict, worst value and where."""
        rows = "".join(
            f"<tr><td>{escape(c.name)}</td><td>{'skip' if c.skipped else ('ok' if c.ok else 'FAIL')}</td>"
            f"<td>{'' if c.skipped or not math.isfinite(c.worst) else f'{c.worst:+.3g} {c.unit}'}</td>"
            f"<td>{escape(c.detail)}</td></tr>"
            for c in self.checks
        )
        head = "<tr><th>check</th><th>verdict</th><th>worst</th><th>detail</th></tr>"
        return f"<table><caption>{escape(repr(self))}</caption>{head}{rows}</table>"

    def __str__(self) -> str:
        head = (
            f"verify {self.mission}: {'OK' if self.ok else 'FAILED'} "
            f"({len(self.checks) - len(self.failed)}/{len(self.checks)} checks passed"
            + ("" if self.ok else f", max violation {self.max_violation:.3g}")
            + ")"
        )
        lines = [head]
        for c in self.checks:
            mark = "skip" if c.skipped else ("ok" if c.ok else "FAIL")
            unit = f" {c.unit}" if c.unit else ""
            worst = "" if c.skipped or not math.isfinite(c.worst) else f" worst {c.worst:+.3g}{unit}:"
            lines.append(f"  [{mark:>4}] {c.name}:{worst} {c.detail}")
        return "\n".join(lines)


class Worst:
    """Keeps the largest excess seen, its description, and whether any excess passed its tolerance."""

    def __init__(self, name: str, unit: str, tol: float) -> None:
        self.name, self.unit, self.tol = name, unit, tol
        self.worst = -math.inf
        self.bad = False
        self.detail = "nothing to check"
        self.robots: tuple[str, ...] = ()
        self.where = ""
        self.time: float | None = None

    def offer(
        self,
        excess: float,
        detail: str,
        robots: tuple[str, ...] = (),
        where: str = "",
        time: float | None = None,
        tol: float | None = None,
    ) -> None:
        """Record one case: its excess (NaN counts as infinite), where it is, and ``tol`` instead of the check's own."""
        if math.isnan(excess):
            excess = math.inf
        self.bad |= excess > (self.tol if tol is None else tol)
        if excess > self.worst:
            self.worst, self.detail, self.robots, self.where, self.time = excess, detail, robots, where, time

    def check(self) -> Check:
        """The :class:`Check` of everything offered so far."""
        return Check(
            self.name, not self.bad, float(self.worst), self.detail, self.unit, self.robots, self.where, self.time
        )


def xy(p: Sequence[float] | np.ndarray) -> str:
    """A point or vector as ``(x, y)`` with 6 significant digits."""
    return f"({float(p[0]):.6g}, {float(p[1]):.6g})"
