//! `axode axes [FILE] [--format table|json]`.

use super::{load_instant_or_demo, CliError, Format};
use crate::report::axes_report;
use std::path::PathBuf;

/// Arguments of `axode axes`.
#[derive(clap::Args, Debug)]
pub struct AxesArgs {
    /// A mechanism fixture (JSON, see shared/fixtures/SCHEMA.md); the built-in demo
    /// four-bar when omitted.
    pub file: Option<PathBuf>,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Runs `axode axes`.
pub fn run(args: AxesArgs) -> Result<(), CliError> {
    let mut inst = load_instant_or_demo(args.file.as_ref())?;
    let file = args
        .file
        .as_ref()
        .map_or("built-in demo".to_string(), |f| f.display().to_string());
    let report = axes_report(
        &inst.mechanism,
        &mut inst.workspace,
        inst.driver.map(|d| d.0),
        inst.nominal_mobility,
    )
    .map_err(|source| CliError::Velocity { file, source })?;
    for n in &report.notes {
        eprintln!("axode: warning: {n}");
    }
    match args.format {
        Format::Json => println!("{}", report.to_json()),
        Format::Table => print!("{}", report.to_table()),
    }
    Ok(())
}
