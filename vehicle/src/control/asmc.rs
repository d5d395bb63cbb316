//! `asmc`: the paper's adaptive sliding-mode baseline ([37]-style), one law per axis behind
//! the decoupling autopilot (eqs 2–6): the PD backbone plus a switching term whose gain
//! adapts with a dead zone,
//!
//! v = −K s − k̂ · switch(s),   s = ė + λe,   k̂̇ = k̄ |s| sgn(|s| − ε_b),   k̂ ∈ [k_min, k_max],
//!
//! with switch(s) = sgn(s) (pure sliding mode, boundary layer φ = 0) or sat(s/φ).
//!
//! No integrator and no model: on the elevation the switching term alone must carry the
//! 4.41 N hover thrust. Pure switching does (on average) at the price of chattering; inside a
//! boundary layer the law is a finite gain K + k̂/φ on s, which leaves an offset
//! s = 4.41 N / (K + k̂/φ): the paper's "convergence to zero is not guaranteed".

use super::autopilot::{AutopilotConfig, Decoupled};
use super::kind::ControllerKind;
use super::spec::{self, E, P, Spec, T};
use super::{AxisInput, AxisLaw, Controller, Limits};
use crate::{axes, backbone_k, backbone_lambda, gain};
use serde::{Deserialize, Serialize};

/// Settings of one ASMC axis law.
///
/// No serde `default` here on purpose: the axes have different defaults, so a partial axis
/// table would silently take another axis's values; a missing table takes its axis default.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AsmcAxisConfig {
    /// PD backbone gain K on s = ė + λe, N·s/rad (Table 2's K: the same backbone as `it2`).
    pub k: f64,
    /// Sliding-surface slope λ, 1/s.
    pub lambda: f64,
    /// Adaptation rate k̄ of the switching gain, N/rad (k̂ changes by k̄ |s| per second).
    pub k_bar: f64,
    /// Dead zone ε_b on |s|, rad/s: k̂ grows while |s| > ε_b and shrinks inside.
    pub dead_zone: f64,
    /// Smallest switching gain k_min, N.
    pub k_min: f64,
    /// Largest switching gain k_max, N.
    pub k_max: f64,
    /// Initial switching gain k̂(0), N.
    pub k0: f64,
    /// Boundary-layer width φ on s, rad/s: switch = sat(s/φ); 0 gives the pure sgn(s).
    pub boundary_layer: f64,
}

impl AsmcAxisConfig {
    /// The spec rows (control::spec): PARAM `ASMC_<axis>_<suffix>`; the tuner's K ∈ [0.1, 200]
    /// and λ ∈ [0.1, 50] (the `it2` ranges), k̄ ∈ [10⁻², 10³] N/rad, k_max ∈ [10⁻², 50] N,
    /// φ ∈ [10⁻³, 2] rad/s, all log-scale (it cannot reach the pure-sign φ = 0; that variant is
    /// selected by configuration). k̄ = 0 is accepted: a fixed switching gain k̂ = k̂(0).
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        backbone_k!("PD backbone gain K"), backbone_lambda!(),
        gain!(k_bar, "N/rad", NonNegative, "adaptation rate of the switching gain").param("KBAR", 0.0, 1e5).search(1e-2, 1e3),
        gain!(dead_zone, "rad/s", NonNegative, "dead zone on |s| of the gain adaptation").param("DZ", 0.0, 100.0),
        gain!(k_min, "N", NonNegative, "smallest switching gain"),
        gain!(k_max, "N", NonNegative, "largest switching gain").param("KMAX", 0.0, 1000.0).search(1e-2, 50.0),
        gain!(boundary_layer, "rad/s", NonNegative, "boundary-layer width (0 = pure sgn)").param("BL", 0.0, 100.0).search(1e-3, 2.0),
    ])
    .checked(Self::check)
    .after_search(Self::keep_k0_in_bounds);

    /// The gain bounds ordered and k̂(0) inside them.
    fn check(&self) -> Result<(), String> {
        if self.k_max < self.k_min {
            return Err(format!(
                "k_max must be >= k_min = {}, got {}",
                self.k_min, self.k_max
            ));
        }
        if !(self.k0 >= self.k_min && self.k0 <= self.k_max) {
            return Err(format!(
                "k0 must lie in [k_min, k_max] = [{}, {}], got {}",
                self.k_min, self.k_max, self.k0
            ));
        }
        Ok(())
    }

    /// After the tuner moved k_max: k_min and k̂(0) follow into [k_min, k_max].
    fn keep_k0_in_bounds(&mut self) {
        self.k_min = self.k_min.min(self.k_max);
        self.k0 = self.k0.clamp(self.k_min, self.k_max);
    }
}

/// The `asmc` controller.
///
/// Defaults: the `it2` backbone (K = 25, 3, 2.5; λ = 2, 5, 1 for ε, θ, ψ) and k̂(0) = k_min
/// = 0 (no model knowledge), then per axis from a coarse sweep on the nominal steps:
/// - ε: a thin boundary layer φ = 0.002 inside a wider dead zone ε_b = 0.005. At rest
///   |s| settles at ε_b, outside the layer, where the switching term is a constant k̂ that
///   carries the hover load (no chatter, offset ≈ ε_b/λ = 2.5 mrad). A wide layer instead
///   leaves s = 4.41 N/(K + k̂/φ): 23 mrad of elevation error with φ = 0.15, k_max = 10, and
///   the in-layer gain cannot be raised much further before the 100 Hz loop oscillates.
/// - θ, ψ: boundary layers (φ = 0.1, 0.2) with k_max/φ small enough that the in-layer gain
///   keeps the pitch loop discrete-stable and the travel loop slower than the pitch loop;
///   pure switching there chatters through θ* = atan(v2/v1) (ζ_c more than doubles).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AsmcConfig {
    /// Undo a tick's change of the switching gain k̂ when it pushed the output further into a
    /// limit the autopilot reports (the anti-windup of the adaptive gain: while saturated,
    /// |s| stays large whatever k̂ is, and k̂ would climb to k_max).
    pub freeze_when_saturated: bool,
    /// Elevation law (v1).
    pub elevation: AsmcAxisConfig,
    /// Pitch law (u2).
    pub pitch: AsmcAxisConfig,
    /// Travel law (v2).
    pub travel: AsmcAxisConfig,
}

impl Default for AsmcConfig {
    fn default() -> Self {
        Self {
            freeze_when_saturated: true,
            elevation: AsmcAxisConfig {
                k: 25.0,
                lambda: 2.0,
                k_bar: 50.0,
                dead_zone: 0.005,
                k_min: 0.0,
                k_max: 10.0,
                k0: 0.0,
                boundary_layer: 0.002,
            },
            pitch: AsmcAxisConfig {
                k: 3.0,
                lambda: 5.0,
                k_bar: 10.0,
                dead_zone: 0.05,
                k_min: 0.0,
                k_max: 2.0,
                k0: 0.0,
                boundary_layer: 0.1,
            },
            travel: AsmcAxisConfig {
                k: 2.5,
                lambda: 1.0,
                k_bar: 2.0,
                dead_zone: 0.02,
                k_min: 0.0,
                k_max: 0.5,
                k0: 0.0,
                boundary_layer: 0.2,
            },
        }
    }
}

impl AsmcConfig {
    /// Check every gain by its spec row, the gain bounds ordered and k̂(0) inside them.
    pub fn validate(&self) -> Result<(), String> {
        spec::validate(self)
    }

    /// The `asmc` controller behind the decoupling autopilot.
    pub fn build(&self, autopilot: AutopilotConfig) -> Box<dyn Controller> {
        Box::new(Decoupled::new(
            ControllerKind::Asmc,
            autopilot,
            Box::new(AsmcLaw::new(self.elevation.clone()).freezing(self.freeze_when_saturated)),
            Box::new(AsmcLaw::new(self.pitch.clone()).freezing(self.freeze_when_saturated)),
            Box::new(AsmcLaw::new(self.travel.clone()).freezing(self.freeze_when_saturated)),
        ))
    }
}

axes!(tunable AsmcConfig {
    elevation: E => AsmcAxisConfig::SPEC,
    pitch: P => AsmcAxisConfig::SPEC,
    travel: T => AsmcAxisConfig::SPEC,
});

/// One axis of the adaptive sliding-mode law.
#[derive(Debug, Clone)]
pub struct AsmcLaw {
    cfg: AsmcAxisConfig,
    /// The adapted switching gain k̂, N.
    gain: f64,
    /// Freeze k̂ under saturation (see [`AsmcConfig::freeze_when_saturated`]).
    freeze: bool,
    /// k̂ before this tick's step and this tick's switch(s), for the freeze.
    before: (f64, f64),
}

impl AsmcLaw {
    /// A law with k̂ = k̂(0), without the saturation freeze.
    pub fn new(cfg: AsmcAxisConfig) -> Self {
        let gain = cfg.k0;
        Self {
            cfg,
            gain,
            freeze: false,
            before: (gain, 0.0),
        }
    }

    /// The same law with the saturation freeze on or off.
    pub fn freezing(mut self, freeze: bool) -> Self {
        self.freeze = freeze;
        self
    }

    /// The adapted switching gain k̂, N (the tests' view of the adaptation law).
    #[cfg(test)]
    pub fn gain(&self) -> f64 {
        self.gain
    }

    /// switch(s): sgn(s) when φ = 0 (0 at s = 0), else sat(s/φ).
    pub fn switch(&self, s: f64) -> f64 {
        let phi = self.cfg.boundary_layer;
        if phi > 0.0 {
            (s / phi).clamp(-1.0, 1.0)
        } else if s > 0.0 {
            1.0
        } else if s < 0.0 {
            -1.0
        } else {
            0.0
        }
    }
}

impl AxisLaw for AsmcLaw {
    /// v = −K s − k̂ switch(s), then the dead-zone adaptation
    /// k̂ ← clamp(k̂ + dt k̄ |s| sgn(|s| − ε_b), k_min, k_max) (explicit Euler).
    fn update(&mut self, input: &AxisInput, dt: f64) -> f64 {
        let s = input.de + self.cfg.lambda * input.e;
        let sw = self.switch(s);
        let v = -self.cfg.k * s - self.gain * sw;
        self.before = (self.gain, sw);
        let a = s.abs();
        let direction = if a > self.cfg.dead_zone { 1.0 } else { -1.0 };
        let next = self.gain + dt * self.cfg.k_bar * a * direction;
        if next.is_finite() {
            self.gain = next.clamp(self.cfg.k_min, self.cfg.k_max);
        }
        v
    }

    /// The freeze: undo this tick's k̂ step when −Δk̂ · switch(s) pushes into an active limit.
    fn applied(&mut self, limits: Limits) {
        let (before, sw) = self.before;
        if self.freeze && limits.pushed_by(-(self.gain - before) * sw) {
            self.gain = before;
        }
    }

    fn reset(&mut self) {
        self.gain = self.cfg.k0;
        self.before = (self.gain, 0.0);
    }

    /// Bumpless transfer as far as one gain allows: k̂ = −(value + K s)/switch(s), within
    /// [k_min, k_max]; nothing to preset when switch(s) = 0.
    fn preset(&mut self, input: &AxisInput, value: f64) {
        let s = input.de + self.cfg.lambda * input.e;
        let sw = self.switch(s);
        let gain = -(value + self.cfg.k * s) / sw;
        if sw.abs() > 0.0 && gain.is_finite() {
            self.gain = gain.clamp(self.cfg.k_min, self.cfg.k_max);
        }
    }

    /// [k̂].
    fn weights(&self) -> Vec<f64> {
        vec![self.gain]
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::Tunable;
    use crate::control::pid::test_loop;
    use proptest::prelude::*;

    use test_loop::axis_input as input;

    fn axis(phi: f64) -> AsmcAxisConfig {
        AsmcAxisConfig {
            k: 2.0,
            lambda: 3.0,
            k_bar: 10.0,
            dead_zone: 0.1,
            k_min: 0.5,
            k_max: 4.0,
            k0: 1.0,
            boundary_layer: phi,
        }
    }

    #[test]
    fn law_matches_hand_computation() {
        // s = 0.2 + 3·0.1 = 0.5.
        let mut pure = AsmcLaw::new(axis(0.0));
        // v = −2·0.5 − 1·sgn(0.5) = −2; |s| > ε_b: k̂ = 1 + 0.01·10·0.5 = 1.05.
        assert!((pure.update(&input(0.1, 0.2), 0.01) - (-2.0)).abs() < 1e-12);
        assert!((pure.gain() - 1.05).abs() < 1e-12);
        // Inside the dead zone (s = −0.05) the gain shrinks: k̂ = 1.05 − 0.01·10·0.05.
        let v = pure.update(&input(0.0, -0.05), 0.01);
        assert!((v - (0.1 + 1.05)).abs() < 1e-12);
        assert!((pure.gain() - 1.045).abs() < 1e-12);
        // Boundary layer φ = 1: v = −2·0.5 − 1·0.5 = −1.5.
        let mut layer = AsmcLaw::new(axis(1.0));
        assert!((layer.update(&input(0.1, 0.2), 0.01) - (-1.5)).abs() < 1e-12);
    }

    proptest! {
        #[test]
        fn gain_stays_within_bounds(
            steps in prop::collection::vec((-1e3..1e3_f64, -1e3..1e3_f64), 1..300),
            phi in prop_oneof![Just(0.0), 1e-3..1.0_f64],
        ) {
            let cfg = axis(phi);
            let mut law = AsmcLaw::new(cfg.clone());
            for &(e, de) in &steps {
                let v = law.update(&input(e, de), 0.01);
                prop_assert!(v.is_finite());
                prop_assert!(law.gain() >= cfg.k_min && law.gain() <= cfg.k_max);
            }
            let mut law = AsmcLaw::new(cfg.clone());
            law.update(&input(f64::NAN, 0.0), 0.01);
            prop_assert!(law.gain().is_finite());
        }
    }

    #[test]
    fn switching_gain_is_frozen_while_it_would_deepen_saturation() {
        // Far from the surface (s = 0.5 > ε_b) k̂ grows; with the output held at an upper
        // limit (v = −K s − k̂ sw < 0 here, so growth pushes into a lower limit) it must not.
        let mut law = AsmcLaw::new(axis(0.0)).freezing(true);
        law.update(&input(0.1, 0.2), 0.01);
        law.applied(Limits {
            upper: false,
            lower: true,
        });
        assert!((law.gain() - 1.0).abs() < 1e-12, "{}", law.gain());
        law.update(&input(0.1, 0.2), 0.01);
        law.applied(Limits::FREE);
        assert!((law.gain() - 1.05).abs() < 1e-12, "{}", law.gain());
    }

    #[test]
    fn preset_gives_requested_output() {
        let mut law = AsmcLaw::new(axis(0.5));
        let inp = input(0.01, -0.3);
        // s = −0.27, switch = −0.54: a value in reach of k̂ ∈ [0.5, 4].
        law.preset(&inp, 1.6);
        assert!((law.update(&inp, 0.01) - 1.6).abs() < 1e-12);
    }

    #[test]
    fn validate_checks_the_gain_bounds_and_the_initial_gain() {
        let mut cfg = AsmcConfig::default();
        assert!(cfg.validate().is_ok());
        cfg.pitch.k_min = 3.0;
        assert!(
            cfg.validate()
                .unwrap_err()
                .starts_with("pitch.k_max must be >= k_min")
        );
        cfg.pitch.k_min = 0.0;
        cfg.travel.k0 = 1.0;
        assert!(
            cfg.validate()
                .unwrap_err()
                .starts_with("travel.k0 must lie in")
        );
        // The tuner's k_max pulls k_min and k̂(0) along.
        let mut values: Vec<f64> = cfg.free_gains().iter().map(|g| g.value).collect();
        values[13] = 0.25;
        cfg.set_free_gains(&values);
        assert_eq!((cfg.travel.k_max, cfg.travel.k0), (0.25, 0.25));
        assert!(cfg.validate().is_ok());
    }

    #[test]
    fn closed_loop_nominal_steps_defaults() {
        let mut ctrl = AsmcConfig::default().build(AutopilotConfig::default());
        let run = test_loop::nominal_bounded("asmc (defaults)", ctrl.as_mut());
        // Measured: ε −2.5e-3 rad (the dead-zone offset ε_b/λ), ψ 1e-7 rad.
        test_loop::assert_ends_within(&run, [5e-3, 1e-3]);
    }

    #[test]
    fn closed_loop_nominal_steps_wide_boundary_layer_leaves_an_offset() {
        // The structural weakness without an integrator: in a wide layer the law is a finite
        // gain on s, so the hover load leaves s ≈ 4.41/(K + k_max/φ) and e ≈ s/λ.
        let mut cfg = AsmcConfig::default();
        cfg.elevation.boundary_layer = 0.15;
        let mut ctrl = cfg.build(AutopilotConfig::default());
        let run = test_loop::nominal(ctrl.as_mut());
        let e = &cfg.elevation;
        let predicted = -4.4145 / (e.k + e.k_max / e.boundary_layer) / e.lambda;
        eprintln!("asmc (φ_ε = 0.15): {run:?}, predicted ε offset {predicted}");
        assert!(
            (run.end_error[0] - predicted).abs() < 0.1 * predicted.abs(),
            "{run:?}"
        );
    }

    #[test]
    fn closed_loop_nominal_steps_pure_sign() {
        let mut cfg = AsmcConfig::default();
        for a in [&mut cfg.elevation, &mut cfg.pitch, &mut cfg.travel] {
            a.boundary_layer = 0.0;
        }
        let mut ctrl = cfg.build(AutopilotConfig::default());
        // Bounded but chattering: ζ_c about 2.3 times the defaults'.
        let run = test_loop::nominal_bounded("asmc (pure sign)", ctrl.as_mut());
        test_loop::assert_ends_within(&run, [0.05, 0.05]);
    }
}
