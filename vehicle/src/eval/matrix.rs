//! The evaluation matrix: every chosen scenario × profile × controller flown once, in
//! parallel, with results in a fixed order that does not depend on the number of threads.
//!
//! Every controller of one scenario × profile cell sees the same sensor-noise seed, so the
//! controllers are compared on identical conditions. Gains belong to a profile (the rig's
//! rotor limits call for other gains than the paper's idealised plant) and stay frozen
//! across scenarios.

use super::run::{RunResult, RunSpec, run};
use crate::control::registry::{self, ControllerKind, Gains};
use heli_sim::{Profile, Scenario};
use rayon::prelude::*;

/// What to fly.
#[derive(Debug, Clone)]
pub struct Matrix {
    /// Scenarios, in table order.
    pub scenarios: Vec<Scenario>,
    /// Profiles, in table order, each with the gains flown under it.
    pub profiles: Vec<(Profile, Gains)>,
    /// Controllers, in table order.
    pub controllers: Vec<ControllerKind>,
    /// Sensor-noise seed, the same for every cell.
    pub seed: u64,
    /// Keep the per-tick time series (for CSV files and plots).
    pub record: bool,
}

/// One flown cell of the matrix.
#[derive(Debug, Clone)]
pub struct Cell {
    /// Scenario name.
    pub scenario: String,
    /// Profile name.
    pub profile: String,
    /// The controller flown.
    pub controller: ControllerKind,
    /// What the run produced.
    pub result: RunResult,
}

/// The gains flown under a profile: its checked-in tuned gains (`Gains::tuned`), or the
/// defaults for a profile that has none.
pub fn gains_for(profile: &str) -> Gains {
    Gains::tuned(profile).unwrap_or_default()
}

impl Matrix {
    /// The default matrix: the paper's four scenarios × every registered controller × the
    /// `paper` and `rig` profiles, each with its checked-in tuned gains.
    pub fn paper() -> anyhow::Result<Self> {
        let with_gains = |name: &str| -> anyhow::Result<(Profile, Gains)> {
            Ok((Profile::builtin(name)?, gains_for(name)))
        };
        Ok(Self {
            scenarios: Scenario::paper(),
            profiles: vec![with_gains("paper")?, with_gains("rig")?],
            controllers: ControllerKind::ALL.to_vec(),
            seed: 0,
            record: false,
        })
    }

    /// Number of runs.
    pub fn len(&self) -> usize {
        self.scenarios.len() * self.profiles.len() * self.controllers.len()
    }

    /// True when there is nothing to fly.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Check that every controller builds with the gains, before spending time on runs.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            !self.is_empty(),
            "nothing to evaluate: {} scenario(s) × {} profile(s) × {} controller(s)",
            self.scenarios.len(),
            self.profiles.len(),
            self.controllers.len()
        );
        for c in &self.controllers {
            for (p, g) in &self.profiles {
                registry::build(*c, g)
                    .map_err(|e| anyhow::anyhow!("{e} (gains of profile {})", p.name))?;
            }
        }
        Ok(())
    }

    /// Fly every cell (scenario-major, then profile, then controller). `progress` is called
    /// once per finished run, from whichever thread finished it.
    pub fn run(&self, progress: &(dyn Fn() + Sync)) -> anyhow::Result<Vec<Cell>> {
        self.validate()?;
        let mut jobs = Vec::with_capacity(self.len());
        for s in &self.scenarios {
            for (p, g) in &self.profiles {
                for c in &self.controllers {
                    jobs.push((s, p, g, *c));
                }
            }
        }
        // An indexed parallel iterator collects in input order: the thread count cannot
        // change the order or (each run being deterministic) the values.
        jobs.par_iter()
            .map(|&(scenario, profile, gains, controller)| {
                let mut spec = RunSpec::new(scenario, profile, controller, gains);
                spec.seed = self.seed;
                spec.record = self.record;
                let result = run(&spec).map_err(|e| {
                    e.context(format!(
                        "run {} / {} / {controller}",
                        scenario.name, profile.name
                    ))
                })?;
                progress();
                Ok(Cell {
                    scenario: scenario.name.clone(),
                    profile: profile.name.clone(),
                    controller,
                    result,
                })
            })
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tiny() -> Scenario {
        let mut s = Scenario::builtin("nominal").unwrap();
        s.duration = 0.5;
        s
    }

    #[test]
    fn order_and_values_do_not_depend_on_threads() {
        let mut m = Matrix::paper().unwrap();
        m.scenarios = vec![tiny()];
        let [one, two] = super::super::one_and_two_threads();
        let a = one.install(|| m.run(&|| {})).unwrap();
        let b = two.install(|| m.run(&|| {})).unwrap();
        assert_eq!(a.len(), m.len());
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(
                (&x.scenario, &x.profile, &x.controller),
                (&y.scenario, &y.profile, &y.controller)
            );
            assert_eq!(x.result, y.result);
        }
        assert_eq!(a[0].controller, ControllerKind::ALL[0]);
        assert_eq!(a[0].profile, "paper");
    }
}
