//! Several simulators stepped together, four to a vector: the Monte Carlo study flies many
//! independent plants in lock-step, and the RK4 sub-step of [`Model::rk4_step_trig`] is the
//! same arithmetic for each, so four of them go through one set of packed (SIMD) operations.
//!
//! The results are those of [`Simulator::step`] on each plant, bit for bit: a packed add or
//! multiply rounds each lane exactly as the scalar one does, the packed step below performs
//! each lane's operations in the scalar step's order (the formulas both use are one generic
//! definition in `model`; the whole step is property-tested), and whatever the
//! packed step does not cover is handed to the scalar code for that lane and sub-step:
//! - an increment of ε or θ beyond the series the packed step evaluates ([`TINY_ANGLE`]: at
//!   1 kHz, pitch rates above about 7.8 rad/s, elevation rates above about 3.9 rad/s, or a
//!   non-finite ε, θ or rate of them): that lane's sub-step is the scalar one;
//! - a stop reached: that lane is clamped by the scalar code;
//! - plants whose steps differ in sub-steps, their length, start time or rotor-lag form, or
//!   with a displacement still to apply, and a group of one plant: every plant of the group
//!   steps alone for the whole period.

use wide::f64x4;

use crate::model::{
    Inputs, STAGE_ANGLE, TINY_ANGLE, Trig, accelerations, rotate, stage_cos_series, stage_series,
    tiny_series,
};
use crate::simulator::{Simulator, Sweep, clamp_stops, rotor_step};

/// Plants per vector.
pub const LANES: usize = 4;

type V = f64x4;

/// How the sub-steps of [`step_lanes`] were taken, counted per plant and sub-step.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
pub struct LaneTally {
    /// By the packed step.
    pub packed: u64,
    /// By the scalar code: lanes the packed step did not cover, and groups or plants that
    /// step alone.
    pub scalar: u64,
    /// Packed plant sub-steps after which the scalar code clamped the plant at a stop.
    pub clamped: u64,
}

impl std::ops::AddAssign for LaneTally {
    fn add_assign(&mut self, o: Self) {
        self.packed += o.packed;
        self.scalar += o.scalar;
        self.clamped += o.clamped;
    }
}

/// Step every simulator of `sims` as [`Simulator::step`] would with `commands[i]` (front,
/// back rotor forces, N) over `dt` seconds, four at a time. `commands` must have one pair
/// per simulator; extra pairs are ignored, missing ones leave their simulators unstepped.
/// Returns how the sub-steps were taken.
pub fn step_lanes(sims: &mut [Simulator], commands: &[(f64, f64)], dt: f64) -> LaneTally {
    let mut tally = LaneTally::default();
    for (group, cmds) in sims.chunks_mut(LANES).zip(commands.chunks(LANES)) {
        tally += step_group(group, cmds, dt);
    }
    tally
}

/// One group of at most [`LANES`] simulators.
fn step_group(sims: &mut [Simulator], commands: &[(f64, f64)], dt: f64) -> LaneTally {
    let lanes = sims.len().min(commands.len());
    let mut tally = LaneTally::default();
    if lanes < 2 {
        for (sim, &(front, back)) in sims.iter_mut().zip(commands) {
            let before = sim.rejected_steps();
            sim.step(front, back, dt);
            if sim.rejected_steps() == before {
                tally.scalar += sim.substeps(dt).unwrap_or(0);
            }
        }
        return tally;
    }
    let mut sweeps = [None; LANES];
    for (l, (sim, &(front, back))) in sims.iter_mut().zip(commands).enumerate() {
        match sim.begin_step(front, back, dt) {
            Ok(s) => sweeps[l] = Some(s),
            // A refused step is counted as `step` counts it, and changes nothing.
            Err(_) => sim.step(front, back, dt),
        }
    }
    let first = sweeps[0];
    let together = first.is_some_and(|a| {
        sweeps[..lanes].iter().all(|s| {
            s.is_some_and(|s| {
                s.n == a.n
                    && s.h.to_bits() == a.h.to_bits()
                    && s.t0.to_bits() == a.t0.to_bits()
                    && s.lag.is_some() == a.lag.is_some()
                    && !s.pending
            })
        })
    });
    if !together {
        for (sim, sweep) in sims.iter_mut().zip(sweeps) {
            if let Some(mut s) = sweep {
                for i in 0..s.n {
                    sim.substep(&mut s, i);
                }
                tally.scalar += s.n;
                sim.end_step(s, dt);
            }
        }
        return tally;
    }
    let mut sweeps: [Sweep; LANES] =
        std::array::from_fn(|l| sweeps[l.min(lanes - 1)].unwrap_or_else(|| unreachable!()));
    tally = packed_substeps(&mut sims[..lanes], &mut sweeps);
    for (l, sim) in sims[..lanes].iter_mut().enumerate() {
        sim.end_step(sweeps[l], dt);
    }
    tally
}

/// A value of each lane as a vector. The lanes past the group's start as copies of its last
/// and are never written back (their disturbances are not kept up to date).
fn gather(sweeps: &[Sweep; LANES], f: impl Fn(&Sweep) -> f64) -> V {
    V::new(std::array::from_fn(|l| f(&sweeps[l])))
}

/// The packed state of a group: the six state components, sin/cos of ε and θ, the rotor
/// forces, each a vector over the lanes.
#[derive(Clone, Copy)]
struct Packed {
    x: [V; 6],
    se: (V, V),
    st: (V, V),
    forces: (V, V),
}

impl Packed {
    fn of(sims: &[Simulator], s: &[Sweep; LANES]) -> Self {
        let last = sims.len() - 1;
        let force = |k: usize| {
            V::new(std::array::from_fn(|l| {
                let f = sims[l.min(last)].rotor_forces();
                if k == 0 { f.0 } else { f.1 }
            }))
        };
        Self {
            x: std::array::from_fn(|k| gather(s, |w| w.x[k])),
            se: (
                gather(s, |w| w.trig.elevation.0),
                gather(s, |w| w.trig.elevation.1),
            ),
            st: (gather(s, |w| w.trig.pitch.0), gather(s, |w| w.trig.pitch.1)),
            forces: (force(0), force(1)),
        }
    }

    /// Lane `l`'s state, trigonometry and rotor forces.
    fn lane(&self, l: usize) -> ([f64; 6], Trig, (f64, f64)) {
        let at = |v: V| v.as_array()[l];
        (
            self.x.map(at),
            Trig {
                elevation: (at(self.se.0), at(self.se.1)),
                pitch: (at(self.st.0), at(self.st.1)),
            },
            (at(self.forces.0), at(self.forces.1)),
        )
    }

    /// Replace lane `l`.
    fn set_lane(&mut self, l: usize, (x, trig, forces): ([f64; 6], Trig, (f64, f64))) {
        let put = |v: &mut V, value: f64| {
            let mut a = v.to_array();
            a[l] = value;
            *v = V::new(a);
        };
        for (v, value) in self.x.iter_mut().zip(x) {
            put(v, value);
        }
        put(&mut self.se.0, trig.elevation.0);
        put(&mut self.se.1, trig.elevation.1);
        put(&mut self.st.0, trig.pitch.0);
        put(&mut self.st.1, trig.pitch.1);
        put(&mut self.forces.0, forces.0);
        put(&mut self.forces.1, forces.1);
    }
}

/// The sub-steps of a group whose steps agree in length, start and lag form (checked by
/// [`step_group`]): packed, each lane's exceptions by the scalar code.
fn packed_substeps(sims: &mut [Simulator], sweeps: &mut [Sweep; LANES]) -> LaneTally {
    let lanes = sims.len();
    let active = (1u32 << lanes) - 1;
    let (n, h, t0) = (sweeps[0].n, sweeps[0].h, sweeps[0].t0);
    let last = lanes - 1;
    let coefficient = |k: usize| {
        V::new(std::array::from_fn(|l| {
            sims[l.min(last)].model().coefficients()[k]
        }))
    };
    let model = PackedModel {
        gravity: coefficient(0),
        elevation: coefficient(1),
        pitch: coefficient(2),
        travel: coefficient(3),
    };
    let target = (
        gather(sweeps, |s| s.target.0),
        gather(sweeps, |s| s.target.1),
    );
    let lag = sweeps[0].lag.map(|_| {
        (
            gather(sweeps, |s| s.lag.map_or(0.0, |w| w.0)),
            gather(sweeps, |s| s.lag.map_or(0.0, |w| w.1)),
        )
    });
    let stops: [Option<_>; LANES] = std::array::from_fn(|l| sims[l.min(last)].stops());
    let any_stops = stops[..lanes].iter().any(Option::is_some);
    let (stop_lo, stop_hi) = stop_bounds(&stops);
    let mut p = Packed::of(sims, sweeps);
    let mut accel = [V::splat(0.0); 3];
    let mut tally = LaneTally::default();
    // The earliest time at which some lane's acceleration disturbances change (each lane's
    // own test, `update_accel`, runs only once this is reached).
    let mut next_edge = f64::NEG_INFINITY;
    let mut fi = 0.0;
    for i in 0..n {
        let tk = t0 + fi * h;
        fi += 1.0;
        if tk >= next_edge {
            next_edge = f64::INFINITY;
            for (sim, s) in sims.iter().zip(sweeps.iter_mut()) {
                sim.update_accel(s, tk);
                next_edge = next_edge.min(s.accel_until);
            }
            accel = std::array::from_fn(|k| gather(sweeps, |s| s.accel[k]));
        }
        let (forces, (front, back)) = match lag {
            None => (target, target),
            Some((decay, mean)) => (
                (
                    target.0 + (p.forces.0 - target.0) * decay,
                    target.1 + (p.forces.1 - target.1) * decay,
                ),
                (
                    target.0 + (p.forces.0 - target.0) * mean,
                    target.1 + (p.forces.1 - target.1) * mean,
                ),
            ),
        };
        let step = model.rk4_step(&p.x, (p.se, p.st), (front, back), accel, h);
        let before = p;
        p = Packed {
            x: step.x,
            se: step.se,
            st: step.st,
            forces,
        };
        // The lanes the packed step did not cover: their scalar sub-step from `before`.
        let mut redo = !step.covered & active;
        let redone = u64::from(redo.count_ones());
        tally.scalar += redone;
        tally.packed += lanes as u64 - redone;
        while redo != 0 {
            let l = redo.trailing_zeros() as usize;
            redo &= redo - 1;
            let (x, trig, forces) = before.lane(l);
            let s = &sweeps[l];
            let (forces, (front, back)) = rotor_step(forces, s.target, s.lag);
            let u = Inputs {
                front,
                back,
                accel_disturbance: s.accel,
            };
            let (x, trig) = sims[l].model().rk4_step_trig(&x, &trig, &u, h);
            p.set_lane(l, (x, trig, forces));
        }
        if any_stops {
            let (eps, theta) = (p.x[0], p.x[1]);
            let outside = eps.simd_lt(stop_lo.0)
                | eps.simd_gt(stop_hi.0)
                | theta.simd_lt(stop_lo.1)
                | theta.simd_gt(stop_hi.1);
            let mut hit = outside.to_bitmask() & active;
            tally.clamped += u64::from(hit.count_ones());
            while hit != 0 {
                let l = hit.trailing_zeros() as usize;
                hit &= hit - 1;
                let (mut x, mut trig, forces) = p.lane(l);
                if stops[l].is_some_and(|s| clamp_stops(&mut x, &s)) {
                    trig = Trig::of(&x);
                    sweeps[l].fresh_from = Some(i + 1);
                }
                p.set_lane(l, (x, trig, forces));
            }
        }
    }
    for (l, sim) in sims.iter_mut().enumerate() {
        let (x, trig, forces) = p.lane(l);
        sweeps[l].x = x;
        sweeps[l].trig = trig;
        sim.set_rotor_forces(forces);
    }
    tally
}

/// The lanes' stops on ε and θ as (lower, upper) vectors; ±∞ where a lane has none (NaN
/// never compares, so a NaN state is not "outside": the scalar code then has no stop to
/// clamp it to either).
fn stop_bounds(stops: &[Option<crate::Stops>; LANES]) -> ((V, V), (V, V)) {
    let pick = |f: fn(&crate::Stops) -> f64, none: f64| {
        V::new(std::array::from_fn(|l| stops[l].as_ref().map_or(none, f)))
    };
    let inf = f64::INFINITY;
    (
        (pick(|s| s.elevation_min, -inf), pick(|s| s.pitch_min, -inf)),
        (pick(|s| s.elevation_max, inf), pick(|s| s.pitch_max, inf)),
    )
}

/// What [`PackedModel::rk4_step`] returns: the lanes' new state and sin/cos of ε and θ, and
/// the bit mask of the lanes it covered (the others' values are to be discarded).
struct PackedStep {
    x: [V; 6],
    se: (V, V),
    st: (V, V),
    covered: u32,
}

/// Each lane's folded model coefficients (a_g, a_ε, a_θ, a_ψ of [`crate::model::Model`]).
struct PackedModel {
    gravity: V,
    elevation: V,
    pitch: V,
    travel: V,
}

/// Lane by lane, `short()`'s values where |d| ≤ [`STAGE_ANGLE`] and `tiny()`'s elsewhere
/// (the scalar code's first two branches); each is evaluated only if some lane needs it
/// (the lanes of a group mostly agree: all slow, or all in a transient).
#[inline(always)]
fn by_tier<const K: usize>(
    d: V,
    short: impl FnOnce() -> [V; K],
    tiny: impl FnOnce() -> [V; K],
) -> [V; K] {
    let first = within(d, STAGE_ANGLE);
    match first.to_bitmask() {
        0b1111 => short(),
        0 => tiny(),
        _ => {
            let (a, b) = (short(), tiny());
            std::array::from_fn(|k| first.select(a[k], b[k]))
        }
    }
}

/// |d| within `limit`, per lane (false for NaN).
#[inline(always)]
fn within(d: V, limit: f64) -> V {
    d.abs().simd_le(V::splat(limit))
}

impl PackedModel {
    /// [`accelerations`] of each lane's model.
    #[inline(always)]
    fn accelerations(&self, thrust: (V, V), d: &[V; 3], cos_eps: V, sc_theta: (V, V)) -> (V, V) {
        accelerations(self.gravity, thrust, d, cos_eps, sc_theta)
    }

    /// [`crate::model::Model::rk4_step_trig`] on four lanes, operation for operation, for the
    /// increments its first two series cover: a stage's sine and cosine by the δ³ series
    /// below [`STAGE_ANGLE`], else by the δ⁵ series below [`TINY_ANGLE`]; the carried ones
    /// by the δ⁵ series below [`TINY_ANGLE`].
    #[inline(always)]
    fn rk4_step(
        &self,
        x: &[V; 6],
        ((se_s, se_c), st): ((V, V), (V, V)),
        (front, back): (V, V),
        d: [V; 3],
        h: f64,
    ) -> PackedStep {
        let (eps, theta) = (x[0], x[1]);
        let (x_de, x_dt, x_dp) = (x[3], x[4], x[5]);
        let u1 = front + back;
        let a_theta = self.pitch * (front - back) + d[1];
        let thrust = (self.elevation * u1, self.travel * u1);
        let h2s = h / 2.0;
        let h2 = V::splat(h2s);
        let theta_rate = x_dt + h2 * a_theta;
        // A stage's sine and cosine from those of the start (`stage_sin_cos`).
        let stage = |sc: (V, V), d: V| {
            let [s, c] = by_tier(
                d,
                || {
                    let short = stage_series(d);
                    [short.0, short.1]
                },
                || {
                    let tiny = tiny_series(d);
                    [tiny.0, tiny.1]
                },
            );
            rotate(sc, (s, c))
        };
        let d2 = h2 * x_dt;
        let st2 = stage(st, d2);
        let mut ok = within(d2, TINY_ANGLE);
        let d3 = h2 * theta_rate;
        let sc3 = tiny_series(d3);
        let st3 = rotate(st, sc3);
        let st4 = rotate(st3, sc3);
        ok &= within(d3, TINY_ANGLE);
        // A stage's cos ε (`ShiftFrom::stage_cos`).
        let cos_half = V::splat(-0.5) * se_c;
        let sin_sixth = V::splat(-1.0 / 6.0) * se_s;
        let mut stage_cos = |d: V| {
            ok &= within(d, TINY_ANGLE);
            let [c] = by_tier(
                d,
                || [stage_cos_series(se_s, se_c, cos_half, sin_sixth, d)],
                || [rotate((se_s, se_c), tiny_series(d)).1],
            );
            c
        };
        let a1 = self.accelerations(thrust, &d, se_c, st);
        let de2 = h2 * x_de;
        let a2 = self.accelerations(thrust, &d, stage_cos(de2), st2);
        let a3 = self.accelerations(thrust, &d, stage_cos(de2 + V::splat(h2s * h2s) * a1.0), st3);
        let hv = V::splat(h);
        let a4 = self.accelerations(
            thrust,
            &d,
            stage_cos(hv * x_de + V::splat(h * h2s) * a2.0),
            st4,
        );
        let (r2, r3) = (
            (x_de + h2 * a1.0, x_dp + h2 * a1.1),
            (x_de + h2 * a2.0, x_dp + h2 * a2.1),
        );
        let r4p = x_dp + hv * a3.1;
        let h6s = h / 6.0;
        let h6 = V::splat(h6s);
        let two = V::splat(2.0);
        let de = V::splat(h / 3.0) * (x_de + r2.0 + r3.0) + V::splat(h * h6s) * a3.0;
        let next = [
            eps + de,
            theta + two * d3,
            x[2] + h6 * (x_dp + two * r2.1 + two * r3.1 + r4p),
            x_de + h6 * (a1.0 + two * a2.0 + two * a3.0 + a4.0),
            x_dt + hv * a_theta,
            x_dp + h6 * (a1.1 + two * a2.1 + two * a3.1 + a4.1),
        ];
        let se = rotate((se_s, se_c), tiny_series(de));
        ok &= within(de, TINY_ANGLE);
        PackedStep {
            x: next,
            se,
            st: st4,
            covered: ok.to_bitmask(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Axis, Disturbance, DisturbanceKind, HeliParams, Profile, Stops};
    use proptest::prelude::*;

    /// One plant of a test group: factors on its parameters, its profile (see [`profile`]),
    /// start state, command pattern and disturbances.
    #[derive(Debug, Clone)]
    struct Plant {
        factors: [f64; 5],
        profile: usize,
        state: [f64; 6],
        command: (f64, f64, f64),
        disturbance: (f64, f64, usize),
        displacement: bool,
    }

    /// The profiles plants are drawn under: `paper`, `rig`, `rig` with a slower lag and
    /// narrower stops, `rig` without stops, `paper` with stops (lanes that differ in lag
    /// weights and stops, and groups that mix lag forms and so step alone).
    fn profile(k: usize) -> Profile {
        let paper = Profile::builtin("paper").expect("built in");
        let rig = Profile::builtin("rig").expect("built in");
        let stops = Stops {
            elevation_min: -0.3,
            elevation_max: 0.4,
            pitch_min: -0.4,
            pitch_max: 0.35,
        };
        match k {
            0 => paper,
            1 => rig,
            2 => {
                let mut p = rig;
                p.rotors.lag_tau *= 1.5;
                p.stops = Some(stops);
                p
            }
            3 => Profile { stops: None, ..rig },
            _ => Profile {
                stops: Some(stops),
                ..paper
            },
        }
    }

    fn plant() -> impl Strategy<Value = Plant> {
        (
            proptest::array::uniform5(0.7f64..1.3),
            0usize..5,
            // Rates from still to beyond the packed series (and beyond the stops' angles).
            proptest::array::uniform6(-1.0f64..1.0),
            prop_oneof![Just(0.01), Just(1.0), Just(30.0)],
            (-2.0f64..8.0, -2.0f64..8.0, -3.0f64..3.0),
            (0.0f64..0.3, -3.0f64..3.0, 0usize..3),
            proptest::bool::weighted(0.1),
        )
            .prop_map(
                |(factors, profile, x, scale, command, disturbance, displacement)| Plant {
                    factors,
                    profile,
                    state: [
                        x[0],
                        x[1],
                        3.0 * x[2],
                        scale * x[3],
                        scale * x[4],
                        scale * x[5],
                    ],
                    command,
                    disturbance,
                    displacement,
                },
            )
    }

    fn simulator(p: &Plant, seed: u64) -> Simulator {
        let n = HeliParams::default();
        let [mass, arm, pitch_arm, inertia, travel] = p.factors;
        let params = HeliParams {
            m_h: n.m_h * mass,
            l_a: n.l_a * arm,
            l_h: n.l_h * pitch_arm,
            j_elevation: n.j_elevation * inertia,
            j_pitch: n.j_pitch * inertia,
            j_travel: n.j_travel * travel,
            ..n
        };
        let mut sim = Simulator::new(params, &profile(p.profile), seed).with_state(p.state);
        let (t, magnitude, axis) = p.disturbance;
        let axis = [Axis::Elevation, Axis::Pitch, Axis::Travel][axis];
        let mut d = vec![Disturbance {
            t,
            axis,
            kind: DisturbanceKind::Acceleration {
                magnitude,
                duration: Some(0.1),
            },
        }];
        if p.displacement {
            d.push(Disturbance {
                t: t + 0.05,
                axis,
                kind: DisturbanceKind::Displacement {
                    magnitude: 0.1 * magnitude,
                },
            });
        }
        sim.set_disturbances(d);
        sim
    }

    /// The command of plant `p` at period `k`: a held pair plus a swing, so that the pitch
    /// rate grows.
    fn command(p: &Plant, k: usize) -> (f64, f64) {
        let swing = p.command.2 * (k as f64 * 0.3).sin();
        (p.command.0 + swing, p.command.1 - swing)
    }

    /// Step `plants` `periods` times alone and in lanes, checking that every state, rotor
    /// force, time and measurement agrees bit for bit after every period; the lanes' tally.
    fn compare(plants: &[Plant], periods: usize) -> Result<LaneTally, TestCaseError> {
        let mut alone: Vec<Simulator> = plants
            .iter()
            .enumerate()
            .map(|(i, p)| simulator(p, i as u64))
            .collect();
        let mut lanes = alone.clone();
        let mut tally = LaneTally::default();
        for k in 0..periods {
            let commands: Vec<(f64, f64)> = plants.iter().map(|p| command(p, k)).collect();
            for (sim, &(f, b)) in alone.iter_mut().zip(&commands) {
                sim.step(f, b, 0.01);
            }
            tally += step_lanes(&mut lanes, &commands, 0.01);
            for (a, b) in alone.iter_mut().zip(lanes.iter_mut()) {
                prop_assert_eq!(a.state().map(f64::to_bits), b.state().map(f64::to_bits));
                let (fa, fb) = (a.rotor_forces(), b.rotor_forces());
                prop_assert_eq!(
                    (fa.0.to_bits(), fa.1.to_bits()),
                    (fb.0.to_bits(), fb.1.to_bits())
                );
                prop_assert_eq!(a.time().to_bits(), b.time().to_bits());
                let (ma, mb) = (a.measure(), b.measure());
                prop_assert_eq!(ma.angles.map(f64::to_bits), mb.angles.map(f64::to_bits));
            }
        }
        Ok(tally)
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(96))]

        /// Stepped in lanes or alone, every plant goes through the same states, rotor forces,
        /// times and measurements, bit for bit, for groups of every size (1 to 4 lanes, and
        /// a group plus a remainder) whose lanes differ in every model coefficient, lag and
        /// stops, through disturbance edges, displacements, fast stages and stops.
        #[test]
        fn lanes_equal_separate_steps(plants in proptest::collection::vec(plant(), 1..=6)) {
            compare(&plants, 40)?;
        }
    }

    /// A group built to take every path: the packed step, the scalar sub-step of a lane
    /// whose pitch spins too fast for the packed series, a clamp at a stop; and a group that
    /// mixes lag forms, stepped alone.
    #[test]
    fn every_path_is_taken_and_agrees() {
        let base = Plant {
            factors: [1.0; 5],
            profile: 1,
            state: [0.0; 6],
            command: (2.0, 2.0, 0.0),
            disturbance: (0.05, 1.0, 2),
            displacement: false,
        };
        let fast = Plant {
            state: [0.0, 0.0, 0.0, 0.0, 30.0, 0.0],
            ..base.clone()
        };
        let into_stop = Plant {
            profile: 2,
            state: [0.0, 0.3, 0.0, 0.0, 3.0, 0.0],
            ..base.clone()
        };
        let tilted = Plant {
            command: (2.5, 1.5, 0.5),
            ..base.clone()
        };
        let t = compare(&[base.clone(), fast, into_stop, tilted], 30).expect("the same bits");
        assert!(t.packed > 0 && t.scalar > 0 && t.clamped > 0, "{t:?}");
        let paper = Plant {
            profile: 0,
            ..base.clone()
        };
        let mixed = compare(&[base, paper], 5).expect("the same bits");
        assert_eq!(mixed.packed, 0, "{mixed:?}");
        assert_eq!(mixed.scalar, 2 * 5 * 10);
    }

    /// A bad period is refused and counted in every lane, as `step` does, and changes nothing.
    #[test]
    fn a_refused_period_is_counted_in_every_lane() {
        let profile = Profile::builtin("paper").expect("built in");
        let mut sims = vec![Simulator::new(HeliParams::default(), &profile, 0); 3];
        let tally = step_lanes(&mut sims, &[(1.0, 1.0); 3], f64::NAN);
        assert_eq!(tally, LaneTally::default());
        for sim in &sims {
            assert_eq!(sim.rejected_steps(), 1);
            assert!(sim.time().abs() < f64::EPSILON);
        }
    }

    /// A non-finite command is counted once per plant, as `step` counts it, and flown as 0 N.
    #[test]
    fn non_finite_commands_are_counted_once() {
        let profile = Profile::builtin("rig").expect("built in");
        let mut alone = vec![Simulator::new(HeliParams::default(), &profile, 0); 4];
        let mut lanes = alone.clone();
        let commands = [
            (f64::NAN, 1.0),
            (1.0, 1.0),
            (f64::INFINITY, 2.0),
            (1.0, 1.0),
        ];
        for (sim, &(f, b)) in alone.iter_mut().zip(&commands) {
            sim.step(f, b, 0.01);
        }
        step_lanes(&mut lanes, &commands, 0.01);
        for (a, b) in alone.iter().zip(&lanes) {
            assert_eq!(a.nonfinite_commands(), b.nonfinite_commands());
            assert_eq!(a.state().map(f64::to_bits), b.state().map(f64::to_bits));
        }
        assert_eq!(lanes[0].nonfinite_commands(), 1);
    }
}
