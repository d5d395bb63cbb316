//! One spec row per gain: for every number a controller's law takes from its gains, the rule
//! the law needs, the range a ground station may set (PARAM) and the range the tuner searches,
//! written once, in the controller's file next to its gain struct (`PidAxisConfig::SPEC`, ...).
//! The sections every controller shares have rows of the same kind next to their structs
//! (`ReferenceConfig::SPEC` with its part `HoverConfig::SPEC`, `AutopilotConfig::SPEC`,
//! `EstimatorConfig::SPEC`), none with a search range: they are not tuned.
//!
//! Derived from the rows, never written again:
//! - the gain rows of the PARAM table (`params::table`): name `PREFIX_AXIS_SUFFIX`, dotted
//!   path `section.axis.field`, unit, range, description, in row order axis after axis
//!   (sections in `registry::Section::all` order);
//! - the field a PARAM_SET writes (`params::slot`), through the row's `get`/`set`;
//! - each controller's `validate()`, and `Gains::validate_shared` when a gains file is read or
//!   a PARAM_SET changes a shared section: every row's [`Rule`], then the [`Spec::check`] of
//!   what one row cannot say (bounds ordered, initial weights inside them, the Riccati
//!   solution, the hover estimate's bounds around 1);
//! - the tuner's free gains ([`free_gains`], [`set_free_gains`]): the rows with a search
//!   range, in row order, axis after axis, named `axis.field`.
//!
//! The three ranges nest, and a test over every row checks it: search ⊂ PARAM ⊂ rule. A row
//! may lack a PARAM (a tuner handle such as `q_ratio`, derived from other fields) or a search
//! range (a gain the tuner leaves alone). A row's `get` returns `None` where the gain does
//! not exist in this configuration (an `it2` structure option that is off): it is then not
//! checked, not searched, and reads as NaN.

use super::FreeGain;

/// What values a law accepts for one gain (besides being finite).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Rule {
    /// > 0.
    Positive,
    /// ≥ 0 (0 turns the part off: no integral, no adaptation).
    NonNegative,
    /// In [0, 1) (a footprint of uncertainty).
    Fraction,
}

impl Rule {
    /// Whether the law accepts `v`.
    pub fn admits(self, v: f64) -> bool {
        v.is_finite()
            && match self {
                Self::Positive => v > 0.0,
                Self::NonNegative => v >= 0.0,
                Self::Fraction => (0.0..1.0).contains(&v),
            }
    }

    /// The rule as a message says it.
    pub fn says(self) -> &'static str {
        match self {
            Self::Positive => "finite and > 0",
            Self::NonNegative => "finite and >= 0",
            Self::Fraction => "in [0, 1)",
        }
    }
}

/// A gain's PARAM: the name's suffix and the range a PARAM_SET may give.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Param {
    /// Last part of the MAVLink name (`K` in `PID_E_K`).
    pub suffix: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
}

/// How the tuner searches a gain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    /// The free gain's name when it is not the field's (`q.eps` for `q.0`).
    pub name: Option<&'static str>,
    /// Smallest value tried.
    pub min: f64,
    /// Largest value tried.
    pub max: f64,
    /// On a logarithmic scale.
    pub log: bool,
}

impl Search {
    /// The free gain `name` at `value`.
    pub fn free_gain(&self, name: String, value: f64) -> FreeGain {
        FreeGain {
            name,
            value,
            min: self.min,
            max: self.max,
            log: self.log,
        }
    }
}

/// One gain of an axis struct `A`.
#[derive(Debug, Clone, Copy)]
pub struct GainSpec<A> {
    /// Field name: the last part of the dotted path (`k`, `q.0`).
    pub field: &'static str,
    /// Unit as shown to users ("" when dimensionless).
    pub unit: &'static str,
    /// What the law needs.
    pub rule: Rule,
    /// One line saying what it does (the PARAM description).
    pub doc: &'static str,
    /// Its PARAM, if a ground station may set it.
    pub param: Option<Param>,
    /// Its search range, if the tuner adjusts it.
    pub search: Option<Search>,
    /// The value, `None` where this configuration has no such gain.
    pub get: fn(&A) -> Option<f64>,
    /// Write the value (a no-op where `get` gives `None`).
    pub set: fn(&mut A, f64),
}

impl<A> GainSpec<A> {
    /// A row without PARAM or search range (see [`gain!`](crate::gain) for a plain field).
    pub const fn new(
        field: &'static str,
        unit: &'static str,
        rule: Rule,
        doc: &'static str,
        get: fn(&A) -> Option<f64>,
        set: fn(&mut A, f64),
    ) -> Self {
        Self {
            field,
            unit,
            rule,
            doc,
            param: None,
            search: None,
            get,
            set,
        }
    }

    /// With a PARAM named `…_suffix` accepting [min, max].
    pub const fn param(mut self, suffix: &'static str, min: f64, max: f64) -> Self {
        self.param = Some(Param { suffix, min, max });
        self
    }

    /// Searched by the tuner over [min, max] on a log scale.
    pub const fn search(mut self, min: f64, max: f64) -> Self {
        self.search = Some(Search {
            name: None,
            min,
            max,
            log: true,
        });
        self
    }

    /// Searched by the tuner under another name than the field's.
    pub const fn search_as(mut self, name: &'static str, min: f64, max: f64) -> Self {
        self.search = Some(Search {
            name: Some(name),
            min,
            max,
            log: true,
        });
        self
    }
}

/// A row for the `f64` field `$field` (or `$field[i]`, path `field.i`) of `Self`: use it
/// inside the axis struct's `impl`.
#[macro_export]
macro_rules! gain {
    ($field:ident[$i:literal], $unit:expr, $rule:ident, $doc:expr) => {
        $crate::control::spec::GainSpec::new(
            concat!(stringify!($field), ".", $i),
            $unit,
            $crate::control::spec::Rule::$rule,
            $doc,
            |a: &Self| Some(a.$field[$i]),
            |a: &mut Self, v| a.$field[$i] = v,
        )
    };
    ($field:ident, $unit:expr, $rule:ident, $doc:expr) => {
        $crate::control::spec::GainSpec::new(
            stringify!($field),
            $unit,
            $crate::control::spec::Rule::$rule,
            $doc,
            |a: &Self| Some(a.$field),
            |a: &mut Self, v| a.$field = v,
        )
    };
}

/// The PD backbone's gain K of a decoupled controller's axis: the same PARAM and search
/// range in every controller, so that the backbone is searched alike.
#[macro_export]
macro_rules! backbone_k {
    ($doc:expr) => {
        $crate::gain!(k, "N.s/rad", Positive, $doc)
            .param("K", 0.01, 500.0)
            .search(0.1, 200.0)
    };
}

/// The PD backbone's sliding-surface slope λ (s = ė + λe), alike in every controller.
#[macro_export]
macro_rules! backbone_lambda {
    () => {
        $crate::gain!(lambda, "1/s", Positive, "sliding-surface slope lambda")
            .param("LAMBDA", 0.01, 100.0)
            .search(0.1, 50.0)
    };
}

/// The rows of one axis struct, with what rows cannot say.
#[derive(Debug, Clone, Copy)]
pub struct Spec<A: 'static> {
    /// The gains, in PARAM and tuner order.
    pub rows: &'static [GainSpec<A>],
    /// Checks across fields (run after every row's rule).
    pub check: fn(&A) -> Result<(), String>,
    /// Restores what the other fields owe the searched ones, after the tuner set them.
    pub after_search: fn(&mut A),
}

fn no_check<A>(_: &A) -> Result<(), String> {
    Ok(())
}

fn nothing<A>(_: &mut A) {}

impl<A> Spec<A> {
    /// Rows without cross-field checks or follow-ups.
    pub const fn rows(rows: &'static [GainSpec<A>]) -> Self {
        Self {
            rows,
            check: no_check,
            after_search: nothing,
        }
    }

    /// With the cross-field check `check`.
    pub const fn checked(mut self, check: fn(&A) -> Result<(), String>) -> Self {
        self.check = check;
        self
    }

    /// With `after` run after the tuner set the searched rows.
    pub const fn after_search(mut self, after: fn(&mut A)) -> Self {
        self.after_search = after;
        self
    }

    /// Every row's rule, then the cross-field check; a message names the field as
    /// `prefix` + field.
    pub fn validate(&self, a: &A, prefix: &str) -> Result<(), String> {
        for r in self.rows {
            if let Some(v) = (r.get)(a)
                && !r.rule.admits(v)
            {
                return Err(format!(
                    "{prefix}{} must be {}, got {v}",
                    r.field,
                    r.rule.says()
                ));
            }
        }
        (self.check)(a).map_err(|m| format!("{prefix}{m}"))
    }
}

/// Which axis (or part) a struct is: the letter of its PARAM names and the name of its path.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Axis {
    /// `E`, `P`, `T`; a part's own word (`HOVER`); "" for a section without axes.
    pub letter: &'static str,
    /// `elevation`, `pitch`, `travel`, a part's field (`hover`); "" for a section without axes.
    pub name: &'static str,
}

/// The elevation axis.
pub const E: Axis = Axis::new("E", "elevation");
/// The pitch axis.
pub const P: Axis = Axis::new("P", "pitch");
/// The travel axis.
pub const T: Axis = Axis::new("T", "travel");
/// A section whose gains are not per axis (`lqr`, the shared sections).
pub const WHOLE: Axis = Axis::new("", "");

impl Axis {
    /// A part of a section held in its field `name`, whose PARAM names carry `letter`
    /// (`Axis::new("HOVER", "hover")`: `REF_HOVER_TAU` is `reference.hover.tau`).
    pub const fn new(letter: &'static str, name: &'static str) -> Self {
        Self { letter, name }
    }

    /// `name.field`, or `field` without an axis.
    pub fn path(&self, field: &str) -> String {
        if self.name.is_empty() {
            field.to_string()
        } else {
            format!("{}.{field}", self.name)
        }
    }
}

/// Something that looks at each axis of a controller configuration.
pub trait Visit {
    /// One axis `a` with its spec.
    fn axis<A>(&mut self, axis: Axis, a: &A, spec: &Spec<A>);
}

/// Something that changes each axis of a controller configuration.
pub trait VisitMut {
    /// One axis `a` with its spec.
    fn axis<A>(&mut self, axis: Axis, a: &mut A, spec: &Spec<A>);
}

/// A controller configuration made of specified axes (see [`axes!`](crate::axes)).
pub trait Axes {
    /// Each axis in order (ε, θ, ψ).
    fn visit(&self, v: &mut impl Visit);
    /// Each axis in order, mutably.
    fn visit_mut(&mut self, v: &mut impl VisitMut);
}

/// `impl Axes`: `axes!(PidConfig { elevation: E => PidAxisConfig::SPEC, ... })` names each axis
/// field with its [`Axis`] and [`Spec`]; `axes!(LqrConfig => LqrConfig::SPEC)` for a controller
/// without axes. `axes!(tunable ...)` also implements [`Tunable`](super::Tunable) as the
/// searched rows, axis after axis ([`free_gains`], [`set_free_gains`]).
#[macro_export]
macro_rules! axes {
    (tunable $($rest:tt)+) => {
        $crate::axes!($($rest)+);
        impl $crate::control::Tunable for $crate::axes!(@type $($rest)+) {
            fn free_gains(&self) -> Vec<$crate::control::FreeGain> {
                $crate::control::spec::free_gains(self)
            }
            fn set_free_gains(&mut self, values: &[f64]) {
                $crate::control::spec::set_free_gains(self, values);
            }
        }
    };
    (@type $c:ty { $($_:tt)* }) => { $c };
    (@type $c:ty => $($_:tt)*) => { $c };
    ($c:ty { $($field:ident: $axis:expr => $spec:expr),+ $(,)? }) => {
        impl $crate::control::spec::Axes for $c {
            fn visit(&self, v: &mut impl $crate::control::spec::Visit) {
                $(v.axis($axis, &self.$field, &$spec);)+
            }
            fn visit_mut(&mut self, v: &mut impl $crate::control::spec::VisitMut) {
                $(v.axis($axis, &mut self.$field, &$spec);)+
            }
        }
    };
    ($c:ty => $spec:expr) => {
        impl $crate::control::spec::Axes for $c {
            fn visit(&self, v: &mut impl $crate::control::spec::Visit) {
                v.axis($crate::control::spec::WHOLE, self, &$spec);
            }
            fn visit_mut(&mut self, v: &mut impl $crate::control::spec::VisitMut) {
                v.axis($crate::control::spec::WHOLE, self, &$spec);
            }
        }
    };
}

/// Validates every axis it visits ([`Spec::validate`]) and keeps the first refusal, naming
/// the field as `axis.field`.
#[derive(Debug)]
pub struct Validate(Result<(), String>);

impl Default for Validate {
    fn default() -> Self {
        Self(Ok(()))
    }
}

impl Validate {
    /// The first refusal, if any.
    pub fn result(self) -> Result<(), String> {
        self.0
    }
}

impl Visit for Validate {
    fn axis<A>(&mut self, axis: Axis, a: &A, spec: &Spec<A>) {
        if self.0.is_ok() {
            self.0 = spec.validate(a, &axis.path(""));
        }
    }
}

/// Every axis's rows and checks; the message names the field as `axis.field`.
pub fn validate(c: &impl Axes) -> Result<(), String> {
    let mut v = Validate::default();
    c.visit(&mut v);
    v.result()
}

struct Collect(Vec<FreeGain>);

impl Visit for Collect {
    fn axis<A>(&mut self, axis: Axis, a: &A, spec: &Spec<A>) {
        for r in spec.rows {
            if let (Some(s), Some(v)) = (r.search, (r.get)(a)) {
                let name = axis.path(s.name.unwrap_or(r.field));
                self.0.push(s.free_gain(name, v));
            }
        }
    }
}

/// The tuner's free gains: every searched row present, in order, axis after axis.
pub fn free_gains(c: &impl Axes) -> Vec<FreeGain> {
    let mut v = Collect(Vec::new());
    c.visit(&mut v);
    v.0
}

struct Assign<'a>(std::slice::Iter<'a, f64>, usize);

impl VisitMut for Assign<'_> {
    fn axis<A>(&mut self, _: Axis, a: &mut A, spec: &Spec<A>) {
        for r in spec.rows {
            if r.search.is_some()
                && (r.get)(a).is_some()
                && let Some(v) = self.0.next()
            {
                (r.set)(a, *v);
                self.1 += 1;
            }
        }
        (spec.after_search)(a);
    }
}

/// Set the free gains in the order of [`free_gains`]; returns how many values it used.
pub fn set_free_gains(c: &mut impl Axes, values: &[f64]) -> usize {
    let mut v = Assign(values.iter(), 0);
    c.visit_mut(&mut v);
    v.1
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::it2::It2AxisConfig;
    use crate::control::registry::{ControllerKind, Gains, Section, tunable, visit_section};

    #[test]
    fn rules_admit_what_they_say() {
        assert!(Rule::Positive.admits(1e-9) && !Rule::Positive.admits(0.0));
        assert!(Rule::NonNegative.admits(0.0) && !Rule::NonNegative.admits(-1e-9));
        assert!(Rule::Fraction.admits(0.0) && !Rule::Fraction.admits(1.0));
        assert!(!Rule::NonNegative.admits(f64::INFINITY) && !Rule::Fraction.admits(f64::NAN));
    }

    /// Every row's ranges nest: search ⊂ PARAM ⊂ rule (a row without PARAM: search ⊂ rule),
    /// and its value obeys its rule.
    struct Nest(Vec<String>);

    impl Visit for Nest {
        fn axis<A>(&mut self, axis: Axis, a: &A, spec: &Spec<A>) {
            for r in spec.rows {
                if let Some(v) = (r.get)(a)
                    && !r.rule.admits(v)
                {
                    self.0
                        .push(format!("{} = {v} against {:?}", axis.path(r.field), r.rule));
                }
                let within_rule =
                    |lo: f64, hi: f64| lo <= hi && r.rule.admits(lo) && r.rule.admits(hi);
                if let Some(p) = r.param
                    && !within_rule(p.min, p.max)
                {
                    self.0.push(format!(
                        "{}: {p:?} outside {:?}",
                        axis.path(r.field),
                        r.rule
                    ));
                }
                if let Some(s) = r.search
                    && !(within_rule(s.min, s.max)
                        && r.param.is_none_or(|p| p.min <= s.min && s.max <= p.max))
                {
                    self.0.push(format!(
                        "{}: {s:?} outside {:?}",
                        axis.path(r.field),
                        r.param
                    ));
                }
            }
        }
    }

    #[test]
    fn every_search_range_lies_in_its_param_range_and_every_range_and_default_in_its_rule() {
        for (what, g) in [
            ("defaults", Gains::default()),
            ("paper", Gains::tuned("paper").expect("checked-in gains")),
            ("rig", Gains::tuned("rig").expect("checked-in gains")),
        ] {
            let mut n = Nest(Vec::new());
            for section in Section::all() {
                visit_section(section, &g, &mut n);
            }
            assert!(n.0.is_empty(), "{what}: {:#?}", n.0);
        }
        // The footprint the it2 tuner searches for every set at once.
        let s = crate::control::it2::FOU_SEARCH;
        let rows = It2AxisConfig::SPEC.rows;
        let fou = rows.iter().find(|r| r.field == "fou").expect("a fou row");
        let p = fou.param.expect("a FOU parameter");
        assert!(p.min <= s.min && s.min <= s.max && s.max <= p.max && fou.rule.admits(s.max));
    }

    /// The shared sections are not tuned: none of their rows is searched.
    struct Searched(Vec<&'static str>);

    impl Visit for Searched {
        fn axis<A>(&mut self, _: Axis, _: &A, spec: &Spec<A>) {
            let rows = spec.rows.iter().filter(|r| r.search.is_some());
            self.0.extend(rows.map(|r| r.field));
        }
    }

    #[test]
    fn the_shared_sections_are_not_tuned_and_their_rules_are_checked_on_load() {
        let g = Gains::default();
        let mut searched = Searched(Vec::new());
        for section in Section::SHARED {
            visit_section(section, &g, &mut searched);
        }
        assert!(searched.0.is_empty(), "{:?}", searched.0);
        for (text, says) in [
            (
                "[reference]\nomega_n = 0.0\n",
                "reference.omega_n must be finite and > 0",
            ),
            (
                "[reference.limits]\nelevation_acc = -1.0\nelevation_jerk = 1.0\ntravel_acc = 1.0\ntravel_jerk = 1.0\n",
                "reference.limits.elevation_acc must be finite and > 0",
            ),
            (
                "[reference.hover]\ntau = -1.0\n",
                "reference.hover.tau must be finite and >= 0",
            ),
            (
                "[autopilot]\npitch_limit = 0.0\n",
                "autopilot.pitch_limit must be finite and > 0",
            ),
            (
                "[autopilot]\ncos_min = 2.0\n",
                "autopilot.cos_min must be <= 1",
            ),
            (
                "[estimator]\nbandwidth = [40.0, 0.0, 40.0]\n",
                "estimator.bandwidth.1 must be finite and > 0",
            ),
        ] {
            let e = Gains::from_toml_str(text).unwrap_err();
            assert!(e.starts_with(says), "{text}: {e}");
        }
    }

    #[test]
    fn free_gains_round_trip_and_start_inside_their_ranges() {
        for profile in ["paper", "rig"] {
            for kind in ControllerKind::ALL {
                let mut g = Gains::tuned(profile).expect("checked-in gains");
                let t = tunable(kind, &mut g);
                let free = t.free_gains();
                for f in &free {
                    assert!(
                        f.min <= f.value && f.value <= f.max,
                        "{profile} {kind}: {f:?}"
                    );
                }
                let values: Vec<f64> = free
                    .iter()
                    .map(|f| (f.min * f.max).sqrt().max(0.1))
                    .collect();
                t.try_set_free_gains(&values).unwrap();
                let back: Vec<f64> = t.free_gains().iter().map(|f| f.value).collect();
                for (b, v) in back.iter().zip(&values) {
                    assert!(
                        (b - v).abs() <= 1e-12 * v.abs(),
                        "{profile} {kind}: {back:?} {values:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn validation_names_the_field_and_the_rule() {
        let mut g = Gains::default();
        g.pid.travel.lambda = f64::NAN;
        assert_eq!(
            g.pid.validate().unwrap_err(),
            "travel.lambda must be finite and > 0, got NaN"
        );
        g.asmc.pitch.dead_zone = -1.0;
        assert!(
            g.asmc
                .validate()
                .unwrap_err()
                .starts_with("pitch.dead_zone must be finite and >= 0")
        );
        g.lqr.q[3] = 0.0;
        assert!(
            g.lqr
                .validate()
                .unwrap_err()
                .starts_with("q.3 must be finite and > 0")
        );
        g.it2.travel.fou = 1.0;
        assert!(
            g.it2
                .validate()
                .unwrap_err()
                .starts_with("travel.fou must be in [0, 1)")
        );
    }
}
