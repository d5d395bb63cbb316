//! `heli-sim`: a deterministic simulator of the 3-DOF lab helicopter of the paper
//! (elevation ε, pitch θ, travel ψ; front and back rotors).
//!
//! The simulator knows nothing of any controller or vehicle: it takes rotor force commands,
//! integrates the model over a control period and returns what the rig's sensors would
//! report. Profiles (sensor, rotor and mechanical realism) and scenarios (the paper's tests)
//! are data files. `docs/simulator.md` documents every reading and choice.
//!
//! - [`model`]: eqs (1a)–(1c) and RK4; [`params`]: Table 1.
//! - [`profile`]: `paper` and `rig`; [`scenario`]: the paper's four tests.
//! - [`simulator`]: the stepped plant with rotors, stops, disturbances and sensors.
//! - [`serve`]: the simulator behind a MAVLink HIL link, in lockstep, with injected faults
//!   (behind `heli-sim serve`).
//! - [`replay`]: the open-loop replay of logged rotor commands behind `heli-sim replay`.

pub mod error;
pub mod model;
pub mod params;
pub mod profile;
pub mod replay;
pub mod scenario;
pub mod serve;
pub mod simulator;
mod toml_io;

pub use error::SimError;
pub use model::{Inputs, State};
pub use params::HeliParams;
pub use profile::{Profile, RotorConfig, SensorConfig, Stops};
pub use scenario::{Axis, Disturbance, DisturbanceKind, Scenario, SetStep};
pub use simulator::{Measurement, Simulator};
