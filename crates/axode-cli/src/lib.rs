//! The `axode` command line: one file per subcommand, sharing [`load_instant`]; `bag`
//! is the streaming bag reader of `axode analyse`.
#![warn(missing_docs)]

pub mod analyse;
pub mod axes;
pub mod axodes;
pub mod bag;
pub mod check;
pub mod draw;
pub mod instant;
pub mod kennedy;
pub mod sweep;

use axode_core::fixture::{Fixture, FixtureError, FrozenInstant};
use clap::{Parser, Subcommand, ValueEnum};
use std::path::{Path, PathBuf};

/// Top-level arguments.
#[derive(Parser, Debug)]
#[command(
    name = "axode",
    version,
    about = "Instantaneous screw axes of every link pair of a closed-chain mechanism"
)]
pub struct Cli {
    /// Indented, multi-line JSON (`--format json` is one line by default).
    #[arg(long, global = true)]
    pub pretty: bool,
    /// The subcommand.
    #[command(subcommand)]
    pub command: Command,
}

/// The subcommands.
#[derive(Subcommand, Debug)]
pub enum Command {
    /// The ISA of every link pair at the mechanism's instant, for a unit input rate.
    Axes(axes::AxesArgs),
    /// Every pair's axis by the thesis's geometric method (theorem of three axes), with
    /// its class and certificate.
    Kennedy(kennedy::KennedyArgs),
    /// An SVG picture of the instant centres (planar) or axes (spherical) and the
    /// Kennedy lines used.
    Draw(draw::DrawArgs),
    /// Drive one joint of a URDF mechanism and print every pair's ISA along the way.
    Sweep(sweep::SweepArgs),
    /// What a model file holds before anything else: links, joints, loops and their gaps
    /// at the pose as written, mobility with its rank margin, drivers, idle freedoms,
    /// left-out frames and warnings.
    Check(check::CheckArgs),
    /// Drive one joint and build the fixed and moving axodes of one pair: PLY meshes, a
    /// CSV of the ruled-surface descriptors, and the centrodes (planar) or the axode
    /// cones (spherical) as SVG.
    Axodes(axodes::AxodesArgs),
    /// Analyse every JointState of a recorded bag (rosbag2 directory, MCAP or sqlite3
    /// file) with the node's pipeline: the ISA of every selected pair per instant, as
    /// CSV, JSON lines or an MCAP with the axis array.
    Analyse(analyse::AnalyseArgs),
}

/// Output formats of the reports.
#[derive(Clone, Copy, Debug, ValueEnum, PartialEq, Eq)]
pub enum Format {
    /// Aligned columns for people.
    Table,
    /// Machine-readable JSON.
    Json,
}

/// Errors of the command line; every one names the offending file or item.
#[derive(Debug, thiserror::Error)]
pub enum CliError {
    /// A fixture could not be read or built.
    #[error(transparent)]
    Fixture(#[from] FixtureError),
    /// The velocity analysis failed.
    #[error("{file}: {source}")]
    Velocity {
        /// The input file.
        file: String,
        /// The cause.
        source: axode_core::VelocityError,
    },
    /// A URDF (or its sidecar) could not be loaded.
    #[error(transparent)]
    Urdf(#[from] axode_core::urdf::UrdfError),
    /// The instant could not be closed or computed.
    #[error("{file}: {source}")]
    Compute {
        /// The input file.
        file: String,
        /// The cause.
        source: axode_core::analyzer::ComputeError,
    },
    /// No sample of a sweep could be analysed.
    #[error("{file}: none of the {samples} samples could be analysed")]
    NoSample {
        /// The input file.
        file: String,
        /// Samples tried.
        samples: usize,
    },
    /// The position analysis failed.
    #[error("{file}: {source}")]
    Position {
        /// The input file.
        file: String,
        /// The cause.
        source: axode_core::position::PositionError,
    },
    /// A command-line argument is invalid.
    #[error("{message}")]
    BadArgument {
        /// What is wrong.
        message: String,
    },
    /// The file type is not supported.
    #[error(
        "{file}: unsupported input (expected a .json fixture, a .urdf, a MuJoCo MJCF .xml or a .yaml closure sidecar)"
    )]
    UnsupportedInput {
        /// The input file.
        file: String,
    },
    /// The geometric engine refused the mechanism (e.g. too many links).
    #[error("{file}: {source}")]
    Kennedy {
        /// The input file.
        file: String,
        /// The cause.
        source: axode_core::kennedy::KennedyError,
    },
    /// The report would hold a NaN or an infinity: refused instead of printed.
    #[error("{file}: {source}")]
    NonFiniteOutput {
        /// The input file.
        file: String,
        /// Which number.
        source: axode_core::report::ReportError,
    },
    /// The mechanism cannot be drawn.
    #[error(transparent)]
    Draw(#[from] axode_core::draw::DrawError),
    /// A bag cannot be read.
    #[error("{source}")]
    Bag {
        /// The cause.
        source: Box<bag::BagError>,
    },
    /// Writing the output failed.
    #[error("cannot write `{file}`: {source}")]
    Write {
        /// The output file.
        file: String,
        /// The cause.
        source: std::io::Error,
    },
}

/// Loads a mechanism frozen at an instant from a fixture (`.json`), or a URDF (`.urdf`,
/// a MuJoCo MJCF `.xml`, or a `.yaml` closure sidecar naming one) at its reference pose
/// (all joints zero).
pub fn load_instant(path: &Path) -> Result<FrozenInstant, CliError> {
    match path.extension().and_then(|e| e.to_str()) {
        Some("json") => Ok(Fixture::load(path)?.instantiate()?),
        Some("urdf" | "yaml" | "yml" | "xml" | "mjcf") => {
            let m = instant::model_instant(path, &instant::PoseArgs::default(), None)?;
            let a = &m.analyzer;
            let mechanism = a.mechanism().clone();
            Ok(FrozenInstant {
                workspace: a.workspace().clone(),
                driver: a
                    .snapshot()
                    .and_then(|s| s.drivers.first())
                    .and_then(|d| mechanism.joint_id(d))
                    .map(|d| (d, 1.0)),
                mechanism,
                nominal_mobility: None,
            })
        }
        _ => Err(CliError::UnsupportedInput {
            file: path.display().to_string(),
        }),
    }
}

/// The built-in demo mechanism (a planar crank-rocker four-bar at one instant).
pub const DEMO_FIXTURE: &str = include_str!("../../../config/demo_fourbar.json");

/// Loads `path`, or the built-in demo when `path` is None.
pub fn load_instant_or_demo(path: Option<&PathBuf>) -> Result<FrozenInstant, CliError> {
    match path {
        Some(p) => load_instant(p),
        None => Ok(Fixture::parse(DEMO_FIXTURE, "built-in demo")?.instantiate()?),
    }
}

/// Writes a report to standard output and flushes it: a closed pipe or a full disk is a
/// [`CliError::Write`] (the binary ends quietly on a broken pipe), never a panic.
pub fn write_stdout(text: &str) -> Result<(), CliError> {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    out.write_all(text.as_bytes())
        .and_then(|()| out.flush())
        .map_err(|source| CliError::Write {
            file: "stdout".into(),
            source,
        })
}

impl CliError {
    /// The reader of standard output went away (`| head -1`): not worth a message.
    pub fn is_broken_pipe(&self) -> bool {
        matches!(self, CliError::Write { source, .. } if source.kind() == std::io::ErrorKind::BrokenPipe)
    }
}

/// The geometric engine's error as a CLI error: its input errors are the velocity
/// analysis's.
pub fn kennedy_error(file: &str, e: axode_core::kennedy::KennedyError) -> CliError {
    use axode_core::kennedy::KennedyError;
    use axode_core::{ScrewError, VelocityError};
    let file = file.to_string();
    match e {
        KennedyError::ScrewsNotSet { joint } => CliError::Velocity {
            file,
            source: VelocityError::ScrewsNotSet { joint },
        },
        KennedyError::NonFiniteScrew { joint, index } => CliError::Velocity {
            file,
            source: VelocityError::Screw(ScrewError::NonFiniteScrew { joint, index }),
        },
        source => CliError::Kennedy { file, source },
    }
}

/// Refuses a mechanism of more than `max_links` links (the geometric engine's limit,
/// [`axode_core::kennedy::check_size`]) from its file alone, before its instant and
/// workspace (quadratic in the links) are built.
pub fn check_kennedy_size(path: &Path, max_links: usize) -> Result<(), CliError> {
    let links = match path.extension().and_then(|e| e.to_str()) {
        Some("json") => Fixture::load(path)?.links.len(),
        _ if instant::is_model(path) => {
            axode_core::urdf::load_file(path)?.mechanism().links().len()
        }
        _ => 0,
    };
    if links > max_links {
        return Err(CliError::Kennedy {
            file: path.display().to_string(),
            source: axode_core::kennedy::KennedyError::TooManyLinks {
                links,
                limit: max_links,
                bytes: axode_core::kennedy::estimate_bytes(links),
            },
        });
    }
    Ok(())
}

static PRETTY: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// A report as the JSON of `--format json`: one line, or indented with `--pretty`.
pub fn json<T: serde::Serialize>(value: &T) -> String {
    if PRETTY.load(std::sync::atomic::Ordering::Relaxed) {
        axode_core::report::to_json_pretty(value)
    } else {
        axode_core::report::to_json_compact(value)
    }
}

/// Runs the parsed command line.
pub fn run(cli: Cli) -> Result<(), CliError> {
    PRETTY.store(cli.pretty, std::sync::atomic::Ordering::Relaxed);
    match cli.command {
        Command::Axes(args) => axes::run(args),
        Command::Kennedy(args) => kennedy::run(args),
        Command::Sweep(args) => sweep::run(args),
        Command::Draw(args) => draw::run(args),
        Command::Check(args) => check::run(args),
        Command::Axodes(args) => axodes::run(args),
        Command::Analyse(args) => analyse::run(args),
    }
}
