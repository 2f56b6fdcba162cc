//! The frame logger (issue 6): subscribes to the frame service and records every frame
//! as ROS 2 messages in MCAP (ROS 2 profile), a rosbag2 directory (MCAP +
//! `metadata.yaml`) and/or CSV. The same code runs as the node's built-in logger thread
//! ([`LoggerThread`]) and as the `axode_logger` binary ([`run`]).
//!
//! Nothing is lost silently: every frame's sequence number is checked
//! ([`crate::ipc::GapTracker`]); gaps are printed when seen, written on the events topic
//! (`<prefix>/logger/events`, [`Recorder::record_event`]) and listed in the summary
//! file `<session>_summary.yaml` written at the end. So are the frames published before
//! the session's first one (from sequence 0, or from the [`ResumePoint`] the session
//! before in the same directory saved) and publisher restarts. A write error (a full
//! disk: `disk full (ENOSPC)`) ends the session with [`LoggerError::Stopped`]: the
//! kind, the file, the totals; the refused file gets nothing more, so it stays readable
//! up to its last complete record. A logger killed with -9 leaves its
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
    FrameSubscriber, GapTracker, InputRecord, IpcConfig, IpcError, ModelRecord, PublisherSpan,
    RecordSubscriber, SequenceCheck, Stream,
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
    /// Writing failed and ended the session: the cause names the kind (`disk full
    /// (ENOSPC)`, ...) and the file; the totals are what was recorded before it.
    #[error("{source}; stopped after {frames} frames ({messages} messages) recorded, {missing} frames missing; {summary}")]
    Stopped {
        /// The write error.
        source: SinkError,
        /// Frames recorded before it.
        frames: u64,
        /// Messages recorded before it.
        messages: u64,
        /// Frames missing by sequence number.
        missing: u64,
        /// Where the summary file is, or that it went to stderr.
        summary: String,
    },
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
    /// The runs of sequence numbers received, one per publisher (a new one at every
    /// publisher restart), oldest first.
    pub publishers: Vec<PublisherSpan>,
    /// Where the session before in this output directory stopped (its resume point).
    pub resumed_from: Option<ResumePoint>,
    /// Losses and restarts, in words, as written on the events topic (at most
    /// [`LoggerSummary::EVENTS_KEPT`]).
    pub events: Vec<String>,
    /// The error that ended the session, if one did.
    pub error: Option<String>,
}

/// Where a logger session stopped: the last frame received whose predecessors are all
/// recorded and flushed (saved at every flush as `.axode_logger_resume_<service>.yaml`
/// in the output directory). A later session in the same directory counts the frames
/// of that publisher after it and before its own first one as missing.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct ResumePoint {
    /// The session that saved it.
    pub session: String,
    /// The publisher (iceoryx2 unique port id).
    pub publisher: u128,
    /// Its last sequence number recorded.
    pub last_sequence: u64,
}

impl ResumePoint {
    /// The file of `service`'s resume point in `dir`.
    pub fn path(dir: &Path, service: &str) -> PathBuf {
        let name: String = service
            .chars()
            .map(|c| if c.is_ascii_alphanumeric() { c } else { '_' })
            .collect();
        dir.join(format!(".axode_logger_resume_{name}.yaml"))
    }

    /// The resume point of `service` in `dir`, if one was saved (an unreadable one is
    /// ignored).
    pub fn load(dir: &Path, service: &str) -> Option<ResumePoint> {
        let text = std::fs::read_to_string(Self::path(dir, service)).ok()?;
        let field = |k: &str| {
            text.lines()
                .find_map(|l| l.strip_prefix(k)?.strip_prefix(": "))
                .map(|v| v.trim().trim_matches('"').to_string())
        };
        if field("service")? != service {
            return None;
        }
        Some(ResumePoint {
            session: field("session")?,
            publisher: u128::from_str_radix(field("publisher")?.trim_start_matches("0x"), 16)
                .ok()?,
            last_sequence: field("last_sequence")?.parse().ok()?,
        })
    }

    /// Saves it (a temporary file renamed over the old one).
    pub fn save(&self, dir: &Path, service: &str) -> Result<(), SinkError> {
        let path = Self::path(dir, service);
        let tmp = path.with_extension("yaml.tmp");
        let text = format!(
            "service: {}\nsession: {}\npublisher: \"{:#x}\"\nlast_sequence: {}\n",
            yaml_str(service),
            yaml_str(&self.session),
            self.publisher,
            self.last_sequence
        );
        let io = |p: &Path| {
            let p = p.display().to_string();
            move |source| SinkError::Io { path: p, source }
        };
        std::fs::write(&tmp, text).map_err(io(&tmp))?;
        std::fs::rename(&tmp, &path).map_err(io(&path))
    }
}

/// `s` as a YAML scalar (JSON's double-quoted string, which YAML reads as well).
fn yaml_str(s: &str) -> String {
    serde_json::to_string(s).unwrap_or_else(|_| "\"\"".into())
}

impl LoggerSummary {
    /// Most events kept in the summary (the bag has them all).
    pub const EVENTS_KEPT: usize = 1000;

    /// The summary as YAML (written to `<session>_summary.yaml`).
    pub fn to_yaml(&self) -> String {
        let mut y = format!(
            "frames: {}\nmessages: {}\nmissing: {}\nrestarts: {}\nfirst_sequence: {}\nlast_sequence: {}\ncleaned_dead_nodes: {}\n",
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
        y.push_str("gaps:\n");
        for (a, b) in &self.gaps {
            y.push_str(&format!("  - [{a}, {b}]\n"));
        }
        y.push_str("files:\n");
        for f in &self.files {
            y.push_str(&format!("  - {}\n", f.display()));
        }
        y.push_str("publishers:\n");
        for p in &self.publishers {
            y.push_str(&format!(
                "  - {{publisher: \"{:#x}\", first: {}, last: {}}}\n",
                p.publisher, p.first, p.last
            ));
        }
        match &self.resumed_from {
            Some(r) => y.push_str(&format!(
                "resumed_from: {{session: {}, publisher: \"{:#x}\", last_sequence: {}}}\n",
                yaml_str(&r.session),
                r.publisher,
                r.last_sequence
            )),
            None => y.push_str("resumed_from: null\n"),
        }
        y.push_str("events:\n");
        for e in &self.events {
            y.push_str(&format!("  - {}\n", yaml_str(e)));
        }
        match &self.error {
            Some(e) => y.push_str(&format!("error: {}\n", yaml_str(e))),
            None => y.push_str("error: null\n"),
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
    topic_events: String,
    markers: FrameMarkers,
    last_flush: Instant,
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
            topic_events: format!("{prefix}/logger/events"),
            last_flush: Instant::now(),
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

    /// Flushes every output when the flush interval has passed; true when it did
    /// (everything recorded so far is then in the files).
    pub fn tick(&mut self) -> Result<bool, LoggerError> {
        if self.last_flush.elapsed() < Duration::from_millis(self.cfg.flush_interval_ms) {
            return Ok(false);
        }
        self.flush()?;
        Ok(true)
    }

    /// Flushes every output now (chunks closed and handed to the OS).
    pub fn flush(&mut self) -> Result<(), LoggerError> {
        self.last_flush = Instant::now();
        for s in self.mcap.iter_mut() {
            s.flush()?;
        }
        if let Some(c) = self.csv.as_mut() {
            c.flush()?;
        }
        Ok(())
    }

    /// The topic of the logger's events (`<topic_prefix>/logger/events`,
    /// `std_msgs/msg/String`): every loss and publisher restart, in words.
    pub fn events_topic(&self) -> &str {
        &self.topic_events
    }

    /// Writes `text` on the events topic (MCAP and rosbag2; the summary keeps it too).
    pub fn record_event(&mut self, text: &str, log_ns: u64) -> Result<(), LoggerError> {
        if self.summary.events.len() < LoggerSummary::EVENTS_KEPT {
            self.summary.events.push(text.to_string());
        }
        if self.mcap.is_empty() {
            return Ok(());
        }
        let data = cdr(
            &RosString {
                data: text.to_string(),
            },
            "String",
        )?;
        let seq = self.summary.events.len() as u64 - 1;
        for s in self.mcap.iter_mut() {
            s.write(
                &self.topic_events,
                RosString::TYPE_NAME,
                RosString::SCHEMA,
                seq,
                log_ns,
                log_ns,
                &data,
            )?;
        }
        self.summary.messages += self.mcap.len() as u64;
        Ok(())
    }

    /// Records the event a sequence check reveals ([`Recorder::describe`]), if any, and
    /// prints it on stderr when `report`.
    fn note_check(&mut self, check: SequenceCheck, report: bool) -> Result<(), LoggerError> {
        if let Some(text) = self.describe(check) {
            if report {
                eprintln!("axode_logger: {text}");
            }
            self.record_event(&text, crate::ipc::now_ns())?;
        }
        Ok(())
    }

    /// The event text of a sequence check that reveals a loss or a restart, `None`
    /// for the others. A gap at the first frame received is what was published before
    /// it: while no logger was attached, or after the session before stopped.
    pub fn describe(&self, check: SequenceCheck) -> Option<String> {
        let range = |a: u64, b: u64| format!("frames {a}..={b} ({} frames) missing", b - a + 1);
        match check {
            SequenceCheck::Gap { first, last } if self.summary.frames == 0 => {
                Some(match &self.summary.resumed_from {
                    Some(r) if r.last_sequence + 1 == first => format!(
                        "gap: {}: published after session {} stopped (its last frame recorded: {}) and before this one's first",
                        range(first, last),
                        r.session,
                        r.last_sequence
                    ),
                    _ => format!(
                        "gap: {}: published before this logger attached",
                        range(first, last)
                    ),
                })
            }
            SequenceCheck::Gap { first, last } => Some(format!("gap: {}", range(first, last))),
            SequenceCheck::Restart { expected, got } => Some(format!(
                "publisher restarted: sequence {got} after {} (the same publisher)",
                expected.saturating_sub(1)
            )),
            SequenceCheck::NewPublisher {
                sequence,
                previous_last,
                missed,
            } => {
                let mut t = format!(
                    "publisher restarted: a new publisher starts at sequence {sequence} (the one before: last frame {previous_last})"
                );
                if let Some((a, b)) = missed {
                    t.push_str(&format!("; {} of the new publisher", range(a, b)));
                }
                Some(t)
            }
            _ => None,
        }
    }

    /// Finishes every file and writes `<output_dir>/<session>_summary.yaml`.
    pub fn finish(self, tracker: Option<&GapTracker>) -> Result<LoggerSummary, LoggerError> {
        self.finish_after(tracker, None)
    }

    /// Finishes every file as far as it goes, and writes the summary (to stderr when
    /// its file cannot be written), after `cause` ended the session (then it returns
    /// `cause`, a write error as [`LoggerError::Stopped`] with the totals). A file whose
    /// write failed gets nothing more (it stays cut where it was refused, readable and
    /// recoverable up to its last complete record).
    pub fn finish_after(
        mut self,
        tracker: Option<&GapTracker>,
        cause: Option<LoggerError>,
    ) -> Result<LoggerSummary, LoggerError> {
        let mut error = cause;
        let mut files = Vec::new();
        for s in self.mcap.drain(..) {
            files.extend(s.paths());
            if let Err(e) = s.finish() {
                error.get_or_insert(e.into());
            }
        }
        if let Some(c) = self.csv.take() {
            files.extend(c.files().iter().cloned());
            if let Err(e) = c.finish() {
                error.get_or_insert(e.into());
            }
        }
        self.summary.files = files;
        if let Some(t) = tracker {
            self.summary.missing = t.missing;
            self.summary.restarts = t.restarts;
            self.summary.gaps = t.gaps.iter().map(|g| (g.first, g.last)).collect();
            self.summary.publishers = t.spans.clone();
        }
        self.summary.error = error.as_ref().map(|e| e.to_string());
        let path = self
            .cfg
            .output_dir
            .join(format!("{}_summary.yaml", self.session));
        let yaml = self.summary.to_yaml();
        // Written beside and renamed: a disk that refuses it leaves no cut summary.
        let tmp = path.with_extension("yaml.tmp");
        let written = std::fs::write(&tmp, &yaml).and_then(|()| std::fs::rename(&tmp, &path));
        if written.is_err() {
            let _ = std::fs::remove_file(&tmp);
        }
        let note = match written {
            Ok(()) => format!("summary in {}", path.display()),
            Err(source) => {
                let kind = sink::write_failure(&source);
                eprintln!(
                    "axode_logger: {kind}: the summary `{}` could not be written ({source}); it follows:\n{yaml}",
                    path.display()
                );
                let note = format!("summary not written ({kind}), printed to stderr");
                error.get_or_insert(LoggerError::Sink(SinkError::Io {
                    path: path.display().to_string(),
                    source,
                }));
                note
            }
        };
        match error {
            None => Ok(self.summary),
            Some(LoggerError::Sink(source)) => Err(LoggerError::Stopped {
                source,
                frames: self.summary.frames,
                messages: self.summary.messages,
                missing: self.summary.missing,
                summary: note,
            }),
            Some(e) => Err(e),
        }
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
    let waiting = || {
        eprintln!(
            "axode_logger: waiting for the frame service `{}` (ipc.subscriber_buffer auto: its publisher creates it, sized for its model)",
            config.ipc.service_name
        )
    };
    let Some(mut sub) = FrameSubscriber::new_waiting(
        &config.ipc,
        &opts.node_name,
        opts.handle_signals,
        stop,
        waiting,
    )?
    else {
        // Stopped before any publisher came: an empty session.
        let mut rec = Recorder::create(&config.logger)?;
        on_ready(&rec);
        let reason = match stop.load(std::sync::atomic::Ordering::Relaxed) {
            true => StopReason::Requested,
            false => StopReason::Signal,
        };
        rec.summary.cleaned_dead_nodes = 0;
        return Ok((rec.finish(None)?, reason));
    };
    let mut streams = Streams::open(&config.ipc, &sub, opts.report_gaps);
    let mut rec = Recorder::create(&config.logger)?;
    rec.summary.cleaned_dead_nodes = sub.cleaned_dead_nodes();
    // Where the session before in this output directory stopped: what it left readable.
    let resume = ResumePoint::load(&config.logger.output_dir, &config.ipc.service_name);
    sub.tracker_mut()
        .count_from_start(resume.as_ref().map(|r| (r.publisher, r.last_sequence)));
    rec.summary.resumed_from = resume.clone();
    on_ready(&rec);
    let mut saved = resume.map(|r| (r.publisher, r.last_sequence));
    let r = record_loop(
        config,
        opts,
        stop,
        &mut sub,
        &mut streams,
        &mut rec,
        &mut saved,
    );
    streams.note(&mut rec);
    match r {
        Ok(reason) => {
            let session = rec.session().to_string();
            let summary = rec.finish(Some(sub.tracker()))?;
            save_resume(config, &session, sub.tracker(), &mut saved, true);
            Ok((summary, reason))
        }
        Err(e) => Err(match rec.finish_after(Some(sub.tracker()), Some(e)) {
            Err(e) => e,
            Ok(_) => unreachable!("finish_after with a cause fails"),
        }),
    }
}

/// Saves the resume point (the last frame received, every frame before it recorded and
/// flushed) when it changed; a failure is reported once per session (the files report
/// their own).
fn save_resume(
    config: &Config,
    session: &str,
    tracker: &GapTracker,
    saved: &mut Option<(u128, u64)>,
    report: bool,
) {
    let Some(last) = tracker.last_received() else {
        return;
    };
    if *saved == Some(last) {
        return;
    }
    let point = ResumePoint {
        session: session.to_string(),
        publisher: last.0,
        last_sequence: last.1,
    };
    match point.save(&config.logger.output_dir, &config.ipc.service_name) {
        Ok(()) => *saved = Some(last),
        Err(e) => {
            if report {
                eprintln!("axode_logger: warning: the resume point: {e}");
            }
        }
    }
}

/// The receive loop of [`run`], then the drain of what is queued at the stop.
#[allow(clippy::too_many_arguments)]
fn record_loop(
    config: &Config,
    opts: &RunOptions,
    stop: &AtomicBool,
    sub: &mut FrameSubscriber,
    streams: &mut Streams,
    rec: &mut Recorder,
    saved: &mut Option<(u128, u64)>,
) -> Result<StopReason, LoggerError> {
    let per_poll = config.logger.max_frames_per_poll.max(1);
    let report = opts.report_gaps;
    let mut err: Option<LoggerError> = None;
    let mut asked: Option<u64> = None;
    let mut resume_warned = false;
    let reason = loop {
        if stop.load(Ordering::Relaxed) {
            break StopReason::Requested;
        }
        streams.take_models(rec, report)?;
        let side_got = streams.take_inputs(rec, per_poll, report)?;
        let limit = opts
            .max_frames
            .map(|m| m.saturating_sub(rec.summary.frames) as usize)
            .unwrap_or(per_poll)
            .min(per_poll);
        let got = sub.receive(limit, |frame, check| {
            if err.is_some() {
                return;
            }
            if let Err(e) = rec.note_check(check, report) {
                err = Some(e);
                return;
            }
            // Once per unknown model (a node without the model stream sends none).
            if asked != Some(frame.mechanism_hash) && rec.model(frame.mechanism_hash).is_none() {
                asked = Some(frame.mechanism_hash);
                if let Err(e) = streams.take_models(rec, report) {
                    err = Some(e);
                    return;
                }
            }
            if let Err(e) = rec.record(frame, crate::ipc::now_ns()) {
                err = Some(e);
            }
        })?;
        if let Some(e) = err.take() {
            return Err(e);
        }
        if rec.tick()? {
            let session = rec.session().to_string();
            save_resume(config, &session, sub.tracker(), saved, !resume_warned);
            resume_warned |= *saved != sub.tracker().last_received();
        }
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
        streams.take_models(rec, report)?;
        let inputs = streams.take_inputs(rec, per_poll, report)?;
        let got = if reason == StopReason::FrameLimit {
            0
        } else {
            sub.receive(per_poll, |frame, check| {
                if err.is_some() {
                    return;
                }
                err = rec
                    .note_check(check, report)
                    .and_then(|()| rec.record(frame, crate::ipc::now_ns()))
                    .err();
            })?
        };
        if let Some(e) = err.take() {
            return Err(e);
        }
        if got == 0 && inputs == 0 {
            break;
        }
    }
    Ok(reason)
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
    fn the_summary_is_yaml_with_its_gaps_publishers_events_and_the_resume_point() {
        let rp = ResumePoint {
            session: "axode_1".into(),
            publisher: 0xab,
            last_sequence: 7,
        };
        let s = LoggerSummary {
            missing: 3,
            gaps: vec![(8, 10)],
            publishers: vec![PublisherSpan {
                publisher: 0xab,
                first: 11,
                last: 19,
            }],
            resumed_from: Some(rp.clone()),
            events: vec!["gap: frames 8..=10 \"x\": y".into()],
            error: Some("disk full (ENOSPC): `a`".into()),
            ..LoggerSummary::default()
        };
        let y: serde_yaml::Value = serde_yaml::from_str(&s.to_yaml()).unwrap();
        assert_eq!(y["missing"], 3);
        assert_eq!(y["gaps"][0][1], 10);
        assert_eq!(y["publishers"][0]["last"], 19);
        assert_eq!(y["resumed_from"]["publisher"], "0xab");
        assert_eq!(y["resumed_from"]["last_sequence"], 7);
        assert_eq!(y["events"][0], "gap: frames 8..=10 \"x\": y");
        assert_eq!(y["error"], "disk full (ENOSPC): `a`");
        // The resume point's file, per service.
        let dir = tmp_dir("resume");
        rp.save(&dir, "axode/frames").unwrap();
        assert_eq!(ResumePoint::load(&dir, "axode/frames"), Some(rp));
        assert_eq!(ResumePoint::load(&dir, "axode/other"), None);
        let _ = std::fs::remove_dir_all(&dir);
    }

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
