"""QP backends behind one registry.

Names: ``osqp``, ``piqp`` (native APIs, set up once per mission),
``qpsolvers:<solver>`` (any sparse solver qpsolvers finds installed),
``cvxpy`` / ``cvxpy:<SOLVER>`` (the QP stated in CVXPY).
"""

from __future__ import annotations

import importlib.util

from ntgdsl.errors import UnknownBackend
from ntgdsl.sqp.backends.base import QPBackend

NATIVE = ("osqp", "piqp")


def _has(module: str) -> bool:
    return importlib.util.find_spec(module) is not None


def available_backends() -> list[str]:
    """Every backend name usable on this machine, native first."""
    from ntgdsl.sqp.backends import cvxpy_, qpsolvers_

    names = [n for n in NATIVE if _has(n)]
    names += [f"qpsolvers:{s}" for s in qpsolvers_.installed()]
    if _has("cvxpy"):
        names.append("cvxpy")
        names += [
            f"cvxpy:{s}"
            for s in cvxpy_.installed()
            if s in ("CLARABEL", "OSQP", "PIQP", "SCS", "ECOS", "PROXQP", "HIGHS")
        ]
    return names


def known_backend_syntax(name: str) -> str | None:
    """None if ``name`` is an installed backend, else an error message naming the installed ones."""
    if name in NATIVE and _has(name):
        return None
    family, _, solver = name.partition(":")
    if family in ("qpsolvers", "cvxpy") and (solver or family == "cvxpy"):
        if name in available_backends():
            return None
    return f"unknown or not installed backend '{name}' (installed: {', '.join(available_backends())})"


def make_backend(name: str, tolerance: float | None = None, time_limit: float | None = None) -> QPBackend:
    """Instantiate a backend by name.

    Raises
    ------
    UnknownBackend
        Naming the installed backends.
    """
    msg = known_backend_syntax(name)
    if msg:
        raise UnknownBackend(msg)
    backend = _make(name, tolerance, time_limit)
    backend.label = name
    return backend


def _make(name: str, tolerance: float | None, time_limit: float | None) -> QPBackend:
    family, _, solver = name.partition(":")
    if family == "osqp":
        from ntgdsl.sqp.backends.osqp_ import OsqpBackend

        return OsqpBackend(tolerance, time_limit)
    if family == "piqp":
        from ntgdsl.sqp.backends.piqp_ import PiqpBackend

        return PiqpBackend(tolerance, time_limit)
    if family == "qpsolvers":
        from ntgdsl.sqp.backends.qpsolvers_ import QpsolversBackend

        return QpsolversBackend(solver, tolerance, time_limit)
    from ntgdsl.sqp.backends.cvxpy_ import CvxpyBackend

    return CvxpyBackend(solver, tolerance, time_limit)


def describe(name: str) -> tuple[str, str]:
    """(what the backend is, which missions it suits) for ``ntg backends``; measured on the shipped missions."""
    family, _, solver = name.partition(":")
    if family == "piqp":
        return (
            "native, interior point",
            "the default: accurate QPs in ~20 iterations whatever the size; fastest on "
            "every shipped mission (paper ~50 ms) and on teams",
        )
    if family == "osqp":
        return (
            "native, warm-started ADMM (tolerance 1e-5)",
            "small and medium missions when a first-order "
            "solver is wanted: 3-50x PIQP's time on the shipped missions (paper ~0.3 s, unicycles ~13 s, "
            "double integrators ~21 s); too slow at SQP accuracy on crowded teams",
        )
    if family == "qpsolvers":
        return (
            "via qpsolvers (a fresh solver per QP)",
            "comparing solvers (ntg compare); clarabel and piqp "
            "come close to native PIQP, ADMM ones (osqp, scs) are slow at SQP accuracy",
        )
    return ("via CVXPY (restated each QP)", "checking results against a modelling layer; several times slower")


__all__ = ["NATIVE", "QPBackend", "available_backends", "describe", "known_backend_syntax", "make_backend"]
