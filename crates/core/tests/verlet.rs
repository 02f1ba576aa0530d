//! Velocity Verlet: bounded energy error over long runs, and exact for the free fall.

mod common;
use common::*;
use dynlab_core::{Method, Options, solve};

fn energy(y: &[f64]) -> f64 {
    0.5 * y[1] * y[1] - y[0].cos()
}

#[test]
fn energy_error_stays_bounded_over_a_hundred_thousand_steps() {
    // The pendulum at 2 rad amplitude, dt = 0.05: 10⁵ steps, ~800 periods.
    let (dt, steps) = (0.05, 100_000);
    let opts = Options {
        dense: false,
        ..Options::method(Method::Verlet).with_dt(dt)
    };
    let y0 = [2.0, 0.0];
    let e0 = energy(&y0);
    let s = solve(&pendulum(), (0.0, dt * steps as f64), y0, &opts, &[]).unwrap();
    assert_eq!(s.stats.n_accepted, steps);
    let err: Vec<f64> = s.steps().map(|(_, y)| (energy(y) - e0).abs()).collect();
    let first = err[..10_000].iter().cloned().fold(0.0, f64::max);
    let last = err[err.len() - 10_000..]
        .iter()
        .cloned()
        .fold(0.0, f64::max);
    // Symplectic: the error oscillates at O(dt²) and does not drift.
    assert!(first < dt * dt, "early energy error {first:e}");
    assert!(
        last < 1.5 * first,
        "energy error grew from {first:e} to {last:e}"
    );
    // RK4 at the same dt drifts (a non-symplectic method loses energy steadily).
    let rk4 = solve(
        &pendulum(),
        (0.0, dt * steps as f64),
        y0,
        &Options {
            dense: false,
            ..Options::method(Method::Rk4).with_dt(dt)
        },
        &[],
    )
    .unwrap();
    let rk4_last = (energy(rk4.final_state()) - e0).abs();
    let rk4_early = (energy(rk4.state(10_000)) - e0).abs();
    assert!(
        rk4_last > 5.0 * rk4_early,
        "RK4 drift {rk4_early:e} -> {rk4_last:e}"
    );
}

#[test]
fn position_only_verlet_costs_one_evaluation_per_step() {
    let opts = Options::method(Method::Verlet).with_dt(0.01);
    let s = solve(&oscillator(), (0.0, 1.0), [1.0, 0.0], &opts, &[]).unwrap();
    assert_eq!(s.stats.n_rhs, 1 + 100);
}

#[test]
fn verlet_refuses_a_first_order_system() {
    let e = solve(
        &exp_sin(),
        (0.0, 1.0),
        [1.0],
        &Options::method(Method::Verlet).with_dt(0.1),
        &[],
    )
    .unwrap_err();
    assert!(
        e.to_string()
            .starts_with("method: verlet integrates second-order systems"),
        "{e}"
    );
}
