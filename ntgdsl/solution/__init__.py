"""Stage ``solution``: what a solve gives. :mod:`~ntgdsl.solution.solution` holds the plan (per robot its segments
and spline pieces, sampled in mission time); :mod:`~ntgdsl.solution.branch_and_bound` drives the SQP over the
choices of disjunctive relations (it sits above the SQP: it solves plans, and compares them)."""
