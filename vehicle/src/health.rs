//! The vehicle's health as a ground station sees it: the real counters of the link, the
//! pacer and the plant turned into SYS_STATUS figures and health bits, and the STATUSTEXTs a
//! ground station must get about conditions it cannot see otherwise.
//!
//! Pure: [`HealthMonitor::update`] takes the vehicle time and the cumulative [`Counters`]
//! each tick and returns the [`Health`] for telemetry plus the texts to announce. Rates and
//! "recently" use a sliding window of vehicle time ([`WINDOW`]), so a run behaves the same at
//! any `--speed`. Texts are rate-limited per *condition*, never per formatted text, so a
//! changing count cannot bypass the limit.

use std::collections::VecDeque;

use crate::link::LinkStats;

/// Window over which the drop rate is computed and a fault counts as recent, s (vehicle).
pub const WINDOW: f64 = 5.0;
/// Counter faults (rejected plant steps, loop overruns) are reported at most this often, s.
pub const FAULT_TEXT_INTERVAL: f64 = 5.0;
/// Standing conditions (parameter file unusable, tlog failed) are repeated this often while
/// they hold, so a ground station that connects later learns of them too, s.
pub const REMIND_INTERVAL: f64 = 30.0;
/// Counter samples are kept this often, s (bounds the window's memory to WINDOW / SAMPLE).
const SAMPLE: f64 = 0.5;

/// What the plant reports about commands it could not honour.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct PlantFaults {
    /// Steps refused (a `dt` that is not finite and positive, or too long).
    pub rejected_steps: u64,
    /// Rotor commands that were not finite (applied as 0 N).
    pub nonfinite_commands: u64,
}

/// Cumulative counters, read by the control loop each tick.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Counters {
    /// The link's counters.
    pub link: LinkStats,
    /// Whether a `.tlog` is being written (`--log`).
    pub logging: bool,
    /// Times the pacer re-anchored its schedule because the loop fell behind.
    pub reanchored: u64,
    /// The plant's refusals.
    pub plant: PlantFaults,
    /// Why the parameter file cannot be used (corrupt at start, or the last save failed);
    /// `None` while it is fine or when there is none.
    pub params_problem: Option<String>,
}

/// The SYS_STATUS view of the counters.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Health {
    /// Frames received but unusable over the window, in 0.01 % (SYS_STATUS drop_rate_comm).
    pub drop_rate_comm: u16,
    /// Corrupt or undecodable frames, and datagrams the kernel dropped (receive buffer full),
    /// since start (errors_comm), saturating.
    pub errors_comm: u16,
    /// errors_count1..4: signing refusals, loop overruns (pacer re-anchors), plant refusals
    /// (rejected steps + non-finite commands), send failures; since start, saturating.
    pub errors_count: [u16; 4],
    /// The control loop kept its schedule over the window.
    pub control_ok: bool,
    /// The plant accepted every command over the window.
    pub motors_ok: bool,
    /// `None` without `--log`; else whether the log is still being written.
    pub logging: Option<bool>,
}

impl Default for Health {
    fn default() -> Self {
        Health {
            drop_rate_comm: 0,
            errors_comm: 0,
            errors_count: [0; 4],
            control_ok: true,
            motors_ok: true,
            logging: None,
        }
    }
}

/// A STATUSTEXT to send: error or warning, and its text.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Notice {
    /// True for MAV_SEVERITY_ERROR, false for MAV_SEVERITY_WARNING.
    pub error: bool,
    /// The text.
    pub text: String,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Sample {
    t: f64,
    seen: u64,
    unusable: u64,
    overruns: u64,
    plant: u64,
}

/// When a condition was last announced, and the counter value reported then.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
struct Reported {
    at: Option<f64>,
    count: u64,
}

/// Turns counters into [`Health`] and rate-limited [`Notice`]s.
#[derive(Debug, Default)]
pub struct HealthMonitor {
    samples: VecDeque<Sample>,
    overruns: Reported,
    plant: Reported,
    params: Reported,
    tlog: Reported,
}

fn sat(x: u64) -> u16 {
    u16::try_from(x).unwrap_or(u16::MAX)
}

fn due(r: &Reported, now: f64, interval: f64) -> bool {
    r.at.is_none_or(|t| now - t >= interval || now < t)
}

impl HealthMonitor {
    /// The health at vehicle time `now` for cumulative counters `c`, and what to announce.
    pub fn update(&mut self, now: f64, c: &Counters) -> (Health, Vec<Notice>) {
        let l = &c.link;
        // Datagrams the kernel dropped (receive buffer full: a flood) are lost frames too.
        let corrupt = l.dropped_garbage + l.dropped_undecodable + l.dropped_kernel;
        let signing = l.dropped_unsigned + l.dropped_bad_signature;
        let unusable = corrupt + signing;
        let plant = c.plant.rejected_steps + c.plant.nonfinite_commands;
        let current = Sample {
            t: now,
            seen: l.received + l.dropped_other_target + unusable,
            unusable,
            overruns: c.reanchored,
            plant,
        };
        if self
            .samples
            .back()
            .is_none_or(|s| now - s.t >= SAMPLE || now < s.t)
        {
            self.samples.push_back(current);
        }
        while self
            .samples
            .front()
            .is_some_and(|s| now - s.t > WINDOW || now < s.t)
        {
            self.samples.pop_front();
        }
        // The oldest sample in the window is the baseline (the current one when the window
        // just started, giving zero rates rather than rates since boot).
        let base = self.samples.front().copied().unwrap_or(current);
        let seen = current.seen.saturating_sub(base.seen);
        let bad = current.unusable.saturating_sub(base.unusable);
        let drop_rate = bad
            .saturating_mul(10_000)
            .checked_div(seen)
            .map_or(0, |r| r.min(10_000));
        let tlog_ok = l.tlog_errors == 0;
        let health = Health {
            drop_rate_comm: sat(drop_rate),
            errors_comm: sat(corrupt),
            errors_count: [
                sat(signing),
                sat(c.reanchored),
                sat(plant),
                sat(l.send_errors + l.encode_errors),
            ],
            control_ok: current.overruns == base.overruns && !self.recent(&self.overruns, now),
            motors_ok: current.plant == base.plant && !self.recent(&self.plant, now),
            logging: c.logging.then_some(tlog_ok),
        };
        let mut notices = Vec::new();
        if plant > self.plant.count && due(&self.plant, now, FAULT_TEXT_INTERVAL) {
            notices.push(Notice {
                error: true,
                text: format!(
                    "plant refused {} commands (rejected steps {}, non-finite rotor commands {})",
                    plant - self.plant.count,
                    c.plant.rejected_steps,
                    c.plant.nonfinite_commands
                ),
            });
            self.plant = Reported {
                at: Some(now),
                count: plant,
            };
        }
        if c.reanchored > self.overruns.count && due(&self.overruns, now, FAULT_TEXT_INTERVAL) {
            notices.push(Notice {
                error: false,
                text: format!(
                    "control loop fell behind real time: schedule reset {} times",
                    c.reanchored
                ),
            });
            self.overruns = Reported {
                at: Some(now),
                count: c.reanchored,
            };
        }
        match &c.params_problem {
            Some(why) if due(&self.params, now, REMIND_INTERVAL) => {
                notices.push(Notice {
                    error: true,
                    text: format!("parameter file unusable, changes are not saved: {why}"),
                });
                self.params.at = Some(now);
            }
            Some(_) => {}
            // Fixed (a later save worked): the next problem is announced at once.
            None => self.params.at = None,
        }
        if c.logging && !tlog_ok && due(&self.tlog, now, REMIND_INTERVAL) {
            notices.push(Notice {
                error: true,
                text: "tlog write failed: the flight log stopped".to_string(),
            });
            self.tlog.at = Some(now);
        }
        (health, notices)
    }

    /// Whether `r` was announced within the window (a fault older than the window's first
    /// sample still marks the component unhealthy until the window has passed).
    fn recent(&self, r: &Reported, now: f64) -> bool {
        r.at.is_some_and(|t| now - t < WINDOW && now >= t)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn counters() -> Counters {
        Counters::default()
    }

    /// Run the monitor at 100 Hz from `from` to `to` with counters from `f(t)`.
    fn run(
        m: &mut HealthMonitor,
        from: f64,
        to: f64,
        f: impl Fn(f64) -> Counters,
    ) -> (Health, Vec<Notice>) {
        let mut all = Vec::new();
        let mut h = Health::default();
        let n = ((to - from) * 100.0).round() as u64;
        for k in 0..=n {
            let t = from + k as f64 * 0.01;
            let (hh, notes) = m.update(t, &f(t));
            h = hh;
            all.extend(notes);
        }
        (h, all)
    }

    #[test]
    fn drop_rate_is_the_unusable_fraction_over_the_window() {
        let mut m = HealthMonitor::default();
        // 100 frames/s received, 25 garbage runs/s and 25 unsigned/s: 50 of 150 unusable.
        let (h, _) = run(&mut m, 0.0, 10.0, |t| {
            let mut c = counters();
            let k = (t * 100.0).round() as u64;
            c.link.received = k;
            c.link.dropped_garbage = k / 4;
            c.link.dropped_unsigned = k / 4;
            c
        });
        assert!(
            (i32::from(h.drop_rate_comm) - 3333).abs() <= 20,
            "{}",
            h.drop_rate_comm
        );
        assert_eq!(h.errors_comm, 250);
        assert_eq!(h.errors_count[0], 250);
    }

    #[test]
    fn datagrams_the_kernel_dropped_count_as_lost() {
        let mut m = HealthMonitor::default();
        // A flood: 100 frames/s get through, the kernel drops 300/s.
        let (h, _) = run(&mut m, 0.0, 10.0, |t| {
            let mut c = counters();
            let k = (t * 100.0).round() as u64;
            c.link.received = k;
            c.link.dropped_kernel = 3 * k;
            c
        });
        assert!(
            (i32::from(h.drop_rate_comm) - 7500).abs() <= 20,
            "{}",
            h.drop_rate_comm
        );
        assert_eq!(h.errors_comm, 3000);
    }

    #[test]
    fn drop_rate_returns_to_zero_after_a_burst_leaves_the_window() {
        let mut m = HealthMonitor::default();
        let f = |t: f64| {
            let mut c = counters();
            c.link.received = (t * 100.0).round() as u64;
            c.link.dropped_garbage = if t >= 1.0 { 500 } else { 0 };
            c
        };
        let (h, _) = run(&mut m, 0.0, 2.0, f);
        assert!(h.drop_rate_comm > 5000, "{}", h.drop_rate_comm);
        let (h, _) = run(&mut m, 2.01, 8.0, f);
        assert_eq!(h.drop_rate_comm, 0);
        assert_eq!(h.errors_comm, 500, "the total stays");
    }

    #[test]
    fn frames_for_other_systems_are_not_drops() {
        let mut m = HealthMonitor::default();
        let (h, _) = run(&mut m, 0.0, 3.0, |t| {
            let mut c = counters();
            c.link.dropped_other_target = (t * 100.0).round() as u64;
            c
        });
        assert_eq!(h.drop_rate_comm, 0);
    }

    #[test]
    fn plant_rejected_steps_are_announced_rate_limited_and_mark_motors_unhealthy() {
        let mut m = HealthMonitor::default();
        // One rejected step every tick from t = 1 s to 3 s.
        let f = |t: f64| {
            let mut c = counters();
            c.plant.rejected_steps = ((t - 1.0).clamp(0.0, 2.0) * 100.0).round() as u64;
            c
        };
        let (h, notes) = run(&mut m, 0.0, 3.0, f);
        assert!(!h.motors_ok);
        assert!(h.control_ok);
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(notes[0].error && notes[0].text.contains("rejected steps"));
        let (h, notes) = run(&mut m, 3.01, 12.0, f);
        // The faults between the first text and t = 3 are reported once more, 5 s later.
        assert_eq!(notes.len(), 1, "{notes:?}");
        assert!(h.motors_ok, "healthy again once the window has passed");
        assert_eq!(h.errors_count[2], 200);
    }

    #[test]
    fn loop_overruns_clear_control_health() {
        let mut m = HealthMonitor::default();
        let f = |t: f64| Counters {
            reanchored: u64::from(t >= 2.0),
            ..counters()
        };
        let (h, notes) = run(&mut m, 0.0, 2.5, f);
        assert!(!h.control_ok);
        assert_eq!(h.errors_count[1], 1);
        assert_eq!(notes.len(), 1);
        assert!(!notes[0].error && notes[0].text.contains("fell behind"));
        let (h, _) = run(&mut m, 2.51, 9.0, f);
        assert!(h.control_ok);
    }

    #[test]
    fn unusable_parameter_file_is_announced_at_once_and_reminded() {
        let mut m = HealthMonitor::default();
        let f = |_t: f64| Counters {
            params_problem: Some("corrupt".into()),
            ..counters()
        };
        let (_, notes) = run(&mut m, 0.0, 61.0, f);
        // t = 0, 30, 60.
        assert_eq!(notes.len(), 3, "{notes:?}");
        assert!(
            notes
                .iter()
                .all(|n| n.text.contains("parameter file unusable"))
        );
        // Fixed, then broken again: told at once.
        let (_, notes) = run(&mut m, 61.01, 62.0, |_| counters());
        assert!(notes.is_empty());
        let (_, notes) = run(&mut m, 62.01, 62.5, f);
        assert_eq!(notes.len(), 1);
    }

    #[test]
    fn tlog_failure_is_announced_and_logging_unhealthy() {
        let mut m = HealthMonitor::default();
        let (h, notes) = run(&mut m, 0.0, 1.0, |_| Counters {
            logging: true,
            ..counters()
        });
        assert_eq!(h.logging, Some(true));
        assert!(notes.is_empty());
        let mut c = Counters {
            logging: true,
            ..counters()
        };
        c.link.tlog_errors = 1;
        let (h, notes) = run(&mut m, 1.01, 2.0, |_| c.clone());
        assert_eq!(h.logging, Some(false));
        assert_eq!(notes.len(), 1);
        assert!(notes[0].text.contains("tlog write failed"));
        let (h, _) = HealthMonitor::default().update(0.0, &counters());
        assert_eq!(h.logging, None, "no --log: no logging bit");
    }

    #[test]
    fn counters_saturate_instead_of_wrapping() {
        let mut m = HealthMonitor::default();
        let mut c = counters();
        c.link.dropped_garbage = 1 << 40;
        let (h, _) = m.update(0.0, &c);
        assert_eq!(h.errors_comm, u16::MAX);
    }
}
