"""Running many independent tasks: in this process, on a pool of worker processes
(:mod:`~ntgdsl.batch.process_pool`) or on a Dask cluster (:mod:`~ntgdsl.batch.dask_`), with the same records and
the same order (:mod:`~ntgdsl.batch.tasks`, :mod:`~ntgdsl.batch.executors`). Nothing here knows a mission: the
batch, sweep and comparison commands hand it tasks."""
