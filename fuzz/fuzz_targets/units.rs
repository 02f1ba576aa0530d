//! Parameters typed as users type them: every activity's every parameter, set from
//! arbitrary text. Must never panic; a refusal is a ParamError naming the parameter.
#![no_main]
use dynlab_activities::all;
use dynlab_activities::units::{Dimension, parse_quantity};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let dim = Dimension::ALL[pick as usize % Dimension::ALL.len()];
    if let Ok(v) = parse_quantity(text, dim) {
        assert!(v.is_finite(), "{text:?} parsed to {v}");
    }
    let activities = all();
    let a = activities[pick as usize % activities.len()];
    let mut p = a.defaults();
    for spec in a.params() {
        if let Err(e) = p.set_text(spec.name, text) {
            assert_eq!(e.field, spec.name);
        }
    }
    let _ = a.check(&p);
});
