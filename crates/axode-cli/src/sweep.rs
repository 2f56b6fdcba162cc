//! `axode sweep FILE.urdf --joint NAME --from A --to B --steps N [--format csv|json]`:
//! drives one joint from A to B in N equal steps (N + 1 samples), solves the position at
//! each (warm-started from the previous one, so the mechanism stays on its assembly
//! branch) and prints the ISA of every pair along the way. Also the URDF helpers of
//! `axode axes`: `--set JOINT=VALUE` and `--links a,b,c`.

use super::instant::{self, PoseArgs};
use super::CliError;
use axode_core::report::{axes_report_from_snapshot, PairReport};
use serde::Serialize;
use std::io::{IsTerminal, Write};
use std::path::PathBuf;

/// Most steps of one sweep.
pub const MAX_STEPS: usize = 1_000_000;

/// Output formats of `axode sweep`.
#[derive(Clone, Copy, Debug, clap::ValueEnum, PartialEq, Eq)]
pub enum SweepFormat {
    /// One row per sample and pair.
    Csv,
    /// One object per sample.
    Json,
}

/// Arguments of `axode sweep`.
#[derive(clap::Args, Debug)]
pub struct SweepArgs {
    /// A URDF file (or a YAML closure sidecar naming one).
    pub file: PathBuf,
    /// The joint to drive (a one-coordinate joint).
    #[arg(long)]
    pub joint: String,
    /// Start value (rad or m).
    #[arg(long, allow_negative_numbers = true)]
    pub from: f64,
    /// End value (rad or m).
    #[arg(long, allow_negative_numbers = true)]
    pub to: f64,
    /// Number of equal steps (N + 1 samples, both ends included).
    #[arg(long, default_value_t = 100)]
    pub steps: usize,
    /// Output format.
    #[arg(long, value_enum, default_value_t = SweepFormat::Csv)]
    pub format: SweepFormat,
    /// Report only pairs of these links (comma-separated); frames of composed joints
    /// are left out by default.
    #[arg(long, value_delimiter = ',')]
    pub links: Option<Vec<String>>,
    /// Other joint positions held during the sweep (`--set`), rates and tolerances.
    #[command(flatten)]
    pub pose: PoseArgs,
}

/// Parses `JOINT=VALUE` (see [`instant::parse_set`]).
pub fn parse_set(s: &str) -> Result<(String, f64), String> {
    instant::parse_set(s)
}

#[derive(Serialize)]
struct Sample<'a> {
    step: usize,
    value: f64,
    residual: Option<f64>,
    mobility: Option<usize>,
    error: Option<String>,
    pairs: &'a [PairReport],
}

/// A progress bar on stderr (only when stderr is a terminal).
pub(crate) struct Progress {
    total: usize,
    shown: usize,
    on: bool,
}

impl Progress {
    pub(crate) fn new(total: usize) -> Self {
        Progress {
            total,
            shown: usize::MAX,
            on: total >= 50 && std::io::stderr().is_terminal(),
        }
    }
    pub(crate) fn tick(&mut self, done: usize) {
        if !self.on {
            return;
        }
        let pct = done * 100 / self.total.max(1);
        if pct == self.shown {
            return;
        }
        self.shown = pct;
        let bar = pct * 40 / 100;
        eprint!(
            "\r[{}{}] {done}/{} ({pct}%)",
            "#".repeat(bar),
            ".".repeat(40 - bar),
            self.total
        );
        if done >= self.total {
            eprintln!();
        }
    }
}

/// Runs `axode sweep`: one analyzer, warm-started from sample to sample (the node's
/// pipeline), so the mechanism stays on its assembly branch.
pub fn run(args: SweepArgs) -> Result<(), CliError> {
    let file = args.file.display().to_string();
    if !instant::is_model(&args.file) {
        return Err(CliError::BadArgument {
            message: format!(
                "{file}: sweep needs a model file (.urdf, MJCF .xml, or a .yaml sidecar)"
            ),
        });
    }
    if args.steps == 0 || args.steps > MAX_STEPS {
        return Err(CliError::BadArgument {
            message: format!("--steps must be 1 to {MAX_STEPS}"),
        });
    }
    if !(args.from.is_finite() && args.to.is_finite()) {
        return Err(CliError::BadArgument {
            message: "--from and --to must be finite".into(),
        });
    }
    // The first sample's pose builds the analyzer (and checks every argument).
    let mut pose = args.pose.clone();
    pose.set.retain(|(n, _)| n != &args.joint);
    let mut names: Vec<String> = vec![args.joint.clone()];
    names.extend(pose.set.iter().map(|(n, _)| n.clone()));
    let mut values: Vec<f64> = vec![args.from];
    values.extend(pose.set.iter().map(|(_, v)| *v));
    let mut first = pose.clone();
    first.set = names.iter().cloned().zip(values.iter().copied()).collect();
    let (mut analyzer, first_result) =
        match instant::model_instant(&args.file, &first, args.links.as_deref()) {
            Ok(m) => {
                for n in &m.notes {
                    eprintln!("axode: warning: {n}");
                }
                (m.analyzer, Ok(()))
            }
            Err(CliError::Compute { source, .. }) => {
                // The first sample is out of range: analyse the rest from the written pose.
                let mut written = pose.clone();
                written.set.clear();
                let m = instant::model_instant(&args.file, &written, args.links.as_deref())?;
                (m.analyzer, Err(source.to_string()))
            }
            Err(e) => return Err(e),
        };

    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let werr = |source| CliError::Write {
        file: "stdout".into(),
        source,
    };
    if args.format == SweepFormat::Csv {
        writeln!(
            out,
            "step,value,residual,a,b,motion,dx,dy,dz,px,py,pz,pitch,wx,wy,wz,vx,vy,vz"
        )
        .map_err(werr)?;
    } else {
        write!(out, "[").map_err(werr)?;
    }
    let mut progress = Progress::new(args.steps + 1);
    let mut failures = 0usize;
    let mut first_result = Some(first_result);
    for step in 0..=args.steps {
        let value = args.from + (args.to - args.from) * step as f64 / args.steps as f64;
        values[0] = value;
        let analysed = match first_result.take() {
            Some(r) => r,
            None => analyzer
                .ingest(&names, &values, &[])
                .map_err(|e| e.to_string())
                .and_then(|_| analyzer.compute().map(|_| ()).map_err(|e| e.to_string())),
        }
        .map(|()| {
            let snap = analyzer.snapshot().expect("computed");
            let report = axes_report_from_snapshot(snap, analyzer.workspace().analysis());
            (snap.residual, report)
        })
        .and_then(|(residual, report)| {
            // Every printed number finite: a non-finite sample is a failed step.
            report.check_finite().map_err(|e| e.to_string())?;
            Ok((residual, report))
        });
        if let Some(w) = analyzer.take_warning() {
            eprintln!("axode: warning: step {step}: {w}");
        }
        match (&analysed, args.format) {
            (Err(e), _) => {
                failures += 1;
                eprintln!(
                    "axode: warning: step {step} ({} = {value}): {e}",
                    args.joint
                );
            }
            (Ok((residual, report)), SweepFormat::Csv) => {
                for p in &report.pairs {
                    writeln!(out, "{step},{value},{residual:e},{}", pair_csv(p)).map_err(werr)?;
                }
            }
            (Ok(_), SweepFormat::Json) => {}
        }
        if args.format == SweepFormat::Json {
            let sample = match &analysed {
                Ok((residual, report)) => Sample {
                    step,
                    value,
                    residual: Some(*residual),
                    mobility: Some(report.mobility),
                    error: None,
                    pairs: &report.pairs,
                },
                Err(e) => Sample {
                    step,
                    value,
                    residual: None,
                    mobility: None,
                    error: Some(e.clone()),
                    pairs: &[],
                },
            };
            let text = serde_json::to_string(&sample).expect("a sample always serialises");
            write!(out, "{}\n{text}", if step == 0 { "" } else { "," }).map_err(werr)?;
        }
        progress.tick(step + 1);
    }
    if args.format == SweepFormat::Json {
        writeln!(out, "\n]").map_err(werr)?;
    }
    out.flush().map_err(werr)?;
    let samples = args.steps + 1;
    if failures == samples {
        return Err(CliError::NoSample { file, samples });
    }
    if failures > 0 {
        eprintln!("axode: warning: {failures} of {samples} samples could not be analysed");
    }
    Ok(())
}

/// The CSV columns of one pair after the instant's own (`sweep`, `analyse`):
/// `a,b,motion,dx,dy,dz,px,py,pz,pitch,wx,wy,wz,vx,vy,vz`, empty where the axis has no
/// point or pitch.
pub(crate) fn pair_csv(p: &axode_core::report::PairReport) -> String {
    let f = |o: Option<[f64; 3]>| match o {
        Some(v) => format!("{},{},{}", v[0], v[1], v[2]),
        None => ",,".into(),
    };
    format!(
        "{},{},{},{},{},{},{}",
        p.a,
        p.b,
        format!("{:?}", p.motion).to_lowercase(),
        f(Some(p.direction)),
        f(p.point),
        p.pitch.map_or(String::new(), |h| h.to_string()),
        p.twist.map(|x| x.to_string()).join(",")
    )
}
