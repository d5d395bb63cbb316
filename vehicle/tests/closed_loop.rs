//! Closed-loop tracking with the checked-in tuned gains: what docs/evaluation.md reports is
//! what these tests hold the controllers to.

use heli_sim::{Profile, Scenario};
use heli_vehicle::control::registry::{ControllerKind, Gains};
use heli_vehicle::eval::run::ReferenceKind;
use heli_vehicle::eval::run::run_with_extras;
use heli_vehicle::eval::{Metrics, RunSpec, random_sequence, run};

/// A built-in scenario under a built-in profile with its tuned gains, flying `reference`.
fn fly_with(
    controller: ControllerKind,
    scenario: &Scenario,
    profile: &str,
    reference: ReferenceKind,
) -> Metrics {
    let profile = Profile::builtin(profile).expect("built-in profile");
    let gains =
        reference.apply(&Gains::tuned(&profile.name).expect("tuned gains for built-in profiles"));
    run(&RunSpec::new(scenario, &profile, controller, &gains))
        .expect("run starts")
        .metrics
}

/// The paper's reference (the reproduction of its tests).
fn fly(controller: ControllerKind, scenario: &str, profile: &str) -> Metrics {
    let scenario = Scenario::builtin(scenario).expect("built-in scenario");
    fly_with(controller, &scenario, profile, ReferenceKind::Paper)
}

fn sequence() -> Scenario {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../sim/scenarios/extra/sequence.toml"
    );
    Scenario::load(std::path::Path::new(path)).expect("sequence scenario")
}

#[test]
fn it2_is_stable_in_every_paper_scenario() {
    for scenario in Scenario::builtin_names() {
        let m = fly(ControllerKind::It2, scenario, "paper");
        assert!(m.stable, "it2 / {scenario}: {m:?}");
    }
}

#[test]
fn it2_leaves_no_steady_state_error_on_the_nominal_test() {
    let m = fly(ControllerKind::It2, "nominal", "paper");
    for (axis, e) in ["elevation", "pitch", "travel"].iter().zip(m.final_error) {
        assert!(e < 1e-3, "{axis} error {e} rad at the end: {m:?}");
    }
}

#[test]
fn every_controller_tracks_the_nominal_test_under_both_profiles() {
    for profile in ["paper", "rig"] {
        for c in ControllerKind::ALL {
            let m = fly(c, "nominal", profile);
            assert!(m.stable, "{c} / {profile}: {m:?}");
            assert!(
                m.last_second_error[0] < 0.05 && m.last_second_error[2] < 0.05,
                "{c} / {profile}: {m:?}"
            );
        }
    }
}

#[test]
fn every_controller_converges_on_the_flight_reference_under_the_paper_profile() {
    // What the vehicle flies: the nominal steps and the four-step sequence through the
    // acceleration- and jerk-limited reference.
    for scenario in [Scenario::builtin("nominal").expect("built-in"), sequence()] {
        for c in ControllerKind::ALL {
            let m = fly_with(c, &scenario, "paper", ReferenceKind::Flight);
            assert!(m.converged, "{c} / {}: {m:?}", scenario.name);
        }
    }
}

#[test]
fn every_controller_is_stable_on_the_flight_reference_under_the_rig_profile() {
    for scenario in [Scenario::builtin("nominal").expect("built-in"), sequence()] {
        for c in ControllerKind::ALL {
            let m = fly_with(c, &scenario, "rig", ReferenceKind::Flight);
            assert!(m.stable, "{c} / {}: {m:?}", scenario.name);
        }
    }
}

/// A ten-minute mission of 60 random set-points (10 s each, elevation −5…25°, travel changes
/// 30–120°) on the flight reference, the default controller: it ends converged with the pitch
/// inside its limit, under both profiles. Without the weights' leakage the rig's
/// rules that fire only in transients drift, and within ten minutes the travel and pitch
/// lock into a limit cycle at the rotor limits with the pitch at the stops (docs/control.md
/// §4.4); the tuner's two-minute mission does not show it.
#[test]
fn it2_flies_a_ten_minute_mission_without_drifting() {
    let mission = random_sequence(21, 60).expect("mission");
    for name in ["paper", "rig"] {
        let profile = Profile::builtin(name).expect("built-in profile");
        let gains = ReferenceKind::Flight.apply(&Gains::tuned(name).expect("tuned gains"));
        let spec = RunSpec::new(&mission, &profile, ControllerKind::It2, &gains);
        let (r, x) = run_with_extras(&spec).expect("run starts");
        let m = r.metrics;
        assert!(m.converged, "{name}: {:?}", m.last_second_error);
        // Inside the pitch-command limit (the rig's: 0.9 of its stops), and under `paper`
        // within the 1.0 rad of issue 7's mission target.
        assert!(
            x.max_pitch < x.pitch_envelope.min(1.0),
            "{name}: {}",
            x.max_pitch
        );
    }
}

#[test]
fn lqr_is_stable_in_every_paper_scenario() {
    for scenario in Scenario::builtin_names() {
        assert!(
            fly(ControllerKind::Lqr, scenario, "paper").stable,
            "lqr / {scenario}"
        );
    }
}

#[test]
fn doubled_mass_is_infeasible_on_the_rig_for_every_controller() {
    // Lifting off the table at −27.5° needs about 7.8 N; the rig's rotors give 5.7 N.
    for c in ControllerKind::ALL {
        let m = fly(c, "mass-double", "rig");
        assert!(
            !m.converged,
            "{c} cannot converge without the thrust: {m:?}"
        );
        assert!(m.final_error[0] > 0.5, "{c} stays on the table: {m:?}");
    }
}

#[test]
fn runs_are_deterministic() {
    let a = fly(ControllerKind::It2, "disturbance", "rig");
    let b = fly(ControllerKind::It2, "disturbance", "rig");
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

#[test]
fn travel_stays_controlled_when_the_plant_needs_reverse_thrust() {
    // The eq. 6 defect: a light counterweight makes G = g (M_h L_a − M_w L_w) > 0, so holding
    // the elevation needs v1 ≈ −G/L_a < 0. Eq. 6 with v1 floored at a positive value kept θ*
    // with v2's sign while u1 < 0 (S = sgn v1): travel feedback turned positive and ran away.
    let scenario = Scenario::builtin("nominal").expect("built-in scenario");
    let profile = Profile::builtin("paper").expect("built-in profile");
    let gains = ReferenceKind::Paper.apply(&Gains::tuned("paper").expect("tuned gains"));
    let nominal = heli_sim::HeliParams {
        m_w: 1.0,
        ..Default::default()
    };
    assert!(nominal.gravity_torque() > 0.0);
    for c in ControllerKind::ALL[..5].iter().copied() {
        let mut spec = RunSpec::new(&scenario, &profile, c, &gains);
        spec.nominal = nominal;
        let m = run(&spec).expect("run starts").metrics;
        eprintln!("{c}: {m:?}");
        // Controlled: no fault, every axis back near its reference over the last second (the
        // pitch may swing through the flip of θ* while v1 changes sign at start-up, so the
        // stability test's pitch bound is not the criterion here).
        assert_eq!(m.faults, 0, "{c}: {m:?}");
        assert!(m.last_second_error.iter().all(|e| *e < 0.05), "{c}: {m:?}");
    }
}

/// Every finite float of the gains multiplied by (1 + `rel`).
fn perturbed(gains: &Gains, rel: f64) -> Gains {
    fn walk(v: &mut toml::Value, rel: f64) {
        match v {
            toml::Value::Float(f) if f.is_finite() => *f *= 1.0 + rel,
            toml::Value::Table(t) => t.iter_mut().for_each(|(_, x)| walk(x, rel)),
            toml::Value::Array(a) => a.iter_mut().for_each(|x| walk(x, rel)),
            _ => {}
        }
    }
    let mut tree = toml::Value::try_from(gains).expect("gains serialise");
    walk(&mut tree, rel);
    let mut out: Gains = tree.try_into().expect("perturbed gains parse");
    // A file without reference limits means the default flight limits: keep the paper's
    // reference a paper's reference.
    if gains.reference.limits.is_none() {
        out.reference.limits = None;
    }
    out
}

#[test]
fn results_do_not_hinge_on_the_last_bits_of_the_gains() {
    // Deliverable 1's property: a relative 1e-12 change of every gain changes ζ_e by less
    // than 1e-9 relative and no outcome, on the nominal test under both references and the
    // step sequence under the flight reference. asmc's switching term may amplify the change
    // into its chattering, so only its outcome is held. The step sequence under the paper's
    // reference asks for far more pitch than any envelope (it2, t1 and adaptive exceed the
    // 1.4 rad pitch bound there and recover): its outcome is held too, its ζ_e within 1e-8
    // (measured: it2 3.2e-9, t1 6.1e-10, the others ≤ 2.2e-12).
    let profile = Profile::builtin("paper").expect("built-in profile");
    let tuned = Gains::tuned("paper").expect("tuned gains");
    let nominal = Scenario::builtin("nominal").expect("built-in scenario");
    let cases = [
        (&nominal, ReferenceKind::Paper, 1e-9),
        (&nominal, ReferenceKind::Flight, 1e-9),
        (&sequence(), ReferenceKind::Paper, 1e-8),
        (&sequence(), ReferenceKind::Flight, 1e-9),
    ];
    let mut failures = Vec::new();
    for (scenario, reference, tolerance) in cases {
        let gains = reference.apply(&tuned);
        let shifted = perturbed(&gains, 1e-12);
        for c in ControllerKind::ALL {
            let a = run(&RunSpec::new(scenario, &profile, c, &gains))
                .expect("run")
                .metrics;
            let b = run(&RunSpec::new(scenario, &profile, c, &shifted))
                .expect("run")
                .metrics;
            let rel = (a.zeta_e - b.zeta_e).abs() / a.zeta_e;
            let what = format!("{c} / {} / {reference:?} reference", scenario.name);
            eprintln!(
                "{what}: ζ_e {} rel change {rel:.2e}, stable {} converged {}",
                a.zeta_e, a.stable, a.converged
            );
            if (a.stable, a.converged) != (b.stable, b.converged) {
                failures.push(format!("{what}: outcome {a:?} vs {b:?}"));
            }
            if c != ControllerKind::Asmc && (rel.is_nan() || rel >= tolerance) {
                failures.push(format!("{what}: ζ_e moved by {rel:e}"));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
