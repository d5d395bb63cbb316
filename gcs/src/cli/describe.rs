//! Vehicle state as text lines and JSON values, for `status` and `watch`.

use serde_json::{Value, json};

use crate::model::{Connection, Vehicle};

fn deg3(v: Option<[f64; 3]>) -> Value {
    match v {
        Some(a) => json!(a.map(|x| round(x.to_degrees(), 3))),
        None => Value::Null,
    }
}

fn round(v: f64, decimals: i32) -> f64 {
    let k = 10f64.powi(decimals);
    (v * k).round() / k
}

/// A vehicle as a JSON object (angles in degrees, forces in newtons).
pub fn vehicle_json(v: &Vehicle, now: f64, lost_after: f64) -> Value {
    let t = &v.telemetry;
    let connected = matches!(v.connection(now, lost_after), Connection::Connected);
    let rates: serde_json::Map<String, Value> = v
        .link
        .rates(now)
        .into_iter()
        .map(|(id, r)| (id.to_string(), json!(round(r, 2))))
        .collect();
    json!({
        "sysid": v.system_id,
        "compid": v.component_id,
        "connected": connected,
        "heartbeat_age_s": v.link.heartbeat_age(now).map(|a| round(a, 3)),
        "mode": t.mode.map(|m| m.name()),
        "custom_mode": t.custom_mode,
        "armed": t.armed,
        "system_status": t.system_status,
        "vehicle_time_s": t.time_boot,
        "angles_deg": deg3(t.angles),
        "references_deg": deg3(t.references),
        "errors_deg": deg3(t.errors()),
        "rotor_forces_n": t.rotors.map(|r| r.map(|x| round(x, 4))),
        "inputs_n": t.inputs().map(|r| r.map(|x| round(x, 4))),
        "zeta_e": t.zetas().map(|z| z[0]),
        "zeta_c": t.zetas().map(|z| z[1]),
        "weights": t.weights_trimmed(),
        "weight_axes": t.weight_layout.map(|l| l.counts),
        "mission": t.mission.as_ref().map(|(seq, total, state)| json!({
            "current": seq, "total": total, "state": state
        })),
        "loss": round(v.link.loss(), 4),
        "received": v.link.received_total,
        "lost": v.link.lost_total,
        "refused_unsigned": v.link.refused_unsigned,
        "refused_bad_signature": v.link.refused_bad_signature,
        "rate_hz": round(v.link.total_rate(now), 2),
        "rates_hz": rates,
    })
}

fn f(v: Option<f64>, decimals: usize) -> String {
    match v {
        Some(x) => format!("{x:.decimals$}"),
        None => "-".into(),
    }
}

/// A vehicle as one telemetry line.
pub fn vehicle_line(v: &Vehicle, now: f64, lost_after: f64) -> String {
    let t = &v.telemetry;
    let a = t.angles.map(|a| a.map(f64::to_degrees));
    let r = t.references.map(|a| a.map(f64::to_degrees));
    let link = match v.connection(now, lost_after) {
        Connection::Connected => "ok".to_string(),
        Connection::Lost(age) => format!("LOST {age:.0}s"),
    };
    format!(
        "sys {} {} {} link {} loss {:.1}%{} | ε {}/{} θ {}/{} ψ {}/{} deg | F {}/{} N | ζe {} ζc {}",
        v.system_id,
        v.mode_name(),
        if t.armed { "ARMED" } else { "disarmed" },
        link,
        100.0 * v.link.loss(),
        match v.link.refused() {
            0 => String::new(),
            n => format!(" refused {n}"),
        },
        f(a.map(|a| a[0]), 2),
        f(r.map(|r| r[0]), 2),
        f(a.map(|a| a[1]), 2),
        f(r.map(|r| r[1]), 2),
        f(a.map(|a| a[2]), 1),
        f(r.map(|r| r[2]), 1),
        f(t.rotors.map(|x| x[0]), 3),
        f(t.rotors.map(|x| x[1]), 3),
        f(t.zetas().map(|z| z[0]), 4),
        f(t.zetas().map(|z| z[1]), 1),
    )
}
