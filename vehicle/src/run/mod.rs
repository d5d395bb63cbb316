//! `heli-vehicle run`: the autopilot as a MAVLink 2 vehicle over UDP.
//!
//! [`Args`] are validated once into a [`RunConfig`]; [`fly::fly`] is the control loop
//! (plant + pilot + protocol state machine at a fixed rate), paced by [`pacer`], the only
//! reader of the wall clock. Shutdown on SIGINT/SIGTERM saves the parameters, flushes the
//! log and returns normally (exit code 0).

pub(crate) mod fly;
pub mod pacer;
pub mod setup;

use crate::control::registry::ControllerKind;
use crate::link::Endpoint;
use crate::plant::hil::DEFAULT_TIMEOUT;
use pacer::Speed;
use std::path::PathBuf;

/// Arguments of `heli-vehicle run`.
#[derive(Debug, Clone, clap::Args)]
pub struct Args {
    /// Link to serve: `udpin:IP:PORT` (answer every peer that talks to us) or
    /// `udpout:IP:PORT` (push to a ground station); repeatable
    /// [default: udpin:0.0.0.0:14560 and udpout:127.0.0.1:14550]
    #[arg(long = "link", value_name = "ADDR")]
    pub links: Vec<Endpoint>,
    /// MAVLink system id of the vehicle (1–255)
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=255), value_name = "N")]
    pub sysid: u8,
    /// Controller to fly with (overrides CTRL_TYPE from the parameter file)
    #[arg(long, value_name = "C")]
    pub controller: Option<ControllerKind>,
    /// Simulator profile: a built-in name (paper, rig) or a profile TOML file
    #[arg(long, default_value = "paper", value_name = "P")]
    pub profile: String,
    /// Control rate, Hz (10–1000)
    #[arg(long, default_value_t = 100.0, value_name = "HZ")]
    pub rate: f64,
    /// Simulated seconds per wall second, or `max` for lockstep as fast as possible
    #[arg(long, default_value = "1", value_name = "X|max")]
    pub speed: Speed,
    /// Parameter file: loaded at start, written atomically on every change and at shutdown
    #[arg(long, value_name = "FILE")]
    pub params: Option<PathBuf>,
    /// MAVLink 2 signing key file: 64 hex characters (32 bytes)
    #[arg(long, value_name = "FILE")]
    pub signing_key: Option<PathBuf>,
    /// Write every frame sent and received to this .tlog file
    #[arg(long = "log", value_name = "FILE.tlog")]
    pub log: Option<PathBuf>,
    /// Seed of the simulator's sensor noise
    #[arg(long, default_value_t = 0, value_name = "N")]
    pub seed: u64,
    /// What flies: `sim` (the simulator in this process) or `hil:ENDPOINT`, a plant over a
    /// MAVLink HIL link in lockstep (`heli-sim serve` or a hardware bridge), ENDPOINT being
    /// udpout:IP:PORT, udpin:IP:PORT or serial:PATH:BAUD. --profile must name the plant's
    /// profile (its encoders, stops and limits).
    #[arg(long, default_value = "sim", value_name = "sim|hil:ENDPOINT")]
    pub plant: PlantChoice,
    /// HIL plant: declare the link dead (or the data stale) after this many ms of wall time
    /// without a valid answer (20–10000)
    #[arg(long, default_value_t = DEFAULT_TIMEOUT.as_millis() as u64, value_name = "MS", value_parser = clap::value_parser!(u64).range(20..=10000))]
    pub plant_timeout: u64,
}

/// Which plant `run` flies.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum PlantChoice {
    /// The simulator in this process.
    Sim,
    /// A plant over a HIL link.
    Hil(heli_protocol::hil_io::HilEndpoint),
}

impl std::str::FromStr for PlantChoice {
    type Err = String;

    fn from_str(s: &str) -> Result<Self, String> {
        if s == "sim" {
            return Ok(Self::Sim);
        }
        match s.strip_prefix("hil:") {
            Some(ep) => ep
                .parse()
                .map(Self::Hil)
                .map_err(|e| format!("--plant {s}: {e}")),
            None => Err(format!(
                "--plant {s:?}: expected sim or hil:ENDPOINT (hil:udpout:127.0.0.1:5760, hil:serial:/dev/ttyUSB0:921600)"
            )),
        }
    }
}

/// The validated configuration of a run.
#[derive(Debug, Clone)]
pub struct RunConfig {
    /// Sockets to serve.
    pub endpoints: Vec<Endpoint>,
    /// Our system id.
    pub system_id: u8,
    /// Controller named on the command line, if any.
    pub controller: Option<ControllerKind>,
    /// Profile name or path.
    pub profile: String,
    /// Control period, s.
    pub dt: f64,
    /// Pacing.
    pub speed: Speed,
    /// Parameter file.
    pub params: Option<PathBuf>,
    /// Signing key file.
    pub signing_key: Option<PathBuf>,
    /// Log file.
    pub log: Option<PathBuf>,
    /// Noise seed.
    pub seed: u64,
    /// What flies.
    pub plant: PlantChoice,
    /// HIL dead/stale timeout.
    pub plant_timeout: std::time::Duration,
}

/// Control rates accepted, Hz.
pub const RATE_RANGE: (f64, f64) = (10.0, 1000.0);

impl TryFrom<Args> for RunConfig {
    type Error = anyhow::Error;

    fn try_from(a: Args) -> anyhow::Result<Self> {
        if !(a.rate.is_finite() && a.rate >= RATE_RANGE.0 && a.rate <= RATE_RANGE.1) {
            anyhow::bail!(
                "--rate {}: expected a control rate from {} to {} Hz",
                a.rate,
                RATE_RANGE.0,
                RATE_RANGE.1
            );
        }
        Ok(Self {
            endpoints: if a.links.is_empty() {
                crate::link::default_endpoints()
            } else {
                a.links
            },
            system_id: a.sysid,
            controller: a.controller,
            profile: a.profile,
            dt: 1.0 / a.rate,
            speed: a.speed,
            params: a.params,
            signing_key: a.signing_key,
            log: a.log,
            seed: a.seed,
            plant: a.plant,
            plant_timeout: std::time::Duration::from_millis(a.plant_timeout),
        })
    }
}

/// `heli-vehicle run`: fly until SIGINT or SIGTERM.
pub fn run(args: Args) -> anyhow::Result<()> {
    let cfg = RunConfig::try_from(args)?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async move {
        let shutdown = setup::shutdown_signal()?;
        let summary = fly::start(cfg, shutdown).await?;
        eprintln!(
            "heli-vehicle: stopped at t = {:.2} s after {} ticks",
            summary.time, summary.ticks
        );
        Ok(())
    })
}
