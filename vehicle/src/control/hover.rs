//! In-flight estimate of the hover (trim) thrust, which the flight reference scales its limits
//! with (docs/control.md §2, "A reference that adapts to the plant flown").
//!
//! The flight reference's limits ([`FlightLimits::derive`]) are derived from the nominal model's
//! hover thrust v1_h = −G/L_a. A plant with a quarter of the gravity torque has a quarter of the
//! thrust and so, at the same pitch, a quarter of the travel acceleration (eq. 3b with
//! v2 = v1 tan θ): the nominal limits ask it for what it cannot give. The autopilot does not
//! know the plant; it knows what it commands. At a trim the elevation law's v1 carries the
//! plant's weight, so the pilot estimates the hover thrust from its own commands:
//!
//! - sample (eq. 3a solved for the hover thrust at the reference's acceleration, with the
//!   nominal μ_ε = J_ε/L_a of eq. 17a): h = (v1 − μ_ε ε̈*) / cos ε, which at a steady state is
//!   −(G cos ε + J_ε d_ε)/(L_a cos ε): the hover thrust, with a persistent elevation
//!   disturbance d_ε included (the thrust the plant really needs);
//! - gate: where the helicopter starts resting on a table ([`HoverConfig::rests_on_table`]: the
//!   rig), a sample is taken only once it has lifted off (its elevation has risen
//!   [`HoverConfig::lift_off`] above the elevation it started at: on the table any thrust below
//!   its weight holds it without moving); and only while the elevation is
//!   tracked (|e_ε| ≤ [`HoverConfig::error_gate`]), with no limit active on v1 (saturation, the
//!   v1 floor, the rotor limits: then v1 is not what the plant got), no fault, every value
//!   finite and cos ε ≥ 0.5;
//! - filter: ĥ ← ĥ + (1 − e^{−T/τ}) (h − ĥ), first order, exact for a sample held over the
//!   period T, with a time constant that grows with the time s spent sampling,
//!   τ = clamp(s, [`HoverConfig::tau`], [`HoverConfig::tau_max`]): at first the estimate follows
//!   the samples quickly (a plant's first manoeuvre must already fly the scaled limits), then
//!   it is close to the mean of all samples so far (the hover thrust is a constant of the
//!   plant; what a manoeuvre's transients add to v1 averages out), forgetting after τ_max;
//! - bounds: ĥ ∈ [[`HoverConfig::bounds`]] × the nominal v1_h, starting at the nominal value.
//!
//! The reference then flies [`FlightLimits::scaled_for_hover`]: per axis, the configured
//! limits times the ratio of the limits derived at ĥ to those derived at the nominal v1_h, at
//! most 1 (never faster than configured) and at least [`MIN_SCALE`]. Pure: time is the
//! argument `dt`.

use super::reference::FlightLimits;
use super::spec::{GainSpec, Rule, Spec};
use super::{ELEVATION, Output, Reference};
use crate::gain;
use serde::{Deserialize, Serialize};

/// Smallest factor the adaptation applies to a configured limit (keeps every limit > 0).
pub const MIN_SCALE: f64 = 0.1;

/// Settings of the hover-thrust estimate.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct HoverConfig {
    /// Shortest time constant τ of the estimate's low-pass filter (its first samples), s; 0
    /// turns the adaptation off (the flight reference keeps the limits derived from the
    /// nominal model).
    pub tau: f64,
    /// Longest time constant of the filter, s (reached after that long sampling).
    pub tau_max: f64,
    /// Rise of the elevation above its starting value that counts as lift-off, rad.
    pub lift_off: f64,
    /// The helicopter starts resting on its lower elevation stop, so no sample is taken before
    /// lift-off. The profile's, never a gain: not in gains files, set by
    /// `eval::run::gains_for_profile`.
    #[serde(skip)]
    pub rests_on_table: bool,
    /// Largest |e_ε| at which a sample is taken, rad.
    pub error_gate: f64,
    /// Range of the estimate as shares of the nominal hover thrust (low, high).
    pub bounds: (f64, f64),
}

impl Default for HoverConfig {
    fn default() -> Self {
        Self {
            tau: 0.1,
            tau_max: 2.0,
            lift_off: 0.02,
            rests_on_table: false,
            error_gate: 0.05,
            bounds: (0.1, 2.0),
        }
    }
}

impl HoverConfig {
    /// The spec rows (control::spec), `reference.hover.*` in a gains file: PARAM
    /// `REF_HOVER_<suffix>` (only τ has one). Not tuned (no row has a search range). Every
    /// value finite, τ, τ_max, the lift-off and the gate ≥ 0 (τ = 0 is off), 0 < low ≤ 1 ≤
    /// high (the estimate starts at the nominal value, which must lie inside its bounds).
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        gain!(tau, "s", NonNegative, "flight reference: shortest time constant of the in-flight hover-thrust estimate its limits are scaled with (growing to 2 s); 0 = off (nominal limits)").param("TAU", 0.0, 100.0),
        gain!(tau_max, "s", NonNegative, "longest time constant of the estimate's filter"),
        gain!(lift_off, "rad", NonNegative, "rise of the elevation that counts as lift-off"),
        gain!(error_gate, "rad", NonNegative, "largest |e_epsilon| at which a sample is taken"),
        GainSpec::new("bounds.0", "", Rule::Positive, "lowest estimate, share of the nominal",
            |h: &Self| Some(h.bounds.0), |h: &mut Self, v| h.bounds.0 = v),
        GainSpec::new("bounds.1", "", Rule::Positive, "highest estimate, share of the nominal",
            |h: &Self| Some(h.bounds.1), |h: &mut Self, v| h.bounds.1 = v),
    ]).checked(|h| match h.bounds {
        (lo, hi) if lo <= 1.0 && hi >= 1.0 => Ok(()),
        (lo, hi) => Err(format!("bounds must satisfy 0 < low <= 1 <= high, got ({lo}, {hi})")),
    });

    /// Whether the estimate adapts the reference at all.
    pub fn enabled(&self) -> bool {
        self.tau > 0.0 && self.tau.is_finite()
    }
}

/// The estimate ĥ of the hover thrust, N, and its gate's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HoverEstimate {
    cfg: HoverConfig,
    /// Hover thrust of the nominal model, N (the start and the unit of the bounds).
    nominal: f64,
    /// μ_ε = J_ε / L_a of the nominal model, kg·m (eq. 17a).
    mu: f64,
    estimate: f64,
    start_elevation: f64,
    airborne: bool,
    /// Time spent sampling, s.
    sampled: f64,
    /// e^(−dt/τ) of the last sample (τ stops growing at `tau_max`).
    decay: super::reference::LastExp,
}

impl HoverEstimate {
    /// At the nominal hover thrust `nominal` (N, > 0) of a model with μ_ε = `mu`, for a flight
    /// starting at elevation `elevation` (rad).
    pub fn new(cfg: HoverConfig, nominal: f64, mu: f64, elevation: f64) -> Self {
        Self {
            cfg,
            nominal,
            mu,
            estimate: nominal,
            start_elevation: elevation,
            airborne: !cfg.rests_on_table,
            sampled: 0.0,
            decay: Default::default(),
        }
    }

    /// The estimate of the nominal model's helicopter `model`, starting at `elevation`.
    pub fn of_model(cfg: HoverConfig, model: &heli_sim::HeliParams, elevation: f64) -> Self {
        let nominal = -model.gravity_torque() / model.l_a;
        Self::new(cfg, nominal, model.j_elevation / model.l_a, elevation)
    }

    /// ĥ, N.
    pub fn estimate(&self) -> f64 {
        self.estimate
    }

    /// The nominal hover thrust the estimate started at, N.
    pub fn nominal(&self) -> f64 {
        self.nominal
    }

    /// Whether lift-off has been seen (samples are being taken; the tests' view of the gate).
    #[cfg(test)]
    pub fn airborne(&self) -> bool {
        self.airborne
    }

    /// New settings, keeping the estimate and the gate's state.
    pub fn set_config(&mut self, cfg: HoverConfig) {
        self.cfg = cfg;
    }

    /// Start again at the nominal value for a flight starting at `elevation`.
    pub fn reset(&mut self, elevation: f64) {
        *self = Self::new(self.cfg, self.nominal, self.mu, elevation);
    }

    /// [`HoverEstimate::update_at`] taking cos ε itself (test-only: the pilot hands in its own).
    #[cfg(test)]
    pub fn update(&mut self, elevation: f64, reference: &Reference, out: &Output, dt: f64) -> f64 {
        self.update_at(elevation, elevation.cos(), reference, out, dt)
    }

    /// One control period: the elevation ε measured this period (rad) and `c` = its cos ε
    /// (the pilot's, taken once per tick: [`crate::control::Observation::cos_elevation`]),
    /// the reference the controller was given, and its output. Returns ĥ.
    pub fn update_at(
        &mut self,
        elevation: f64,
        c: f64,
        reference: &Reference,
        out: &Output,
        dt: f64,
    ) -> f64 {
        if !(self.cfg.enabled() && dt > 0.0 && dt.is_finite()) {
            return self.estimate;
        }
        if elevation - self.start_elevation >= self.cfg.lift_off {
            self.airborne = true;
        }
        let sample = (out.v1 - self.mu * reference.elevation.acc) / c;
        let take = self.airborne
            && out.fault.is_none()
            && !out.limits[ELEVATION].any()
            && out.errors[ELEVATION].abs() <= self.cfg.error_gate
            && c >= 0.5
            && sample.is_finite();
        if take {
            self.sampled += dt;
            let tau = self.sampled.min(self.cfg.tau_max).max(self.cfg.tau);
            let a = 1.0 - self.decay.exp(-dt / tau);
            let (lo, hi) = self.cfg.bounds;
            let next = self.estimate + a * (sample - self.estimate);
            // max/min, not clamp: an unvalidated configuration must not panic in flight.
            self.estimate = next.max(lo * self.nominal).min(hi * self.nominal);
        }
        self.estimate
    }
}

impl FlightLimits {
    /// These limits (derived for, or set on, the nominal model) scaled for a plant whose hover
    /// thrust is `hover` instead of the nominal `nominal`: per axis, both limits times the
    /// smaller of the ratios of [`FlightLimits::derive_at`] at `hover` to that at `nominal`
    /// (same model and autopilot limits) of its acceleration and its jerk, within
    /// [[`MIN_SCALE`], 1]. A non-finite `hover` leaves them as they are.
    pub fn scaled_for_hover(
        &self,
        hover: f64,
        nominal: f64,
        model: &heli_sim::HeliParams,
        ap: &super::autopilot::AutopilotConfig,
    ) -> Self {
        if !hover.is_finite() {
            return *self;
        }
        self.scaled_between(
            &Self::derive_at(model, ap, 0.0, hover),
            &Self::derive_at(model, ap, 0.0, nominal),
        )
    }

    /// [`FlightLimits::scaled_for_hover`] with both derivations given: `at` the estimate,
    /// `base` the nominal hover thrust (which the pilot derives once, not every period).
    pub fn scaled_between(&self, at: &Self, base: &Self) -> Self {
        let scale = |x: f64, x0: f64| {
            let r = x / x0;
            if r.is_finite() {
                r.clamp(MIN_SCALE, 1.0)
            } else {
                1.0
            }
        };
        // One factor per axis on both its limits, the smaller of the two ratios: the shaper's
        // second stage (ω₂ = j_max / (0.6 a_max)) keeps its bandwidth as the limits move.
        let elevation = scale(at.elevation_acc, base.elevation_acc)
            .min(scale(at.elevation_jerk, base.elevation_jerk));
        let travel =
            scale(at.travel_acc, base.travel_acc).min(scale(at.travel_jerk, base.travel_jerk));
        Self {
            elevation_acc: self.elevation_acc * elevation,
            elevation_jerk: self.elevation_jerk * elevation,
            travel_acc: self.travel_acc * travel,
            travel_jerk: self.travel_jerk * travel,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::autopilot::AutopilotConfig;
    use crate::control::{Limits, RefPoint};
    use heli_sim::HeliParams;

    fn rig_autopilot() -> AutopilotConfig {
        AutopilotConfig {
            signal_limit: 5.7,
            pitch_limit: 0.9 * 0.5585,
            rotor_min: -2.85,
            rotor_max: 2.85,
            ..Default::default()
        }
    }

    /// The output of a law holding `v1` with the elevation tracked.
    fn holding(v1: f64) -> Output {
        Output {
            v1,
            ..Default::default()
        }
    }

    fn fly(h: &mut HoverEstimate, elevation: f64, out: &Output, seconds: f64) -> f64 {
        for _ in 0..(seconds * 100.0) as usize {
            h.update(elevation, &Reference::default(), out, 0.01);
        }
        h.estimate()
    }

    #[test]
    fn the_estimate_converges_to_the_thrust_a_trim_needs() {
        let model = HeliParams::default();
        let mut h = HoverEstimate::of_model(HoverConfig::default(), &model, 0.0);
        assert!((h.estimate() - 4.4145).abs() < 1e-3);
        // Holding ε = 0.3 with v1 = 2 cos 0.3: a plant with a hover thrust of 2 N.
        let got = fly(&mut h, 0.3, &holding(2.0 * 0.3f64.cos()), 40.0);
        assert!((got - 2.0).abs() < 1e-6, "{got}");
        // The reference's acceleration is the law's, not the weight's (eq. 3a).
        let r = Reference {
            elevation: RefPoint {
                acc: 1.0,
                ..Default::default()
            },
            ..Default::default()
        };
        let mu = model.j_elevation / model.l_a;
        for _ in 0..300 {
            h.update(0.3, &r, &holding(2.0 * 0.3f64.cos() + mu), 0.01);
        }
        assert!((h.estimate() - 2.0).abs() < 1e-6, "{}", h.estimate());
    }

    #[test]
    fn the_estimate_waits_for_lift_off_and_ignores_limited_or_untracked_periods() {
        let cfg = HoverConfig {
            rests_on_table: true,
            ..Default::default()
        };
        let mut h = HoverEstimate::of_model(cfg, &HeliParams::default(), -0.48);
        let nominal = h.estimate();
        // On the table: any thrust below the weight, no motion.
        assert_eq!(fly(&mut h, -0.48, &holding(0.5), 2.0), nominal);
        assert_eq!(fly(&mut h, -0.47, &holding(0.5), 2.0), nominal);
        assert!(!h.airborne());
        // Lifted off, but the law is at a limit, or far from its reference.
        let mut limited = holding(1.0);
        limited.limits[ELEVATION] = Limits {
            upper: true,
            lower: false,
        };
        assert_eq!(fly(&mut h, -0.4, &limited, 2.0), nominal);
        assert!(h.airborne());
        let mut lagging = holding(1.0);
        lagging.errors[ELEVATION] = -0.2;
        assert_eq!(fly(&mut h, -0.4, &lagging, 2.0), nominal);
        h.reset(-0.48);
        assert!(!h.airborne());
    }

    #[test]
    fn the_estimate_stays_bounded_under_nan_infinity_and_saturation() {
        let cfg = HoverConfig::default();
        let mut h = HoverEstimate::of_model(cfg, &HeliParams::default(), 0.0);
        let nominal = h.nominal();
        for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            assert_eq!(fly(&mut h, 0.1, &holding(bad), 1.0), nominal);
            assert_eq!(fly(&mut h, bad, &holding(4.0), 1.0), nominal);
            assert_eq!(
                h.update(0.1, &Reference::default(), &holding(4.0), bad),
                nominal
            );
        }
        let high = fly(&mut h, 0.1, &holding(1e9), 5.0);
        assert!((high - cfg.bounds.1 * nominal).abs() < 1e-9, "{high}");
        let low = fly(&mut h, 0.1, &holding(-1e9), 5.0);
        assert!((low - cfg.bounds.0 * nominal).abs() < 1e-9, "{low}");
        // Off: the estimate never moves.
        let mut off =
            HoverEstimate::of_model(HoverConfig { tau: 0.0, ..cfg }, &HeliParams::default(), 0.0);
        assert_eq!(fly(&mut off, 0.1, &holding(1.0), 5.0), nominal);
    }

    #[test]
    fn a_hover_configuration_that_would_panic_or_switch_off_silently_is_refused() {
        let valid = |cfg: &HoverConfig| HoverConfig::SPEC.validate(cfg, "");
        assert!(valid(&HoverConfig::default()).is_ok());
        let bad = [
            HoverConfig {
                bounds: (2.0, 0.1),
                ..Default::default()
            },
            HoverConfig {
                bounds: (0.0, 2.0),
                ..Default::default()
            },
            HoverConfig {
                bounds: (f64::NAN, 2.0),
                ..Default::default()
            },
            HoverConfig {
                lift_off: f64::NAN,
                ..Default::default()
            },
            HoverConfig {
                error_gate: -1.0,
                ..Default::default()
            },
            HoverConfig {
                tau: f64::INFINITY,
                ..Default::default()
            },
        ];
        for cfg in bad {
            assert!(valid(&cfg).is_err(), "{cfg:?}");
        }
        let text = "[reference.hover]\nbounds = [2.0, 0.1]\n";
        let err = crate::control::registry::Gains::from_toml_str(text).unwrap_err();
        assert!(err.contains("bounds"), "{err}");
    }

    #[test]
    fn a_light_plant_gets_a_slower_travel_reference() {
        let model = HeliParams::default();
        let ap = AutopilotConfig::default();
        let nominal = -model.gravity_torque() / model.l_a;
        let base = FlightLimits::derive(&model, &ap, 0.0);
        let same = base.scaled_for_hover(nominal, nominal, &model, &ap);
        assert_eq!(same, base);
        // A quarter of the weight: a quarter of the travel acceleration at the same tilt.
        let light = base.scaled_for_hover(nominal / 4.0, nominal, &model, &ap);
        assert!(
            (light.travel_acc / base.travel_acc - 0.25).abs() < 1e-9,
            "{light:?}"
        );
        assert!(light.elevation_acc < base.elevation_acc);
        // More thrust than nominal never makes the reference faster than configured.
        let heavy = base.scaled_for_hover(2.0 * nominal, nominal, &model, &ap);
        assert_eq!(heavy, base);
    }

    #[test]
    fn a_heavy_plant_gets_a_slower_reference_on_the_rig() {
        // The rig's rotors give 1.29x the nominal hover thrust: a heavier plant has less
        // headroom to climb and less to tilt with.
        let model = HeliParams::default();
        let ap = rig_autopilot();
        let nominal = -model.gravity_torque() / model.l_a;
        let base = FlightLimits::derive(&model, &ap, 0.05);
        let heavy = base.scaled_for_hover(1.08 * nominal, nominal, &model, &ap);
        assert!(
            heavy.elevation_acc < 0.7 * base.elevation_acc,
            "{heavy:?} {base:?}"
        );
        assert!(heavy.travel_acc < base.travel_acc, "{heavy:?} {base:?}");
        assert!(heavy.elevation_acc > 0.0 && heavy.travel_jerk > 0.0);
        // Far beyond the rotors: every limit at its floor, still positive.
        let beyond = base.scaled_for_hover(5.0 * nominal, nominal, &model, &ap);
        assert!((beyond.elevation_acc / base.elevation_acc - MIN_SCALE).abs() < 1e-9);
    }

    #[test]
    fn the_nominal_plant_keeps_its_limits_when_the_estimate_wobbles() {
        // Within ±2 % of nominal (what a tracked nominal flight's samples scatter by) the
        // limits move by at most 2 % (down only).
        let model = HeliParams::default();
        for ap in [AutopilotConfig::default(), rig_autopilot()] {
            let nominal = -model.gravity_torque() / model.l_a;
            let base = FlightLimits::derive(&model, &ap, 0.0);
            for f in [0.98, 1.0, 1.02] {
                let s = base.scaled_for_hover(f * nominal, nominal, &model, &ap);
                assert!(s.travel_acc >= 0.98 * base.travel_acc - 1e-12, "{f} {s:?}");
                assert!(s.travel_acc <= base.travel_acc);
            }
        }
    }
}
