//! `axode kennedy FILE [--format table|json]`: every pair's axis by the thesis's
//! geometric method, with its class and certificate.

use super::{load_instant, CliError, Format};
use crate::kennedy::{locate_axes, report::KennedyReport, KennedyError};
use crate::report::axes_report;
use crate::VelocityError;
use std::path::PathBuf;

/// Arguments of `axode kennedy`.
#[derive(clap::Args, Debug)]
pub struct KennedyArgs {
    /// A mechanism at one instant (fixture JSON, see shared/fixtures/SCHEMA.md).
    pub file: PathBuf,
    /// Output format.
    #[arg(long, value_enum, default_value_t = Format::Table)]
    pub format: Format,
}

/// Runs `axode kennedy`. The velocity analysis is run only to fill the mobility and
/// the twists of the JSON; when it fails those fields stay zero.
pub fn run(args: KennedyArgs) -> Result<(), CliError> {
    let inst = load_instant(&args.file)?;
    let file = args.file.display().to_string();
    // The engine's errors are the velocity analysis's input errors.
    let table = locate_axes(&inst.mechanism, &inst.workspace).map_err(|e| CliError::Velocity {
        file: file.clone(),
        source: match e {
            KennedyError::ScrewsNotSet { joint } => VelocityError::ScrewsNotSet { joint },
            KennedyError::NonFiniteScrew { joint, index } => {
                VelocityError::NonFiniteScrew { joint, index }
            }
        },
    })?;
    let mut ws = inst.workspace.clone();
    let axes = axes_report(
        &inst.mechanism,
        &mut ws,
        inst.driver.map(|d| d.0),
        inst.nominal_mobility,
    );
    if let Err(e) = &axes {
        eprintln!("axode: warning: velocity analysis failed ({e}); mobility and twists are zero");
    }
    let report = KennedyReport::new(&inst.mechanism, &table, axes.as_ref().ok());
    match args.format {
        Format::Json => println!("{}", report.to_json()),
        Format::Table => print!("{}", report.to_table(&inst.mechanism)),
    }
    Ok(())
}
