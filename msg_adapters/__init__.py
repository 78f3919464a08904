"""Simulation samples -> ROS 2 messages and bags. Nothing here yet: the ROS 2 node issue fills it.

May import ``rail_dyn`` (outputs) but ``rail_dyn`` never imports this package.
"""

__all__: list[str] = []
