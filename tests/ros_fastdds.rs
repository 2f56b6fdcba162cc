//! axode_node against a second foreign DDS: eProsima Fast DDS 2.9 (the DDS of ROS 2's
//! default RMW), a small C++ peer (tests/fastdds/peer.cpp) publishing JointState on
//! rt/joint_states and reading the node's ~/axes (axode_msgs/ScrewAxisArray) and
//! ~/twist/<a>/<b> (geometry_msgs/TwistStamped) back, beside the Cyclone DDS peer of
//! tests/ros_interop.rs. The values must be the library's (axode_core's Analyzer fed the
//! same JointStates) and answer exactly what the peer sent.
//!
//! The peer's type support is generated from tests/fastdds/idl/ by fastddsgen and
//! compiled with g++ against Fast DDS (Debian `libfastrtps-dev`, `fastddsgen`; tests/run
//! installs them), once: the binary is cached in the target dir
//! (`$CARGO_TARGET_TMPDIR/fastdds-peer/<hash of the sources and tools>/`). Without the
//! tools the test prints "skipped: ..." and passes, unless AXODE_REQUIRE_FASTDDS=1
//! (tests/run sets it when its install step succeeded).
//!
//! Loopback only (ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST for the node; the peer's only
//! transport is UDPv4 whitelisted to 127.0.0.1, discovery by unicast); ROS_DOMAIN_ID 220;
//! every process and build step bounded in time.
#![cfg(feature = "ros")]

#[path = "common/ros.rs"]
mod ros_common;
use axode::analyzer::{Analyzer, PairSelection};
use axode::msg::axode::{ScrewAxis, ScrewAxisArray};
use axode::msg::geometry::{Twist, TwistStamped, Vector3};
use axode::msg::std::{Header, Time};
use ros_common::{collect_joinable, root, NodeProcess};
use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

/// Runs `cmd` to its end, at most `timeout` (then killed: an error).
fn run_bounded(cmd: &mut Command, what: &str, timeout: Duration) -> Result<Output, String> {
    let mut child = cmd
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .map_err(|e| format!("{what}: cannot start: {e}"))?;
    let (out, out_t) = collect_joinable(child.stdout.take().unwrap());
    let (err, err_t) = collect_joinable(child.stderr.take().unwrap());
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed() > timeout {
            let _ = child.kill();
            let _ = child.wait();
            return Err(format!("{what}: not done within {timeout:?}"));
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let _ = (out_t.join(), err_t.join());
    let stdout = out.lock().unwrap().clone().into_bytes();
    let stderr = err.lock().unwrap().clone().into_bytes();
    Ok(Output {
        status,
        stdout,
        stderr,
    })
}

/// A tool's version line, or why it cannot run.
fn tool_version(program: &str, arg: &str) -> Result<String, String> {
    let out = run_bounded(
        Command::new(program).arg(arg),
        program,
        Duration::from_secs(120),
    )
    .map_err(|e| format!("{program} ({arg}) does not run: {e}"))?;
    if !out.status.success() {
        return Err(format!("`{program} {arg}` failed: {}", out.status));
    }
    let text = String::from_utf8_lossy(&out.stdout).to_string();
    Ok(text
        .lines()
        .rfind(|l| !l.trim().is_empty())
        .unwrap_or("")
        .to_string())
}

/// 64-bit FNV-1a.
fn fnv(bytes: &[u8], mut h: u64) -> u64 {
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x100_0000_01b3);
    }
    h
}

/// The peer's binary, built (or taken from the cache) from tests/fastdds/; Err says why
/// it cannot be (a missing tool or header: the test is skipped).
fn fastdds_peer() -> Result<PathBuf, String> {
    let src = root().join("tests/fastdds");
    let gen = tool_version("fastddsgen", "-version")
        .map_err(|e| format!("{e} (Debian: apt-get install fastddsgen)"))?;
    let cxx = std::env::var("CXX").unwrap_or_else(|_| "g++".into());
    let cxx_version = tool_version(&cxx, "--version")?;
    let header = "fastdds/dds/domain/DomainParticipant.hpp";
    if !["/usr/include", "/usr/local/include"]
        .iter()
        .any(|d| Path::new(d).join(header).exists())
    {
        return Err(format!(
            "no Fast DDS headers ({header} in /usr/include or /usr/local/include; Debian: apt-get install libfastrtps-dev)"
        ));
    }
    let mut idl: Vec<PathBuf> = std::fs::read_dir(src.join("idl"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "idl"))
        .collect();
    idl.sort();
    let mut h = fnv(gen.as_bytes(), 0xcbf2_9ce4_8422_2325);
    h = fnv(cxx_version.as_bytes(), h);
    for f in idl.iter().chain([&src.join("peer.cpp")]) {
        h = fnv(f.file_name().unwrap().as_encoded_bytes(), h);
        h = fnv(&std::fs::read(f).unwrap(), h);
    }
    let cache = Path::new(env!("CARGO_TARGET_TMPDIR")).join("fastdds-peer");
    let dir = cache.join(format!("{h:016x}"));
    let bin = dir.join("axode_fastdds_peer");
    if bin.exists() {
        eprintln!("Fast DDS peer: cached {}", bin.display());
        return Ok(bin);
    }
    // Built in a directory of its own, then renamed into place (a parallel run either
    // wins the rename or uses the other's).
    // Builds left by runs that were killed (their process gone) are removed first.
    if let Ok(entries) = std::fs::read_dir(&cache) {
        for e in entries.flatten() {
            let name = e.file_name().to_string_lossy().to_string();
            if let Some(pid) = name.strip_prefix("build-") {
                if !Path::new("/proc").join(pid).exists() {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
    }
    let work = cache.join(format!("build-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&work);
    std::fs::create_dir_all(work.join("gen")).unwrap();
    let t0 = Instant::now();
    let out = run_bounded(
        Command::new("fastddsgen")
            .arg("-replace")
            .arg("-d")
            .arg(work.join("gen"))
            .arg("-I")
            .arg(src.join("idl"))
            .args(&idl)
            .current_dir(&work),
        "fastddsgen",
        Duration::from_secs(600),
    )
    .unwrap();
    assert!(
        out.status.success(),
        "fastddsgen failed:\n{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let generated_s = t0.elapsed().as_secs_f64();
    let mut sources: Vec<PathBuf> = std::fs::read_dir(work.join("gen"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "cxx"))
        .collect();
    sources.sort();
    assert!(
        sources.len() >= 2 * idl.len(),
        "fastddsgen wrote {sources:?}"
    );
    let out = run_bounded(
        Command::new(&cxx)
            .args(["-std=c++14", "-O1", "-o"])
            .arg(work.join("axode_fastdds_peer"))
            .arg("-I")
            .arg(work.join("gen"))
            .arg(src.join("peer.cpp"))
            .args(&sources)
            .args(["-lfastrtps", "-lfastcdr"]),
        "g++",
        Duration::from_secs(900),
    )
    .unwrap();
    assert!(
        out.status.success(),
        "compiling the Fast DDS peer failed:\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!(
        "Fast DDS peer: generated in {generated_s:.1} s, compiled in {:.1} s",
        t0.elapsed().as_secs_f64() - generated_s
    );
    if std::fs::rename(&work, &dir).is_err() {
        // Another run put its build there first.
        let _ = std::fs::remove_dir_all(&work);
    }
    assert!(bin.exists(), "no peer binary at {}", bin.display());
    Ok(bin)
}

/// One JointState the peer publishes.
struct State {
    stamp: [u32; 2],
    names: &'static [&'static str],
    position: &'static [f64],
    velocity: &'static [f64],
}

/// Runs the peer with these states and twist topics, bounded; returns its JSON report
/// (whatever its exit status: the report says what is missing) and its stderr.
fn run_peer(bin: &Path, domain: u16, twists: &[&str], states: &[State]) -> (Value, String) {
    let list = |v: &[f64]| {
        if v.is_empty() {
            "-".to_string()
        } else {
            v.iter()
                .map(|x| format!("{x:?}"))
                .collect::<Vec<_>>()
                .join(",")
        }
    };
    let mut cmd = Command::new(bin);
    cmd.args(["--domain", &domain.to_string(), "--node", "/axode"])
        .args(["--timeout", "60"]);
    for t in twists {
        cmd.args(["--twist", t]);
    }
    for s in states {
        cmd.arg("--state")
            .arg(s.stamp[0].to_string())
            .arg(s.stamp[1].to_string())
            .arg(s.names.join(","))
            .arg(list(s.position))
            .arg(list(s.velocity));
    }
    // The peer stops itself at 60 s; this bound is for a peer that hangs.
    let out = run_bounded(&mut cmd, "the Fast DDS peer", Duration::from_secs(90)).unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout).to_string();
    let stderr = String::from_utf8_lossy(&out.stderr).to_string();
    let report = serde_json::from_str(stdout.trim()).unwrap_or_else(|e| {
        panic!(
            "Fast DDS peer ({}): no report ({e}):\nstdout: {stdout}\nstderr: {stderr}",
            out.status
        )
    });
    (report, stderr)
}

/// `got` equals `want` to 1e-9 relative to the scale of the values.
fn close(got: f64, want: f64, scale: f64) -> bool {
    (got - want).abs() <= 1e-9 * (1.0 + scale.abs() + want.abs())
}

fn close3(got: &Vector3, want: &Vector3, scale: f64) -> bool {
    close(got.x, want.x, scale) && close(got.y, want.y, scale) && close(got.z, want.z, scale)
}

fn close_twist(got: &Twist, want: &Twist) -> bool {
    let n = |v: &Vector3| (v.x * v.x + v.y * v.y + v.z * v.z).sqrt();
    let scale = n(&want.angular) + n(&want.linear);
    close3(&got.angular, &want.angular, scale) && close3(&got.linear, &want.linear, scale)
}

/// The node's ScrewAxisArray equals the library's, field by field.
fn check_axes(got: &ScrewAxisArray, want: &ScrewAxisArray) {
    assert_eq!(got.header, want.header, "header");
    assert_eq!(got.mechanism, want.mechanism);
    assert_eq!(got.mobility, want.mobility);
    assert_eq!(got.unit_rate, want.unit_rate, "unit_rate");
    assert_eq!(got.free_directions, want.free_directions);
    assert!(got.residual.abs() <= 1e-5 && want.residual.abs() <= 1e-5);
    assert!(close(got.projection, want.projection, 0.0), "projection");
    assert_eq!(got.axes.len(), want.axes.len(), "one entry per pair");
    for (g, w) in got.axes.iter().zip(&want.axes) {
        let at = format!("{}/{} at {:?}", w.a, w.b, want.header.stamp);
        assert_eq!((&g.a, &g.b), (&w.a, &w.b), "pair order");
        assert_eq!(g.motion, w.motion, "{at}: motion");
        assert_eq!(g.axis_class, w.axis_class, "{at}: class");
        assert_eq!(g.has_axis, w.has_axis, "{at}: has_axis");
        let p = (w.point.x.powi(2) + w.point.y.powi(2) + w.point.z.powi(2)).sqrt();
        assert!(
            close3(&g.direction, &w.direction, 0.0),
            "{at}: direction {:?} vs {:?}",
            g.direction,
            w.direction
        );
        let (gp, wp) = (&g.point, &w.point);
        assert!(
            close(gp.x, wp.x, p) && close(gp.y, wp.y, p) && close(gp.z, wp.z, p),
            "{at}: point {gp:?} vs {wp:?}"
        );
        assert!(close(g.pitch, w.pitch, 0.0), "{at}: pitch");
        assert!(
            close(g.rate, w.rate, 0.0),
            "{at}: rate {} vs {}",
            g.rate,
            w.rate
        );
        assert!(
            close_twist(&g.twist, &w.twist),
            "{at}: twist {:?} vs {:?}",
            g.twist,
            w.twist
        );
    }
}

fn stamp_of(v: &Value) -> [u32; 2] {
    let s = &v["header"]["stamp"];
    [
        s["sec"].as_u64().unwrap() as u32,
        s["nanosec"].as_u64().unwrap() as u32,
    ]
}

#[test]
fn fastdds_peer_publishes_joint_states_and_reads_axes_and_twists() {
    let require = std::env::var("AXODE_REQUIRE_FASTDDS").is_ok_and(|v| v == "1");
    let t_build = Instant::now();
    let bin = match fastdds_peer() {
        Ok(bin) => bin,
        Err(why) if !require => {
            eprintln!("skipped: the Fast DDS peer cannot be built: {why}");
            return;
        }
        Err(why) => panic!("AXODE_REQUIRE_FASTDDS=1, but the Fast DDS peer cannot be built: {why}"),
    };
    let build_s = t_build.elapsed().as_secs_f64();
    let domain = 220;
    let urdf = "urdf/fourbar.urdf";
    // Every message answered (no coalescing), the iceoryx2 fan-out off (its own tests).
    let mut node = NodeProcess::spawn(
        domain,
        &[],
        &[
            "-p",
            "urdf_path:=urdf/fourbar.urdf",
            "-p",
            "max_rate:=0",
            "-p",
            "ipc.enabled:=false",
        ],
        &[],
    );
    let crank = &["crank_joint"];
    let states = [
        State {
            stamp: [20, 1],
            names: crank,
            position: &[0.3],
            velocity: &[2.0],
        },
        State {
            stamp: [20, 500_000_000],
            names: crank,
            position: &[0.9],
            velocity: &[-1.5],
        },
        // No velocities: rates and twists for a unit input rate.
        State {
            stamp: [21, 0],
            names: crank,
            position: &[1.7],
            velocity: &[],
        },
        State {
            stamp: [23, 999_999_999],
            names: crank,
            position: &[2.6],
            velocity: &[0.5],
        },
    ];
    let twists = ["ground/crank", "ground/coupler", "crank/rocker"];
    let t0 = Instant::now();
    let (r, peer_err) = run_peer(&bin, domain, &twists, &states);
    let run_s = t0.elapsed().as_secs_f64();
    assert!(
        r["ok"].as_bool().unwrap(),
        "Fast DDS peer: {}\npeer stderr:\n{peer_err}\nnode stderr:\n{}",
        r["errors"],
        node.stderr()
    );
    eprintln!(
        "Fast DDS peer: built/cached in {build_s:.1} s; matched after {:.2} s, {} states answered in {run_s:.1} s ({:?} publications)",
        r["matched_s"].as_f64().unwrap(),
        states.len(),
        r["states"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| s["published"].as_u64().unwrap())
            .collect::<Vec<_>>()
    );

    // The library's answers: one Analyzer fed the same JointStates in the same order.
    let model = axode::urdf::load_file(&root().join(urdf)).unwrap();
    let mut analyzer = Analyzer::new(model, "", &PairSelection::All).unwrap();
    let mut want: Vec<ScrewAxisArray> = Vec::new();
    for s in &states {
        analyzer
            .ingest(s.names, s.position, s.velocity)
            .expect("the library takes the JointState");
        let snap = analyzer.compute().expect("the library solves the instant");
        let header = Header {
            stamp: Time {
                sec: s.stamp[0] as i32,
                nanosec: s.stamp[1],
            },
            frame_id: "ground".into(),
        };
        want.push(ScrewAxisArray::from_snapshot(&header, snap));
    }

    // Nothing before the first JointState (the node answers the peer, nothing stale).
    for (key, n) in r["before_first_publish"].as_object().unwrap() {
        assert_eq!(n, 0, "{key}: received before the peer published");
    }
    let sent: Vec<[u32; 2]> = states.iter().map(|s| s.stamp).collect();
    let published: Vec<u64> = r["states"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| s["published"].as_u64().unwrap())
        .collect();
    let received = &r["received"];
    for key in
        std::iter::once("axes".to_string()).chain(twists.iter().map(|t| format!("twist:{t}")))
    {
        let msgs = received[&key].as_array().unwrap();
        // Only the sent stamps, in the order they were sent, each answered at least once
        // and at most once per publication.
        let mut last = 0;
        for m in msgs {
            let st = stamp_of(m);
            let k = sent
                .iter()
                .position(|s| *s == st)
                .unwrap_or_else(|| panic!("{key}: stamp {st:?} was never sent"));
            assert!(k >= last, "{key}: {st:?} after a later state's answer");
            last = k;
        }
        for (k, st) in sent.iter().enumerate() {
            let n = msgs.iter().filter(|m| stamp_of(m) == *st).count() as u64;
            assert!(
                n >= 1 && n <= published[k],
                "{key}: {n} answers to {st:?}, published {} times",
                published[k]
            );
        }
    }

    // Every axis array equals the library's for its stamp.
    let axes: Vec<ScrewAxisArray> = received["axes"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| serde_json::from_value(m.clone()).expect("a ScrewAxisArray"))
        .collect();
    for (k, w) in want.iter().enumerate() {
        let mine: Vec<&ScrewAxisArray> = axes.iter().filter(|a| a.header == w.header).collect();
        for got in &mine {
            check_axes(got, w);
        }
        assert_eq!(w.mechanism, "fourbar");
        assert_eq!(w.mobility, 1);
        assert_eq!(w.unit_rate, states[k].velocity.is_empty());
        assert_eq!(w.axes.len(), 6, "every pair of the four links");
    }
    // The crank turns at the measured rate (unit rate without velocities).
    let entry = |a: &ScrewAxisArray, pa: &str, pb: &str| -> ScrewAxis {
        a.axes
            .iter()
            .find(|m| m.a == pa && m.b == pb)
            .unwrap_or_else(|| panic!("no pair {pa}/{pb}"))
            .clone()
    };
    for (s, w) in states.iter().zip(&want) {
        let rate = s.velocity.first().copied().unwrap_or(1.0);
        let gc = entry(w, "ground", "crank");
        assert!(close(gc.twist.angular.z, rate, 0.0), "{:?}", gc.twist);
    }
    // Each answer is of its own input: the coupler's instant centre moves between states.
    for w in want.windows(2) {
        let (p, q) = (
            entry(&w[0], "ground", "coupler").point,
            entry(&w[1], "ground", "coupler").point,
        );
        let moved = ((p.x - q.x).powi(2) + (p.y - q.y).powi(2) + (p.z - q.z).powi(2)).sqrt();
        assert!(moved > 1e-3, "instant centre moved by {moved} only");
    }

    // Twists: b relative to a in the base frame, those of the axis array (the library's).
    for t in twists {
        let (a, b) = t.split_once('/').unwrap();
        let msgs: Vec<TwistStamped> = received[&format!("twist:{t}")]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| serde_json::from_value(m.clone()).expect("a TwistStamped"))
            .collect();
        for w in &want {
            let e = entry(w, a, b);
            let mine: Vec<&TwistStamped> = msgs.iter().filter(|m| m.header == w.header).collect();
            assert!(
                !mine.is_empty(),
                "{t}: no twist stamped {:?}",
                w.header.stamp
            );
            for m in mine {
                assert!(
                    close_twist(&m.twist, &e.twist),
                    "{t} at {:?}: {:?} vs {:?}",
                    w.header.stamp,
                    m.twist,
                    e.twist
                );
            }
        }
    }

    // The node's own count (its exit summary, "N updates published; ... ; K rejected"):
    // at least the answers the peer read, at most one per JointState the peer sent (the
    // node's reader is best effort: a publication may be lost, none invented); none
    // rejected.
    assert!(node.stop("INT"), "SIGINT: clean exit\n{}", node.stderr());
    let err = node.stderr();
    let summary = err
        .lines()
        .find(|l| l.contains(" updates published; "))
        .unwrap_or_else(|| panic!("no exit summary in the node's stderr:\n{err}"));
    let count = |suffix: &str| -> u64 {
        let at = summary.find(suffix).unwrap();
        let head = summary[..at].trim_end();
        head[head
            .rfind(|c: char| !c.is_ascii_digit())
            .map_or(0, |i| i + 1)..]
            .parse()
            .unwrap_or_else(|_| panic!("summary {summary:?}"))
    };
    let updates = count(" updates published");
    let answers = axes.len() as u64;
    let sent_total: u64 = published.iter().sum();
    assert!(
        answers <= updates && updates <= sent_total,
        "{answers} answers read, {updates} updates published, {sent_total} JointStates sent: {summary}"
    );
    assert_eq!(count(" rejected"), 0, "{summary}");
}
