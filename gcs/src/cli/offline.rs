//! Subcommands on recorded logs: `record` (live, to a .tlog), `plot` and `export`.

use std::path::Path;
use std::time::Duration;

use anyhow::{Context, bail};
use serde_json::json;

use super::flight::emit;
use super::session::{LinkOpts, Session};
use crate::{plot, series, tlog_read};

/// `record --out FILE --duration S`: every frame sent and every frame received and
/// accepted (signatures stripped, key material never), in link order, as .tlog records
/// stamped with the send or receive time.
pub async fn record(opts: &LinkOpts, out: &Path, seconds: f64) -> anyhow::Result<()> {
    if !(seconds.is_finite() && seconds > 0.0 && seconds <= 86_400.0) {
        bail!("--duration {seconds}: expected seconds, more than 0 up to 86400");
    }
    let mut s = Session::open_logged(opts, Some(out.to_owned())).await?;
    let sysid = s.vehicle(opts.sysid, opts.wait()?).await?;
    s.pump_until(Duration::from_secs_f64(seconds), |_, _| false)
        .await?;
    let frames = s
        .flush_log()
        .await
        .with_context(|| format!("cannot write {}", out.display()))?;
    emit(
        opts,
        &format!(
            "recorded {} frames sent and received ({seconds} s, vehicle {sysid} and any other heard) to {}",
            frames,
            out.display()
        ),
        json!({ "frames": frames, "file": out, "sysid": sysid }),
    );
    Ok(())
}

fn load(path: &Path, sysid: Option<u8>) -> anyhow::Result<(u8, Vec<series::Row>)> {
    let bytes = std::fs::read(path).with_context(|| format!("cannot read {}", path.display()))?;
    let frames = tlog_read::read(&bytes).with_context(|| format!("{}", path.display()))?;
    let systems = series::systems(&frames);
    let sysid = match sysid {
        Some(s) if systems.contains(&s) => s,
        Some(s) => bail!(
            "{}: no ATTITUDE from vehicle {s}; vehicles in the log: {:?}",
            path.display(),
            systems
        ),
        None => *systems
            .first()
            .with_context(|| format!("{}: no ATTITUDE from any vehicle", path.display()))?,
    };
    Ok((sysid, series::rows(&frames, sysid)))
}

/// `plot FILE.tlog --out FILE.png|svg`.
pub fn plot(opts: &LinkOpts, log: &Path, out: &Path) -> anyhow::Result<()> {
    let (sysid, rows) = load(log, opts.sysid)?;
    let source = log
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    plot::plot(&rows, sysid, &source, out)?;
    emit(
        opts,
        &format!(
            "{} samples of vehicle {sysid} plotted to {}",
            rows.len(),
            out.display()
        ),
        json!({ "sysid": sysid, "samples": rows.len(), "file": out }),
    );
    Ok(())
}

/// `export FILE.tlog --csv OUT`.
pub fn export(opts: &LinkOpts, log: &Path, out: &Path) -> anyhow::Result<()> {
    let (sysid, rows) = load(log, opts.sysid)?;
    let mut text = String::from(series::CSV_HEADER);
    text.push('\n');
    for r in &rows {
        text.push_str(&r.csv());
        text.push('\n');
    }
    std::fs::write(out, text).with_context(|| format!("cannot write {}", out.display()))?;
    emit(
        opts,
        &format!(
            "{} rows of vehicle {sysid} exported to {}",
            rows.len(),
            out.display()
        ),
        json!({ "sysid": sysid, "rows": rows.len(), "file": out }),
    );
    Ok(())
}
