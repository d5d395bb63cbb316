//! Every shipped profile and scenario file loads and validates; built-ins match their files;
//! malformed files (bad TOML, unknown fields, NaN, out-of-range values) give clear errors.

// Test helpers may panic on unexpected results: that is how a test fails.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};

use heli_sim::{Axis, DisturbanceKind, HeliParams, Profile, Scenario, SimError};

fn toml_files(dir: &str) -> Vec<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join(dir);
    let mut files: Vec<PathBuf> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|x| x == "toml"))
        .collect();
    files.sort();
    files
}

#[test]
fn every_profile_file_loads_and_validates() {
    let files = toml_files("profiles");
    assert!(files.len() >= 2);
    for f in files {
        let p = Profile::load(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(
            Some(p.name.as_str()),
            f.file_stem().and_then(|s| s.to_str())
        );
        assert!(!p.description.is_empty());
    }
}

#[test]
fn every_scenario_file_loads_and_validates() {
    let files = toml_files("scenarios");
    assert_eq!(files.len(), 4);
    for f in files {
        let s = Scenario::load(&f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        assert_eq!(
            Some(s.name.as_str()),
            f.file_stem().and_then(|s| s.to_str())
        );
        assert!(!s.description.is_empty());
    }
}

#[test]
fn builtins_match_their_names_and_resolve() {
    assert_eq!(Profile::builtin_names(), ["paper", "rig"]);
    for name in Profile::builtin_names() {
        assert_eq!(&Profile::builtin(name).unwrap().name, name);
        assert_eq!(&Profile::resolve(name).unwrap().name, name);
    }
    assert_eq!(
        Scenario::builtin_names(),
        ["nominal", "mass-double", "mass-half", "disturbance"]
    );
    for name in Scenario::builtin_names() {
        assert_eq!(&Scenario::builtin(name).unwrap().name, name);
        assert_eq!(&Scenario::resolve(name).unwrap().name, name);
    }
    let paper: Vec<String> = Scenario::paper().into_iter().map(|s| s.name).collect();
    assert_eq!(paper, Scenario::builtin_names());
}

#[test]
fn resolve_takes_a_path_too() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/profiles/rig-noisy.toml");
    assert_eq!(Profile::resolve(path).unwrap().name, "rig-noisy");
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenarios/mass-half.toml");
    assert_eq!(Scenario::resolve(path).unwrap().name, "mass-half");
}

#[test]
fn unknown_names_list_the_builtins_and_missing_paths_say_so() {
    let e = Profile::resolve("rigg").unwrap_err();
    assert!(matches!(e, SimError::UnknownBuiltin { .. }));
    assert!(e.to_string().contains("paper, rig"), "{e}");
    let e = Scenario::resolve("nominall").unwrap_err();
    assert!(
        e.to_string()
            .contains("nominal, mass-double, mass-half, disturbance"),
        "{e}"
    );
    let e = Profile::resolve("no/such/profile.toml").unwrap_err();
    assert!(matches!(e, SimError::Io { .. }), "{e}");
    assert!(e.to_string().contains("no/such/profile.toml"), "{e}");
}

#[test]
fn paper_profile_is_the_idealised_setting() {
    let p = Profile::builtin("paper").unwrap();
    assert_eq!(p.physics_rate_hz, 1000.0);
    assert_eq!(p.sensors.counts_per_rev, None);
    assert!(p.sensors.rates_available);
    assert_eq!(p.rotors.thrust_max, f64::INFINITY);
    assert_eq!(p.rotors.thrust_min, f64::NEG_INFINITY);
    assert_eq!(p.rotors.lag_tau, 0.0);
    assert_eq!(p.stops, None);
    assert_eq!(p.initial, [0.0; 3]);
}

#[test]
fn rig_profile_has_the_quanser_numbers() {
    let p = Profile::builtin("rig").unwrap();
    assert_eq!(p.sensors.counts_per_rev, Some([4096, 4096, 8192]));
    assert!(!p.sensors.rates_available);
    assert_eq!((p.rotors.thrust_min, p.rotors.thrust_max), (-2.85, 2.85));
    let s = p.stops.unwrap();
    assert!((s.elevation_min.to_degrees() - -27.5).abs() < 0.01);
    assert!(((s.elevation_max - s.elevation_min).to_degrees() - 63.5).abs() < 0.01);
    assert!((s.pitch_max.to_degrees() - 32.0).abs() < 1e-9);
    assert_eq!(s.pitch_min, -s.pitch_max);
    assert_eq!(p.initial, [s.elevation_min, 0.0, 0.0]);
}

#[test]
fn omitted_rotor_limits_mean_unlimited() {
    let p = Profile::from_toml_str(
        "name = \"x\"\ndescription = \"d\"\ninitial = [0.0, 0.0, 0.0]\n\
         [sensors]\nrates_available = false\n",
    )
    .unwrap();
    assert_eq!(p.rotors.thrust_max, f64::INFINITY);
    assert_eq!(p.rotors.thrust_min, f64::NEG_INFINITY);
    assert_eq!(p.physics_rate_hz, 1000.0);
    assert_eq!(p.sensors.noise_std, [0.0; 3]);
}

#[test]
fn scenarios_hold_the_documented_readings() {
    let nominal = Scenario::builtin("nominal").unwrap();
    assert_eq!(nominal.duration, 10.0);
    assert_eq!(nominal.steps.len(), 1);
    let s = nominal.steps[0];
    assert_eq!((s.t, s.elevation, s.travel), (0.0, 0.3, 1.0));
    assert!(nominal.disturbances.is_empty());
    assert_eq!(
        nominal.plant_params(&HeliParams::default()),
        HeliParams::default()
    );

    let double = Scenario::builtin("mass-double").unwrap();
    let p = double.plant_params(&HeliParams::default());
    assert_eq!(p, HeliParams::default().scaled(2.0, 2.0));
    assert!((p.hover_thrust() - 8.829).abs() < 1e-9);
    let half = Scenario::builtin("mass-half").unwrap();
    assert_eq!(
        half.plant_params(&HeliParams::default()),
        HeliParams::default().scaled(0.5, 0.5)
    );

    let d = Scenario::builtin("disturbance").unwrap();
    let got: Vec<(f64, Axis)> = d.disturbances.iter().map(|d| (d.t, d.axis)).collect();
    assert_eq!(
        got,
        [
            (2.0, Axis::Travel),
            (3.0, Axis::Elevation),
            (4.0, Axis::Pitch)
        ]
    );
    for x in &d.disturbances {
        assert_eq!(
            x.kind,
            DisturbanceKind::Acceleration {
                magnitude: 1.0,
                duration: None
            }
        );
    }
}

#[test]
fn inertia_factor_overrides_mass_factor_for_inertias() {
    let s = Scenario::from_toml_str(
        "name = \"m\"\ndescription = \"d\"\nduration = 1.0\nmass_factor = 2.0\n\
         inertia_factor = 1.0\n",
    )
    .unwrap();
    let p = s.plant_params(&HeliParams::default());
    assert_eq!(p.m_h, 2.0 * 1.42);
    assert_eq!(p.j_elevation, 1.0348);
}

#[test]
fn scenario_survives_a_toml_round_trip() {
    for s in Scenario::paper() {
        let text = toml::to_string(&s).unwrap();
        assert_eq!(Scenario::from_toml_str(&text).unwrap(), s, "{text}");
    }
    let text = "name = \"x\"\ndescription = \"d\"\nduration = 5.0\n\
                [[disturbances]]\nt = 1.0\naxis = \"pitch\"\nkind = \"acceleration\"\n\
                magnitude = 0.5\nduration = 0.2\n\
                [[disturbances]]\nt = 2.0\naxis = \"travel\"\nkind = \"displacement\"\n\
                magnitude = 1.0\n";
    let s = Scenario::from_toml_str(text).unwrap();
    assert_eq!(
        Scenario::from_toml_str(&toml::to_string(&s).unwrap()).unwrap(),
        s
    );
    assert_eq!(
        s.disturbances[1].kind,
        DisturbanceKind::Displacement { magnitude: 1.0 }
    );
}

#[test]
fn profile_survives_a_toml_round_trip_including_infinity() {
    for name in Profile::builtin_names() {
        let p = Profile::builtin(name).unwrap();
        let text = toml::to_string(&p).unwrap();
        assert_eq!(Profile::from_toml_str(&text).unwrap(), p, "{text}");
    }
}

fn profile_error(text: &str) -> String {
    Profile::from_toml_str(text).unwrap_err().to_string()
}

fn rig_with(from: &str, to: &str) -> String {
    let rig = include_str!("../profiles/rig.toml");
    assert!(rig.contains(from), "rig.toml has no `{from}`");
    rig.replacen(from, to, 1)
}

#[test]
fn bad_toml_reports_where() {
    let e = profile_error("name = \"x\"\ndescription = \n");
    assert!(e.contains("line 2"), "{e}");
}

#[test]
fn unknown_fields_are_refused_by_name() {
    let e = profile_error(&rig_with(
        "lag_tau = 0.05",
        "lag_tau = 0.05\nlag_tau_s = 1.0",
    ));
    assert!(e.contains("lag_tau_s"), "{e}");
    let e = profile_error(&rig_with("physics_rate_hz", "colour = 1\nphysics_rate_hz"));
    assert!(e.contains("colour"), "{e}");
    let e =
        Scenario::from_toml_str("name = \"x\"\ndescription = \"d\"\nduration = 1.0\nmass = 2.0\n")
            .unwrap_err()
            .to_string();
    assert!(e.contains("mass"), "{e}");
}

#[test]
fn nan_and_out_of_range_profile_values_name_the_field() {
    let cases = [
        ("lag_tau = 0.05", "lag_tau = nan", "rotors.lag_tau"),
        ("lag_tau = 0.05", "lag_tau = -1.0", "rotors.lag_tau"),
        (
            "physics_rate_hz = 1000.0",
            "physics_rate_hz = 0.0",
            "physics_rate_hz",
        ),
        (
            "physics_rate_hz = 1000.0",
            "physics_rate_hz = inf",
            "physics_rate_hz",
        ),
        ("thrust_max = 2.85", "thrust_max = nan", "rotors.thrust_max"),
        (
            "thrust_min = -2.85",
            "thrust_min = 1.0",
            "rotors.thrust_min",
        ),
        (
            "noise_std = [0.0, 0.0, 0.0]",
            "noise_std = [0.0, nan, 0.0]",
            "noise_std[pitch]",
        ),
        (
            "[4096, 4096, 8192]",
            "[4096, 0, 8192]",
            "counts_per_rev[pitch]",
        ),
        (
            "pitch_min = -0.5585053606381855",
            "pitch_min = 0.6",
            "stops.pitch_max",
        ),
        (
            "elevation_max = 0.6283185307179586",
            "elevation_max = nan",
            "stops.elevation_max",
        ),
        (
            "initial = [-0.48, 0.0, 0.0]",
            "initial = [-0.6, 0.0, 0.0]",
            "initial[elevation]",
        ),
        (
            "initial = [-0.48, 0.0, 0.0]",
            "initial = [-0.48, 0.0, inf]",
            "initial[travel]",
        ),
    ];
    for (from, to, field) in cases {
        let e = profile_error(&rig_with(from, to));
        assert!(
            e.contains(field),
            "`{to}`: error does not name {field}: {e}"
        );
        assert!(e.contains("profile rig"), "{e}");
    }
}

#[test]
fn negative_counts_are_a_type_error() {
    let e = profile_error(&rig_with("[4096, 4096, 8192]", "[4096, -1, 8192]"));
    assert!(e.contains("counts_per_rev"), "{e}");
}

fn scenario_error(body: &str) -> String {
    let text = format!("name = \"s\"\ndescription = \"d\"\n{body}");
    Scenario::from_toml_str(&text).unwrap_err().to_string()
}

#[test]
fn invalid_scenarios_name_the_field() {
    let step = "[[steps]]\nt = 0.0\nelevation = 0.3\ntravel = 1.0\n";
    let accel = "[[disturbances]]\naxis = \"pitch\"\nkind = \"acceleration\"\nmagnitude = 1.0\n";
    let cases = [
        ("duration = nan\n".to_string(), "duration"),
        ("duration = -1.0\n".to_string(), "duration"),
        (
            "duration = 1.0\nmass_factor = 0.0\n".to_string(),
            "mass_factor",
        ),
        (
            "duration = 1.0\ninertia_factor = nan\n".to_string(),
            "inertia_factor",
        ),
        (format!("duration = 1.0\n{step}{step}"), "steps[1].t"),
        (
            format!("duration = 1.0\n{}", step.replace("0.3", "nan")),
            "steps[0].elevation",
        ),
        (
            format!("duration = 1.0\n{}", step.replace("t = 0.0", "t = 2.0")),
            "steps[0].t",
        ),
        (
            format!("duration = 1.0\n{accel}t = nan\n"),
            "disturbances[0].t",
        ),
        (
            format!("duration = 1.0\n{accel}t = 0.5\nduration = 0.0\n"),
            "disturbances[0].duration",
        ),
        (
            format!("duration = 1.0\n{}t = 0.5\n", accel.replace("1.0", "inf")),
            "magnitude",
        ),
    ];
    for (body, field) in cases {
        let e = scenario_error(&body);
        assert!(
            e.contains(field),
            "error does not name {field}: {e}\n{body}"
        );
    }
}

#[test]
fn malformed_disturbances_are_explained() {
    let e = scenario_error(
        "duration = 1.0\n[[disturbances]]\nt = 0.5\naxis = \"roll\"\nkind = \"acceleration\"\n\
         magnitude = 1.0\n",
    );
    assert!(e.contains("roll") && e.contains("elevation"), "{e}");
    let e = scenario_error(
        "duration = 1.0\n[[disturbances]]\nt = 0.5\naxis = \"pitch\"\nkind = \"displacement\"\n\
         magnitude = 1.0\nduration = 0.1\n",
    );
    assert!(e.contains("duration"), "{e}");
    let e = scenario_error(
        "duration = 1.0\n[[disturbances]]\nt = 0.5\naxis = \"pitch\"\nkind = \"kick\"\n\
         magnitude = 1.0\n",
    );
    assert!(e.contains("kick"), "{e}");
}

#[test]
fn missing_files_name_the_path() {
    let e = Scenario::load(Path::new("/nonexistent/x.toml")).unwrap_err();
    assert!(e.to_string().contains("/nonexistent/x.toml"), "{e}");
}

#[test]
fn rig_noisy_is_the_rig_plus_noise_through_extends() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/profiles/rig-noisy.toml");
    let noisy = Profile::resolve(path).unwrap();
    let mut rig = Profile::builtin("rig").unwrap();
    assert_ne!(noisy.sensors.noise_std, rig.sensors.noise_std);
    rig.name = noisy.name.clone();
    rig.description = noisy.description.clone();
    rig.sensors.noise_std = noisy.sensors.noise_std;
    assert_eq!(noisy, rig, "everything but the noise comes from the rig");
}

#[test]
fn extends_overrides_nested_tables_key_by_key_and_still_validates() {
    let p =
        Profile::from_toml_str("extends = \"rig\"\nname = \"weak\"\n[rotors]\nthrust_max = 2.0\n")
            .unwrap();
    assert_eq!(p.rotors.thrust_max, 2.0);
    assert_eq!(
        p.rotors.thrust_min, -2.85,
        "the rest of [rotors] is the rig's"
    );
    assert!(p.stops.is_some());
    let e = Profile::from_toml_str("extends = \"rig\"\n[rotors]\nlag_tau = nan\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("lag_tau"), "{e}");
    let s = Scenario::from_toml_str("extends = \"nominal\"\nname = \"long\"\nduration = 20.0\n")
        .unwrap();
    assert_eq!(s.steps, Scenario::builtin("nominal").unwrap().steps);
    assert_eq!(s.duration, 20.0);
}

#[test]
fn extends_names_only_builtins_and_typos_are_explained() {
    let e = Profile::from_toml_str("extends = \"rgi\"\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("rgi") && e.contains("paper, rig"), "{e}");
    let e = Profile::from_toml_str("extends = 3\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("extends"), "{e}");
    let e = Profile::from_toml_str("extends = \"rig\"\nbogus = 1\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("bogus"), "unknown fields still refused: {e}");
}
