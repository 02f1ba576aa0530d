//! Method comparison: observed orders, errors against the reference, failures reported.

use dynlab_activities::compare::{Plan, compare};
use dynlab_activities::find;
use dynlab_core::Method;

/// pendulum-g is smooth and not chaotic, so every method reaches its asymptotic order at
/// modest steps; each method gets steps where its error lies well above the reference's.
#[test]
fn fitted_slopes_equal_the_methods_orders() {
    let a = find("pendulum-g").unwrap();
    let cases: &[(Method, &[f64])] = &[
        (Method::Euler, &[4e-3, 2e-3, 1e-3]),
        (Method::Heun, &[1e-2, 5e-3, 2.5e-3]),
        (Method::Midpoint, &[1e-2, 5e-3, 2.5e-3]),
        (Method::Rk4, &[0.1, 0.05, 0.025]),
        (Method::Dopri5, &[0.1, 0.05, 0.025]),
        (Method::Dop853, &[0.4, 0.3, 0.2]),
    ];
    for &(method, dts) in cases {
        let c = compare(a, &a.defaults(), &Plan::new(vec![method], dts.to_vec())).unwrap();
        let slope = c.slopes[0]
            .1
            .unwrap_or_else(|| panic!("{method:?}: no slope"));
        assert!(
            (slope - method.order() as f64).abs() < 0.15,
            "{method:?}: slope {slope}, order {}",
            method.order()
        );
        let plot = &c.plots[0];
        assert!(plot.x_log && plot.y_log);
        assert!(plot.series[0].label.contains("slope"));
    }
}

#[test]
fn the_reference_agrees_with_the_closed_form_period() {
    let a = find("pendulum-g").unwrap();
    let c = compare(a, &a.defaults(), &Plan::new(vec![Method::Heun], vec![1e-3])).unwrap();
    let get = |k: &str| match c.reference.iter().find(|(key, _)| *key == k).unwrap().1 {
        dynlab_activities::ResultValue::Number(v) => v,
        _ => panic!("{k}"),
    };
    // The integrated period against 4 √(L/g) K(sin(θ0/2)).
    assert!((get("period_numeric") - get("period_exact")).abs() < 1e-10);
    assert!(c.reference_error < 1e-11, "{}", c.reference_error);
    // Heun's period error is its own: |T_heun − T_ref|, finite and small at 1 ms.
    let m = c.runs[0].measured.as_ref().unwrap();
    let e = m
        .results
        .iter()
        .find(|r| r.key == "period_numeric")
        .unwrap();
    assert!(e.error.unwrap() > 0.0 && e.error.unwrap() < 1e-3);
    assert!(m.nfev > 0 && m.time_per_solve > 0.0);
}

#[test]
fn a_run_that_blows_up_is_reported_and_the_others_go_on() {
    let a = find("elastic-pendulum").unwrap();
    let plan = Plan::new(vec![Method::Euler, Method::Rk4], vec![1e-2]);
    let c = compare(a, &a.defaults(), &plan).unwrap();
    let euler = &c.runs[0];
    let why = euler.measured.as_ref().unwrap_err();
    assert!(why.contains("not finite"), "{why}");
    assert!(c.runs[1].measured.is_ok());
}

#[test]
fn energy_drift_is_measured_where_energy_is_conserved() {
    for (id, conserves) in [
        ("elastic-pendulum", true),
        ("spring-throw", true),
        ("whirling-mass", false),
    ] {
        let a = find(id).unwrap();
        let plan = Plan::new(vec![Method::Heun, Method::Rk4], vec![1e-3]);
        let c = compare(a, &a.defaults(), &plan).unwrap();
        let drift = |i: usize| c.runs[i].measured.as_ref().unwrap().energy_drift;
        assert_eq!(drift(0).is_some(), conserves, "{id}");
        assert_eq!(c.plots.len(), if conserves { 2 } else { 1 }, "{id}");
        if conserves {
            // A fourth-order method conserves energy far better than a second-order one.
            assert!(drift(1).unwrap() < 1e-2 * drift(0).unwrap(), "{id}");
        }
    }
}

#[test]
fn closed_form_activities_and_bad_plans_are_refused_with_the_field() {
    let a = find("slider-crank").unwrap();
    let e = compare(a, &a.defaults(), &Plan::new(vec![Method::Heun], vec![1e-3])).unwrap_err();
    assert_eq!(e.field(), Some("activity"));
    let b = find("elastic-pendulum").unwrap();
    let e = compare(b, &b.defaults(), &Plan::new(vec![Method::Heun], vec![-1.0])).unwrap_err();
    assert_eq!(e.field(), Some("dt"));
    let e = compare(b, &b.defaults(), &Plan::new(vec![], vec![1e-3])).unwrap_err();
    assert_eq!(e.field(), Some("methods"));
}
