//! Flight modes, arming, LAND, the ground-station-loss failsafe, setpoints and the mission
//! runner's effect on the targets.
//!
//! Rules (docs/protocol.md repeats them for users):
//! - STANDBY is the only disarmed mode and every other mode is armed. ARM is accepted only
//!   in STANDBY and only with the helicopter at rest: every |rate| < [`AT_REST_RATE`] now, and
//!   for the last [`REST_DWELL`] s of ticks every rate below it and every angle within
//!   [`REST_SPAN`] of where the rest began, and on a plant with a rest position (the
//!   elevation stop) the elevation on it. It enters HOLD at the measured attitude.
//!   The dwell is measured from the angles, not only the rates, because a plant without
//!   rate sensors reports estimated rates that the disarmed pilot resets every tick: a
//!   falling rig showed rates of zero (issue 10, item 1).
//! - DISARM is accepted in STANDBY and LAND; in HOLD/TRACK/MISSION only with the force
//!   value 21196 (use LAND to come down).
//! - HOLD holds the attitude measured when it is entered; TRACK follows SET_ATTITUDE_TARGET;
//!   MISSION flies the stored mission (refused when it is empty); LAND descends to
//!   LAND_ELEV and disarms once within LAND_TOL and still for [`LAND_SETTLE`] s.
//! - A ground station's HEARTBEAT missing for FS_GCS_TIMEOUT s in TRACK switches to
//!   FS_GCS_ACTION (HOLD or LAND). MISSION, HOLD and LAND carry on: they need no GCS.

use super::mission::runner::RunEvent;
use super::streams::id;
use super::{Effect, ProtocolMachine, Snapshot};
use heli_protocol::angles::{
    TYPE_MASK_IGNORE_ATTITUDE, TYPE_MASK_IGNORE_BODY_RATES, TYPE_MASK_IGNORE_THROTTLE,
    euler_from_quaternion, type_mask_ignores, wrap_pi,
};
use heli_protocol::dialect::{
    MISSION_ITEM_REACHED_DATA, MavResult, MavSeverity, SET_ATTITUDE_TARGET_DATA,
};
use heli_protocol::setpoint::SetpointRefusal;
use heli_protocol::{FlightMode, MavMessage};

/// Largest |rate| (rad/s) on any axis at which arming is allowed.
pub const AT_REST_RATE: f64 = 0.2;
/// Seconds (vehicle clock) the helicopter must have been at rest before ARM is accepted.
pub const REST_DWELL: f64 = 0.5;
/// Largest movement (rad) of any angle during the rest dwell: over 0.5 s this is a mean rate
/// of 0.06 rad/s, and well above one encoder count (1.5 mrad) plus the rig's noise.
pub const REST_SPAN: f64 = 0.03;
/// How close (rad) to its rest position (the elevation stop) the elevation must be to arm.
pub const REST_STOP_TOL: f64 = 0.035;
/// Elevation rate (rad/s) below which a landing helicopter counts as still.
pub const LANDED_RATE: f64 = 0.1;
/// Seconds the helicopter must be landed and still before LAND disarms.
pub const LAND_SETTLE: f64 = 1.0;
/// LAND disarms after this many seconds even if it never settled.
pub const LAND_TIMEOUT: f64 = 120.0;
/// The value of ARM_DISARM's param2 that forces a disarm in flight.
pub const FORCE_DISARM: f32 = 21196.0;

/// The flight-mode state: mode in force and asked for, set-points, arming rest check, LAND
/// settling and the GCS-loss failsafe.
#[derive(Debug, Clone, PartialEq)]
pub struct ModeState {
    /// The mode in force.
    pub mode: FlightMode,
    /// The mode last asked for by a user (CURRENT_MODE.intended_custom_mode).
    pub intended: FlightMode,
    /// Set-points commanded (ε, ψ), rad.
    pub target: (f64, f64),
    /// Bumped on every mode change: cached command results from before are stale.
    pub epoch: u64,
    /// Vehicle time of the last ground-station HEARTBEAT.
    pub gcs_last: Option<f64>,
    /// When the present mode was entered.
    pub since: f64,
    /// The failsafe acted and no HEARTBEAT has come back since.
    pub failsafe: bool,
    /// LAND: since when the helicopter has been landed and still.
    pub settled_since: Option<f64>,
    /// Since when (vehicle time) and from which angles the helicopter has been at rest, as
    /// seen by the control ticks; `None` while moving or after a disarm not yet re-checked.
    pub rest: Option<(f64, [f64; 3])>,
    /// The plant's rest position (its elevation stop, rad), if it has one.
    pub rest_elevation: Option<f64>,
}

impl ModeState {
    /// STANDBY at `now`.
    pub fn new(now: f64) -> Self {
        Self {
            mode: FlightMode::Standby,
            intended: FlightMode::Standby,
            target: (0.0, 0.0),
            epoch: 0,
            gcs_last: None,
            since: now,
            failsafe: false,
            settled_since: None,
            rest: None,
            rest_elevation: None,
        }
    }
}

/// A refused request: the MAV_RESULT and the STATUSTEXT saying why.
pub type Refusal = (MavResult, String);

fn denied(text: impl Into<String>) -> Refusal {
    (MavResult::MAV_RESULT_DENIED, text.into())
}

impl ProtocolMachine {
    /// ARM_DISARM p1 = 1.
    pub(super) fn arm(&mut self, snap: &Snapshot) -> Result<(), Refusal> {
        if self.armed() {
            return Ok(());
        }
        if let Some(why) = &snap.plant_fault {
            return Err(denied(format!("ARM refused: {why}")));
        }
        // A NaN rate counts as moving (f64::max would skip it).
        let moving = snap
            .rates
            .iter()
            .map(|r| if r.is_nan() { f64::INFINITY } else { r.abs() })
            .fold(0.0, f64::max);
        let rejected = |t: String| (MavResult::MAV_RESULT_TEMPORARILY_REJECTED, t);
        if moving >= AT_REST_RATE {
            return Err(rejected(format!("ARM refused: moving ({moving:.2} rad/s)")));
        }
        let rested = self.flight.rest.map_or(0.0, |(since, _)| self.now - since);
        if rested < REST_DWELL - 1e-9 {
            return Err(rejected(format!(
                "ARM refused: not at rest for {REST_DWELL} s yet"
            )));
        }
        if let Some(stop) = self.flight.rest_elevation
            && (snap.angles[0].is_nan() || snap.angles[0] > stop + REST_STOP_TOL)
        {
            return Err(rejected(format!(
                "ARM refused: not on its stop ({:.1} deg)",
                snap.angles[0].to_degrees()
            )));
        }
        self.effects.push(Effect::Arm);
        self.tell(MavSeverity::MAV_SEVERITY_NOTICE, "armed");
        // Arming is the user asking for HOLD (CURRENT_MODE.intended_custom_mode).
        self.intend(FlightMode::Hold);
        self.enter(FlightMode::Hold, snap, None);
        Ok(())
    }

    /// ARM_DISARM p1 = 0. An accepted disarm is the user asking for STANDBY
    /// (CURRENT_MODE.intended_custom_mode); a failsafe's disarm leaves what they asked for.
    pub(super) fn disarm(&mut self, force: bool) -> Result<(), Refusal> {
        let result = match self.flight.mode {
            FlightMode::Standby => Ok(()),
            FlightMode::Land => {
                self.disarm_now("disarmed");
                Ok(())
            }
            m if force => {
                self.disarm_now(&format!("disarmed by force in {m}"));
                Ok(())
            }
            m => Err(denied(format!("DISARM refused in {m}: use LAND"))),
        };
        if result.is_ok() {
            self.intend(FlightMode::Standby);
        }
        result
    }

    /// The plant failed (dead or stale link, encoder fault): rotors off at once whatever
    /// the mode, since nothing can be flown on a measurement that is not there, with a
    /// CRITICAL STATUSTEXT. Arming stays refused (see [`Snapshot::plant_fault`]).
    pub fn plant_failed(&mut self, why: &str) {
        if self.armed() {
            self.effects.push(Effect::Disarm);
            self.switch(FlightMode::Standby);
        }
        self.tell(
            MavSeverity::MAV_SEVERITY_CRITICAL,
            &format!("plant failure: {why}; rotors off"),
        );
    }

    fn disarm_now(&mut self, why: &str) {
        // Rotors off in flight: whatever the plant does next must be seen at rest again.
        self.flight.rest = None;
        self.effects.push(Effect::Disarm);
        self.tell(MavSeverity::MAV_SEVERITY_NOTICE, why);
        self.switch(FlightMode::Standby);
    }

    /// A user's mode request (DO_SET_MODE, SET_MODE, DO_SET_STANDARD_MODE).
    pub(super) fn request_mode(
        &mut self,
        mode: FlightMode,
        snap: &Snapshot,
    ) -> Result<(), Refusal> {
        if mode == self.flight.mode {
            self.intend(mode);
            return Ok(());
        }
        match mode {
            FlightMode::Standby => return Err(denied("STANDBY refused: armed, use LAND")),
            _ if !self.armed() => return Err(denied(format!("{mode} refused: arm first"))),
            FlightMode::Mission if self.missions.items().is_empty() => {
                return Err(denied("MISSION refused: no mission"));
            }
            _ => {}
        }
        self.intend(mode);
        self.enter(mode, snap, None);
        Ok(())
    }

    /// MISSION_START: fly the mission from item `first`.
    pub(super) fn start_mission(&mut self, first: u16, snap: &Snapshot) -> Result<(), Refusal> {
        if !self.armed() {
            return Err(denied("MISSION_START refused: arm first"));
        }
        let n = self.missions.items().len();
        if n == 0 {
            return Err(denied("MISSION_START refused: no mission"));
        }
        if usize::from(first) >= n {
            return Err(denied(format!(
                "MISSION_START refused: item {first} of {n}"
            )));
        }
        self.intend(FlightMode::Mission);
        self.switch(FlightMode::Mission);
        let ev = self.runner.start(self.missions.items(), first, self.now);
        self.run_events(ev, snap);
        Ok(())
    }

    /// Enter `mode` (checks done). `hold_at` keeps these targets for HOLD instead of the
    /// measured attitude.
    pub(super) fn enter(&mut self, mode: FlightMode, snap: &Snapshot, hold_at: Option<(f64, f64)>) {
        self.switch(mode);
        match mode {
            FlightMode::Hold => {
                let (e, t) = hold_at.unwrap_or((snap.angles[0], snap.angles[2]));
                self.set_target(e, t);
            }
            FlightMode::Land => {
                let s = self.params.settings();
                self.flight.settled_since = None;
                self.set_target(s.land_elevation, self.flight.target.1);
            }
            FlightMode::Mission => {
                let ev = self.runner.resume(self.missions.items(), self.now);
                self.run_events(ev, snap);
            }
            FlightMode::Track | FlightMode::Standby => {}
        }
    }

    /// Record a mode change and announce it.
    /// Record the mode a user asked for (CURRENT_MODE.intended_custom_mode); a change goes
    /// out at once, as a mode change does.
    fn intend(&mut self, mode: FlightMode) {
        if self.flight.intended != mode {
            self.flight.intended = mode;
            self.streams.trigger(id::CURRENT_MODE, self.now);
        }
    }

    fn switch(&mut self, mode: FlightMode) {
        if self.flight.mode == mode {
            return;
        }
        if self.flight.mode == FlightMode::Mission {
            self.runner.pause();
        }
        self.flight.mode = mode;
        self.flight.since = self.now;
        self.flight.epoch += 1;
        self.tell(MavSeverity::MAV_SEVERITY_INFO, &format!("mode {mode}"));
        self.streams.trigger(id::HEARTBEAT, self.now);
        self.streams.trigger(id::CURRENT_MODE, self.now);
        self.streams.trigger(id::MISSION_CURRENT, self.now);
    }

    /// The envelope shrank (ENV_ELEV_MIN/MAX, ENV_TRAV_MAX): an active target outside it is
    /// moved to the nearest point inside, and the operator told. LAND's own target
    /// (LAND_ELEV) is left alone: landing must reach the table.
    pub(super) fn keep_target_in_envelope(&mut self) {
        if !self.armed() || self.flight.mode == FlightMode::Land {
            return;
        }
        let (e, t) = self.flight.target;
        let (ce, ct) = self.inside_envelope(e, t);
        if (ce, ct) != (e, t) {
            self.tell(
                MavSeverity::MAV_SEVERITY_WARNING,
                &format!(
                    "target moved into the new envelope: {:.1} / {:.0} deg",
                    ce.to_degrees(),
                    ct.to_degrees()
                ),
            );
            self.set_target(ce, ct);
        }
    }

    /// The nearest point of the setpoint envelope.
    fn inside_envelope(&self, elevation: f64, travel: f64) -> (f64, f64) {
        let s = self.params.settings();
        let lo = s.elevation_min.min(s.elevation_max);
        (
            elevation.clamp(lo, s.elevation_max),
            travel.clamp(-s.travel_max.abs(), s.travel_max.abs()),
        )
    }

    pub(super) fn set_target(&mut self, elevation: f64, travel: f64) {
        // The one copy of the set-points: the vehicle core hands them to the pilot each tick.
        self.flight.target = (elevation, travel);
    }

    /// A ground station's HEARTBEAT.
    pub(super) fn gcs_heartbeat(&mut self) {
        self.flight.gcs_last = Some(self.now);
        if self.flight.failsafe {
            self.flight.failsafe = false;
            self.tell(MavSeverity::MAV_SEVERITY_NOTICE, "GCS heartbeat regained");
        }
    }

    /// Once per control tick: LAND progress, the failsafe, the mission.
    pub(super) fn flight_tick(&mut self, snap: &Snapshot) {
        self.rest_tick(snap);
        match self.flight.mode {
            FlightMode::Land => self.land_tick(snap),
            FlightMode::Track => self.failsafe_tick(snap),
            FlightMode::Mission => {
                let ev = self.runner.tick(self.missions.items(), self.now);
                self.run_events(ev, snap);
            }
            FlightMode::Standby | FlightMode::Hold => {}
        }
    }

    /// Follow whether the helicopter is at rest: rates below [`AT_REST_RATE`] and the angles
    /// within [`REST_SPAN`] of where the rest began. Anything else (NaN included) restarts it.
    fn rest_tick(&mut self, snap: &Snapshot) {
        let quiet = snap.rates.iter().all(|r| r.abs() < AT_REST_RATE)
            && snap.angles.iter().all(|a| a.is_finite());
        let stayed = |anchor: &[f64; 3]| {
            anchor
                .iter()
                .zip(&snap.angles)
                .all(|(a, b)| (a - b).abs() <= REST_SPAN)
        };
        self.flight.rest = match self.flight.rest {
            Some((since, anchor)) if quiet && stayed(&anchor) => Some((since, anchor)),
            _ if quiet => Some((self.now, snap.angles)),
            _ => None,
        };
    }

    fn land_tick(&mut self, snap: &Snapshot) {
        let s = self.params.settings();
        let landed = snap.angles[0] <= s.land_elevation + s.land_tolerance
            && snap.rates[0].abs() < LANDED_RATE;
        if landed {
            let since = *self.flight.settled_since.get_or_insert(self.now);
            if self.now - since >= LAND_SETTLE - 1e-9 {
                // A LAND the user asked for ended as asked: STANDBY is what they wanted.
                if self.flight.intended == FlightMode::Land {
                    self.intend(FlightMode::Standby);
                }
                self.disarm_now("landed: disarmed");
            }
        } else {
            self.flight.settled_since = None;
            if self.now - self.flight.since >= LAND_TIMEOUT {
                self.disarm_now("LAND timed out: disarmed");
            }
        }
    }

    fn failsafe_tick(&mut self, snap: &Snapshot) {
        let s = self.params.settings();
        let Some(action) = s.fs_gcs_action else {
            return;
        };
        let heard = self
            .flight
            .gcs_last
            .unwrap_or(f64::NEG_INFINITY)
            .max(self.flight.since);
        if self.now - heard >= s.fs_gcs_timeout {
            self.flight.failsafe = true;
            self.tell(
                MavSeverity::MAV_SEVERITY_CRITICAL,
                &format!(
                    "failsafe: no GCS heartbeat {:.1} s: {action}",
                    self.now - heard
                ),
            );
            self.enter(action, snap, None);
        }
    }

    /// Apply what the mission runner decided.
    pub(super) fn run_events(&mut self, events: Vec<RunEvent>, snap: &Snapshot) {
        for e in events {
            match e {
                RunEvent::Target { elevation, travel } => {
                    // Items were checked on upload; the envelope may have shrunk since.
                    let (e, t) = self.inside_envelope(elevation, travel);
                    self.set_target(e, t);
                }
                RunEvent::Current(_) => self.streams.trigger(id::MISSION_CURRENT, self.now),
                RunEvent::Reached(seq) => {
                    self.send_all(vec![MavMessage::MISSION_ITEM_REACHED(
                        MISSION_ITEM_REACHED_DATA { seq },
                    )]);
                }
                RunEvent::Complete => {
                    self.tell(MavSeverity::MAV_SEVERITY_INFO, "mission complete: HOLD");
                    self.streams.trigger(id::MISSION_CURRENT, self.now);
                    if self.flight.mode == FlightMode::Mission {
                        // The mission the user asked for ended as missions do: in HOLD.
                        if self.flight.intended == FlightMode::Mission {
                            self.intend(FlightMode::Hold);
                        }
                        let keep = self.flight.target;
                        self.enter(FlightMode::Hold, snap, Some(keep));
                    }
                }
            }
        }
    }

    /// SET_ATTITUDE_TARGET (addressing already checked).
    pub(super) fn setpoint(&mut self, m: &SET_ATTITUDE_TARGET_DATA, snap: &Snapshot) {
        if self.flight.mode != FlightMode::Track {
            let why = SetpointRefusal::NotTracking {
                mode: self.flight.mode.to_string(),
            };
            self.warn(&why.to_string());
            return;
        }
        match self.check_setpoint(m, snap) {
            Ok(None) => {}
            Ok(Some((e, t))) => self.set_target(e, t),
            Err(why) => self.warn(&why.to_string()),
        }
    }

    /// The targets a setpoint asks for; `Ok(None)` when it asks for no attitude.
    fn check_setpoint(
        &self,
        m: &SET_ATTITUDE_TARGET_DATA,
        snap: &Snapshot,
    ) -> Result<Option<(f64, f64)>, SetpointRefusal> {
        let mask = m.type_mask;
        let rates = [m.body_roll_rate, m.body_pitch_rate, m.body_yaw_rate];
        if !type_mask_ignores(mask, TYPE_MASK_IGNORE_BODY_RATES)
            && rates.iter().any(|r| !r.is_finite())
        {
            return Err(SetpointRefusal::BodyRate);
        }
        if !type_mask_ignores(mask, TYPE_MASK_IGNORE_THROTTLE) && !m.thrust.is_finite() {
            return Err(SetpointRefusal::Thrust);
        }
        if type_mask_ignores(mask, TYPE_MASK_IGNORE_ATTITUDE) {
            return Ok(None);
        }
        let euler = euler_from_quaternion(m.q).map_err(|e| match e {
            heli_protocol::angles::QuaternionError::NonFinite(_) => {
                SetpointRefusal::QuaternionNotFinite
            }
            heli_protocol::angles::QuaternionError::NotUnit { norm, .. } => {
                SetpointRefusal::QuaternionNorm { norm }
            }
        })?;
        let s = self.params.settings();
        let e = euler.roll;
        if !(e >= s.elevation_min && e <= s.elevation_max) {
            return Err(SetpointRefusal::Elevation {
                deg: e.to_degrees(),
                min: s.elevation_min.to_degrees(),
                max: s.elevation_max.to_degrees(),
            });
        }
        // Yaw arrives wrapped: take the travel nearest the present (unwrapped) travel.
        let here = snap.angles[2];
        let t = here + wrap_pi(euler.yaw - here);
        if t.is_nan() || t.abs() > s.travel_max {
            return Err(SetpointRefusal::Travel {
                deg: t.to_degrees(),
                max: s.travel_max.to_degrees(),
            });
        }
        Ok(Some((e, t)))
    }
}
