"""A third-party DDS peer of the knee_sim node: Eclipse Cyclone DDS (Python binding).

    node_peer.py SCENARIO DOMAIN_ID

It publishes flexion and load like a musculoskeletal model would, subscribes to every
output of the node, and checks types (a wrong DDS type name never matches), frames,
units, rates and physics-facing behaviour. The node under test runs the spring-mass
TEST DOUBLE (tests/common/mock_physics.rs): rest position y0 = 0.02 m, stiffness
k = 1e6 N/m, orientation R_z(flexion), friction = (-mu_c * |F_contact_y|, 0, 0),
one "gait cycle" per second of simulation time.

Scenarios: `main` (every output, rates, load step), `faults` (bad inputs, divergence,
input timeout). Exit status 0 when every check passes; the failures are printed.
Runs only inside a loopback-only network namespace: it checks first (loopback_only.py).
"""

import json
import math
import sys
import time

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
from cyclonedds.core import Policy, Qos
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

from node_types import (
    ContactState, DiagnosticArray, Float64, Header, Log, MarkerArray, PointCloud2,
    PoseStamped, TFMessage, Time, TruncatedWrenchStamped, TwistStamped, Vector3,
    WearState, Wrench, WrenchStamped, cloud_fields, stamp_s,
)

RELIABLE = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.Volatile,
    Policy.History.KeepLast(10),
)
LATCHED = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1),
)
# rclpy's qos_profile_sensor_data: best-effort, volatile, keep-last 5
SENSOR_DATA = Qos(
    Policy.Reliability.BestEffort,
    Policy.Durability.Volatile,
    Policy.History.KeepLast(5),
)
ROSOUT = Qos(
    Policy.Reliability.Reliable(duration(milliseconds=100)),
    Policy.Durability.TransientLocal,
    Policy.History.KeepLast(1000),
)

K = 1.0e6
Y0 = 0.02
MU_C = 0.065
failures = []


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


def flexion(t):
    """The prescribed flexion [rad] at peer time t [s] and its rate [rad/s]."""
    return 0.3 + 0.2 * math.sin(math.pi * t), 0.2 * math.pi * math.cos(math.pi * t)


class Peer:
    def __init__(self, domain, input_qos=None):
        self.domain = domain
        self.dp = DomainParticipant(domain)
        self.readers = {}
        self.got = {}
        q = input_qos or RELIABLE
        self.w_flex = DataWriter(self.dp, Topic(self.dp, "rt/knee/flexion_angle", Float64), qos=q)
        self.w_load = DataWriter(self.dp, Topic(self.dp, "rt/knee/femur_load", WrenchStamped), qos=q)

    def reader(self, key, topic, ty, qos=RELIABLE):
        self.readers[key] = DataReader(self.dp, Topic(self.dp, topic, ty), qos=qos)
        self.got.setdefault(key, [])

    def poll(self):
        now = time.time()
        for k, r in self.readers.items():
            for s in r.take(N=500):
                if type(s).__name__ == "InvalidSample":  # a writer went away
                    continue
                self.got[k].append((now, s))

    def publish(self, t0, fy=-500.0, fx=0.0, phi=None, moment=(0.0, 0.0, 0.0)):
        ns = time.time_ns()
        p = flexion(ns * 1e-9 - t0)[0] if phi is None else phi
        # Source timestamp = the instant the value belongs to (the node's sample time),
        # not whenever this process gets to write it on a loaded machine.
        self.w_flex.write(Float64(data=p), timestamp=ns)
        self.w_load.write(WrenchStamped(
            header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="tibia"),
            wrench=Wrench(force=Vector3(x=fx, y=fy, z=0.0), torque=Vector3(*moment)),
        ))

    def run(self, seconds, t0, load_of_t, rate=100.0, silent=None):
        """Publish at `rate` for `seconds` while polling readers."""
        end = time.time() + seconds
        nxt = time.time()
        while time.time() < end:
            if time.time() >= nxt:
                t = time.time() - t0
                if silent is None or not (silent[0] <= t < silent[1]):
                    self.publish(t0, **load_of_t(t))
                # Never catch up in a burst: a late sample shifts the schedule.
                nxt = max(nxt + 1.0 / rate, time.time() + 0.5 / rate)
            self.poll()
            time.sleep(0.0005)


def rate_in(samples, w0, w1):
    n = sum(1 for (w, _) in samples if w0 <= w < w1)
    return n / (w1 - w0)


def statuses(diag_samples):
    out = []
    for w, d in diag_samples:
        for s in d.status:
            out.append((w, s, {kv.key: kv.value for kv in s.values}))
    return out


def main_scenario(peer):
    for key, topic, ty in [
        ("pose", "rt/knee/femur_pose", PoseStamped),
        ("tf", "rt/tf", TFMessage),
        ("twist", "rt/knee/femur_twist", TwistStamped),
        ("cloud", "rt/knee/contact_pressure", PointCloud2),
        ("contact", "rt/knee/contact", ContactState),
        ("friction", "rt/knee/friction", WrenchStamped),
        ("wear", "rt/knee/wear", WearState),
        ("diag", "rt/diagnostics", DiagnosticArray),
    ]:
        peer.reader(key, topic, ty)
    time.sleep(0.5)  # discovery
    t0 = time.time()
    t_step = 1.5
    peer.run(3.5, t0, lambda t: {"fy": -500.0 if t < t_step else -1500.0})
    # Late joiners of the transient-local topics get the last sample.
    peer.reader("wear_map", "rt/knee/wear_map", PointCloud2, LATCHED)
    peer.reader("surfaces", "rt/knee/surfaces", MarkerArray, LATCHED)
    end = time.time() + 1.5
    while time.time() < end and (not peer.got["wear_map"] or not peer.got["surfaces"]):
        peer.poll()
        time.sleep(0.01)
    g = peer.got
    report = {k: len(v) for k, v in g.items()}

    # Pose: frame, rate, unit quaternion, flexion as rotation about z, load step.
    poses = [(w, s) for (w, s) in g["pose"]]
    if check(len(poses) > 100, f"pose: only {len(poses)} messages"):
        check(all(s.header.frame_id == "tibia" for _, s in poses), "pose frame_id != tibia")
        r = rate_in(poses, t0 + 1.0, t0 + 3.0)
        report["pose_rate_hz"] = r
        check(160 <= r <= 240, f"pose rate {r:.1f} Hz not within 20 % of 200 Hz")
        st = sorted(stamp_s(s.header) for _, s in poses)
        dts = sorted(b - a for a, b in zip(st, st[1:]))
        med = dts[len(dts) // 2]
        report["pose_stamp_step_s"] = med
        check(abs(med - 0.005) < 1e-4, f"pose stamps {med} s apart, expected 1/200 s")
        errs = []
        for _, s in poses:
            q = s.pose.orientation
            check(abs(q.x**2 + q.y**2 + q.z**2 + q.w**2 - 1) < 1e-9, "pose quaternion not unit")
            ang = 2 * math.atan2(q.z, q.w)
            t = stamp_s(s.header) - t0
            if 0.3 < t < 3.3:
                errs.append(abs(ang - flexion(t)[0]))
        report["flexion_max_error_rad"] = max(errs) if errs else None
        check(errs and max(errs) < 0.02, f"orientation differs from the published flexion by {max(errs or [9]):.4f} rad")
        ts = t0 + t_step
        before = [s.pose.position.y for _, s in poses if ts - 0.6 < stamp_s(s.header) < ts - 0.05]
        after = [s.pose.position.y for _, s in poses if ts + 0.3 < stamp_s(s.header) < ts + 1.5]
        if check(before and after, "no poses around the load step"):
            yb = sum(before) / len(before)
            ya = sum(after) / len(after)
            report["y_before_m"], report["y_after_m"] = yb, ya
            # Static spring: y = y0 + Fy/k -> -500 N: 0.0195 m, -1500 N: 0.0185 m.
            check(abs(yb - (Y0 - 500 / K)) < 5e-5, f"y before the step {yb} m, expected {Y0 - 500 / K}")
            check(abs(ya - (Y0 - 1500 / K)) < 5e-5, f"y after the step {ya} m, expected {Y0 - 1500 / K}")
            check(ya < yb, "the femur did not move down (-y) under the larger compressive load")

    # TF: tibia -> femur, same translation as the pose of the same stamp.
    by_stamp = {(s.header.stamp.sec, s.header.stamp.nanosec): s for _, s in poses}
    n_match = 0
    for _, m in g["tf"]:
        check(len(m.transforms) == 1, "tf: expected one transform")
        tr = m.transforms[0]
        check(tr.header.frame_id == "tibia" and tr.child_frame_id == "femur", "tf frames")
        p = by_stamp.get((tr.header.stamp.sec, tr.header.stamp.nanosec))
        if p is not None:
            n_match += 1
            check(abs(p.pose.position.y - tr.transform.translation.y) < 1e-12, "tf != pose")
    check(n_match > 100, f"tf: only {n_match} transforms matched a pose stamp")
    r = rate_in(g["tf"], t0 + 1.0, t0 + 3.0)
    check(160 <= r <= 240, f"tf rate {r:.1f} Hz")

    # Twist: angular velocity about z is the flexion rate [rad/s].
    errs = []
    for _, s in g["twist"]:
        check(s.header.frame_id == "tibia", "twist frame")
        t = stamp_s(s.header) - t0
        if 0.3 < t < 3.3:
            errs.append(abs(s.twist.angular.z - flexion(t)[1]))
    check(errs and max(errs) < 0.08, f"twist angular.z vs flexion rate: max error {max(errs or [9]):.4f} rad/s")
    r = rate_in(g["twist"], t0 + 1.0, t0 + 3.0)
    check(160 <= r <= 240, f"twist rate {r:.1f} Hz")

    # Contact and friction at pressure_rate (50 Hz); contact balances the load.
    r = rate_in(g["contact"], t0 + 1.0, t0 + 3.0)
    report["contact_rate_hz"] = r
    check(40 <= r <= 60, f"contact rate {r:.1f} Hz not within 20 % of 50 Hz")
    late = [s for _, s in g["contact"] if stamp_s(s.header) > t0 + t_step + 0.3]
    if check(late, "no contact after the step"):
        fy = late[-1].medial.force.y + late[-1].lateral.force.y
        report["contact_fy_n"] = fy
        check(abs(fy - 1500.0) < 20.0, f"contact force y {fy} N does not balance the 1500 N load")
        check(late[-1].medial.node_count == 4 and late[-1].medial.area > 0, "condyle fields")
        fr = [s for _, s in g["friction"] if stamp_s(s.header) > t0 + t_step + 0.3]
        if check(fr, "no friction after the step"):
            check(fr[-1].header.frame_id == "tibia", "friction frame")
            check(abs(fr[-1].wrench.force.x + MU_C * 1500.0) < 3.0,
                  f"friction force x {fr[-1].wrench.force.x} N, expected {-MU_C * 1500}")
    r = rate_in(g["friction"], t0 + 1.0, t0 + 3.0)
    check(40 <= r <= 60, f"friction rate {r:.1f} Hz")

    # Pressure cloud: the interface's fields and types.
    r = rate_in(g["cloud"], t0 + 1.0, t0 + 3.0)
    check(40 <= r <= 60, f"contact_pressure rate {r:.1f} Hz")
    if check(g["cloud"], "no contact_pressure"):
        c = g["cloud"][-1][1]
        types = {f.name: f.datatype for f in c.fields}
        check(types == {"x": 7, "y": 7, "z": 7, "pressure": 7, "condyle": 2},
              f"contact_pressure fields {types}")
        v = cloud_fields(c)
        check(c.width == 8 and set(v["condyle"]) == {0, 1}, "condyle values")
        check(all(p > 0 for p in v["pressure"]), "pressures must be positive [Pa]")
        check(c.header.frame_id == "tibia", "cloud frame")

    # Wear once per simulated cycle; the wear map is latched.
    cyc = [s.cycles for _, s in g["wear"]]
    report["wear_cycles"] = cyc
    check(len(cyc) >= 2 and cyc == sorted(cyc) and cyc[-1] >= 2, f"wear cycles {cyc}")
    if check(g["wear_map"], "late joiner got no wear_map (transient-local)"):
        m = g["wear_map"][-1][1]
        v = cloud_fields(m)
        check({"x", "y", "z", "wear", "creep"} <= set(v), f"wear_map fields {list(v)}")
        check(cyc and abs(v["wear"][1] - 2e-9 * cyc[-1]) < 1e-12, "wear_map is not the latest cycle")
    if check(g["surfaces"], "late joiner got no surfaces (transient-local)"):
        ma = g["surfaces"][-1][1]
        check([m.type for m in ma.markers] == [11, 11], "surface markers are TRIANGLE_LISTs")
        check([m.header.frame_id for m in ma.markers] == ["tibia", "femur"], "surface frames")
        check(len(ma.markers[1].points) == 6, "triangle points")

    # Diagnostics: real-time factor near 1, the documented statuses and keys.
    sts = statuses(g["diag"])
    names = {s.name for _, s, _ in sts}
    check({"knee_sim: real-time", "knee_sim: inputs", "knee_sim: state"} <= names, f"diagnostic names {names}")
    rt = [(w, s, v) for (w, s, v) in sts if s.name == "knee_sim: real-time" and w > t0 + 1.5]
    if check(rt, "no real-time diagnostics"):
        rtf = float(rt[-1][2]["real_time_factor"])
        report["real_time_factor"] = rtf
        check(0.8 < rtf < 1.2, f"real_time_factor {rtf}")
        # The test double keeps up, so the status is OK, except that this VM stalls
        # whole processes for up to ~0.1 s now and then (the node_latency bench
        # measures it): a WARN for a real backlog in one period is then correct. No
        # ERROR, and OK in most periods.
        levels = [s.level for (_, s, _) in rt]
        worst = max(rt, key=lambda x: x[1].level)
        check(max(levels) < 2, f"real-time level {worst[1].level}: {worst[1].message}")
        check(2 * levels.count(0) >= len(levels), f"real-time levels {levels}: {worst[1].message}")
        for k in ["step_size_s", "rejected_steps", "lag_s", "overruns"]:
            check(k in rt[-1][2], f"diagnostics key {k}")
    ins = [v for (w, s, v) in sts if s.name == "knee_sim: inputs"]
    check(ins and "input_age_s" in ins[-1] and float(ins[-1]["input_age_s"]) < 0.1, "input age")
    return report


def faults_scenario(peer):
    for key, topic, ty, q in [
        ("pose", "rt/knee/femur_pose", PoseStamped, RELIABLE),
        ("diag", "rt/diagnostics", DiagnosticArray, RELIABLE),
        ("rosout", "rt/rosout", Log, ROSOUT),
    ]:
        peer.reader(key, topic, ty, q)
    time.sleep(0.5)
    t0 = time.time()
    normal = lambda t: {"fy": -500.0}
    peer.run(1.0, t0, normal)
    # Bad inputs: 3 flexions, 3 loads, between good samples.
    for bad in [dict(phi=float("nan")), dict(phi=3.0), dict(phi=-1.0)]:
        peer.w_flex.write(Float64(data=bad["phi"]))
        peer.run(0.02, t0, normal)
    # A flood of flexion jumps, 2 rad and 0 rad every 10 ms (hundreds of rad/s): dropped
    # as jumps, so the physics is not driven into divergence by them.
    for i in range(20):
        peer.publish(t0, phi=2.0 if i % 2 == 0 else 0.0)
        peer.run(0.01, t0, normal, rate=1.0)
    peer.run(0.05, t0, normal)
    for fy, fx, m in [(float("nan"), 0.0, 0.0), (-30000.0, 0.0, 0.0), (-500.0, 0.0, 5000.0)]:
        ns = time.time_ns()
        peer.w_load.write(WrenchStamped(
            header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="tibia"),
            wrench=Wrench(force=Vector3(x=fx, y=fy, z=0.0), torque=Vector3(x=m, y=0.0, z=0.0))))
        peer.run(0.02, t0, normal)
    # A valid load in another frame: dropped, not used as if it were in `tibia`.
    ns = time.time_ns()
    peer.w_load.write(WrenchStamped(
        header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="world"),
        wrench=Wrench(force=Vector3(x=0.0, y=-500.0, z=0.0), torque=Vector3(x=0.0, y=0.0, z=0.0))))
    peer.run(0.02, t0, normal)
    # A load whose payload ends after its header (a truncated CDR payload), from a
    # second participant: one participant cannot have the topic with two types.
    dp2 = DomainParticipant(peer.domain)
    w_trunc = DataWriter(dp2, Topic(dp2, "rt/knee/femur_load", TruncatedWrenchStamped), qos=RELIABLE)
    time.sleep(0.5)
    ns = time.time_ns()
    w_trunc.write(TruncatedWrenchStamped(
        header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="tibia")))
    peer.run(0.3, t0, normal)
    # A valid load stamped on another time base (a bag's 1970 stamps on a wall clock).
    peer.w_load.write(WrenchStamped(
        header=Header(stamp=Time(sec=5, nanosec=0), frame_id="tibia"),
        wrench=Wrench(force=Vector3(x=0.0, y=-500.0, z=0.0), torque=Vector3(x=0.0, y=0.0, z=0.0))))
    peer.run(0.3, t0, normal)
    # A valid but (for the test double) diverging load.
    peer.run(0.05, t0, lambda t: {"fy": -500.0, "fx": 9500.0}, rate=100.0)
    peer.run(0.45, t0, normal)
    # Silence longer than input_timeout (0.3 s), then inputs again. The rate is taken
    # over 1.2 s of it, so one of this VM's ~0.1 s stalls costs under 10 %.
    t_sil = time.time() - t0
    peer.run(1.6, t0, normal, silent=(t_sil, t_sil + 1.6))
    t_back = time.time() - t0
    peer.run(1.2, t0, normal)
    # A load stamped an hour ahead (off the clock: dropped, counted, logged), then one
    # 10 s ahead (held) followed by loads on the clock: the held one is cleared, and the
    # log says it was stamped ahead, not that the clock went back.
    for ahead in (3600.0, 10.0):
        ns = time.time_ns() + int(ahead * 1e9)
        peer.w_load.write(WrenchStamped(
            header=Header(stamp=Time(sec=ns // 10**9, nanosec=ns % 10**9), frame_id="tibia"),
            wrench=Wrench(force=Vector3(x=0.0, y=-500.0, z=0.0), torque=Vector3(x=0.0, y=0.0, z=0.0))))
        peer.run(0.6, t0, normal)
    peer.run(0.6, t0, normal)
    end = time.time() + 0.3
    while time.time() < end:
        peer.poll()
        time.sleep(0.01)
    g = peer.got
    report = {k: len(v) for k, v in g.items()}
    sts = statuses(g["diag"])
    ins = [(w, s, v) for (w, s, v) in sts if s.name == "knee_sim: inputs"]
    if check(ins, "no inputs diagnostics"):
        last = ins[-1][2]
        report["dropped"] = {k: last[k] for k in last if k.startswith("dropped")}
        check(int(last["dropped_not_finite"]) == 2, f"dropped_not_finite {last['dropped_not_finite']}")
        check(int(last["dropped_flexion_range"]) == 2, f"dropped_flexion_range {last['dropped_flexion_range']}")
        check(int(last.get("dropped_flexion_jump", -1)) >= 10,
              f"dropped_flexion_jump {last.get('dropped_flexion_jump')} (20 jumps sent)")
        check(int(last["dropped_absurd_force"]) == 1, "dropped_absurd_force")
        check(int(last["dropped_absurd_moment"]) == 1, "dropped_absurd_moment")
        check(int(last["dropped_off_clock"]) == 2, f"dropped_off_clock {last['dropped_off_clock']} (5 s and +1 h stamps)")
        check(int(last["dropped_stale"]) == 0, f"dropped_stale {last['dropped_stale']}")
        check(int(last.get("dropped_undecodable", -1)) == 1,
              f"dropped_undecodable {last.get('dropped_undecodable')}")
        check(any(s.level == 1 and "dropped" in s.message for _, s, _ in ins), "no WARN for dropped inputs")
        check(any(s.level == 1 and "holding" in s.message for _, s, _ in ins), "no WARN for the input timeout")
    state = [(w, s, v) for (w, s, v) in sts if s.name == "knee_sim: state"]
    check(any(s.level == 2 and int(v["divergences"]) >= 1 for _, s, v in state), "no ERROR state after the divergence")
    # ERROR is said at the divergence; seconds later, running again, it is not
    if check(state, "no state diagnostics"):
        w_last, s_last, _ = state[-1]
        check(s_last.level != 2, f"state still ERROR {w_last - t0:.1f} s into the run: {s_last.message}")
    logs = [s for _, s in g["rosout"]]
    report["rosout"] = [(s.level, s.msg[:80]) for s in logs][:12]
    check(any(s.level == 30 and "dropped" in s.msg for s in logs), "no rosout WARN about a dropped input")
    check(any(s.level == 30 and "away from the node's clock" in s.msg and "use_sim_time:=true" in s.msg
              for s in logs), "no rosout WARN naming the off-clock stamp and use_sim_time")
    check(any(s.level == 40 and "diverged" in s.msg for s in logs), "no rosout ERROR about the divergence")
    check(any(s.level == 30 and "holding" in s.msg for s in logs), "no rosout WARN about holding the input")
    check(all(s.name == "knee_sim" for s in logs), "rosout logger name")
    off = [s for s in logs if s.level == 30 and "away from the node's clock" in s.msg]
    check(len(off) >= 2, f"off-clock WARNs {len(off)}: the +1 h stamp must be logged too")
    check(any(s.level == 30 and "ahead of the clock" in s.msg and "went back" not in s.msg
              for s in logs), "no rosout WARN naming the load stamped 10 s ahead")
    check(not any("went back" in s.msg for s in logs), "a load stamped ahead logged as the clock going back")
    sites = {(s.file, s.line) for s in logs}
    report["rosout_sites"] = sorted(f"{f}:{n}" for f, n in sites)
    check(len(sites) >= 3 and not any(f.endswith("log.rs") for f, _ in sites),
          f"rosout records name the logging call's file and line: {sorted(sites)}")
    # The node kept serving: poses through the silence and after everything.
    poses = g["pose"]
    r_sil = rate_in(poses, t0 + t_sil + 0.35, t0 + t_sil + 1.55)
    r_end = rate_in(poses, t0 + t_back + 0.2, t0 + t_back + 1.1)
    report["pose_rate_silence"], report["pose_rate_end"] = r_sil, r_end
    check(r_sil > 150, f"pose rate during the input timeout {r_sil:.1f} Hz (the node must hold and go on)")
    check(r_end > 150, f"pose rate after the faults {r_end:.1f} Hz")
    ys = [s.pose.position.y for w, s in poses if w > t0 + t_back + 0.5]
    check(ys and abs(ys[-1] - (Y0 - 500 / K)) < 5e-5, "pose not back at the -500 N equilibrium after the reset")
    return report


if __name__ == "__main__":
    scenario, domain = sys.argv[1], int(sys.argv[2])
    # "best_effort": the inputs come from best-effort writers (qos_profile_sensor_data)
    peer = Peer(domain, SENSOR_DATA if sys.argv[3:4] == ["best_effort"] else None)
    rep = {"main": main_scenario, "faults": faults_scenario}[scenario](peer)
    print(json.dumps(rep, default=str))
    for f in failures:
        print("FAIL:", f)
    sys.exit(1 if failures else 0)
