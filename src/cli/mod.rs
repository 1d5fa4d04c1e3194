//! The command line: thin wrappers that parse arguments, call the library and print.
//!
//! Exit codes: 0 success, 2 bad input or usage, 3 no calibration possible.

mod apply;
mod args;
mod calibrate;
mod certificate;
mod compare;
mod export;
mod history;
mod inspect;
mod mag;
mod noise;
mod record;
mod refit;
mod simulate;

use clap::{Parser, Subcommand};

pub use args::{GravityArgs, ReadArgs};

/// Exit code for bad input or usage.
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code when no calibration is possible.
pub const EXIT_NO_CALIBRATION: i32 = 3;
/// Exit code when a parameter fails its specification (`calibrate --spec`, `noise --spec`).
pub const EXIT_NONCONFORMING: i32 = 4;

/// Plumb — multi-position calibration of MEMS IMUs (accelerometer and gyroscope). With no command it opens the wizard.
#[derive(Debug, Parser)]
#[command(name = "plumb", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    pub command: Option<Command>,
    /// Open the wizard connected to this source: serial:PORT@BAUD, udp:ADDR:PORT,
    /// tcp:HOST:PORT, sim, `replay:FILE[@SPEED]` or xsens:PORT[@BAUD] (an Xsens MTi) (units
    /// and columns as last set in the wizard).
    #[arg(long, value_name = "SPEC")]
    pub source: Option<String>,
    /// Open the wizard capturing `guided` (towards its targets, by hand) or `free` (every
    /// still interval, with no targets: a robot, a fixture, a replayed recording).
    #[arg(long, value_enum, value_name = "MODE")]
    pub capture: Option<CaptureArg>,
}

/// `--capture`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum CaptureArg {
    Guided,
    Free,
}

impl From<CaptureArg> for crate::calib::capture::CaptureMode {
    fn from(c: CaptureArg) -> Self {
        match c {
            CaptureArg::Guided => Self::Guided,
            CaptureArg::Free => Self::Free,
        }
    }
}

#[derive(Debug, Subcommand)]
pub enum Command {
    /// How Plumb reads a file: each column's role and unit with the evidence, the time unit,
    /// the rate, the first rows as read and the still intervals; nothing is computed from it.
    Inspect(Box<inspect::InspectArgs>),
    /// Find the static poses in a recording and fit the accelerometer (and the gyroscope from the turns between them).
    Calibrate(Box<calibrate::CalibrateArgs>),
    /// Write a recording of a virtual IMU with known truth.
    Simulate(simulate::SimulateArgs),
    /// Apply a result file to a recording and write calibrated samples.
    Apply(apply::ApplyArgs),
    /// Compare groups of calibrations (e.g. by hand vs by robot): the paper's F- and t-tests.
    Compare(compare::CompareArgs),
    /// Write a result in a format firmware and tools load (or read an imu_tk .calib).
    Export(export::ExportArgs),
    /// Write a printable HTML report of a result.
    Report(export::ReportArgs),
    /// Record a live source (serial, UDP, TCP, sim, replay, Xsens MTi) into a file for `plumb calibrate`.
    Record(record::RecordArgs),
    /// Fit a session the wizard saved again, headless, with the wizard's exact numbers.
    Refit(refit::RefitArgs),
    /// The noise of a still recording: Allan deviation, N, K, B per axis, Kalibr's imu.yaml.
    Noise(Box<noise::NoiseArgs>),
    /// Every calibration of a device from the catalogue: each parameter over time with its U,
    /// the drift per year, the changes its uncertainties do not explain (E_n), the due date.
    History(history::HistoryArgs),
    /// The devices whose calibration is due (last calibration + their interval).
    Due(history::DueArgs),
    /// The catalogue of calibrations (SQLite, in PLUMB_HOME): add a folder, refresh it, set a
    /// device's calibration interval.
    Catalogue(history::CatalogueArgs),
    /// A calibration certificate (PDF) of a result: the lab, a sequential number, the item,
    /// the method, the conditions, every triad's values with U (k = 2), the budget, the
    /// coverage, the conformity, the traceability, the signatures.
    Certificate(Box<certificate::CertificateArgs>),
    /// The Earth's magnetic field at a place and date (World Magnetic Model): F, H, Z,
    /// inclination, declination, with the model's 1σ.
    Field(mag::FieldArgs),
    /// Play a virtual Xsens MTi on one end of a serial line (a socat pty pair), streaming a
    /// simulated session: try the Xsens path, or measure it, without hardware.
    #[command(name = "virtual-mti")]
    VirtualMti(record::VirtualMtiArgs),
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

/// Parse the process arguments (exiting on a usage error, code 2), keeping each
/// `compare --group` occurrence separate.
pub fn parse() -> Cli {
    use clap::{CommandFactory, FromArgMatches};
    let matches = Cli::command().get_matches();
    let mut cli = Cli::from_arg_matches(&matches).unwrap_or_else(|e| e.exit());
    if let (Some(Command::Compare(args)), Some(m)) = (cli.command.as_mut(), matches.subcommand_matches("compare")) {
        args.groups =
            m.get_occurrences::<String>("group").map(|o| o.map(|g| g.cloned().collect()).collect()).unwrap_or_default();
    }
    cli
}

/// Print to stdout; a closed pipe (`plumb … | head`) is not an error worth a panic.
pub fn out(text: &str) {
    use std::io::Write;
    let mut o = std::io::stdout().lock();
    let _ = o.write_all(text.as_bytes()).and_then(|_| o.flush());
}

/// Run a parsed command; returns the process exit code.
pub fn run(command: Command) -> i32 {
    let result = match command {
        // On one of the pool's threads: its parallel loops then start at home (the other
        // core steals their halves) instead of each being handed to the pool and waited
        // for, which costs a wake-up and a sleep per loop.
        Command::Calibrate(a) => rayon::scope(|_| calibrate::run(*a)),
        Command::Inspect(a) => inspect::run(*a),
        Command::Simulate(a) => simulate::run(a),
        Command::Apply(a) => apply::run(a),
        Command::Compare(a) => compare::run(a),
        Command::Export(a) => export::run(a),
        Command::Report(a) => export::run_report(a),
        Command::Record(a) => record::run(a),
        Command::Refit(a) => refit::run(a),
        Command::Noise(a) => noise::run(*a),
        Command::VirtualMti(a) => record::run_virtual_mti(a),
        Command::History(a) => history::history(a),
        Command::Certificate(a) => certificate::run(*a),
        Command::Due(a) => history::due(a),
        Command::Catalogue(a) => history::catalogue(a),
        Command::Field(a) => mag::run_field(a),
    };
    match result {
        Ok(()) => 0,
        Err(f) => {
            eprintln!("plumb: error: {:#}", f.error);
            f.code
        }
    }
}
