//! "Check my equations": right equations agree however they are written, wrong ones are
//! caught and the wrong equation is named.

use dynlab_model::Model;
use dynlab_model::check::{CheckOptions, check};

/// The elastic pendulum from its energies (tests/fixtures/elastic-lagrange.toml).
fn lagrangian() -> String {
    let path = format!(
        "{}/tests/fixtures/elastic-lagrange.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(path).unwrap()
}

fn typed() -> String {
    let path = format!(
        "{}/../../models/elastic-pendulum.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(path).unwrap()
}

fn parse(text: &str) -> Model {
    Model::parse(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

#[test]
fn the_typed_elastic_pendulum_agrees_with_its_lagrangian() {
    let r = check(
        &parse(&typed()),
        &parse(&lagrangian()),
        &CheckOptions::default(),
    )
    .unwrap();
    assert!(r.agree, "{r}");
    assert_eq!(r.points, 1000);
    assert_eq!(r.equations.len(), 4);
    for e in &r.equations {
        assert!(e.max_relative_difference < 1e-12, "{r}");
    }
    assert_eq!(r.varied, ["m", "k", "L0", "g"]);
    assert!(r.worst.is_none());
    // Written differently (expanded, reordered, divided through): still agrees.
    let other = typed().replace(
        r#""R*thetadot^2 + g*sin(theta) - k/m*(R - L0)""#,
        r#""(m*R*thetadot^2 + m*g*sin(theta) - k*R + k*L0)/m""#,
    );
    assert_ne!(other, typed());
    let r = check(
        &parse(&other),
        &parse(&lagrangian()),
        &CheckOptions::default(),
    )
    .unwrap();
    assert!(r.agree, "{r}");
}

#[test]
fn wrong_equations_are_caught_and_named() {
    for (from, to, off) in [
        // The Coriolis term with the wrong sign.
        ("- 2*Rdot*thetadot", "+ 2*Rdot*thetadot", "theta''"),
        // A factor of 2 too many. (k instead of k/m is a term of the wrong dimension,
        // refused when the file is read: see tests/units.rs.)
        ("- k/m*(R - L0)", "- 2*k/m*(R - L0)", "R''"),
        // sin and cos exchanged in the gravity terms.
        ("g*sin(theta) - k", "g*cos(theta) - k", "R''"),
        // The centripetal term forgotten.
        ("R*thetadot^2 + g", "g", "R''"),
    ] {
        let wrong = typed().replace(from, to);
        assert_ne!(wrong, typed(), "{from}");
        let r = check(
            &parse(&wrong),
            &parse(&lagrangian()),
            &CheckOptions::default(),
        )
        .unwrap();
        assert!(!r.agree, "{from} → {to} was not caught");
        let w = r.worst.as_ref().unwrap();
        assert_eq!(w.equation, off, "{from} → {to}: {r}");
        let bad: Vec<&str> = r
            .equations
            .iter()
            .filter(|e| !e.agrees)
            .map(|e| e.equation.as_str())
            .collect();
        assert_eq!(bad, [off], "{r}");
        // The report's two values are the two models' equations at that point: the
        // difference is really there.
        assert!((w.yours - w.reference).abs() > 1e-6 * w.reference.abs().max(1e-3));
        let text = r.to_string();
        assert!(text.contains(&format!("disagree: {off} is off")), "{text}");
        assert!(text.contains("m/s²") || text.contains("rad/s²"), "{text}");
    }
}

#[test]
fn a_small_error_is_caught_too() {
    // g = 9.81 typed as a number in one equation, while the reference varies g.
    let wrong = typed().replace("g*cos(theta) - 2", "9.81*cos(theta) - 2");
    let r = check(
        &parse(&wrong),
        &parse(&lagrangian()),
        &CheckOptions::default(),
    )
    .unwrap();
    assert!(!r.agree, "{r}");
    assert_eq!(r.worst.unwrap().equation, "theta''");
}

#[test]
fn mismatched_states_and_parameters_are_explained() {
    let renamed = typed().replace("theta", "phi");
    let e = check(
        &parse(&renamed),
        &parse(&lagrangian()),
        &CheckOptions::default(),
    )
    .unwrap_err();
    assert!(e.0.contains("yours has no theta"), "{}", e.0);
    assert!(e.0.contains("the reference has no phi"), "{}", e.0);
    // A parameter only one side has is held at its default and listed.
    let no_m = lagrangian()
        .replace("m = \"0.25 kg\"", "mass = \"0.25 kg\"")
        .replace("m*", "mass*");
    let r = check(&parse(&typed()), &parse(&no_m), &CheckOptions::default()).unwrap();
    assert_eq!(r.only_yours, ["m"]);
    assert_eq!(r.only_reference, ["mass"]);
}
