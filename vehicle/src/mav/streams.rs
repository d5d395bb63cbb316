//! Telemetry streams: which message goes out how often, on the vehicle's clock.
//!
//! Each stream has a default interval (from the SR_* parameters, or fixed for HEARTBEAT and
//! the 1 Hz status messages). SET_MESSAGE_INTERVAL overrides it *for the ground station that
//! asked* (until it resets it with 0, or is forgotten by the link): one GCS cannot slow down or
//! silence another's telemetry (issue 10 item 5). The default schedule goes to every peer
//! without an override of that stream, each override to its own peer. At most
//! [`MAX_OVERRIDES`] overrides are held. Intervals shorter than the control period are
//! accepted but can only be served once per tick.

use super::super::params::StreamRates;
use crate::link::{Destination, PeerId};

/// Per-peer interval overrides held at most (32 peers × a few streams each).
pub const MAX_OVERRIDES: usize = 128;

/// Message ids of every stream the vehicle can send periodically.
pub mod id {
    use heli_protocol::dialect::{
        ACTUATOR_OUTPUT_STATUS_DATA, ATTITUDE_DATA, ATTITUDE_TARGET_DATA, CURRENT_MODE_DATA,
        DEBUG_FLOAT_ARRAY_DATA, HEARTBEAT_DATA, MISSION_CURRENT_DATA, NAMED_VALUE_FLOAT_DATA,
        SYS_STATUS_DATA, SYSTEM_TIME_DATA,
    };
    use heli_protocol::mavlink::MessageData;

    /// HEARTBEAT.
    pub const HEARTBEAT: u32 = HEARTBEAT_DATA::ID;
    /// SYS_STATUS.
    pub const SYS_STATUS: u32 = SYS_STATUS_DATA::ID;
    /// SYSTEM_TIME.
    pub const SYSTEM_TIME: u32 = SYSTEM_TIME_DATA::ID;
    /// ATTITUDE.
    pub const ATTITUDE: u32 = ATTITUDE_DATA::ID;
    /// MISSION_CURRENT.
    pub const MISSION_CURRENT: u32 = MISSION_CURRENT_DATA::ID;
    /// ATTITUDE_TARGET.
    pub const ATTITUDE_TARGET: u32 = ATTITUDE_TARGET_DATA::ID;
    /// NAMED_VALUE_FLOAT (the whole group of named values).
    pub const NAMED_VALUE_FLOAT: u32 = NAMED_VALUE_FLOAT_DATA::ID;
    /// DEBUG_FLOAT_ARRAY (fuzzy weights).
    pub const DEBUG_FLOAT_ARRAY: u32 = DEBUG_FLOAT_ARRAY_DATA::ID;
    /// ACTUATOR_OUTPUT_STATUS (rotor forces).
    pub const ACTUATOR_OUTPUT_STATUS: u32 = ACTUATOR_OUTPUT_STATUS_DATA::ID;
    /// CURRENT_MODE.
    pub const CURRENT_MODE: u32 = CURRENT_MODE_DATA::ID;
}

/// Every streamable id, in the order they are served within a tick.
pub const STREAMS: [u32; 10] = [
    id::HEARTBEAT,
    id::SYS_STATUS,
    id::SYSTEM_TIME,
    id::ATTITUDE,
    id::ATTITUDE_TARGET,
    id::ACTUATOR_OUTPUT_STATUS,
    id::NAMED_VALUE_FLOAT,
    id::DEBUG_FLOAT_ARRAY,
    id::MISSION_CURRENT,
    id::CURRENT_MODE,
];

/// Slack when comparing due times, s: sums of 0.01 s periods are not exact.
const EPS: f64 = 1e-6;

/// The default interval of stream `msg`, s (`None` = off).
pub fn default_interval(msg: u32, rates: &StreamRates) -> Option<f64> {
    let hz = match msg {
        id::HEARTBEAT | id::MISSION_CURRENT => 1.0,
        id::CURRENT_MODE => 0.5,
        id::SYS_STATUS | id::SYSTEM_TIME => rates.sys_status,
        id::ATTITUDE => rates.attitude,
        id::ATTITUDE_TARGET => rates.attitude_target,
        id::ACTUATOR_OUTPUT_STATUS => rates.actuator,
        id::NAMED_VALUE_FLOAT | id::DEBUG_FLOAT_ARRAY => rates.debug,
        _ => return None,
    };
    (hz.is_finite() && hz > 0.0).then(|| 1.0 / hz)
}

/// What SET_MESSAGE_INTERVAL asked for.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IntervalRequest {
    /// Back to the default (interval 0).
    Default,
    /// Stop the stream (interval −1).
    Off,
    /// Every this many seconds.
    Every(f64),
}

impl IntervalRequest {
    /// Decode SET_MESSAGE_INTERVAL's param2 (µs); `None` for values the spec gives no
    /// meaning (NaN, other negatives).
    pub fn from_param(interval_us: f32) -> Option<IntervalRequest> {
        if interval_us == 0.0 {
            Some(IntervalRequest::Default)
        } else if interval_us == -1.0 {
            Some(IntervalRequest::Off)
        } else if interval_us.is_finite() && interval_us > 0.0 {
            Some(IntervalRequest::Every(f64::from(interval_us) / 1e6))
        } else {
            None
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Stream {
    msg: u32,
    interval: Option<f64>,
    next_due: f64,
}

/// Why a SET_MESSAGE_INTERVAL could not be applied.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SetError {
    /// The message is not a stream.
    NotAStream,
    /// [`MAX_OVERRIDES`] overrides are held already.
    Full,
}

/// The schedule of every stream.
#[derive(Debug, Clone, PartialEq)]
pub struct Streams {
    streams: Vec<Stream>,
    /// (peer, its own schedule of one stream).
    overrides: Vec<(PeerId, Stream)>,
}

impl Streams {
    /// Every stream at its default rate, first due at `now`.
    pub fn new(rates: &StreamRates, now: f64) -> Self {
        let streams = STREAMS
            .iter()
            .map(|&msg| Stream {
                msg,
                interval: default_interval(msg, rates),
                next_due: now,
            })
            .collect();
        Self {
            streams,
            overrides: Vec::new(),
        }
    }

    /// SET_MESSAGE_INTERVAL from `peer`: its own interval for `msg` (back to the shared
    /// default with [`IntervalRequest::Default`]).
    pub fn set_for(
        &mut self,
        peer: PeerId,
        msg: u32,
        req: IntervalRequest,
        now: f64,
    ) -> Result<(), SetError> {
        if !self.knows(msg) {
            return Err(SetError::NotAStream);
        }
        let at = self
            .overrides
            .iter()
            .position(|(p, s)| *p == peer && s.msg == msg);
        let interval = match req {
            IntervalRequest::Default => {
                if let Some(i) = at {
                    self.overrides.remove(i);
                }
                return Ok(());
            }
            IntervalRequest::Off => None,
            IntervalRequest::Every(dt) => Some(dt),
        };
        let stream = Stream {
            msg,
            interval,
            next_due: now,
        };
        match at {
            Some(i) => self.overrides[i].1 = stream,
            None if self.overrides.len() >= MAX_OVERRIDES => return Err(SetError::Full),
            None => self.overrides.push((peer, stream)),
        }
        Ok(())
    }

    /// The interval `peer` gets for `msg`, as GET_MESSAGE_INTERVAL reports it (µs, −1 off,
    /// 0 not a stream).
    pub fn interval_us_for(&self, peer: PeerId, msg: u32) -> i32 {
        match self
            .overrides
            .iter()
            .find(|(p, s)| *p == peer && s.msg == msg)
        {
            Some((_, s)) => us(s.interval),
            None => self.interval_us(msg),
        }
    }

    /// The link forgot `peer`: its overrides go with it.
    pub fn forget(&mut self, peer: PeerId) {
        self.overrides.retain(|(p, _)| *p != peer);
    }

    /// The streams due at `now` with where each goes: the default schedule to every peer
    /// without an override of that stream, each override to its peer.
    pub fn due_to(&mut self, now: f64) -> Vec<(Destination, u32)> {
        let mut out: Vec<(Destination, u32)> = self
            .due(now)
            .into_iter()
            .map(|msg| {
                let except: Vec<PeerId> = self
                    .overrides
                    .iter()
                    .filter(|(_, s)| s.msg == msg)
                    .map(|(p, _)| *p)
                    .collect();
                let dest = if except.is_empty() {
                    Destination::All
                } else {
                    Destination::AllExcept(except)
                };
                (dest, msg)
            })
            .collect();
        for (peer, s) in &mut self.overrides {
            if advance(s, now) {
                out.push((Destination::Peer(*peer), s.msg));
            }
        }
        out
    }

    /// Advance every stream due at `now` as [`Streams::due_to`] does, without saying where
    /// each goes (nobody to send to).
    pub fn skip_due(&mut self, now: f64) {
        let own = self.overrides.iter_mut().map(|(_, s)| s);
        for s in self.streams.iter_mut().chain(own) {
            advance(s, now);
        }
    }

    /// Whether stream `msg` is due at `now` for anyone (its default schedule or an
    /// override), without advancing it.
    pub fn is_due(&self, msg: u32, now: f64) -> bool {
        let own = self.overrides.iter().map(|(_, s)| s);
        self.streams
            .iter()
            .chain(own)
            .any(|s| s.msg == msg && due(s, now))
    }

    /// Whether `msg` is a stream at all.
    pub fn knows(&self, msg: u32) -> bool {
        self.streams.iter().any(|s| s.msg == msg)
    }

    /// New default rates (SR_* changed): the shared schedule follows them; peers' own
    /// intervals ([`Streams::set_for`]) stay.
    pub fn set_defaults(&mut self, rates: &StreamRates, now: f64) {
        for s in &mut self.streams {
            let next = default_interval(s.msg, rates);
            if next != s.interval {
                s.interval = next;
                s.next_due = now;
            }
        }
    }

    /// The interval in force for `msg` as GET_MESSAGE_INTERVAL reports it: µs, −1 when off,
    /// 0 when `msg` is not a stream.
    pub fn interval_us(&self, msg: u32) -> i32 {
        match self.streams.iter().find(|s| s.msg == msg) {
            None => 0,
            Some(s) => us(s.interval),
        }
    }

    /// The streams due at `now`, each advanced to its next due time. A stream that fell
    /// more than one interval behind restarts from `now` instead of bursting.
    pub fn due(&mut self, now: f64) -> Vec<u32> {
        self.streams
            .iter_mut()
            .filter_map(|s| advance(s, now).then_some(s.msg))
            .collect()
    }

    /// Make `msg` due at `now` (sent on change, e.g. MISSION_CURRENT), keeping its rate, for
    /// every peer (its overrides too).
    pub fn trigger(&mut self, msg: u32, now: f64) {
        let own = self.overrides.iter_mut().map(|(_, s)| s);
        for s in self.streams.iter_mut().chain(own) {
            if s.msg == msg && s.interval.is_some() {
                s.next_due = now;
            }
        }
    }
}

/// Whether `s` is due at `now`; if so it advances to its next due time (restarting from `now`
/// instead of bursting when it fell more than one interval behind).
fn advance(s: &mut Stream, now: f64) -> bool {
    let Some(dt) = s.interval else { return false };
    if !due(s, now) {
        return false;
    }
    s.next_due += dt;
    if s.next_due + EPS < now {
        s.next_due = now + dt;
    }
    true
}

/// Whether `s` is on and due at `now`.
fn due(s: &Stream, now: f64) -> bool {
    s.interval.is_some() && now + EPS >= s.next_due
}

/// An interval as GET_MESSAGE_INTERVAL reports it: µs, −1 when off.
fn us(interval: Option<f64>) -> i32 {
    match interval {
        None => -1,
        Some(dt) => (dt * 1e6).round().min(i32::MAX as f64) as i32,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rates() -> StreamRates {
        StreamRates {
            attitude: 20.0,
            attitude_target: 10.0,
            actuator: 10.0,
            debug: 10.0,
            sys_status: 1.0,
        }
    }

    fn count(s: &mut Streams, msg: u32, seconds: f64, dt: f64) -> usize {
        let n = (seconds / dt).round() as usize;
        (0..n)
            .filter(|k| s.due(*k as f64 * dt).contains(&msg))
            .count()
    }

    #[test]
    fn default_rates_are_met_on_the_simulated_clock() {
        let mut s = Streams::new(&rates(), 0.0);
        assert_eq!(count(&mut s, id::ATTITUDE, 10.0, 0.01), 200);
        let mut s = Streams::new(&rates(), 0.0);
        assert_eq!(count(&mut s, id::HEARTBEAT, 10.0, 0.01), 10);
        let mut s = Streams::new(&rates(), 0.0);
        assert_eq!(count(&mut s, id::CURRENT_MODE, 10.0, 0.01), 5);
    }

    #[test]
    fn new_defaults_move_the_shared_schedule_not_a_peers_own() {
        let r = rates();
        let mut s = Streams::new(&r, 0.0);
        assert_eq!(
            s.set_for(7, id::ATTITUDE, IntervalRequest::Off, 0.0),
            Ok(())
        );
        let fast = StreamRates {
            attitude: 50.0,
            ..r
        };
        s.set_defaults(&fast, 0.0);
        assert_eq!(s.interval_us(id::ATTITUDE), 20_000);
        assert_eq!(count(&mut s, id::ATTITUDE, 1.0, 0.01), 50);
        assert_eq!(s.interval_us_for(7, id::ATTITUDE), -1);
        assert_eq!(s.interval_us(9999), 0);
    }

    #[test]
    fn interval_param_decoding() {
        assert_eq!(
            IntervalRequest::from_param(0.0),
            Some(IntervalRequest::Default)
        );
        assert_eq!(
            IntervalRequest::from_param(-1.0),
            Some(IntervalRequest::Off)
        );
        assert_eq!(
            IntervalRequest::from_param(1e5),
            Some(IntervalRequest::Every(0.1))
        );
        assert_eq!(IntervalRequest::from_param(-2.0), None);
        assert_eq!(IntervalRequest::from_param(f32::NAN), None);
    }

    #[test]
    fn late_ticks_do_not_burst() {
        let mut s = Streams::new(&rates(), 0.0);
        assert!(s.due(0.0).contains(&id::ATTITUDE));
        // One tick 1 s late: sent once, then back on a 50 ms grid from there.
        assert_eq!(s.due(1.0).iter().filter(|m| **m == id::ATTITUDE).count(), 1);
        assert!(!s.due(1.01).contains(&id::ATTITUDE));
        assert!(s.due(1.05).contains(&id::ATTITUDE));
    }

    #[test]
    fn overrides_are_per_peer_and_bounded() {
        let r = rates();
        let mut s = Streams::new(&r, 0.0);
        assert_eq!(
            s.set_for(7, id::ATTITUDE, IntervalRequest::Off, 0.0),
            Ok(())
        );
        let due = s.due_to(0.0);
        assert!(due.contains(&(Destination::AllExcept(vec![7]), id::ATTITUDE)));
        assert!(due.contains(&(Destination::All, id::HEARTBEAT)));
        assert_eq!(s.interval_us_for(7, id::ATTITUDE), -1);
        assert_eq!(s.interval_us_for(8, id::ATTITUDE), 50_000);
        assert_eq!(
            s.set_for(7, 9999, IntervalRequest::Off, 0.0),
            Err(SetError::NotAStream)
        );
        for p in 0..MAX_OVERRIDES as u64 {
            let _ = s.set_for(100 + p, id::ATTITUDE, IntervalRequest::Every(1.0), 0.0);
        }
        assert_eq!(
            s.set_for(9, id::ATTITUDE, IntervalRequest::Off, 0.0),
            Err(SetError::Full)
        );
        // Resetting to the default frees the place.
        assert_eq!(
            s.set_for(7, id::ATTITUDE, IntervalRequest::Default, 0.0),
            Ok(())
        );
        assert_eq!(
            s.set_for(9, id::ATTITUDE, IntervalRequest::Off, 0.0),
            Ok(())
        );
        s.forget(9);
        assert_eq!(s.interval_us_for(9, id::ATTITUDE), 50_000);
    }
}
