//! The measuring tools: closed-loop runs of the paper's scenarios and their metrics.

pub mod matrix;
pub mod metrics;
pub mod montecarlo;
pub mod plot;
pub mod run;
pub mod series;
pub mod table;
pub mod trim;
pub mod tune;

pub use metrics::{Metrics, MetricsConfig};
pub use run::{RunResult, RunSpec, Sample, run};
