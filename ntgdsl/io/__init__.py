"""Stage ``io``: what leaves the process. MCAP logs that play in Foxglove (:mod:`~ntgdsl.io.mcap_`, with its
schemas in :mod:`~ntgdsl.io.foxglove_schemas`), exports (:mod:`~ntgdsl.io.export`), the live view
(:mod:`~ntgdsl.io.live`), one mission file solved and logged (:mod:`~ntgdsl.io.solve_file`); files are written
whole or not at all (:mod:`~ntgdsl.io.atomic_file`)."""
