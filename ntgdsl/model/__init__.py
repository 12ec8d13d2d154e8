"""Stage ``model``: the Python modeling API. :class:`~ntgdsl.model.model.Model` exposes a mission's variables as
CVXPY expressions, takes extra costs and constraints written with them, and :mod:`~ntgdsl.model.compile` turns
those into the transcription's user terms (:mod:`ntgdsl.transcription.user_terms`) before the SQP runs."""
