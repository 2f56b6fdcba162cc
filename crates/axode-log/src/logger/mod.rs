//! The frame logger (issue 6): subscribes to the frame service and records every frame
//! as ROS 2 messages in MCAP (ROS 2 profile), a rosbag2 directory (MCAP +
//! `metadata.yaml`) and/or CSV. The same code runs as the node's built-in logger thread
//! ([`LoggerThread`]) and as the `axode_logger` binary ([`run`]).
//!
//! Nothing is lost silently: every frame's sequence number is checked
//! ([`crate::ipc::GapTracker`]); gaps are printed when seen and listed in the summary
//! file `<session>_summary.yaml` written at the end. A logger killed with -9 leaves its
//! files readable up to the last flushed chunk (`flush_interval_ms`); a restarted logger
//! cleans up the dead one's iceoryx2 resources and resumes (with `ipc.history` > 0 it
//! first receives the frames the publisher still holds).
//!
//! Beside the outputs, the logger records what they were computed from (issue 17), from
//! the node's side streams ([`crate::ipc::records`]): every JointState the node ingested
//! on the node's input topic (`/joint_states`, or where the node's input was remapped),
//! as the node took it, stamped as it was, logged when received like the frames; and the
//! model on the node's description topic (`/robot_description`, `std_msgs/msg/String`),
//! once per model. Both formats with MCAP carry the `offered_qos_profiles` rosbag2
//! writes ([`qos`]): `/robot_description` transient local and reliable, so `ros2 bag
//! play` latches it; the rest as the node offers its outputs. The CSV rows get the
//! frame's joint columns, named after the model's freedoms ([`sink::CsvSink`]).

pub mod convert;
pub mod qos;
pub mod recover;
pub mod sink;
pub mod source;

use crate::ipc::{
    FrameSubscriber, GapTracker, InputRecord, IpcConfig, IpcError, ModelRecord, RecordSubscriber,
    SequenceCheck, Stream,
};
use axode_msg::axode::ScrewAxisArray;
use axode_msg::frame::AxisFrame;
use axode_msg::geometry::TwistStamped;
use axode_msg::markers::MarkerStyle;
use axode_msg::sensor::JointState;
use axode_msg::std::RosString;
use axode_msg::visualization::MarkerArray;
use axode_msg::RosMessage;
use convert::{FrameMarkers, TwistPairs};
use serde::{Deserialize, Serialize};
use sink::{CsvSink, McapSink, Policy, SinkError};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

/// An output format.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Format {
    /// `<output_dir>/<session>_<i>.mcap`.
    Mcap,
    /// A rosbag2 directory `<output_dir>/<session>/` (MCAP files + metadata.yaml).
    Rosbag2,
    /// `<output_dir>/<session>_<i>.csv`, one row per pair and frame.
    Csv,
}

/// File rotation: a new file when either limit is reached (0 disables a limit).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Rotation {
    /// Bytes per file.
    pub max_bytes: u64,
    /// Seconds per file.
    pub max_seconds: u64,
}

impl Default for Rotation {
    fn default() -> Self {
        Rotation {
            max_bytes: 512 * 1024 * 1024,
            max_seconds: 0,
        }
    }
}

/// The `logger:` section of `config/logger.yaml`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LoggerConfig {
    /// Directory the sessions are written to (created).
    pub output_dir: PathBuf,
    /// Session name prefix; the session is `<name>_<unix ms>`.
    pub name: String,
    /// Output formats.
    pub formats: Vec<Format>,
    /// Prefix of the topics (`<prefix>/axes`, `<prefix>/markers`, `<prefix>/twist/<a>/<b>`).
    pub topic_prefix: String,
    /// Record the MarkerArray topic.
    pub markers: bool,
    /// Which pairs are drawn (a frame holds every pair; see [`convert`]).
    pub marker_pairs: TwistPairs,
    /// How they are drawn: the node's `marker.*` settings, by default the node's
    /// defaults (the node's own builder draws them).
    pub marker: MarkerStyle,
    /// Which pairs get a TwistStamped topic.
    pub twists: TwistPairs,
    /// MCAP chunk size (bytes).
    pub chunk_bytes: u64,
    /// Longest time between flushes to the OS (ms): what a kill -9 can lose.
    pub flush_interval_ms: u64,
    /// Rotation.
    pub rotation: Rotation,
    /// Most frames taken per poll before the files get a chance to flush.
    pub max_frames_per_poll: usize,
}

impl Default for LoggerConfig {
    fn default() -> Self {
        LoggerConfig {
            output_dir: PathBuf::from("bags"),
            name: "axode".into(),
            formats: vec![Format::Rosbag2],
            topic_prefix: "/axode".into(),
            markers: true,
            marker_pairs: TwistPairs::All,
            marker: MarkerStyle::default(),
            twists: TwistPairs::Ground,
            chunk_bytes: 1 << 20,
            flush_interval_ms: 200,
            rotation: Rotation::default(),
            max_frames_per_poll: 4096,
        }
    }
}

/// `config/logger.yaml`: the frame service and the logger.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The frame service (shared with the node).
    pub ipc: IpcConfig,
    /// The logger.
    pub logger: LoggerConfig,
}

impl Config {
    /// Reads a YAML file.
    pub fn load(path: &Path) -> Result<Config, LoggerError> {
        let text = std::fs::read_to_string(path).map_err(|e| LoggerError::Config {
            path: path.display().to_string(),
            detail: e.to_string(),
        })?;
        serde_yaml::from_str(&text).map_err(|e| LoggerError::Config {
            path: path.display().to_string(),
            detail: e.to_string(),
        })
    }
}

/// Errors of the logger.
#[derive(Debug, thiserror::Error)]
pub enum LoggerError {
    /// The configuration file is unreadable or invalid.
    #[error("config `{path}`: {detail}")]
    Config {
        /// The file.
        path: String,
        /// What is wrong.
        detail: String,
    },
    /// The frame service failed.
    #[error(transparent)]
    Ipc(#[from] IpcError),
    /// An output file failed.
    #[error(transparent)]
    Sink(#[from] SinkError),
    /// CDR serialisation failed.
    #[error("CDR encoding of {what}: {detail}")]
    Cdr {
        /// The message type.
        what: &'static str,
        /// The cause.
        detail: String,
    },
}

/// What a logger session did.
#[derive(Clone, Debug, Default)]
pub struct LoggerSummary {
    /// Frames written.
    pub frames: u64,
    /// ROS messages written (all topics, per format MCAP/rosbag2 once).
    pub messages: u64,
    /// Frames detected missing by sequence number.
    pub missing: u64,
    /// The gaps `(first, last)` (at most the tracker's `KEEP` most recent).
    pub gaps: Vec<(u64, u64)>,
    /// Publisher restarts seen.
    pub restarts: u64,
    /// The first sequence number received (a resumed logger starts late).
    pub first_sequence: Option<u64>,
    /// The last sequence number received.
    pub last_sequence: Option<u64>,
    /// Files written.
    pub files: Vec<PathBuf>,
    /// Dead iceoryx2 nodes cleaned up at start.
    pub cleaned_dead_nodes: u64,
    /// Input JointStates written (per format MCAP/rosbag2 once).
    pub inputs: u64,
    /// Input records detected missing by sequence number.
    pub inputs_missing: u64,
    /// Robot descriptions written (one per model).
    pub descriptions: u64,
    /// Model records detected missing by sequence number.
    pub models_missing: u64,
    /// Side-stream records that could not be read.
    pub malformed_records: u64,
}

impl LoggerSummary {
    /// The summary as YAML (written to `<session>_summary.yaml`).
    pub fn to_yaml(&self) -> String {
        let mut y = format!(
            "frames: {}\nmessages: {}\nmissing: {}\nrestarts: {}\nfirst_sequence: {}\nlast_sequence: {}\ncleaned_dead_nodes: {}\ngaps:\n",
            self.frames,
            self.messages,
            self.missing,
            self.restarts,
            self.first_sequence.map_or("null".into(), |s| s.to_string()),
            self.last_sequence.map_or("null".into(), |s| s.to_string()),
            self.cleaned_dead_nodes
        );
        y.push_str(&format!(
            "inputs: {}\ninputs_missing: {}\ndescriptions: {}\nmodels_missing: {}\nmalformed_records: {}\n",
            self.inputs,
            self.inputs_missing,
            self.descriptions,
            self.models_missing,
            self.malformed_records
        ));
        for (a, b) in &self.gaps {
            y.push_str(&format!("  - [{a}, {b}]\n"));
        }
        y.push_str("files:\n");
        for f in &self.files {
            y.push_str(&format!("  - {}\n", f.display()));
        }
        y
    }
}

/// The writing half of a logger: frames in, files out (no iceoryx2; usable directly).
pub struct Recorder {
    cfg: LoggerConfig,
    session: String,
    mcap: Vec<McapSink>,
    csv: Option<CsvSink>,
    summary: LoggerSummary,
    topic_axes: String,
    topic_markers: String,
    markers: FrameMarkers,
    /// The models seen (newest last, at most [`Recorder::MODELS_KEPT`]).
    models: Vec<ModelRecord>,
    /// The robot description last written.
    description: Option<String>,
}

impl Recorder {
    /// Creates the session's outputs under `cfg.output_dir`.
    pub fn create(cfg: &LoggerConfig) -> Result<Recorder, LoggerError> {
        let ms = crate::ipc::now_ns() / 1_000_000;
        let mut session = format!("{}_{ms}", cfg.name);
        // Two sessions in the same millisecond (tests) get distinct names.
        let mut k = 1;
        while cfg.output_dir.join(&session).exists()
            || cfg.output_dir.join(format!("{session}_0.mcap")).exists()
            || cfg.output_dir.join(format!("{session}_0.csv")).exists()
        {
            session = format!("{}_{ms}-{k}", cfg.name);
            k += 1;
        }
        let policy = Policy {
            chunk_bytes: cfg.chunk_bytes,
            flush_interval: Duration::from_millis(cfg.flush_interval_ms),
            max_bytes: cfg.rotation.max_bytes,
            max_duration: Duration::from_secs(cfg.rotation.max_seconds),
        };
        let mut mcap = Vec::new();
        let mut csv = None;
        for f in &cfg.formats {
            match f {
                Format::Mcap => {
                    mcap.push(McapSink::create(&cfg.output_dir, &session, false, policy)?)
                }
                Format::Rosbag2 => mcap.push(McapSink::create(
                    &cfg.output_dir.join(&session),
                    &session,
                    true,
                    policy,
                )?),
                Format::Csv => csv = Some(CsvSink::create(&cfg.output_dir, &session, policy)?),
            }
        }
        for s in mcap.iter_mut() {
            s.set_default_qos(qos::Profile::OUTPUT.yaml());
        }
        let prefix = cfg.topic_prefix.trim_end_matches('/');
        Ok(Recorder {
            models: Vec::new(),
            description: None,
            topic_axes: format!("{prefix}/axes"),
            topic_markers: format!("{prefix}/markers"),
            markers: FrameMarkers::new(cfg.marker.clone(), cfg.marker_pairs),
            cfg: cfg.clone(),
            session,
            mcap,
            csv,
            summary: LoggerSummary::default(),
        })
    }

    /// Most models remembered (their freedoms name the CSV columns of their frames).
    pub const MODELS_KEPT: usize = 16;

    /// The model of frames with this mechanism hash, if it was received.
    pub fn model(&self, mechanism_hash: u64) -> Option<&ModelRecord> {
        self.models
            .iter()
            .rev()
            .find(|m| m.mechanism_hash == mechanism_hash)
    }

    /// Records a model received at `log_ns`: remembered for its frames, and its robot
    /// description written on its description topic (`std_msgs/msg/String`, transient
    /// local) unless it is the one written last (a re-selection on the same model, or
    /// the history a restarted subscription gets again).
    pub fn record_model(&mut self, m: ModelRecord, log_ns: u64) -> Result<(), LoggerError> {
        let new_text =
            !m.description.is_empty() && self.description.as_ref() != Some(&m.description);
        if new_text && !self.mcap.is_empty() {
            let topic = if m.description_topic.is_empty() {
                "/robot_description"
            } else {
                &m.description_topic
            };
            let data = cdr(
                &RosString {
                    data: m.description.clone(),
                },
                "String",
            )?;
            for s in self.mcap.iter_mut() {
                s.set_qos(topic, qos::Profile::LATCHED.yaml());
                s.write(
                    topic,
                    RosString::TYPE_NAME,
                    RosString::SCHEMA,
                    m.sequence,
                    log_ns,
                    log_ns,
                    &data,
                )?;
            }
            self.summary.messages += self.mcap.len() as u64;
            self.summary.descriptions += 1;
        }
        if new_text {
            self.description = Some(m.description.clone());
        }
        self.models.retain(|k| k.mechanism_hash != m.mechanism_hash);
        if self.models.len() == Self::MODELS_KEPT {
            self.models.remove(0);
        }
        self.models.push(m);
        Ok(())
    }

    /// Records one input JointState received at `log_ns`, on the input topic of its
    /// model (`/joint_states` when the model is not known), stamped as it was.
    pub fn record_input(&mut self, r: &InputRecord<'_>, log_ns: u64) -> Result<(), LoggerError> {
        if self.mcap.is_empty() {
            return Ok(());
        }
        let topic = match self.model(r.mechanism_hash) {
            Some(m) if !m.input_topic.is_empty() => m.input_topic.clone(),
            _ => "/joint_states".to_string(),
        };
        let stamp_ns = (r.stamp_sec.max(0) as u64) * 1_000_000_000 + r.stamp_nanosec as u64;
        for s in self.mcap.iter_mut() {
            s.write(
                &topic,
                JointState::TYPE_NAME,
                JointState::SCHEMA,
                r.sequence,
                log_ns,
                stamp_ns,
                r.cdr,
            )?;
        }
        self.summary.messages += self.mcap.len() as u64;
        self.summary.inputs += 1;
        Ok(())
    }

    /// The side streams' losses for the summary.
    pub fn note_streams(
        &mut self,
        inputs: Option<&GapTracker>,
        models: Option<&GapTracker>,
        malformed: u64,
    ) {
        self.summary.inputs_missing = inputs.map_or(0, |t| t.missing);
        self.summary.models_missing = models.map_or(0, |t| t.missing);
        self.summary.malformed_records = malformed;
    }

    /// The session name (`<name>_<unix ms>`).
    pub fn session(&self) -> &str {
        &self.session
    }

    /// The rosbag2 directory of this session (whether or not that format is on).
    pub fn bag_dir(&self) -> PathBuf {
        self.cfg.output_dir.join(&self.session)
    }

    /// Records one frame received at `log_ns` (ns since the epoch).
    pub fn record(&mut self, frame: &AxisFrame, log_ns: u64) -> Result<(), LoggerError> {
        let stamp_ns = frame.stamp.as_nanos();
        let seq = frame.sequence;
        if !self.mcap.is_empty() {
            let name = if frame.mechanism_name().is_empty() {
                format!("hash:{:#018x}", frame.mechanism_hash)
            } else {
                frame.mechanism_name().to_string()
            };
            let axes = cdr(&convert::axis_array(frame, &name), "ScrewAxisArray")?;
            let markers = if self.cfg.markers {
                Some(cdr(&self.markers.build(frame), "MarkerArray")?)
            } else {
                None
            };
            let twists: Vec<(String, Vec<u8>)> = convert::twists(frame, self.cfg.twists)
                .into_iter()
                .map(|(t, m)| {
                    let prefix = self.cfg.topic_prefix.trim_end_matches('/');
                    Ok((format!("{prefix}/{t}"), cdr(&m, "TwistStamped")?))
                })
                .collect::<Result<_, LoggerError>>()?;
            for s in self.mcap.iter_mut() {
                s.write(
                    &self.topic_axes,
                    ScrewAxisArray::TYPE_NAME,
                    ScrewAxisArray::SCHEMA,
                    seq,
                    log_ns,
                    stamp_ns,
                    &axes,
                )?;
                if let Some(m) = &markers {
                    s.write(
                        &self.topic_markers,
                        MarkerArray::TYPE_NAME,
                        MarkerArray::SCHEMA,
                        seq,
                        log_ns,
                        stamp_ns,
                        m,
                    )?;
                }
                for (topic, data) in &twists {
                    s.write(
                        topic,
                        TwistStamped::TYPE_NAME,
                        TwistStamped::SCHEMA,
                        seq,
                        log_ns,
                        stamp_ns,
                        data,
                    )?;
                }
            }
            self.summary.messages +=
                (1 + markers.is_some() as u64 + twists.len() as u64) * self.mcap.len() as u64;
        }
        if let Some(c) = self.csv.as_mut() {
            let names = self
                .models
                .iter()
                .rev()
                .find(|m| m.mechanism_hash == frame.mechanism_hash)
                .map(|m| &m.freedoms[..]);
            c.write(frame, names)?;
        }
        self.summary.frames += 1;
        self.summary.first_sequence.get_or_insert(seq);
        self.summary.last_sequence = Some(seq);
        Ok(())
    }

    /// Flushes outputs whose flush interval has passed.
    pub fn tick(&mut self) -> Result<(), LoggerError> {
        for s in self.mcap.iter_mut() {
            s.tick()?;
        }
        if let Some(c) = self.csv.as_mut() {
            c.tick()?;
        }
        Ok(())
    }

    /// Flushes every output now (chunks closed and handed to the OS).
    pub fn flush(&mut self) -> Result<(), LoggerError> {
        for s in self.mcap.iter_mut() {
            s.flush()?;
        }
        Ok(())
    }

    /// Finishes every file and writes `<output_dir>/<session>_summary.yaml`.
    pub fn finish(
        mut self,
        tracker: Option<&crate::ipc::GapTracker>,
    ) -> Result<LoggerSummary, LoggerError> {
        let mut files = Vec::new();
        for s in self.mcap.drain(..) {
            files.extend(s.finish()?.into_iter().map(|f| f.path));
        }
        if let Some(c) = self.csv.take() {
            files.extend(c.finish()?);
        }
        self.summary.files = files;
        if let Some(t) = tracker {
            self.summary.missing = t.missing;
            self.summary.restarts = t.restarts;
            self.summary.gaps = t.gaps.iter().map(|g| (g.first, g.last)).collect();
        }
        let path = self
            .cfg
            .output_dir
            .join(format!("{}_summary.yaml", self.session));
        std::fs::write(&path, self.summary.to_yaml()).map_err(|source| SinkError::Io {
            path: path.display().to_string(),
            source,
        })?;
        Ok(self.summary)
    }
}

fn cdr<M: serde::Serialize>(m: &M, what: &'static str) -> Result<Vec<u8>, LoggerError> {
    axode_msg::to_cdr(m).map_err(|e| LoggerError::Cdr {
        what,
        detail: e.to_string(),
    })
}

/// How a logger session ends.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum StopReason {
    /// The stop flag was set.
    Requested,
    /// iceoryx2 caught SIGINT or SIGTERM.
    Signal,
    /// The configured frame count was reached.
    FrameLimit,
}

/// Options of one run of [`run`].
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// iceoryx2 node name (unique names help `iox2 node list`).
    pub node_name: String,
    /// Let iceoryx2 catch SIGINT/SIGTERM (the standalone binary); false in the node.
    pub handle_signals: bool,
    /// Stop after this many frames (tests, soak).
    pub max_frames: Option<u64>,
    /// Print each gap to stderr when seen.
    pub report_gaps: bool,
}

/// The side streams of one logger run: each `None` when its service could not be
/// opened (a warning; the frames are still recorded).
struct Streams {
    models: Option<RecordSubscriber>,
    inputs: Option<RecordSubscriber>,
}

impl Streams {
    /// On the frame subscriber's iceoryx2 node (one node per logger: a logger killed
    /// with -9 leaves one node to clean up).
    fn open(config: &IpcConfig, frames: &FrameSubscriber, report: bool) -> Streams {
        let open = |stream: Stream, tag: &str| match RecordSubscriber::on_node(
            frames.iceoryx_node(),
            config,
            stream,
        ) {
            Ok(s) => Some(s),
            Err(e) => {
                if report {
                    eprintln!("axode_logger: no {tag} stream (only the frames are recorded): {e}");
                }
                None
            }
        };
        Streams {
            models: open(Stream::Model, "model"),
            inputs: open(Stream::Inputs, "inputs"),
        }
    }

    /// Records every queued model.
    fn take_models(&mut self, rec: &mut Recorder, report: bool) -> Result<(), LoggerError> {
        let Some(sub) = self.models.as_mut() else {
            return Ok(());
        };
        let mut got = Vec::new();
        let mut bad = 0;
        sub.receive(Recorder::MODELS_KEPT, |data, check, now| {
            if report {
                if let SequenceCheck::Gap { first, last } = check {
                    eprintln!("axode_logger: gap: models {first}..={last} missing");
                }
            }
            match ModelRecord::parse(data) {
                Ok(m) => got.push((m, now)),
                Err(e) => {
                    bad += 1;
                    if report {
                        eprintln!("axode_logger: unreadable model record: {e}");
                    }
                }
            }
        })?;
        for _ in 0..bad {
            sub.count_malformed();
        }
        for (m, now) in got {
            rec.record_model(m, now)?;
        }
        Ok(())
    }

    /// Records up to `max` queued inputs.
    fn take_inputs(
        &mut self,
        rec: &mut Recorder,
        max: usize,
        report: bool,
    ) -> Result<usize, LoggerError> {
        let Some(sub) = self.inputs.as_mut() else {
            return Ok(0);
        };
        let mut err = None;
        let mut bad = 0;
        let n = sub.receive(max, |data, check, now| {
            if err.is_some() {
                return;
            }
            if report {
                if let SequenceCheck::Gap { first, last } = check {
                    eprintln!(
                        "axode_logger: gap: inputs {first}..={last} ({} JointStates) missing",
                        last - first + 1
                    );
                }
            }
            match InputRecord::parse(data) {
                Ok(r) => err = rec.record_input(&r, now).err(),
                Err(_) => bad += 1,
            }
        })?;
        for _ in 0..bad {
            sub.count_malformed();
        }
        match err {
            Some(e) => Err(e),
            None => Ok(n),
        }
    }

    fn note(&self, rec: &mut Recorder) {
        let malformed = self.models.as_ref().map_or(0, |s| s.malformed())
            + self.inputs.as_ref().map_or(0, |s| s.malformed());
        rec.note_streams(
            self.inputs.as_ref().map(|s| s.tracker()),
            self.models.as_ref().map(|s| s.tracker()),
            malformed,
        );
    }
}

/// Subscribes and records until `stop` is set, a signal arrives (with
/// `handle_signals`) or `max_frames` frames were written; then finishes every file.
/// `on_ready` is called once the subscribers are connected (before the first frame).
///
/// Each poll takes the models first, then the inputs, then the frames; a frame of a
/// model not received yet makes it look at the model stream again first (the node sends
/// a model before its frames), so the frame's CSV columns are named.
pub fn run(
    config: &Config,
    opts: &RunOptions,
    stop: &AtomicBool,
    on_ready: impl FnOnce(&Recorder),
) -> Result<(LoggerSummary, StopReason), LoggerError> {
    let mut sub = FrameSubscriber::new(&config.ipc, &opts.node_name, opts.handle_signals)?;
    let mut streams = Streams::open(&config.ipc, &sub, opts.report_gaps);
    let mut rec = Recorder::create(&config.logger)?;
    rec.summary.cleaned_dead_nodes = sub.cleaned_dead_nodes();
    on_ready(&rec);
    let per_poll = config.logger.max_frames_per_poll.max(1);
    let report = opts.report_gaps;
    let mut err: Option<LoggerError> = None;
    let mut asked: Option<u64> = None;
    let reason = loop {
        if stop.load(Ordering::Relaxed) {
            break StopReason::Requested;
        }
        let side = streams
            .take_models(&mut rec, report)
            .and_then(|()| streams.take_inputs(&mut rec, per_poll, report));
        let side_got = match side {
            Ok(n) => n,
            Err(e) => {
                streams.note(&mut rec);
                let _ = rec.finish(Some(sub.tracker()));
                return Err(e);
            }
        };
        let limit = opts
            .max_frames
            .map(|m| m.saturating_sub(rec.summary.frames) as usize)
            .unwrap_or(per_poll)
            .min(per_poll);
        let got = sub.receive(limit, |frame, check| {
            if err.is_some() {
                return;
            }
            if report {
                match check {
                    SequenceCheck::Gap { first, last } => eprintln!(
                        "axode_logger: gap: frames {first}..={last} ({} frames) missing",
                        last - first + 1
                    ),
                    SequenceCheck::Restart { expected, got } => eprintln!(
                        "axode_logger: publisher restarted (expected sequence {expected}, got {got})"
                    ),
                    SequenceCheck::First { sequence } if sequence > 0 => eprintln!(
                        "axode_logger: joined at sequence {sequence}"
                    ),
                    _ => {}
                }
            }
            // Once per unknown model (a node without the model stream sends none).
            if asked != Some(frame.mechanism_hash) && rec.model(frame.mechanism_hash).is_none() {
                asked = Some(frame.mechanism_hash);
                if let Err(e) = streams.take_models(&mut rec, report) {
                    err = Some(e);
                    return;
                }
            }
            if let Err(e) = rec.record(frame, crate::ipc::now_ns()) {
                err = Some(e);
            }
        })?;
        if let Some(e) = err.take() {
            // Keep what was written readable before reporting.
            streams.note(&mut rec);
            let _ = rec.finish(Some(sub.tracker()));
            return Err(e);
        }
        rec.tick()?;
        if opts.max_frames.is_some_and(|m| rec.summary.frames >= m) {
            break StopReason::FrameLimit;
        }
        let go_on = if got == 0 && side_got == 0 {
            sub.wait()
        } else {
            !sub.termination_requested()
        };
        if !go_on {
            break StopReason::Signal;
        }
    };
    // Drain what is already queued (a stop is not a reason to lose frames); the inputs
    // of the frames recorded were sent before them, so they are queued too.
    let deadline = Instant::now() + Duration::from_millis(500);
    while Instant::now() < deadline {
        streams.take_models(&mut rec, report)?;
        let inputs = streams.take_inputs(&mut rec, per_poll, report)?;
        let mut failed = None;
        let got = if reason == StopReason::FrameLimit {
            0
        } else {
            sub.receive(per_poll, |frame, _| {
                if failed.is_none() {
                    failed = rec.record(frame, crate::ipc::now_ns()).err();
                }
            })?
        };
        if let Some(e) = failed {
            return Err(e);
        }
        if got == 0 && inputs == 0 {
            break;
        }
    }
    streams.note(&mut rec);
    let summary = rec.finish(Some(sub.tracker()))?;
    Ok((summary, reason))
}

/// The node's built-in logger: [`run`] on its own thread with its own iceoryx2 node
/// (in-process fan-out through the same shared memory), signal handling off.
pub struct LoggerThread {
    stop: Arc<AtomicBool>,
    handle: Option<std::thread::JoinHandle<Result<(LoggerSummary, StopReason), LoggerError>>>,
    bag_dir: PathBuf,
    session: String,
}

impl LoggerThread {
    /// Starts the thread and waits (at most 10 s) until it is subscribed, so that no
    /// frame published after this returns is missed.
    pub fn spawn(config: Config, node_name: &str) -> Result<LoggerThread, LoggerError> {
        let stop = Arc::new(AtomicBool::new(false));
        let (tx, rx) = std::sync::mpsc::channel();
        let s2 = stop.clone();
        let opts = RunOptions {
            node_name: node_name.to_string(),
            handle_signals: false,
            max_frames: None,
            report_gaps: true,
        };
        let handle = std::thread::Builder::new()
            .name("axode-logger".into())
            .spawn(move || {
                let tx2 = tx.clone();
                let r = run(&config, &opts, &s2, move |rec| {
                    let _ = tx2.send(Ok((rec.bag_dir(), rec.session().to_string())));
                });
                if let Err(e) = &r {
                    let _ = tx.send(Err(e.to_string()));
                }
                r
            })
            .map_err(|e| LoggerError::Config {
                path: "<thread>".into(),
                detail: e.to_string(),
            })?;
        match rx.recv_timeout(Duration::from_secs(10)) {
            Ok(Ok((bag_dir, session))) => Ok(LoggerThread {
                stop,
                handle: Some(handle),
                bag_dir,
                session,
            }),
            Ok(Err(_)) | Err(_) => {
                stop.store(true, Ordering::Relaxed);
                match handle.join() {
                    Ok(Err(e)) => Err(e),
                    _ => Err(LoggerError::Config {
                        path: "<thread>".into(),
                        detail: "the logger thread did not start within 10 s".into(),
                    }),
                }
            }
        }
    }

    /// The rosbag2 directory of the session.
    pub fn bag_dir(&self) -> &Path {
        &self.bag_dir
    }

    /// The session name.
    pub fn session(&self) -> &str {
        &self.session
    }

    /// True when the thread has ended by itself (an error or a panic): [`LoggerThread::stop`]
    /// then returns why without waiting.
    pub fn is_finished(&self) -> bool {
        self.handle.as_ref().map_or(true, |h| h.is_finished())
    }

    /// Stops, drains what is queued, finishes the files and returns the summary.
    pub fn stop(mut self) -> Result<LoggerSummary, LoggerError> {
        self.stop.store(true, Ordering::Relaxed);
        let h = self.handle.take().expect("joined once");
        match h.join() {
            Ok(r) => r.map(|(s, _)| s),
            Err(_) => Err(LoggerError::Config {
                path: "<thread>".into(),
                detail: "the logger thread panicked".into(),
            }),
        }
    }
}

impl Drop for LoggerThread {
    fn drop(&mut self) {
        if let Some(h) = self.handle.take() {
            self.stop.store(true, Ordering::Relaxed);
            let _ = h.join();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ipc::records::InputRecord;
    use axode_msg::frame::FrameStamp;
    use axode_msg::std::{Header, Time};

    fn tmp_dir(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("axode_rec_{}_{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn source() -> source::FixtureSource {
        let path = concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../../fixtures/planar_sixbar.json"
        );
        source::FixtureSource::load(Path::new(path), "world").unwrap()
    }

    /// (topic, channel metadata, payloads) of every channel, by mcap's indexed reader.
    /// A channel's metadata and payloads.
    type Channel = (BTreeMap<String, String>, Vec<Vec<u8>>);

    fn channels(path: &Path) -> BTreeMap<String, Channel> {
        let data = std::fs::read(path).unwrap();
        let mut out: BTreeMap<String, Channel> = BTreeMap::new();
        for m in mcap::MessageStream::new(&data).unwrap() {
            let m = m.unwrap();
            out.entry(m.channel.topic.clone())
                .or_insert_with(|| (m.channel.metadata.clone(), Vec::new()))
                .1
                .push(m.data.into_owned());
        }
        out
    }

    use std::collections::BTreeMap;

    #[test]
    fn inputs_and_the_model_are_recorded_with_their_qos_and_csv_columns() {
        let dir = tmp_dir("inputs");
        let cfg = LoggerConfig {
            output_dir: dir.clone(),
            formats: vec![Format::Rosbag2, Format::Csv],
            ..LoggerConfig::default()
        };
        let mut rec = Recorder::create(&cfg).unwrap();
        let mut src = source();
        let mut frame = src.frame();
        src.fill(0, FrameStamp { sec: 3, nanosec: 4 }, &mut frame)
            .unwrap();
        let f = frame.shape().freedoms;
        let names: Vec<String> = (0..f).map(|i| format!("j{i}")).collect();
        let model = ModelRecord {
            sequence: 0,
            mechanism_hash: frame.mechanism_hash,
            input_topic: "/robot1/joint_states".into(),
            description_topic: "/robot1/robot_description".into(),
            description: "<robot name=\"sixbar\"/>".into(),
            freedoms: names.clone(),
        };
        rec.record_model(model.clone(), 10).unwrap();
        // The same model again (a re-selection, the history of a restarted subscription):
        // no second description.
        rec.record_model(
            ModelRecord {
                sequence: 1,
                ..model.clone()
            },
            11,
        )
        .unwrap();
        let js = JointState {
            header: Header {
                stamp: Time { sec: 3, nanosec: 4 },
                frame_id: String::new(),
            },
            name: vec!["j0".into()],
            position: vec![0.25],
            velocity: vec![-1.5],
            effort: vec![],
        };
        let cdr = axode_msg::to_cdr(&js).unwrap();
        let mut bytes = vec![0; InputRecord::len_for(cdr.len())];
        assert!(InputRecord::write_into(
            &mut bytes,
            7,
            0,
            frame.mechanism_hash,
            3,
            4,
            99,
            &cdr[4..]
        ));
        rec.record_input(&InputRecord::parse(&bytes).unwrap(), 12)
            .unwrap();
        rec.record(&frame, 13).unwrap();
        let bag = rec.bag_dir();
        let s = rec.finish(None).unwrap();
        assert_eq!((s.inputs, s.descriptions, s.frames), (1, 1, 1));
        let mcap_file = s
            .files
            .iter()
            .find(|p| p.extension().unwrap() == "mcap")
            .unwrap();
        let ch = channels(mcap_file);
        let (meta, data) = &ch["/robot1/joint_states"];
        assert_eq!(data, &vec![cdr.clone()]);
        assert_eq!(axode_msg::from_cdr::<JointState>(&data[0]).unwrap(), js);
        let qos_of = |meta: &BTreeMap<String, String>| -> serde_yaml::Value {
            serde_yaml::from_str(&meta["offered_qos_profiles"]).unwrap()
        };
        assert_eq!(qos_of(meta)[0]["durability"], 2, "volatile");
        let (meta, data) = &ch["/robot1/robot_description"];
        assert_eq!(data.len(), 1);
        let text: RosString = axode_msg::from_cdr(&data[0]).unwrap();
        assert_eq!(text.data, model.description);
        let q = qos_of(meta);
        assert_eq!(
            (&q[0]["durability"], &q[0]["reliability"]),
            (&1.into(), &1.into())
        );
        assert_eq!(qos_of(&ch["/axode/axes"].0)[0]["reliability"], 1);
        // metadata.yaml: the same profiles, per topic.
        let written = std::fs::read_to_string(bag.join("metadata.yaml")).unwrap();
        let y: serde_yaml::Value = serde_yaml::from_str(&written).unwrap();
        let topics = y["rosbag2_bagfile_information"]["topics_with_message_count"]
            .as_sequence()
            .unwrap();
        let desc = topics
            .iter()
            .find(|t| t["topic_metadata"]["name"] == "/robot1/robot_description")
            .unwrap();
        assert_eq!(desc["topic_metadata"]["type"], "std_msgs/msg/String");
        let q: serde_yaml::Value = serde_yaml::from_str(
            desc["topic_metadata"]["offered_qos_profiles"]
                .as_str()
                .unwrap(),
        )
        .unwrap();
        assert_eq!(q[0]["durability"], 1);
        // A recovery rebuilds the same metadata.yaml from the channels.
        std::fs::remove_file(bag.join("metadata.yaml")).unwrap();
        recover::recover_bag_dir(&bag).unwrap();
        assert_eq!(
            std::fs::read_to_string(bag.join("metadata.yaml")).unwrap(),
            written
        );
        // CSV: the joint columns, named after the freedoms, with the frame's values.
        let csv_file = s
            .files
            .iter()
            .find(|p| p.extension().unwrap() == "csv")
            .unwrap();
        let text = std::fs::read_to_string(csv_file).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), 15 + 2 * f);
        assert_eq!(header[15], "j0.position");
        assert_eq!(header[15 + f], "j0.rate");
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        assert_eq!(rows.len(), frame.pairs().len());
        for r in &rows {
            for i in 0..f {
                assert_eq!(r[15 + i].parse::<f64>().unwrap(), frame.positions()[i]);
                assert_eq!(r[15 + f + i].parse::<f64>().unwrap(), frame.rates()[i]);
            }
        }
        let _ = std::fs::remove_dir_all(&dir);
    }

    #[test]
    fn a_frame_of_an_unknown_model_gets_generic_columns_and_a_new_model_a_new_file() {
        let dir = tmp_dir("csvcols");
        let cfg = LoggerConfig {
            output_dir: dir.clone(),
            formats: vec![Format::Csv],
            ..LoggerConfig::default()
        };
        let mut rec = Recorder::create(&cfg).unwrap();
        let mut src = source();
        let mut frame = src.frame();
        src.fill(0, FrameStamp::default(), &mut frame).unwrap();
        rec.record(&frame, 1).unwrap();
        let f = frame.shape().freedoms;
        rec.record_model(
            ModelRecord {
                mechanism_hash: frame.mechanism_hash,
                freedoms: (0..f).map(|i| format!("a,{i}")).collect(),
                ..ModelRecord::default()
            },
            2,
        )
        .unwrap();
        rec.record(&frame, 3).unwrap();
        let s = rec.finish(None).unwrap();
        assert_eq!(s.files.len(), 2);
        let first = std::fs::read_to_string(&s.files[0]).unwrap();
        assert!(first
            .lines()
            .next()
            .unwrap()
            .contains(",freedom0.position,"));
        let second = std::fs::read_to_string(&s.files[1]).unwrap();
        // A name with a comma is one quoted field.
        assert!(second
            .lines()
            .next()
            .unwrap()
            .contains(",\"a,0.position\","));
        assert_eq!(second.lines().count(), 1 + frame.pairs().len());
        let _ = std::fs::remove_dir_all(&dir);
    }
}
