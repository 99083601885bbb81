//! Offline commands: the source documents' experiments, faster than real
//! time and without ROS (`allan`, `drift`, `inject`, `montecarlo`,
//! `simulate`, `replay`).
//!
//! Each command is a [`clap::Args`] struct and a `run` function in its own
//! module; [`Command`] gathers them as a [`clap::Subcommand`] so the main
//! binary can embed them (`ins_gps_sim drift ...`), and [`run`] executes one
//! with Ctrl-C handling and an exit code. A new command adds a module and a
//! variant here.
//!
//! Shared infrastructure: [`common`] (configuration options identical to the
//! node's: `--imu-preset`, `--imu-sdf`, `--params-file`, `-p`, `--seed`;
//! output directory; errors; a deterministic parallel map), [`progress`]
//! (stderr progress and the Ctrl-C flag), [`table`] (terminal tables),
//! [`csvio`] (CSV out, IMU CSV in with file:line errors), and
//! [`crate::plot`] (PNG figures).
//!
//! Outputs go to `--out DIR`, by default `./ins_gps_sim_out/<command>/`.
//! Exit codes: 0 success, 1 failure while running, 2 bad input (file, line
//! and reason printed), 130 interrupted.

pub mod allan;
pub mod common;
pub mod csvio;
pub mod drift;
pub mod inject;
pub mod kfgins;
pub mod montecarlo;
pub mod progress;
pub mod replay;
pub mod simulate;
pub mod table;
pub mod theory;

use std::process::ExitCode;

use clap::Subcommand;

pub use common::{CliError, CommonArgs};

/// The offline subcommands.
// `replay`'s options are the largest variant; the value is parsed once per run.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand, Debug, Clone)]
pub enum Command {
    /// Allan deviation of a simulated static IMU record or a CSV of real
    /// samples: fitted random walk, bias instability and rate random walk
    /// beside the configured values (seed 001, Fig. 7).
    Allan(allan::AllanArgs),
    /// Dead-reckoning drift by IMU grade without GPS: full 3D strapdown (or
    /// seed 000's 1D model) over several seeds, beside the closed forms.
    Drift(drift::DriftArgs),
    /// Seed 001's error injection: a 250 s flight through the INS/GPS EKF,
    /// normal / injected bias / injected white noise, with and without GPS.
    Inject(inject::InjectArgs),
    /// Filter consistency over N seeded runs of a scenario (jamming windows
    /// allowed): average NEES / NIS with 95 % chi-square bands, error
    /// envelopes against the filter's 3 sigma.
    Montecarlo(montecarlo::MonteCarloArgs),
    /// Simulate a scenario and write it in the KF-GINS text formats (IMU
    /// increments, GNSS, truth, options file).
    Simulate(simulate::SimulateArgs),
    /// Run the navigation filter on data in the KF-GINS formats; write the
    /// solution in KF-GINS's result format; errors against a truth file.
    Replay(replay::ReplayArgs),
}

impl Command {
    /// The subcommand's name.
    pub fn name(&self) -> &'static str {
        match self {
            Command::Allan(_) => "allan",
            Command::Drift(_) => "drift",
            Command::Inject(_) => "inject",
            Command::Montecarlo(_) => "montecarlo",
            Command::Simulate(_) => "simulate",
            Command::Replay(_) => "replay",
        }
    }
}

/// Run one command: installs the Ctrl-C flag, runs, prints the error (if
/// any) on stderr and maps it to the exit code.
pub fn run(cmd: Command) -> ExitCode {
    progress::install_ctrlc();
    let name = cmd.name();
    let result = match &cmd {
        Command::Allan(a) => allan::run(a).map(|_| ()),
        Command::Drift(a) => drift::run(a).map(|_| ()),
        Command::Inject(a) => inject::run(a).map(|_| ()),
        Command::Montecarlo(a) => montecarlo::run(a).map(|_| ()),
        Command::Simulate(a) => simulate::run(a).map(|_| ()),
        Command::Replay(a) => replay::run(a).map(|_| ()),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            common::warn(&format!("ins_gps_sim {name}: error: {e}"));
            ExitCode::from(e.exit_code())
        }
    }
}
