//! Curve fits on arbitrary data (up to 48 points): must never panic; a fit that succeeds
//! has finite parameters and non-negative standard errors.
#![no_main]
use dynlab_analysis::fit::{Model, fit};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let values: Vec<f64> = rest
        .chunks_exact(4)
        .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)
        .take(96)
        .collect();
    let n = values.len() / 2;
    let (x, y) = values.split_at(n);
    let model = match pick % 6 {
        0 => Model::Line,
        1 => Model::Poly(2),
        2 => Model::Poly(5),
        3 => Model::Sine,
        _ => Model::DampedSine,
    };
    if let Ok(f) = fit(model, x, &y[..n]) {
        for p in &f.params {
            assert!(p.value.is_finite() && p.sigma >= 0.0, "{p:?}");
        }
    }
});
