//! The pure vehicle core: everything the vehicle decides, in one value with one entry point
//! per control period. No sockets, no clock, no files: [`VehicleCore::step`] takes what the
//! driver observed (received messages, the plant's measurement, the link's counters) and the
//! vehicle time, and returns what to do (the rotor command, the messages to send, requests
//! for the driver, whether it is armed). `heli-vehicle run` (run/fly.rs) is a thin driver around it;
//! the record-and-replay test (onboard/replay_tests.rs) drives it with no driver at all.
//!
//! The core owns the protocol state machine ([`ProtocolMachine`]: modes, missions, parameters),
//! the [`Pilot`] (estimator, reference generator, controller), the health monitor, the
//! plausibility checks and the metrics of the flight (ζ for telemetry). State lives once:
//! - armed = the state machine's mode is not STANDBY ([`VehicleCore::armed`]); there is no
//!   second flag;
//! - the set-points live in the state machine ([`ProtocolMachine::target`]); the pilot's
//!   reference generator is handed them at every control period ([`Pilot::fly`]) and nobody
//!   reads them back from it.
//!
//! The state machine's decisions (arm, disarm, controller switch, new gains, signing key,
//! save) are applied before the call that made them returns, and a failure to apply one
//! (a controller switch the registry refuses) is in that same call's outbound messages.
//! What only the driver can do comes out as a [`Request`]: write the parameter file (the
//! driver reports the outcome with [`VehicleCore::report`], which returns the PARAM_VALUEs
//! held back for it), install a signing key. A plant step that fails is reported the same way.
//!
//! Timing: messages take effect at tick boundaries, so a run is the same at any speed.
//! Messages received during control period k are handled at vehicle time (k+1)·dt, before
//! tick k+1's measurement: either as they arrive, through [`VehicleCore::handle`] (the
//! driver sends the answers at once), or all at once as [`Inputs::inbound`] of tick k+1;
//! both give the same state and the same messages.

use crate::control::Output;
use crate::control::registry::Gains;
use crate::eval::metrics::{ErrorBasis, MetricsAccumulator, MetricsConfig, TickSignals};
use crate::health::{Counters, Health, HealthMonitor};
use crate::link::Inbound;
use crate::mav::streams::id::DEBUG_FLOAT_ARRAY;
use crate::mav::{Effect, Persistence, ProtocolMachine, Snapshot};
use crate::pilot::Pilot;
use crate::plant::monitor::Monitor;
use crate::plant::{PlantError, PlantMeasurement};
use heli_protocol::dialect::MavSeverity;
use heli_sim::HeliParams;
use std::collections::BTreeMap;

mod io;
pub mod scheduled;

pub use io::{Decided, Inputs, Report, Request, Rotors, Setup, StepOut};

#[cfg(test)]
mod replay_tests;
#[cfg(test)]
mod tests;

/// The pilot's part of a control period, as every closed loop flies it: one pilot step
/// (towards `target`, or along the pilot's own set-point schedule when `None`), then its
/// signals on `basis` added to `metrics`. [`VehicleCore`] runs it on each armed tick; the
/// evaluation ([`crate::eval::run`]), the benches and the HIL lockstep test, which have no
/// ground station, run it directly on their schedule.
pub fn fly_period(
    pilot: &mut Pilot,
    metrics: &mut MetricsAccumulator,
    m: &PlantMeasurement,
    target: Option<(f64, f64)>,
    basis: &ErrorBasis<'_>,
    dt: f64,
) -> (Output, TickSignals) {
    let out = match target {
        Some(target) => pilot.fly(m, target, dt),
        None => pilot.tick(m, dt),
    };
    let signals = TickSignals::of(m.t, &pilot.reference(), &out, basis);
    metrics.add(&signals, dt);
    (out, signals)
}

/// `more` after `out` (taking `more`'s buffer when `out` is empty, as it mostly is).
fn append<T>(out: &mut Vec<T>, mut more: Vec<T>) {
    if out.is_empty() {
        *out = more;
    } else {
        out.append(&mut more);
    }
}

/// The metrics of a flight: since arming, with no end known.
fn flight_metrics() -> MetricsAccumulator {
    MetricsAccumulator::new(MetricsConfig::default(), f64::INFINITY)
}

/// The vehicle: protocol state machine, pilot, health and plausibility, one value.
#[derive(Debug)]
pub struct VehicleCore {
    protocol: ProtocolMachine,
    pilot: Pilot,
    hold_when_disarmed: bool,
    plausibility: Option<Monitor>,
    monitor: HealthMonitor,
    health: Health,
    /// ζ and the other figures since arming, on the measured angles and the nominal model.
    metrics: MetricsAccumulator,
    /// The model θ_ref is computed on (the vehicle knows no other).
    model: HeliParams,
    last: Output,
    signals: TickSignals,
    measured: PlantMeasurement,
    persistence: Persistence,
    /// Accepted parameter changes not yet written: one save request per tick, however many
    /// arrived (a PARAM_SET flood costs one write per tick, not one per message).
    save_due: bool,
    /// Why the parameter file cannot be used, if it cannot (for SYS_STATUS's texts).
    params_problem: Option<String>,
    /// The plant failed (latched): why, for the snapshot, SYS_STATUS and refusals.
    plant_fault: Option<String>,
}

impl VehicleCore {
    /// A vehicle in STANDBY at vehicle time 0, its pilot at rest at `first`.
    pub fn new(setup: Setup, first: &PlantMeasurement) -> anyhow::Result<Self> {
        let pilot = Pilot::new(setup.store.controller(), setup.store.gains().clone(), first)?;
        let mut protocol = ProtocolMachine::new(setup.id, setup.store, 0.0);
        protocol.set_persistence(setup.persistence.clone());
        protocol.set_rest_elevation(setup.rest_elevation);
        protocol.set_signing_required(setup.signing);
        for n in &setup.notes {
            protocol.announce(MavSeverity::MAV_SEVERITY_WARNING, n);
        }
        Ok(Self {
            protocol,
            pilot,
            hold_when_disarmed: setup.hold_when_disarmed,
            plausibility: setup.monitor,
            monitor: HealthMonitor::default(),
            health: Health::default(),
            metrics: flight_metrics(),
            model: HeliParams::default(),
            last: Output::default(),
            signals: TickSignals::default(),
            measured: *first,
            persistence: setup.persistence,
            save_due: false,
            params_problem: setup.params_problem,
            plant_fault: None,
        })
    }

    /// Whether the rotors may run (the state machine's mode is not STANDBY).
    pub fn armed(&self) -> bool {
        self.protocol.armed()
    }

    /// The protocol state machine (read-only).
    pub fn protocol(&self) -> &ProtocolMachine {
        &self.protocol
    }

    /// The pilot (read-only; the tests' view of it).
    #[cfg(test)]
    pub fn pilot(&self) -> &Pilot {
        &self.pilot
    }

    /// The parameters in force, as the file stores them.
    pub fn param_values(&self) -> BTreeMap<String, f64> {
        self.protocol.params().to_map()
    }

    fn snapshot(&self) -> Snapshot {
        self.snapshot_with(true)
    }

    /// The snapshot, with the adapted weights only if `weights` (they are read only by the
    /// DEBUG_FLOAT_ARRAY stream, and copying them out costs more than the rest together).
    fn snapshot_with(&self, weights: bool) -> Snapshot {
        let m = &self.measured;
        Snapshot {
            angles: m.angles,
            rates: m.rates.unwrap_or(self.pilot.last_observation().rates),
            reference: self.pilot.reference(),
            output: self.last,
            errors: self.signals.errors,
            weights: if weights {
                self.pilot.weights()
            } else {
                Vec::new()
            },
            weight_axes: if weights {
                self.pilot.weight_axes()
            } else {
                [0; 3]
            },
            zeta_e: self.metrics.zeta().0,
            zeta_c: self.metrics.zeta().1,
            health: self.health,
            plant_fault: self.plant_fault.clone(),
        }
    }

    /// One message received between ticks, handled at vehicle time `now` (the next tick's).
    pub fn handle(&mut self, inbound: &Inbound, now: f64) -> Decided {
        let snap = self.snapshot();
        let mut d = Decided {
            outbound: self.protocol.handle(inbound, now, &snap),
            requests: Vec::new(),
        };
        self.apply_effects(&mut d);
        d
    }

    /// The outcome of a request or of a rotor command, as soon as the driver knows it.
    /// Returns what to send because of it.
    pub fn report(&mut self, report: Report) -> Decided {
        let mut d = Decided::default();
        match report {
            Report::Saved(result) => {
                match &result {
                    Ok(()) => self.params_problem = None,
                    Err(e) => {
                        if self.params_problem.is_none() {
                            tracing::error!("{e}");
                        }
                        self.params_problem = Some(format!("cannot save: {e}"));
                    }
                }
                d.outbound = self.protocol.params_saved(result);
            }
            Report::PlantFailed(e) => self.plant_failed(e, &mut d),
        }
        self.apply_effects(&mut d);
        d
    }

    /// One control period at vehicle time `now` (= k·dt), `dt` long.
    pub fn step(&mut self, input: &Inputs<'_>, now: f64, dt: f64) -> StepOut {
        let mut d = Decided::default();
        for inbound in input.inbound {
            let more = self.handle(inbound, now);
            d.outbound.extend(more.outbound);
            d.requests.extend(more.requests);
        }
        if !input.forgotten.is_empty() {
            self.protocol.peers_forgotten(input.forgotten);
        }
        self.check_health(now, input);
        if std::mem::take(&mut self.save_due) {
            d.requests.push(Request::SaveParams(self.param_values()));
        }
        self.measured = input.measurement;
        // With nobody to send to, the streams are not built; the weights are copied out only
        // on the ticks DEBUG_FLOAT_ARRAY goes out.
        let heard = !input.nobody_listening;
        let snap = self.snapshot_with(heard && self.protocol.stream_due(DEBUG_FLOAT_ARRAY, now));
        append(&mut d.outbound, self.protocol.tick_heard(now, &snap, heard));
        self.apply_effects(&mut d);
        let rotors = self.control(dt, &mut d);
        StepOut {
            rotors,
            armed: self.armed(),
            decided: d,
        }
    }

    /// The pilot's part of the tick: armed, one pilot step towards the state machine's
    /// set-points; disarmed, the pilot waits at rest at the measured attitude.
    fn control(&mut self, dt: f64, d: &mut Decided) -> Rotors {
        let m = self.measured;
        if !self.armed() {
            self.pilot.reset(&m);
            self.last = Output::default();
            self.signals = TickSignals::default();
            if let Some(p) = self.plausibility.as_mut() {
                p.check(m.t, m.angles, [0.0; 3], false);
            }
            return if self.hold_when_disarmed {
                Rotors::Hold
            } else {
                Rotors::Off
            };
        }
        // The vehicle knows its measurement and the nominal model, not the truth.
        let basis = ErrorBasis::measured(m.angles, &self.model);
        let target = Some(self.protocol.target());
        let (out, signals) = fly_period(&mut self.pilot, &mut self.metrics, &m, target, &basis, dt);
        self.last = out;
        self.signals = signals;
        if let Some(e) = self
            .plausibility
            .as_mut()
            .and_then(|p| p.check(m.t, m.angles, out.errors, true))
        {
            self.plant_failed(e, d);
            self.apply_effects(d);
        }
        if self.armed() {
            Rotors::Thrust {
                front: out.front,
                back: out.back,
            }
        } else {
            Rotors::Off
        }
    }

    /// Read every counter, keep the SYS_STATUS view and announce what the monitor says.
    fn check_health(&mut self, now: f64, input: &Inputs<'_>) {
        let counters = Counters {
            link: input.link,
            logging: input.logging,
            reanchored: input.reanchored,
            plant: input.plant,
            params_problem: self.params_problem.clone(),
        };
        let (mut health, notices) = self.monitor.update(now, &counters);
        if self.plant_fault.is_some() {
            // Nothing is stabilised or driven on a failed plant (SYS_STATUS health bits).
            health.control_ok = false;
            health.motors_ok = false;
        }
        self.health = health;
        for n in notices {
            let severity = if n.error {
                tracing::error!("{}", n.text);
                MavSeverity::MAV_SEVERITY_ERROR
            } else {
                tracing::warn!("{}", n.text);
                MavSeverity::MAV_SEVERITY_WARNING
            };
            self.protocol.announce(severity, &n.text);
        }
    }

    /// The plant failed: latch it, stop commanding thrust (the state machine disarms and
    /// tells every ground station). Later failures of a latched plant are the same fault
    /// and are not announced again.
    fn plant_failed(&mut self, e: PlantError, d: &mut Decided) {
        if self.plant_fault.is_some() {
            return;
        }
        let why = e.to_string();
        tracing::error!("{why}; rotors off");
        self.protocol.plant_failed(&why);
        self.plant_fault = Some(why);
        d.outbound.extend(self.protocol.take_out());
    }

    /// Apply the state machine's decisions now; a failure to apply one is announced in the
    /// same call's outbound.
    fn apply_effects(&mut self, d: &mut Decided) {
        for e in self.protocol.take_effects() {
            match e {
                Effect::Arm => {
                    self.pilot.reset(&self.measured);
                    self.metrics = flight_metrics();
                }
                Effect::Disarm => {}
                Effect::SetController(name) => {
                    if let Err(e) = self.pilot.switch_controller(name) {
                        self.protocol.announce(
                            MavSeverity::MAV_SEVERITY_ERROR,
                            &format!("controller switch failed: {e}"),
                        );
                    }
                }
                Effect::SetGains(g) => self.set_gains(*g),
                Effect::SetSigning(key) => d.requests.push(Request::SetSigning(key)),
                Effect::SaveParams => {
                    if self.persistence == Persistence::File {
                        self.save_due = true;
                    } else {
                        // Nothing to write: the held values go out at once.
                        d.outbound.extend(self.protocol.params_saved(Ok(())));
                    }
                }
            }
        }
        d.outbound.extend(self.protocol.take_out());
    }

    fn set_gains(&mut self, g: Gains) {
        if let Err(e) = self.pilot.set_gains(g) {
            self.protocol.announce(
                MavSeverity::MAV_SEVERITY_ERROR,
                &format!("gains refused: {e}"),
            );
        }
    }
}
