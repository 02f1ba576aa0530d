//! whirling-mass against independent facts: the force balance of the steady circle, a
//! Cartesian integration by another method at tighter tolerance, convergence from any start.

use dynlab_activities::{Numerics, Outcome, find, params_from_text};
use dynlab_core::{FnSystem, Method, Options, Solution, solve};

const M: f64 = 0.25;
const C: f64 = 0.3;
const K: f64 = 100.0;
const L: f64 = 0.5;
const MOMENT: f64 = 5.0;

fn run(sets: &[&str]) -> Outcome<'static> {
    let a = find("whirling-mass").unwrap();
    let p = params_from_text(a, sets.iter().copied()).unwrap();
    a.run(&p, &Numerics::default()).unwrap()
}

/// Cartesian: m r̈ = −k (|r| − L) r̂ + (M/|r|) θ̂ − c ṙ, with θ̂ = (−r̂_y, r̂_x) (counter-clockwise).
fn cartesian(r0: f64, theta0: f64, rdot0: f64, thetadot0: f64, t_end: f64) -> Solution {
    let sys = FnSystem::new(4, |_t, s: &[f64], ds: &mut [f64]| {
        let r = s[0].hypot(s[1]);
        let (ux, uy) = (s[0] / r, s[1] / r);
        let spring = -K * (r - L);
        let push = MOMENT / r;
        ds[0] = s[2];
        ds[1] = s[3];
        ds[2] = (spring * ux - push * uy - C * s[2]) / M;
        ds[3] = (spring * uy + push * ux - C * s[3]) / M;
    });
    let (st, ct) = theta0.sin_cos();
    let y0 = [
        r0 * ct,
        r0 * st,
        rdot0 * ct - r0 * thetadot0 * st,
        rdot0 * st + r0 * thetadot0 * ct,
    ];
    solve(
        &sys,
        (0.0, t_end),
        y0,
        &Options::method(Method::Dopri5).with_tol(1e-13, 1e-14),
        &[],
    )
    .unwrap()
}

fn polar(s: &[f64]) -> (f64, f64) {
    let r = s[0].hypot(s[1]);
    (r, (s[0] * s[3] - s[1] * s[2]) / (r * r))
}

#[test]
fn the_steady_circle_balances_the_forces() {
    let out = run(&[]);
    let (r, w) = (
        out.number("steady_R").unwrap(),
        out.number("steady_omega").unwrap(),
    );
    assert!(r > L);
    // Radial: the spring supplies the centripetal force, −m R ω² = −k (R − L).
    assert!((M * r * w * w - K * (r - L)).abs() < 1e-9 * K * (r - L));
    // Tangential: the push balances the viscous drag, M/R = c R ω.
    assert!((MOMENT / r - C * r * w).abs() < 1e-12 * MOMENT / r);
}

#[test]
fn final_state_matches_an_independent_cartesian_solution() {
    for (sets, ic) in [
        (vec![], (0.1, 0.0, 0.0, 0.0)),
        (
            vec!["R0=0.3", "thetadot0=5", "t_end=3"],
            (0.3, 0.0, 0.0, 5.0),
        ),
        (
            vec!["R0=1.5", "Rdot0=-1", "theta0=1", "t_end=4"],
            (1.5, 1.0, -1.0, 0.0),
        ),
    ] {
        let out = run(&sets);
        let t_end = out
            .table
            .column("t")
            .unwrap()
            .values
            .last()
            .copied()
            .unwrap();
        let sol = cartesian(ic.0, ic.1, ic.2, ic.3, t_end);
        let (r, w) = polar(sol.final_state());
        assert!(
            (out.number("final_R").unwrap() - r).abs() < 1e-9 * r,
            "{sets:?}: final_R"
        );
        assert!(
            (out.number("final_omega").unwrap() - w).abs() < 1e-9 * w.abs(),
            "{sets:?}: final_omega"
        );
    }
}

#[test]
fn every_start_converges_to_the_steady_circle() {
    // The paper's item 4: other initial conditions, same circle.
    let steady = run(&[]).number("steady_R").unwrap();
    for sets in [
        vec!["t_end=40"],
        vec!["t_end=40", "R0=0.3", "thetadot0=5"],
        vec!["t_end=40", "R0=2", "Rdot0=3"],
    ] {
        let out = run(&sets);
        let r = out.number("final_R").unwrap();
        assert!(
            (r - steady).abs() < 1e-4 * steady,
            "{sets:?}: final_R {r} vs {steady}"
        );
        let settle = out.number("settle_t").expect("settled");
        assert!(settle > 0.0 && settle < 40.0);
        // Independent: the last instant outside the 1 % band, from the Cartesian solution.
        let sol = cartesian_from(&sets);
        let outside = |t: f64| (polar(&sol.at(t).unwrap()).0 - steady).abs() > 0.01 * steady;
        let n = 400_000;
        let last = (0..=n)
            .map(|i| 40.0 * i as f64 / n as f64)
            .filter(|&t| outside(t))
            .fold(0.0, f64::max);
        assert!(
            (settle - last).abs() < 2.0 * 40.0 / n as f64,
            "{sets:?}: settle_t {settle} vs {last}"
        );
    }
}

fn cartesian_from(sets: &[&str]) -> Solution {
    let a = find("whirling-mass").unwrap();
    let p = params_from_text(a, sets.iter().copied()).unwrap();
    cartesian(
        p.num("R0"),
        p.num("theta0"),
        p.num("Rdot0"),
        p.num("thetadot0"),
        p.num("t_end"),
    )
}

#[test]
fn started_on_the_circle_it_stays_there() {
    let s = run(&[]);
    let (r, w) = (
        s.number("steady_R").unwrap(),
        s.number("steady_omega").unwrap(),
    );
    let out = run(&[&format!("R0={r}"), &format!("thetadot0={w}")]);
    assert!((out.number("final_R").unwrap() - r).abs() < 1e-9);
    assert!((out.number("final_omega").unwrap() - w).abs() < 1e-8);
    assert_eq!(out.number("settle_t"), Some(0.0));
}

#[test]
fn not_settled_by_t_end_is_null() {
    let out = run(&["t_end=1"]);
    assert!(out.number("settle_t").is_none());
    assert_eq!(
        out.get("settle_t"),
        Some(&dynlab_activities::ResultValue::Missing)
    );
}

#[test]
fn euler_and_heun_give_the_spreadsheets_numbers() {
    // The spreadsheet rows of R, θ, Ṙ, θ̇ with the paper's equations, dt = 1 ms to t = 5 s.
    let acc = |s: [f64; 4]| {
        let [r, _, rd, thd] = s;
        [
            rd,
            thd,
            r * thd * thd + (-K * (r - L) - C * rd) / M,
            ((MOMENT / r - C * r * thd) / M - 2.0 * rd * thd) / r,
        ]
    };
    for (heun, method) in [(false, Method::Euler), (true, Method::Heun)] {
        let dt = 1e-3;
        let mut s = [0.1, 0.0, 0.0, 0.0];
        for _ in 0..5000 {
            let f = acc(s);
            let pred: [f64; 4] = std::array::from_fn(|i| s[i] + dt * f[i]);
            s = if heun {
                let f2 = acc(pred);
                std::array::from_fn(|i| s[i] + dt / 2.0 * (f[i] + f2[i]))
            } else {
                pred
            };
        }
        let a = find("whirling-mass").unwrap();
        let out = a
            .run(
                &a.defaults(),
                &Numerics {
                    method,
                    dt: Some(dt),
                    ..Numerics::default()
                },
            )
            .unwrap();
        for (key, want) in [("final_R", s[0]), ("final_omega", s[3])] {
            let got = out.number(key).unwrap();
            assert!(
                ((got - want) / want).abs() < 1e-9,
                "{method} {key}: {got} vs {want}"
            );
        }
    }
}
