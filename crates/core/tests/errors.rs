//! Bad input is refused with an error naming the field; divergence is reported, never
//! returned as NaN.

mod common;
use common::*;
use dynlab_core::{FnSystem, Method, Options, SolveError, Tolerance, solve};

fn field_of(e: SolveError) -> String {
    match e {
        SolveError::InvalidOption { field, .. } => field,
        other => panic!("expected InvalidOption, got {other:?}"),
    }
}

#[test]
fn invalid_options_name_their_field() {
    let sys = exp_sin();
    let run = |opts: Options, t_end: f64, y0: f64| {
        solve(&sys, (0.0, t_end), [y0], &opts, &[]).unwrap_err()
    };
    let rk4 = Options::method(Method::Rk4);
    assert_eq!(field_of(run(rk4.clone().with_dt(0.0), 1.0, 1.0)), "dt");
    assert_eq!(field_of(run(rk4.clone().with_dt(-1e-3), 1.0, 1.0)), "dt");
    assert_eq!(field_of(run(rk4.clone().with_dt(f64::NAN), 1.0, 1.0)), "dt");
    assert_eq!(field_of(run(rk4.clone(), 1.0, 1.0)), "dt"); // fixed-step method without dt
    assert_eq!(
        field_of(run(Options::default().with_tol(0.0, 1e-9), 1.0, 1.0)),
        "rtol"
    );
    assert_eq!(
        field_of(run(Options::default().with_tol(-1e-6, 1e-9), 1.0, 1.0)),
        "rtol"
    );
    assert_eq!(
        field_of(run(
            Options::default().with_tol(1e-6, f64::INFINITY),
            1.0,
            1.0
        )),
        "atol"
    );
    assert_eq!(field_of(run(Options::default(), 0.0, 1.0)), "t_end");
    assert_eq!(field_of(run(Options::default(), -1.0, 1.0)), "t_end");
    assert_eq!(field_of(run(Options::default(), f64::NAN, 1.0)), "t_end");
    assert_eq!(field_of(run(Options::default(), 1.0, f64::NAN)), "y0[0]");
    assert_eq!(
        field_of(run(
            Options {
                max_steps: 0,
                ..Options::default()
            },
            1.0,
            1.0
        )),
        "max_steps"
    );
    let bad_len = Options {
        atol: Tolerance::PerComponent(vec![1e-9, 1e-9]),
        ..Options::default()
    };
    assert_eq!(field_of(run(bad_len, 1.0, 1.0)), "atol");
    let e = solve(&sys, (0.0, 1.0), vec![1.0, 2.0], &Options::default(), &[]).unwrap_err();
    assert_eq!(field_of(e), "y0");
}

#[test]
fn too_many_steps_is_an_error_not_a_hang() {
    let opts = Options {
        max_steps: 1000,
        ..Options::method(Method::Euler).with_dt(1e-6)
    };
    // A fixed step's count is known before the first step: refused on `dt`, with the count.
    let e = solve(&exp_sin(), (0.0, 1.0), [1.0], &opts, &[]).unwrap_err();
    let text = e.to_string();
    assert_eq!(field_of(e), "dt");
    assert!(
        text.contains("1.000e6 steps") && text.contains("limit of 1000"),
        "{text}"
    );
    let opts = Options {
        max_steps: 50,
        ..Options::method(Method::Dopri5).with_tol(1e-12, 1e-12)
    };
    let e = solve(&arenstorf(), (0.0, ARENSTORF_T), ARENSTORF_Y0, &opts, &[]).unwrap_err();
    assert!(
        matches!(e, SolveError::MaxStepsExceeded { max_steps: 50, .. }),
        "{e:?}"
    );
}

#[test]
fn blow_up_is_reported_with_its_time() {
    // y' = y², y(0) = 1: y = 1/(1 − t) blows up at t = 1.
    let sys = FnSystem::new(1, |_t, y: &[f64], dy: &mut [f64]| dy[0] = y[0] * y[0]);
    let e = solve(
        &sys,
        (0.0, 2.0),
        [1.0],
        &Options::method(Method::Dopri5),
        &[],
    )
    .unwrap_err();
    match e {
        SolveError::StepSizeUnderflow { t, .. } | SolveError::NonFinite { t, .. } => {
            assert!((t - 1.0).abs() < 1e-3, "stopped at {t}")
        }
        other => panic!("{other:?}"),
    }
    // Fixed-step Euler overflows past the singularity; the error says when.
    let e = solve(
        &sys,
        (0.0, 2.0),
        [1.0],
        &Options::method(Method::Euler).with_dt(0.01),
        &[],
    )
    .unwrap_err();
    let SolveError::NonFinite { t, component } = e else {
        panic!("{e:?}")
    };
    assert!(t > 1.0 && t <= 2.0 && component == 0, "{t}");
}

#[test]
fn dense_output_outside_the_interval_is_refused() {
    let s = solve(&exp_sin(), (0.0, 1.0), [1.0], &Options::default(), &[]).unwrap();
    assert!(matches!(s.at(1.5), Err(SolveError::OutOfRange { .. })));
    assert!(s.at(f64::NAN).is_err());
    let s = solve(
        &exp_sin(),
        (0.0, 1.0),
        [1.0],
        &Options {
            dense: false,
            ..Options::default()
        },
        &[],
    )
    .unwrap();
    assert!(s.at(0.5).is_err());
}

#[test]
fn a_run_past_its_wall_time_budget_stops_with_the_reason() {
    let sys = exp_sin();
    // A deadline already passed: the first check (before the first step) stops the run.
    let expired = Options {
        deadline: Some((std::time::Instant::now(), 0.5)),
        ..Options::default()
    };
    match solve(&sys, (0.0, 10.0), [1.0], &expired, &[]) {
        Err(e @ SolveError::TimeLimitExceeded { .. }) => {
            let msg = e.to_string();
            assert!(msg.contains("time limit of 0.5 s"), "{msg}");
            assert!(msg.contains("t = 0"), "{msg}");
        }
        other => panic!("expected the time limit, got {other:?}"),
    }
    // A distant deadline changes nothing: the same steps and the same answer.
    let distant = Options {
        deadline: Some((
            std::time::Instant::now() + std::time::Duration::from_secs(3600),
            3600.0,
        )),
        ..Options::default()
    };
    let (a, b) = (
        solve(&sys, (0.0, 10.0), [1.0], &Options::default(), &[]).unwrap(),
        solve(&sys, (0.0, 10.0), [1.0], &distant, &[]).unwrap(),
    );
    assert_eq!(a.stats, b.stats);
    assert_eq!(a.final_state(), b.final_state());
}

#[test]
fn a_run_under_a_cancelled_or_spent_request_budget_stops_and_says_which() {
    use dynlab_core::budget::Budget;
    let sys = exp_sin();
    let cancelled = Budget::new(3600.0);
    cancelled.cancel();
    let run = |b: &Budget| b.run(|| solve(&sys, (0.0, 10.0), [1.0], &Options::default(), &[]));
    match run(&cancelled) {
        Err(e @ SolveError::Cancelled { .. }) => {
            assert!(e.to_string().contains("cancelled at t = 0"), "{e}")
        }
        other => panic!("expected a cancelled run, got {other:?}"),
    }
    match run(&Budget::new(0.0)) {
        Err(SolveError::TimeLimitExceeded { seconds, t }) => {
            assert_eq!((seconds, t), (0.0, 0.0))
        }
        other => panic!("expected the time limit, got {other:?}"),
    }
    // A budget with time left changes nothing.
    let (a, b) = (
        solve(&sys, (0.0, 10.0), [1.0], &Options::default(), &[]).unwrap(),
        run(&Budget::new(3600.0)).unwrap(),
    );
    assert_eq!(a.stats, b.stats);
    assert_eq!(a.final_state(), b.final_state());
}
