//! `heli-sim`: a deterministic simulator of the 3-DOF lab helicopter of the paper
//! (elevation ε, pitch θ, travel ψ; front and back rotors).
//!
//! The simulator knows nothing of any controller or vehicle: it takes rotor force commands,
//! integrates the model over a control period and returns what the rig's sensors would
//! report. Profiles (sensor, rotor and mechanical realism) and scenarios (the paper's tests)
//! are data files. `docs/simulator.md` documents every reading and choice.
//!
//! - [`model`]: eqs (1a)–(1c) and RK4; `params`: Table 1 ([`HeliParams`]).
//! - `profile`: `paper` and `rig` ([`Profile`]); `scenario`: the paper's four tests
//!   ([`Scenario`]).
//! - `simulator`: the stepped plant with rotors, stops, disturbances and sensors
//!   ([`Simulator`]); `lanes`: several simulators stepped four to a vector, the same
//!   results ([`step_lanes`]).
//! - [`serve`]: the simulator behind a MAVLink HIL link, in lockstep, with injected faults
//!   (behind `heli-sim serve`).
//! - [`replay`]: the open-loop replay of logged rotor commands behind `heli-sim replay`.
//! - `cli`: the command line of `heli-sim` ([`main`]; the binary's `main.rs` only calls it).
//!
//! The modules in code font are private: their types are re-exported here, and nothing else
//! of theirs is used outside the crate.

mod cli;
mod error;
mod lanes;
pub mod model;
mod params;
mod profile;
pub mod replay;
mod scenario;
pub mod serve;
mod simulator;
mod toml_io;

pub use cli::main;
pub use error::SimError;
pub use lanes::{LANES, LaneTally, step_lanes};
pub use model::{Inputs, State};
pub use params::HeliParams;
pub use profile::{Profile, RotorConfig, SensorConfig, Stops};
pub use scenario::{Axis, Disturbance, DisturbanceKind, Scenario, SetStep};
pub use simulator::{Measurement, Simulator};
