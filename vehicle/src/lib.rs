//! `heli-vehicle`: the vehicle side of the 3-DOF helicopter, as a library under a thin binary
//! (`main.rs` calls [`main`]; the command line and the measuring subcommands' printing are
//! in `cli`).
//!
//! - [`control`]: the pure control library (reference generator, decoupling autopilot, the
//!   paper's adaptive interval type-2 fuzzy controller and its baselines), with one spec row
//!   per gain and shared setting (`control::spec`: rule, unit, PARAM range, tuner range).
//! - [`params`]: the one parameter table (its gain rows derived from those spec rows), the
//!   live values, the `--params` file, and what the vehicle serves from the table (component
//!   metadata, `@PARAM/param.pck`) and generates (docs/parameters.md).
//! - [`onboard`]: the pure vehicle core, [`onboard::VehicleCore`]: one `step(inputs, now,
//!   dt)` per control period owning the protocol state machine ([`mav`]), the [`pilot`]
//!   (estimator + reference + controller), the health monitor ([`health`]) and the metrics
//!   ([`eval::metrics`]), with the one armed state and the one copy of the set-points. No
//!   sockets, clock or files: it returns the rotor command, the messages to send and
//!   requests (save the parameters, set the signing key) whose outcome the driver reports
//!   back.
//! - [`run`]: `heli-vehicle run`, the thin driver around the core (`run/fly.rs`: sockets
//!   through [`link`], the pacer, the [`plant`], the parameter file); it decides nothing the
//!   core could.
//! - [`eval`]: `evaluate`, `tune`, `montecarlo`. They have no ground station, so they fly
//!   the core's pilot path alone ([`onboard::fly_period`]) on a set-point schedule, with
//!   the same metrics accumulator as the vehicle's telemetry; the benches and the HIL
//!   lockstep test do the same ([`onboard::scheduled`]); the fuzz harness and the
//!   record-and-replay test drive the whole core. The controllers' unit tests
//!   (`control::pid::test_loop`) drive a bare controller on the exact model instead: a test
//!   of the law, with no sensors, estimator or pilot.
//! - [`plant`]: the seam to what flies: the [`plant::Plant`] trait, stepped once per control
//!   period, behind which are the in-process simulator ([`plant::SimPlant`]) or a HIL link
//!   ([`plant::hil::HilPlant`]: `heli-sim serve` or a hardware bridge, speaking the wire
//!   contract of `heli_protocol::hil`). Nothing above the seam knows which.
//! - [`link`]: the UDP MAVLink link, `heli_protocol::link` (shared with the ground station)
//!   in the vehicle role, plus the vehicle's default endpoints.
//! - [`health`]: the link's, pacer's and plant's counters as SYS_STATUS and STATUSTEXT.
//!
//! Visibility: a module is `pub` only where the benches, the integration tests, the
//! `pacer-jitter` example or the fuzz harness use it (and inside it only what they use);
//! everything else is `pub(crate)`, so the compiler reports dead code. Items kept for those
//! users say so in their docs ([`onboard::Setup::bare`]); accessors only the unit tests read
//! are `#[cfg(test)]`.

mod cli;
pub mod control;
pub mod eval;
pub(crate) mod health;
pub mod link;
pub mod mav;
pub mod onboard;
pub mod params;
pub(crate) mod pilot;
pub mod plant;
pub mod run;

pub use cli::main;
