//! `heli-sim serve`: the simulator as its own process behind a MAVLink HIL link, in lockstep.
//!
//! The wire contract (messages, units, encoder counts) is `heli_protocol::hil`; this module
//! only knows the plant. Lockstep: a HIL_ACTUATOR_CONTROLS whose `time_usec` is ahead of the
//! plant clock makes the simulator hold those forces up to that time and answer with the
//! WHEEL_DISTANCE measured there; one whose `time_usec` equals the plant clock (a retry after
//! a lost reply, or a poll) is answered with the last sample again without stepping; one from
//! the past is ignored. So the simulator's clock only moves when a command for the next step
//! has arrived, and a lost datagram costs a retry, never a step.
//!
//! [`Server`] is the pure core (messages in, messages out, no I/O); [`serve`] is the loop
//! around a [`HilPort`], with the link faults (latency, loss, mute) of [`faults`].

pub mod faults;

use crate::{Disturbance, HeliParams, Profile, Simulator};
use faults::{FaultError, Faults, ScheduledFault};
use heli_protocol::MavMessage;
use heli_protocol::dialect::{MavParamType, MavSeverity, PARAM_VALUE_DATA, STATUSTEXT_DATA};
use heli_protocol::hil::{Encoders, HilCommand, HilSample, PLANT_COMPONENT_ID};
use heli_protocol::hil_io::HilPort;
use heli_protocol::param_id::{decode_param_id, encode_param_id};
use rand::{RngExt as _, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};
use std::collections::VecDeque;
use std::net::SocketAddr;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// Longest step one command may ask for, s (a bigger jump is a confused peer, not a step).
pub const MAX_STEP_S: f64 = 1.0;

/// What the server is started with.
#[derive(Debug, Clone)]
pub struct ServeOptions {
    /// Plant parameters (the scenario's mass changes applied).
    pub params: HeliParams,
    /// Sensors, rotors, stops.
    pub profile: Profile,
    /// The scenario's disturbances.
    pub disturbances: Vec<Disturbance>,
    /// Seed of the profile's sensor noise (and, derived, of the injected noise and loss).
    pub seed: u64,
    /// Fault parameter changes due at plant times.
    pub faults: Vec<ScheduledFault>,
    /// System id the plant sends as (the vehicle's, as PX4's simulators do).
    pub system_id: u8,
}

/// What a message asks the server to send back.
#[derive(Debug, Clone, PartialEq)]
pub struct Reply {
    /// The message.
    pub message: MavMessage,
    /// Subject to the link faults (latency, loss, mute): measurements are, parameter
    /// answers are not (so a test can always switch a fault off again).
    pub faulty: bool,
}

/// The plant behind the link, without I/O.
#[derive(Debug)]
pub struct Server {
    sim: Simulator,
    encoders: Encoders,
    faults: Faults,
    schedule: VecDeque<ScheduledFault>,
    now_us: u64,
    last: HilSample,
    rng: ChaCha8Rng,
    steps: u64,
    notes: Vec<String>,
    warned_free_run: bool,
}

/// The encoders a plant under `profile` reports on the wire: the profile's counts per
/// revolution zeroed at its initial (rest) angles, or exact angles without encoders. The
/// vehicle calls this too, for the profile it was told the plant has.
pub fn encoders_of(profile: &Profile) -> Encoders {
    match profile.sensors.counts_per_rev {
        Some(c) => Encoders {
            counts_per_rev: Some(c),
            zero: profile.initial,
        },
        None => Encoders::exact(),
    }
}

impl Server {
    /// The plant at rest at the profile's initial angles, plant time 0.
    pub fn new(opts: &ServeOptions) -> Result<Self, crate::SimError> {
        let mut sim = Simulator::try_new(opts.params, &opts.profile, opts.seed)?;
        sim.set_disturbances(opts.disturbances.clone());
        let mut schedule: Vec<ScheduledFault> = opts.faults.clone();
        schedule.sort_by(|a, b| a.t.total_cmp(&b.t));
        let mut s = Self {
            sim,
            encoders: encoders_of(&opts.profile),
            faults: Faults::default(),
            schedule: schedule.into(),
            now_us: 0,
            last: HilSample {
                time_usec: 0,
                position: [0.0; 3],
                rates: None,
            },
            // A stream of its own, so injected faults never shift the profile's noise.
            rng: ChaCha8Rng::seed_from_u64(opts.seed ^ 0x5EED_FA17),
            steps: 0,
            notes: Vec::new(),
            warned_free_run: false,
        };
        s.apply_due();
        s.last = s.sample();
        Ok(s)
    }

    /// Steps run so far.
    pub fn steps(&self) -> u64 {
        self.steps
    }

    /// Plant time, s.
    pub fn time(&self) -> f64 {
        heli_protocol::hil::from_usec(self.now_us)
    }

    /// The simulator inside (true state, for tests).
    pub fn simulator(&self) -> &Simulator {
        &self.sim
    }

    /// The fault parameters in force.
    pub fn faults(&self) -> &Faults {
        &self.faults
    }

    /// Events worth logging since the last call (fault changes, refused commands).
    pub fn take_notes(&mut self) -> Vec<String> {
        std::mem::take(&mut self.notes)
    }

    /// Handle one message; returns what to send back to its sender.
    pub fn handle(&mut self, m: &MavMessage) -> Vec<Reply> {
        if let Some(cmd) = HilCommand::from_message(m) {
            return match cmd {
                Ok(cmd) => self.command(&cmd).into_iter().collect(),
                Err(e) => {
                    self.notes.push(format!("refused: {e}"));
                    Vec::new()
                }
            };
        }
        match m {
            MavMessage::PARAM_SET(d) if addressed(d.target_component) => {
                let name = decode_param_id(&d.param_id).unwrap_or_default();
                let mut out = Vec::new();
                match self.faults.set(&name, f64::from(d.param_value)) {
                    Ok(i) => {
                        self.notes
                            .push(format!("{name} = {} (by PARAM_SET)", d.param_value));
                        out.extend(self.param_value(i));
                    }
                    Err(e) => {
                        self.notes.push(e.to_string());
                        out.push(statustext(&e.to_string()));
                        if let Some(i) = Faults::index_of(&name) {
                            out.extend(self.param_value(i));
                        }
                    }
                }
                out
            }
            MavMessage::PARAM_REQUEST_LIST(d) if addressed(d.target_component) => (0
                ..Faults::count())
                .flat_map(|i| self.param_value(i))
                .collect(),
            MavMessage::PARAM_REQUEST_READ(d) if addressed(d.target_component) => {
                let i = if d.param_index >= 0 {
                    Some(d.param_index as usize)
                } else {
                    decode_param_id(&d.param_id)
                        .ok()
                        .and_then(|n| Faults::index_of(&n))
                };
                i.and_then(|i| self.param_value(i)).into_iter().collect()
            }
            _ => Vec::new(),
        }
    }

    fn command(&mut self, cmd: &HilCommand) -> Option<Reply> {
        if !cmd.lockstep {
            if !self.warned_free_run {
                self.warned_free_run = true;
                self.notes.push(
                    "HIL_ACTUATOR_CONTROLS without the lockstep flag ignored (only lockstep is served)"
                        .into(),
                );
            }
            return None;
        }
        if cmd.time_usec < self.now_us {
            return None;
        }
        if cmd.time_usec > self.now_us {
            let dt = (cmd.time_usec - self.now_us) as f64 / 1e6;
            if dt > MAX_STEP_S {
                self.notes.push(format!(
                    "refused a step of {dt} s (from {} to {} µs): at most {MAX_STEP_S} s",
                    self.now_us, cmd.time_usec
                ));
                return None;
            }
            self.apply_due();
            // The bridge's interlock: no thrust unless the vehicle says it is armed.
            let (kf, kb) = self.faults.thrust();
            let (f, b) = if cmd.armed {
                (cmd.front * kf, cmd.back * kb)
            } else {
                (0.0, 0.0)
            };
            if let Err(e) = self.sim.try_step(f, b, dt) {
                self.notes.push(format!("step refused: {e}"));
                return None;
            }
            self.now_us = cmd.time_usec;
            self.steps += 1;
            self.apply_due();
            self.last = self.sample();
        }
        Some(Reply {
            message: self.last.to_message(),
            faulty: true,
        })
    }

    /// The measurement at the present plant time, with the sensor faults applied.
    fn sample(&mut self) -> HilSample {
        if self.faults.stale() && self.steps > 0 {
            return self.last;
        }
        let m = self.sim.measure();
        let mut position = self.encoders.to_wire(m.angles);
        let sigma = self.faults.noise();
        for (i, p) in position.iter_mut().enumerate() {
            if sigma > 0.0
                && let Ok(n) = Normal::new(0.0, sigma)
            {
                let e = n.sample(&mut self.rng);
                // In whole counts, so readings stay on the encoder grid.
                *p += match self.encoders.count_size(i) {
                    Some(q) => (e / q).round(),
                    None => e,
                };
            }
            if self.faults.frozen(i) && self.steps > 0 {
                *p = self.last.position[i];
            }
            if self.faults.dropped(i) {
                *p = f64::NAN;
            }
        }
        HilSample {
            time_usec: self.now_us,
            position,
            rates: m.rates,
        }
    }

    fn apply_due(&mut self) {
        let now = self.time();
        while self.schedule.front().is_some_and(|f| f.t <= now + 1e-9) {
            let Some(f) = self.schedule.pop_front() else {
                break;
            };
            match self.faults.set(&f.name, f.value) {
                Ok(_) => self
                    .notes
                    .push(format!("{} = {} at t = {now} s", f.name, f.value)),
                Err(e) => self.notes.push(e.to_string()),
            }
        }
    }

    fn param_value(&self, i: usize) -> Option<Reply> {
        let (name, value) = self.faults.get(i)?;
        Some(Reply {
            message: MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
                param_value: value as f32,
                param_count: Faults::count() as u16,
                param_index: i as u16,
                param_id: encode_param_id(name).ok()?,
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            }),
            faulty: false,
        })
    }

    /// Whether a measurement reply is dropped now (SIM_LOSS, SIM_MUTE).
    fn drops_reply(&mut self) -> bool {
        if self.faults.muted() {
            return true;
        }
        let p = self.faults.loss();
        p > 0.0 && self.rng.random::<f64>() < p
    }
}

fn addressed(target_component: u8) -> bool {
    target_component == 0 || target_component == PLANT_COMPONENT_ID
}

fn statustext(text: &str) -> Reply {
    let mut t = [0u8; 50];
    let n = text.len().min(50);
    t[..n].copy_from_slice(&text.as_bytes()[..n]);
    Reply {
        message: MavMessage::STATUSTEXT(STATUSTEXT_DATA {
            severity: MavSeverity::MAV_SEVERITY_WARNING,
            text: t.into(),
            ..Default::default()
        }),
        faulty: false,
    }
}

/// What a finished [`serve`] reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ServeSummary {
    /// Plant steps run.
    pub steps: u64,
    /// Plant time reached, s.
    pub time: f64,
}

/// Serve the plant on `port` until `stop` is set (checked at least every 50 ms).
pub fn serve(
    port: &mut HilPort,
    opts: &ServeOptions,
    stop: &AtomicBool,
    mut log: impl FnMut(&str),
) -> anyhow::Result<ServeSummary> {
    let mut server = Server::new(opts)?;
    // Replies held back by SIM_LAT_MS: (due, message, to).
    let mut delayed: VecDeque<(Instant, MavMessage, Option<SocketAddr>)> = VecDeque::new();
    while !stop.load(Ordering::Relaxed) {
        let now = Instant::now();
        while delayed.front().is_some_and(|d| d.0 <= now) {
            if let Some((_, m, to)) = delayed.pop_front() {
                port.send(m, to)?;
            }
        }
        let wait = delayed
            .front()
            .map(|d| d.0.saturating_duration_since(now))
            .unwrap_or(Duration::from_millis(50))
            .min(Duration::from_millis(50));
        for r in port.recv(wait)? {
            for reply in server.handle(&r.message) {
                if !reply.faulty {
                    port.send(reply.message, r.from)?;
                    continue;
                }
                if server.drops_reply() {
                    continue;
                }
                let lat = server.faults().latency_s();
                if lat > 0.0 {
                    delayed.push_back((
                        Instant::now() + Duration::from_secs_f64(lat),
                        reply.message,
                        r.from,
                    ));
                } else {
                    port.send(reply.message, r.from)?;
                }
            }
        }
        for n in server.take_notes() {
            log(&n);
        }
    }
    Ok(ServeSummary {
        steps: server.steps(),
        time: server.time(),
    })
}

/// A fault problem, for the command line.
pub type ScheduleError = FaultError;

#[cfg(test)]
mod tests {
    use super::*;
    use heli_protocol::dialect::PARAM_SET_DATA;

    fn opts(profile: &str) -> ServeOptions {
        ServeOptions {
            params: HeliParams::default(),
            profile: Profile::builtin(profile).unwrap(),
            disturbances: Vec::new(),
            seed: 0,
            faults: Vec::new(),
            system_id: 1,
        }
    }

    fn cmd(t: u64, f: f64) -> MavMessage {
        HilCommand {
            time_usec: t,
            front: f,
            back: f,
            armed: true,
            lockstep: true,
        }
        .to_message()
    }

    fn sample(r: &[Reply]) -> HilSample {
        HilSample::from_message(&r[0].message).unwrap().unwrap()
    }

    #[test]
    fn lockstep_steps_only_on_a_new_time_and_matches_the_library() {
        let o = opts("rig");
        let mut s = Server::new(&o).unwrap();
        let mut sim = Simulator::new(o.params, &o.profile, 0);
        let first = sample(&s.handle(&cmd(0, 0.0)));
        assert_eq!(first.time_usec, 0);
        assert_eq!(s.steps(), 0);
        let enc = encoders_of(&o.profile);
        for k in 1..=200u64 {
            let r = sample(&s.handle(&cmd(k * 10_000, 2.8)));
            sim.step(2.8, 2.8, 0.01);
            assert_eq!(r.time_usec, k * 10_000);
            assert_eq!(enc.from_wire(r.position), sim.measure().angles, "step {k}");
        }
        // A retry is answered again without stepping; the past is ignored.
        let again = sample(&s.handle(&cmd(200 * 10_000, 0.0)));
        assert_eq!(again.time_usec, 2_000_000);
        assert_eq!(s.steps(), 200);
        assert!(s.handle(&cmd(10_000, 0.0)).is_empty());
        assert!(s.handle(&cmd(2_000_000 + 2_000_000, 0.0)).is_empty());
        assert!(!s.take_notes().is_empty());
        // Free-running commands are not served, and said so once.
        let free = HilCommand {
            time_usec: 2_010_000,
            front: 0.0,
            back: 0.0,
            armed: true,
            lockstep: false,
        }
        .to_message();
        assert!(s.handle(&free).is_empty() && s.handle(&free).is_empty());
        assert_eq!(s.take_notes().len(), 1);
        assert_eq!(s.steps(), 200);
    }

    #[test]
    fn scheduled_and_live_faults_change_the_samples() {
        let mut o = opts("rig");
        o.faults = vec!["0.05:SIM_DROP=1".parse().unwrap()];
        let mut s = Server::new(&o).unwrap();
        for k in 1..=4 {
            assert!(!sample(&s.handle(&cmd(k * 10_000, 0.0))).position[0].is_nan());
        }
        assert!(sample(&s.handle(&cmd(50_000, 0.0))).position[0].is_nan());
        let set = |name: &str, v: f32| {
            MavMessage::PARAM_SET(PARAM_SET_DATA {
                param_value: v,
                target_system: 1,
                target_component: PLANT_COMPONENT_ID,
                param_id: encode_param_id(name).unwrap(),
                param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
            })
        };
        let r = s.handle(&set("SIM_STALE", 1.0));
        assert!(matches!(r[0].message, MavMessage::PARAM_VALUE(_)));
        let a = sample(&s.handle(&cmd(60_000, 0.0)));
        assert_eq!(a.time_usec, 50_000, "stale sample keeps its timestamp");
        let r = s.handle(&set("SIM_LOSS", 2.0));
        assert!(matches!(r[0].message, MavMessage::STATUSTEXT(_)));
        assert_eq!(s.faults().loss(), 0.0);
        s.handle(&set("SIM_MUTE", 1.0));
        assert!(s.drops_reply());
    }

    #[test]
    fn a_lost_rotor_makes_the_helicopter_fall() {
        let o = opts("paper");
        let mut s = Server::new(&o).unwrap();
        let hover = HeliParams::default().hover_thrust() / 2.0;
        for k in 1..=100 {
            s.handle(&cmd(k * 10_000, hover));
        }
        let e_ok = s.simulator().state()[0];
        s.faults.set("SIM_THR_F", 0.0).unwrap();
        for k in 101..=200 {
            s.handle(&cmd(k * 10_000, hover));
        }
        assert!(e_ok.abs() < 1e-3, "{e_ok}");
        assert!(s.simulator().state()[0] < -0.1);
    }
}
