//! `axode`: instantaneous screw axes of closed-chain mechanisms from the command line.
//! See `axode --help`; the subcommands live in `axode::cli`.

use clap::Parser;
use std::process::ExitCode;

fn main() -> ExitCode {
    match axode::cli::run(axode::cli::Cli::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        // The conventional status of a writer whose pipe closed (128 + SIGPIPE), quietly.
        Err(e) if e.is_broken_pipe() => ExitCode::from(141),
        Err(e) => {
            eprintln!("axode: error: {e}");
            ExitCode::FAILURE
        }
    }
}
