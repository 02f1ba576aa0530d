//! elastic-pendulum against independent computations: the same physics in Cartesian
//! coordinates integrated by another method at a far tighter tolerance, the bench-anchors'
//! 34-digit reference state, and the spreadsheet recurrences of Euler and Heun.

use dynlab_activities::{Numerics, Outcome, find, params_from_text};
use dynlab_core::{Direction, Event, FnSystem, Method, Options, Solution, solve};
use proptest::prelude::*;

struct Case {
    m: f64,
    k: f64,
    l0: f64,
    g: f64,
    r0: f64,
    theta0: f64,
    rdot0: f64,
    thetadot0: f64,
    t_end: f64,
}

const DEFAULT: Case = Case {
    m: 0.25,
    k: 10.0,
    l0: 0.5,
    g: 9.81,
    r0: 0.75,
    theta0: 0.0,
    rdot0: 0.0,
    thetadot0: 0.0,
    t_end: 10.0,
};

fn run(sets: &[String], numerics: &Numerics) -> Outcome<'static> {
    let a = find("elastic-pendulum").unwrap();
    let p = params_from_text(a, sets.iter().map(String::as_str)).unwrap();
    a.run(&p, numerics).unwrap()
}

fn sets(c: &Case) -> Vec<String> {
    vec![
        format!("m={}", c.m),
        format!("k={}", c.k),
        format!("L0={}", c.l0),
        format!("g={}", c.g),
        format!("R0={}", c.r0),
        format!("theta0={}", c.theta0),
        format!("Rdot0={}", c.rdot0),
        format!("thetadot0={}", c.thetadot0),
        format!("t_end={}", c.t_end),
    ]
}

/// The mass in Cartesian coordinates, y up: m r̈ = −k (|r| − L0) r/|r| − m g ŷ.
fn cartesian(c: &Case) -> (Solution, f64) {
    let (km, l0, g) = (c.k / c.m, c.l0, c.g);
    let sys = FnSystem::new(4, move |_t, s: &[f64], ds: &mut [f64]| {
        let r = s[0].hypot(s[1]);
        let f = -km * (r - l0) / r;
        ds[0] = s[2];
        ds[1] = s[3];
        ds[2] = f * s[0];
        ds[3] = f * s[1] - g;
    });
    // Mass at (R cos θ, −R sin θ); velocity from Ṙ and θ̇.
    let (st, ct) = c.theta0.sin_cos();
    let y0 = [
        c.r0 * ct,
        -c.r0 * st,
        c.rdot0 * ct - c.r0 * c.thetadot0 * st,
        -c.rdot0 * st - c.r0 * c.thetadot0 * ct,
    ];
    let slack = Event::record("slack", Direction::Falling, move |_t, s: &[f64]| {
        s[0].hypot(s[1]) - l0
    });
    let opts = Options::method(Method::Dopri5).with_tol(1e-13, 1e-14);
    (
        solve(&sys, (0.0, c.t_end), y0, &opts, &[slack]).unwrap(),
        l0,
    )
}

/// Maximum of q along the dense solution: fine sampling, then golden-section refinement.
fn dense_max(sol: &Solution, q: impl Fn(&[f64]) -> f64) -> (f64, f64) {
    let (t0, t1) = (sol.t_start(), sol.t_end());
    let n = 200_000;
    let at = |t: f64| q(&sol.at(t).unwrap());
    let mut best = (t0, at(t0));
    for i in 1..=n {
        let t = t0 + (t1 - t0) * i as f64 / n as f64;
        let v = at(t);
        if v > best.1 {
            best = (t, v);
        }
    }
    let dt = (t1 - t0) / n as f64;
    let (mut a, mut b) = ((best.0 - dt).max(t0), (best.0 + dt).min(t1));
    let phi = 0.5 * (5f64.sqrt() - 1.0);
    for _ in 0..100 {
        let (c, d) = (b - phi * (b - a), a + phi * (b - a));
        if at(c) > at(d) { b = d } else { a = c }
    }
    let t = 0.5 * (a + b);
    (t, at(t).max(best.1))
}

/// θ = atan2(−y, x), unwrapped along the path up to time t.
fn unwrapped_theta(sol: &Solution, t: f64) -> f64 {
    let n = 100_000;
    let mut theta = 0.0;
    let mut prev = f64::NAN;
    for i in 0..=n {
        let s = sol.at(t * i as f64 / n as f64).unwrap();
        let raw = (-s[1]).atan2(s[0]);
        if prev.is_nan() {
            theta = raw;
        } else {
            let mut d = raw - prev;
            d -= (d / std::f64::consts::TAU).round() * std::f64::consts::TAU;
            theta += d;
        }
        prev = raw;
    }
    theta
}

fn check_against_cartesian(c: &Case) {
    let out = run(&sets(c), &Numerics::default());
    let (sol, _) = cartesian(c);
    let (t_speed, speed) = dense_max(&sol, |s| s[2].hypot(s[3]));
    let (t_r, r) = dense_max(&sol, |s| s[0].hypot(s[1]));
    let rel = |a: f64, b: f64| ((a - b) / b).abs();
    let got = |k: &str| out.number(k).unwrap();
    assert!(
        rel(got("max_speed"), speed) < 1e-8,
        "max_speed {} vs {speed}",
        got("max_speed")
    );
    assert!(rel(got("max_R"), r) < 1e-8, "max_R {} vs {r}", got("max_R"));
    assert!(
        (got("t_max_speed") - t_speed).abs() < 1e-5,
        "t_max_speed {} vs {t_speed}",
        got("t_max_speed")
    );
    assert!(
        (got("t_max_R") - t_r).abs() < 1e-5,
        "t_max_R {} vs {t_r}",
        got("t_max_R")
    );
    match sol.events.first() {
        Some(e) => {
            assert!(
                (got("slack_t") - e.t).abs() < 1e-9,
                "slack_t {} vs {}",
                got("slack_t"),
                e.t
            );
            let theta = unwrapped_theta(&sol, e.t);
            assert!(
                (got("slack_theta") - theta).abs() < 1e-8,
                "slack_theta {} vs {theta}",
                got("slack_theta")
            );
        }
        None => assert!(out.number("slack_t").is_none()),
    }
}

#[test]
fn default_case_matches_an_independent_cartesian_solution() {
    check_against_cartesian(&DEFAULT);
}

#[test]
fn other_cases_match_too() {
    check_against_cartesian(&Case {
        m: 0.3,
        k: 12.0,
        theta0: 0.2,
        thetadot0: 1.0,
        t_end: 6.0,
        ..DEFAULT
    });
    check_against_cartesian(&Case {
        k: 40.0,
        l0: 0.4,
        r0: 0.6,
        rdot0: -0.5,
        g: 1.62,
        ..DEFAULT
    });
}

#[test]
fn final_state_matches_the_34_digit_reference() {
    // shared/bench-anchors/reference.json, "pendulum": GBS extrapolation at 34 digits.
    let reference = [
        0.889557540832357,
        1.4335209437854735,
        0.8246449539743819,
        -4.0592227099624605,
    ];
    let out = run(&[], &Numerics::default());
    for (name, want) in ["R", "theta", "Rdot", "thetadot"].iter().zip(reference) {
        let col = out.table.column(name).unwrap();
        let got = *col.values.last().unwrap();
        assert!((got - want).abs() < 1e-8, "{name}(10 s) = {got} vs {want}");
    }
}

/// The spreadsheet: one row per step, columns t, R, θ, Ṙ, θ̇, as students set up Excel.
fn spreadsheet(heun: bool, dt: f64, steps: usize) -> Vec<[f64; 5]> {
    let (km, l0, g) = (40.0, 0.5, 9.81);
    let acc = |s: [f64; 5]| {
        let [_, r, th, rd, thd] = s;
        [
            1.0,
            rd,
            thd,
            r * thd * thd + g * th.sin() - km * (r - l0),
            (g * th.cos() - 2.0 * rd * thd) / r,
        ]
    };
    let mut rows = vec![[0.0, 0.75, 0.0, 0.0, 0.0]];
    for _ in 0..steps {
        let s = *rows.last().unwrap();
        let f = acc(s);
        let pred: [f64; 5] = std::array::from_fn(|i| s[i] + dt * f[i]);
        let next = if heun {
            let f2 = acc(pred);
            std::array::from_fn(|i| s[i] + dt / 2.0 * (f[i] + f2[i]))
        } else {
            pred
        };
        rows.push(next);
    }
    rows
}

#[test]
fn euler_and_heun_give_the_spreadsheets_numbers() {
    let dt = 1e-3;
    for (heun, method) in [(false, Method::Euler), (true, Method::Heun)] {
        let rows = spreadsheet(heun, dt, 10_000);
        let speed = |r: &[f64; 5]| r[3].hypot(r[1] * r[4]);
        let best_speed = rows
            .iter()
            .max_by(|a, b| speed(a).total_cmp(&speed(b)))
            .unwrap();
        let best_r = rows.iter().max_by(|a, b| a[1].total_cmp(&b[1])).unwrap();
        let k = rows
            .windows(2)
            .position(|w| w[0][1] > 0.5 && w[1][1] <= 0.5)
            .unwrap();
        let (a, b) = (rows[k], rows[k + 1]);
        let s = (a[1] - 0.5) / (a[1] - b[1]);
        let (slack_t, slack_theta) = (a[0] + s * (b[0] - a[0]), a[2] + s * (b[2] - a[2]));

        let out = run(
            &[],
            &Numerics {
                method,
                dt: Some(dt),
                ..Numerics::default()
            },
        );
        let rel = |key: &str, want: f64| {
            let got = out.number(key).unwrap();
            assert!(
                ((got - want) / want).abs() < 1e-9,
                "{method} {key}: {got} vs spreadsheet {want}"
            );
        };
        rel("max_speed", speed(best_speed));
        rel("t_max_speed", best_speed[0]);
        rel("max_R", best_r[1]);
        rel("t_max_R", best_r[0]);
        rel("slack_t", slack_t);
        rel("slack_theta", slack_theta);
    }
}

#[test]
fn verlet_and_rk4_converge_to_the_adaptive_answer() {
    let exact = run(&[], &Numerics::default()).number("max_R").unwrap();
    for method in [Method::Verlet, Method::Rk4] {
        let out = run(
            &[],
            &Numerics {
                method,
                dt: Some(1e-4),
                ..Numerics::default()
            },
        );
        let err = (out.number("max_R").unwrap() - exact).abs();
        // Taken at step points: the grid alone is off by O(dt²) near the peak.
        assert!(err < 1e-5, "{method}: max_R off by {err:e}");
    }
}

#[test]
fn refusals_name_the_parameter() {
    let a = find("elastic-pendulum").unwrap();
    let err = |s: &str| params_from_text(a, [s]).unwrap_err().to_string();
    assert_eq!(err("m=-1"), "m: must be > 0 kg, got -1 kg");
    assert_eq!(err("t_end=0"), "t_end: must be > 0 s, got 0 s");
    assert!(
        err("k=abc").starts_with("k: expects a stiffness; 'abc' is not a number"),
        "{}",
        err("k=abc")
    );
    assert!(
        err("kk=3").starts_with("kk: unknown parameter; did you mean 'k'?"),
        "{}",
        err("kk=3")
    );
    assert!(
        err("m=NaN").starts_with("m: expects a mass"),
        "{}",
        err("m=NaN")
    );
    assert!(
        err("m=inf").starts_with("m: expects a mass"),
        "{}",
        err("m=inf")
    );
    assert!(
        err("m").starts_with("m: expected NAME=VALUE"),
        "{}",
        err("m")
    );
    // Units as typed.
    let p = params_from_text(a, ["m=250 g", "L0=50cm", "theta0=30deg"]).unwrap();
    assert!((p.num("m") - 0.25).abs() < 1e-15 && (p.num("L0") - 0.5).abs() < 1e-15);
    assert!((p.num("theta0") - std::f64::consts::FRAC_PI_6).abs() < 1e-15);
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn random_valid_parameters_give_finite_results_or_a_clear_error(
        m in 0.05f64..5.0, k in 1.0f64..200.0, l0 in 0.1f64..2.0, r0 in 0.2f64..2.0,
        theta0 in -3.0f64..3.0, thetadot0 in -5.0f64..5.0,
    ) {
        let c = Case { m, k, l0, r0, theta0, thetadot0, t_end: 3.0, ..DEFAULT };
        let a = find("elastic-pendulum").unwrap();
        let p = params_from_text(a, sets(&c).iter().map(String::as_str)).unwrap();
        match a.run(&p, &Numerics::default()) {
            Ok(out) => {
                for (key, v) in &out.results {
                    if let dynlab_activities::ResultValue::Number(x) = v {
                        prop_assert!(x.is_finite(), "{key} = {x}");
                    }
                }
                // No friction: the energy column stays at its start, to the solver's
                // tolerance (1e-12) against the largest of its terms along the run.
                let col = |n: &str| out.table.column(n).expect(n).values.clone();
                let (r, th, rd, thd, e) =
                    (col("R"), col("theta"), col("Rdot"), col("thetadot"), col("E"));
                let g = DEFAULT.g;
                let mut scale = 0.0f64;
                for i in 0..r.len() {
                    let kinetic = 0.5 * m * (rd[i].powi(2) + (r[i] * thd[i]).powi(2));
                    let spring = 0.5 * k * (r[i] - l0).powi(2);
                    scale = scale.max(kinetic + spring + m * g * r[i].abs());
                    // The column is the energy of the state in its row.
                    let want = kinetic + spring - m * g * r[i] * th[i].sin();
                    prop_assert!((e[i] - want).abs() <= 1e-12 * scale.max(1e-300), "row {i}");
                }
                let drift = e.iter().map(|x| (x - e[0]).abs()).fold(0.0, f64::max);
                prop_assert!(drift <= 1e-9 * scale, "energy drift {drift} J against {scale} J");
            }
            // R can pass through 0 for wild launches: the solver says so, never NaN.
            Err(e) => prop_assert!(!e.to_string().is_empty()),
        }
    }
}
