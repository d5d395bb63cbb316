//! What goes into and out of the vehicle core: the driver's observations, the rotor command,
//! the messages and requests, and the outcomes the driver reports back.

use crate::health::PlantFaults;
use crate::link::{Destination, Inbound, LinkStats, PeerId};
use crate::mav::{Identity, Persistence};
use crate::params::ParamStore;
use crate::plant::monitor::Monitor;
use crate::plant::{PlantError, PlantMeasurement};
use heli_protocol::{Outbound, SigningKey};
use std::collections::BTreeMap;

/// What the core is built from.
#[derive(Debug)]
pub struct Setup {
    /// Who we are.
    pub id: Identity,
    /// Parameters to start with (controller, gains, settings).
    pub store: ParamStore,
    /// What ground stations are told about saving.
    pub persistence: Persistence,
    /// The plant's rest elevation (its stop), which arming requires; `None` without stops.
    pub rest_elevation: Option<f64>,
    /// Hold the plant still while disarmed (no rest position to settle on).
    pub hold_when_disarmed: bool,
    /// Plausibility checks (frozen encoder, lost tracking) for a plant that can lie.
    pub monitor: Option<Monitor>,
    /// Start-up problems to announce (in the first step's outbound).
    pub notes: Vec<String>,
    /// Why the parameter file given cannot be used, if it cannot (health reminders).
    pub params_problem: Option<String>,
    /// Whether the link starts with a signing key.
    pub signing: bool,
}

impl Setup {
    /// The set-up of a vehicle flown without a rig's realism, as the tests, the benches and
    /// the fuzz harness build one: system 1/1 with clock 0 at `unix_epoch_us`, `store`'s
    /// parameters, no stops (held still while disarmed), no plausibility monitor, nothing to
    /// announce, unsigned. (`heli-vehicle run` fills every field from its profile instead.)
    pub fn bare(store: ParamStore, persistence: Persistence, unix_epoch_us: u64) -> Setup {
        Setup {
            id: Identity {
                system_id: 1,
                component_id: 1,
                unix_epoch_us,
            },
            store,
            persistence,
            rest_elevation: None,
            hold_when_disarmed: true,
            monitor: None,
            notes: Vec::new(),
            params_problem: None,
            signing: false,
        }
    }
}

/// What the driver observed since the last step.
#[derive(Debug, Clone, Default)]
pub struct Inputs<'a> {
    /// Messages received since the last step and not yet given to [`VehicleCore::handle`].
    pub inbound: &'a [Inbound],
    /// The plant's sensors, read for this tick.
    pub measurement: PlantMeasurement,
    /// The link's counters (cumulative).
    pub link: LinkStats,
    /// Whether a `.tlog` is being written.
    pub logging: bool,
    /// Times the pacer re-anchored (cumulative).
    pub reanchored: u64,
    /// The plant's refusals (cumulative).
    pub plant: PlantFaults,
    /// Peers the link forgot since the last step.
    pub forgotten: &'a [PeerId],
    /// Nobody would receive a message sent now: no udpout target and no remembered (under
    /// signing: authenticated) udpin peer. The telemetry streams are then not built (their
    /// schedules advance all the same, so a ground station that connects later sees the same
    /// telemetry at the same times); every other outbound message is still returned.
    pub nobody_listening: bool,
}

/// What the rotors do until the next step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Rotors {
    /// Armed: hold these rotor forces F_f, F_b, N.
    Thrust {
        /// Front rotor, N.
        front: f64,
        /// Back rotor, N.
        back: f64,
    },
    /// Disarmed: rotors off, the plant left to settle on its rest position.
    Off,
    /// Disarmed on a plant without a rest position: hold it still (not stepped).
    Hold,
}

/// Something only the driver can do.
#[derive(Debug, Clone, PartialEq)]
pub enum Request {
    /// Write these parameter values to the `--params` file, then call
    /// [`VehicleCore::report`] with [`Report::Saved`].
    SaveParams(BTreeMap<String, f64>),
    /// Sign (or, `None`, stop signing) from now on.
    SetSigning(Option<SigningKey>),
}

/// The outcome of something the driver did, reported back to the core.
#[derive(Debug, Clone, PartialEq)]
pub enum Report {
    /// The parameter file was written (`Err(why)` when it was not).
    Saved(Result<(), String>),
    /// The plant refused or failed a command (dead link, stale data, encoder fault).
    PlantFailed(PlantError),
}

/// What one call decided.
#[derive(Debug, Clone, Default)]
pub struct Decided {
    /// Messages to send, in order.
    pub outbound: Vec<(Destination, Outbound)>,
    /// What the driver must do.
    pub requests: Vec<Request>,
}

/// What one control period decided.
#[derive(Debug, Clone)]
pub struct StepOut {
    /// The rotor command for this period.
    pub rotors: Rotors,
    /// Whether the vehicle is armed (a linked plant passes it on to its bridge).
    pub armed: bool,
    /// Messages to send and requests to execute.
    pub decided: Decided,
}
