"""Stand-ins for launch.actions (see launch/__init__.py)."""


class DeclareLaunchArgument:
    def __init__(self, name, default_value=None, description=""):
        self.name, self.default_value, self.description = name, default_value, description


class ExecuteProcess:
    def __init__(self, cmd, output=None, name=None):
        self.cmd, self.output, self.name = cmd, output, name


class OpaqueFunction:
    def __init__(self, function):
        self.function = function
