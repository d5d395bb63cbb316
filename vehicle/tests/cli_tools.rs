//! Process-level tests of the measuring subcommands (`evaluate`, `montecarlo`, `tune`):
//! what a user sees on stdout/stderr, exit codes, files written. Kept fast with a 1 s
//! scenario file and few controllers.

// Test helpers outside #[test] functions unwrap too: a failure there is a failed test.
#![allow(clippy::unwrap_used)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

const BIN: &str = env!("CARGO_BIN_EXE_heli-vehicle");

/// A fresh directory for one test, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("heli-cli-{name}-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        Self(dir)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// The nominal test shortened to 1 s (100 control ticks).
fn tiny_scenario(dir: &Path) -> String {
    let path = dir.join("tiny.toml");
    std::fs::write(
        &path,
        "name = \"tiny\"\ndescription = \"1 s nominal\"\nduration = 1.0\n\n\
         [[steps]]\nt = 0.0\nelevation = 0.3\ntravel = 1.0\n",
    )
    .unwrap();
    path.display().to_string()
}

fn heli(args: &[&str], threads: Option<&str>) -> Output {
    let mut c = Command::new(BIN);
    c.args(args);
    if let Some(n) = threads {
        c.env("RAYON_NUM_THREADS", n);
    }
    c.output().unwrap()
}

/// `evaluate` of it2 and pid on `scenario` under `profile`, with `more` arguments.
fn evaluate_it2_and_pid(scenario: &str, profile: &str, more: &[&str]) -> Output {
    let mut args = vec![
        "evaluate",
        "--scenario",
        scenario,
        "--controller",
        "it2",
        "--controller",
        "pid",
        "--profile",
        profile,
    ];
    args.extend_from_slice(more);
    heli(&args, None)
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

#[test]
fn evaluate_json_is_exactly_one_object_with_the_rows() {
    let dir = TempDir::new("json");
    let s = tiny_scenario(&dir.0);
    let o = evaluate_it2_and_pid(&s, "paper", &["--reference", "paper", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(
        text.lines().count(),
        1,
        "one line of JSON, nothing else: {text}"
    );
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 2);
    for (row, c) in rows.iter().zip(["it2", "pid"]) {
        assert_eq!(row["scenario"], "tiny");
        assert_eq!(row["profile"], "paper");
        assert_eq!(row["controller"], c);
        assert!(row["zeta_e"].as_f64().unwrap() > 0.0);
        assert!(row["zeta_c"].as_f64().unwrap() > 0.0);
        assert!(row["stable"].is_boolean());
    }
    assert_eq!(rows[1]["zeta_e_vs_pid"], 1.0);
    assert!(
        rows[0]["paper_zeta_e"].is_null(),
        "Table 3 is for the nominal test only"
    );
}

#[test]
fn evaluate_table_shows_paper_figures_on_the_nominal_paper_rows() {
    let o = evaluate_it2_and_pid("nominal", "paper", &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("nominal · paper"), "{text}");
    let it2 = text
        .lines()
        .find(|l| l.trim_start().starts_with("it2"))
        .unwrap();
    assert!(it2.contains("0.03000") && it2.contains("11000"), "{it2}");
    assert!(text.contains("0.375") && text.contains("0.95"));
}

#[test]
fn evaluate_out_writes_csv_series_and_png_figures() {
    let dir = TempDir::new("out");
    let s = tiny_scenario(&dir.0);
    let out = dir.0.join("figs");
    let o = evaluate_it2_and_pid(&s, "rig", &["--out", out.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    serde_json::from_str::<serde_json::Value>(&stdout(&o))
        .expect("stdout stays pure JSON with --out");
    let csv = std::fs::read_to_string(out.join("tiny_rig_it2.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 101, "header + 100 ticks");
    assert!(
        lines[0]
            .starts_with("t,elevation,pitch,travel,elevation_ref,pitch_ref,travel_ref,e_elevation")
    );
    assert!(
        lines[0].contains(",v1,v2,u2,ff,fb,w0"),
        "it2 records its weights: {}",
        lines[0]
    );
    let fields = lines[0].split(',').count();
    assert!(lines[1..].iter().all(|l| l.split(',').count() == fields));
    for f in [
        "tiny_rig_it2.png",
        "tiny_rig_it2_weights.png",
        "tiny_rig_pid.png",
        "comparison_tiny_rig.png",
    ] {
        let bytes = std::fs::read(out.join(f)).unwrap_or_else(|e| panic!("{f}: {e}"));
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "{f}");
    }
    assert!(
        !out.join("tiny_rig_pid_weights.png").exists(),
        "pid adapts no weights"
    );
    assert!(out.join("table.json").exists() && out.join("table.txt").exists());
}

#[test]
fn evaluate_refuses_bad_input_naming_it() {
    let o = heli(&["evaluate", "--controller", "nope"], None);
    assert_eq!(o.status.code(), Some(2));
    let e = stderr(&o);
    assert!(
        e.contains("nope") && e.contains("it2") && e.contains("pid"),
        "{e}"
    );

    let o = heli(&["evaluate", "--scenario", "/nonexistent/s.toml"], None);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("/nonexistent/s.toml"), "{}", stderr(&o));
    assert!(o.stdout.is_empty());

    let o = heli(&["evaluate", "--profile", "moon"], None);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("moon"), "{}", stderr(&o));

    let dir = TempDir::new("badgains");
    let g = dir.0.join("g.toml");
    std::fs::write(&g, "[bogus]\n").unwrap();
    let o = heli(&["evaluate", "--gains", g.to_str().unwrap()], None);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("g.toml"), "{}", stderr(&o));
}

#[test]
fn montecarlo_is_deterministic_across_thread_counts() {
    let dir = TempDir::new("mc");
    let s = tiny_scenario(&dir.0);
    let args = [
        "montecarlo",
        "--runs",
        "6",
        "--seed",
        "3",
        "--scenario",
        &s,
        "--controller",
        "it2",
        "--controller",
        "pid",
        "--json",
    ];
    let one = heli(&args, Some("1"));
    let two = heli(&args, Some("2"));
    assert!(one.status.success(), "{}", stderr(&one));
    assert_eq!(stdout(&one), stdout(&two));
    let v: serde_json::Value = serde_json::from_str(&stdout(&one)).unwrap();
    assert_eq!(v["runs"], 6);
    assert_eq!(v["spread"], 0.2);
    let c = v["controllers"].as_array().unwrap();
    assert_eq!(c.len(), 2);
    assert_eq!(c[0]["controller"], "it2");
    for key in ["stable_share", "zeta_e", "zeta_c"] {
        assert!(c[0].get(key).is_some(), "{key}");
    }
    assert!(c[0]["zeta_e"]["p50"].is_number() || c[0]["zeta_e"]["p50"].is_null());

    let other = heli(
        &[
            "montecarlo",
            "--runs",
            "6",
            "--seed",
            "4",
            "--scenario",
            &s,
            "--controller",
            "it2",
            "--json",
        ],
        None,
    );
    assert_ne!(stdout(&other), stdout(&one));

    let text = heli(
        &[
            "montecarlo",
            "--runs",
            "2",
            "--scenario",
            &s,
            "--controller",
            "it2",
        ],
        None,
    );
    assert!(text.status.success());
    assert!(stdout(&text).contains("stable") && stdout(&text).contains("p95"));
}

#[test]
fn montecarlo_draw_flies_one_draw_as_the_study_flew_it_and_writes_its_series() {
    let dir = TempDir::new("mc-draw");
    let s = tiny_scenario(&dir.0);
    let common = [
        "montecarlo",
        "--seed",
        "3",
        "--scenario",
        &s,
        "--controller",
        "it2",
    ];
    let all = heli(&[&common[..], &["--runs", "6", "--draws"]].concat(), None);
    assert!(all.status.success(), "{}", stderr(&all));
    let text = stdout(&all);
    let first = text.lines().next().expect("some draw of six is feasible");
    let v: serde_json::Value = serde_json::from_str(first).unwrap();
    let index = v["draw"].to_string();
    let out = dir.0.join("one");
    let out_arg = out.display().to_string();
    let one = heli(
        &[&common[..], &["--draw", &index, "--out", &out_arg]].concat(),
        None,
    );
    assert!(one.status.success(), "{}", stderr(&one));
    assert_eq!(
        stdout(&one).trim_end(),
        first,
        "the same run as in the study"
    );
    let stem = format!("draw{index}_paper_it2");
    let csv = std::fs::read_to_string(out.join(format!("{stem}.csv"))).unwrap();
    assert!(csv.starts_with("t,elevation,pitch,travel,"));
    assert_eq!(csv.lines().count(), 101, "header and 100 ticks");
    for f in [format!("{stem}.png"), format!("{stem}_weights.png")] {
        assert!(out.join(&f).metadata().unwrap().len() > 1000, "{f}");
    }
    let no_draw = heli(&["montecarlo", "--runs", "2", "--out", &out_arg], None);
    assert_eq!(no_draw.status.code(), Some(2), "--out needs --draw");
}

#[test]
fn montecarlo_refuses_bad_settings_naming_them() {
    for (args, needle) in [
        (vec!["montecarlo", "--runs", "2", "--spread", "1.5"], "1.5"),
        (vec!["montecarlo", "--runs", "0"], "--runs 0"),
        (vec!["montecarlo", "--runs", "2", "--disturbance=-1"], "-1"),
    ] {
        let o = heli(&args, None);
        assert_eq!(o.status.code(), Some(1), "{args:?}");
        assert!(stderr(&o).contains(needle), "{args:?}: {}", stderr(&o));
    }
    let o = heli(&["montecarlo"], None);
    assert_eq!(o.status.code(), Some(2), "--runs is required");
}

#[test]
fn tune_writes_a_gains_file_with_a_reproducible_header() {
    let dir = TempDir::new("tune");
    let out = dir.0.join("pid.toml");
    let args = [
        "tune",
        "--controller",
        "pid",
        "--budget",
        "2",
        "--seed",
        "5",
        "--out",
        out.to_str().unwrap(),
    ];
    let o = heli(&args, None);
    assert!(o.status.success(), "{}", stderr(&o));
    let first = std::fs::read_to_string(&out).unwrap();
    assert!(
        first.contains("# tune: controller=pid profiles=paper budget=2 seed=5"),
        "{first}"
    );
    let again = heli(&args, None);
    assert!(again.status.success());
    assert_eq!(
        std::fs::read_to_string(&out).unwrap(),
        first,
        "same seed, same file"
    );
    // The file is a valid gains file for every subcommand.
    let o = heli(
        &[
            "evaluate",
            "--scenario",
            &tiny_scenario(&dir.0),
            "--controller",
            "pid",
            "--profile",
            "paper",
            "--gains",
            out.to_str().unwrap(),
            "--json",
        ],
        None,
    );
    assert!(o.status.success(), "{}", stderr(&o));

    let o = heli(&["tune", "--controller", "pid", "--budget", "0"], None);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("--budget 0"));
}

#[test]
fn controllers_lists_every_kind_in_ctrl_type_order_with_its_free_gains() {
    let o = heli(&["controllers"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let names: Vec<String> = stdout(&o).lines().map(str::to_string).collect();
    let kinds = heli_vehicle::control::registry::ControllerKind::ALL.map(|k| k.name().to_string());
    assert_eq!(names, kinds);
    let o = heli(&["controllers", "--json", "--profile", "rig"], None);
    assert!(o.status.success(), "{}", stderr(&o));
    let doc: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let list = doc["controllers"].as_array().unwrap();
    assert_eq!(list.len(), kinds.len());
    for (i, (c, name)) in list.iter().zip(&kinds).enumerate() {
        assert_eq!(
            (c["index"].as_u64(), c["name"].as_str()),
            (Some(i as u64), Some(name.as_str()))
        );
        let free = c["free_gains"].as_array().unwrap();
        assert!(!free.is_empty(), "{name}");
        for g in free {
            let (v, lo, hi) = (g["value"].as_f64(), g["min"].as_f64(), g["max"].as_f64());
            assert!(lo <= hi && v.is_some(), "{name}: {g}");
        }
    }
}
