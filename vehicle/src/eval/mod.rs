//! The measuring tools: closed-loop runs of the paper's scenarios and their metrics.

pub(crate) mod matrix;
pub(crate) mod metrics;
pub(crate) mod montecarlo;
pub(crate) mod plot;
pub mod run;
pub(crate) mod series;
pub(crate) mod table;
pub(crate) mod trim;
pub(crate) mod tune;

pub use metrics::{Metrics, MetricsConfig};
pub use run::{RunResult, RunSpec, Sample, run};
