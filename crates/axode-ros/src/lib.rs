//! The ROS 2 node `axode_node` (cargo feature `ros`, on by default), on ros2-client /
//! RustDDS: no ROS installation needed.
//!
//! ```text
//! /joint_states (sensor_msgs/JointState) ─┐            ┌─> ~/markers (visualization_msgs/MarkerArray)
//! /robot_description (std_msgs/String) ───┼─> Analyzer ┼─> ~/axes (axode_msgs/ScrewAxisArray)
//! params: robot_description, urdf_path ───┘            ├─> ~/twist/<a>/<b> (geometry_msgs/TwistStamped)
//!                                                      └─> iceoryx2 AxisFrame ─> axode_logger, built-in logger
//! ```
//!
//! [`Node`] is the node: [`Node::start`], then [`Node::update`] (one turn of the loop)
//! until SIGINT/SIGTERM or `--exit-after`, then [`Node::shutdown`]: the markers are
//! cleared (DELETEALL) and every DDS entity is dropped (disposed) before exit. The
//! computation is the core's [`Analyzer`](axode_core::analyzer::Analyzer); every output
//! reads its [`Snapshot`](axode_core::analyzer::Snapshot).
//!
//! Modules: [`args`] (command line, `--ros-args`), [`params`] (parameters, params
//! files), [`names`] (name resolution, remaps), [`qos`], [`engine`] (JointState into the analyzer),
//! [`markers`] (MarkerArray), [`publish`] (the DDS side), [`demo`] (`--demo`),
//! [`frames`] (one iceoryx2 frame per update, the built-in logger), [`param_services`]
//! (the ROS 2 parameter services, polled from the same loop: `ros2 param set` takes
//! effect at once), [`loader`] (a big model reloaded on a worker thread).
#![warn(missing_docs)]

pub mod args;
pub mod clock;
pub mod demo;
pub mod engine;
pub mod error;
pub mod frames;
pub mod latency;
pub mod loader;
pub mod log;
pub use axode_msg::markers;
pub mod names;
pub mod param_services;
pub mod param_table;
pub mod params;
pub mod publish;
pub mod qos;
pub mod sched;
pub mod signals;
pub mod update;

use axode_core::kinematics::KinematicModel;
use axode_core::urdf::UrdfError;
pub mod warm;

use axode_msg::cdr::Encoded;
use axode_msg::live_axodes::{LiveAxodes, LiveAxodesSettings};
use axode_msg::sensor::JointState;
use axode_msg::std::{Header, Time};
use axode_msg::visualization::MarkerArray;
use axode_msg::Shared;
use engine::{Analyzer, ComputeError, IngestJointState, UnknownNames};
use error::{LoadError, NodeError};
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

/// Where the model comes from: the `robot_description` text, else the file
/// `urdf_path` (a URDF or a YAML closure sidecar naming one, as the CLI takes), else,
/// with `--demo`, the built-in four-bar. `None`: no source yet (the topic may bring one).
/// A file that cannot be read is an error here; the parse is [`loader::ModelSource::build`].
fn model_source(p: &NodeParams, demo: bool) -> Result<Option<loader::ModelSource>, LoadError> {
    Ok(Some(if !p.robot_description.is_empty() {
        loader::ModelSource::text(p.robot_description.clone(), "robot_description")
    } else if !p.urdf_path.is_empty() {
        loader::ModelSource::file(&p.urdf_path)?
    } else if demo {
        loader::ModelSource::text(demo::BUILTIN_URDF.to_string(), "built-in four-bar")
    } else {
        return Ok(None);
    }))
}

/// [`model_source`] built here: the analyzer, its origin and the description text (what
/// the logger records).
fn load_model(p: &NodeParams, demo: bool) -> Result<Option<(Analyzer, String, String)>, LoadError> {
    let Some(s) = model_source(p, demo)? else {
        return Ok(None);
    };
    Ok(Some((s.build(p)?, s.origin, s.text)))
}

/// Builds an analyzer from the file `path` (a URDF or a YAML closure sidecar).
fn load_file_engine(path: &str, p: &NodeParams) -> Result<Analyzer, LoadError> {
    let model = axode_core::urdf::load_file(std::path::Path::new(path)).map_err(|e| match e {
        UrdfError::Io { path, message } => LoadError::UrdfPath { path, message },
        other => LoadError::Urdf(other),
    })?;
    analyzer_for(model, path, p)
}

/// Builds an analyzer from URDF text (a `robot_description` message).
pub fn load_engine(text: &str, origin: &str, p: &NodeParams) -> Result<Analyzer, LoadError> {
    analyzer_for(axode_core::urdf::load_str(text, origin, None)?, origin, p)
}

/// Models of more links than this find their classes on a worker thread (the geometric
/// engine takes about 0.1 s at 50 links and grows as a power of the links).
const BACKGROUND_CLASSES_LINKS: usize = 30;

/// The analyzer of `model` with the parameters' base frame and pair selection.
fn analyzer_for(
    model: KinematicModel,
    origin: &str,
    p: &NodeParams,
) -> Result<Analyzer, LoadError> {
    let mut a =
        Analyzer::new(model, &p.base_frame, &p.pairs).map_err(|source| LoadError::Setup {
            origin: origin.to_string(),
            source,
        })?;
    a.set_tolerances(p.tolerances);
    // The geometric engine grows as a power of the links: on a big model it runs on its
    // worker thread, and the axes are published meanwhile with the classes the joints
    // give; the engine's classes are taken at a new stamp only (`hold_classes`), so
    // two answers to one stamp never differ. A small model's engine takes milliseconds
    // and runs in its first update.
    a.set_background_classes(a.mechanism().links().len() > BACKGROUND_CLASSES_LINKS);
    // Without frames (which carry every pair) only the selected pairs are computed: the
    // `ground` selection of a 200-link model needs 199 table entries, not 19,900.
    a.set_selected_pairs_only(!p.ipc.enabled);
    Ok(a)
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

/// What changes with the model or a parameter: the analyzer and every output.
struct Outputs {
    engine: Option<Analyzer>,
    dds: publish::Dds,
    /// The messages of an update, encoded (the marker builder among them).
    enc: update::UpdateEncoder,
    frames: frames::FrameOutput,
    demo: Option<demo::Demo>,
    warm: warm::KeepWarm,
    /// A big model being built on a worker thread (see `loader`).
    loader: loader::Loader,
    /// A computation is due (new input, or a selection or style change).
    dirty: bool,
    min_period: Duration,
    /// `~/axodes` (`axodes.window`), and its encoded array, reused.
    live: LiveAxodes,
    live_cdr: Shared<Encoded<MarkerArray>>,
}

/// The live axodes' settings of the parameters.
fn live_settings(p: &NodeParams) -> LiveAxodesSettings {
    LiveAxodesSettings {
        window: p.axodes_window,
        samples: p.axodes_samples,
        max_pairs: p.marker.max_pairs,
    }
}

impl Outputs {
    /// DELETEALL, stamped now in the base frame, for every namespace the builder has
    /// drawn (a model change, a new style, shutdown); nothing is sent if it drew none.
    fn clear_markers(&mut self) {
        let Some(e) = self.engine.as_ref() else {
            return;
        };
        let header = Header {
            stamp: self.dds.now(),
            frame_id: e.base_frame().to_string(),
        };
        let cleared = self.enc.builder.clear(&header);
        if !cleared.markers.is_empty() {
            self.dds.publish_markers(&cleared);
        }
    }

    /// The one way a model is installed (at start, from the robot_description topic, or
    /// by a parameter set): the old markers cleared, the twist publishers and the frame
    /// model set for the new selection, the demo restarted, no computation pending
    /// until the next input, keep-warm disarmed.
    fn install(
        &mut self,
        e: Analyzer,
        origin: &str,
        description: &str,
        names: &names::Names,
        p: &NodeParams,
        demo_mode: bool,
    ) {
        node_info!(
            "loaded `{}` from {origin}: {} links, {} pairs selected, base frame `{}`",
            e.model().name(),
            e.model().mechanism().links().len(),
            e.pairs().len(),
            e.base_frame()
        );
        let left = e.model().frame_only_links();
        if !left.is_empty() {
            node_warn!(
                "left out of the default pairs {} frame(s) of composed joints (not bodies of their own): {}; name them in `pairs` to see them",
                left.len(),
                left.join(", ")
            );
        }
        if e.pairs().is_empty() {
            node_warn!(
                "no link pair is selected: nothing will be published (see parameter `pairs`)"
            );
        }
        warn_marker_cap(&e, p.marker.max_pairs, p.max_twist_topics);
        self.clear_markers();
        if let Err(err) = self.dds.set_pairs(names, &e, p.max_twist_topics) {
            node_warn!("twist publishers: {err}");
        }
        self.frames.set_model(&e, Some(description));
        if demo_mode {
            match demo::Demo::new(&e, p) {
                Ok(d) => self.demo = Some(d),
                Err(err) => node_warn!("demo: {err}"),
            }
        }
        self.live = LiveAxodes::new(live_settings(p));
        self.engine = Some(e);
        self.dirty = false;
        self.warm.disarm();
        // The latest model wins: one still building is dropped unread.
        self.loader.cancel();
    }

    /// Builds `source` on the loader's worker; the current model serves meanwhile.
    fn load_in_background(&mut self, source: loader::ModelSource, p: &NodeParams) {
        node_info!(
            "loading the model from {} ({} bytes) on a worker thread; the current model serves until it is ready{}",
            source.origin,
            source.text.len(),
            if self.loader.pending() {
                " (superseding the load in flight)"
            } else {
                ""
            }
        );
        self.loader.start(source, p);
    }

    /// A new selection (`base_frame`, `pairs`) took effect: the publishers follow.
    fn reselected(&mut self, names: &names::Names, p: &NodeParams) {
        let Some(e) = self.engine.as_ref() else {
            return;
        };
        warn_marker_cap(e, p.marker.max_pairs, p.max_twist_topics);
        if let Err(err) = self.dds.set_pairs(names, e, p.max_twist_topics) {
            node_warn!("twist publishers: {err}");
        }
        self.frames.set_model(e, None);
    }
}

/// Says how many selected pairs `marker.max_pairs` leaves undrawn and
/// `max_twist_topics` without a twist topic, if any.
fn warn_marker_cap(e: &Analyzer, max_pairs: usize, max_twists: usize) {
    let n = e.pairs().len();
    if max_pairs > 0 && n > max_pairs {
        node_warn!(
            "{n} pairs selected: markers for {max_pairs} of them (those with the base frame `{}` first; parameter `marker.max_pairs`, 0 = all); the axis array has every pair",
            e.base_frame()
        );
    }
    if max_twists > 0 && n > max_twists {
        node_warn!(
            "{n} pairs selected: twist topics for {max_twists} of them (those with the base frame first; parameter `max_twist_topics`, 0 = all)"
        );
    }
}

/// The running node as a parameter set sees it: [`param_services::Apply`] for the
/// parameters that change at runtime.
/// - `robot_description` / `urdf_path`: the model is reloaded as from the
///   robot_description topic (a small URDF that does not load refuses the set; a big one
///   is built on the loader's worker and a failure is logged, see [`loader`]; a file
///   that cannot be read refuses the set either way);
/// - `pairs`, `base_frame`: the analyzer re-selects (an unknown link refuses the set),
///   the twist publishers follow, the removed pairs' markers get DELETEALL with the next
///   array, which is computed at once from the last joint state;
/// - `marker.*`: every drawn marker is cleared (DELETEALL) and redrawn in the new style;
/// - `max_rate`: the next computation already waits for the new period.
struct Live<'a> {
    demo_mode: bool,
    names: &'a names::Names,
    p: &'a mut NodeParams,
    out: &'a mut Outputs,
}

impl param_services::Apply for Live<'_> {
    fn apply(
        &mut self,
        old: &NodeParams,
        new: &NodeParams,
    ) -> Result<(), param_services::ApplyError> {
        // Everything that can fail first, changing nothing.
        let clock_changed = old.use_sim_time != new.use_sim_time;
        let clock_sub = if clock_changed && new.use_sim_time {
            Some(self.out.dds.clock_subscription(self.names)?)
        } else {
            None
        };
        let source_changed =
            old.robot_description != new.robot_description || old.urdf_path != new.urdf_path;
        // Both empty: no source to load, the current model stays. A small model is built
        // here (a URDF that does not load refuses the set); a big one on the loader's
        // worker once the set is accepted (an unreadable file still refuses it).
        let source = if source_changed {
            model_source(new, self.demo_mode)?
        } else {
            None
        };
        let (loaded, background) = match source {
            Some(s) if s.is_big() => (None, Some(s)),
            Some(s) => (Some((s.build(new)?, s.origin, s.text)), None),
            None => (None, None),
        };
        if let (Some((e, _, _)), true) = (&loaded, self.demo_mode) {
            demo::Demo::new(e, new)?;
        }
        // With a new model coming, the selection and tolerances go with it.
        let reload = loaded.is_some() || background.is_some();
        let reselect = !reload && (old.pairs != new.pairs || old.base_frame != new.base_frame);
        if reselect {
            if let Some(e) = self.out.engine.as_mut() {
                // The last fallible step; all or nothing itself.
                e.reselect(&new.base_frame, &new.pairs)?;
            }
        }
        // From here on nothing fails.
        if !reload && old.tolerances != new.tolerances {
            if let Some(e) = self.out.engine.as_mut() {
                e.set_tolerances(new.tolerances);
                self.out.dirty = e.computed().is_some();
            }
        }
        if clock_changed {
            self.out.dds.set_clock_source(clock_sub);
            node_info!("{}", clock_line(new.use_sim_time));
        }
        if live_settings(old) != live_settings(new) {
            self.out.live = LiveAxodes::new(live_settings(new));
        }
        let style_changed = old.marker != new.marker;
        if style_changed {
            self.out.clear_markers();
            self.out.enc.builder = markers::MarkerBuilder::new(new.marker.clone());
        }
        if let Some((e, origin, text)) = loaded {
            self.out
                .install(e, &origin, &text, self.names, new, self.demo_mode);
        } else if let Some(s) = background {
            self.out.load_in_background(s, new);
        } else if source_changed {
            // No source left: the current model stays, a load in flight is dropped.
            self.out.loader.cancel();
        } else if reselect {
            self.out.reselected(self.names, new);
        }
        if (reselect || style_changed)
            && self
                .out
                .engine
                .as_ref()
                .is_some_and(|e| e.computed().is_some())
        {
            // Republish at once from the last joint state.
            self.out.dirty = true;
        }
        self.out.min_period = min_period(new.max_rate);
        *self.p = new.clone();
        Ok(())
    }

    fn now(&self) -> Time {
        self.out.dds.now()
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
    match Node::start(args) {
        Ok(mut node) => {
            while node.update() {}
            node.shutdown();
            0
        }
        Err(e) => {
            eprintln!("[ERROR] [axode]: {e}");
            1
        }
    }
}

/// The node: its parameters, its DDS entities and outputs, the analyzer of the current
/// model and the loop's bookkeeping. [`Node::start`] sets it up; each
/// [`Node::update`] is one turn of the loop; [`Node::shutdown`] clears and disposes.
///
/// One thread runs everything but the build of a big reloaded model ([`loader`]): a mio poll on the subscriptions with a timeout (at most
/// 50 ms, so a signal is seen promptly). Each turn drains every queued JointState into
/// the analyzer (cheap), then computes at most once, and not sooner than `1/max_rate`
/// after the previous computation: a burst is coalesced and the newest state is always
/// the one computed.
pub struct Node {
    demo_mode: bool,
    names: names::Names,
    p: NodeParams,
    store: param_services::ParamStore,
    servers: param_services::ParamServers,
    out: Outputs,
    stop: Arc<AtomicBool>,
    deadline: Option<Instant>,
    throttle: Throttle,
    unknown: UnknownNames,
    stats: Stats,
    show_status: bool,
    status_display: demo::StatusDisplay,
    next_status: Instant,
    last_compute: Option<Instant>,
    /// The stamp and the arrival of the newest JointState used.
    stamp: Time,
    /// The stamp of the last computed instant: a repeated stamp is answered with the
    /// classes it was answered with before ([`Analyzer::hold_classes`]).
    computed_stamp: Option<Time>,
    received_at: Instant,
    js_buf: Vec<JointState>,
    params_pending: bool,
    /// The outputs' header (stamp, base frame), refilled for each update.
    out_header: Header,
}

impl Node {
    /// Parses the parameters, loads the model, creates every DDS entity, the parameter
    /// services and the frame output, and installs the SIGINT/SIGTERM handlers.
    pub fn start(args: args::NodeArgs) -> Result<Node, NodeError> {
        let names = names::Names::new(
            args.node_name.as_deref().unwrap_or("axode"),
            args.namespace.as_deref().unwrap_or("/"),
            args.remaps.clone(),
        )?;
        let logger = log::logger_name(&names.fully_qualified());
        log::init(&logger, log::level_for(&logger, &args.log_levels)?);
        let params = args.resolve_params(params::defaults(), &names.fully_qualified())?;
        let store = param_services::ParamStore::new(&params)?;
        let p = store.node_params().clone();

        let stop = Arc::new(AtomicBool::new(false));
        for sig in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
            signal_hook::flag::register(sig, Arc::clone(&stop))
                .map_err(|source| NodeError::SignalHandler { source })?;
        }
        // Until the loop: every thread created meanwhile keeps them blocked (see `signals`).
        let signals_blocked =
            signals::block_stop_signals().map_err(|source| NodeError::BlockSignals { source })?;

        let loaded = load_model(&p, args.demo)?;
        if args.demo && loaded.is_none() {
            return Err(NodeError::DemoWithoutModel);
        }
        // Before the DDS participant, the spinner and the logger: their threads inherit these.
        set_scheduling(&p);
        let dds = publish::Dds::new(&names, &p, args.demo)?;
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
        let frames = frames::FrameOutput::start(
            &p,
            &names.node,
            &names.fully_qualified(),
            loaded.as_ref().map(|(e, _, _)| e),
        )?;
        let mut out = Outputs {
            engine: None,
            dds,
            enc: update::UpdateEncoder::new(p.marker.clone()),
            frames,
            demo: None,
            warm: warm::KeepWarm::new(p.keep_warm_rate, p.marker.clone()),
            loader: loader::Loader::default(),
            dirty: false,
            min_period: min_period(p.max_rate),
            live: LiveAxodes::new(live_settings(&p)),
            live_cdr: Shared::default(),
        };
        let description_topic = match p.robot_description_topic.as_str() {
            "" => "/robot_description".to_string(),
            t => names.resolve(t)?,
        };
        out.frames
            .set_topics(&out.dds.joint_states_topic, &description_topic);
        if let Some((e, origin, text)) = loaded {
            out.install(e, &origin, &text, &names, &p, args.demo);
        }
        let mapping = param_services::mapping_from_env();
        let servers = out.dds.param_servers(&names, mapping)?;
        node_info!(
            "parameter services on {}/* (service mapping {mapping:?}: RMW_IMPLEMENTATION={})",
            names.fully_qualified(),
            std::env::var("RMW_IMPLEMENTATION").unwrap_or_else(|_| "unset".into())
        );
        if p.use_sim_time {
            node_info!("{}", clock_line(true));
        }
        servers.publish_initial(&store, out.dds.now());
        let started = Instant::now();
        signals_blocked.unblock();
        Ok(Node {
            demo_mode: args.demo,
            names,
            store,
            servers,
            out,
            stop,
            deadline: args
                .exit_after
                .map(|s| started + Duration::from_secs_f64(s)),
            throttle: Throttle::default(),
            unknown: UnknownNames::new(Duration::from_secs(5)),
            stats: Stats {
                since: Some(started),
                ..Default::default()
            },
            show_status: args.demo || std::env::var_os("AXODE_STATUS").is_some(),
            status_display: demo::StatusDisplay::default(),
            next_status: started + Duration::from_secs(1),
            last_compute: None,
            stamp: Time::default(),
            computed_stamp: None,
            received_at: started,
            js_buf: Vec::with_capacity(64),
            params_pending: false,
            out_header: Header::default(),
            p,
        })
    }

    /// One turn of the loop: wait for data (or the next deadline), take every queued
    /// JointState, compute and publish when due, then the robot description, the
    /// parameter requests, the frame output's housekeeping and the status line. False
    /// once a stop signal or `--exit-after` ends the node.
    pub fn update(&mut self) -> bool {
        if self.stop.load(Ordering::Relaxed) || self.deadline.is_some_and(|d| Instant::now() >= d) {
            return false;
        }
        self.wait();
        self.take_inputs();
        let now = Instant::now();
        if self.out.dirty
            && self
                .last_compute
                .map_or(true, |t| now >= t + self.out.min_period)
        {
            self.out.dirty = false;
            self.last_compute = Some(now);
            self.compute_and_publish();
        }
        // Idle: a keep-warm pass when one is due (never while an update is pending).
        if !self.out.dirty {
            if let Some(e) = self.out.engine.as_mut() {
                self.out.warm.tick(Instant::now(), e, &self.out_header);
            }
        }
        // After the joint states: an update's latency does not wait for the description
        // and parameter readers (what they bring applies from the next update on).
        if let Some(text) = self.out.dds.take_description() {
            let source = loader::ModelSource::text(text, &self.p.robot_description_topic);
            if source.is_big() {
                self.out.load_in_background(source, &self.p);
            } else {
                match source.build(&self.p) {
                    Ok(e) => self.out.install(
                        e,
                        &source.origin,
                        &source.text,
                        &self.names,
                        &self.p,
                        self.demo_mode,
                    ),
                    Err(e) => node_warn!("ignoring the new robot description: {e}"),
                }
            }
        }
        if let Some(done) = self.out.loader.poll() {
            self.install_loaded(done);
        }
        // Parameter requests: a few per turn, so that a flood of them cannot starve the
        // joint states (the rest is taken on the next turn, without waiting).
        self.params_pending = self.servers.poll(
            &mut self.store,
            &mut Live {
                demo_mode: self.demo_mode,
                names: &self.names,
                p: &mut self.p,
                out: &mut self.out,
            },
            PARAM_REQUESTS_PER_TURN,
        );
        self.out.frames.poll();
        self.status(now);
        true
    }

    /// A model built on the loader's worker: installed with the parameters as they are
    /// now (a `pairs`, `base_frame` or tolerance set while it was building applies to
    /// it), or, if it failed, logged (the current model stays).
    fn install_loaded(&mut self, done: loader::Loaded) {
        let origin = &done.source.origin;
        let mut e = match done.result {
            Ok(e) => e,
            Err(err) => {
                node_warn!("the model from {origin} did not load (the current model stays): {err}");
                return;
            }
        };
        node_info!(
            "the model from {origin} was built on a worker thread in {:.1} ms",
            done.took.as_secs_f64() * 1e3
        );
        let p = &self.p;
        if p.base_frame != done.params.base_frame || p.pairs != done.params.pairs {
            if let Err(err) = e.reselect(&p.base_frame, &p.pairs) {
                node_warn!("the model from {origin} keeps the selection it was built with: {err}");
            }
        }
        e.set_tolerances(p.tolerances);
        self.out.install(
            e,
            origin,
            &done.source.text,
            &self.names,
            &self.p,
            self.demo_mode,
        );
    }

    /// Waits for data, a due computation, the demo's next tick or a keep-warm pass.
    fn wait(&mut self) {
        let now = Instant::now();
        let mut timeout = Duration::from_millis(50);
        if self.params_pending {
            timeout = Duration::ZERO;
        } else if self.out.loader.pending() {
            // The worker's result is polled, not signalled.
            timeout = timeout.min(Duration::from_millis(5));
        }
        if self.out.dirty {
            let due = self.last_compute.map_or(now, |t| t + self.out.min_period);
            timeout = timeout.min(due.saturating_duration_since(now));
        }
        if let Some(d) = &self.out.demo {
            timeout = timeout.min(d.next.saturating_duration_since(now));
        }
        if let Some(w) = self.out.warm.deadline() {
            timeout = timeout.min(w.saturating_duration_since(now));
        }
        self.out.dds.wait(timeout);
    }

    /// Drains every queued JointState (bounded per turn so that the loop stays live),
    /// and the demo's own, into the analyzer.
    fn take_inputs(&mut self) {
        self.js_buf.clear();
        self.out.dds.take_joint_states(&mut self.js_buf, 100_000);
        if let Some(d) = self.out.demo.as_mut() {
            if Instant::now() >= d.next {
                let js = d.tick(self.out.dds.now());
                self.out.dds.publish_joint_state(&js);
                if !self.out.dds.self_delivery {
                    self.js_buf.push(js);
                }
            }
        }
        for js in self.js_buf.drain(..) {
            self.stats.received += 1;
            let Some(e) = self.out.engine.as_mut() else {
                self.throttle.warn("nomodel", Duration::from_secs(5), || {
                    "no robot description yet: joint states are ignored".into()
                });
                continue;
            };
            match e.ingest_state(&js) {
                Ok(ing) => {
                    if let Some(w) = self.unknown.note(&ing.unknown, Instant::now()) {
                        node_warn!("{w}");
                    }
                    if ing.used > 0 {
                        // To the logger: what this instant is computed from.
                        self.out.frames.note_input(&js);
                        self.out.dirty = true;
                        self.stamp = js.header.stamp;
                        self.received_at = Instant::now();
                    }
                }
                Err(r) => {
                    self.stats.rejected += 1;
                    self.throttle.warn("rejected", Duration::from_secs(2), || {
                        format!("rejected a JointState: {r}")
                    });
                }
            }
        }
    }

    /// The analysis of the measured state, then every output of the instant.
    fn compute_and_publish(&mut self) {
        let out = &mut self.out;
        let Some(e) = out.engine.as_mut() else {
            return;
        };
        let analysis_started = Instant::now();
        e.hold_classes(self.computed_stamp == Some(self.stamp));
        let result = e.compute().map(|_| ());
        self.computed_stamp = Some(self.stamp);
        let analysis_took = analysis_started.elapsed();
        if let Some(w) = e.take_warning() {
            self.throttle.warn("analysis", Duration::from_secs(2), || w);
        }
        match result {
            Ok(()) => {
                let snap = e.snapshot().expect("an instant was computed");
                self.out_header.set(self.stamp, e.base_frame());
                let header = &self.out_header;
                self.stats.record_phase(Phase::Analysis, analysis_took);
                if let Some(t) = update::publish_update(&mut out.enc, &mut out.dds, snap, header) {
                    self.stats.record_phase(Phase::MarkersEncoded, t.encoded);
                    self.stats.record_phase(Phase::MarkersPublished, t.sent);
                }
                out.frames.publish(e, self.stamp);
                if out.live.enabled() {
                    let t = self.stamp.sec as f64 + 1e-9 * self.stamp.nanosec as f64;
                    out.live.push(e, t);
                    if out.dds.axodes_wanted() {
                        let arr = out.live.build(e, header);
                        out.live_cdr.reuse().encode(arr);
                        out.dds.publish_encoded_axodes(&out.live_cdr);
                    }
                }
                self.stats.record(self.received_at.elapsed());
                out.warm.arm(Instant::now());
            }
            Err(ComputeError::NoInput) => {}
            Err(err) => {
                out.warm.disarm();
                self.throttle.warn("compute", Duration::from_secs(2), || {
                    format!("cannot compute this instant (keeping the last good state): {err}")
                });
            }
        }
    }

    /// The status line, once a second (with `--demo` or `AXODE_STATUS`).
    fn status(&mut self, now: Instant) {
        if !self.show_status || now < self.next_status {
            return;
        }
        self.next_status = now + Duration::from_secs(1);
        let e = self.out.engine.as_ref();
        let pairs = e.map_or(0, |e| e.pairs().len());
        let mobility = e.and_then(|e| e.computed()).map(|c| c.mobility);
        let mut line = self.stats.line(pairs, mobility);
        if let Some(f) = self.out.frames.status() {
            line.push_str(", ");
            line.push_str(&f);
        }
        let axes = e
            .and_then(|e| e.snapshot())
            .map(demo::axes_lines)
            .unwrap_or_default();
        self.status_display.show(&line, &axes);
    }

    /// The exit summary, the markers cleared (DELETEALL), the frame output finished and
    /// every DDS entity dropped (disposed).
    pub fn shutdown(mut self) {
        if self.show_status {
            eprintln!();
        }
        node_info!("{}", self.stats.summary());
        if self.p.keep_warm_rate > 0.0 {
            node_info!(
                "keep_warm_rate {} Hz: {} keep-warm passes while idle",
                self.p.keep_warm_rate,
                self.out.warm.passes()
            );
        }
        node_info!("shutting down");
        self.out.clear_markers();
        let Node { servers, out, .. } = self;
        out.frames.finish();
        drop(servers);
        drop(out.dds);
    }
}

/// `thread_priority` and `cpu_affinity`, for the threads created from here on (a refusal
/// is a warning: the node runs with normal scheduling).
fn set_scheduling(p: &NodeParams) {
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
}

#[cfg(test)]
mod tests;
