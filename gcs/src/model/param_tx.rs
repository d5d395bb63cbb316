//! The parameter protocol from the ground station's side: PARAM_SET answered by PARAM_VALUE
//! (a different value back means refused), PARAM_REQUEST_READ by name, and the whole list
//! with PARAM_REQUEST_LIST, re-requesting missing indices one by one.

use heli_protocol::MavMessage;
use heli_protocol::dialect::{PARAM_REQUEST_LIST_DATA, PARAM_REQUEST_READ_DATA};
use heli_protocol::mavlink::types::CharArray;
use heli_protocol::param_id::{ParamIdError, encode_param_id};

use super::params::ParamTable;
use super::tx::{Exchange, Out, Peer, Retrier, Retry, Retrying, Step, Success, TxError};

/// The 16-byte parameter-name field.
type CharArray16 = CharArray<16>;

/// Missing indices asked for per round of the list download (keeps bursts small).
const READS_PER_ROUND: usize = 20;

/// PARAM_SET of one value.
#[derive(Debug)]
pub struct ParamSetTx {
    peer: Peer,
    name: String,
    id: CharArray16,
    value: f32,
}

impl ParamSetTx {
    /// Set `name` to `value` on `peer`. A name MAVLink cannot carry is refused here.
    pub fn new(
        peer: Peer,
        name: &str,
        value: f32,
        retry: Retry,
    ) -> Result<Retrying<Self>, ParamIdError> {
        let tx = ParamSetTx {
            peer,
            name: name.to_string(),
            id: encode_param_id(name)?,
            value,
        };
        Ok(Retrying::new(tx, retry))
    }

    fn message(&self) -> MavMessage {
        let target = (self.peer.system, self.peer.component);
        heli_protocol::station::param_set(self.id, self.value, target)
    }
}

/// Whether a PARAM_VALUE is the one named `id`.
fn names_match(m: &MavMessage, id: &CharArray16) -> Option<f32> {
    match m {
        MavMessage::PARAM_VALUE(v) if v.param_id[..] == id[..] => Some(v.param_value),
        _ => None,
    }
}

impl Exchange for ParamSetTx {
    fn what(&self) -> String {
        format!("PARAM_SET {}={}", self.name, self.value)
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.message());
    }

    fn on_message(&mut self, msg: &MavMessage, _: f64, _: &mut Retrier, _: &mut Out) -> Step {
        let got = names_match(msg, &self.id)?;
        // Same f32 bits (or both zero) means the vehicle took it; anything else is the
        // unchanged value it echoes on refusal.
        if got == self.value {
            Some(Ok(Success::Param {
                name: self.name.clone(),
                value: got,
            }))
        } else {
            Some(Err(TxError::Refused {
                what: self.what(),
                sysid: self.peer.system,
                result: format!("value stays {got}"),
                reason: None,
            }))
        }
    }
}

/// PARAM_REQUEST_READ of one value by name.
#[derive(Debug)]
pub struct ParamGetTx {
    peer: Peer,
    name: String,
    id: CharArray16,
}

impl ParamGetTx {
    /// Read `name` from `peer`.
    pub fn new(peer: Peer, name: &str, retry: Retry) -> Result<Retrying<Self>, ParamIdError> {
        let tx = ParamGetTx {
            peer,
            name: name.to_string(),
            id: encode_param_id(name)?,
        };
        Ok(Retrying::new(tx, retry))
    }

    fn message(&self) -> MavMessage {
        MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: -1,
            target_system: self.peer.system,
            target_component: self.peer.component,
            param_id: self.id,
        })
    }
}

impl Exchange for ParamGetTx {
    fn what(&self) -> String {
        format!("PARAM_GET {}", self.name)
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.message());
    }

    fn on_message(&mut self, msg: &MavMessage, _: f64, _: &mut Retrier, _: &mut Out) -> Step {
        let value = names_match(msg, &self.id)?;
        Some(Ok(Success::Param {
            name: self.name.clone(),
            value,
        }))
    }
}

/// PARAM_REQUEST_LIST and gap filling until every index has arrived.
#[derive(Debug)]
pub struct ParamListTx {
    peer: Peer,
    table: ParamTable,
}

impl ParamListTx {
    /// Download every parameter of `peer`. `retry.interval` is the quiet time after which
    /// missing values are asked for again.
    pub fn new(peer: Peer, retry: Retry) -> Retrying<Self> {
        let tx = ParamListTx {
            peer,
            table: ParamTable::default(),
        };
        Retrying::new(tx, retry)
    }

    fn list(&self) -> MavMessage {
        MavMessage::PARAM_REQUEST_LIST(PARAM_REQUEST_LIST_DATA {
            target_system: self.peer.system,
            target_component: self.peer.component,
        })
    }

    fn read(&self, index: u16) -> MavMessage {
        MavMessage::PARAM_REQUEST_READ(PARAM_REQUEST_READ_DATA {
            param_index: i16::try_from(index).unwrap_or(i16::MAX),
            target_system: self.peer.system,
            target_component: self.peer.component,
            param_id: CharArray16::new([0; 16]),
        })
    }
}

impl Exchange for ParamListTx {
    fn what(&self) -> String {
        "PARAM_REQUEST_LIST".into()
    }

    fn exclusive_kind(&self) -> Option<&'static str> {
        Some("parameter list download")
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.list());
    }

    fn on_message(&mut self, msg: &MavMessage, now: f64, rt: &mut Retrier, _: &mut Out) -> Step {
        let MavMessage::PARAM_VALUE(v) = msg else {
            return None;
        };
        self.table.on_value(v)?;
        rt.progress(now);
        if self.table.complete() {
            return Some(Ok(Success::Params(self.table.values.clone())));
        }
        None
    }

    fn resend(&mut self, _send: u32, out: &mut Out) {
        let missing = self.table.missing();
        if self.table.count.is_none() {
            out.push(self.list());
        } else {
            out.extend(
                missing
                    .into_iter()
                    .take(READS_PER_ROUND)
                    .map(|i| self.read(i)),
            );
        }
    }

    fn timed_out(&self, mut e: TxError) -> TxError {
        if let (TxError::Timeout { what, .. }, Some(n)) = (&mut e, self.table.count) {
            *what = format!(
                "PARAM_REQUEST_LIST ({} of {n} received)",
                n as usize - self.table.missing().len()
            );
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tx::Transaction;
    use heli_protocol::dialect::{MavParamType, PARAM_VALUE_DATA};

    const PEER: Peer = Peer::VEHICLE;
    const RETRY: Retry = Retry {
        interval: 0.5,
        attempts: 3,
    };

    fn value(name: &str, v: f32, index: u16, count: u16) -> MavMessage {
        MavMessage::PARAM_VALUE(PARAM_VALUE_DATA {
            param_value: v,
            param_count: count,
            param_index: index,
            param_id: encode_param_id(name).expect("name"),
            param_type: MavParamType::MAV_PARAM_TYPE_REAL32,
        })
    }

    #[test]
    fn set_accepted_refused_and_timed_out() {
        let mut out = Vec::new();
        let mut t = ParamSetTx::new(PEER, "REF_WN", 4.0, RETRY).expect("name");
        t.start(0.0, &mut out);
        assert!(matches!(&out[0], MavMessage::PARAM_SET(s) if s.param_value == 4.0));
        assert_eq!(
            t.on_message(&value("OTHER", 4.0, 0, 9), 0.1, &mut out),
            None
        );
        assert_eq!(
            t.on_message(&value("REF_WN", 4.0, 1, 9), 0.1, &mut out),
            Some(Ok(Success::Param {
                name: "REF_WN".into(),
                value: 4.0
            }))
        );
        let mut t = ParamSetTx::new(PEER, "REF_WN", 1e9, RETRY).expect("name");
        t.start(0.0, &mut out);
        match t.on_message(&value("REF_WN", 5.0, 1, 9), 0.1, &mut out) {
            Some(Err(TxError::Refused { result, .. })) => assert_eq!(result, "value stays 5"),
            other => panic!("{other:?}"),
        }
        let mut t = ParamSetTx::new(PEER, "REF_WN", 4.0, RETRY).expect("name");
        out.clear();
        t.start(0.0, &mut out);
        for k in 1..=3 {
            let _ = t.on_tick(0.5 * f64::from(k), &mut out);
        }
        assert_eq!(out.len(), 3, "three sends in all");
        assert!(ParamSetTx::new(PEER, "THIS_NAME_IS_FAR_TOO_LONG", 1.0, RETRY).is_err());
    }

    #[test]
    fn get_by_name() {
        let mut out = Vec::new();
        let mut t = ParamGetTx::new(PEER, "FS_GCS_ACTION", RETRY).expect("name");
        t.start(0.0, &mut out);
        assert!(matches!(&out[0], MavMessage::PARAM_REQUEST_READ(r) if r.param_index == -1));
        assert_eq!(
            t.on_message(&value("FS_GCS_ACTION", 1.0, 3, 9), 0.1, &mut out),
            Some(Ok(Success::Param {
                name: "FS_GCS_ACTION".into(),
                value: 1.0
            }))
        );
    }

    #[test]
    fn list_fills_gaps_by_index() {
        let mut out = Vec::new();
        let mut t = ParamListTx::new(PEER, RETRY);
        t.start(0.0, &mut out);
        assert!(matches!(out[0], MavMessage::PARAM_REQUEST_LIST(_)));
        out.clear();
        assert_eq!(t.on_message(&value("A", 1.0, 0, 3), 0.1, &mut out), None);
        assert_eq!(t.on_message(&value("C", 3.0, 2, 3), 0.2, &mut out), None);
        assert_eq!(t.on_tick(0.6, &mut out), None);
        assert!(out.is_empty(), "not quiet long enough yet");
        assert_eq!(t.on_tick(0.75, &mut out), None);
        match out.as_slice() {
            [MavMessage::PARAM_REQUEST_READ(r)] => assert_eq!(r.param_index, 1),
            other => panic!("{other:?}"),
        }
        match t.on_message(&value("B", 2.0, 1, 3), 0.8, &mut out) {
            Some(Ok(Success::Params(p))) => assert_eq!(p.len(), 3),
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn list_times_out_saying_how_far_it_got() {
        let mut out = Vec::new();
        let mut t = ParamListTx::new(PEER, RETRY);
        t.start(0.0, &mut out);
        let _ = t.on_message(&value("A", 1.0, 0, 3), 0.0, &mut out);
        let mut result = None;
        for k in 1..20 {
            if let Some(r) = t.on_tick(f64::from(k) * 0.5, &mut out) {
                result = Some(r);
                break;
            }
        }
        match result {
            Some(Err(e)) => assert!(e.to_string().contains("1 of 3 received"), "{e}"),
            other => panic!("{other:?}"),
        }
    }
}
