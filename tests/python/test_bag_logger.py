"""The logger's bags, read back by Python `rosbags` (and the `mcap` reader): exactly the
frames `axode_logger publish` sent, in order, with the same values; a logger killed with
-9 leaves a file readable up to its last flushed chunk; a restarted logger resumes.

Run by tests/run (pytest in the venv). Needs the debug build of `axode_logger`
(AXODE_LOGGER_BIN overrides) and the thesis fixtures of the repository (fixtures/).
"""

import json
import os
import signal
import subprocess
import time
import uuid
from pathlib import Path

import pytest
from rosbags.highlevel import AnyReader

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("AXODE_LOGGER_BIN", ROOT / "target" / "debug" / "axode_logger"))
FIXTURES = ROOT / "fixtures"
FLYER = FIXTURES / "planar_single_flyer.json"
TIMEOUT = 60


def ipc_args(tmp: Path) -> list[str]:
    """A private iceoryx2 root, prefix and service per test: no collisions."""
    tag = uuid.uuid4().hex[:10]
    return ["--root", str(tmp / "iox"), "--prefix", f"t{tag}_", "--service", f"axode/test/{tag}"]


def catches_sigint_sigterm(pid: int) -> bool:
    """SIGINT and SIGTERM have handlers in process `pid` (SigCgt of /proc/PID/status)."""
    try:
        status = Path(f"/proc/{pid}/status").read_text()
    except OSError:
        return False
    for line in status.splitlines():
        if line.startswith("SigCgt:"):
            mask = int(line.split()[1], 16)
            return all(mask & (1 << (s - 1)) for s in (signal.SIGINT, signal.SIGTERM))
    return False


def logs(p: subprocess.Popen) -> str:
    """The logger's stderr so far (a file beside its output directory), for messages."""
    return f"logger stderr ({p.stderr_path}):\n" + p.stderr_path.read_text(errors="replace")


def start_logger(tmp: Path, ipc: list[str], out: Path, *extra: str) -> subprocess.Popen:
    """`axode_logger record`, returned once ready: it printed "recording ..." (it has
    subscribed, no frame published after it is missed) and it catches SIGINT/SIGTERM
    (iceoryx2 installs the handlers lazily, on the receive loop's first termination check,
    after that line: a signal in between would kill it with its files unfinished)."""
    stderr_path = tmp / f"{out.name}.stderr"
    with open(stderr_path, "w") as err:
        p = subprocess.Popen(
            [str(BIN), "record", "--config", str(ROOT / "config" / "logger.yaml"), *ipc,
             "--output-dir", str(out), *extra],
            stdout=subprocess.PIPE, stderr=err, text=True)
    p.stderr_path = stderr_path
    line = p.stdout.readline()
    assert "recording" in line, (line, logs(p))
    wait_until(lambda: catches_sigint_sigterm(p.pid), "the logger catches SIGINT/SIGTERM", p)
    return p


def wait_until(cond, what: str, logger: subprocess.Popen, timeout: float = TIMEOUT) -> None:
    """Polls `cond` until true; fails with `what` and the logger's stderr after `timeout` s."""
    deadline = time.monotonic() + timeout
    while not cond():
        assert time.monotonic() < deadline, f"not yet after {timeout} s: {what}\n{logs(logger)}"
        time.sleep(0.01)


def axes_sequences(path: Path) -> list[int]:
    """The /axode/axes sequence numbers a streaming reader gets from a possibly unfinished
    MCAP file (one being written, or left by kill -9): up to its last complete record."""
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader

    seqs, axes_channel = [], None
    with open(path, "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel) and record.topic == "/axode/axes":
                    axes_channel = record.id
                elif isinstance(record, Message) and record.channel_id == axes_channel:
                    seqs.append(record.sequence)
        except Exception:  # the unfinished tail: a truncated record
            pass
    return seqs


def recorded(pattern: str, out: Path) -> list[int]:
    """axes_sequences of the one MCAP file matching `pattern` under `out` ([] before it exists)."""
    files = sorted(out.glob(pattern))
    return axes_sequences(files[0]) if files else []


def publish(ipc: list[str], count: int, rate: float, expect: Path | None = None) -> str:
    cmd = [str(BIN), "publish", "--config", str(ROOT / "config" / "logger.yaml"), *ipc,
           "--fixture", str(FLYER), "--count", str(count), "--rate", str(rate)]
    if expect:
        cmd += ["--expect", str(expect)]
    r = subprocess.run(cmd, capture_output=True, text=True, timeout=TIMEOUT, check=True)
    return r.stdout


def stop(p: subprocess.Popen, sig=signal.SIGINT) -> str:
    p.send_signal(sig)
    out, _ = p.communicate(timeout=TIMEOUT)
    assert p.returncode == 0, (p.returncode, out, logs(p))
    return out


def read_axes(bag: Path):
    with AnyReader([bag]) as reader:
        conns = [c for c in reader.connections if c.topic == "/axode/axes"]
        assert conns, [c.topic for c in reader.connections]
        topics = {c.topic: c.msgtype for c in reader.connections}
        msgs = [reader.deserialize(raw, c.msgtype) for c, _, raw in reader.messages(connections=conns)]
    return topics, msgs


def expected(path: Path) -> list[dict]:
    return [json.loads(l) for l in path.read_text().splitlines()]


@pytest.fixture(autouse=True)
def _built():
    # A missing binary or fixture is a failure, never a silent skip.
    assert BIN.exists(), f"axode_logger is not built at {BIN} (cargo build first)"
    assert FLYER.exists(), f"fixture missing: {FLYER}"


def test_rosbag2_holds_exactly_the_published_frames(tmp_path):
    ipc = ipc_args(tmp_path)
    out = tmp_path / "out"
    logger = start_logger(tmp_path, ipc, out, "--format", "rosbag2", "--format", "mcap")
    pub = publish(ipc, 400, 400.0, tmp_path / "expect.jsonl")
    assert "undelivered 0 failed 0" in pub, pub
    # Recorded before the stop (a stop drains the queue too, but for a bounded time).
    wait_until(lambda: recorded("*_0.mcap", out)[-1:] == [399], "frame 399 recorded", logger)
    summary = stop(logger)
    assert "400 frames" in summary and "0 missing" in summary, summary
    exp = expected(tmp_path / "expect.jsonl")
    assert len(exp) == 400
    bags = [d for d in out.iterdir() if d.is_dir()]
    assert len(bags) == 1
    plain = sorted(out.glob("*_0.mcap"))
    assert len(plain) == 1
    for source in (bags[0], plain[0]):
        topics, msgs = read_axes(source)
        assert topics["/axode/axes"] == "axode_msgs/msg/ScrewAxisArray"
        assert topics["/axode/markers"] == "visualization_msgs/msg/MarkerArray"
        twist_topics = sorted(t for t in topics if t.startswith("/axode/twist/"))
        assert len(twist_topics) == 7  # every link relative to the ground of the eight-bar
        assert all(topics[t] == "geometry_msgs/msg/TwistStamped" for t in twist_topics)
        assert len(msgs) == len(exp)
        for m, e in zip(msgs, exp):
            assert (m.header.stamp.sec, m.header.stamp.nanosec) == (e["sec"], e["nanosec"])
            assert m.header.frame_id == "world"
            assert m.mechanism == e["mechanism"]
            assert len(m.axes) == len(e["axes"]) == 28
            for ax, (a, b, motion, cls, d, p, pitch, rate) in zip(m.axes, e["axes"]):
                assert (ax.motion, ax.axis_class) == (motion, cls)
                # Bit-exact: CDR carries the doubles unchanged, JSON prints them round-trip.
                assert [ax.direction.x, ax.direction.y, ax.direction.z] == d
                assert [ax.point.x, ax.point.y, ax.point.z] == p
                assert (ax.pitch, ax.rate) == (pitch, rate)
    # rosbag2 metadata agrees with the content
    with AnyReader([bags[0]]) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
    assert counts["/axode/axes"] == 400 and counts["/axode/markers"] == 400


def test_sigterm_finalizes_and_csv_rows(tmp_path):
    ipc = ipc_args(tmp_path)
    out = tmp_path / "out"
    logger = start_logger(tmp_path, ipc, out, "--format", "csv")
    publish(ipc, 50, 200.0)
    rows = lambda: sum(len(c.read_text().splitlines()) for c in out.glob("*.csv"))
    wait_until(lambda: rows() == 1 + 50 * 28, "50 frames in the CSV file", logger)
    stop(logger, signal.SIGTERM)
    csvs = sorted(out.glob("*.csv"))
    assert len(csvs) == 1
    lines = csvs[0].read_text().splitlines()
    assert lines[0].startswith("sequence,stamp_sec")
    assert len(lines) == 1 + 50 * 28
    assert [int(l.split(",")[0]) for l in lines[1::28]] == list(range(50))


def test_kill9_leaves_flushed_chunks_readable_and_restart_resumes(tmp_path):
    from mcap.reader import make_reader

    ipc = ipc_args(tmp_path)
    out1, out2 = tmp_path / "out1", tmp_path / "out2"
    logger = start_logger(tmp_path, ipc, out1, "--format", "mcap", "--flush-ms", "50",
                          "--history", "1000", "--buffer", "1024")
    # Publish 1.5 s at 500 Hz in the background; kill the logger half way; restart it.
    pub = subprocess.Popen(
        [str(BIN), "publish", "--config", str(ROOT / "config" / "logger.yaml"), *ipc,
         "--history", "1000", "--buffer", "1024",
         "--fixture", str(FLYER), "--count", "750", "--rate", "500"],
        stdout=subprocess.PIPE, text=True)
    # Killed once more than 100 frames are flushed (at 500 Hz, about half way).
    wait_until(lambda: len(recorded("*.mcap", out1)) > 100, "100 frames flushed", logger)
    logger.send_signal(signal.SIGKILL)
    logger.wait(timeout=TIMEOUT)
    logger2 = start_logger(tmp_path, ipc, out2, "--format", "mcap",
                           "--history", "1000", "--buffer", "1024")
    pub_out, _ = pub.communicate(timeout=TIMEOUT)
    wait_until(lambda: recorded("*.mcap", out2)[-1:] == [749], "frame 749 recorded", logger2)
    summary2 = stop(logger2)
    # The killed file: no footer, but every message of the flushed chunks is readable.
    killed = sorted(out1.glob("*.mcap"))
    assert len(killed) == 1
    seq1 = axes_sequences(killed[0])
    assert len(seq1) > 100, (len(seq1), logs(logger))
    assert seq1 == list(range(seq1[0], seq1[0] + len(seq1)))
    # The restarted logger got the publisher's history, then everything after it.
    topics, msgs = read_axes(sorted(out2.glob("*.mcap"))[0])
    with open(sorted(out2.glob("*.mcap"))[0], "rb") as f:
        seq2 = [m.sequence for _s, c, m in make_reader(f).iter_messages() if c.topic == "/axode/axes"]
    assert seq2 == list(range(seq2[0], 750)), (seq2[:3], seq2[-3:])
    # Nothing lost across the crash: the two files together hold every frame.
    assert set(seq1) | set(seq2) == set(range(750)), sorted(set(range(750)) - set(seq1) - set(seq2))[:10]
    assert "0 missing" in summary2, summary2


def test_recover_makes_a_kill9_rosbag2_directory_readable(tmp_path):
    import yaml
    from mcap.reader import make_reader
    from mcap.records import Channel, Message
    from mcap.stream_reader import StreamReader
    from rosbags.rosbag2 import Reader

    ipc = ipc_args(tmp_path)
    out = tmp_path / "out"
    logger = start_logger(tmp_path, ipc, out, "--format", "rosbag2", "--flush-ms", "50")
    pub = subprocess.Popen(
        [str(BIN), "publish", "--config", str(ROOT / "config" / "logger.yaml"), *ipc,
         "--fixture", str(FLYER), "--count", "750", "--rate", "500"],
        stdout=subprocess.PIPE, text=True)
    # Killed once more than 100 frames are flushed (at 500 Hz, about half way).
    wait_until(lambda: len(recorded("*/*.mcap", out)) > 100, "100 frames flushed", logger)
    logger.send_signal(signal.SIGKILL)
    logger.wait(timeout=TIMEOUT)
    pub.communicate(timeout=TIMEOUT)
    bags = [d for d in out.iterdir() if d.is_dir()]
    assert len(bags) == 1
    bag = bags[0]
    killed = sorted(bag.glob("*.mcap"))
    assert len(killed) == 1
    # What a streaming reader gets out of the killed file, read before the in-place recovery.
    counts, log_times, axes_seq, topic_of = {}, [], [], {}
    with open(killed[0], "rb") as f:
        try:
            for record in StreamReader(f, skip_magic=False).records:
                if isinstance(record, Channel):
                    topic_of[record.id] = record.topic
                elif isinstance(record, Message):
                    topic = topic_of[record.channel_id]
                    counts[topic] = counts.get(topic, 0) + 1
                    log_times.append(record.log_time)
                    if topic == "/axode/axes":
                        axes_seq.append(record.sequence)
        except Exception as exc:  # the unfinished tail
            print("killed file ends with", type(exc).__name__, exc)
    total = sum(counts.values())
    assert len(axes_seq) > 100, len(axes_seq)
    assert axes_seq == list(range(axes_seq[0], axes_seq[0] + len(axes_seq)))
    # The killed logger never rewrote metadata.yaml after creating the bag.
    stale = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert stale["message_count"] < total, stale

    r = subprocess.run([str(BIN), "recover", str(bag), "--json"],
                       capture_output=True, text=True, timeout=TIMEOUT)
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert [(f["file"], f["action"]) for f in report["files"]] == [(killed[0].name, "recovered")]
    # At least what the streaming reader got: recover also salvages the complete records
    # of the chunk the kill cut (a streaming reader stops at that unfinished chunk).
    rcounts = {t: c["messages"] for t, c in report["topics"].items()}
    rtotal = report["messages"]
    assert rtotal >= total and all(rcounts.get(t, 0) >= n for t, n in counts.items()), \
        (rcounts, counts)
    assert sorted(p.name for p in bag.iterdir()) == sorted([killed[0].name, "metadata.yaml"])

    # metadata.yaml agrees with the content.
    meta = yaml.safe_load((bag / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert meta["storage_identifier"] == "mcap"
    assert meta["message_count"] == rtotal
    assert meta["relative_file_paths"] == [killed[0].name]
    assert [(f["path"], f["message_count"]) for f in meta["files"]] == [(killed[0].name, rtotal)]
    assert meta["starting_time"]["nanoseconds_since_epoch"] == min(log_times)
    assert meta["duration"]["nanoseconds"] >= max(log_times) - min(log_times)
    assert {t["topic_metadata"]["name"]: t["message_count"]
            for t in meta["topics_with_message_count"]} == rcounts

    # The independent reader opens the bag and reads every message.
    with Reader(bag) as reader:
        assert reader.message_count == rtotal
        assert reader.start_time == min(log_times)
        assert reader.end_time - 1 - reader.start_time == meta["duration"]["nanoseconds"]
        assert {c.topic: c.msgcount for c in reader.connections} == rcounts
        got = {}
        for conn, _t, _raw in reader.messages():
            got[conn.topic] = got.get(conn.topic, 0) + 1
    assert got == rcounts
    topics, msgs = read_axes(bag)
    assert topics["/axode/axes"] == "axode_msgs/msg/ScrewAxisArray"
    assert len(msgs) == rcounts["/axode/axes"] and all(len(m.axes) == 28 for m in msgs)
    # ... and so does mcap's indexed reader, with the same sequence numbers.
    with open(killed[0], "rb") as f:
        reader = make_reader(f)
        assert reader.get_summary() is not None
        seq = [m.sequence for _s, c, m in reader.iter_messages() if c.topic == "/axode/axes"]
    assert seq[:len(axes_seq)] == axes_seq
    assert seq == list(range(seq[0], seq[0] + len(seq)))
