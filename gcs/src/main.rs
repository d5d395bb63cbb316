//! `heli-gcs`: the ground-station binary. Thin: parse the command line, dispatch, map errors
//! to exit codes (0 success, 1 failure or refusal, 2 usage by clap). Without a subcommand
//! it opens the interactive view.

use std::process::ExitCode;

use clap::{Parser, Subcommand};
use heli_gcs::cli::{self, session::LinkOpts};

/// Terminal ground station of the 3-DOF helicopter. Without a subcommand: the live view.
#[derive(Debug, Parser)]
#[command(name = "heli-gcs", version, about)]
struct Cli {
    #[command(flatten)]
    link: LinkOpts,
    #[command(flatten)]
    log: heli_diag::LogArgs,
    #[command(subcommand)]
    command: Option<Top>,
}

#[derive(Debug, Subcommand)]
enum Top {
    /// Start a simulated vehicle on loopback and open the live view on it
    Demo(heli_gcs::demo::DemoArgs),
    #[command(flatten)]
    Script(cli::Command),
}

fn main() -> ExitCode {
    let args = Cli::parse();
    // The live view owns the terminal: diagnostics there only when asked for (redirect
    // stderr to a file), everywhere else warnings and errors by default.
    let default = match args.command {
        None | Some(Top::Demo(_)) => heli_diag::LogLevel::Off,
        Some(Top::Script(_)) => heli_diag::LogLevel::Warn,
    };
    heli_diag::init(&args.log, default);
    let result = match &args.command {
        None => heli_gcs::tui::interactive(&args.link, || None, |_| Ok(())),
        Some(Top::Demo(d)) => heli_gcs::demo::run(&args.link, d),
        Some(Top::Script(c)) => cli::run(&args.link, c),
    };
    heli_diag::exit_code("heli-gcs", result)
}
