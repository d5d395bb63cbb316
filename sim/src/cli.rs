//! The command line of `heli-sim`: parses arguments, dispatches to [`crate::replay`] or
//! [`crate::serve`] or lists the built-ins, and maps errors to exit codes (0 ok, 1 error,
//! 2 bad usage). The binary's `main.rs` only calls [`main`].

use std::fs::File;
use std::io::{self, BufReader, BufWriter, Write};
use std::path::PathBuf;
use std::process::ExitCode;

use crate::replay::{self, ReplayOptions};
use crate::{Profile, Scenario};
use anyhow::Context;
use clap::{Parser, Subcommand};

#[derive(Debug, Parser)]
#[command(
    name = "heli-sim",
    version,
    about = "Simulator of a 3-DOF lab helicopter"
)]
struct Cli {
    #[command(flatten)]
    log: heli_diag::LogArgs,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Replay logged rotor commands open loop through the model and print the state.
    ///
    /// Input CSV: header `t,ff,fb` (s, N, N), one row per command, each held until the next
    /// row's t; times strictly increasing, all values finite; blank and `#` lines skipped.
    /// Output CSV on stdout: `t,elevation,pitch,travel,elevation_rate,pitch_rate,travel_rate`
    /// (rad, rad/s), one row at each input row's t with the state BEFORE that row's forces
    /// act (the first row is the initial state), plus a final row at last t + --dt.
    Replay {
        /// Input CSV file (`-` = standard input).
        #[arg(long, value_name = "FILE.csv")]
        inputs: PathBuf,
        /// Built-in profile name (paper, rig) or path to a profile TOML file.
        #[arg(long, value_name = "NAME|PATH", default_value = "paper")]
        profile: String,
        /// Initial angles ε,θ,ψ in rad, at rest (default 0,0,0 under every profile; the rig's
        /// table is --initial=-0.48,0,0).
        #[arg(long, value_name = "ε,θ,ψ", allow_hyphen_values = true, value_parser = parse_angles)]
        initial: Option<[f64; 3]>,
        /// Seed of the sensor noise (used with --measured).
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// How long the last row's forces are held before the final output row, s.
        #[arg(long, default_value_t = 0.01)]
        dt: f64,
        /// Print what the profile's sensors report (quantised/noisy angles; rate columns
        /// empty when the profile has no rate sensors) instead of the true state.
        #[arg(long)]
        measured: bool,
    },
    /// Serve the simulator over a MAVLink HIL link, in lockstep, until killed.
    ///
    /// In: HIL_ACTUATOR_CONTROLS with the lockstep flag (rotor forces, N). Out: WHEEL_DISTANCE
    /// (encoder counts, timestamp, rates where the profile has them). Faults: PARAM_SET of the
    /// SIM_* parameters on the link, or --fault. See docs/hardware.md.
    Serve {
        /// Link: udpin:IP:PORT (the vehicle connects with udpout), udpout:IP:PORT, or
        /// serial:PATH:BAUD.
        #[arg(long, value_name = "ADDR")]
        link: heli_protocol::hil_io::HilEndpoint,
        /// Built-in profile name (paper, rig) or path to a profile TOML file.
        #[arg(long, value_name = "NAME|PATH", default_value = "paper")]
        profile: String,
        /// Built-in scenario name or path: its mass changes and disturbances act on the
        /// plant (its set-points are the vehicle's business).
        #[arg(long, value_name = "NAME|PATH")]
        scenario: Option<String>,
        /// Seed of the sensor noise.
        #[arg(long, default_value_t = 0)]
        seed: u64,
        /// System id to send as (the vehicle's).
        #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=255))]
        sysid: u8,
        /// A fault parameter change at plant time T s, e.g. 2.5:SIM_DROP=4 (repeatable).
        #[arg(long = "fault", value_name = "T:NAME=VALUE")]
        faults: Vec<crate::serve::faults::ScheduledFault>,
    },
    /// List the built-in profiles with their descriptions.
    Profiles,
    /// List the built-in scenarios with their descriptions.
    Scenarios,
}

/// `heli-sim`: parse the command line, run the subcommand, map errors to exit codes.
pub fn main() -> ExitCode {
    if let Some(refused) = heli_diag::cpu::guard("heli-sim") {
        return refused;
    }
    let cli = Cli::parse();
    heli_diag::init(&cli.log, heli_diag::LogLevel::Warn);
    heli_diag::exit_code("heli-sim", run(cli))
}

fn run(cli: Cli) -> anyhow::Result<()> {
    let stdout = io::stdout();
    let mut out = BufWriter::new(stdout.lock());
    match cli.command {
        Command::Replay {
            inputs,
            profile,
            initial,
            seed,
            dt,
            measured,
        } => {
            let mut opts = ReplayOptions::new(Profile::resolve(&profile)?);
            opts.initial = initial.unwrap_or([0.0; 3]);
            opts.seed = seed;
            opts.dt = dt;
            opts.measured = measured;
            if inputs.as_os_str() == "-" {
                replay::replay(io::stdin().lock(), &mut out, &opts)?;
            } else {
                let file = File::open(&inputs)
                    .with_context(|| format!("cannot open --inputs {}", inputs.display()))?;
                replay::replay(BufReader::new(file), &mut out, &opts)
                    .with_context(|| format!("replaying {}", inputs.display()))?;
            }
        }
        Command::Serve {
            link,
            profile,
            scenario,
            seed,
            sysid,
            faults,
        } => {
            let profile = Profile::resolve(&profile)?;
            let (params, disturbances) = match scenario {
                Some(s) => {
                    let s = Scenario::resolve(&s)?;
                    (
                        s.plant_params(&crate::HeliParams::default()),
                        s.disturbances,
                    )
                }
                None => (crate::HeliParams::default(), Vec::new()),
            };
            let opts = crate::serve::ServeOptions {
                params,
                profile,
                disturbances,
                seed,
                faults,
                system_id: sysid,
            };
            let mut port = heli_protocol::hil_io::HilPort::open(
                &link,
                sysid,
                heli_protocol::hil::PLANT_COMPONENT_ID,
            )
            .with_context(|| format!("cannot open --link {link}"))?;
            let local = port
                .local_addr()
                .map(|a| a.to_string())
                .unwrap_or_else(|| link.to_string());
            eprintln!(
                "heli-sim: serving profile {} on {link} ({local}), lockstep",
                opts.profile.name
            );
            let stop = std::sync::atomic::AtomicBool::new(false);
            crate::serve::serve(&mut port, &opts, &stop, |n| eprintln!("heli-sim: {n}"))?;
        }
        Command::Profiles => {
            for name in Profile::builtin_names() {
                writeln!(out, "{name:<12} {}", Profile::builtin(name)?.description)?;
            }
        }
        Command::Scenarios => {
            for name in Scenario::builtin_names() {
                writeln!(out, "{name:<12} {}", Scenario::builtin(name)?.description)?;
            }
        }
    }
    out.flush()?;
    Ok(())
}

/// `ε,θ,ψ` as three finite numbers, rad.
fn parse_angles(s: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = s.split(',').map(str::trim).collect();
    let [e, th, ps] = parts.as_slice() else {
        return Err(format!(
            "expected three comma-separated angles ε,θ,ψ in rad, got `{s}`"
        ));
    };
    let mut v = [0.0; 3];
    for (slot, text) in v.iter_mut().zip([e, th, ps]) {
        *slot = text
            .parse::<f64>()
            .ok()
            .filter(|x| x.is_finite())
            .ok_or_else(|| format!("`{text}` is not a finite angle in rad (in `{s}`)"))?;
    }
    Ok(v)
}
