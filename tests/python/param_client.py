#!/usr/bin/env python3
"""A foreign ROS 2 parameter client for axode_node on Cyclone DDS (PyPI `cyclonedds`, no
ROS installation): the rcl_interfaces services as `ros2 param` calls them through
rmw_cyclonedds_cpp, on the wire as that RMW puts them:

  DDS topics   rq/<node>/<service>Request, rr/<node>/<service>Reply
  type names   rcl_interfaces::srv::dds_::GetParameters_Request_ / ..._Response_
  payload      uint64 client_guid; int64 sequence_number; then the message fields
               (rmw_cyclonedds's cdds_request_header_t, the same for the reply)
  QoS          reliable, volatile, keep last 10 (rmw_qos_profile_services_default)

plus a subscriber of rt/parameter_events (rcl_interfaces/msg/ParameterEvent, reliable,
volatile, keep last 1000) and a JointState publisher with readers of the node's axes,
markers and twists, to see a parameter take effect. Loopback only.

With `--mapping enhanced` it speaks rmw_fastrtps_cpp's mapping instead (ros2-client's
ServiceMapping::Enhanced, what axode_node uses without RMW_IMPLEMENTATION): the same
topics, type names and QoS, but the payload is the plain message, no header. The request
is identified by the writer GUID and sequence number of its DDS sample, and the reply
names it in the inline QoS parameter PID_RELATED_SAMPLE_IDENTITY, which this client
sends none of and cannot read (the Python binding exposes no inline QoS). So in that
mode a reply is matched to its request by order only: one request outstanding at a
time, the replies already waiting are dropped before it is written, and the next reply
of that service is taken as its answer; a call is sent once (no resend, whose late
reply could be taken for the next call's), and a flood counts replies, not
identities. A reply meant for another client of the same service would be taken too:
run this client alone against the node.

    param_client.py [--node /axode] [--mapping cyclone|enhanced]
                                        then JSON lines on stdin, one JSON line answer each

Commands ({"op": ...}):
  {"op": "wait_services", "timeout": S}      until every service's request writer and
                                             reply reader have matched the node's
  {"op": "call", "service": NAME, "request": {...}, "timeout": S}
        get_parameters / get_parameter_types / describe_parameters: {"names": [...]}
        list_parameters: {"prefixes": [...], "depth": N}
        set_parameters / set_parameters_atomically: {"parameters": [{"name": N, "value": V}]}
        V: {"double": 1.5} {"integer": 3} {"bool": true} {"string": "s"}
           {"string_array": [...]} {"double_array": [...]} {"byte_array": [...]} {"not_set": null}
        answer: {"ok": true, "response": {...}, "sequence_number": n}; a value in a
        response is {"type": T, "value": ...}. A request that only reads is re-sent (new
        sequence number) every 2 s until answered; a set is sent once. Enhanced: every
        call is sent once, "sequence_number" is null.
  {"op": "flood", "service": NAME, "request": {...}, "count": N, "timeout": S}
                                             N requests back to back (no resend), then
                                             wait for every reply: {"answered": n}
  {"op": "events", "count": N, "timeout": S}  the ParameterEvents received so far (at
                                             least N, waiting up to S), then forgets them
  {"op": "watch", "twists": ["a/b", ...]}    also read these ~/twist/<a>/<b> topics
  {"op": "publish_js", "stamp": [sec, nsec], "name": [...], "position": [...],
   "timeout": S, "settle": S,               publish (every 0.2 s) until ~/axes (and the
   "wait_twists": ["a/b", ...]}             twists of wait_twists, watched) carry the
                                             stamp, then read for `settle` s; answer: the
                                             pairs of that axes message, every marker
                                             array and twist stamp received since the
                                             previous publish_js
  {"op": "clock", "stamp": [sec, nsec]}      publish rosgraph_msgs/Clock on /clock (best
                                             effort, keep last 1: rclcpp's ClockQoS)
  {"op": "joint_states", "count": N, "timeout": S}   the stamps of the /joint_states
                                             received since the last call (the node's demo;
                                             at least N, waiting up to S)
  {"op": "quit"}

Every ParameterEvent in an answer carries its "stamp": [sec, nsec].
"""

import json
import os
import random
import sys
import time
import types
from dataclasses import dataclass, field

import cyclone_loopback  # noqa: E402,F401 - before cyclonedds: loopback only

import cyclonedds.idl.annotations as annotate  # noqa: E402
import cyclonedds.idl.types as t  # noqa: E402
from cyclonedds.core import InstanceState, ReadCondition, SampleState, ViewState, WaitSet  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.idl import IdlStruct  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ros_types as R  # noqa: E402


def _m(name):
    return f"rcl_interfaces::msg::dds_::{name}_"


def _s(name):
    return f"rcl_interfaces::srv::dds_::{name}_"


# ---- rcl_interfaces/msg (field order as in the .msg files) ----

@dataclass
@annotate.final
class ParameterValue(IdlStruct, typename=_m("ParameterValue")):
    type: t.uint8 = 0
    bool_value: bool = False
    integer_value: t.int64 = 0
    double_value: t.float64 = 0.0
    string_value: str = ""
    byte_array_value: t.sequence[t.byte] = field(default_factory=list)
    bool_array_value: t.sequence[bool] = field(default_factory=list)
    integer_array_value: t.sequence[t.int64] = field(default_factory=list)
    double_array_value: t.sequence[t.float64] = field(default_factory=list)
    string_array_value: t.sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class Parameter(IdlStruct, typename=_m("Parameter")):
    name: str = ""
    value: ParameterValue = field(default_factory=ParameterValue)


@dataclass
@annotate.final
class SetParametersResult(IdlStruct, typename=_m("SetParametersResult")):
    successful: bool = False
    reason: str = ""


@dataclass
@annotate.final
class FloatingPointRange(IdlStruct, typename=_m("FloatingPointRange")):
    from_value: t.float64 = 0.0
    to_value: t.float64 = 0.0
    step: t.float64 = 0.0


@dataclass
@annotate.final
class IntegerRange(IdlStruct, typename=_m("IntegerRange")):
    from_value: t.int64 = 0
    to_value: t.int64 = 0
    step: t.uint64 = 0


@dataclass
@annotate.final
class ParameterDescriptor(IdlStruct, typename=_m("ParameterDescriptor")):
    name: str = ""
    type: t.uint8 = 0
    description: str = ""
    additional_constraints: str = ""
    read_only: bool = False
    dynamic_typing: bool = False
    floating_point_range: t.sequence[FloatingPointRange, 1] = field(default_factory=list)
    integer_range: t.sequence[IntegerRange, 1] = field(default_factory=list)


@dataclass
@annotate.final
class ListParametersResult(IdlStruct, typename=_m("ListParametersResult")):
    names: t.sequence[str] = field(default_factory=list)
    prefixes: t.sequence[str] = field(default_factory=list)


@dataclass
@annotate.final
class ParameterEvent(IdlStruct, typename=_m("ParameterEvent")):
    stamp: R.Time = field(default_factory=R.Time)
    node: str = ""
    new_parameters: t.sequence[Parameter] = field(default_factory=list)
    changed_parameters: t.sequence[Parameter] = field(default_factory=list)
    deleted_parameters: t.sequence[Parameter] = field(default_factory=list)


# ---- rcl_interfaces/srv: (request fields, response fields) of each service ----

_SERVICE_FIELDS = {
    "get_parameters": ("GetParameters",
                       [("names", t.sequence[str], list)],
                       [("values", t.sequence[ParameterValue], list)]),
    "get_parameter_types": ("GetParameterTypes",
                            [("names", t.sequence[str], list)],
                            [("types", t.sequence[t.uint8], list)]),
    "set_parameters": ("SetParameters",
                       [("parameters", t.sequence[Parameter], list)],
                       [("results", t.sequence[SetParametersResult], list)]),
    "set_parameters_atomically": ("SetParametersAtomically",
                                  [("parameters", t.sequence[Parameter], list)],
                                  [("result", SetParametersResult, SetParametersResult)]),
    "list_parameters": ("ListParameters",
                        [("prefixes", t.sequence[str], list), ("depth", t.uint64, 0)],
                        [("result", ListParametersResult, ListParametersResult)]),
    "describe_parameters": ("DescribeParameters",
                            [("names", t.sequence[str], list)],
                            [("descriptors", t.sequence[ParameterDescriptor], list)]),
}

# rmw_cyclonedds_cpp puts its request header (cdds_request_header_t) first in the payload
# of every request and reply; rmw_fastrtps (ros2-client's Enhanced mapping) keeps the
# request identity outside the payload.
_CYCLONE_HEADER = [("client_guid", t.uint64, 0), ("sequence_number", t.int64, 0)]


def _struct(name, typename, fields):
    """A @final IdlStruct dataclass `name` with DDS type name `typename` and `fields`
    (name, type, default: a value, or a callable giving it)."""
    body = {"__annotations__": {f: ty for f, ty, _ in fields}}
    for f, _, default in fields:
        body[f] = field(default_factory=default) if callable(default) else default
    cls = types.new_class(name, (IdlStruct,), {"typename": typename},
                          lambda ns: ns.update(body))
    return annotate.final(dataclass(cls))


def _services(header, suffix):
    return {
        service: tuple(
            _struct(f"{base}_{part}{suffix}", _s(f"{base}_{part}"), header + fields)
            for part, fields in (("Request", req), ("Response", resp)))
        for service, (base, req, resp) in _SERVICE_FIELDS.items()
    }


SERVICES = _services(_CYCLONE_HEADER, "")
SERVICES_ENHANCED = _services([], "E")
MAPPINGS = {"cyclone": SERVICES, "enhanced": SERVICES_ENHANCED}
READ_ONLY_SERVICES = {"get_parameters", "get_parameter_types", "list_parameters", "describe_parameters"}

# rclcpp's service QoS (keep last 10); /parameter_events and the readers (keep last 1000).
SERVICE_QOS = R.reliable(10)
EVENTS_QOS = R.reliable(1000)
READER_QOS = R.reliable(1000)

# ParameterType constants and the field of ParameterValue each uses.
TYPES = {
    "not_set": (0, None),
    "bool": (1, "bool_value"),
    "integer": (2, "integer_value"),
    "double": (3, "double_value"),
    "string": (4, "string_value"),
    "byte_array": (5, "byte_array_value"),
    "bool_array": (6, "bool_array_value"),
    "integer_array": (7, "integer_array_value"),
    "double_array": (8, "double_array_value"),
    "string_array": (9, "string_array_value"),
}
FIELD_OF_TYPE = {code: f for code, f in TYPES.values()}


def value_from_json(v):
    (kind, x), = v.items()
    code, f = TYPES[kind]
    pv = ParameterValue(type=code)
    if f is not None:
        if kind == "double":
            x = float(x)
        elif kind == "double_array":
            x = [float(e) for e in x]
        setattr(pv, f, x)
    return pv


def value_to_json(pv):
    f = FIELD_OF_TYPE.get(pv.type)
    return {"type": pv.type, "value": None if f is None else to_json(getattr(pv, f))}


def to_json(obj):
    if isinstance(obj, ParameterValue):
        return value_to_json(obj)
    if hasattr(obj, "__dataclass_fields__"):
        return {k: to_json(getattr(obj, k)) for k in obj.__dataclass_fields__}
    if isinstance(obj, (list, tuple)):
        return [to_json(x) for x in obj]
    if isinstance(obj, bytes):
        return list(obj)
    return obj


def request_from_json(req_t, service, body):
    if service in ("set_parameters", "set_parameters_atomically"):
        params = [Parameter(name=p["name"], value=value_from_json(p["value"])) for p in body["parameters"]]
        return req_t(parameters=params)
    if service == "list_parameters":
        return req_t(prefixes=list(body.get("prefixes", [])), depth=int(body.get("depth", 0)))
    return req_t(names=list(body.get("names", [])))


class Client:
    def __init__(self, node, mapping="cyclone"):
        self.mapping = mapping
        self.enhanced = mapping == "enhanced"
        self.types = MAPPINGS[mapping]
        domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
        self.dp = DomainParticipant(domain)
        node = node.rstrip("/")
        self.node = node
        # rmw_cyclonedds puts the client's writer instance id here; any 64-bit value that
        # this client recognises in the replies does.
        self.guid = random.getrandbits(63) | 1
        self.seq = 0
        self.services = {}
        for name, (req_t, resp_t) in self.types.items():
            w = DataWriter(self.dp, Topic(self.dp, f"rq{node}/{name}Request", req_t), qos=SERVICE_QOS)
            r = DataReader(self.dp, Topic(self.dp, f"rr{node}/{name}Reply", resp_t), qos=SERVICE_QOS)
            ws = WaitSet(self.dp)
            ws.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
            self.services[name] = (w, r, ws, req_t, resp_t)
        self.matched = set()
        self.events_reader = DataReader(
            self.dp, Topic(self.dp, "rt/parameter_events", ParameterEvent), qos=EVENTS_QOS)
        self.events_ws = WaitSet(self.dp)
        self.events_ws.attach(
            ReadCondition(self.events_reader, SampleState.Any | ViewState.Any | InstanceState.Any))
        self.events = []
        self.js_writer = DataWriter(self.dp, Topic(self.dp, "rt/joint_states", R.JointState), qos=SERVICE_QOS)
        self.readers = {}
        self.ws = WaitSet(self.dp)
        self._add("axes", f"rt{node}/axes", R.ScrewAxisArray)
        self._add("markers", f"rt{node}/markers", R.MarkerArray)
        self.log = {}  # key -> list of received items since the last publish_js

    def _add(self, key, topic, ty):
        r = DataReader(self.dp, Topic(self.dp, topic, ty), qos=READER_QOS)
        self.ws.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
        self.readers[key] = (r, ty)

    # ---- services ----

    def is_matched(self, name):
        w, r, _, _, _ = self.services[name]
        return bool(w.get_matched_subscriptions()) and bool(r.get_matched_publications())

    def wait_services(self, timeout):
        start = time.monotonic()
        deadline = start + timeout
        while time.monotonic() < deadline:
            missing = [n for n in SERVICES if not self.is_matched(n)]
            if not missing:
                if len(self.matched) < len(SERVICES):
                    # Our side has matched; give the node's side a moment too.
                    time.sleep(0.3)
                    self.matched = set(SERVICES)
                return {"ok": True, "waited": time.monotonic() - start}
            time.sleep(0.05)
        return {"ok": False, "error": f"services not matched: {missing}"}

    def call(self, service, body, timeout):
        w, r, ws, req_t, resp_t = self.services[service]
        deadline = time.monotonic() + timeout
        if service not in self.matched:
            m = self.wait_services(max(0.1, deadline - time.monotonic()))
            if not m["ok"]:
                return m
        req = request_from_json(req_t, service, body)
        if self.enhanced:
            return self.call_enhanced(service, w, r, ws, resp_t, req, deadline, timeout)
        resend = service in READ_ONLY_SERVICES
        while time.monotonic() < deadline:
            self.seq += 1
            seq = self.seq
            req.client_guid = self.guid
            req.sequence_number = seq
            w.write(req)
            retry_at = time.monotonic() + 2.0 if resend else deadline
            while time.monotonic() < min(retry_at, deadline):
                ws.wait(duration(milliseconds=50))
                for s in r.take(N=64):
                    if not isinstance(s, resp_t):
                        continue
                    if s.client_guid == self.guid and s.sequence_number == seq:
                        resp = to_json(s)
                        del resp["client_guid"]
                        del resp["sequence_number"]
                        return {"ok": True, "response": resp, "sequence_number": seq}
        return {"ok": False, "error": f"no reply to {service} within {timeout} s"}

    def call_enhanced(self, service, w, r, ws, resp_t, req, deadline, timeout):
        """Enhanced mapping: the reply's identity (PID_RELATED_SAMPLE_IDENTITY) cannot be
        read here, so the next reply after the request is its answer (see the top)."""
        r.take(N=256)  # late replies of earlier calls
        w.write(req)
        while time.monotonic() < deadline:
            ws.wait(duration(milliseconds=50))
            for s in r.take(N=1):
                if isinstance(s, resp_t):
                    return {"ok": True, "response": to_json(s), "sequence_number": None}
        return {"ok": False, "error": f"no reply to {service} within {timeout} s"}

    def flood(self, service, body, count, timeout):
        """`count` requests back to back, then every reply (bounded)."""
        w, r, ws, req_t, resp_t = self.services[service]
        if service not in self.matched:
            m = self.wait_services(timeout)
            if not m["ok"]:
                return m
        req = request_from_json(req_t, service, body)
        start = time.monotonic()
        if self.enhanced:
            # Replies are counted, not matched (see the top).
            r.take(N=256)
            for _ in range(count):
                w.write(req)
            answered = 0
            deadline = start + timeout
            while answered < count and time.monotonic() < deadline:
                ws.wait(duration(milliseconds=50))
                answered += sum(isinstance(s, resp_t) for s in r.take(N=64))
            return {"ok": answered == count, "answered": answered, "elapsed": time.monotonic() - start}
        pending = set()
        for _ in range(count):
            self.seq += 1
            req.client_guid = self.guid
            req.sequence_number = self.seq
            pending.add(self.seq)
            w.write(req)
        answered = 0
        deadline = start + timeout
        while pending and time.monotonic() < deadline:
            ws.wait(duration(milliseconds=50))
            for s in r.take(N=64):
                if isinstance(s, resp_t) and s.client_guid == self.guid and s.sequence_number in pending:
                    pending.discard(s.sequence_number)
                    answered += 1
        return {"ok": not pending, "answered": answered, "elapsed": time.monotonic() - start}

    # ---- parameter events ----

    def pump_events(self, timeout):
        self.events_ws.wait(duration(microseconds=max(1, int(timeout * 1e6))))
        for e in self.events_reader.take(N=256):
            if isinstance(e, ParameterEvent):
                self.events.append({
                    "stamp": [e.stamp.sec, e.stamp.nanosec],
                    "node": e.node,
                    "new": [{"name": p.name, "value": value_to_json(p.value)} for p in e.new_parameters],
                    "changed": [{"name": p.name, "value": value_to_json(p.value)} for p in e.changed_parameters],
                    "deleted": [{"name": p.name, "value": value_to_json(p.value)} for p in e.deleted_parameters],
                })

    def take_events(self, count, timeout):
        deadline = time.monotonic() + timeout
        self.pump_events(0)
        while len(self.events) < count and time.monotonic() < deadline:
            self.pump_events(0.05)
        out, self.events = self.events, []
        return {"ok": len(out) >= count, "events": out}

    # ---- the clock and the demo's joint states ----

    def publish_clock(self, stamp):
        if not hasattr(self, "clock_writer"):
            self.clock_writer = DataWriter(
                self.dp, Topic(self.dp, "rt/clock", R.Clock), qos=R.best_effort(1))
        self.clock_writer.write(R.Clock(clock=R.Time(sec=stamp[0], nanosec=stamp[1])))
        return {"ok": True}

    def take_joint_states(self, count, timeout):
        if not hasattr(self, "js_reader"):
            self.js_reader = DataReader(
                self.dp, Topic(self.dp, "rt/joint_states", R.JointState), qos=READER_QOS)
            self.js_ws = WaitSet(self.dp)
            self.js_ws.attach(
                ReadCondition(self.js_reader, SampleState.Any | ViewState.Any | InstanceState.Any))
        deadline = time.monotonic() + timeout
        out = []
        while True:
            out += [[m.header.stamp.sec, m.header.stamp.nanosec]
                    for m in self.js_reader.take(N=256) if isinstance(m, R.JointState)]
            left = deadline - time.monotonic()
            if len(out) >= count or left <= 0:
                break
            self.js_ws.wait(duration(microseconds=max(1, int(min(left, 0.05) * 1e6))))
        return {"ok": len(out) >= count, "stamps": out}

    # ---- the node's outputs ----

    def watch(self, twists):
        for pair in twists:
            key = "twist:" + pair
            if key not in self.readers:
                self._add(key, f"rt{self.node}/twist/{pair}", R.TwistStamped)
        return {"ok": True}

    def pump(self, timeout):
        self.ws.wait(duration(microseconds=max(1, int(timeout * 1e6))))
        for key, (r, ty) in self.readers.items():
            for m in r.take(N=256):
                if not isinstance(m, ty):
                    continue
                if key == "axes":
                    item = {"stamp": [m.header.stamp.sec, m.header.stamp.nanosec],
                            "pairs": [f"{a.a}/{a.b}" for a in m.axes]}
                elif key == "markers":
                    item = {"markers": [[x.ns, x.id, x.action] for x in m.markers],
                            "stamps": sorted({(x.header.stamp.sec, x.header.stamp.nanosec) for x in m.markers})}
                else:
                    item = [m.header.stamp.sec, m.header.stamp.nanosec]
                self.log.setdefault(key, []).append(item)

    def publish_js(self, cmd):
        st = list(cmd["stamp"])
        js = R.JointState(
            header=R.Header(stamp=R.Time(sec=st[0], nanosec=st[1]), frame_id=""),
            name=list(cmd["name"]),
            position=[float(x) for x in cmd["position"]],
        )
        deadline = time.monotonic() + cmd.get("timeout", 20)

        need = ["twist:" + pair for pair in cmd.get("wait_twists", [])]

        def answered():
            return any(a["stamp"] == st for a in self.log.get("axes", [])) and all(
                st in self.log.get(k, []) for k in need)

        while not answered() and time.monotonic() < deadline:
            self.js_writer.write(js)
            end = time.monotonic() + 0.2
            while time.monotonic() < end and not answered():
                self.pump(0.02)
        ok = answered()
        end = time.monotonic() + cmd.get("settle", 0.5)
        while time.monotonic() < end:
            self.pump(0.05)
        axes = [a for a in self.log.get("axes", []) if a["stamp"] == st]
        out = {"ok": ok, "axes": axes[-1]["pairs"] if axes else None,
               "markers": self.log.get("markers", []),
               "twists": {k[len("twist:"):]: v for k, v in self.log.items() if k.startswith("twist:")}}
        for k in self.readers:
            if k.startswith("twist:"):
                out["twists"].setdefault(k[len("twist:"):], [])
        self.log = {}
        return out


def main():
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--node", default="/axode")
    ap.add_argument("--mapping", choices=sorted(MAPPINGS), default="cyclone",
                    help="the service wire mapping: rmw_cyclonedds_cpp's or rmw_fastrtps_cpp's")
    a = ap.parse_args()
    client = Client(a.node, a.mapping)
    print(json.dumps({"ok": True, "ready": True, "mapping": a.mapping}), flush=True)
    for line in sys.stdin:
        line = line.strip()
        if not line:
            continue
        cmd = json.loads(line)
        op = cmd.get("op")
        try:
            if op == "wait_services":
                out = client.wait_services(cmd.get("timeout", 20))
            elif op == "call":
                out = client.call(cmd["service"], cmd.get("request", {}), cmd.get("timeout", 10))
            elif op == "flood":
                out = client.flood(cmd["service"], cmd.get("request", {}), cmd["count"], cmd.get("timeout", 10))
            elif op == "events":
                out = client.take_events(cmd.get("count", 0), cmd.get("timeout", 0))
            elif op == "watch":
                out = client.watch(cmd.get("twists", []))
            elif op == "publish_js":
                out = client.publish_js(cmd)
            elif op == "clock":
                out = client.publish_clock(cmd["stamp"])
            elif op == "joint_states":
                out = client.take_joint_states(cmd.get("count", 1), cmd.get("timeout", 10))
            elif op == "quit":
                print(json.dumps({"ok": True}), flush=True)
                return 0
            else:
                out = {"ok": False, "error": f"unknown op {op!r}"}
        except Exception as e:  # report, keep serving
            out = {"ok": False, "error": f"{type(e).__name__}: {e}"}
        print(json.dumps(out), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
