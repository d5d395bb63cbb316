//! `heli-vehicle`: the vehicle binary. Thin: parse the command line, dispatch to a
//! subcommand module, map errors to exit codes (0 success, 1 failure, 2 usage by clap).

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

/// The 3-DOF helicopter's vehicle side: autopilot and measuring tools.
#[derive(Debug, Parser)]
#[command(name = "heli-vehicle", version, about)]
struct Cli {
    #[command(flatten)]
    log: heli_diag::LogArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly scenarios × profiles × controllers and print the paper's Table 3 comparison
    Evaluate(cli::evaluate::Args),
    /// Tune one controller's free gains on the nominal scenario and write a gains file
    Tune(cli::tune::Args),
    /// Robustness over randomly perturbed plants and disturbances, on all cores
    Montecarlo(cli::montecarlo::Args),
    /// Fly the autopilot as a MAVLink 2 vehicle over UDP (until SIGINT/SIGTERM)
    Run(heli_vehicle::run::Args),
    /// List the vehicle parameters (`--markdown`: docs/parameters.md)
    Params(heli_vehicle::params::doc::Args),
    /// List the controllers, one name a line (`--json`: with index and free gains)
    Controllers(cli::controllers::Args),
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    heli_diag::init(&cli.log, heli_diag::LogLevel::Info);
    let result = match cli.command {
        Command::Evaluate(args) => cli::evaluate::run(args),
        Command::Tune(args) => cli::tune::run(args),
        Command::Montecarlo(args) => cli::montecarlo::run(args),
        Command::Run(args) => heli_vehicle::run::run(args),
        Command::Params(args) => heli_vehicle::params::doc::print(&args),
        Command::Controllers(args) => cli::controllers::run(&args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("heli-vehicle: error: {e:#}");
            ExitCode::FAILURE
        }
    }
}
