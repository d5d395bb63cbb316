//! libFuzzer target `params_protocol`: see `heli_fuzz_harness::params_protocol` for the input format and the
//! invariants checked.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| heli_fuzz_harness::params_protocol(data));
