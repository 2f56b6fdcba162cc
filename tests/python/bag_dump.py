#!/usr/bin/env python3
"""Prints a logger's rosbag2 directory (or MCAP file) as JSON, read back by Python `rosbags`
(the axis arrays) and the `mcap` reader (the frames' sequence numbers), for tests/ros_ipc.rs:

    bag_dump.py BAG   ->  {"topics": {topic: type}, "counts": {topic: n},
                           "sequences": [...], "axes": [ScrewAxisArray as a dict, ...]}
"""

import json
import sys
from pathlib import Path

from mcap.reader import make_reader
from rosbags.highlevel import AnyReader

TOPIC = "/axode/axes"


def to_dict(m):
    if hasattr(m, "__dataclass_fields__"):
        return {k: to_dict(getattr(m, k)) for k in m.__dataclass_fields__ if k != "__msgtype__"}
    if isinstance(m, (list, tuple)):
        return [to_dict(x) for x in m]
    if hasattr(m, "tolist"):
        return m.tolist()
    if isinstance(m, float) and m != m:
        return "NaN"
    return m


def main():
    bag = Path(sys.argv[1])
    with AnyReader([bag]) as reader:
        topics = {c.topic: c.msgtype for c in reader.connections}
        counts = {c.topic: c.msgcount for c in reader.connections}
        conns = [c for c in reader.connections if c.topic == TOPIC]
        axes = [to_dict(reader.deserialize(raw, c.msgtype))
                for c, _, raw in reader.messages(connections=conns)]
    files = sorted(bag.glob("*.mcap")) if bag.is_dir() else [bag]
    sequences = []
    for f in files:
        with open(f, "rb") as fh:
            sequences += [m.sequence for _s, c, m in make_reader(fh).iter_messages() if c.topic == TOPIC]
    json.dump({"topics": topics, "counts": counts, "sequences": sequences, "axes": axes}, sys.stdout)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()
