//! `axode`: instantaneous screw axes of closed-chain mechanisms from the command line.
//! See `axode --help`; the subcommands live in `axode::cli`.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    match axode::cli::run(axode::cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("axode: error: {e}");
            ExitCode::FAILURE
        }
    }
}
