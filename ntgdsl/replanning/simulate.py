"""Closed-loop simulation (``ntg simulate``): robots execute the current plan while the world changes,
and the planner re-solves from their actual states.

At every tick (``rate`` [Hz]) each robot moves to where the plan in effect has it at the next tick,
plus position noise of standard deviation ``noise`` [m] (a tracking error, drawn afresh per tick), unless

* it is held up (a ``delay`` event): it stands still for that long, and the planner knows it;
* the move is unsafe or not one it can make: into a keep-out zone (one that appeared after the plan
  was made, with no feasible re-solve since), closer to another robot than the mission's separation
  (both checked on the straight moves between ticks), or farther than its speed bound allows in a
  tick. Then it stops where it is, says so, and its plan waits with it (the rest of it later by the
  time it stands still: :func:`~ntgdsl.replanning.replanned.postponed`), until a plan lets it go on.

The planner re-solves (:func:`ntgdsl.replanning.replan.replan`, warm) every ``period`` [s] and at every event,
from the robots' actual states, in real time: a re-solve may take at most a period (the mission's
``time_limit`` if smaller). A re-solve at an event that does not converge is tried once more cold
(from the remaining mission's initial guess); if no plan converges, the last one stays in effect as
far as it stays safe (the stops above), and the next period tries again.

:func:`simulate` returns a :class:`Simulation`: the executed motion per tick, every re-solve, the plans
in effect, the log, the world after each change, and the verdict (completed, or failed with the reasons:
a robot that did not finish, a zone entered, the separation broken, a relation the final plan breaks).
A run ends when every robot has finished, or when a robot has stood still for 5 periods (at least 5 s)
with no event left to come.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Callable, Sequence

import numpy as np

from ntgdsl.errors import NtgError
from ntgdsl.mission import AnyZone, Mission, PolygonZone
from ntgdsl.mission.events import Event, EventKind, apply_event
from ntgdsl.mission.loading import as_mission
from ntgdsl.replanning.replan import replan
from ntgdsl.replanning.replanned import AnySolution, postponed
from ntgdsl.replanning.simulation import Cadence, PlanFailure, ReplanRecord, Simulation, SimulationStatus, Trigger
from ntgdsl.replanning.start_state import RobotState
from ntgdsl.solution.solution import action_schedule
from ntgdsl.solve import solve
from ntgdsl.verify.allen import allen_excess

log = logging.getLogger(__name__)


INFO, WARNING = 2, 3
"""``/log`` levels (foxglove.Log)."""


def _chord_distance(a0: np.ndarray, a1: np.ndarray, b0: np.ndarray, b1: np.ndarray) -> float:
    """Least distance [m] between two points moving straight from a0 to a1 and b0 to b1 over one tick."""
    d0, dd = a0 - b0, (a1 - a0) - (b1 - b0)
    s = float(np.clip(-(d0 @ dd) / (dd @ dd), 0.0, 1.0)) if dd @ dd > 0 else 0.0
    return float(np.hypot(*(d0 + s * dd)))


def _inside(z: AnyZone, clearance: float, r_s: float) -> str:
    """How far inside zone z a point at ``clearance`` [m] of it is, for a robot of safety radius r_s [m]."""
    if isinstance(z, PolygonZone):
        return f"{clearance:.3g} m from the polygon, within the robot's safety radius {r_s:g} m"
    return f"{clearance + z.radius:.3g} m from its centre, radius {z.radius:g} m + safety radius {r_s:g} m"


class _Loop:
    """The state of one simulation while it runs (see :func:`simulate`)."""

    def __init__(self, sim: Simulation, backend: str | None, on_replan: Callable[[ReplanRecord], None] | None) -> None:
        self.sim, self.backend, self.on_replan = sim, backend, on_replan
        m = sim.mission
        self.world = m
        self.rng = np.random.default_rng(sim.seed)
        self.dt = 1.0 / sim.rate
        self.tol = 0.01 * m.length_scale / 100.0  # 1 cm for 100 m legs: straight chords vs. curved plans
        self.anchor = {r.name: np.asarray(r.start, dtype=float) for r in m.robots}
        self.pos = {r.name: self.anchor[r.name].copy() for r in m.robots}
        self.vel = {r.name: np.zeros(2) for r in m.robots}
        self.held_until = {r.name: -math.inf for r in m.robots}
        self.stopped: dict[str, str] = {}
        """Robots standing still because their plan's next move was unsafe (or not one they can make): why."""
        self.stopped_since: dict[str, float] = {}
        self.segment = {r.name: "" for r in m.robots}
        self.kinds = {
            r.name: {**{a.name: "action" for a in r.activities}, **{f"to_{a.name}": "transit" for a in r.activities}}
            for r in m.robots
        }
        self.rows: dict[str, list[tuple]] = {r.name: [] for r in m.robots}
        self.plan: AnySolution | None = None

    # ------------------------------------------------------------------ planning
    def say(self, t: float, level: int, text: str, who: str = "") -> None:
        self.sim.log.append((t, level, text, who))
        (log.warning if level >= WARNING else log.info)("t = %.2f s: %s", t, text)

    def record(self, rec: ReplanRecord, plan: AnySolution | None) -> None:
        self.sim.replans.append(rec)
        if plan is not None:
            self.plan = plan
            self.sim.plans.append((rec.t, plan))
        if self.on_replan is not None:
            self.on_replan(rec)

    def first_plan(self) -> bool:
        plan = solve(self.world, self.backend)
        self.record(
            ReplanRecord(
                0.0,
                Cadence.INITIAL,
                plan.status,
                plan.iterations,
                plan.solve_time,
                plan.cost,
                False,
                plan.converged,
                plan.result.message,
            ),
            plan,
        )
        if not plan.converged:
            self.say(0.0, WARNING, f"no feasible plan at t = 0 ({plan.status.value}): the robots stay at their starts")
        return plan.converged

    def resolve(self, t: float, trigger: Trigger) -> None:
        assert self.plan is not None
        states = self.measured(t)
        spent, last = 0.0, None
        # real time: a re-solve may take at most a period; the cold retry only when the world changed
        sv = self.world.solver
        limit = self.sim.period if sv.time_limit is None else min(sv.time_limit, self.sim.period)
        world = self.world.model_copy(update={"solver": sv.model_copy(update={"time_limit": limit})})
        for warm in (True, False) if trigger is not Cadence.PERIOD else (True,):
            try:
                new = replan(self.plan, t, world, states, backend=self.backend, warm=warm)
            except NtgError as e:  # the timing left cannot hold (TemporalInconsistency): no plan either way
                last = ReplanRecord(t, trigger, PlanFailure.INCONSISTENT, 0, spent, None, warm, False, str(e))
                break
            except (ArithmeticError, ValueError, np.linalg.LinAlgError) as e:  # numerics: keep the last plan
                log.debug("re-solve at t = %.2f s failed", t, exc_info=True)
                why = f"{type(e).__name__}: {e}"
                last = ReplanRecord(t, trigger, PlanFailure.ERROR, 0, spent, None, warm, False, why)
                break
            spent += new.solve_time
            last = ReplanRecord(
                t, trigger, new.status, new.iterations, spent, new.cost, warm, new.converged, new.result.message
            )
            if new.converged:
                for note in new.notes:
                    self.say(t, INFO, note)
                self.record(last, new)
                s = new.sample(np.array([t]))
                for r in self.world.robots:
                    self.anchor[r.name] = np.array([s[r.name]["x"][0], s[r.name]["y"][0]])
                return
        assert last is not None
        self.record(last, None)
        self.say(
            t,
            WARNING,
            f"re-solve at t = {t:.2f} s ({trigger}) found no feasible plan ({last.status.value}: "
            f"{last.message.splitlines()[0] if last.message else ''}); keeping the last plan as far "
            "as it stays safe, retrying at the next period",
        )

    def measured(self, t: float) -> dict[str, RobotState]:
        """Every robot's state at tick t as a re-solve starts from it: position, velocity, heading, hold-up."""
        states = {}
        for r in self.world.robots:
            v = self.vel[r.name]
            # at rest (held up, stopped) a robot keeps the heading it had (a unicycle's start heading)
            heading = (
                math.atan2(v[1], v[0])
                if np.hypot(*v) > 1e-9
                else (float(self.rows[r.name][-1][6]) if self.rows[r.name] else None)
            )
            hold = max(self.held_until[r.name] - t, 0.0)
            x, y = self.pos[r.name]
            states[r.name] = RobotState((float(x), float(y)), (float(v[0]), float(v[1])), heading, hold)
        return states

    # ------------------------------------------------------------------ moving
    def advance(self, t: float) -> None:
        """Move every robot from tick t to t + dt."""
        assert self.plan is not None
        t1 = t + self.dt
        s = self.plan.sample(np.array([t1]))
        cand, vel = {}, {}
        for r in self.world.robots:
            a = self.anchor[r.name]
            if t1 < self.held_until[r.name] - 1e-9 or r.name not in s:
                cand[r.name], vel[r.name] = a, np.zeros(2)
                continue
            q = np.array([s[r.name]["x"][0], s[r.name]["y"][0]])
            why = None
            if np.hypot(*(q - a)) > r.speed_bound() * self.dt * (1 + 1e-6) + self.tol:
                why = "it is behind its plan (no feasible re-solve yet)"
            for z in self.world.zones:
                R = r.safety_radius  # the least clearance [m] of the zone's own boundary
                if z.segment_clearance(a, q) < R - self.tol and z.clearance(a[None, :])[0] >= R - self.tol:
                    why = f"its plan would enter zone '{z.name}'"
            if why is None:
                cand[r.name], vel[r.name] = q, np.array([s[r.name]["vx"][0], s[r.name]["vy"][0]])
            else:
                cand[r.name], vel[r.name] = a, np.zeros(2)
                self.stop(t, r.name, why)
        moving = [n for n in cand if n in self.stopped and np.any(cand[n] != self.anchor[n])]
        sep = self.world.mission.separation
        names = [r.name for r in self.world.robots]
        for _ in range(len(names)):
            clash = False
            for i, one in enumerate(names):
                for two in names[i + 1 :]:
                    before = np.hypot(*(self.anchor[one] - self.anchor[two]))
                    d = _chord_distance(self.anchor[one], cand[one], self.anchor[two], cand[two])
                    if sep > 0 and d < sep - self.tol and d < before - 1e-12:
                        for who, other in ((one, two), (two, one)):
                            if np.any(cand[who] != self.anchor[who]):
                                cand[who], vel[who] = self.anchor[who], np.zeros(2)
                                self.stop(t, who, f"it would come closer than {sep:g} m to {other}")
                        clash = True
            if not clash:
                break
        for n in moving:
            if np.any(cand[n] != self.anchor[n]):
                self.say(t, INFO, f"{n} moves on at t = {t:.2f} s", n)
                del self.stopped[n]
        for n in names:
            self.anchor[n] = cand[n]
            self.vel[n] = vel[n]
            noise = self.rng.normal(0.0, self.sim.noise, 2) if self.sim.noise > 0 else np.zeros(2)
            self.pos[n] = cand[n] + noise

    def stop(self, t: float, who: str, why: str) -> None:
        """``who`` stands still over the next tick: its plan waits with it (the others' plans go on)."""
        assert self.plan is not None
        self.plan = postponed(self.plan, who, t, self.dt)
        if who not in self.stopped:
            self.stopped[who] = why
            self.stopped_since[who] = t
            self.say(t, WARNING, f"{who} stops at t = {t:.2f} s: {why}", who)

    def observe(self, t: float) -> None:
        """Record every robot's executed state at tick t, and its activity starts and ends."""
        assert self.plan is not None
        s = self.plan.sample(np.array([t]))
        for r in self.world.robots:
            n = r.name
            seg = str(s[n]["segment"][0]) if n in s else "done"
            if n in self.stopped or t < self.held_until[n] - 1e-9:
                seg = self.segment[n] or seg
            old = self.segment[n]
            if seg != old:
                if self.kinds[n].get(old) == "action":
                    self.say(t, INFO, f"{n} ends {old}", n)
                if self.kinds[n].get(seg) == "action":
                    self.say(t, INFO, f"{n} starts {seg}", n)
                self.segment[n] = seg
            v = self.vel[n]
            heading = math.atan2(v[1], v[0]) if np.hypot(*v) > 1e-9 else (self.rows[n][-1][6] if self.rows[n] else 0.0)
            if "heading" in s.get(n, {}):
                heading = float(s[n]["heading"][0]) if np.hypot(*v) > 1e-9 else heading
            self.rows[n].append((t, self.pos[n][0], self.pos[n][1], v[0], v[1], float(np.hypot(*v)), heading, seg))

    def apply_events(self, t: float, pending: list[Event]) -> list[Trigger]:
        """Apply the events due by tick t (taken off the front of ``pending``); their kinds, in order."""
        triggers: list[Trigger] = []
        while pending and pending[0].at <= t + 1e-9:
            ev = pending.pop(0)
            self.say(t, INFO, f"event at t = {ev.at:g} s: {ev.describe()}")
            self.world, dropped = apply_event(self.world, ev)
            for d in dropped:
                self.say(t, WARNING, d)
            if ev.kind == EventKind.DELAY:
                self.held_until[ev.value["robot"]] = ev.at + ev.value["seconds"]
            elif ev.kind == EventKind.REMOVE_ROBOT:
                self.stopped.pop(ev.value, None)
                self.stopped_since.pop(ev.value, None)
            else:
                self.sim.worlds.append((t, self.world))
            triggers.append(ev.kind)
        return triggers

    def states(self) -> dict[str, dict[str, np.ndarray]]:
        """Per robot, the executed states of every tick as arrays (:attr:`Simulation.states`)."""
        out = {}
        for n, rows in self.rows.items():
            cols = list(zip(*rows, strict=True)) if rows else [()] * 8
            out[n] = {
                key: np.array(col, dtype=float)
                for key, col in zip(("t", "x", "y", "vx", "vy", "speed", "heading"), cols[:7], strict=True)
            }
            out[n]["segment"] = np.array(cols[7], dtype=object)
        return out

    def done(self, t: float) -> bool:
        assert self.plan is not None
        return (
            t >= self.plan.horizon - 1e-9
            and not self.stopped
            and all(t >= self.held_until[r.name] for r in self.world.robots)
        )


def simulate(
    mission: Mission,
    events: Sequence[Event] = (),
    period: float = 1.0,
    noise: float = 0.0,
    seed: int | None = None,
    rate: float = 10.0,
    backend: str | None = None,
    on_replan: Callable[[ReplanRecord], None] | None = None,
) -> Simulation:
    """Run the closed loop (see the module docstring).

    Raises
    ------
    TemporalInconsistency
        The mission's timing cannot hold at all (nothing is simulated).

    Parameters
    ----------
    mission
        The mission at t = 0.
    events
        Checked events (:func:`ntgdsl.mission.events.load_events`), in time order.
    period
        Re-solve period [s], > 0.
    noise
        Standard deviation of the position noise per tick [m], >= 0.
    seed
        Seed of the noise (None: fresh entropy).
    rate
        Tick rate [Hz] of the motion and of the log's states.
    backend
        QP backend; default the mission's.
    on_replan
        Called with each :class:`ReplanRecord` as it happens.
    """
    _check_settings(period, noise, rate)
    mission = as_mission(mission, "ntgdsl.simulate")
    sim = Simulation(mission, list(events), float(period), float(noise), seed, float(rate))
    loop = _Loop(sim, backend, on_replan)
    sim.worlds.append((0.0, mission))
    ok = loop.first_plan()
    if not ok:
        loop.observe(0.0)
    pending = sorted(sim.events, key=lambda e: (e.at, e.index))
    last_event = max((e.at for e in pending), default=0.0)
    cap = (loop.plan.horizon if loop.plan is not None else 0.0) * 4 + last_event + 10 * period
    next_period = period
    k = 0
    while ok:
        t = k / sim.rate
        triggers = loop.apply_events(t, pending)
        if t >= next_period - 1e-9:
            triggers.append(Cadence.PERIOD)
            while next_period <= t + 1e-9:
                next_period += period
        if triggers and not loop.done(t):
            loop.resolve(t, triggers[0])
        loop.observe(t)
        patience = max(5 * period, 5.0)  # [s] a robot that stood still this long, with nothing left to happen
        stuck = not pending and any(t - loop.stopped_since[n] > patience for n in loop.stopped)
        if (loop.done(t) and not pending) or stuck or t > cap:
            break
        loop.advance(t)
        k += 1
    sim.states = loop.states()
    _verdict(sim, loop, ok)
    return sim


def _check_settings(period: float, noise: float, rate: float) -> None:
    """Raise ValueError for a period [s] or rate [Hz] that is not > 0, or a noise [m] that is not >= 0."""
    if not (math.isfinite(period) and period > 0):
        raise ValueError(f"period must be a number > 0 [s], got {period!r}")
    if not (math.isfinite(noise) and noise >= 0):
        raise ValueError(f"noise must be a number >= 0 [m], got {noise!r}")
    if not (math.isfinite(rate) and rate > 0):
        raise ValueError(f"rate must be a number > 0 [Hz], got {rate!r}")


def _verdict(sim: Simulation, loop: _Loop, ok: bool) -> None:
    """Check the executed motion and the final plan; set status, violations, min_separation and min_zone_clearance."""
    out = []
    if not ok:
        out.append("no feasible plan at t = 0")
    tol = loop.tol
    # zones from their appearance on (each world holds until the next)
    bounds = [w[0] for w in sim.worlds[1:]] + [math.inf]
    for (t0, world), t1 in zip(sim.worlds, bounds, strict=True):
        for r in world.robots:
            st = sim.states.get(r.name)
            if st is None or not len(st["t"]):
                continue
            sel = (st["t"] >= t0) & (st["t"] < t1)
            for z in world.zones:
                c = z.clearance(np.stack([st["x"][sel], st["y"][sel]], axis=1))
                R = r.safety_radius
                if len(c):
                    sim.min_zone_clearance = min(sim.min_zone_clearance, float(c.min()) - R)
                if len(c) and c.min() < R - tol:
                    k = int(np.argmin(c))
                    out.append(f"{r.name} in zone '{z.name}' at t = {st['t'][sel][k]:.2f} s ({_inside(z, c[k], R)})")
    names = [n for n in sim.states if len(sim.states[n]["t"])]
    sep = sim.mission.mission.separation
    for i, a in enumerate(names):
        for b in names[i + 1 :]:
            sa, sb = sim.states[a], sim.states[b]
            n = min(len(sa["t"]), len(sb["t"]))
            if not n:
                continue
            d = np.hypot(sa["x"][:n] - sb["x"][:n], sa["y"][:n] - sb["y"][:n])
            sim.min_separation = min(sim.min_separation, float(d.min()))
            if sep > 0 and d.min() < sep - tol:
                k = int(np.argmin(d))
                out.append(f"{a} and {b} {d[k]:.3g} m apart at t = {sa['t'][k]:.2f} s (separation {sep:g} m)")
    for who, why in loop.stopped.items():
        out.append(f"{who} did not finish: it stopped because {why}")
    plan = sim.plan if sim.plans else None
    if plan is not None:
        sched = action_schedule(plan.robots())
        margin = plan.mission.mission.temporal_margin
        for rel in plan.relations:
            assert isinstance(rel.relation, str)  # a plan's relations are decided (Solution.relations)
            e, what = allen_excess(rel.relation, sched[rel.first], sched[rel.second], margin, rel.min_gap)
            if e > 1e-6:
                out.append(f"the final plan breaks {rel.first} {rel.relation} {rel.second}: {what}")
    sim.violations = out
    sim.status = SimulationStatus.COMPLETED if not out else SimulationStatus.FAILED
