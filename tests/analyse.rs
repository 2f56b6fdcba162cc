//! `axode analyse` end to end on MCAP bags written here with the `mcap` crate (ROS 2
//! profile, CDR payloads from `axode_msg::to_cdr`, as rosbag2 and the logger write them):
//! the instant centre of coupler/ground of urdf/fourbar.urdf against the closed form, and
//! hostile inputs (a truncated file, a file that is no bag, a wrong message type, a
//! missing topic, absurd CDR lengths, a damaged sqlite3 file) giving named errors or
//! reported instants, a non-zero exit where nothing was analysed, and never a panic.

mod common;

use axode::msg::sensor::JointState;
use axode::msg::std::RosString;
use axode::msg::RosMessage;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const URDF: &str = include_str!("../urdf/fourbar.urdf");
/// The first log time of the bags (ns).
const T0: u64 = 1_700_000_000_000_000_000;

fn axode(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_axode"))
        .args(args)
        .output()
        .expect("run axode")
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// One message of a test bag: topic, type name, schema, payload.
struct Msg {
    topic: &'static str,
    type_name: &'static str,
    schema: &'static str,
    data: Vec<u8>,
}

fn description() -> Msg {
    Msg {
        topic: "/robot_description",
        type_name: RosString::TYPE_NAME,
        schema: RosString::SCHEMA,
        data: axode::msg::to_cdr(&RosString { data: URDF.into() }).unwrap(),
    }
}

fn joint_state(i: usize, crank: f64) -> Msg {
    let mut js = JointState::default();
    let t = T0 + (i as u64 + 1) * 10_000_000;
    js.header.stamp.sec = (t / 1_000_000_000) as i32;
    js.header.stamp.nanosec = (t % 1_000_000_000) as u32;
    js.name = vec!["crank_joint".into()];
    js.position = vec![crank];
    js.velocity = vec![1.0];
    Msg {
        topic: "/joint_states",
        type_name: JointState::TYPE_NAME,
        schema: JointState::SCHEMA,
        data: axode::msg::to_cdr(&js).unwrap(),
    }
}

/// An MCAP file of `msgs`, logged 10 ms apart from T0, finished (summary, chunk index).
fn write_mcap(path: &Path, msgs: &[Msg]) {
    let f = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let opts = mcap::WriteOptions::new().profile("ros2");
    let mut w = mcap::Writer::with_options(f, opts).unwrap();
    let mut channels: BTreeMap<(&str, &str), u16> = BTreeMap::new();
    for (i, m) in msgs.iter().enumerate() {
        let key = (m.topic, m.type_name);
        let id = match channels.get(&key) {
            Some(&c) => c,
            None => {
                let s = w
                    .add_schema(m.type_name, "ros2msg", m.schema.as_bytes())
                    .unwrap();
                let c = w.add_channel(s, m.topic, "cdr", &BTreeMap::new()).unwrap();
                channels.insert(key, c);
                c
            }
        };
        let t = T0 + i as u64 * 10_000_000;
        w.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: id,
                sequence: i as u32,
                log_time: t,
                publish_time: t,
            },
            &m.data,
        )
        .unwrap();
    }
    w.finish().unwrap();
}

/// The crank angles of the good bag.
const CRANK: [f64; 5] = [-0.4, -0.2, 0.0, 0.2, 0.4];

fn good_bag(dir: &common::TempDir) -> PathBuf {
    let mut msgs = vec![description()];
    msgs.extend(CRANK.iter().enumerate().map(|(i, &q)| joint_state(i, q)));
    let p = dir.join("good.mcap");
    write_mcap(&p, &msgs);
    p
}

/// The instant centre of coupler/ground of urdf/fourbar.urdf at crank angle `q` (rad,
/// 0 = crank along +y): the intersection of the crank line AB and the rocker line DC,
/// with C from the two circles (B, 0.35) and (D, 0.3) on the written pose's branch.
fn coupler_centre(q: f64) -> [f64; 2] {
    let (a, d) = ([0.0, 0.0], [0.4, 0.0]);
    let t = std::f64::consts::FRAC_PI_2 + q;
    let b = [0.1 * t.cos(), 0.1 * t.sin()];
    let bd = [d[0] - b[0], d[1] - b[1]];
    let l = bd[0].hypot(bd[1]);
    let x = (l * l + 0.35f64.powi(2) - 0.3f64.powi(2)) / (2.0 * l);
    let h = (0.35f64.powi(2) - x * x).sqrt();
    let (ex, ey) = ([bd[0] / l, bd[1] / l], [-bd[1] / l, bd[0] / l]);
    // The written pose has C to the left of B->D.
    let c = [b[0] + x * ex[0] + h * ey[0], b[1] + x * ex[1] + h * ey[1]];
    let (u, v) = ([b[0] - a[0], b[1] - a[1]], [c[0] - d[0], c[1] - d[1]]);
    let den = u[0] * v[1] - u[1] * v[0];
    let s = ((d[0] - a[0]) * v[1] - (d[1] - a[1]) * v[0]) / den;
    [a[0] + s * u[0], a[1] + s * u[1]]
}

#[test]
fn mcap_bag_gives_the_closed_form_instant_centres() {
    let dir = common::TempDir::new("analyse_good");
    let bag = good_bag(&dir);
    let out = axode(&[
        "analyse",
        bag.to_str().unwrap(),
        "--pairs",
        "ground/coupler",
    ]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    let text = String::from_utf8(out.stdout).unwrap();
    let mut lines = text.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| head.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), CRANK.len());
    for (r, &q) in rows.iter().zip(&CRANK) {
        assert_eq!((r[col("a")], r[col("b")]), ("ground", "coupler"));
        let p = [
            r[col("px")].parse::<f64>().unwrap(),
            r[col("py")].parse::<f64>().unwrap(),
        ];
        let e = coupler_centre(q);
        for k in 0..2 {
            assert!(
                (p[k] - e[k]).abs() <= 1e-9 * e[k].abs().max(0.1),
                "q = {q}: {p:?} vs {e:?}"
            );
        }
    }
    assert!(err.contains("analysed 5 of 5 joint states"), "{err}");
}

/// Runs `axode analyse` on `bag` and checks it failed cleanly with `needle` on stderr.
fn fails_with(args: &[&str], needle: &str) -> Output {
    let out = axode(args);
    let err = stderr(&out);
    assert!(!out.status.success(), "succeeded: {err}");
    assert!(!err.contains("panicked"), "{err}");
    assert!(err.contains(needle), "expected `{needle}` in: {err}");
    out
}

#[test]
fn truncated_mcap_is_an_error_after_what_it_holds() {
    let dir = common::TempDir::new("analyse_trunc");
    let bag = good_bag(&dir);
    let bytes = std::fs::read(&bag).unwrap();
    // Every cut (a step of 97 bytes through the whole file) is an error, never a panic.
    for cut in (0..bytes.len() - 1).step_by(97) {
        let p = dir.join("cut.mcap");
        std::fs::write(&p, &bytes[..cut]).unwrap();
        let out = axode(&["analyse", p.to_str().unwrap()]);
        let err = stderr(&out);
        assert!(!out.status.success(), "cut at {cut} succeeded: {err}");
        assert!(!err.contains("panicked"), "cut at {cut}: {err}");
        assert!(err.contains("cut.mcap"), "cut at {cut}: {err}");
    }
}

#[test]
fn not_a_bag_wrong_type_and_missing_topic_are_named_errors() {
    let dir = common::TempDir::new("analyse_bad");
    let junk = dir.join("junk.mcap");
    std::fs::write(&junk, b"this is not an MCAP file at all, just text").unwrap();
    fails_with(
        &["analyse", junk.to_str().unwrap()],
        "corrupt or truncated MCAP",
    );
    let db = dir.join("junk.db3");
    std::fs::write(&db, [0x5au8; 4096]).unwrap();
    fails_with(
        &["analyse", db.to_str().unwrap()],
        "not a readable rosbag2 sqlite3 file",
    );
    let txt = dir.join("bag.txt");
    std::fs::write(&txt, "x").unwrap();
    fails_with(&["analyse", txt.to_str().unwrap()], "not a bag");

    // /joint_states carrying strings.
    let wrong = dir.join("wrong.mcap");
    let mut js = description();
    js.topic = "/joint_states";
    write_mcap(&wrong, &[description(), js]);
    fails_with(
        &["analyse", wrong.to_str().unwrap()],
        "topic `/joint_states` is of type `std_msgs/msg/String`, expected `sensor_msgs/msg/JointState`",
    );

    let bag = good_bag(&dir);
    fails_with(
        &["analyse", bag.to_str().unwrap(), "--topic", "/nope"],
        "no topic `/nope` in the bag (topics: /joint_states, /robot_description)",
    );
    // No description and no --urdf.
    let bare = dir.join("bare.mcap");
    write_mcap(&bare, &[joint_state(0, 0.1)]);
    fails_with(
        &["analyse", bare.to_str().unwrap()],
        "no topic `/robot_description`",
    );
    fails_with(
        &["analyse", bag.to_str().unwrap(), "--format", "mcap"],
        "--format mcap needs -o",
    );
    fails_with(
        &["analyse", bag.to_str().unwrap(), "--pairs", "crank"],
        "--pairs: `crank` is not link_a/link_b",
    );
}

/// A JointState payload with its names count replaced by `count`.
fn with_names_count(count: u32) -> Vec<u8> {
    let mut m = joint_state(1, 0.1).data;
    // Body: stamp (8), frame_id "" (4 + 1, padded to 16), then the names count.
    m[4 + 16..4 + 20].copy_from_slice(&count.to_le_bytes());
    m
}

#[test]
fn absurd_cdr_lengths_fail_that_instant_only() {
    let dir = common::TempDir::new("analyse_cdr");
    let mut bad = joint_state(1, 0.1);
    bad.data = with_names_count(u32::MAX);
    let mut short = joint_state(2, 0.1);
    short.data.truncate(9);
    let msgs = vec![
        description(),
        joint_state(0, 0.0),
        bad,
        short,
        joint_state(3, 0.2),
    ];
    let p = dir.join("cdr.mcap");
    write_mcap(&p, &msgs);
    let out = axode(&["analyse", p.to_str().unwrap(), "--format", "jsonl"]);
    let err = stderr(&out);
    assert!(out.status.success(), "{err}");
    assert!(err.contains("name claims 4294967295 elements"), "{err}");
    assert!(err.contains("the message ends before"), "{err}");
    assert!(err.contains("analysed 2 of 4 joint states"), "{err}");
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    let errors: Vec<bool> = lines.iter().map(|l| l["error"].is_string()).collect();
    assert_eq!(errors, [false, true, true, false]);

    // Only undecodable instants: nothing analysed is an error.
    let mut bad = joint_state(0, 0.1);
    bad.data = with_names_count(1 << 30);
    let p = dir.join("none.mcap");
    write_mcap(&p, &[description(), bad]);
    fails_with(
        &["analyse", p.to_str().unwrap()],
        "none of the 1 samples could be analysed",
    );
}
