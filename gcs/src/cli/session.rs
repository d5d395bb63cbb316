//! A scripted session: the pure core ([`Gcs`]) on a real link, pumped until a condition
//! holds or a deadline passes. Every wait here is bounded in time.

use std::time::{Duration, Instant};

use anyhow::{Context, anyhow, bail};
use heli_protocol::SigningKey;
use heli_protocol::endpoint::{Endpoint, GCS_PORT};

use crate::link::{self, Link};
use crate::model::tx::{Success, TxId};
use crate::model::{Event, Gcs, GcsConfig};

/// Link options shared by every subcommand.
#[derive(Debug, Clone, clap::Args)]
pub struct LinkOpts {
    /// Link: `udpin:IP:PORT` (listen; vehicles or MAVProxy push to us) or `udpout:IP:PORT`
    /// (talk to a vehicle that listens); repeatable [default: udpin:0.0.0.0:14550]
    #[arg(long = "link", value_name = "ADDR", global = true)]
    pub links: Vec<Endpoint>,
    /// System id of the vehicle to talk to [default: the first vehicle heard]
    #[arg(long, value_name = "N", global = true, value_parser = clap::value_parser!(u8).range(1..=255))]
    pub sysid: Option<u8>,
    /// Our own MAVLink system id
    #[arg(long, value_name = "N", global = true, default_value_t = 255, value_parser = clap::value_parser!(u8).range(1..=255))]
    pub gcs_sysid: u8,
    /// Our own MAVLink component id
    #[arg(long, value_name = "N", global = true, default_value_t = 190)]
    pub gcs_compid: u8,
    /// Seconds to wait for the vehicle to be heard
    #[arg(long, value_name = "S", global = true, default_value_t = 10.0)]
    pub timeout: f64,
    /// MAVLink 2 signing key file (64 hex characters): sign what we send
    #[arg(long, value_name = "FILE", global = true)]
    pub signing_key: Option<std::path::PathBuf>,
    /// Machine-readable output (JSON; one object per line for streams)
    #[arg(long, global = true)]
    pub json: bool,
}

impl LinkOpts {
    /// The endpoints, or the default udpin:0.0.0.0:14550.
    pub fn endpoints(&self) -> Vec<Endpoint> {
        if self.links.is_empty() {
            vec![Endpoint::UdpIn(([0, 0, 0, 0], GCS_PORT).into())]
        } else {
            self.links.clone()
        }
    }

    /// The core's configuration.
    pub fn config(&self) -> GcsConfig {
        GcsConfig {
            system_id: self.gcs_sysid,
            component_id: self.gcs_compid,
            ..GcsConfig::default()
        }
    }

    /// The wait for the vehicle, validated.
    pub fn wait(&self) -> anyhow::Result<Duration> {
        if !(self.timeout.is_finite() && self.timeout > 0.0 && self.timeout <= 3600.0) {
            bail!(
                "--timeout {}: expected seconds, more than 0 up to 3600",
                self.timeout
            );
        }
        Ok(Duration::from_secs_f64(self.timeout))
    }

    /// The signing key, if one was given.
    pub fn key(&self) -> anyhow::Result<Option<SigningKey>> {
        self.signing_key
            .as_deref()
            .map(|p| {
                SigningKey::from_file(p).with_context(|| format!("--signing-key {}", p.display()))
            })
            .transpose()
    }
}

/// The core on a link.
pub struct Session {
    /// The pure core.
    pub gcs: Gcs,
    link: Link,
    start: Instant,
    events: Vec<Event>,
}

impl std::fmt::Debug for Session {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Session").field("gcs", &self.gcs).finish()
    }
}

/// How often the core is ticked while waiting.
const TICK: Duration = Duration::from_millis(20);

impl Session {
    /// Open the link of `opts`.
    pub async fn open(opts: &LinkOpts) -> anyhow::Result<Session> {
        Session::open_logged(opts, None).await
    }

    /// Open the link of `opts`, writing every frame sent and every frame received and
    /// admitted to the `.tlog` file `tlog` if given (signatures stripped, key material never).
    pub async fn open_logged(
        opts: &LinkOpts,
        tlog: Option<std::path::PathBuf>,
    ) -> anyhow::Result<Session> {
        let cfg = opts.config();
        let link = link::open(
            opts.endpoints(),
            cfg.system_id,
            cfg.component_id,
            opts.key()?,
            tlog,
        )
        .await?;
        Ok(Session {
            gcs: Gcs::new(cfg, 0.0),
            link,
            start: Instant::now(),
            events: Vec::new(),
        })
    }

    /// Write the `.tlog` to disk; the records written, or an error if writing failed.
    pub async fn flush_log(&mut self) -> anyhow::Result<u64> {
        self.link.flush().await;
        let stats = self.link.stats();
        if stats.tlog_errors > 0 {
            bail!(
                "the log could not be written ({} failures)",
                stats.tlog_errors
            );
        }
        Ok(stats.tlog_records)
    }

    /// Seconds since the session started (the core's clock).
    pub fn now(&self) -> f64 {
        self.start.elapsed().as_secs_f64()
    }

    /// Run the core for at most `max`, or until `done` holds. Returns whether it held.
    pub async fn pump_until(
        &mut self,
        max: Duration,
        mut done: impl FnMut(&Gcs, &[Event]) -> bool,
    ) -> anyhow::Result<bool> {
        let deadline = Instant::now() + max;
        loop {
            let now = self.now();
            self.gcs.tick(now);
            let out = self.gcs.take_outgoing();
            link::send_all(&mut self.link, out).await;
            self.events.extend(self.gcs.take_events());
            if done(&self.gcs, &self.events) {
                return Ok(true);
            }
            let left = deadline.saturating_duration_since(Instant::now());
            if left.is_zero() {
                return Ok(false);
            }
            // Wait for the next datagram, but no longer than one tick.
            let received = self.link.recv_within(left.min(TICK)).await;
            for r in self.link.take_refused() {
                link::refused(&mut self.gcs, &r);
            }
            let now = self.now();
            for r in &received {
                link::deliver(&mut self.gcs, r, now);
            }
        }
    }

    /// ", N frames refused by signing" when there were any (the usual reason a vehicle that
    /// runs is not heard: it does not sign, or signs with another key).
    fn refused_note(&self) -> String {
        let stats = self.link.stats();
        match stats.dropped_unsigned + stats.dropped_bad_signature {
            0 => String::new(),
            n => format!(" ({n} frames refused: unsigned or signed with another key)"),
        }
    }

    /// Events seen so far, taken.
    pub fn take_events(&mut self) -> Vec<Event> {
        std::mem::take(&mut self.events)
    }

    /// Wait until vehicle `sysid` (or any vehicle) is heard; its system id.
    pub async fn vehicle(&mut self, sysid: Option<u8>, wait: Duration) -> anyhow::Result<u8> {
        let found = self
            .pump_until(wait, |g, _| match sysid {
                Some(s) => g.vehicle(s).is_some(),
                None => !g.vehicles().is_empty(),
            })
            .await?;
        if !found {
            let heard: Vec<String> = self.gcs.vehicles().keys().map(|s| s.to_string()).collect();
            return Err(match sysid {
                Some(s) if !heard.is_empty() => anyhow!(
                    "vehicle {s} not heard within {:.1} s (heard: {}); check --sysid",
                    wait.as_secs_f64(),
                    heard.join(", ")
                ),
                Some(s) => anyhow!(
                    "vehicle {s} not heard within {:.1} s{}; check --link, that the vehicle runs, and --signing-key if it signs",
                    wait.as_secs_f64(),
                    self.refused_note()
                ),
                None => anyhow!(
                    "no vehicle heard within {:.1} s{}; check --link, that the vehicle runs, and --signing-key if it signs",
                    wait.as_secs_f64(),
                    self.refused_note()
                ),
            });
        }
        match sysid {
            Some(s) => Ok(s),
            None => self
                .gcs
                .vehicles()
                .keys()
                .next()
                .copied()
                .ok_or_else(|| anyhow!("no vehicle")),
        }
    }

    /// Run the core until transaction `id` ends (its own retries bound the wait; `max` is a
    /// safety net), returning its result.
    pub async fn finish(&mut self, id: TxId, max: Duration) -> anyhow::Result<Success> {
        let is_done = |e: &Event| matches!(e, Event::Finished { id: i, .. } if *i == id);
        self.pump_until(max, |_, events| events.iter().any(is_done))
            .await?;
        let pos = self.events.iter().position(is_done);
        match pos.map(|p| self.events.remove(p)) {
            Some(Event::Finished { outcome, .. }) => outcome.map_err(anyhow::Error::from),
            _ => bail!(
                "no result within {:.1} s (the ground station gave up waiting)",
                max.as_secs_f64()
            ),
        }
    }
}
