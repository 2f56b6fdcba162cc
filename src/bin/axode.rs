//! `axode`: instantaneous screw axes of closed-chain mechanisms from the command line.
//!
//! ```text
//! axode axes FILE.json [--format table|json]
//! ```

use axode::fixture::{Fixture, FixtureError};
use axode::report::axes_report;
use axode::VelocityError;
use clap::{Parser, Subcommand, ValueEnum};
use std::path::PathBuf;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "axode",
    version,
    about = "Instantaneous screw axes of every link pair of a closed-chain mechanism"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// The ISA of every link pair at the mechanism's instant, for a unit input rate.
    Axes {
        /// A mechanism fixture (JSON, see shared/fixtures/SCHEMA.md).
        file: PathBuf,
        /// Output format.
        #[arg(long, value_enum, default_value_t = Format::Table)]
        format: Format,
    },
}

#[derive(Clone, Copy, ValueEnum)]
enum Format {
    /// Aligned columns for people.
    Table,
    /// The machine-readable JSON.
    Json,
}

#[derive(Debug, thiserror::Error)]
enum CliError {
    #[error(transparent)]
    Fixture(#[from] FixtureError),
    #[error("{file}: {source}")]
    Velocity { file: String, source: VelocityError },
}

fn run(cli: Cli) -> Result<(), CliError> {
    match cli.command {
        Command::Axes { file, format } => {
            let fixture = Fixture::load(&file)?;
            let mut inst = fixture.instantiate()?;
            let report = axes_report(
                &inst.mechanism,
                &mut inst.workspace,
                inst.driver.map(|d| d.0),
                inst.nominal_mobility,
            )
            .map_err(|source| CliError::Velocity {
                file: file.display().to_string(),
                source,
            })?;
            for n in &report.notes {
                eprintln!("axode: warning: {n}");
            }
            match format {
                Format::Json => println!("{}", report.to_json()),
                Format::Table => print!("{}", report.to_table()),
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    match run(Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("axode: error: {e}");
            ExitCode::FAILURE
        }
    }
}
