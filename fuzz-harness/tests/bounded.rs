//! The bounded fuzz run of `cargo test` (pinned stable toolchain, no libFuzzer): every seed
//! and every checked-in crash regression through its target, then a fixed number of
//! proptest-generated mutations of the seeds and of random bytes per target. Bounded in count
//! (never in wall time); a failure prints the input that broke the invariant.

use heli_fuzz_harness::seeds::{self, Seed};
use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};

/// Mutated inputs per target per run.
const CASES: u32 = 48;

fn target(name: &str) -> fn(&[u8]) {
    match name {
        "datagram" => heli_fuzz_harness::datagram,
        "params_protocol" => heli_fuzz_harness::params_protocol,
        "mission_protocol" => heli_fuzz_harness::mission_protocol,
        "params_file" => heli_fuzz_harness::params_file,
        "mission_file" => heli_fuzz_harness::mission_file,
        other => panic!("no target {other}"),
    }
}

fn seeds_of(name: &str) -> Vec<Seed> {
    seeds::all()
        .into_iter()
        .filter(|s| s.target == name)
        .collect()
}

#[test]
fn every_seed_runs_clean() {
    let all = seeds::all();
    for t in [
        "datagram",
        "params_protocol",
        "mission_protocol",
        "params_file",
        "mission_file",
    ] {
        assert!(all.iter().any(|s| s.target == t), "no seed for {t}");
    }
    for s in &all {
        target(s.target)(&s.bytes);
    }
}

#[test]
fn every_crash_found_by_fuzzing_stays_fixed() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz/regressions");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).expect("fuzz/regressions exists") {
        let entry = entry.expect("readable");
        if !entry.path().is_dir() {
            continue;
        }
        let name = entry.file_name().to_string_lossy().into_owned();
        for f in std::fs::read_dir(entry.path()).expect("readable") {
            let path = f.expect("readable").path();
            let bytes = std::fs::read(&path).expect("readable");
            target(&name)(&bytes);
            n += 1;
        }
    }
    assert!(n > 0, "no regression inputs under {}", dir.display());
}

#[derive(Debug, Clone)]
enum Edit {
    Flip(usize, u8),
    Insert(usize, Vec<u8>),
    Delete(usize, usize),
}

fn edit() -> impl Strategy<Value = Edit> {
    prop_oneof![
        (any::<usize>(), 1u8..).prop_map(|(i, x)| Edit::Flip(i, x)),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..16)
        )
            .prop_map(|(i, b)| Edit::Insert(i, b)),
        (any::<usize>(), 1usize..32).prop_map(|(i, n)| Edit::Delete(i, n)),
    ]
}

fn mutate(seed: &[u8], edits: &[Edit]) -> Vec<u8> {
    let mut b = seed.to_vec();
    for e in edits {
        let at = |i: usize, len: usize| if len == 0 { 0 } else { i % (len + 1) };
        match e {
            Edit::Flip(i, x) => {
                if !b.is_empty() {
                    let i = i % b.len();
                    b[i] ^= x;
                }
            }
            Edit::Insert(i, bytes) => {
                let i = at(*i, b.len());
                b.splice(i..i, bytes.iter().copied());
            }
            Edit::Delete(i, n) => {
                if !b.is_empty() {
                    let i = i % b.len();
                    let end = (i + n).min(b.len());
                    b.drain(i..end);
                }
            }
        }
    }
    b
}

fn config() -> Config {
    Config {
        cases: CASES,
        // Shrinking is bounded too; failures are not written into the source tree.
        max_shrink_iters: 512,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

fn mutated_run(name: &'static str) {
    let seeds = seeds_of(name);
    let strategy = (
        0..seeds.len() + 1,
        proptest::collection::vec(edit(), 0..12),
        proptest::collection::vec(any::<u8>(), 0..512),
    );
    let mut runner = proptest::test_runner::TestRunner::new(config());
    runner
        .run(&strategy, |(which, edits, random)| {
            // One case in (seeds + 1) is random bytes; the others mutate a seed.
            let input = match seeds.get(which) {
                Some(s) => mutate(&s.bytes, &edits),
                None => random,
            };
            target(name)(&input);
            Ok(())
        })
        .unwrap_or_else(|e| panic!("{name}: {e}"));
}

#[test]
fn datagram_survives_mutated_frames() {
    mutated_run("datagram");
}

#[test]
fn params_protocol_survives_mutated_messages() {
    mutated_run("params_protocol");
}

#[test]
fn mission_protocol_survives_mutated_messages() {
    mutated_run("mission_protocol");
}

#[test]
fn params_file_survives_mutated_files() {
    mutated_run("params_file");
}

#[test]
fn mission_file_survives_mutated_files() {
    mutated_run("mission_file");
}
