//! `adaptive`: the paper's "adaptive control" baseline ([34]-style), read as Slotine–Li
//! adaptive computed torque on the true regressors of eqs (12)–(15), one law per axis behind
//! the decoupling autopilot (eqs 2–6):
//!
//! v = Ŵᵀ Y − K s,   s = ė + λe,   Ŵ̇ = −Γ Y s  (projected onto the configured box),
//!
//! Y_ε = [ẍ_r, −cos ε] (W_ε = [J_ε/L_a, G/L_a]), Y_ψ = [ẍ_r] (J_ψ/L_a), Y_θ = [ẍ_r] (J_θ/L_h),
//! with ẍ_r = ẍ* − λė: the consistent sign of the paper's ẍ_r (e = x − x*; the printed
//! "+ K_d ė + K_p e" is positive feedback). The law knows the model's *structure*, not its
//! parameters: Ŵ(0) = 0 by default.

use super::autopilot::{AutopilotConfig, Decoupled};
use super::kind::ControllerKind;
use super::spec::{self, E, GainSpec, P, Spec, T};
use super::{AxisInput, AxisLaw, Controller, Limits};
use crate::{axes, backbone_k, backbone_lambda, gain};
use serde::{Deserialize, Serialize};

/// The elevation law, with its two weights Ŵ_ε = [Ŵ_J, Ŵ_G] ≈ [J_ε/L_a, G/L_a].
///
/// No serde `default` on the axis tables: the axes have different defaults, so a partial
/// table would silently take another axis's values; a missing table takes its axis default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveElevationConfig {
    /// Gain K on s = ė + λe, N·s/rad (Table 2's K_ε = 25: the same backbone as `it2`).
    pub k: f64,
    /// Sliding-surface slope λ, 1/s.
    pub lambda: f64,
    /// Adaptation gain of the inertia weight Ŵ_J, N·s⁴/rad³ (Ŵ̇_J = −Γ_J ẍ_r s).
    pub gamma_inertia: f64,
    /// Adaptation gain of the gravity weight Ŵ_G, N/rad (Ŵ̇_G = Γ_G cos ε s).
    pub gamma_gravity: f64,
    /// Box for Ŵ_J ≈ J_ε/L_a (1.57 nominal), N·s²/rad (= kg·m): [min, max].
    pub inertia_bounds: [f64; 2],
    /// Box for Ŵ_G ≈ G/L_a (−4.41 N nominal), N: [min, max].
    pub gravity_bounds: [f64; 2],
    /// Initial Ŵ_J, kg·m (0: no model knowledge).
    pub inertia0: f64,
    /// Initial Ŵ_G, N (0: no model knowledge).
    pub gravity0: f64,
}

/// The pitch or travel law, with its one weight Ŵ ≈ J/L.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AdaptiveAxisConfig {
    /// Gain K on s = ė + λe, N·s/rad (Table 2: K_θ = 3, K_ψ = 2.5).
    pub k: f64,
    /// Sliding-surface slope λ, 1/s.
    pub lambda: f64,
    /// Adaptation gain of the inertia weight Ŵ_J, N·s⁴/rad³ (Ŵ̇_J = −Γ ẍ_r s).
    pub gamma: f64,
    /// Box for Ŵ_J ≈ J/L, kg·m: [min, max] (nominal: ψ 1.57, θ 0.265).
    pub bounds: [f64; 2],
    /// Initial Ŵ_J, kg·m (0: no model knowledge).
    pub w0: f64,
}

/// The `adaptive` controller.
///
/// Defaults: the `it2` backbone (K = 25, 3, 2.5; λ = 2, 5, 1 for ε, θ, ψ), Ŵ(0) = 0, boxes a
/// few times the nominal magnitudes (an engineer knows the orders of magnitude, not the
/// values). Γ from a coarse sweep on the nominal steps: larger travel and pitch Γ learn faster
/// but, with feed-forward, learn from the start-up transient in which the reference asks
/// for ψ̈* = 25 rad/s² while the pitch limit allows ≈ 1.6 rad/s², and the weights wander.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AdaptiveConfig {
    /// Include the reference acceleration ẍ* in ẍ_r = ẍ* − λė (true) or not (ẍ_r = −λė).
    ///
    /// With it the law is true computed torque: once Ŵ_J has been learnt it feeds the
    /// reference's acceleration forward, which makes it much better on the travel axis (the
    /// paper does not say which [34] used, and the ranking against PID depends on it).
    pub acceleration_feedforward: bool,
    /// Undo a tick's adaptation step when the autopilot saturated that axis's output: while
    /// saturated, s no longer reflects the weights' error and Ŵ would wind up to its bound.
    pub freeze_when_saturated: bool,
    /// Elevation law (v1).
    pub elevation: AdaptiveElevationConfig,
    /// Pitch law (u2).
    pub pitch: AdaptiveAxisConfig,
    /// Travel law (v2).
    pub travel: AdaptiveAxisConfig,
}

impl Default for AdaptiveConfig {
    fn default() -> Self {
        Self {
            acceleration_feedforward: true,
            freeze_when_saturated: true,
            elevation: AdaptiveElevationConfig {
                k: 25.0,
                lambda: 2.0,
                gamma_inertia: 2.0,
                gamma_gravity: 50.0,
                inertia_bounds: [0.0, 5.0],
                gravity_bounds: [-20.0, 20.0],
                inertia0: 0.0,
                gravity0: 0.0,
            },
            pitch: AdaptiveAxisConfig {
                k: 3.0,
                lambda: 5.0,
                gamma: 0.005,
                bounds: [0.0, 1.0],
                w0: 0.0,
            },
            travel: AdaptiveAxisConfig {
                k: 2.5,
                lambda: 1.0,
                gamma: 0.2,
                bounds: [0.0, 5.0],
                w0: 0.0,
            },
        }
    }
}

/// The initial weight `w0` inside the box `b` = [min, max], with min <= max.
fn check_box(name: &str, b: [f64; 2], w0: f64) -> Result<(), String> {
    if !(b[0].is_finite() && b[1].is_finite() && b[0] <= b[1]) {
        return Err(format!(
            "{name} must be finite [min, max] with min <= max, got {b:?}"
        ));
    }
    if !(w0.is_finite() && b[0] <= w0 && w0 <= b[1]) {
        return Err(format!("{name}: the initial weight {w0} must lie in {b:?}"));
    }
    Ok(())
}

impl AdaptiveElevationConfig {
    /// The spec rows (control::spec): PARAM `ADP_E_<suffix>`; the tuner's K ∈ [0.1, 200] and
    /// λ ∈ [0.1, 50] (the `it2` ranges) and each Γ over five decades around its default, all
    /// log-scale. Γ = 0 is accepted: that weight is not adapted.
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        backbone_k!("gain K on s = de + lambda e"), backbone_lambda!(),
        gain!(gamma_inertia, "", NonNegative, "adaptation gain of the inertia weight").param("GAM_J", 0.0, 1e6).search(1e-2, 1e3),
        gain!(gamma_gravity, "", NonNegative, "adaptation gain of the gravity weight").param("GAM_G", 0.0, 1e6).search(1e-1, 1e4),
    ])
    .checked(Self::check);

    fn check(&self) -> Result<(), String> {
        check_box("inertia_bounds", self.inertia_bounds, self.inertia0)?;
        check_box("gravity_bounds", self.gravity_bounds, self.gravity0)
    }
}

impl AdaptiveAxisConfig {
    /// The pitch rows: as [`Self::TRAVEL`] with Γ searched over [10⁻⁴, 10].
    pub const PITCH: Spec<Self> = Spec::rows(&Self::rows(1e-4)).checked(Self::check);
    /// The travel rows (control::spec): PARAM `ADP_T_<suffix>`; the tuner's K ∈ [0.1, 200],
    /// λ ∈ [0.1, 50] and Γ ∈ [10⁻³, 10²], all log-scale. Γ = 0: the weight is not adapted.
    pub const TRAVEL: Spec<Self> = Spec::rows(&Self::rows(1e-3)).checked(Self::check);

    /// K, λ and Γ, the latter searched over five decades from `gamma_min`.
    #[rustfmt::skip]
    const fn rows(gamma_min: f64) -> [GainSpec<Self>; 3] {
        [
            backbone_k!("gain K on s = de + lambda e"), backbone_lambda!(),
            gain!(gamma, "", NonNegative, "adaptation gain of the inertia weight").param("GAMMA", 0.0, 1e6).search(gamma_min, gamma_min * 1e5),
        ]
    }

    fn check(&self) -> Result<(), String> {
        check_box("bounds", self.bounds, self.w0)
    }
}

impl AdaptiveConfig {
    /// Check every gain by its spec row, boxes ordered, initial weights inside their boxes.
    pub fn validate(&self) -> Result<(), String> {
        spec::validate(self)
    }

    /// The elevation law.
    pub fn elevation_law(&self) -> AdaptiveLaw {
        let e = &self.elevation;
        AdaptiveLaw {
            k: e.k,
            lambda: e.lambda,
            feedforward: self.acceleration_feedforward,
            freeze: self.freeze_when_saturated,
            n: 2,
            gamma: [e.gamma_inertia, e.gamma_gravity],
            lo: [e.inertia_bounds[0], e.gravity_bounds[0]],
            hi: [e.inertia_bounds[1], e.gravity_bounds[1]],
            w0: [e.inertia0, e.gravity0],
            w: [e.inertia0, e.gravity0],
            last: Last::default(),
        }
    }

    /// The pitch or travel law of `a`.
    pub fn axis_law(&self, a: &AdaptiveAxisConfig) -> AdaptiveLaw {
        AdaptiveLaw {
            k: a.k,
            lambda: a.lambda,
            feedforward: self.acceleration_feedforward,
            freeze: self.freeze_when_saturated,
            n: 1,
            gamma: [a.gamma, 0.0],
            lo: [a.bounds[0], 0.0],
            hi: [a.bounds[1], 0.0],
            w0: [a.w0, 0.0],
            w: [a.w0, 0.0],
            last: Last::default(),
        }
    }

    /// The `adaptive` controller behind the decoupling autopilot.
    pub fn build(&self, autopilot: AutopilotConfig) -> Box<dyn Controller> {
        Box::new(Decoupled::new(
            ControllerKind::Adaptive,
            autopilot,
            Box::new(self.elevation_law()),
            Box::new(self.axis_law(&self.pitch)),
            Box::new(self.axis_law(&self.travel)),
        ))
    }
}

axes!(tunable AdaptiveConfig {
    elevation: E => AdaptiveElevationConfig::SPEC,
    pitch: P => AdaptiveAxisConfig::PITCH,
    travel: T => AdaptiveAxisConfig::TRAVEL,
});

/// What the last `update` did, for the saturation freeze in `applied`.
#[derive(Debug, Clone, Copy, Default)]
struct Last {
    weights_before: [f64; 2],
}

/// One axis of the Slotine–Li adaptive law (eqs 13–15 with the regressor Y of eq. 14).
#[derive(Debug, Clone)]
pub struct AdaptiveLaw {
    k: f64,
    lambda: f64,
    feedforward: bool,
    freeze: bool,
    /// Number of weights: 2 on the elevation (inertia, gravity), 1 elsewhere.
    n: usize,
    gamma: [f64; 2],
    lo: [f64; 2],
    hi: [f64; 2],
    w0: [f64; 2],
    w: [f64; 2],
    last: Last,
}

impl AdaptiveLaw {
    /// Eq. (14): the regressor Y = [ẍ_r, −cos ε] (elevation) or [ẍ_r], with
    /// ẍ_r = ẍ* − λė (or −λė without acceleration feed-forward).
    pub fn regressor(&self, input: &AxisInput) -> [f64; 2] {
        let acc_ref = if self.feedforward {
            input.reference.acc
        } else {
            0.0
        };
        let xr = acc_ref - self.lambda * input.de;
        if self.n == 2 {
            [xr, -input.cos_elevation]
        } else {
            [xr, 0.0]
        }
    }

    /// The present weight estimates Ŵ.
    pub fn estimates(&self) -> &[f64] {
        &self.w[..self.n]
    }

    fn output(&self, y: &[f64; 2], s: f64) -> f64 {
        self.w[0] * y[0] + self.w[1] * y[1] - self.k * s
    }

    /// Projection onto the box [lo, hi]; a non-finite candidate leaves the weight unchanged.
    fn project(&mut self, candidate: [f64; 2]) {
        let n = self.n;
        let bounds = self.lo.iter().zip(&self.hi);
        for ((w, c), (lo, hi)) in self.w.iter_mut().zip(candidate).zip(bounds).take(n) {
            if c.is_finite() {
                *w = c.clamp(*lo, *hi);
            }
        }
    }
}

impl AxisLaw for AdaptiveLaw {
    /// Eq. (15) with the backbone: v = Ŵᵀ Y − K s, then the Slotine–Li adaptation
    /// Ŵ ← Π(Ŵ − dt Γ Y s) (explicit Euler: this tick's output uses the weights before it).
    fn update(&mut self, input: &AxisInput, dt: f64) -> f64 {
        let s = input.de + self.lambda * input.e;
        let y = self.regressor(input);
        let v = self.output(&y, s);
        self.last = Last {
            weights_before: self.w,
        };
        let step: [f64; 2] = std::array::from_fn(|i| self.w[i] - dt * self.gamma[i] * y[i] * s);
        self.project(step);
        v
    }

    /// Adaptation freeze under saturation (when enabled): restore the weights of before
    /// this tick's step whenever the autopilot reports a limit active on this output.
    fn applied(&mut self, limits: Limits) {
        if self.freeze && limits.any() {
            self.w = self.last.weights_before;
        }
    }

    fn reset(&mut self) {
        self.w = self.w0;
        self.last = Last::default();
    }

    /// Bumpless transfer: the smallest change of Ŵ along Y that makes the next output for
    /// `input` equal `value`, Ŵ += Y (value − v)/|Y|², then projected onto the box.
    ///
    /// When the box clips that step, the remaining residual is put on each weight alone in
    /// turn (gravity first: Y_G = −cos ε never vanishes under the autopilot's cos ε guard).
    fn preset(&mut self, input: &AxisInput, value: f64) {
        let s = input.de + self.lambda * input.e;
        let y = self.regressor(input);
        let norm2: f64 = y[..self.n].iter().map(|v| v * v).sum();
        if norm2 > 1e-12 {
            let scale = (value - self.output(&y, s)) / norm2;
            self.project(std::array::from_fn(|i| self.w[i] + scale * y[i]));
        }
        for i in (0..self.n).rev() {
            let residual = value - self.output(&y, s);
            if y[i].abs() > 1e-9 {
                let mut w = self.w;
                w[i] += residual / y[i];
                self.project(w);
            }
        }
    }

    /// Ŵ: [Ŵ_J, Ŵ_G] on the elevation, [Ŵ_J] elsewhere.
    fn weights(&self) -> Vec<f64> {
        self.estimates().to_vec()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::RefPoint;
    use crate::control::pid::test_loop;
    use proptest::prelude::*;

    fn input(e: f64, de: f64, acc: f64, elevation: f64) -> AxisInput {
        let reference = RefPoint {
            pos: 0.0,
            vel: 0.0,
            acc,
        };
        AxisInput {
            e,
            de,
            reference,
            x: e,
            elevation,
            cos_elevation: elevation.cos(),
        }
    }

    #[test]
    fn law_matches_hand_computation() {
        let mut cfg = AdaptiveConfig::default();
        cfg.elevation.inertia0 = 1.5;
        cfg.elevation.gravity0 = -4.0;
        let mut law = cfg.elevation_law();
        // e = 0.1, ė = 0.2, ẍ* = 3, ε = 0: s = 0.2 + 2·0.1 = 0.4, ẍ_r = 3 − 2·0.2 = 2.6,
        // Y = [2.6, −1], v = 1.5·2.6 + (−4)(−1) − 25·0.4 = 3.9 + 4 − 10 = −2.1.
        let inp = input(0.1, 0.2, 3.0, 0.0);
        assert!((law.update(&inp, 0.01) - (-2.1)).abs() < 1e-12);
        // Ŵ ← Ŵ − dt Γ Y s = [1.5 − 0.01·2·2.6·0.4, −4 − 0.01·50·(−1)·0.4].
        let w = law.estimates();
        assert!((w[0] - (1.5 - 0.0208)).abs() < 1e-12 && (w[1] - (-4.0 + 0.2)).abs() < 1e-12);
        // Without feed-forward ẍ* drops out: ẍ_r = −0.4.
        cfg.acceleration_feedforward = false;
        let law = cfg.elevation_law();
        assert!((law.regressor(&inp)[0] - (-0.4)).abs() < 1e-12);
    }

    #[test]
    fn gravity_weight_learns_the_right_sign() {
        // Held below the reference (e < 0, s < 0) at ε = 0, Ŵ_G must fall, i.e. towards
        // G/L_a < 0, which raises v1 through Y_G = −cos ε.
        let mut law = AdaptiveConfig::default().elevation_law();
        for _ in 0..100 {
            law.update(&input(-0.05, 0.0, 0.0, 0.0), 0.01);
        }
        assert!(law.estimates()[1] < 0.0);
    }

    #[test]
    fn saturation_freezes_adaptation() {
        let mut law = AdaptiveConfig::default().elevation_law();
        let inp = input(-0.5, 0.0, 0.0, 0.0);
        for _ in 0..1000 {
            let v = law.update(&inp, 0.01);
            law.applied(Limits::of_saturation(v, 1.0));
        }
        assert!(law.estimates().iter().all(|w| w.abs() < f64::MIN_POSITIVE));
    }

    #[test]
    fn preset_gives_requested_output() {
        let cfg = AdaptiveConfig::default();
        for (mut law, inp) in [
            (cfg.elevation_law(), input(0.01, -0.1, 0.5, 0.3)),
            (cfg.axis_law(&cfg.travel), input(0.2, 0.3, 1.0, 0.3)),
        ] {
            law.preset(&inp, 1.7);
            assert!((law.update(&inp, 0.01) - 1.7).abs() < 1e-9);
        }
    }

    #[test]
    fn validate_rejects_bad_boxes() {
        let mut cfg = AdaptiveConfig::default();
        assert!(cfg.validate().is_ok());
        cfg.travel.w0 = 9.0;
        assert!(cfg.validate().unwrap_err().contains("travel.bounds"));
        cfg.travel.w0 = 0.0;
        cfg.elevation.gravity_bounds = [1.0, -1.0];
        assert!(cfg.validate().is_err());
    }

    fn any_f64() -> impl Strategy<Value = f64> {
        prop_oneof![
            8 => -1e3..1e3_f64,
            1 => Just(f64::NAN),
            1 => Just(f64::INFINITY),
            1 => -1e12..1e12_f64,
        ]
    }

    proptest! {
        #[test]
        fn weights_stay_in_their_box_and_finite(
            steps in prop::collection::vec((any_f64(), any_f64(), any_f64(), any_f64()), 1..200),
            dt in 1e-4..0.1_f64,
            limit in prop::option::of(0.1..50.0_f64),
        ) {
            let cfg = AdaptiveConfig::default();
            for mut law in [cfg.elevation_law(), cfg.axis_law(&cfg.pitch), cfg.axis_law(&cfg.travel)] {
                for &(e, de, acc, eps) in &steps {
                    let v = law.update(&input(e, de, acc, eps), dt);
                    law.applied(limit.map_or(Limits::FREE, |l| Limits::of_saturation(v, l)));
                    for i in 0..law.n {
                        let w = law.w[i];
                        prop_assert!(w.is_finite() && law.lo[i] <= w && w <= law.hi[i]);
                    }
                }
            }
        }
    }

    #[test]
    fn closed_loop_nominal_steps_with_feedforward() {
        let mut ctrl = AdaptiveConfig::default().build(AutopilotConfig::default());
        let run = test_loop::nominal_bounded("adaptive (feed-forward)", ctrl.as_mut());
        test_loop::assert_ends_within(&run, [0.01, 0.01]);
    }

    #[test]
    fn closed_loop_nominal_steps_without_feedforward() {
        let cfg = AdaptiveConfig {
            acceleration_feedforward: false,
            ..Default::default()
        };
        let mut ctrl = cfg.build(AutopilotConfig::default());
        test_loop::nominal_bounded("adaptive (no feed-forward)", ctrl.as_mut());
    }
}
