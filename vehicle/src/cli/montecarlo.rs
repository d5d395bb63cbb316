//! `heli-vehicle montecarlo`: robustness over randomly perturbed plants and random step
//! disturbances (distribution: `crate::eval::montecarlo`), on all cores,
//! deterministic per seed.

use super::{file_part, gains_file, gains_under, progress_bar};
use crate::control::registry::ControllerKind;
use crate::eval::montecarlo::{MonteCarlo, render};
use crate::eval::{plot, series};
use anyhow::Context as _;
use heli_sim::{HeliParams, Profile, Scenario};
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `montecarlo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Number of random draws; every controller flies each
    #[arg(long, value_name = "N", required_unless_present = "draw")]
    pub runs: Option<usize>,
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
    /// Fly only draw N of the seed (whatever its feasibility) with each controller and print
    /// its `--draws` line; with `--out`, also its CSV time series and PNG figures
    #[arg(long, value_name = "N", conflicts_with_all = ["draws", "json"])]
    pub draw: Option<usize>,
    /// With `--draw`: write `draw<N>_<profile>_<controller>.csv`, `.png` and `_weights.png`
    /// into this directory
    #[arg(long, value_name = "DIR", requires = "draw")]
    pub out: Option<PathBuf>,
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
        // One draw alone: the runs before it are not flown (a draw depends only on its index).
        runs: args
            .draw
            .map_or(args.runs.unwrap_or(0), |i| i.saturating_add(1)),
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
    if let Some(index) = args.draw {
        return fly_one(&mc, index, args.out.as_deref());
    }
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

/// `--draw N [--out DIR]`: one draw, every controller asked, its line and its series.
fn fly_one(mc: &MonteCarlo, index: usize, out: Option<&Path>) -> anyhow::Result<()> {
    if let Some(dir) = out {
        std::fs::create_dir_all(dir)
            .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    }
    let mut stdout = std::io::stdout().lock();
    for &c in &mc.controllers {
        let (feasibility, r) = mc
            .fly_draw(index, c)
            .with_context(|| format!("draw {index} with {c}"))?;
        let line = mc.flown_draw(c, index, &r.metrics, &feasibility);
        writeln!(stdout, "{}", serde_json::to_string(&line)?)?;
        let Some(dir) = out else { continue };
        let stem = format!(
            "draw{index}_{}_{}",
            file_part(&mc.profile.name),
            file_part(c.name())
        );
        let csv = dir.join(format!("{stem}.csv"));
        let mut w = std::io::BufWriter::new(
            std::fs::File::create(&csv).with_context(|| format!("creating {}", csv.display()))?,
        );
        series::write_csv(&mut w, &r.samples)
            .and_then(|()| w.flush())
            .with_context(|| format!("writing {}", csv.display()))?;
        let title = format!(
            "draw {index} (seed {}) · {} · {c}",
            mc.seed, mc.profile.name
        );
        plot::run_figure(&dir.join(format!("{stem}.png")), &title, &r.samples)?;
        plot::weights_figure(
            &dir.join(format!("{stem}_weights.png")),
            &format!("{title}: adapted weights"),
            &r.samples,
            r.weight_axes,
        )?;
    }
    stdout.flush()?;
    Ok(())
}
