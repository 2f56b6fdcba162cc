//! `axode analyse BAG`: every JointState of a recorded bag (a rosbag2 directory, an MCAP
//! or a sqlite3 file, recorded by `axode_logger` or by `ros2 bag record` on any robot)
//! analysed again with the node's pipeline, written as CSV, JSON lines or an MCAP with
//! the axis array.
//!
//! Contracts:
//! - The model of each instant is the last `/robot_description` (std_msgs/String)
//!   logged at or before it (a bag may change models; one logged at the same time as a
//!   JointState applies to it), or `--urdf` for all of them. Each model is built as the
//!   node builds it (`Analyzer::new` with `--base-frame` and `--pairs`, the node's
//!   parameters, then the tolerances); a description equal to the current one is not
//!   reloaded (the solver keeps its warm start); one that does not load is reported and
//!   the previous model kept, as the node does.
//! - Every JointState is one instant: `ingest` then `compute`, as the node does for
//!   each update. An instant that cannot be analysed (undecodable message, no model yet,
//!   rejected input, no joint of the model, unreachable pose, non-finite result) is
//!   counted; the first few are named on stderr with their stamp and error, and a
//!   summary ends the run. None analysed is an error ([`CliError::NoSample`]).
//! - Output rows: per instant, its stamp and log time, then per selected pair its ISA
//!   (motion, direction, point, pitch, twist) from the same report as `axode sweep`
//!   (CSV: one row per instant and pair; JSON lines: one object per instant, failed
//!   ones with their error); MCAP: `/axode/axes` (`axode_msgs/msg/ScrewAxisArray`, ROS 2
//!   profile, the schema the logger writes) stamped with the JointState's stamp and
//!   logged at its log time, so it opens in Foxglove beside the input bag.
//! - Streaming: the bag is read message by message (see [`crate::bag`]); memory does not
//!   grow with the bag's length.

use super::bag::{self, Bag, BagError, BagMessage, TopicSpec};
use super::instant::{self, parse_set};
use super::sweep::{pair_csv, Progress};
use super::CliError;
use axode_core::analyzer::{Analyzer, PairSelection};
use axode_core::report::{axes_report_from_snapshot, PairReport};
use axode_msg::axode::ScrewAxisArray;
use axode_msg::cdr::{CdrEncode, CdrWriter};
use axode_msg::std::{Header, Time};
use axode_msg::RosMessage;
use serde::Serialize;
use std::io::Write;
use std::path::{Path, PathBuf};

/// Failed instants named one by one on stderr (the rest are counted).
pub const SHOWN_FAILURES: usize = 10;

/// Output formats of `axode analyse`.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum AnalyseFormat {
    /// One row per instant and pair.
    Csv,
    /// One JSON object per line and instant.
    Jsonl,
    /// An MCAP file (ROS 2 profile) with `/axode/axes`; needs `-o`.
    Mcap,
}

/// Arguments of `axode analyse`.
#[derive(clap::Args, Debug)]
pub struct AnalyseArgs {
    /// The bag: a rosbag2 directory (metadata.yaml, storage mcap or sqlite3), a .mcap
    /// file or a .db3 file.
    pub bag: PathBuf,
    /// The JointState topic.
    #[arg(long, default_value = "/joint_states")]
    pub topic: String,
    /// The robot description topic (std_msgs/String; not read with `--urdf`).
    #[arg(long, default_value = "/robot_description")]
    pub description_topic: String,
    /// The model for every instant (a URDF, MJCF or YAML closure sidecar) instead of the
    /// bag's robot descriptions.
    #[arg(long, value_name = "FILE")]
    pub urdf: Option<PathBuf>,
    /// The pairs analysed, as the node's parameter `pairs`: `all`, `ground`, or a
    /// comma-separated list of `link_a/link_b` (the motion of b relative to a).
    #[arg(long, default_value = "all")]
    pub pairs: String,
    /// The frame every axis is expressed in (a link; default the URDF root), as the
    /// node's parameter `base_frame`.
    #[arg(long, default_value = "")]
    pub base_frame: String,
    /// A tolerance, `NAME=VALUE`, repeatable (as `axode axes --tolerance`): closure,
    /// rank, consistent, warn, refuse.
    #[arg(long = "tolerance", value_name = "NAME=VALUE", value_parser = parse_set)]
    pub tolerance: Vec<(String, f64)>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = AnalyseFormat::Csv)]
    pub format: AnalyseFormat,
    /// Output file (default standard output; required for mcap).
    #[arg(short = 'o', long = "output", value_name = "OUT")]
    pub output: Option<PathBuf>,
}

/// The node's `pairs` syntax: `all`, `ground`, or `a/b,c/d`.
pub fn parse_pairs(s: &str) -> Result<PairSelection, CliError> {
    match s.trim() {
        "all" => return Ok(PairSelection::All),
        "ground" => return Ok(PairSelection::Ground),
        _ => {}
    }
    let mut pairs = Vec::new();
    for item in s.split(',').filter(|x| !x.trim().is_empty()) {
        let (a, b) = item
            .trim()
            .split_once('/')
            .map(|(a, b)| (a.trim(), b.trim()))
            .filter(|(a, b)| !a.is_empty() && !b.is_empty() && !b.contains('/') && a != b)
            .ok_or_else(|| CliError::BadArgument {
                message: format!(
                    "--pairs: `{item}` is not link_a/link_b of two links (or use all, ground)"
                ),
            })?;
        pairs.push((a.to_string(), b.to_string()));
    }
    if pairs.is_empty() {
        return Err(CliError::BadArgument {
            message: "--pairs: no pair given (all, ground, or link_a/link_b,...)".into(),
        });
    }
    Ok(PairSelection::Explicit(pairs))
}

/// How every model of the run is set up (the node's parameters).
struct Setup {
    base_frame: String,
    pairs: PairSelection,
    tolerances: axode_core::analyzer::Tolerances,
}

impl Setup {
    fn analyzer(
        &self,
        model: axode_core::kinematics::KinematicModel,
        origin: &str,
    ) -> Result<Analyzer, CliError> {
        let mut a = Analyzer::new(model, &self.base_frame, &self.pairs).map_err(|e| {
            CliError::BadArgument {
                message: format!("{origin}: {e}"),
            }
        })?;
        a.set_tolerances(self.tolerances);
        Ok(a)
    }
}

/// One row of the JSON lines output.
#[derive(Serialize)]
struct Line<'a> {
    stamp: StampOut,
    log_time_ns: u64,
    residual: Option<f64>,
    mobility: Option<usize>,
    error: Option<&'a str>,
    pairs: &'a [PairReport],
}

#[derive(Serialize, Clone, Copy)]
struct StampOut {
    sec: i32,
    nanosec: u32,
}

/// Where the rows go.
enum Out {
    Text(Box<dyn Write>, AnalyseFormat),
    Mcap(Box<McapOut>),
}

struct McapOut {
    writer: mcap::Writer<std::io::BufWriter<std::fs::File>>,
    channel: u16,
    msg: ScrewAxisArray,
    buf: Vec<u8>,
    sequence: u32,
    path: String,
}

impl McapOut {
    fn create(path: &Path) -> Result<McapOut, CliError> {
        let shown = path.display().to_string();
        let merr = |e: mcap::McapError| CliError::Write {
            file: shown.clone(),
            source: std::io::Error::other(e.to_string()),
        };
        let f = std::fs::File::create(path).map_err(|source| CliError::Write {
            file: shown.clone(),
            source,
        })?;
        let opts = mcap::WriteOptions::new()
            .profile("ros2")
            .library("axode analyse")
            .compression(None);
        let mut writer =
            mcap::Writer::with_options(std::io::BufWriter::new(f), opts).map_err(merr)?;
        let schema = writer
            .add_schema(
                ScrewAxisArray::TYPE_NAME,
                "ros2msg",
                ScrewAxisArray::SCHEMA.as_bytes(),
            )
            .map_err(merr)?;
        let mut meta = std::collections::BTreeMap::new();
        meta.insert("offered_qos_profiles".to_string(), String::new());
        let channel = writer
            .add_channel(schema, "/axode/axes", "cdr", &meta)
            .map_err(merr)?;
        Ok(McapOut {
            writer,
            channel,
            msg: ScrewAxisArray::default(),
            buf: Vec::new(),
            sequence: 0,
            path: shown,
        })
    }

    fn err(&self, e: mcap::McapError) -> CliError {
        CliError::Write {
            file: self.path.clone(),
            source: std::io::Error::other(e.to_string()),
        }
    }

    fn write(
        &mut self,
        header: &Header,
        snap: &axode_core::analyzer::Snapshot,
        log_time: u64,
    ) -> Result<(), CliError> {
        self.msg.set_snapshot(header, snap);
        self.buf.clear();
        self.buf.extend_from_slice(&[0, 1, 0, 0]);
        self.msg.encode(&mut CdrWriter::new(&mut self.buf));
        let stamp_ns =
            i64::from(header.stamp.sec) * 1_000_000_000 + i64::from(header.stamp.nanosec);
        self.sequence = self.sequence.wrapping_add(1);
        let r = self.writer.write_to_known_channel(
            &mcap::records::MessageHeader {
                channel_id: self.channel,
                sequence: self.sequence,
                log_time,
                publish_time: u64::try_from(stamp_ns).unwrap_or(log_time),
            },
            &self.buf,
        );
        r.map_err(|e| self.err(e))
    }
}

/// What the run counted.
#[derive(Debug, Default)]
struct Tally {
    joint_states: usize,
    analysed: usize,
    failed: usize,
    descriptions: usize,
    warnings: usize,
    read: usize,
}

impl Tally {
    fn fail(&mut self, stamp: StampOut, log_time: u64, why: &str) {
        self.failed += 1;
        if self.failed <= SHOWN_FAILURES {
            eprintln!(
                "axode: warning: instant {} (stamp {}.{:09}, log time {log_time} ns): {why}",
                self.joint_states, stamp.sec, stamp.nanosec
            );
        }
    }

    fn warn(&mut self, text: String) {
        self.warnings += 1;
        if self.warnings <= SHOWN_FAILURES {
            eprintln!("axode: warning: {text}");
        }
    }
}

/// The state of a run over the bag.
struct Run {
    setup: Setup,
    fixed_model: bool,
    analyzer: Option<Analyzer>,
    description: Option<String>,
    description_topic: String,
    out: Out,
    tally: Tally,
    progress: Progress,
    /// Messages of the selected topics, as the bag's metadata or index counts them.
    total: usize,
    /// A JointState held back until the next message is later (a description logged at
    /// the same time applies to it): one message at most.
    pending: Option<(u64, Vec<u8>)>,
}

impl Run {
    fn message(&mut self, m: BagMessage<'_>) -> Result<(), CliError> {
        self.tally.read += 1;
        if let Some((t, _)) = &self.pending {
            let same_time_description = m.topic == 1 && m.log_time == *t;
            if !same_time_description {
                self.flush_pending()?;
            }
        }
        if m.topic == 0 {
            self.pending = Some((m.log_time, m.data.to_vec()));
        } else {
            self.description(m);
        }
        // The metadata's count may be short (a bag still being written): never past 100%.
        self.progress.tick(self.tally.read.min(self.total));
        Ok(())
    }

    fn flush_pending(&mut self) -> Result<(), CliError> {
        if let Some((t, data)) = self.pending.take() {
            self.instant(t, &data)?;
        }
        Ok(())
    }

    fn description(&mut self, m: BagMessage<'_>) {
        self.tally.descriptions += 1;
        if self.fixed_model {
            return;
        }
        let text = match bag::decode_string(m.data) {
            Ok(t) => t,
            Err(e) => {
                self.tally.warn(format!(
                    "ignoring the robot description logged at {} ns: {e}",
                    m.log_time
                ));
                return;
            }
        };
        if self.description.as_deref() == Some(text.as_str()) {
            return;
        }
        let loaded = axode_core::urdf::load_str(&text, &self.description_topic, None)
            .map_err(CliError::from)
            .and_then(|model| self.setup.analyzer(model, &self.description_topic));
        match loaded {
            Ok(a) => {
                eprintln!(
                    "axode: loaded `{}` from {} (logged at {} ns): {} pairs, base frame `{}`",
                    a.model().name(),
                    self.description_topic,
                    m.log_time,
                    a.pairs().len(),
                    a.base_frame()
                );
                self.analyzer = Some(a);
                self.description = Some(text);
            }
            Err(e) => self.tally.warn(format!(
                "ignoring the robot description logged at {} ns: {e}",
                m.log_time
            )),
        }
    }

    fn instant(&mut self, log_time: u64, data: &[u8]) -> Result<(), CliError> {
        self.tally.joint_states += 1;
        let js = match bag::decode_joint_state(data) {
            Ok(js) => js,
            Err(e) => {
                let stamp = StampOut { sec: 0, nanosec: 0 };
                self.tally.fail(stamp, log_time, &e.to_string());
                return self.write_failure(stamp, log_time, &e.to_string());
            }
        };
        let stamp = StampOut {
            sec: js.sec,
            nanosec: js.nanosec,
        };
        let result = match self.analyzer.as_mut() {
            None => Err(
                "no robot description yet (give --urdf, or record /robot_description)".to_string(),
            ),
            Some(a) => match a.ingest(&js.name, &js.position, &js.velocity) {
                Err(e) => Err(format!("rejected: {e}")),
                Ok(ing) if ing.used == 0 => Err(format!(
                    "names no one-coordinate joint of the model ({})",
                    ing.unknown.join(", ")
                )),
                Ok(_) => a.compute().map(|_| ()).map_err(|e| e.to_string()),
            },
        };
        if let Some(w) = self.analyzer.as_mut().and_then(|a| a.take_warning()) {
            self.tally.warn(format!(
                "instant {} (stamp {}.{:09}): {w}",
                self.tally.joint_states, stamp.sec, stamp.nanosec
            ));
        }
        if let Err(e) = result {
            self.tally.fail(stamp, log_time, &e);
            return self.write_failure(stamp, log_time, &e);
        }
        let a = self.analyzer.as_ref().expect("computed above");
        let snap = a.snapshot().expect("computed above");
        let report = axes_report_from_snapshot(snap, a.workspace().analysis());
        if let Err(e) = report.check_finite() {
            let e = e.to_string();
            self.tally.fail(stamp, log_time, &e);
            return self.write_failure(stamp, log_time, &e);
        }
        self.tally.analysed += 1;
        match &mut self.out {
            Out::Mcap(m) => {
                let header = Header {
                    stamp: Time {
                        sec: js.sec,
                        nanosec: js.nanosec,
                    },
                    frame_id: a.base_frame().to_string(),
                };
                m.write(&header, snap, log_time)?;
            }
            Out::Text(w, AnalyseFormat::Csv) => {
                for p in &report.pairs {
                    writeln!(
                        w,
                        "{}.{:09},{log_time},{:e},{}",
                        stamp.sec,
                        stamp.nanosec,
                        snap.residual,
                        pair_csv(p)
                    )
                    .map_err(stdout_err)?;
                }
            }
            Out::Text(w, _) => {
                let line = Line {
                    stamp,
                    log_time_ns: log_time,
                    residual: Some(snap.residual),
                    mobility: Some(report.mobility),
                    error: None,
                    pairs: &report.pairs,
                };
                let text = serde_json::to_string(&line).expect("a line always serialises");
                writeln!(w, "{text}").map_err(stdout_err)?;
            }
        }
        Ok(())
    }

    /// A failed instant in the JSON lines output (CSV and MCAP hold analysed ones only).
    fn write_failure(&mut self, stamp: StampOut, log_time: u64, e: &str) -> Result<(), CliError> {
        if let Out::Text(w, AnalyseFormat::Jsonl) = &mut self.out {
            let line = Line {
                stamp,
                log_time_ns: log_time,
                residual: None,
                mobility: None,
                error: Some(e),
                pairs: &[],
            };
            let text = serde_json::to_string(&line).expect("a line always serialises");
            writeln!(w, "{text}").map_err(stdout_err)?;
        }
        Ok(())
    }

    fn finish(self) -> Result<Tally, CliError> {
        match self.out {
            Out::Text(mut w, _) => w.flush().map_err(stdout_err)?,
            Out::Mcap(mut m) => {
                let r = m.writer.finish();
                r.map_err(|e| m.err(e))?;
            }
        }
        Ok(self.tally)
    }
}

fn stdout_err(source: std::io::Error) -> CliError {
    CliError::Write {
        file: "output".into(),
        source,
    }
}

impl From<BagError> for CliError {
    fn from(e: BagError) -> Self {
        CliError::Bag {
            source: Box::new(e),
        }
    }
}

/// Runs `axode analyse`.
pub fn run(args: AnalyseArgs) -> Result<(), CliError> {
    let file = args.bag.display().to_string();
    let setup = Setup {
        base_frame: args.base_frame.clone(),
        pairs: parse_pairs(&args.pairs)?,
        tolerances: instant::tolerances(&args.tolerance)?,
    };
    if args.format == AnalyseFormat::Mcap && args.output.is_none() {
        return Err(CliError::BadArgument {
            message: "--format mcap needs -o OUT.mcap".into(),
        });
    }
    // The model first: a bad --urdf or --pairs is said before the bag is read.
    let analyzer = match &args.urdf {
        Some(path) => {
            let model = axode_core::urdf::load_file(path)?;
            Some(setup.analyzer(model, &path.display().to_string())?)
        }
        None => None,
    };
    // Topic 0: the joint states; topic 1: the descriptions (not read with --urdf).
    let mut specs = vec![TopicSpec {
        name: args.topic.clone(),
        type_name: bag::JOINT_STATE_TYPE,
        required: true,
    }];
    if args.urdf.is_none() {
        specs.push(TopicSpec {
            name: args.description_topic.clone(),
            type_name: bag::STRING_TYPE,
            required: true,
        });
    }
    let mut bag = Bag::open(&args.bag, specs)?;
    let out = match (&args.output, args.format) {
        (Some(p), AnalyseFormat::Mcap) => Out::Mcap(Box::new(McapOut::create(p)?)),
        (Some(p), f) => {
            let file = std::fs::File::create(p).map_err(|source| CliError::Write {
                file: p.display().to_string(),
                source,
            })?;
            Out::Text(Box::new(std::io::BufWriter::new(file)), f)
        }
        (None, f) => Out::Text(Box::new(std::io::BufWriter::new(std::io::stdout())), f),
    };
    let total = bag
        .total()
        .map_or(0, |t| usize::try_from(t).unwrap_or(usize::MAX));
    let mut run = Run {
        setup,
        fixed_model: analyzer.is_some(),
        analyzer,
        description: None,
        description_topic: args.description_topic.clone(),
        out,
        tally: Tally::default(),
        progress: Progress::new(total),
        total,
        pending: None,
    };
    if let Out::Text(w, AnalyseFormat::Csv) = &mut run.out {
        writeln!(
            w,
            "stamp,log_time_ns,residual,a,b,motion,dx,dy,dz,px,py,pz,pitch,wx,wy,wz,vx,vy,vz"
        )
        .map_err(stdout_err)?;
    }
    let read = bag.for_each(|m| run.message(m));
    // What was read is written out even when the bag ends in damage.
    let flushed = run.flush_pending();
    let tally = run.finish()?;
    read?;
    flushed?;
    let states = tally.joint_states;
    if tally.failed > SHOWN_FAILURES {
        eprintln!(
            "axode: warning: ... and {} more instants not analysed",
            tally.failed - SHOWN_FAILURES
        );
    }
    if tally.warnings > SHOWN_FAILURES {
        eprintln!(
            "axode: warning: ... and {} more warnings",
            tally.warnings - SHOWN_FAILURES
        );
    }
    eprintln!(
        "axode: analysed {} of {states} joint states of {file} ({} not analysed, {} robot descriptions)",
        tally.analysed, tally.failed, tally.descriptions
    );
    if tally.analysed == 0 {
        return Err(CliError::NoSample {
            file,
            samples: states,
        });
    }
    Ok(())
}
