"""Plans out of their MCAP logs, for other tools (``ntg export``).

- :mod:`~ntgdsl.io.export.table`: sampled trajectories as a table (CSV, JSON, Parquet);
- :mod:`~ntgdsl.io.export.geojson`: a geographic plan on the map (GeoJSON);
- :mod:`~ntgdsl.io.export.ros2`: a rosbag2 folder for ROS 2 (the ``ros`` extra);
- :mod:`~ntgdsl.io.export.qgc`: QGroundControl plan files, one per robot, for PX4 and ArduPilot.

:mod:`~ntgdsl.io.export.geo` is what the last three share: the plan sampled per robot, and outlines.
"""

from ntgdsl.io.export.table import COLUMNS, FORMATS, TrajectoryTable, format_of, sample_log, write_table

__all__ = ["COLUMNS", "FORMATS", "TrajectoryTable", "format_of", "sample_log", "write_table"]
