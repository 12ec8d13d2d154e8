"""Stage ``replanning``: re-solving a plan from mid-mission, and the closed loop built on it.

:mod:`~ntgdsl.replanning.replan` re-solves from time ``at`` with the history fixed; what is left of the mission is
built by :mod:`~ntgdsl.replanning.remaining` (per robot by :mod:`~ntgdsl.replanning.rest`), started from the
robots' states (:mod:`~ntgdsl.replanning.start_state`) and the old plan, mended around changed zones and targets
(:mod:`~ntgdsl.replanning.warm_start`); :mod:`~ntgdsl.replanning.replanned` stitches history and re-solve into one
plan. :mod:`~ntgdsl.replanning.simulate` runs the closed loop, recorded as :mod:`~ntgdsl.replanning.simulation`.
"""
