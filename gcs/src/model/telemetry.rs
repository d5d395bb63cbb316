//! What the ground station knows of one vehicle's flight: mode, armed state, angles against
//! their references, rotor forces, tracking errors, ζ_e/ζ_c, fuzzy weights, mission progress,
//! and the history of each for the plots.
//!
//! The mapping is the vehicle's (docs/protocol.md): ATTITUDE roll = elevation ε, pitch = θ,
//! yaw = travel ψ wrapped; ATTITUDE_TARGET's quaternion holds the references in use;
//! NAMED_VALUE_FLOAT carries the unwrapped travel ("TRAVEL"), its target ("TRAV_TGT"), the
//! errors ("ERR_E", "ERR_P", "ERR_T"), "ZETA_E", "ZETA_C" and the virtual inputs "V1", "V2",
//! "U2"; ACTUATOR_OUTPUT_STATUS actuator[0]/[1] are the front/back rotor forces (N);
//! DEBUG_FLOAT_ARRAY "WEIGHTS" carries the adapted weights in chunks of 58, and "WEIGHT_AX"
//! how many of them belong to ε, θ, ψ (`heli_protocol::telemetry::weights::Layout`).

use std::collections::BTreeMap;

use heli_protocol::FlightMode;
use heli_protocol::angles::{euler_from_quaternion, wrap_pi};
use heli_protocol::dialect::{MavMessage, MavType, MissionState};
use heli_protocol::mode::is_armed;
use heli_protocol::telemetry::{NamedValue, weights};

use super::history::History;

use heli_protocol::telemetry::weights::WEIGHT_CHUNK;

/// Histories plotted by the live view, all in degrees or newtons against the GCS clock.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Histories {
    /// ε, deg.
    pub elevation: History,
    /// ε*, deg.
    pub elevation_ref: History,
    /// θ, deg.
    pub pitch: History,
    /// θ*, deg.
    pub pitch_ref: History,
    /// ψ unwrapped, deg.
    pub travel: History,
    /// ψ* unwrapped (near ψ), deg.
    pub travel_ref: History,
    /// Front rotor force, N.
    pub front: History,
    /// Back rotor force, N.
    pub back: History,
    /// Virtual input v1, N.
    pub v1: History,
    /// Virtual input v2, N.
    pub v2: History,
    /// Pitch input u2, N.
    pub u2: History,
}

/// The latest value of every quantity, `None` until first heard.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Telemetry {
    /// Flight mode from HEARTBEAT (None for a custom_mode we do not know).
    pub mode: Option<FlightMode>,
    /// HEARTBEAT custom_mode as received.
    pub custom_mode: u32,
    /// Armed flag from HEARTBEAT.
    pub armed: bool,
    /// MAV_TYPE of the sender.
    pub mav_type: Option<MavType>,
    /// MAV_STATE name (STANDBY/ACTIVE/CRITICAL...).
    pub system_status: String,
    /// Vehicle time of the last ATTITUDE, s.
    pub time_boot: Option<f64>,
    /// ε, θ, ψ (ψ unwrapped when TRAVEL is known), rad.
    pub angles: Option<[f64; 3]>,
    /// ε̇, θ̇, ψ̇, rad/s.
    pub rates: Option<[f64; 3]>,
    /// ε*, θ*, ψ* (ψ* unwrapped continuously), rad.
    pub references: Option<[f64; 3]>,
    /// Unwrapped ψ target the vehicle was commanded ("TRAV_TGT"), rad.
    pub travel_target: Option<f64>,
    /// Front and back rotor forces, N.
    pub rotors: Option<[f64; 2]>,
    /// Every NAMED_VALUE_FLOAT by name.
    pub named: BTreeMap<String, f64>,
    /// The fuzzy weights (chunks joined in array_id order, with the last chunk's padding).
    pub weights: Vec<f64>,
    /// How many weights have ever been non-zero (the count when no layout was received).
    pub weights_seen: usize,
    /// The last weights layout received: the count per axis.
    pub weight_layout: Option<weights::Layout>,
    /// MISSION_CURRENT: current item, total, state name.
    pub mission: Option<(u16, u16, String)>,
    /// Last MISSION_ITEM_REACHED seq.
    pub reached: Option<u16>,
    /// Histories for plots.
    pub history: Histories,
}

fn deg(r: f64) -> f64 {
    r.to_degrees()
}

fn enum_name<T: std::fmt::Debug>(v: &T, prefix: &str) -> String {
    let s = format!("{v:?}");
    s.strip_prefix(prefix).unwrap_or(&s).to_string()
}

impl Telemetry {
    /// One of the vehicle's named values, when heard.
    pub fn value(&self, v: NamedValue) -> Option<f64> {
        self.named.get(v.name()).copied()
    }

    /// Tracking errors e_ε, e_θ, e_ψ, rad, when known.
    pub fn errors(&self) -> Option<[f64; 3]> {
        Some([
            self.value(NamedValue::ErrorElevation)?,
            self.value(NamedValue::ErrorPitch)?,
            self.value(NamedValue::ErrorTravel)?,
        ])
    }

    /// ζ_e and ζ_c, when known.
    pub fn zetas(&self) -> Option<[f64; 2]> {
        Some([
            self.value(NamedValue::ZetaE)?,
            self.value(NamedValue::ZetaC)?,
        ])
    }

    /// Virtual inputs v1, v2, u2, N, when known.
    pub fn inputs(&self) -> Option<[f64; 3]> {
        Some([
            self.value(NamedValue::V1)?,
            self.value(NamedValue::V2)?,
            self.value(NamedValue::U2)?,
        ])
    }

    /// Unwrapped travel: [`NamedValue::Travel`] when heard, else ATTITUDE yaw.
    fn travel_unwrapped(&self, wrapped: f64) -> f64 {
        match self.value(NamedValue::Travel) {
            // TRAVEL comes at a lower rate than ATTITUDE: add the wrapped change since.
            Some(t) => t + wrap_pi(wrapped - wrap_pi(t)),
            None => wrapped,
        }
    }

    /// Update from one message of this vehicle at GCS time `now`.
    pub fn update(&mut self, msg: &MavMessage, now: f64) {
        match msg {
            MavMessage::HEARTBEAT(h) => {
                self.custom_mode = h.custom_mode;
                self.mode = FlightMode::from_custom_mode(h.custom_mode);
                self.armed = is_armed(h.base_mode);
                self.mav_type = Some(h.mavtype);
                self.system_status = enum_name(&h.system_status, "MAV_STATE_");
            }
            MavMessage::ATTITUDE(a) => {
                let travel = self.travel_unwrapped(f64::from(a.yaw));
                let angles = [f64::from(a.roll), f64::from(a.pitch), travel];
                self.angles = Some(angles);
                self.rates = Some([
                    f64::from(a.rollspeed),
                    f64::from(a.pitchspeed),
                    f64::from(a.yawspeed),
                ]);
                self.time_boot = Some(f64::from(a.time_boot_ms) / 1000.0);
                let h = &mut self.history;
                h.elevation.push(now, deg(angles[0]));
                h.pitch.push(now, deg(angles[1]));
                h.travel.push(now, deg(angles[2]));
            }
            MavMessage::ATTITUDE_TARGET(t) => {
                // A malformed quaternion tells us nothing; keep the last good references.
                if let Ok(e) = euler_from_quaternion(t.q) {
                    // The filtered reference moves continuously: unwrap it next to its last
                    // value (or the travel itself at first), not next to a far target.
                    let near = self
                        .references
                        .map(|r| r[2])
                        .or(self.angles.map(|a| a[2]))
                        .unwrap_or(0.0);
                    let travel_ref = near + wrap_pi(e.yaw - near);
                    let r = [e.roll, e.pitch, travel_ref];
                    self.references = Some(r);
                    let h = &mut self.history;
                    h.elevation_ref.push(now, deg(r[0]));
                    h.pitch_ref.push(now, deg(r[1]));
                    h.travel_ref.push(now, deg(r[2]));
                }
            }
            MavMessage::NAMED_VALUE_FLOAT(n) => {
                let name = n.name.to_str().unwrap_or("").trim().to_string();
                let v = f64::from(n.value);
                if name.is_empty() || !v.is_finite() {
                    return;
                }
                match NamedValue::from_name(&name) {
                    Some(NamedValue::TravelTarget) => self.travel_target = Some(v),
                    Some(NamedValue::V1) => self.history.v1.push(now, v),
                    Some(NamedValue::V2) => self.history.v2.push(now, v),
                    Some(NamedValue::U2) => self.history.u2.push(now, v),
                    _ => {}
                }
                // Bound the map: a sender inventing names must not grow it without end.
                if self.named.len() < 64 || self.named.contains_key(&name) {
                    self.named.insert(name, v);
                }
            }
            MavMessage::ACTUATOR_OUTPUT_STATUS(a) => {
                let f = [f64::from(a.actuator[0]), f64::from(a.actuator[1])];
                self.rotors = Some(f);
                self.history.front.push(now, f[0]);
                self.history.back.push(now, f[1]);
            }
            MavMessage::DEBUG_FLOAT_ARRAY(d) => {
                if let Some(layout) = weights::Layout::from_message(d) {
                    self.weight_layout = Some(layout);
                    return;
                }
                let Some(start) = weights::offset(d) else {
                    return;
                };
                if self.weights.len() < start + WEIGHT_CHUNK {
                    self.weights.resize(start + WEIGHT_CHUNK, 0.0);
                }
                for (w, v) in self.weights[start..].iter_mut().zip(d.data) {
                    *w = f64::from(v);
                }
                let nonzero = self
                    .weights
                    .iter()
                    .rposition(|w| *w != 0.0)
                    .map_or(0, |i| i + 1);
                self.weights_seen = self.weights_seen.max(nonzero);
            }
            MavMessage::MISSION_CURRENT(m) => {
                let state = if m.mission_state == MissionState::MISSION_STATE_UNKNOWN {
                    String::new()
                } else {
                    enum_name(&m.mission_state, "MISSION_STATE_")
                };
                self.mission = Some((m.seq, m.total, state));
            }
            MavMessage::MISSION_ITEM_REACHED(m) => self.reached = Some(m.seq),
            _ => {}
        }
    }

    /// The weights without the zero padding of the last chunk: as many as the layout says,
    /// or, before a layout arrived (or when it asks for more than were received), the most
    /// that have ever been non-zero (a weight that is exactly zero right now still counts
    /// once it has moved).
    pub fn weights_trimmed(&self) -> &[f64] {
        match self.weight_split() {
            Some(_) => &self.weights[..self.weight_layout.map_or(0, |l| l.total())],
            None => &self.weights[..self.weights_seen.min(self.weights.len())],
        }
    }

    /// The weights of ε, θ, ψ as the layout splits them; `None` without a layout that the
    /// received weights fill.
    pub fn weight_split(&self) -> Option<[(weights::Axis, &[f64]); 3]> {
        self.weight_layout?.split(&self.weights)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use heli_protocol::angles::{Euler, quaternion_from_euler};
    use heli_protocol::dialect::*;

    fn named(name: &str, value: f32) -> MavMessage {
        MavMessage::NAMED_VALUE_FLOAT(NAMED_VALUE_FLOAT_DATA {
            time_boot_ms: 0,
            value,
            name: name.into(),
        })
    }

    #[test]
    fn heartbeat_gives_mode_and_armed() {
        let mut t = Telemetry::default();
        t.update(
            &MavMessage::HEARTBEAT(HEARTBEAT_DATA {
                custom_mode: 2,
                mavtype: MavType::MAV_TYPE_HELICOPTER,
                base_mode: heli_protocol::mode::base_mode(true),
                system_status: MavState::MAV_STATE_ACTIVE,
                ..Default::default()
            }),
            0.0,
        );
        assert_eq!(t.mode, Some(FlightMode::Track));
        assert!(t.armed);
        assert_eq!(t.system_status, "ACTIVE");
    }

    #[test]
    fn attitude_and_references_map_to_elevation_pitch_travel() {
        let mut t = Telemetry::default();
        t.update(&named("TRAVEL", 7.0), 0.0); // more than one turn
        t.update(&named("TRAV_TGT", 7.2), 0.0);
        t.update(
            &MavMessage::ATTITUDE(ATTITUDE_DATA {
                time_boot_ms: 1500,
                roll: 0.1,
                pitch: -0.05,
                yaw: wrap_pi(7.01) as f32,
                ..Default::default()
            }),
            1.0,
        );
        let a = t.angles.expect("angles");
        assert!((a[0] - 0.1).abs() < 1e-6);
        assert!((a[2] - 7.01).abs() < 1e-5, "travel unwrapped: {}", a[2]);
        assert_eq!(t.time_boot, Some(1.5));
        let q = quaternion_from_euler(Euler::from_helicopter(0.2, 0.03, 7.15));
        t.update(
            &MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                q,
                ..Default::default()
            }),
            1.0,
        );
        let r = t.references.expect("refs");
        assert!((r[0] - 0.2).abs() < 1e-5 && (r[1] - 0.03).abs() < 1e-5);
        assert!(
            (r[2] - 7.15).abs() < 1e-4,
            "ref unwrapped near travel: {}",
            r[2]
        );
        assert_eq!(t.history.elevation.len(), 1);
        assert_eq!(t.history.travel_ref.len(), 1);
        // A garbage quaternion keeps the last references.
        t.update(
            &MavMessage::ATTITUDE_TARGET(ATTITUDE_TARGET_DATA {
                q: [0.0; 4],
                ..Default::default()
            }),
            2.0,
        );
        assert_eq!(t.references, Some(r));
    }

    #[test]
    fn control_signals_weights_and_mission() {
        let mut t = Telemetry::default();
        for (n, v) in [
            ("ERR_E", 0.01),
            ("ERR_P", 0.02),
            ("ERR_T", 0.03),
            ("ZETA_E", 1.5),
            ("ZETA_C", 20.0),
            ("V1", 3.0),
            ("V2", 0.5),
            ("U2", 0.1),
        ] {
            t.update(&named(n, v), 0.0);
        }
        t.update(&named("BAD", f32::NAN), 0.0);
        assert!(!t.named.contains_key("BAD"));
        assert_eq!(t.errors().map(|e| e[2] as f32), Some(0.03));
        assert_eq!(t.zetas(), Some([1.5, 20.0]));
        assert_eq!(t.inputs().map(|i| i[0]), Some(3.0));
        let mut actuator = [0.0f32; 32];
        actuator[0] = 1.25;
        actuator[1] = 1.5;
        t.update(
            &MavMessage::ACTUATOR_OUTPUT_STATUS(ACTUATOR_OUTPUT_STATUS_DATA {
                time_usec: 0,
                active: 2,
                actuator,
            }),
            0.0,
        );
        assert_eq!(t.rotors, Some([1.25, 1.5]));
        // Chunk `array_id` of the weights, as the vehicle sends it.
        let weights_chunk = |array_id, data| {
            MavMessage::DEBUG_FLOAT_ARRAY(DEBUG_FLOAT_ARRAY_DATA {
                time_usec: 0,
                array_id,
                name: "WEIGHTS".into(),
                data,
            })
        };
        let mut data = [0.0f32; 58];
        data[..3].copy_from_slice(&[0.5, -0.25, 0.125]);
        t.update(&weights_chunk(2, data), 0.0);
        assert_eq!(t.weights.len(), 116);
        assert_eq!(t.weights_trimmed().len(), 61);
        assert_eq!(t.weights[58], 0.5);
        t.update(&weights_chunk(u16::MAX, data), 0.0);
        assert_eq!(t.weights.len(), 116, "hostile array ids are ignored");
        // A weight back at exactly zero still counts.
        data[2] = 0.0;
        t.update(&weights_chunk(2, data), 0.0);
        assert_eq!(t.weights_trimmed().len(), 61);
        assert!(t.weight_split().is_none(), "no layout yet");
        // The layout of it2 with the gravity weight: 26 + 25 + 25 = 76, the trailing ones
        // still zero.
        let layout = weights::Layout::new([26, 25, 25]);
        t.update(&MavMessage::DEBUG_FLOAT_ARRAY(layout.message(0)), 0.0);
        assert_eq!(t.weight_layout, Some(layout));
        assert_eq!(t.weights_trimmed().len(), 76);
        let [(_, e), (_, p), (_, tr)] = t.weight_split().expect("split");
        assert_eq!((e.len(), p.len(), tr.len()), (26, 25, 25));
        assert_eq!(tr[7], 0.5, "weight 58 is the eighth of travel");
        t.update(
            &MavMessage::MISSION_CURRENT(MISSION_CURRENT_DATA {
                seq: 1,
                total: 3,
                mission_state: MissionState::MISSION_STATE_ACTIVE,
                ..Default::default()
            }),
            0.0,
        );
        assert_eq!(t.mission, Some((1, 3, "ACTIVE".to_string())));
    }
}
