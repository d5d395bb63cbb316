//! Transactions: a request to one vehicle that needs an answer (a command and its
//! COMMAND_ACK, a parameter and its PARAM_VALUE, a mission transfer and its MISSION_ACK).
//!
//! Each kind is a small state machine, an [`Exchange`]: it says what to send first, what to
//! send again when the answer is overdue, and reacts to the vehicle's messages. [`Retrying`]
//! turns any exchange into a [`Transaction`] with the retry bookkeeping ([`Retrier`]: resend
//! after `Retry::interval`, give up after `Retry::attempts` sends, count afresh on progress),
//! written once for every kind. Time is the ground station's clock in seconds, passed in;
//! nothing here reads a clock or a socket.

use std::collections::BTreeMap;

use heli_protocol::MavMessage;
use heli_protocol::dialect::MISSION_ITEM_INT_DATA;

use super::params::ParamValue;

/// Identifies one transaction of a [`super::Gcs`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub struct TxId(pub u64);

/// How often and how long to ask again.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retry {
    /// Seconds to wait for an answer before sending again.
    pub interval: f64,
    /// Sends in all (the first one included).
    pub attempts: u32,
}

impl Retry {
    /// Commands: 4 sends, 0.75 s apart (3 s in all).
    pub const COMMAND: Retry = Retry {
        interval: 0.75,
        attempts: 4,
    };
    /// Parameters: 5 sends, 0.5 s apart.
    pub const PARAM: Retry = Retry {
        interval: 0.5,
        attempts: 5,
    };
    /// Missions: the protocol's 1.5 s timeout, 5 retries.
    pub const MISSION: Retry = Retry {
        interval: 1.5,
        attempts: 6,
    };

    /// Total time a transaction with this policy may take, s.
    pub fn total(&self) -> f64 {
        self.interval * f64::from(self.attempts)
    }
}

/// What a finished transaction produced.
#[derive(Debug, Clone, PartialEq)]
pub enum Success {
    /// Accepted (COMMAND_ACK ACCEPTED, MISSION_ACK ACCEPTED).
    Done,
    /// One parameter's value now in force.
    Param {
        /// Name.
        name: String,
        /// Value.
        value: f32,
    },
    /// The whole parameter list.
    Params(BTreeMap<String, ParamValue>),
    /// A downloaded mission.
    Mission(Vec<MISSION_ITEM_INT_DATA>),
    /// A vehicle's parameter metadata (component information, over MAVLink FTP).
    Metadata(heli_protocol::metadata::ParameterMetadata),
}

/// Why a transaction failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TxError {
    /// The vehicle answered no.
    #[error("{what}: refused by vehicle {sysid}: {result}{}", reason_suffix(.reason))]
    Refused {
        /// What was asked.
        what: String,
        /// Vehicle system id.
        sysid: u8,
        /// The protocol's answer (MAV_RESULT / MAV_MISSION_RESULT name, or what came back).
        result: String,
        /// The vehicle's STATUSTEXT explaining it, if one came.
        reason: Option<String>,
    },
    /// No (complete) answer within the retries.
    #[error(
        "{what}: no answer from vehicle {sysid} after {attempts} attempt(s) over {waited:.1} s{}",
        reason_suffix(.reason)
    )]
    Timeout {
        /// What was asked.
        what: String,
        /// Vehicle system id.
        sysid: u8,
        /// Sends made.
        attempts: u32,
        /// Seconds waited.
        waited: f64,
        /// The vehicle's STATUSTEXT meanwhile, if one came (e.g. "unknown parameter").
        reason: Option<String>,
    },
    /// Another transfer of the same kind is running with this vehicle.
    #[error("{what}: vehicle {sysid} is busy with another {kind}; try again when it ends")]
    Busy {
        /// What was asked.
        what: String,
        /// Vehicle system id.
        sysid: u8,
        /// The kind of transfer in progress.
        kind: &'static str,
    },
}

fn reason_suffix(reason: &Option<String>) -> String {
    match reason {
        Some(r) => format!(" (vehicle says: {r})"),
        None => String::new(),
    }
}

impl TxError {
    /// Attach the vehicle's explanation if none is set yet.
    pub fn with_reason(mut self, text: Option<String>) -> TxError {
        if let TxError::Refused { reason, .. } | TxError::Timeout { reason, .. } = &mut self
            && reason.is_none()
        {
            *reason = text;
        }
        self
    }
}

/// A transaction's result once finished.
pub type Outcome = Result<Success, TxError>;

/// A transaction's progress after an input.
pub type Step = Option<Outcome>;

/// Who the transaction talks to and who we are, for addressing.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Peer {
    /// Vehicle system id.
    pub system: u8,
    /// Vehicle component id.
    pub component: u8,
}

#[cfg(test)]
impl Peer {
    /// The vehicle at the default ids (system 1, component 1): the tests' peer.
    pub(crate) const VEHICLE: Peer = Peer {
        system: heli_protocol::ids::VEHICLE_SYSTEM_ID,
        component: heli_protocol::ids::VEHICLE_COMPONENT_ID,
    };
}

/// One request/answer exchange with a vehicle.
pub trait Transaction: std::fmt::Debug + Send {
    /// What is being asked, for messages ("ARM", "PARAM_SET REF_WN=4").
    fn what(&self) -> String;
    /// Which transfers cannot run side by side with this one on the same vehicle.
    fn exclusive_kind(&self) -> Option<&'static str> {
        None
    }
    /// Messages to send now that it starts.
    fn start(&mut self, now: f64, out: &mut Vec<MavMessage>);
    /// A message from the vehicle (already checked to be from it and addressed to us).
    fn on_message(&mut self, msg: &MavMessage, now: f64, out: &mut Vec<MavMessage>) -> Step;
    /// Time passes: retry, or give up.
    fn on_tick(&mut self, now: f64, out: &mut Vec<MavMessage>) -> Step;
}

/// Messages to send, appended to by transactions.
pub type Out = Vec<MavMessage>;

/// One exchange's protocol without its retry bookkeeping. [`Retrying`] makes it a
/// [`Transaction`]: it creates the [`Retrier`] at the first send, resends when the answer is
/// overdue and gives up with a timeout once every attempt is used, so no transfer writes that
/// skeleton again.
pub trait Exchange: std::fmt::Debug + Send {
    /// What is being asked, for messages.
    fn what(&self) -> String;
    /// The vehicle's system id, for errors.
    fn sysid(&self) -> u8;
    /// See [`Transaction::exclusive_kind`].
    fn exclusive_kind(&self) -> Option<&'static str> {
        None
    }
    /// The first send.
    fn first(&mut self, out: &mut Out);
    /// The answer is overdue: send again (by default the first send again). `send` numbers
    /// this send (2 for the first retry).
    fn resend(&mut self, _send: u32, out: &mut Out) {
        self.first(out);
    }
    /// A message from the vehicle at `now`. Call `rt.progress(now)` when it moved the exchange
    /// on (the attempts count afresh from there).
    fn on_message(&mut self, msg: &MavMessage, now: f64, rt: &mut Retrier, out: &mut Out) -> Step;
    /// Every attempt used: the error to report (default: `timeout` as it is).
    fn timed_out(&self, timeout: TxError) -> TxError {
        timeout
    }
}

/// An [`Exchange`] with its retries: the one retrying transfer every kind is built on.
#[derive(Debug)]
pub struct Retrying<E> {
    exchange: E,
    retry: Retry,
    retrier: Option<Retrier>,
}

impl<E: Exchange> Retrying<E> {
    /// `exchange` retried under `retry`.
    pub fn new(exchange: E, retry: Retry) -> Self {
        Retrying {
            exchange,
            retry,
            retrier: None,
        }
    }
}

impl<E: Exchange> Transaction for Retrying<E> {
    fn what(&self) -> String {
        self.exchange.what()
    }

    fn exclusive_kind(&self) -> Option<&'static str> {
        self.exchange.exclusive_kind()
    }

    fn start(&mut self, now: f64, out: &mut Vec<MavMessage>) {
        self.retrier = Some(Retrier::new(self.retry, now));
        self.exchange.first(out);
    }

    fn on_message(&mut self, msg: &MavMessage, now: f64, out: &mut Vec<MavMessage>) -> Step {
        let r = self.retrier.as_mut()?;
        self.exchange.on_message(msg, now, r, out)
    }

    fn on_tick(&mut self, now: f64, out: &mut Vec<MavMessage>) -> Step {
        let r = self.retrier.as_mut()?;
        match r.due(now) {
            Due::Wait => None,
            Due::Resend => {
                self.exchange.resend(r.sends(), out);
                None
            }
            Due::GiveUp => {
                let e = r.timeout(self.exchange.what(), self.exchange.sysid(), now);
                Some(Err(self.exchange.timed_out(e)))
            }
        }
    }
}

/// What a [`Retrier`] says at a tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Due {
    /// The answer is not overdue yet.
    Wait,
    /// Overdue: send again now.
    Resend,
    /// Overdue and every attempt used: fail.
    GiveUp,
}

/// Resend bookkeeping shared by the transactions.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Retrier {
    policy: Retry,
    started: f64,
    last_send: f64,
    sends: u32,
}

impl Retrier {
    /// A retrier whose first send happens at `now`.
    pub fn new(policy: Retry, now: f64) -> Retrier {
        Retrier {
            policy,
            started: now,
            last_send: now,
            sends: 1,
        }
    }

    /// What to do at `now`; a [`Due::Resend`] is counted as a send.
    pub fn due(&mut self, now: f64) -> Due {
        if now - self.last_send < self.policy.interval {
            return Due::Wait;
        }
        if self.sends >= self.policy.attempts {
            return Due::GiveUp;
        }
        self.sends += 1;
        self.last_send = now;
        Due::Resend
    }

    /// Progress was made: start counting attempts afresh from `now`.
    pub fn progress(&mut self, now: f64) {
        self.last_send = now;
        self.sends = 1;
    }

    /// Sends so far.
    pub fn sends(&self) -> u32 {
        self.sends
    }

    /// Seconds since the transaction started.
    pub fn waited(&self, now: f64) -> f64 {
        now - self.started
    }

    /// A timeout error for `what`.
    pub fn timeout(&self, what: String, sysid: u8, now: f64) -> TxError {
        TxError::Timeout {
            what,
            sysid,
            attempts: self.sends,
            waited: self.waited(now),
            reason: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn retrier_counts_attempts_and_times_out() {
        let mut r = Retrier::new(
            Retry {
                interval: 1.0,
                attempts: 3,
            },
            0.0,
        );
        assert_eq!(r.due(0.5), Due::Wait);
        assert_eq!(r.due(1.0), Due::Resend);
        assert_eq!(r.due(1.5), Due::Wait);
        assert_eq!(r.due(2.0), Due::Resend);
        assert_eq!(r.sends(), 3);
        assert_eq!(r.due(2.9), Due::Wait);
        assert_eq!(r.due(3.0), Due::GiveUp);
        r.progress(3.0);
        assert_eq!(r.sends(), 1);
        assert_eq!(r.due(3.5), Due::Wait);
    }

    #[test]
    fn errors_read_well() {
        let e = TxError::Refused {
            what: "ARM".into(),
            sysid: 1,
            result: "DENIED".into(),
            reason: None,
        }
        .with_reason(Some("ARM refused: moving".into()));
        assert_eq!(
            e.to_string(),
            "ARM: refused by vehicle 1: DENIED (vehicle says: ARM refused: moving)"
        );
        let t = TxError::Timeout {
            what: "PARAM_GET X".into(),
            sysid: 2,
            attempts: 5,
            waited: 2.5,
            reason: None,
        };
        assert_eq!(
            t.to_string(),
            "PARAM_GET X: no answer from vehicle 2 after 5 attempt(s) over 2.5 s"
        );
    }
}
