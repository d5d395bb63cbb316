//! Where a gain parameter lives in [`Gains`]: the table's dotted path (`it2.elevation.k`,
//! `lqr.q.3`, `reference.hover.tau`) resolved through the spec rows of its section
//! (control::spec, [`Section`]) to the typed field, so a PARAM_SET writes one `f64` in place
//! (no serialisation round trip), and which controllers a change can affect, so only those
//! are rebuilt to validate it.

use crate::control::registry::{ControllerKind, Gains, Section, visit_section, visit_section_mut};
use crate::control::spec::{Axis, Spec, Visit, VisitMut};

/// The number at `path` (a [`Binding::Gain`](super::table::Binding::Gain) path), or `None`
/// when there is no number there (or the optional flight-reference limits are off).
pub fn gain_value(g: &Gains, path: &str) -> Option<f64> {
    let (section, rest) = Section::of_path(path)?;
    let mut find = Find { rest, value: None };
    visit_section(section, g, &mut find);
    find.value
}

/// Write `value` at `path`; `None` (and nothing changed) when there is no number there.
pub fn set_gain(g: &mut Gains, path: &str, value: f64) -> Option<()> {
    let (section, rest) = Section::of_path(path)?;
    let mut write = Write {
        rest,
        value,
        done: false,
    };
    visit_section_mut(section, g, &mut write);
    write.done.then_some(())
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

/// Whether `gains` may fly after a change at `path`: a shared section's rows by their rules,
/// then every controller the change can affect built (which checks its own rows).
pub fn validate_change(gains: &Gains, path: &str) -> Result<(), String> {
    let (section, _) = Section::of_path(path).ok_or_else(|| format!("no gain at {path}"))?;
    if !matches!(section, Section::Controller(_)) {
        section.validate(gains)?;
    }
    for kind in affected(section) {
        crate::control::registry::build(*kind, gains).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The controllers a change in `section` can affect: its own; every controller for the
/// autopilot's limits (built into each); none for the reference and the estimator (the
/// pilot's, not the controllers').
pub fn affected(section: Section) -> &'static [ControllerKind] {
    let all = &ControllerKind::ALL;
    match section {
        Section::Controller(k) => &all[k.index()..=k.index()],
        Section::Autopilot => all,
        Section::Reference | Section::Estimator => &[],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::it2::{GravityRegressor, GravityTerm};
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

    fn flat(g: &Gains) -> std::collections::BTreeMap<String, f64> {
        let mut out = Vec::new();
        numbers(&toml::Value::try_from(g).unwrap(), "", &mut out);
        out.into_iter().collect()
    }

    /// The numbers of `after` that differ from `before` or are new, and the paths gone.
    fn diff(g0: &Gains, g1: &Gains) -> (Vec<(String, f64)>, Vec<String>) {
        let (before, after) = (flat(g0), flat(g1));
        let changed = after
            .iter()
            .filter(|(k, v)| before.get(*k).is_none_or(|b| b.to_bits() != v.to_bits()))
            .map(|(k, v)| (k.clone(), *v))
            .collect();
        let gone = before.keys().filter(|k| !after.contains_key(*k)).cloned();
        (changed, gone.collect())
    }

    #[test]
    fn each_table_path_is_the_field_of_that_name_and_only_that_one() {
        // With and without the gravity term (its PARAM reads 0 and adds the term when set).
        let mut with_gravity = Gains::default();
        set_gain(&mut with_gravity, "it2.elevation.gravity.gamma", 2.0).expect("a PARAM row");
        for base in [Gains::default(), with_gravity] {
            for p in PARAMS.iter() {
                let Binding::Gain(path) = &p.binding else {
                    continue;
                };
                let mut g = base.clone();
                set_gain(&mut g, path, 12345.5).unwrap_or_else(|| panic!("{path}"));
                assert_eq!(gain_value(&g, path), Some(12345.5), "{path}");
                let (changed, gone) = diff(&base, &g);
                assert_eq!(changed, vec![(path.clone(), 12345.5)], "{}", p.name);
                assert!(gone.is_empty(), "{}: {gone:?}", p.name);
            }
        }
    }

    #[test]
    fn the_gravity_term_is_a_parameter_whatever_the_structure() {
        let path = "it2.elevation.gravity.gamma";
        // The paper's law (Gains::default): no term, the PARAM reads 0, the tuner has none.
        let mut g = Gains::default();
        assert_eq!(gain_value(&g, path), Some(0.0));
        assert_eq!(g.it2.elevation.gravity, None);
        // Set > 0: the cos ε term with that γ_g, one more weight on elevation.
        set_gain(&mut g, path, 0.5).expect("a PARAM row");
        let want = GravityTerm {
            regressor: GravityRegressor::Cos,
            gamma: 0.5,
        };
        assert_eq!(g.it2.elevation.gravity, Some(want));
        validate_change(&g, path).expect("flies");
        let c = crate::control::registry::build(ControllerKind::It2, &g).expect("builds");
        assert_eq!(c.weight_axes(), [26, 25, 25]);
        assert_eq!(gain_value(&g, "it2.elevation.gravity_gamma"), Some(0.5));
        // A constant regressor keeps its regressor; 0 removes the term.
        g.it2.elevation.gravity = Some(GravityTerm {
            regressor: GravityRegressor::Constant,
            gamma: 1.0,
        });
        set_gain(&mut g, path, 3.0).expect("a PARAM row");
        assert_eq!(
            g.it2.elevation.gravity.map(|t| (t.regressor, t.gamma)),
            Some((GravityRegressor::Constant, 3.0))
        );
        set_gain(&mut g, path, 0.0).expect("a PARAM row");
        assert_eq!(g.it2.elevation.gravity, None);
        assert_eq!(gain_value(&g, path), Some(0.0));
        // The checked-in gains fly it on elevation: their γ_g is what the PARAM reads.
        let paper = Gains::tuned("paper").expect("checked-in gains");
        let gamma = |k: &str| gain_value(&paper, &format!("{k}.elevation.gravity.gamma"));
        assert_eq!(gamma("it2"), paper.it2.elevation.gravity.map(|t| t.gamma));
        assert_eq!(gamma("t1"), paper.t1.elevation.gravity.map(|t| t.gamma));
        assert!(gamma("it2").is_some_and(|v| v > 0.0));
    }

    #[test]
    fn a_change_is_validated_by_the_controllers_it_can_affect() {
        let of = |path| affected(Section::of_path(path).expect("a section").0);
        assert_eq!(of("it2.elevation.k"), [ControllerKind::It2]);
        assert_eq!(of("lqr.q.3"), [ControllerKind::Lqr]);
        assert_eq!(of("autopilot.signal_limit"), ControllerKind::ALL);
        assert!(of("reference.omega_n").is_empty() && of("estimator.bandwidth.0").is_empty());
        // A shared section's change is checked by its rows' rules instead.
        let mut g = Gains::default();
        g.reference.hover.bounds.0 = 1.5;
        let e = validate_change(&g, "reference.hover.bounds.0").unwrap_err();
        assert!(e.starts_with("reference.hover.bounds must satisfy"), "{e}");
        g = Gains::default();
        g.autopilot.v1_min = 0.0;
        let e = validate_change(&g, "autopilot.v1_min").unwrap_err();
        assert_eq!(e, "autopilot.v1_min must be finite and > 0, got 0");
        assert!(validate_change(&Gains::default(), "bogus.k").is_err());
        assert!(gain_value(&Gains::default(), "it2.nope.k").is_none());
        assert!(gain_value(&Gains::default(), "lqr.q.99").is_none());
        assert!(set_gain(&mut Gains::default(), "pid.elevation.nope", 1.0).is_none());
        // A structure option that is off has no gain to write.
        assert!(gain_value(&Gains::default(), "it2.elevation.gravity_gamma").is_none());
        assert!(set_gain(&mut Gains::default(), "it2.elevation.gravity_gamma", 1.0).is_none());
    }
}
