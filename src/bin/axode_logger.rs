//! `axode_logger`: records the node's frames (iceoryx2 service) as MCAP / rosbag2 / CSV.
//! The same code as the node's built-in logger thread (`axode::logger::run`).
//!
//! ```text
//! axode_logger [record] [--config config/logger.yaml] [--output-dir DIR] [--format rosbag2|mcap|csv]...
//!              [--service NAME] [--root PATH] [--prefix P] [--max-frames N]
//! axode_logger publish --fixture FILE [--rate HZ] [--count N] [--expect OUT.jsonl]   (test source)
//! ```
//! SIGINT/SIGTERM finish the files (summary, footer, metadata.yaml) and exit 0.

use axode::frame::{AxisFrame, FrameStamp};
use axode::ipc::FramePublisher;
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
    /// iceoryx2 service name (overrides ipc.service_name).
    #[arg(long, global = true)]
    service: Option<String>,
    /// iceoryx2 root path (overrides ipc.root_path).
    #[arg(long, global = true)]
    root: Option<String>,
    /// iceoryx2 prefix (overrides ipc.prefix).
    #[arg(long, global = true)]
    prefix: Option<String>,
    /// iceoryx2 history (overrides ipc.history).
    #[arg(long, global = true)]
    history: Option<usize>,
    /// Subscriber queue (overrides ipc.subscriber_buffer).
    #[arg(long, global = true)]
    buffer: Option<usize>,
}

#[derive(Subcommand)]
enum Cmd {
    /// Record frames (the default).
    Record(RecordArgs),
    /// Publish frames of a fixture (a test source for the logger, the soak and the benchmark).
    Publish(PublishArgs),
}

#[derive(Args, Default)]
struct RecordArgs {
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

fn config(common: &Common) -> Result<Config, String> {
    let mut c = match &common.config {
        Some(p) => Config::load(p).map_err(|e| e.to_string())?,
        None => Config::default(),
    };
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
        "axode_logger: stopped ({reason:?}): {} frames, {} messages, {} missing in {} gaps, first {:?} last {:?}",
        summary.frames,
        summary.messages,
        summary.missing,
        summary.gaps.len(),
        summary.first_sequence,
        summary.last_sequence
    );
    Ok(())
}

fn publish(c: Config, a: PublishArgs) -> Result<(), String> {
    let mut src = FixtureSource::load(&a.fixture, &a.frame_id).map_err(|e| e.to_string())?;
    let mut publisher = FramePublisher::new(&c.ipc, &format!("axode_pub_{}", std::process::id()))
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
    let mut frame = AxisFrame::zeroed();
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
        "axode_logger publish: published {} deliveries {} undelivered {} failed {} in {:.3} s",
        s.published,
        s.deliveries,
        s.undelivered,
        s.failed,
        t0.elapsed().as_secs_f64()
    );
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let c = match config(&cli.common) {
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
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("axode_logger: error: {e}");
            ExitCode::FAILURE
        }
    }
}
