//! `axode axes [FILE] [--set JOINT=VALUE ...] [--links a,b] [--format table|json]`.

use super::{CliError, Format};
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
    /// A URDF joint position (rad, m), solved by the position analysis; repeatable.
    #[arg(long = "set", value_name = "JOINT=VALUE", value_parser = super::sweep::parse_set, allow_negative_numbers = true)]
    pub set: Vec<(String, f64)>,
    /// Report only pairs of these links (comma-separated); for a URDF, links without
    /// inertial, visual or collision elements (dummy frames) are left out by default.
    #[arg(long, value_delimiter = ',')]
    pub links: Option<Vec<String>>,
}

/// Runs `axode axes`.
pub fn run(args: AxesArgs) -> Result<(), CliError> {
    let (mut inst, selection) =
        super::sweep::axes_instant(args.file.as_ref(), &args.set, args.links.as_deref())?;
    let file = args
        .file
        .as_ref()
        .map_or("built-in demo".to_string(), |f| f.display().to_string());
    let mut report = axes_report(
        &inst.mechanism,
        &mut inst.workspace,
        inst.driver.map(|d| d.0),
        inst.nominal_mobility,
    )
    .map_err(|source| CliError::Velocity { file, source })?;
    if let Some(links) = &selection {
        super::sweep::retain_links(&mut report, links);
    }
    for n in &report.notes {
        eprintln!("axode: warning: {n}");
    }
    match args.format {
        Format::Json => println!("{}", report.to_json()),
        Format::Table => print!("{}", report.to_table()),
    }
    Ok(())
}
