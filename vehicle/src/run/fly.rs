//! The control loop of `heli-vehicle run`: one tick per control period of simulated time,
//! in lockstep with the plant.
//!
//! Each tick k (vehicle time t = k·dt, which is also `time_boot_ms`):
//! 1. measure the plant; give the protocol state machine its tick (telemetry, mission,
//!    failsafe, LAND) and send what it returns; apply its effects;
//! 2. armed: one pilot step and one plant step with its rotor forces; disarmed: rotors off;
//! 3. until the tick's wall deadline, serve the network: every received message goes
//!    through the state machine at once, and its effects apply from the next tick (inputs
//!    change only at tick boundaries, so a run is the same at any speed).
//!
//! Disarmed, a plant with a rest position (a profile with stops: the rig on its table) is
//! stepped with the rotors off and settles there; a plant without one (the `paper`
//! profile, which would fall forever) is held still, as an operator holds the rig.

use super::PlantChoice;
use super::RunConfig;
use super::indices::Indices;
use super::pacer::{Pacer, Speed};
use super::setup::{load_params, signing_key};
use crate::control::Output;
use crate::health::{Counters, Health, HealthMonitor};
use crate::link::{DEFAULT_PEER_TIMEOUT, Destination, Inbound, Link, LinkConfig};
use crate::mav::{Effect, Identity, Persistence, Snapshot, VehicleLink};
use crate::params::file;
use crate::pilot::Pilot;
use crate::plant::hil::{DEFAULT_RETRY, HilConfig, HilPlant};
use crate::plant::monitor::Monitor;
use crate::plant::{Plant, PlantError, PlantMeasurement, SimPlant};
use heli_protocol::dialect::MavSeverity;
use heli_protocol::{Outbound, ids};
use std::future::Future;
use std::path::PathBuf;

/// What a finished run reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Vehicle time reached, s.
    pub time: f64,
    /// Control ticks run.
    pub ticks: u64,
}

/// Everything the loop works on.
struct Flight {
    plant: Box<dyn Plant>,
    hold_when_disarmed: bool,
    pilot: Pilot,
    vehicle: VehicleLink,
    link: Link,
    persist: Option<PathBuf>,
    /// Accepted parameter changes not yet written: saved once at the next tick, however
    /// many arrived (a PARAM_SET flood costs one write per tick, not one per message).
    save_due: bool,
    armed: bool,
    last: Output,
    indices: Indices,
    measured: PlantMeasurement,
    monitor: HealthMonitor,
    health: Health,
    /// Why the parameter file cannot be used (for SYS_STATUS's texts), if it cannot.
    params_problem: Option<String>,
    /// The plant failed (latched): why, for the snapshot, SYS_STATUS and refusals.
    plant_fault: Option<String>,
    plausibility: Option<Monitor>,
}

/// Build the plant, the pilot, the state machine and the link from `cfg`, then fly until
/// `shutdown` resolves.
pub async fn start(cfg: RunConfig, shutdown: impl Future<Output = ()>) -> anyhow::Result<Summary> {
    let profile = heli_sim::Profile::resolve(&cfg.profile)?;
    let plant: Box<dyn Plant> = match &cfg.plant {
        PlantChoice::Sim => Box::new(SimPlant::new(&cfg.profile, cfg.seed)?),
        PlantChoice::Hil(ep) => Box::new(HilPlant::connect(HilConfig {
            endpoint: ep.clone(),
            encoders: crate::plant::hil::encoders_of(&profile),
            timeout: cfg.plant_timeout,
            retry: DEFAULT_RETRY.min(cfg.plant_timeout / 4),
            system_id: cfg.system_id,
        })?),
    };
    let start = load_params(&profile, cfg.params.as_deref(), cfg.controller);
    for n in &start.notes {
        tracing::warn!("{n}");
    }
    // A file given but not to be written (corrupt or unreadable): the ground stations are
    // reminded for the whole run that changes are not saved.
    let params_problem = match (&cfg.params, &start.persist) {
        (Some(p), None) => Some(format!("{} not usable", p.display())),
        _ => None,
    };
    let link_cfg = LinkConfig {
        endpoints: cfg.endpoints.clone(),
        system_id: cfg.system_id,
        component_id: ids::VEHICLE_COMPONENT_ID,
        signing: signing_key(cfg.signing_key.as_deref())?,
        tlog: cfg.log.clone(),
        peer_timeout: DEFAULT_PEER_TIMEOUT,
    };
    let link = Link::bind(link_cfg).await?;
    let addrs: Vec<String> = link.local_addrs().iter().map(|a| a.to_string()).collect();
    // The operator's start-up line (where to connect), not a diagnostic: always printed.
    eprintln!(
        "heli-vehicle: system {} on {} ({}), profile {}, {} Hz, speed {:?}",
        cfg.system_id,
        cfg.endpoints
            .iter()
            .map(|e| e.to_string())
            .collect::<Vec<_>>()
            .join(", "),
        addrs.join(", "),
        profile.name,
        (1.0 / cfg.dt).round(),
        cfg.speed
    );
    let persistence = match (&cfg.params, &start.persist) {
        (None, _) => Persistence::None,
        (Some(_), Some(_)) => Persistence::File,
        (Some(_), None) => Persistence::Unusable(start.notes.first().cloned().unwrap_or_default()),
    };
    let id = Identity {
        system_id: cfg.system_id,
        component_id: ids::VEHICLE_COMPONENT_ID,
        unix_epoch_us: Pacer::unix_time_us(),
    };
    fly(
        FlyParts {
            monitor: matches!(cfg.plant, PlantChoice::Hil(_)).then(|| Monitor::new(profile.stops)),
            plant,
            hold_when_disarmed: profile.stops.is_none(),
            store: start.store,
            persist: start.persist,
            persistence,
            rest_elevation: profile.stops.map(|s| s.elevation_min),
            notes: start.notes,
            params_problem,
            id,
            link,
        },
        cfg.dt,
        cfg.speed,
        shutdown,
    )
    .await
}

/// The parts [`fly`] is given (tests build them with their own plant and link).
pub struct FlyParts {
    /// What flies.
    pub plant: Box<dyn Plant>,
    /// Hold the plant still while disarmed (no rest position).
    pub hold_when_disarmed: bool,
    /// Plausibility checks (frozen encoder, lost tracking) for a plant that can lie: the
    /// HIL plant; `None` for the in-process simulator.
    pub monitor: Option<Monitor>,
    /// Parameters to start with.
    pub store: crate::params::ParamStore,
    /// Where to save them.
    pub persist: Option<PathBuf>,
    /// What ground stations are told about saving.
    pub persistence: Persistence,
    /// The plant's rest elevation (its stop), which arming requires; `None` without stops.
    pub rest_elevation: Option<f64>,
    /// Start-up problems to announce.
    pub notes: Vec<String>,
    /// Why the parameter file given cannot be used, if it cannot (repeated to the ground
    /// stations while it holds).
    pub params_problem: Option<String>,
    /// Who we are.
    pub id: Identity,
    /// The link, bound.
    pub link: Link,
}

impl std::fmt::Debug for FlyParts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlyParts")
            .field("id", &self.id)
            .field("persist", &self.persist)
            .finish_non_exhaustive()
    }
}

/// Fly at a control period of `dt` s, paced at `speed`, until `shutdown`.
pub async fn fly(
    parts: FlyParts,
    dt: f64,
    speed: Speed,
    shutdown: impl Future<Output = ()>,
) -> anyhow::Result<Summary> {
    let mut plant = parts.plant;
    let first = plant.measure();
    let pilot = Pilot::new(
        parts.store.controller(),
        parts.store.gains().clone(),
        &first,
    )?;
    let mut vehicle = VehicleLink::new(parts.id, parts.store, 0.0);
    vehicle.set_persistence(parts.persistence);
    vehicle.set_rest_elevation(parts.rest_elevation);
    vehicle.set_signing_required(parts.link.signing());
    for n in &parts.notes {
        vehicle.announce(MavSeverity::MAV_SEVERITY_WARNING, n);
    }
    let mut f = Flight {
        plant,
        hold_when_disarmed: parts.hold_when_disarmed,
        pilot,
        vehicle,
        link: parts.link,
        persist: parts.persist,
        save_due: false,
        armed: false,
        last: Output::default(),
        indices: Indices::default(),
        measured: first,
        monitor: HealthMonitor::default(),
        health: Health::default(),
        params_problem: parts.params_problem,
        plant_fault: None,
        plausibility: parts.monitor,
    };
    let mut pacer = Pacer::new(dt, speed);
    tokio::pin!(shutdown);
    let mut ticks: u64 = 0;
    'run: loop {
        let now = ticks as f64 * dt;
        f.check_health(now, pacer.reanchored());
        f.control_tick(now, dt).await;
        ticks += 1;
        match pacer.next_deadline() {
            Some(deadline) => loop {
                tokio::select! {
                    biased;
                    _ = &mut shutdown => break 'run,
                    _ = tokio::time::sleep_until(deadline) => break,
                    inbound = f.link.recv() => f.inbound(&inbound, now + dt).await,
                }
            },
            None => {
                // Lockstep: serve whatever has arrived, then let the network run once.
                while let Some(inbound) = f.link.try_recv() {
                    f.inbound(&inbound, now + dt).await;
                }
                tokio::select! {
                    biased;
                    _ = &mut shutdown => break 'run,
                    _ = tokio::task::yield_now() => {}
                }
            }
        }
    }
    let out = f.save_params();
    f.send(out).await;
    f.link.flush().await;
    Ok(Summary {
        time: ticks as f64 * dt,
        ticks,
    })
}

impl Flight {
    fn snapshot(&self) -> Snapshot {
        let m = &self.measured;
        Snapshot {
            angles: m.angles,
            rates: m.rates.unwrap_or(self.pilot.last_observation().rates),
            reference: self.pilot.reference(),
            output: self.last,
            weights: self.pilot.weights(),
            zeta_e: self.indices.zeta_e,
            zeta_c: self.indices.zeta_c,
            health: self.health,
            plant_fault: self.plant_fault.clone(),
        }
    }

    /// Read every counter, keep the SYS_STATUS view and announce what the monitor says.
    fn check_health(&mut self, now: f64, reanchored: u64) {
        let counters = Counters {
            link: self.link.stats(),
            logging: self.link.logging(),
            reanchored,
            plant: self.plant.faults(),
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
            self.vehicle.announce(severity, &n.text);
        }
    }

    /// A plant step failed: latch it, stop commanding thrust (the state machine disarms
    /// and tells every ground station) and say so on stderr. Later failures of a latched
    /// plant are the same fault and are not announced again.
    fn plant_failed(&mut self, e: PlantError) {
        if self.plant_fault.is_some() {
            return;
        }
        let why = e.to_string();
        tracing::error!("{why}; rotors off");
        self.vehicle.plant_failed(&why);
        self.plant_fault = Some(why);
        self.apply_effects();
    }

    async fn control_tick(&mut self, now: f64, dt: f64) {
        let forgotten = self.link.take_forgotten();
        if !forgotten.is_empty() {
            self.vehicle.peers_forgotten(&forgotten);
        }
        if std::mem::take(&mut self.save_due) {
            let out = self.save_params();
            self.send(out).await;
        }
        self.measured = self.plant.measure();
        let snap = self.snapshot();
        let out = self.vehicle.tick(now, &snap);
        self.send(out).await;
        self.apply_effects();
        let m = self.measured;
        let stepped = if self.armed {
            let out = self.pilot.tick(&m, dt);
            self.indices.add(&out, dt);
            self.last = out;
            if let Some(e) = self
                .plausibility
                .as_mut()
                .and_then(|p| p.check(m.t, m.angles, out.errors, true))
            {
                self.plant_failed(e);
            }
            if self.armed {
                self.plant.step(out.front, out.back, dt)
            } else {
                self.plant.step(0.0, 0.0, dt)
            }
        } else {
            self.pilot.reset(&m);
            self.last = Output::default();
            if let Some(p) = self.plausibility.as_mut() {
                p.check(m.t, m.angles, [0.0; 3], false);
            }
            if self.hold_when_disarmed {
                self.plant.hold()
            } else {
                self.plant.step(0.0, 0.0, dt)
            }
        };
        if let Err(e) = stepped {
            self.plant_failed(e);
        }
    }

    async fn inbound(&mut self, inbound: &Inbound, now: f64) {
        let snap = self.snapshot();
        let out = self.vehicle.handle(inbound, now, &snap);
        self.send(out).await;
        self.apply_effects();
    }

    async fn send(&mut self, out: Vec<(Destination, Outbound)>) {
        for (dest, o) in out {
            self.link.send(dest, &o).await;
        }
    }

    fn apply_effects(&mut self) {
        for e in self.vehicle.take_effects() {
            match e {
                Effect::Arm => {
                    self.pilot.reset(&self.measured);
                    self.indices = Indices::default();
                    self.armed = true;
                    self.plant.set_armed(true);
                }
                Effect::Disarm => {
                    self.armed = false;
                    self.plant.set_armed(false);
                }
                Effect::SetTarget { elevation, travel } => self.pilot.set_target(elevation, travel),
                Effect::SetController(name) => {
                    if let Err(e) = self.pilot.switch_controller(name) {
                        self.vehicle.announce(
                            MavSeverity::MAV_SEVERITY_ERROR,
                            &format!("controller switch failed: {e}"),
                        );
                    }
                }
                Effect::SetGains(g) => {
                    if let Err(e) = self.pilot.set_gains(*g) {
                        self.vehicle.announce(
                            MavSeverity::MAV_SEVERITY_ERROR,
                            &format!("gains refused: {e}"),
                        );
                    }
                }
                Effect::SetSigning(key) => self.link.set_signing(key),
                Effect::SaveParams => self.save_due = true,
            }
        }
    }

    /// Write the parameter file; returns what the state machine sends once it is written
    /// (the PARAM_VALUEs it held back for the save).
    fn save_params(&mut self) -> Vec<(Destination, Outbound)> {
        let mut result = Ok(());
        if let Some(path) = &self.persist {
            // The health monitor tells the ground stations (at once, then reminding), so a
            // flood of PARAM_SETs on a full disk cannot flood them with STATUSTEXT.
            match file::save(path, &self.vehicle.params().to_map()) {
                Ok(()) => self.params_problem = None,
                Err(e) => {
                    if self.params_problem.is_none() {
                        tracing::error!("{e}");
                    }
                    self.params_problem = Some(format!("cannot save: {e}"));
                    result = Err(e.to_string());
                }
            }
        }
        self.vehicle.params_saved(result)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::link::Endpoint;
    use crate::run::setup::profile_gains;
    use std::time::Duration;

    #[tokio::test]
    async fn lockstep_runs_ahead_of_the_wall_clock_and_stops_cleanly() {
        let dir = std::env::temp_dir().join(format!("heli-fly-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let params = dir.join("params.toml");
        let profile = heli_sim::Profile::builtin("paper").unwrap();
        let link = Link::bind(LinkConfig::new(vec![Endpoint::UdpIn(
            "127.0.0.1:0".parse().unwrap(),
        )]))
        .await
        .unwrap();
        let parts = FlyParts {
            plant: Box::new(SimPlant::new("paper", 0).unwrap()),
            hold_when_disarmed: true,
            monitor: None,
            store: crate::params::ParamStore::new(profile_gains(&profile)),
            persist: Some(params.clone()),
            persistence: Persistence::File,
            rest_elevation: None,
            notes: vec!["a note".into()],
            params_problem: None,
            id: Identity {
                system_id: 1,
                component_id: 1,
                unix_epoch_us: 0,
            },
            link,
        };
        let summary = fly(
            parts,
            0.01,
            Speed::Max,
            tokio::time::sleep(Duration::from_millis(300)),
        )
        .await
        .unwrap();
        assert!(
            summary.ticks > 100,
            "lockstep ran {} ticks in 0.3 s",
            summary.ticks
        );
        assert!((summary.time - summary.ticks as f64 * 0.01).abs() < 1e-9);
        let saved = crate::params::file::load(&params)
            .unwrap()
            .expect("saved at shutdown");
        assert_eq!(saved.len(), crate::params::PARAMS.len());
    }
}
