//! `heli-gcs`: the terminal ground station of the 3-DOF helicopter, as a library under a
//! thin binary (`main.rs` calls [`main`]).
//!
//! Model and view are apart: the model knows nothing of terminals or sockets, the view
//! nothing of MAVLink, and the drivers between them are small.
//! - [`model`]: the pure core (fleet, link quality, telemetry, transactions, the parameter
//!   metadata read from the vehicle): messages and `now` in, state and messages out.
//! - [`tui`]: the interactive view (ratatui): app state, update and drawing over the model,
//!   and the thin terminal driver; [`demo`] runs it on a local simulated vehicle.
//! - [`cli`]: the command line ([`main`]) and the scriptable subcommands, each a thin runner
//!   pumping the model on the link ([`cli::session`]).
//! - [`link`]: the UDP link, `heli_protocol::link` in the ground-station role (the only module
//!   with sockets); what the ground station sends is built by `heli_protocol::station`.
//! - [`mission_file`]: our TOML mission files and QGC WPL 110, both ways.
//! - [`tlog_read`], [`series`], [`plot`]: logs read back, tabulated and drawn.
//!
//! Visibility: only what the screenshot example and the fuzz harness use is `pub`
//! ([`cli::session`], [`tui`]'s app, snapshot and view, [`mission_file`]); the rest is
//! `pub(crate)`, so the compiler reports what nothing calls.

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
