//! `heli-gcs`: the terminal ground station of the 3-DOF helicopter, as a library under a
//! thin binary.
//!
//! - [`model`]: the pure core (fleet, link quality, telemetry, transactions).
//! - [`mission_file`]: our TOML mission files and QGC WPL 110, both ways.
//! - [`link`]: the UDP link, `heli_protocol::link` in the ground-station role (the only module
//!   with sockets).
//! - [`cli`]: the scriptable subcommands, each a thin runner over the core.
//! - [`tlog_read`], [`series`], [`plot`]: logs read back, tabulated and drawn.
//! - [`tui`]: the interactive view (ratatui); [`demo`] runs it on a local simulated vehicle.

pub mod cli;
pub(crate) mod demo;
pub(crate) mod link;
pub mod mission_file;
pub(crate) mod model;
pub(crate) mod plot;
pub(crate) mod series;
pub(crate) mod tlog_read;
pub mod tui;

pub use cli::main;
