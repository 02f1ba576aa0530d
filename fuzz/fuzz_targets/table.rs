//! Measurement tables as students save them (any bytes, any CSV): read, then analysed as
//! pendulum trials and as drop tests. Must never panic; every number reported is finite;
//! no two columns share a name; a table reads the same with `;` or `,` between columns.
//! The property itself is `dynlab_fuzz_props::table`, which `cargo test` also replays on
//! every input in `fuzz/regressions/table/`.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| dynlab_fuzz_props::table(data));
