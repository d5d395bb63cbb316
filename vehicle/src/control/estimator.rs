//! Rate estimation from measured (possibly quantised, noisy) angles, for plants without
//! tachometers such as the Quanser rig, whose encoders give angles only.
//!
//! Each axis runs a discrete α–β tracking filter (a second-order observer):
//! predict x⁻ = x̂ + T v̂, correct with the innovation r = y − x⁻ by x̂ = x⁻ + α r and
//! v̂ = v̂ + (β / T) r. Its error dynamics have the characteristic polynomial
//! z² − (2 − α − β) z + (1 − α); placing both poles at p = e^{−ω T} (the discrete image of
//! a critically damped observer of bandwidth ω) gives α = 1 − p², β = (1 − p)².

use super::spec::Spec;
use crate::{axes, gain};
use serde::{Deserialize, Serialize};

/// Settings of the rate estimator.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EstimatorConfig {
    /// Observer bandwidth ω per axis ε, θ, ψ, rad/s. Higher follows faster and passes more
    /// quantisation noise into the rate.
    pub bandwidth: [f64; 3],
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        Self {
            bandwidth: [40.0, 60.0, 40.0],
        }
    }
}

impl EstimatorConfig {
    /// The spec rows (control::spec): one bandwidth per axis, PARAM `EST_BW_<axis>`. Not
    /// tuned (no row has a search range).
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        gain!(bandwidth[0], "rad/s", Positive, "rate estimator bandwidth, elevation").param("BW_E", 0.1, 1000.0),
        gain!(bandwidth[1], "rad/s", Positive, "rate estimator bandwidth, pitch").param("BW_P", 0.1, 1000.0),
        gain!(bandwidth[2], "rad/s", Positive, "rate estimator bandwidth, travel").param("BW_T", 0.1, 1000.0),
    ]);
}

axes!(EstimatorConfig => EstimatorConfig::SPEC);

/// Three α–β filters estimating ε̇, θ̇, ψ̇ from angle measurements.
#[derive(Debug, Clone, PartialEq)]
pub struct RateEstimator {
    cfg: EstimatorConfig,
    angle: [f64; 3],
    rate: [f64; 3],
    started: bool,
    /// Each axis's pole p = e^(−ω T) of the last period.
    decay: [super::reference::LastExp; 3],
}

impl RateEstimator {
    /// A new estimator; the first measurement initialises it at rest.
    pub fn new(cfg: EstimatorConfig) -> Self {
        Self {
            cfg,
            angle: [0.0; 3],
            rate: [0.0; 3],
            started: false,
            decay: Default::default(),
        }
    }

    /// A new bandwidth from the next measurement on, keeping the estimate (angles, rates):
    /// a PARAM_SET in flight must not restart the filter at rest.
    pub fn set_config(&mut self, cfg: EstimatorConfig) {
        self.cfg = cfg;
    }

    /// Forget the state; the next measurement starts it again at rest.
    pub fn reset(&mut self) {
        self.started = false;
    }

    /// Feed the angles measured `dt` seconds after the previous ones; returns the filtered
    /// angles and the estimated rates. Non-finite measurements are ignored (prediction only).
    pub fn update(&mut self, measured: [f64; 3], dt: f64) -> ([f64; 3], [f64; 3]) {
        if !self.started {
            if measured.iter().all(|m| m.is_finite()) {
                self.angle = measured;
                self.rate = [0.0; 3];
                self.started = true;
            }
            return (self.angle, self.rate);
        }
        for (k, &y) in measured.iter().enumerate() {
            let predicted = self.angle[k] + dt * self.rate[k];
            if !y.is_finite() || dt <= 0.0 {
                self.angle[k] = predicted;
                continue;
            }
            let p = self.decay[k].exp(-self.cfg.bandwidth[k] * dt);
            let (alpha, beta) = (1.0 - p * p, (1.0 - p) * (1.0 - p));
            let r = y - predicted;
            self.angle[k] = predicted + alpha * r;
            self.rate[k] += beta / dt * r;
        }
        (self.angle, self.rate)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tracks_a_ramp_without_lag_in_the_rate() {
        let mut est = RateEstimator::new(EstimatorConfig::default());
        let mut rate = [0.0; 3];
        for i in 0..300 {
            let t = i as f64 * 0.01;
            (_, rate) = est.update([0.5 * t, -0.2 * t, 2.0 * t], 0.01);
        }
        assert!((rate[0] - 0.5).abs() < 1e-6);
        assert!((rate[1] + 0.2).abs() < 1e-6);
        assert!((rate[2] - 2.0).abs() < 1e-6);
    }

    #[test]
    fn quantisation_noise_is_attenuated() {
        let q = 2.0 * std::f64::consts::PI / 4096.0;
        let mut est = RateEstimator::new(EstimatorConfig::default());
        let mut worst: f64 = 0.0;
        for i in 0..1000 {
            let t = i as f64 * 0.01;
            let truth = 0.3 * (t).sin();
            let y = (truth / q).round() * q;
            let (_, rate) = est.update([y, y, y], 0.01);
            if i > 100 {
                worst = worst.max((rate[0] - 0.3 * t.cos()).abs());
            }
        }
        // A raw finite difference of one count per tick is 0.15 rad/s.
        assert!(worst < 0.06, "worst rate error {worst}");
    }

    #[test]
    fn ignores_non_finite_measurements() {
        let mut est = RateEstimator::new(EstimatorConfig::default());
        est.update([0.0; 3], 0.01);
        let (a, r) = est.update([f64::NAN, 0.0, 0.0], 0.01);
        assert!(a.iter().chain(r.iter()).all(|v| v.is_finite()));
    }
}
