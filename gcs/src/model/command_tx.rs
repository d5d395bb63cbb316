//! COMMAND_LONG with acknowledgement: resend with `confirmation` bumped until a COMMAND_ACK
//! for the same command arrives; IN_PROGRESS keeps waiting without resending, any other
//! result ends it (ACCEPTED is success, the rest are refusals).

use heli_protocol::dialect::{MavCmd, MavResult};
use heli_protocol::{MavMessage, station};

use super::tx::{Exchange, Out, Peer, Retrier, Retry, Retrying, Step, Success, TxError};

/// A command being sent.
#[derive(Debug)]
pub struct CommandTx {
    peer: Peer,
    what: String,
    command: MavCmd,
    params: [f32; 7],
}

impl CommandTx {
    /// `command` with `params` to `peer`, described as `what` in messages.
    pub fn new(
        peer: Peer,
        what: String,
        command: MavCmd,
        params: [f32; 7],
        retry: Retry,
    ) -> Retrying<Self> {
        let tx = CommandTx {
            peer,
            what,
            command,
            params,
        };
        Retrying::new(tx, retry)
    }

    fn message(&self, confirmation: u8) -> MavMessage {
        let target = (self.peer.system, self.peer.component);
        station::command_long(self.command, self.params, target, confirmation)
    }
}

/// A MAV_RESULT without its prefix ("DENIED").
pub fn result_name(r: MavResult) -> String {
    let s = format!("{r:?}");
    s.strip_prefix("MAV_RESULT_").unwrap_or(&s).to_string()
}

impl Exchange for CommandTx {
    fn what(&self) -> String {
        self.what.clone()
    }

    fn sysid(&self) -> u8 {
        self.peer.system
    }

    fn first(&mut self, out: &mut Out) {
        out.push(self.message(0));
    }

    fn resend(&mut self, send: u32, out: &mut Out) {
        // Each retry bumps confirmation so the vehicle can tell it from a new command.
        out.push(self.message(u8::try_from(send - 1).unwrap_or(u8::MAX)));
    }

    fn on_message(&mut self, msg: &MavMessage, now: f64, rt: &mut Retrier, _: &mut Out) -> Step {
        let MavMessage::COMMAND_ACK(ack) = msg else {
            return None;
        };
        if ack.command != self.command {
            return None;
        }
        match ack.result {
            MavResult::MAV_RESULT_ACCEPTED => Some(Ok(Success::Done)),
            MavResult::MAV_RESULT_IN_PROGRESS => {
                // The vehicle is working on it: wait a full interval again, do not resend.
                rt.progress(now);
                None
            }
            other => Some(Err(TxError::Refused {
                what: self.what.clone(),
                sysid: self.peer.system,
                result: result_name(other),
                reason: None,
            })),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::tx::Transaction;
    use heli_protocol::dialect::COMMAND_ACK_DATA;

    fn tx() -> Retrying<CommandTx> {
        CommandTx::new(
            Peer {
                system: 3,
                component: 1,
            },
            "ARM".into(),
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0],
            Retry {
                interval: 1.0,
                attempts: 3,
            },
        )
    }

    fn ack(command: MavCmd, result: MavResult) -> MavMessage {
        MavMessage::COMMAND_ACK(COMMAND_ACK_DATA {
            command,
            result,
            ..Default::default()
        })
    }

    fn confirmation(m: &MavMessage) -> u8 {
        match m {
            MavMessage::COMMAND_LONG(c) => c.confirmation,
            other => panic!("not a command: {other:?}"),
        }
    }

    #[test]
    fn retries_bump_confirmation_then_time_out() {
        let mut t = tx();
        let mut out = Vec::new();
        t.start(0.0, &mut out);
        assert_eq!(out.len(), 1);
        match &out[0] {
            MavMessage::COMMAND_LONG(c) => {
                assert_eq!((c.target_system, c.target_component), (3, 1));
                assert_eq!(c.param1, 1.0);
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(t.on_tick(0.9, &mut out), None);
        assert_eq!(t.on_tick(1.0, &mut out), None);
        assert_eq!(t.on_tick(2.0, &mut out), None);
        let confirmations: Vec<u8> = out.iter().map(confirmation).collect();
        assert_eq!(confirmations, vec![0, 1, 2]);
        match t.on_tick(3.0, &mut out) {
            Some(Err(TxError::Timeout { attempts: 3, .. })) => {}
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn ack_results_end_it() {
        let mut out = Vec::new();
        let mut t = tx();
        t.start(0.0, &mut out);
        // An ACK for another command is not ours.
        let other = ack(MavCmd::MAV_CMD_DO_SET_MODE, MavResult::MAV_RESULT_ACCEPTED);
        assert_eq!(t.on_message(&other, 0.1, &mut out), None);
        let busy = ack(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            MavResult::MAV_RESULT_IN_PROGRESS,
        );
        assert_eq!(t.on_message(&busy, 0.9, &mut out), None);
        assert_eq!(
            t.on_tick(1.5, &mut out),
            None,
            "in progress delays the retry"
        );
        assert_eq!(out.len(), 1);
        let ok = ack(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            MavResult::MAV_RESULT_ACCEPTED,
        );
        assert_eq!(t.on_message(&ok, 1.6, &mut out), Some(Ok(Success::Done)));

        let mut t = tx();
        t.start(0.0, &mut out);
        let no = ack(
            MavCmd::MAV_CMD_COMPONENT_ARM_DISARM,
            MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
        );
        match t.on_message(&no, 0.1, &mut out) {
            Some(Err(TxError::Refused { result, .. })) => {
                assert_eq!(result, "TEMPORARILY_REJECTED")
            }
            other => panic!("{other:?}"),
        }
    }
}
