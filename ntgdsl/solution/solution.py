"""A solved mission: schedule, sampled trajectories, iteration history, JSON form."""

from __future__ import annotations

from collections.abc import Iterable, Sequence
from dataclasses import asdict, dataclass
from typing import Any, ClassVar

import numpy as np

from ntgdsl.mission import Mission, Relation
from ntgdsl.solution.table import DEFAULT_RATE, html_table, sample_table, scalar_sample, to_pandas
from ntgdsl.sqp.result import SqpResult, Status
from ntgdsl.temporal.choices import Choice, Search, resolved_relations
from ntgdsl.transcription.dynamics import MODELS
from ntgdsl.transcription.transcription import Transcription


@dataclass(frozen=True)
class SegmentPlan:
    """One segment of a robot's plan, times [s]."""

    name: str
    kind: str
    activity: str
    target: str
    start: float
    end: float

    @property
    def duration(self) -> float:
        """end - start [s]."""
        return self.end - self.start


@dataclass(frozen=True)
class RobotPlan:
    """A robot's planned timeline."""

    name: str
    segments: tuple[SegmentPlan, ...]

    def to_dict(self) -> dict[str, Any]:
        """The JSON form: the name and every segment's name, kind, activity, target, start and end [s]."""
        return {"name": self.name, "segments": [asdict(s) for s in self.segments]}


def action_schedule(robots: Iterable[RobotPlan]) -> dict[str, tuple[float, float]]:
    """``robot.activity`` -> (start, end) [s] of every action segment of the robots' plans."""
    return {f"{rp.name}.{s.activity}": (s.start, s.end) for rp in robots for s in rp.segments if s.kind == "action"}


@dataclass(repr=False)
class Solution:
    """Result of :func:`ntgdsl.solve.solve` for one mission.

    Attributes
    ----------
    solve_time
        Wall time of temporal check, transcription and SQP [s] (no imports, no file reading); with
        disjunctive relations, of the whole branch and bound.
    choices
        With disjunctive relations: the basic relation chosen for each such statement (the plan is the
        transcription of :attr:`transcription` ``.mission``, the mission with those relations written in).
    search
        With disjunctive relations: the branch and bound's nodes and whether it proved its choice optimal.
    """

    mission: Mission
    transcription: Transcription
    result: SqpResult
    solve_time: float
    choices: tuple[Choice, ...] = ()
    search: Search | None = None

    mode: ClassVar[str] = "centralized"
    """How the plan was made: one NLP over every robot (a :class:`ntgdsl.distributed.result.DistributedSolution`:
    one
    module per robot)."""

    @property
    def relations(self) -> list[Relation]:
        """The mission's ``[[relations]]`` as planned: each disjunctive statement with its chosen relation."""
        return resolved_relations(self.mission, {c.index: c.relation for c in self.choices})

    @property
    def status(self) -> Status:
        """How the SQP ended."""
        return self.result.status

    @property
    def converged(self) -> bool:
        """Whether a feasible local optimum was found."""
        return self.result.status is Status.CONVERGED

    @property
    def cost(self) -> float:
        """Final objective value."""
        return self.result.cost

    @property
    def iterations(self) -> int:
        """SQP iterations."""
        return self.result.iterations

    @property
    def v(self) -> np.ndarray:
        """Final NLP variables."""
        return self.result.v

    @property
    def durations(self) -> np.ndarray:
        """Segment durations [s] by segment gid."""
        return self.transcription.durations(self.v)

    @property
    def horizon(self) -> float:
        """Time the last robot finishes [s]."""
        return float(max(b[-1] for b in self.transcription.timeline.boundaries(self.durations)))

    def robots(self) -> list[RobotPlan]:
        """Every robot's segments with their start and end times [s]."""
        tl = self.transcription.timeline
        out = []
        bounds = tl.boundaries(self.durations)
        for ri, robot in enumerate(self.mission.robots):
            b = bounds[ri]
            segs = tuple(
                SegmentPlan(s.name, s.kind, s.activity, s.target, float(b[s.index]), float(b[s.index + 1]))
                for s in (tl.segments[g] for g in tl.robot_segments[ri])
            )
            out.append(RobotPlan(robot.name, segs))
        return out

    def spline_pieces(self, robot_index: int) -> list[tuple[str, float, float, np.ndarray, np.ndarray]]:
        """Per segment of a robot: (name, start [s], duration [s], x coefficients, y coefficients)."""
        tr = self.transcription
        C = tr.layout.coefficients(self.v)
        T = self.durations
        b = tr.timeline.robot_boundaries(T, robot_index)
        return [
            (tr.timeline.segments[g].name, float(b[i]), float(T[g]), C[g, 0].copy(), C[g, 1].copy())
            for i, g in enumerate(tr.timeline.robot_segments[robot_index])
        ]

    def sample(self, times: np.ndarray | Sequence[float] | float) -> dict[str, dict[str, Any]]:
        """State of every robot at absolute times [s]: x, y [m], vx, vy [m/s], segment (name or 'done'), t [s].

        After its last segment a robot stays at its final position with zero velocity. Arrays for an array of
        times, numbers for one time.

        Examples
        --------
        >>> plan = ntgdsl.solve("missions/lian_murray_2003.toml")
        >>> plan.sample(0.0)["uav1"]["segment"]
        'to_look_a'
        """
        if np.ndim(times) == 0:
            return scalar_sample(self.sample, float(np.asarray(times)))
        tr = self.transcription
        out = {}
        times = np.asarray(times, dtype=float).ravel()
        for ri, robot in enumerate(self.mission.robots):
            model = MODELS[robot.dynamics]
            info = tr.positions(self.v, ri, times)
            C = tr.layout.coefficients(self.v)
            st: dict[str, Any] = {k: np.zeros(len(times)) for k in ("x", "y", "vx", "vy")}
            for g in np.unique(info["seg"]):
                sel = info["seg"] == g
                s = model.state(robot, tr.basis, C[g, 0], C[g, 1], float(self.durations[g]), info["tau"][sel])
                for k in st:
                    st[k][sel] = s[k]
            for k in ("vx", "vy"):
                st[k][info["parked"]] = 0.0
            names = np.array([tr.timeline.segments[g].name for g in info["seg"]], dtype=object)
            names[info["parked"]] = "done"
            st["segment"] = names
            st["t"] = times
            out[robot.name] = st
        return out

    def to_numpy(self, times: np.ndarray | Sequence[float] | None = None, rate: float = DEFAULT_RATE) -> np.ndarray:
        """Every robot's state at ``times`` [s] (default: 0 to the horizon at ``rate`` [1/s]) as a record array:
        t [s], robot, x, y [m], vx, vy [m/s], segment, activity (:func:`ntgdsl.solution.table.sample_table`)."""
        return sample_table(self, self.robots(), times, rate)

    def to_pandas(self, times: np.ndarray | Sequence[float] | None = None, rate: float = DEFAULT_RATE) -> Any:
        """:meth:`to_numpy` as a pandas DataFrame (needs the ``pandas`` extra)."""
        return to_pandas(self.to_numpy(times, rate))

    def __repr__(self) -> str:
        r = self.result
        return (
            f"{type(self).__name__}({self.mission.name!r}, {r.status.value}, cost {r.cost:.6g}, {r.iterations} "
            f"iterations, {len(self.mission.robots)} robots, horizon {self.horizon:.3g} s)"
        )

    def _repr_html_(self) -> str:
        """A notebook's view: the outcome, then each robot's segments with their times [s]."""
        r = self.result
        rows = [
            (rp.name, s.name, s.activity, f"{s.start:.2f}", f"{s.end:.2f}") for rp in self.robots() for s in rp.segments
        ]
        caption = (
            f"{self.mission.name}: {r.status.value}, cost {r.cost:.6g}, {r.iterations} iterations, "
            f"max violation {r.violation:.2g}, {self.solve_time:.3f} s"
        )
        return html_table(caption, ("robot", "segment", "activity", "start [s]", "end [s]"), rows)

    def to_dict(self) -> dict[str, Any]:
        """The JSON object of ``ntg solve --json`` and of the MCAP ``/plan`` message."""
        r = self.result
        d: dict[str, Any] = {
            "mission": self.mission.name,
            "source": self.mission.source,
            "mode": self.mode,
            "status": r.status.value,
            "message": r.message,
            "cost": float(r.cost),
            "iterations": r.iterations,
            "solve_time": float(self.solve_time),
            "backend": r.backend,
            "max_violation": float(r.violation),
            "horizon": self.horizon,
            "robots": [rp.to_dict() for rp in self.robots()],
        }
        if r.status is not Status.CONVERGED:
            d["violations"] = list(r.violations)
        if self.choices:
            d["choices"] = [c.to_dict() for c in self.choices]
        if self.search is not None:
            d["branches"] = self.search.to_dict(self.mission)
        return d
