//! In-process pacing jitter: when does the control loop wake for each 100 Hz tick?
//!
//! For `--seconds` of wall time each, on a current-thread tokio runtime like `heli-vehicle
//! run`'s: the old wait (`tokio::time::sleep_until` to absolute deadlines) and the pacing
//! thread ([`Pacer`]) with each `--spin` (µs before the deadline where it stops sleeping and
//! spins), and a bare thread sleeping to the same deadlines with no hand-off to the runtime
//! (what running the control tick on the pacing thread would see). Prints the period error |Δwake − 10 ms| p50/p99/max, the drift (last wake − first
//! wake − ticks · 10 ms), the CPU time the process used and the load average.
//!
//! Run: `cargo run --release -p heli-vehicle --example pacer-jitter -- [--seconds 20] [--spin 0,100,200]`

use heli_vehicle::run::pacer::{Pacer, Speed};
use std::time::{Duration, Instant};

const PERIOD: Duration = Duration::from_millis(10);

fn main() -> anyhow::Result<()> {
    let mut seconds = 20.0;
    let mut spins = vec![0_u64, 100, 200];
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
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    let n = (seconds / PERIOD.as_secs_f64()) as usize;
    rt.block_on(async {
        report("tokio sleep_until", &tokio_waits(n).await);
        let bare = std::thread::spawn(move || bare_waits(n))
            .join()
            .map_err(|_| anyhow::anyhow!("bare thread panicked"))?;
        report("bare thread, no hand-off", &bare);
        for us in spins {
            let mut pacer = Pacer::with_spin(
                PERIOD.as_secs_f64(),
                Speed::Factor(1.0),
                Duration::from_micros(us),
            )?;
            let mut wakes = Vec::with_capacity(n);
            let cpu = cpu_time();
            for _ in 0..n {
                if let Some(tick) = pacer.next_tick() {
                    tick.await;
                }
                wakes.push(Instant::now());
            }
            let used = cpu_time() - cpu;
            report(
                &format!(
                    "pacer thread, spin {us} µs (CPU {:.1} %)",
                    100.0 * used / seconds
                ),
                &wakes,
            );
        }
        Ok(())
    })
}

/// The old loop's wait: absolute deadlines on tokio's timer.
async fn tokio_waits(n: usize) -> Vec<Instant> {
    let start = tokio::time::Instant::now();
    let mut wakes = Vec::with_capacity(n);
    for k in 1..=n as u32 {
        tokio::time::sleep_until(start + PERIOD * k).await;
        wakes.push(Instant::now());
    }
    wakes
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
    err.sort_by(f64::total_cmp);
    let pct = |p: f64| err[((p / 100.0 * err.len() as f64) as usize).min(err.len() - 1)];
    let (first, last) = (wakes[0], wakes[wakes.len() - 1]);
    let drift = (last - first).as_secs_f64() - PERIOD.as_secs_f64() * (wakes.len() - 1) as f64;
    println!(
        "{what}: {} ticks, period error p50 {:.3} ms p99 {:.3} ms max {:.3} ms, drift {:+.3} ms, load average {}",
        wakes.len(),
        pct(50.0),
        pct(99.0),
        err[err.len() - 1],
        drift * 1e3,
        std::fs::read_to_string("/proc/loadavg")
            .unwrap_or_default()
            .split_whitespace()
            .take(3)
            .collect::<Vec<_>>()
            .join(" "),
    );
}

/// This process's user + system CPU time, s (0 where /proc is absent).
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
