//! The PLY loader and mesh placement.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| pathlight::fuzzing::ply(data));
