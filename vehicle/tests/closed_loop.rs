//! Closed-loop tracking with the checked-in tuned gains: what docs/evaluation.md reports is
//! what these tests hold the controllers to.

use heli_sim::{Profile, Scenario};
use heli_vehicle::control::registry::{CONTROLLERS, Gains};
use heli_vehicle::eval::{Metrics, RunSpec, run};

fn fly(controller: &str, scenario: &str, profile: &str) -> Metrics {
    let scenario = Scenario::builtin(scenario).expect("built-in scenario");
    let profile = Profile::builtin(profile).expect("built-in profile");
    let gains = Gains::tuned(&profile.name).expect("tuned gains for built-in profiles");
    run(&RunSpec::new(&scenario, &profile, controller, &gains))
        .expect("run starts")
        .metrics
}

#[test]
fn it2_is_stable_in_every_paper_scenario() {
    for scenario in Scenario::builtin_names() {
        let m = fly("it2", scenario, "paper");
        assert!(m.stable, "it2 / {scenario}: {m:?}");
    }
}

#[test]
fn it2_leaves_no_steady_state_error_on_the_nominal_test() {
    let m = fly("it2", "nominal", "paper");
    for (axis, e) in ["elevation", "pitch", "travel"].iter().zip(m.final_error) {
        assert!(e < 1e-3, "{axis} error {e} rad at the end: {m:?}");
    }
}

#[test]
fn every_controller_tracks_the_nominal_test_under_both_profiles() {
    for profile in ["paper", "rig"] {
        for c in CONTROLLERS {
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
fn lqr_is_stable_in_every_paper_scenario() {
    for scenario in Scenario::builtin_names() {
        assert!(fly("lqr", scenario, "paper").stable, "lqr / {scenario}");
    }
}

#[test]
fn doubled_mass_is_infeasible_on_the_rig_for_every_controller() {
    // Lifting off the table at −27.5° needs about 7.8 N; the rig's rotors give 5.7 N.
    for c in CONTROLLERS {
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
    let a = fly("it2", "disturbance", "rig");
    let b = fly("it2", "disturbance", "rig");
    assert_eq!(format!("{a:?}"), format!("{b:?}"));
}

#[test]
fn travel_stays_controlled_when_the_plant_needs_reverse_thrust() {
    // The eq. 6 defect: a light counterweight makes G = g (M_h L_a − M_w L_w) > 0, so holding
    // the elevation needs v1 ≈ −G/L_a < 0. Eq. 6 with v1 floored at a positive value kept θ*
    // with v2's sign while u1 < 0 (S = sgn v1): travel feedback turned positive and ran away.
    let scenario = Scenario::builtin("nominal").expect("built-in scenario");
    let profile = Profile::builtin("paper").expect("built-in profile");
    let gains = Gains::tuned("paper").expect("tuned gains");
    let nominal = heli_sim::HeliParams {
        m_w: 1.0,
        ..Default::default()
    };
    assert!(nominal.gravity_torque() > 0.0);
    for c in ["it2", "t1", "pid", "adaptive", "asmc"] {
        let mut spec = RunSpec::new(&scenario, &profile, c, &gains);
        spec.nominal = nominal.clone();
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
    tree.try_into().expect("perturbed gains parse")
}

#[test]
fn results_do_not_hinge_on_the_last_bits_of_the_gains() {
    // Deliverable 1's property: a relative 1e-12 change of every gain changes ζ_e by less
    // than 1e-9 relative and no outcome, on the nominal test and the step sequence. asmc's
    // switching term may amplify the change into its chattering, so only its outcome is held.
    let profile = Profile::builtin("paper").expect("built-in profile");
    let gains = Gains::tuned("paper").expect("tuned gains");
    let shifted = perturbed(&gains, 1e-12);
    let sequence = concat!(env!("CARGO_MANIFEST_DIR"), "/../sim/scenarios/extra/sequence.toml");
    let scenarios = [
        Scenario::builtin("nominal").expect("built-in scenario"),
        Scenario::load(std::path::Path::new(sequence)).expect("sequence scenario"),
    ];
    let mut failures = Vec::new();
    for scenario in &scenarios {
        for c in CONTROLLERS {
            let a = run(&RunSpec::new(scenario, &profile, c, &gains)).expect("run").metrics;
            let b = run(&RunSpec::new(scenario, &profile, c, &shifted)).expect("run").metrics;
            let rel = (a.zeta_e - b.zeta_e).abs() / a.zeta_e;
            eprintln!(
                "{c} / {}: ζ_e {} rel change {rel:.2e}, stable {} converged {}",
                scenario.name, a.zeta_e, a.stable, a.converged
            );
            if (a.stable, a.converged) != (b.stable, b.converged) {
                failures.push(format!("{c} / {}: outcome {a:?} vs {b:?}", scenario.name));
            }
            if *c != "asmc" && !(rel < 1e-9) {
                failures.push(format!("{c} / {}: ζ_e moved by {rel:e}", scenario.name));
            }
        }
    }
    assert!(failures.is_empty(), "{failures:#?}");
}
