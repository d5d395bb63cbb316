//! Speed of the lockstep HIL round trip across the process boundary (docs/performance.md,
//! "HIL lockstep"): one 10 ms control period of `it2` on the `paper` nominal scenario —
//! the vehicle core's pilot path (`onboard::fly_period`) + plant step — with the plant in process (`SimPlant`) and with the plant in a
//! separate `heli-sim serve` process over UDP loopback (`HilPlant`), measured side by side
//! in one run. Control periods per second / 100 = the real-time factor at 100 Hz.
//!
//! Both loops fly continuously (the HIL plant cannot be reset without restarting its
//! process): the first 10 s are the nominal transient, the rest is the held set-point, the
//! same for both.
//!
//! Needs the release simulator: `cargo build --release -p heli-sim` (or HELI_SIM_BIN=path).
//! Run: `cargo bench -p heli-vehicle --bench hil -- --warm-up-time 1 --measurement-time 5`

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use heli_sim::{HeliParams, Profile, Scenario};
use heli_vehicle::control::registry::{ControllerKind, Gains};
use heli_vehicle::eval::run::gains_for_profile;
use heli_vehicle::onboard::scheduled::Scheduled;
use heli_vehicle::plant::hil::{HilConfig, HilPlant, encoders_of};
use heli_vehicle::plant::{Plant, SimPlant};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::Duration;

const DT: f64 = 0.01;

struct Loop<P: Plant + 'static> {
    plant: P,
    flight: Scheduled,
}

impl<P: Plant + 'static> Loop<P> {
    fn new(mut plant: P, profile: &Profile, scenario: &Scenario) -> Self {
        let m = plant.measure();
        let schedule = heli_vehicle::eval::run::schedule(scenario);
        let gains = gains_for_profile(&Gains::tuned(&profile.name).unwrap_or_default(), profile);
        let flight = Scheduled::new(ControllerKind::It2, gains, schedule, &m, scenario.duration)
            .expect("controller builds");
        plant.set_armed(true);
        Self { plant, flight }
    }

    fn period(&mut self) {
        self.flight
            .period(&mut self.plant, DT, |f| f)
            .expect("plant step");
    }
}

struct SimProcess(Child);

impl Drop for SimProcess {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn sim_bin() -> PathBuf {
    std::env::var_os("HELI_SIM_BIN")
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/release/heli-sim")
        })
}

fn hil(c: &mut Criterion) {
    let profile = Profile::builtin("paper").expect("profile");
    let scenario = Scenario::builtin("nominal").expect("scenario");
    let bin = sim_bin();
    assert!(
        bin.is_file(),
        "{} missing: cargo build --release -p heli-sim (or set HELI_SIM_BIN)",
        bin.display()
    );
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .expect("a free port")
        .port();
    let _sim = SimProcess(
        Command::new(&bin)
            .args(["serve", "--link", &format!("udpin:127.0.0.1:{port}")])
            .args(["--profile", "paper", "--scenario", "nominal"])
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("heli-sim starts"),
    );
    let hil_plant = HilPlant::connect(HilConfig {
        endpoint: format!("udpout:127.0.0.1:{port}")
            .parse()
            .expect("endpoint"),
        encoders: encoders_of(&profile),
        timeout: Duration::from_secs(2),
        retry: Duration::from_millis(20),
        system_id: 1,
    })
    .expect("heli-sim serve answers");
    let local =
        SimPlant::for_scenario(&profile, &scenario, &HeliParams::default(), 0).expect("plant");
    let mut g = c.benchmark_group("hil_period");
    g.throughput(Throughput::Elements(1));
    let mut a = Loop::new(local, &profile, &scenario);
    g.bench_function("in_process", |b| b.iter(|| a.period()));
    let mut h = Loop::new(hil_plant, &profile, &scenario);
    g.bench_function("udp_process", |b| b.iter(|| h.period()));
    g.finish();
    eprintln!("hil: resends during the run: {}", h.plant.stats().resends);
}

criterion_group!(benches, hil);
criterion_main!(benches);
