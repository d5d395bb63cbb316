//! `heli-gcs`: the ground-station binary. Thin: the command line lives in the library
//! (`heli_gcs::main`, gcs/src/cli), so that everything the example and the fuzz harness do
//! not use can be crate-private.

fn main() -> std::process::ExitCode {
    heli_gcs::main()
}
