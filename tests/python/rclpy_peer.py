"""Real ROS 2 in the loop: an rclpy node on rmw_fastrtps_cpp (the ROS 2 default
middleware, from the PyPI wheels) drives the real knee_sim node and reads it.

    rclpy_peer.py SECONDS

It publishes a gait (flexion 0.3 + 0.2·sin(πt) rad and a 800 N axial load, 100 Hz,
reliable, stamped with its clock), subscribes to the node's outputs with their
documented QoS, calls every one of the node's six parameter services (list, get, get types, set
accepted and refused, set atomically, describe with descriptions, ranges and read-only
flags; /parameter_events carries the change) and prints JSON with what it measured. Every check that fails is listed in
"failures"; the exit status is 0 when there are none. Runs only inside a loopback-only
network namespace (loopback_only.py).
"""

import json
import math
import statistics
import sys
import time

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
import rclpy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy,
                       qos_profile_sensor_data)

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped, TwistStamped, WrenchStamped
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64
from visualization_msgs.msg import MarkerArray

seconds = float(sys.argv[1])
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


def stamp_s(h):
    return h.stamp.sec + h.stamp.nanosec * 1e-9


rclpy.init()
node = rclpy.create_node("gait_peer")
latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                     durability=DurabilityPolicy.TRANSIENT_LOCAL,
                     history=HistoryPolicy.KEEP_LAST)
w_flex = node.create_publisher(Float64, "/knee/flexion_angle", 10)
w_load = node.create_publisher(WrenchStamped, "/knee/femur_load", 10)
got = {k: [] for k in ("pose", "twist", "pressure", "friction", "diag", "surfaces")}


def keep(key):
    return lambda m: got[key].append((time.time(), m))


node.create_subscription(PoseStamped, "/knee/femur_pose", keep("pose"), 100)
node.create_subscription(TwistStamped, "/knee/femur_twist", keep("twist"), 100)
node.create_subscription(PointCloud2, "/knee/contact_pressure", keep("pressure"),
                         qos_profile_sensor_data)
node.create_subscription(WrenchStamped, "/knee/friction", keep("friction"), 100)
node.create_subscription(DiagnosticArray, "/diagnostics", keep("diag"), 10)
node.create_subscription(MarkerArray, "/knee/surfaces", keep("surfaces"), latched)


def flexion(t):
    return 0.3 + 0.2 * math.sin(math.pi * t)


t0 = time.time()
nxt = t0
sent = []  # (wall time, flexion) of every published sample
while time.time() - t0 < seconds:
    now = time.time()
    if now >= nxt:
        stamp = node.get_clock().now().to_msg()
        phi = flexion(now - t0)
        w_flex.publish(Float64(data=phi))
        load = WrenchStamped()
        load.header.stamp = stamp
        load.header.frame_id = "tibia"
        load.wrench.force.y = -800.0
        w_load.publish(load)
        sent.append((now, phi))
        nxt = max(nxt + 0.01, now + 0.005)
    rclpy.spin_once(node, timeout_sec=0.002)

out = {"counts": {k: len(v) for k, v in got.items()}}

# The node on wall time has no /clock endpoint of any type (ros2-client's spinner, not
# run by the node, would add a builtin_interfaces/msg/Time reader there).
clock_subs = node.get_subscriptions_info_by_topic("/clock")
out["clock_subscriptions"] = [i.topic_type for i in clock_subs]
check(not clock_subs, f"/clock subscriptions without sim time: {out['clock_subscriptions']}")

# Poses: frame, unit quaternion, flexion as the rotation about z, rate, freshness.
poses = [(w, m) for (w, m) in got["pose"] if w > t0 + 3.0]
if check(len(poses) > 20, f"poses after 3 s: {len(poses)}"):
    w, m = poses[-1]
    check(m.header.frame_id == "tibia", f"pose frame {m.header.frame_id}")
    q = m.pose.orientation
    check(abs(q.x * q.x + q.y * q.y + q.z * q.z + q.w * q.w - 1.0) < 1e-6, "unit quaternion")
    span = poses[-1][0] - poses[0][0]
    rate = (len(poses) - 1) / span if span > 0 else 0.0
    out["pose_rate_hz"] = rate
    check(rate > 100.0, f"pose rate {rate:.1f} Hz (publish_rate 200)")
    ages = [w - stamp_s(m.header) for (w, m) in poses]
    out["pose_age_p50_s"] = statistics.median(ages)
    check(statistics.median(ages) < 0.5, f"pose age p50 {statistics.median(ages):.3f} s")
    # flexion: rotation about z of the pose against the flexion sent at its stamp
    errs = []
    for w, m in poses[::10]:
        q = m.pose.orientation
        ang = 2.0 * math.atan2(q.z, q.w)
        ts = stamp_s(m.header)
        phi = flexion(ts - t0)
        errs.append(abs(ang - phi))
    out["flexion_error_rad_max"] = max(errs)
    # the femur pose's flexion is the prescribed one up to ab/adduction and IE coupling
    check(max(errs) < 0.05, f"pose flexion vs the published flexion: {max(errs):.4f} rad")
    ys = [m.pose.position.y for _, m in poses]
    out["femur_y_m"] = [min(ys), max(ys)]
check(len(got["twist"]) > 20, f"twists {len(got['twist'])}")

# The pressure cloud: fields, frame, positive pressures under an 800 N load.
if check(got["pressure"], "no contact pressure cloud"):
    pc = got["pressure"][-1][1]
    names = [f.name for f in pc.fields]
    check({"x", "y", "z", "pressure", "condyle"} <= set(names), f"cloud fields {names}")
    check(pc.header.frame_id == "tibia", f"cloud frame {pc.header.frame_id}")
    check(pc.width * pc.height > 10, f"cloud points {pc.width * pc.height}")
    out["pressure_points"] = pc.width * pc.height
if check(got["friction"], "no friction"):
    f = got["friction"][-1][1]
    check(f.header.frame_id == "tibia", f"friction frame {f.header.frame_id}")
if check(got["surfaces"], "no implant surfaces (transient-local)"):
    ma = got["surfaces"][-1][1]
    check([m.type for m in ma.markers] == [11, 11], "surfaces are two TRIANGLE_LISTs")
    out["surface_points"] = [len(m.points) for m in ma.markers]
if check(got["diag"], "no diagnostics"):
    names = {s.name for _, d in got["diag"] for s in d.status}
    check({"knee_sim: real-time", "knee_sim: inputs", "knee_sim: state"} <= names,
          f"diagnostics {names}")

# Parameters through rclpy's own client.
events = []
node.create_subscription(ParameterEvent, "/parameter_events", events.append, 1000)
client = AsyncParameterClient(node, "knee_sim")
if check(client.wait_for_services(timeout_sec=10.0), "parameter services not found"):
    def done(fut, what, timeout=5.0):
        t = time.time()
        while not fut.done() and time.time() - t < timeout:
            rclpy.spin_once(node, timeout_sec=0.01)
        if not check(fut.done(), f"{what}: no reply within {timeout} s"):
            return None
        out.setdefault("param_reply_s", {})[what] = time.time() - t
        return fut.result()

    r = done(client.list_parameters([], 0), "list")
    if r is not None:
        out["parameters"] = len(r.result.names)
        check("friction.mu_c" in r.result.names, "friction.mu_c not listed")
    r = done(client.get_parameters(["friction.mu_c", "publish_rate"]), "get")
    if r is not None and check(len(r.values) == 2, "get: two values"):
        check(r.values[1].double_value == 200.0, f"publish_rate {r.values[1]}")
    r = done(client.set_parameters([Parameter("friction.mu_c", value=0.08)]), "set")
    if r is not None:
        check(r.results[0].successful, f"set friction.mu_c: {r.results[0].reason}")
    r = done(client.get_parameters(["friction.mu_c"]), "get after set")
    if r is not None:
        check(abs(r.values[0].double_value - 0.08) < 1e-12, f"mu_c after set {r.values[0]}")
    r = done(client.set_parameters([Parameter("friction.mu_c", value=-1.0)]), "set refused")
    if r is not None:
        res = r.results[0]
        check(not res.successful and "friction.mu_c" in res.reason,
              f"a negative mu_c must be refused with the key named: {res.reason!r}")
    # an integer for a double parameter (`ros2 param set /knee_sim pressure_rate 40`)
    # is taken as that double, and stays a double
    r = done(client.set_parameters([Parameter("pressure_rate", value=40)]), "set integer")
    if r is not None:
        check(r.results[0].successful, f"set pressure_rate 40: {r.results[0].reason}")
    r = done(client.get_parameters(["pressure_rate"]), "get after integer set")
    if r is not None:
        v = r.values[0]
        check(v.type == ParameterType.PARAMETER_DOUBLE and v.double_value == 40.0,
              f"pressure_rate after an integer set: {v}")
    r = done(client.get_parameter_types(["friction.mu_c", "friction.model", "nope"]), "types")
    if r is not None:
        check(list(r.types) == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_STRING,
                                ParameterType.PARAMETER_NOT_SET], f"types {list(r.types)}")
    # atomically: a refused member leaves the other unapplied
    r = done(client.set_parameters_atomically([Parameter("friction.mu_c", value=0.09),
                                                Parameter("contact.mesh_size", value=0.002)]),
             "atomic refused")
    if r is not None:
        check(not r.result.successful and "contact.mesh_size" in r.result.reason,
              f"atomic with a start-up-only member: {r.result}")
    r = done(client.get_parameters(["friction.mu_c"]), "get after refused atomic")
    if r is not None:
        check(abs(r.values[0].double_value - 0.08) < 1e-12,
              f"mu_c after a refused atomic set {r.values[0]}")
    r = done(client.describe_parameters(["publish_rate", "contact.mesh_size", "friction.mu_c",
                                         "friction.model"]), "describe")
    if r is not None and check(len(r.descriptors) == 4, "describe: four descriptors"):
        d = {x.name: x for x in r.descriptors}
        rate, mesh, mu, model = (d.get(k) for k in ("publish_rate", "contact.mesh_size",
                                                   "friction.mu_c", "friction.model"))
        out["describe"] = {x.name: {"description": x.description, "read_only": x.read_only,
                                    "range": [[f.from_value, f.to_value]
                                              for f in x.floating_point_range],
                                    "constraints": x.additional_constraints}
                           for x in r.descriptors}
        check(rate is not None and rate.description.startswith("Hz")
              and not rate.read_only
              and [(f.from_value, f.to_value) for f in rate.floating_point_range]
              == [(0.1, 10000.0)], f"publish_rate descriptor {rate}")
        check(mesh is not None and mesh.read_only and "m," in mesh.description
              and len(mesh.floating_point_range) == 1
              and mesh.type == ParameterType.PARAMETER_DOUBLE, f"mesh_size descriptor {mesh}")
        check(mu is not None and not mu.read_only and "Coulomb" in mu.description,
              f"mu_c descriptor {mu}")
        check(model is not None and "A1" in model.description, f"model descriptor {model}")
    t = time.time()
    while time.time() - t < 2.0 and not any(
            p.name == "friction.mu_c" for e in events for p in e.changed_parameters):
        rclpy.spin_once(node, timeout_sec=0.05)
    changed = [p.value.double_value for e in events for p in e.changed_parameters
               if p.name == "friction.mu_c" and e.node == "/knee_sim"]
    check(0.08 in changed, f"/parameter_events: friction.mu_c changes {changed}")
    rates = [(p.value.type, p.value.double_value) for e in events for p in e.changed_parameters
             if p.name == "pressure_rate" and e.node == "/knee_sim"]
    check((ParameterType.PARAMETER_DOUBLE, 40.0) in rates,
          f"/parameter_events: pressure_rate changes {rates}")

out["failures"] = failures
print(json.dumps(out))
node.destroy_node()
rclpy.shutdown()
sys.exit(1 if failures else 0)
