//! The accelerations solved from Lagrange's M q̈ = f for reading (`solve --show`): the
//! textbook's form where it is known, and equal to the numerical solution of M q̈ = f
//! everywhere.

use dynlab_core::System;
use dynlab_model::Model;
use dynlab_model::compile::eval_once;
use dynlab_model::expr::Expr;
use dynlab_model::simplify::{factored, latex};
use proptest::prelude::*;

fn example(name: &str) -> String {
    let path = format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(path).unwrap()
}

fn parse(text: &str) -> Model {
    Model::parse(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

#[test]
fn the_elastic_pendulum_reads_as_its_typed_equations() {
    let m = parse(
        &std::fs::read_to_string(format!(
            "{}/tests/fixtures/elastic-lagrange.toml",
            env!("CARGO_MANIFEST_DIR")
        ))
        .unwrap(),
    );
    let solved = &m.lagrange.as_ref().unwrap().solved;
    let shown: Vec<String> = solved.iter().map(|(l, r)| format!("{l} = {r}")).collect();
    // The typed model of the same pendulum (models/elastic-pendulum.toml) writes them so.
    let typed = parse(&example("elastic-pendulum.toml"));
    let written: Vec<String> = typed
        .equations
        .iter()
        .filter(|e| e.lhs.ends_with("''"))
        .map(|e| format!("{} = {}", e.lhs, e.rhs.text.trim()))
        .collect();
    assert_eq!(shown, written);
    assert_eq!(
        shown,
        [
            "R'' = R*thetadot^2 + g*sin(theta) - k/m*(R - L0)",
            "theta'' = (g*cos(theta) - 2*Rdot*thetadot)/R"
        ]
    );
    // The statement prints them, and LaTeX reads like a textbook's.
    assert!(
        m.to_string()
            .contains("solved for the accelerations:\n  R'' = R*thetadot^2")
    );
    let tex = m.derived_latex();
    assert!(
        tex.iter()
            .any(|t| t.starts_with(r"\ddot{R} = R \dot{\theta}^{2} + g \sin \theta")),
        "{tex:?}"
    );
}

#[test]
fn one_coordinate_is_solved_and_factored() {
    // A pendulum of length l on a cart driven at x = A sin(w t): one coordinate.
    let m = parse(
        r#"
[model]
id = "driven"
[params]
m = "1 kg"
l = "0.5 m"
g = "9.81 m/s^2"
A = "0.1 m"
w = "3 rad/s"
[state]
theta = "0.2 rad"
[outputs]
xdot_cart = "A*w*cos(w*t)"
[lagrangian]
coordinates = ["theta"]
T = "m*((xdot_cart + l*thetadot*cos(theta))^2 + (l*thetadot*sin(theta))^2)/2"
V = "-m*g*l*cos(theta)"
"#,
    );
    let (lhs, rhs) = &m.lagrange.as_ref().unwrap().solved[0];
    assert_eq!(lhs.to_string(), "theta''");
    // θ̈ = −(g sin θ − A w² sin(w t) cos θ)/l, in some order of its terms.
    let want = Expr::parse("-(g*sin(theta) - A*w^2*sin(w*t)*cos(theta))/l").unwrap();
    for (theta, t) in [(0.2, 0.0), (-1.1, 0.7), (2.5, 3.3)] {
        let at = |n: &str| match n {
            "theta" => Some(theta),
            "thetadot" => Some(0.4),
            "t" => Some(t),
            "m" => Some(1.0),
            "l" => Some(0.5),
            "g" => Some(9.81),
            "A" => Some(0.1),
            "w" => Some(3.0),
            _ => None,
        };
        let (a, b) = (eval_once(rhs, &at).unwrap(), eval_once(&want, &at).unwrap());
        assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()), "{rhs}: {a} vs {b}");
    }
    assert!(!rhs.to_string().contains("m"), "the mass cancels: {rhs}");
}

#[test]
fn the_double_pendulum_solved_equals_the_numerical_solution_of_m_q_f() {
    let m = parse(&example("double-pendulum-lagrange.toml"));
    let solved = m.lagrange.as_ref().unwrap().solved.clone();
    assert_eq!(solved.len(), 2);
    let values = m.default_values();
    let sys = m.system(&values).unwrap();
    let mut seed = 0x9e37_79b9_7f4a_7c15_u64;
    let mut next = move || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 6.0 - 3.0
    };
    for _ in 0..200 {
        let y: Vec<f64> = (0..4).map(|_| next()).collect();
        let mut dy = vec![0.0; 4];
        sys.rhs(0.0, &y, &mut dy);
        let at = |n: &str| {
            if let Some(i) = m.states.iter().position(|s| s.name == n) {
                return Some(y[i]);
            }
            m.params.iter().position(|p| p.name == n).map(|i| values[i])
        };
        for (k, (_, rhs)) in solved.iter().enumerate() {
            let a = eval_once(rhs, &at).unwrap();
            let b = dy[2 + k];
            assert!((a - b).abs() < 1e-10 * (1.0 + b.abs()), "{y:?}: {a} vs {b}");
        }
    }
}

#[test]
fn latex_puts_powers_on_function_names() {
    let tex = |s: &str| latex(&Expr::parse(s).unwrap());
    assert_eq!(tex("sin(theta)^2"), r"\sin^{2} \theta");
    assert_eq!(
        tex("cos(theta1 - theta2)"),
        r"\cos\left(\theta_{1} - \theta_{2}\right)"
    );
}

fn arb_expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("R".to_string()),
        Just("L0".to_string()),
        Just("k".to_string()),
        Just("m".to_string()),
        Just("thetadot".to_string()),
        (1u32..5).prop_map(|n| n.to_string()),
    ];
    leaf.prop_recursive(4, 24, 3, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} + {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("({a} - {b})")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a}*{b}")),
            (inner.clone(), inner.clone()).prop_map(|(a, b)| format!("{a}/({b} + 7)")),
            inner.clone().prop_map(|a| format!("sin({a})")),
        ]
    })
}

proptest! {
    #[test]
    fn factoring_keeps_the_value(text in arb_expr(), r in 0.1f64..3.0, l in 0.1f64..3.0) {
        let e = Expr::parse(&text).unwrap();
        let f = factored(&e, &["R", "thetadot"]);
        let at = |n: &str| match n {
            "R" => Some(r),
            "L0" => Some(l),
            "k" => Some(2.5),
            "m" => Some(0.7),
            "thetadot" => Some(r - l),
            _ => None,
        };
        if let (Some(a), Some(b)) = (eval_once(&e, &at), eval_once(&f, &at)) {
            prop_assert!((a - b).abs() <= 1e-9 * (1.0 + a.abs()), "{text} → {f}: {a} vs {b}");
        }
    }
}
