//! The .scn parser: invariants of the parsed scene and a write/re-parse round trip.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| pathlight::fuzzing::scn(data));
