//! The web API's run bodies, as any client could send them: parsed and checked for each
//! activity. Must never panic; a refusal is an ApiError with a 4xx status.
//! The property itself is `dynlab_fuzz_props::run_request`, which `cargo test` also replays on
//! every input in `fuzz/regressions/run_request/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::run_request(data));
