"""Thin rclpy nodes over the service cores. ``param_table`` works without rclpy (tested here);
the node modules import rclpy and run on a ROS 2 Jazzy install."""
