//! axode_node against a real foreign DDS peer: a Python client on Cyclone DDS
//! (tests/python/axode_peer.py, PyPI `cyclonedds` in the venv that tests/run creates)
//! publishing JointState as an rclpy node does and recording the node's outputs, which
//! are checked against the library's AxisTable for the same positions.
//!
//! Loopback only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for the node, a Cyclone config
//! on `lo` without multicast for the peer); each test on its own ROS_DOMAIN_ID; every
//! process is bounded in time (`--exit-after` for the node, a timeout for the peer).
//! The Python interpreter is `$AXODE_PYTHON`, else `.venv/bin/python`.
#![cfg(feature = "ros")]

#[path = "common/ros.rs"]
mod ros_common;
use axode::axis_table::compute_axis_table;
use axode::isa::line_distance;
use axode::math::Vec3;
use axode::position::PositionSolver;
use axode::velocity::{self, Input};
use axode::{Isa, Workspace};
use ros_common::{js, peer, root, v3, NodeProcess};
use serde_json::{json, Value};
use std::time::{Duration, Instant};

/// The node as these tests run it: `Node::start` and the memory probe.
type Node = NodeProcess;

trait InteropNode {
    fn start(domain: u16, args: &[&str]) -> Node;
    fn rss_kb(&self) -> u64;
}

impl InteropNode for NodeProcess {
    /// `args`: the node's own options, then `--ros-args` and the ROS arguments.
    fn start(domain: u16, args: &[&str]) -> Node {
        let (options, ros_args) = match args.iter().position(|a| *a == "--ros-args") {
            Some(i) => (&args[..i], &args[i + 1..]),
            None => (args, &[][..]),
        };
        // These tests cover DDS; the iceoryx2 fan-out has its own (tests/ros_ipc.rs), so
        // it is off here and parallel nodes cannot meet on the default service.
        let mut ros_args = ros_args.to_vec();
        ros_args.extend(["-p", "ipc.enabled:=false"]);
        NodeProcess::spawn(domain, options, &ros_args, &[])
    }

    /// Resident memory in kB.
    fn rss_kb(&self) -> u64 {
        let s = std::fs::read_to_string(format!("/proc/{}/status", self.pid())).unwrap();
        s.lines()
            .find_map(|l| l.strip_prefix("VmRSS:"))
            .and_then(|v| v.split_whitespace().next())
            .and_then(|v| v.parse().ok())
            .unwrap()
    }
}

/// The library's answer for a sequence of (partial) joint states, the last one being the
/// instant: every pair's (a, b) -> (Isa of b rel. a, twist [w; v]).
struct Expected {
    pairs: Vec<(String, String, Option<Isa>, axode::Twist, bool)>,
    mobility: usize,
}

impl Expected {
    /// The twist of b relative to a (the table holds one order of each pair).
    fn twist(&self, a: &str, b: &str) -> axode::Twist {
        self.pairs
            .iter()
            .find_map(|(pa, pb, _, tw, _)| {
                if pa == a && pb == b {
                    Some(*tw)
                } else if pa == b && pb == a {
                    Some(-*tw)
                } else {
                    None
                }
            })
            .unwrap_or_else(|| panic!("no pair {a}/{b}"))
    }
}

fn expected(urdf: &str, states: &[(&[&str], &[f64])], rates: Option<&[f64]>) -> Expected {
    let model = axode::urdf::load_file(&root().join(urdf)).unwrap();
    let mut solver = PositionSolver::new(&model);
    let mut order: Vec<String> = Vec::new();
    let mut known: std::collections::BTreeMap<String, f64> = Default::default();
    for (names, pos) in states {
        for (n, p) in names.iter().zip(pos.iter()) {
            if !known.contains_key(*n) {
                order.push(n.to_string());
            }
            known.insert(n.to_string(), *p);
        }
        let ns: Vec<&str> = order.iter().map(String::as_str).collect();
        let ps: Vec<f64> = order.iter().map(|n| known[n]).collect();
        solver.solve_named(&model, &ns, &ps).unwrap();
    }
    let mech = model.mechanism();
    let mut ws = Workspace::new(mech);
    solver.write_screws(&model, &mut ws).unwrap();
    let an = velocity::analyse(mech, &mut ws, None).unwrap();
    let inputs: Vec<Input> = order
        .iter()
        .take(an.mobility)
        .enumerate()
        .map(|(k, n)| Input {
            joint: model.joints()[model.joint_id(n).unwrap()]
                .mech_joint
                .unwrap(),
            freedom: 0,
            rate: rates.map_or(1.0, |r| r[k]),
        })
        .collect();
    velocity::solve_rates(mech, &mut ws, &inputs).unwrap();
    let table = compute_axis_table(mech, &mut ws);
    let pairs = table
        .pairs()
        .iter()
        .map(|p| {
            (
                mech.link(p.a).name.clone(),
                mech.link(p.b).name.clone(),
                p.axis(),
                p.twist,
                p.primary.is_some(),
            )
        })
        .collect();
    Expected {
        pairs,
        mobility: an.mobility,
    }
}

/// Checks the node's ScrewAxisArray against the library, entry by entry.
fn check_axes(axes: &Value, exp: &Expected, stamp: [u32; 2], frame: &str, unit_rate: bool) {
    assert_eq!(axes["header"]["stamp"]["sec"], stamp[0]);
    assert_eq!(axes["header"]["stamp"]["nanosec"], stamp[1]);
    assert_eq!(axes["header"]["frame_id"], frame);
    assert_eq!(axes["mobility"].as_u64().unwrap() as usize, exp.mobility);
    assert_eq!(axes["unit_rate"].as_bool().unwrap(), unit_rate);
    let list = axes["axes"].as_array().unwrap();
    assert_eq!(list.len(), exp.pairs.len(), "one entry per pair");
    for (a, b, isa, twist, primary) in &exp.pairs {
        let m = list
            .iter()
            .find(|m| m["a"] == a.as_str() && m["b"] == b.as_str())
            .unwrap_or_else(|| panic!("pair {a}/{b} missing"));
        let tw = &m["twist"];
        let got_w = v3(&tw["angular"]);
        let got_v = v3(&tw["linear"]);
        let scale = 1.0 + twist.w.norm() + twist.v.norm();
        assert!(
            (got_w - twist.w).norm() <= 1e-9 * scale && (got_v - twist.v).norm() <= 1e-9 * scale,
            "{a}/{b}: twist {got_w:?} {got_v:?} vs {twist:?}"
        );
        assert_eq!(
            m["axis_class"].as_u64().unwrap() == 1,
            *primary,
            "{a}/{b} class"
        );
        match isa {
            Some(Isa::Screw {
                direction,
                point,
                pitch,
                ..
            }) => {
                let d = v3(&m["direction"]);
                let p = v3(&m["point"]);
                assert!(d.cross(direction).norm() < 1e-9, "{a}/{b} direction");
                let dist = line_distance(p, d, *point, *direction);
                assert!(
                    dist < 1e-9 * (1.0 + point.norm()),
                    "{a}/{b}: axes {dist} apart"
                );
                assert!((m["pitch"].as_f64().unwrap() - pitch).abs() < 1e-9);
                assert!(m["has_axis"].as_bool().unwrap());
            }
            Some(Isa::Translation { direction, .. }) => {
                assert!(v3(&m["direction"]).cross(direction).norm() < 1e-9);
                assert!(m["has_axis"].as_bool().unwrap());
            }
            Some(Isa::Rest) | None => assert!(!m["has_axis"].as_bool().unwrap()),
        }
    }
}

/// Every marker finite, no (ns, id) twice, each pair's axis segment on the axis.
fn check_markers(markers: &Value, axes: &Value) {
    let list = markers["markers"].as_array().unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for m in list {
        let key = (
            m["ns"].as_str().unwrap().to_string(),
            m["id"].as_i64().unwrap(),
        );
        if m["action"] != 3 {
            assert!(seen.insert(key.clone()), "duplicate marker {key:?}");
        }
        let s = m.to_string();
        assert!(
            !s.contains("NaN") && !s.contains("inf"),
            "non-finite marker {s}"
        );
        assert_eq!(m["header"]["stamp"], axes["header"]["stamp"]);
        assert_eq!(m["header"]["frame_id"], axes["header"]["frame_id"]);
    }
    for ax in axes["axes"].as_array().unwrap() {
        let ns = format!(
            "{}/{}",
            ax["a"].as_str().unwrap(),
            ax["b"].as_str().unwrap()
        );
        let seg = list
            .iter()
            .find(|m| m["ns"] == ns.as_str() && m["id"] == 0 && m["action"] == 0);
        if !ax["has_axis"].as_bool().unwrap() {
            assert!(seg.is_none(), "{ns}: no axis, no marker");
            continue;
        }
        let seg = seg.unwrap_or_else(|| panic!("{ns}: no axis marker"));
        let pts = seg["points"].as_array().unwrap();
        assert_eq!(pts.len(), 2);
        let (p0, p1) = (v3(&pts[0]), v3(&pts[1]));
        let d = v3(&ax["direction"]);
        match ax["motion"].as_u64().unwrap() {
            1 => {
                // Translation: an ARROW along the direction.
                assert_eq!(seg["type"], 0, "{ns}: translation drawn as an arrow");
                assert!((p1 - p0).normalize().cross(&d).norm() < 1e-9);
            }
            _ => {
                assert_eq!(seg["type"], 5, "{ns}: finite axis drawn as a line");
                let pt = v3(&ax["point"]);
                for q in [p0, p1] {
                    let off = (q - pt) - d * (q - pt).dot(&d);
                    assert!(
                        off.norm() < 1e-9,
                        "{ns}: segment off the axis by {}",
                        off.norm()
                    );
                }
            }
        }
        let label = list
            .iter()
            .find(|m| m["ns"] == ns.as_str() && m["id"] == 2)
            .unwrap_or_else(|| panic!("{ns}: no label"));
        assert_eq!(label["type"], 9);
        assert!(label["text"].as_str().unwrap().starts_with(&ns));
    }
}

fn stamps(report: &Value, key: &str) -> Vec<[u64; 2]> {
    report["stamps"][key]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| [s[0].as_u64().unwrap(), s[1].as_u64().unwrap()])
        .collect()
}

fn assert_ok(report: &Value, node: &Node) {
    assert!(
        report["ok"].as_bool().unwrap(),
        "peer: {}\nnode stderr:\n{}",
        report["errors"],
        node.stderr()
    );
}

const T: Duration = Duration::from_secs(60);

#[test]
fn fourbar_axes_markers_and_twists_match_the_library() {
    let domain = 171;
    let mut node = Node::start(
        domain,
        &["--ros-args", "-p", "urdf_path:=urdf/fourbar.urdf"],
    );
    let spec = json!({
        "twists": ["ground/crank", "ground/coupler", "crank/rocker"],
        "steps": [
            {"publish": js([10, 1], &["crank_joint"], &[0.3], &[2.0]), "until_reply": true},
            {"expect": [10, 1]},
            // No velocities: unit input rate.
            {"publish": js([10, 2], &["crank_joint"], &[0.9], &[]), "until_reply": true},
            {"expect": [10, 2]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let e1 = &r["expect"][0];
    let exp1 = expected(
        "urdf/fourbar.urdf",
        &[(&["crank_joint"], &[0.3])],
        Some(&[2.0]),
    );
    check_axes(&e1["axes"], &exp1, [10, 1], "ground", false);
    check_markers(&e1["markers"], &e1["axes"]);
    // Planar: a sphere at every instant centre, on the axis.
    for ax in e1["axes"]["axes"].as_array().unwrap() {
        let ns = format!(
            "{}/{}",
            ax["a"].as_str().unwrap(),
            ax["b"].as_str().unwrap()
        );
        let s = e1["markers"]["markers"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["ns"] == ns.as_str() && m["id"] == 1)
            .unwrap_or_else(|| panic!("{ns}: no instant centre"));
        assert_eq!(s["type"], 2);
        let c = v3(&s["pose"]["position"]);
        let off = (c - v3(&ax["point"])).cross(&v3(&ax["direction"]));
        assert!(off.norm() < 1e-9);
    }
    // Twists: b relative to a in the base frame, at the measured rate.
    for (pair, (a, b)) in [
        ("ground/crank", ("ground", "crank")),
        ("ground/coupler", ("ground", "coupler")),
        ("crank/rocker", ("crank", "rocker")),
    ] {
        let t = &e1[format!("twist:{pair}")];
        let want = exp1.twist(a, b);
        let w = v3(&t["twist"]["angular"]);
        let v = v3(&t["twist"]["linear"]);
        assert!(
            (w - want.w).norm() < 1e-9 && (v - want.v).norm() < 1e-9,
            "{pair}"
        );
        assert_eq!(t["header"]["frame_id"], "ground");
    }
    // The crank turns at the measured 2 rad/s.
    let gc = &e1["twist:ground/crank"]["twist"]["angular"]["z"];
    assert!((gc.as_f64().unwrap() - 2.0).abs() < 1e-12);
    let e2 = &r["expect"][1];
    let exp2 = expected("urdf/fourbar.urdf", &[(&["crank_joint"], &[0.9])], None);
    check_axes(&e2["axes"], &exp2, [10, 2], "ground", true);
    check_markers(&e2["markers"], &e2["axes"]);
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
}

#[test]
fn partial_unknown_and_malformed_joint_states() {
    let domain = 172;
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-p",
            "urdf_path:=urdf/planar_3rrr.urdf",
            "-p",
            "max_rate:=0",
        ],
    );
    let names = ["base1", "base2", "base3"];
    let spec = json!({
        "steps": [
            {"publish": js([1, 0], &names, &[0.0, 0.0, 0.0], &[]), "until_reply": true},
            // Malformed: length mismatch, NaN position, infinite velocity, duplicate name,
            // velocity length mismatch.
            {"publish": js([2, 0], &["base1"], &[0.1, 0.2], &[])},
            {"sleep": 0.05},
            {"publish": {"stamp": [3, 0], "name": ["base1"], "position": ["nan"], "velocity": []}},
            {"sleep": 0.05},
            {"publish": {"stamp": [4, 0], "name": ["base1"], "position": [0.1], "velocity": ["inf"]}},
            {"sleep": 0.05},
            {"publish": js([5, 0], &["base1", "base1"], &[0.1, 0.1], &[])},
            {"sleep": 0.05},
            {"publish": js([6, 0], &["base1"], &[0.1], &[1.0, 2.0])},
            {"sleep": 0.05},
            // Partial, with a name the model does not have: base1, base3 keep their values.
            {"publish": js([7, 0], &["base2", "no_such_joint"], &[0.05, 3.0], &[]), "until_reply": true},
            {"expect": [7, 0]},
            {"sleep": 0.3},
        ]
    });
    // Python's float() reads "nan" and "inf".
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let got = stamps(&r, "axes");
    for bad in 2..=6 {
        assert!(
            !got.iter().any(|s| s[0] == bad),
            "malformed message {bad} was answered: {got:?}"
        );
    }
    let exp = expected(
        "urdf/planar_3rrr.urdf",
        &[(&names, &[0.0, 0.0, 0.0]), (&["base2"], &[0.05])],
        None,
    );
    let e = &r["expect"][0];
    let frame = e["axes"]["header"]["frame_id"]
        .as_str()
        .unwrap()
        .to_string();
    check_axes(&e["axes"], &exp, [7, 0], &frame, true);
    check_markers(&e["markers"], &e["axes"]);
    let err = node.stderr();
    assert!(err.contains("rejected a JointState"), "{err}");
    assert!(err.contains("no_such_joint"), "{err}");
    assert!(node.stop("TERM"), "SIGTERM: clean exit\n{}", node.stderr());
}

#[test]
fn robot_description_topic_loads_and_reloads_the_model() {
    let domain = 173;
    let mut node = Node::start(domain, &[]);
    let fourbar = std::fs::read_to_string(root().join("urdf/fourbar.urdf")).unwrap();
    let slider = std::fs::read_to_string(root().join("urdf/slider_crank.urdf")).unwrap();
    let spec = json!({
        "steps": [
            {"description": fourbar},
            {"publish": js([1, 0], &["crank_joint"], &[0.4], &[]), "until_reply": true},
            {"expect": [1, 0]},
            {"description": slider},
            {"sleep": 1.0},
            {"publish": js([2, 0], &["crank_joint"], &[0.4], &[]), "until_reply": true},
            {"expect": [2, 0]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let e1 = &r["expect"][0];
    assert_eq!(e1["axes"]["mechanism"], "fourbar");
    let exp1 = expected("urdf/fourbar.urdf", &[(&["crank_joint"], &[0.4])], None);
    check_axes(&e1["axes"], &exp1, [1, 0], "ground", true);
    let e2 = &r["expect"][1];
    assert_eq!(e2["axes"]["mechanism"], "slider_crank");
    let exp2 = expected(
        "urdf/slider_crank.urdf",
        &[(&["crank_joint"], &[0.4])],
        None,
    );
    check_axes(&e2["axes"], &exp2, [1 + 1, 0], "ground", true);
    check_markers(&e2["markers"], &e2["axes"]);
    // The slider translates relative to the ground: drawn as an arrow (checked above);
    // the four-bar's namespaces that are gone were cleared when the model changed.
    let err = node.stderr();
    assert!(err.contains("loaded `slider_crank`"), "{err}");
    assert!(node.stop("TERM"));
}

#[test]
fn burst_of_10000_is_coalesced_and_memory_stays_bounded() {
    let domain = 174;
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "max_rate:=50.0",
        ],
    );
    // Warm up (discovery and first solve), then measure memory around the burst.
    let warm = json!({"steps": [
        {"publish": js([1, 0], &["crank_joint"], &[0.3], &[]), "until_reply": true}
    ]});
    assert_ok(&peer(domain, &warm, T), &node);
    let rss0 = node.rss_kb();
    let n = 10_000;
    let spec = json!({"steps": [
        {"publish": js([2, 0], &["crank_joint"], &[0.3], &[]), "until_reply": true},
        {"burst": {"count": n, "name": ["crank_joint"], "start": 0.3, "step": 1e-5, "sec": 3}},
        {"expect": [3, n - 1], "timeout": 20},
        // Still responsive after the burst.
        {"publish": js([4, 0], &["crank_joint"], &[0.5], &[]), "until_reply": true, "timeout": 10},
        {"expect": [4, 0]},
    ]});
    let t0 = Instant::now();
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let rss1 = node.rss_kb();
    let answered = stamps(&r, "markers").iter().filter(|s| s[0] == 3).count();
    let burst_s = r["burst_publish_s"].as_f64().unwrap();
    eprintln!(
        "burst of {n} in {burst_s:.2} s: {answered} marker arrays, RSS {rss0} -> {rss1} kB, {:.1} s total",
        t0.elapsed().as_secs_f64()
    );
    // Coalesced: at most max_rate updates per second of burst (+ slack for the tail).
    assert!(
        (answered as f64) <= 50.0 * (burst_s + 1.0) + 5.0,
        "{answered} updates for a {burst_s:.2} s burst at max_rate 50"
    );
    // The newest state was computed: the last message's position.
    let last = &r["expect"][0]["axes"];
    let exp = expected(
        "urdf/fourbar.urdf",
        &[(&["crank_joint"], &[0.3 + (n - 1) as f64 * 1e-5])],
        None,
    );
    check_axes(last, &exp, [3, n as u32 - 1], "ground", true);
    assert!(rss1 < rss0 + 30_000, "memory grew from {rss0} to {rss1} kB");
    assert!(node.stop("TERM"));
}

#[test]
fn node_restart_while_the_peer_keeps_running() {
    let domain = 175;
    let urdf = ["--ros-args", "-p", "urdf_path:=urdf/fourbar.urdf"];
    let mut first = Node::start(domain, &urdf);
    let spec = json!({"twists": ["ground/rocker"], "steps": [
        {"publish": js([1, 0], &["crank_joint"], &[0.3], &[]), "until_reply": true},
        {"sleep": 6.0},
        {"publish": js([2, 0], &["crank_joint"], &[0.6], &[]), "until_reply": true, "timeout": 40},
        {"expect": [2, 0]},
    ]});
    let handle = std::thread::spawn(move || peer(domain, &spec, Duration::from_secs(80)));
    // Let the first node answer, then replace it while the peer runs.
    std::thread::sleep(Duration::from_secs(4));
    assert!(
        first.stop("TERM"),
        "first node: clean exit\n{}",
        first.stderr()
    );
    let mut second = Node::start(domain, &urdf);
    let r = handle.join().unwrap();
    assert_ok(&r, &second);
    let exp = expected("urdf/fourbar.urdf", &[(&["crank_joint"], &[0.6])], None);
    check_axes(&r["expect"][0]["axes"], &exp, [2, 0], "ground", true);
    assert!(r["expect"][0]["twist:ground/rocker"].is_object());
    assert!(second.stop("INT"));
}

#[test]
fn namespace_remaps_and_params_file() {
    let domain = 176;
    let dir = std::env::temp_dir().join(format!("axode_ros_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join("p.yaml");
    std::fs::write(
        &file,
        "/robot1/isa:\n  ros__parameters:\n    urdf_path: urdf/slider_crank.urdf\n    pairs: [ground/slider, crank/slider]\n    marker:\n      labels: false\n",
    )
    .unwrap();
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-r",
            "__ns:=/robot1",
            "-r",
            "__node:=isa",
            "-r",
            "joint_states:=/arm/joint_states",
            "--params-file",
            file.to_str().unwrap(),
        ],
    );
    let spec = json!({"node": "/robot1/isa", "js_topic": "/arm/joint_states",
        "twists": ["ground/slider", "crank/slider"], "steps": [
        {"publish": js([1, 0], &["crank_joint"], &[0.7], &[]), "until_reply": true},
        {"expect": [1, 0]},
    ]});
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let e = &r["expect"][0];
    let axes = e["axes"]["axes"].as_array().unwrap();
    let pairs: Vec<String> = axes
        .iter()
        .map(|a| format!("{}/{}", a["a"].as_str().unwrap(), a["b"].as_str().unwrap()))
        .collect();
    assert_eq!(pairs, ["ground/slider", "crank/slider"]);
    // ground/slider is the prismatic joint: a translation along the guide.
    assert_eq!(axes[0]["motion"], 1);
    assert!(
        e["markers"]["markers"]
            .as_array()
            .unwrap()
            .iter()
            .all(|m| m["type"] != 9),
        "labels off"
    );
    let exp = expected(
        "urdf/slider_crank.urdf",
        &[(&["crank_joint"], &[0.7])],
        None,
    );
    // The twist of crank/slider: slider relative to crank = -(crank rel. slider)...
    let (_, _, _, tw, _) = exp
        .pairs
        .iter()
        .find(|(a, b, ..)| a == "crank" && b == "slider")
        .unwrap();
    let got = &e["twist:crank/slider"]["twist"];
    assert!((v3(&got["angular"]) - tw.w).norm() < 1e-9);
    assert!((v3(&got["linear"]) - tw.v).norm() < 1e-9);
    // The log lines are in rcutils' format with the node's logger name.
    let err = node.stderr();
    let line = err
        .lines()
        .find(|l| l.contains("node /robot1/isa on ROS_DOMAIN_ID"))
        .unwrap_or_else(|| panic!("{err}"));
    let rest = line.strip_prefix("[INFO] [").expect(line);
    let (time, rest) = rest.split_once("] ").expect(line);
    let (secs, nanos) = time.split_once('.').expect(line);
    assert!(
        secs.parse::<u64>().unwrap() > 1_600_000_000 && nanos.len() == 9,
        "{line}"
    );
    assert!(rest.starts_with("[robot1.isa]: node /robot1/isa"), "{line}");
    assert!(node.stop("TERM"));
    let _ = std::fs::remove_dir_all(dir);
}

/// The one wire difference between the Jazzy and the Humble build (cargo feature
/// `humble`): the Gid of rmw_dds_common, 24 bytes in Humble and 16 from Iron on, in the
/// `ros_discovery_info` that `ros2 node list` reads. The Cyclone peer decodes it with
/// the layout of the distro this test was built for and finds the node with its
/// namespace, readers and writers; with the other layout nothing decodes (Cyclone drops
/// the samples that do not fit the type when they arrive, or the peer rejects them).
#[test]
fn discovery_info_has_the_gid_layout_of_the_built_distro() {
    let domain = 177;
    let (right, wrong): (usize, usize) = if cfg!(feature = "humble") && !cfg!(feature = "jazzy") {
        (24, 16)
    } else {
        (16, 24)
    };
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-r",
            "__ns:=/rig",
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
        ],
    );
    let spec = |gid: usize, timeout: u32| {
        json!({"node": "/rig/axode", "steps": [
            {"discovery_info": {"gid_size": gid, "node": "axode", "timeout": timeout}},
        ]})
    };
    let r = peer(domain, &spec(right, 20), T);
    let info = &r["discovery_info"];
    let nodes = info["nodes"].as_array().unwrap();
    assert!(
        !nodes.is_empty(),
        "the node is not in ros_discovery_info: {info}"
    );
    let n = &nodes[0];
    assert_eq!(n["namespace"], "/rig", "{info}");
    // Readers: joint_states and robot_description at least; writers: markers, axes and
    // one twist per selected pair (six for the four-bar).
    assert!(n["readers"].as_u64().unwrap() >= 2, "{info}");
    assert!(n["writers"].as_u64().unwrap() >= 8, "{info}");
    assert_eq!(n["participant_gid"].as_array().unwrap().len(), right);
    // The node is up and its discovery info is transient local: a late reader with the
    // right layout gets it at once (above); with the wrong one nothing decodes.
    let r = peer(domain, &spec(wrong, 5), T);
    let info = &r["discovery_info"];
    assert!(
        info["nodes"].as_array().unwrap().is_empty(),
        "decoded with the other distro's Gid layout: {info}"
    );
    assert_eq!(info["decoded"], 0, "{info}");
    assert!(node.stop("TERM"));
}

/// Outputs nobody subscribes to are not built (rclcpp's `get_subscription_count() > 0`
/// idiom): a subscriber that appears later gets them from its first update on. A first
/// peer takes only markers and axes; a second one, started afterwards against the same
/// node, subscribes to two twists and gets them, with the library's values.
#[test]
fn late_subscribers_get_the_outputs_nobody_took_before() {
    let domain = 178;
    let mut node = Node::start(
        domain,
        &["--ros-args", "-p", "urdf_path:=urdf/fourbar.urdf"],
    );
    let first = json!({"steps": [
        {"publish": js([1, 0], &["crank_joint"], &[0.3], &[]), "until_reply": true},
        {"expect": [1, 0]},
    ]});
    let r = peer(domain, &first, T);
    assert_ok(&r, &node);
    let second = json!({"twists": ["ground/rocker", "crank/coupler"], "steps": [
        {"publish": js([2, 0], &["crank_joint"], &[0.6], &[]), "until_reply": true},
        {"expect": [2, 0]},
    ]});
    let r = peer(domain, &second, T);
    assert_ok(&r, &node);
    let e = &r["expect"][0];
    let exp = expected("urdf/fourbar.urdf", &[(&["crank_joint"], &[0.6])], None);
    check_axes(&e["axes"], &exp, [2, 0], "ground", true);
    for pair in ["ground/rocker", "crank/coupler"] {
        let t = &e[format!("twist:{pair}").as_str()];
        assert!(t.is_object(), "no twist {pair}: {e}");
        let (a, b) = pair.split_once('/').unwrap();
        let want = exp.twist(a, b);
        let w = v3(&t["twist"]["angular"]);
        assert!(
            (w - want.w).norm() < 1e-9 * (1.0 + want.w.norm()),
            "{pair}: {w} vs {}",
            want.w
        );
    }
    assert!(node.stop("TERM"));
}

/// SIGINT/SIGTERM reach the main thread only: every other thread of the node (RustDDS's
/// event loop and discovery, the spinner) keeps them blocked, so a signal never
/// interrupts a middleware thread and the shutdown runs where it is written.
#[test]
fn stop_signals_are_blocked_on_every_thread_but_the_main_one() {
    use axode::node::signals::{blocked_mask, STOP_SIGNAL_BITS};
    let mut node = Node::start(179, &["--ros-args", "-p", "urdf_path:=urdf/fourbar.urdf"]);
    let pid = node.pid();
    let t0 = Instant::now();
    while !node.stderr().contains("parameter services") && t0.elapsed() < Duration::from_secs(20) {
        std::thread::sleep(Duration::from_millis(50));
    }
    std::thread::sleep(Duration::from_millis(300));
    let mut threads = Vec::new();
    for entry in std::fs::read_dir(format!("/proc/{pid}/task")).unwrap() {
        let tid: u32 = entry
            .unwrap()
            .file_name()
            .to_str()
            .unwrap()
            .parse()
            .unwrap();
        let name =
            std::fs::read_to_string(format!("/proc/{pid}/task/{tid}/comm")).unwrap_or_default();
        let mask = blocked_mask(pid, tid).unwrap();
        threads.push((tid, name.trim().to_string(), mask & STOP_SIGNAL_BITS));
    }
    assert!(threads.len() >= 3, "{threads:?}");
    assert!(
        threads.iter().any(|(_, n, _)| n.starts_with("RustDDS")),
        "{threads:?}"
    );
    for (tid, name, blocked) in &threads {
        let want = if *tid == pid { 0 } else { STOP_SIGNAL_BITS };
        assert_eq!(*blocked, want, "thread {tid} `{name}`: {threads:?}");
    }
    assert!(node.stop("INT"), "clean exit on SIGINT\n{}", node.stderr());
    assert!(node.stderr().contains("shutting down"), "{}", node.stderr());
}

/// Every joint of a simulated four-bar in one JointState (as joint_state_broadcaster and
/// simulators publish them), the loop joint included: the node answers with the axes
/// of the crank's instant (issue 16 item 2).
#[test]
fn a_joint_state_naming_every_joint_gets_the_axes_of_its_instant() {
    let domain = 186;
    let model = axode::urdf::load_file(&root().join("urdf/fourbar.urdf")).unwrap();
    let mut solver = PositionSolver::new(&model);
    solver
        .solve_named(&model, &["crank_joint"], &[0.7])
        .unwrap();
    let names = ["crank_joint", "coupler_joint", "rocker_joint", "rocker_pin"];
    let all: Vec<f64> = names
        .iter()
        .map(|n| solver.position(&model, n).unwrap())
        .collect();
    let mut node = Node::start(
        domain,
        &["--ros-args", "-p", "urdf_path:=urdf/fourbar.urdf"],
    );
    let spec = json!({
        "steps": [
            {"publish": js([20, 1], &names, &all, &[]), "until_reply": true},
            {"expect": [20, 1]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let exp = expected("urdf/fourbar.urdf", &[(&["crank_joint"], &[0.7])], None);
    check_axes(&r["expect"][0]["axes"], &exp, [20, 1], "ground", true);
    check_markers(&r["expect"][0]["markers"], &r["expect"][0]["axes"]);
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
}

/// An RSSR driven by its crank alone (the coupler spins idly about its S-S line,
/// mobility 2): the node publishes the determined pairs and marks the coupler's
/// undetermined, with no marker for them (issue 16 item 3).
#[test]
fn an_rssr_driven_by_its_crank_alone_publishes_the_determined_axes() {
    let domain = 188;
    let urdf = "urdf/rssr.urdf";
    let mut node = Node::start(domain, &["--ros-args", "-p", &format!("urdf_path:={urdf}")]);
    let spec = json!({
        "steps": [
            {"publish": js([21, 1], &["crank_joint"], &[0.4], &[2.0]), "until_reply": true},
            {"expect": [21, 1]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    // The library, strict: the crank's rate and any spin rate of the coupler (the
    // determined pairs do not depend on it).
    let model = axode::urdf::load_file(&root().join(urdf)).unwrap();
    let mut solver = PositionSolver::new(&model);
    solver
        .solve_named(&model, &["crank_joint"], &[0.4])
        .unwrap();
    let mech = model.mechanism();
    let mut ws = Workspace::new(mech);
    solver.write_screws(&model, &mut ws).unwrap();
    assert_eq!(velocity::analyse(mech, &mut ws, None).unwrap().mobility, 2);
    let joint = |n: &str| {
        model.joints()[model.joint_id(n).unwrap()]
            .mech_joint
            .unwrap()
    };
    let inputs = [
        Input {
            joint: joint("crank_joint"),
            freedom: 0,
            rate: 2.0,
        },
        Input {
            joint: joint("ball_rz"),
            freedom: 0,
            rate: 0.37,
        },
    ];
    velocity::solve_rates(mech, &mut ws, &inputs).unwrap();
    let table = compute_axis_table(mech, &mut ws);
    let axes = &r["expect"][0]["axes"];
    assert_eq!(axes["mobility"], 2);
    let list = axes["axes"].as_array().unwrap();
    let mut undetermined = 0;
    for m in list {
        let (a, b) = (m["a"].as_str().unwrap(), m["b"].as_str().unwrap());
        if a == "coupler" || b == "coupler" {
            assert_eq!(m["motion"], 3, "{a}/{b}: MOTION_UNDETERMINED");
            assert!(!m["has_axis"].as_bool().unwrap());
            undetermined += 1;
            continue;
        }
        let want = table.twist_between(mech.link_id(a).unwrap(), mech.link_id(b).unwrap());
        let w = v3(&m["twist"]["angular"]);
        let v = v3(&m["twist"]["linear"]);
        assert!(
            (w - want.w).norm() < 1e-9 && (v - want.v).norm() < 1e-9,
            "{a}/{b}: {w:?} {v:?} vs {want:?}"
        );
    }
    assert_eq!(undetermined, 3);
    let markers = r["expect"][0]["markers"]["markers"].as_array().unwrap();
    assert!(markers
        .iter()
        .all(|m| !m["ns"].as_str().unwrap_or("").contains("coupler") || m["action"] != 0));
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
}

/// A delta robot with S-S rods (MJCF, `models/mjcf/delta_ss.xml`: mobility 9, the six
/// rods spin idly) driven by its three arms: the platform's translation matches a finite
/// difference of the position solve; the rods' pairs are undetermined (issue 16 item 3).
#[test]
fn a_delta_robot_driven_by_its_arms_publishes_the_platform_motion() {
    let domain = 180;
    let file = "models/mjcf/delta_ss.xml";
    let arms = ["arm1_hinge", "arm2_hinge", "arm3_hinge"];
    let (q, rates) = ([0.1, 0.2, -0.1], [1.0, -0.5, 0.3]);
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-p",
            &format!("urdf_path:={file}"),
            "-p",
            "pairs:=ground",
        ],
    );
    let spec = json!({
        "steps": [
            {"publish": js([22, 1], &arms, &q, &rates), "until_reply": true},
            {"expect": [22, 1]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    // The platform's velocity by a central difference of the position solve.
    let model = axode::urdf::load_file(&root().join(file)).unwrap();
    let platform = model.link_id("platform").unwrap();
    let at = |t: f64| {
        let mut s = PositionSolver::new(&model);
        let v: Vec<f64> = q.iter().zip(&rates).map(|(q, r)| q + r * t).collect();
        s.solve_named(&model, &arms, &v).unwrap();
        s.poses()[platform].translation.vector
    };
    let h = 1e-6;
    let v_fd = (at(h) - at(-h)) / (2.0 * h);
    let axes = &r["expect"][0]["axes"];
    assert_eq!(axes["mobility"], 9);
    assert_eq!(axes["free_directions"], 6);
    let list = axes["axes"].as_array().unwrap();
    let find = |b: &str| {
        list.iter()
            .find(|m| m["a"] == "world" && m["b"] == b)
            .unwrap_or_else(|| panic!("world/{b}"))
    };
    let p = find("platform");
    assert_eq!(p["motion"], 1, "the platform translates: {p}");
    let w = v3(&p["twist"]["angular"]);
    let v = v3(&p["twist"]["linear"]);
    assert!(w.norm() < 1e-9, "{w:?}");
    assert!((v - v_fd).norm() < 1e-6 * v_fd.norm(), "{v:?} vs {v_fd:?}");
    for rod in ["rod1a", "rod2b", "rod3a"] {
        assert_eq!(find(rod)["motion"], 3, "{rod}: undetermined");
    }
    let arm = find("arm2");
    assert!((v3(&arm["twist"]["angular"]).norm() - 0.5).abs() < 1e-9);
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
}

/// Sticky state (issue 18 item 2): JointStates naming only a passive joint at an
/// unreachable value, then one naming the crank: the node answers the second with the
/// crank's instant, as a fresh node would.
#[test]
fn a_bad_passive_joint_does_not_silence_the_node() {
    let domain = 199;
    let mut node = Node::start(
        domain,
        &["--ros-args", "-p", "urdf_path:=urdf/fourbar.urdf"],
    );
    let spec = json!({
        "steps": [
            {"publish": js([23, 1], &["crank_joint"], &[0.9], &[]), "until_reply": true},
            {"publish": js([23, 2], &["rocker_joint"], &[2.0], &[])},
            {"sleep": 0.3},
            {"publish": js([23, 3], &["rocker_joint"], &[2.0], &[])},
            {"sleep": 0.3},
            {"publish": js([23, 4], &["crank_joint"], &[0.3], &[]), "until_reply": true},
            {"expect": [23, 4]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let exp = expected("urdf/fourbar.urdf", &[(&["crank_joint"], &[0.3])], None);
    check_axes(&r["expect"][0]["axes"], &exp, [23, 4], "ground", true);
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
    // The bad input was seen and reported, not silently dropped.
    let err = node.stderr();
    assert!(err.contains("cannot compute this instant"), "{err}");
}

/// A 50-link model (issue 20 item 5): the axis array of its 1,225 pairs and the capped
/// marker array, both far above 64 KB (DDS fragments them), reach the Cyclone peer
/// whole; the markers are those of `marker.max_pairs` pairs, the base frame's first, and
/// the node says so.
#[test]
fn a_fifty_link_model_sends_its_big_arrays_whole_to_a_foreign_peer() {
    use axode::generate::{Family, Generated};
    let domain = 215;
    let g = Generated::with_links(Family::ScissorLift, 50, 3);
    let dir = std::env::temp_dir().join(format!("axode-big-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = dir.join("scissor50.urdf");
    std::fs::write(&urdf, &g.urdf).unwrap();
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-p",
            &format!("urdf_path:={}", urdf.display()),
            "-p",
            "marker.max_pairs:=120",
        ],
    );
    let spec = json!({
        "steps": [
            {"publish": js([31, 1], &[g.driver.as_str()], &[0.02], &[1.5]), "until_reply": true},
            {"expect": [31, 1]},
        ]
    });
    let r = peer(domain, &spec, T);
    assert_ok(&r, &node);
    let e = &r["expect"][0];
    let exp = expected(
        urdf.to_str().unwrap(),
        &[(&[g.driver.as_str()], &[0.02])],
        Some(&[1.5]),
    );
    assert_eq!(exp.pairs.len(), 50 * 49 / 2);
    let base = e["axes"]["header"]["frame_id"]
        .as_str()
        .unwrap()
        .to_string();
    check_axes(&e["axes"], &exp, [31, 1], &base, false);
    // The markers: every ADD in the namespace of one of 120 pairs, the 49 with the base
    // among them, each with its axis segment.
    let list = e["markers"]["markers"].as_array().unwrap();
    let drawn: std::collections::BTreeSet<&str> = list
        .iter()
        .filter(|m| m["action"] == 0)
        .map(|m| m["ns"].as_str().unwrap())
        .collect();
    assert_eq!(drawn.len(), 120);
    let with_base = drawn
        .iter()
        .filter(|ns| ns.split('/').any(|l| l == base))
        .count();
    assert_eq!(with_base, 49);
    let bytes = serde_json::to_string(&e["markers"]).unwrap().len();
    assert!(bytes > 64 * 1024, "{bytes} bytes of markers");
    // Above 30 links the geometric engine runs on its worker thread: the first answers
    // carry the joints' classes (primary or not), and a later stamp the engine's (some
    // centres found by Kennedy's theorem, class 2). Bounded: 40 stamps, a peer each.
    let kennedy = |axes: &Value| {
        axes["axes"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|m| m["axis_class"] == 2)
            .count()
    };
    let mut found = kennedy(&e["axes"]);
    let mut k = 2;
    while found == 0 && k <= 40 {
        let spec = json!({
            "steps": [
                {"publish": js([31, k], &[g.driver.as_str()], &[0.02], &[1.5]), "until_reply": true},
                {"expect": [31, k]},
            ]
        });
        let r = peer(domain, &spec, T);
        assert_ok(&r, &node);
        found = kennedy(&r["expect"][0]["axes"]);
        k += 1;
    }
    assert!(found > 0, "no Kennedy class after {k} stamps");
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
    assert!(
        node.stderr().contains("markers for 120 of them"),
        "{}",
        node.stderr()
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// `~/axodes` (issue 17 item 4): with `axodes.window` on, the four-bar's coupler trail
/// relative to the ground lies on the normals through its instant centres of the
/// instants in the window, as the axis arrays gave them.
#[test]
fn live_axodes_trace_the_instant_centres_of_the_window() {
    let domain = 216;
    let mut node = Node::start(
        domain,
        &[
            "--ros-args",
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "pairs:=ground",
            "-p",
            "axodes.window:=2.5",
        ],
    );
    // Stamps 1 s apart: the window of 2.5 s keeps the last three instants. The first two
    // (one line: no surface yet, an empty array) by a peer that does not wait for
    // ~/axodes, the others by one that does.
    let steps = |ks: std::ops::Range<u32>| -> Vec<Value> {
        ks.flat_map(|k| {
            [
                json!({"publish": js([40 + k, 0], &["crank_joint"], &[0.2 * k as f64], &[]), "until_reply": true}),
                json!({"expect": [40 + k, 0]}),
            ]
        })
        .collect()
    };
    let first = peer(domain, &json!({"steps": steps(0..2)}), T);
    assert_ok(&first, &node);
    let r = peer(domain, &json!({"axodes": true, "steps": steps(2..5)}), T);
    assert_ok(&r, &node);
    let centre = |e: &Value| -> Vec3 {
        let ax = e["axes"]["axes"]
            .as_array()
            .unwrap()
            .iter()
            .find(|m| m["b"] == "coupler")
            .unwrap()
            .clone();
        v3(&ax["point"])
    };
    let kept: Vec<Vec3> = (0..3).map(|k| centre(&r["expect"][k])).collect();
    let last = &r["expect"][2]["axodes"]["markers"];
    let m = last
        .as_array()
        .unwrap()
        .iter()
        .find(|m| m["ns"] == "axodes/ground/coupler")
        .unwrap_or_else(|| panic!("no coupler axode: {last}"));
    assert_eq!(m["type"], 11, "TRIANGLE_LIST");
    let pts = m["points"].as_array().unwrap();
    assert_eq!(pts.len(), 2 * 6, "two quads between three lines");
    for (q, quad) in pts.chunks(6).enumerate() {
        for (v, p) in quad.iter().enumerate() {
            let c = if [0, 1, 3].contains(&v) {
                kept[q]
            } else {
                kept[q + 1]
            };
            let p = v3(p);
            let off = ((p.x - c.x).powi(2) + (p.y - c.y).powi(2)).sqrt();
            assert!(off < 1e-9, "quad {q} vertex {v}: {off}");
        }
    }
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
}
