"""Stage ``sqp``: the trust-region sequential convex method, on any NLP of the small interface of
:mod:`~ntgdsl.sqp.problem` (a mission's transcription is one; a textbook NLP another: nothing here knows a mission).

:mod:`~ntgdsl.sqp.trust_region` is the loop (:class:`~ntgdsl.sqp.trust_region.Sqp`), :mod:`~ntgdsl.sqp.iterate`
its state, :mod:`~ntgdsl.sqp.merit` the l1 merit, :mod:`~ntgdsl.sqp.qp_model` the QP of one iterate (screened
rows, slacks, scaling), :mod:`~ntgdsl.sqp.projection` the projections and the final polish,
:mod:`~ntgdsl.sqp.result` what a run reports; :mod:`~ntgdsl.sqp.qp` the QP and :mod:`~ntgdsl.sqp.backends` the
solvers behind one registry.
"""
