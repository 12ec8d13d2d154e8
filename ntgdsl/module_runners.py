"""Where a round's modules run (:data:`ntgdsl.distributed.Runner`): in this process, or in worker processes.

A runner is called as ``runner(solve_module, tasks)`` and returns the outcomes in task order. Modules of one round
are independent (each plans against the last broadcasts), so they may run anywhere; the tasks and outcomes are
plain data that pickle.
"""

from __future__ import annotations

import multiprocessing as mp
import sys
from collections.abc import Callable
from concurrent.futures import ProcessPoolExecutor
from types import TracebackType

from ntgdsl.robot_modules import ModuleOutcome, ModuleTask


def serial(fn: Callable[[ModuleTask], ModuleOutcome], tasks: list[ModuleTask]) -> list[ModuleOutcome]:
    """Every module in this process, one after another."""
    return [fn(t) for t in tasks]


class ProcessRunner:
    """A round's modules on ``workers`` processes of this machine (forked on Linux: no second import).

    Use as a context manager; the workers live until it closes, so that rounds do not pay for starting them.
    """

    def __init__(self, workers: int) -> None:
        if workers < 1:
            raise ValueError(f"workers must be >= 1, got {workers}")
        self.workers = workers
        self._pool: ProcessPoolExecutor | None = None

    def __enter__(self) -> ProcessRunner:
        method = "fork" if sys.platform.startswith("linux") else "spawn"
        self._pool = ProcessPoolExecutor(self.workers, mp_context=mp.get_context(method))
        return self

    def __exit__(self, kind: type[BaseException] | None, value: BaseException | None, tb: TracebackType | None) -> None:
        assert self._pool is not None
        self._pool.shutdown(wait=kind is None, cancel_futures=kind is not None)
        self._pool = None

    def __call__(self, fn: Callable[[ModuleTask], ModuleOutcome], tasks: list[ModuleTask]) -> list[ModuleOutcome]:
        if self._pool is None:
            raise RuntimeError("ProcessRunner is used outside its `with` block")
        # the longest modules (most variables) first, so that one does not start last and run alone
        order = sorted(range(len(tasks)), key=lambda i: -len(tasks[i].module.columns))
        futures = {i: self._pool.submit(fn, tasks[i]) for i in order}
        return [futures[i].result() for i in range(len(tasks))]
