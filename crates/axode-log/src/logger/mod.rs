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

pub mod convert;
pub mod recover;
pub mod sink;
pub mod source;

use crate::ipc::{FrameSubscriber, IpcConfig, IpcError, SequenceCheck};
use axode_msg::axode::ScrewAxisArray;
use axode_msg::frame::AxisFrame;
use axode_msg::geometry::TwistStamped;
use axode_msg::markers::MarkerStyle;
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
        let prefix = cfg.topic_prefix.trim_end_matches('/');
        Ok(Recorder {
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
            c.write(frame)?;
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

/// Subscribes and records until `stop` is set, a signal arrives (with
/// `handle_signals`) or `max_frames` frames were written; then finishes every file.
/// `on_ready` is called once the subscriber is connected (before the first frame).
pub fn run(
    config: &Config,
    opts: &RunOptions,
    stop: &AtomicBool,
    on_ready: impl FnOnce(&Recorder),
) -> Result<(LoggerSummary, StopReason), LoggerError> {
    let mut sub = FrameSubscriber::new(&config.ipc, &opts.node_name, opts.handle_signals)?;
    let mut rec = Recorder::create(&config.logger)?;
    rec.summary.cleaned_dead_nodes = sub.cleaned_dead_nodes();
    on_ready(&rec);
    let per_poll = config.logger.max_frames_per_poll.max(1);
    let mut err: Option<LoggerError> = None;
    let reason = loop {
        if stop.load(Ordering::Relaxed) {
            break StopReason::Requested;
        }
        let limit = opts
            .max_frames
            .map(|m| m.saturating_sub(rec.summary.frames) as usize)
            .unwrap_or(per_poll)
            .min(per_poll);
        let report = opts.report_gaps;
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
            if let Err(e) = rec.record(frame, crate::ipc::now_ns()) {
                err = Some(e);
            }
        })?;
        if let Some(e) = err.take() {
            // Keep what was written readable before reporting.
            let _ = rec.finish(Some(sub.tracker()));
            return Err(e);
        }
        rec.tick()?;
        if opts.max_frames.is_some_and(|m| rec.summary.frames >= m) {
            break StopReason::FrameLimit;
        }
        let go_on = if got == 0 {
            sub.wait()
        } else {
            !sub.termination_requested()
        };
        if !go_on {
            break StopReason::Signal;
        }
    };
    // Drain what is already queued (a stop is not a reason to lose frames).
    if reason != StopReason::FrameLimit {
        let deadline = Instant::now() + Duration::from_millis(500);
        while Instant::now() < deadline {
            let mut failed = None;
            let got = sub.receive(per_poll, |frame, _| {
                if failed.is_none() {
                    failed = rec.record(frame, crate::ipc::now_ns()).err();
                }
            })?;
            if let Some(e) = failed {
                return Err(e);
            }
            if got == 0 {
                break;
            }
        }
    }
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
