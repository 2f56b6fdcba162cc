"""Bags that can be replayed (issue 17): the logger records, beside the node's outputs,
the JointStates the node computed from (on /joint_states, with their stamps) and the model
(/robot_description, once, transient local), and a fresh node fed that bag recomputes the
same axes bit for bit.

The node (axode_node) runs on the four-bar with the standalone axode_logger recording
rosbag2 + MCAP + CSV; a foreign DDS peer (axode_peer.Peer, Cyclone DDS) sends the
JointStates. Everything is read back by `rosbags` and by the `mcap` reader and compared
with the values sent. The replay: a second node without a model, a second logger; the peer
publishes the bag's /robot_description (latched) and then the bag's /joint_states one at a
time, each once its predecessor was answered (as they were recorded); the second bag's
/axode/axes equal the first's, every double bit for bit.

Run by tests/run (pytest in the venv). Needs the debug builds of axode_node and
axode_logger (AXODE_NODE_BIN, AXODE_LOGGER_BIN override). ROS_DOMAIN_ID 200 and 201,
loopback only.
"""

import csv
import os
import struct
import subprocess
import sys
import time
import uuid
from pathlib import Path

import pytest

sys.path.insert(0, str(Path(__file__).resolve().parent))
import axode_peer  # noqa: E402 - imports cyclone_loopback first (loopback only)
import ros_types as R  # noqa: E402
from cyclonedds.pub import DataWriter  # noqa: E402
from cyclonedds.topic import Topic  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
NODE_BIN = Path(os.environ.get("AXODE_NODE_BIN", ROOT / "target" / "debug" / "axode_node"))
LOGGER_BIN = Path(os.environ.get("AXODE_LOGGER_BIN", ROOT / "target" / "debug" / "axode_logger"))
URDF = ROOT / "urdf" / "fourbar.urdf"
TIMEOUT = 60
RECORD_DOMAIN, REPLAY_DOMAIN = 200, 201

# The inputs: crank angles and rates, stamped (5, i).
SENT = [(0.2 + 0.037 * i, 1.0 + 0.25 * (i % 5)) for i in range(25)]


def wait_until(cond, what, *logs, timeout=TIMEOUT):
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            text = "\n".join(f"--- {p}:\n{Path(p).read_text(errors='replace')}" for p in logs)
            pytest.fail(f"not yet after {timeout} s: {what}\n{text}")
        time.sleep(0.02)


class Ipc:
    """A private iceoryx2 root, prefix and service (the node's and the logger's)."""

    def __init__(self, tmp: Path):
        tag = uuid.uuid4().hex[:10]
        self.root, self.prefix, self.service = str(tmp / "iox"), f"b{tag}_", f"axode/test/inputs/{tag}"

    def node_params(self):
        return ["-p", "logger_config:=config/logger.yaml", "-p", f"ipc.root_path:={self.root}",
                "-p", f"ipc.prefix:={self.prefix}", "-p", f"ipc.service_name:={self.service}"]

    def logger_args(self):
        return ["--root", self.root, "--prefix", self.prefix, "--service", self.service]


def start_node(tmp: Path, tag: str, domain: int, ipc: Ipc, *params: str):
    err = tmp / f"node_{tag}.stderr"
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("ROS_LOCALHOST_ONLY", None)
    with open(err, "w") as f:
        p = subprocess.Popen([str(NODE_BIN), "--exit-after", "120", "--ros-args",
                              "-p", "max_rate:=0", "-p", "joint_states_qos:=reliable",
                              *ipc.node_params(), *params],
                             cwd=ROOT, env=env, stdin=subprocess.DEVNULL,
                             stdout=subprocess.DEVNULL, stderr=f)
    p.log = err
    return p


def start_logger(tmp: Path, tag: str, ipc: Ipc, out: Path):
    err = tmp / f"logger_{tag}.stderr"
    with open(err, "w") as f:
        p = subprocess.Popen([str(LOGGER_BIN), "record", "--config", "config/logger.yaml",
                              *ipc.logger_args(), "--format", "rosbag2", "--format", "mcap",
                              "--format", "csv", "--flush-ms", "50", "--output-dir", str(out)],
                             cwd=ROOT, stdout=subprocess.PIPE, stderr=f, text=True)
    p.log = err
    line = p.stdout.readline()
    assert "recording" in line, (line, err.read_text())
    return p


def stop(p, sig):
    p.send_signal(sig)
    try:
        p.wait(timeout=TIMEOUT)
    except subprocess.TimeoutExpired:
        p.kill()
        pytest.fail(f"{p.args[0]} did not stop\n{Path(p.log).read_text()}")
    assert p.returncode == 0, Path(p.log).read_text()


def connected(peer: axode_peer.Peer, writers=()) -> bool:
    """The peer's JointState writer (and `writers`) matched the node's readers, and the
    node's axes writer matched the peer's reader: the next message is delivered and
    answered, without a discovery message the node would compute from."""
    return (bool(peer.js_writer.get_matched_subscriptions())
            and bool(peer.readers["axes"].get_matched_publications())
            and all(w.get_matched_subscriptions() for w in writers))


def drive(peer: axode_peer.Peer, messages, *logs):
    """Publishes each JointState once its predecessor was answered on every topic."""
    for js in messages:
        st = tuple(js["stamp"])
        peer.publish(js)
        wait_until(lambda: (peer.pump(0.02), peer.answered(st))[1], f"reply to {st}", *logs)


def read_bag(source: Path):
    """(topics -> type, messages by topic [(log time, msg)], QoS by topic) read by rosbags."""
    from rosbags.highlevel import AnyReader

    with AnyReader([source]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        qos = {c.topic: c.ext.offered_qos_profiles for c in reader.connections
               if hasattr(c.ext, "offered_qos_profiles")}
        msgs = {}
        for c, t, raw in reader.messages():
            msgs.setdefault(c.topic, []).append((t, reader.deserialize(raw, c.msgtype)))
    return topics, msgs, qos


def mcap_messages(path: Path, topic: str):
    """(channel metadata, [raw CDR]) of `topic` in one MCAP file, by the mcap reader."""
    from mcap.reader import make_reader

    meta, raws = None, []
    with open(path, "rb") as f:
        for _s, ch, m in make_reader(f).iter_messages(topics=[topic]):
            meta = ch.metadata
            raws.append(m.data)
    return meta, raws


def cdr_joint_state(raw: bytes):
    """(stamp, names, positions, velocities) of a little-endian CDR JointState, decoded
    here by hand (independent of rosbags)."""
    assert raw[:4] == b"\x00\x01\x00\x00", raw[:4]
    body, at = raw[4:], 0

    def align(n):
        nonlocal at
        at += (-at) % n

    def u32():
        nonlocal at
        align(4)
        (v,) = struct.unpack_from("<I", body, at)
        at += 4
        return v

    def string():
        nonlocal at
        n = u32()
        s = body[at:at + n - 1].decode()
        at += n
        return s

    sec, nsec = struct.unpack_from("<iI", body, 0)
    at = 8
    string()  # frame_id
    names = [string() for _ in range(u32())]
    arrays = []
    for _ in range(3):
        n = u32()
        if n:
            align(8)
        arrays.append(list(struct.unpack_from(f"<{n}d", body, at)))
        at += 8 * n
    return (sec, nsec), names, arrays[0], arrays[1]


def axes_fields(msg):
    """Every value of a ScrewAxisArray, floats as their bit patterns."""
    bits = lambda x: struct.pack("<d", x)
    out = [(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.header.frame_id, msg.mechanism)]
    for a in msg.axes:
        out.append((a.a, a.b, a.motion, a.axis_class,
                    *map(bits, (a.direction.x, a.direction.y, a.direction.z,
                                a.point.x, a.point.y, a.point.z, a.pitch, a.rate))))
    return out


def the_bag(out: Path) -> Path:
    bags = [d for d in out.iterdir() if d.is_dir()]
    assert len(bags) == 1, bags
    return bags[0]


@pytest.fixture(autouse=True)
def _built():
    for b in (NODE_BIN, LOGGER_BIN):
        assert b.exists(), f"not built: {b} (cargo build first)"


def record(tmp: Path, tag: str, domain: int, node_params, feed, js_topic="/joint_states",
           logger_late=False):
    """Runs a node and a logger (started after the node has loaded its model with
    `logger_late`), `feed(peer, logs)`, stops both; returns the output dir and the
    number of frames the node published."""
    import signal

    ipc = Ipc(tmp / tag)
    out = tmp / tag / "out"
    if logger_late:
        node = start_node(tmp, tag, domain, ipc, *node_params)
        wait_until(lambda: "loaded `" in node.log.read_text(), "the node loaded its model", node.log)
        logger = start_logger(tmp, tag, ipc, out)
    else:
        logger = start_logger(tmp, tag, ipc, out)
        node = start_node(tmp, tag, domain, ipc, *node_params)
    peer = axode_peer.Peer("/axode", domain=domain, js_topic=js_topic)
    try:
        feed(peer, (node.log, logger.log))
    finally:
        stop(node, signal.SIGTERM)
    # The logger drains what is queued on SIGINT (bounded); the node's frame count first.
    published = next(int(l.split("frames: ")[1].split()[0]) for l in node.log.read_text().splitlines()
                     if "frames: " in l and " published, " in l)
    bag = the_bag(out)
    wait_until(lambda: frames_recorded(bag) == published, f"{published} frames recorded",
               node.log, logger.log)
    stop(logger, signal.SIGINT)
    return out, published


def frames_recorded(bag: Path) -> int:
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    n, axes = 0, None
    for f in bag.glob("*.mcap"):
        with open(f, "rb") as fh:
            try:
                for r in StreamReader(fh, skip_magic=False).records:
                    if isinstance(r, Channel) and r.topic == "/axode/axes":
                        axes = r.id
                    elif isinstance(r, Message) and r.channel_id == axes:
                        n += 1
            except Exception:  # the unfinished tail of a file being written
                pass
    return n


def test_bag_records_inputs_and_model_and_replays_bit_for_bit(tmp_path):
    from rosbags.interfaces import QosDurability, QosReliability

    sent = [{"stamp": [5, i], "name": ["crank_joint"], "position": [q], "velocity": [w]}
            for i, (q, w) in enumerate(SENT)]

    def feed(peer, logs):
        wait_until(lambda: (peer.pump(0.02), connected(peer))[1], "the peer and the node matched", *logs)
        drive(peer, sent, *logs)

    out, published = record(tmp_path, "rec", RECORD_DOMAIN, ["-p", f"urdf_path:={URDF}"], feed)
    assert published == len(sent)
    bag = the_bag(out)
    plain = sorted(out.glob("*_0.mcap"))
    assert len(plain) == 1
    text = URDF.read_text()
    for source in (bag, plain[0]):
        topics, msgs, qos = read_bag(source)
        assert topics["/joint_states"] == "sensor_msgs/msg/JointState"
        assert topics["/robot_description"] == "std_msgs/msg/String"
        # The inputs as sent, with their stamps; the model once, as the node read it.
        js = [m for _t, m in msgs["/joint_states"]]
        assert [(m.header.stamp.sec, m.header.stamp.nanosec) for m in js] == [tuple(s["stamp"]) for s in sent]
        assert [list(m.name) for m in js] == [["crank_joint"]] * len(sent)
        assert [float(m.position[0]) for m in js] == [q for q, _ in SENT]
        assert [float(m.velocity[0]) for m in js] == [w for _, w in SENT]
        assert [m.data for _t, m in msgs["/robot_description"]] == [text]
        assert len(msgs["/axode/axes"]) == published
        # The model is logged before the first input, each input before its frame.
        assert msgs["/robot_description"][0][0] <= msgs["/joint_states"][0][0]
        if source == bag:
            # rosbags parses the offered QoS of metadata.yaml.
            (desc_qos,) = qos["/robot_description"]
            assert desc_qos.durability == QosDurability.TRANSIENT_LOCAL
            assert desc_qos.reliability == QosReliability.RELIABLE
            assert desc_qos.depth == 1
            (js_qos,) = qos["/joint_states"]
            assert js_qos.durability == QosDurability.VOLATILE
            assert js_qos.reliability == QosReliability.RELIABLE
    # The mcap reader: the same inputs from the raw CDR bytes, and the channel's QoS.
    from rosbags.rosbag2.metadata import parse_qos

    for f in [plain[0], *sorted(bag.glob("*.mcap"))]:
        meta, raws = mcap_messages(f, "/joint_states")
        decoded = [cdr_joint_state(r) for r in raws]
        assert [(st, names, pos, vel) for st, names, pos, vel in decoded] == [
            ((5, i), ["crank_joint"], [q], [w]) for i, (q, w) in enumerate(SENT)]
        assert parse_qos(meta["offered_qos_profiles"])[0].reliability == QosReliability.RELIABLE
        meta, raws = mcap_messages(f, "/robot_description")
        assert len(raws) == 1
        (desc_qos,) = parse_qos(meta["offered_qos_profiles"])
        assert desc_qos.durability == QosDurability.TRANSIENT_LOCAL
    # CSV: the joint columns of the four-bar's freedoms, the crank's as sent.
    (csv_file,) = sorted(out.glob("*.csv"))
    rows = list(csv.DictReader(csv_file.open()))
    assert "crank_joint.position" in rows[0] and "crank_joint.rate" in rows[0], list(rows[0])
    by_seq = {}
    for r in rows:
        by_seq.setdefault(int(r["sequence"]), r)
    assert sorted(by_seq) == list(range(published))
    for i, (q, w) in enumerate(SENT):
        r = by_seq[i]
        assert (int(r["stamp_sec"]), int(r["stamp_nanosec"])) == (5, i)
        assert float(r["crank_joint.position"]) == q
        assert float(r["crank_joint.rate"]) == w

    # The replay: a fresh node without a model, fed the bag's model and inputs.
    _topics, rec_msgs, _qos = read_bag(bag)
    description = rec_msgs["/robot_description"][0][1].data
    replayed = [{"stamp": [m.header.stamp.sec, m.header.stamp.nanosec], "name": list(m.name),
                 "position": [float(x) for x in m.position], "velocity": [float(x) for x in m.velocity]}
                for _t, m in rec_msgs["/joint_states"]]

    def feed_replay(peer, logs):
        t = Topic(peer.dp, "rt/robot_description", R.String)
        desc = DataWriter(peer.dp, t, qos=axode_peer.LATCHED)
        desc.write(R.String(data=description))
        node_log = Path(logs[0])
        wait_until(lambda: "from /robot_description" in node_log.read_text(), "model from the topic", *logs)
        wait_until(lambda: (peer.pump(0.02), connected(peer))[1], "the peer and the node matched", *logs)
        drive(peer, replayed, *logs)

    out2, published2 = record(tmp_path, "replay", REPLAY_DOMAIN, [], feed_replay)
    assert published2 == published
    _t2, rep_msgs, _q2 = read_bag(the_bag(out2))
    rec_axes = [axes_fields(m) for _t, m in rec_msgs["/axode/axes"]]
    rep_axes = [axes_fields(m) for _t, m in rep_msgs["/axode/axes"]]
    assert len(rec_axes) == len(sent) and all(len(a) > 1 for a in rec_axes)
    for i, (a, b) in enumerate(zip(rec_axes, rep_axes)):
        assert a == b, f"frame {i} differs"
    assert len(rep_axes) == len(rec_axes)
    # The replayed bag records the same inputs and the same model again.
    assert [m.data for _t, m in rep_msgs["/robot_description"]] == [text]
    assert [list(m.position) for _t, m in rep_msgs["/joint_states"]] == [[q] for q, _ in SENT]


def test_remapped_input_and_a_late_logger(tmp_path):
    """A node whose input is remapped: the inputs are recorded under the remapped name. A
    logger started after the node loaded its model still records the model (the model
    stream's history), once."""
    sent = [{"stamp": [7, i], "name": ["crank_joint"], "position": [0.1 * i], "velocity": [2.0]}
            for i in range(4)]

    def feed(peer, logs):
        wait_until(lambda: (peer.pump(0.02), connected(peer))[1], "the peer and the node matched", *logs)
        drive(peer, sent, *logs)

    out, published = record(tmp_path, "remap", 202,
                            ["-p", f"urdf_path:={URDF}", "-r", "joint_states:=/arm/joint_states"],
                            feed, js_topic="/arm/joint_states", logger_late=True)
    assert published == len(sent)
    topics, msgs, qos = read_bag(the_bag(out))
    assert topics["/arm/joint_states"] == "sensor_msgs/msg/JointState"
    assert "/joint_states" not in topics, topics
    assert [(m.header.stamp.sec, m.header.stamp.nanosec, float(m.position[0]))
            for _t, m in msgs["/arm/joint_states"]] == [(7, i, 0.1 * i) for i in range(4)]
    assert [m.data for _t, m in msgs["/robot_description"]] == [URDF.read_text()]
