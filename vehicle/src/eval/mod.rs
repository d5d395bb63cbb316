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
pub use tune::random_sequence;

/// A pool of one thread and one of two, for the tests that results do not depend on the
/// thread count.
#[cfg(test)]
fn one_and_two_threads() -> [rayon::ThreadPool; 2] {
    [1, 2].map(|n| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(n)
            .build()
            .expect("a thread pool")
    })
}
