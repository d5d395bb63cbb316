//! The one automatic tuning procedure applied to every controller, so the comparison is
//! fair: the same objective over the same fixed training set, effort proportional to the
//! number of free gains, a held-out validation set reported beside.
//!
//! **Training set** ([`training_set`]), per profile: the nominal test under the paper's
//! reference (ω_n = 5, unlimited) and under the flight reference; mass ×0.5 and ×2 where
//! feasible (hover thrust within 90 % of the rotors), under both references (mass ×2 halves
//! every loop gain while doubling the hover thrust, beyond the ×0.67 margin test;
//! docs/control.md §8); the paper's disturbance test and the step sequence
//! (sim/scenarios/extra/sequence.toml), under both references (the four paper scenarios and
//! the sequence under both references are the cells of the outcome classes docs/evaluation.md
//! compares across seeds); a seeded random 12-item mission (2 minutes, seed 11,
//! as [`random_sequence`]) under the flight reference; a light plant (Table 1's
//! helicopter with the counterweight lightened to a hover thrust of 1.25 N, the kind of plant
//! the Monte Carlo failures under `paper` were) under the flight reference; where the base
//! gains' autopilot reverses the thrust (`paper`'s), a plant that needs it (hover thrust −2 N: net
//! downward force) under the paper's reference; 16 fixed feasible
//! Monte Carlo draws (±20 % on every parameter, random acceleration disturbances up to 1 rad/s²,
//! their own noise seeds; the first draws of `montecarlo::draw` with seed 101 that
//! `montecarlo`'s classifier finds feasible for the profile and the base gains' envelope)
//! under the flight reference; and three margin tests of the nominal flight: loop gain ×0.67
//! and ×1.5 (every rotor force scaled) and 20 ms of extra delay. Noise: the profile's own.
//!
//! **Cost of one run** ([`run_cost`]), T its duration in s:
//!
//! J = ζ_e / (0.01 T) + ζ_c / (100 T) + min(Σ_axes max |e| over the last second / 10 mrad, 5)
//!     + ((max |θ| − θ_env) / 0.1 rad)² beyond the pitch envelope θ_env (the autopilot's θ*
//!     limit under the paper's reference; under the flight reference the largest pitch it
//!     plans for, 0.8 of the limit: `FLIGHT_PITCH_SHARE`) + 2 × share of periods with a limit
//!     active + 5 if not stable,
//!
//! capped at 50 (a non-finite or failed run costs 50). Every term but the last is smooth in
//! the run's figures; the last is small against the graded terms an unstable run also pays.
//! The objective is the weighted mean over the cases: weight 1 for each scenario, 2 shared by
//! the 16 draws, 1 shared by the three margin tests.
//!
//! **Validation set** ([`validation_set`]), never tuned on: 16 other feasible draws (seed
//! 202; `montecarlo` reports seed 0), a
//! seeded random 12-item sequence (elevation −5…25°, travel changes 30–120°, 10 s apart), the
//! disturbance test reversed (every step of the opposite sign, half a second later) and mass
//! ×0.7 and ×1.4, all under the flight reference.
//!
//! **Search**, in the coordinates x ∈ [0, 1] of each free gain (its logarithm for log-scaled
//! gains, else its value, normalised by its range): the starting point must be stable on the
//! nominal tests (else the controller's defaults are tried; the report says which); then
//! 1. global phase: a quarter of the budget of points drawn uniformly over the whole box;
//! 2. local phase: a seeded (1, λ) evolution strategy from the best point so far, σ = 0.15
//!    growing ×1.3 on an improvement and shrinking ×0.7 otherwise, λ = 8 candidates per
//!    generation.
//!
//! The budget is split between four such searches with seeds derived from the given one, and
//! the best result wins. Candidates are evaluated in parallel; the result does not depend on
//! the number of threads. Every evaluation counts against the budget, the start too.
//! **Effort rule**: scripts/tune-all.sh gives every controller the same number of
//! evaluations per free gain (`--budget-per-gain`), so a 16-gain `it2` gets 16/9 of a 9-gain
//! `pid`'s budget.

use super::montecarlo::{draw, envelope};
use super::run::{ReferenceKind, RunExtras, RunResult, RunSpec, run_with_extras};
use super::trim::{Margins, feasibility};
use crate::control::reference::FLIGHT_PITCH_SHARE;
use crate::control::registry::{self, ControllerKind, Gains};
use crate::control::{FreeGain, Tunable};
use heli_sim::{DisturbanceKind, HeliParams, Profile, Scenario, SetStep};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

/// Candidates per generation.
const LAMBDA: usize = 8;

/// Independent searches the budget is split between; the best one wins. Restarts make the
/// outcome depend less on the luck of one search's seed.
const RESTARTS: usize = 4;

/// Monte Carlo draws in each of the training and validation sets.
pub const DRAWS: usize = 16;

/// Cost of a run that failed or produced non-finite figures (also the cap of a run's cost).
const WORST: f64 = 50.0;

/// The outcome of a tuning session.
#[derive(Debug, Clone)]
pub struct TuneReport {
    /// The base gains with the controller's best free gains found.
    pub gains: Gains,
    /// The objective of the best gains.
    pub objective: f64,
    /// The objective of the starting gains.
    pub initial_objective: f64,
    /// Evaluations spent.
    pub evaluations: usize,
    /// Best objective after each generation.
    pub history: Vec<f64>,
    /// The free gains found, by name.
    pub free_gains: Vec<FreeGain>,
    /// Validation objective of the starting and of the tuned gains.
    pub validation: (f64, f64),
    /// Where the search started: `given` (the base gains), `defaults` or `it2-as-type1`
    /// (the base was not stable on the nominal tests), `given-unstable` (nothing was).
    pub start: &'static str,
}

/// One run of a training or validation set.
#[derive(Debug, Clone)]
pub struct Case {
    /// What it is, for reports.
    pub label: String,
    /// The test flown.
    pub scenario: Scenario,
    /// The profile flown under.
    pub profile: Profile,
    /// The reference flown.
    pub reference: ReferenceKind,
    /// The plant the scenario modifies.
    pub nominal: HeliParams,
    /// Sensor-noise seed.
    pub seed: u64,
    /// Factor on the rotor forces (margin tests).
    pub loop_gain: f64,
    /// Extra delay in control periods (margin tests).
    pub extra_delay: usize,
    /// Weight in the objective.
    pub weight: f64,
}

impl Case {
    fn new(label: &str, scenario: &Scenario, profile: &Profile, reference: ReferenceKind) -> Self {
        Self {
            label: format!("{}/{label}", profile.name),
            scenario: scenario.clone(),
            profile: profile.clone(),
            reference,
            nominal: HeliParams::default(),
            seed: 0,
            loop_gain: 1.0,
            extra_delay: 0,
            weight: 1.0,
        }
    }
}

/// Whether a plant can hold a set-point under a profile at all (the tuner does not ask for
/// the impossible): hover thrust above 1 N and within 90 % of both rotors' maximum.
pub fn feasible(params: &HeliParams, profile: &Profile) -> bool {
    let hover = params.hover_thrust();
    hover > 1.0 && hover <= 0.9 * 2.0 * profile.rotors.thrust_max
}

/// The first `n` draws of `seed` (±20 %, disturbances up to 1 rad/s²) that `montecarlo`
/// classifies as feasible under `profile` flown with `gains` (trim under every disturbance
/// set and the reference test: `eval::trim`), as cases. Under `rig` only about one draw in
/// ten is; a plant no controller can fly costs every controller the same and teaches the
/// search nothing.
fn draws(
    seed: u64,
    n: usize,
    profile: &Profile,
    gains: &Gains,
    base: &Scenario,
    weight: f64,
) -> Vec<Case> {
    let env = envelope(gains, profile);
    let mut out = Vec::with_capacity(n);
    for i in 0..(100 * n as u64) {
        if out.len() == n {
            break;
        }
        let d = draw(seed, i, 0.2, 1.0, &HeliParams::default(), base.duration);
        let mut scenario = base.clone();
        scenario.disturbances.extend(d.disturbances.iter().copied());
        let plant = scenario.plant_params(&d.params);
        if feasibility(&plant, &scenario, &env, &Margins::default()).any() {
            continue;
        }
        let mut c = Case::new(
            &format!("draw{seed}.{i}"),
            &scenario,
            profile,
            ReferenceKind::Flight,
        );
        c.nominal = d.params;
        c.seed = d.noise_seed;
        c.weight = weight;
        out.push(c);
    }
    out
}

/// Set-points of the training and validation sets' random missions (10 s each): two minutes,
/// long enough for the adaptation's drift to show (docs/control.md §4.4).
const MISSION_ITEMS: usize = 12;

/// Hover thrust of the training set's light plant, N: the failing Monte Carlo draws under
/// `paper` are light plants (hover 1–1.5 N, docs/evaluation.md), the rest of the set is not.
const LIGHT_HOVER: f64 = 1.25;

/// Hover thrust of the training set's reverse-thrust plant, N (negative: it needs net downward
/// force to hold the elevation; flown only where the autopilot reverses the thrust, S = −1 in
/// eq. 5). `travel_stays_controlled_when_the_plant_needs_reverse_thrust` flies another such
/// plant (−4.1 N); a `paper` seed of `asmc` that had not seen one lost its travel there.
const REVERSE_HOVER: f64 = -2.0;

/// Table 1's helicopter with the counterweight M_w changed until the hover thrust −G/L_a is
/// `hover` N (lighter for a smaller one), arms and inertias unchanged.
fn light_plant(hover: f64) -> HeliParams {
    let p = HeliParams::default();
    HeliParams {
        m_w: (p.m_h * p.l_a + hover * p.l_a / p.g) / p.l_w,
        ..p
    }
}

/// The validation set's disturbance test: the paper's (docs/simulator.md) with every step's
/// sign reversed and half a second later, so the set holds none of the training's own.
fn reversed_disturbance() -> anyhow::Result<Scenario> {
    let mut s = Scenario::builtin("disturbance")?;
    s.name = "disturbance-reversed".into();
    s.description = "The paper's disturbance test with every step of the opposite sign and \
                     half a second later"
        .into();
    for d in &mut s.disturbances {
        d.t += 0.5;
        match &mut d.kind {
            DisturbanceKind::Acceleration { magnitude, .. }
            | DisturbanceKind::Displacement { magnitude } => *magnitude = -*magnitude,
        }
    }
    Ok(s)
}

fn sequence() -> anyhow::Result<Scenario> {
    Ok(Scenario::from_toml_str(include_str!(
        "../../../sim/scenarios/extra/sequence.toml"
    ))?)
}

/// A seeded random mission-like sequence: `items` set-points 10 s apart, elevation uniform in
/// −5…25°, each travel change 30–120° with a random sign.
pub fn random_sequence(seed: u64, items: usize) -> anyhow::Result<Scenario> {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = sequence()?;
    s.name = format!("random-sequence-{seed}");
    s.description = format!("{items} random set-points 10 s apart (seed {seed})");
    s.duration = 10.0 * items as f64;
    let mut travel = 0.0_f64;
    s.steps = (0..items)
        .map(|k| {
            let change = rng.random_range(30.0_f64..=120.0).to_radians();
            travel += if rng.random::<bool>() {
                change
            } else {
                -change
            };
            SetStep {
                t: 10.0 * k as f64,
                elevation: rng.random_range(-5.0_f64..=25.0).to_radians(),
                travel,
            }
        })
        .collect();
    Ok(s)
}

/// The training set under each profile, its draws classified with `gains` (see the module
/// docs).
pub fn training_set(profiles: &[Profile], gains: &Gains) -> anyhow::Result<Vec<Case>> {
    use ReferenceKind::{Flight, Paper};
    let mut out = Vec::new();
    let nominal = Scenario::builtin("nominal")?;
    for p in profiles {
        out.push(Case::new("nominal", &nominal, p, Paper));
        out.push(Case::new("nominal+flight", &nominal, p, Flight));
        for name in ["mass-half", "mass-double"] {
            let s = Scenario::builtin(name)?;
            if feasible(&s.plant_params(&HeliParams::default()), p) {
                out.push(Case::new(name, &s, p, Paper));
                out.push(Case::new(&format!("{name}+flight"), &s, p, Flight));
            }
        }
        let disturbance = Scenario::builtin("disturbance")?;
        out.push(Case::new("disturbance", &disturbance, p, Paper));
        out.push(Case::new("disturbance+flight", &disturbance, p, Flight));
        let steps = sequence()?;
        out.push(Case::new("sequence", &steps, p, Paper));
        out.push(Case::new("sequence+flight", &steps, p, Flight));
        out.push(Case::new(
            "mission+flight",
            &random_sequence(11, MISSION_ITEMS)?,
            p,
            Flight,
        ));
        let mut light = Case::new("light+flight", &nominal, p, Flight);
        light.nominal = light_plant(LIGHT_HOVER);
        out.push(light);
        if gains.autopilot.reverse_thrust {
            let mut reverse = Case::new("reverse-thrust", &nominal, p, Paper);
            reverse.nominal = light_plant(REVERSE_HOVER);
            out.push(reverse);
        }
        out.extend(draws(101, DRAWS, p, gains, &nominal, 2.0 / DRAWS as f64));
        for (label, gain, delay) in [
            ("gain0.67", 0.67, 0),
            ("gain1.5", 1.5, 0),
            ("delay20ms", 1.0, 2),
        ] {
            let mut c = Case::new(label, &nominal, p, Flight);
            (c.loop_gain, c.extra_delay, c.weight) = (gain, delay, 1.0 / 3.0);
            out.push(c);
        }
    }
    Ok(out)
}

/// The held-out validation set under each profile, its draws classified with `gains` (see
/// the module docs).
pub fn validation_set(profiles: &[Profile], gains: &Gains) -> anyhow::Result<Vec<Case>> {
    use ReferenceKind::Flight;
    let mut out = Vec::new();
    let nominal = Scenario::builtin("nominal")?;
    for p in profiles {
        out.extend(draws(202, DRAWS, p, gains, &nominal, 2.0 / DRAWS as f64));
        out.push(Case::new(
            "random-sequence",
            &random_sequence(7, MISSION_ITEMS)?,
            p,
            Flight,
        ));
        out.push(Case::new(
            "disturbance-reversed+flight",
            &reversed_disturbance()?,
            p,
            Flight,
        ));
        for factor in [0.7, 1.4] {
            let mut s = nominal.clone();
            s.mass_factor = factor;
            if feasible(&s.plant_params(&HeliParams::default()), p) {
                out.push(Case::new(&format!("mass{factor}+flight"), &s, p, Flight));
            }
        }
    }
    Ok(out)
}

/// Fly one case.
fn fly(
    case: &Case,
    controller: ControllerKind,
    gains: &Gains,
) -> anyhow::Result<(RunResult, RunExtras)> {
    let gains = case.reference.apply(gains);
    let mut spec = RunSpec::new(&case.scenario, &case.profile, controller, &gains);
    spec.nominal = case.nominal;
    spec.seed = case.seed;
    spec.loop_gain = case.loop_gain;
    spec.extra_delay = case.extra_delay;
    run_with_extras(&spec)
}

/// The cost of one run (see the module docs).
pub fn run_cost(case: &Case, controller: ControllerKind, gains: &Gains) -> f64 {
    let Ok((r, x)) = fly(case, controller, gains) else {
        return WORST;
    };
    let m = r.metrics;
    let t = case.scenario.duration.max(1.0);
    let end = (m.last_second_error.iter().sum::<f64>() / 0.01).min(5.0);
    let envelope = match case.reference {
        ReferenceKind::Paper => x.pitch_envelope,
        ReferenceKind::Flight => FLIGHT_PITCH_SHARE * x.pitch_envelope,
    };
    let pitch = ((x.max_pitch - envelope).max(0.0) / 0.1).powi(2);
    let unstable = if m.stable { 0.0 } else { 5.0 };
    let j =
        m.zeta_e / (0.01 * t) + m.zeta_c / (100.0 * t) + end + pitch + 2.0 * x.saturated + unstable;
    if j.is_finite() { j.min(WORST) } else { WORST }
}

/// The objective J of one set of gains over `cases`: the weighted mean of [`run_cost`].
pub fn objective(controller: ControllerKind, gains: &Gains, cases: &[Case]) -> f64 {
    let (sum, weight) = cases.iter().fold((0.0, 0.0), |(s, w), c| {
        (s + c.weight * run_cost(c, controller, gains), w + c.weight)
    });
    sum / weight.max(f64::MIN_POSITIVE)
}

/// Every case's label and cost, for reports (`tune --explain`).
pub fn breakdown(controller: ControllerKind, gains: &Gains, cases: &[Case]) -> Vec<(String, f64)> {
    cases
        .par_iter()
        .map(|c| (c.label.clone(), run_cost(c, controller, gains)))
        .collect()
}

/// How many of `cases` the gains fly stable, for reports.
pub fn stable_count(controller: ControllerKind, gains: &Gains, cases: &[Case]) -> usize {
    cases
        .par_iter()
        .filter(|c| fly(c, controller, gains).is_ok_and(|(r, _)| r.metrics.stable))
        .count()
}

/// The free gains of `controller` inside `gains`.
fn tunable(controller: ControllerKind, gains: &mut Gains) -> anyhow::Result<&mut dyn Tunable> {
    Ok(registry::tunable(controller, gains))
}

fn encode(g: &FreeGain, v: f64) -> f64 {
    if g.log {
        (v.clamp(g.min, g.max) / g.min).ln() / (g.max / g.min).ln()
    } else {
        (v.clamp(g.min, g.max) - g.min) / (g.max - g.min)
    }
}

fn decode(g: &FreeGain, x: f64) -> f64 {
    let x = x.clamp(0.0, 1.0);
    if g.log {
        g.min * (g.max / g.min).powf(x)
    } else {
        g.min + x * (g.max - g.min)
    }
}

/// The starting point: `base` if it flies the nominal tests of `cases` stably, else the
/// controller's defaults (or, for `t1`, the base's `it2` gains as type-1) if one of those
/// does; else `base`. Returns the gains and which it was.
fn starting_point(
    controller: ControllerKind,
    base: &Gains,
    cases: &[Case],
) -> (Gains, &'static str) {
    let nominal: Vec<Case> = cases
        .iter()
        .filter(|c| c.label.ends_with("/nominal") || c.label.ends_with("/nominal+flight"))
        .cloned()
        .collect();
    let stable = |g: &Gains| stable_count(controller, g, &nominal) == nominal.len();
    if stable(base) {
        return (base.clone(), "given");
    }
    let mut defaults = base.clone();
    let d = Gains::default();
    match controller {
        ControllerKind::It2 => defaults.it2 = d.it2,
        ControllerKind::T1 => defaults.t1 = d.t1,
        ControllerKind::Pid => defaults.pid = d.pid,
        ControllerKind::Adaptive => defaults.adaptive = d.adaptive,
        ControllerKind::Asmc => defaults.asmc = d.asmc,
        ControllerKind::Lqr => defaults.lqr = d.lqr,
    }
    if stable(&defaults) {
        return (defaults, "defaults");
    }
    if controller == ControllerKind::T1 {
        let mut from_it2 = base.clone();
        from_it2.t1 = base.it2.type1();
        if stable(&from_it2) {
            return (from_it2, "it2-as-type1");
        }
    }
    (base.clone(), "given-unstable")
}

/// Tune `controller`'s free gains starting from `base` (see [`starting_point`]), spending at
/// most `budget` evaluations of the objective over the training set of `profiles`.
/// `progress(evaluations, best)` is called after each generation.
pub fn tune(
    controller: ControllerKind,
    base: &Gains,
    profiles: &[Profile],
    budget: usize,
    seed: u64,
    progress: &mut dyn FnMut(usize, f64),
) -> anyhow::Result<TuneReport> {
    let cases = training_set(profiles, base)?;
    let held_out = validation_set(profiles, base)?;
    let (start, from) = starting_point(controller, base, &cases);
    let share = (budget / RESTARTS).max(1);
    let mut best: Option<TuneReport> = None;
    let mut spent = 0;
    let mut history = Vec::new();
    for r in 0..RESTARTS as u64 {
        let mut inner = |n: usize, j: f64| progress(spent + n, j);
        let report = search(
            controller,
            &start,
            &cases,
            share,
            seed.wrapping_mul(RESTARTS as u64) + r,
            &mut inner,
        )?;
        spent += report.evaluations;
        history.extend(report.history.iter().copied());
        if best.as_ref().is_none_or(|b| report.objective < b.objective) {
            best = Some(report);
        }
    }
    let mut best = best.ok_or_else(|| anyhow::anyhow!("no search ran"))?;
    best.evaluations = spent;
    best.history = history;
    best.start = from;
    best.validation = (
        objective(controller, &start, &held_out),
        objective(controller, &best.gains, &held_out),
    );
    Ok(best)
}

/// One search of [`tune`] with its own seed and share of the budget.
fn search(
    controller: ControllerKind,
    base: &Gains,
    cases: &[Case],
    budget: usize,
    seed: u64,
    progress: &mut dyn FnMut(usize, f64),
) -> anyhow::Result<TuneReport> {
    let mut gains = base.clone();
    let free = tunable(controller, &mut gains)?.free_gains();
    anyhow::ensure!(
        !free.is_empty(),
        "controller {controller:?} has no free gains"
    );
    let with = |x: &[f64]| -> anyhow::Result<Gains> {
        let mut g = base.clone();
        let values: Vec<f64> = free.iter().zip(x).map(|(f, &xi)| decode(f, xi)).collect();
        tunable(controller, &mut g)?.try_set_free_gains(&values)?;
        Ok(g)
    };
    let score = |xs: &[Vec<f64>]| -> Vec<f64> {
        xs.par_iter()
            .map(|x| with(x).map_or(WORST, |g| objective(controller, &g, cases)))
            .collect()
    };
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut best_x: Vec<f64> = free.iter().map(|f| encode(f, f.value)).collect();
    let initial_objective = objective(controller, &with(&best_x)?, cases);
    let mut best_j = initial_objective;
    let mut evaluations = 1;
    let mut sigma = 0.15;
    let mut history = vec![best_j];
    progress(evaluations, best_j);
    let global: Vec<Vec<f64>> = (0..(budget / 4).min(budget.saturating_sub(1)))
        .map(|_| free.iter().map(|_| rng.random::<f64>()).collect())
        .collect();
    let (j, i) = best_of(&score(&global));
    evaluations += global.len();
    if j < best_j {
        best_j = j;
        best_x = global[i].clone();
    }
    history.push(best_j);
    progress(evaluations, best_j);
    while evaluations + LAMBDA <= budget.max(1 + LAMBDA) && evaluations < budget {
        let candidates: Vec<Vec<f64>> = (0..LAMBDA)
            .map(|_| {
                best_x
                    .iter()
                    .map(|&x| {
                        let n: f64 = StandardNormal.sample(&mut rng);
                        (x + sigma * n).clamp(0.0, 1.0)
                    })
                    .collect()
            })
            .collect();
        evaluations += LAMBDA;
        let (j, i) = best_of(&score(&candidates));
        if j < best_j {
            best_j = j;
            best_x = candidates[i].clone();
            sigma = (sigma * 1.3).min(0.5);
        } else {
            sigma = (sigma * 0.7).max(0.005);
        }
        history.push(best_j);
        progress(evaluations, best_j);
    }
    let gains = with(&best_x)?;
    let mut g2 = gains.clone();
    let free_gains = tunable(controller, &mut g2)?.free_gains();
    Ok(TuneReport {
        gains,
        objective: best_j,
        initial_objective,
        evaluations,
        history,
        free_gains,
        validation: (f64::NAN, f64::NAN),
        start: "given",
    })
}

/// The smallest objective and its index (the first on ties).
fn best_of(scores: &[f64]) -> (f64, usize) {
    scores.iter().enumerate().fold(
        (f64::INFINITY, 0),
        |a, (i, &j)| if j < a.0 { (j, i) } else { a },
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn encode_and_decode_are_inverse() {
        let g = FreeGain {
            name: "k".into(),
            value: 3.0,
            min: 0.1,
            max: 100.0,
            log: true,
        };
        assert!((decode(&g, encode(&g, 3.0)) - 3.0).abs() < 1e-12);
        let l = FreeGain { log: false, ..g };
        assert!((decode(&l, encode(&l, 42.0)) - 42.0).abs() < 1e-12);
    }

    #[test]
    fn tuning_never_ends_worse_than_it_started_and_is_deterministic() {
        let profiles = [Profile::builtin("paper").unwrap()];
        let base = Gains::default();
        let base = Gains::tuned("paper").unwrap_or(base);
        let a = tune(ControllerKind::Pid, &base, &profiles, 24, 7, &mut |_, _| {}).unwrap();
        let b = tune(ControllerKind::Pid, &base, &profiles, 24, 7, &mut |_, _| {}).unwrap();
        assert!(a.objective <= a.initial_objective);
        assert_eq!(a.objective, b.objective);
        assert_eq!(a.gains, b.gains);
        assert!(a.evaluations <= 24);
        assert!(a.validation.0.is_finite() && a.validation.1.is_finite());
    }

    #[test]
    fn the_light_plant_hovers_on_the_light_thrust_with_nominal_inertias() {
        let (p, n) = (light_plant(LIGHT_HOVER), HeliParams::default());
        assert!((p.hover_thrust() - LIGHT_HOVER).abs() < 1e-9);
        assert_eq!(HeliParams { m_w: n.m_w, ..p }, n);
        for profile in ["paper", "rig"] {
            let profile = Profile::builtin(profile).unwrap();
            let env = envelope(&Gains::default(), &profile);
            let why = feasibility(
                &p,
                &Scenario::builtin("nominal").unwrap(),
                &env,
                &Margins::default(),
            );
            assert!(!why.any(), "{}: {why:?}", profile.name);
        }
    }

    #[test]
    fn training_set_holds_the_listed_cases_and_only_feasible_plants() {
        let paper = Profile::builtin("paper").unwrap();
        let rig = Profile::builtin("rig").unwrap();
        let gains = Gains::default();
        let cases = training_set(&[paper.clone(), rig.clone()], &gains).unwrap();
        let labels: Vec<&str> = cases.iter().map(|c| c.label.as_str()).collect();
        for l in [
            "paper/nominal",
            "paper/nominal+flight",
            "paper/mass-half",
            "paper/mass-double",
            "paper/mass-double+flight",
            "paper/disturbance",
            "paper/disturbance+flight",
            "paper/sequence",
            "paper/sequence+flight",
            "paper/mass-half+flight",
            "rig/mass-half+flight",
            "paper/light+flight",
            "paper/mission+flight",
            "paper/reverse-thrust",
            "rig/light+flight",
            "rig/gain0.67",
            "rig/delay20ms",
        ] {
            assert!(labels.contains(&l), "{l} in {labels:?}");
        }
        // Doubling the mass needs more than the rig's rotors give: left out.
        assert!(!labels.contains(&"rig/mass-double"));
        // The reverse-thrust plant only where the autopilot reverses the thrust.
        let rig_gains = Gains::tuned("rig").unwrap();
        assert!(!rig_gains.autopilot.reverse_thrust);
        let rig_cases = training_set(std::slice::from_ref(&rig), &rig_gains).unwrap();
        assert!(
            rig_cases
                .iter()
                .all(|c| !c.label.ends_with("/reverse-thrust"))
        );
        assert_eq!(rig_cases.len(), 29);
        assert!(light_plant(REVERSE_HOVER).gravity_torque() > 0.0);
        assert!(!labels.contains(&"rig/mass-double+flight"));
        // With the default gains (thrust reversal on) the rig's set holds the reverse-thrust
        // plant too; with its own gains 29 runs (below).
        for (p, runs) in [("paper", 32), ("rig", 30)] {
            let n = cases
                .iter()
                .filter(|c| c.label.starts_with(&format!("{p}/draw")))
                .count();
            assert_eq!(n, DRAWS);
            let all = cases
                .iter()
                .filter(|c| c.label.starts_with(&format!("{p}/")));
            assert_eq!(all.count(), runs, "{p}");
        }
        // Every draw is one `montecarlo` classifies as feasible (the rig's first feasible
        // draw of seed 101 is its 10th: an unclassified set would be mostly impossible plants).
        for c in cases.iter().filter(|c| c.label.contains("draw")) {
            let plant = c.scenario.plant_params(&c.nominal);
            let env = envelope(&gains, &c.profile);
            let why = feasibility(&plant, &c.scenario, &env, &Margins::default());
            assert!(!why.any(), "{}: {why:?}", c.label);
        }
        // Validation draws are other draws: other labels, and no plant of one set is a plant
        // of the other (the labels alone would differ for identical draws).
        let v = validation_set(&[paper], &gains).unwrap();
        // Its disturbance test is the training one reversed: every step of the other sign,
        // half a second later.
        let reversed = v
            .iter()
            .find(|c| c.label == "paper/disturbance-reversed+flight")
            .expect("the reversed disturbance test");
        let training = Scenario::builtin("disturbance").unwrap();
        assert_eq!(
            reversed.scenario.disturbances.len(),
            training.disturbances.len()
        );
        for (r, t) in reversed
            .scenario
            .disturbances
            .iter()
            .zip(&training.disturbances)
        {
            assert!((r.t - t.t - 0.5).abs() < 1e-12);
            match (r.kind, t.kind) {
                (
                    DisturbanceKind::Acceleration { magnitude: a, .. },
                    DisturbanceKind::Acceleration { magnitude: b, .. },
                ) => assert!(a < 0.0 && (a + b).abs() < 1e-12),
                other => panic!("{other:?}"),
            }
        }
        assert!(v.iter().all(|c| !labels.contains(&c.label.as_str())));
        let drawn = |c: &&Case| c.label.contains("draw");
        assert!(v.iter().filter(drawn).count() >= DRAWS);
        for t in cases.iter().filter(drawn) {
            for w in v.iter().filter(drawn) {
                assert!(
                    t.nominal != w.nominal,
                    "{} and {} fly one plant",
                    t.label,
                    w.label
                );
            }
        }
    }
}
