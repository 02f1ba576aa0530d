//! Measurement tables as students save them (any bytes, any CSV): read, then analysed as
//! pendulum trials and as drop tests. Must never panic, and g and e come out finite.
#![no_main]
use dynlab_analysis::measure::{pendulum, restitution, trials_from};
use dynlab_analysis::table::Table;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(table) = Table::parse(text) else {
        return;
    };
    if let Ok(trials) = trials_from(&table)
        && trials.len() <= 16
        && let Ok(a) = pendulum(&trials)
    {
        for t in &a.trials {
            assert!(t.g_corrected.is_finite() && t.g_corrected > 0.0, "{t:?}");
        }
    }
    if let Ok(balls) = restitution(&table) {
        for b in &balls {
            assert!((0.0..=1.0).contains(&b.e), "{b:?}");
        }
    }
});
