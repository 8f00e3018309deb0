//! Scene building: text to both backends, which must agree on a few rays.
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| pathlight::fuzzing::scene_build(data));
