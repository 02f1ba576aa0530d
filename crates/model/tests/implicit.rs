//! Issue 19, item 2: equations given implicitly, linear in the accelerations as
//! Lagrange's equations come out on paper, are solved for the accelerations at every
//! evaluation and checked like explicit ones.

use dynlab_activities::{Activity, Numerics};
use dynlab_core::System;
use dynlab_model::check::{CheckOptions, check};
use dynlab_model::{Model, ModelActivity};

fn example(name: &str) -> String {
    let path = format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn parse(text: &str) -> Model {
    Model::parse(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

fn refused(text: &str) -> dynlab_model::ModelError {
    match Model::parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

fn rhs(m: &Model, values: &[f64], t: f64, y: &[f64]) -> Vec<f64> {
    let sys = m.system(values).unwrap();
    let mut dy = vec![0.0; y.len()];
    sys.rhs(t, y, &mut dy);
    dy
}

#[test]
fn the_implicit_double_pendulum_is_the_textbook_one_and_the_lagrangian_one() {
    let implicit = parse(&example("double-pendulum-implicit.toml"));
    let c = implicit.coupled.as_ref().expect("implicit equations");
    assert_eq!(c.n(), 2);
    assert!(implicit.lagrange.is_none());
    // At random states, against the textbook's explicit formulas evaluated here by hand
    // (the same formulas as models/double-pendulum.toml, an independent form).
    let (m1, m2, l1, l2, g) = (1.3, 0.7, 0.9, 1.2, 9.81);
    let values: Vec<f64> = implicit
        .params
        .iter()
        .map(|p| match p.name.as_str() {
            "m1" => m1,
            "m2" => m2,
            "L1" => l1,
            "L2" => l2,
            "g" => g,
            _ => p.value,
        })
        .collect();
    let names: Vec<&str> = implicit.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["theta1", "theta2", "theta1dot", "theta2dot"]);
    for (th1, th2, w1, w2) in [
        (2.1, -0.2, 0.0, 0.0),
        (-0.7, 1.9, 3.1, -2.4),
        (3.0, 3.1, -5.0, 7.5),
    ] {
        let d: f64 = th1 - th2;
        let den = 2.0 * m1 + m2 - m2 * (2.0 * d).cos();
        let a1 = (-g * (2.0 * m1 + m2) * th1.sin()
            - m2 * g * (th1 - 2.0 * th2).sin()
            - 2.0 * d.sin() * m2 * (w2 * w2 * l2 + w1 * w1 * l1 * d.cos()))
            / (l1 * den);
        let a2 = 2.0
            * d.sin()
            * (w1 * w1 * l1 * (m1 + m2) + g * (m1 + m2) * th1.cos() + w2 * w2 * l2 * m2 * d.cos())
            / (l2 * den);
        let dy = rhs(&implicit, &values, 0.0, &[th1, th2, w1, w2]);
        assert_eq!(dy[..2], [w1, w2]);
        for (got, want) in dy[2..].iter().zip([a1, a2]) {
            assert!(
                (got - want).abs() < 1e-13 * (1.0 + want.abs()),
                "{got} vs {want}"
            );
        }
    }
    // The check against the derivation from T and V, and against the typed explicit
    // file: agreement to rounding.
    for reference in ["double-pendulum-lagrange.toml", "double-pendulum.toml"] {
        let r = check(
            &implicit,
            &parse(&example(reference)),
            &CheckOptions::default(),
        )
        .unwrap();
        assert!(r.agree, "{reference}: {r}");
        for e in &r.equations {
            assert!(e.max_relative_difference < 1e-12, "{reference}: {r}");
        }
    }
    // A whole run: the same answers as the explicit file's to the integration's
    // tolerance (DOP853 at 1e-12 on a chaotic system over 10 s).
    let (a, b) = (
        ModelActivity::load(&example("double-pendulum-implicit.toml")).unwrap(),
        ModelActivity::load(&example("double-pendulum.toml")).unwrap(),
    );
    let n = Numerics {
        rtol: 1e-12,
        atol: 1e-12,
        ..Numerics::default()
    };
    let (oa, ob) = (
        a.run(&a.defaults(), &n).unwrap(),
        b.run(&b.defaults(), &n).unwrap(),
    );
    for key in ["max_theta2dot", "min_y2", "final_E"] {
        let (x, y) = (oa.number(key).unwrap(), ob.number(key).unwrap());
        assert!((x - y).abs() < 1e-8 * (1.0 + y.abs()), "{key}: {x} vs {y}");
    }
}

#[test]
fn wrong_implicit_equations_are_refused_and_named() {
    let text = example("double-pendulum-implicit.toml");
    let reference = parse(&example("double-pendulum-lagrange.toml"));
    for (from, to, off) in [
        // Every slip puts both accelerations off: the system is coupled.
        // The centripetal coupling with the wrong sign.
        (
            "= \"-m2*L2*sin(D)*theta2dot^2",
            "= \"m2*L2*sin(D)*theta2dot^2",
            vec!["theta1''", "theta2''"],
        ),
        // m2 for m1 + m2 in the upper rod's inertia.
        (
            "(m1 + m2)*L1*theta1''",
            "m2*L1*theta1''",
            vec!["theta1''", "theta2''"],
        ),
        // sin for cos in the coupling term.
        (
            "L1*cos(D)*theta1'' + L2",
            "L1*sin(D)*theta1'' + L2",
            vec!["theta1''", "theta2''"],
        ),
        // A sign-dependent slip: theta1dot^2 as theta1dot*abs(theta1dot).
        (
            "L1*sin(D)*theta1dot^2",
            "L1*sin(D)*theta1dot*abs(theta1dot)",
            vec!["theta1''", "theta2''"],
        ),
    ] {
        let wrong = text.replace(from, to);
        assert_ne!(wrong, text, "{from}");
        let r = check(&parse(&wrong), &reference, &CheckOptions::default()).unwrap();
        assert!(!r.agree, "{from} → {to}: {r}");
        let bad: Vec<&str> = r
            .equations
            .iter()
            .filter(|e| !e.agrees)
            .map(|e| e.equation.as_str())
            .collect();
        assert_eq!(bad, off, "{from} → {to}: {r}");
    }
}

#[test]
fn equations_may_mix_explicit_and_implicit_and_put_accelerations_on_either_side() {
    // A pendulum hanging from a cart whose acceleration is prescribed, a(t) = A cos(w t):
    // x'' explicit, the pendulum's equation l φ'' + cos φ x'' = −g sin φ implicit and
    // written with x'' on the right. Independently: φ'' = −(g sin φ + cos φ a(t))/l.
    let text = r#"
[model]
id = "driven-cart"
t_end = "3 s"
[params]
A = "2 m/s^2"
w = "3 rad/s"
l = "0.8 m"
g = "9.81 m/s^2"
[state]
x = "0 m"
xdot = "0 m/s"
phi = "0.3 rad"
phidot = "0 rad/s"
[equations]
"x''" = "A*cos(w*t)"
"l*phi''" = "-g*sin(phi) - cos(phi)*x''"
"#;
    let m = parse(text);
    let c = m.coupled.as_ref().unwrap();
    assert_eq!(c.n(), 2);
    let names: Vec<&str> = m.states.iter().map(|s| s.name.as_str()).collect();
    assert_eq!(names, ["x", "phi", "xdot", "phidot"]);
    let values = m.default_values();
    for (t, phi, phidot) in [(0.0, 0.3, 0.0), (1.7, -2.0, 4.0), (2.9, 3.0, -1.0_f64)] {
        let dy = rhs(&m, &values, t, &[0.5, phi, 1.0, phidot]);
        let a = 2.0 * (3.0 * t).cos();
        let want = -(9.81 * phi.sin() + phi.cos() * a) / 0.8;
        assert!((dy[2] - a).abs() < 1e-15, "{dy:?}");
        assert!((dy[3] - want).abs() < 1e-14 * (1.0 + want.abs()), "{dy:?}");
        assert_eq!([dy[0], dy[1]], [1.0, phidot]);
    }
    // The same model explicit, as the reference of a check: agreement.
    let explicit = text.replace(
        r#""l*phi''" = "-g*sin(phi) - cos(phi)*x''""#,
        r#""phi''" = "-(g*sin(phi) + cos(phi)*A*cos(w*t))/l""#,
    );
    assert_ne!(explicit, text);
    let r = check(&m, &parse(&explicit), &CheckOptions::default()).unwrap();
    assert!(r.agree, "{r}");
    // The statement shows the equations as written.
    let shown = m.to_string();
    assert!(shown.contains("x'' = A*cos(w*t)"), "{shown}");
    assert!(
        shown.contains("l*phi'' = -g*sin(phi) - cos(phi)*x''"),
        "{shown}"
    );
    assert!(
        shown.contains("solved for the accelerations x'', phi''"),
        "{shown}"
    );
    assert_eq!(m.derived_latex().len(), 2);
}

#[test]
fn a_singular_mass_matrix_stops_the_run_with_the_state() {
    // M = [[1, y], [y, 1]] is singular at y = ±1, where the run starts.
    let text = r#"
[model]
id = "singular-implicit"
t_end = "1 s"
[state]
x = 0.5
xdot = 0
y = 1
ydot = 0
[equations]
"x'' + y*y''" = "-x"
"y*x'' + y''" = "-y"
"#;
    let a = ModelActivity::load(text).unwrap();
    let e = a.run(&a.defaults(), &Numerics::default()).unwrap_err();
    let msg = e.to_string();
    assert!(msg.contains("singular"), "{msg}");
    assert!(msg.contains("y = 1.000000"), "{msg}");
    assert!(!msg.contains("NaN"), "{msg}");
    // Away from y = ±1 the accelerations are the solution of the 2 × 2 system by
    // Cramer's rule, x'' = (−x + y²)/(1 − y²), y'' = (x y − y)/(1 − y²).
    let m = parse(&text.replace("y = 1\n", "y = 0.5\n"));
    let values = m.default_values();
    for (x, y) in [(0.5, 0.5), (-1.2, 0.3), (2.0, -3.0_f64)] {
        let dy = rhs(&m, &values, 0.0, &[x, y, 0.0, 0.0]);
        let det = 1.0 - y * y;
        let (ax, ay) = ((-x + y * y) / det, (x * y - y) / det);
        assert!((dy[2] - ax).abs() < 1e-14 * (1.0 + ax.abs()), "{dy:?}");
        assert!((dy[3] - ay).abs() < 1e-14 * (1.0 + ay.abs()), "{dy:?}");
    }
    // A set singular everywhere (the second equation twice the first) cannot be
    // checked: refused, naming a state and why, never a NaN compared.
    let twice = text.replace("\"y*x'' + y''\" = \"-y\"", "\"2*x'' + 2*y*y''\" = \"-2*x\"");
    assert_ne!(twice, text);
    let reference = text
        .replace("\"x'' + y*y''\" = \"-x\"", "\"x''\" = \"-x\"")
        .replace("\"y*x'' + y''\" = \"-y\"", "\"y''\" = \"-y\"");
    let e = check(&parse(&twice), &parse(&reference), &CheckOptions::default()).unwrap_err();
    assert!(e.0.contains("only 0 of"), "{e}");
    assert!(e.0.contains("singular"), "{e}");
    assert!(e.0.contains("x = "), "{e}");
}

#[test]
fn bad_implicit_equations_are_refused_at_the_place() {
    let base = r#"
[model]
id = "bad"
[params]
m = "1 kg"
k = "4 N/m"
[state]
x = "0.1 m"
xdot = "0 m/s"
[equations]
EQ
"#;
    for (eq, field, column, says) in [
        // Not linear in the accelerations.
        (
            r#""m*x''^2" = "-k*x""#,
            "\"m*x''^2\"",
            4,
            "not linear in the accelerations",
        ),
        (
            r#""m*sin(x'')" = "-k*x""#,
            "\"m*sin(x'')\"",
            4,
            "not linear",
        ),
        (r#""m/x''" = "-k*x""#, "\"m/x''\"", 2, "not linear"),
        // An acceleration of no state.
        (r#""m*z''" = "-k*x""#, "\"m*z''\"", 4, "has no state z"),
        // A first derivative.
        (
            r#""m*x'' + x'" = "-k*x""#,
            "\"m*x'' + x'\"",
            10,
            "only second derivatives",
        ),
        // No acceleration at all.
        (
            r#""m*x" = "-k*x""#,
            "equations",
            1,
            "should be a state name",
        ),
    ] {
        let text = base.replace("EQ", eq);
        let e = refused(&text);
        assert_eq!(e.field, field, "{eq}: {}", e.message);
        assert!(e.message.contains(says), "{eq}: {}", e.message);
        assert_eq!(
            (e.line, e.column),
            (11, column),
            "{eq}: {}",
            e.render("bad.toml")
        );
    }
    // Two equations for one acceleration, or one for two.
    let two = base.replace("EQ", "\"m*x''\" = \"-k*x\"\n\"2*m*x''\" = \"-2*k*x\"");
    let e = refused(&two);
    assert!(
        e.message
            .contains("2 equations in the accelerations for 1 acceleration"),
        "{}",
        e.message
    );
    let coupled = base
        .replace(
            "xdot = \"0 m/s\"",
            "xdot = \"0 m/s\"\ny = \"0 m\"\nydot = \"0 m/s\"",
        )
        .replace("EQ", "\"m*x'' + m*y''\" = \"-k*x\"");
    let e = refused(&coupled);
    assert!(
        e.message
            .contains("1 equation in the accelerations for 2 accelerations that no explicit equation gives (x'', y'')"),
        "{}",
        e.message
    );
    // An acceleration whose velocity is not in [state] starts from rest (issue 19,
    // item 8), as in [lagrangian] and typed equations.
    let no_velocity = base
        .replace("xdot = \"0 m/s\"\n", "")
        .replace("EQ", "\"m*x''\" = \"-k*x\"");
    assert_ne!(no_velocity, base);
    let m = parse(&no_velocity);
    let xdot = m
        .states
        .iter()
        .find(|s| s.name == "xdot")
        .expect("xdot made");
    assert_eq!(xdot.unit, "m/s");
}

#[test]
fn the_live_sheet_refuses_implicit_equations_and_says_why() {
    let m = parse(&example("double-pendulum-implicit.toml"));
    let Err(e) = dynlab_model::sheet::plan(
        &m,
        &m.default_values(),
        dynlab_model::sheet::Scheme::Euler,
        1e-3,
    ) else {
        panic!("the sheet of implicit equations was written");
    };
    assert_eq!(e.field, "equations");
    assert!(e.message.contains("implicit equations"), "{}", e.message);
    // The explicit file of the same pendulum is written.
    let explicit = parse(&example("double-pendulum.toml"));
    assert!(
        dynlab_model::sheet::plan(
            &explicit,
            &explicit.default_values(),
            dynlab_model::sheet::Scheme::Euler,
            1e-3
        )
        .is_ok()
    );
}
