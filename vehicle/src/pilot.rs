//! The pilot: rate estimator, reference generator and the active controller, advanced one
//! control period at a time. Pure: the caller supplies measurements and the period.
//!
//! Both the MAVLink vehicle and the evaluation tools fly through this one type, so what is
//! measured offline is what flies.

use crate::control::estimator::RateEstimator;
use crate::control::hover::HoverEstimate;
use crate::control::reference::{FlightLimits, HoverLimits, ReferenceGenerator};
use crate::control::registry::{self, ControllerKind, Gains, RegistryError};
use crate::control::{Controller, Observation, Output, Reference};
use crate::plant::PlantMeasurement;

/// Estimator + reference generator + controller.
pub struct Pilot {
    gains: Gains,
    estimator: RateEstimator,
    reference: ReferenceGenerator,
    /// The in-flight hover-thrust estimate the flight reference's limits are scaled with.
    hover: HoverEstimate,
    /// The estimate the reference's limits were last scaled for, N.
    hover_applied: f64,
    /// [`FlightLimits::derive_at`] the nominal hover thrust with these gains' autopilot
    /// limits: the base the in-flight scaling divides by, derived once per set of gains.
    hover_base: FlightLimits,
    /// [`FlightLimits::derive_at`] of the moving estimate (the libm calls it can skip skipped).
    hover_limits: HoverLimits,
    kind: ControllerKind,
    controller: Box<dyn Controller>,
    last: Output,
    last_obs: Observation,
}

impl std::fmt::Debug for Pilot {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Pilot")
            .field("controller", &self.kind)
            .field("target", &self.reference.target())
            .finish()
    }
}

impl Pilot {
    /// A pilot flying `kind`, at rest at the first measurement with the references on the
    /// measured elevation and travel.
    pub fn new(
        kind: ControllerKind,
        gains: Gains,
        first: &PlantMeasurement,
    ) -> Result<Self, RegistryError> {
        let c = registry::build(kind, &gains)?;
        let (eps, psi) = (first.angles[0], first.angles[2]);
        let hover = HoverEstimate::of_model(gains.reference.hover, &NOMINAL_MODEL, eps);
        Ok(Self {
            estimator: RateEstimator::new(gains.estimator),
            reference: ReferenceGenerator::new(&gains.reference, eps, psi),
            hover_applied: hover.nominal(),
            hover_base: hover_base(&gains, hover.nominal()),
            hover_limits: HoverLimits::new(&NOMINAL_MODEL, &gains.autopilot, 0.0),
            hover,
            kind,
            controller: c,
            gains,
            last: Output::default(),
            last_obs: Observation::new(first.t, first.angles, [0.0; 3]),
        })
    }

    /// Replace the reference generator's step schedule (evaluation scenarios).
    pub fn with_schedule(mut self, steps: Vec<crate::control::reference::SetpointStep>) -> Self {
        self.reference = self.reference.clone().with_schedule(steps);
        self
    }

    /// One control period: estimate rates (when the plant gives none), advance the
    /// reference, run the controller.
    pub fn tick(&mut self, m: &PlantMeasurement, dt: f64) -> Output {
        let rates = match m.rates {
            Some(r) => r,
            None => self.estimator.update(m.angles, dt).1,
        };
        // cos ε once for the tick: the controller's and the hover estimate's.
        let obs = Observation::new(m.t, m.angles, rates);
        let reference = self.reference.step(m.t, dt);
        let out = self.controller.update(&obs, &reference, dt);
        self.adapt_reference(&obs, &reference, &out, dt);
        self.last = out;
        self.last_obs = obs;
        out
    }

    /// Update the hover-thrust estimate with this period's command and scale the flight
    /// reference's limits for the next period (docs/control.md §2; no effect on the paper's
    /// reference or with the adaptation off).
    fn adapt_reference(&mut self, obs: &Observation, reference: &Reference, out: &Output, dt: f64) {
        if self.gains.reference.limits.is_none() {
            return;
        }
        let (elevation, cos) = (obs.angles[0], obs.cos_elevation);
        let h = self.hover.update_at(elevation, cos, reference, out, dt);
        self.apply_hover(h);
    }

    /// Scale the flight reference's configured limits for the hover thrust `h` (for the
    /// nominal one when the adaptation is off), unless that is what they already are.
    fn apply_hover(&mut self, h: f64) {
        let Some(base) = self.gains.reference.limits else {
            return;
        };
        let h = if self.gains.reference.hover.enabled() {
            h
        } else {
            self.hover.nominal()
        };
        // A NaN `hover_applied` (new gains) always applies.
        if self.hover_applied.is_nan()
            || (h - self.hover_applied).abs() > 1e-12 * self.hover.nominal()
        {
            // As FlightLimits::scaled_for_hover, with the nominal derivation cached.
            let l = if h.is_finite() {
                base.scaled_between(&self.hover_limits.at(h), &self.hover_base)
            } else {
                base
            };
            self.reference.set_limits(&l);
            self.hover_applied = h;
        }
    }

    /// The in-flight estimate of the hover thrust, N (the nominal model's until lift-off).
    pub fn hover_estimate(&self) -> f64 {
        self.hover.estimate()
    }

    /// One control period towards the set-points `target` (ε, ψ), rad: the vehicle core
    /// hands in the state machine's set-points at every period, so that they are kept in one
    /// place ([`crate::onboard`]); the references follow them through the filter.
    pub fn fly(&mut self, m: &PlantMeasurement, target: (f64, f64), dt: f64) -> Output {
        self.reference.set_target(target.0, target.1);
        self.tick(m, dt)
    }

    /// The present reference (x*, ẋ*, ẍ*) of elevation and travel.
    pub fn reference(&self) -> Reference {
        self.reference.output()
    }

    /// The rates the controller saw last (measured or estimated).
    pub fn last_observation(&self) -> &Observation {
        &self.last_obs
    }

    /// Switch controllers bumplessly: the new one is preset to continue the old output.
    pub fn switch_controller(&mut self, kind: ControllerKind) -> Result<(), RegistryError> {
        let mut next = registry::build(kind, &self.gains)?;
        next.handover(&self.last, &self.last_obs, &self.reference.output());
        self.kind = kind;
        self.controller = next;
        Ok(())
    }

    /// New gains (a PARAM_SET: the whole set, whatever row changed), applied section by
    /// section so that what did not change keeps flying as it was:
    /// - the active controller is rebuilt only when its own gains or the autopilot's limits
    ///   changed, then preset bumplessly from the last output as on a controller switch:
    ///   its adapted state (it2's fuzzy weights, the adaptive estimates, integrators) starts
    ///   again from that preset. Kept deliberately: a new gain can change what the adapted
    ///   state means (the rule base, the weight limit, the gravity term, the adaptation
    ///   law), so carrying it over is not correct in general. A change of another
    ///   controller's gains, of the reference or of the rate estimator leaves the active
    ///   controller untouched;
    /// - the rate estimator keeps its state under a new bandwidth
    ///   ([`RateEstimator::set_config`]);
    /// - the reference shapers keep their state (position, rate, acceleration) under new
    ///   limits ([`ReferenceGenerator::set_limits`]); they are rebuilt, from the present
    ///   position and rate, only when ω_n changed or the limits were turned on or off.
    pub fn set_gains(&mut self, gains: Gains) -> Result<(), RegistryError> {
        if !same_controller_gains(self.kind, &self.gains, &gains)
            || gains.autopilot != self.gains.autopilot
        {
            let mut next = registry::build(self.kind, &gains)?;
            next.handover(&self.last, &self.last_obs, &self.reference.output());
            self.controller = next;
        }
        let (old, new) = (&self.gains.reference, &gains.reference);
        if old.omega_n != new.omega_n || old.limits.is_some() != new.limits.is_some() {
            self.reference.set_config(new);
        }
        self.hover.set_config(new.hover);
        self.estimator.set_config(gains.estimator);
        self.hover_base = hover_base(&gains, self.hover.nominal());
        self.hover_limits = HoverLimits::new(&NOMINAL_MODEL, &gains.autopilot, 0.0);
        self.gains = gains;
        // The new configured limits, scaled at once for the present estimate (or left
        // nominal when the adaptation is off).
        self.hover_applied = f64::NAN;
        self.apply_hover(self.hover.estimate());
        Ok(())
    }

    /// Start again at rest at the measured attitude (after landing, on arming).
    pub fn reset(&mut self, m: &PlantMeasurement) {
        self.controller.reset();
        self.estimator.reset();
        self.reference = ReferenceGenerator::new(&self.gains.reference, m.angles[0], m.angles[2]);
        self.hover.reset(m.angles[0]);
        self.hover_applied = self.hover.nominal();
        self.last = Output::default();
        self.last_obs = Observation::new(m.t, m.angles, [0.0; 3]);
    }

    /// The active controller (the tests' view of a switch).
    #[cfg(test)]
    pub fn controller(&self) -> ControllerKind {
        self.kind
    }

    /// Adapted weights of the active controller.
    pub fn weights(&self) -> Vec<f64> {
        self.controller.weights()
    }

    /// How many of [`Pilot::weights`] belong to ε, θ, ψ.
    pub fn weight_axes(&self) -> [usize; 3] {
        self.controller.weight_axes()
    }
}

/// The model the vehicle knows (Table 1's): the flight reference's limits are derived on it.
static NOMINAL_MODEL: std::sync::LazyLock<heli_sim::HeliParams> =
    std::sync::LazyLock::new(heli_sim::HeliParams::default);

/// Whether `a` and `b` hold the same gains for the controller `kind`.
fn same_controller_gains(kind: ControllerKind, a: &Gains, b: &Gains) -> bool {
    match kind {
        ControllerKind::It2 => a.it2 == b.it2,
        ControllerKind::T1 => a.t1 == b.t1,
        ControllerKind::Pid => a.pid == b.pid,
        ControllerKind::Adaptive => a.adaptive == b.adaptive,
        ControllerKind::Asmc => a.asmc == b.asmc,
        ControllerKind::Lqr => a.lqr == b.lqr,
    }
}

/// The flight limits at the nominal hover thrust `nominal` with `gains`' autopilot limits.
fn hover_base(gains: &Gains, nominal: f64) -> FlightLimits {
    FlightLimits::derive_at(&NOMINAL_MODEL, &gains.autopilot, 0.0, nominal)
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 0.01;

    /// Angles only (the rig: no rate sensors), moving smoothly so that rates, weights and
    /// references are all away from rest.
    fn measured(i: usize) -> PlantMeasurement {
        let t = i as f64 * DT;
        PlantMeasurement {
            t,
            angles: [-0.3 + 0.1 * t.sin(), 0.05 * (2.0 * t).sin(), 0.2 * t],
            rates: None,
        }
    }

    /// Two it2 pilots flown alike for 2 s towards a step, then the second given `change`d
    /// gains (the first keeps its own): a PARAM_SET in flight.
    fn flown_apart(change: impl FnOnce(&mut Gains)) -> (Pilot, Pilot) {
        let gains = Gains::default();
        let new = |g: &Gains| Pilot::new(ControllerKind::It2, g.clone(), &measured(0)).unwrap();
        let (mut a, mut b) = (new(&gains), new(&gains));
        for i in 1..200 {
            a.fly(&measured(i), (0.2, 1.0), DT);
            b.fly(&measured(i), (0.2, 1.0), DT);
        }
        let mut changed = gains;
        change(&mut changed);
        b.set_gains(changed).unwrap();
        (a, b)
    }

    fn fly_both(a: &mut Pilot, b: &mut Pilot, i: usize) -> (Output, Output) {
        (
            a.fly(&measured(i), (0.2, 1.0), DT),
            b.fly(&measured(i), (0.2, 1.0), DT),
        )
    }

    #[test]
    fn a_param_set_of_another_controllers_gain_keeps_the_flying_weights() {
        let (mut a, mut b) = flown_apart(|g| g.pid.elevation.k *= 1.5);
        assert!(
            a.weights().iter().any(|w| *w != a.weights()[0]),
            "weights adapted"
        );
        assert_eq!(a.weights(), b.weights());
        for i in 200..300 {
            let (oa, ob) = fly_both(&mut a, &mut b, i);
            assert_eq!(oa, ob, "period {i}");
        }
        assert_eq!(a.weights(), b.weights());
    }

    #[test]
    fn a_param_set_of_the_estimator_bandwidth_keeps_the_rate_estimate() {
        let (mut a, mut b) = flown_apart(|g| g.estimator.bandwidth[2] *= 1.01);
        fly_both(&mut a, &mut b, 200);
        let (ra, rb) = (a.last_observation().rates, b.last_observation().rates);
        // Travel moves at 0.2 rad/s: a restarted filter would say 0.
        assert!((ra[2] - 0.2).abs() < 1e-3, "{ra:?}");
        for k in 0..3 {
            assert!((ra[k] - rb[k]).abs() < 1e-3, "axis {k}: {ra:?} vs {rb:?}");
        }
        // Its controller was left alone too.
        assert_eq!(a.weights(), b.weights());
    }

    #[test]
    fn a_param_set_of_a_reference_limit_keeps_the_reference_acceleration() {
        let (mut a, mut b) = flown_apart(|g| {
            let l = g.reference.limits.as_mut().unwrap();
            l.travel_acc *= 0.9;
            l.travel_jerk *= 0.9;
        });
        let before = a.reference().travel;
        assert!(before.acc.abs() > 1e-3, "travel accelerating: {before:?}");
        assert_eq!(b.reference().travel, before);
        assert_eq!(a.weights(), b.weights());
        fly_both(&mut a, &mut b, 200);
        let jerk = Gains::default().reference.limits.unwrap().travel_jerk;
        let step = (b.reference().travel.acc - before.acc).abs();
        assert!(step <= jerk * DT, "acceleration stepped by {step}");
    }

    #[test]
    fn a_param_set_of_the_active_controllers_gain_takes_effect_bumplessly() {
        let (mut a, mut b) = flown_apart(|g| g.it2.elevation.k *= 2.0);
        let (oa, ob) = fly_both(&mut a, &mut b, 200);
        assert_ne!(oa, ob, "the new gain flies");
        // Preset from the last output: no jump in the collective.
        assert!((oa.v1 - ob.v1).abs() < 0.5, "{oa:?} vs {ob:?}");
    }

    #[test]
    fn a_param_set_of_omega_n_rebuilds_the_reference_from_its_present_state() {
        let (a, b) = flown_apart(|g| g.reference.omega_n *= 1.2);
        let (ra, rb) = (a.reference().travel, b.reference().travel);
        assert_eq!((ra.pos, ra.vel), (rb.pos, rb.vel));
        assert_eq!(a.weights(), b.weights());
    }
}
