#!/usr/bin/env python3
"""A foreign ROS 2 peer for axode_node on Cyclone DDS (no ROS installation): it publishes
sensor_msgs/JointState exactly as an rclpy node does (topic rt/joint_states, ROS 2 type
names, reliable/volatile/keep-last-10 like rclpy's default publisher) and records what the
node publishes (markers, axes, twists). Loopback only.

    axode_peer.py script < SPEC.json        run steps, print a JSON report
    axode_peer.py bench --rate HZ --count N [--decode] [--samples-out FILE]   latency, JSON report
    axode_peer.py interleave --rate HZ --target NAME=NAMESPACE... --rounds R --count N --samples-out FILE
              [--sequential]                latency against several nodes in one domain,
                                            driven at once (their inputs interleaved in
                                            time) or one at a time

SPEC: {"node": "/axode", "twists": ["ground/crank"], "record_all": ["axes"], "steps": [...]}
("record_all": every message of those keys goes into report["all"][key], by stamp) with steps
  {"publish": JS, "until_reply": true}   publish JS (repeated every 0.2 s until the
                                         node answers with its stamp, if until_reply)
  {"publish": JS}                        publish once
  {"expect": [sec, nanosec], "timeout": S}  wait for markers, axes and every twist
                                         stamped so; they go into the report
  {"description": URDF_TEXT}             publish /robot_description (reliable, transient local)
  {"burst": {"count": N, "name": [...], "start": x0, "step": dx, "sec": s0}}
                                         N JointStates back to back, stamps (s0, i)
  {"stream": {"count": N, "rate": HZ, "name": [...], "start": x0, "step": dx, "sec": s0,
              "velocity": v}}            N JointStates at HZ (stamps (s0, i), velocity v
                                         if given), taking the replies in between
  {"sleep": S}
  {"wait_silence": S}                    until nothing arrived for S seconds
JS: {"stamp": [sec, nanosec], "name": [...], "position": [...], "velocity": [...]}
"""

import gc
import json
import os
import struct
import sys
import time

import cyclone_loopback  # noqa: E402,F401 - before cyclonedds: loopback only

from cyclonedds._clayer import ddspy_take  # noqa: E402
from cyclonedds.core import ReadCondition, SampleState, ViewState, InstanceState, WaitSet  # noqa: E402
from cyclonedds.domain import DomainParticipant  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.sub import DataReader  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402
from cyclonedds.util import duration  # noqa: E402

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import ros_types as R  # noqa: E402


def to_dict(obj):
    if hasattr(obj, "__dataclass_fields__"):
        return {k: to_dict(getattr(obj, k)) for k in obj.__dataclass_fields__}
    if isinstance(obj, (list, tuple)):
        return [to_dict(x) for x in obj]
    if isinstance(obj, float) and obj != obj:
        return "NaN"
    return obj


# rclpy's default publisher; the readers; a latched topic.
RELIABLE = R.reliable(10)
READER = R.reliable(1000)
LATCHED = R.reliable(1, latched=True)


def cdr_marker_array_stamp(data):
    """The stamp of the first marker of a CDR-serialized MarkerArray, or None if empty.
    Layout after the 4-byte encapsulation header (CDR_LE 00 01 / CDR_BE 00 00): uint32
    marker count, then the first Marker's header.stamp (int32 sec, uint32 nanosec)."""
    if len(data) < 8:
        return None
    endian = "<" if data[1] & 1 else ">"
    (count,) = struct.unpack_from(endian + "I", data, 4)
    if count == 0 or len(data) < 16:
        return None
    return struct.unpack_from(endian + "iI", data, 8)


def stamp_of(st):
    return (st.sec, st.nanosec)


class Peer:
    def __init__(self, node="/axode", twists=(), js_topic="/joint_states", axes=True, raw_markers=False,
                 domain=None, dp=None, axodes=False):
        if dp is None:
            if domain is None:
                domain = int(os.environ.get("ROS_DOMAIN_ID", "0"))
            dp = DomainParticipant(domain)
        # dp: a participant shared with other peers (one waitset can then serve them all).
        self.dp = dp
        node = node.rstrip("/")
        self.js_topic = Topic(self.dp, "rt" + js_topic, R.JointState)
        self.js_writer = DataWriter(self.dp, self.js_topic, qos=RELIABLE)
        self.desc_writer = None
        self.ws = WaitSet(self.dp)
        self.readers = {}
        self.types = {}
        self._add("markers", f"rt{node}/markers", R.MarkerArray)
        if axes:
            self._add("axes", f"rt{node}/axes", R.ScrewAxisArray)
        if axodes:
            self._add("axodes", f"rt{node}/axodes", R.MarkerArray)
        # raw_markers: take the serialized MarkerArray and read only the first marker's
        # stamp from its CDR bytes (the latency benchmark measures the node, not Python's
        # deserializer, which at 1 kHz would be the bottleneck).
        self.raw_markers = raw_markers
        for pair in twists:
            self._add("twist:" + pair, f"rt{node}/twist/{pair}", R.TwistStamped)
        self.seen = {k: {} for k in self.readers}  # key -> stamp -> message (latest)
        self.counts = {k: 0 for k in self.readers}
        self.arrival = {k: {} for k in self.readers}  # key -> stamp -> monotonic time
        self.keep_all = set()
        self.all = {}  # key -> stamp -> message (latest), for the keys in keep_all

    def _add(self, key, topic, ty):
        r = DataReader(self.dp, Topic(self.dp, topic, ty), qos=READER)
        cond = ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any)
        self.ws.attach(cond)
        self.readers[key] = r
        self.types[key] = ty

    @staticmethod
    def msg_stamp(key, msg):
        if key in ("markers", "axodes"):
            return stamp_of(msg.markers[0].header.stamp) if msg.markers else None
        return stamp_of(msg.header.stamp)

    def pump(self, timeout):
        """Waits up to timeout seconds for data and takes everything."""
        self.ws.wait(duration(microseconds=max(1, int(timeout * 1e6))))
        return self.take_all(time.monotonic())

    def take_all(self, now):
        """Takes everything the readers hold, noting `now` as its arrival."""
        got = 0
        for key, r in self.readers.items():
            if key == "markers" and self.raw_markers:
                got += self._take_raw_markers(r, now)
                continue
            while True:
                batch = r.take(N=256)
                if not batch:
                    break
                for m in batch:
                    if not isinstance(m, self.types[key]):
                        continue  # an invalid sample (disposal notice)
                    got += 1
                    self.counts[key] += 1
                    st = self.msg_stamp(key, m)
                    if st is not None:
                        self.arrival[key].setdefault(st, now)
                        if len(self.seen[key]) < 200 or st in self.seen[key]:
                            self.seen[key][st] = m
                        if key in self.keep_all:
                            self.all.setdefault(key, {})[st] = m
        return got

    def _take_raw_markers(self, reader, now):
        got = 0
        mask = SampleState.Any | ViewState.Any | InstanceState.Any
        while True:
            batch = ddspy_take(reader._ref, mask, 256)
            if isinstance(batch, int) or not batch:
                return got
            for data, info in batch:
                if not info.valid_data:
                    continue
                got += 1
                self.counts["markers"] += 1
                st = cdr_marker_array_stamp(data)
                if st is not None:
                    self.arrival["markers"].setdefault(st, now)

    def answered(self, st):
        return all(st in self.arrival[k] for k in self.readers)

    def publish(self, js):
        sec, nsec = js.get("stamp", [0, 0])
        self.js_writer.write(
            R.JointState(
                header=R.Header(stamp=R.Time(sec=sec, nanosec=nsec), frame_id=""),
                name=list(js.get("name", [])),
                position=[float(x) for x in js.get("position", [])],
                velocity=[float(x) for x in js.get("velocity", [])],
                effort=[float(x) for x in js.get("effort", [])],
            )
        )


def run_script(spec):
    peer = Peer(spec.get("node", "/axode"), spec.get("twists", []), spec.get("js_topic", "/joint_states"),
                axodes=spec.get("axodes", False))
    report = {"expect": [], "ok": True, "errors": []}
    peer.keep_all = set(spec.get("record_all", []))
    t0 = time.monotonic()
    for step in spec["steps"]:
        if "publish" in step:
            js = step["publish"]
            st = tuple(js.get("stamp", [0, 0]))
            if step.get("until_reply"):
                deadline = time.monotonic() + step.get("timeout", 30)
                while not peer.answered(st) and time.monotonic() < deadline:
                    peer.publish(js)
                    end = time.monotonic() + 0.2
                    while time.monotonic() < end and not peer.answered(st):
                        peer.pump(0.02)
                if not peer.answered(st):
                    report["ok"] = False
                    report["errors"].append(f"no reply to stamp {list(st)}")
            else:
                peer.publish(js)
                peer.pump(0.0)
        elif "expect" in step:
            st = tuple(step["expect"])
            deadline = time.monotonic() + step.get("timeout", 10)
            start = time.monotonic()
            while not peer.answered(st) and time.monotonic() < deadline:
                peer.pump(0.02)
            entry = {"stamp": list(st), "ok": peer.answered(st), "waited": time.monotonic() - start}
            for k in peer.readers:
                if st in peer.seen[k]:
                    entry[k] = to_dict(peer.seen[k][st])
            report["expect"].append(entry)
            if not entry["ok"]:
                report["ok"] = False
                report["errors"].append(f"stamp {list(st)} not answered on every topic")
        elif "description" in step:
            if peer.desc_writer is None:
                t = Topic(peer.dp, "rt/robot_description", R.String)
                peer.desc_writer = DataWriter(peer.dp, t, qos=LATCHED)
            peer.desc_writer.write(R.String(data=step["description"]))
        elif "burst" in step:
            b = step["burst"]
            start = time.monotonic()
            for i in range(b["count"]):
                peer.publish({"stamp": [b["sec"], i], "name": b["name"],
                              "position": [b["start"] + i * b["step"]] * len(b["name"])})
                if i % 64 == 0:
                    peer.pump(0.0)
            report["burst_publish_s"] = time.monotonic() - start
        elif "stream" in step:
            b = step["stream"]
            period = 1.0 / b["rate"]
            t_next = time.monotonic()
            for i in range(b["count"]):
                while time.monotonic() < t_next:
                    peer.pump(min(0.005, max(0.0, t_next - time.monotonic())))
                js = {"stamp": [b["sec"], i], "name": b["name"],
                      "position": [b["start"] + i * b["step"]] * len(b["name"])}
                if "velocity" in b:
                    js["velocity"] = [b["velocity"]] * len(b["name"])
                peer.publish(js)
                t_next += period
        elif "discovery_info" in step:
            d = step["discovery_info"]
            report["discovery_info"] = read_discovery_info(peer.dp, d["gid_size"], d["node"],
                                                           d.get("timeout", 10))
        elif "sleep" in step:
            end = time.monotonic() + step["sleep"]
            while time.monotonic() < end:
                peer.pump(min(0.05, max(0.0, end - time.monotonic())))
        elif "wait_silence" in step:
            quiet = step["wait_silence"]
            deadline = time.monotonic() + step.get("timeout", 20)
            last = time.monotonic()
            while time.monotonic() - last < quiet and time.monotonic() < deadline:
                if peer.pump(0.05):
                    last = time.monotonic()
    report["counts"] = peer.counts
    report["all"] = {k: [{"stamp": list(st), "msg": to_dict(m)} for st, m in sorted(v.items())]
                     for k, v in peer.all.items()}
    report["stamps"] = {k: sorted([list(s) for s in v]) for k, v in peer.arrival.items()}
    report["elapsed"] = time.monotonic() - t0
    return report


def read_discovery_info(dp, gid_size, node_name, timeout):
    """Reads `ros_discovery_info` (rmw_dds_common/ParticipantEntitiesInfo, reliable,
    transient local, as every rmw publishes it) decoding the Gid as `gid_size` bytes: 24 in
    Humble, 16 from Iron on. Returns the entries naming `node_name`, the samples decoded
    and the samples that did not decode with that layout."""
    T = R.participant_entities_info(gid_size)
    reader = DataReader(dp, Topic(dp, "ros_discovery_info", T), qos=LATCHED)
    mask = SampleState.Any | ViewState.Any | InstanceState.Any
    out = {"gid_size": gid_size, "decoded": 0, "undecodable": 0, "nodes": []}
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline and not out["nodes"]:
        time.sleep(0.05)
        batch = ddspy_take(reader._ref, mask, 64)
        if isinstance(batch, int):
            continue
        for data, info in batch:
            if not info.valid_data:
                continue
            try:
                msg = T.deserialize(data)
                # A wrong Gid size shifts every later field: the sequence lengths read
                # then are garbage, so the whole sample must consume exactly its bytes.
                if len(msg.serialize()) != len(data):
                    raise ValueError("trailing bytes")
            except Exception:  # noqa: BLE001 - any decoding failure counts the same
                out["undecodable"] += 1
                continue
            out["decoded"] += 1
            for n in msg.node_entities_info_seq:
                if n.node_name == node_name:
                    out["nodes"].append({"namespace": n.node_namespace, "name": n.node_name,
                                         "readers": len(n.reader_gid_seq),
                                         "writers": len(n.writer_gid_seq),
                                         "participant_gid": list(msg.gid.data)})
    return out


def discover(peer, joint, timeout=30.0):
    """Publishes until the node answers once (discovery, model loaded)."""
    deadline = time.monotonic() + timeout
    while not peer.arrival["markers"] and time.monotonic() < deadline:
        peer.publish({"stamp": [1, 0], "name": [joint], "position": [0.3]})
        peer.pump(0.2)
    return bool(peer.arrival["markers"])


def quantile(sorted_lat, f):
    return sorted_lat[min(len(sorted_lat) - 1, int(round((len(sorted_lat) - 1) * f)))] if sorted_lat else None


def run_bench(args):
    """Publishes `count` JointStates at `rate` Hz after a warm-up and reports the
    latency from publication to the arrival of the marker array carrying its stamp."""
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, required=True)
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--node", default="/axode")
    ap.add_argument("--joint", default="crank_joint")
    ap.add_argument("--warmup", type=int, default=50)
    ap.add_argument("--samples-out", metavar="FILE",
                    help="also write every latency (ms, in the order sent) as a JSON list")
    ap.add_argument("--decode", action="store_true",
                    help="deserialize every MarkerArray and subscribe to ~/axes too, as an "
                         "rclpy node listening to both would (Python-bound at 1 kHz)")
    a = ap.parse_args(args)
    peer = Peer(a.node, axes=a.decode, raw_markers=not a.decode)
    if not discover(peer, a.joint):
        return {"ok": False, "errors": ["no reply from the node"]}
    if a.warmup:
        drive_interleaved([peer], peer.ws, a.rate, a.warmup, 2, a.joint)
    got, _ = drive_interleaved([peer], peer.ws, a.rate, a.count, 3, a.joint)[0]
    lat = [x for x in got if x is not None]
    if a.samples_out:
        with open(a.samples_out, "w") as f:
            json.dump(lat, f)
    lat.sort()
    return {"ok": True, "rate": a.rate, "sent": a.count, "received": len(lat),
            "median_ms": quantile(lat, 0.5), "p99_ms": quantile(lat, 0.99),
            "max_ms": lat[-1] if lat else None}


def drive_interleaved(peers, ws, rate, count, sec, joint, drain=2.0):
    """Drives several nodes at once, each at `rate` Hz, their inputs staggered evenly
    within the period (node k's i-th input at t0 + (i + k / n) / rate): a stall of the
    machine falls on neighbouring samples of every node alike. `peers` share one
    participant and `ws` waits on all their marker readers. Returns, per peer, the
    latency of each input (ms, see `superseded_latencies`; None if unanswered within
    `drain` s of the last) and how many inputs had no reply of their own (coalesced)."""
    n = len(peers)
    period = 1.0 / rate
    sent = [{} for _ in peers]
    gc_was_enabled = gc.isenabled()
    gc.disable()

    def pump(timeout):
        ws.wait(duration(microseconds=max(1, int(timeout * 1e6))))
        now = time.monotonic()
        return sum(p.take_all(now) for p in peers)

    t0 = time.monotonic() + 0.01
    for i in range(count):
        st = (sec, i)
        for k, peer in enumerate(peers):
            t_send = t0 + (i + k / n) * period
            while True:
                now = time.monotonic()
                if now >= t_send:
                    break
                pump(min(t_send - now, 0.001))
            sent[k][st] = time.monotonic()
            peer.publish({"stamp": list(st), "name": [joint], "position": [0.3 + 1e-4 * (i % 1000)]})
            pump(0.0)
    # The node answers the newest state it has: the last input of each node is always
    # answered, earlier ones may be coalesced into a later reply.
    last = (sec, count - 1)
    end = time.monotonic() + drain
    while time.monotonic() < end:
        if pump(0.05) == 0 and all(last in p.arrival["markers"] for p in peers):
            break
    out = []
    for peer, ss in zip(peers, sent):
        arrival = peer.arrival["markers"]
        out.append((superseded_latencies(ss, arrival), sum(st not in arrival for st in ss)))
        for st in ss:
            arrival.pop(st, None)
    if gc_was_enabled:
        gc.enable()
    gc.collect()
    return out


def superseded_latencies(sent, arrival):
    """Per input (in the order sent), (ms) the time until the peer held a reply carrying
    that input's state or a newer one: its own reply, or for an input the node coalesced
    into a later update (it computes the newest state only), the first later reply. A
    coalesced input thus counts with the latency it really had, not dropped from the
    statistics. None when no reply at all came for it or after it."""
    order = list(sent)  # insertion order = the order sent
    out = [None] * len(order)
    first_after = None
    for k in range(len(order) - 1, -1, -1):
        st = order[k]
        if st in arrival and (first_after is None or arrival[st] < first_after):
            first_after = arrival[st]
        if first_after is not None:
            out[k] = (first_after - sent[st]) * 1e3
    return out


def run_interleave(args):
    """Several nodes in one ROS domain, each under its own namespace (its joint_states
    and markers topics there), driven at once from one participant, their inputs
    interleaved in time (`drive_interleaved`): after `warmup_s` seconds of warm-up,
    `rounds` rounds of `round_warmup` unmeasured and `count` measured inputs per node.
    Every node's samples of a round come from the same seconds, so a drift or stall of the
    machine falls on all of them alike. With `sequential`, each round drives the nodes
    one at a time instead (rotating order). Writes {target: [[latency ms, ...] per round]} to
    `samples_out`."""
    import argparse

    ap = argparse.ArgumentParser()
    ap.add_argument("--rate", type=float, required=True)
    ap.add_argument("--target", action="append", required=True, metavar="NAME=NAMESPACE",
                    help="a node to drive: a name and its ROS namespace (repeatable)")
    ap.add_argument("--rounds", type=int, required=True)
    ap.add_argument("--count", type=int, required=True)
    ap.add_argument("--round-warmup", type=int, default=20)
    ap.add_argument("--warmup-s", type=float, default=8.0)
    ap.add_argument("--joint", default="crank_joint")
    ap.add_argument("--samples-out", metavar="FILE", required=True)
    ap.add_argument("--sequential", action="store_true",
                    help="drive the nodes one at a time within each round (for rates at "
                         "which interleaved inputs would overlap the others' replies)")
    a = ap.parse_args(args)
    dp = DomainParticipant(int(os.environ.get("ROS_DOMAIN_ID", "0")))
    ws = WaitSet(dp)
    targets = []
    for t in a.target:
        name, _, ns = t.partition("=")
        ns = "/" + ns.strip("/") if ns.strip("/") else ""
        peer = Peer(f"{ns}/axode", js_topic=f"{ns}/joint_states", axes=False, raw_markers=True, dp=dp)
        ws.attach(ReadCondition(peer.readers["markers"], SampleState.Any | ViewState.Any | InstanceState.Any))
        targets.append((name, peer))
    for name, peer in targets:
        if not discover(peer, a.joint):
            return {"ok": False, "errors": [f"no reply from {name}"]}
    peers = [p for _, p in targets]
    drive_interleaved(peers, ws, a.rate, max(1, int(a.rate * a.warmup_s)), 2, a.joint)
    samples = {name: [] for name, _ in targets}
    lost = {name: 0 for name, _ in targets}
    coalesced = {name: 0 for name, _ in targets}
    t0 = time.monotonic()
    for r in range(a.rounds):
        # Interleaved: every node at once, which one comes first in the period rotating
        # from one round to the next. Sequential: each alone in turn, the order rotating.
        k = r % len(targets)
        rotated = targets[k:] + targets[:k]
        groups = [rotated] if not a.sequential else [[t] for t in rotated]
        for group in groups:
            ps = [p for _, p in group]
            if a.round_warmup:
                drive_interleaved(ps, ws, a.rate, a.round_warmup, 10 + 2 * r, a.joint, drain=0.2)
            got = drive_interleaved(ps, ws, a.rate, a.count, 11 + 2 * r, a.joint)
            for (name, _), (lat, merged) in zip(group, got):
                samples[name].append([x for x in lat if x is not None])
                lost[name] += sum(x is None for x in lat)
                coalesced[name] += merged
        print(f"round {r + 1}/{a.rounds} done ({time.monotonic() - t0:.0f} s)", file=sys.stderr,
              flush=True)
    with open(a.samples_out, "w") as f:
        json.dump(samples, f)
    out = {"ok": True, "rate": a.rate, "rounds": a.rounds, "count": a.count, "modes": {}}
    for name, rounds in samples.items():
        lat = sorted(x for rr in rounds for x in rr)
        out["modes"][name] = {"received": len(lat), "unanswered": lost[name],
                              "coalesced": coalesced[name],
                              "median_ms": quantile(lat, 0.5), "p99_ms": quantile(lat, 0.99),
                              "max_ms": lat[-1] if lat else None}
    return out


def main():
    if len(sys.argv) < 2 or sys.argv[1] not in ("script", "bench", "interleave"):
        print(__doc__, file=sys.stderr)
        return 2
    if sys.argv[1] == "script":
        report = run_script(json.load(sys.stdin))
    elif sys.argv[1] == "bench":
        report = run_bench(sys.argv[2:])
    else:
        report = run_interleave(sys.argv[2:])
    json.dump(report, sys.stdout)
    sys.stdout.write("\n")
    sys.stdout.flush()
    return 0 if report.get("ok") else 1


if __name__ == "__main__":
    sys.exit(main())
