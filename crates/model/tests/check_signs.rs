//! Issue 19, item 1: `dynlab check` samples both signs of every state (and of every
//! parameter its range allows) and far from the start, so a mistake that is right only
//! on the start state's side of zero is refused, and the state where it is wrong named.

use dynlab_core::System;
use dynlab_model::Model;
use dynlab_model::check::{CheckOptions, CheckReport, check};

fn fixture(name: &str) -> String {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn example(name: &str) -> String {
    let path = format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn parse(text: &str) -> Model {
    Model::parse(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

fn run_check(yours: &str, reference: &str) -> CheckReport {
    check(&parse(yours), &parse(reference), &CheckOptions::default())
        .unwrap_or_else(|e| panic!("{e}"))
}

/// The right-hand side of `m` at its default parameters, at the state `y`.
fn rhs_at(m: &Model, y: &[f64]) -> Vec<f64> {
    let sys = m.system(&m.default_values()).unwrap();
    let mut dy = vec![0.0; y.len()];
    sys.rhs(0.0, y, &mut dy);
    dy
}

/// A mistake: the reference's text `from` replaced by `to`, in the equation `off`; it
/// must agree with the reference at the start state and differ where `state` has the
/// other sign, and the check must refuse it at a point where `state` has the sign
/// opposite to its start value.
fn assert_refused_on_the_other_side(
    reference_text: &str,
    yours_text: &str,
    off: &str,
    state: &str,
) -> CheckReport {
    let (yours, reference) = (parse(yours_text), parse(reference_text));
    let start = reference
        .initial_state(&reference.default_values())
        .unwrap();
    let k = reference
        .states
        .iter()
        .position(|s| s.name == state)
        .unwrap();
    // Independent of the check: at the start the two sets are the same numbers, with
    // that state's sign flipped they are not. (Both files order their states alike.)
    assert_eq!(
        yours.states.iter().map(|s| &s.name).collect::<Vec<_>>(),
        reference.states.iter().map(|s| &s.name).collect::<Vec<_>>()
    );
    let (a, b) = (rhs_at(&yours, &start), rhs_at(&reference, &start));
    for (x, y) in a.iter().zip(&b) {
        assert!((x - y).abs() <= 1e-12 * (1.0 + y.abs()), "{a:?} vs {b:?}");
    }
    let mut flipped = start.clone();
    flipped[k] = -flipped[k];
    let (a, b) = (rhs_at(&yours, &flipped), rhs_at(&reference, &flipped));
    assert!(
        a.iter()
            .zip(&b)
            .any(|(x, y)| (x - y).abs() > 1e-3 * y.abs()),
        "{a:?} vs {b:?}"
    );

    let r = check(&yours, &reference, &CheckOptions::default()).unwrap();
    assert!(!r.agree, "{r}");
    let bad: Vec<&str> = r
        .equations
        .iter()
        .filter(|e| !e.agrees)
        .map(|e| e.equation.as_str())
        .collect();
    assert_eq!(bad, [off], "{r}");
    let w = r.worst.as_ref().unwrap();
    assert_eq!(w.equation, off);
    let (_, v, _) = w.state.iter().find(|(n, ..)| n == state).unwrap();
    assert!(
        v.signum() != start[k].signum(),
        "the worst point has {state} = {v}, on the start's side: {r}"
    );
    // The report's two values are the two sets at that point.
    assert!((w.yours - w.reference).abs() > 1e-6 * w.reference.abs());
    let text = r.to_string();
    assert!(text.contains(&format!("disagree: {off} is off")), "{text}");
    assert!(text.contains(&format!("{state} = -")), "{text}");
    r
}

#[test]
fn quadratic_drag_without_its_sign_is_refused() {
    let reference = fixture("throw-drag.toml");
    let wrong = reference.replace("ydot*abs(ydot)", "ydot^2");
    assert_ne!(wrong, reference);
    assert_refused_on_the_other_side(&reference, &wrong, "y''", "ydot");
    // Written otherwise but right: accepted.
    let right = reference.replace(
        "\"-g - c/m*ydot*abs(ydot)\"",
        "\"-(m*g + c*abs(ydot)*ydot)/m\"",
    );
    assert_ne!(right, reference);
    let r = run_check(&right, &reference);
    assert!(r.agree, "{r}");
    assert!(
        r.equations
            .iter()
            .all(|e| e.max_relative_difference < 1e-13)
    );
    // The drag coefficient and the mass have ranges from 0: never sampled negative, so
    // abs(c) for c is accepted (it is c wherever c may be).
    let abs_c = reference.replace("- c/m", "- abs(c)/m");
    assert_ne!(abs_c, reference);
    assert!(run_check(&abs_c, &reference).agree);
    // g has no range: abs(g) for g is caught (at a negative g).
    let abs_g = reference.replace("\"-g -", "\"-abs(g) -");
    assert_ne!(abs_g, reference);
    let r = run_check(&abs_g, &reference);
    assert!(!r.agree, "{r}");
    let w = r.worst.unwrap();
    assert!(
        w.params.iter().any(|(n, v, _)| n == "g" && *v < 0.0),
        "{:?}",
        w.params
    );
}

#[test]
fn a_spring_force_with_abs_is_refused() {
    let reference = fixture("spring.toml");
    let wrong = reference.replace("-k/m*x", "-k/m*abs(x)");
    assert_ne!(wrong, reference);
    assert_refused_on_the_other_side(&reference, &wrong, "x''", "x");
    let right = reference.replace("-k/m*x", "-(x*k)/m");
    assert!(run_check(&right, &reference).agree);
}

#[test]
fn a_squared_spin_rate_with_abs_is_refused_against_the_lagrangian() {
    let reference = fixture("spherical-pendulum-lagrange.toml");
    let typed = fixture("spherical-pendulum.toml");
    let r = run_check(&typed, &reference);
    assert!(r.agree, "{r}");
    let wrong = typed.replace("cos(theta)*psidot^2", "cos(theta)*psidot*abs(psidot)");
    assert_ne!(wrong, typed);
    // The typed file lists thetadot before psi; the Lagrangian orders coordinates
    // first. Compare the sets at the start by hand in the reference's order.
    let (y, rf) = (parse(&wrong), parse(&reference));
    let start = rf.initial_state(&rf.default_values()).unwrap();
    let names: Vec<&str> = rf.states.iter().map(|s| s.name.as_str()).collect();
    let mine: Vec<f64> = y
        .states
        .iter()
        .map(|s| start[names.iter().position(|n| *n == s.name).unwrap()])
        .collect();
    let theta_acc = |m: &Model, y: &[f64]| {
        let k = m.states.iter().position(|s| s.name == "thetadot").unwrap();
        rhs_at(m, y)[k]
    };
    assert!((theta_acc(&y, &mine) - theta_acc(&rf, &start)).abs() < 1e-12);
    let r = check(&y, &rf, &CheckOptions::default()).unwrap();
    assert!(!r.agree, "{r}");
    let w = r.worst.as_ref().unwrap();
    assert_eq!(w.equation, "theta''");
    let (_, psidot, _) = w.state.iter().find(|(n, ..)| n == "psidot").unwrap();
    assert!(*psidot < 0.0, "{r}");
    assert!(r.to_string().contains("psidot = -"), "{r}");
}

#[test]
fn a_lagrangian_file_may_be_the_one_checked() {
    // "yours" derived from T and V, the typed textbook equations as the reference.
    let r = run_check(
        &fixture("spherical-pendulum-lagrange.toml"),
        &fixture("spherical-pendulum.toml"),
    );
    assert!(r.agree, "{r}");
    assert!(
        r.equations
            .iter()
            .all(|e| e.max_relative_difference < 1e-12),
        "{r}"
    );
    // A slip in the Lagrangian's T (the azimuthal term without sin²θ) is caught.
    let slip =
        fixture("spherical-pendulum-lagrange.toml").replace("sin(theta)^2*psidot^2", "psidot^2");
    let r = run_check(&slip, &fixture("spherical-pendulum.toml"));
    assert!(!r.agree, "{r}");
}

#[test]
fn the_shipped_pairs_still_agree_at_every_sign_and_scale() {
    let r = run_check(
        &example("double-pendulum.toml"),
        &example("double-pendulum-lagrange.toml"),
    );
    assert!(r.agree, "{r}");
    assert_eq!(r.points, 1000);
    for e in &r.equations {
        assert!(e.max_relative_difference < 1e-10, "{r}");
    }
    // Every built-in activity's model against itself: enough finite points at both signs
    // (the spring throw's sqrt, the whirling mass's divisions), and no rounding noise
    // mistaken for a difference.
    for (id, text) in dynlab_model::builtin::BUILTIN_MODELS {
        let r = run_check(text, text);
        assert!(r.agree, "{id}: {r}");
        assert_eq!(r.points, 1000, "{id}: {r}");
    }
}

#[test]
fn points_where_yours_is_not_finite_are_left_out_and_reported() {
    let reference = fixture("spring.toml");
    // sqrt(k/m)^2 is k/m wherever k/m ≥ 0; m and k have no range, so at half of the
    // points one of them is negative and yours is not finite there.
    let rooted = reference.replace("-k/m*x", "-sqrt(k/m)^2*x");
    assert_ne!(rooted, reference);
    let r = run_check(&rooted, &reference);
    assert!(r.agree, "{r}");
    assert!(r.skipped_yours > 100, "{r}");
    let nf = r.yours_not_finite.as_ref().unwrap();
    assert!(nf.why.contains("square root of a negative number"), "{nf}");
    assert!(r.to_string().contains("where yours is not finite"), "{r}");
    // Not finite anywhere: refused, naming a state and why.
    let never = reference.replace("-k/m*x", "-k/m*x + sqrt(-1 - k^2)*x/m");
    let e = check(&parse(&never), &parse(&reference), &CheckOptions::default()).unwrap_err();
    assert!(
        e.0.contains("only 0 of 8000 random points could be compared"),
        "{e}"
    );
    assert!(e.0.contains("x = "), "{e}");
    assert!(e.0.contains("square root of a negative number"), "{e}");
}

#[test]
fn the_points_are_reproducible() {
    let reference = fixture("throw-drag.toml");
    let wrong = reference.replace("ydot*abs(ydot)", "ydot^2");
    let (a, b) = (run_check(&wrong, &reference), run_check(&wrong, &reference));
    assert_eq!(a.to_string(), b.to_string());
}
