"""A stand-in for the few names of ROS 2's `launch` package that
launch_scripts/knee_sim.launch.py uses, enough to evaluate its command line without a
ROS install (tests/launch_file.rs). Not ROS's implementation: the real `ros2 launch`
is not available here."""


class LaunchDescription:
    def __init__(self, entities):
        self.entities = list(entities)
