"""A client of the node's rcl_interfaces parameter services written on Cyclone DDS's
Python binding: requests and replies framed in the "Enhanced" RPC-over-DDS mapping (the
request is the whole payload; the reply names its request by the DDS sample identity),
the framing of rmw_fastrtps, ROS 2's default RMW. (rmw_cyclonedds puts a 16-byte header
before the request instead; the node's ros2-client servers do not read that framing.)

Lists the parameters, gets one, sets a run-time one and a fixed one, and reads back.
Prints a JSON report; exit status 1 on any failed check.

usage: node_param_peer.py DOMAIN NODE_NAME
"""

import json
import sys
import time

import loopback_only  # noqa: F401  (first: refuses outside a loopback-only namespace)
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic

from node_peer import RELIABLE as QOS
from node_types import (
    DOUBLE, NOT_SET, STRING, GetReq, GetResp, ListReq, ListResp, Parameter,
    ParameterValue, SetReq, SetResp,
)

domain, node = int(sys.argv[1]), sys.argv[2]


dp = DomainParticipant(domain)
services = {}
for name, req, resp in [
    ("list_parameters", ListReq, ListResp),
    ("get_parameters", GetReq, GetResp),
    ("set_parameters", SetReq, SetResp),
]:
    w = DataWriter(dp, Topic(dp, f"rq/{node}/{name}Request", req), qos=QOS)
    r = DataReader(dp, Topic(dp, f"rr/{node}/{name}Reply", resp), qos=QOS)
    services[name] = (w, r)
# Both directions discovered before the first call (replies to an undiscovered reader
# are lost: the node's server does not wait for it).
time.sleep(2.0)

failures = []
report = {}


def check(cond, what):
    if not cond:
        failures.append(what)
    return cond


def call(name, request, timeout=10.0):
    w, r = services[name]
    w.write(request)
    end = time.time() + timeout
    while time.time() < end:
        got = r.take()
        if got:
            return got[0]
        time.sleep(0.02)
    failures.append(f"{name}: no reply within {timeout} s")
    return None


listed = call("list_parameters", ListReq())
if listed:
    names = listed.result.names
    report["listed"] = len(names)
    check(len(names) >= 100, f"only {len(names)} parameters listed")
    for n in ["friction.mu_c", "friction.model", "publish_rate", "contact.mesh_size", "use_sim_time"]:
        check(n in names, f"{n} not listed")

got = call("get_parameters", GetReq(names=["friction.mu_c", "friction.model", "no.such"]))
if got and check(len(got.values) == 3, f"{len(got.values)} values for 3 names"):
    mu, model, missing = got.values
    report["friction.mu_c"] = mu.double_value
    check(mu.type == DOUBLE and 0.0 < mu.double_value < 2.0, f"friction.mu_c: {mu}")
    check(model.type == STRING and model.string_value != "", f"friction.model: {model}")
    check(missing.type == NOT_SET, f"unknown name: {missing}")


def set_one(name, value):
    res = call("set_parameters", SetReq(parameters=[Parameter(name=name, value=value)]))
    return res.results[0] if res and check(len(res.results) == 1, "one result") else None


ok = set_one("publish_rate", ParameterValue(type=DOUBLE, double_value=100.0))
if ok:
    report["set publish_rate"] = [ok.successful, ok.reason]
    check(ok.successful, f"publish_rate := 100 refused: {ok.reason}")
no = set_one("contact.mesh_size", ParameterValue(type=DOUBLE, double_value=0.001))
if no:
    report["set contact.mesh_size"] = [no.successful, no.reason]
    check(not no.successful and no.reason, "contact.mesh_size changed at run time, or no reason given")
back = call("get_parameters", GetReq(names=["publish_rate", "contact.mesh_size"]))
if back:
    report["read back"] = [v.double_value for v in back.values]
    check(back.values[0].double_value == 100.0, f"publish_rate read back {back.values[0]}")
    check(back.values[1].double_value != 0.001, "contact.mesh_size changed")

report["failures"] = failures
print(json.dumps(report))
sys.exit(1 if failures else 0)
