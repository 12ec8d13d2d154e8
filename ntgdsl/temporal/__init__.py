"""Stage ``temporal``: time. :mod:`~ntgdsl.temporal.timeline` lays each robot's activities out as segments and
time points; :mod:`~ntgdsl.temporal.allen` and :mod:`~ntgdsl.temporal.allen_network` hold Allen's interval algebra;
:mod:`~ntgdsl.temporal.network` turns the relations into difference constraints on the durations (a simple
temporal network) and checks them; :mod:`~ntgdsl.temporal.choices` the choices of disjunctive relations."""
