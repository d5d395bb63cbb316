//! `heli-vehicle`: the vehicle side of the 3-DOF helicopter.
//!
//! - [`control`]: the pure control library (reference generator, decoupling autopilot, the
//!   paper's adaptive interval type-2 fuzzy controller and its baselines).
//! - [`plant`]: the seam to what flies; [`pilot`]: estimator + reference + controller.
//! - [`link`]: the UDP MAVLink link layer (peers, signing, `.tlog`).
//! - [`health`]: the link's, pacer's and plant's counters as SYS_STATUS and STATUSTEXT.

pub mod control;
pub mod eval;
pub mod health;
pub mod link;
pub mod mav;
pub mod params;
pub mod pilot;
pub mod plant;
pub mod run;
