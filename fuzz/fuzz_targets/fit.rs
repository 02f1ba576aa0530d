//! Curve fits on arbitrary data (up to 48 points, f32 or, with the first byte's top bit,
//! f64): must never panic; a fit that succeeds reports only finite numbers (parameters,
//! standard errors ≥ 0, s, residuals).
//! The property itself is `dynlab_fuzz_props::fit`, which `cargo test` also replays on
//! every input in `fuzz/regressions/fit/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::fit(data));
