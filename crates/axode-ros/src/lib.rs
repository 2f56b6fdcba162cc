//! The ROS 2 node `axode_node` (cargo feature `ros`, on by default), on ros2-client /
//! RustDDS: no ROS installation needed.
//!
//! ```text
//! /joint_states (sensor_msgs/JointState) ─┐            ┌─> ~/markers (visualization_msgs/MarkerArray)
//! /robot_description (std_msgs/String) ───┼─> Analyzer ──┼─> ~/axes (axode_msgs/ScrewAxisArray)
//! params: robot_description, urdf_path ───┘            ├─> ~/twist/<a>/<b> (geometry_msgs/TwistStamped)
//!                                                      └─> iceoryx2 AxisFrame ─> axode_logger, built-in logger
//! ```
//!
//! One thread runs everything: a mio poll on the subscriptions with a timeout (at most
//! 50 ms, so a signal is seen promptly). Each wake drains every queued JointState into
//! the [`engine::Analyzer`] (cheap), then computes at most once, and not sooner than
//! `1/max_rate` after the previous computation: a burst is coalesced and the newest
//! state is always the one computed. SIGINT/SIGTERM end the loop; the markers are
//! cleared (DELETEALL) and every DDS entity is dropped (disposed) before exit.
//!
//! Modules: [`args`] (command line, `--ros-args`), [`params`] (parameters, params
//! files), [`names`] (name resolution, remaps), [`qos`], [`engine`] (the computation),
//! [`markers`] (MarkerArray), [`publish`] (the DDS side), [`demo`] (`--demo`),
//! [`frames`] (one iceoryx2 frame per update, the built-in logger), [`param_services`]
//! (the ROS 2 parameter services, polled from the same loop: `ros2 param set` takes
//! effect at once, see [`Live`]).
#![warn(missing_docs)]

pub mod args;
pub mod clock;
pub mod demo;
pub mod engine;
pub mod frames;
pub mod latency;
pub mod log;
pub use axode_msg::markers;
pub mod names;
pub mod param_services;
pub mod params;
pub mod publish;
pub mod qos;
pub mod sched;
pub mod signals;
pub mod warm;

use axode_msg::sensor::JointState;
use axode_msg::std::{Header, Time};
use engine::{Analyzer, ComputeError, IngestJointState, UnknownNames};
use latency::LatencyHistogram;
use params::NodeParams;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// A warning of the node, through `tracing` (printed in rcutils' format, see `log`).
#[macro_export]
#[doc(hidden)]
macro_rules! node_warn {
    ($($t:tt)*) => { ::tracing::warn!(target: "axode", $($t)*) };
}
/// An info line of the node, through `tracing`.
#[macro_export]
#[doc(hidden)]
macro_rules! node_info {
    ($($t:tt)*) => { ::tracing::info!(target: "axode", $($t)*) };
}

/// A warning printed at most once per period per key.
#[derive(Debug, Default)]
pub struct Throttle {
    last: std::collections::HashMap<&'static str, (Instant, u64)>,
}

impl Throttle {
    /// Prints `msg` under `key` unless it was printed less than `period` ago (then it
    /// is counted and the count is shown with the next one).
    pub fn warn(&mut self, key: &'static str, period: Duration, msg: impl FnOnce() -> String) {
        let now = Instant::now();
        match self.last.get_mut(key) {
            Some((t, n)) if now.duration_since(*t) < period => *n += 1,
            other => {
                let suppressed = other.map_or(0, |(_, n)| *n);
                let extra = if suppressed > 0 {
                    format!(" ({suppressed} similar suppressed)")
                } else {
                    String::new()
                };
                node_warn!("{}{extra}", msg());
                self.last.insert(key, (now, 0));
            }
        }
    }
}

/// A part of an update's work, timed on its own.
#[derive(Debug, Clone, Copy)]
pub enum Phase {
    /// Position and velocity analysis and the AxisTable (`Analyzer::compute`).
    Analysis,
    /// The MarkerArray encoded (`MarkerBuilder::encode_into`).
    MarkersEncoded,
    /// The MarkerArray handed to the DDS writer (serialised, queued for sending).
    MarkersPublished,
}

impl Phase {
    const ALL: [Phase; 3] = [
        Phase::Analysis,
        Phase::MarkersEncoded,
        Phase::MarkersPublished,
    ];

    fn name(self) -> &'static str {
        match self {
            Phase::Analysis => "analysis",
            Phase::MarkersEncoded => "markers encoded",
            Phase::MarkersPublished => "markers published",
        }
    }
}

/// Latency and rate statistics over a window.
#[derive(Debug, Default)]
pub struct Stats {
    /// Messages received in the window.
    pub received: u64,
    /// Messages rejected in total.
    pub rejected: u64,
    /// Receive-to-publish latencies in the window, one per update published: from taking
    /// the JointState to having published every output (a coalesced burst counts from its
    /// newest message).
    pub window: LatencyHistogram,
    /// The same since the start, for the exit summary.
    pub total: LatencyHistogram,
    /// Parts of those updates since the start, by [`Phase`] (exit summary).
    pub phases: [LatencyHistogram; 3],
    /// Window start.
    pub since: Option<Instant>,
}

impl Stats {
    /// `rate in, rate out, median and p99 latency`, then resets the window.
    pub fn line(&mut self, pairs: usize, mobility: Option<usize>) -> String {
        let dt = self
            .since
            .map_or(1.0, |t| t.elapsed().as_secs_f64().max(1e-3));
        // No update in the window: "-" rather than a NaN.
        let q = |f: f64| {
            self.window
                .quantile(f)
                .map_or("-".to_string(), |d| format!("{:.3}", d.as_secs_f64() * 1e3))
        };
        let s = format!(
            "in {:.1} Hz, out {:.1} Hz, latency median {} ms p99 {} ms, {} pairs, mobility {}, rejected {}",
            self.received as f64 / dt,
            self.window.count() as f64 / dt,
            q(0.5),
            q(0.99),
            pairs,
            mobility.map_or("-".to_string(), |m| m.to_string()),
            self.rejected
        );
        self.received = 0;
        self.window.clear();
        self.since = Some(Instant::now());
        s
    }

    /// Counts one published update that took `d` from its JointState.
    pub fn record(&mut self, d: Duration) {
        self.window.record(d);
        self.total.record(d);
    }

    /// Counts one part of an update.
    pub fn record_phase(&mut self, phase: Phase, d: Duration) {
        self.phases[phase as usize].record(d);
    }

    /// The exit summary: updates, the node's own share of their latency, and its parts.
    pub fn summary(&self) -> String {
        let us = |h: &LatencyHistogram, q: f64| {
            h.quantile(q)
                .map_or("-".to_string(), |d| format!("{:.1}", d.as_secs_f64() * 1e6))
        };
        let mut parts = String::new();
        for ph in Phase::ALL {
            let h = &self.phases[ph as usize];
            if h.count() > 0 {
                parts.push_str(&format!(
                    "{}{} {} / {} µs",
                    if parts.is_empty() {
                        "; of which (median / p99) "
                    } else {
                        ", "
                    },
                    ph.name(),
                    us(h, 0.5),
                    us(h, 0.99)
                ));
            }
        }
        format!(
            "{} updates published; JointState taken -> outputs published: median {} µs, p99 {} µs, max {} µs{}; {} rejected",
            self.total.count(),
            us(&self.total, 0.5),
            us(&self.total, 0.99),
            self.total
                .max()
                .map_or("-".to_string(), |d| format!("{:.1}", d.as_secs_f64() * 1e6)),
            parts,
            self.rejected
        )
    }
}

/// Where the URDF comes from at start.
fn initial_urdf(p: &NodeParams, demo: bool) -> Result<Option<(String, String)>, String> {
    if !p.robot_description.is_empty() {
        return Ok(Some((
            p.robot_description.clone(),
            "robot_description".into(),
        )));
    }
    if !p.urdf_path.is_empty() {
        let text = std::fs::read_to_string(&p.urdf_path)
            .map_err(|e| format!("cannot read urdf_path {}: {e}", p.urdf_path))?;
        return Ok(Some((text, p.urdf_path.clone())));
    }
    if demo {
        return Ok(Some((
            demo::BUILTIN_URDF.to_string(),
            "built-in four-bar".into(),
        )));
    }
    Ok(None)
}

/// Builds an engine from URDF text.
pub fn load_engine(text: &str, origin: &str, p: &NodeParams) -> Result<Analyzer, String> {
    let model = axode_core::urdf::load_str(text, origin, None).map_err(|e| e.to_string())?;
    Analyzer::new(model, &p.base_frame, &p.pairs).map_err(|e| format!("{origin}: {e}"))
}

/// Parameter requests answered per turn of the loop at most.
const PARAM_REQUESTS_PER_TURN: usize = 4;

/// The minimum period between two computations for `max_rate` (0 = none).
fn min_period(max_rate: f64) -> Duration {
    if max_rate > 0.0 {
        Duration::from_secs_f64(1.0 / max_rate)
    } else {
        Duration::ZERO
    }
}

/// The running node as a parameter set sees it: [`param_services::Apply`] for the
/// parameters that change at runtime.
/// - `robot_description` / `urdf_path`: the model is reloaded as from the
///   robot_description topic (a URDF that does not load refuses the set);
/// - `pairs`, `base_frame`: the engine re-selects (an unknown link refuses the set),
///   the twist publishers follow, the removed pairs' markers get DELETEALL with the next
///   array, which is computed at once from the last joint state;
/// - `marker.*`: every drawn marker is cleared (DELETEALL) and redrawn in the new style;
/// - `max_rate`: the next computation already waits for the new period.
struct Live<'a> {
    demo_mode: bool,
    relay: bool,
    names: &'a names::Names,
    p: &'a mut NodeParams,
    engine: &'a mut Option<Analyzer>,
    dds: &'a mut publish::Dds,
    builder: &'a mut markers::MarkerBuilder,
    frames: &'a mut frames::FrameOutput,
    demo: &'a mut Option<demo::Demo>,
    dirty: &'a mut bool,
    min_period: &'a mut Duration,
}

impl Live<'_> {
    fn clear_markers(&mut self) {
        if let Some(e) = self.engine.as_ref() {
            clear_markers(self.builder, self.dds, e);
        }
    }
}

/// DELETEALL, stamped now in `e`'s base frame, for every namespace `builder` has drawn
/// (a model change, a new selection, shutdown); nothing is sent if it drew none.
fn clear_markers(builder: &mut markers::MarkerBuilder, dds: &publish::Dds, e: &Analyzer) {
    let header = Header {
        stamp: dds.now(),
        frame_id: e.base_frame().to_string(),
    };
    let cleared = builder.clear(&header);
    if !cleared.markers.is_empty() {
        dds.publish_markers(&cleared);
    }
}

impl param_services::Apply for Live<'_> {
    fn apply(&mut self, old: &NodeParams, new: &NodeParams) -> Result<(), String> {
        // Everything that can fail first, changing nothing.
        let clock_changed = old.use_sim_time != new.use_sim_time;
        let clock_sub = if clock_changed && new.use_sim_time {
            Some(self.dds.clock_subscription(self.names)?)
        } else {
            None
        };
        let source_changed =
            old.robot_description != new.robot_description || old.urdf_path != new.urdf_path;
        let mut loaded = None;
        if source_changed && !self.relay {
            // Both empty: no source to load, the current model stays.
            if let Some((text, origin)) = initial_urdf(new, self.demo_mode)? {
                loaded = Some(load_engine(&text, &origin, new)?);
            }
        }
        let new_demo = match &loaded {
            Some(e) if self.demo_mode => Some(demo::Demo::new(e, new)?),
            _ => None,
        };
        let reselect =
            loaded.is_none() && (old.pairs != new.pairs || old.base_frame != new.base_frame);
        if reselect {
            if let Some(e) = self.engine.as_mut() {
                // The last fallible step; all or nothing itself.
                e.reselect(&new.base_frame, &new.pairs)
                    .map_err(|err| err.to_string())?;
            }
        }
        // From here on nothing fails.
        if clock_changed {
            self.dds.set_clock_source(clock_sub);
            node_info!("{}", clock_line(new.use_sim_time));
        }
        let style_changed = old.marker != new.marker;
        if loaded.is_some() || style_changed {
            self.clear_markers();
        }
        if style_changed {
            *self.builder = markers::MarkerBuilder::new(new.marker.clone());
        }
        if let Some(e) = loaded {
            node_info!(
                "loaded `{}`: {} links, {} pairs selected, base frame `{}`",
                e.model().name(),
                e.model().mechanism().links().len(),
                e.pairs().len(),
                e.base_frame()
            );
            if let Err(err) = self.dds.set_pairs(self.names, &e) {
                node_warn!("twist publishers: {err}");
            }
            self.frames.set_model(&e);
            if new_demo.is_some() {
                *self.demo = new_demo;
            }
            *self.engine = Some(e);
            *self.dirty = false;
        } else if let (true, Some(e)) = (reselect, self.engine.as_ref()) {
            if let Err(err) = self.dds.set_pairs(self.names, e) {
                node_warn!("twist publishers: {err}");
            }
            self.frames.set_model(e);
        }
        if (reselect || style_changed)
            && self.engine.as_ref().is_some_and(|e| e.computed().is_some())
        {
            // Republish at once from the last joint state.
            *self.dirty = true;
        }
        *self.min_period = min_period(new.max_rate);
        *self.p = new.clone();
        Ok(())
    }

    fn now(&self) -> Time {
        self.dds.now()
    }
}

/// What the node's clock is, for the log.
fn clock_line(use_sim_time: bool) -> &'static str {
    if use_sim_time {
        "use_sim_time: the node's own stamps follow /clock (zero until the first message)"
    } else {
        "use_sim_time off: the node's own stamps follow the system clock"
    }
}

/// `main` of `axode_node`; returns the exit code.
pub fn main_with_args(argv: Vec<String>) -> i32 {
    let args = match args::parse(argv.get(1..).unwrap_or(&[])) {
        Ok(a) => a,
        Err(e) => {
            eprintln!("axode_node: {e}");
            return 2;
        }
    };
    if args.help {
        println!("{}", args::USAGE);
        return 0;
    }
    if args.version {
        println!("axode_node {}", env!("CARGO_PKG_VERSION"));
        return 0;
    }
    match run(args) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("[ERROR] [axode]: {e}");
            1
        }
    }
}

fn run(args: args::NodeArgs) -> Result<(), String> {
    let names = names::Names::new(
        args.node_name.as_deref().unwrap_or("axode"),
        args.namespace.as_deref().unwrap_or("/"),
        args.remaps.clone(),
    )?;
    let logger = log::logger_name(&names.fully_qualified());
    log::init(&logger, log::level_for(&logger, &args.log_levels)?);
    let params = args.resolve_params(params::defaults(), &names.fully_qualified())?;
    let mut store = param_services::ParamStore::new(&params)?;
    let mut p = store.node_params().clone();

    let stop = Arc::new(AtomicBool::new(false));
    for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(sig, Arc::clone(&stop)).map_err(|e| e.to_string())?;
    }
    // Until the loop: every thread created meanwhile keeps them blocked (see `signals`).
    let signals_blocked =
        signals::block_stop_signals().map_err(|e| format!("cannot block signals: {e}"))?;

    let mut engine = match initial_urdf(&p, args.demo)? {
        Some((text, origin)) if !args.relay => {
            let e = load_engine(&text, &origin, &p)?;
            node_info!(
                "loaded `{}` from {origin}: {} links, {} pairs selected, base frame `{}`",
                e.model().name(),
                e.model().mechanism().links().len(),
                e.pairs().len(),
                e.base_frame()
            );
            Some(e)
        }
        _ => None,
    };

    // Before the DDS participant, the spinner and the logger: their threads inherit these.
    if p.thread_priority > 0 {
        match sched::set_fifo_priority(p.thread_priority) {
            Ok(()) => node_info!(
                "the node's threads run SCHED_FIFO at priority {}",
                p.thread_priority
            ),
            Err(e) => node_warn!(
                "cannot run SCHED_FIFO at priority {} ({e}): it needs CAP_SYS_NICE or an \
                 rtprio limit (/etc/security/limits.conf); running with normal scheduling",
                p.thread_priority
            ),
        }
    }
    if !p.cpu_affinity.is_empty() {
        match sched::set_cpu_affinity(&p.cpu_affinity) {
            Ok(cpus) if p.cpu_affinity.iter().all(|c| cpus.contains(c)) => {
                node_info!("the node's threads run on CPU {cpus:?}")
            }
            Ok(cpus) => node_warn!(
                "cpu_affinity {:?}: the machine lets the node run on CPU {cpus:?} of them only",
                p.cpu_affinity
            ),
            Err(e) => node_warn!(
                "cannot run on CPU {:?} ({e}); running on every CPU",
                p.cpu_affinity
            ),
        }
    }
    let mut dds = publish::Dds::new(&names, &p, args.demo)?;
    node_info!(
        "node {} on ROS_DOMAIN_ID {}{}; subscribed to {}",
        names.fully_qualified(),
        dds.domain_id,
        if dds.localhost_only {
            " (localhost only)"
        } else {
            ""
        },
        dds.joint_states_topic
    );
    if let Some(e) = &engine {
        dds.set_pairs(&names, e)?;
    }
    let mapping = param_services::mapping_from_env();
    let servers = dds.param_servers(&names, mapping)?;
    node_info!(
        "parameter services on {}/* (service mapping {mapping:?}: RMW_IMPLEMENTATION={})",
        names.fully_qualified(),
        std::env::var("RMW_IMPLEMENTATION").unwrap_or_else(|_| "unset".into())
    );
    if p.use_sim_time {
        node_info!("{}", clock_line(true));
    }
    servers.publish_initial(&store, dds.now());
    let mut frames = if args.relay {
        let mut off = p.clone();
        off.ipc.enabled = false;
        off.logger.enabled = false;
        frames::FrameOutput::start(&off, &names.node, &names.fully_qualified())?
    } else {
        frames::FrameOutput::start(&p, &names.node, &names.fully_qualified())?
    };
    if let Some(e) = &engine {
        frames.set_model(e);
    }
    let mut builder = markers::MarkerBuilder::new(p.marker.clone());
    // The MarkerArray's CDR bytes, which the builder rewrites for every update; the
    // publisher hands the buffer back once it has copied it (see `Shared`).
    let mut markers_cdr = axode_msg::Shared::<axode_msg::cdr::Encoded<_>>::default();
    // The outputs' header (stamp, base frame), refilled for each update.
    let mut out_header = Header::default();
    let mut demo = if args.demo {
        let e = engine.as_ref().ok_or("--demo needs a model")?;
        Some(demo::Demo::new(e, &p)?)
    } else {
        None
    };

    let mut min_period = min_period(p.max_rate);
    let started = Instant::now();
    let deadline = args
        .exit_after
        .map(|s| started + Duration::from_secs_f64(s));
    let mut throttle = Throttle::default();
    let mut unknown = UnknownNames::new(Duration::from_secs(5));
    let mut stats = Stats {
        since: Some(started),
        ..Default::default()
    };
    let show_status = args.demo || std::env::var_os("AXODE_STATUS").is_some();
    let mut next_status = started + Duration::from_secs(1);
    let mut dirty = false;
    let mut last_compute: Option<Instant> = None;
    let mut stamp = Time::default();
    let mut received_at = started;
    let mut js_buf: Vec<JointState> = Vec::with_capacity(64);
    let mut params_pending = false;
    let mut warm = warm::KeepWarm::new(
        if args.relay || args.replay {
            0.0
        } else {
            p.keep_warm_rate
        },
        p.marker.clone(),
    );

    signals_blocked.unblock();
    while !stop.load(Ordering::Relaxed) && deadline.map_or(true, |d| Instant::now() < d) {
        let now = Instant::now();
        let mut timeout = Duration::from_millis(50);
        if params_pending {
            timeout = Duration::ZERO;
        }
        if dirty {
            let due = last_compute.map_or(now, |t| t + min_period);
            timeout = timeout.min(due.saturating_duration_since(now));
        }
        if let Some(d) = &demo {
            timeout = timeout.min(d.next.saturating_duration_since(now));
        }
        if let Some(w) = warm.deadline() {
            timeout = timeout.min(w.saturating_duration_since(now));
        }
        dds.wait(timeout);

        // Drain every queued JointState (bounded per wake so that the loop stays live).
        js_buf.clear();
        dds.take_joint_states(&mut js_buf, 100_000);
        if let Some(d) = demo.as_mut() {
            if Instant::now() >= d.next {
                let js = d.tick(dds.now());
                dds.publish_joint_state(&js);
                if !dds.self_delivery {
                    js_buf.push(js);
                }
            }
        }
        let taken_at = Instant::now();
        for js in js_buf.drain(..) {
            stats.received += 1;
            if args.relay {
                dds.relay(&js);
                stats.record(taken_at.elapsed());
                continue;
            }
            if args.replay && engine.as_ref().is_some_and(|e| e.computed().is_some()) {
                // Benchmark baseline: the same outputs, re-stamped, no analysis.
                stamp = js.header.stamp;
                received_at = Instant::now();
                dirty = true;
                continue;
            }
            let Some(e) = engine.as_mut() else {
                throttle.warn("nomodel", Duration::from_secs(5), || {
                    "no robot description yet: joint states are ignored".into()
                });
                continue;
            };
            match e.ingest_state(&js) {
                Ok(ing) => {
                    if let Some(w) = unknown.note(&ing.unknown, Instant::now()) {
                        node_warn!("{w}");
                    }
                    if ing.used > 0 {
                        dirty = true;
                        stamp = js.header.stamp;
                        received_at = Instant::now();
                    }
                }
                Err(r) => {
                    stats.rejected += 1;
                    throttle.warn("rejected", Duration::from_secs(2), || {
                        format!("rejected a JointState: {r}")
                    });
                }
            }
        }

        let now = Instant::now();
        if dirty && last_compute.map_or(true, |t| now >= t + min_period) {
            dirty = false;
            last_compute = Some(now);
            if let Some(e) = engine.as_mut() {
                let analysis_started = Instant::now();
                let result = match e.computed() {
                    Some(_) if args.replay => Ok(()),
                    _ => e.compute().map(|_| ()),
                };
                let analysis_took = analysis_started.elapsed();
                if let Some(w) = e.take_warning() {
                    node_warn!("{w}");
                }
                match result {
                    Ok(()) => {
                        let snap = e.snapshot().expect("an instant was computed");
                        out_header.set(stamp, e.base_frame());
                        let header = &out_header;
                        if !args.replay {
                            stats.record_phase(Phase::Analysis, analysis_took);
                        }
                        if dds.markers_wanted() {
                            let t0 = Instant::now();
                            let out = markers_cdr.reuse();
                            // The replay re-stamps the array it encoded last (if the
                            // publisher gave it back): the node's message, not rebuilt.
                            if !(args.replay && builder.restamp(out, stamp)) {
                                builder.encode_into(snap, header, out);
                            }
                            let t1 = Instant::now();
                            dds.publish_encoded_markers(&markers_cdr);
                            stats.record_phase(Phase::MarkersEncoded, t1 - t0);
                            stats.record_phase(Phase::MarkersPublished, t1.elapsed());
                        }
                        dds.publish_axes(snap, header);
                        dds.publish_twists(snap, header);
                        frames.publish(e, stamp);
                        stats.record(received_at.elapsed());
                        warm.arm(Instant::now());
                    }
                    Err(ComputeError::NoInput) => {}
                    Err(err) => {
                        warm.disarm();
                        throttle.warn("compute", Duration::from_secs(2), || {
                            format!(
                                "cannot compute this instant (keeping the last good state): {err}"
                            )
                        });
                    }
                }
            }
        }

        // Idle: a keep-warm pass when one is due (never while an update is pending).
        if !dirty {
            if let Some(e) = engine.as_mut() {
                warm.tick(Instant::now(), e, &out_header);
            }
        }

        // After the joint states: an update's latency does not wait for the description
        // and parameter readers (what they bring applies from the next update on).
        // A new robot description reloads the model.
        if let Some(text) = dds.take_description() {
            if args.relay {
                // The relay computes nothing.
            } else {
                match load_engine(&text, &p.robot_description_topic, &p) {
                    Ok(e) => {
                        node_info!(
                            "loaded `{}` from {}: {} links, {} pairs selected",
                            e.model().name(),
                            p.robot_description_topic,
                            e.model().mechanism().links().len(),
                            e.pairs().len()
                        );
                        clear_markers(&mut builder, &dds, &e);
                        dds.set_pairs(&names, &e)?;
                        frames.set_model(&e);
                        if args.demo {
                            demo = Some(demo::Demo::new(&e, &p)?);
                        }
                        engine = Some(e);
                        dirty = false;
                        warm.disarm();
                    }
                    Err(e) => node_warn!("ignoring the new robot description: {e}"),
                }
            }
        }

        // Parameter requests: a few per iteration, so that a flood of them cannot starve
        // the joint states (the rest is taken on the next turn, without waiting).
        params_pending = servers.poll(
            &mut store,
            &mut Live {
                demo_mode: args.demo,
                relay: args.relay,
                names: &names,
                p: &mut p,
                engine: &mut engine,
                dds: &mut dds,
                builder: &mut builder,
                frames: &mut frames,
                demo: &mut demo,
                dirty: &mut dirty,
                min_period: &mut min_period,
            },
            PARAM_REQUESTS_PER_TURN,
        );

        frames.poll();
        if show_status && now >= next_status {
            next_status = now + Duration::from_secs(1);
            let pairs = engine.as_ref().map_or(0, |e| e.pairs().len());
            let mobility = engine
                .as_ref()
                .and_then(|e| e.computed())
                .map(|c| c.mobility);
            let mut line = stats.line(pairs, mobility);
            if let Some(f) = frames.status() {
                line.push_str(", ");
                line.push_str(&f);
            }
            demo::status(&line);
        }
    }
    if show_status {
        eprintln!();
    }
    node_info!("{}", stats.summary());
    if p.keep_warm_rate > 0.0 {
        node_info!(
            "keep_warm_rate {} Hz: {} keep-warm passes while idle",
            p.keep_warm_rate,
            warm.passes()
        );
    }
    node_info!("shutting down");
    if let Some(e) = &engine {
        clear_markers(&mut builder, &dds, e);
    }
    frames.finish();
    drop(servers);
    drop(dds);
    Ok(())
}

#[cfg(test)]
mod tests;
