//! `heli-vehicle montecarlo`: robustness over randomly perturbed plants and random step
//! disturbances (distribution: `crate::eval::montecarlo`), on all cores,
//! deterministic per seed.

use super::{gains_file, gains_under, progress_bar};
use crate::control::registry::ControllerKind;
use crate::eval::montecarlo::{MonteCarlo, render};
use anyhow::Context as _;
use heli_sim::{HeliParams, Profile, Scenario};
use std::io::Write as _;
use std::path::PathBuf;

/// Arguments of `montecarlo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of random draws; every controller flies each
    #[arg(long, value_name = "N")]
    pub runs: usize,
    /// Seed of the draws (run i depends only on the seed and i)
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
    /// Relative half-width F of the uniform perturbation of masses, lengths and inertias
    /// (0 ≤ F < 1)
    #[arg(long, default_value_t = 0.2, value_name = "F")]
    pub spread: f64,
    /// Largest magnitude A of the random persistent acceleration steps on each axis,
    /// rad/s² (0 = none)
    #[arg(long, default_value_t = 1.0, value_name = "A")]
    pub disturbance: f64,
    /// Controller to fly; repeat for several [default: every registered controller]
    #[arg(long = "controller", value_name = "C")]
    pub controllers: Vec<ControllerKind>,
    /// Profile: a built-in name (paper, rig) or a TOML file
    #[arg(long, default_value = "paper", value_name = "P")]
    pub profile: String,
    /// Scenario every draw perturbs: a built-in name or a TOML file
    #[arg(long, default_value = "nominal", value_name = "S")]
    pub scenario: String,
    /// Gains file [default: the profile's checked-in tuned gains]
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Print the report as one JSON object instead of the table
    #[arg(long)]
    pub json: bool,
    /// Instead of the report, print every flown (feasible) draw of every controller as JSON
    /// lines: the draw's parameter factors, disturbances, outcome and end errors
    #[arg(long)]
    pub draws: bool,
}

/// Build the study the arguments ask for.
pub fn study(args: &Args) -> anyhow::Result<MonteCarlo> {
    let profile =
        Profile::resolve(&args.profile).with_context(|| format!("--profile {}", args.profile))?;
    let scenario = Scenario::resolve(&args.scenario)
        .with_context(|| format!("--scenario {}", args.scenario))?;
    let gains = gains_under(&gains_file(args.gains.as_deref())?, &profile.name);
    let mut controllers: Vec<ControllerKind> = Vec::new();
    let asked: Vec<ControllerKind> = if args.controllers.is_empty() {
        ControllerKind::ALL.to_vec()
    } else {
        args.controllers.clone()
    };
    for c in asked {
        if !controllers.contains(&c) {
            controllers.push(c);
        }
    }
    let mc = MonteCarlo {
        runs: args.runs,
        seed: args.seed,
        spread: args.spread,
        disturbance: args.disturbance,
        controllers,
        scenario,
        profile,
        gains,
        nominal: HeliParams::default(),
    };
    mc.validate()?;
    Ok(mc)
}

/// Run `montecarlo`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let mc = study(&args)?;
    let pb = progress_bar((mc.runs * mc.controllers.len()) as u64, "runs");
    let mut stdout = std::io::stdout().lock();
    if args.draws {
        let flown = mc.fly(&|| pb.inc(1))?;
        pb.finish_and_clear();
        for f in mc.flown_draws(&flown) {
            writeln!(stdout, "{}", serde_json::to_string(&f)?)?;
        }
        stdout.flush()?;
        return Ok(());
    }
    let report = mc.run(&|| pb.inc(1))?;
    pb.finish_and_clear();
    if args.json {
        writeln!(stdout, "{}", serde_json::to_string(&report)?)?;
    } else {
        write!(stdout, "{}", render(&report))?;
    }
    stdout.flush()?;
    Ok(())
}
