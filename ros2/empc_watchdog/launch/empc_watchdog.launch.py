"""ros2 launch empc_watchdog empc_watchdog.launch.py [params_file:=PATH]: the watchdog with its parameters."""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    default = os.path.join(get_package_share_directory("empc_watchdog"), "config", "empc_watchdog.yaml")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default,
                              description="the watchdog's parameters (YAML)"),
        Node(package="empc_watchdog", executable="empc_watchdog", name="empc_watchdog", output="screen",
             parameters=[LaunchConfiguration("params_file")]),
    ])
