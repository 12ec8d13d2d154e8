"""Stage ``plot``: pictures of a plan (matplotlib). :mod:`~ntgdsl.plot.picture` draws the figure of ``ntg plot``:
the map (:mod:`~ntgdsl.plot.map_panel` and its parts) and the timeline (:mod:`~ntgdsl.plot.timeline_panel`);
:mod:`~ntgdsl.plot.simulation` draws a closed-loop run."""
