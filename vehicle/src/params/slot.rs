//! Where a gain parameter lives in [`Gains`]: the table's dotted path (`it2.elevation.k`,
//! `lqr.q.3`) resolved to the typed field, so a PARAM_SET writes one `f64` in place (no
//! serialisation round trip), and which controllers a change can affect, so only those are
//! rebuilt to validate it. A controller's gains are found through their spec rows
//! (control::spec), the shared sections (autopilot, reference, estimator) by name.

use crate::control::registry::{ControllerKind, Gains, visit_axes, visit_axes_mut};
use crate::control::spec::{Axis, Spec, Visit, VisitMut};

/// The number at `path` (a [`Binding::Gain`](super::table::Binding::Gain) path), or `None`
/// when there is no number there (or the optional flight-reference limits are off).
pub fn gain_value(g: &Gains, path: &str) -> Option<f64> {
    let (section, rest) = path.split_once('.')?;
    match section.parse::<ControllerKind>() {
        Ok(kind) => {
            let mut find = Find { rest, value: None };
            visit_axes(kind, g, &mut find);
            find.value
        }
        Err(_) => shared_slot(&mut g.clone(), path).copied(),
    }
}

/// Write `value` at `path`; `None` (and nothing changed) when there is no number there.
pub fn set_gain(g: &mut Gains, path: &str, value: f64) -> Option<()> {
    let (section, rest) = path.split_once('.')?;
    match section.parse::<ControllerKind>() {
        Ok(kind) => {
            let mut write = Write {
                rest,
                value,
                done: false,
            };
            visit_axes_mut(kind, g, &mut write);
            write.done.then_some(())
        }
        Err(_) => shared_slot(g, path).map(|v| *v = value),
    }
}

/// Reads the row at `axis.field` = `rest`.
struct Find<'a> {
    rest: &'a str,
    value: Option<f64>,
}

impl Visit for Find<'_> {
    fn axis<A>(&mut self, axis: Axis, a: &A, spec: &Spec<A>) {
        if let Some(r) = spec.rows.iter().find(|r| axis.path(r.field) == self.rest) {
            self.value = (r.get)(a);
        }
    }
}

/// Writes the row at `axis.field` = `rest`, where the gain exists.
struct Write<'a> {
    rest: &'a str,
    value: f64,
    done: bool,
}

impl VisitMut for Write<'_> {
    fn axis<A>(&mut self, axis: Axis, a: &mut A, spec: &Spec<A>) {
        if let Some(r) = spec.rows.iter().find(|r| axis.path(r.field) == self.rest)
            && (r.get)(a).is_some()
        {
            (r.set)(a, self.value);
            self.done = true;
        }
    }
}

/// The field at `path` in the sections every controller shares.
fn shared_slot<'a>(g: &'a mut Gains, path: &str) -> Option<&'a mut f64> {
    let parts: Vec<&str> = path.split('.').collect();
    match parts.as_slice() {
        ["autopilot", "signal_limit"] => Some(&mut g.autopilot.signal_limit),
        ["autopilot", "pitch_limit"] => Some(&mut g.autopilot.pitch_limit),
        ["autopilot", "pitch_filter_omega"] => Some(&mut g.autopilot.pitch_filter_omega),
        ["autopilot", "cos_min"] => Some(&mut g.autopilot.cos_min),
        ["autopilot", "v1_min"] => Some(&mut g.autopilot.v1_min),
        ["reference", "omega_n"] => Some(&mut g.reference.omega_n),
        ["reference", "hover", "tau"] => Some(&mut g.reference.hover.tau),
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
            set_gain(&mut g, path, 12345.5).unwrap_or_else(|| panic!("{path}"));
            assert_eq!(gain_value(&g, path), Some(12345.5), "{path}");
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
        assert!(gain_value(&Gains::default(), "it2.nope.k").is_none());
        assert!(gain_value(&Gains::default(), "lqr.q.99").is_none());
        assert!(set_gain(&mut Gains::default(), "pid.elevation.nope", 1.0).is_none());
        // A structure option that is off has no gain to write.
        assert!(gain_value(&Gains::default(), "it2.elevation.gravity_gamma").is_none());
        assert!(set_gain(&mut Gains::default(), "it2.elevation.gravity_gamma", 1.0).is_none());
    }
}
