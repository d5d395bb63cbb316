//! The paper's adaptive interval type-2 fuzzy controller (eqs 7–21), one law per axis, and
//! its type-1 ablation (`t1`: the same controller with a zero footprint of uncertainty).
//!
//! Per axis the law is
//!
//! v = Φ̂(e, ė)ᵀ Ŵ − K (ė + λ e)                                   (eq. 19 + PD backbone)
//!
//! Ŵ̇ = −Γ Φ̂ Bᵀ P E = −Γ ⊙ Φ̂ η̂ (P₂₁ e + P₂₂ ė),  Ŵ clipped to ±`weight_limit`   (eq. 20)
//!
//! (with `leakage` σ > 0 each fuzzy weight also moves by −σ Φ̂_k Ŵ_k: not in the paper),
//!
//! with P solving AᵀP + PA = −Q for A = [[0, 1], [−K_p, −K_d]] (eq. 21). The PD term is
//! Table 2's K read as Remark 2's start-up gains (see docs/control.md for every reading).

use super::autopilot::{AutopilotConfig, Decoupled};
use super::fuzzy::{Active, FuzzySystem, InputSets, RuleTable, SparseRegressor};
use super::kind::ControllerKind;
use super::spec::{self, E, GainSpec, P, Rule, Search, Spec, T};
use super::{AxisInput, AxisLaw, Controller, FreeGain, Limits, Tunable, lyapunov};
use crate::{axes, backbone_k, backbone_lambda, gain};
use serde::{Deserialize, Serialize};

/// Settings of one axis of the adaptive IT2 fuzzy controller. An axis table in a gains file
/// must be complete: each axis has its own defaults, so a partial table is refused rather
/// than silently completed with another axis's values.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct It2AxisConfig {
    /// PD backbone gain K, N·s/rad (Table 2: K_ε, K_ψ, K_θ = 25, 2.5, 3).
    pub k: f64,
    /// Sliding-surface slope λ of the backbone's ė + λe, 1/s.
    pub lambda: f64,
    /// η̂, the estimate of 1/μ scaling B = [0, η̂]ᵀ (Table 2: η_ε, η_ψ, η_θ = 40, 12, 16).
    pub eta: f64,
    /// Adaptation gains Γ per output level NL…PL (Table 2), or per rule level with `Full`.
    pub gamma: [f64; 7],
    /// Common factor on Γ (1 = Table 2), the tuner's handle on the adaptation speed.
    pub gamma_scale: f64,
    /// K_p of the reference error dynamics A (eq. 21), 1/s².
    pub kp: f64,
    /// K_d of the reference error dynamics A (eq. 21), 1/s.
    pub kd: f64,
    /// Diagonal of Q > 0 in AᵀP + PA = −Q.
    pub q: [f64; 2],
    /// Bound on every weight |Ŵ_k|, N (projection by clipping keeps weights finite).
    pub weight_limit: f64,
    /// Leakage σ of the fuzzy weights, 1/s (not in the paper; 0 = eq. 20 as written): each
    /// step also moves Ŵ_k by −σ Φ̂_k Ŵ_k, so a weight forgets in proportion to how much its
    /// rule fires (a local σ-modification; the gravity weight keeps no leakage). Without it
    /// the rules that fire only in transients keep whatever each transient taught them, and
    /// on the rig their sum drifted over a two-minute mission into a travel–pitch limit cycle
    /// at the rotor limits (docs/control.md §4.4).
    #[serde(default)]
    pub leakage: f64,
    /// Undo an adaptation step that pushed the output further into saturation (weight
    /// anti-windup; not in the paper). Without it, weights keep integrating while the rotors
    /// are at their limit and the loop relaxes into a slow oscillation on the rig.
    #[serde(default = "enabled")]
    pub freeze_when_saturated: bool,
    /// Membership centres on e, rad (Section 4.1).
    pub error_centres: [f64; 5],
    /// Membership centres on ė, rad/s (Section 4.1, with the sign typo corrected).
    pub rate_centres: [f64; 5],
    /// Footprint of uncertainty of every set, in [0, 1); 0 makes the system type-1.
    pub fou: f64,
    /// Rule table.
    pub rules: RuleTable,
    /// An adapted gravity regressor beside the fuzzy weights (not in the paper; a structure
    /// option of issue 7's ablation, docs/control.md §4.4). Absent: the paper's law.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gravity: Option<GravityTerm>,
    /// Tune the reference error dynamics A of eq. 21 on their own (K_p = λ_A², K_d = 2λ_A,
    /// λ_A a free gain `error_lambda`) instead of tying them to the backbone's λ. A tuner
    /// option only: the law always uses `kp`, `kd` as given.
    #[serde(default, skip_serializing_if = "is_false")]
    pub free_error_dynamics: bool,
}

/// Which gravity regressor φ_g the law adds: v gains φ_g ŵ_g, adapted like a fuzzy weight,
/// ŵ̇_g = −γ_g φ_g η̂ (P₂₁ e + P₂₂ ė), clipped to ±`weight_limit`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum GravityRegressor {
    /// φ_g = 1: a constant bias (the hover thrust at any one elevation).
    Constant,
    /// φ_g = cos ε: the gravity torque of eq. 1a, G cos ε (exact for the elevation axis).
    Cos,
}

/// The gravity term of an axis law.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GravityTerm {
    /// φ_g.
    pub regressor: GravityRegressor,
    /// Adaptation gain γ_g > 0 (its own: Γ is per fuzzy level).
    pub gamma: f64,
}

impl GravityTerm {
    /// φ_g given cos ε.
    fn phi(&self, cos_elevation: f64) -> f64 {
        match self.regressor {
            GravityRegressor::Constant => 1.0,
            GravityRegressor::Cos => cos_elevation,
        }
    }
}

/// The error membership centres of Section 4.1, rad.
pub const PAPER_ERROR_CENTRES: [f64; 5] = [-1e-2, -5e-3, 0.0, 5e-3, 1e-2];

fn enabled() -> bool {
    true
}

fn is_false(b: &bool) -> bool {
    !*b
}

const GAMMA_EPS_PSI: [f64; 7] = [0.75, 0.5, 0.3, 0.2, 0.3, 0.5, 0.75];
const GAMMA_THETA: [f64; 7] = [0.5, 0.4, 0.2, 0.1, 0.2, 0.4, 0.5];

impl Default for It2AxisConfig {
    fn default() -> Self {
        Self::elevation()
    }
}

impl It2AxisConfig {
    fn base(k: f64, lambda: f64, eta: f64, gamma: [f64; 7]) -> Self {
        Self {
            k,
            lambda,
            eta,
            gamma,
            gamma_scale: 1.0,
            kp: lambda * lambda,
            kd: 2.0 * lambda,
            q: [50.0, 50.0],
            weight_limit: 20.0,
            leakage: 0.0,
            freeze_when_saturated: true,
            error_centres: PAPER_ERROR_CENTRES,
            rate_centres: [-2.0, -0.5, 0.0, 0.5, 2.0],
            fou: 0.3,
            rules: RuleTable::Full,
            gravity: None,
            free_error_dynamics: false,
        }
    }

    /// Defaults of the elevation axis (Table 2's ε column).
    pub fn elevation() -> Self {
        Self::base(25.0, 2.0, 40.0, GAMMA_EPS_PSI)
    }

    /// Defaults of the travel axis (Table 2's ψ column).
    pub fn travel() -> Self {
        Self::base(2.5, 1.0, 12.0, GAMMA_EPS_PSI)
    }

    /// Defaults of the pitch axis (Table 2's θ column).
    pub fn pitch() -> Self {
        Self::base(3.0, 5.0, 16.0, GAMMA_THETA)
    }

    /// The fuzzy antecedent this axis uses.
    pub fn fuzzy(&self) -> FuzzySystem {
        FuzzySystem {
            error: InputSets {
                centres: self.error_centres,
                fou: self.fou,
            },
            rate: InputSets {
                centres: self.rate_centres,
                fou: self.fou,
            },
            rules: self.rules,
        }
    }

    /// Check every field; the message names the bad field and the accepted range.
    pub fn validate(&self) -> Result<(), String> {
        Self::SPEC.validate(self, "")
    }

    /// The spec rows (control::spec): PARAM `IT2_<axis>_<suffix>` (and `T1_…`, without FOU);
    /// the tuner's handles per axis: the backbone gain K ∈ [0.1, 200], its slope
    /// λ ∈ [0.1, 50] (the reference error dynamics of eq. 21 follow as K_p = λ², K_d = 2λ,
    /// unless `free_error_dynamics` makes λ_A = √K_p a handle of its own), the adaptation
    /// speed `gamma_scale` ∈ [10⁻³, 10³], the shape of Q (`q_ratio` = Q₂₂ / Q₁₁ ∈ [10⁻³, 10],
    /// which sets the ratio P₂₂ / P₂₁, i.e. the time constant of the error combination that
    /// drives the adaptation), the scale of the error universe (`error_scale` ∈ [0.1, 100]:
    /// the error centres are Section 4.1's times this factor, the usual input scaling factor
    /// of a fuzzy controller) and the gravity term's γ_g when there is one, all log-scale;
    /// for a type-2 configuration also the footprint shared by every set ([`FOU_SEARCH`]).
    /// The gravity term's PARAM `GGAMMA` is a row of its own (`gravity.gamma`, never
    /// searched): present whatever the structure, it reads 0 where there is no term, and a
    /// ground station turns the term on (cos ε) or off through it.
    /// (The scale of Q is left out: Γ, η̂ and Q₁₁ act on the adaptation only through their
    /// product, which `gamma_scale` already spans.)
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        backbone_k!("PD backbone gain K (Table 2)"), backbone_lambda!(),
        gain!(eta, "", Positive, "eta-hat, scaling of B = [0, eta] (Table 2)").param("ETA", 0.01, 1000.0),
        gain!(gamma_scale, "", Positive, "factor on the adaptation gains Gamma").param("GSCALE", 0.0001, 1000.0).search(1e-3, 1e3),
        gain!(q[0], "", Positive, "Q11 of A^T P + P A = -Q"),
        gain!(q[1], "", Positive, "Q22 of A^T P + P A = -Q"),
        GainSpec::new("q_ratio", "", Rule::Positive, "Q22 / Q11, the shape of Q",
            |a: &Self| Some(a.q[1] / a.q[0]), |a, v| a.q[1] = a.q[0] * v).search(1e-3, 10.0),
        gain!(kp, "1/s^2", Positive, "Kp of the error dynamics A (eq. 21)").param("KP", 0.001, 10000.0),
        gain!(kd, "1/s", Positive, "Kd of the error dynamics A (eq. 21)").param("KD", 0.001, 1000.0),
        gain!(weight_limit, "N", Positive, "bound on every fuzzy weight |W|").param("WLIM", 0.01, 1000.0),
        gain!(fou, "", Fraction, "footprint of uncertainty of the fuzzy sets").param("FOU", 0.0, 0.99),
        gain!(leakage, "1/s", NonNegative, "leakage sigma of the fuzzy weights (0 = eq. 20)").param("LEAK", 0.0, 10.0),
        GainSpec::new("error_scale", "", Rule::Positive, "error centres / Section 4.1's",
            |a: &Self| Some(a.error_centres[4] / PAPER_ERROR_CENTRES[4]),
            |a, v| a.error_centres = PAPER_ERROR_CENTRES.map(|c| c * v)).search(0.1, 100.0),
        GainSpec::new("error_lambda", "1/s", Rule::Positive, "lambda_A of A (with free_error_dynamics)",
            |a: &Self| a.free_error_dynamics.then(|| a.kp.sqrt()),
            |a, v| (a.kp, a.kd) = (v * v, 2.0 * v)).search(0.1, 50.0),
        GainSpec::new("gravity_gamma", "", Rule::Positive, "gamma_g of the gravity term (with gravity)",
            |a: &Self| a.gravity.map(|g| g.gamma),
            |a, v| if let Some(g) = a.gravity.as_mut() { g.gamma = v }).search(1e-3, 1e3),
        GainSpec::new("gravity.gamma", "", Rule::NonNegative,
            "gamma_g of the gravity term (0 = none; > 0 where none adds the cos(epsilon) term)",
            |a: &Self| Some(a.gravity.map_or(0.0, |g| g.gamma)), Self::set_gravity_gamma)
            .param("GGAMMA", 0.0, 1000.0),
    ])
    .checked(Self::check)
    .after_search(Self::tie_error_dynamics);

    /// Γ non-negative and the fuzzy sets valid.
    fn check(&self) -> Result<(), String> {
        if !self.gamma.iter().all(|g| g.is_finite() && *g >= 0.0) {
            return Err(format!(
                "gamma must be finite and >= 0, got {:?}",
                self.gamma
            ));
        }
        self.fuzzy().validate()
    }

    /// The PARAM of the gravity term: γ_g = `v` > 0 keeps the regressor (φ_g = cos ε, eq.
    /// 1a's, where there was no term), 0 removes the term (the paper's law).
    fn set_gravity_gamma(&mut self, v: f64) {
        let regressor = self.gravity.map_or(GravityRegressor::Cos, |g| g.regressor);
        self.gravity = (v > 0.0).then_some(GravityTerm {
            regressor,
            gamma: v,
        });
    }

    /// After the tuner set λ: K_p = λ², K_d = 2λ, unless λ_A is free.
    fn tie_error_dynamics(&mut self) {
        if !self.free_error_dynamics {
            (self.kp, self.kd) = (self.lambda * self.lambda, 2.0 * self.lambda);
        }
    }
}

/// How the tuner searches the footprint shared by every set of a type-2 configuration
/// (linear: it spans less than a decade, from the type-1 system at 0).
pub const FOU_SEARCH: Search = Search {
    name: None,
    min: 0.0,
    max: 0.45,
    log: false,
};

/// Settings of the three axes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct It2Config {
    /// Elevation law (produces v1).
    pub elevation: It2AxisConfig,
    /// Pitch law (produces u2).
    pub pitch: It2AxisConfig,
    /// Travel law (produces v2).
    pub travel: It2AxisConfig,
}

impl Default for It2Config {
    fn default() -> Self {
        Self {
            elevation: It2AxisConfig::elevation(),
            pitch: It2AxisConfig::pitch(),
            travel: It2AxisConfig::travel(),
        }
    }
}

impl It2Config {
    /// The type-1 ablation: the same controller with every footprint set to zero.
    pub fn type1(&self) -> Self {
        let mut c = self.clone();
        for a in [&mut c.elevation, &mut c.pitch, &mut c.travel] {
            a.fou = 0.0;
        }
        c
    }

    /// Whether any set has a footprint (a type-2 system); the tuner then adjusts it.
    pub fn is_type2(&self) -> bool {
        [&self.elevation, &self.pitch, &self.travel]
            .iter()
            .any(|a| a.fou > 0.0)
    }

    /// Validate the three axes; the message names the field as `axis.field`.
    pub fn validate(&self) -> Result<(), String> {
        spec::validate(self)
    }

    /// Build the controller as `kind` (`it2`, or `t1` for a type-1 configuration).
    pub fn build(
        &self,
        kind: ControllerKind,
        autopilot: AutopilotConfig,
    ) -> Result<Box<dyn Controller>, String> {
        self.validate()?;
        Ok(Box::new(Decoupled::new(
            kind,
            autopilot,
            Box::new(It2Law::new(&self.elevation)?),
            Box::new(It2Law::new(&self.pitch)?),
            Box::new(It2Law::new(&self.travel)?),
        )))
    }
}

axes!(It2Config {
    elevation: E => It2AxisConfig::SPEC,
    pitch: P => It2AxisConfig::SPEC,
    travel: T => It2AxisConfig::SPEC,
});

/// The searched rows of [`It2AxisConfig::SPEC`], axis after axis, then for a type-2
/// configuration the shared footprint `fou` ([`FOU_SEARCH`]).
impl Tunable for It2Config {
    fn free_gains(&self) -> Vec<FreeGain> {
        let mut out = spec::free_gains(self);
        if self.is_type2() {
            out.push(FOU_SEARCH.free_gain("fou".into(), self.elevation.fou));
        }
        out
    }

    fn set_free_gains(&mut self, values: &[f64]) {
        let type2 = self.is_type2();
        let used = spec::set_free_gains(self, values);
        if let (true, Some(&fou)) = (type2, values.get(used)) {
            for a in [&mut self.elevation, &mut self.pitch, &mut self.travel] {
                a.fou = fou;
            }
        }
    }
}

/// One axis of the adaptive IT2 fuzzy controller.
#[derive(Debug, Clone)]
pub struct It2Law {
    k: f64,
    lambda: f64,
    eta: f64,
    gamma: Vec<f64>,
    p21: f64,
    p22: f64,
    weight_limit: f64,
    /// σ of the fuzzy weights' leakage.
    leakage: f64,
    freeze_when_saturated: bool,
    fuzzy: FuzzySystem,
    /// `fuzzy`'s sparse regressor, precomputed.
    sparse: SparseRegressor,
    /// Fuzzy consequents (the rule table's outputs); with a gravity term its weight follows.
    rules: usize,
    gravity: Option<GravityTerm>,
    weights: Vec<f64>,
    /// The weights the last adaptation step moved and their values before it (for the
    /// saturation freeze): every other weight was left as it was.
    previous: Moved,
    phi: Vec<f64>,
    /// The entries of `phi`'s fuzzy part that can be non-zero (the last sparse regressor's
    /// active set), so the next one zeroes only those; `None`: any may be.
    phi_support: Option<Active>,
}

/// Weights one adaptation step moved: index and value before the step, ascending by index.
/// At most the four consequents a sparse regressor can make non-zero plus the gravity
/// weight; `all` when the step moved every weight (the dense fall-back), with their old
/// values in `dense`.
#[derive(Debug, Clone, Default)]
struct Moved {
    sparse: [(usize, f64); 5],
    len: usize,
    all: bool,
    dense: Vec<f64>,
}

impl It2Law {
    /// Build the law, solving the Lyapunov equation (21) for P.
    pub fn new(cfg: &It2AxisConfig) -> Result<Self, String> {
        cfg.validate()?;
        let p = lyapunov::solve_error_dynamics(cfg.kp, cfg.kd, cfg.q)
            .ok_or_else(|| format!("no Lyapunov solution for kp={} kd={}", cfg.kp, cfg.kd))?;
        let rules = cfg.rules.outputs();
        let mut gamma: Vec<f64> = (0..rules)
            .map(|k| {
                let level = match cfg.rules {
                    RuleTable::Diagonal => k,
                    RuleTable::Full => RuleTable::level(k / 5, k % 5),
                };
                cfg.gamma[level] * cfg.gamma_scale
            })
            .collect();
        gamma.extend(cfg.gravity.map(|g| g.gamma));
        let n = gamma.len();
        Ok(Self {
            k: cfg.k,
            lambda: cfg.lambda,
            eta: cfg.eta,
            gamma,
            p21: p[1][0],
            p22: p[1][1],
            weight_limit: cfg.weight_limit,
            leakage: cfg.leakage,
            freeze_when_saturated: cfg.freeze_when_saturated,
            fuzzy: cfg.fuzzy(),
            sparse: SparseRegressor::new(&cfg.fuzzy()),
            rules,
            gravity: cfg.gravity,
            weights: vec![0.0; n],
            previous: Moved::default(),
            phi: vec![0.0; n],
            phi_support: None,
        })
    }

    /// The regressor Φ̂ computed at the last update (with a gravity term, φ_g last; for tests).
    #[cfg(test)]
    pub fn regressor(&self) -> &[f64] {
        &self.phi
    }

    fn backbone(&self, input: &AxisInput) -> f64 {
        -self.k * (input.de + self.lambda * input.e)
    }

    /// Φ̂ᵀŴ with the weights before this period's step (eq. 19), then the step of eq. (20),
    /// visiting only the entries of Φ̂ that can be non-zero (`active` and the gravity
    /// weight), in index order. Bit-identical to [`It2Law::adapt_dense`]: the other products
    /// Φ̂_k Ŵ_k are ±0 and leave the sum as it is, and with e1 finite the other weights move
    /// by ±0.
    fn adapt_sparse(&mut self, active: &Active, e1: f64, dt: f64) -> f64 {
        let moved = &mut self.previous;
        moved.all = false;
        moved.len = 0;
        for k in active.indices() {
            moved.sparse[moved.len].0 = k;
            moved.len += 1;
        }
        if self.gravity.is_some() {
            moved.sparse[moved.len].0 = self.rules;
            moved.len += 1;
        }
        let entries = &mut moved.sparse[..moved.len];
        let fuzzy = entries
            .iter()
            .fold(-0.0, |s, &(k, _)| s + self.phi[k] * self.weights[k]);
        let (lim, rules) = (self.weight_limit, self.rules);
        let leak = dt * self.leakage;
        for (k, old) in entries.iter_mut() {
            let w = &mut self.weights[*k];
            *old = *w;
            let step = dt * self.gamma[*k] * self.phi[*k] * e1;
            let leak = if *k < rules { leak } else { 0.0 };
            *w = adapted(*w, step, leak, self.phi[*k], lim);
        }
        fuzzy
    }

    /// [`It2Law::adapt_sparse`] over every weight (eqs 19–20 as written): when the sparse
    /// regressor gave no active set or e1 is not finite (a weight with Φ̂_k = 0 then
    /// becomes NaN, as the equations say).
    fn adapt_dense(&mut self, e1: f64, dt: f64) -> f64 {
        let fuzzy = self.phi.iter().zip(&self.weights).map(|(p, w)| p * w).sum();
        self.previous.all = true;
        self.previous.dense.clone_from(&self.weights);
        let (lim, rules) = (self.weight_limit, self.rules);
        let leak = dt * self.leakage;
        let triples = self.weights.iter_mut().zip(&self.gamma).zip(&self.phi);
        for (k, ((w, g), p)) in triples.enumerate() {
            let leak = if k < rules { leak } else { 0.0 };
            *w = adapted(*w, dt * g * p * e1, leak, *p, lim);
        }
        fuzzy
    }
}

/// One weight after one step of eq. (20): Ŵ_k − `step` (dt Γ_k Φ̂_k e1), with the leakage
/// −`leak` Φ̂_k Ŵ_k (`leak` = dt σ; 0 for none), clipped to ±`lim`.
#[inline]
fn adapted(w: f64, step: f64, leak: f64, phi: f64, lim: f64) -> f64 {
    if leak > 0.0 {
        (w - step - leak * phi * w).clamp(-lim, lim)
    } else {
        (w - step).clamp(-lim, lim)
    }
}

impl AxisLaw for It2Law {
    fn update(&mut self, input: &AxisInput, dt: f64) -> f64 {
        if !(input.e.is_finite() && input.de.is_finite()) {
            // Leave the weights untouched; the autopilot substitutes its safe output.
            return f64::NAN;
        }
        let active = self.sparse.regressor_over(
            input.e,
            input.de,
            &mut self.phi[..self.rules],
            self.phi_support.as_ref(),
        );
        if active.is_none() {
            self.fuzzy
                .regressor_dense(input.e, input.de, &mut self.phi[..self.rules]);
        }
        self.phi_support = active;
        if let Some(g) = self.gravity {
            self.phi[self.rules] = g.phi(input.cos_elevation);
        }
        let e1 = self.eta * (self.p21 * input.e + self.p22 * input.de);
        let fuzzy = match active {
            Some(active) if e1.is_finite() => self.adapt_sparse(&active, e1, dt),
            _ => self.adapt_dense(e1, dt),
        };
        fuzzy + self.backbone(input)
    }

    /// Weight anti-windup: undo this tick's adaptation step when it moved the fuzzy output
    /// Φ̂ᵀŴ further into a limit the autopilot reports active.
    fn applied(&mut self, limits: Limits) {
        if !self.freeze_when_saturated || !limits.any() {
            return;
        }
        let prev = &self.previous;
        let push = if prev.all {
            self.phi
                .iter()
                .zip(self.weights.iter().zip(&prev.dense))
                .map(|(p, (w, w0))| p * (w - w0))
                .sum()
        } else {
            prev.sparse[..prev.len]
                .iter()
                .fold(-0.0, |s, &(k, w0)| s + self.phi[k] * (self.weights[k] - w0))
        };
        if limits.pushed_by(push) {
            if prev.all {
                self.weights.copy_from_slice(&prev.dense);
            } else {
                for &(k, w0) in &prev.sparse[..prev.len] {
                    self.weights[k] = w0;
                }
            }
        }
    }

    fn reset(&mut self) {
        self.weights.iter_mut().for_each(|w| *w = 0.0);
        self.previous = Moved::default();
    }

    fn preset(&mut self, input: &AxisInput, value: f64) {
        // Φ̂ sums to one, so equal weights c give a fuzzy output of exactly c (a gravity
        // weight starts from zero).
        let c = value - self.backbone(input);
        if c.is_finite() {
            let lim = self.weight_limit;
            self.weights.iter_mut().for_each(|w| *w = 0.0);
            self.weights[..self.rules]
                .iter_mut()
                .for_each(|w| *w = c.clamp(-lim, lim));
        }
    }

    fn weights(&self) -> Vec<f64> {
        self.weights.clone()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Eqs (19)–(20) and the anti-windup with loops over all weights (the law before its
    /// loops were made sparse; the same regressor): [`It2Law`] must equal it bit for bit.
    struct DenseLaw {
        law: It2Law,
        previous: Vec<f64>,
    }

    impl DenseLaw {
        fn update(&mut self, input: &AxisInput, dt: f64) -> f64 {
            let l = &mut self.law;
            l.fuzzy.regressor(input.e, input.de, &mut l.phi[..l.rules]);
            if let Some(g) = l.gravity {
                l.phi[l.rules] = g.phi(input.cos_elevation);
            }
            let fuzzy: f64 = l.phi.iter().zip(&l.weights).map(|(p, w)| p * w).sum();
            let e1 = l.eta * (l.p21 * input.e + l.p22 * input.de);
            let lim = l.weight_limit;
            self.previous.copy_from_slice(&l.weights);
            let leak = dt * l.leakage;
            let rules = l.rules;
            for (k, ((w, g), p)) in l.weights.iter_mut().zip(&l.gamma).zip(&l.phi).enumerate() {
                let leak = if k < rules { leak } else { 0.0 };
                *w = adapted(*w, dt * g * p * e1, leak, *p, lim);
            }
            fuzzy + l.backbone(input)
        }

        fn applied(&mut self, limits: Limits) {
            let l = &mut self.law;
            if !l.freeze_when_saturated || !limits.any() {
                return;
            }
            let push: f64 = l
                .phi
                .iter()
                .zip(l.weights.iter().zip(&self.previous))
                .map(|(p, (w, w0))| p * (w - w0))
                .sum();
            if limits.pushed_by(push) {
                l.weights.copy_from_slice(&self.previous);
            }
        }
    }

    proptest! {
        /// The sparse adaptation (only the entries of Φ̂ that can be non-zero visited) gives
        /// the same outputs and weights, bit for bit, as the loops over all weights, over
        /// random error sequences with random saturation, for both rule tables, with and
        /// without a gravity term.
        #[test]
        fn sparse_adaptation_equals_the_dense_loops_bit_for_bit(
            steps in proptest::collection::vec(
                (-0.05f64..0.05, -3.0f64..3.0, -1.0f64..1.0, 0u8..4), 1..200),
            diagonal in any::<bool>(), gravity in any::<bool>(), fou in 0.0f64..0.9,
            gamma_scale in 0.1f64..300.0,
            leakage in prop_oneof![Just(0.0), 0.0f64..2.0],
        ) {
            let cfg = It2AxisConfig {
                rules: if diagonal { RuleTable::Diagonal } else { RuleTable::Full },
                gravity: gravity.then_some(GravityTerm { regressor: GravityRegressor::Cos, gamma: 3.0 }),
                fou,
                gamma_scale,
                leakage,
                ..It2AxisConfig::elevation()
            };
            let mut fast = It2Law::new(&cfg).unwrap();
            let law = It2Law::new(&cfg).unwrap();
            let mut dense = DenseLaw { previous: law.weights.clone(), law };
            for (e, de, elevation, sat) in steps {
                let i = AxisInput { e, de, elevation, cos_elevation: elevation.cos(), ..Default::default() };
                let (a, b) = (fast.update(&i, 0.01), dense.update(&i, 0.01));
                prop_assert_eq!(a.to_bits(), b.to_bits());
                let limits = Limits { upper: sat & 1 != 0, lower: sat & 2 != 0 };
                fast.applied(limits);
                dense.applied(limits);
                let bits = |w: &[f64]| w.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&fast.weights), bits(&dense.law.weights));
            }
        }
    }

    fn input(e: f64, de: f64) -> AxisInput {
        AxisInput {
            e,
            de,
            ..Default::default()
        }
    }

    #[test]
    fn zero_weights_give_the_pd_backbone() {
        let mut law = It2Law::new(&It2AxisConfig::elevation()).unwrap();
        let v = law.update(&input(0.01, -0.1), 0.01);
        assert!((v - (-25.0 * (-0.1 + 2.0 * 0.01))).abs() < 1e-12);
    }

    #[test]
    fn adaptation_moves_weights_against_the_error() {
        let mut law = It2Law::new(&It2AxisConfig::elevation()).unwrap();
        for _ in 0..10 {
            law.update(&input(-0.02, 0.0), 0.01);
        }
        // Below the reference: the weights (the thrust bias) must grow.
        assert!(law.weights().iter().sum::<f64>() > 0.0);
    }

    #[test]
    fn weights_stay_bounded_and_finite() {
        let mut law = It2Law::new(&It2AxisConfig::elevation()).unwrap();
        for i in 0..100_000 {
            law.update(&input(-1.0, (i as f64).sin()), 0.01);
        }
        assert!(
            law.weights()
                .iter()
                .all(|w| w.is_finite() && w.abs() <= 20.0)
        );
        let before = law.weights();
        assert!(law.update(&input(f64::NAN, 0.0), 0.01).is_nan());
        assert_eq!(law.weights(), before);
    }

    /// A periodic transient whose adaptation does not average out: eq. 20 alone walks the
    /// weights to their bound; with leakage they settle on an orbit well inside it, and the
    /// gravity weight (no leakage) keeps learning as before.
    #[test]
    fn leakage_keeps_the_weights_of_transients_from_drifting() {
        let run = |leakage: f64| {
            let cfg = It2AxisConfig {
                leakage,
                gravity: Some(GravityTerm {
                    regressor: GravityRegressor::Constant,
                    gamma: 1.0,
                }),
                ..It2AxisConfig::travel()
            };
            let mut law = It2Law::new(&cfg).unwrap();
            for i in 0..200_000 {
                let t = i as f64 * 0.01;
                let i = AxisInput {
                    e: 0.01 * t.sin() + 0.004 * (2.0 * t).cos(),
                    de: 0.01 * t.cos() - 0.008 * (2.0 * t).sin(),
                    cos_elevation: 1.0,
                    ..Default::default()
                };
                law.update(&i, 0.01);
            }
            let w = law.weights();
            let fuzzy = w[..w.len() - 1].iter().fold(0.0_f64, |m, x| m.max(x.abs()));
            (fuzzy, w[w.len() - 1])
        };
        let (drift, g0) = run(0.0);
        let (kept, g1) = run(0.5);
        eprintln!("max |w| without leakage {drift}, with {kept}");
        assert!(drift > 5.0, "{drift}");
        assert!(kept < 0.5 * drift, "{kept} vs {drift}");
        assert!(g0.is_finite() && g1.is_finite() && g1.abs() > 0.0);
    }

    #[test]
    fn adaptation_is_frozen_while_it_would_deepen_saturation() {
        let mut law = It2Law::new(&It2AxisConfig::elevation()).unwrap();
        // Far below the reference the law wants more thrust than can be applied.
        let upper = Limits {
            upper: true,
            lower: false,
        };
        law.update(&input(-0.5, 0.0), 0.01);
        law.applied(upper);
        assert!(
            law.weights().iter().all(|w| w.abs() < f64::MIN_POSITIVE),
            "frozen: {:?}",
            law.weights()
        );
        // A limit on the other side does not stop a step that leaves it.
        law.update(&input(-0.5, 0.0), 0.01);
        law.applied(Limits {
            upper: false,
            lower: true,
        });
        let moved = law.weights().iter().sum::<f64>();
        assert!(moved > 0.0);
        // Unsaturated, the same step adapts.
        law.update(&input(-0.5, 0.0), 0.01);
        law.applied(Limits::FREE);
        assert!(law.weights().iter().sum::<f64>() > moved);
    }

    #[test]
    fn preset_gives_the_requested_output() {
        let mut law = It2Law::new(&It2AxisConfig::travel()).unwrap();
        let i = input(0.004, 0.3);
        law.preset(&i, 3.5);
        assert!((law.update(&i, 0.0) - 3.5).abs() < 1e-12);
    }

    fn with_gravity(regressor: GravityRegressor) -> It2AxisConfig {
        It2AxisConfig {
            gravity: Some(GravityTerm {
                regressor,
                gamma: 2.0,
            }),
            ..It2AxisConfig::elevation()
        }
    }

    #[test]
    fn gravity_weight_adapts_against_the_error_and_scales_with_cos_elevation() {
        let mut law = It2Law::new(&with_gravity(GravityRegressor::Cos)).unwrap();
        let low = AxisInput {
            elevation: 0.5,
            cos_elevation: 0.5_f64.cos(),
            ..input(-0.02, 0.0)
        };
        // Zero weights: the PD backbone alone.
        let v0 = law.update(&low, 0.01);
        assert!((v0 - (-25.0 * (2.0 * -0.02))).abs() < 1e-12);
        assert!((law.regressor()[25] - 0.5_f64.cos()).abs() < 1e-15);
        for _ in 0..10 {
            law.update(&low, 0.01);
        }
        let w = law.weights();
        assert_eq!(w.len(), 26);
        assert!(w[25] > 0.0, "gravity weight {w:?}");
        // Its contribution is φ_g ŵ_g: the output exceeds the fuzzy part plus the backbone by it.
        let phi: Vec<f64> = law.regressor().to_vec();
        let fuzzy: f64 = phi[..25].iter().zip(&w[..25]).map(|(p, w)| p * w).sum();
        let v = law.update(&low, 0.0);
        assert!((v - (fuzzy + 0.5_f64.cos() * w[25] + v0)).abs() < 1e-12);
    }

    #[test]
    fn constant_gravity_regressor_and_preset_with_a_gravity_weight() {
        let mut law = It2Law::new(&with_gravity(GravityRegressor::Constant)).unwrap();
        let i = AxisInput {
            elevation: 1.0,
            cos_elevation: 1.0_f64.cos(),
            ..input(0.004, 0.3)
        };
        law.preset(&i, 3.5);
        assert!((law.update(&i, 0.0) - 3.5).abs() < 1e-12);
        assert!((law.regressor()[25] - 1.0).abs() < f64::EPSILON);
        let bad = It2AxisConfig {
            gravity: Some(GravityTerm {
                regressor: GravityRegressor::Cos,
                gamma: -1.0,
            }),
            ..It2AxisConfig::elevation()
        };
        assert!(bad.validate().unwrap_err().contains("gravity_gamma"));
    }

    #[test]
    fn structure_options_add_their_free_gains_and_round_trip() {
        let base = It2Config::default();
        assert_eq!(base.free_gains().len(), 16);
        let mut c = base.clone();
        c.elevation = with_gravity(GravityRegressor::Cos);
        for a in [&mut c.elevation, &mut c.pitch, &mut c.travel] {
            a.free_error_dynamics = true;
            a.kp = 9.0;
            a.kd = 6.0;
        }
        let free = c.free_gains();
        let names: Vec<&str> = free.iter().map(|g| g.name.as_str()).collect();
        assert_eq!(free.len(), 16 + 3 + 1);
        assert!(names.contains(&"elevation.gravity_gamma"));
        assert!(names.contains(&"travel.error_lambda"));
        let mut values: Vec<f64> = free.iter().map(|g| g.value).collect();
        let at = names
            .iter()
            .position(|n| *n == "pitch.error_lambda")
            .unwrap();
        values[at] = 4.0;
        c.set_free_gains(&values);
        // A's gains follow λ_A, not the backbone's λ.
        assert!((c.pitch.kp - 16.0).abs() < 1e-12 && (c.pitch.kd - 8.0).abs() < 1e-12);
        assert!((c.travel.kp - 9.0).abs() < 1e-12);
        assert!((c.elevation.gravity.unwrap().gamma - 2.0).abs() < 1e-12);
        // Both options survive a gains file; absent, they are not written at all.
        let text = toml::to_string(&c).unwrap();
        let back: It2Config = toml::from_str(&text).unwrap();
        assert_eq!(back, c);
        let plain = toml::to_string(&base).unwrap();
        assert!(!plain.contains("gravity") && !plain.contains("free_error_dynamics"));
    }
}
