"""Launch the bench's three nodes from a scenario params file (full ROS install).

The equivalent of ``hyst_experiment <scenario> --launch process``::

    ros2 launch hyst_bringup bench.launch.py scenario:=reluctance_stage_move
    ros2 launch hyst_bringup bench.launch.py scenario:=reluctance_stage_move \
        clock_mode:=wallclock

Each node reads its own section of ``config/<scenario>.yaml``, with the
values the runner sets over it (:func:`hyst_experiments.runner.runtime_values`);
the recorder writes ``bags/<run_name>``. Unlike the runner, launch does not stop the
controller when the run ends: stop it with Ctrl-C once the recorder exits.
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, OpaqueFunction
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node

from hyst_experiments.runner import runtime_values


def _nodes(context):
    scenario = LaunchConfiguration("scenario").perform(context)
    clock_mode = LaunchConfiguration("clock_mode").perform(context)
    run_name = LaunchConfiguration("run_name").perform(context)
    bags_dir = LaunchConfiguration("bags_dir").perform(context)
    params = scenario if scenario.endswith(".yaml") else os.path.join(
        get_package_share_directory("hyst_bringup"), "config", scenario + ".yaml")
    values = runtime_values(clock_mode, "process", bags_dir, run_name)
    return [
        Node(package="hyst_recorder", executable="recorder", name="hyst_recorder",
             parameters=[params, values["hyst_recorder"]], output="screen"),
        Node(package="hyst_controller_node", executable="controller_node",
             name="hyst_controller", parameters=[params, values["hyst_controller"]],
             output="screen"),
        Node(package="hyst_plant_node", executable="plant_node", name="hyst_plant",
             parameters=[params, values["hyst_plant"]], output="screen"),
    ]


def generate_launch_description():
    return LaunchDescription([
        DeclareLaunchArgument("scenario", default_value="reluctance_stage_move",
                              description="scenario name in config/ or a params file path"),
        DeclareLaunchArgument("clock_mode", default_value="lockstep",
                              description="lockstep or wallclock"),
        DeclareLaunchArgument("run_name", default_value="",
                              description="bag folder name (empty: timestamped)"),
        DeclareLaunchArgument("bags_dir", default_value="bags",
                              description="folder of the bags"),
        OpaqueFunction(function=_nodes),
    ])
