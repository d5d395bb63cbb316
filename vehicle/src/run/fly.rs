//! The driver of `heli-vehicle run`: sockets, pacing, the plant and the parameter file
//! around the pure vehicle core ([`VehicleCore`]), one tick per control period of
//! simulated time, in lockstep with the plant.
//!
//! Each tick k (vehicle time t = k·dt, which is also `time_boot_ms`):
//! 1. measure the plant; [`VehicleCore::step`] with the measurement and the link's
//!    counters; send what it returns and execute its requests (save the parameters, set the
//!    signing key), reporting their outcome back at once;
//! 2. pass its rotor command to the plant (thrust, off, or held still) and report a plant
//!    failure back to the core;
//! 3. until the tick's wall deadline, serve the network: every received message goes
//!    through [`VehicleCore::handle`] at once (answers are sent at once), at the next tick's
//!    time: inputs change only at tick boundaries, so a run is the same at any speed.
//!
//! Disarmed, a plant with a rest position (a profile with stops: the rig on its table) is
//! stepped with the rotors off and settles there; a plant without one (the `paper`
//! profile, which would fall forever) is held still, as an operator holds the rig.

use super::PlantChoice;
use super::RunConfig;
use super::pacer::{Pacer, Speed};
use super::setup::{load_params, signing_key};
use crate::link::{DEFAULT_PEER_TIMEOUT, Inbound, Link, LinkConfig, Role};
use crate::mav::{Identity, Persistence};
use crate::onboard::{Decided, Inputs, Report, Request, Rotors, Setup, VehicleCore};
use crate::params::file;
use crate::plant::hil::{DEFAULT_RETRY, HilConfig, HilPlant};
use crate::plant::monitor::Monitor;
use crate::plant::{Plant, SimPlant};
use heli_protocol::ids;
use std::future::Future;
use std::path::PathBuf;

/// At `--speed max`, the ticks run between two turns of the network (the reader tasks, the
/// shutdown signal). A turn costs a system call and more instructions than the vehicle core's
/// own overhead per tick; 16 ticks are 30–50 µs of wall time at 5000× real time, far below
/// anything a ground station could notice. Messages still take effect at a tick boundary,
/// as at every speed (which tick is the wall clock's business at `max`, as it always was).
pub const LOCKSTEP_POLL_TICKS: u64 = 16;

/// What a finished run reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Summary {
    /// Vehicle time reached, s.
    pub time: f64,
    /// Control ticks run.
    pub ticks: u64,
}

/// The driver's state: the core and what it cannot touch itself (plant, link, parameter file).
struct Driver {
    core: VehicleCore,
    plant: Box<dyn Plant>,
    link: Link,
    persist: Option<PathBuf>,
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
        role: Role::Vehicle,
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
        unix_epoch_us: crate::link::unix_time_us(),
    };
    fly(
        FlyParts {
            plant,
            persist: start.persist,
            link,
            setup: Setup {
                id,
                store: start.store,
                persistence,
                rest_elevation: profile.stops.map(|s| s.elevation_min),
                hold_when_disarmed: profile.stops.is_none(),
                monitor: matches!(cfg.plant, PlantChoice::Hil(_))
                    .then(|| Monitor::new(profile.stops)),
                notes: start.notes,
                params_problem,
                signing: false,
            },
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
    /// Where to save the parameters.
    pub persist: Option<PathBuf>,
    /// The link, bound.
    pub link: Link,
    /// What the vehicle core starts from (its `signing` is taken from the link).
    pub setup: Setup,
}

impl std::fmt::Debug for FlyParts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("FlyParts")
            .field("setup", &self.setup)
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
    let setup = Setup {
        signing: parts.link.signing(),
        ..parts.setup
    };
    let core = VehicleCore::new(setup, &first)?;
    let mut f = Driver {
        core,
        plant,
        link: parts.link,
        persist: parts.persist,
    };
    let mut pacer = Pacer::new(dt, speed)?;
    tokio::pin!(shutdown);
    let mut ticks: u64 = 0;
    'run: loop {
        let now = ticks as f64 * dt;
        f.control_tick(now, dt, pacer.reanchored()).await;
        ticks += 1;
        match pacer.next_tick() {
            Some(tick) => {
                tokio::pin!(tick);
                loop {
                    tokio::select! {
                        biased;
                        _ = &mut shutdown => break 'run,
                        _ = &mut tick => break,
                        inbound = f.link.recv() => f.inbound(&inbound, now + dt).await,
                    }
                }
            }
            None => {
                // Lockstep: every LOCKSTEP_POLL_TICKS ticks, let the network run once (and
                // look for a shutdown), then serve whatever has arrived (the reader tasks
                // only run while this loop yields, so nothing arrives in between).
                if ticks.is_multiple_of(LOCKSTEP_POLL_TICKS) {
                    tokio::select! {
                        biased;
                        _ = &mut shutdown => break 'run,
                        _ = tokio::task::yield_now() => {}
                    }
                    while let Some(inbound) = f.link.try_recv() {
                        f.inbound(&inbound, now + dt).await;
                    }
                }
            }
        }
    }
    let values = f.core.param_values();
    f.save_params(values).await;
    f.link.flush().await;
    Ok(Summary {
        time: ticks as f64 * dt,
        ticks,
    })
}

impl Driver {
    async fn control_tick(&mut self, now: f64, dt: f64, reanchored: u64) {
        let forgotten = self.link.take_forgotten();
        let input = Inputs {
            inbound: &[],
            measurement: self.plant.measure(),
            link: self.link.stats(),
            logging: self.link.logging(),
            reanchored,
            plant: self.plant.faults(),
            forgotten: &forgotten,
            nobody_listening: !self.link.has_audience(),
        };
        let out = self.core.step(&input, now, dt);
        self.execute(out.decided).await;
        self.plant.set_armed(out.armed);
        let stepped = match out.rotors {
            Rotors::Thrust { front, back } => self.plant.step(front, back, dt),
            Rotors::Off => self.plant.step(0.0, 0.0, dt),
            Rotors::Hold => self.plant.hold(),
        };
        if let Err(e) = stepped {
            let d = self.core.report(Report::PlantFailed(e));
            self.plant.set_armed(self.core.armed());
            self.execute(d).await;
        }
    }

    async fn inbound(&mut self, inbound: &Inbound, now: f64) {
        let d = self.core.handle(inbound, now);
        self.execute(d).await;
    }

    /// Send what the core decided and do what it asked, reporting the outcome back.
    async fn execute(&mut self, d: Decided) {
        for (dest, o) in d.outbound {
            self.link.send(dest, &o).await;
        }
        for r in d.requests {
            match r {
                Request::SetSigning(key) => self.link.set_signing(key),
                Request::SaveParams(values) => self.save_params(values).await,
            }
        }
    }

    /// Write the parameter file (when there is one to write) and send what the core
    /// releases once it is written (the PARAM_VALUEs it held back for the save).
    async fn save_params(&mut self, values: std::collections::BTreeMap<String, f64>) {
        let result = match &self.persist {
            Some(path) => file::save(path, &values).map_err(|e| e.to_string()),
            None => Ok(()),
        };
        let d = self.core.report(Report::Saved(result));
        for (dest, o) in d.outbound {
            self.link.send(dest, &o).await;
        }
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
            persist: Some(params.clone()),
            link,
            setup: Setup {
                id: Identity {
                    system_id: 1,
                    component_id: 1,
                    unix_epoch_us: 0,
                },
                store: crate::params::ParamStore::new(profile_gains(&profile)),
                persistence: Persistence::File,
                rest_elevation: None,
                hold_when_disarmed: true,
                monitor: None,
                notes: vec!["a note".into()],
                params_problem: None,
                signing: false,
            },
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
