"""Where a round's modules run (:data:`ntgdsl.distributed.coordinator.Runner`): in this process, or on an executor.

A runner is called as ``runner(solve_module, tasks)`` and returns the outcomes in task order. Modules of one round
are independent (each plans against the last broadcasts), so they may run anywhere: :class:`ExecutorRunner` hands
them to any executor of :mod:`ntgdsl.batch.tasks` (worker processes of this machine, a Dask cluster), whose workers
live as long as it is open, so that rounds do not pay for starting them. Tasks and outcomes are plain data that
pickle.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from ntgdsl.distributed.modules import ModuleOutcome, ModuleTask
from ntgdsl.errors import BatchError


def serial(fn: Callable[[ModuleTask], ModuleOutcome], tasks: list[ModuleTask]) -> list[ModuleOutcome]:
    """Every module in this process, one after another."""
    return [fn(t) for t in tasks]


class ExecutorRunner:
    """A round's modules on an open executor (:func:`ntgdsl.batch.tasks.make_executor`: ``ProcessPool``,
    ``DaskCluster``).

    A module whose worker died is run once more (:func:`ntgdsl.batch.tasks.run_tasks`); one that fails again, or
    raises, ends the solve with :class:`~ntgdsl.errors.BatchError` naming the module.
    """

    def __init__(self, executor: Any) -> None:
        self.executor = executor

    @property
    def description(self) -> str:
        """Where the modules run, in words."""
        return str(getattr(self.executor, "description", type(self.executor).__name__))

    def __call__(self, fn: Callable[[ModuleTask], ModuleOutcome], tasks: list[ModuleTask]) -> list[ModuleOutcome]:
        from ntgdsl.batch.tasks import Task, run_tasks

        outcomes = run_tasks([Task(fn, (t,), label=t.module.name) for t in tasks], self.executor)
        bad = [(t, o) for t, o in zip(tasks, outcomes, strict=True) if not o.ok]
        if bad:
            t, o = bad[0]
            raise BatchError(f"module {t.module.name}: {o.status.value}: {o.message}")
        return [o.value for o in outcomes]
