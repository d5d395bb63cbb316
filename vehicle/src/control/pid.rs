//! `pid`: the paper's PID baseline, built fairly: the same PD backbone −K (ė + λe) as the
//! fuzzy controllers (Table 2's K as the default gain) plus integral action with anti-windup,
//! one law per axis behind the decoupling autopilot (eqs 2–6).
//!
//! The law knows nothing of the model: the hover thrust (−G/L_a ≈ 4.41 N on the elevation
//! axis) has to be found by the integrator, exactly as the paper's PID would have to.

use super::autopilot::{AutopilotConfig, Decoupled};
use super::kind::ControllerKind;
use super::spec::{self, E, P, Spec, T};
use super::{AxisInput, AxisLaw, Controller, Limits};
use crate::{axes, backbone_k, backbone_lambda, gain};
use serde::{Deserialize, Serialize};

/// Gains of one PID axis law.
///
/// No serde `default` here on purpose: the three axes have different defaults, so a partial
/// axis table would silently take another axis's values. An axis table, when given, is
/// complete; a missing axis table takes that axis's default (see [`PidConfig`]).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PidAxisConfig {
    /// PD backbone gain K on the sliding variable s = ė + λe, N·s/rad.
    pub k: f64,
    /// Sliding-surface slope λ, 1/s (proportional gain = K λ, N/rad).
    pub lambda: f64,
    /// Integral gain K_i on ∫e dt, N/(rad·s); 0 turns the integrator off.
    pub ki: f64,
    /// Bound on the integral term's contribution |K_i ∫e dt|, N.
    pub integral_limit: f64,
}

impl PidAxisConfig {
    /// The spec rows (control::spec): PARAM `PID_<axis>_<suffix>`, the tuner's
    /// K ∈ [0.1, 200] N·s/rad and λ ∈ [0.1, 50] 1/s (the `it2` ranges, so that the backbone
    /// is searched alike) and K_i ∈ [10⁻³, 10³] N/(rad·s), all log-scale.
    #[rustfmt::skip]
    pub const SPEC: Spec<Self> = Spec::rows(&[
        backbone_k!("PD backbone gain K on s = de + lambda e"), backbone_lambda!(),
        gain!(ki, "N/(rad.s)", NonNegative, "integral gain Ki (0 = off)").param("KI", 0.0, 10000.0).search(1e-3, 1e3),
        gain!(integral_limit, "N", Positive, "bound on the integral term").param("ILIM", 0.001, 100.0),
    ]);
}

/// The `pid` controller: one [`PidAxisConfig`] per axis.
///
/// Defaults: the PD backbone of the `it2` defaults, so that the comparison isolates what the
/// fuzzy part adds: K from Table 2 (ε 25, θ 3, ψ 2.5) and λ = 2, 5, 1 1/s. On the nominal
/// model the closed loops are then ε: s² + 15.9 s + 31.9 (poles −2.4, −13.5),
/// θ: s² + 11.3 s + 56.5, ψ: s² + 1.59 s + 1.59 (assuming θ follows θ*). K_i: ε 60 N/(rad·s) finds the
/// 4.41 N hover thrust within about a second; θ 1 and ψ 0.02 are small because neither axis
/// carries a constant load in the model (a larger travel K_i only adds a slow tail: with
/// K_ψ = 2.5 the travel pole sum is fixed at 1.59 1/s, so the integral pole cannot be fast).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct PidConfig {
    /// Elevation law, producing v1.
    pub elevation: PidAxisConfig,
    /// Pitch law, producing u2.
    pub pitch: PidAxisConfig,
    /// Travel law, producing v2.
    pub travel: PidAxisConfig,
}

impl Default for PidConfig {
    fn default() -> Self {
        Self {
            elevation: PidAxisConfig {
                k: 25.0,
                lambda: 2.0,
                ki: 60.0,
                integral_limit: 20.0,
            },
            pitch: PidAxisConfig {
                k: 3.0,
                lambda: 5.0,
                ki: 1.0,
                integral_limit: 5.0,
            },
            travel: PidAxisConfig {
                k: 2.5,
                lambda: 1.0,
                ki: 0.02,
                integral_limit: 5.0,
            },
        }
    }
}

impl PidConfig {
    /// Check every gain by its spec row (finite and positive; K_i may be 0).
    pub fn validate(&self) -> Result<(), String> {
        spec::validate(self)
    }

    /// The `pid` controller behind the decoupling autopilot.
    pub fn build(&self, autopilot: AutopilotConfig) -> Box<dyn Controller> {
        Box::new(Decoupled::new(
            ControllerKind::Pid,
            autopilot,
            Box::new(PidLaw::new(self.elevation.clone())),
            Box::new(PidLaw::new(self.pitch.clone())),
            Box::new(PidLaw::new(self.travel.clone())),
        ))
    }
}

axes!(tunable PidConfig {
    elevation: E => PidAxisConfig::SPEC,
    pitch: P => PidAxisConfig::SPEC,
    travel: T => PidAxisConfig::SPEC,
});

/// One axis of the PID baseline: v = −K (ė + λe) − K_i ∫e dt.
///
/// Anti-windup is conditional integration ("clamping"): when the autopilot reports that the
/// output was saturated and this tick's integration pushed further into that saturation, the
/// step is undone. Unlike back-calculation it never drives the integral to the opposite sign
/// while the PD part alone saturates (as it does after every reference step here).
#[derive(Debug, Clone)]
pub struct PidLaw {
    cfg: PidAxisConfig,
    /// The integral term −K_i ∫e dt itself, N (kept in newtons so that a gain change or a
    /// preset does not bump the output).
    integral: f64,
    /// The integral term before this tick's step.
    before: f64,
}

impl PidLaw {
    /// A law at rest (integral term 0).
    pub fn new(cfg: PidAxisConfig) -> Self {
        Self {
            cfg,
            integral: 0.0,
            before: 0.0,
        }
    }

    /// The integral term −K_i ∫e dt, N (the tests' view of the anti-windup).
    #[cfg(test)]
    pub fn integral(&self) -> f64 {
        self.integral
    }

    fn set_integral(&mut self, value: f64) {
        if self.cfg.ki > 0.0 && value.is_finite() {
            let lim = self.cfg.integral_limit;
            self.integral = value.clamp(-lim, lim);
        }
    }
}

impl AxisLaw for PidLaw {
    /// PD backbone plus integral: v = −K (ė + λe) + I, then I ← I − K_i e dt (explicit Euler,
    /// so this tick's output does not depend on this tick's integration), |I| ≤ limit.
    fn update(&mut self, input: &AxisInput, dt: f64) -> f64 {
        let s = input.de + self.cfg.lambda * input.e;
        let v = -self.cfg.k * s + self.integral;
        self.before = self.integral;
        self.set_integral(self.integral - self.cfg.ki * input.e * dt);
        v
    }

    /// Conditional integration: undo this tick's step if it moved the output further into
    /// a limit the autopilot reports active.
    fn applied(&mut self, limits: Limits) {
        if limits.pushed_by(self.integral - self.before) {
            self.integral = self.before;
        }
    }

    fn reset(&mut self) {
        self.integral = 0.0;
        self.before = 0.0;
    }

    /// Bumpless transfer: I = value + K (ė + λe), so the next output for `input` is `value`
    /// (within the integral limit; nothing to preset when K_i = 0).
    fn preset(&mut self, input: &AxisInput, value: f64) {
        let s = input.de + self.cfg.lambda * input.e;
        self.set_integral(value + self.cfg.k * s);
    }
}

/// Test-only closed loop: the real model of eqs (1a)–(1c) integrated by `rk4_step`
/// (10 sub-steps of 1 ms per 10 ms control tick), exact state observed, references from the
/// [`ReferenceGenerator`](crate::control::reference::ReferenceGenerator).
#[cfg(test)]
pub(crate) mod test_loop {
    use crate::control::reference::{ReferenceConfig, ReferenceGenerator};
    use crate::control::{Controller, ELEVATION, Observation, Output, TRAVEL};
    use heli_sim::HeliParams;
    use heli_sim::model::{Inputs, rk4_step};

    /// Control period, s (Table 2: 100 Hz).
    pub const DT: f64 = 0.01;
    /// Physics sub-steps per control period (1 kHz).
    const SUB: usize = 10;

    /// How a run ended.
    #[derive(Clone)]
    pub struct Run {
        /// Final ε − ε*, ψ − ψ* (rad).
        pub end_error: [f64; 2],
        /// Largest |ε − ε*| and |ψ − ψ*| over the last second (rad).
        pub last_second_max: [f64; 2],
        /// Largest |x| over the run of every state.
        pub max_abs: f64,
        /// Number of ticks that reported a fault.
        pub faults: usize,
        /// Every tick's output.
        pub outputs: Vec<Output>,
    }

    /// Steps to ε* = `elevation`, ψ* = `travel` at t = 0 from rest at 0, ω_n = 5, for
    /// `seconds` of 10 ms ticks, on `params`.
    pub fn run_steps(
        ctrl: &mut dyn Controller,
        params: &HeliParams,
        elevation: f64,
        travel: f64,
        seconds: f64,
    ) -> Run {
        let mut refgen = ReferenceGenerator::new(&ReferenceConfig::paper(5.0), 0.0, 0.0);
        refgen.set_target(elevation, travel);
        let mut x = [0.0; 6];
        let ticks = (seconds / DT).round() as usize;
        let mut outputs = Vec::with_capacity(ticks);
        let (mut faults, mut max_abs) = (0, 0.0_f64);
        let mut last_second_max = [0.0_f64; 2];
        for k in 0..ticks {
            let t = k as f64 * DT;
            let reference = refgen.output();
            let obs = Observation::new(t, [x[0], x[1], x[2]], [x[3], x[4], x[5]]);
            let out = ctrl.update(&obs, &reference, DT);
            faults += usize::from(out.fault.is_some());
            let u = Inputs {
                front: out.front,
                back: out.back,
                accel_disturbance: [0.0; 3],
            };
            for _ in 0..SUB {
                x = rk4_step(params, &x, &u, DT / SUB as f64);
            }
            refgen.step(t, DT);
            let r = refgen.output();
            let e = [x[ELEVATION] - r.elevation.pos, x[TRAVEL] - r.travel.pos];
            if t + DT > seconds - 1.0 {
                for i in 0..2 {
                    last_second_max[i] = last_second_max[i].max(e[i].abs());
                }
            }
            max_abs = x.iter().fold(max_abs, |m, v| {
                if v.is_finite() {
                    m.max(v.abs())
                } else {
                    f64::INFINITY
                }
            });
            outputs.push(out);
        }
        let r = refgen.output();
        Run {
            end_error: [x[ELEVATION] - r.elevation.pos, x[TRAVEL] - r.travel.pos],
            last_second_max,
            max_abs,
            faults,
            outputs,
        }
    }

    impl Run {
        /// ζ_e = ∫ (e_ε² + e_θ² + e_ψ²) dt of eq. (31a), rad²·s.
        pub fn zeta_e(&self) -> f64 {
            self.outputs
                .iter()
                .map(|o| o.errors.iter().map(|e| e * e).sum::<f64>() * DT)
                .sum()
        }

        /// ζ_c = ∫ (v1² + v2² + u2²) dt of eq. (31b), N²·s.
        pub fn zeta_c(&self) -> f64 {
            self.outputs
                .iter()
                .map(|o| (o.v1 * o.v1 + o.v2 * o.v2 + o.u2 * o.u2) * DT)
                .sum()
        }
    }

    /// A summary without the time series (the `Debug` that assertion messages print).
    impl std::fmt::Debug for Run {
        fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
            f.debug_struct("Run")
                .field("end_error", &self.end_error)
                .field("last_second_max", &self.last_second_max)
                .field("max_abs", &self.max_abs)
                .field("faults", &self.faults)
                .field("zeta_e", &self.zeta_e())
                .field("zeta_c", &self.zeta_c())
                .finish()
        }
    }

    /// The nominal smoke test: ε* = 0.3 rad, ψ* = 1.0 rad at t = 0, 10 s, Table 1's model.
    pub fn nominal(ctrl: &mut dyn Controller) -> Run {
        run_steps(ctrl, &HeliParams::default(), 0.3, 1.0, 10.0)
    }

    /// [`nominal`], printed as `label` with the adapted weights, which must stay fault-free
    /// and bounded (every state below 10).
    pub fn nominal_bounded(label: &str, ctrl: &mut dyn Controller) -> Run {
        let run = nominal(ctrl);
        eprintln!("{label}: {run:?} weights {:?}", ctrl.weights());
        assert_eq!(run.faults, 0, "{label}");
        assert!(run.max_abs < 10.0, "{label}: {run:?}");
        run
    }

    /// The run ends with |ε − ε*| < `limits[0]` and |ψ − ψ*| < `limits[1]` (rad).
    pub fn assert_ends_within(run: &Run, limits: [f64; 2]) {
        let [e, t] = run.end_error;
        assert!(e.abs() < limits[0] && t.abs() < limits[1], "{run:?}");
    }

    /// An axis input of error `e` and rate `de`, the angle `x` = e, everything else 0.
    pub fn axis_input(e: f64, de: f64) -> crate::control::AxisInput {
        crate::control::AxisInput {
            e,
            de,
            x: e,
            ..Default::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    use test_loop::axis_input as input;

    #[test]
    fn law_matches_hand_computation() {
        let cfg = PidAxisConfig {
            k: 2.0,
            lambda: 3.0,
            ki: 5.0,
            ..PidConfig::default().pitch
        };
        let mut law = PidLaw::new(cfg);
        // v = −2 (0.5 + 3·0.1) + 0 = −1.6; then I = −5 · 0.1 · 0.01 = −0.005.
        assert!((law.update(&input(0.1, 0.5), 0.01) - (-1.6)).abs() < 1e-12);
        law.applied(Limits::FREE);
        assert!((law.integral() - (-0.005)).abs() < 1e-12);
        // Next tick: v = −2 (0 + 3·0.1) − 0.005 = −0.605.
        assert!((law.update(&input(0.1, 0.0), 0.01) - (-0.605)).abs() < 1e-12);
    }

    #[test]
    fn anti_windup_keeps_integral_bounded_under_saturation() {
        // A constant error the saturated output cannot remove: without anti-windup the
        // integral would reach −K_i e t = −60 · 0.05 · 100 = −300 N in 100 s.
        let cfg = PidConfig::default().elevation;
        let mut law = PidLaw::new(cfg.clone());
        let limit = 2.0;
        // Unsaturated at first: the integral grows until the output reaches the limit ...
        let mut saturated_at = None;
        for k in 0..10_000 {
            let v = law.update(&input(0.05, -0.2), 0.01);
            law.applied(Limits::of_saturation(v, limit));
            if v < -limit && saturated_at.is_none() {
                saturated_at = Some((k, law.integral()));
            }
            assert!(law.integral().abs() <= cfg.integral_limit);
        }
        // ... then it stops: held at the value reached when saturation began.
        let (k, held) = saturated_at.expect("the output saturates");
        assert!(k > 0 && held < 0.0);
        assert!(
            (law.integral() - held).abs() < 1e-12,
            "{} vs {held}",
            law.integral()
        );
        // The hard limit bounds it even without saturation feedback.
        let mut law = PidLaw::new(cfg.clone());
        for _ in 0..10_000 {
            law.update(&input(1.0, 0.0), 0.01);
            law.applied(Limits::FREE);
        }
        assert!((law.integral() + cfg.integral_limit).abs() < 1e-12);
        // Leaving saturation in the other direction integrates again.
        let before = law.integral();
        law.update(&input(-0.01, 0.0), 0.01);
        law.applied(Limits::FREE);
        assert!(law.integral() > before);
    }

    #[test]
    fn preset_gives_requested_output() {
        let mut law = PidLaw::new(PidConfig::default().elevation);
        let inp = input(-0.02, 0.1);
        law.preset(&inp, 4.4);
        assert!((law.update(&inp, 0.01) - 4.4).abs() < 1e-12);
    }

    #[test]
    fn closed_loop_nominal_steps() {
        let mut ctrl = PidConfig::default().build(AutopilotConfig::default());
        let run = test_loop::nominal_bounded("pid", ctrl.as_mut());
        // Measured: ε −4.5e-7 rad, ψ 2.0e-3 rad (the travel integral's slow tail).
        test_loop::assert_ends_within(&run, [1e-3, 5e-3]);
    }
}
