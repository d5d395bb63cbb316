//! `heli-gcs demo`: the one-command main job. Starts `heli-vehicle run` with its embedded
//! simulator, pushing to our loopback port, opens the live view on it, and stops the vehicle
//! again when the view ends — on quit, on error, on SIGTERM/SIGHUP and on panic (the guard
//! below is dropped while unwinding).
//!
//! The vehicle binary is `$HELI_VEHICLE_BIN`, or `heli-vehicle` next to this executable
//! (where `cargo build` puts both).

use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{Context, bail};
use heli_protocol::endpoint::Endpoint;
use nix::sys::signal::{Signal, kill};
use nix::unistd::Pid;

use crate::cli::session::LinkOpts;

/// Options of `demo`.
#[derive(Debug, Clone, clap::Args)]
pub struct DemoArgs {
    /// Simulated seconds per wall second for the vehicle
    #[arg(long, default_value = "1")]
    pub speed: String,
    /// The vehicle's system id
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u8).range(1..=254))]
    pub vehicle_sysid: u8,
    /// Extra arguments for `heli-vehicle run` (e.g. --vehicle-arg=--controller --vehicle-arg=pid)
    #[arg(long = "vehicle-arg", value_name = "ARG", allow_hyphen_values = true)]
    pub vehicle_args: Vec<String>,
}

/// Where the vehicle binary is.
pub fn vehicle_binary() -> anyhow::Result<PathBuf> {
    if let Some(p) = std::env::var_os("HELI_VEHICLE_BIN") {
        let p = PathBuf::from(p);
        if !p.is_file() {
            bail!("HELI_VEHICLE_BIN={} is not a file", p.display());
        }
        return Ok(p);
    }
    let exe = std::env::current_exe().context("cannot find our own executable")?;
    let p = exe.with_file_name("heli-vehicle");
    if !p.is_file() {
        bail!(
            "{} not found; build both binaries (cargo build --release --bins) or set HELI_VEHICLE_BIN",
            p.display()
        );
    }
    Ok(p)
}

/// The vehicle process; stopped (SIGTERM, then SIGKILL after 5 s) when dropped.
#[derive(Debug)]
pub struct VehicleProcess {
    child: Child,
    /// Its stdout/stderr file.
    pub log: PathBuf,
}

impl VehicleProcess {
    /// Whether it has exited, and how.
    pub fn exited(&mut self) -> Option<String> {
        match self.child.try_wait() {
            Ok(Some(status)) => Some(format!(
                "heli-vehicle exited ({status}); its output is in {}",
                self.log.display()
            )),
            Ok(None) => None,
            Err(e) => Some(format!("cannot watch heli-vehicle: {e}")),
        }
    }

    fn stop(&mut self) {
        if self.child.try_wait().ok().flatten().is_some() {
            return;
        }
        // SIGTERM lets it save parameters and flush its log; SIGKILL if it does not go.
        if let Ok(pid) = i32::try_from(self.child.id()) {
            let _ = kill(Pid::from_raw(pid), Signal::SIGTERM);
        }
        let deadline = Instant::now() + Duration::from_secs(5);
        while Instant::now() < deadline {
            if self.child.try_wait().ok().flatten().is_some() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for VehicleProcess {
    fn drop(&mut self) {
        self.stop();
    }
}

/// Start the vehicle pushing to `port` on loopback.
pub fn start_vehicle(args: &DemoArgs, port: u16) -> anyhow::Result<VehicleProcess> {
    let bin = vehicle_binary()?;
    let log =
        std::env::temp_dir().join(format!("heli-gcs-demo-vehicle-{}.log", std::process::id()));
    let out =
        std::fs::File::create(&log).with_context(|| format!("cannot create {}", log.display()))?;
    let err = out.try_clone()?;
    let child = Command::new(&bin)
        .arg("run")
        .arg("--link")
        .arg(format!("udpout:127.0.0.1:{port}"))
        .arg("--speed")
        .arg(&args.speed)
        .arg("--sysid")
        .arg(args.vehicle_sysid.to_string())
        .args(&args.vehicle_args)
        .stdin(Stdio::null())
        .stdout(out)
        .stderr(err)
        .spawn()
        .with_context(|| format!("cannot start {}", bin.display()))?;
    Ok(VehicleProcess { child, log })
}

/// `heli-gcs demo`.
pub fn run(opts: &LinkOpts, args: &DemoArgs) -> anyhow::Result<()> {
    let mut opts = opts.clone();
    if opts.links.is_empty() {
        // Our own free loopback port: the demo never clashes with a ground station on 14550.
        opts.links = vec![Endpoint::UdpIn(([127, 0, 0, 1], 0).into())];
    }
    if !matches!(opts.links.first(), Some(Endpoint::UdpIn(_))) {
        bail!("demo needs a udpin link first (the vehicle pushes to it)");
    }
    // Filled once the link is bound; dropped (vehicle stopped) on every way out of here.
    let vehicle = std::cell::RefCell::new(None::<VehicleProcess>);
    let result = crate::tui::interactive(
        &opts,
        || {
            vehicle
                .borrow_mut()
                .as_mut()
                .and_then(VehicleProcess::exited)
        },
        |link| {
            let port = link
                .local_addrs()
                .first()
                .map(|a| a.port())
                .context("the link has no local port")?;
            *vehicle.borrow_mut() = Some(start_vehicle(args, port)?);
            Ok(())
        },
    );
    let log = vehicle.borrow().as_ref().map(|v| v.log.clone());
    drop(vehicle.into_inner());
    if let Some(log) = log {
        eprintln!(
            "heli-gcs demo: vehicle stopped; its output is in {}",
            log.display()
        );
    }
    result
}
