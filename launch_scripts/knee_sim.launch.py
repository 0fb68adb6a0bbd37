"""ROS 2 launch file for the knee_sim node.

    ros2 launch launch_scripts/knee_sim.launch.py
    ros2 launch launch_scripts/knee_sim.launch.py params_file:=params/default.yaml \
        flexion_topic:=/opensim/knee_angle load_topic:=/opensim/femur_load \
        namespace:=/left node_name:=knee_sim use_sim_time:=false extra_args:="--duration 60"
    ros2 launch launch_scripts/knee_sim.launch.py rviz:=true   # and RViz 2 with its view

Runs `knee_sim node --ros-args --params-file F -r __node:=N -r __ns:=NS -r FROM:=TO ... --`
as a process (the node is a plain executable, not an ament package). The binary is
`knee_sim` on PATH unless the launch argument `knee_sim` names it. DDS stays on
127.0.0.1 unless the params say localhost_only: false; ROS_DOMAIN_ID is passed through.
A params file applies by node name: with node_name:=X its section must be `X:` or `/**:`
(the bundled files under params/ name `knee_sim`).
"""

import os

from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction
from launch.substitutions import LaunchConfiguration

HERE = os.path.dirname(os.path.abspath(__file__))


def _node(context):
    get = lambda name: LaunchConfiguration(name).perform(context)
    cmd = [get("knee_sim"), "node"]
    cmd += get("extra_args").split()
    cmd += ["--ros-args"]
    if get("params_file"):
        cmd += ["--params-file", get("params_file")]
    cmd += ["-r", "__node:=" + get("node_name"), "-r", "__ns:=" + get("namespace")]
    cmd += ["-p", "use_sim_time:=" + get("use_sim_time")]
    for arg, default in [("flexion_topic", "knee/flexion_angle"), ("load_topic", "knee/femur_load"),
                         ("pose_topic", "knee/femur_pose")]:
        value = get(arg)
        if value and value != default:
            cmd += ["-r", f"{default}:={value}"]
    for rule in get("remaps").split():
        cmd += ["-r", rule]
    cmd += ["--"]
    procs = [ExecuteProcess(cmd=cmd, output="screen", name=get("node_name"))]
    if get("rviz").lower() in ("true", "1", "yes"):
        config = get("rviz_config") or os.path.join(HERE, "rviz", "knee_sim.rviz")
        procs.append(ExecuteProcess(cmd=["rviz2", "-d", config], output="screen", name="rviz2"))
    return procs


def generate_launch_description():
    args = [
        ("knee_sim", "knee_sim", "the knee_sim executable"),
        ("params_file", "", "ROS 2 params YAML (knee_sim: ros__parameters: ...)"),
        ("node_name", "knee_sim", "node name (-r __node:=)"),
        ("namespace", "/", "node namespace (-r __ns:=)"),
        ("use_sim_time", "false", "follow /clock"),
        ("flexion_topic", "knee/flexion_angle", "input: std_msgs/Float64 flexion [rad]"),
        ("load_topic", "knee/femur_load", "input: geometry_msgs/WrenchStamped load [N, N*m]"),
        ("pose_topic", "knee/femur_pose", "output: geometry_msgs/PoseStamped"),
        ("remaps", "", "more remapping rules FROM:=TO, space separated"),
        ("extra_args", "", "arguments of `knee_sim node` (e.g. --gait bags/walking.mcap --duration 10)"),
        ("rviz", "false", "also start rviz2 with the view of launch_scripts/rviz/knee_sim.rviz"),
        ("rviz_config", "", "another .rviz file for rviz:=true"),
    ]
    return LaunchDescription(
        [DeclareLaunchArgument(n, default_value=d, description=h) for n, d, h in args]
        + [OpaqueFunction(function=_node)]
    )
