//! `heli-sim`: the simulator binary. Thin: the command line lives in the library
//! (`heli_sim::main`, sim/src/cli.rs).

fn main() -> std::process::ExitCode {
    heli_sim::main()
}
