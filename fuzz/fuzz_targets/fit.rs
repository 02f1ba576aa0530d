//! Curve fits on arbitrary data (up to 48 points): must never panic; a fit that succeeds
//! has finite parameters and non-negative standard errors.
//! The property itself is `dynlab_fuzz_props::fit`, which `cargo test` also replays on
//! every input in `fuzz/regressions/fit/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::fit(data));
