//! The parameter services of axode_node against a real foreign client: Python on Cyclone
//! DDS (tests/python/param_client.py, PyPI `cyclonedds` in the venv that tests/run
//! creates) speaking rcl_interfaces with rmw_cyclonedds_cpp's service mapping
//! (`rq/<node>/<service>Request`, `rr/.../<service>Reply`, the `client_guid,
//! sequence_number` header in the payload). The node runs with
//! `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`, so it answers with ros2-client's Cyclone
//! mapping. One test runs the node without `RMW_IMPLEMENTATION` (ros2-client's
//! Enhanced mapping, rmw_fastrtps_cpp's: the plain message in the payload, the request
//! identity outside it) against the client's `--mapping enhanced`.
//!
//! Loopback only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for the node, a Cyclone config
//! on `lo` without multicast for the client); each test on its own ROS_DOMAIN_ID
//! (189, 191..); every process is bounded in time (`--exit-after` for the node, a timeout on
//! every answer of the client, which is killed on drop).
#![cfg(feature = "ros")]

#[path = "common/ros.rs"]
mod ros_common;
use ros_common::{peer, python_script, NodeProcess};
use serde_json::{json, Value};
use std::io::{BufRead, BufReader, Write};
use std::process::{Child, ChildStdin};
use std::sync::mpsc::{channel, Receiver};
use std::time::Duration;

/// Every parameter of the node.
const ALL: [&str; 35] = [
    "axodes.samples",
    "axodes.window",
    "base_frame",
    "cpu_affinity",
    "demo.joint",
    "demo.rate",
    "demo.speed",
    "ipc.enabled",
    "ipc.prefix",
    "ipc.root_path",
    "ipc.service_name",
    "joint_states_qos",
    "keep_warm_rate",
    "logger.enabled",
    "logger.formats",
    "logger.output_dir",
    "logger_config",
    "marker.axis_length",
    "marker.color_by_pitch",
    "marker.instant_centres",
    "marker.labels",
    "marker.line_width",
    "marker.max_pairs",
    "max_rate",
    "max_twist_topics",
    "pairs",
    "robot_description",
    "robot_description_topic",
    "thread_priority",
    "tolerance.closure",
    "tolerance.rank",
    "tolerance.refuse",
    "tolerance.warn",
    "urdf_path",
    "use_sim_time",
];

// rcl_interfaces/msg/ParameterType
const INTEGER: u64 = 2;
const DOUBLE: u64 = 3;
const STRING: u64 = 4;
const BOOL: u64 = 1;
const STRING_ARRAY: u64 = 9;
const INTEGER_ARRAY: u64 = 7;
// visualization_msgs/msg/Marker actions
const ADD: i64 = 0;
const DELETEALL: i64 = 3;

/// The node as these tests run it: `ipc.enabled:=false` first, and a chosen
/// `RMW_IMPLEMENTATION`.
type Node = NodeProcess;

trait ParamsNode {
    fn start(domain: u16, ros_args: &[&str]) -> Node;
    fn start_with(domain: u16, ros_args: &[&str], rmw: Option<&str>) -> Node;
}

impl ParamsNode for NodeProcess {
    /// With `RMW_IMPLEMENTATION=rmw_cyclonedds_cpp`: the Cyclone service mapping.
    fn start(domain: u16, ros_args: &[&str]) -> Node {
        Node::start_with(domain, ros_args, Some("rmw_cyclonedds_cpp"))
    }

    /// With `RMW_IMPLEMENTATION` set to `rmw`, or removed if None.
    fn start_with(domain: u16, ros_args: &[&str], rmw: Option<&str>) -> Node {
        let mut args = vec!["-p", "ipc.enabled:=false"];
        args.extend_from_slice(ros_args);
        NodeProcess::spawn(domain, &[], &args, &[("RMW_IMPLEMENTATION", rmw)])
    }
}

/// tests/python/param_client.py, one JSON command and one JSON answer at a time.
struct Client {
    child: Child,
    stdin: ChildStdin,
    lines: Receiver<String>,
}

impl Client {
    /// With rmw_cyclonedds_cpp's service mapping.
    fn start(domain: u16, node: &str) -> Client {
        Client::start_with(domain, node, "cyclone")
    }

    /// With the client's `--mapping` (`cyclone` or `enhanced`).
    fn start_with(domain: u16, node: &str, mapping: &str) -> Client {
        let mut child = python_script(
            "param_client.py",
            &["--node", node, "--mapping", mapping],
            domain,
        );
        let stdin = child.stdin.take().unwrap();
        let out = child.stdout.take().unwrap();
        let (tx, lines) = channel();
        std::thread::spawn(move || {
            for line in BufReader::new(out).lines() {
                let Ok(line) = line else { break };
                if tx.send(line).is_err() {
                    break;
                }
            }
        });
        let mut c = Client {
            child,
            stdin,
            lines,
        };
        let ready = c.read(Duration::from_secs(30));
        assert_eq!(ready["ready"], true, "{ready}");
        assert_eq!(ready["mapping"], mapping, "{ready}");
        c
    }

    fn read(&mut self, timeout: Duration) -> Value {
        let line = self
            .lines
            .recv_timeout(timeout)
            .unwrap_or_else(|e| panic!("no answer from param_client.py within {timeout:?}: {e}"));
        serde_json::from_str(&line).unwrap_or_else(|e| panic!("bad answer {line:?}: {e}"))
    }

    /// Sends a command; the answer must come within `timeout` (the client's own
    /// timeouts are shorter).
    fn cmd(&mut self, c: Value, timeout: Duration) -> Value {
        writeln!(self.stdin, "{c}").unwrap();
        self.stdin.flush().unwrap();
        self.read(timeout)
    }

    /// Calls a service; the answer's `response`.
    fn call(&mut self, service: &str, request: Value) -> Value {
        let r = self.cmd(
            json!({"op": "call", "service": service, "request": request, "timeout": 15}),
            Duration::from_secs(25),
        );
        assert_eq!(r["ok"], true, "{service}: {r}");
        r["response"].clone()
    }

    fn get(&mut self, names: &[&str]) -> Vec<Value> {
        let r = self.call("get_parameters", json!({ "names": names }));
        let v = r["values"].as_array().unwrap().clone();
        assert_eq!(v.len(), names.len(), "{r}");
        v
    }

    /// set_parameters of one parameter: (successful, reason).
    fn set(&mut self, name: &str, value: Value) -> (bool, String) {
        let r = self.call(
            "set_parameters",
            json!({"parameters": [{"name": name, "value": value}]}),
        );
        let res = &r["results"][0];
        (
            res["successful"].as_bool().unwrap(),
            res["reason"].as_str().unwrap().to_string(),
        )
    }

    fn set_atomically(&mut self, params: Value) -> (bool, String) {
        let r = self.call("set_parameters_atomically", json!({ "parameters": params }));
        (
            r["result"]["successful"].as_bool().unwrap(),
            r["result"]["reason"].as_str().unwrap().to_string(),
        )
    }

    /// The ParameterEvents received since the last call (waiting for `count`).
    fn events(&mut self, count: usize, timeout_s: f64) -> Vec<Value> {
        let r = self.cmd(
            json!({"op": "events", "count": count, "timeout": timeout_s}),
            Duration::from_secs_f64(timeout_s + 10.0),
        );
        r["events"].as_array().unwrap().clone()
    }

    /// Publishes one rosgraph_msgs/Clock on /clock.
    fn clock(&mut self, stamp: [u32; 2]) {
        let r = self.cmd(
            json!({"op": "clock", "stamp": stamp}),
            Duration::from_secs(10),
        );
        assert_eq!(r["ok"], true, "{r}");
    }

    /// The stamps of the /joint_states received since the last call (at least `count`,
    /// waiting up to `timeout_s`).
    fn joint_state_stamps(&mut self, count: usize, timeout_s: f64) -> Vec<[u64; 2]> {
        let r = self.cmd(
            json!({"op": "joint_states", "count": count, "timeout": timeout_s}),
            Duration::from_secs_f64(timeout_s + 10.0),
        );
        r["stamps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| [s[0].as_u64().unwrap(), s[1].as_u64().unwrap()])
            .collect()
    }

    fn wait_services(&mut self) {
        let r = self.cmd(
            json!({"op": "wait_services", "timeout": 30}),
            Duration::from_secs(40),
        );
        assert_eq!(r["ok"], true, "services not found: {r}");
    }
}

impl Drop for Client {
    fn drop(&mut self) {
        let _ = writeln!(self.stdin, "{}", json!({"op": "quit"}));
        let _ = self.stdin.flush();
        let t0 = std::time::Instant::now();
        while t0.elapsed() < Duration::from_secs(3) {
            if let Ok(Some(_)) = self.child.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

fn typed(v: &Value) -> (u64, Value) {
    (v["type"].as_u64().unwrap(), v["value"].clone())
}

fn names_of(v: &Value) -> Vec<String> {
    v.as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap().to_string())
        .collect()
}

/// list, get, types and describe under a remapped name and namespace, with the values
/// given on the command line.
#[test]
fn parameters_are_listed_typed_gettable_and_described() {
    let domain = 191;
    let node = Node::start(
        domain,
        &[
            "-r",
            "__node:=isa",
            "-r",
            "__ns:=/robot1",
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "max_rate:=30",
            "-p",
            "pairs:=[ground/crank, ground/rocker]",
            "-p",
            "marker.labels:=false",
            "-p",
            "not_a_parameter:=1",
        ],
    );
    let mut c = Client::start(domain, "/robot1/isa");
    c.wait_services();

    let list = c.call("list_parameters", json!({"prefixes": [], "depth": 0}));
    let names = names_of(&list["result"]["names"]);
    assert_eq!(names, ALL, "{list}");
    assert_eq!(
        names_of(&list["result"]["prefixes"]),
        ["axodes", "demo", "ipc", "logger", "marker", "tolerance"]
    );
    // A burst of requests (within the service QoS depth of 10) is answered in full,
    // over several turns of the node's loop (it takes 4 per turn).
    let r = c.cmd(
        json!({"op": "flood", "service": "get_parameters", "request": {"names": ["max_rate"]},
               "count": 9, "timeout": 15}),
        Duration::from_secs(25),
    );
    assert_eq!(r["answered"], 9, "{r}");
    let marker = c.call(
        "list_parameters",
        json!({"prefixes": ["marker"], "depth": 0}),
    );
    assert_eq!(names_of(&marker["result"]["names"]).len(), 6, "{marker}");

    let v = c.get(&[
        "max_rate",
        "pairs",
        "marker.labels",
        "urdf_path",
        "joint_states_qos",
        "not_a_parameter",
    ]);
    // `-p max_rate:=30` is an integer on the command line, a double parameter.
    assert_eq!(typed(&v[0]), (DOUBLE, json!(30.0)));
    assert_eq!(
        typed(&v[1]),
        (STRING_ARRAY, json!(["ground/crank", "ground/rocker"]))
    );
    assert_eq!(typed(&v[2]), (BOOL, json!(false)));
    assert_eq!(typed(&v[3]), (STRING, json!("urdf/fourbar.urdf")));
    assert_eq!(typed(&v[4]), (STRING, json!("sensor_data")));
    assert_eq!(v[5]["type"], 0, "undeclared: NOT_SET");

    let all_types = c.call("get_parameter_types", json!({ "names": &ALL[..] }));
    let types: Vec<u64> = all_types["types"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t.as_u64().unwrap())
        .collect();
    assert_eq!(types.len(), ALL.len());
    assert!(types.iter().all(|&t| t != 0), "{all_types}");
    let ty = |n: &str| types[ALL.iter().position(|x| *x == n).unwrap()];
    assert_eq!(ty("max_rate"), DOUBLE);
    assert_eq!(ty("pairs"), STRING_ARRAY);
    assert_eq!(ty("ipc.enabled"), BOOL);
    assert_eq!(ty("base_frame"), STRING);
    assert_eq!(ty("thread_priority"), INTEGER);
    assert_eq!(ty("cpu_affinity"), INTEGER_ARRAY);
    assert_eq!(ty("use_sim_time"), BOOL);

    let d = c.call(
        "describe_parameters",
        json!({"names": ["joint_states_qos", "ipc.enabled", "max_rate", "pairs", "thread_priority", "cpu_affinity", "use_sim_time"]}),
    );
    let d = d["descriptors"].as_array().unwrap();
    assert_eq!(d.len(), 7);
    for (k, name, read_only, ty) in [
        (0, "joint_states_qos", true, STRING),
        (1, "ipc.enabled", true, BOOL),
        (2, "max_rate", false, DOUBLE),
        (3, "pairs", false, STRING_ARRAY),
        (4, "thread_priority", true, INTEGER),
        (5, "cpu_affinity", true, INTEGER_ARRAY),
        (6, "use_sim_time", false, BOOL),
    ] {
        assert_eq!(d[k]["name"], name);
        assert_eq!(d[k]["read_only"], read_only, "{name}: {}", d[k]);
        assert_eq!(d[k]["type"], ty, "{name}");
        assert!(!d[k]["description"].as_str().unwrap().is_empty());
    }
    assert_eq!(d[3]["dynamic_typing"], true);
    assert_eq!(
        d[4]["integer_range"],
        json!([{"from_value": 0, "to_value": 99, "step": 1}]),
        "{}",
        d[4]
    );
    // The range of each element (ROS 2 checks an integer array's elements against it).
    assert_eq!(
        d[5]["integer_range"],
        json!([{"from_value": 0, "to_value": 1023, "step": 1}]),
        "{}",
        d[5]
    );
    let err = node.stderr();
    assert!(
        err.contains("parameter services on /robot1/isa/* (service mapping Cyclone"),
        "{err}"
    );
}

/// A valid set takes effect at once and is announced on /parameter_events; `pairs`
/// re-selects what the node publishes.
#[test]
fn sets_take_effect_and_are_announced() {
    let domain = 192;
    let node = Node::start(
        domain,
        &["-p", "urdf_path:=urdf/fourbar.urdf", "-p", "max_rate:=30"],
    );
    let mut c = Client::start(domain, "/axode");
    c.wait_services();
    c.events(0, 0.0);

    // max_rate.
    let (ok, reason) = c.set("max_rate", json!({"double": 50.0}));
    assert!(ok, "{reason}");
    assert_eq!(typed(&c.get(&["max_rate"])[0]), (DOUBLE, json!(50.0)));
    let ev = c.events(1, 10.0);
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(ev[0]["node"], "/axode");
    assert_eq!(ev[0]["new"], json!([]));
    assert_eq!(
        ev[0]["changed"],
        json!([{"name": "max_rate", "value": {"type": DOUBLE, "value": 50.0}}])
    );

    // Every pair is published before the change...
    let r = c.cmd(
        json!({"op": "watch", "twists": ["ground/crank", "ground/rocker"]}),
        Duration::from_secs(10),
    );
    assert_eq!(r["ok"], true);
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [5, 1], "name": ["crank_joint"], "position": [0.4],
               "wait_twists": ["ground/crank", "ground/rocker"], "timeout": 20, "settle": 0.5}),
        Duration::from_secs(40),
    );
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(r["axes"].as_array().unwrap().len(), 6, "{r}");

    // ... then only the one of `pairs`.
    let (ok, reason) = c.set("pairs", json!({"string_array": ["ground/crank"]}));
    assert!(ok, "{reason}");
    assert_eq!(
        typed(&c.get(&["pairs"])[0]),
        (STRING_ARRAY, json!(["ground/crank"]))
    );
    let ev = c.events(1, 10.0);
    assert_eq!(
        ev[0]["changed"],
        json!([{"name": "pairs", "value": {"type": STRING_ARRAY, "value": ["ground/crank"]}}])
    );
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [5, 2], "name": ["crank_joint"], "position": [0.6],
               "wait_twists": ["ground/crank"], "timeout": 20, "settle": 1.0}),
        Duration::from_secs(40),
    );
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(r["axes"], json!(["ground/crank"]), "{r}");
    // The twist of the removed pair is no longer published.
    let rocker = r["twists"]["ground/rocker"].as_array().unwrap();
    assert!(!rocker.contains(&json!([5, 2])), "{r}");
    assert!(r["twists"]["ground/crank"]
        .as_array()
        .unwrap()
        .contains(&json!([5, 2])));
    // The removed pairs' markers are cleared (DELETEALL of their namespaces), and the
    // arrays of the new instant draw the one pair only.
    let arrays = r["markers"].as_array().unwrap();
    let mut deleted = std::collections::BTreeSet::new();
    let mut drawn_now = std::collections::BTreeSet::new();
    for a in arrays {
        let stamped_now = a["stamps"].as_array().unwrap().contains(&json!([5, 2]));
        for m in a["markers"].as_array().unwrap() {
            let (ns, action) = (m[0].as_str().unwrap(), m[2].as_i64().unwrap());
            if action == DELETEALL {
                deleted.insert(ns.to_string());
            }
            if stamped_now && action == ADD {
                drawn_now.insert(ns.to_string());
            }
        }
    }
    let removed = [
        "ground/coupler",
        "ground/rocker",
        "crank/coupler",
        "crank/rocker",
        "coupler/rocker",
    ];
    for ns in removed {
        assert!(deleted.contains(ns), "{ns} not cleared: {arrays:?}");
    }
    assert!(!deleted.contains("ground/crank"));
    assert_eq!(
        drawn_now.into_iter().collect::<Vec<_>>(),
        ["ground/crank"],
        "{arrays:?}"
    );

    // A marker style change: cleared and redrawn without labels (id 2).
    let (ok, reason) = c.set("marker.labels", json!({"bool": false}));
    assert!(ok, "{reason}");
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [5, 3], "name": ["crank_joint"], "position": [0.7],
               "timeout": 20, "settle": 0.5}),
        Duration::from_secs(40),
    );
    assert_eq!(r["ok"], true, "{r}");
    for a in r["markers"].as_array().unwrap() {
        if a["stamps"].as_array().unwrap().contains(&json!([5, 3])) {
            for m in a["markers"].as_array().unwrap() {
                assert_ne!(m[1], 2, "a label drawn after marker.labels:=false: {a}");
            }
        }
    }
    let err = node.stderr();
    assert!(err.contains("parameter set: max_rate = 50.0"), "{err}");
    assert!(
        err.contains("parameter set: pairs = [\"ground/crank\"]"),
        "{err}"
    );
}

/// Refused sets: successful false with a reason, nothing changed, no event; an atomic
/// set with one bad entry changes nothing; one with good entries changes them all.
#[test]
fn invalid_sets_change_nothing() {
    let domain = 193;
    let node = Node::start(
        domain,
        &[
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "max_rate:=30",
            "-p",
            "pairs:=ground",
        ],
    );
    let mut c = Client::start(domain, "/axode");
    c.wait_services();
    c.events(0, 0.0);
    let watched = [
        "max_rate",
        "pairs",
        "joint_states_qos",
        "marker.labels",
        "base_frame",
        "urdf_path",
    ];
    let before = c.get(&watched);
    assert_eq!(typed(&before[0]), (DOUBLE, json!(30.0)));
    assert_eq!(typed(&before[1]), (STRING, json!("ground")));

    for (name, value, want) in [
        ("max_rate", json!({"string": "fast"}), "must be a double"),
        ("max_rate", json!({"double": -1.0}), "must be >= 0"),
        ("marker.labels", json!({"integer": 1}), "must be a bool"),
        (
            "pairs",
            json!({"string_array": ["ground/crank", "ground/nope"]}),
            "`nope` is not a link",
        ),
        ("pairs", json!({"string": "ground-crank"}), "link_a/link_b"),
        ("base_frame", json!({"string": "nowhere"}), "nowhere"),
        (
            "joint_states_qos",
            json!({"string": "reliable"}),
            "read-only",
        ),
        ("ipc.enabled", json!({"bool": true}), "read-only"),
        ("no_such_parameter", json!({"double": 1.0}), "not declared"),
        (
            "urdf_path",
            json!({"string": "urdf/no_such.urdf"}),
            "cannot read urdf_path",
        ),
        // Type checked before reading: never read until memory runs out.
        (
            "urdf_path",
            json!({"string": "/dev/zero"}),
            "not a regular file",
        ),
    ] {
        let (ok, reason) = c.set(name, value.clone());
        assert!(!ok, "{name} := {value} accepted");
        assert!(
            reason.contains(want),
            "{name} := {value}: reason {reason:?} lacks {want:?}"
        );
    }
    // The atomic set with one bad entry.
    let (ok, reason) = c.set_atomically(json!([
        {"name": "max_rate", "value": {"double": 40.0}},
        {"name": "marker.labels", "value": {"bool": false}},
        {"name": "pairs", "value": {"string_array": ["ground/ghost"]}},
    ]));
    assert!(!ok);
    assert!(reason.contains("ghost"), "{reason}");
    assert_eq!(c.get(&watched), before, "a refused set changed something");
    assert_eq!(
        c.events(0, 1.0),
        Vec::<Value>::new(),
        "event after a refusal"
    );

    // All good: applied together, one event with both.
    let (ok, reason) = c.set_atomically(json!([
        {"name": "max_rate", "value": {"double": 40.0}},
        {"name": "marker.labels", "value": {"bool": false}},
    ]));
    assert!(ok, "{reason}");
    let after = c.get(&["max_rate", "marker.labels"]);
    assert_eq!(typed(&after[0]), (DOUBLE, json!(40.0)));
    assert_eq!(typed(&after[1]), (BOOL, json!(false)));
    let ev = c.events(1, 10.0);
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(
        ev[0]["changed"],
        json!([
            {"name": "max_rate", "value": {"type": DOUBLE, "value": 40.0}},
            {"name": "marker.labels", "value": {"type": BOOL, "value": false}},
        ])
    );
    // urdf_path reloads the model (here the same four-bar by another path).
    let (ok, reason) = c.set("urdf_path", json!({"string": "./urdf/fourbar.urdf"}));
    assert!(ok, "{reason}");
    let err = node.stderr();
    // The one install path's line (as at start and from the topic).
    assert!(
        err.contains("loaded `fourbar` from ./urdf/fourbar.urdf: 4 links, 3 pairs selected"),
        "{err}"
    );
    // rcutils' console format: [SEVERITY] [TIME] [LOGGER]: MESSAGE.
    assert!(
        err.lines().any(|l| l.starts_with("[WARN] [")
            && l.contains("] [axode]: refused to set joint_states_qos: read-only")),
        "{err}"
    );
    assert!(
        err.contains("parameter set: max_rate = 40.0, marker.labels = false"),
        "{err}"
    );
}

/// The Enhanced mapping (no `RMW_IMPLEMENTATION`, as for rmw_fastrtps_cpp, the Jazzy
/// default): requests and replies are the plain messages. The client sends no
/// PID_RELATED_SAMPLE_IDENTITY (nor can it read the one of the reply), so ros2-client's
/// server takes the request's own sample identity (its writer GUID and sequence number)
/// for the request id, and the client takes the next reply as the answer, one request
/// at a time (see tests/python/param_client.py).
#[test]
fn enhanced_mapping_answers_a_client_without_related_sample_identity() {
    let domain = 194;
    let node = Node::start_with(
        domain,
        &[
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "max_rate:=30",
            "-p",
            "pairs:=[ground/crank, ground/rocker]",
            "-p",
            "marker.labels:=false",
        ],
        None,
    );
    let mut c = Client::start_with(domain, "/axode", "enhanced");
    c.wait_services();

    let list = c.call("list_parameters", json!({"prefixes": [], "depth": 0}));
    assert_eq!(names_of(&list["result"]["names"]), ALL, "{list}");
    assert_eq!(
        names_of(&list["result"]["prefixes"]),
        ["axodes", "demo", "ipc", "logger", "marker", "tolerance"]
    );

    let v = c.get(&["max_rate", "pairs", "marker.labels", "urdf_path"]);
    assert_eq!(typed(&v[0]), (DOUBLE, json!(30.0)));
    assert_eq!(
        typed(&v[1]),
        (STRING_ARRAY, json!(["ground/crank", "ground/rocker"]))
    );
    assert_eq!(typed(&v[2]), (BOOL, json!(false)));
    assert_eq!(typed(&v[3]), (STRING, json!("urdf/fourbar.urdf")));
    let types = c.call(
        "get_parameter_types",
        json!({"names": ["max_rate", "ipc.enabled"]}),
    );
    assert_eq!(types["types"], json!([DOUBLE, BOOL]), "{types}");

    let (ok, reason) = c.set("max_rate", json!({"double": 50.0}));
    assert!(ok, "{reason}");
    assert_eq!(typed(&c.get(&["max_rate"])[0]), (DOUBLE, json!(50.0)));

    let (ok, reason) = c.set("max_rate", json!({"double": -1.0}));
    assert!(!ok, "max_rate := -1 accepted");
    assert!(reason.contains("must be >= 0"), "{reason:?}");
    assert_eq!(typed(&c.get(&["max_rate"])[0]), (DOUBLE, json!(50.0)));

    let (ok, reason) = c.set_atomically(json!([
        {"name": "max_rate", "value": {"double": 40.0}},
        {"name": "marker.labels", "value": {"bool": true}},
    ]));
    assert!(ok, "{reason}");
    let d = c.call("describe_parameters", json!({"names": ["max_rate"]}));
    assert_eq!(d["descriptors"][0]["name"], "max_rate", "{d}");
    assert_eq!(d["descriptors"][0]["type"], DOUBLE, "{d}");
    let after = c.get(&["max_rate", "marker.labels"]);
    assert_eq!(typed(&after[0]), (DOUBLE, json!(40.0)));
    assert_eq!(typed(&after[1]), (BOOL, json!(true)));

    let err = node.stderr();
    assert!(
        err.contains("parameter services on /axode/* (service mapping Enhanced"),
        "{err}"
    );
    assert!(err.contains("parameter set: max_rate = 50.0"), "{err}");
    assert!(err.contains("refused to set max_rate: "), "{err}");
}

/// The file `name` of every thread of process `pid` (/proc/PID/task/TID/NAME), with the
/// thread id; a thread that ended meanwhile is left out.
fn thread_files(pid: u32, name: &str) -> Vec<(String, String)> {
    std::fs::read_dir(format!("/proc/{pid}/task"))
        .unwrap()
        .filter_map(|e| {
            let dir = e.unwrap().path();
            let text = std::fs::read_to_string(dir.join(name)).ok()?;
            Some((dir.file_name()?.to_string_lossy().into_owned(), text))
        })
        .collect()
}

/// The scheduling policy (0 SCHED_OTHER, 1 SCHED_FIFO) and RT priority of every thread of
/// process `pid`: fields 41 and 40 of /proc/PID/task/TID/stat (counted after the command
/// name in parentheses, which may hold spaces).
fn sched_of_threads(pid: u32) -> Vec<(String, u32, u32)> {
    thread_files(pid, "stat")
        .into_iter()
        .map(|(_, stat)| {
            let (head, rest) = stat.rsplit_once(')').unwrap();
            let name = head.split_once('(').unwrap().1.to_string();
            let f: Vec<&str> = rest.split_whitespace().collect();
            // rest starts with field 3 (state).
            (name, f[41 - 3].parse().unwrap(), f[40 - 3].parse().unwrap())
        })
        .collect()
}

/// `thread_priority` puts every thread of the node (main loop, RustDDS, spinner) on
/// SCHED_FIFO at that priority, as `chrt -f` would; where the machine does not permit it
/// (no CAP_SYS_NICE, no rtprio limit) the node says so and runs them all normally.
#[test]
fn thread_priority_runs_every_thread_of_the_node_sched_fifo() {
    let domain = 195;
    let node = Node::start(
        domain,
        &[
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "thread_priority:=7",
        ],
    );
    let mut c = Client::start(domain, "/axode");
    c.wait_services();
    let threads = sched_of_threads(node.pid());
    assert!(threads.len() >= 3, "{threads:?}");
    let err = node.stderr();
    if err.contains("cannot run SCHED_FIFO at priority 7") {
        // Left as they were: no thread is FIFO.
        assert!(threads.iter().all(|t| t.1 != 1), "{threads:?}");
    } else {
        assert!(
            err.contains("the node's threads run SCHED_FIFO at priority 7"),
            "{err}"
        );
        assert!(threads.iter().all(|t| (t.1, t.2) == (1, 7)), "{threads:?}");
    }
    // Read-only: refused while the node runs.
    let (ok, reason) = c.set("thread_priority", json!({"integer": 20}));
    assert!(!ok && reason.starts_with("read-only"), "{reason}");
}

/// Runs `cmd` (the node, or a wrapper given the node's path) for 2 s on the four-bar in
/// `domain` with the parameter `param` (`name:=value`), no frames over iceoryx2.
fn two_second_run(
    mut cmd: std::process::Command,
    domain: u16,
    param: &str,
) -> std::io::Result<std::process::Output> {
    cmd.args([
        "--exit-after",
        "2",
        "--ros-args",
        "-p",
        "ipc.enabled:=false",
    ])
    .args(["-p", "urdf_path:=urdf/fourbar.urdf", "-p", param])
    .env("ROS_DOMAIN_ID", domain.to_string())
    .env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    .current_dir(env!("CARGO_MANIFEST_DIR"))
    .output()
}

/// Where SCHED_FIFO is not permitted the node warns and runs on with normal scheduling:
/// here the tests run as root, so `setpriv` drops CAP_SYS_NICE for the node (skipped
/// where `setpriv` is missing or cannot drop it, i.e. not root: then the node's own
/// permission decides, and `thread_priority_runs_every_thread_of_the_node_sched_fifo`
/// checks whichever way it goes).
#[test]
fn thread_priority_not_permitted_is_a_warning_not_an_error() {
    let mut setpriv = std::process::Command::new("setpriv");
    setpriv
        .args(["--inh-caps=-sys_nice", "--bounding-set=-sys_nice"])
        .arg(env!("CARGO_BIN_EXE_axode_node"));
    let out = two_second_run(setpriv, 196, "thread_priority:=7");
    let Ok(out) = out else {
        eprintln!("skipped: no setpriv");
        return;
    };
    let err = String::from_utf8_lossy(&out.stderr);
    if !err.contains("[axode]") {
        eprintln!("skipped: setpriv could not drop CAP_SYS_NICE: {err}");
        return;
    }
    assert_warned_and_ran(
        &out,
        &[
            "cannot run SCHED_FIFO at priority 7",
            "running with normal scheduling",
        ],
    );
}

/// The CPUs a thread may run on: `Cpus_allowed_list` of its /proc status ("1", "0-1",
/// "0,2-3") expanded.
fn cpus_allowed(status: &str) -> Option<Vec<usize>> {
    let list = status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))?
        .trim();
    let mut out = Vec::new();
    for part in list.split(',') {
        match part.split_once('-') {
            Some((a, b)) => out.extend(a.parse::<usize>().ok()?..=b.parse::<usize>().ok()?),
            None => out.push(part.parse().ok()?),
        }
    }
    Some(out)
}

/// A short run's stderr holds a warning with each of `says` and the exit summary (it ran
/// to its end, not just started), and the run succeeded.
fn assert_warned_and_ran(out: &std::process::Output, says: &[&str]) {
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        err.contains("[WARN]") && says.iter().all(|s| err.contains(s)),
        "{says:?}: {err}"
    );
    assert!(err.contains("updates published"), "{err}");
}

/// `cpu_affinity` puts every thread of the node (main loop, RustDDS, spinner, iceoryx2)
/// on the CPUs it lists, as `taskset -c` would; a CPU the machine does not have is the
/// kernel's refusal: a warning, and the node runs on every CPU.
#[test]
fn cpu_affinity_pins_every_thread_of_the_node() {
    let me = cpus_allowed(&std::fs::read_to_string("/proc/thread-self/status").unwrap()).unwrap();
    let last = *me.last().unwrap();
    let domain = 197;
    let arg = format!("cpu_affinity:=[{last}]");
    let node = Node::start(domain, &["-p", "urdf_path:=urdf/fourbar.urdf", "-p", &arg]);
    let mut c = Client::start(domain, "/axode");
    c.wait_services();
    let pid = node.pid();
    let threads: Vec<(String, Option<Vec<usize>>)> = thread_files(pid, "status")
        .into_iter()
        .map(|(tid, status)| (tid, cpus_allowed(&status)))
        .collect();
    assert!(threads.len() >= 3, "{threads:?}");
    assert!(
        threads.iter().all(|t| t.1 == Some(vec![last])),
        "{threads:?}"
    );
    let err = node.stderr();
    assert!(
        err.contains(&format!("the node's threads run on CPU [{last}]")),
        "{err}"
    );
    let (ok, reason) = c.set("cpu_affinity", json!({"integer_array": [0]}));
    assert!(!ok && reason.starts_with("read-only"), "{reason}");
    drop(c);
    drop(node);

    // CPU 1023 (the last a CPU set names), which this machine does not have.
    let node = std::process::Command::new(env!("CARGO_BIN_EXE_axode_node"));
    let out = two_second_run(node, 198, "cpu_affinity:=[1023]").unwrap();
    assert_warned_and_ran(&out, &["cannot run on CPU [1023]", "running on every CPU"]);
}

/// `use_sim_time`: what the node stamps itself (here the demo's joint states and the
/// parameter events) follows /clock, and is zero before the first message, as in rclcpp;
/// switched off at runtime, the system clock again.
#[test]
fn use_sim_time_stamps_the_nodes_own_messages_from_clock() {
    let domain = 189;
    let node = NodeProcess::spawn(
        domain,
        &["--demo"],
        &[
            "-p",
            "ipc.enabled:=false",
            "-p",
            "use_sim_time:=true",
            "-p",
            "demo.rate:=20",
        ],
        &[("RMW_IMPLEMENTATION", Some("rmw_cyclonedds_cpp"))],
    );
    let mut c = Client::start(domain, "/axode");
    c.wait_services();
    assert_eq!(typed(&c.get(&["use_sim_time"])[0]), (BOOL, json!(true)));

    // No /clock yet: ROS time is zero.
    let before = c.joint_state_stamps(3, 20.0);
    assert!(before.len() >= 3, "{before:?}");
    assert!(before.iter().all(|s| *s == [0, 0]), "{before:?}");

    // The clock's time, held until the next message.
    let follow = |c: &mut Client, t: [u32; 2]| {
        let want = [u64::from(t[0]), u64::from(t[1])];
        for _ in 0..100 {
            c.clock(t);
            if c.joint_state_stamps(1, 0.2).contains(&want) {
                let after = c.joint_state_stamps(3, 10.0);
                assert!(after.len() >= 3, "{after:?}");
                assert!(after.iter().all(|s| *s == want), "{after:?}");
                return;
            }
        }
        panic!("the demo's joint states never carried the /clock time {t:?}");
    };
    follow(&mut c, [1000, 500]);
    follow(&mut c, [1001, 0]);

    // A parameter event is stamped with the simulated time.
    c.events(0, 0.0);
    let (ok, reason) = c.set("max_rate", json!({"double": 40.0}));
    assert!(ok, "{reason}");
    let ev = c.events(1, 10.0);
    assert_eq!(ev[0]["stamp"], json!([1001, 0]), "{ev:?}");

    // Off at runtime: the system clock (and the event of the set is stamped by it).
    let (ok, reason) = c.set("use_sim_time", json!({"bool": false}));
    assert!(ok, "{reason}");
    let ev = c.events(1, 10.0);
    let wall = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap()
        .as_secs();
    let near_wall = |sec: u64| sec + 60 > wall && sec < wall + 60;
    assert!(near_wall(ev[0]["stamp"][0].as_u64().unwrap()), "{ev:?}");
    c.joint_state_stamps(0, 0.5);
    let after = c.joint_state_stamps(3, 10.0);
    assert!(after.len() >= 3, "{after:?}");
    assert!(after.iter().all(|s| near_wall(s[0])), "{after:?}");

    let err = node.stderr();
    assert!(
        err.contains("use_sim_time: the node's own stamps follow /clock"),
        "{err}"
    );
    assert!(
        err.contains("use_sim_time off: the node's own stamps follow the system clock"),
        "{err}"
    );
}

/// `keep_warm_rate`: after an update the idle node re-runs its analysis at that rate (the
/// exit summary counts the passes; nothing is published meanwhile), and its answers stay
/// those of the normal node.
#[test]
fn keep_warm_passes_run_while_idle_and_publish_nothing() {
    let domain = 190;
    let mut node = Node::start(
        domain,
        &[
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "keep_warm_rate:=200",
        ],
    );
    let mut c = Client::start(domain, "/axode");
    c.wait_services();
    assert_eq!(
        typed(&c.get(&["keep_warm_rate"])[0]),
        (DOUBLE, json!(200.0))
    );
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [7, 1], "name": ["crank_joint"], "position": [0.4],
               "timeout": 20, "settle": 0.1}),
        Duration::from_secs(40),
    );
    assert_eq!(r["ok"], true, "{r}");
    // Idle for 2 s: about 400 passes at 200 Hz, and no message.
    let idle = std::time::Instant::now();
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [7, 2], "name": ["nobody"], "position": [0.0],
               "timeout": 2, "settle": 0.0}),
        Duration::from_secs(20),
    );
    assert_eq!(r["ok"], false, "an unknown joint is no update: {r}");
    assert_eq!(r["markers"], json!([]), "nothing published while idle: {r}");
    let idle_s = idle.elapsed().as_secs_f64();
    // The node still answers as before.
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [7, 3], "name": ["crank_joint"], "position": [0.5],
               "timeout": 20, "settle": 0.1}),
        Duration::from_secs(40),
    );
    assert_eq!(r["ok"], true, "{r}");
    assert_eq!(r["axes"].as_array().unwrap().len(), 6, "{r}");
    assert!(node.stop("TERM"));
    let err = node.stderr();
    let passes: f64 = err
        .split("keep_warm_rate 200 Hz: ")
        .nth(1)
        .and_then(|s| s.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no keep-warm count in {err}"));
    assert!(
        passes >= 0.5 * 200.0 * idle_s && passes <= 200.0 * (idle_s + 30.0),
        "{passes} passes in {idle_s:.1} s idle: {err}"
    );
}

/// Polls the node's stderr until it contains `what` (at most `timeout`); the stderr.
fn wait_stderr(node: &Node, what: &str, timeout: Duration) -> String {
    let t0 = std::time::Instant::now();
    loop {
        let err = node.stderr();
        if err.contains(what) {
            return err;
        }
        assert!(
            t0.elapsed() < timeout,
            "no {what:?} within {timeout:?}: {err}"
        );
        std::thread::sleep(Duration::from_millis(50));
    }
}

/// A big model set by `urdf_path` is built on the loader's worker: the set is answered
/// at once, get_parameters and list_parameters are answered while the load is in flight
/// (held there by `AXODE_LOAD_GATE` until the test creates the file, so no timing is
/// assumed), a second set supersedes the first (which is never installed), and once the
/// gate opens the latest model is installed and computes the next JointState.
#[test]
fn a_big_model_loads_on_a_worker_while_the_services_answer() {
    use axode_core::generate::{Family, Generated};
    let domain = 205;
    let dir = std::env::temp_dir().join(format!("axode-ros-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let gate = dir.join("gate");
    let _ = std::fs::remove_file(&gate);
    let first = Generated::with_links(Family::ScissorLift, 120, 3);
    let last = Generated::with_links(Family::ScissorLift, 200, 3);
    let (first_path, last_path) = (dir.join("first.urdf"), dir.join("last.urdf"));
    std::fs::write(&first_path, &first.urdf).unwrap();
    std::fs::write(&last_path, &last.urdf).unwrap();
    let (first_path, last_path) = (
        first_path.to_str().unwrap().to_string(),
        last_path.to_str().unwrap().to_string(),
    );
    let node = NodeProcess::spawn(
        domain,
        &[],
        &[
            "-p",
            "ipc.enabled:=false",
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
        ],
        &[
            ("RMW_IMPLEMENTATION", Some("rmw_cyclonedds_cpp")),
            ("AXODE_LOAD_GATE", Some(gate.to_str().unwrap())),
        ],
    );
    let mut c = Client::start(domain, "/axode");
    c.wait_services();

    // Accepted at once; the parse and the analyzer are the worker's.
    let (ok, reason) = c.set("urdf_path", json!({ "string": first_path }));
    assert!(ok, "{reason}");
    // Answered while the load is in flight (the gate is closed).
    assert_eq!(
        typed(&c.get(&["urdf_path"])[0]),
        (STRING, json!(first_path))
    );
    let list = c.call("list_parameters", json!({"prefixes": [], "depth": 0}));
    assert_eq!(names_of(&list["result"]["names"]), ALL, "{list}");
    // A second big model supersedes the first.
    let (ok, reason) = c.set("urdf_path", json!({ "string": last_path }));
    assert!(ok, "{reason}");
    assert_eq!(typed(&c.get(&["urdf_path"])[0]), (STRING, json!(last_path)));
    let err = wait_stderr(
        &node,
        "on a worker thread; the current model serves until it is ready (superseding the load in flight)",
        Duration::from_secs(30),
    );
    let loading_first = err
        .find(&format!("loading the model from {first_path} ("))
        .unwrap_or_else(|| panic!("{err}"));
    let loading_last = err
        .find(&format!("loading the model from {last_path} ("))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(loading_first < loading_last, "{err}");
    assert!(
        !err.contains("loaded `scissor_lift"),
        "installed early: {err}"
    );
    // Both workers are alive, held by the gate, with the stop signals blocked (they stay
    // the main thread's).
    let loaders = |pid| -> Vec<(String, u64)> {
        use axode::node::signals::{blocked_mask, STOP_SIGNAL_BITS};
        thread_files(pid, "comm")
            .into_iter()
            .filter(|(_, comm)| comm.trim() == "axode-load")
            .filter_map(|(tid, _)| {
                let mask = blocked_mask(pid, tid.parse().ok()?)?;
                Some((tid, mask & STOP_SIGNAL_BITS))
            })
            .collect()
    };
    let pid = node.pid();
    let workers = loaders(pid);
    assert_eq!(workers.len(), 2, "{workers:?}");
    for (_, blocked) in &workers {
        assert_eq!(
            *blocked,
            axode::node::signals::STOP_SIGNAL_BITS,
            "{workers:?}"
        );
    }

    // The gate opens: the latest model is installed, the superseded one never.
    std::fs::write(&gate, b"").unwrap();
    let loaded = format!(
        "loaded `scissor_lift_{}` from {last_path}: {} links, ",
        last.cells, last.links
    );
    let err = wait_stderr(&node, &loaded, Duration::from_secs(120));
    assert!(
        err.contains(&format!(
            "the model from {last_path} was built on a worker thread in "
        )),
        "{err}"
    );
    assert!(
        !err.contains(&format!("scissor_lift_{}`", first.cells)),
        "the superseded model was installed: {err}"
    );
    let line = err.lines().find(|l| l.contains(&loaded)).unwrap();
    // Both workers end (the superseded one's result dropped unread).
    let t0 = std::time::Instant::now();
    while !loaders(pid).is_empty() {
        assert!(t0.elapsed() < Duration::from_secs(60), "{:?}", loaders(pid));
        std::thread::sleep(Duration::from_millis(50));
    }
    let selected: usize = line[line.find(&loaded).unwrap() + loaded.len()..]
        .split(' ')
        .next()
        .unwrap()
        .parse()
        .unwrap_or_else(|e| panic!("{line}: {e}"));
    assert!(selected >= 100, "{line}");
    // And it is the model in use: its driver's JointState is computed, every pair.
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [7, 1], "name": [last.driver], "position": [0.05],
               "timeout": 90, "settle": 0.2}),
        Duration::from_secs(110),
    );
    assert_eq!(r["ok"], true, "{r}: {}", node.stderr());
    assert_eq!(r["axes"].as_array().unwrap().len(), selected, "{r}");
    assert_eq!(typed(&c.get(&["urdf_path"])[0]), (STRING, json!(last_path)));

    // A big file that reads but does not parse: accepted, then logged; the model stays.
    let broken_path = dir.join("broken.urdf");
    std::fs::write(&broken_path, last.urdf.replacen("</robot>", "", 1)).unwrap();
    let broken_path = broken_path.to_str().unwrap().to_string();
    let (ok, reason) = c.set("urdf_path", json!({ "string": broken_path }));
    assert!(ok, "{reason}");
    wait_stderr(
        &node,
        &format!("the model from {broken_path} did not load (the current model stays): "),
        Duration::from_secs(120),
    );
    let r = c.cmd(
        json!({"op": "publish_js", "stamp": [7, 2], "name": [last.driver], "position": [0.06],
               "timeout": 90, "settle": 0.2}),
        Duration::from_secs(110),
    );
    assert_eq!(r["ok"], true, "{r}: {}", node.stderr());
    assert_eq!(r["axes"].as_array().unwrap().len(), selected, "{r}");
    drop(c);
    drop(node);
    let _ = std::fs::remove_dir_all(&dir);
}

/// A big model from the `/robot_description` topic is built on the loader's worker too:
/// the node keeps the four-bar meanwhile, then computes the new model's JointState (its
/// driver is no joint of the four-bar: no answer comes before the new model is in).
#[test]
fn a_big_description_from_the_topic_loads_on_a_worker() {
    use axode_core::generate::{Family, Generated};
    let domain = 206;
    let g = Generated::with_links(Family::ScissorLift, 200, 3);
    let node = Node::start(domain, &["-p", "urdf_path:=urdf/fourbar.urdf"]);
    let js = json!({"stamp": [9, 1], "name": [g.driver], "position": [0.05], "velocity": []});
    let spec = json!({
        "steps": [
            {"description": g.urdf},
            {"publish": js, "until_reply": true},
            {"expect": [9, 1], "timeout": 90},
        ]
    });
    let r = peer(domain, &spec, Duration::from_secs(150));
    assert!(
        r["ok"].as_bool().unwrap(),
        "peer: {}\nnode stderr:\n{}",
        r["errors"],
        node.stderr()
    );
    assert_eq!(
        r["expect"][0]["axes"]["mechanism"],
        format!("scissor_lift_{}", g.cells)
    );
    let err = node.stderr();
    let loading = err
        .find("loading the model from /robot_description (")
        .unwrap_or_else(|| panic!("{err}"));
    let built = err
        .find("the model from /robot_description was built on a worker thread in ")
        .unwrap_or_else(|| panic!("{err}"));
    let loaded = err
        .find(&format!(
            "loaded `scissor_lift_{}` from /robot_description: {} links",
            g.cells, g.links
        ))
        .unwrap_or_else(|| panic!("{err}"));
    assert!(loading < built && built < loaded, "{err}");
}
