//! `axode_logger`: records the node's frames (iceoryx2 service) as MCAP / rosbag2 / CSV.
//! The same code as the node's built-in logger thread (`axode::logger::run`).
//!
//! ```text
//! axode_logger [record] [--config config/logger.yaml] [--output-dir DIR] [--format rosbag2|mcap|csv]...
//!              [--service NAME] [--root PATH] [--prefix P] [--max-frames N]
//! axode_logger publish --fixture FILE [--rate HZ] [--count N] [--expect OUT.jsonl]   (test source)
//! axode_logger recover INPUT.mcap [-o OUTPUT.mcap] [--json]   (default OUTPUT: <stem>.recovered.mcap)
//! axode_logger recover BAGDIR [--json]                         (a rosbag2 directory, in place)
//! ```
//! SIGINT/SIGTERM finish the files (summary, footer, metadata.yaml) and exit 0; a write
//! error (`disk full (ENOSPC)`, ...) ends `record` with exit 1 and one line naming it, the
//! file and the totals, the files left readable up to the cut for `recover`.
//! `recover` repairs what a kill -9 leaves (no summary, no footer, a stale
//! metadata.yaml): every record readable up to the cut is rewritten into a complete
//! MCAP (`axode::logger::recover`); it exits 0, or 1 with a one-line error.

use axode::frame::FrameStamp;
use axode::ipc::FramePublisher;
use axode::logger::recover::{self, BagFileAction, RecoverOptions};
use axode::logger::source::FixtureSource;
use axode::logger::{self, Config, Format, RunOptions};
use clap::{Args, Parser, Subcommand};
use std::io::Write;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::time::{Duration, Instant};

#[derive(Parser)]
#[command(
    name = "axode_logger",
    about = "Records axode frames from iceoryx2 as ROS 2 bags"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Option<Cmd>,
    #[command(flatten)]
    common: Common,
}

#[derive(Args, Clone, Default)]
struct Common {
    /// Configuration file (the `ipc:` and `logger:` sections).
    #[arg(long, global = true)]
    config: Option<PathBuf>,
    #[command(flatten)]
    ipc: IpcArgs,
}

/// The iceoryx2 options of `record` and `publish` (also accepted before the subcommand);
/// `recover` reads files only and has none.
#[derive(Args, Clone, Default)]
struct IpcArgs {
    /// iceoryx2 service name (overrides ipc.service_name).
    #[arg(long)]
    service: Option<String>,
    /// iceoryx2 root path (overrides ipc.root_path).
    #[arg(long)]
    root: Option<String>,
    /// iceoryx2 prefix (overrides ipc.prefix).
    #[arg(long)]
    prefix: Option<String>,
    /// iceoryx2 history (overrides ipc.history).
    #[arg(long)]
    history: Option<usize>,
    /// Subscriber queue (overrides ipc.subscriber_buffer): frames, or `auto` (the
    /// publisher's choice for its model).
    #[arg(long, value_parser = axode::ipc::parse_buffer)]
    buffer: Option<usize>,
}

impl IpcArgs {
    /// These options, each given here or else in `outer` (before the subcommand).
    fn or(self, outer: &IpcArgs) -> IpcArgs {
        IpcArgs {
            service: self.service.or_else(|| outer.service.clone()),
            root: self.root.or_else(|| outer.root.clone()),
            prefix: self.prefix.or_else(|| outer.prefix.clone()),
            history: self.history.or(outer.history),
            buffer: self.buffer.or(outer.buffer),
        }
    }
}

#[derive(Subcommand)]
enum Cmd {
    /// Record frames (the default).
    Record(RecordArgs),
    /// Publish frames of a fixture (a test source for the logger, the soak and the benchmark).
    Publish(PublishArgs),
    /// Recover an MCAP file or a rosbag2 directory cut short (kill -9): complete files
    /// with summary and footer, and a fresh metadata.yaml.
    Recover(RecoverArgs),
}

#[derive(Args)]
struct RecoverArgs {
    /// An .mcap file, or a rosbag2 directory (recovered in place).
    input: PathBuf,
    /// Output file for an .mcap input (default `<stem>.recovered.mcap` beside it).
    #[arg(short, long)]
    output: Option<PathBuf>,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

#[derive(Args, Default)]
struct RecordArgs {
    #[command(flatten)]
    ipc: IpcArgs,
    /// Output directory (overrides logger.output_dir).
    #[arg(long)]
    output_dir: Option<PathBuf>,
    /// Output formats (override logger.formats; repeatable).
    #[arg(long = "format")]
    formats: Vec<String>,
    /// Stop after this many frames.
    #[arg(long)]
    max_frames: Option<u64>,
    /// Flush interval in ms (overrides logger.flush_interval_ms).
    #[arg(long)]
    flush_ms: Option<u64>,
}

#[derive(Args)]
struct PublishArgs {
    #[command(flatten)]
    ipc: IpcArgs,
    /// Fixture file (thesis fixture format).
    #[arg(long)]
    fixture: PathBuf,
    /// Frames per second.
    #[arg(long, default_value_t = 1000.0)]
    rate: f64,
    /// Number of frames.
    #[arg(long, default_value_t = 1000)]
    count: u64,
    /// Wait (at most this many seconds) for a subscriber before publishing.
    #[arg(long, default_value_t = 10.0)]
    wait_subscriber: f64,
    /// Write every published frame's content as JSON lines (for the bag tests).
    #[arg(long)]
    expect: Option<PathBuf>,
    /// Base frame id.
    #[arg(long, default_value = "world")]
    frame_id: String,
}

fn config(common: &Common, ipc: &IpcArgs) -> Result<Config, String> {
    let mut c = match &common.config {
        Some(p) => Config::load(p).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
    let common = ipc;
    if let Some(s) = &common.service {
        c.ipc.service_name = s.clone();
    }
    if let Some(r) = &common.root {
        c.ipc.root_path = Some(r.clone());
    }
    if let Some(p) = &common.prefix {
        c.ipc.prefix = p.clone();
    }
    if let Some(h) = common.history {
        c.ipc.history = h;
    }
    if let Some(b) = common.buffer {
        c.ipc.subscriber_buffer = b;
    }
    Ok(c)
}

fn record(mut c: Config, a: RecordArgs) -> Result<(), String> {
    if let Some(d) = a.output_dir {
        c.logger.output_dir = d;
    }
    if let Some(f) = a.flush_ms {
        c.logger.flush_interval_ms = f;
    }
    if !a.formats.is_empty() {
        c.logger.formats = a
            .formats
            .iter()
            .map(|f| match f.as_str() {
                "mcap" => Ok(Format::Mcap),
                "rosbag2" => Ok(Format::Rosbag2),
                "csv" => Ok(Format::Csv),
                other => Err(format!("unknown format `{other}` (mcap, rosbag2, csv)")),
            })
            .collect::<Result<_, _>>()?;
    }
    let opts = RunOptions {
        node_name: format!("axode_logger_{}", std::process::id()),
        handle_signals: true,
        max_frames: a.max_frames,
        report_gaps: true,
    };
    let stop = AtomicBool::new(false);
    let (summary, reason) = logger::run(&c, &opts, &stop, |rec| {
        println!(
            "axode_logger: recording service `{}` to {} (session {})",
            c.ipc.service_name,
            c.logger.output_dir.display(),
            rec.session()
        );
        let _ = std::io::stdout().flush();
    })
    .map_err(|e| e.to_string())?;
    println!(
        "axode_logger: stopped ({reason:?}): {} frames, {} messages, {} missing in {} gaps, {} publisher restarts, first {:?} last {:?}",
        summary.frames,
        summary.messages,
        summary.missing,
        summary.gaps.len(),
        summary.restarts,
        summary.first_sequence,
        summary.last_sequence
    );
    Ok(())
}

fn publish(c: Config, a: PublishArgs) -> Result<(), String> {
    let mut src = FixtureSource::load(&a.fixture, &a.frame_id).map_err(|e| e.to_string())?;
    let mut publisher = FramePublisher::with_shape(
        &c.ipc,
        &format!("axode_pub_{}", std::process::id()),
        src.shape(),
    )
    .map_err(|e| e.to_string())?;
    let deadline = Instant::now() + Duration::from_secs_f64(a.wait_subscriber.max(0.0));
    while publisher.subscriber_count() == 0 && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(10));
    }
    let mut expect = match &a.expect {
        Some(p) => Some(std::io::BufWriter::new(
            std::fs::File::create(p).map_err(|e| format!("{}: {e}", p.display()))?,
        )),
        None => None,
    };
    let period = Duration::from_secs_f64(1.0 / a.rate.max(1e-3));
    let t0 = Instant::now();
    let stamp0 = axode::ipc::now_ns();
    let mut frame = src.frame();
    for i in 0..a.count {
        let due = t0 + period * i as u32;
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        let stamp = FrameStamp::from_nanos(stamp0 + (period.as_nanos() as u64) * i);
        src.fill(i, stamp, &mut frame).map_err(|e| e.to_string())?;
        let _ = publisher.publish(&frame);
        if let Some(w) = expect.as_mut() {
            let axes: Vec<serde_json::Value> = frame
                .pairs()
                .iter()
                .map(|r| {
                    serde_json::json!([
                        r.a,
                        r.b,
                        r.motion,
                        r.class,
                        r.direction,
                        r.point,
                        if r.pitch.is_finite() { r.pitch } else { 0.0 },
                        r.rate
                    ])
                })
                .collect();
            let line = serde_json::json!({
                "sequence": i, "sec": stamp.sec, "nanosec": stamp.nanosec,
                "mechanism": frame.mechanism_name(), "axes": axes,
            });
            writeln!(w, "{line}").map_err(|e| e.to_string())?;
        }
    }
    if let Some(w) = expect.as_mut() {
        w.flush().map_err(|e| e.to_string())?;
    }
    let s = publisher.stats();
    println!(
        "axode_logger publish: published {} deliveries {} undelivered {} failed {} unattended {} in {:.3} s",
        s.published,
        s.deliveries,
        s.undelivered,
        s.failed,
        s.unattended,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn recover(c: Config, a: RecoverArgs) -> Result<(), String> {
    // The recovered files get the configured chunk size, as the logger's own.
    let opts = RecoverOptions {
        chunk_bytes: c.logger.chunk_bytes,
    };
    if a.input.is_dir() {
        if a.output.is_some() {
            return Err(format!(
                "`{}` is a rosbag2 directory, recovered in place: -o is for an .mcap file",
                a.input.display()
            ));
        }
        let r = recover::recover_bag_dir_with(&a.input, &opts).map_err(|e| e.to_string())?;
        if a.json {
            println!("{}", to_json(&r)?);
            return Ok(());
        }
        println!(
            "axode_logger recover: rosbag2 directory {}",
            r.dir.display()
        );
        for f in &r.files {
            match (&f.report, &f.skipped) {
                (Some(rep), _) => println!(
                    "  {}: {}, {} messages{}",
                    f.file,
                    match f.action {
                        BagFileAction::Complete => "complete, left as it was",
                        _ => "recovered in place",
                    },
                    rep.messages,
                    tail_note(rep)
                ),
                (None, reason) => println!(
                    "  {}: skipped, not listed ({})",
                    f.file,
                    reason.as_deref().unwrap_or("unreadable")
                ),
            }
        }
        for l in &r.removed_leftovers {
            println!("  {l}: leftover of an interrupted recovery, removed");
        }
        println!(
            "  {}: {} messages on {} topics, {} files",
            r.metadata_yaml.display(),
            r.messages,
            r.topics.len(),
            r.files.iter().filter(|f| f.report.is_some()).count()
        );
        print_topics(&r.topics);
        return Ok(());
    }
    let output = a
        .output
        .clone()
        .unwrap_or_else(|| recover::default_output(&a.input));
    let r = recover::recover_mcap_with(&a.input, &output, &opts).map_err(|e| e.to_string())?;
    if a.json {
        println!("{}", to_json(&r)?);
        return Ok(());
    }
    println!(
        "axode_logger recover: {} -> {}",
        r.input.display(),
        output.display()
    );
    println!(
        "  input {}: {} of {} bytes readable{}",
        if r.complete {
            "was already complete (summary and footer), rewritten"
        } else {
            "had no footer"
        },
        r.readable_bytes,
        r.input_bytes,
        tail_note(&r)
    );
    println!(
        "  recovered {} messages on {} topics ({} schemas, {} channels, {} metadata, {} attachments)",
        r.messages,
        r.topics.len(),
        r.schemas,
        r.channels,
        r.metadata,
        r.attachments
    );
    print_topics(&r.topics);
    Ok(())
}

/// ", N bytes unreadable at the end (why)" when the input was cut.
fn tail_note(r: &recover::RecoverReport) -> String {
    match &r.stopped {
        Some(why) if r.unreadable_bytes > 0 => {
            format!(
                ", {} bytes unreadable at the end ({why})",
                r.unreadable_bytes
            )
        }
        Some(why) => format!(" ({why})"),
        None => String::new(),
    }
}

fn print_topics(topics: &std::collections::BTreeMap<String, recover::TopicCount>) {
    for (name, t) in topics {
        println!("    {name}  {}  {}", t.type_name, t.messages);
    }
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, String> {
    // Fails only on a path that is not UTF-8.
    serde_json::to_string_pretty(v).map_err(|e| format!("the JSON report: {e}"))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let ipc = match &cli.cmd {
        Some(Cmd::Record(a)) => a.ipc.clone().or(&cli.common.ipc),
        Some(Cmd::Publish(a)) => a.ipc.clone().or(&cli.common.ipc),
        _ => cli.common.ipc.clone(),
    };
    let c = match config(&cli.common, &ipc) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("axode_logger: error: {e}");
            return ExitCode::FAILURE;
        }
    };
    let r = match cli.cmd {
        None => record(c, RecordArgs::default()),
        Some(Cmd::Record(a)) => record(c, a),
        Some(Cmd::Publish(a)) => publish(c, a),
        Some(Cmd::Recover(a)) => recover(c, a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("axode_logger: error: {e}");
            ExitCode::FAILURE
        }
    }
}
