//! Subcommands that fly: `status`, `arm`, `disarm`, `mode`, `setpoint`, `watch`.

use std::time::Duration;

use anyhow::{Context, bail};
use heli_protocol::FlightMode;
use heli_protocol::angles::wrap_pi;
use heli_protocol::setpoint::SetpointRefusal;
use heli_protocol::telemetry::NamedValue;
use serde_json::json;

use super::describe::{vehicle_json, vehicle_line};
use super::session::{LinkOpts, Session};
use crate::model::Event;

/// Extra listening after the first heartbeat so telemetry (and other vehicles) are heard.
const SETTLE: Duration = Duration::from_millis(1500);

fn duration(what: &str, s: f64) -> anyhow::Result<Duration> {
    if !(s.is_finite() && s > 0.0 && s <= 86_400.0) {
        bail!("{what} {s}: expected seconds, more than 0 up to 86400");
    }
    Ok(Duration::from_secs_f64(s))
}

/// Print `human` or `value` as asked.
pub fn emit(opts: &LinkOpts, human: &str, value: serde_json::Value) {
    if opts.json {
        println!("{value}");
    } else {
        println!("{human}");
    }
}

/// `status`: every vehicle heard (or the one `--sysid` names).
pub async fn status(opts: &LinkOpts) -> anyhow::Result<()> {
    let mut s = Session::open(opts).await?;
    let target = s.vehicle(opts.sysid, opts.wait()?).await?;
    s.pump_until(SETTLE, |_, _| false).await?;
    let now = s.now();
    let lost = s.gcs.config().lost_after;
    let vehicles: Vec<_> = s
        .gcs
        .vehicles()
        .values()
        .filter(|v| opts.sysid.is_none_or(|_| v.system_id == target))
        .collect();
    let human: Vec<String> = vehicles
        .iter()
        .map(|v| vehicle_line(v, now, lost))
        .collect();
    let value = json!({ "vehicles": vehicles.iter().map(|v| vehicle_json(v, now, lost)).collect::<Vec<_>>() });
    emit(opts, &human.join("\n"), value);
    Ok(())
}

async fn command_result(
    opts: &LinkOpts,
    run: impl FnOnce(&mut Session, u8) -> crate::model::tx::TxId,
    done: impl FnOnce(u8) -> String,
) -> anyhow::Result<()> {
    let mut s = Session::open(opts).await?;
    let sysid = s.vehicle(opts.sysid, opts.wait()?).await?;
    let id = run(&mut s, sysid);
    let what = s
        .gcs
        .in_flight()
        .last()
        .map(|w| w.1.clone())
        .unwrap_or_default();
    s.finish(id, Duration::from_secs(30)).await?;
    emit(
        opts,
        &done(sysid),
        json!({ "sysid": sysid, "command": what, "result": "ACCEPTED" }),
    );
    Ok(())
}

/// `arm`.
pub async fn arm(opts: &LinkOpts) -> anyhow::Result<()> {
    command_result(
        opts,
        |s, id| {
            let now = s.now();
            s.gcs.arm(id, true, false, now)
        },
        |id| format!("vehicle {id}: armed"),
    )
    .await
}

/// `disarm` (`force`: in any mode).
pub async fn disarm(opts: &LinkOpts, force: bool) -> anyhow::Result<()> {
    command_result(
        opts,
        |s, id| {
            let now = s.now();
            s.gcs.arm(id, false, force, now)
        },
        |id| format!("vehicle {id}: disarmed"),
    )
    .await
}

/// The mode named `name`, or an error listing the names.
pub fn parse_mode(name: &str) -> anyhow::Result<FlightMode> {
    FlightMode::from_name(name)
        .with_context(|| format!("mode {name:?} unknown; accepted: {}", FlightMode::names()))
}

/// `mode NAME`.
pub async fn mode(opts: &LinkOpts, name: &str) -> anyhow::Result<()> {
    let m = parse_mode(name)?;
    command_result(
        opts,
        |s, id| {
            let now = s.now();
            s.gcs.set_mode(id, m, now)
        },
        |id| format!("vehicle {id}: mode {m}"),
    )
    .await
}

/// How close the vehicle's travel target and elevation reference must come, deg.
const TRAVEL_MATCH_DEG: f64 = 0.2;
const ELEVATION_MATCH_DEG: f64 = 0.5;
/// Seconds between repeats of a setpoint while waiting for it to take effect.
const SETPOINT_REPEAT: f64 = 0.25;

/// `setpoint --elevation DEG --travel DEG`: sent until the vehicle's ATTITUDE_TARGET and
/// travel target show it in use, refused on its STATUSTEXT.
pub async fn setpoint(opts: &LinkOpts, elevation_deg: f64, travel_deg: f64) -> anyhow::Result<()> {
    if !(elevation_deg.is_finite() && travel_deg.is_finite()) {
        bail!("--elevation {elevation_deg} --travel {travel_deg}: both must be finite degrees");
    }
    let mut s = Session::open(opts).await?;
    let sysid = s.vehicle(opts.sysid, opts.wait()?).await?;
    let heard = s
        .pump_until(opts.wait()?, |g, _| {
            g.vehicle(sysid)
                .is_some_and(|v| v.telemetry.mode.is_some() && v.telemetry.angles.is_some())
        })
        .await?;
    let v = s.gcs.vehicle(sysid).context("vehicle vanished")?;
    if !heard {
        bail!("vehicle {sysid}: no ATTITUDE heard; is it streaming telemetry?");
    }
    if v.mode() != Some(FlightMode::Track) {
        bail!(
            "vehicle {sysid} is in {}; setpoints are followed only in TRACK (heli-gcs mode TRACK)",
            v.mode_name()
        );
    }
    let elevation = elevation_deg.to_radians();
    // Travel travels as a wrapped yaw: the vehicle takes the equivalent nearest its travel.
    let here = v.telemetry.angles.map(|a| a[2]).unwrap_or(0.0);
    let travel = here + wrap_pi(travel_deg.to_radians() - here);
    s.take_events();
    let deadline = s.now() + opts.wait()?.as_secs_f64().max(5.0);
    let mut refusal = None;
    let mut ok = false;
    while s.now() < deadline && !ok && refusal.is_none() {
        let boot_ms = s
            .gcs
            .vehicle(sysid)
            .and_then(|v| v.telemetry.time_boot)
            .map(|t| (t * 1000.0) as u32)
            .unwrap_or(0);
        s.gcs
            .setpoint(sysid, elevation, travel_deg.to_radians(), boot_ms);
        let sent_at = s.now();
        s.pump_until(Duration::from_secs_f64(SETPOINT_REPEAT), |g, events| {
            for e in events {
                if let Event::Text(l) = e
                    && l.sysid == sysid
                    && SetpointRefusal::code_of(&l.text).is_some()
                {
                    return true;
                }
            }
            g.vehicle(sysid).is_some_and(|v| {
                let t = &v.telemetry;
                let tgt = t.value(NamedValue::TravelTarget);
                let elev_ref = t.references.map(|r| r[0]);
                v.telemetry
                    .history
                    .travel
                    .last()
                    .is_some_and(|l| l.0 > sent_at)
                    && tgt.is_some_and(|x| (x - travel).abs().to_degrees() < TRAVEL_MATCH_DEG)
                    && elev_ref
                        .is_some_and(|e| (e - elevation).abs().to_degrees() < ELEVATION_MATCH_DEG)
            })
        })
        .await?;
        for e in s.take_events() {
            if let Event::Text(l) = e
                && l.sysid == sysid
                && SetpointRefusal::code_of(&l.text).is_some()
            {
                refusal = Some(l.text);
            }
        }
        ok = s.gcs.vehicle(sysid).is_some_and(|v| {
            let t = &v.telemetry;
            t.value(NamedValue::TravelTarget)
                .is_some_and(|x| (x - travel).abs().to_degrees() < TRAVEL_MATCH_DEG)
                && t.references
                    .is_some_and(|r| (r[0] - elevation).abs().to_degrees() < ELEVATION_MATCH_DEG)
        });
    }
    if let Some(text) = refusal {
        bail!("setpoint refused by vehicle {sysid}: {text}");
    }
    if !ok {
        bail!(
            "vehicle {sysid} did not take the setpoint ε*={elevation_deg}° ψ*={travel_deg}° within the wait (its references did not reach it)"
        );
    }
    let human = format!(
        "vehicle {sysid}: setpoint in use: elevation {elevation_deg}°, travel {:.2}°",
        travel.to_degrees()
    );
    emit(
        opts,
        &human,
        json!({ "sysid": sysid, "elevation_deg": elevation_deg, "travel_deg": travel.to_degrees() }),
    );
    Ok(())
}

/// `watch --duration S`: a telemetry line per vehicle every `every` seconds, and every
/// STATUSTEXT as it arrives.
pub async fn watch(opts: &LinkOpts, seconds: f64, every: f64) -> anyhow::Result<()> {
    let total = duration("--duration", seconds)?;
    let every = duration("--every", every)?;
    let mut s = Session::open(opts).await?;
    let target = s.vehicle(opts.sysid, opts.wait()?).await?;
    let end = s.now() + total.as_secs_f64();
    let lost = s.gcs.config().lost_after;
    while s.now() < end {
        let left = Duration::from_secs_f64((end - s.now()).max(0.0));
        s.pump_until(every.min(left), |_, _| false).await?;
        let now = s.now();
        for e in s.take_events() {
            if let Event::Text(l) = e
                && opts.sysid.is_none_or(|_| l.sysid == target)
            {
                let sev = format!("{:?}", l.severity);
                let sev = sev.trim_start_matches("MAV_SEVERITY_").to_string();
                emit(
                    opts,
                    &format!("{:7.2} sys {} [{sev}] {}", now, l.sysid, l.text),
                    json!({ "t": now, "sysid": l.sysid, "severity": sev, "text": l.text }),
                );
            }
        }
        for v in s.gcs.vehicles().values() {
            if opts.sysid.is_some() && v.system_id != target {
                continue;
            }
            emit(
                opts,
                &format!("{now:7.2} {}", vehicle_line(v, now, lost)),
                json!({ "t": now, "vehicle": vehicle_json(v, now, lost) }),
            );
        }
    }
    Ok(())
}
