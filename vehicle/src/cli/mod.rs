//! The command line of `heli-vehicle`: argument parsing, the subcommand dispatch, the
//! measuring subcommands (`evaluate`, `tune`, `montecarlo`) and the `controllers` list, thin
//! drivers that parse arguments, call [`crate::eval`] and print. Human output goes to stdout,
//! except with `--json`, where stdout carries exactly one JSON document; progress bars go to
//! stderr and only when it is a terminal. The binary's `main.rs` only calls [`main`].

mod controllers;
mod evaluate;
mod montecarlo;
mod tune;

use crate::control::registry::Gains;
use crate::eval::matrix::gains_for;
use anyhow::Context as _;
use clap::{Parser, Subcommand};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal as _;
use std::path::Path;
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
    Evaluate(evaluate::Args),
    /// Tune one controller's free gains on the training set (docs/control.md §8) and write a
    /// gains file
    Tune(tune::Args),
    /// Robustness over randomly perturbed plants and disturbances, on all cores
    Montecarlo(montecarlo::Args),
    /// Fly the autopilot as a MAVLink 2 vehicle over UDP (until SIGINT/SIGTERM)
    Run(crate::run::Args),
    /// List the vehicle parameters (`--markdown`: docs/parameters.md)
    Params(crate::params::doc::Args),
    /// List the controllers, one name a line (`--json`: with index and free gains)
    Controllers(controllers::Args),
}

/// `heli-vehicle`: parse the command line, run the subcommand, map errors to exit codes
/// (0 success, 1 failure, 2 usage by clap).
pub fn main() -> ExitCode {
    if let Some(refused) = heli_diag::cpu::guard("heli-vehicle") {
        return refused;
    }
    let cli = Cli::parse();
    heli_diag::init(&cli.log, heli_diag::LogLevel::Info);
    let result = match cli.command {
        Command::Evaluate(args) => evaluate::run(args),
        Command::Tune(args) => tune::run(args),
        Command::Montecarlo(args) => montecarlo::run(args),
        Command::Run(args) => crate::run::run(args),
        Command::Params(args) => crate::params::doc::print(&args),
        Command::Controllers(args) => controllers::run(&args),
    };
    heli_diag::exit_code("heli-vehicle", result)
}

/// A progress bar on stderr when it is a terminal, else a hidden one (no output at all).
fn progress_bar(len: u64, what: &str) -> ProgressBar {
    if !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(len);
    let style =
        ProgressStyle::with_template("{msg:>12} [{bar:40}] {pos}/{len} ({elapsed}, eta {eta})")
            .map(|s| s.progress_chars("=> "))
            .unwrap_or_else(|_| ProgressStyle::default_bar());
    pb.set_style(style);
    pb.set_message(what.to_string());
    pb
}

/// The gains of a `--gains FILE` option, read once.
fn gains_file(path: Option<&Path>) -> anyhow::Result<Option<Gains>> {
    path.map(|p| {
        Gains::load(p).with_context(
            || "--gains: expected a gains TOML file (as written by `heli-vehicle tune`)",
        )
    })
    .transpose()
}

/// The gains to fly under `profile`: the `--gains` file when given, else the profile's
/// checked-in tuned gains (defaults for a profile without any).
fn gains_under(file: &Option<Gains>, profile: &str) -> Gains {
    file.clone().unwrap_or_else(|| gains_for(profile))
}

/// A file-name-safe form of a name (scenario and profile names come from user files).
fn file_part(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_parts_are_safe() {
        assert_eq!(file_part("mass-double"), "mass-double");
        assert_eq!(file_part("../x y/ζ"), ".._x_y__");
    }
}
