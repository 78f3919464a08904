"""ROS 2 side of rail_dyn without ROS: Jazzy message types and CDR bytes (``typestore``),
QoS (``qos``), the topic table (``topics``), message builders (``messages``), rosbag2 MCAP bags
(``bag``) and reading them back (``replay``).

May import nothing from ``rail_dyn``; ``rail_dyn.service`` (the publishing loops) imports this
package, the model never does.
"""

__all__ = ["typestore", "qos", "topics", "messages", "bag", "replay"]
