"""Stage ``distributed``: planning with one NTG module per robot. :func:`~ntgdsl.distributed.planner.solve_distributed`
runs the rounds of the coordinator (:mod:`~ntgdsl.distributed.coordinator`) over the modules
(:mod:`~ntgdsl.distributed.modules`), which run where a runner puts them (:mod:`~ntgdsl.distributed.runners`);
:mod:`~ntgdsl.distributed.pinning` decides when the coupled times are pinned, :mod:`~ntgdsl.distributed.result`
holds the plan and its rounds."""
