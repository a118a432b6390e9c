"""Launch the symtrack monitoring node with a site parameter file.

    ros2 launch symtrack_ros symtrack.launch.py params_file:=/path/to/site.yaml

Node name and namespace come from the parameter file's node: section (node.name,
node.namespace); launch_ros passes them as -r __node:= / -r __ns:= remaps too.
"""
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node


def generate_launch_description():
    params_file = LaunchConfiguration("params_file")
    return LaunchDescription([
        DeclareLaunchArgument("params_file", description="symtrack parameter file (e.g. config/site.yaml)"),
        Node(
            package="symtrack_ros",
            executable="symtrack_node",
            name="symtrack",
            namespace="wayside",
            parameters=[params_file],
            output="screen",
            # SIGINT first, then SIGTERM: the node finishes its bag on either.
            sigterm_timeout="10",
        ),
    ])
