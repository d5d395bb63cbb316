//! The same scenario flown against the in-process simulator and through the HIL link to a
//! `heli_sim::serve` loop (on a thread, real UDP on 127.0.0.1) in lockstep.
//!
//! The wire carries the rotor forces exactly (three f32 terms per force, see
//! `heli_protocol::hil::split3`) and the angles exactly (encoder counts, or f64 radians),
//! and the lockstep step lengths are whole microseconds equal to the control period. So
//! the trajectories are **bit-identical**, under both profiles and with disturbances.
//! (With the forces as plain f32, the `paper` nominal run moved by 4.4e-2 rad: the adaptive
//! autopilot amplifies 1e-8 N differences, which is why the wire refines them.)

#![allow(clippy::unwrap_used)] // test helpers: a panic is the failure report

use heli_protocol::hil_io::HilPort;
use heli_sim::serve::{ServeOptions, serve};
use heli_sim::{HeliParams, Profile, Scenario};
use heli_vehicle::control::registry::{ControllerKind, Gains};
use heli_vehicle::eval::run::gains_for_profile;
use heli_vehicle::onboard::scheduled::Scheduled;
use heli_vehicle::plant::hil::{HilConfig, HilPlant, encoders_of};
use heli_vehicle::plant::{Plant, PlantError, SimPlant};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

const DT: f64 = 0.01;

/// Fly `scenario` on `plant`; the measured angles at every tick. `f32_wire` rounds the
/// forces as the wire does.
fn fly(
    plant: &mut dyn Plant,
    profile: &Profile,
    scenario: &Scenario,
    f32_wire: bool,
) -> Vec<[f64; 3]> {
    let gains = gains_for_profile(&Gains::tuned(&profile.name).unwrap(), profile);
    let first = plant.measure();
    let schedule = heli_vehicle::eval::run::schedule(scenario);
    let mut flight = Scheduled::new(
        ControllerKind::It2,
        gains,
        schedule,
        &first,
        scenario.duration,
    )
    .unwrap();
    plant.set_armed(true);
    let wire = |f: f64| if f32_wire { f as f32 as f64 } else { f };
    let mut out = Vec::new();
    for _ in 0..(scenario.duration / DT).round() as usize {
        flight.period(plant, DT, wire).expect("plant step");
        out.push(flight.measured().angles);
    }
    out
}

struct Served {
    stop: Arc<AtomicBool>,
    thread: Option<std::thread::JoinHandle<()>>,
    addr: std::net::SocketAddr,
}

impl Drop for Served {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
    }
}

fn serve_on_thread(profile: &Profile, scenario: &Scenario, faults: Vec<&str>) -> Served {
    let mut port = HilPort::open(&"udpin:127.0.0.1:0".parse().unwrap(), 1, 25).unwrap();
    let addr = port.local_addr().unwrap();
    let opts = ServeOptions {
        params: scenario.plant_params(&HeliParams::default()),
        profile: profile.clone(),
        disturbances: scenario.disturbances.clone(),
        seed: 0,
        faults: faults.iter().map(|f| f.parse().unwrap()).collect(),
        system_id: 1,
    };
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let thread = std::thread::spawn(move || {
        serve(&mut port, &opts, &s2, |_| {}).unwrap();
    });
    Served {
        stop,
        thread: Some(thread),
        addr,
    }
}

fn hil_plant(served: &Served, profile: &Profile, timeout_ms: u64) -> HilPlant {
    HilPlant::connect(HilConfig {
        endpoint: format!("udpout:{}", served.addr).parse().unwrap(),
        encoders: encoders_of(profile),
        timeout: Duration::from_millis(timeout_ms),
        retry: Duration::from_millis(20),
        system_id: 1,
    })
    .unwrap()
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(x, y)| (0..3).map(move |i| (x[i] - y[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn lockstep_over_udp_flies_the_in_process_trajectory() {
    for (profile, scenario) in [
        ("paper", "nominal"),
        ("rig", "nominal"),
        ("paper", "disturbance"),
    ] {
        let profile = Profile::builtin(profile).unwrap();
        let scenario = Scenario::builtin(scenario).unwrap();
        let served = serve_on_thread(&profile, &scenario, vec![]);
        let mut hil = hil_plant(&served, &profile, 2000);
        let over_wire = fly(&mut hil, &profile, &scenario, false);
        let mut local =
            SimPlant::for_scenario(&profile, &scenario, &HeliParams::default(), 0).unwrap();
        let exact = fly(&mut local, &profile, &scenario, false);
        assert_eq!(
            over_wire, exact,
            "{} / {}: HIL must fly the in-process trajectory bit for bit",
            profile.name, scenario.name
        );
        let mut local =
            SimPlant::for_scenario(&profile, &scenario, &HeliParams::default(), 0).unwrap();
        let rounded = fly(&mut local, &profile, &scenario, true);
        let d = max_diff(&rounded, &exact);
        eprintln!(
            "{} / {}: f32-only forces would move it by {d:.3e} rad",
            profile.name, scenario.name
        );
    }
}

#[test]
fn a_silent_plant_is_declared_dead_within_the_timeout() {
    let profile = Profile::builtin("paper").unwrap();
    let scenario = Scenario::builtin("nominal").unwrap();
    let served = serve_on_thread(&profile, &scenario, vec!["0.5:SIM_MUTE=1"]);
    let mut hil = hil_plant(&served, &profile, 200);
    let t0 = std::time::Instant::now();
    let mut err = None;
    for _ in 0..100 {
        if let Err(e) = hil.step(2.0, 2.0, DT) {
            err = Some(e);
            break;
        }
    }
    let e = err.expect("a muted plant fails a step");
    assert!(matches!(e, PlantError::Dead { .. }), "{e}");
    assert!(t0.elapsed() < Duration::from_secs(3));
    // Muted from the step that reaches 0.5 s: its answer is the first one lost.
    assert!(
        (hil.measure().t - 0.49).abs() < 1e-9,
        "last good sample before the mute: {}",
        hil.measure().t
    );
    assert!(hil.step(0.0, 0.0, DT).is_err(), "the failure is latched");
}

#[test]
fn stale_dropped_and_lossy_links_are_told_apart() {
    let profile = Profile::builtin("rig").unwrap();
    let scenario = Scenario::builtin("nominal").unwrap();
    // Stale: answers keep the old timestamp.
    let served = serve_on_thread(&profile, &scenario, vec!["0.1:SIM_STALE=1"]);
    let mut hil = hil_plant(&served, &profile, 200);
    let e = (0..50)
        .find_map(|_| hil.step(0.0, 0.0, DT).err())
        .expect("stale detected");
    assert!(matches!(e, PlantError::Stale { .. }), "{e}");
    drop(served);
    // Dropout of travel.
    let served = serve_on_thread(&profile, &scenario, vec!["0.1:SIM_DROP=4"]);
    let mut hil = hil_plant(&served, &profile, 200);
    let e = (0..50)
        .find_map(|_| hil.step(0.0, 0.0, DT).err())
        .expect("dropout detected");
    assert_eq!(e, PlantError::Dropout { axis: "travel" });
    drop(served);
    // 30 % of the answers lost: retries carry the flight, nothing fails.
    let served = serve_on_thread(&profile, &scenario, vec!["0:SIM_LOSS=0.3"]);
    let mut hil = hil_plant(&served, &profile, 1000);
    for _ in 0..100 {
        hil.step(0.0, 0.0, DT).expect("a lossy link still steps");
    }
    assert!(hil.stats().resends > 10, "{:?}", hil.stats());
    assert!((hil.measure().t - 1.0).abs() < 1e-9);
}

#[test]
fn a_plant_sending_malformed_samples_is_refused_by_name() {
    use heli_protocol::MavMessage;
    use heli_protocol::hil::{HilCommand, HilSample};
    // A fake bridge: a good first sample, then WHEEL_DISTANCE with a count of 4.
    let mut port = HilPort::open(&"udpin:127.0.0.1:0".parse().unwrap(), 1, 25).unwrap();
    let addr = port.local_addr().unwrap();
    let stop = Arc::new(AtomicBool::new(false));
    let s2 = stop.clone();
    let fake = std::thread::spawn(move || {
        for _ in 0..2000 {
            if s2.load(Ordering::Relaxed) {
                break;
            }
            for r in port.recv(Duration::from_millis(20)).unwrap() {
                let Some(Ok(cmd)) = HilCommand::from_message(&r.message) else {
                    continue;
                };
                let mut m = HilSample {
                    time_usec: cmd.time_usec,
                    position: [0.0; 3],
                    rates: None,
                }
                .to_message();
                if cmd.time_usec > 0
                    && let MavMessage::WHEEL_DISTANCE(d) = &mut m
                {
                    d.count = 4;
                }
                port.send(m, r.from).unwrap();
            }
        }
    });
    let mut hil = HilPlant::connect(HilConfig {
        endpoint: format!("udpout:{addr}").parse().unwrap(),
        encoders: heli_protocol::hil::Encoders::exact(),
        timeout: Duration::from_millis(200),
        retry: Duration::from_millis(20),
        system_id: 1,
    })
    .unwrap();
    let e = hil.step(0.0, 0.0, DT).unwrap_err();
    assert!(
        matches!(&e, PlantError::Invalid(why) if why.contains("count 4")),
        "{e}"
    );
    stop.store(true, Ordering::Relaxed);
    fake.join().unwrap();
}
