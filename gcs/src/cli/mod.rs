//! The scriptable subcommands: one runner per subcommand over the pure core
//! ([`session::Session`] pumps it on the link). Human output by default, `--json` for scripts;
//! a refusal or a missing answer is an error (exit code 1) saying what happened. The
//! command line itself ([`main`]) is here too, so the binary's `main.rs` only calls it.

pub(crate) mod describe;
pub(crate) mod flight;
pub(crate) mod mission;
pub(crate) mod offline;
pub(crate) mod params;
pub mod session;

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use session::LinkOpts;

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
    Demo(crate::demo::DemoArgs),
    #[command(flatten)]
    Script(Command),
}

/// `heli-gcs`: parse the command line, run the live view or the subcommand, map errors to
/// exit codes (0 success, 1 failure or refusal, 2 usage by clap). Without a subcommand it
/// opens the interactive view.
pub fn main() -> ExitCode {
    if let Some(refused) = heli_diag::cpu::guard("heli-gcs") {
        return refused;
    }
    let args = Cli::parse();
    // The live view owns the terminal: diagnostics there only when asked for (redirect
    // stderr to a file), everywhere else warnings and errors by default.
    let default = match args.command {
        None | Some(Top::Demo(_)) => heli_diag::LogLevel::Off,
        Some(Top::Script(_)) => heli_diag::LogLevel::Warn,
    };
    heli_diag::init(&args.log, default);
    let result = match &args.command {
        None => crate::tui::interactive(&args.link, || None, |_| Ok(())),
        Some(Top::Demo(d)) => crate::demo::run(&args.link, d),
        Some(Top::Script(c)) => run(&args.link, c),
    };
    heli_diag::exit_code("heli-gcs", result)
}

/// What the command line asks for (besides the interactive view).
#[derive(Debug, Clone, clap::Subcommand)]
enum Command {
    /// Print the state of every vehicle heard (or the one --sysid names)
    Status,
    /// Arm the vehicle (it enters HOLD)
    Arm,
    /// Disarm the vehicle (in LAND or STANDBY; --force in any mode)
    Disarm {
        /// Disarm in any mode (rotors stop at once)
        #[arg(long)]
        force: bool,
    },
    /// Change the flight mode: HOLD, TRACK, MISSION or LAND
    Mode {
        /// Mode name
        name: String,
    },
    /// Send an elevation/travel setpoint (the vehicle must be in TRACK)
    Setpoint {
        /// Elevation target ε*, degrees
        #[arg(long, allow_negative_numbers = true)]
        elevation: f64,
        /// Travel target ψ*, degrees (the vehicle takes the equivalent nearest its travel)
        #[arg(long, allow_negative_numbers = true)]
        travel: f64,
    },
    /// Parameters: list, get NAME, set NAME VALUE, save FILE, load FILE
    #[command(subcommand)]
    Param(params::ParamCmd),
    /// Missions: upload FILE, download FILE, clear, start [FILE]
    #[command(subcommand)]
    Mission(mission::MissionCmd),
    /// Print telemetry lines (and STATUSTEXT) for a while
    Watch {
        /// Seconds to watch
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        duration: f64,
        /// Seconds between lines
        #[arg(long, default_value_t = 0.5, allow_negative_numbers = true)]
        every: f64,
    },
    /// Record every frame received into a .tlog file
    Record {
        /// Log file to write
        #[arg(long)]
        out: PathBuf,
        /// Seconds to record
        #[arg(long, default_value_t = 10.0, allow_negative_numbers = true)]
        duration: f64,
    },
    /// Plot a .tlog: angles vs references, errors, rotor forces, control signals
    Plot {
        /// Log to read
        log: PathBuf,
        /// Image to write (.png or .svg)
        #[arg(long)]
        out: PathBuf,
    },
    /// Export a .tlog as CSV (one row per ATTITUDE)
    Export {
        /// Log to read
        log: PathBuf,
        /// CSV file to write
        #[arg(long)]
        csv: PathBuf,
    },
}

/// Run a scriptable subcommand.
fn run(opts: &session::LinkOpts, cmd: &Command) -> anyhow::Result<()> {
    match cmd {
        Command::Plot { log, out } => return offline::plot(opts, log, out),
        Command::Export { log, csv } => return offline::export(opts, log, csv),
        _ => {}
    }
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async {
        match cmd {
            Command::Status => flight::status(opts).await,
            Command::Arm => flight::arm(opts).await,
            Command::Disarm { force } => flight::disarm(opts, *force).await,
            Command::Mode { name } => flight::mode(opts, name).await,
            Command::Setpoint { elevation, travel } => {
                flight::setpoint(opts, *elevation, *travel).await
            }
            Command::Param(p) => params::run(opts, p).await,
            Command::Mission(m) => mission::run(opts, m).await,
            Command::Watch { duration, every } => flight::watch(opts, *duration, *every).await,
            Command::Record { out, duration } => offline::record(opts, out, *duration).await,
            Command::Plot { .. } | Command::Export { .. } => Ok(()),
        }
    })
}
