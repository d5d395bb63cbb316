//! `heli-vehicle`: the vehicle binary. Thin: the command line lives in the library
//! (`heli_vehicle::main`, vehicle/src/cli), so that every module but the few that benches,
//! tests and the fuzz harness use can be crate-private.

fn main() -> std::process::ExitCode {
    heli_vehicle::main()
}
