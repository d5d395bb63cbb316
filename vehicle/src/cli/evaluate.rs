//! `heli-vehicle evaluate`: fly the scenario × profile × controller matrix and print the
//! Table 3-style comparison; optionally write per-run CSV time series and Figures 4–8-style
//! PNGs.

use super::{file_part, gains_file, gains_under, progress_bar};
use crate::control::registry::ControllerKind;
use crate::eval::matrix::{Cell, Matrix};
use crate::eval::run::ReferenceKind;
use crate::eval::{plot, series, table};
use anyhow::Context as _;
use heli_sim::{Profile, Scenario};
use rayon::prelude::*;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Arguments of `evaluate`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Scenario: a built-in name (nominal, mass-double, mass-half, disturbance) or a TOML
    /// file; repeat for several [default: the paper's four tests]
    #[arg(long = "scenario", value_name = "S")]
    pub scenarios: Vec<String>,
    /// Controller to fly; repeat for several [default: every registered controller]
    #[arg(long = "controller", value_name = "C")]
    pub controllers: Vec<ControllerKind>,
    /// Profile: a built-in name (paper, rig) or a TOML file; repeat for several
    /// [default: paper and rig]
    #[arg(long = "profile", value_name = "P")]
    pub profiles: Vec<String>,
    /// Gains file for every profile [default: each profile's checked-in tuned gains]
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Write per-run CSV time series and PNG figures into this directory
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print one JSON object {"rows": [...]} on stdout instead of the table
    #[arg(long)]
    pub json: bool,
    /// Reference flown: `paper` (the paper's ω_n filter, unlimited: the reproduction, listed
    /// under the profile's name) or `flight` (acceleration and jerk limited to what the
    /// profile allows, as the vehicle flies it: listed as `<profile>+flight`); repeat for both
    /// [default: both]
    #[arg(long = "reference", value_name = "R", value_parser = ["paper", "flight"])]
    pub references: Vec<String>,
    /// Sensor-noise seed (the same for every run)
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub seed: u64,
}

/// Build the matrix the arguments ask for.
pub fn matrix(args: &Args) -> anyhow::Result<Matrix> {
    let mut m = Matrix::paper()?;
    if !args.scenarios.is_empty() {
        m.scenarios = args
            .scenarios
            .iter()
            .map(|s| Scenario::resolve(s).with_context(|| format!("--scenario {s}")))
            .collect::<anyhow::Result<_>>()?;
    }
    let file = gains_file(args.gains.as_deref())?;
    let names: Vec<String> = if args.profiles.is_empty() {
        vec!["paper".into(), "rig".into()]
    } else {
        args.profiles.clone()
    };
    let kinds: Vec<ReferenceKind> = if args.references.is_empty() {
        ReferenceKind::BOTH.to_vec()
    } else {
        let mut k: Vec<ReferenceKind> = Vec::new();
        for r in &args.references {
            let kind = ReferenceKind::parse(r).with_context(|| format!("--reference {r}"))?;
            if !k.contains(&kind) {
                k.push(kind);
            }
        }
        k
    };
    m.profiles = Vec::new();
    for p in &names {
        let profile = Profile::resolve(p).with_context(|| format!("--profile {p}"))?;
        let gains = gains_under(&file, &profile.name);
        for kind in &kinds {
            let mut labelled = profile.clone();
            labelled.name = kind.label(&profile.name);
            m.profiles.push((labelled, kind.apply(&gains)));
        }
    }
    if !args.controllers.is_empty() {
        m.controllers = dedup(&args.controllers);
    }
    m.seed = args.seed;
    m.record = args.out.is_some();
    Ok(m)
}

fn dedup<T: PartialEq + Clone>(names: &[T]) -> Vec<T> {
    let mut out: Vec<T> = Vec::new();
    for n in names {
        if !out.contains(n) {
            out.push(n.clone());
        }
    }
    out
}

/// Run `evaluate`.
pub fn run(args: Args) -> anyhow::Result<()> {
    let m = matrix(&args)?;
    m.validate()?;
    let pb = progress_bar(m.len() as u64, "runs");
    let cells = m.run(&|| pb.inc(1))?;
    pb.finish_and_clear();
    let rows = table::rows(&cells);
    let mut stdout = std::io::stdout().lock();
    if let Some(dir) = &args.out {
        let files = write_outputs(dir, &cells, &rows)?;
        let note = format!("wrote {files} files to {}", dir.display());
        if args.json {
            eprintln!("{note}");
        } else {
            writeln!(stdout, "{note}\n")?;
        }
    }
    if args.json {
        writeln!(stdout, "{}", table::to_json(&rows)?)?;
    } else {
        write!(stdout, "{}", table::render(&rows))?;
        writeln!(
            stdout,
            "\nReferences: <profile> = the paper's (ω_n filter, unlimited); <profile>+flight = \
             acceleration and jerk limited to what the profile allows (what the vehicle flies)."
        )?;
    }
    stdout.flush()?;
    Ok(())
}

/// One file to produce from the recorded cells.
enum Job<'a> {
    Csv(&'a Cell),
    Figure(&'a Cell),
    Weights(&'a Cell),
    Comparison(Vec<&'a Cell>),
}

/// Write every run's CSV and figures, the comparison figure of each scenario × profile
/// and the table as text and JSON. Returns the number of files written.
pub fn write_outputs(dir: &Path, cells: &[Cell], rows: &[table::Row]) -> anyhow::Result<usize> {
    std::fs::create_dir_all(dir)
        .with_context(|| format!("--out {}: cannot create the directory", dir.display()))?;
    let mut jobs: Vec<Job> = Vec::new();
    for c in cells {
        jobs.extend([Job::Csv(c), Job::Figure(c), Job::Weights(c)]);
    }
    let mut groups: Vec<Vec<&Cell>> = Vec::new();
    for c in cells {
        match groups
            .iter_mut()
            .find(|g| g[0].scenario == c.scenario && g[0].profile == c.profile)
        {
            Some(g) => g.push(c),
            None => groups.push(vec![c]),
        }
    }
    jobs.extend(groups.into_iter().map(Job::Comparison));
    let pb = progress_bar(jobs.len() as u64, "files");
    let written: Vec<usize> = jobs
        .par_iter()
        .map(|job| {
            let n = write_job(dir, job)?;
            pb.inc(1);
            Ok(n)
        })
        .collect::<anyhow::Result<_>>()?;
    pb.finish_and_clear();
    let text = dir.join("table.txt");
    std::fs::write(&text, table::render(rows))
        .with_context(|| format!("writing {}", text.display()))?;
    let json = dir.join("table.json");
    std::fs::write(&json, table::to_json(rows)? + "\n")
        .with_context(|| format!("writing {}", json.display()))?;
    Ok(written.iter().sum::<usize>() + 2)
}

fn stem(c: &Cell) -> String {
    format!(
        "{}_{}_{}",
        file_part(&c.scenario),
        file_part(&c.profile),
        file_part(c.controller.name())
    )
}

fn write_job(dir: &Path, job: &Job) -> anyhow::Result<usize> {
    match job {
        Job::Csv(c) => {
            let path = dir.join(format!("{}.csv", stem(c)));
            let file = std::fs::File::create(&path)
                .with_context(|| format!("creating {}", path.display()))?;
            let mut w = std::io::BufWriter::new(file);
            series::write_csv(&mut w, &c.result.samples)
                .with_context(|| format!("writing {}", path.display()))?;
            w.flush()
                .with_context(|| format!("writing {}", path.display()))?;
            Ok(1)
        }
        Job::Figure(c) => {
            let path = dir.join(format!("{}.png", stem(c)));
            let title = format!("{} · {} · {}", c.scenario, c.profile, c.controller);
            plot::run_figure(&path, &title, &c.result.samples)?;
            Ok(1)
        }
        Job::Weights(c) => {
            let path = dir.join(format!("{}_weights.png", stem(c)));
            let title = format!(
                "{} · {} · {}: adapted weights",
                c.scenario, c.profile, c.controller
            );
            Ok(usize::from(plot::weights_figure(
                &path,
                &title,
                &c.result.samples,
                c.result.weight_axes,
            )?))
        }
        Job::Comparison(group) => {
            let (s, p) = (&group[0].scenario, &group[0].profile);
            let path = dir.join(format!("comparison_{}_{}.png", file_part(s), file_part(p)));
            let runs: Vec<(&str, &[_])> = group
                .iter()
                .map(|c| (c.controller.name(), c.result.samples.as_slice()))
                .collect();
            plot::comparison_figure(&path, &format!("{s} · {p}: all controllers"), &runs)?;
            Ok(1)
        }
    }
}
