//! In-process pacing jitter: when does the control loop wake for each 100 Hz tick?
//!
//! All variants run **at the same time**, for `--seconds` of wall time, each on a thread of
//! its own, so that they see the same load (on a shared machine, variants measured one after
//! the other mostly measure how the load changed between them):
//! - the old wait: `tokio::time::sleep_until` to absolute deadlines on a current-thread tokio
//!   runtime like `heli-vehicle run`'s;
//! - the pacing thread ([`Pacer`]) waking such a runtime, for each `--spin` (µs before the
//!   deadline where it stops sleeping and spins);
//! - a bare thread sleeping to the same deadlines with no hand-off to a runtime (what running
//!   the control tick on the pacing thread would see).
//!
//! Prints for each the period error |Δwake − 10 ms| p50/p99/max and the drift (last wake −
//! first wake − ticks · 10 ms), then the CPU time the process used and the load average.
//!
//! Run: `cargo run --release -p heli-vehicle --example pacer-jitter -- [--seconds 20] [--spin 0,200]`

use heli_vehicle::run::pacer::{Pacer, Speed};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

const PERIOD: Duration = Duration::from_millis(10);

fn main() -> anyhow::Result<()> {
    let mut seconds = 20.0;
    let mut spins = vec![0_u64, 200];
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let v = args
            .next()
            .ok_or_else(|| anyhow::anyhow!("{a}: missing value"))?;
        match a.as_str() {
            "--seconds" => seconds = v.parse()?,
            "--spin" => spins = v.split(',').map(str::parse).collect::<Result<_, _>>()?,
            _ => anyhow::bail!("unknown argument {a} (--seconds S, --spin US,US,...)"),
        }
    }
    let n = (seconds / PERIOD.as_secs_f64()) as usize;
    let cpu = cpu_time();
    let mut runs: Vec<(String, JoinHandle<anyhow::Result<Vec<Instant>>>)> = vec![
        (
            "tokio sleep_until".into(),
            std::thread::spawn(move || on_runtime(tokio_waits(n))),
        ),
        (
            "bare thread, no hand-off".into(),
            std::thread::spawn(move || Ok(bare_waits(n))),
        ),
    ];
    for us in spins {
        runs.push((
            format!("pacer thread, spin {us} µs"),
            std::thread::spawn(move || on_runtime(pacer_waits(n, Duration::from_micros(us)))),
        ));
    }
    for (what, run) in runs {
        let wakes = run
            .join()
            .map_err(|_| anyhow::anyhow!("{what}: thread panicked"))??;
        report(&what, &wakes);
    }
    println!(
        "CPU {:.1} % of one core for all of them; load average {}",
        100.0 * (cpu_time() - cpu) / seconds,
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" "),
    );
    Ok(())
}

/// Run `f` on a current-thread runtime with I/O and time, as `heli-vehicle run` does.
fn on_runtime(
    f: impl std::future::Future<Output = anyhow::Result<Vec<Instant>>>,
) -> anyhow::Result<Vec<Instant>> {
    tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?
        .block_on(f)
}

/// The old loop's wait: absolute deadlines on tokio's timer.
async fn tokio_waits(n: usize) -> anyhow::Result<Vec<Instant>> {
    let start = tokio::time::Instant::now();
    let mut wakes = Vec::with_capacity(n);
    for k in 1..=n as u32 {
        tokio::time::sleep_until(start + PERIOD * k).await;
        wakes.push(Instant::now());
    }
    Ok(wakes)
}

/// The new loop's wait: ticks from the pacing thread.
async fn pacer_waits(n: usize, spin: Duration) -> anyhow::Result<Vec<Instant>> {
    let mut pacer = Pacer::with_spin(PERIOD.as_secs_f64(), Speed::Factor(1.0), spin)?;
    let mut wakes = Vec::with_capacity(n);
    for _ in 0..n {
        if let Some(tick) = pacer.next_tick() {
            tick.await;
        }
        wakes.push(Instant::now());
    }
    Ok(wakes)
}

/// A thread of its own sleeping to absolute deadlines (std: relative sleeps to each).
fn bare_waits(n: usize) -> Vec<Instant> {
    let start = Instant::now();
    let mut wakes = Vec::with_capacity(n);
    for k in 1..=n as u32 {
        std::thread::sleep((start + PERIOD * k).saturating_duration_since(Instant::now()));
        wakes.push(Instant::now());
    }
    wakes
}

fn report(what: &str, wakes: &[Instant]) {
    let mut err: Vec<f64> = wakes
        .windows(2)
        .map(|w| ((w[1] - w[0]).as_secs_f64() - PERIOD.as_secs_f64()).abs() * 1e3)
        .collect();
    if err.is_empty() {
        println!("{what}: fewer than 2 ticks");
        return;
    }
    err.sort_by(f64::total_cmp);
    let pct = |p: f64| err[((p / 100.0 * err.len() as f64) as usize).min(err.len() - 1)];
    let (first, last) = (wakes[0], wakes[wakes.len() - 1]);
    let drift = (last - first).as_secs_f64() - PERIOD.as_secs_f64() * (wakes.len() - 1) as f64;
    println!(
        "{what}: {} ticks, period error p50 {:.3} ms p99 {:.3} ms max {:.3} ms, drift {:+.3} ms",
        wakes.len(),
        pct(50.0),
        pct(99.0),
        err[err.len() - 1],
        drift * 1e3,
    );
}

/// This process's user + system CPU time, s (0 where /proc is absent; 100 ticks per s).
fn cpu_time() -> f64 {
    let stat = std::fs::read_to_string("/proc/self/stat").unwrap_or_default();
    // Fields after the parenthesised command name: utime is the 12th, stime the 13th.
    let rest = stat.rsplit_once(')').map_or("", |(_, r)| r);
    let f: Vec<f64> = rest
        .split_whitespace()
        .skip(11)
        .take(2)
        .filter_map(|x| x.parse().ok())
        .collect();
    f.iter().sum::<f64>() / 100.0
}
