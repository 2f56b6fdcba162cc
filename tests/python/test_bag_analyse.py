"""`axode analyse` on bags written by Python `rosbags` itself (not by this project): a
rosbag2 directory (storage sqlite3, and mcap with and without zstd chunk compression)
holding a /robot_description (std_msgs/String, the text of urdf/fourbar.urdf) and
synthetic /joint_states (sensor_msgs/JointState) of that crank-rocker four-bar, both
crank-only and all-joints (positions consistent with the loop closure, from a small
closed-form four-bar solver below). Every instant centre axode prints is compared with
the closed form (the instant centre of coupler/ground is the intersection of the crank
and rocker lines; of crank/rocker the intersection of the coupler line and the ground
line; the other four are the pins), and the angular rates with the instant-centre
velocity relations, to 1e-9 relative. A bag with an unreachable instant in the middle
reports it and analyses the others.

Run by tests/run (pytest in the venv; the file name matches its `test_bag*.py`). Needs
the debug build of `axode` (AXODE_BIN overrides); skips, saying why, when it is missing.
"""

import csv
import io
import json
import math
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
BIN = Path(os.environ.get("AXODE_BIN", ROOT / "target" / "debug" / "axode"))
URDF = ROOT / "urdf" / "fourbar.urdf"
TOL = 1e-9
TIMEOUT = 120

# urdf/fourbar.urdf: ground pivots A, D; crank AB (along +y at crank_joint = 0), coupler
# BC, rocker DC; C0 is the rocker pin at the written pose (all joints 0).
A = (0.0, 0.0)
D = (0.4, 0.0)
R2, R3, R4 = 0.1, 0.35, 0.3
B0 = (0.0, 0.1)
C0 = (0.298721895053173, 0.282387580212692)
JOINTS = ["crank_joint", "coupler_joint", "rocker_joint", "rocker_pin"]


def sub(p, q):
    return (p[0] - q[0], p[1] - q[1])


def cross(u, v):
    return u[0] * v[1] - u[1] * v[0]


def dot(u, v):
    return u[0] * v[0] + u[1] * v[1]


def ang(u):
    return math.atan2(u[1], u[0])


def wrap(a):
    return math.atan2(math.sin(a), math.cos(a))


def closure(q1):
    """The four-bar closed in closed form for crank angle q1, on the written pose's
    assembly branch (C on the side of BD where C0 is: the triangle BCD never flattens for
    this Grashof crank-rocker). Returns B, C and the four joint values."""
    t2 = math.pi / 2 + q1
    b = (A[0] + R2 * math.cos(t2), A[1] + R2 * math.sin(t2))
    bd = sub(D, b)
    d = math.hypot(*bd)
    # Circle (B, R3) and circle (D, R4).
    x = (d * d + R3 * R3 - R4 * R4) / (2 * d)
    h = math.sqrt(R3 * R3 - x * x)
    ex = (bd[0] / d, bd[1] / d)
    ey = (-ex[1], ex[0])
    branch = 1.0 if cross(sub(D, B0), sub(C0, B0)) > 0 else -1.0
    c = (b[0] + x * ex[0] + branch * h * ey[0], b[1] + x * ex[1] + branch * h * ey[1])
    assert cross(bd, sub(c, b)) * branch > 0
    phi3 = ang(sub(c, b)) - ang(sub(C0, B0))  # coupler's absolute rotation
    q3 = wrap(ang(sub(c, D)) - ang(sub(C0, D)))
    q2 = wrap(phi3 - q1)
    q4 = wrap(q3 - q1 - q2)
    return b, c, [q1, q2, q3, q4]


def intersect(p1, p2, p3, p4):
    """The intersection of line p1p2 and line p3p4."""
    d1, d2 = sub(p2, p1), sub(p4, p3)
    den = cross(d1, d2)
    t = cross(sub(p3, p1), d2) / den
    return (p1[0] + t * d1[0], p1[1] + t * d1[1])


def expected(q1, w2):
    """Every pair's instant centre and relative angular rate (motion of b relative to a)
    for crank angle q1 and crank rate w2, from the instant-centre relations."""
    b, c, _ = closure(q1)
    i13 = intersect(A, b, D, c)  # coupler / ground
    i24 = intersect(b, c, A, D)  # crank / rocker
    # v_B = w2 z x (B - A) = w3 z x (B - I13); v_C = w3 z x (C - I13) = w4 z x (C - D).
    w3 = w2 * dot(sub(b, A), sub(b, i13)) / dot(sub(b, i13), sub(b, i13))
    w4 = w3 * dot(sub(c, D), sub(c, i13)) / dot(sub(c, D), sub(c, D))
    w = {"ground": 0.0, "crank": w2, "coupler": w3, "rocker": w4}
    centre = {
        frozenset(["ground", "crank"]): A,
        frozenset(["crank", "coupler"]): b,
        frozenset(["coupler", "rocker"]): c,
        frozenset(["ground", "rocker"]): D,
        frozenset(["ground", "coupler"]): i13,
        frozenset(["crank", "rocker"]): i24,
    }
    return centre, w


def close(x, y, scale):
    return abs(x - y) <= TOL * max(abs(y), scale)


def binary_or_skip():
    if not BIN.exists():
        print(f"skipping: axode is not built at {BIN}")
        pytest.skip(f"axode is not built at {BIN} (cargo build first, or set AXODE_BIN)")
    try:
        import rosbags  # noqa: F401
    except ImportError as e:
        pytest.skip(f"rosbags is not installed ({e}); pip install -r tests/python/requirements.txt")


def write_bag(path: Path, storage: str, states, compress: bool = False, description=True):
    """A rosbag2 bag written by rosbags: the description at t0, then one JointState per
    entry of `states` ((names, positions, velocities)), 10 ms apart, stamped as logged."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode
    from rosbags.typesys import Stores, get_typestore
    import numpy as np

    ts = get_typestore(Stores.ROS2_HUMBLE)
    JointState = ts.types["sensor_msgs/msg/JointState"]
    Header = ts.types["std_msgs/msg/Header"]
    Time = ts.types["builtin_interfaces/msg/Time"]
    String = ts.types["std_msgs/msg/String"]
    plugin = StoragePlugin.MCAP if storage == "mcap" else StoragePlugin.SQLITE3
    t0 = 1_700_000_000 * 10**9
    writer = Writer(path, version=9, storage_plugin=plugin)
    if compress:
        writer.set_compression(CompressionMode.STORAGE, CompressionFormat.ZSTD)
    with writer as w:
        cjs = w.add_connection("/joint_states", JointState.__msgtype__, typestore=ts)
        if description:
            crd = w.add_connection("/robot_description", String.__msgtype__, typestore=ts)
            w.write(crd, t0, ts.serialize_cdr(String(data=URDF.read_text()), String.__msgtype__))
        for i, (names, pos, vel) in enumerate(states):
            t = t0 + (i + 1) * 10_000_000
            msg = JointState(
                header=Header(stamp=Time(sec=t // 10**9, nanosec=t % 10**9), frame_id=""),
                name=list(names),
                position=np.array(pos, dtype=np.float64),
                velocity=np.array(vel, dtype=np.float64),
                effort=np.array([], dtype=np.float64),
            )
            w.write(cjs, t, ts.serialize_cdr(msg, JointState.__msgtype__))
    return t0


def analyse(bag: Path, *extra: str, check=True) -> subprocess.CompletedProcess:
    p = subprocess.run([str(BIN), "analyse", str(bag), *extra], capture_output=True,
                       text=True, timeout=TIMEOUT)
    if check:
        assert p.returncode == 0, p.stderr
    return p


def rows_by_stamp(text: str):
    """The CSV output as {stamp: {(a, b): row}}."""
    out = {}
    for r in csv.DictReader(io.StringIO(text)):
        out.setdefault(r["stamp"], {})[(r["a"], r["b"])] = r
    return out


def stamp_of(t0: int, i: int) -> str:
    t = t0 + (i + 1) * 10_000_000
    return f"{t // 10**9}.{t % 10**9:09d}"


def check_instant(pairs: dict, q1: float, w2):
    """Every pair of one instant against the closed form (rates when w2 is given)."""
    centre, w = expected(q1, w2 if w2 is not None else 1.0)
    assert {frozenset(k) for k in pairs} == set(centre), pairs.keys()
    for (a, b), r in pairs.items():
        assert r["motion"] == "screw", r
        px, py = float(r["px"]), float(r["py"])
        ex, ey = centre[frozenset([a, b])]
        assert close(px, ex, 0.1) and close(py, ey, 0.1), (a, b, q1, (px, py), (ex, ey))
        assert abs(float(r["pz"])) <= TOL * 0.1 and abs(abs(float(r["dz"])) - 1) <= TOL, r
        if w2 is not None:
            wz = float(r["wz"])
            assert close(wz, w[b] - w[a], abs(w2)), (a, b, q1, wz, w[b] - w[a])


CRANK = [-0.9 + 0.15 * k for k in range(13)]


@pytest.mark.parametrize("storage,compress", [("sqlite3", False), ("mcap", False), ("mcap", True)])
def test_crank_only_instants_match_the_closed_form(tmp_path, storage, compress):
    binary_or_skip()
    states = [(["crank_joint"], [q], [2.0]) for q in CRANK]
    bag = tmp_path / "bag"
    t0 = write_bag(bag, storage, states, compress=compress)
    p = analyse(bag)
    rows = rows_by_stamp(p.stdout)
    assert len(rows) == len(CRANK), p.stderr
    for i, q in enumerate(CRANK):
        check_instant(rows[stamp_of(t0, i)], q, 2.0)
    assert f"analysed {len(CRANK)} of {len(CRANK)} joint states" in p.stderr, p.stderr


@pytest.mark.parametrize("storage", ["sqlite3", "mcap"])
def test_all_joints_instants_match_the_closed_form(tmp_path, storage):
    """Every joint given, at positions consistent with the closure (no rates: the
    centres do not depend on them)."""
    binary_or_skip()
    states = []
    for q in CRANK:
        _, _, qs = closure(q)
        states.append((JOINTS, qs, []))
    bag = tmp_path / "bag"
    t0 = write_bag(bag, storage, states)
    p = analyse(bag, "--format", "jsonl")
    lines = [json.loads(x) for x in p.stdout.splitlines()]
    assert len(lines) == len(CRANK)
    for i, (q, line) in enumerate(zip(CRANK, lines)):
        t = t0 + (i + 1) * 10_000_000
        assert line["stamp"] == {"sec": t // 10**9, "nanosec": t % 10**9}
        assert line["log_time_ns"] == t and line["error"] is None and line["mobility"] == 1
        pairs = {}
        for pr in line["pairs"]:
            pairs[(pr["a"], pr["b"])] = {
                "motion": pr["motion"], "px": pr["point"][0], "py": pr["point"][1],
                "pz": pr["point"][2], "dz": pr["direction"][2], "wz": pr["twist"][2]}
        check_instant(pairs, q, None)


def test_an_unreachable_instant_is_reported_and_the_others_analysed(tmp_path):
    """The rocker alone at an angle it cannot reach (it swings between about -0.15 and
    0.55 rad of its written pose): that instant fails, with its stamp, and every other
    one is analysed as if it were not there."""
    binary_or_skip()
    states = [(["crank_joint"], [q], [2.0]) for q in CRANK]
    bad = 6
    states.insert(bad, (["rocker_joint"], [2.5], []))
    bag = tmp_path / "bag"
    t0 = write_bag(bag, "sqlite3", states)
    p = analyse(bag)
    rows = rows_by_stamp(p.stdout)
    assert stamp_of(t0, bad) not in rows
    assert len(rows) == len(CRANK)
    for i, q in enumerate(CRANK):
        check_instant(rows[stamp_of(t0, i if i < bad else i + 1)], q, 2.0)
    assert f"stamp {stamp_of(t0, bad)}" in p.stderr, p.stderr
    n = len(states)
    assert f"analysed {n - 1} of {n} joint states" in p.stderr and "1 not analysed" in p.stderr


def test_mcap_output_is_a_ros2_bag_rosbags_reads(tmp_path):
    """`--format mcap`: /axode/axes as axode_msgs/msg/ScrewAxisArray, read back by rosbags
    with the schema embedded in the file; the centres are the closed form's."""
    binary_or_skip()
    from rosbags.highlevel import AnyReader

    states = [(["crank_joint"], [q], [2.0]) for q in CRANK]
    bag = tmp_path / "bag"
    t0 = write_bag(bag, "mcap", states)
    out = tmp_path / "axes.mcap"
    analyse(bag, "--format", "mcap", "-o", str(out))
    with AnyReader([out]) as r:
        conns = [c for c in r.connections if c.topic == "/axode/axes"]
        assert [c.msgtype for c in conns] == ["axode_msgs/msg/ScrewAxisArray"]
        msgs = [(t, r.deserialize(raw, c.msgtype)) for c, t, raw in r.messages(connections=conns)]
    assert len(msgs) == len(CRANK)
    for i, (q, (t, m)) in enumerate(zip(CRANK, msgs)):
        assert t == t0 + (i + 1) * 10_000_000
        assert m.header.stamp.sec * 10**9 + m.header.stamp.nanosec == t
        assert m.header.frame_id == "ground" and m.mobility == 1
        pairs = {(ax.a, ax.b): {"motion": "screw" if ax.motion == 0 else str(ax.motion),
                                "px": ax.point.x, "py": ax.point.y, "pz": ax.point.z,
                                "dz": ax.direction.z, "wz": ax.twist.angular.z}
                 for ax in m.axes}
        check_instant(pairs, q, 2.0)


def test_urdf_option_replaces_a_missing_description(tmp_path):
    """No /robot_description in the bag: an error naming the topic, unless --urdf."""
    binary_or_skip()
    states = [(["crank_joint"], [q], [2.0]) for q in CRANK[:3]]
    bag = tmp_path / "bag"
    t0 = write_bag(bag, "mcap", states, description=False)
    p = analyse(bag, check=False)
    assert p.returncode != 0 and "/robot_description" in p.stderr, p.stderr
    assert "panicked" not in p.stderr
    p = analyse(bag, "--urdf", str(URDF), "--pairs", "ground/coupler", "--base-frame", "ground")
    rows = rows_by_stamp(p.stdout)
    for i, q in enumerate(CRANK[:3]):
        pairs = rows[stamp_of(t0, i)]
        assert list(pairs) == [("ground", "coupler")]
        r = pairs[("ground", "coupler")]
        centre, w = expected(q, 2.0)
        ex, ey = centre[frozenset(["ground", "coupler"])]
        assert close(float(r["px"]), ex, 0.1) and close(float(r["py"]), ey, 0.1)
        assert close(float(r["wz"]), w["coupler"], 2.0)
