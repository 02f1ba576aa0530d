//! Model files and expressions as a new user types them: parsed, names resolved, checked.
//! Must never panic; an error carries a position inside the text.
//! The property itself is `dynlab_fuzz_props::model`, which `cargo test` also replays on
//! every input in `fuzz/regressions/model/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::model(data));
