//! The render state reader (headers, sizes, counts, ranges, stops).
#![no_main]

use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| pathlight::fuzzing::state(data));
