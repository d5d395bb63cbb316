//! `heli-vehicle tune`: the thin CLI over `crate::eval::tune::tune` (the one tuning
//! procedure every controller gets). Writes a gains file whose header records how it was
//! made (controller, profiles, budget, seed, objective; no date, so reruns are identical).

use super::{gains_file, gains_under, progress_bar};
use crate::control::registry::{ControllerKind, Gains};
use crate::eval::tune::{TuneReport, tune};
use anyhow::Context as _;
use heli_sim::Profile;
use std::io::Write as _;
use std::path::{Path, PathBuf};

/// Prefix of the header lines recording one tuning session each.
pub const RECORD: &str = "# tune: ";

/// Arguments of `tune`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Controller whose free gains are tuned
    #[arg(long, value_name = "C")]
    pub controller: ControllerKind,
    /// Profile(s) the training and validation sets are flown under (repeatable): the objective is
    /// one weighted mean over every profile's training cases
    #[arg(long = "profile", value_name = "P", default_value = "paper")]
    pub profiles: Vec<String>,
    /// Evaluations of the objective to spend (the starting point counts)
    #[arg(long, default_value_t = 200, value_name = "N")]
    pub budget: usize,
    /// Spend this many evaluations per free gain of the controller instead of `--budget`
    /// (the effort rule of scripts/tune-all.sh)
    #[arg(long, value_name = "N")]
    pub budget_per_gain: Option<usize>,
    /// Seed of the search
    #[arg(long, default_value_t = 0, value_name = "S")]
    pub seed: u64,
    /// Starting gains file; its other controllers' gains and `# tune:` records are kept
    /// [default: the first profile's checked-in tuned gains]
    #[arg(long, value_name = "FILE")]
    pub gains: Option<PathBuf>,
    /// Print each training and validation case's cost for the starting and the tuned gains
    #[arg(long)]
    pub explain: bool,
    /// Write the tuned gains here (atomically) [default: stdout]
    #[arg(long, value_name = "FILE")]
    pub out: Option<PathBuf>,
}

/// The record line of one session.
pub fn record(args: &Args, profiles: &[Profile], budget: usize, r: &TuneReport) -> String {
    let names: Vec<&str> = profiles.iter().map(|p| p.name.as_str()).collect();
    format!(
        "{RECORD}controller={} profiles={} budget={} seed={} start={} evaluations={} objective={} initial_objective={} validation={} initial_validation={}",
        args.controller,
        names.join(","),
        budget,
        args.seed,
        r.start,
        r.evaluations,
        r.objective,
        r.initial_objective,
        r.validation.1,
        r.validation.0
    )
}

/// The gains file text: a header (what made it, the records of earlier sessions on other
/// controllers kept from the starting file, this session's record), then the gains.
pub fn file_text(previous: Option<&str>, controller: &str, this: &str, gains: &Gains) -> String {
    let mine = format!("{RECORD}controller={controller} ");
    let mut records: Vec<&str> = previous
        .into_iter()
        .flat_map(str::lines)
        .filter(|l| l.starts_with(RECORD) && !l.starts_with(&mine))
        .collect();
    records.push(this);
    format!(
        "# Gains written by `heli-vehicle tune` (procedure: vehicle/src/eval/tune.rs,\n\
         # docs/evaluation.md). Each record below is one session; rerun it with\n\
         # heli-vehicle tune --controller C --profile P --budget N --seed S --gains <previous file>\n\
         {}\n\n{}",
        records.join("\n"),
        gains.to_toml()
    )
}

/// Write `text` to `path` through a temporary file and a rename, so an interrupted write
/// leaves the old file intact.
fn write_atomically(path: &Path, text: &str) -> anyhow::Result<()> {
    let tmp = path.with_extension("toml.tmp");
    std::fs::write(&tmp, text)
        .with_context(|| format!("--out {}: cannot write {}", path.display(), tmp.display()))?;
    std::fs::rename(&tmp, path)
        .with_context(|| format!("--out {}: cannot replace it", path.display()))
}

/// Run `tune`.
pub fn run(args: Args) -> anyhow::Result<()> {
    anyhow::ensure!(
        args.budget >= 1,
        "--budget {}: accepted at least 1 evaluation",
        args.budget
    );
    let profiles: Vec<Profile> = args
        .profiles
        .iter()
        .map(|p| Profile::resolve(p).with_context(|| format!("--profile {p}")))
        .collect::<anyhow::Result<_>>()?;
    let previous = args
        .gains
        .as_deref()
        .map(|p| std::fs::read_to_string(p).with_context(|| format!("--gains {}", p.display())))
        .transpose()?;
    let mut base = gains_under(&gains_file(args.gains.as_deref())?, &profiles[0].name);
    let budget = match args.budget_per_gain {
        Some(per) => {
            let n = crate::control::registry::tunable(args.controller, &mut base)
                .free_gains()
                .len();
            (per * n).max(1)
        }
        None => args.budget,
    };
    let pb = progress_bar(budget as u64, "evaluations");
    let report = tune(
        args.controller,
        &base,
        &profiles,
        budget,
        args.seed,
        &mut |n, best| {
            pb.set_position(n as u64);
            pb.set_message(format!("J = {best:.4}"));
        },
    )?;
    pb.finish_and_clear();
    let text = file_text(
        previous.as_deref(),
        args.controller.name(),
        &record(&args, &profiles, budget, &report),
        &report.gains,
    );
    match &args.out {
        Some(path) => {
            write_atomically(path, &text)?;
            eprintln!(
                "tuned {} (start: {}): training objective {} -> {}, validation {} -> {}, in {} \
                 evaluations; wrote {}",
                args.controller,
                report.start,
                report.initial_objective,
                report.objective,
                report.validation.0,
                report.validation.1,
                report.evaluations,
                path.display()
            );
        }
        None => {
            let mut out = std::io::stdout().lock();
            out.write_all(text.as_bytes())?;
            out.flush()?;
        }
    }
    for g in &report.free_gains {
        eprintln!("  {} = {}", g.name, g.value);
    }
    if args.explain {
        use crate::eval::tune::{breakdown, training_set, validation_set};
        for (set, cases) in [
            ("training", training_set(&profiles, &base)?),
            ("validation", validation_set(&profiles, &base)?),
        ] {
            let before = breakdown(args.controller, &base, &cases);
            let after = breakdown(args.controller, &report.gains, &cases);
            for ((label, a), (_, b)) in before.iter().zip(&after) {
                eprintln!("  {set:10} {label:28} {a:9.4} -> {b:9.4}");
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn header_keeps_other_controllers_records_and_parses_as_gains() {
        let old = "# tune: controller=pid profiles=paper budget=9\n# tune: controller=it2 profiles=paper budget=1\n[it2]\n";
        let text = file_text(
            Some(old),
            "it2",
            "# tune: controller=it2 budget=2",
            &Gains::default(),
        );
        assert!(text.contains("controller=pid profiles=paper budget=9"));
        assert!(!text.contains("budget=1\n"));
        assert!(text.contains("# tune: controller=it2 budget=2\n"));
        assert_eq!(Gains::from_toml_str(&text).unwrap(), Gains::default());
    }
}
