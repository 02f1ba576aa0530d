//! stacked-balls: the hand calculation of the paper's Steps 1–4, conservation laws in each
//! collision, the plastic and single-ball limits, and the refusals.

use dynlab_activities::stacked_balls::restitution_from_drop;
use dynlab_activities::{Activity, Numerics, Outcome, ResultValue, find, params_from_text};
use proptest::prelude::*;

fn activity() -> &'static dyn Activity {
    find("stacked-balls").expect("stacked-balls is registered")
}

fn run(assignments: &[&str]) -> Outcome<'static> {
    let a = activity();
    let p = params_from_text(a, assignments.iter().copied()).expect("valid parameters");
    a.run(&p, &Numerics::default()).expect("run succeeds")
}

fn speeds(o: &Outcome) -> Vec<f64> {
    match o.get("speeds") {
        Some(ResultValue::List(v)) => v.clone(),
        other => panic!("speeds is not a list: {other:?}"),
    }
}

fn col(o: &Outcome, name: &str) -> Vec<f64> {
    o.table.column(name).expect(name).values.clone()
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

/// Solves the two collision laws as a 2×2 linear system by Cramer's rule, independently of
/// the library's closed form:
///   m1 a + m2 b = m1 u + m2 w      (momentum)
///   −a  +   b   = e (u − w)        (restitution)
fn collide_by_cramer(m1: f64, u: f64, m2: f64, w: f64, e: f64) -> (f64, f64) {
    let [[a11, a12], [a21, a22]] = [[m1, m2], [-1.0, 1.0]];
    let (r1, r2) = (m1 * u + m2 * w, e * (u - w));
    let det = a11 * a22 - a12 * a21;
    ((r1 * a22 - a12 * r2) / det, (a11 * r2 - a21 * r1) / det)
}

#[test]
fn default_case_matches_the_hand_calculation() {
    let o = run(&[]);
    // By hand: V = √(2·9.81·1) = 4.42944691807002 m/s; ball 1 leaves the floor at 0.8 V.
    let v = (2.0f64 * 9.81 * 1.0).sqrt();
    let u1 = 0.80 * v;
    let (u1_final, u2) = collide_by_cramer(0.60, u1, 0.06, -v, 0.85);
    let (u2_final, u3) = collide_by_cramer(0.06, u2, 0.02, -v, 0.90);
    // The same numbers written out (computed separately in Python from the same laws).
    assert!(close(u1_final, 2.202643149258456, 1e-12));
    assert!(close(u2_final, 2.610353604217174, 1e-12));
    assert!(close(u3, 14.678583070995222, 1e-12));

    let s = speeds(&o);
    assert_eq!(s.len(), 3);
    for (got, want) in s.iter().zip([u1_final, u2_final, u3]) {
        assert!(close(*got, want, 1e-12), "{got} vs {want}");
    }
    assert!(close(o.number("top_speed").unwrap(), u3, 1e-12));
    assert!(close(
        o.number("rebound_height").unwrap(),
        10.981692200413226,
        1e-12
    ));
    assert!(close(o.number("ideal_height").unwrap(), 49.0, 1e-15));
    assert!(o.stats.is_none());
}

#[test]
fn every_result_key_is_present_in_order() {
    let a = activity();
    let o = run(&[]);
    let keys: Vec<&str> = o.results.iter().map(|(k, _)| *k).collect();
    let specs: Vec<&str> = a.results().iter().map(|r| r.key).collect();
    assert_eq!(keys, specs);
    assert_eq!(
        keys,
        ["top_speed", "rebound_height", "ideal_height", "speeds"]
    );
    for (k, v) in &o.results {
        assert_ne!(*v, ResultValue::Missing, "{k} missing");
    }
}

#[test]
fn ideal_limit_two_and_three_balls() {
    // e = 1, m[i+1]/m[i] = 1e-6: the paper's Steps 1–2, (2ⁿ − 1) V and (2ⁿ − 1)² h.
    let (g, h) = (9.81, 1.3);
    let v = (2.0f64 * g * h).sqrt();
    let o = run(&["n=2", "m=1,1e-6", "e=1,1", "h=1.3"]);
    assert!(close(o.number("top_speed").unwrap(), 3.0 * v, 1e-5));
    assert!(close(o.number("rebound_height").unwrap(), 9.0 * h, 1e-5));
    assert!(close(o.number("ideal_height").unwrap(), 9.0 * h, 1e-15));

    let o = run(&["n=3", "m=1,1e-6,1e-12", "e=1,1,1", "h=1.3"]);
    assert!(close(o.number("top_speed").unwrap(), 7.0 * v, 1e-5));
    assert!(close(o.number("rebound_height").unwrap(), 49.0 * h, 1e-5));
    assert!(close(o.number("ideal_height").unwrap(), 49.0 * h, 1e-15));
    // The bottom ball barely notices the light ones: it keeps ≈ V upward.
    assert!(close(speeds(&o)[0], v, 1e-5));
}

#[test]
fn momentum_and_restitution_in_every_collision_energy_when_elastic() {
    for (m, e) in [
        ("0.5,0.2,0.1,0.05", "1,1,1,1"),
        ("0.3,0.9,0.1,2.0", "0.7,0.5,0.95,0.2"),
        ("0.6,0.06,0.02", "0.80,0.85,0.90"),
    ] {
        let n = m.split(',').count();
        let o = run(&[
            &format!("n={n}"),
            &format!("m={m}"),
            &format!("e={e}"),
            "h=0.8",
        ]);
        let ms = col(&o, "m");
        let es = col(&o, "e");
        let (before, after, fin) = (
            col(&o, "v_before"),
            col(&o, "v_after_impact"),
            col(&o, "v_final"),
        );
        let v = (2.0f64 * 9.81 * 0.8).sqrt();
        // Every ball falls at V before its impact; ball 1 leaves the floor at e[0] V.
        assert!(before.iter().all(|b| close(*b, -v, 1e-14)));
        assert!(close(after[0], es[0] * v, 1e-14));
        let elastic = es.iter().all(|x| *x == 1.0);
        for k in 0..n - 1 {
            // Collision of ball k (below: after_k → fin_k) and ball k+1 (before → after).
            let p0 = ms[k] * after[k] + ms[k + 1] * before[k + 1];
            let p1 = ms[k] * fin[k] + ms[k + 1] * after[k + 1];
            assert!(
                (p1 - p0).abs() <= 1e-12 * (ms[k] + ms[k + 1]) * v,
                "momentum {k}"
            );
            // Separation = e × approach.
            let sep = after[k + 1] - fin[k];
            let app = after[k] - before[k + 1];
            assert!(
                (sep - es[k + 1] * app).abs() <= 1e-12 * v,
                "restitution {k}"
            );
            if elastic {
                let ke0 = ms[k] * after[k].powi(2) + ms[k + 1] * before[k + 1].powi(2);
                let ke1 = ms[k] * fin[k].powi(2) + ms[k + 1] * after[k + 1].powi(2);
                assert!(close(ke1, ke0, 1e-12), "energy {k}: {ke1} vs {ke0}");
            }
        }
        // The top ball is struck only once.
        assert_eq!(fin[n - 1], after[n - 1]);
        assert_eq!(speeds(&o), fin);
    }
}

#[test]
fn plastic_impacts_make_the_balls_move_together() {
    let (g, h) = (9.81, 1.0);
    let v = (2.0f64 * g * h).sqrt();
    // Two balls, e = 0: ball 1 stops on the floor, then m2 falling at V sticks to it:
    // common velocity −V m2/(m1 + m2).
    let o = run(&["n=2", "m=0.6,0.2", "e=0,0"]);
    let s = speeds(&o);
    let common = -v * 0.2 / (0.6 + 0.2);
    assert!(close(s[0], common, 1e-14) && close(s[1], common, 1e-14));
    // The top ball still moves down: it does not rise.
    assert!(o.number("top_speed").unwrap() < 0.0);
    assert_eq!(o.number("rebound_height"), Some(0.0));
    assert_eq!(col(&o, "rebound_height"), vec![0.0, 0.0]);

    // Three balls, e = 0 throughout: the top pair ends with one velocity.
    let o = run(&["n=3", "m=0.6,0.06,0.02", "e=0,0,0"]);
    let s = speeds(&o);
    assert!(close(s[1], s[2], 1e-14));
    let u2 = -v * 0.06 / 0.66; // ball 2 after sticking to ball 1
    assert!(close(s[0], u2, 1e-14));
    assert!(close(s[2], (0.06 * u2 - 0.02 * v) / 0.08, 1e-14));
}

#[test]
fn single_ball_rebounds_to_e_squared_h() {
    let o = run(&["n=1", "m=0.3", "e=0.7", "h=2.0", "g=9.8"]);
    assert!(close(
        o.number("rebound_height").unwrap(),
        0.49 * 2.0,
        1e-14
    ));
    assert!(close(
        o.number("top_speed").unwrap(),
        0.7 * (2.0f64 * 9.8 * 2.0).sqrt(),
        1e-14
    ));
    assert!(close(o.number("ideal_height").unwrap(), 2.0, 1e-15));
    assert_eq!(o.table.rows(), 1);
    // The drop test recovers e from the rebound.
    let e = restitution_from_drop(2.0, o.number("rebound_height").unwrap());
    assert!(close(e, 0.7, 1e-14));
}

#[test]
fn restitution_from_a_drop_test() {
    // 1.5 m drop, 0.96 m rebound: e² = 0.64.
    assert!(close(restitution_from_drop(1.5, 0.96), 0.8, 1e-15));
    assert_eq!(restitution_from_drop(1.0, 0.0), 0.0);
    assert!(close(restitution_from_drop(2.0, 2.0), 1.0, 1e-15));
}

#[test]
fn table_has_one_row_per_ball_with_units() {
    let o = run(&[]);
    assert_eq!(o.table.rows(), 3);
    assert_eq!(col(&o, "ball"), vec![1.0, 2.0, 3.0]);
    assert_eq!(col(&o, "m"), vec![0.60, 0.06, 0.02]);
    assert_eq!(col(&o, "e"), vec![0.80, 0.85, 0.90]);
    let units: Vec<(&str, &str)> = o.table.columns.iter().map(|c| (c.name, c.unit)).collect();
    assert_eq!(
        units,
        [
            ("ball", ""),
            ("m", "kg"),
            ("e", ""),
            ("v_before", "m/s"),
            ("v_after_impact", "m/s"),
            ("v_final", "m/s"),
            ("rebound_height", "m")
        ]
    );
    let h = col(&o, "rebound_height");
    let fin = col(&o, "v_final");
    for (hh, v) in h.iter().zip(&fin) {
        assert!(close(*hh, v * v / (2.0 * 9.81), 1e-14));
    }
    assert_eq!(h[2], o.number("rebound_height").unwrap());
}

#[test]
fn units_are_converted() {
    // 100 cm and 600 g, 60 g, 20 g are the defaults.
    let o = run(&["h=100 cm", "m=600 g, 60 g, 20 g"]);
    assert!(close(
        o.number("top_speed").unwrap(),
        14.678583070995222,
        1e-12
    ));
}

fn refusal(assignments: &[&str]) -> (String, String) {
    let e = params_from_text(activity(), assignments.iter().copied()).expect_err("refused");
    (e.field.clone(), e.to_string())
}

#[test]
fn refusals_name_the_parameter_and_the_rule() {
    let (f, m) = refusal(&["n=0"]);
    assert_eq!(f, "n");
    assert!(m.contains("must be ≥ 1 and ≤ 20"), "{m}");
    let (f, m) = refusal(&["n=21"]);
    assert_eq!(f, "n");
    assert!(m.contains("≤ 20"), "{m}");
    let (f, m) = refusal(&["n=2.5"]);
    assert_eq!(f, "n");
    assert!(m.contains("whole number"), "{m}");

    let (f, m) = refusal(&["m=0.6,-0.06,0.02"]);
    assert_eq!(f, "m");
    assert!(m.contains("item 2: must be > 0 kg"), "{m}");
    let (f, m) = refusal(&["e=0.8,1.2,0.9"]);
    assert_eq!(f, "e");
    assert!(m.contains("item 2: must be ≥ 0 and ≤ 1"), "{m}");
    let (f, _) = refusal(&["e=0.8,-0.1,0.9"]);
    assert_eq!(f, "e");
    let (f, m) = refusal(&["h=0"]);
    assert_eq!(f, "h");
    assert!(m.contains("must be > 0 m"), "{m}");
    let (f, _) = refusal(&["g=-9.81"]);
    assert_eq!(f, "g");

    // Lists of the wrong length.
    let (f, m) = refusal(&["m=0.6,0.06"]);
    assert_eq!(f, "m");
    assert_eq!(
        m,
        "m: has 2 values but n = 3; give one mass per ball, bottom to top"
    );
    let (f, m) = refusal(&["n=3", "m=0.6,0.06,0.02", "e=0.8,0.9"]);
    assert_eq!(f, "e");
    assert!(m.contains("e: has 2 values but n = 3"), "{m}");
    // Changing n but not the default lists.
    let (f, m) = refusal(&["n=2"]);
    assert_eq!(f, "m");
    assert!(m.contains("has 3 values but n = 2"), "{m}");
    assert!(m.contains("set m too when you change n"), "{m}");
    let (f, m) = refusal(&["n=2", "m=1,0.5"]);
    assert_eq!(f, "e");
    assert!(m.contains("set e too when you change n"), "{m}");
}

#[test]
fn run_refuses_inconsistent_lists_without_panicking() {
    let a = activity();
    let mut p = a.defaults();
    p.set_text("n", "5").unwrap();
    let err = a.run(&p, &Numerics::default()).expect_err("refused");
    assert_eq!(err.field(), Some("m"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    #[test]
    fn random_stacks_give_finite_results(
        balls in proptest::collection::vec((1e-6f64..1e3, 0.0f64..=1.0), 1..=20),
        h in 1e-3f64..100.0,
        g in 0.1f64..30.0,
    ) {
        let n = balls.len();
        let m: Vec<String> = balls.iter().map(|b| b.0.to_string()).collect();
        let e: Vec<String> = balls.iter().map(|b| b.1.to_string()).collect();
        let o = run(&[&format!("n={n}"), &format!("m={}", m.join(",")),
            &format!("e={}", e.join(",")), &format!("h={h}"), &format!("g={g}")]);
        for (k, v) in &o.results {
            match v {
                ResultValue::Number(x) => prop_assert!(x.is_finite(), "{k} = {x}"),
                ResultValue::List(xs) => prop_assert!(xs.iter().all(|x| x.is_finite()), "{k}"),
                ResultValue::Missing => prop_assert!(false, "{k} missing"),
            }
        }
        prop_assert_eq!(speeds(&o).len(), n);
        // Momentum through the impacts: the floor gives ball 1 its rebound, m₁ (1 + e₀) v₀,
        // and every ball–ball impact conserves momentum, so the total after the sequence is
        // m₁ e₀ v₀ − (m₂ + … + mₙ) v₀. Kinetic energy cannot grow in an impact.
        let v0 = (2.0 * g * h).sqrt();
        let mass: Vec<f64> = balls.iter().map(|b| b.0).collect();
        let after = speeds(&o);
        let p_after: f64 = mass.iter().zip(&after).map(|(m, v)| m * v).sum();
        let p_want = mass[0] * balls[0].1 * v0 - mass[1..].iter().sum::<f64>() * v0;
        let p_scale = mass.iter().sum::<f64>() * v0;
        prop_assert!((p_after - p_want).abs() <= 1e-12 * p_scale, "momentum {p_after} against {p_want}");
        let ke_after: f64 = mass.iter().zip(&after).map(|(m, v)| 0.5 * m * v * v).sum();
        let ke_before = 0.5 * mass[0] * (balls[0].1 * v0).powi(2)
            + 0.5 * mass[1..].iter().sum::<f64>() * v0 * v0;
        prop_assert!(ke_after <= ke_before * (1.0 + 1e-12), "kinetic energy grew: {ke_after} > {ke_before}");
        prop_assert!(o.number("rebound_height").unwrap() >= 0.0);
        // Energy never grows: the top ball cannot rise above ideal (e ≤ 1).
        prop_assert!(o.number("rebound_height").unwrap()
            <= o.number("ideal_height").unwrap() * (1.0 + 1e-9));
    }

    #[test]
    fn arbitrary_text_never_panics(name in "n|m|e|h|g", text in "\\PC{0,20}") {
        let a = activity();
        let assignment = format!("{name}={text}");
        if let Ok(p) = params_from_text(a, [assignment.as_str()]) {
            let _ = a.run(&p, &Numerics::default());
        }
    }
}

/// The heights plot names a curve for each of up to 20 balls; a run with n balls draws n
/// of them (it used to panic on the first ball the run did not have).
#[test]
fn heights_plot_has_one_curve_per_ball() {
    let act = dynlab_activities::find("stacked-balls").unwrap();
    for (n, m, e) in [
        ("2", "0.6,0.06", "0.8,0.85"),
        ("3", "0.6,0.06,0.02", "0.8,0.85,0.9"),
    ] {
        let p = dynlab_activities::params_from_text(
            act,
            [
                format!("n={n}").as_str(),
                format!("m={m}").as_str(),
                format!("e={e}").as_str(),
            ],
        )
        .unwrap();
        let outcome = act
            .run(&p, &dynlab_activities::Numerics::default())
            .unwrap();
        let plots = dynlab_activities::view::plots(act, &p, &outcome);
        let labels: Vec<&str> = plots[0].series.iter().map(|s| s.label.as_str()).collect();
        let want: Vec<String> = (1..=n.parse::<usize>().unwrap())
            .map(|i| format!("ball {i}"))
            .collect();
        assert_eq!(labels, want);
    }
}
