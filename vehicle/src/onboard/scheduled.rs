//! The vehicle's pilot path for loops without a ground station (benches, tests that fly a
//! plant directly): [`fly_period`] along a set-point schedule, its metrics taken as the
//! vehicle takes them (measured angles, nominal model), then the plant step.

use super::fly_period;
use crate::control::Output;
use crate::control::reference::SetpointStep;
use crate::control::registry::{ControllerKind, Gains, RegistryError};
use crate::eval::metrics::{ErrorBasis, Metrics, MetricsAccumulator, MetricsConfig};
use crate::pilot::Pilot;
use crate::plant::{Plant, PlantError, PlantMeasurement};
use heli_sim::HeliParams;

/// A pilot flying a schedule, with the metrics of what it flew.
#[derive(Debug)]
pub struct Scheduled {
    pilot: Pilot,
    metrics: MetricsAccumulator,
    model: HeliParams,
    m: PlantMeasurement,
}

impl Scheduled {
    /// `controller` with `gains` at rest at `first`, flying `schedule`; metrics over a run
    /// of `duration` s.
    pub fn new(
        controller: ControllerKind,
        gains: Gains,
        schedule: Vec<SetpointStep>,
        first: &PlantMeasurement,
        duration: f64,
    ) -> Result<Self, RegistryError> {
        Ok(Self {
            pilot: Pilot::new(controller, gains, first)?.with_schedule(schedule),
            metrics: MetricsAccumulator::new(MetricsConfig::default(), duration),
            model: HeliParams::default(),
            m: *first,
        })
    }

    /// The last measurement.
    pub fn measured(&self) -> &PlantMeasurement {
        &self.m
    }

    /// One control period: the pilot on the last measurement, `plant` stepped with its
    /// rotor forces after `wire` (the identity, or what a link does to them), then measured.
    pub fn period(
        &mut self,
        plant: &mut dyn Plant,
        dt: f64,
        wire: impl Fn(f64) -> f64,
    ) -> Result<Output, PlantError> {
        let basis = ErrorBasis::measured(self.m.angles, &self.model);
        let (out, _) = fly_period(
            &mut self.pilot,
            &mut self.metrics,
            &self.m,
            None,
            &basis,
            dt,
        );
        plant.step(wire(out.front), wire(out.back), dt)?;
        self.m = plant.measure();
        Ok(out)
    }

    /// The figures so far (errors of the measured angles).
    pub fn metrics(&self) -> Metrics {
        self.metrics.finish()
    }
}
