//! Speed of the closed loop (docs/performance.md): one 10 ms control period — the plant's
//! RK4 sub-steps at 1 kHz and its sensor read, then the vehicle core's pilot path
//! (`onboard::fly_period`: estimator, reference filter, controller, metrics) — per
//! registered controller; the plant alone as the baseline; and
//! whole 10 s runs of the nominal scenario (what `evaluate` and `montecarlo` pay per run).
//!
//! Each iteration is one period along the nominal scenario's real trajectory: the loop
//! starts afresh every 1000 periods (10 s), so transients and steady state are both in the
//! average; a restart clones a start built once and builds the controller anew (a few
//! allocations: well under 0.1 % of the 1000 periods it begins; `lqr` also solves its
//! Riccati equation, about 1 %).
//! The plant-alone baseline replays the rotor commands `it2` gave on that trajectory, so the
//! plant sees the same angles (trigonometry at exactly zero angle is faster and would
//! flatter the plant).
//!
//! `vehicle_paper` puts the whole vehicle core (`VehicleCore::step`: state machine with its
//! telemetry, health, pilot, metrics) flying `it2` in TRACK next to the pilot path alone.
//!
//! Run: `cargo bench -p heli-vehicle --bench step -- --warm-up-time 1 --measurement-time 3`

use criterion::{BenchmarkId, Criterion, Throughput, criterion_group, criterion_main};
use heli_protocol::dialect::MavCmd;
use heli_protocol::{FlightMode, MavMessage, station};
use heli_sim::{HeliParams, Profile, Scenario};
use heli_vehicle::control::registry::{ControllerKind, Gains};
use heli_vehicle::eval::run::gains_for_profile;
use heli_vehicle::eval::{RunSpec, run};
use heli_vehicle::link::{Inbound, InboundMessage};
use heli_vehicle::mav::Persistence;
use heli_vehicle::onboard::scheduled::Scheduled;
use heli_vehicle::onboard::{Inputs, Rotors, Setup, VehicleCore};
use heli_vehicle::params::ParamStore;
use heli_vehicle::plant::{Plant, PlantMeasurement, SimPlant};
use heli_vehicle::run::setup::profile_gains;
use std::hint::black_box;

/// Control period, s (Table 2: 100 Hz).
const DT: f64 = 0.01;
/// Periods of one nominal run (10 s).
const TICKS: usize = 1000;

/// The gains `evaluate` flies under a profile (checked-in tuned ones, else defaults).
fn gains(profile: &Profile) -> Gains {
    Gains::tuned(&profile.name).unwrap_or_default()
}

/// What an episode starts from, parsed and built once: the restarts inside a measurement
/// only clone it (until December 24 they parsed the gains and the scenario anew, which added
/// about 5 % to the per-period figure).
struct Start {
    kind: ControllerKind,
    plant: SimPlant,
    gains: Gains,
    scenario: Scenario,
}

impl Start {
    fn new(kind: ControllerKind, profile: &Profile) -> Self {
        let scenario = Scenario::builtin("nominal").expect("built-in scenario");
        let plant =
            SimPlant::for_scenario(profile, &scenario, &HeliParams::default(), 0).expect("plant");
        Self {
            kind,
            plant,
            gains: gains_for_profile(&gains(profile), profile),
            scenario,
        }
    }
}

/// The nominal scenario's closed loop, as `eval::run` sets it up, through the vehicle core's
/// pilot path (`onboard::fly_period`: pilot tick and metrics).
struct Episode {
    plant: SimPlant,
    flight: Scheduled,
    k: usize,
}

impl Episode {
    fn new(start: &Start) -> Self {
        let mut plant = start.plant.clone();
        let m = plant.measure();
        let flight = Scheduled::new(
            start.kind,
            start.gains.clone(),
            heli_vehicle::eval::run::schedule(&start.scenario),
            &m,
            start.scenario.duration,
        )
        .expect("controller builds");
        Self {
            plant,
            flight,
            k: 0,
        }
    }

    /// One period: tick the pilot on the last measurement, step the plant, measure.
    /// Returns the rotor commands sent.
    fn step(&mut self) -> (f64, f64) {
        let out = self
            .flight
            .period(&mut self.plant, DT, |f| f)
            .expect("the simulator cannot fail");
        self.k += 1;
        (out.front, out.back)
    }
}

fn bench_profile(c: &mut Criterion, group: &str, profile: &Profile) {
    let mut g = c.benchmark_group(group);
    // Plant alone: replay it2's commands of one nominal run from the same start.
    let mut rec = Episode::new(&Start::new(ControllerKind::It2, profile));
    let commands: Vec<(f64, f64)> = (0..TICKS).map(|_| rec.step()).collect();
    let start = Start::new(ControllerKind::It2, profile).plant;
    let mut plant = start.clone();
    let mut k = 0;
    g.bench_function("plant", |b| {
        b.iter(|| {
            if k == TICKS {
                plant = start.clone();
                k = 0;
            }
            let (front, back) = commands[k];
            plant.step(black_box(front), black_box(back), DT);
            k += 1;
            black_box(plant.measure())
        })
    });
    for kind in ControllerKind::ALL {
        let start = Start::new(kind, profile);
        let mut ep = Episode::new(&start);
        g.bench_function(BenchmarkId::new("closed_loop", kind.name()), |b| {
            b.iter(|| {
                if ep.k == TICKS {
                    ep = Episode::new(&start);
                }
                black_box(ep.step())
            })
        });
    }
    g.finish();
}

fn steps(c: &mut Criterion) {
    let paper = Profile::builtin("paper").expect("built-in profile");
    let rig = Profile::builtin("rig").expect("built-in profile");
    bench_profile(c, "step_paper", &paper);
    bench_profile(c, "step_rig", &rig);
}

/// Whole 10 s nominal runs under the paper profile through `eval::run` (set-up, metrics,
/// no recording); throughput is per period.
fn runs(c: &mut Criterion) {
    let profile = Profile::builtin("paper").expect("built-in profile");
    let scenario = Scenario::builtin("nominal").expect("built-in scenario");
    let g0 = gains(&profile);
    let mut g = c.benchmark_group("run_10s");
    g.throughput(Throughput::Elements(TICKS as u64));
    g.sample_size(20);
    for kind in ControllerKind::ALL {
        g.bench_function(kind.name(), |b| {
            b.iter(|| run(&RunSpec::new(&scenario, &profile, kind, &g0)).expect("run"))
        });
    }
    g.finish();
}

/// The whole vehicle core flying: state machine (telemetry at its default rates, built but
/// not encoded), health, pilot and metrics, armed in TRACK on the `paper` plant, set-points
/// alternating between the nominal step and rest every 10 s.
struct Vehicle {
    plant: SimPlant,
    core: VehicleCore,
    m: PlantMeasurement,
    k: u64,
}

fn from_gcs(msg: MavMessage) -> Inbound {
    Inbound::from_ground_station(1, InboundMessage::Known(msg))
}

fn setpoint(elevation: f64, travel: f64) -> Inbound {
    let target = station::attitude_target(elevation, travel, (1, 1), 0);
    from_gcs(MavMessage::SET_ATTITUDE_TARGET(target))
}

fn command(command: MavCmd, p1: f32, p2: f32) -> Inbound {
    let params = [p1, p2, 0.0, 0.0, 0.0, 0.0, 0.0];
    from_gcs(station::command_long(command, params, (1, 1), 0))
}

impl Vehicle {
    fn new(profile: &Profile) -> Self {
        let mut plant = SimPlant::new(&profile.name, 0).expect("plant");
        let m = plant.measure();
        let store = ParamStore::new(profile_gains(profile));
        let setup = Setup::bare(store, Persistence::None, 0);
        let core = VehicleCore::new(setup, &m).expect("core");
        let mut v = Self {
            plant,
            core,
            m,
            k: 0,
        };
        for _ in 0..60 {
            v.step(&[]);
        }
        let track = FlightMode::Track.custom_mode() as f32;
        v.step(&[command(MavCmd::MAV_CMD_COMPONENT_ARM_DISARM, 1.0, 0.0)]);
        v.step(&[command(MavCmd::MAV_CMD_DO_SET_MODE, 1.0, track)]);
        assert!(v.core.armed(), "the bench vehicle arms");
        v
    }

    fn step(&mut self, inbound: &[Inbound]) -> Rotors {
        let input = Inputs {
            inbound,
            measurement: self.m,
            ..Default::default()
        };
        let out = self.core.step(&input, self.k as f64 * DT, DT);
        match out.rotors {
            Rotors::Thrust { front, back } => self.plant.step(front, back, DT),
            Rotors::Off => self.plant.step(0.0, 0.0, DT),
            Rotors::Hold => {}
        }
        self.m = self.plant.measure();
        self.k += 1;
        black_box(out.decided.outbound.len());
        out.rotors
    }

    /// One period of the flight; every 1000 a new set-point.
    fn period(&mut self) -> Rotors {
        if self.k.is_multiple_of(TICKS as u64) {
            let out = (self.k / TICKS as u64).is_multiple_of(2);
            let (e, t) = if out { (0.3, 1.0) } else { (0.0, 0.0) };
            self.step(&[setpoint(e, t)])
        } else {
            self.step(&[])
        }
    }
}

/// The vehicle core against its pilot path alone, side by side (`it2`, `paper`).
fn vehicle(c: &mut Criterion) {
    let profile = Profile::builtin("paper").expect("built-in profile");
    let mut g = c.benchmark_group("vehicle_paper");
    let start = Start::new(ControllerKind::It2, &profile);
    let mut ep = Episode::new(&start);
    g.bench_function("pilot_path", |b| {
        b.iter(|| {
            if ep.k == TICKS {
                ep = Episode::new(&start);
            }
            black_box(ep.step())
        })
    });
    let mut v = Vehicle::new(&profile);
    g.bench_function("vehicle_core", |b| b.iter(|| black_box(v.period())));
    g.finish();
}

criterion_group!(benches, steps, runs, vehicle);
criterion_main!(benches);
