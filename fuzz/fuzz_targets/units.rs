//! Parameters typed as users type them: every activity's every parameter, set from
//! arbitrary text. Must never panic; a refusal is a ParamError naming the parameter.
//! The property itself is `dynlab_fuzz_props::units`, which `cargo test` also replays on
//! every input in `fuzz/regressions/units/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::units(data));
