//! Every method converges at its order, and so does its interpolant between steps.
//!
//! Observed order = mean of log2 of successive error ratios as h halves (the measure used
//! by OrdinaryDiffEq.jl's convergence tests); it must be within 0.2 of the nominal order.

mod common;
use common::*;
use dynlab_core::{Method, Options, solve};

/// Step counts per unit time, chosen per method so the errors stay well above rounding.
fn step_counts(order: u32) -> [usize; 4] {
    match order {
        1 => [200, 400, 800, 1600],
        2 => [50, 100, 200, 400],
        3 => [20, 40, 80, 160],
        4 | 5 => [10, 20, 40, 80],
        _ => [1, 2, 4, 8],
    }
}

#[test]
fn global_error_converges_at_each_methods_order() {
    for m in Method::ALL {
        let t_end = 2.0;
        let errors: Vec<f64> = step_counts(m.order())
            .iter()
            .map(|&k| {
                let opts = Options::method(m).with_dt(1.0 / k as f64);
                let (err, _) = if m == Method::Verlet {
                    let s = solve(&damped(), (0.0, t_end), [1.0, 0.0], &opts, &[]).unwrap();
                    ((s.final_state()[0] - damped_exact(t_end)).abs(), s)
                } else {
                    let s = solve(&exp_sin(), (0.0, t_end), [1.0], &opts, &[]).unwrap();
                    ((s.final_state()[0] - exp_sin_exact(t_end)).abs(), s)
                };
                err
            })
            .collect();
        let p = observed_order(&errors);
        assert!(
            (p - m.order() as f64).abs() < 0.2,
            "{m}: observed order {p:.3}, nominal {}; errors {errors:?}",
            m.order()
        );
    }
}

#[test]
fn verlet_is_second_order_on_position_only_forces_too() {
    let errors: Vec<f64> = [50, 100, 200, 400]
        .iter()
        .map(|&k| {
            let opts = Options::method(Method::Verlet).with_dt(1.0 / k as f64);
            let s = solve(&oscillator(), (0.0, 3.0), [1.0, 0.0], &opts, &[]).unwrap();
            (s.final_state()[0] - 3f64.cos()).abs()
        })
        .collect();
    let p = observed_order(&errors);
    assert!((p - 2.0).abs() < 0.2, "observed {p}");
}

/// The interpolant's local error over one step from the exact value behaves as
/// C h^(p*+1), p* the dense order; measured at several points inside the step.
#[test]
fn dense_output_converges_at_its_order() {
    // At t0 = 0.4 the midpoint rule's leading local-error term nearly vanishes for this
    // problem (it superconverges there); t0 = 1.3 is generic for every method.
    let t0 = 1.3;
    for m in Method::ALL {
        // Order 7 reaches rounding quickly: three larger steps.
        let hs: &[f64] = match m.dense_order() {
            7 => &[0.6, 0.3, 0.15],
            _ => &[0.1, 0.05, 0.025, 0.0125],
        };
        for theta in [0.3, 0.5, 0.8] {
            let errors: Vec<f64> = hs
                .iter()
                .map(|&h| {
                    let opts = Options::method(m).with_dt(h);
                    let t = t0 + theta * h;
                    if m == Method::Verlet {
                        let y0 = [
                            damped_exact(t0),
                            (damped_exact(t0 + 1e-7) - damped_exact(t0 - 1e-7)) / 2e-7,
                        ];
                        // The derivative by central differences is accurate to 1e-9, far
                        // below the interpolation errors measured here.
                        let s = solve(&damped(), (t0, t0 + h), y0, &opts, &[]).unwrap();
                        (s.at(t).unwrap()[0] - damped_exact(t)).abs()
                    } else {
                        let s = solve(&exp_sin(), (t0, t0 + h), [exp_sin_exact(t0)], &opts, &[])
                            .unwrap();
                        (s.at(t).unwrap()[0] - exp_sin_exact(t)).abs()
                    }
                })
                .collect();
            let p = observed_order(&errors) - 1.0;
            assert!(
                (p - m.dense_order() as f64).abs()
                    < 0.2 + if m == Method::Verlet { 0.1 } else { 0.0 },
                "{m} at θ = {theta}: dense order {p:.3}, nominal {}; errors {errors:?}",
                m.dense_order()
            );
        }
    }
}

#[test]
fn dense_output_passes_through_the_step_points() {
    for m in [Method::Bs23, Method::Dopri5, Method::Dop853] {
        let s = solve(
            &arenstorf(),
            (0.0, 2.0),
            ARENSTORF_Y0,
            &Options::method(m),
            &[],
        )
        .unwrap();
        for (t, y) in s.steps() {
            let u = s.at(t).unwrap();
            for (a, b) in u.iter().zip(y) {
                assert!((a - b).abs() <= 1e-13 * (1.0 + b.abs()), "{m} at t = {t}");
            }
        }
    }
}
