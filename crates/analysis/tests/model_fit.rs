//! An activity fitted to noisy "measurements" made by the activity itself with known
//! parameters: the estimates recover them, and their σ covers the truth.

use dynlab_activities::{Numerics, find, params_from_text};
use dynlab_analysis::model_fit::fit_activity;

mod common;
use common::Noise;

/// The activity's column at `n` equally spaced times up to `t_max`, with the given truth.
fn measured(id: &str, truth: &[&str], column: &str, n: usize, t_max: f64) -> (Vec<f64>, Vec<f64>) {
    let a = find(id).unwrap();
    let p = params_from_text(a, truth.iter().copied()).unwrap();
    let o = a
        .run(
            &p,
            &Numerics {
                samples: Some(20_001),
                ..Numerics::default()
            },
        )
        .unwrap();
    let m = o.motion();
    let (tm, ym) = (
        &m.column("t").unwrap().values,
        &m.column(column).unwrap().values,
    );
    let step = (tm.len() - 1) as f64 * t_max / tm[tm.len() - 1] / (n - 1) as f64;
    (0..n)
        .map(|k| {
            let i = (k as f64 * step).round() as usize;
            (tm[i], ym[i])
        })
        .unzip()
}

#[test]
fn g_from_a_noisy_swing_is_recovered_and_its_sigma_covers_the_truth() {
    let a = find("pendulum-g").unwrap();
    let (t, theta) = measured("pendulum-g", &["g=9.6"], "theta", 120, 8.0);
    let mut rng = Noise(5);
    let reps = 60;
    let mut inside = 0;
    for k in 0..reps {
        // 0.005 rad (0.3°) of reading noise on a 15° swing.
        let y: Vec<f64> = theta.iter().map(|v| v + 0.005 * rng.normal()).collect();
        let f = fit_activity(a, &a.defaults(), &["g"], "theta", &t, &y).unwrap();
        let (g, s) = (f.params[0].value, f.params[0].sigma);
        if k == 0 {
            assert!((g - 9.6).abs() < 0.01 * 9.6, "g = {g} ± {s}");
            assert!(s > 0.0 && s < 0.05, "σ = {s}");
            assert!((f.s - 0.005).abs() < 0.002, "residual s = {}", f.s);
        }
        if (g - 9.6).abs() <= 2.0 * s {
            inside += 1;
        }
    }
    let c = inside as f64 / reps as f64;
    // 95 % expected; 60 repetitions scatter by ±6 % (2 s.d.).
    assert!((0.85..=1.0).contains(&c), "coverage {c}");
}

#[test]
fn stiffness_and_length_of_the_elastic_pendulum_from_its_rod_length() {
    let a = find("elastic-pendulum").unwrap();
    let (t, r) = measured(
        "elastic-pendulum",
        &["k=12", "L0=0.45", "t_end=3"],
        "R",
        90,
        3.0,
    );
    let base = params_from_text(a, ["t_end=3"]).unwrap();
    let f = fit_activity(a, &base, &["k", "L0"], "R", &t, &r).unwrap();
    assert!(
        (f.params[0].value - 12.0).abs() < 1e-5,
        "k = {}",
        f.params[0].value
    );
    assert!(
        (f.params[1].value - 0.45).abs() < 1e-6,
        "L0 = {}",
        f.params[1].value
    );
    assert!(f.runs > 3);
}

#[test]
fn bad_fits_say_what_is_wrong() {
    let a = find("pendulum-g").unwrap();
    let t = [0.0, 1.0, 2.0, 30.0];
    let y = [0.26, 0.1, -0.2, 0.0];
    let e = fit_activity(a, &a.defaults(), &["g"], "theta", &t, &y).unwrap_err();
    assert!(e.message.contains("outside the model's run"), "{e}");
    let e = fit_activity(a, &a.defaults(), &["g"], "omega", &t[..3], &y[..3]).unwrap_err();
    assert!(e.message.contains("no column 'omega'"), "{e}");
    let e = fit_activity(a, &a.defaults(), &["q"], "theta", &t[..3], &y[..3]).unwrap_err();
    assert!(e.message.contains("no parameter 'q'"), "{e}");
    let e = fit_activity(a, &a.defaults(), &["g"], "theta", &t[..1], &y[..1]).unwrap_err();
    assert_eq!(e.field, "data");
}

#[test]
fn parameters_that_act_alike_are_refused_before_the_optimiser_wanders() {
    // A pendulum's motion depends on g/L only.
    let a = find("pendulum-g").unwrap();
    let (t, theta) = measured("pendulum-g", &["g=9.6"], "theta", 60, 8.0);
    let e = fit_activity(a, &a.defaults(), &["g", "L"], "theta", &t, &theta).unwrap_err();
    assert!(e.message.contains("cannot tell"), "{e}");
}

#[test]
fn non_finite_measurements_are_refused_naming_the_point() {
    let a = find("pendulum-g").unwrap();
    let t = [0.0, 1.0, 2.0, 3.0];
    let y = [0.26, f64::NAN, -0.2, 0.0];
    let e = fit_activity(a, &a.defaults(), &["g"], "theta", &t, &y).unwrap_err();
    assert!(e.message.contains("measurement 2 is not a finite"), "{e}");
}

/// Issue 18, finding 3: an activity's time span far beyond the measurements changes
/// nothing of the fit (its runs stop at the last measurement). Before, each run went to
/// t_end = 9000 s, and the motion the measurements were read from was sampled 2.25 s apart.
#[test]
fn a_time_span_far_beyond_the_measurements_gives_the_same_fit() {
    let a = find("elastic-pendulum").unwrap();
    let (t, r) = measured("elastic-pendulum", &["k=12"], "R", 60, 2.0);
    let short = params_from_text(a, ["t_end=2.5"]).unwrap();
    let long = params_from_text(a, ["t_end=9000"]).unwrap();
    let f = fit_activity(a, &short, &["k"], "R", &t, &r).unwrap();
    let g = fit_activity(a, &long, &["k"], "R", &t, &r).unwrap();
    // Exact data: k is recovered, from either span, to the fit's own precision.
    assert!((f.params[0].value - 12.0).abs() < 1e-6, "{:?}", f.params);
    assert!((g.params[0].value - 12.0).abs() < 1e-6, "{:?}", g.params);
}
