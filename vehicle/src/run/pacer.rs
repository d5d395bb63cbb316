//! The one place the control loop reads the wall clock: tick deadlines at
//! `start + k · period / speed` on the monotonic clock, or none at all for `--speed max`
//! (lockstep, as fast as the machine goes).
//!
//! Absolute deadlines keep the long-run rate exact whatever each wait's jitter: a late tick
//! is followed by an early one, never by a shifted schedule. When the loop falls more than
//! [`MAX_LAG`] behind (a stalled machine, a slow disk), the schedule is re-anchored at the
//! present instead of running a burst of catch-up ticks, and the re-anchor is counted
//! (SYS_STATUS and STATUSTEXT report it).
//!
//! The waiting is done by a dedicated thread, not by the async runtime: tokio's timer has a
//! 1 ms granularity and only fires when the runtime thread, which also serves the network,
//! gets to it (p99 period error ≈ 4.9 ms measured, docs/performance.md "Pacing at
//! `--speed 1`"). The loop asks for the next tick ([`Pacer::next_tick`]); the thread sleeps
//! to the absolute deadline (`clock_nanosleep(CLOCK_MONOTONIC, TIMER_ABSTIME)` with a 1 ns
//! timer slack on Linux) and wakes the loop, which meanwhile serves the network. The control
//! tick itself stays on the runtime thread with the state machine and the link: the wake-up
//! costs one cross-thread notify (tens of µs), not a second copy of the flight state.

use std::future::Future;
use std::str::FromStr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc;
use std::time::Duration;
use tokio::sync::Notify;

/// How far behind the schedule the loop may fall before the schedule is re-anchored.
pub const MAX_LAG: Duration = Duration::from_millis(500);
/// Largest accepted speed factor.
pub const MAX_SPEED: f64 = 1000.0;
/// How long before each deadline the pacing thread stops sleeping and spins on the clock
/// (0: it sleeps to the deadline itself). Measured with `examples/pacer-jitter.rs`
/// (docs/performance.md): the kernel's absolute sleep with 1 ns slack is already within
/// tens of µs, so spinning buys little and costs a share of a core.
pub const DEFAULT_SPIN: Duration = Duration::ZERO;

/// How fast simulated time runs against the wall clock.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Speed {
    /// This many simulated seconds per wall second.
    Factor(f64),
    /// Lockstep as fast as possible.
    Max,
}

impl FromStr for Speed {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        if s.eq_ignore_ascii_case("max") {
            return Ok(Speed::Max);
        }
        match s.parse::<f64>() {
            Ok(x) if x.is_finite() && x > 0.0 && x <= MAX_SPEED => Ok(Speed::Factor(x)),
            _ => Err(format!(
                "speed {s:?}: expected a number in (0, {MAX_SPEED}] or \"max\""
            )),
        }
    }
}

/// Tick deadlines, pure: times are durations on the monotonic clock, given by the caller.
#[derive(Debug, Clone)]
pub struct Schedule {
    start: Duration,
    /// ns: deadlines are integer multiples, exact however long the run.
    period_ns: u64,
    ticks: u64,
    reanchored: u64,
}

impl Schedule {
    /// Deadlines every `period` from `start`.
    pub fn new(start: Duration, period: Duration) -> Self {
        Self {
            start,
            period_ns: u64::try_from(period.as_nanos()).unwrap_or(u64::MAX),
            ticks: 0,
            reanchored: 0,
        }
    }

    /// The deadline of the next tick, asked for at `now`: `start + k · period`, or `now` itself
    /// (re-anchoring the schedule there) when `now` is more than [`MAX_LAG`] past it.
    pub fn next(&mut self, now: Duration) -> Duration {
        self.ticks += 1;
        let since_start = Duration::from_nanos(self.period_ns.saturating_mul(self.ticks));
        let deadline = self.start.saturating_add(since_start);
        if now > deadline.saturating_add(MAX_LAG) {
            self.start = now.saturating_sub(since_start);
            self.reanchored += 1;
            return now;
        }
        deadline
    }

    /// How often the schedule was re-anchored because the loop fell behind.
    pub fn reanchored(&self) -> u64 {
        self.reanchored
    }
}

/// The wall-clock side of the loop: a pacing thread for `--speed N`, nothing for `max`.
#[derive(Debug)]
pub struct Pacer {
    paced: Option<Paced>,
}

#[derive(Debug)]
struct Paced {
    /// "Wake me at the next deadline" (one per tick; closing it ends the thread).
    request: mpsc::Sender<()>,
    /// Woken by the thread at each deadline.
    due: Arc<Notify>,
    reanchored: Arc<AtomicU64>,
}

impl Pacer {
    /// Deadlines for a control period of `period_s` simulated seconds at `speed`, from now.
    pub fn new(period_s: f64, speed: Speed) -> std::io::Result<Self> {
        Self::with_spin(period_s, speed, DEFAULT_SPIN)
    }

    /// [`Pacer::new`], spinning on the clock for the last `spin` before each deadline.
    pub fn with_spin(period_s: f64, speed: Speed, spin: Duration) -> std::io::Result<Self> {
        let Speed::Factor(x) = speed else {
            return Ok(Self { paced: None });
        };
        let schedule = Schedule::new(clock::now(), Duration::from_secs_f64(period_s / x));
        let (request, requests) = mpsc::channel();
        let due = Arc::new(Notify::new());
        let reanchored = Arc::new(AtomicU64::new(0));
        let (d, r) = (due.clone(), reanchored.clone());
        // Not joined: it ends at the first request after the pacer is dropped, and a sleep
        // at a very low speed may be long.
        std::thread::Builder::new()
            .name("heli-pacer".into())
            .spawn(move || pace(schedule, spin, &requests, &d, &r))?;
        Ok(Self {
            paced: Some(Paced {
                request,
                due,
                reanchored,
            }),
        })
    }

    /// Resolves at the next tick's deadline; `None` under `--speed max` (do not wait). Ask
    /// once per tick, right after the tick's work: the deadline is absolute, so the time the
    /// work took is not added to the period.
    pub fn next_tick(&mut self) -> Option<impl Future<Output = ()> + '_> {
        let p = self.paced.as_ref()?;
        // The thread only ends when this sender is dropped, so the send cannot fail while
        // `self` lives; if it did, the tick would never come and shutdown still works.
        let _ = p.request.send(());
        Some(p.due.notified())
    }

    /// How often the schedule was re-anchored because the loop fell behind.
    pub fn reanchored(&self) -> u64 {
        self.paced
            .as_ref()
            .map_or(0, |p| p.reanchored.load(Ordering::Relaxed))
    }
}

/// The pacing thread: for each request, sleep to the next deadline and wake the loop.
fn pace(
    mut schedule: Schedule,
    spin: Duration,
    requests: &mpsc::Receiver<()>,
    due: &Notify,
    reanchored: &AtomicU64,
) {
    clock::precise_timers();
    while requests.recv().is_ok() {
        let deadline = schedule.next(clock::now());
        reanchored.store(schedule.reanchored(), Ordering::Relaxed);
        if spin.is_zero() {
            clock::sleep_until(deadline);
        } else {
            clock::sleep_until(deadline.saturating_sub(spin));
            // Bounded: the monotonic clock reaches the deadline within `spin`.
            while clock::now() < deadline {
                std::hint::spin_loop();
            }
        }
        due.notify_one();
    }
}

/// The monotonic clock and absolute sleeps on it.
#[cfg(target_os = "linux")]
mod clock {
    use nix::time::{ClockId, ClockNanosleepFlags, clock_gettime, clock_nanosleep};
    use std::time::Duration;

    /// Since the clock's origin (boot).
    pub fn now() -> Duration {
        // CLOCK_MONOTONIC cannot fail on Linux; std's `Instant` relies on the same.
        clock_gettime(ClockId::CLOCK_MONOTONIC).map_or(Duration::ZERO, Duration::from)
    }

    /// Sleep until the clock reads `deadline` (never earlier).
    pub fn sleep_until(deadline: Duration) {
        let at = deadline.into();
        // EINTR (a signal) wakes it early: sleep again, to the same absolute deadline.
        for _ in 0..1000 {
            match clock_nanosleep(
                ClockId::CLOCK_MONOTONIC,
                ClockNanosleepFlags::TIMER_ABSTIME,
                &at,
            ) {
                Err(nix::errno::Errno::EINTR) => continue,
                _ => return,
            }
        }
    }

    /// Ask the kernel not to defer this thread's wake-ups (the default slack is 50 µs).
    pub fn precise_timers() {
        if let Err(e) = nix::sys::prctl::set_timerslack(1) {
            tracing::debug!("pacer: timer slack not set: {e}");
        }
    }
}

/// The monotonic clock and sleeps on it, portable (`std`: relative sleeps).
#[cfg(not(target_os = "linux"))]
mod clock {
    use std::sync::OnceLock;
    use std::time::{Duration, Instant};

    static ORIGIN: OnceLock<Instant> = OnceLock::new();

    pub fn now() -> Duration {
        ORIGIN.get_or_init(Instant::now).elapsed()
    }

    pub fn sleep_until(deadline: Duration) {
        std::thread::sleep(deadline.saturating_sub(now()));
    }

    pub fn precise_timers() {}
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn speeds_parse_with_clear_errors() {
        assert_eq!("1".parse::<Speed>(), Ok(Speed::Factor(1.0)));
        assert_eq!("20".parse::<Speed>(), Ok(Speed::Factor(20.0)));
        assert_eq!("MAX".parse::<Speed>(), Ok(Speed::Max));
        for bad in ["0", "-1", "nan", "inf", "1e9", "fast", ""] {
            let e = bad.parse::<Speed>().expect_err(bad);
            assert!(e.contains("max"), "{e}");
        }
    }

    #[test]
    fn deadlines_are_absolute_and_reanchor_only_on_an_overrun() {
        let ms = Duration::from_millis;
        let mut s = Schedule::new(ms(100), ms(10));
        assert_eq!(s.next(ms(100)), ms(110));
        // A late tick (within MAX_LAG) does not shift the schedule: no drift.
        assert_eq!(s.next(ms(125)), ms(120));
        assert_eq!(s.next(ms(126)), ms(130));
        assert_eq!(s.reanchored(), 0);
        // A loop that stalled for 2 s: re-anchored at the present, no burst of ticks.
        assert_eq!(s.next(ms(2130)), ms(2130));
        assert_eq!(s.reanchored(), 1);
        assert_eq!(s.next(ms(2131)), ms(2140));
        // Far along, the deadline is still start + k · period exactly.
        let mut s = Schedule::new(Duration::ZERO, ms(10));
        let last = (0..100_000).map(|_| s.next(Duration::ZERO)).last();
        assert_eq!(last, Some(Duration::from_secs(1000)));
    }

    #[tokio::test]
    async fn ticks_come_from_the_thread_never_early_and_max_has_none() {
        // 1 ms wall period (10 ms at speed 10): 20 ticks from the start cannot take less
        // than 20 ms, with or without the spin.
        for spin in [Duration::ZERO, Duration::from_micros(200)] {
            let t0 = std::time::Instant::now();
            let mut p = Pacer::with_spin(0.01, Speed::Factor(10.0), spin).unwrap();
            for _ in 0..20 {
                p.next_tick().expect("paced").await;
            }
            assert!(t0.elapsed() >= Duration::from_millis(20), "spin {spin:?}");
        }
        assert!(Pacer::new(0.01, Speed::Max).unwrap().next_tick().is_none());
    }
}
