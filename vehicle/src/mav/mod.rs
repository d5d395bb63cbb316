//! The vehicle's MAVLink protocol as a pure state machine: messages and the vehicle clock in,
//! messages and [`Effect`]s out. No sockets, no clock reads. It lives inside the vehicle core
//! ([`crate::onboard::VehicleCore`]), which feeds it the received messages and a [`Snapshot`]
//! of the control loop each tick and applies its effects before the same call returns; its
//! set-points ([`ProtocolMachine::target`]) are the vehicle's only copy. Tests drive it alone the
//! same way.
//!
//! - [`ProtocolMachine`]: the whole state; message dispatch in [`dispatch`].
//! - [`flight`]: modes, arming, LAND, the GCS-loss failsafe, setpoints.
//! - [`commands`]: COMMAND_LONG/INT with de-duplicated retries and exactly one ACK each.
//! - [`param_proto`]: the parameter protocol over [`crate::params`].
//! - [`ftp`]: the read-only MAVLink FTP server (param.pck, component metadata).
//! - [`mission`]: the mission protocol and the mission runner.
//! - [`streams`] and [`telemetry`]: what is sent periodically, on the vehicle clock.
//! - [`text`] sends STATUSTEXT.

pub(crate) mod commands;
pub(crate) mod dispatch;
pub(crate) mod flight;
pub(crate) mod ftp;
pub(crate) mod mission;
pub(crate) mod param_proto;
pub(crate) mod streams;
pub(crate) mod telemetry;
pub(crate) mod text;

#[cfg(test)]
mod tests;

use crate::control::registry::{ControllerKind, Gains};
use crate::control::{Output, RefPoint, Reference};
use crate::link::{Destination, PeerId};
use crate::params::ParamStore;
use heli_protocol::dialect::MavSeverity;
use heli_protocol::{FlightMode, MavMessage, Outbound, SigningKey};

/// Who the vehicle is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Identity {
    /// MAVLink system id (1–255).
    pub system_id: u8,
    /// MAVLink component id (1 = MAV_COMP_ID_AUTOPILOT1).
    pub component_id: u8,
    /// Unix time at vehicle clock 0, µs (SYSTEM_TIME), or 0 when unknown.
    pub unix_epoch_us: u64,
}

/// What the control loop looks like at one instant (the state machine's only view of it).
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Snapshot {
    /// Measured ε, θ, ψ, rad (travel unwrapped).
    pub angles: [f64; 3],
    /// Measured or estimated ε̇, θ̇, ψ̇, rad/s.
    pub rates: [f64; 3],
    /// References ε*, ψ* in use.
    pub reference: Reference,
    /// Last control output (rotor forces, virtual inputs, errors, θ*).
    pub output: Output,
    /// Tracking errors e = x − (ε*, θ_ref, ψ*) of the measured angles, the common pitch
    /// reference θ_ref on the nominal model (the errors ζ_e integrates), rad.
    pub errors: [f64; 3],
    /// Adapted weights of the active controller.
    pub weights: Vec<f64>,
    /// How many of `weights` belong to ε, θ, ψ (sent with them).
    pub weight_axes: [usize; 3],
    /// Running ζ_e = ∫(e_ε² + e_ψ² + e_θ²) dt of [`Self::errors`] since arming (eq. 31a).
    pub zeta_e: f64,
    /// Running ζ_c = ∫(v1² + v2² + u2²) dt since arming (eq. 31b).
    pub zeta_c: f64,
    /// Link, loop and plant health for SYS_STATUS.
    pub health: crate::health::Health,
    /// Why the plant cannot be flown (dead or stale HIL link, encoder fault); `None` while
    /// it is healthy. Latched for the run.
    pub plant_fault: Option<String>,
}

impl Snapshot {
    /// θ* with its rates.
    pub fn pitch_ref(&self) -> RefPoint {
        self.output.pitch_ref
    }
}

/// What the control loop must do because of something the state machine decided.
#[derive(Debug, Clone, PartialEq)]
pub enum Effect {
    /// Start flying: reset the pilot at the measured attitude, rotors on.
    Arm,
    /// Rotors off.
    Disarm,
    /// Switch the active controller (bumpless).
    SetController(ControllerKind),
    /// New gains (bumpless rebuild).
    SetGains(Box<Gains>),
    /// Use this signing key from now on (`None`: signing off).
    SetSigning(Option<SigningKey>),
    /// Write the parameters to the `--params` file.
    SaveParams,
}

/// Where accepted parameter values go, as the state machine must tell ground stations.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Persistence {
    /// No `--params` file: values live for this run only (the operator's choice).
    #[default]
    None,
    /// Saved to the `--params` file.
    File,
    /// A `--params` file was given but cannot be used (corrupt, unreadable, a directory):
    /// nothing is saved this run, and every ground station is told so.
    Unusable(String),
}

/// The vehicle's MAVLink protocol state machine (modes, commands, parameters, FTP,
/// missions, streams): [`Self::handle`] per message, [`Self::tick`] per control period.
#[derive(Debug)]
pub struct ProtocolMachine {
    id: Identity,
    params: ParamStore,
    ftp: ftp::FtpServer,
    flight: flight::ModeState,
    streams: streams::Streams,
    commands: commands::CommandCache,
    missions: mission::Missions,
    runner: mission::runner::Runner,
    texts: text::TextLimiter,
    out: Vec<(Destination, Outbound)>,
    effects: Vec<Effect>,
    now: f64,
    /// Whether the link requires signatures (then only signed frames count as a GCS alive).
    signing: bool,
    persistence: Persistence,
    /// PARAM_VALUEs of accepted sets held back until the file holding them is in place.
    unsaved: Vec<MavMessage>,
    /// The peer whose message is being handled: refusals are told to it, not to everyone.
    reply_to: Option<PeerId>,
}

impl ProtocolMachine {
    /// A vehicle in STANDBY at vehicle time `now`, with these parameter values.
    pub fn new(id: Identity, params: ParamStore, now: f64) -> Self {
        let rates = params.settings().rates;
        Self {
            id,
            ftp: ftp::FtpServer::new(&params),
            params,
            flight: flight::ModeState::new(now),
            streams: streams::Streams::new(&rates, now),
            commands: commands::CommandCache::default(),
            missions: mission::Missions::default(),
            runner: mission::runner::Runner::default(),
            texts: text::TextLimiter::default(),
            out: Vec::new(),
            effects: Vec::new(),
            now,
            signing: false,
            persistence: Persistence::None,
            unsaved: Vec::new(),
            reply_to: None,
        }
    }

    /// The plant's rest position (elevation stop, rad) that arming requires, if it has one.
    pub fn set_rest_elevation(&mut self, elevation: Option<f64>) {
        self.flight.rest_elevation = elevation;
    }

    /// Whether the link requires signatures (from `--signing-key`; SETUP_SIGNING keeps it
    /// up to date itself).
    pub fn set_signing_required(&mut self, on: bool) {
        self.signing = on;
    }

    /// The link forgot these peers: per-peer state (message intervals) goes with them.
    pub fn peers_forgotten(&mut self, peers: &[PeerId]) {
        for p in peers {
            self.streams.forget(*p);
        }
    }

    /// Where parameter values are saved (see [`Persistence`]).
    pub fn set_persistence(&mut self, p: Persistence) {
        self.persistence = p;
    }

    /// The driver has tried to write the parameter file after [`Effect::SaveParams`]
    /// (`Err(why)` when it failed). Returns the PARAM_VALUEs held back for the save: a ground
    /// station sees a value acknowledged only once it is on disk. A failed write releases
    /// them too (the values are in force); the driver's health monitor reports the failure.
    pub fn params_saved(&mut self, result: Result<(), String>) -> Vec<(Destination, Outbound)> {
        let held = std::mem::take(&mut self.unsaved);
        self.send_all(held);
        if let Err(why) = result {
            tracing::debug!("parameter save failed: {why}");
        }
        self.take_out()
    }

    /// The parameters in force.
    pub fn params(&self) -> &ParamStore {
        &self.params
    }

    /// The flight mode.
    pub fn mode(&self) -> FlightMode {
        self.flight.mode
    }

    /// Whether the rotors may run.
    pub fn armed(&self) -> bool {
        self.flight.mode != FlightMode::Standby
    }

    /// The set-points the state machine has commanded (ε, ψ), rad.
    pub fn target(&self) -> (f64, f64) {
        self.flight.target
    }

    /// The stored mission (the tests' view of it).
    #[cfg(test)]
    pub fn missions(&self) -> &mission::Missions {
        &self.missions
    }

    /// Effects decided since the last call, in order: the vehicle core applies them before
    /// the call that decided them returns (crate-only: no driver pulls them).
    pub(crate) fn take_effects(&mut self) -> Vec<Effect> {
        std::mem::take(&mut self.effects)
    }

    /// Announce an event from outside the state machine (e.g. a parameter-file problem).
    pub fn announce(&mut self, severity: MavSeverity, text: &str) {
        let msgs = self.texts.always(severity, text);
        self.send_all(msgs);
    }

    fn send_all(&mut self, msgs: Vec<MavMessage>) {
        self.out.extend(
            msgs.into_iter()
                .map(|m| (Destination::All, Outbound::Message(m))),
        );
    }

    fn send_to(&mut self, peer: PeerId, msg: MavMessage) {
        self.out
            .push((Destination::Peer(peer), Outbound::Message(msg)));
    }

    /// A rate-limited warning: to the peer whose message is being handled (a refusal is
    /// that ground station's business, and a hostile peer's flood of bad input must not reach
    /// the others), to everyone when it comes from the vehicle itself.
    fn warn(&mut self, text: &str) {
        let to = self.reply_to;
        let msgs = self
            .texts
            .limited(to, MavSeverity::MAV_SEVERITY_WARNING, text, self.now);
        match to {
            Some(peer) => msgs.into_iter().for_each(|m| self.send_to(peer, m)),
            None => self.send_all(msgs),
        }
    }

    /// A one-off STATUSTEXT to everyone.
    fn tell(&mut self, severity: MavSeverity, text: &str) {
        let msgs = self.texts.always(severity, text);
        self.send_all(msgs);
    }

    /// What the state machine has to send (also what [`Self::announce`] queued).
    pub(crate) fn take_out(&mut self) -> Vec<(Destination, Outbound)> {
        std::mem::take(&mut self.out)
    }
}
