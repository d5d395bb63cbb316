//! Link quality of one vehicle as the ground station sees it: heartbeat age, packet loss
//! from MAVLink sequence numbers, message rates, all over a sliding window of the ground
//! station's clock (`now`, seconds, passed in), and the frames claiming to be from it that
//! signing refused (unsigned or badly signed while we hold a key).
//!
//! Sequence numbers count per sender component, so each (component) stream is tracked on
//! its own. A gap of `g` frames between two consecutive sequence numbers means `g` frames
//! were lost (mod 256). A gap larger than [`RESTART_GAP`] is taken as the sender having
//! restarted or a reordering, not as loss: UDP on one host does not lose 200 frames in a
//! row without also missing the heartbeat.

use std::collections::{BTreeMap, VecDeque};

/// Window over which loss and rates are computed, s.
pub const WINDOW: f64 = 5.0;
/// Most events kept in the window (bounds memory whatever the message rate).
const MAX_EVENTS: usize = 20_000;
/// Gaps at least this large are treated as a restart of the sender's counter, not loss.
pub const RESTART_GAP: u8 = 200;

#[derive(Debug, Clone, Copy, PartialEq)]
struct Arrival {
    t: f64,
    msg_id: u32,
    lost_before: u32,
}

/// Loss and rate bookkeeping for one vehicle.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct LinkQuality {
    last_seq: BTreeMap<u8, u8>,
    window: VecDeque<Arrival>,
    /// Frames received since first heard.
    pub received_total: u64,
    /// Frames lost since first heard (from sequence gaps).
    pub lost_total: u64,
    /// Frames claiming this vehicle that were refused as unsigned (we hold a key).
    pub refused_unsigned: u64,
    /// Frames claiming this vehicle that were refused for a wrong signature or timestamp.
    pub refused_bad_signature: u64,
    last_heartbeat: Option<f64>,
    first_heard: Option<f64>,
}

impl LinkQuality {
    /// Count a frame from component `component` with sequence `seq` and id `msg_id` at `now`.
    pub fn on_frame(&mut self, component: u8, seq: u8, msg_id: u32, now: f64) {
        let lost = match self.last_seq.insert(component, seq) {
            None => 0,
            Some(prev) => {
                let gap = seq.wrapping_sub(prev).wrapping_sub(1);
                if gap >= RESTART_GAP {
                    0
                } else {
                    u32::from(gap)
                }
            }
        };
        self.first_heard.get_or_insert(now);
        self.received_total += 1;
        self.lost_total += u64::from(lost);
        self.window.push_back(Arrival {
            t: now,
            msg_id,
            lost_before: lost,
        });
        self.expire(now);
    }

    /// Count a frame refused by signing (it is not a received frame: no loss, no rate).
    pub fn on_refused(&mut self, unsigned: bool) {
        if unsigned {
            self.refused_unsigned += 1;
        } else {
            self.refused_bad_signature += 1;
        }
    }

    /// Frames refused by signing since first heard.
    pub fn refused(&self) -> u64 {
        self.refused_unsigned + self.refused_bad_signature
    }

    /// Note a HEARTBEAT at `now`.
    pub fn on_heartbeat(&mut self, now: f64) {
        self.last_heartbeat = Some(now);
    }

    /// Drop window entries older than [`WINDOW`] (or beyond the size bound).
    pub fn expire(&mut self, now: f64) {
        while let Some(a) = self.window.front() {
            if now - a.t > WINDOW || self.window.len() > MAX_EVENTS {
                self.window.pop_front();
            } else {
                break;
            }
        }
    }

    /// Seconds since the last HEARTBEAT, if one was heard.
    pub fn heartbeat_age(&self, now: f64) -> Option<f64> {
        self.last_heartbeat.map(|t| (now - t).max(0.0))
    }

    /// Fraction of frames lost in the window (0 when nothing was received).
    pub fn loss(&self) -> f64 {
        let lost: u64 = self.window.iter().map(|a| u64::from(a.lost_before)).sum();
        let got = self.window.len() as u64;
        if lost + got == 0 {
            0.0
        } else {
            lost as f64 / (lost + got) as f64
        }
    }

    /// The span the rates are averaged over: the window, or less just after first contact.
    fn span(&self, now: f64) -> f64 {
        let since_first = self.first_heard.map(|t| now - t).unwrap_or(0.0);
        since_first.clamp(1.0, WINDOW)
    }

    /// Frames per second over the window.
    pub fn total_rate(&self, now: f64) -> f64 {
        self.window.len() as f64 / self.span(now)
    }

    /// Frames per second of message id `msg_id` over the window.
    pub fn rate(&self, msg_id: u32, now: f64) -> f64 {
        self.window.iter().filter(|a| a.msg_id == msg_id).count() as f64 / self.span(now)
    }

    /// Per-message-id rates over the window, by id.
    pub fn rates(&self, now: f64) -> BTreeMap<u32, f64> {
        let mut counts: BTreeMap<u32, usize> = BTreeMap::new();
        for a in &self.window {
            *counts.entry(a.msg_id).or_default() += 1;
        }
        let span = self.span(now);
        counts
            .into_iter()
            .map(|(id, n)| (id, n as f64 / span))
            .collect()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn no_loss_on_consecutive_sequence_numbers_including_wrap() {
        let mut q = LinkQuality::default();
        for i in 0..600u32 {
            q.on_frame(1, (i % 256) as u8, 30, f64::from(i) * 0.01);
        }
        assert_eq!(q.lost_total, 0);
        assert_eq!(q.loss(), 0.0);
    }

    #[test]
    fn gaps_count_as_loss() {
        let mut q = LinkQuality::default();
        // 10 frames, every other one missing after the first: seqs 0,2,4,...,18.
        for i in 0..10u8 {
            q.on_frame(1, i * 2, 30, f64::from(i) * 0.1);
        }
        assert_eq!(q.lost_total, 9);
        assert!((q.loss() - 9.0 / 19.0).abs() < 1e-12);
    }

    #[test]
    fn components_are_separate_streams_and_restarts_are_not_loss() {
        let mut q = LinkQuality::default();
        q.on_frame(1, 10, 0, 0.0);
        q.on_frame(2, 200, 0, 0.0);
        q.on_frame(1, 11, 0, 0.1);
        q.on_frame(2, 201, 0, 0.1);
        assert_eq!(q.lost_total, 0);
        q.on_frame(1, 5, 0, 0.2); // counter went back: restart
        assert_eq!(q.lost_total, 0);
    }

    #[test]
    fn rates_and_heartbeat_age_follow_the_clock() {
        let mut q = LinkQuality::default();
        assert_eq!(q.heartbeat_age(3.0), None);
        for i in 0..100u32 {
            let t = f64::from(i) * 0.05; // 20 Hz for 5 s
            q.on_frame(1, i as u8, 30, t);
            if i % 20 == 0 {
                q.on_heartbeat(t);
                q.on_frame(1, i as u8, 0, t);
            }
        }
        let now = 4.95;
        assert!((q.rate(30, now) - 20.0).abs() < 0.5, "{}", q.rate(30, now));
        assert!((q.rate(0, now) - 1.0).abs() < 0.3);
        assert_eq!(q.heartbeat_age(5.0), Some(1.0));
        // Ten seconds of silence empties the window.
        q.expire(20.0);
        assert_eq!(q.total_rate(20.0), 0.0);
    }
}
