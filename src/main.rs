//! `ins_gps_sim`: with no subcommand (or `node`) runs the ROS 2 node; offline
//! commands are subcommands. Thin: parse the command line, build the
//! configuration, hand over.
//!
//! The ROS 2 arguments (`--ros-args ... [--]`, `--params-file`, and our
//! shorthands `--preset`, `--imu-sdf`, `--seed`, `--scenario`) are taken out
//! first by [`LaunchArgs::parse`]; clap parses what is left (subcommands and
//! their options), so ROS arguments may stand anywhere on the line.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

use ins_gps_sim::config::args::{build_config, LaunchArgs};

const NODE_ARGS_HELP: &str = "\
Node arguments (any position):
  --params-file FILE      ROS 2 parameters file (ins_gps_sim: ros__parameters: {...}); may repeat
  --preset NAME           IMU preset (x500, consumer, tactical, navigation, adis16495, ideal) = -p imu_preset:=NAME
  --imu-sdf FILE          IMU noise from an SDF <sensor type=\"imu\"> block  = -p imu_sdf:=FILE
  --scenario NAME         built-in scenario                                 = -p scenario:=NAME
  --seed N                seed of all random streams                        = -p seed:=N
  --ros-args [--params-file FILE] [-p NAME:=VALUE] [-r __node:=NAME] [-r __ns:=/NS]
             [-r FROM:=TO] [--log-level LEVEL] [--]
Environment: ROS_DOMAIN_ID, ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST (or ROS_LOCALHOST_ONLY=1),
RUST_LOG (LEVEL or TARGET=LEVEL, comma-separated, e.g. info,rustdds=debug; default info),
NO_COLOR (no colour even on a terminal). --log-level takes debug, info, warn, error, fatal, unset.
A bad value of an option or variable stops with exit status 2.";

#[derive(Parser, Debug)]
#[command(
    name = "ins_gps_sim",
    version,
    about = "Noisy IMU/GPS simulation with run-time GPS noise and jamming, as a ROS 2 node",
    after_help = NODE_ARGS_HELP
)]
struct Cli {
    #[command(subcommand)]
    command: Option<Command>,
}

// Parsed once at start-up and matched away at once: boxing the large variant
// would buy nothing.
#[allow(clippy::large_enum_variant)]
#[derive(Subcommand, Debug)]
enum Command {
    /// Run the ROS 2 node (also what runs without a subcommand).
    #[command(after_help = NODE_ARGS_HELP)]
    Node,
    /// Offline experiments (no ROS): see `ins_gps_sim <command> --help`.
    #[command(flatten)]
    Offline(ins_gps_sim::cli::Command),
}

/// The offline commands take their own options (`--params-file`, `--seed`,
/// `--imu-preset`, ...) through clap, so when the first argument names one of
/// them the command line goes to clap whole, without the ROS argument pass.
fn offline_command(args: &[String]) -> Option<ins_gps_sim::cli::Command> {
    use clap::CommandFactory;
    let first = args.first()?;
    let known = Cli::command().get_subcommands().any(|c| c.get_name() == first && first != "node");
    if !known {
        return None;
    }
    let cli = Cli::parse_from(std::iter::once("ins_gps_sim".to_string()).chain(args.iter().cloned()));
    match cli.command {
        Some(Command::Offline(c)) => Some(c),
        _ => None,
    }
}

/// The log filter from `RUST_LOG` or `--log-level`, refused when malformed
/// (see `ins_gps_sim::logging`).
fn init_logging(launch: &LaunchArgs) -> Result<(), String> {
    // An empty RUST_LOG counts as unset.
    let rust_log = std::env::var("RUST_LOG").ok().filter(|s| !s.trim().is_empty());
    let directives = ins_gps_sim::logging::filter_directives(rust_log.as_deref(), launch.log_level())?;
    ins_gps_sim::logging::init(&directives);
    Ok(())
}

#[cfg(feature = "ros")]
fn run_node(launch: &LaunchArgs, cfg: ins_gps_sim::config::SimConfig) -> ExitCode {
    let id = ins_gps_sim::ros::NodeIdentity {
        namespace: launch.node.namespace.clone(),
        name: launch.node.name.clone(),
        remaps: launch.remaps.clone(),
    };
    match ins_gps_sim::ros::run(cfg, id) {
        Ok(()) => ExitCode::SUCCESS,
        // A bad ROS_DOMAIN_ID or discovery range is bad input, like a bad option.
        Err(e @ ins_gps_sim::ros::NodeError::Env(_)) => {
            eprintln!("ins_gps_sim: {e}");
            ExitCode::from(2)
        }
        Err(e) => {
            eprintln!("ins_gps_sim: {e}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(not(feature = "ros"))]
fn run_node(_launch: &LaunchArgs, _cfg: ins_gps_sim::config::SimConfig) -> ExitCode {
    eprintln!("ins_gps_sim: this binary was built without the `ros` feature; the node is not available");
    ExitCode::from(2)
}

fn main() -> ExitCode {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(cmd) = offline_command(&args) {
        return ins_gps_sim::cli::run(cmd);
    }
    let launch = match LaunchArgs::parse(args) {
        Ok(l) => l,
        Err(e) => {
            eprintln!("ins_gps_sim: {e}");
            return ExitCode::from(2);
        }
    };
    let cli = Cli::parse_from(std::iter::once("ins_gps_sim".to_string()).chain(launch.rest.iter().cloned()));
    if let Err(e) = init_logging(&launch) {
        eprintln!("ins_gps_sim: {e}");
        return ExitCode::from(2);
    }
    // A malformed params or SDF file stops here, with file, element and reason.
    let cfg = match build_config(&launch) {
        Ok(c) => c,
        Err(e) => {
            eprintln!("ins_gps_sim: {e}");
            return ExitCode::from(2);
        }
    };
    match cli.command {
        None | Some(Command::Node) => run_node(&launch, cfg),
        Some(Command::Offline(c)) => ins_gps_sim::cli::run(c),
    }
}
