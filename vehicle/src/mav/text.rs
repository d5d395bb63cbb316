//! STATUSTEXT: events for the operator, split into 50-byte chunks when longer (MAVLink 2's
//! `id`/`chunk_seq` scheme) and rate-limited so a flood of bad input cannot flood the link.
//!
//! The limit is per destination (a refusal goes to the peer that caused it) and twofold: the
//! same *kind* of text (the text with its numbers masked, so varying the bad value does not
//! make it new) at most once per [`REPEAT_INTERVAL`], and at most [`BUDGET`] limited texts of
//! any kind per destination per [`REPEAT_INTERVAL`] (names vary too). One-off events (mode
//! changes, arming) are not limited.

use crate::link::PeerId;
use heli_protocol::MavMessage;
use heli_protocol::dialect::{MavSeverity, STATUSTEXT_DATA};
use std::collections::HashMap;

/// Bytes of text one STATUSTEXT carries.
pub const CHUNK: usize = 50;

/// The same kind of text is sent at most once per this many seconds (vehicle clock).
pub const REPEAT_INTERVAL: f64 = 1.0;
/// Limited texts to one destination per [`REPEAT_INTERVAL`], of all kinds together.
pub const BUDGET: u32 = 10;
/// Entries kept before stale ones are swept (bounds memory against many peers and kinds).
const SWEEP_AT: usize = 256;

/// The STATUSTEXT messages carrying `text` (one when it fits, else chunks sharing `id`).
pub fn statustext(severity: MavSeverity, text: &str, id: u16) -> Vec<MavMessage> {
    let bytes: Vec<u8> = text
        .bytes()
        .map(|b| if b.is_ascii() { b } else { b'?' })
        .collect();
    if bytes.len() <= CHUNK {
        return vec![one(severity, &bytes, 0, 0)];
    }
    bytes
        .chunks(CHUNK)
        .enumerate()
        .map(|(i, c)| one(severity, c, id.max(1), i as u8))
        .collect()
}

fn one(severity: MavSeverity, bytes: &[u8], id: u16, chunk_seq: u8) -> MavMessage {
    let mut text = [0u8; CHUNK];
    text[..bytes.len()].copy_from_slice(bytes);
    MavMessage::STATUSTEXT(STATUSTEXT_DATA {
        severity,
        text: text.into(),
        id,
        chunk_seq,
    })
}

/// The kind of a text: every run of digits masked as `#`, so "elevation 12 deg" and
/// "elevation 13 deg" are the same complaint.
pub fn kind(text: &str) -> String {
    let mut out = String::with_capacity(text.len());
    let mut in_number = false;
    for c in text.chars() {
        let numeric = c.is_ascii_digit();
        if numeric {
            if !in_number {
                out.push('#');
            }
        } else {
            out.push(c);
        }
        in_number = numeric;
    }
    out
}

/// Remembers when each kind of text was last sent, and each destination's budget.
#[derive(Debug, Default)]
pub struct TextLimiter {
    last: HashMap<(Option<PeerId>, String), f64>,
    /// Per destination: start of the present window and texts sent in it.
    budget: HashMap<Option<PeerId>, (f64, u32)>,
    next_id: u16,
}

impl TextLimiter {
    /// The messages to send `to` a destination (`None`: everyone) for `text` now, or none if
    /// the same kind went there less than [`REPEAT_INTERVAL`] ago or its budget is spent.
    pub fn limited(
        &mut self,
        to: Option<PeerId>,
        severity: MavSeverity,
        text: &str,
        now: f64,
    ) -> Vec<MavMessage> {
        let key = (to, kind(text));
        if let Some(t) = self.last.get(&key)
            && now - t < REPEAT_INTERVAL
        {
            return Vec::new();
        }
        if self.last.len() > SWEEP_AT {
            self.last.retain(|_, t| now - *t < REPEAT_INTERVAL);
            self.budget.retain(|_, (t, _)| now - *t < REPEAT_INTERVAL);
        }
        let window = self.budget.entry(to).or_insert((now, 0));
        if now - window.0 >= REPEAT_INTERVAL {
            *window = (now, 0);
        }
        if window.1 >= BUDGET {
            return Vec::new();
        }
        window.1 += 1;
        self.last.insert(key, now);
        self.always(severity, text)
    }

    /// The messages for `text`, not rate-limited (one-off events).
    pub fn always(&mut self, severity: MavSeverity, text: &str) -> Vec<MavMessage> {
        self.next_id = self.next_id.wrapping_add(1).max(1);
        statustext(severity, text, self.next_id)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn texts(m: &[MavMessage]) -> Vec<(String, u16, u8)> {
        m.iter()
            .map(|m| match m {
                MavMessage::STATUSTEXT(s) => {
                    let end = s.text.iter().position(|b| *b == 0).unwrap_or(CHUNK);
                    (
                        String::from_utf8_lossy(&s.text[..end]).into_owned(),
                        s.id,
                        s.chunk_seq,
                    )
                }
                _ => panic!("not a STATUSTEXT"),
            })
            .collect()
    }

    #[test]
    fn short_text_is_one_message_long_text_is_chunked() {
        let m = statustext(MavSeverity::MAV_SEVERITY_INFO, "hello", 3);
        assert_eq!(texts(&m), vec![("hello".into(), 0, 0)]);
        let long = "x".repeat(120);
        let t = texts(&statustext(MavSeverity::MAV_SEVERITY_INFO, &long, 7));
        assert_eq!(t.len(), 3);
        assert_eq!(t.iter().map(|c| c.0.len()).sum::<usize>(), 120);
        assert!(t.iter().all(|c| c.1 == 7));
        assert_eq!(t.iter().map(|c| c.2).collect::<Vec<_>>(), vec![0, 1, 2]);
    }

    #[test]
    fn repeats_are_limited_on_the_vehicle_clock() {
        let mut l = TextLimiter::default();
        let s = MavSeverity::MAV_SEVERITY_WARNING;
        assert_eq!(l.limited(None, s, "a", 0.0).len(), 1);
        assert!(l.limited(None, s, "a", 0.5).is_empty());
        assert_eq!(l.limited(None, s, "b", 0.5).len(), 1);
        assert_eq!(l.limited(None, s, "a", 1.0).len(), 1);
        // Per destination: another peer still hears it.
        assert_eq!(l.limited(Some(3), s, "a", 1.0).len(), 1);
    }

    #[test]
    fn statustext_limit_not_bypassed_by_varying_the_value() {
        let mut l = TextLimiter::default();
        let s = MavSeverity::MAV_SEVERITY_WARNING;
        // 200 refusals in one second, each with a different bad value (issue 10, item 4).
        let sent: usize = (0..200)
            .map(|i| {
                let text = format!("setpoint refused: elevation {}.5 deg outside -27..35", i);
                usize::from(
                    !l.limited(Some(1), s, &text, f64::from(i) * 0.005)
                        .is_empty(),
                )
            })
            .sum();
        assert_eq!(sent, 1);
        // Names vary too: the per-destination budget caps every kind together.
        let sent: usize = (0..200)
            .map(|i| {
                let text = format!(
                    "unknown parameter P{}X{}",
                    (b'A' + (i % 26) as u8) as char,
                    i
                );
                usize::from(
                    !l.limited(Some(1), s, &text, 2.0 + f64::from(i) * 0.004)
                        .is_empty(),
                )
            })
            .sum();
        assert_eq!(sent, BUDGET as usize);
        assert_eq!(kind("x 12.5 deg -3..4"), "x #.# deg -#..#");
    }
}
