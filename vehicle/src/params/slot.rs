//! Where a gain parameter lives in [`Gains`]: the table's dotted path (`it2.elevation.k`,
//! `lqr.q.3`) resolved to the typed field, so a PARAM_SET writes one `f64` in place (no
//! serialisation round trip), and which controllers a change can affect, so only those are
//! rebuilt to validate it.

use crate::control::adaptive::{AdaptiveAxisConfig, AdaptiveElevationConfig};
use crate::control::asmc::AsmcAxisConfig;
use crate::control::it2::It2AxisConfig;
use crate::control::pid::PidAxisConfig;
use crate::control::registry::{ControllerKind, Gains};

/// The field at `path` (a [`Binding::Gain`](super::table::Binding::Gain) path), or `None`
/// when there is no number there (or the optional flight-reference limits are off).
pub fn gain_slot<'a>(g: &'a mut Gains, path: &str) -> Option<&'a mut f64> {
    let parts: Vec<&str> = path.split('.').collect();
    match parts.as_slice() {
        ["it2", axis, field] => it2(
            pick(
                axis,
                [&mut g.it2.elevation, &mut g.it2.pitch, &mut g.it2.travel],
            )?,
            field,
        ),
        ["t1", axis, field] => it2(
            pick(
                axis,
                [&mut g.t1.elevation, &mut g.t1.pitch, &mut g.t1.travel],
            )?,
            field,
        ),
        ["pid", axis, field] => pid(
            pick(
                axis,
                [&mut g.pid.elevation, &mut g.pid.pitch, &mut g.pid.travel],
            )?,
            field,
        ),
        ["adaptive", "elevation", field] => adaptive_elevation(&mut g.adaptive.elevation, field),
        ["adaptive", axis, field] => adaptive(
            pick2(axis, [&mut g.adaptive.pitch, &mut g.adaptive.travel])?,
            field,
        ),
        ["asmc", axis, field] => asmc(
            pick(
                axis,
                [&mut g.asmc.elevation, &mut g.asmc.pitch, &mut g.asmc.travel],
            )?,
            field,
        ),
        ["lqr", "q", i] => g.lqr.q.get_mut(i.parse::<usize>().ok()?),
        ["lqr", "r", i] => g.lqr.r.get_mut(i.parse::<usize>().ok()?),
        ["lqr", "integral_limit"] => Some(&mut g.lqr.integral_limit),
        ["lqr", "pitch_limit"] => Some(&mut g.lqr.pitch_limit),
        ["autopilot", "signal_limit"] => Some(&mut g.autopilot.signal_limit),
        ["autopilot", "pitch_limit"] => Some(&mut g.autopilot.pitch_limit),
        ["autopilot", "pitch_filter_omega"] => Some(&mut g.autopilot.pitch_filter_omega),
        ["autopilot", "cos_min"] => Some(&mut g.autopilot.cos_min),
        ["autopilot", "v1_min"] => Some(&mut g.autopilot.v1_min),
        ["reference", "omega_n"] => Some(&mut g.reference.omega_n),
        ["reference", "limits", field] => {
            let l = g.reference.limits.as_mut()?;
            match *field {
                "elevation_acc" => Some(&mut l.elevation_acc),
                "elevation_jerk" => Some(&mut l.elevation_jerk),
                "travel_acc" => Some(&mut l.travel_acc),
                "travel_jerk" => Some(&mut l.travel_jerk),
                _ => None,
            }
        }
        ["estimator", "bandwidth", i] => g.estimator.bandwidth.get_mut(i.parse::<usize>().ok()?),
        _ => None,
    }
}

/// The controllers a change at `path` can affect: its own section's controller, or every
/// controller for the shared sections (autopilot, reference, estimator).
pub fn affected(path: &str) -> &'static [ControllerKind] {
    let all = &ControllerKind::ALL;
    let section = path.split('.').next().unwrap_or_default();
    section
        .parse::<ControllerKind>()
        .map_or(all, |k| &all[k.index()..=k.index()])
}

fn pick<'a, T>(axis: &str, [e, p, t]: [&'a mut T; 3]) -> Option<&'a mut T> {
    match axis {
        "elevation" => Some(e),
        "pitch" => Some(p),
        "travel" => Some(t),
        _ => None,
    }
}

fn pick2<'a, T>(axis: &str, [p, t]: [&'a mut T; 2]) -> Option<&'a mut T> {
    match axis {
        "pitch" => Some(p),
        "travel" => Some(t),
        _ => None,
    }
}

fn it2<'a>(a: &'a mut It2AxisConfig, field: &str) -> Option<&'a mut f64> {
    match field {
        "k" => Some(&mut a.k),
        "lambda" => Some(&mut a.lambda),
        "eta" => Some(&mut a.eta),
        "gamma_scale" => Some(&mut a.gamma_scale),
        "kp" => Some(&mut a.kp),
        "kd" => Some(&mut a.kd),
        "weight_limit" => Some(&mut a.weight_limit),
        "fou" => Some(&mut a.fou),
        _ => None,
    }
}

fn pid<'a>(a: &'a mut PidAxisConfig, field: &str) -> Option<&'a mut f64> {
    match field {
        "k" => Some(&mut a.k),
        "lambda" => Some(&mut a.lambda),
        "ki" => Some(&mut a.ki),
        "integral_limit" => Some(&mut a.integral_limit),
        _ => None,
    }
}

fn adaptive_elevation<'a>(a: &'a mut AdaptiveElevationConfig, field: &str) -> Option<&'a mut f64> {
    match field {
        "k" => Some(&mut a.k),
        "lambda" => Some(&mut a.lambda),
        "gamma_inertia" => Some(&mut a.gamma_inertia),
        "gamma_gravity" => Some(&mut a.gamma_gravity),
        _ => None,
    }
}

fn adaptive<'a>(a: &'a mut AdaptiveAxisConfig, field: &str) -> Option<&'a mut f64> {
    match field {
        "k" => Some(&mut a.k),
        "lambda" => Some(&mut a.lambda),
        "gamma" => Some(&mut a.gamma),
        _ => None,
    }
}

fn asmc<'a>(a: &'a mut AsmcAxisConfig, field: &str) -> Option<&'a mut f64> {
    match field {
        "k" => Some(&mut a.k),
        "lambda" => Some(&mut a.lambda),
        "k_bar" => Some(&mut a.k_bar),
        "dead_zone" => Some(&mut a.dead_zone),
        "k_max" => Some(&mut a.k_max),
        "boundary_layer" => Some(&mut a.boundary_layer),
        _ => None,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::{Binding, PARAMS};

    /// Every dotted path of `v` with its number (the test's independent view of `Gains`).
    fn numbers(v: &toml::Value, prefix: &str, out: &mut Vec<(String, f64)>) {
        let join = |k: &str| {
            if prefix.is_empty() {
                k.to_string()
            } else {
                format!("{prefix}.{k}")
            }
        };
        match v {
            toml::Value::Table(t) => t.iter().for_each(|(k, v)| numbers(v, &join(k), out)),
            toml::Value::Array(a) => a
                .iter()
                .enumerate()
                .for_each(|(i, v)| numbers(v, &join(&i.to_string()), out)),
            toml::Value::Float(f) => out.push((prefix.to_string(), *f)),
            toml::Value::Integer(i) => out.push((prefix.to_string(), *i as f64)),
            _ => {}
        }
    }

    fn flat(g: &Gains) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        numbers(&toml::Value::try_from(g).unwrap(), "", &mut out);
        out
    }

    #[test]
    fn each_table_path_is_the_field_of_that_name_and_only_that_one() {
        let base = Gains::default();
        let before = flat(&base);
        for p in PARAMS.iter() {
            let Binding::Gain(path) = &p.binding else {
                continue;
            };
            let mut g = base.clone();
            let slot = gain_slot(&mut g, path).unwrap_or_else(|| panic!("{path}"));
            *slot = 12345.5;
            let after = flat(&g);
            let changed: Vec<_> = before
                .iter()
                .zip(&after)
                .filter(|(a, b)| a.1.to_bits() != b.1.to_bits())
                .map(|(_, b)| b.clone())
                .collect();
            assert_eq!(changed, vec![(path.clone(), 12345.5)], "{}", p.name);
        }
    }

    #[test]
    fn a_change_is_validated_by_the_controllers_it_can_affect() {
        assert_eq!(affected("it2.elevation.k"), [ControllerKind::It2]);
        assert_eq!(affected("lqr.q.3"), [ControllerKind::Lqr]);
        assert_eq!(affected("autopilot.signal_limit"), ControllerKind::ALL);
        assert_eq!(affected("reference.omega_n"), ControllerKind::ALL);
        assert!(gain_slot(&mut Gains::default(), "it2.nope.k").is_none());
        assert!(gain_slot(&mut Gains::default(), "lqr.q.99").is_none());
    }
}
