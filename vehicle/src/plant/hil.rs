//! The plant behind a MAVLink HIL link (`heli-vehicle run --plant hil:ENDPOINT`): the
//! `heli-sim serve` process or a hardware bridge, in lockstep. Wire contract:
//! `heli_protocol::hil`; the bridge's side is in docs/hardware.md.
//!
//! One [`Plant::step`] = one HIL_ACTUATOR_CONTROLS asking the plant to step to
//! `plant time + dt`, then waiting for the WHEEL_DISTANCE with exactly that timestamp. The
//! plant's timestamps are the clock: nothing advances until that answer came. A lost
//! datagram is covered by resending the same command every [`HilConfig::retry`] (the plant
//! answers a repeat without stepping again). Failure is stated in time:
//! - no answer at all for [`HilConfig::timeout`] of wall time → [`PlantError::Dead`];
//! - answers whose timestamp does not advance for that long → [`PlantError::Stale`];
//! - only malformed samples (a bad `count`, infinite values) for that long →
//!   [`PlantError::Invalid`], naming the last problem;
//! - an axis without a reading (NaN) → [`PlantError::Dropout`] at once.
//!
//! Every failure is latched: a plant that failed once is not flown again in this run (restart
//! both ends). While latched, each call still polls the link for [`HilConfig::retry`], which
//! paces a `--speed max` loop instead of letting it spin.

use super::{AXES, Plant, PlantError, PlantMeasurement};
use heli_protocol::hil::{Encoders, HilCommand, HilSample, from_usec, to_usec};
use heli_protocol::hil_io::{HilEndpoint, HilPort};
use heli_protocol::ids;
use std::time::{Duration, Instant};

/// Default: a plant silent (or stuck) for this long is declared dead (stale).
pub const DEFAULT_TIMEOUT: Duration = Duration::from_millis(250);
/// Default: resend an unanswered command after this long.
pub const DEFAULT_RETRY: Duration = Duration::from_millis(20);
/// How long start-up waits for the plant's first answer.
pub const CONNECT_TIMEOUT: Duration = Duration::from_secs(5);

/// How to reach the plant and when to give up on it.
#[derive(Debug, Clone, PartialEq)]
pub struct HilConfig {
    /// Where the plant is.
    pub endpoint: HilEndpoint,
    /// Encoder geometry (from the profile the vehicle flies).
    pub encoders: Encoders,
    /// Dead/stale after this long without a valid answer.
    pub timeout: Duration,
    /// Resend interval.
    pub retry: Duration,
    /// Our system id.
    pub system_id: u8,
}

pub use heli_sim::serve::encoders_of;

/// A plant over a HIL link.
#[derive(Debug)]
pub struct HilPlant {
    port: HilPort,
    cfg: HilConfig,
    plant_us: u64,
    last: PlantMeasurement,
    armed: bool,
    failed: Option<PlantError>,
    resends: u64,
}

/// Counters of the link, for diagnostics and the benchmark.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HilStats {
    /// Commands sent again because the answer was late or lost.
    pub resends: u64,
}

impl HilPlant {
    /// Open the link and wait (up to [`CONNECT_TIMEOUT`]) for the plant's first sample.
    pub fn connect(cfg: HilConfig) -> anyhow::Result<Self> {
        let port = HilPort::open(&cfg.endpoint, cfg.system_id, ids::VEHICLE_COMPONENT_ID)
            .map_err(|e| anyhow::anyhow!("--plant hil:{}: {e}", cfg.endpoint))?;
        let mut p = Self {
            port,
            cfg,
            plant_us: 0,
            last: PlantMeasurement::default(),
            armed: false,
            failed: None,
            resends: 0,
        };
        let first = p.exchange(0, CONNECT_TIMEOUT).map_err(|e| {
            anyhow::anyhow!(
                "--plant hil:{}: no plant answered within {} s ({e}); is `heli-sim serve` running?",
                p.cfg.endpoint,
                CONNECT_TIMEOUT.as_secs()
            )
        })?;
        p.plant_us = first.time_usec;
        p.accept(&first)?;
        Ok(p)
    }

    /// Link counters.
    pub fn stats(&self) -> HilStats {
        HilStats {
            resends: self.resends,
        }
    }

    fn command(&self, time_usec: u64, front: f64, back: f64) -> HilCommand {
        HilCommand {
            time_usec,
            front,
            back,
            armed: self.armed,
            lockstep: true,
        }
    }

    /// Send the command for `target` µs and wait for the sample stamped `target`.
    fn exchange_cmd(
        &mut self,
        cmd: HilCommand,
        timeout: Duration,
    ) -> Result<HilSample, PlantError> {
        let io = |e: std::io::Error| PlantError::Io(e.to_string());
        let start = Instant::now();
        let deadline = start + timeout;
        let mut next_send = start;
        let mut stuck_at: Option<u64> = None;
        let mut invalid: Option<String> = None;
        loop {
            let now = Instant::now();
            if now >= deadline {
                let waited_ms = now.duration_since(start).as_millis() as u64;
                return Err(match (stuck_at, invalid) {
                    (Some(t), _) => PlantError::Stale {
                        stuck_at: from_usec(t),
                        waited_ms,
                    },
                    (None, Some(why)) => PlantError::Invalid(why),
                    (None, None) => PlantError::Dead {
                        waited_ms,
                        timeout_ms: timeout.as_millis() as u64,
                    },
                });
            }
            if now >= next_send {
                if next_send > start {
                    self.resends += 1;
                }
                self.port.send(cmd.to_message(), None).map_err(io)?;
                next_send = now + self.cfg.retry;
            }
            let wait = next_send.min(deadline).saturating_duration_since(now);
            for r in self.port.recv(wait).map_err(io)? {
                match HilSample::from_message(&r.message) {
                    Some(Ok(s)) if s.time_usec == cmd.time_usec => return Ok(s),
                    Some(Ok(s)) if s.time_usec < cmd.time_usec => stuck_at = Some(s.time_usec),
                    Some(Err(e)) => invalid = Some(e.to_string()),
                    _ => {}
                }
            }
        }
    }

    fn exchange(&mut self, target: u64, timeout: Duration) -> Result<HilSample, PlantError> {
        let cmd = self.command(target, 0.0, 0.0);
        self.exchange_cmd(cmd, timeout)
    }

    /// Take a sample as the measurement; an axis without a reading fails the plant.
    fn accept(&mut self, s: &HilSample) -> Result<(), PlantError> {
        if let Some(i) = s.position.iter().position(|p| p.is_nan()) {
            return Err(PlantError::Dropout { axis: AXES[i] });
        }
        self.last = PlantMeasurement {
            t: from_usec(s.time_usec),
            angles: self.cfg.encoders.from_wire(s.position),
            rates: s.rates,
        };
        self.plant_us = s.time_usec;
        Ok(())
    }

    fn latched(&mut self) -> Option<PlantError> {
        let e = self.failed.clone()?;
        // Poll once for `retry` so a loop on a failed plant is paced, not spinning.
        let _ = self.port.recv(self.cfg.retry);
        Some(e)
    }

    fn run(&mut self, cmd: HilCommand) -> Result<(), PlantError> {
        if let Some(e) = self.latched() {
            return Err(e);
        }
        let r = self
            .exchange_cmd(cmd, self.cfg.timeout)
            .and_then(|s| self.accept(&s));
        if let Err(e) = &r {
            self.failed = Some(e.clone());
        }
        r
    }
}

impl Plant for HilPlant {
    fn step(&mut self, front: f64, back: f64, dt: f64) -> Result<(), PlantError> {
        let cmd = self.command(self.plant_us + to_usec(dt), front, back);
        self.run(cmd)
    }

    fn hold(&mut self) -> Result<(), PlantError> {
        let cmd = self.command(self.plant_us, 0.0, 0.0);
        self.run(cmd)
    }

    fn set_armed(&mut self, armed: bool) {
        self.armed = armed;
    }

    fn measure(&mut self) -> PlantMeasurement {
        self.last
    }
}
