//! `axode draw FILE --out FILE.svg`: a picture of every instant centre (planar) or
//! axis (spherical) the geometric method finds, with the Kennedy lines/planes used.

use super::{load_instant, CliError};
use axode_core::draw;
use axode_core::kennedy::{locate_axes, KennedyError};
use axode_core::VelocityError;
use std::path::PathBuf;

/// Arguments of `axode draw`.
#[derive(clap::Args, Debug)]
pub struct DrawArgs {
    /// A planar or spherical mechanism: a fixture at one instant (`.json`,
    /// fixtures/SCHEMA.md), a URDF (`.urdf`) at its reference pose, or a YAML closure
    /// sidecar naming one (`.yaml`).
    pub file: PathBuf,
    /// The SVG file to write.
    #[arg(long)]
    pub out: PathBuf,
}

/// Runs `axode draw`.
pub fn run(args: DrawArgs) -> Result<(), CliError> {
    let inst = load_instant(&args.file)?;
    let file = args.file.display().to_string();
    let table = locate_axes(&inst.mechanism, &inst.workspace).map_err(|e| CliError::Velocity {
        file: file.clone(),
        source: match e {
            KennedyError::ScrewsNotSet { joint } => VelocityError::ScrewsNotSet { joint },
            KennedyError::NonFiniteScrew { joint, index } => {
                VelocityError::NonFiniteScrew { joint, index }
            }
        },
    })?;
    let svg = draw::svg(&inst.mechanism, &inst.workspace, &table)?;
    std::fs::write(&args.out, svg).map_err(|source| CliError::Write {
        file: args.out.display().to_string(),
        source,
    })?;
    Ok(())
}
