//! Fuzzing entry points of the project, shared by the cargo-fuzz targets in `fuzz/` (nightly,
//! libFuzzer) and the bounded, seeded runs that `cargo test` executes on the pinned stable
//! toolchain (`tests/bounded.rs`).
//!
//! Each entry point takes arbitrary bytes, drives one real input path of the vehicle or the
//! ground station with them, and panics only when an invariant breaks (a crash is a bug):
//! - [`datagram`]: bytes → the vehicle's link parse (`LinkCore::on_datagram`) → the protocol
//!   state machine (`ProtocolMachine::handle`/`tick`) → the link's send planning;
//! - [`params_protocol`] and [`mission_protocol`]: structure-aware, well-framed messages of
//!   the parameter and mission protocols (any field values) straight into the state machine;
//! - [`params_file`]: the vehicle's `--params` file loader and start-up path;
//! - [`mission_file`]: the ground station's mission TOML and QGC WPL loaders.
//!
//! [`seeds`] writes the starting corpus from real frames.

pub mod files;
pub mod input;
pub mod rig;
pub mod seeds;

pub use files::{mission_file, params_file};
pub use rig::{datagram, mission_protocol, params_protocol};
