"""Stage ``transcription``: a mission as an NLP in B-spline coefficients and durations (the NTG method).

:mod:`~ntgdsl.transcription.bspline` is the spline basis, :mod:`~ntgdsl.transcription.discretization` the layout of
the variables, :mod:`~ntgdsl.transcription.dynamics` the flat robot models (their linear rows, and the nonlinear
bounds they declare as data), :mod:`~ntgdsl.transcription.terms` the nonlinear rows,
:mod:`~ntgdsl.transcription.linear_rows` the linear ones, :mod:`~ntgdsl.transcription.initial_guess` the start,
:mod:`~ntgdsl.transcription.transcription` all of it as one :class:`ntgdsl.sqp.problem.Problem`.
"""
