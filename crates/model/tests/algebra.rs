//! Property tests of the algebra behind Lagrangian models, on random expressions:
//! simplification changes the form, never the value; the derived equations of motion
//! equal those obtained from the Lagrangian by finite differences.

use dynlab_model::Model;
use dynlab_model::compile::eval_once;
use dynlab_model::expr::Expr;
use dynlab_model::simplify::simplify;
use proptest::prelude::*;

/// A random expression of x, y, a, b: sums, products, quotients, small powers, sin, cos.
fn expr() -> impl Strategy<Value = String> {
    let leaf = prop_oneof![
        Just("x".to_string()),
        Just("y".to_string()),
        Just("a".to_string()),
        Just("b".to_string()),
        (1u32..5).prop_map(|n| n.to_string()),
        Just("0.5".to_string()),
    ];
    leaf.prop_recursive(5, 40, 3, |inner| {
        prop_oneof![
            (inner.clone(), inner.clone()).prop_map(|(p, q)| format!("({p} + {q})")),
            (inner.clone(), inner.clone()).prop_map(|(p, q)| format!("({p} - {q})")),
            (inner.clone(), inner.clone()).prop_map(|(p, q)| format!("({p}*{q})")),
            (inner.clone(), inner.clone()).prop_map(|(p, q)| format!("({p}/(1.5 + {q}^2))")),
            (inner.clone(), 2u32..4).prop_map(|(p, k)| format!("({p})^{k}")),
            inner.clone().prop_map(|p| format!("sin({p})")),
            inner.clone().prop_map(|p| format!("cos({p})")),
            inner.prop_map(|p| format!("-({p})")),
        ]
    })
}

fn at(e: &Expr, v: [f64; 4]) -> Option<f64> {
    let look = |n: &str| match n {
        "x" => Some(v[0]),
        "y" => Some(v[1]),
        "a" => Some(v[2]),
        "b" => Some(v[3]),
        _ => None,
    };
    eval_once(e, &look).filter(|r| r.is_finite())
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(400))]

    #[test]
    fn simplifying_keeps_the_value(text in expr(), v in prop::array::uniform4(-2.0f64..2.0)) {
        let e = Expr::parse(&text).expect("generated text parses");
        let s = simplify(&e);
        if let (Some(x), Some(y)) = (at(&e, v), at(&s, v)) {
            // Rounding: relative to the size of the terms, which expansion can make
            // larger than the result.
            let scale = 1.0 + x.abs().max(y.abs());
            prop_assert!((x - y).abs() <= 1e-9 * scale * 1e3, "{} = {} but {} = {}", e, x, s, y);
        }
        // Its printed form reads back to the same value (what --show prints is usable).
        let again = Expr::parse(&s.to_string()).expect("printed forms parse");
        if let (Some(x), Some(y)) = (at(&s, v), at(&again, v)) {
            prop_assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "{} reads back as {}", s, again);
        }
    }

    #[test]
    fn derived_equations_match_finite_differences_of_the_lagrangian(
        t_extra in expr(),
        v_extra in expr(),
        state in prop::array::uniform4(-1.5f64..1.5),
    ) {
        lagrangian_case(&t_extra, &v_extra, state)?;
    }
}

/// A case proptest found: a term of T oscillating fast in q2 (sin(64 q2³)) made the
/// finite differences' own truncation error larger than a fixed tolerance.
#[test]
fn finite_differences_allow_for_their_truncation_error() {
    lagrangian_case(
        "sin(((y*4))^3)",
        "x",
        [0.0, 1.1513890056423226, 0.0, 0.8510664972143258],
    )
    .expect("the derived equations match");
}

/// T = a positive-definite kinetic energy with random couplings `t_extra`, V = `v_extra`
/// (expressions of x, y, a, b): the derived mass matrix and forces at `state` equal the
/// finite differences of the Lagrangian.
fn lagrangian_case(t_extra: &str, v_extra: &str, state: [f64; 4]) -> Result<(), TestCaseError> {
    // T is positive definite in the velocities (so M is invertible), with couplings
    // through random functions of the coordinates; V is random.
    let shape = |s: &str| {
        s.replace('x', "q1")
            .replace('y', "q2")
            .replace('a', "0.7")
            .replace('b', "1.3")
    };
    let t = format!(
        "(2 + sin(q1)^2)*q1dot^2/2 + (1.5 + cos(q2))*q2dot^2/2 + 0.3*cos(q1 - q2)*q1dot*q2dot + 0.1*q1dot*({})",
        shape(t_extra)
    );
    let v = shape(v_extra);
    let text = format!(
        "[model]\nid = \"p\"\n[state]\nq1 = 0.1\nq2 = 0.2\n[lagrangian]\ncoordinates = [\"q1\", \"q2\"]\nT = \"{t}\"\nV = \"{v}\"\n"
    );
    let model = Model::parse(&text).expect("the random Lagrangian loads");
    let lag = model.lagrange.as_ref().expect("a Lagrangian model");
    // T and L at a state, by direct evaluation.
    let names = ["q1", "q2", "q1dot", "q2dot"];
    let eval = |e: &Expr, y: [f64; 4]| {
        let look = |n: &str| names.iter().position(|m| *m == n).map(|i| y[i]);
        eval_once(e, &look).unwrap_or(f64::NAN)
    };
    let t_expr = Expr::parse(&t).unwrap();
    let l_expr = Expr::parse(&format!("({t}) - ({v})")).unwrap();
    if !eval(&l_expr, state).is_finite() {
        return Ok(());
    }
    let bump = |y: [f64; 4], i: usize, d: f64| {
        let mut z = y;
        z[i] += d;
        z
    };
    // ∂F/∂z_i by central differences of step h, then the mixed second differences.
    let d1 = |f: &Expr, y: [f64; 4], i: usize, h: f64| {
        (eval(f, bump(y, i, h)) - eval(f, bump(y, i, -h))) / (2.0 * h)
    };
    let d2 = |f: &Expr, y: [f64; 4], i: usize, j: usize, h: f64| {
        (d1(f, bump(y, j, h), i, h) - d1(f, bump(y, j, -h), i, h)) / (2.0 * h)
    };
    // Each difference at h and h/2, extrapolated (Richardson: the h² terms cancel);
    // the two differ by about their truncation error, which a fast-oscillating
    // random term (sin(64 q2³)) makes far larger than the tolerance, so it is added.
    let (h, h2) = (1e-4, 5e-5);
    let richardson = |at: &dyn Fn(f64) -> f64| {
        let (a, b) = (at(h), at(h2));
        ((4.0 * b - a) / 3.0, (a - b).abs())
    };
    // Rounding in a second difference: about ε·|F|/h².
    let noise = |f: &Expr| 1e-13 * eval(f, state).abs() / (h2 * h2);
    for i in 0..2 {
        for j in 0..2 {
            // M depends on T alone (V has no velocities).
            let m = eval(&lag.mass[i * 2 + j], state);
            let (fd, trunc) = richardson(&|h| d2(&t_expr, state, 2 + i, 2 + j, h));
            let tol = 1e-5 * (1.0 + fd.abs()) + noise(&t_expr) + trunc;
            prop_assert!((m - fd).abs() < tol, "M{}{}: {} vs {}", i, j, m, fd);
        }
        // f_i = ∂L/∂q_i − Σ_j ∂²L/∂q̇_i∂q_j q̇_j (no t, no Q here).
        let (fd, trunc) = richardson(&|h| {
            d1(&l_expr, state, i, h)
                - (0..2)
                    .map(|j| d2(&l_expr, state, 2 + i, j, h) * state[2 + j])
                    .sum::<f64>()
        });
        let f = eval(&lag.force[i], state);
        let tol = 1e-4 * (1.0 + fd.abs()) + noise(&l_expr) + trunc;
        prop_assert!((f - fd).abs() < tol, "f{}: {} vs {}", i, f, fd);
    }
    Ok(())
}
