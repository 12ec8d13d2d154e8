"""Exception tree of ntg.

Every error a user can cause derives from :class:`NtgError`; the CLI maps
:class:`MissionError` and :class:`TemporalInconsistency` to exit code 2 and
prints them without a traceback.
"""

from __future__ import annotations

from dataclasses import dataclass


class NtgError(Exception):
    """Base class of every error raised by ntg on purpose."""


@dataclass(frozen=True)
class Problem:
    """One problem found in a mission.

    Parameters
    ----------
    path
        TOML key path of the offending value, e.g. ``robots[1].activities[0].target``;
        empty for a problem of the whole file.
    message
        What is wrong, with the bad value and the valid choices.
    """

    path: str
    message: str

    def render(self, source: str) -> str:
        """Return ``source: path: message`` (the path part omitted when empty)."""
        return f"{source}: {self.path}: {self.message}" if self.path else f"{source}: {self.message}"


class MissionError(NtgError, ValueError):
    """A mission file or model is invalid; carries every problem found.

    Parameters
    ----------
    source
        File name (or ``<string>``) the mission came from.
    problems
        All problems found, in file order.
    """

    def __init__(self, source: str, problems: list[Problem]) -> None:
        self.source = source
        self.problems = list(problems)
        super().__init__("\n".join(p.render(source) for p in self.problems))


class TemporalInconsistency(NtgError, ValueError):
    """The timing statements of a mission contradict each other.

    Parameters
    ----------
    source
        File name the mission came from.
    cycle
        The mission statements on a negative cycle of the temporal network,
        in cycle order; together they cannot hold.
    paths
        The TOML key path of each statement (``relations[0]``, ``robots[1].activities[0].latest_end``; empty where
        none), named after it in the message; None: no paths.
    """

    def __init__(self, source: str, cycle: list[str], paths: list[str] | None = None) -> None:
        self.source = source
        self.cycle = list(cycle)
        self.paths = list(paths) if paths is not None else [""] * len(self.cycle)
        named = [f"{c} ({p})" if p else c for c, p in zip(self.cycle, self.paths, strict=True)]
        super().__init__(f"{source}: inconsistent timing, these statements cannot all hold: " + "; ".join(named))


class EventsError(MissionError):
    """An events file of ``ntg simulate`` is invalid; carries every problem found (file, key path, value, choices)."""


class LogFileError(NtgError, ValueError):
    """A file is not a readable ntg MCAP log (missing, not MCAP, truncated, or without ``/plan``)."""


class MarkedTimeError(NtgError, ValueError):
    """A time to mark on a picture (``ntg plot --at``) is not finite, negative or past the plan's horizon."""


class ExportError(NtgError, ValueError):
    """Trajectories cannot be exported as asked (unknown format, parquet without pyarrow, a log without states)."""


class ReplanError(NtgError, ValueError):
    """A re-solve (:func:`ntgdsl.replanning.replan.replan`) was asked for what it cannot do: a new mission that differs
    from the old one in more than zones, targets, activity windows and durations and removed robots (the
    message names what changed), a time that is not a finite number >= 0, a state of an unknown robot, a plan
    with terms added in Python."""


class BackendError(NtgError):
    """A QP backend is unknown, not installed, or failed in a way it could not report as a status."""


class UnknownBackend(BackendError, ValueError):
    """The backend name is not one of the installed backends."""


class BatchError(NtgError):
    """Workers for a batch cannot be had: a Dask scheduler that cannot be reached or has no workers,
    Dask not installed, or worker processes that do not start."""


class ModelError(NtgError, ValueError):
    """A name or a term given to the Python modeling API (:class:`ntgdsl.model.model.Model`) cannot be used:
    an unknown robot or segment (the valid ones are listed), or a CVXPY term that is not affine or
    convex quadratic in the model's expressions (the message says why)."""


class NoChoiceSolved(NtgError):
    """The branch and bound over a mission's disjunctive relations stopped (``[solver] max_branches`` or
    ``time_limit``) before it solved any choice of one relation per disjunctive statement."""


class LiveViewError(NtgError):
    """The live view (:class:`ntgdsl.io.live.LiveServer`) cannot start: ``foxglove-sdk`` is not installed (the
    ``live`` extra of ntg), or the server cannot listen where asked (:class:`PortInUse`, a bad host)."""


class PortInUse(LiveViewError):
    """Another program listens on the live view's port; the message names it and suggests another."""

    def __init__(self, host: str, port: int) -> None:
        self.host, self.port = host, port
        super().__init__(
            f"port {port} on {host} is in use by another program (an `ntg --live` still running?); "
            f"choose another, e.g. --live {port + 1 if port < 65535 else 8766}"
        )


class Interrupted(KeyboardInterrupt):
    """Ctrl-C (or SIGTERM, which the CLI raises as Ctrl-C) stopped a solve; :attr:`partial` is what it had done, for
    each caller on the way up to keep before it stops in turn: the SQP's result at its last accepted iterate (status
    ``interrupted``), then the plan of it, then a file's result with its log. A caller that does not look for it sees
    an ordinary Ctrl-C."""

    def __init__(self, partial: object) -> None:
        super().__init__("interrupted")
        self.partial = partial
