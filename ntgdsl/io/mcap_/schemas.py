"""JSON Schemas of the ``ntg.*`` messages, and every schema a log holds (with the Foxglove ones)."""

from __future__ import annotations

import functools
import json
from typing import Any

from ntgdsl.io.foxglove_schemas import foxglove_schema

_TIME = {
    "type": "object",
    "title": "time",
    "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999},
    },
    "required": ["sec", "nsec"],
    "description": "Log time of the message",
}
_NUM = {"type": "number"}  # one type name per field: the viewer's JSON Schema reader rejects type lists
_DRAFT = "https://json-schema.org/draft/2020-12/schema"

_ROUND_PROPERTIES: dict[str, Any] = {
    "round": {"type": "integer", "minimum": 0, "description": "Round number (0: the coordinator's initial guess)"},
    "disagreement": {
        **_NUM,
        "description": "Largest difference between a module's coupled time and the coordinator's [s]",
    },
    "separation": {**_NUM, "description": "Largest separation shortfall between robots of different modules [m]"},
    "cost": _NUM,
    "iterations": {"type": "integer", "minimum": 0, "description": "SQP iterations of all modules"},
    "messages": {"type": "integer", "minimum": 0, "description": "Proposals sent and plans received"},
    "pinned": {"type": "boolean", "description": "Coupled times pinned (equalities) rather than negotiated"},
    "rho": {**_NUM, "description": "ADMM penalty weight [cost/s^2] (0 when pinned)"},
    "converged": {"type": "integer", "minimum": 0, "description": "Modules whose SQP converged"},
    "seconds": {**_NUM, "description": "Wall time of the round [s]"},
}
"""The fields of one round of distributed planning (``/solver/rounds`` and the plan's ``rounds``)."""

PLAN_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.Plan",
    "description": "A solved mission: `Solution.to_dict()` plus the log timestamp; times [s] from mission start",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "mission": {"type": "string"},
        "source": {"type": "string", "description": "Mission file the plan was solved from"},
        "mode": {
            "type": "string",
            "enum": ["centralized", "distributed"],
            "description": "One NLP over every robot, or one NTG module per robot (then `modules` and `rounds`)",
        },
        "status": {
            "type": "string",
            "enum": ["converged", "infeasible", "iteration_limit", "time_limit", "backend_error"],
        },
        "message": {"type": "string"},
        "cost": _NUM,
        "iterations": {"type": "integer", "minimum": 0},
        "solve_time": {"type": "number", "description": "[s]"},
        "backend": {"type": "string"},
        "max_violation": {**_NUM, "description": "[m]"},
        "horizon": {"type": "number", "description": "Time the last robot finishes [s]"},
        "robots": {
            "type": "array",
            "items": {
                "type": "object",
                "properties": {
                    "name": {"type": "string"},
                    "segments": {
                        "type": "array",
                        "items": {
                            "type": "object",
                            "properties": {
                                "name": {"type": "string"},
                                "kind": {"type": "string", "enum": ["transit", "action"]},
                                "activity": {"type": "string"},
                                "target": {"type": "string"},
                                "start": {"type": "number", "description": "[s]"},
                                "end": {"type": "number", "description": "[s]"},
                            },
                            "required": ["name", "kind", "activity", "target", "start", "end"],
                        },
                    },
                },
                "required": ["name", "segments"],
            },
        },
        "violations": {"type": "array", "items": {"type": "string"}, "description": "Only when not converged"},
        "modules": {
            "type": "array",
            "items": {"type": "string"},
            "description": "Distributed mode only: the modules (robots, + joins a formation's members)",
        },
        "rounds": {
            "type": "array",
            "items": {"type": "object", "properties": _ROUND_PROPERTIES},
            "description": "Distributed mode only: the figures of every round (as /solver/rounds)",
        },
        "choices": {
            "type": "array",
            "description": "Only with disjunctive relations: the relation chosen for each such statement",
            "items": {
                "type": "object",
                "properties": {
                    "first": {"type": "string"},
                    "second": {"type": "string"},
                    "relation": {"type": "string", "description": "The chosen basic relation"},
                    "allowed": {"type": "array", "items": {"type": "string"}, "description": "As written"},
                    "index": {"type": "integer", "minimum": 0, "description": "Position in [[relations]]"},
                },
                "required": ["first", "second", "relation", "allowed", "index"],
            },
        },
        "branches": {
            "type": "object",
            "description": "Only with disjunctive relations: the branch and bound over the choices",
            "properties": {
                "explored": {"type": "integer", "minimum": 0, "description": "Search nodes"},
                "solves": {"type": "integer", "minimum": 0, "description": "Problems handed to the SQP"},
                "inconsistent": {"type": "integer", "minimum": 0, "description": "Nodes rejected without SQP"},
                "pruned": {"type": "integer", "minimum": 0},
                "proven": {"type": "boolean", "description": "Optimality among the choices proven (see README)"},
                "stopped": {"type": "string", "description": "'' (ran to the end), max_branches or time_limit"},
                "nodes": {
                    "type": "array",
                    "items": {
                        "type": "object",
                        "properties": {
                            "index": {"type": "integer", "minimum": 0},
                            "parent": {"type": "integer", "minimum": 0, "description": "Absent at the root"},
                            "depth": {"type": "integer", "minimum": 0},
                            "decided": {
                                "type": "array",
                                "items": {
                                    "type": "object",
                                    "properties": {
                                        "index": {"type": "integer", "minimum": 0},
                                        "relation": {"type": "string"},
                                    },
                                    "required": ["index", "relation"],
                                },
                            },
                            "statements": {"type": "array", "items": {"type": "string"}},
                            "outcome": {
                                "type": "string",
                                "enum": ["relaxed", "leaf", "pruned", "inconsistent", "impossible", "failed"],
                            },
                            "bound": {**_NUM, "description": "Cost of its convex relaxation, when solved"},
                            "cost": {**_NUM, "description": "Cost of the choice's plan (leaves), when solved"},
                            "iterations": {"type": "integer", "minimum": 0},
                            "time": {**_NUM, "description": "[s]"},
                            "detail": {"type": "string"},
                            "incumbent": {"type": "boolean"},
                        },
                        "required": [
                            "index",
                            "depth",
                            "decided",
                            "outcome",
                            "iterations",
                            "time",
                            "detail",
                            "incumbent",
                        ],
                    },
                },
            },
            "required": ["explored", "solves", "inconsistent", "pruned", "proven", "stopped", "nodes"],
        },
    },
    "required": [
        "timestamp",
        "mission",
        "source",
        "status",
        "message",
        "iterations",
        "solve_time",
        "backend",
        "horizon",
        "robots",
    ],
}

ROBOT_STATE_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.RobotState",
    "description": "A robot's planned state, sampled exactly from its trajectory",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "t": {"type": "number", "description": "Mission time [s]"},
        "x": {"type": "number", "description": "[m]"},
        "y": {"type": "number", "description": "[m]"},
        "vx": {"type": "number", "description": "[m/s]"},
        "vy": {"type": "number", "description": "[m/s]"},
        "speed": {"type": "number", "minimum": 0, "description": "hypot(vx, vy) [m/s]"},
        "segment": {"type": "string", "description": "Current segment name, or 'done' after the last one"},
    },
    "required": ["timestamp", "t", "x", "y", "vx", "vy", "speed", "segment"],
}

SQP_ITERATION_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.SqpIteration",
    "description": "One iteration of the trust-region SQP (ntgdsl.sqp.result.Iteration); cost in the mission's units, "
    "violation [m], times [s]",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "index": {
            "type": "integer",
            "minimum": 0,
            "description": "Position in the history (log time = epoch + index µs)",
        },
        "k": {"type": "integer", "minimum": 0, "description": "SQP iteration number"},
        "cost": _NUM,
        "violation": {**_NUM, "description": "Largest constraint violation [m]"},
        "merit": _NUM,
        "penalty": _NUM,
        "trust_radius": _NUM,
        "step": _NUM,
        "predicted": _NUM,
        "actual": _NUM,
        "ratio": _NUM,
        "accepted": {"type": "boolean", "description": "The QP's step became the iterate"},
        "stopped": {"type": "boolean", "description": "The SQP ended here: the QP's step was too small to take"},
        "qp_status": {"type": "string"},
        "qp_iterations": {"type": "integer", "minimum": 0},
        "qp_time": {**_NUM, "description": "[s]"},
        "build_time": {**_NUM, "description": "[s]"},
        "rows": {"type": "integer", "minimum": 0},
    },
    "required": ["timestamp", "index", "k", "accepted", "qp_status", "qp_iterations", "rows"],
}


ROUND_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.Round",
    "description": "One round of distributed planning (ntgdsl.distributed.result.Round): every module re-planned "
    "against the coordinator's coupled times and its share of the separation",
    "type": "object",
    "properties": {"timestamp": _TIME, **_ROUND_PROPERTIES},
    "required": ["timestamp", "round", "disagreement", "separation", "cost", "iterations", "pinned"],
}


REPLAN_SCHEMA: dict[str, Any] = {
    "$schema": _DRAFT,
    "title": "ntg.Replan",
    "description": "One planning call of `ntg simulate`: the first solve or a re-solve from the robots' states",
    "type": "object",
    "properties": {
        "timestamp": _TIME,
        "t": {"type": "number", "description": "Mission time [s]"},
        "trigger": {"type": "string", "description": "initial, period, or the event kind (add_zone, delay, ...)"},
        "status": {"type": "string", "description": "SQP status (converged, infeasible, ...), inconsistent or error"},
        "iterations": {"type": "integer", "minimum": 0},
        "solve_time": {"type": "number", "description": "Wall time of the call [s]"},
        "cost": _NUM,
        "warm": {"type": "boolean", "description": "Started from the old plan"},
        "accepted": {"type": "boolean", "description": "Became the plan in effect"},
        "message": {"type": "string"},
    },
    "required": ["timestamp", "t", "trigger", "status", "iterations", "solve_time", "warm"],
}


def schemas() -> dict[str, dict[str, Any]]:
    """Every schema a log holds, by schema name."""
    out = {s["title"]: s for s in (PLAN_SCHEMA, ROBOT_STATE_SCHEMA, SQP_ITERATION_SCHEMA, ROUND_SCHEMA, REPLAN_SCHEMA)}
    for name in ("foxglove.FrameTransforms", "foxglove.SceneUpdate", "foxglove.Log", "foxglove.LocationFix"):
        out[name] = foxglove_schema(name)
    return out


@functools.cache
def schema_data(name: str) -> bytes:
    """The schema ``name`` as stored in a log and advertised on the live view: its JSON text."""
    return json.dumps(schemas()[name]).encode()
