//! Monte Carlo robustness study: many runs of one scenario, each on a randomly perturbed
//! plant with random step disturbances, summarised per controller as the share of stable
//! runs and percentiles of ζ_e and ζ_c (eq. 31).
//!
//! The draw of run `i` depends only on (`seed`, `i`): a ChaCha8 generator keyed by the
//! seed on stream `i`. Every controller flies the same draws (a paired comparison), and the
//! results are identical whatever the number of runs before it or of threads.
//!
//! Distribution of one draw, in this order:
//! - each of M_h, M_w, L_a, L_w, L_h, J_ε, J_θ, J_ψ times an independent factor uniform in
//!   [1 − F, 1 + F] (F = `spread`); g is not perturbed. The scenario's own mass/inertia
//!   factors then apply on top. With F = 0.2 the gravity torque G = g (M_h L_a − M_w L_w)
//!   can change sign (M_h L_a > M_w L_w): such a draw needs net downward thrust to hover.
//! - for travel, elevation and pitch, in that order (the paper's order of disturbances):
//!   one persistent step of angular acceleration with onset uniform in [0.1 d, 0.5 d]
//!   (d = scenario duration, so 1–5 s for 10 s runs, covering the paper's 2, 3, 4 s) and
//!   magnitude uniform in [−A, A] rad/s² (A = `disturbance`, default 1 rad/s², the paper's
//!   size); none when A = 0. They are added to the scenario's own disturbances.
//! - a sensor-noise seed (matters for profiles with noise only).
//!
//! Every draw is classified before it is flown (`eval::trim`): a draw whose trim at a
//! set-point needs v1 below a margin, rotor forces or control signals beyond 90 % of their
//! limits, or a pitch beyond 90 % of the envelope, or whose rotors cannot lift it off the
//! table it starts on, is **infeasible**: no controller can fly it, so it is not flown and not
//! counted against any. Every feasible draw flown ends in one [`Outcome`]: converged, offset,
//! envelope exceeded and recovered, or diverged.

use super::metrics::{Metrics, Outcome};
use super::run::{RunResult, RunSpec, gains_for_profile, run, run_lanes};
use super::trim::{Envelope, Infeasible, Margins, ReferenceDemand, feasibility, reference_pitch};
use crate::control::registry::{self, ControllerKind, Gains};
use heli_sim::{
    Axis, Disturbance, DisturbanceKind, HeliParams, LANES, LaneTally, Profile, Scenario,
};
use rand::{Rng, RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use serde::Serialize;

/// Largest accepted number of runs (bounds memory and time of one invocation).
pub const MAX_RUNS: usize = 1_000_000;

/// What to fly.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// Number of random draws; every controller flies each.
    pub runs: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// F: relative half-width of the parameter perturbation, 0 ≤ F < 1.
    pub spread: f64,
    /// A: largest disturbance magnitude, rad/s², ≥ 0.
    pub disturbance: f64,
    /// Controllers to compare.
    pub controllers: Vec<ControllerKind>,
    /// The scenario every draw perturbs.
    pub scenario: Scenario,
    /// Sensor/rotor realism.
    pub profile: Profile,
    /// Gains of every controller (frozen).
    pub gains: Gains,
    /// The nominal plant the perturbations are relative to.
    pub nominal: HeliParams,
}

/// One random draw.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// The perturbed plant (before the scenario's own factors).
    pub params: HeliParams,
    /// The random disturbances.
    pub disturbances: Vec<Disturbance>,
    /// Sensor-noise seed.
    pub noise_seed: u64,
}

/// p5, p50, p95 of a figure over the runs where it is finite; `None` when there are none.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Percentiles {
    /// 5th percentile.
    pub p5: Option<f64>,
    /// Median.
    pub p50: Option<f64>,
    /// 95th percentile.
    pub p95: Option<f64>,
}

/// The outcome for one controller.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Summary {
    /// Controller name.
    pub controller: String,
    /// Draws (feasible or not).
    pub runs: usize,
    /// Feasible draws: the runs flown.
    pub feasible_runs: usize,
    /// Feasible runs that stayed stable (converged or offset: the pitch never beyond its
    /// bound, every error of the last second within the stable band).
    pub stable_feasible: usize,
    /// Draws that hold their trim but fail only the reference test (flown, not counted in
    /// `feasible_runs`): the plant cannot follow the flight reference within the envelope.
    pub reference_limited_runs: usize,
    /// Of those, the runs that stayed stable.
    pub reference_limited_stable: usize,
    /// stable_feasible / feasible_runs (0 without feasible runs).
    pub stable_share: f64,
    /// Feasible runs per [`Outcome`].
    pub converged: usize,
    /// See [`Outcome::Offset`].
    pub offset: usize,
    /// See [`Outcome::EnvelopeRecovered`].
    pub envelope_recovered: usize,
    /// See [`Outcome::Diverged`].
    pub diverged: usize,
    /// Infeasible draws (not flown; the same for every controller).
    pub infeasible: usize,
    /// Feasible runs whose ζ stayed finite (the percentiles are over these).
    pub finite: usize,
    /// ζ_e percentiles, rad²·s.
    pub zeta_e: Percentiles,
    /// ζ_c percentiles, N²·s.
    pub zeta_c: Percentiles,
}

/// The whole study, as `montecarlo --json` prints it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Report {
    /// Draws.
    pub runs: usize,
    /// Seed of the draws.
    pub seed: u64,
    /// F.
    pub spread: f64,
    /// A, rad/s².
    pub disturbance: f64,
    /// Scenario name.
    pub scenario: String,
    /// Profile name.
    pub profile: String,
    /// Infeasible draws, and how many fail each test (a draw may fail several).
    pub infeasible: InfeasibleCounts,
    /// One summary per controller, in the order asked.
    pub controllers: Vec<Summary>,
}

/// Counts of infeasible draws, per reason ([`Infeasible`]).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct InfeasibleCounts {
    /// Draws failing any test.
    pub total: usize,
    /// Trim v1 below the margin (net downward thrust needed, or nearly).
    pub v1: usize,
    /// Trim rotor forces or control signals beyond 90 % of their limits.
    pub limits: usize,
    /// Trim pitch beyond 90 % of the envelope.
    pub pitch: usize,
    /// Cannot lift off the table.
    pub lift_off: usize,
    /// Holds the trim but cannot follow the flight reference within the envelope (flown,
    /// counted apart).
    pub reference: usize,
}

impl InfeasibleCounts {
    /// Count the reasons of every draw.
    pub fn of(reasons: &[Infeasible]) -> Self {
        let n = |f: fn(&Infeasible) -> bool| reasons.iter().filter(|r| f(r)).count();
        Self {
            total: n(Infeasible::any),
            v1: n(|r| r.v1),
            limits: n(|r| r.limits),
            pitch: n(|r| r.pitch),
            lift_off: n(|r| r.lift_off),
            reference: n(|r| r.reference),
        }
    }
}

/// The flown study: per draw its feasibility, per controller and draw the metrics (`None` for
/// a draw whose trim is infeasible, which is not flown; a draw failing only the reference
/// test is flown).
#[derive(Debug, Clone, PartialEq)]
pub struct Flown {
    /// Why each draw is infeasible (all false: feasible).
    pub feasibility: Vec<Infeasible>,
    /// `metrics[c][i]`: controller `c` on draw `i`.
    pub metrics: Vec<Vec<Option<Metrics>>>,
}

/// Percentile `p` ∈ [0, 1] of ascending-sorted values by linear interpolation between
/// closest ranks (Hyndman–Fan type 7, numpy's default): rank h = (n − 1) p.
pub fn percentile(sorted: &[f64], p: f64) -> Option<f64> {
    if sorted.is_empty() || !(0.0..=1.0).contains(&p) {
        return None;
    }
    let h = (sorted.len() - 1) as f64 * p;
    let lo = h.floor() as usize;
    let hi = h.ceil() as usize;
    Some(sorted[lo] + (h - lo as f64) * (sorted[hi] - sorted[lo]))
}

/// p5/p50/p95 of the finite values.
pub fn percentiles(values: impl IntoIterator<Item = f64>) -> Percentiles {
    let mut v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
    v.sort_by(f64::total_cmp);
    Percentiles {
        p5: percentile(&v, 0.05),
        p50: percentile(&v, 0.5),
        p95: percentile(&v, 0.95),
    }
}

/// The flight envelope a draw is classified against: `profile`'s limits with the autopilot
/// and flight reference `gains` fly it with ([`gains_for_profile`]).
pub fn envelope(gains: &Gains, profile: &Profile) -> Envelope {
    let g = gains_for_profile(gains, profile);
    Envelope {
        reference: g.reference.limits.map(|limits| ReferenceDemand {
            limits,
            autopilot: g.autopilot,
            adaptive: g.reference.hover.enabled(),
        }),
        ..Envelope::of(profile, &g.autopilot)
    }
}

/// The draw of run `index` (see the module docs for the distribution).
pub fn draw(
    seed: u64,
    index: u64,
    spread: f64,
    disturbance: f64,
    nominal: &HeliParams,
    duration: f64,
) -> Draw {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(index);
    let mut f = || rng.random_range(1.0 - spread..=1.0 + spread);
    let params = HeliParams {
        m_h: nominal.m_h * f(),
        m_w: nominal.m_w * f(),
        l_a: nominal.l_a * f(),
        l_w: nominal.l_w * f(),
        l_h: nominal.l_h * f(),
        j_elevation: nominal.j_elevation * f(),
        j_pitch: nominal.j_pitch * f(),
        j_travel: nominal.j_travel * f(),
        g: nominal.g,
    };
    let mut disturbances = Vec::with_capacity(3);
    for axis in [Axis::Travel, Axis::Elevation, Axis::Pitch] {
        let t = rng.random_range(0.1 * duration..=0.5 * duration);
        let magnitude = rng.random_range(-disturbance..=disturbance);
        if disturbance > 0.0 {
            disturbances.push(Disturbance {
                t,
                axis,
                kind: DisturbanceKind::Acceleration {
                    magnitude,
                    duration: None,
                },
            });
        }
    }
    Draw {
        params,
        disturbances,
        noise_seed: rng.next_u64(),
    }
}

impl MonteCarlo {
    /// Check the settings, naming the bad value and what is accepted.
    pub fn validate(&self) -> anyhow::Result<()> {
        anyhow::ensure!(
            (1..=MAX_RUNS).contains(&self.runs),
            "--runs {}: accepted 1 to {MAX_RUNS}",
            self.runs
        );
        anyhow::ensure!(
            self.spread.is_finite() && (0.0..1.0).contains(&self.spread),
            "--spread {}: accepted 0 ≤ F < 1 (relative half-width; 0.2 = ±20 %)",
            self.spread
        );
        anyhow::ensure!(
            self.disturbance.is_finite() && self.disturbance >= 0.0,
            "--disturbance {}: accepted a finite magnitude ≥ 0 rad/s²",
            self.disturbance
        );
        anyhow::ensure!(!self.controllers.is_empty(), "no controller to fly");
        for c in &self.controllers {
            registry::build(*c, &self.gains)?;
        }
        Ok(())
    }

    /// The scenario of draw `d`: this scenario with the draw's disturbances added.
    fn scenario_for(&self, d: &Draw) -> Scenario {
        let mut s = self.scenario.clone();
        s.disturbances.extend(d.disturbances.iter().copied());
        s
    }

    /// The flight envelope of this study's profile and autopilot.
    pub fn envelope(&self) -> Envelope {
        envelope(&self.gains, &self.profile)
    }

    /// Whether draw `d` is feasible (its plant with the scenario's factors, its disturbances
    /// added to the scenario's), with the default [`Margins`].
    pub fn feasibility(&self, d: &Draw) -> Infeasible {
        let scenario = self.scenario_for(d);
        feasibility(
            &scenario.plant_params(&d.params),
            &scenario,
            &self.envelope(),
            &Margins::default(),
        )
    }

    /// Classify every draw, then fly every feasible one with every controller. `progress` is
    /// called once per run (flown or skipped as infeasible).
    pub fn fly(&self, progress: &(dyn Fn() + Sync)) -> anyhow::Result<Flown> {
        self.validate()?;
        let draws: Vec<(Draw, Scenario)> = (0..self.runs)
            .map(|i| {
                let dr = self.draw(i);
                let s = self.scenario_for(&dr);
                (dr, s)
            })
            .collect();
        let feasible: Vec<Infeasible> = draws.iter().map(|(d, _)| self.feasibility(d)).collect();
        let n = self.runs;
        // The infeasible draws are not flown (counted as done at once).
        let skipped = feasible.iter().filter(|f| f.at_trim()).count();
        for _ in 0..skipped * self.controllers.len() {
            progress();
        }
        // The feasible draws of each controller in groups flown in lock-step (their plants
        // stepped four to a vector: the same results as one by one), the groups in parallel.
        let flyable: Vec<usize> = (0..n).filter(|&i| !feasible[i].at_trim()).collect();
        let groups: Vec<(usize, &[usize])> = (0..self.controllers.len())
            .flat_map(|c| flyable.chunks(LANES).map(move |g| (c, g)))
            .collect();
        let flown: Vec<(Vec<Metrics>, LaneTally)> = groups
            .par_iter()
            .map(|&(c, group)| {
                let specs: Vec<RunSpec<'_>> = group
                    .iter()
                    .map(|&i| {
                        let (dr, scenario) = &draws[i];
                        let mut spec =
                            RunSpec::new(scenario, &self.profile, self.controllers[c], &self.gains);
                        spec.nominal = dr.params;
                        spec.seed = dr.noise_seed;
                        spec
                    })
                    .collect();
                let (runs, tally) = run_lanes(&specs).map_err(|e| {
                    e.context(format!("runs {group:?} with {}", self.controllers[c]))
                })?;
                for _ in group {
                    progress();
                }
                Ok((runs.into_iter().map(|(r, _)| r.metrics).collect(), tally))
            })
            .collect::<anyhow::Result<_>>()?;
        let mut tally = LaneTally::default();
        for (_, t) in &flown {
            tally += *t;
        }
        tracing::debug!(
            packed = tally.packed,
            scalar = tally.scalar,
            clamped = tally.clamped,
            "plant sub-steps of the study (heli_sim::LaneTally)"
        );
        // Controller-major, draw by draw: `None` for the infeasible ones.
        let mut flat: Vec<Option<Metrics>> = vec![None; self.controllers.len() * n];
        for (&(c, group), (metrics, _)) in groups.iter().zip(flown) {
            for (&i, m) in group.iter().zip(metrics) {
                flat[c * n + i] = Some(m);
            }
        }
        Ok(Flown {
            feasibility: feasible,
            metrics: flat.chunks(n).map(<[Option<Metrics>]>::to_vec).collect(),
        })
    }

    /// Fly and summarise.
    pub fn run(&self, progress: &(dyn Fn() + Sync)) -> anyhow::Result<Report> {
        let flown = self.fly(progress)?;
        let controllers = self
            .controllers
            .iter()
            .zip(&flown.metrics)
            .map(|(kind, ms)| summarise(kind.name(), ms, &flown.feasibility))
            .collect();
        Ok(Report {
            runs: self.runs,
            seed: self.seed,
            spread: self.spread,
            disturbance: self.disturbance,
            scenario: self.scenario.name.clone(),
            profile: self.profile.name.clone(),
            infeasible: InfeasibleCounts::of(&flown.feasibility),
            controllers,
        })
    }
}

/// One flown (feasible) draw of one controller, with what the draw was (for finding what the
/// failures have in common: `montecarlo --draws`).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FlownDraw {
    /// Controller.
    pub controller: String,
    /// Draw index.
    pub draw: usize,
    /// Its class.
    pub outcome: Outcome,
    /// Factors on M_h, M_w, L_a, L_w, L_h, J_ε, J_θ, J_ψ (draw / nominal).
    pub factors: [f64; 8],
    /// Gravity torque G of the draw's plant, N·m.
    pub gravity_torque: f64,
    /// Hover thrust −G / L_a of the draw's plant, N.
    pub hover_thrust: f64,
    /// Onset, s, and magnitude, rad/s², of the random steps on travel, elevation, pitch.
    pub disturbances: Vec<(f64, f64)>,
    /// Largest |e| of ε, θ, ψ over the last second, rad.
    pub last_second_error: [f64; 3],
    /// The draw fails only the reference test (not counted as feasible).
    pub reference_limited: bool,
    /// The largest pitch, rad, the flight reference plus the travel disturbance needs at the
    /// draw's trims ([`reference_pitch`]: what the reference test compares with the envelope);
    /// `null` under the paper's unlimited reference, which has no such test.
    pub reference_pitch: Option<f64>,
    /// The pitch left its bound at some moment.
    pub pitch_exceeded: bool,
    /// Faults reported.
    pub faults: u32,
}

impl MonteCarlo {
    /// The draw of run `index` of this study.
    pub fn draw(&self, index: usize) -> Draw {
        draw(
            self.seed,
            index as u64,
            self.spread,
            self.disturbance,
            &self.nominal,
            self.scenario.duration,
        )
    }

    /// Every flown (feasible) draw of `flown` with its outcome, controller by controller.
    pub fn flown_draws(&self, flown: &Flown) -> Vec<FlownDraw> {
        let mut out = Vec::new();
        for (c, ms) in self.controllers.iter().zip(&flown.metrics) {
            for (i, m) in ms.iter().enumerate() {
                let Some(m) = m else { continue };
                out.push(self.flown_draw(*c, i, m, &flown.feasibility[i]));
            }
        }
        out
    }

    /// Draw `index` flown by `controller` with `metrics`, described for `--draws`.
    pub fn flown_draw(
        &self,
        controller: ControllerKind,
        index: usize,
        m: &Metrics,
        feasibility: &Infeasible,
    ) -> FlownDraw {
        let n = &self.nominal;
        let d = self.draw(index);
        let scenario = self.scenario_for(&d);
        let p = scenario.plant_params(&d.params);
        let q = &d.params;
        FlownDraw {
            controller: controller.name().to_string(),
            draw: index,
            outcome: Outcome::of(m),
            factors: [
                q.m_h / n.m_h,
                q.m_w / n.m_w,
                q.l_a / n.l_a,
                q.l_w / n.l_w,
                q.l_h / n.l_h,
                q.j_elevation / n.j_elevation,
                q.j_pitch / n.j_pitch,
                q.j_travel / n.j_travel,
            ],
            gravity_torque: p.gravity_torque(),
            hover_thrust: p.hover_thrust(),
            disturbances: d
                .disturbances
                .iter()
                .map(|x| match x.kind {
                    DisturbanceKind::Acceleration { magnitude, .. }
                    | DisturbanceKind::Displacement { magnitude } => (x.t, magnitude),
                })
                .collect(),
            last_second_error: m.last_second_error,
            reference_limited: feasibility.reference,
            reference_pitch: reference_pitch(&p, &scenario, &self.envelope()),
            pitch_exceeded: m.pitch_exceeded,
            faults: m.faults,
        }
    }

    /// Fly draw `index` alone with `controller`, recording its time series (for
    /// `montecarlo --draw N --out DIR`: what one failing draw did). Flown whatever its
    /// feasibility, which is returned beside it; identical to that draw's run in [`Self::fly`].
    pub fn fly_draw(
        &self,
        index: usize,
        controller: ControllerKind,
    ) -> anyhow::Result<(Infeasible, RunResult)> {
        let d = self.draw(index);
        let scenario = self.scenario_for(&d);
        let mut spec = RunSpec::new(&scenario, &self.profile, controller, &self.gains);
        spec.nominal = d.params;
        spec.seed = d.noise_seed;
        spec.record = true;
        Ok((self.feasibility(&d), run(&spec)?))
    }
}

/// One controller's summary over its draws (`None`: infeasible at trim, not flown), with each
/// draw's feasibility.
pub fn summarise(controller: &str, ms: &[Option<Metrics>], why: &[Infeasible]) -> Summary {
    let select = |limited: bool| -> Vec<&Metrics> {
        ms.iter()
            .zip(why)
            .filter(|(_, w)| !w.at_trim() && w.reference == limited)
            .filter_map(|(m, _)| m.as_ref())
            .collect()
    };
    let flown = select(false);
    let limited = select(true);
    let stable = |m: &&Metrics| matches!(Outcome::of(m), Outcome::Converged | Outcome::Offset);
    let count = |o: Outcome| flown.iter().filter(|m| Outcome::of(m) == o).count();
    let (converged, offset) = (count(Outcome::Converged), count(Outcome::Offset));
    let stable_feasible = converged + offset;
    Summary {
        controller: controller.to_string(),
        runs: ms.len(),
        feasible_runs: flown.len(),
        stable_feasible,
        stable_share: if flown.is_empty() {
            0.0
        } else {
            stable_feasible as f64 / flown.len() as f64
        },
        reference_limited_runs: limited.len(),
        reference_limited_stable: limited.iter().filter(|m| stable(m)).count(),
        converged,
        offset,
        envelope_recovered: count(Outcome::EnvelopeRecovered),
        diverged: count(Outcome::Diverged),
        infeasible: ms.len() - flown.len(),
        finite: flown
            .iter()
            .filter(|m| m.zeta_e.is_finite() && m.zeta_c.is_finite())
            .count(),
        zeta_e: percentiles(flown.iter().map(|m| m.zeta_e)),
        zeta_c: percentiles(flown.iter().map(|m| m.zeta_c)),
    }
}

/// The report as a text table.
pub fn render(r: &Report) -> String {
    use super::table::num;
    let o = |v: Option<f64>| v.map_or_else(|| "-".to_string(), num);
    let mut out = format!(
        "Monte Carlo: {} runs of {} under {}, parameters ±{} %, disturbances up to {} rad/s², seed {}\n",
        r.runs,
        r.scenario,
        r.profile,
        num(r.spread * 100.0),
        num(r.disturbance),
        r.seed
    );
    let inf = &r.infeasible;
    out.push_str(&format!(
        "  infeasible draws: {} of {} (at trim, not flown: v1 below margin {}, limits {}, pitch {}, lift-off {}; \
         beyond the flight reference only, flown apart: {})\n",
        inf.total,
        r.runs,
        inf.v1,
        inf.limits,
        inf.pitch,
        inf.lift_off,
        r.controllers
            .first()
            .map_or(0, |s| s.reference_limited_runs)
    ));
    out.push_str(&format!(
        "  {:<10} {:>8} {:>8} {:>9} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>11}\n",
        "controller",
        "feasible",
        "stable",
        "converged",
        "offset",
        "env.rec.",
        "diverged",
        "ζ_e p5",
        "ζ_e p50",
        "ζ_e p95",
        "ζ_c p5",
        "ζ_c p50",
        "ζ_c p95",
        "beyond ref."
    ));
    for s in &r.controllers {
        out.push_str(&format!(
            "  {:<10} {:>8} {:>7.1}% {:>9} {:>7} {:>8} {:>8} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>11}\n",
            s.controller,
            s.feasible_runs,
            s.stable_share * 100.0,
            s.converged,
            s.offset,
            s.envelope_recovered,
            s.diverged,
            o(s.zeta_e.p5),
            o(s.zeta_e.p50),
            o(s.zeta_e.p95),
            o(s.zeta_c.p5),
            o(s.zeta_c.p50),
            o(s.zeta_c.p95),
            format!(
                "{}/{}",
                s.reference_limited_stable, s.reference_limited_runs
            ),
        ));
    }
    out.push_str(
        "  stable = converged + offset, as a share of the feasible runs; env.rec. = pitch beyond its bound, then recovered.\n  ζ_e rad²·s, ζ_c N²·s (eq. 31); percentiles over the feasible runs whose ζ stayed finite.\n  beyond ref. = stable / flown of the draws that hold their trim but cannot follow the flight reference within the pitch envelope (not in the share).\n",
    );
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn study(runs: usize) -> MonteCarlo {
        let mut scenario = Scenario::builtin("nominal").unwrap();
        scenario.duration = 1.0;
        MonteCarlo {
            runs,
            seed: 7,
            spread: 0.2,
            disturbance: 1.0,
            controllers: vec![ControllerKind::It2, ControllerKind::T1],
            scenario,
            profile: Profile::builtin("paper").unwrap(),
            gains: Gains::default(),
            nominal: HeliParams::default(),
        }
    }

    #[test]
    fn percentiles_interpolate_like_numpy() {
        let v: Vec<f64> = (1..=10).map(f64::from).collect();
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 1.0), Some(10.0));
        assert!((percentile(&v, 0.5).unwrap() - 5.5).abs() < 1e-12);
        // numpy.percentile(range(1, 11), 5) == 1.45, (…, 95) == 9.55
        assert!((percentile(&v, 0.05).unwrap() - 1.45).abs() < 1e-12);
        assert!((percentile(&v, 0.95).unwrap() - 9.55).abs() < 1e-12);
        assert_eq!(percentile(&[3.0], 0.95), Some(3.0));
        assert_eq!(percentile(&[], 0.5), None);
        assert_eq!(percentile(&v, 1.5), None);
        let p = percentiles([f64::NAN, 2.0, 1.0, f64::INFINITY, 3.0]);
        assert!((p.p5.unwrap() - 1.1).abs() < 1e-12);
        assert_eq!(p.p50, Some(2.0));
    }

    #[test]
    fn draws_stay_within_the_spread_and_depend_on_seed_and_index_only() {
        let nominal = HeliParams::default();
        let a = draw(1, 5, 0.2, 1.0, &nominal, 10.0);
        assert_eq!(a, draw(1, 5, 0.2, 1.0, &nominal, 10.0));
        assert_ne!(a, draw(1, 6, 0.2, 1.0, &nominal, 10.0));
        assert_ne!(a, draw(2, 5, 0.2, 1.0, &nominal, 10.0));
        for i in 0..200 {
            let d = draw(3, i, 0.2, 1.0, &nominal, 10.0);
            let ratio = d.params.m_h / nominal.m_h;
            assert!((0.8..=1.2).contains(&ratio), "{ratio}");
            assert!((0.8..=1.2).contains(&(d.params.j_pitch / nominal.j_pitch)));
            assert_eq!(d.params.g, nominal.g);
            assert_eq!(d.disturbances.len(), 3);
            for x in &d.disturbances {
                assert!((1.0..=5.0).contains(&x.t));
                let DisturbanceKind::Acceleration {
                    magnitude,
                    duration,
                } = x.kind
                else {
                    panic!("steps of acceleration only");
                };
                assert!(magnitude.abs() <= 1.0 && duration.is_none());
            }
        }
        assert!(draw(3, 0, 0.0, 0.0, &nominal, 10.0).disturbances.is_empty());
        assert_eq!(draw(3, 0, 0.0, 0.0, &nominal, 10.0).params, nominal);
    }

    #[test]
    fn same_seed_same_results_on_one_or_two_threads() {
        let mc = study(6);
        let [one, two] = super::super::one_and_two_threads();
        let a = one.install(|| mc.fly(&|| {})).unwrap();
        let b = two.install(|| mc.fly(&|| {})).unwrap();
        let c = two.install(|| mc.fly(&|| {})).unwrap();
        assert_eq!(a, b);
        assert_eq!(b, c);
        assert_eq!(a.metrics.len(), 2);
        assert_eq!(a.metrics[0].len(), 6);
        assert_eq!(a.feasibility.len(), 6);
        // Run i does not depend on how many runs there are.
        let fewer = study(3).fly(&|| {}).unwrap();
        assert_eq!(fewer.metrics[0][..], a.metrics[0][..3]);
        let mut other = mc.clone();
        other.seed = 8;
        assert_ne!(other.fly(&|| {}).unwrap(), a);
    }

    /// Flown in lock-step four to a vector (`run_lanes`), every draw gives exactly what it
    /// gives flown alone, under both profiles (the `rig`'s rotor lag, stops and encoders
    /// too). Compared as printed (`{:?}` tells −0 from 0 and prints every bit of a float).
    #[test]
    fn draws_flown_in_lanes_equal_draws_flown_alone() {
        for profile in ["paper", "rig"] {
            let mut mc = study(12);
            mc.profile = Profile::builtin(profile).unwrap();
            let flown = mc.fly(&|| {}).unwrap();
            let mut compared = 0;
            for (c, &kind) in mc.controllers.iter().enumerate() {
                for (i, m) in flown.metrics[c].iter().enumerate() {
                    let Some(m) = m else { continue };
                    let d = mc.draw(i);
                    let scenario = mc.scenario_for(&d);
                    let mut spec = RunSpec::new(&scenario, &mc.profile, kind, &mc.gains);
                    spec.nominal = d.params;
                    spec.seed = d.noise_seed;
                    let alone = run(&spec).unwrap().metrics;
                    assert_eq!(
                        format!("{alone:?}"),
                        format!("{m:?}"),
                        "{profile} {kind} {i}"
                    );
                    compared += 1;
                }
            }
            // At least one full group of lanes per controller.
            assert!(
                compared >= 2 * LANES,
                "{profile}: only {compared} runs flown"
            );
        }
    }

    #[test]
    fn infeasible_draws_are_classified_and_not_flown() {
        // ±60 % makes many plants need net downward thrust (G > 0).
        let mut mc = study(40);
        mc.spread = 0.6;
        let flown = mc.fly(&|| {}).unwrap();
        let infeasible = flown.feasibility.iter().filter(|r| r.any()).count();
        assert!(infeasible > 0 && infeasible < 40, "{infeasible}");
        for (i, why) in flown.feasibility.iter().enumerate() {
            for c in &flown.metrics {
                assert_eq!(c[i].is_none(), why.at_trim(), "draw {i}");
            }
            let d = draw(
                mc.seed,
                i as u64,
                mc.spread,
                mc.disturbance,
                &mc.nominal,
                1.0,
            );
            if d.params.gravity_torque() > 0.0 {
                assert!(why.v1, "draw {i} needs downward thrust");
            }
        }
        let r = mc.run(&|| {}).unwrap();
        assert_eq!(r.infeasible.total, infeasible);
        assert_eq!(r.controllers[0].feasible_runs, 40 - infeasible);
        // The flight reference's travel limit rules out some plants that hold their trim;
        // those are flown and counted apart.
        let limited = flown
            .feasibility
            .iter()
            .filter(|w| w.reference && !w.at_trim())
            .count();
        assert!(limited > 0, "{:?}", r.infeasible);
        assert_eq!(r.controllers[0].reference_limited_runs, limited);
        assert!(r.controllers[0].reference_limited_stable <= limited);
    }

    #[test]
    fn flown_draws_list_every_flown_run_with_its_draw() {
        let mc = study(8);
        let flown = mc.fly(&|| {}).unwrap();
        let listed = mc.flown_draws(&flown);
        let runs: usize = flown.metrics.iter().flatten().flatten().count();
        assert_eq!(listed.len(), runs);
        for d in &listed {
            assert!(d.factors.iter().all(|f| (0.8..=1.2).contains(f)), "{d:?}");
            assert_eq!(d.disturbances.len(), 3);
            let m = flown.metrics[usize::from(d.controller == "t1")][d.draw].unwrap();
            assert_eq!(d.outcome, Outcome::of(&m));
            assert_eq!(d.reference_limited, flown.feasibility[d.draw].reference);
        }
    }

    #[test]
    fn bad_settings_are_refused_with_the_value() {
        let mut mc = study(1);
        mc.spread = 1.5;
        assert!(mc.validate().unwrap_err().to_string().contains("1.5"));
        mc.spread = f64::NAN;
        assert!(mc.validate().is_err());
        let mut mc = study(0);
        assert!(mc.validate().unwrap_err().to_string().contains("--runs 0"));
        mc.runs = 1;
        mc.disturbance = -1.0;
        assert!(mc.validate().is_err());
        mc.disturbance = 1.0;
        mc.controllers = vec![];
        assert!(
            mc.validate()
                .unwrap_err()
                .to_string()
                .contains("no controller")
        );
    }

    #[test]
    fn summary_counts_and_renders() {
        let r = study(4).run(&|| {}).unwrap();
        assert_eq!(r.controllers.len(), 2);
        let s = &r.controllers[0];
        assert_eq!(s.runs, 4);
        assert!(s.stable_feasible <= s.feasible_runs && s.finite <= s.feasible_runs);
        assert_eq!(s.feasible_runs + s.infeasible, 4);
        assert_eq!(
            s.converged + s.offset + s.envelope_recovered + s.diverged,
            s.feasible_runs
        );
        assert_eq!(s.infeasible, r.infeasible.total);
        let text = render(&r);
        assert!(text.contains("it2") && text.contains("t1"));
        let json = serde_json::to_string(&r).unwrap();
        let v: serde_json::Value = serde_json::from_str(&json).unwrap();
        assert_eq!(v["controllers"][0]["runs"], 4);
        for key in [
            "feasible_runs",
            "stable_feasible",
            "converged",
            "offset",
            "envelope_recovered",
            "diverged",
            "infeasible",
        ] {
            assert!(v["controllers"][0][key].is_u64(), "{key}");
        }
        assert!(v["infeasible"]["lift_off"].is_u64());
    }
}
