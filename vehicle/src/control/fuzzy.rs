//! Interval type-2 fuzzy logic: membership functions with a footprint of uncertainty,
//! product-t-norm firing intervals and the normalised regressor of eqs (9)–(11).
//!
//! Each input (e and ė) has five sets on the paper's centres (Section 4.1). A set's upper
//! membership function is a triangle with its feet on the neighbouring centres; its lower
//! membership function has the same apex with feet pulled in by the footprint width `fou`
//! (0 = no footprint = a type-1 set). The outermost sets are shoulders. Rules combine one
//! set of each input; the 25 rules map to output levels through the rule table, and the
//! regressor Φ̂ sums the normalised firing of the rules of each level.

use serde::{Deserialize, Serialize};

/// Number of sets per input.
pub const SETS: usize = 5;

/// How the 5 × 5 rules map to consequents (weights).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RuleTable {
    /// Seven output levels NL…PL: rule (i, j) → level clamp(i + j − 1, 0, 6), the usual
    /// diagonal table of a PD-type fuzzy controller; one weight per level (Table 2's seven Γ).
    Diagonal,
    /// One weight per rule (25); rule (i, j) uses the adaptation gain of level
    /// clamp(i + j − 1, 0, 6).
    Full,
}

impl RuleTable {
    /// Number of consequent weights.
    pub fn outputs(self) -> usize {
        match self {
            RuleTable::Diagonal => 7,
            RuleTable::Full => SETS * SETS,
        }
    }

    /// Output level (0..7) of rule (i, j).
    pub fn level(i: usize, j: usize) -> usize {
        (i + j).saturating_sub(1).min(6)
    }

    /// Index of the weight rule (i, j) feeds.
    pub fn index(self, i: usize, j: usize) -> usize {
        match self {
            RuleTable::Diagonal => Self::level(i, j),
            RuleTable::Full => i * SETS + j,
        }
    }
}

/// Five interval type-2 sets on one input.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputSets {
    /// Apexes of the five sets, strictly increasing (input units).
    pub centres: [f64; SETS],
    /// Footprint of uncertainty in [0, 1): how far the lower MF's feet are pulled in
    /// towards the apex, as a fraction of the distance to the neighbouring centre.
    pub fou: f64,
}

impl InputSets {
    /// Check the centres increase strictly and the footprint is in [0, 1).
    pub fn validate(&self) -> Result<(), String> {
        if !self.centres.iter().all(|c| c.is_finite()) {
            return Err(format!(
                "membership centres must be finite, got {:?}",
                self.centres
            ));
        }
        if self.centres.windows(2).any(|w| w[0] >= w[1]) {
            return Err(format!(
                "membership centres must increase strictly, got {:?}",
                self.centres
            ));
        }
        if !(0.0..1.0).contains(&self.fou) {
            return Err(format!("footprint fou must be in [0, 1), got {}", self.fou));
        }
        Ok(())
    }

    /// Lower and upper membership grades of `x` in each of the five sets.
    pub fn grades(&self, x: f64) -> ([f64; SETS], [f64; SETS]) {
        let mut lower = [0.0; SETS];
        let mut upper = [0.0; SETS];
        for i in 0..SETS {
            (lower[i], upper[i]) = self.grade(i, x);
        }
        (lower, upper)
    }

    /// Lower and upper grade of `x` in set `i`.
    fn grade(&self, i: usize, x: f64) -> (f64, f64) {
        let (lower, upper) = self.shapes(i);
        (lower.grade(x), upper.grade(x))
    }

    /// The lower and upper MF of set `i`: the apex on its centre, the upper MF's feet on
    /// the neighbouring centres, the lower MF's pulled in by the footprint.
    fn shapes(&self, i: usize) -> (Triangle, Triangle) {
        let c = &self.centres;
        let (lo_u, lo_l) = if i == 0 {
            (f64::NEG_INFINITY, f64::NEG_INFINITY)
        } else {
            let d = c[i] - c[i - 1];
            (c[i - 1], c[i] - (1.0 - self.fou) * d)
        };
        let (hi_u, hi_l) = if i == SETS - 1 {
            (f64::INFINITY, f64::INFINITY)
        } else {
            let d = c[i + 1] - c[i];
            (c[i + 1], c[i] + (1.0 - self.fou) * d)
        };
        (
            Triangle::new(lo_l, c[i], hi_l),
            Triangle::new(lo_u, c[i], hi_u),
        )
    }
}

/// The consequents a sparse regressor can make non-zero: at most the 2 × 2 firing rules
/// (fewer when rules share a consequent), as a set of indices below [`Active::CAPACITY`]
/// (one bit each: a single register, where an array with a length was built in memory by
/// stores at a moving index and then copied out, which stalls the load that reads it back).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Active {
    mask: u32,
}

// Every consequent index of either rule table fits.
const _: () = assert!(SETS * SETS <= Active::CAPACITY);

impl Active {
    /// Indices an [`Active`] can hold (the 25 rules of [`RuleTable::Full`] fit).
    pub const CAPACITY: usize = 32;

    /// Add consequent `k` (< [`Active::CAPACITY`]); a repeat changes nothing.
    fn push(&mut self, k: usize) {
        debug_assert!(k < Self::CAPACITY);
        self.mask |= 1 << k;
    }

    /// The indices, ascending.
    pub fn indices(&self) -> impl Iterator<Item = usize> + use<> {
        let mut m = self.mask;
        std::iter::from_fn(move || {
            (m != 0).then(|| {
                let k = m.trailing_zeros() as usize;
                m &= m - 1;
                k
            })
        })
    }
}

/// A triangle with feet `a`, `c` and apex `b` (an infinite foot makes a shoulder), its
/// slopes' denominators computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Triangle {
    a: f64,
    b: f64,
    c: f64,
    /// b − a.
    rise: f64,
    /// c − b.
    fall: f64,
}

impl Triangle {
    fn new(a: f64, b: f64, c: f64) -> Self {
        Self {
            a,
            b,
            c,
            rise: b - a,
            fall: c - b,
        }
    }

    /// The grade of `x`.
    #[inline]
    fn grade(&self, x: f64) -> f64 {
        if x <= self.b {
            if self.a.is_infinite() {
                1.0
            } else {
                ((x - self.a) / self.rise).clamp(0.0, 1.0)
            }
        } else if self.c.is_infinite() {
            1.0
        } else {
            ((self.c - x) / self.fall).clamp(0.0, 1.0)
        }
    }
}

/// A [`Triangle`] graded with its slopes' reciprocals, computed once: (x − a) · 1/(b − a)
/// instead of (x − a) / (b − a), a multiplication for a division (equal to [`Triangle::grade`]
/// to rounding: property-tested through the sparse regressor against the dense one).
#[derive(Debug, Clone, Copy, PartialEq)]
struct FastTriangle {
    a: f64,
    b: f64,
    c: f64,
    /// 1 / (b − a).
    rise_inv: f64,
    /// 1 / (c − b).
    fall_inv: f64,
}

impl FastTriangle {
    fn new(t: &Triangle) -> Self {
        Self {
            a: t.a,
            b: t.b,
            c: t.c,
            rise_inv: 1.0 / t.rise,
            fall_inv: 1.0 / t.fall,
        }
    }

    /// The grade of `x` (as [`Triangle::grade`]).
    #[inline]
    fn grade(&self, x: f64) -> f64 {
        if x <= self.b {
            if self.a.is_infinite() {
                1.0
            } else {
                ((x - self.a) * self.rise_inv).clamp(0.0, 1.0)
            }
        } else if self.c.is_infinite() {
            1.0
        } else {
            ((self.c - x) * self.fall_inv).clamp(0.0, 1.0)
        }
    }
}

/// The five sets of an [`InputSets`] with every foot and slope computed once: (lower, upper)
/// MF.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Shapes {
    inner: [f64; SETS - 2],
    sets: [(FastTriangle, FastTriangle); SETS],
}

impl Shapes {
    fn new(s: &InputSets) -> Self {
        let c = &s.centres;
        Self {
            inner: [c[1], c[2], c[3]],
            sets: std::array::from_fn(|i| {
                let (lower, upper) = s.shapes(i);
                (FastTriangle::new(&lower), FastTriangle::new(&upper))
            }),
        }
    }

    /// The two sets that can be non-zero at `x`: the index `k` of the first and the
    /// (lower, upper) grades of sets `k` and `k + 1`. Every foot of set i lies on or inside
    /// the neighbouring centres, so for c_k ≤ x ≤ c_{k+1} all other sets are zero; left of c_0
    /// (right of c_4) the pair is (0, 1) ((3, 4)), the inner one then being zero. `None` for
    /// NaN.
    #[inline(always)]
    fn bracket(&self, x: f64) -> Option<(usize, [(f64, f64); 2])> {
        if x.is_nan() {
            return None;
        }
        let k = self.inner.iter().filter(|&&c| c <= x).count();
        let g = |(l, u): &(FastTriangle, FastTriangle)| (l.grade(x), u.grade(x));
        Some((k, [g(&self.sets[k]), g(&self.sets[k + 1])]))
    }
}

/// The sparse regressor of a [`FuzzySystem`], its sets' feet and slopes computed once (what
/// a controller keeps; bit-identical to [`FuzzySystem::regressor`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SparseRegressor {
    error: Shapes,
    rate: Shapes,
    rules: RuleTable,
}

impl SparseRegressor {
    /// Precompute `f`'s sets.
    pub fn new(f: &FuzzySystem) -> Self {
        Self {
            error: Shapes::new(&f.error),
            rate: Shapes::new(&f.rate),
            rules: f.rules,
        }
    }

    /// [`FuzzySystem::regressor`], also returning which entries of `out` can be
    /// non-zero: at most four, ascending. Every other entry is written as zero. `None` (and
    /// `out` untouched) for a NaN input.
    pub fn regressor_active(&self, e: f64, de: f64, out: &mut [f64]) -> Option<Active> {
        self.regressor_over(e, de, out, None)
    }

    /// [`SparseRegressor::regressor_active`] into an `out` whose only non-zero entries are
    /// those of `support` (the previous call's active set, when the caller knows it): only
    /// those are zeroed, not every entry. `None`: every entry is zeroed.
    #[inline(always)]
    pub fn regressor_over(
        &self,
        e: f64,
        de: f64,
        out: &mut [f64],
        support: Option<&Active>,
    ) -> Option<Active> {
        let ((ke, ge), (kr, gr)) = (self.error.bracket(e)?, self.rate.bracket(de)?);
        let su = (ge[0].1 + ge[1].1) * (gr[0].1 + gr[1].1);
        let sl = (ge[0].0 + ge[1].0) * (gr[0].0 + gr[1].0);
        let iu = 0.5 / su;
        let il = if sl > 0.0 { 0.5 / sl } else { 0.0 };
        match support {
            Some(previous) => previous.indices().for_each(|k| out[k] = 0.0),
            None => out.iter_mut().for_each(|o| *o = 0.0),
        }
        let mut active = Active::default();
        for (a, &(el, eu)) in ge.iter().enumerate() {
            for (b, &(rl, ru)) in gr.iter().enumerate() {
                let pu = eu * ru * iu;
                let pl = if sl > 0.0 { el * rl * il } else { pu };
                let k = self.rules.index(ke + a, kr + b);
                out[k] += pu + pl;
                active.push(k);
            }
        }
        Some(active)
    }
}

/// The antecedent part of a two-input IT2 fuzzy system (fuzzifier, rule base, reducer).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FuzzySystem {
    /// Sets on the error e.
    pub error: InputSets,
    /// Sets on the error rate ė.
    pub rate: InputSets,
    /// Rule-to-consequent mapping.
    pub rules: RuleTable,
}

/// Firing intervals [f_l, f_u] of the 25 rules, row-major (error set, rate set).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Firing {
    /// Lower firing strengths f_l^i.
    pub lower: [f64; SETS * SETS],
    /// Upper firing strengths f_r^i (the paper's "right" firing).
    pub upper: [f64; SETS * SETS],
}

impl FuzzySystem {
    /// Validate both inputs' sets.
    pub fn validate(&self) -> Result<(), String> {
        self.error
            .validate()
            .map_err(|m| format!("error sets: {m}"))?;
        self.rate.validate().map_err(|m| format!("rate sets: {m}"))
    }

    /// Firing intervals by the product t-norm.
    pub fn firing(&self, e: f64, de: f64) -> Firing {
        let (el, eu) = self.error.grades(e);
        let (rl, ru) = self.rate.grades(de);
        let mut f = Firing {
            lower: [0.0; SETS * SETS],
            upper: [0.0; SETS * SETS],
        };
        for i in 0..SETS {
            for j in 0..SETS {
                f.lower[i * SETS + j] = el[i] * rl[j];
                f.upper[i * SETS + j] = eu[i] * ru[j];
            }
        }
        f
    }

    /// The regressor Φ̂ = (Φ̂_l + Φ̂_r) / 2 of eqs (9)–(11), summed into consequents by the
    /// rule table. Written into `out` (length [`RuleTable::outputs`]); Σ Φ̂ = 1, Φ̂ ≥ 0.
    ///
    /// Where no lower MF fires (a footprint wide enough to leave gaps), Φ̂_l is taken equal
    /// to Φ̂_r so the regressor stays defined.
    ///
    /// Sparse: only the two sets per input that can be non-zero are graded, so only the 2 × 2
    /// rules that can fire are visited, and the normalisers use Σᵢⱼ aᵢbⱼ = (Σᵢ aᵢ)(Σⱼ bⱼ). Equal
    /// to the dense evaluation over all 25 rules to rounding (property-tested); NaN inputs
    /// take the dense path (and give NaN).
    pub fn regressor(&self, e: f64, de: f64, out: &mut [f64]) {
        if SparseRegressor::new(self)
            .regressor_active(e, de, out)
            .is_none()
        {
            self.regressor_dense(e, de, out);
        }
    }

    /// [`FuzzySystem::regressor`] evaluated over all 25 rules (eqs 9–11 as written).
    pub fn regressor_dense(&self, e: f64, de: f64, out: &mut [f64]) {
        let f = self.firing(e, de);
        let su: f64 = f.upper.iter().sum();
        let sl: f64 = f.lower.iter().sum();
        out.iter_mut().for_each(|o| *o = 0.0);
        for i in 0..SETS {
            for j in 0..SETS {
                let k = i * SETS + j;
                let phi_u = f.upper[k] / su;
                let phi_l = if sl > 0.0 { f.lower[k] / sl } else { phi_u };
                out[self.rules.index(i, j)] += 0.5 * (phi_l + phi_u);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn system(fou: f64, rules: RuleTable) -> FuzzySystem {
        FuzzySystem {
            error: InputSets {
                centres: [-1e-2, -5e-3, 0.0, 5e-3, 1e-2],
                fou,
            },
            rate: InputSets {
                centres: [-2.0, -0.5, 0.0, 0.5, 2.0],
                fou,
            },
            rules,
        }
    }

    #[test]
    fn grades_at_centres_are_one_and_partition_upper() {
        let s = system(0.3, RuleTable::Diagonal);
        for (k, &c) in s.rate.centres.iter().enumerate() {
            let (l, u) = s.rate.grades(c);
            assert_eq!(u[k], 1.0);
            assert_eq!(l[k], 1.0);
        }
        // Upper triangles with feet on the neighbours sum to one everywhere.
        for x in [-3.0, -1.0, -0.2, 0.1, 0.7, 5.0] {
            let (_, u) = s.rate.grades(x);
            assert!((u.iter().sum::<f64>() - 1.0).abs() < 1e-12, "x={x}");
        }
    }

    #[test]
    fn zero_footprint_is_type_1() {
        let s = system(0.0, RuleTable::Full);
        for (e, de) in [(0.003, -0.2), (-0.02, 1.0), (0.0, 0.0)] {
            let f = s.firing(e, de);
            assert_eq!(f.lower, f.upper);
        }
    }

    /// A type-1 fuzzy system written independently: triangles on the same centres, product
    /// t-norm, normalised firing f / Σf summed per diagonal level.
    fn type1_regressor(e: f64, de: f64) -> [f64; 7] {
        fn tri(x: f64, c: &[f64; 5], i: usize) -> f64 {
            if (i == 0 && x <= c[0]) || (i == 4 && x >= c[4]) {
                return 1.0;
            }
            let left = if i > 0 && x >= c[i - 1] && x <= c[i] {
                (x - c[i - 1]) / (c[i] - c[i - 1])
            } else {
                0.0
            };
            let right = if i < 4 && x >= c[i] && x <= c[i + 1] {
                (c[i + 1] - x) / (c[i + 1] - c[i])
            } else {
                0.0
            };
            left.max(right)
        }
        let ce = [-1e-2, -5e-3, 0.0, 5e-3, 1e-2];
        let cr = [-2.0, -0.5, 0.0, 0.5, 2.0];
        let f: [[f64; 5]; 5] =
            std::array::from_fn(|i| std::array::from_fn(|j| tri(e, &ce, i) * tri(de, &cr, j)));
        let total: f64 = f.iter().flatten().sum();
        let mut out = [0.0; 7];
        for i in 0..5usize {
            for j in 0..5 {
                out[((i + j).max(1) - 1).min(6)] += f[i][j] / total;
            }
        }
        out
    }

    proptest! {
        #[test]
        fn type2_with_zero_footprint_equals_type1(e in -0.03f64..0.03, de in -4.0f64..4.0) {
            let mut phi = [0.0; 7];
            system(0.0, RuleTable::Diagonal).regressor(e, de, &mut phi);
            let t1 = type1_regressor(e, de);
            for k in 0..7 {
                prop_assert!((phi[k] - t1[k]).abs() < 1e-12, "level {k}: {} vs {}", phi[k], t1[k]);
            }
        }

        #[test]
        fn lower_firing_never_exceeds_upper(e in -0.05f64..0.05, de in -5.0f64..5.0, fou in 0.0f64..0.99) {
            let f = system(fou, RuleTable::Full).firing(e, de);
            for k in 0..SETS * SETS {
                prop_assert!(f.lower[k] <= f.upper[k] + 1e-15);
                prop_assert!(f.lower[k] >= 0.0);
            }
        }

        #[test]
        fn sparse_regressor_equals_the_dense_one(
            e in prop_oneof![-0.05f64..0.05, Just(-1e-2), Just(0.0), Just(5e-3), Just(1e-2), Just(f64::INFINITY)],
            de in prop_oneof![-5.0f64..5.0, Just(-2.0), Just(-0.5), Just(0.0), Just(2.0), Just(f64::NEG_INFINITY)],
            fou in prop_oneof![0.0f64..0.99, Just(0.0), Just(0.95)],
            full in any::<bool>(),
        ) {
            let rules = if full { RuleTable::Full } else { RuleTable::Diagonal };
            let s = system(fou, rules);
            let (mut sparse, mut dense) = (vec![0.0; rules.outputs()], vec![0.0; rules.outputs()]);
            s.regressor(e, de, &mut sparse);
            s.regressor_dense(e, de, &mut dense);
            for k in 0..rules.outputs() {
                prop_assert!((sparse[k] - dense[k]).abs() <= 1e-12, "{}: {} vs {}", k, sparse[k], dense[k]);
            }
        }

        /// Zeroing only the previous call's active entries leaves the same regressor, bit for
        /// bit, as zeroing every entry, over any sequence of inputs.
        #[test]
        fn regressor_over_its_support_equals_a_fresh_one(
            inputs in proptest::collection::vec((-0.05f64..0.05, -5.0f64..5.0), 1..50),
            fou in 0.0f64..0.99, full in any::<bool>(),
        ) {
            let rules = if full { RuleTable::Full } else { RuleTable::Diagonal };
            let s = SparseRegressor::new(&system(fou, rules));
            let mut kept = vec![0.0; rules.outputs()];
            let mut support = None;
            for (e, de) in inputs {
                let mut fresh = vec![f64::NAN; rules.outputs()];
                let want = s.regressor_active(e, de, &mut fresh);
                support = s.regressor_over(e, de, &mut kept, support.as_ref());
                prop_assert_eq!(want, support);
                let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                prop_assert_eq!(bits(&kept), bits(&fresh));
            }
        }

        #[test]
        fn regressor_is_a_partition_of_unity(e in -0.05f64..0.05, de in -5.0f64..5.0, fou in 0.0f64..0.99, full in any::<bool>()) {
            let rules = if full { RuleTable::Full } else { RuleTable::Diagonal };
            let s = system(fou, rules);
            let mut phi = vec![0.0; rules.outputs()];
            s.regressor(e, de, &mut phi);
            prop_assert!(phi.iter().all(|&p| p >= 0.0));
            prop_assert!((phi.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn diagonal_table_is_odd_symmetric() {
        assert_eq!(RuleTable::level(2, 2), 3);
        assert_eq!(RuleTable::level(0, 0), 0);
        assert_eq!(RuleTable::level(4, 4), 6);
        for i in 0..SETS {
            for j in 0..SETS {
                assert_eq!(RuleTable::level(i, j) + RuleTable::level(4 - i, 4 - j), 6);
            }
        }
    }
}
