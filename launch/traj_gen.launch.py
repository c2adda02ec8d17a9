"""Start planner_node and stitcher_node with config/planner.yaml (needs a full ROS 2 install).

    ros2 launch traj_gen traj_gen.launch.py [params_file:=/path/to/planner.yaml]
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from launch import LaunchDescription


def generate_launch_description() -> LaunchDescription:
    default_params = os.path.join(get_package_share_directory("traj_gen"), "config",
                                  "planner.yaml")
    params = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", default_value=default_params,
                              description="ROS 2 parameter file for both nodes"),
        Node(package="traj_gen", executable="planner_node", name="planner",
             parameters=[params], output="screen", emulate_tty=True),
        Node(package="traj_gen", executable="stitcher_node", name="stitcher",
             parameters=[params], output="screen", emulate_tty=True),
    ])
