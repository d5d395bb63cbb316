//! The HIL wire contract between the vehicle and its plant (the `heli-sim serve` process or a
//! hardware bridge in front of the real rig): which MAVLink messages carry what, in which
//! units, and how encoder counts map to angles. Both sides use this module, so neither needs
//! to know the other. `docs/hardware.md` explains the choices for someone writing a bridge.
//!
//! - Vehicle → plant: **HIL_ACTUATOR_CONTROLS (93)**. `controls[0]`, `controls[1]` = front and
//!   back rotor force commands in newtons (not the −1…1 of the message's description: the
//!   plant's input is a force, and a bridge converts it to motor volts); `controls[2..6]`
//!   refine them to the exact f64 ([`split3`]: front = c0 + c2 + c4, back = c1 + c3 + c5),
//!   because the adaptive autopilot is sensitive enough that f32 forces alone move the
//!   trajectory by centiradians (measured: 4.4e-2 rad on the `paper` nominal run); a bridge
//!   reads c0, c1 and ignores the rest; `mode` carries
//!   MAV_MODE_FLAG_SAFETY_ARMED while the vehicle is armed (a bridge outputs 0 V otherwise);
//!   `flags` bit 0 = HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP. In lockstep `time_usec` is the plant
//!   time the plant must step to (holding the forces) before it answers; free-running, the
//!   vehicle's send time.
//! - Plant → vehicle: **WHEEL_DISTANCE (9000)**, the dialect's raw-encoder message: `time_usec`
//!   = measurement time (plant clock, µs), `distance[0..3]` = encoder positions ε, θ, ψ in
//!   counts from the encoder zero (whole numbers in an f64: exact up to 2^53 counts, so
//!   multi-turn travel never wraps or loses a count), `distance[3..6]` = rates ε̇, θ̇, ψ̇ in rad/s
//!   when the plant has rate sensors (`count` = 6) and absent otherwise (`count` = 3). NaN in
//!   an axis = that encoder gave no reading (dropout).
//! - Plant parameters (faults, see `docs/hardware.md`): PARAM_SET / PARAM_VALUE to the plant's
//!   component id [`PLANT_COMPONENT_ID`].
//!
//! A plant without encoders (the `paper` profile's exact angles) reports angles in rad in the
//! same fields, with [`Encoders::exact`]; both ends must agree on the [`Encoders`], which
//! come from the profile they were started with.

use crate::dialect::{
    HIL_ACTUATOR_CONTROLS_DATA, HilActuatorControlsFlags, MavModeFlag, WHEEL_DISTANCE_DATA,
};
use crate::frame::{STX_V2, parse_datagram};
use crate::{Encoder, MavMessage, Outbound};
use std::f64::consts::TAU;

/// Component id of the plant (MAV_COMP_ID_USER1): the simulator or the hardware bridge.
pub const PLANT_COMPONENT_ID: u8 = 25;
/// `count` of a WHEEL_DISTANCE with angles only.
pub const COUNT_ANGLES: u8 = 3;
/// `count` of a WHEEL_DISTANCE with angles and rates.
pub const COUNT_WITH_RATES: u8 = 6;

/// Encoder geometry of the three axes (ε, θ, ψ).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Encoders {
    /// Counts per revolution per axis; `None` = exact angles in rad on the wire.
    pub counts_per_rev: Option<[u32; 3]>,
    /// The angle at which each encoder reads 0 counts (where it was reset: on the rig at rest
    /// on the table), rad.
    pub zero: [f64; 3],
}

impl Encoders {
    /// No encoders: angles travel in rad.
    pub const fn exact() -> Self {
        Self {
            counts_per_rev: None,
            zero: [0.0; 3],
        }
    }

    /// Radians per count of `axis` (0 ε, 1 θ, 2 ψ), or `None` without encoders.
    pub fn count_size(&self, axis: usize) -> Option<f64> {
        self.counts_per_rev
            .map(|c| TAU / f64::from(c[axis % 3].max(1)))
    }

    /// Angles (rad, already on the encoder grid) to wire values: counts, or rad when exact.
    /// NaN stays NaN (no reading).
    pub fn to_wire(&self, angles: [f64; 3]) -> [f64; 3] {
        let mut w = angles;
        for (i, v) in w.iter_mut().enumerate() {
            if let Some(q) = self.count_size(i) {
                *v = ((*v - self.zero[i]) / q).round();
            }
        }
        w
    }

    /// Wire values back to angles, rad: `zero + counts · q` (the simulator's own formula, so
    /// quantised angles come back bit for bit). NaN stays NaN.
    pub fn from_wire(&self, wire: [f64; 3]) -> [f64; 3] {
        let mut a = wire;
        for (i, v) in a.iter_mut().enumerate() {
            if let Some(q) = self.count_size(i) {
                *v = self.zero[i] + *v * q;
            }
        }
        a
    }
}

/// A rotor command from the vehicle.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HilCommand {
    /// Lockstep: the plant time to step to, µs. Free-running: the vehicle's send time.
    pub time_usec: u64,
    /// Front rotor force command, N.
    pub front: f64,
    /// Back rotor force command, N.
    pub back: f64,
    /// The vehicle is armed (a bridge must output no thrust otherwise).
    pub armed: bool,
    /// Lockstep: step to `time_usec`, then answer.
    pub lockstep: bool,
}

/// One measurement from the plant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HilSample {
    /// Measurement time on the plant clock, µs.
    pub time_usec: u64,
    /// Encoder positions ε, θ, ψ in wire units (counts, or rad when exact); NaN = no reading.
    pub position: [f64; 3],
    /// Rates ε̇, θ̇, ψ̇, rad/s, when the plant measures them.
    pub rates: Option<[f64; 3]>,
}

/// Why a HIL message was refused.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum HilError {
    /// A force command that is NaN or infinite.
    #[error("HIL_ACTUATOR_CONTROLS with a non-finite rotor command")]
    NonFiniteCommand,
    /// WHEEL_DISTANCE with a `count` other than 3 or 6.
    #[error("WHEEL_DISTANCE count {0}: expected 3 (angles) or 6 (angles and rates)")]
    BadCount(u8),
    /// A position that is infinite, or rates that are not finite.
    #[error("WHEEL_DISTANCE with an infinite position or a non-finite rate")]
    NonFiniteSample,
}

impl HilCommand {
    /// The message.
    pub fn to_message(&self) -> MavMessage {
        let mut controls = [0f32; 16];
        let (f, b) = (split3(self.front), split3(self.back));
        for k in 0..3 {
            controls[2 * k] = f[k];
            controls[2 * k + 1] = b[k];
        }
        let mut mode = MavModeFlag::MAV_MODE_FLAG_HIL_ENABLED;
        if self.armed {
            mode |= MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED;
        }
        MavMessage::HIL_ACTUATOR_CONTROLS(HIL_ACTUATOR_CONTROLS_DATA {
            time_usec: self.time_usec,
            flags: if self.lockstep {
                HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP
            } else {
                HilActuatorControlsFlags::empty()
            },
            controls,
            mode,
        })
    }

    /// The command in a message, `None` if it is not HIL_ACTUATOR_CONTROLS.
    pub fn from_message(m: &MavMessage) -> Option<Result<HilCommand, HilError>> {
        let MavMessage::HIL_ACTUATOR_CONTROLS(d) = m else {
            return None;
        };
        let c = &d.controls;
        let front = join3([c[0], c[2], c[4]]);
        let back = join3([c[1], c[3], c[5]]);
        if !(front.is_finite() && back.is_finite()) {
            return Some(Err(HilError::NonFiniteCommand));
        }
        Some(Ok(HilCommand {
            time_usec: d.time_usec,
            front,
            back,
            armed: d.mode.contains(MavModeFlag::MAV_MODE_FLAG_SAFETY_ARMED),
            lockstep: d
                .flags
                .contains(HilActuatorControlsFlags::HIL_ACTUATOR_CONTROLS_FLAGS_LOCKSTEP),
        }))
    }
}

impl HilSample {
    /// The message.
    pub fn to_message(&self) -> MavMessage {
        let mut distance = [0f64; 16];
        distance[..3].copy_from_slice(&self.position);
        let count = match self.rates {
            Some(r) => {
                distance[3..6].copy_from_slice(&r);
                COUNT_WITH_RATES
            }
            None => COUNT_ANGLES,
        };
        MavMessage::WHEEL_DISTANCE(WHEEL_DISTANCE_DATA {
            time_usec: self.time_usec,
            distance,
            count,
        })
    }

    /// The sample in a message, `None` if it is not WHEEL_DISTANCE.
    pub fn from_message(m: &MavMessage) -> Option<Result<HilSample, HilError>> {
        let MavMessage::WHEEL_DISTANCE(d) = m else {
            return None;
        };
        let rates = match d.count {
            COUNT_ANGLES => None,
            COUNT_WITH_RATES => Some([d.distance[3], d.distance[4], d.distance[5]]),
            c => return Some(Err(HilError::BadCount(c))),
        };
        let position = [d.distance[0], d.distance[1], d.distance[2]];
        if position.iter().any(|p| p.is_infinite())
            || rates.is_some_and(|r| r.iter().any(|x| !x.is_finite()))
        {
            return Some(Err(HilError::NonFiniteSample));
        }
        Some(Ok(HilSample {
            time_usec: d.time_usec,
            position,
            rates,
        }))
    }
}

/// An f64 as three f32 terms whose exact sum is the f64 (24 + 24 + 24 bits ≥ 53): the first
/// is the value rounded to f32 (what a bridge reads), the others refine it. Values beyond
/// the f32 range give an infinite first term (refused on receipt).
pub fn split3(x: f64) -> [f32; 3] {
    let hi = x as f32;
    let r1 = x - f64::from(hi);
    let mid = r1 as f32;
    let lo = (r1 - f64::from(mid)) as f32;
    [hi, mid, lo]
}

/// The f64 of [`split3`]'s terms. A sender that fills only the first term (a bridge, or a
/// tool) gives that f32 value.
pub fn join3(t: [f32; 3]) -> f64 {
    let [hi, mid, lo] = t.map(f64::from);
    if !(hi.is_finite() && mid.is_finite() && lo.is_finite()) {
        return f64::NAN;
    }
    hi + mid + lo
}

/// Seconds to whole µs (the wire's clock), rounded.
pub fn to_usec(t: f64) -> u64 {
    if t.is_finite() && t > 0.0 {
        (t * 1e6).round() as u64
    } else {
        0
    }
}

/// µs to seconds.
pub fn from_usec(us: u64) -> f64 {
    us as f64 / 1e6
}

/// Unsigned MAVLink 2 frames of one sender, with its sequence counter.
#[derive(Debug, Clone)]
pub struct FrameWriter {
    encoder: Encoder,
    sequence: u8,
}

impl FrameWriter {
    /// Frames from `system_id`/`component_id`.
    pub fn new(system_id: u8, component_id: u8) -> Self {
        Self {
            encoder: Encoder::new(system_id, component_id),
            sequence: 0,
        }
    }

    /// One frame for `m`.
    pub fn frame(&mut self, m: MavMessage) -> Vec<u8> {
        let seq = self.sequence;
        self.sequence = self.sequence.wrapping_add(1);
        // Unsigned frames of dialect messages always encode.
        self.encoder
            .encode(&Outbound::Message(m), seq, 0)
            .unwrap_or_default()
    }
}

/// The length a MAVLink 2 frame starting at `rest[0]` claims (`rest` has ≥ 3 bytes).
fn frame_len(rest: &[u8]) -> usize {
    let signed = rest[2] & crate::frame::IFLAG_SIGNED != 0;
    crate::frame::V2_HEADER_LEN
        + usize::from(rest[1])
        + crate::frame::CRC_LEN
        + if signed {
            crate::frame::SIGNATURE_LEN
        } else {
            0
        }
}

/// The offset of the first complete, CRC-valid frame after `rest[0]`, if any.
fn later_frame(rest: &[u8]) -> Option<usize> {
    (1..rest.len()).find(|&i| {
        let r = &rest[i..];
        if r[0] != STX_V2 || r.len() < 3 || r.len() < frame_len(r) {
            return false;
        }
        let len = frame_len(r);
        matches!(parse_datagram(&r[..len]).first(), Some(Ok(f)) if f.raw.len() == len)
    })
}

/// Largest number of bytes a [`Deframer`] keeps while waiting for the rest of a frame.
pub const DEFRAMER_LIMIT: usize = 4096;

/// MAVLink 2 frames out of a byte stream (a serial line), CRC-checked. Junk is skipped one
/// byte at a time; the buffer never holds more than [`DEFRAMER_LIMIT`] bytes.
#[derive(Debug, Default, Clone)]
pub struct Deframer {
    buf: Vec<u8>,
    skipped: u64,
}

impl Deframer {
    /// An empty deframer.
    pub fn new() -> Self {
        Self::default()
    }

    /// Add received bytes; returns every complete, CRC-valid message now available (with the
    /// sender's system and component id).
    pub fn push(&mut self, bytes: &[u8]) -> Vec<(u8, u8, MavMessage)> {
        self.buf.extend_from_slice(bytes);
        let mut out = Vec::new();
        let mut start = 0;
        loop {
            let Some(off) = self.buf[start..].iter().position(|&b| b == STX_V2) else {
                self.skipped += (self.buf.len() - start) as u64;
                start = self.buf.len();
                break;
            };
            self.skipped += off as u64;
            start += off;
            let rest = &self.buf[start..];
            if rest.len() < 3 {
                break;
            }
            let len = frame_len(rest);
            if rest.len() < len {
                // Incomplete: unless a complete valid frame starts later in the buffer, in
                // which case this STX was junk (a false start must not hold real frames back
                // until enough bytes arrive to fill its claimed length).
                match later_frame(rest) {
                    Some(skip) => {
                        self.skipped += skip as u64;
                        start += skip;
                        continue;
                    }
                    None => break,
                }
            }
            let found = parse_datagram(&rest[..len]);
            match found.into_iter().next() {
                Some(Ok(f)) if f.raw.len() == len => {
                    if let Ok(m) = f.message {
                        out.push((
                            u8::try_from(f.header.system_id).unwrap_or(0),
                            f.header.component_id,
                            m,
                        ));
                    }
                    start += len;
                }
                _ => {
                    self.skipped += 1;
                    start += 1;
                }
            }
        }
        self.buf.drain(..start);
        if self.buf.len() > DEFRAMER_LIMIT {
            let cut = self.buf.len() - DEFRAMER_LIMIT;
            self.skipped += cut as u64;
            self.buf.drain(..cut);
        }
        out
    }

    /// Bytes skipped so far as not part of any valid frame.
    pub fn skipped(&self) -> u64 {
        self.skipped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rig() -> Encoders {
        Encoders {
            counts_per_rev: Some([4096, 4096, 8192]),
            zero: [-0.48, 0.0, 0.0],
        }
    }

    #[test]
    fn quantised_angles_survive_the_wire_bit_for_bit() {
        let e = rig();
        for n in [-300i64, -1, 0, 1, 7, 2047, 1_000_000_000] {
            let mut angles = [0.0; 3];
            for (i, a) in angles.iter_mut().enumerate() {
                let q = e.count_size(i).unwrap();
                *a = e.zero[i] + (n as f64) * q;
            }
            let wire = e.to_wire(angles);
            assert!(wire.iter().all(|w| *w == n as f64), "{wire:?}");
            assert_eq!(e.from_wire(wire), angles);
        }
    }

    #[test]
    fn multi_turn_travel_keeps_every_count() {
        // 10⁵ turns of travel at 8192 counts/rev: 8.192e8 counts, exact in an f64.
        let e = rig();
        let q = e.count_size(2).unwrap();
        let counts = 819_200_001.0;
        let angle = e.from_wire([0.0, 0.0, counts])[2];
        assert_eq!(e.to_wire([e.zero[0], 0.0, angle])[2], counts);
        assert!((angle - counts * q).abs() < 1e-6);
    }

    proptest::proptest! {
        #[test]
        fn forces_cross_the_wire_bit_for_bit(x in -1e6f64..1e6) {
            proptest::prop_assert_eq!(join3(split3(x)).to_bits(), x.to_bits());
        }
    }

    #[test]
    fn exact_encoders_pass_angles_unchanged() {
        let e = Encoders::exact();
        let a = [0.123456789, -0.5, 12.0];
        assert_eq!(e.from_wire(e.to_wire(a)), a);
    }

    #[test]
    fn messages_round_trip_through_frames_and_a_noisy_stream() {
        let cmd = HilCommand {
            time_usec: 10_000,
            front: 2.25,
            back: -1.5,
            armed: true,
            lockstep: true,
        };
        let sample = HilSample {
            time_usec: 10_000,
            position: [12.0, f64::NAN, -3.0],
            rates: Some([0.1, 0.2, 0.3]),
        };
        let mut w = FrameWriter::new(1, PLANT_COMPONENT_ID);
        let mut bytes = vec![0xFD, 0x01, 0x55];
        bytes.extend(w.frame(cmd.to_message()));
        bytes.extend([0xFD, 0xFD, 7]);
        bytes.extend(w.frame(sample.to_message()));
        let mut d = Deframer::new();
        let mut got = Vec::new();
        for chunk in bytes.chunks(5) {
            got.extend(d.push(chunk));
        }
        assert_eq!(got.len(), 2, "{got:?}");
        assert_eq!(HilCommand::from_message(&got[0].2), Some(Ok(cmd)));
        let s = HilSample::from_message(&got[1].2).unwrap().unwrap();
        assert_eq!(s.time_usec, 10_000);
        assert!(s.position[1].is_nan());
        assert_eq!(s.rates, sample.rates);
        assert!(d.skipped() >= 3);
    }

    #[test]
    fn bad_messages_are_refused_with_reasons() {
        let mut m = HilCommand {
            time_usec: 0,
            front: f64::NAN,
            back: 0.0,
            armed: false,
            lockstep: false,
        }
        .to_message();
        assert_eq!(
            HilCommand::from_message(&m),
            Some(Err(HilError::NonFiniteCommand))
        );
        if let MavMessage::HIL_ACTUATOR_CONTROLS(d) = &mut m {
            d.controls[0] = 1.0;
            assert!(d.controls[2].is_nan(), "the refinements carry the NaN too");
            d.controls[2] = 0.0;
            d.controls[4] = 0.0;
        }
        assert!(HilCommand::from_message(&m).unwrap().is_ok());
        let mut s = HilSample {
            time_usec: 1,
            position: [0.0; 3],
            rates: None,
        }
        .to_message();
        if let MavMessage::WHEEL_DISTANCE(d) = &mut s {
            d.count = 4;
        }
        assert_eq!(
            HilSample::from_message(&s),
            Some(Err(HilError::BadCount(4)))
        );
        assert!(HilSample::from_message(&m).is_none());
    }

    #[test]
    fn a_flooded_deframer_stays_bounded() {
        let mut d = Deframer::new();
        let junk = vec![0xFDu8; 10_000];
        assert!(d.push(&junk).is_empty());
        assert!(d.buf.len() <= DEFRAMER_LIMIT);
    }

    #[test]
    fn usec_conversion_is_exact_for_whole_microseconds() {
        assert_eq!(to_usec(0.01), 10_000);
        assert_eq!(from_usec(10_000), 0.01);
        assert_eq!(to_usec(f64::NAN), 0);
        assert_eq!(to_usec(-1.0), 0);
    }
}
