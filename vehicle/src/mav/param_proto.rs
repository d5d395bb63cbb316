//! The MAVLink parameter protocol over the one parameter table.
//!
//! PARAM_REQUEST_LIST → every PARAM_VALUE (index, count) to the asker; PARAM_REQUEST_READ by
//! name (index −1) or index → one PARAM_VALUE; PARAM_SET → PARAM_VALUE to everyone, with the
//! unchanged value and a STATUSTEXT when refused. Every value is MAV_PARAM_TYPE_REAL32 (the
//! type field of a PARAM_SET is not trusted: the float is the value, as with C-cast
//! encoding). Unknown names get a STATUSTEXT and no PARAM_VALUE (there is nothing to echo).
//!
//! Persistence: with a usable `--params` file, the PARAM_VALUE of an accepted change is held
//! back until the driver has written the file ([`ProtocolMachine::params_saved`]), so a ground
//! station never sees a value acknowledged that a crash would lose. With an unusable file,
//! every accepted change and every PARAM_REQUEST_LIST is followed by a STATUSTEXT saying
//! that nothing is saved and why.

use super::mission::Sender;
use super::{Effect, Persistence, ProtocolMachine};
use crate::params::{Change, ParamError};
use heli_protocol::MavMessage;
use heli_protocol::dialect::MavSeverity;
use heli_protocol::dialect::{
    MavParamType, PARAM_REQUEST_READ_DATA, PARAM_SET_DATA, PARAM_VALUE_DATA,
};
use heli_protocol::param_id::{decode_param_id, encode_param_id};

impl ProtocolMachine {
    fn param_value(&self, index: usize) -> Option<MavMessage> {
        let def = self.params.def(index)?;
        let value = self.params.value(index)? as f32;
        let param_id = encode_param_id(&def.name).ok()?;
        Some(MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: value,
            param_count: self.params.len() as u16,
            param_index: index as u16,
            param_id,
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        }))
    }

    /// PARAM_REQUEST_LIST.
    pub(super) fn param_list(&mut self, from: Sender) {
        for i in 0..self.params.len() {
            if let Some(m) = self.param_value(i) {
                self.send_to(from.peer, m);
            }
        }
        self.warn_unsaved();
    }

    /// Tell the ground station at hand (or everyone) that values are not being saved.
    fn warn_unsaved(&mut self) {
        if let Persistence::Unusable(why) = &self.persistence {
            let text = format!("params NOT saved this run: {why}");
            let to = self.reply_to;
            let msgs = self
                .texts
                .limited(to, MavSeverity::MAV_SEVERITY_ERROR, &text, self.now);
            match to {
                Some(peer) => msgs.into_iter().for_each(|m| self.send_to(peer, m)),
                None => self.send_all(msgs),
            }
        }
    }

    /// PARAM_REQUEST_READ.
    pub(super) fn param_read(&mut self, from: Sender, m: &PARAM_REQUEST_READ_DATA) {
        let index = if m.param_index >= 0 {
            Some(m.param_index as usize).filter(|i| *i < self.params.len())
        } else {
            decode_param_id(&m.param_id)
                .ok()
                .and_then(|n| self.params.index_of(&n))
        };
        match index.and_then(|i| self.param_value(i)) {
            Some(v) => self.send_to(from.peer, v),
            None => {
                let name = decode_param_id(&m.param_id).unwrap_or_else(|_| "?".into());
                self.warn(&format!(
                    "unknown parameter {name} (index {})",
                    m.param_index
                ));
            }
        }
    }

    /// PARAM_SET.
    pub(super) fn param_set(&mut self, m: &PARAM_SET_DATA) {
        self.param_set_checked(m, None);
    }

    /// PARAM_SET whose `param_type` byte was not a MAV_PARAM_TYPE (`bad_type`): refused with
    /// the unchanged value, like any other refused set.
    pub(super) fn param_set_checked(&mut self, m: &PARAM_SET_DATA, bad_type: Option<u8>) {
        let name = match decode_param_id(&m.param_id) {
            Ok(n) => n,
            Err(e) => {
                self.warn(&format!("PARAM_SET refused: {e}"));
                return;
            }
        };
        let Some(index) = self.params.index_of(&name) else {
            self.warn(&ParamError::Unknown(name).to_string());
            return;
        };
        let mut saving = false;
        if let Some(t) = bad_type {
            self.warn(&format!("PARAM_SET {name} refused: param_type {t} unknown"));
        } else {
            match self.params.set(index, f64::from(m.param_value)) {
                Ok(change) => {
                    self.param_changed(change);
                    if change != Change::None {
                        match self.persistence {
                            Persistence::File => {
                                saving = true;
                                self.effects.push(Effect::SaveParams);
                            }
                            Persistence::Unusable(_) => self.warn_unsaved(),
                            Persistence::None => {}
                        }
                    }
                }
                Err(e) => self.warn(&e.to_string()),
            }
        }
        // Answer in every case, to everyone: other ground stations keep their copy in sync.
        if let Some(v) = self.param_value(index) {
            if saving {
                self.unsaved.push(v);
            } else {
                self.send_all(vec![v]);
            }
        }
    }

    /// Push what a parameter change means into the pilot and the streams.
    pub(super) fn param_changed(&mut self, change: Change) {
        match change {
            Change::None => {}
            Change::Gains => self
                .effects
                .push(Effect::SetGains(Box::new(self.params.gains().clone()))),
            Change::Controller => self
                .effects
                .push(Effect::SetController(self.params.controller())),
            Change::Setting(s) => {
                let rates = self.params.settings().rates;
                self.streams.set_defaults(&rates, self.now);
                use crate::params::table::Setting::*;
                if matches!(s, EnvElevMin | EnvElevMax | EnvTravelMax) {
                    self.keep_target_in_envelope();
                }
            }
        }
    }

    /// Every parameter may have changed (reset to defaults).
    pub(super) fn params_all_changed(&mut self) {
        self.effects
            .push(Effect::SetGains(Box::new(self.params.gains().clone())));
        self.effects
            .push(Effect::SetController(self.params.controller()));
        let rates = self.params.settings().rates;
        self.streams.set_defaults(&rates, self.now);
    }
}
