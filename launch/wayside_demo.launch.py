"""Simulator + wayside impact detector (+ optional ros2 bag record), in namespace rail_dyn.

ros2 launch rail_dyn wayside_demo.launch.py scenario:=wayside_wheel_flat record:=true
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess
from launch.conditions import IfCondition
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    config = os.path.join(get_package_share_directory("rail_dyn"), "config")
    scenario = LaunchConfiguration("scenario")
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="wayside_wheel_flat",
                              description="built-in scenario name or YAML path"),
        DeclareLaunchArgument("record", default_value="false",
                              description="also run ros2 bag record (MCAP) on all topics"),
        DeclareLaunchArgument("bag", default_value="rail_dyn_bag",
                              description="bag directory for record:=true"),
        Node(package="rail_dyn", executable="rail_dyn_simulator", name="rail_dyn_simulator",
             namespace="rail_dyn", output="screen",
             parameters=[os.path.join(config, "simulator.params.yaml"),
                         {"scenario": scenario}]),
        # the detector runs on simulated time; the simulator never does (it publishes /clock)
        Node(package="rail_dyn", executable="rail_dyn_impact_detector", name="impact_detector",
             namespace="rail_dyn", output="screen",
             parameters=[os.path.join(config, "impact_detector.params.yaml"),
                         {"use_sim_time": True}]),
        ExecuteProcess(cmd=["ros2", "bag", "record", "-a", "-s", "mcap", "--use-sim-time",
                            "-o", LaunchConfiguration("bag")],
                       condition=IfCondition(LaunchConfiguration("record")), output="screen"),
    ])
