//! The plant seam the vehicle owns: whatever flies (the in-process simulator, the simulator
//! process or a hardware bridge over a MAVLink HIL link, [`hil::HilPlant`]) is stepped
//! through [`Plant`]. A step can fail (a dead or stale link, an encoder that gave no
//! reading): the control loop then stops commanding thrust and reports it.

pub mod hil;
pub(crate) mod monitor;

use crate::health::PlantFaults;
use heli_sim::{HeliParams, Profile, Scenario, Simulator};

/// What the vehicle can measure of the helicopter.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PlantMeasurement {
    /// Plant time, s.
    pub t: f64,
    /// Angles ε, θ, ψ, rad (travel unwrapped: several turns are several 2π).
    pub angles: [f64; 3],
    /// Rates ε̇, θ̇, ψ̇, rad/s, when the plant has rate sensors; `None` on the rig.
    pub rates: Option<[f64; 3]>,
}

/// Why the plant cannot be flown on.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// No valid answer within the link timeout.
    #[error("plant link dead: no answer for {waited_ms} ms (timeout {timeout_ms} ms)")]
    Dead {
        /// How long we waited, ms.
        waited_ms: u64,
        /// The timeout, ms.
        timeout_ms: u64,
    },
    /// The plant answers, but with an old measurement (its clock stopped).
    #[error("plant data stale: samples stuck at t = {stuck_at:.3} s for {waited_ms} ms")]
    Stale {
        /// The timestamp the samples are stuck at, s.
        stuck_at: f64,
        /// How long, ms.
        waited_ms: u64,
    },
    /// An encoder gave no reading.
    #[error("encoder dropout on {axis}")]
    Dropout {
        /// Axis name.
        axis: &'static str,
    },
    /// An encoder reading stopped changing although the helicopter must be moving.
    #[error(
        "encoder frozen on {axis}: no count change for {seconds:.1} s at a {error:.2} rad error"
    )]
    Frozen {
        /// Axis name.
        axis: &'static str,
        /// How long, s.
        seconds: f64,
        /// The tracking error that should have moved it, rad.
        error: f64,
    },
    /// The attitude cannot be held (e.g. a rotor lost its thrust).
    #[error("tracking lost: {error:.2} rad elevation/pitch error for {seconds:.1} s")]
    TrackingLost {
        /// The larger of |e_ε|, |e_θ|, rad.
        error: f64,
        /// How long, s.
        seconds: f64,
    },
    /// The plant answers only with samples that break the wire contract.
    #[error("plant sends invalid samples: {0}")]
    Invalid(String),
    /// The transport failed (socket or serial error).
    #[error("plant link I/O error: {0}")]
    Io(String),
}

/// Axis names, in the order ε, θ, ψ.
pub const AXES: [&str; 3] = ["elevation", "pitch", "travel"];

/// A helicopter the autopilot can fly.
pub trait Plant: Send {
    /// Hold the rotor force commands F_f, F_b (N) for `dt` seconds.
    fn step(&mut self, front: f64, back: f64, dt: f64) -> Result<(), PlantError>;
    /// Disarmed without a rest position: the plant is held still (not stepped); a linked
    /// plant checks its link is alive. The in-process simulator has nothing to do.
    fn hold(&mut self) -> Result<(), PlantError> {
        Ok(())
    }
    /// Whether the vehicle is armed (a linked plant passes it on: a bridge outputs no thrust
    /// while disarmed).
    fn set_armed(&mut self, _armed: bool) {}
    /// Read the sensors.
    fn measure(&mut self) -> PlantMeasurement;
    /// Commands refused so far (for SYS_STATUS and STATUSTEXT); none by default.
    fn faults(&self) -> PlantFaults {
        PlantFaults::default()
    }
}

impl From<heli_sim::Measurement> for PlantMeasurement {
    fn from(m: heli_sim::Measurement) -> Self {
        Self {
            t: m.t,
            angles: m.angles,
            rates: m.rates,
        }
    }
}

/// The in-process simulator as a [`Plant`].
#[derive(Debug, Clone)]
pub struct SimPlant {
    sim: Simulator,
}

impl SimPlant {
    /// The simulator with the nominal Table 1 helicopter under a profile given by built-in
    /// name or file path.
    pub fn new(profile: &str, seed: u64) -> anyhow::Result<Self> {
        let profile = Profile::resolve(profile)?;
        Ok(Self {
            sim: Simulator::try_new(HeliParams::default(), &profile, seed)?,
        })
    }

    /// The simulator set up for a scenario: its plant changes and disturbances applied.
    pub fn for_scenario(
        profile: &Profile,
        scenario: &Scenario,
        nominal: &HeliParams,
        seed: u64,
    ) -> anyhow::Result<Self> {
        let mut sim = Simulator::try_new(scenario.plant_params(nominal), profile, seed)?;
        sim.set_disturbances(scenario.disturbances.clone());
        Ok(Self { sim })
    }

    /// The simulator inside, for evaluation code that needs the true state.
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The simulator inside, by value (to step several together: [`heli_sim::step_lanes`]).
    pub fn into_simulator(self) -> Simulator {
        self.sim
    }

    /// Hold F_f, F_b (N) for `dt` s (the in-process simulator cannot fail).
    pub fn step(&mut self, front: f64, back: f64, dt: f64) {
        self.sim.step(front, back, dt);
    }
}

impl Plant for SimPlant {
    fn step(&mut self, front: f64, back: f64, dt: f64) -> Result<(), PlantError> {
        SimPlant::step(self, front, back, dt);
        Ok(())
    }

    fn measure(&mut self) -> PlantMeasurement {
        self.sim.measure().into()
    }

    fn faults(&self) -> PlantFaults {
        PlantFaults {
            rejected_steps: self.sim.rejected_steps(),
            nonfinite_commands: self.sim.nonfinite_commands(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sim_plant_reports_rejected_steps_and_nonfinite_commands() {
        let mut p = SimPlant::new("paper", 0).unwrap();
        assert_eq!(p.faults(), PlantFaults::default());
        p.step(f64::NAN, 0.0, 0.01);
        p.step(0.0, 0.0, -1.0);
        p.step(0.0, 0.0, f64::INFINITY);
        let f = p.faults();
        assert_eq!(f.nonfinite_commands, 1);
        assert_eq!(f.rejected_steps, 2);
    }
}
