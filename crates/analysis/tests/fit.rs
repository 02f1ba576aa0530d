//! Fits: exact recovery on exact data, and stated standard errors that cover the truth
//! about 95 % of the time at ±2σ over many noisy repetitions.

use dynlab_analysis::fit::{Model, fit};

mod common;
use common::Noise;

/// A small deterministic normal generator (xorshift64* and Box–Muller), so the
/// repetitions are the same on every machine.
/// Fraction of repetitions whose ±2σ interval holds the true value, per parameter.
fn coverage(
    model: Model,
    truth: &[f64],
    x: &[f64],
    noise: f64,
    reps: usize,
    seed: u64,
) -> Vec<f64> {
    let mut rng = Noise(seed);
    let mut inside = vec![0usize; truth.len()];
    for _ in 0..reps {
        let y: Vec<f64> = x
            .iter()
            .map(|&xi| model.eval(truth, xi) + noise * rng.normal())
            .collect();
        let f = fit(model, x, &y).unwrap();
        for (k, p) in f.params.iter().enumerate() {
            if (p.value - truth[k]).abs() <= 2.0 * p.sigma {
                inside[k] += 1;
            }
        }
    }
    inside.iter().map(|&n| n as f64 / reps as f64).collect()
}

fn grid(n: usize, lo: f64, hi: f64) -> Vec<f64> {
    (0..n)
        .map(|i| lo + (hi - lo) * i as f64 / (n - 1) as f64)
        .collect()
}

#[test]
fn exact_data_is_recovered_exactly() {
    let x = grid(12, -1.0, 3.0);
    for (model, truth) in [
        (Model::Line, vec![0.5, -2.0]),
        (Model::Poly(3), vec![1.0, -0.5, 0.25, 0.125]),
        (Model::Sine, vec![1.5, 2.0, 0.3, -0.2]),
        (Model::DampedSine, vec![2.0, 0.4, 3.0, -1.0, 0.5]),
    ] {
        let x = if matches!(model, Model::Sine | Model::DampedSine) {
            grid(80, 0.0, 8.0)
        } else {
            x.clone()
        };
        let y: Vec<f64> = x.iter().map(|&xi| model.eval(&truth, xi)).collect();
        let f = fit(model, &x, &y).unwrap();
        for (p, t) in f.params.iter().zip(&truth) {
            assert!(
                (p.value - t).abs() < 1e-7 * (1.0 + t.abs()),
                "{model:?} {}: {} vs {t}",
                p.name,
                p.value
            );
        }
        assert!(f.s < 1e-7, "{model:?}: s = {}", f.s);
    }
}

#[test]
fn line_and_polynomial_errors_cover_the_truth() {
    let x = grid(15, 0.0, 10.0);
    for (model, truth) in [
        (Model::Line, vec![2.0, 0.7]),
        (Model::Poly(2), vec![1.0, -0.3, 0.05]),
    ] {
        for c in coverage(model, &truth, &x, 0.4, 1000, 7) {
            println!("{model:?} {c}");
            // Binomial: 95 % ± 1.4 % (2 s.d.) at 1000 repetitions; the t-distribution
            // with 12–13 dof puts the true coverage of ±2σ near 93 %.
            assert!((0.905..=0.975).contains(&c), "{model:?}: coverage {c}");
        }
    }
}

#[test]
fn sinusoid_errors_cover_the_truth() {
    let x = grid(60, 0.0, 6.0);
    let truth = [0.8, 2.5, 0.4, 0.1];
    for c in coverage(Model::Sine, &truth, &x, 0.1, 400, 11) {
        println!("sine {c}");
        assert!((0.90..=0.985).contains(&c), "coverage {c}");
    }
    let truth = [1.0, 0.3, 4.0, -0.6, 0.05];
    for c in coverage(
        Model::DampedSine,
        &truth,
        &grid(100, 0.0, 8.0),
        0.05,
        300,
        13,
    ) {
        println!("damped {c}");
        assert!((0.89..=0.99).contains(&c), "damped coverage {c}");
    }
}

#[test]
fn bad_data_is_refused_with_a_reason() {
    let e = fit(Model::Line, &[1.0, 2.0], &[1.0, 2.0]).unwrap_err();
    assert!(e.message.contains("at least 3 points"), "{e}");
    let e = fit(Model::Line, &[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).unwrap_err();
    assert!(e.message.contains("do not determine"), "{e}");
    let e = fit(Model::Line, &[1.0, 2.0, 3.0], &[1.0, f64::NAN, 3.0]).unwrap_err();
    assert!(e.message.contains("point 2"), "{e}");
    assert!("poly12".parse::<Model>().is_err());
    assert_eq!("poly3".parse::<Model>().unwrap(), Model::Poly(3));
}

/// Issue 18: values near ±1e300 fitted "successfully" with s = inf and σ = NaN (the CLI
/// printed `s = inf`, the web answered 200 with `sigma: null`). A fit that cannot report
/// finite numbers is refused, naming what overflowed.
#[test]
fn a_fit_whose_numbers_overflow_is_refused_naming_the_number() {
    let x = [0.0, 1.0, 2.0, 3.0];
    let y = [1e300, -1e300, 1e300, -1e300];
    for model in [Model::Line, Model::Poly(2)] {
        let e = fit(model, &x, &y).unwrap_err();
        assert_eq!(e.field, "data", "{model:?}: {e}");
        assert!(
            e.message.contains("overflows")
                && e.message.contains("residual standard deviation s")
                && e.message.contains("inf"),
            "{model:?}: {e}"
        );
        assert!(e.message.contains("1e300"), "says how large: {e}");
    }
    // Near the largest double the residuals themselves overflow.
    let y = [f64::MAX, -f64::MAX, f64::MAX, -f64::MAX, f64::MAX];
    let e = fit(Model::Line, &[0.0, 1.0, 2.0, 3.0, 4.0], &y).unwrap_err();
    assert!(e.message.contains("overflows"), "{e}");
    // Large but harmless values still fit.
    let y: Vec<f64> = x.iter().map(|v| 1e100 * (1.0 + v) + 1e98 * v * v).collect();
    let f = fit(Model::Line, &x, &y).unwrap();
    assert!(f.s.is_finite() && f.params.iter().all(|p| p.sigma.is_finite()));
}

#[test]
fn more_points_than_a_fit_takes_are_refused_before_fitting() {
    use dynlab_analysis::fit::MAX_POINTS;
    let x: Vec<f64> = (0..=MAX_POINTS).map(|i| i as f64).collect();
    let started = std::time::Instant::now();
    let e = fit(Model::Sine, &x, &x).unwrap_err();
    assert!(e.message.contains(&format!("at most {MAX_POINTS}")), "{e}");
    assert!(
        started.elapsed().as_secs_f64() < 1.0,
        "refused before the scan"
    );
}

#[test]
fn x_far_from_zero_beside_its_spread_is_refused_with_the_cure() {
    // A logger's clock: seconds since 1970, over one second.
    let x: Vec<f64> = (0..100).map(|i| 1.7e9 + 0.01 * i as f64).collect();
    let y: Vec<f64> = x.iter().map(|t| 2.0 + 0.5 * (t - 1.7e9)).collect();
    let e = fit(Model::Line, &x, &y).unwrap_err();
    assert!(e.message.contains("subtract an offset from x"), "{e}");
    let shifted: Vec<f64> = x.iter().map(|t| t - 1.7e9).collect();
    let f = fit(Model::Line, &shifted, &y).unwrap();
    assert!((f.value("b").unwrap() - 0.5).abs() < 1e-9);
}
