"""Evaluate launch_scripts/knee_sim.launch.py with launch arguments NAME:=VALUE (as
`ros2 launch FILE NAME:=VALUE` takes them) and print the command line it runs, as JSON.

usage: launch_cmd.py [--all] LAUNCH_FILE [NAME:=VALUE ...]   (PYTHONPATH must hold fake_launch)

With --all it prints every process's command line (a list of them) instead of the one
node's.
"""

import importlib.util
import json
import sys

from launch.actions import DeclareLaunchArgument, ExecuteProcess, OpaqueFunction

every = sys.argv[1:2] == ["--all"]
if every:
    del sys.argv[1]
spec = importlib.util.spec_from_file_location("knee_sim_launch", sys.argv[1])
mod = importlib.util.module_from_spec(spec)
spec.loader.exec_module(mod)
desc = mod.generate_launch_description()

declared = {e.name: e.default_value for e in desc.entities if isinstance(e, DeclareLaunchArgument)}
for arg in sys.argv[2:]:
    name, value = arg.split(":=", 1)
    if name not in declared:
        sys.exit(f"launch argument {name} is not declared (declared: {sorted(declared)})")
    declared[name] = value


class Context:
    launch_configurations = declared


procs = [p for e in desc.entities if isinstance(e, OpaqueFunction) for p in e.function(Context())]
assert all(isinstance(p, ExecuteProcess) for p in procs), procs
if every:
    print(json.dumps([p.cmd for p in procs]))
else:
    assert len(procs) == 1, [p.cmd for p in procs]
    print(json.dumps(procs[0].cmd))
