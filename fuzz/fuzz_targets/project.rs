//! Video project files as the video page saves them, or anything else a student might
//! pass to `dynlab fit` as one: read, then every track turned into a table. Must never
//! panic, and every number in the tables is finite. The property itself is
//! `dynlab_fuzz_props::project`, which `cargo test` also replays on every input in
//! `fuzz/regressions/project/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::project(data));
