//! The two baselines of the ROS 2 latency benchmark (`benches/ros_latency.sh`), outside
//! the node so that the node carries no benchmark code:
//!
//! - `--relay`: each JointState answered with a one-marker MarkerArray carrying its
//!   header, no model, no computation (the bare DDS round trip);
//! - `--replay`: the node's own messages (markers, axis array, twists) re-sent for each
//!   JointState from the first computed instant, with the new stamp but no analysis; the
//!   MarkerArray's bytes are encoded once and only their stamps rewritten.
//!
//! Every other argument is the node's (`--exit-after`, `--ros-args ...`), and the exit
//! summary is the node's, so the benchmark reads all three modes alike.
//!
//! ```text
//! cargo build --profile deploy --example latency_baseline
//! target/deploy/examples/latency_baseline --relay --exit-after 60 --ros-args -r __ns:=/relay
//! ```

use axode::msg::axode::ScrewAxisArray;
use axode::msg::cdr::Encoded;
use axode::msg::geometry::TwistStamped;
use axode::msg::std::Header;
use axode::msg::visualization::{Marker, MarkerArray};
use axode::msg::Shared;
use axode::node::engine::IngestJointState;
use axode::node::update::{publish_update, OutputSink, UpdateEncoder};
use axode::node::{args, log, markers, names, params, publish, Phase, Stats};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

#[derive(Clone, Copy, PartialEq)]
enum Mode {
    Relay,
    Replay,
}

fn main() {
    let mut argv: Vec<String> = std::env::args().skip(1).collect();
    let mode = match argv.iter().position(|a| a == "--relay" || a == "--replay") {
        Some(i) if argv[i] == "--relay" => Mode::Relay,
        Some(_) => Mode::Replay,
        None => {
            eprintln!(
                "usage: latency_baseline (--relay | --replay) [--exit-after S] [--ros-args ...]"
            );
            std::process::exit(2);
        }
    };
    argv.retain(|a| a != "--relay" && a != "--replay");
    let args = match args::parse(&argv) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("latency_baseline: {e}");
            std::process::exit(2);
        }
    };
    if let Err(e) = run(mode, args) {
        eprintln!("[ERROR] [axode]: {e}");
        std::process::exit(1);
    }
}

fn run(mode: Mode, args: args::NodeArgs) -> Result<(), String> {
    let names = names::Names::new(
        args.node_name.as_deref().unwrap_or("axode"),
        args.namespace.as_deref().unwrap_or("/"),
        args.remaps.clone(),
    )
    .map_err(|e| e.to_string())?;
    let logger = log::logger_name(&names.fully_qualified());
    log::init(
        &logger,
        log::level_for(&logger, &args.log_levels).map_err(|e| e.to_string())?,
    );
    let p = args
        .resolve_params(params::defaults(), &names.fully_qualified())
        .map_err(|e| e.to_string())?;
    let p = params::NodeParams::from_params(&p).map_err(|e| e.to_string())?;
    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|e| e.to_string())?;
    }
    let mut engine = match mode {
        Mode::Relay => None,
        Mode::Replay => {
            let model = axode::urdf::load_file(std::path::Path::new(&p.urdf_path))
                .map_err(|e| e.to_string())?;
            Some(
                axode::analyzer::Analyzer::new(model, &p.base_frame, &p.pairs)
                    .map_err(|e| e.to_string())?,
            )
        }
    };
    let mut dds = publish::Dds::new(&names, &p, false).map_err(|e| e.to_string())?;
    if let Some(e) = &engine {
        dds.set_pairs(&names, e, 0).map_err(|e| e.to_string())?;
    }
    let mut builder = markers::MarkerBuilder::new(p.marker.clone());
    let mut markers_cdr = Shared::<Encoded<MarkerArray>>::default();
    let mut header = Header::default();
    let mut enc = UpdateEncoder::new(p.marker.clone());
    let mut stats = Stats {
        since: Some(Instant::now()),
        ..Default::default()
    };
    let deadline = args
        .exit_after
        .map(|s| Instant::now() + Duration::from_secs_f64(s));
    let mut js_buf = Vec::with_capacity(64);
    while !stop.load(Ordering::Relaxed) && deadline.map_or(true, |d| Instant::now() < d) {
        dds.wait(Duration::from_millis(50));
        js_buf.clear();
        dds.take_joint_states(&mut js_buf, 100_000);
        let taken_at = Instant::now();
        let Some(js) = js_buf.last() else { continue };
        stats.received += js_buf.len() as u64;
        let Some(e) = engine.as_mut() else {
            for js in &js_buf {
                let m = Marker {
                    header: js.header.clone(),
                    ns: "relay".into(),
                    ..Default::default()
                };
                dds.publish_markers(&MarkerArray { markers: vec![m] });
                stats.record(taken_at.elapsed());
            }
            continue;
        };
        if e.computed().is_none() {
            // The first instant: the one analysis of the run.
            if e.ingest_state(js).is_err() || e.compute().is_err() {
                stats.rejected += 1;
                continue;
            }
        }
        let snap = e.snapshot().expect("computed");
        header.set(js.header.stamp, e.base_frame());
        if dds.markers_wanted() {
            let t0 = Instant::now();
            let out = markers_cdr.reuse();
            // Re-stamps the array encoded last (if the publisher gave it back).
            if !builder.restamp(out, js.header.stamp) {
                builder.encode_into(snap, &header, out);
            }
            let t1 = Instant::now();
            dds.publish_encoded_markers(&markers_cdr);
            stats.record_phase(Phase::MarkersEncoded, t1 - t0);
            stats.record_phase(Phase::MarkersPublished, t1.elapsed());
        }
        publish_update(&mut enc, &mut NoMarkers(&mut dds), snap, &header);
        stats.record(taken_at.elapsed());
    }
    axode::node::node_info!("{}", stats.summary());
    Ok(())
}

/// The node's writers for the axis array and the twists; the replay sends its markers
/// itself (re-stamped bytes).
struct NoMarkers<'a>(&'a mut publish::Dds);

impl OutputSink for NoMarkers<'_> {
    fn markers_wanted(&self) -> bool {
        false
    }
    fn send_markers(&mut self, _cdr: &Shared<Encoded<MarkerArray>>) {}
    fn axes_wanted(&self) -> bool {
        self.0.axes_wanted()
    }
    fn send_axes(&mut self, cdr: &Shared<Encoded<ScrewAxisArray>>) {
        self.0.send_axes(cdr)
    }
    fn twist_wanted(&self, i: usize) -> bool {
        self.0.twist_wanted(i)
    }
    fn send_twist(&mut self, i: usize, cdr: &Shared<Encoded<TwistStamped>>) {
        self.0.send_twist(i, cdr)
    }
}
