//! pendulum-g: K against Abramowitz & Stegun's table, the period against its series and
//! its small-angle limit, the integration against the elliptic-integral period, and g
//! from a measured period against hand computations.

use dynlab_activities::pendulum_g::{elliptic_k, elliptic_k_from_complement};
use dynlab_activities::{Activity, Numerics, Outcome, Params, ResultValue, find};
use dynlab_core::Method;
use proptest::prelude::*;
use std::f64::consts::PI;

fn activity() -> &'static dyn Activity {
    find("pendulum-g").expect("pendulum-g is registered")
}

fn params(set: &[(&str, f64)]) -> Params<'static> {
    let a = activity();
    let mut p = a.defaults();
    for (k, v) in set {
        p.set_number(k, *v).unwrap();
    }
    a.check(&p).unwrap();
    p
}

fn run_with(set: &[(&str, f64)], n: &Numerics) -> Outcome<'static> {
    activity().run(&params(set), n).unwrap()
}

fn run(set: &[(&str, f64)]) -> Outcome<'static> {
    run_with(set, &Numerics::default())
}

fn num(o: &Outcome, key: &str) -> f64 {
    o.number(key)
        .unwrap_or_else(|| panic!("{key} is not a number: {:?}", o.get(key)))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs()
}

/// K(k) by its power series, K = (π/2) Σ [(2n)! / (2²ⁿ (n!)²)]² k²ⁿ (A&S 17.3.11),
/// independent of the AGM under test; converges fast for small k.
fn k_series(k: f64) -> f64 {
    let (mut c, mut sum, mut kn) = (1.0, 1.0, 1.0);
    for n in 1..200 {
        c *= (2 * n - 1) as f64 / (2 * n) as f64;
        kn *= k * k;
        sum += c * c * kn;
    }
    PI / 2.0 * sum
}

#[test]
fn elliptic_k_matches_abramowitz_and_stegun_table_17_1() {
    // A&S Table 17.1, K(α) at modular angle α (modulus k = sin α), 10 decimals.
    for (alpha_deg, k_table) in [
        (0.0, std::f64::consts::FRAC_PI_2), // the table's 1.5707963268
        (10.0, 1.5828428043),
        (30.0, 1.6857503548),
        (45.0, 1.8540746773),
        (60.0, 2.1565156475),
        (80.0, 3.1533852519),
        (89.0, 5.4349098296),
    ] {
        let k = (alpha_deg * PI / 180.0_f64).sin();
        let got = elliptic_k(k);
        assert!(
            (got - k_table).abs() < 6e-11,
            "K(sin {alpha_deg}°) = {got}, table {k_table}"
        );
    }
    // Near k = 1, K ≈ ln(4/k') (A&S 17.3.26), k' = √(1 − k²); error O(k'² ln k').
    // Given k' directly (the activity passes cos(θ0/2)), no digit is lost near k = 1.
    for kp in [1e-6_f64, 1e-9] {
        assert!((elliptic_k_from_complement(kp) - (4.0 / kp).ln()).abs() < 1e-10);
    }
    // And K(k) from k agrees with K from k' where both are well conditioned.
    let a = 70.0 * PI / 180.0_f64;
    assert!((elliptic_k(a.sin()) - elliptic_k_from_complement(a.cos())).abs() < 1e-14);
}

#[test]
fn defaults_give_every_key() {
    let o = run(&[]);
    let keys: Vec<_> = o.results.iter().map(|(k, _)| *k).collect();
    assert_eq!(
        keys,
        [
            "period_small",
            "period_exact",
            "period_numeric",
            "period_ratio",
            "g_small",
            "g_corrected",
            "sigma_g"
        ]
    );
    for spec in activity().results() {
        assert!(o.get(spec.key).is_some());
    }
    // 2π √(5 / 9.81) by hand.
    let t0 = 2.0 * PI * (5.0f64 / 9.81).sqrt();
    assert!(rel(num(&o, "period_small"), t0) < 1e-15);
    // 15°: the ratio is 2K/π with K(sin 7.5°) from the power series.
    let kk = k_series((7.5 * PI / 180.0_f64).sin());
    assert!(rel(num(&o, "period_ratio"), 2.0 * kk / PI) < 1e-14);
    assert!(
        rel(
            num(&o, "period_exact"),
            num(&o, "period_small") * num(&o, "period_ratio")
        ) < 1e-15
    );
    assert!(rel(num(&o, "period_numeric"), num(&o, "period_exact")) < 1e-9);
    for key in ["g_small", "g_corrected", "sigma_g"] {
        assert_eq!(o.get(key), Some(&ResultValue::Missing), "{key}");
    }
    // Two periods in the table, ending back at +θ0 at rest.
    let t = &o.table.column("t").unwrap().values;
    assert!(rel(*t.last().unwrap(), 2.0 * num(&o, "period_exact")) < 1e-15);
    let th = &o.table.column("theta").unwrap().values;
    assert!(rel(*th.last().unwrap(), 15.0 * PI / 180.0) < 1e-9);
    let cols: Vec<_> = o.table.columns.iter().map(|c| (c.name, c.unit)).collect();
    assert_eq!(
        cols,
        [
            ("t", "s"),
            ("theta", "rad"),
            ("thetadot", "rad/s"),
            ("x", "m"),
            ("y", "m")
        ]
    );
}

#[test]
fn the_integrated_period_is_the_elliptic_integral_period() {
    for deg in [1.0, 15.0, 45.0, 90.0, 150.0, 175.0] {
        let o = run(&[("theta0", deg * PI / 180.0), ("L", 2.0), ("g", 9.8)]);
        let (n, e) = (num(&o, "period_numeric"), num(&o, "period_exact"));
        assert!(rel(n, e) < 1e-9, "{deg}°: numeric {n}, exact {e}");
    }
    // The energy integral gives the same: T = 4 ∫₀^θ0 dθ / √(2 (g/L)(cos θ − cos θ0)),
    // written with θ = 2 asin(k sin φ) as 4 √(L/g) ∫₀^{π/2} dφ / √(1 − k² sin² φ):
    // Simpson on that smooth integrand (no elliptic function involved).
    let (l, g, th0) = (5.0f64, 9.81f64, 60.0 * PI / 180.0);
    let k = (th0 / 2.0).sin();
    let f = |phi: f64| 1.0 / (1.0 - (k * phi.sin()).powi(2)).sqrt();
    let n = 2000;
    let h = PI / 2.0 / n as f64;
    let mut s = f(0.0) + f(PI / 2.0);
    for i in 1..n {
        s += if i % 2 == 1 { 4.0 } else { 2.0 } * f(i as f64 * h);
    }
    let t_quad = 4.0 * (l / g).sqrt() * s * h / 3.0;
    let o = run(&[("theta0", th0)]);
    assert!(rel(num(&o, "period_numeric"), t_quad) < 1e-9);
    assert!(rel(num(&o, "period_exact"), t_quad) < 1e-12);
}

#[test]
fn small_amplitudes_follow_the_series_and_the_small_angle_limit() {
    // T/T0 = 1 + θ0²/16 + 11 θ0⁴/3072 + 173 θ0⁶/737280 + … (e.g. Nelson & Olsson,
    // Am. J. Phys. 54, 112 (1986)).
    for th in [0.01, 0.05, 0.1, 0.2] {
        let o = run(&[("theta0", th)]);
        let series = 1.0 + th * th / 16.0 + 11.0 * th.powi(4) / 3072.0;
        let next = 173.0 * th.powi(6) / 737280.0;
        let r = num(&o, "period_ratio");
        assert!(
            (r - series - next).abs() < 1e-14 + 2.0 * next * th * th,
            "{th}: {r}"
        );
        assert!((r - series).abs() < 1.5 * next + 1e-15);
    }
    let o = run(&[("theta0", 0.01)]);
    assert!(rel(num(&o, "period_exact"), num(&o, "period_small")) < 1e-5);
}

#[test]
fn g_from_a_measured_period() {
    // Measuring the exact period gives back the model's g; the small-angle formula
    // underestimates it by the factor 1/ratio².
    let o = run(&[]);
    let t = num(&o, "period_exact");
    let o = run(&[("T_measured", t)]);
    assert!(rel(num(&o, "g_corrected"), 9.81) < 1e-14);
    let ratio = num(&o, "period_ratio");
    assert!(rel(num(&o, "g_small"), 9.81 / (ratio * ratio)) < 1e-14);
    assert_eq!(o.get("sigma_g"), Some(&ResultValue::Missing));

    // A student's numbers: L = 5 m ± 5 mm, T = 4.5 s ± 0.01 s at 15°.
    let o = run(&[("T_measured", 4.5), ("sigma_T", 0.01), ("sigma_L", 0.005)]);
    let g_small = 4.0 * PI * PI * 5.0 / (4.5 * 4.5);
    assert!(rel(num(&o, "g_small"), g_small) < 1e-15);
    let kk = k_series((7.5 * PI / 180.0_f64).sin());
    let gc = 5.0 * (4.0 * kk / 4.5f64).powi(2);
    assert!(rel(num(&o, "g_corrected"), gc) < 1e-14);
    let sg = num(&o, "g_corrected") * ((0.005f64 / 5.0).powi(2) + (0.02f64 / 4.5).powi(2)).sqrt();
    assert!(rel(num(&o, "sigma_g"), sg) < 1e-15);
    // Only σ_T: σ_L counts as 0.
    let o = run(&[("T_measured", 4.5), ("sigma_T", 0.01)]);
    assert!(rel(num(&o, "sigma_g"), num(&o, "g_corrected") * 0.02 / 4.5) < 1e-15);
    // Only σ_L.
    let o = run(&[("T_measured", 4.5), ("sigma_L", 0.005)]);
    assert!(rel(num(&o, "sigma_g"), num(&o, "g_corrected") * 0.001) < 1e-15);
    // σ's without a measured period: nothing to propagate.
    let o = run(&[("sigma_T", 0.01)]);
    assert_eq!(o.get("sigma_g"), Some(&ResultValue::Missing));
}

#[test]
fn fixed_step_periods_are_the_spreadsheets() {
    // RK4 at dt = 1 ms, the return located by linear interpolation of θ̇: close to the
    // exact period, and closer as dt falls.
    let at = |method, dt| {
        let n = Numerics {
            method,
            dt: Some(dt),
            ..Numerics::default()
        };
        let o = run_with(&[("theta0", 1.0)], &n);
        (num(&o, "period_numeric") - num(&o, "period_exact")).abs() / num(&o, "period_exact")
    };
    let (e1, e2) = (at(Method::Rk4, 1e-2), at(Method::Rk4, 1e-3));
    assert!(e2 < 1e-9 && e2 < e1, "{e1} {e2}");
    let (v1, v2) = (at(Method::Verlet, 2e-3), at(Method::Verlet, 1e-3));
    assert!(v2 < 1e-5 && (v1 / v2 - 4.0).abs() < 0.5, "verlet {v1} {v2}");
}

#[test]
fn refusals_name_the_parameter_and_the_range() {
    let mut p = activity().defaults();
    let e = p.set_text("theta0", "200 deg").unwrap_err();
    assert_eq!(e.field, "theta0");
    assert!(
        e.to_string().contains("theta0") && e.message.contains("< 3.14159"),
        "{e}"
    );
    let e = p.set_text("theta0", "0").unwrap_err();
    assert!(e.message.contains("> 0"), "{e}");
    for (name, v) in [
        ("L", 0.0),
        ("g", 0.0),
        ("T_measured", 0.0),
        ("sigma_T", -0.1),
        ("sigma_L", -1.0),
    ] {
        assert_eq!(p.set_number(name, v).unwrap_err().field, name);
    }
    assert!(p.set_number("sigma_T", 0.0).is_ok());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn random_pendulums(
        l in 0.05f64..30.0, th in 1e-3f64..3.1, g in 0.5f64..30.0,
        t_meas in prop::option::of(0.1f64..20.0), s_t in prop::option::of(0.0f64..0.5),
    ) {
        let mut set = vec![("L", l), ("theta0", th), ("g", g)];
        if let Some(t) = t_meas { set.push(("T_measured", t)); }
        if let Some(s) = s_t { set.push(("sigma_T", s)); }
        let o = run(&set);
        for (key, v) in &o.results {
            match v {
                ResultValue::Number(x) => prop_assert!(x.is_finite() && *x >= 0.0, "{key} = {x}"),
                ResultValue::Missing => prop_assert!(["g_small", "g_corrected", "sigma_g"].contains(key)),
                ResultValue::List(_) => prop_assert!(false),
            }
        }
        prop_assert!(rel(num(&o, "period_numeric"), num(&o, "period_exact")) < 1e-8);
        prop_assert!(num(&o, "period_ratio") >= 1.0);
        prop_assert_eq!(o.number("g_corrected").is_some(), t_meas.is_some());
        prop_assert_eq!(o.number("sigma_g").is_some(), t_meas.is_some() && s_t.is_some());
    }
}
