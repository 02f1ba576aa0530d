//! The web API's fit bodies (`POST /api/fit`), as any client could send them. Must never
//! panic; an answer holds only finite numbers; a refusal is a 4xx.
//! The property itself is `dynlab_fuzz_props::fit_request`, which `cargo test` also replays
//! on every input in `fuzz/regressions/fit_request/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::fit_request(data));
