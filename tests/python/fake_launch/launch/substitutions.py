"""Stand-in for launch.substitutions.LaunchConfiguration (see launch/__init__.py):
`perform(context)` returns the launch argument's value, as in ROS 2."""


class LaunchConfiguration:
    def __init__(self, name):
        self.name = name

    def perform(self, context):
        return context.launch_configurations[self.name]
