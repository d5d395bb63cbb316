//! `make-seeds DIR`: write the seed corpus of every fuzz target to `DIR/<target>/<name>`
//! (cargo-fuzz reads `fuzz/corpus/<target>/`).

use std::path::PathBuf;
use std::process::ExitCode;

fn main() -> ExitCode {
    let Some(dir) = std::env::args_os().nth(1).map(PathBuf::from) else {
        eprintln!("usage: make-seeds DIR");
        return ExitCode::from(2);
    };
    let seeds = heli_fuzz_harness::seeds::all();
    for s in &seeds {
        let d = dir.join(s.target);
        if let Err(e) =
            std::fs::create_dir_all(&d).and_then(|()| std::fs::write(d.join(&s.name), &s.bytes))
        {
            eprintln!("make-seeds: {}: {e}", d.display());
            return ExitCode::FAILURE;
        }
    }
    println!("{} seeds written to {}", seeds.len(), dir.display());
    ExitCode::SUCCESS
}
