"""One fresh rclpy process (rmw_fastrtps_cpp): a new participant, a new parameter
client, one get_parameters call; prints JSON with how long discovery
(wait_for_services) and the first reply took. Runs only inside a loopback-only network
namespace (loopback_only.py).

    rclpy_param_fresh.py NODE_NAME TIMEOUT_S [SETTLE_S]

SETTLE_S (default 0): seconds between creating the node and creating the parameter
client. With a settle time the process has discovered the server before its client
exists, so wait_for_services returns at once and the first request goes out within
milliseconds of the client's request writer being created: before the server can
have discovered that writer (the case `ros2 param get` meets when the CLI daemon
already knows the graph).
"""

import json
import sys
import time

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
import rclpy
from rclpy.parameter_client import AsyncParameterClient

target, timeout = sys.argv[1], float(sys.argv[2])
settle = float(sys.argv[3]) if len(sys.argv) > 3 else 0.0
rclpy.init()
node = rclpy.create_node("fresh_param_client")
time.sleep(settle)
client = AsyncParameterClient(node, target)
t0 = time.time()
found = client.wait_for_services(timeout_sec=timeout)
out = {"found": found, "wait_s": time.time() - t0}
if found:
    t1 = time.time()
    fut = client.get_parameters(["publish_rate"])
    while not fut.done() and time.time() - t1 < timeout:
        rclpy.spin_once(node, timeout_sec=0.005)
    out["reply_s"] = time.time() - t1 if fut.done() else None
    if fut.done():
        out["value"] = fut.result().values[0].double_value
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
