//! The command line: thin wrappers that parse arguments, call the library and print.
//!
//! Exit codes: 0 success, 2 bad input or usage, 3 no calibration possible.

mod apply;
mod args;
mod calibrate;
mod simulate;

use clap::{Parser, Subcommand};

pub use args::{GravityArgs, ReadArgs};

/// Exit code for bad input or usage.
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code when no calibration is possible.
pub const EXIT_NO_CALIBRATION: i32 = 3;

/// Plumb — multi-position calibration of MEMS accelerometers. With no command it opens the wizard.
#[derive(Debug, Parser)]
#[command(name = "plumb", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// Find the static poses in a recording and fit the nine parameters.
    Calibrate(Box<calibrate::CalibrateArgs>),
    /// Write a recording of a virtual IMU with known truth.
    Simulate(simulate::SimulateArgs),
    /// Apply a result file to a recording and write calibrated samples.
    Apply(apply::ApplyArgs),
}

/// An error with its exit code, printed once at the edge.
#[derive(Debug)]
pub struct Failure {
    pub code: i32,
    pub error: anyhow::Error,
}

impl Failure {
    pub fn bad_input(error: impl Into<anyhow::Error>) -> Self {
        Self { code: EXIT_BAD_INPUT, error: error.into() }
    }

    pub fn no_calibration(error: impl Into<anyhow::Error>) -> Self {
        Self { code: EXIT_NO_CALIBRATION, error: error.into() }
    }
}

/// Run a parsed command; returns the process exit code.
pub fn run(command: Command) -> i32 {
    let result = match command {
        Command::Calibrate(a) => calibrate::run(*a),
        Command::Simulate(a) => simulate::run(a),
        Command::Apply(a) => apply::run(a),
    };
    match result {
        Ok(()) => 0,
        Err(f) => {
            eprintln!("plumb: error: {:#}", f.error);
            f.code
        }
    }
}
