//! The file loaders: the vehicle's `--params` file (through the real start-up path, from a
//! real file) and the ground station's mission files (our TOML and QGC WPL 110).
//!
//! Invariants: loading never panics; a parameter file that loads renders to text that loads
//! back to the same values (bit for bit), and the start-up store it gives is inside every
//! parameter's range; a mission that loads maps to mission items that map back to the same
//! steps (to f32 precision, the items' type), and renders to a file of its format that loads
//! back with as many steps.

use std::path::PathBuf;

use heli_gcs::mission_file::{self, Step, toml_file, wpl};
use heli_vehicle::params::file;
use heli_vehicle::run::setup::load_params;

thread_local! {
    /// One scratch file per thread (tests run on several threads; libFuzzer on one).
    static SCRATCH: PathBuf = {
        // tmpfs when there is one: the loader reads a real file on every execution.
        let base = if std::path::Path::new("/dev/shm").is_dir() {
            PathBuf::from("/dev/shm")
        } else {
            std::env::temp_dir()
        };
        base.join(format!(
            "heli-fuzz-{}-{:?}.toml",
            std::process::id(),
            std::thread::current().id()
        ))
    };
}

/// Runs `f` on the scratch file holding `data`, then removes the file (and the loader's
/// temporary files next to it never exist: nothing here saves).
fn with_scratch(data: &[u8], f: impl FnOnce(&std::path::Path)) {
    SCRATCH.with(|path| {
        std::fs::write(path, data).expect("scratch file writable");
        f(path);
        let _ = std::fs::remove_file(path);
    });
}

fn same_bits(
    a: &std::collections::BTreeMap<String, f64>,
    b: &std::collections::BTreeMap<String, f64>,
) -> bool {
    a.len() == b.len()
        && a.iter()
            .zip(b)
            .all(|((ka, va), (kb, vb))| ka == kb && va.to_bits() == vb.to_bits())
}

/// The `--params` file loader and the start-up path with `data` as the file.
pub fn params_file(data: &[u8]) {
    with_scratch(data, |path| {
        let profile = heli_sim::Profile::builtin("paper").expect("built in");
        let start = load_params(&profile, Some(path), None);
        crate::rig::params_in_range(&start.store);
        if let Ok(Some(values)) = file::load(path) {
            std::fs::write(path, file::render(&values)).expect("scratch file writable");
            match file::load(path) {
                Ok(Some(again)) => {
                    assert!(same_bits(&values, &again), "render/load changed values")
                }
                other => panic!("rendered parameter file does not load: {other:?}"),
            }
        }
    });
}

fn close(a: f64, b: f64) -> bool {
    // f32 keeps 24 bits: relative 2^-23, and values below f32's normal range go to 0.
    (a - b).abs() <= 1.2e-7 * a.abs().max(b.abs()) + 1.2e-38
}

fn same_step(a: &Step, b: &Step) -> bool {
    match (a, b) {
        (
            Step::Attitude {
                elevation: e1,
                travel: t1,
                hold: h1,
            },
            Step::Attitude {
                elevation: e2,
                travel: t2,
                hold: h2,
            },
        ) => close(*e1, *e2) && close(*t1, *t2) && close(*h1, *h2),
        (Step::Delay { seconds: s1 }, Step::Delay { seconds: s2 }) => close(*s1, *s2),
        _ => false,
    }
}

/// The mission loaders: the first byte picks the format (even: TOML, odd: QGC WPL), the rest
/// is the file's text.
pub fn mission_file(data: &[u8]) {
    let Some((&which, text)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(text) else {
        return; // the loader refuses non-UTF-8 before parsing (read_to_string)
    };
    let wpl_format = which & 1 == 1;
    let parsed = if wpl_format {
        wpl::parse("fuzz.waypoints", text)
    } else {
        toml_file::parse("fuzz.toml", text)
    };
    let Ok(steps) = parsed else { return };
    for s in &steps {
        let back = mission_file::from_item(&mission_file::to_item(s));
        match back {
            Ok(b) => assert!(same_step(s, &b), "{s:?} uploads as {b:?}"),
            Err(e) => panic!("{s:?} loads but its mission item does not read back: {e:?}"),
        }
    }
    let rendered = if wpl_format {
        wpl::render(&steps)
    } else {
        toml_file::render(&steps)
    };
    let again = if wpl_format {
        wpl::parse("again.waypoints", &rendered)
    } else {
        toml_file::parse("again.toml", &rendered)
    };
    match again {
        Ok(a) => {
            assert_eq!(a.len(), steps.len(), "rendered mission lost steps");
            for (x, y) in steps.iter().zip(&a) {
                assert!(same_step(x, y), "{x:?} saved and loaded as {y:?}");
            }
        }
        Err(e) => panic!("a mission that loads renders to a file that does not: {e}"),
    }
}
