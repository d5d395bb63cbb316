//! libFuzzer target `datagram`: see `heli_fuzz_harness::datagram` for the input format and the
//! invariants checked.
#![no_main]

libfuzzer_sys::fuzz_target!(|data: &[u8]| heli_fuzz_harness::datagram(data));
