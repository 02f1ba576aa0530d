//! spring-throw: every numerical check is against a conservation law, the centre of mass's
//! parabola (exact, whatever the rod does), or a closed-form hit time.

use dynlab_activities::{Activity, Numerics, Outcome, Params, ResultValue, find};
use dynlab_core::Method;
use dynlab_core::events::brent;
use proptest::prelude::*;

const G: f64 = 9.81;

fn activity() -> &'static dyn Activity {
    find("spring-throw").expect("spring-throw is registered")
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

fn run_with(set: &[(&str, f64)], numerics: &Numerics) -> Outcome<'static> {
    activity().run(&params(set), numerics).unwrap()
}

fn run(set: &[(&str, f64)]) -> Outcome<'static> {
    run_with(set, &Numerics::default())
}

fn num(o: &Outcome, key: &str) -> f64 {
    o.number(key)
        .unwrap_or_else(|| panic!("{key} is not a number: {:?}", o.get(key)))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

/// Initial state and masses of a parameter set, read back from the parameters (not from
/// the code under test).
struct Initial {
    m1: f64,
    m2: f64,
    r1: (f64, f64),
    r2: (f64, f64),
    v1: (f64, f64),
    v2: (f64, f64),
}

impl Initial {
    fn of(set: &[(&str, f64)]) -> Self {
        let p = params(set);
        Self {
            m1: p.num("m1"),
            m2: p.num("m2"),
            r1: (p.num("x1"), p.num("y1")),
            r2: (p.num("x2"), p.num("y2")),
            v1: (p.num("vx1"), p.num("vy1")),
            v2: (p.num("vx2"), p.num("vy2")),
        }
    }
    fn mass(&self) -> f64 {
        self.m1 + self.m2
    }
    /// Centre of mass on its parabola at time t (exact: the rod's forces are internal).
    fn com_at(&self, t: f64, g: f64) -> (f64, f64) {
        let m = self.mass();
        let c0 = (
            (self.m1 * self.r1.0 + self.m2 * self.r2.0) / m,
            (self.m1 * self.r1.1 + self.m2 * self.r2.1) / m,
        );
        let v0 = (
            (self.m1 * self.v1.0 + self.m2 * self.v2.0) / m,
            (self.m1 * self.v1.1 + self.m2 * self.v2.1) / m,
        );
        (c0.0 + v0.0 * t, c0.1 + v0.1 * t - 0.5 * g * t * t)
    }
    /// H(t) − H0 = −g M ∫₀ᵗ x_c dt = −g M (x_c0 t + v_cx0 t²/2).
    fn delta_h(&self, t: f64, g: f64) -> f64 {
        let m = self.mass();
        let xc0 = (self.m1 * self.r1.0 + self.m2 * self.r2.0) / m;
        let vxc0 = (self.m1 * self.v1.0 + self.m2 * self.v2.0) / m;
        -g * m * (xc0 * t + 0.5 * vxc0 * t * t)
    }
}

/// Time a free projectile launched from height y0 with vertical speed vy reaches y = 0.
fn projectile_hit(y0: f64, vy: f64, g: f64) -> f64 {
    (vy + (vy * vy + 2.0 * g * y0).sqrt()) / g
}

fn last(o: &Outcome, col: &str) -> f64 {
    *o.table
        .column(col)
        .unwrap_or_else(|| panic!("no column {col}"))
        .values
        .last()
        .unwrap()
}

#[test]
fn defaults_give_every_key_and_the_com_parabola_at_the_hit() {
    let o = run(&[]);
    for spec in activity().results() {
        assert!(o.get(spec.key).is_some(), "missing {}", spec.key);
    }
    let keys: Vec<_> = o.results.iter().map(|(k, _)| *k).collect();
    assert_eq!(
        keys,
        [
            "hit_t",
            "hit_mass",
            "hit_x",
            "com_x_hit",
            "distance",
            "E0",
            "energy_drift",
            "H0",
            "H_end"
        ]
    );
    let ini = Initial::of(&[]);
    let t = num(&o, "hit_t");
    let i = num(&o, "hit_mass");
    assert!(i == 1.0 || i == 2.0);
    // The centre of mass is on its parabola at the hit, x and y.
    let (xc, yc) = ini.com_at(t, G);
    assert!(
        rel(num(&o, "com_x_hit"), xc) < 1e-12,
        "{} vs {xc}",
        num(&o, "com_x_hit")
    );
    assert!((last(&o, "com_y") - yc).abs() < 1e-10);
    assert!((num(&o, "distance") - (xc - ini.com_at(0.0, G).0)).abs() < 1e-10);
    // The hitting mass is on the ground then; the other is not below it.
    let (yh, yo) = if i == 1.0 {
        (last(&o, "y1"), last(&o, "y2"))
    } else {
        (last(&o, "y2"), last(&o, "y1"))
    };
    assert!(yh.abs() < 1e-10 && yo > 0.0);
    let xh = if i == 1.0 {
        last(&o, "x1")
    } else {
        last(&o, "x2")
    };
    assert_eq!(num(&o, "hit_x"), xh);
    assert_eq!(last(&o, "t"), t);
    // Energy conserved to the integration's accuracy.
    assert!(
        num(&o, "energy_drift") < 1e-10,
        "{}",
        num(&o, "energy_drift")
    );
    // E0 by hand: ½ (1·(64+64) + 0.5·(64+196)) + 9.81·(1·2 + 0.5·2) + 0 (rod at L0).
    let e0 = 0.5 * (128.0 + 0.5 * 260.0) + G * 3.0;
    assert!(rel(num(&o, "E0"), e0) < 1e-15);
    // H0 by hand: 1·(0·8 − 2·8) + 0.5·(0.5·14 − 2·8) = −16 − 4.5.
    assert!(rel(num(&o, "H0"), -20.5) < 1e-15);
}

#[test]
fn the_table_holds_the_state_and_a_consistent_energy() {
    let o = run(&[("m1", 0.7), ("k", 80.0), ("vy2", 3.0), ("y2", 2.6)]);
    let names: Vec<_> = o.table.columns.iter().map(|c| (c.name, c.unit)).collect();
    assert_eq!(
        names,
        [
            ("t", "s"),
            ("x1", "m"),
            ("y1", "m"),
            ("x2", "m"),
            ("y2", "m"),
            ("vx1", "m/s"),
            ("vy1", "m/s"),
            ("vx2", "m/s"),
            ("vy2", "m/s"),
            ("com_x", "m"),
            ("com_y", "m"),
            ("KE", "J"),
            ("PE", "J"),
            ("E", "J"),
            ("H", "kg·m²/s"),
        ]
    );
    let col = |n: &str| &o.table.column(n).unwrap().values;
    let ini = Initial::of(&[("m1", 0.7), ("k", 80.0), ("vy2", 3.0), ("y2", 2.6)]);
    let e0 = num(&o, "E0");
    let mut worst: f64 = 0.0;
    for r in 0..o.table.rows() {
        let c = |n: &str| col(n)[r];
        // Energy recomputed here from the state columns.
        let ell = (c("x2") - c("x1")).hypot(c("y2") - c("y1"));
        let e = 0.5 * ini.m1 * (c("vx1").powi(2) + c("vy1").powi(2))
            + 0.5 * ini.m2 * (c("vx2").powi(2) + c("vy2").powi(2))
            + G * (ini.m1 * c("y1") + ini.m2 * c("y2"))
            + 0.5 * 80.0 * (ell - 0.5).powi(2);
        assert!((e - c("E")).abs() < 1e-12 * e0.abs());
        assert!((c("KE") + c("PE") - c("E")).abs() < 1e-12 * e0.abs());
        worst = worst.max((e - e0).abs() / e0.abs());
        // The centre of mass on its parabola at every step point.
        let (xc, yc) = ini.com_at(c("t"), G);
        assert!((c("com_x") - xc).abs() < 1e-10 && (c("com_y") - yc).abs() < 1e-10);
        // dH/dt = −g M x_c: H(t) − H0 in closed form.
        assert!((c("H") - num(&o, "H0") - ini.delta_h(c("t"), G)).abs() < 1e-9);
    }
    assert!(worst < 1e-10);
    assert!((worst - num(&o, "energy_drift")).abs() < 1e-13);
}

#[test]
fn angular_momentum_changes_by_the_torque_of_gravity() {
    // dH/dt = −g M x_c(t), x_c linear in t: ΔH = −g M (x_c0 T + v_cx0 T²/2).
    for set in [
        &[][..],
        &[("x1", -1.0), ("x2", 0.2), ("y2", 3.0), ("vx2", -2.0)][..],
    ] {
        let o = run(set);
        let ini = Initial::of(set);
        let t = num(&o, "hit_t");
        let dh = num(&o, "H_end") - num(&o, "H0");
        let expected = ini.delta_h(t, G);
        assert!(
            (dh - expected).abs() < 1e-9 * expected.abs().max(1.0),
            "{dh} vs {expected}"
        );
    }
}

#[test]
fn without_gravity_angular_momentum_is_conserved_and_nothing_lands() {
    let o = run(&[("g", 0.0), ("t_end", 3.0)]);
    let (h0, h1) = (num(&o, "H0"), num(&o, "H_end"));
    assert!(rel(h1, h0) < 1e-10, "{h1} vs {h0}");
    for key in ["hit_t", "hit_mass", "hit_x", "com_x_hit", "distance"] {
        assert_eq!(o.get(key), Some(&ResultValue::Missing), "{key}");
    }
    assert_eq!(last(&o, "t"), 3.0);
    assert!(num(&o, "energy_drift") < 1e-10);
    // And with gravity but t_end before any landing: null hits too, run ends at t_end.
    let o = run(&[("t_end", 0.5)]);
    assert_eq!(o.get("hit_t"), Some(&ResultValue::Missing));
    assert_eq!(o.get("distance"), Some(&ResultValue::Missing));
    assert_eq!(last(&o, "t"), 0.5);
}

#[test]
fn a_very_soft_rod_leaves_two_free_projectiles() {
    // k → 0: each mass flies on its own parabola; the first to land is the one with the
    // smaller (vy + √(vy² + 2 g y0)) / g.
    let set = [("k", 1e-12), ("vy2", 5.0), ("vx2", 3.0), ("y2", 1.0)];
    let o = run(&set);
    let (t1, t2) = (projectile_hit(2.0, 8.0, G), projectile_hit(1.0, 5.0, G));
    assert!(t2 < t1);
    assert_eq!(num(&o, "hit_mass"), 2.0);
    assert!(
        rel(num(&o, "hit_t"), t2) < 1e-9,
        "{} vs {t2}",
        num(&o, "hit_t")
    );
    assert!(rel(num(&o, "hit_x"), 0.5 + 3.0 * t2) < 1e-9);
    // With the defaults' velocities mass 1 lands first.
    let o = run(&[("k", 1e-12)]);
    let t1 = projectile_hit(2.0, 8.0, G);
    assert_eq!(num(&o, "hit_mass"), 1.0);
    assert!(rel(num(&o, "hit_t"), t1) < 1e-9);
    assert!(rel(num(&o, "hit_x"), 8.0 * t1) < 1e-9);
}

#[test]
fn a_rod_at_rest_length_with_equal_velocities_translates_rigidly() {
    // |r2 − r1| = √(0.4² + 0.3²) = 0.5 = L0, same velocity: the rod never deforms and
    // both masses are projectiles; the lower one (mass 2) lands first.
    let set = [
        ("x1", 0.0),
        ("y1", 2.3),
        ("x2", 0.4),
        ("y2", 2.0),
        ("vx1", 5.0),
        ("vy1", 3.0),
        ("vx2", 5.0),
        ("vy2", 3.0),
    ];
    let o = run(&set);
    let t = projectile_hit(2.0, 3.0, G);
    assert_eq!(num(&o, "hit_mass"), 2.0);
    assert!(
        rel(num(&o, "hit_t"), t) < 1e-12,
        "{} vs {t}",
        num(&o, "hit_t")
    );
    assert!(rel(num(&o, "hit_x"), 0.4 + 5.0 * t) < 1e-12);
    // The centre of mass starts at x_c0 = (1·0 + 0.5·0.4)/1.5 and moves at 5 m/s.
    assert!(rel(num(&o, "distance"), 5.0 * t) < 1e-12);
    assert!(rel(num(&o, "com_x_hit"), 0.2 / 1.5 + 5.0 * t) < 1e-12);
}

#[test]
fn a_very_stiff_rod_behaves_as_a_rigid_dumbbell() {
    // Rigid limit: |r2 − r1| = L0 and, with no torque about the centre of mass, the rod
    // turns at constant ω = (relative speed ⊥ rod) / L0 = (14 − 8) / 0.5 = 12 rad/s while
    // the centre of mass flies on its parabola. Mass 1 is at r_c − (m2/M) L0 (cos ωt,
    // sin ωt); its landing is found here with Brent's method.
    let ini = Initial::of(&[]);
    let (m, w, l0) = (ini.mass(), 12.0, 0.5);
    let y1 = |t: f64| ini.com_at(t, G).1 - ini.m2 / m * l0 * (w * t).sin();
    let y2 = |t: f64| ini.com_at(t, G).1 + ini.m1 / m * l0 * (w * t).sin();
    let landing = |f: &dyn Fn(f64) -> f64| {
        // First sign change on a fine grid, then Brent.
        let mut a = 0.0;
        while f(a + 1e-3) > 0.0 && a < 10.0 {
            a += 1e-3;
        }
        brent(f, a, a + 1e-3, f(a), f(a + 1e-3), 1e-15)
    };
    let (t1, t2) = (landing(&y1), landing(&y2));
    let (t_rigid, mass) = if t1 < t2 { (t1, 1.0) } else { (t2, 2.0) };
    let numerics = Numerics {
        rtol: 1e-10,
        atol: 1e-10,
        ..Numerics::default()
    };
    let o = run_with(&[("k", 1e7)], &numerics);
    assert_eq!(num(&o, "hit_mass"), mass);
    // A finite k stretches the rod by ≈ μ ω² L0 / k ≈ 2.4e-6 m (μ = m1 m2 / M), which
    // slows the rotation by a relative 2 δ / L0 ≈ 1e-5.
    assert!(
        rel(num(&o, "hit_t"), t_rigid) < 1e-5,
        "{} vs {t_rigid}",
        num(&o, "hit_t")
    );
    let len = |r: usize| {
        let c = |n: &str| o.table.column(n).unwrap().values[r];
        (c("x2") - c("x1")).hypot(c("y2") - c("y1"))
    };
    for r in 0..o.table.rows() {
        assert!((len(r) - l0).abs() < 1e-5);
    }
}

#[test]
fn fixed_step_energy_drift_is_the_methods_error() {
    // RK4 on the rod's vibration (ω = √(k/μ) ≈ 39 rad/s) loses energy by a factor
    // |R(iωh)|² = 1 − (ωh)⁶/72 per step, so after T/h steps the drift is of order
    // (ωh)⁵ ω T / 72: halving dt divides it by about 2⁵ (2⁴ where the global error
    // dominates). Both are the method's error; the interpolation's (dt²) would be far larger.
    let at = |method, dt| {
        let n = Numerics {
            method,
            dt: Some(dt),
            ..Numerics::default()
        };
        num(&run_with(&[], &n), "energy_drift")
    };
    let (d1, d2) = (at(Method::Rk4, 2e-3), at(Method::Rk4, 1e-3));
    assert!(d2 > 0.0 && d2 < 1e-6, "rk4 dt=1e-3 drift {d2}");
    let order = (d1 / d2).log2();
    assert!(
        (3.7..5.5).contains(&order),
        "measured order {order} ({d1}, {d2})"
    );
    // Of the size the estimate gives: ω = √(500·3), T ≈ 1.85 s, vibration energy ≤ E0.
    let w = (500.0f64 * 3.0).sqrt();
    assert!(d2 < (w * 1e-3).powi(5) * w * 1.85 / 72.0 * 10.0, "{d2}");
    // Velocity Verlet: bounded energy error of order dt².
    let (v1, v2) = (at(Method::Verlet, 2e-3), at(Method::Verlet, 1e-3));
    let order = (v1 / v2).log2();
    assert!(
        (order - 2.0).abs() < 0.5,
        "verlet order {order} ({v1}, {v2})"
    );
    // Fixed-step hits are the spreadsheet's linear interpolation: close to the exact hit.
    let exact = num(&run(&[]), "hit_t");
    let n = Numerics {
        method: Method::Rk4,
        dt: Some(1e-3),
        ..Numerics::default()
    };
    assert!((num(&run_with(&[], &n), "hit_t") - exact).abs() < 1e-5);
}

#[test]
fn refusals_name_the_parameter_and_the_rule() {
    let a = activity();
    let mut p = a.defaults();
    let e = p.set_number("y1", 0.0).unwrap_err();
    assert_eq!(e.field, "y1");
    assert!(e.message.contains("> 0"), "{}", e.message);
    let e = p.set_text("y2", "-1 m").unwrap_err();
    assert_eq!(e.field, "y2");
    for (name, v) in [
        ("m1", 0.0),
        ("m2", -1.0),
        ("k", 0.0),
        ("L0", 0.0),
        ("g", -1.0),
        ("t_end", 0.0),
    ] {
        let e = p.set_number(name, v).unwrap_err();
        assert_eq!(e.field, name);
    }
    let mut p = a.defaults();
    p.set_number("x2", 0.0).unwrap();
    p.set_number("y2", 2.0).unwrap();
    let e = a.check(&p).unwrap_err();
    assert!(e.message.contains("same point"), "{}", e.message);
    let e = a.run(&p, &Numerics::default()).unwrap_err();
    assert!(e.to_string().contains("same point"));
    assert!(matches!(e.field(), Some("x2")));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn random_throws_are_finite_and_keep_the_laws(
        m1 in 0.05f64..5.0, m2 in 0.05f64..5.0, k in 1.0f64..2000.0, l0 in 0.1f64..2.0,
        g in prop_oneof![Just(0.0), 1.0f64..20.0],
        x1 in -2.0f64..2.0, y1 in 0.1f64..5.0, x2 in -2.0f64..2.0, y2 in 0.1f64..5.0,
        vx1 in -10.0f64..10.0, vy1 in -10.0f64..10.0, vx2 in -10.0f64..10.0, vy2 in -10.0f64..10.0,
    ) {
        prop_assume!((x1 - x2).hypot(y1 - y2) > 0.05);
        let set = [("m1", m1), ("m2", m2), ("k", k), ("L0", l0), ("g", g), ("x1", x1),
            ("y1", y1), ("x2", x2), ("y2", y2), ("vx1", vx1), ("vy1", vy1), ("vx2", vx2),
            ("vy2", vy2), ("t_end", 3.0)];
        let o = match activity().run(&params(&set), &Numerics::default()) {
            Ok(o) => o,
            Err(e) => { prop_assert!(!e.to_string().is_empty()); return Ok(()); }
        };
        for (key, v) in &o.results {
            match v {
                ResultValue::Number(x) => prop_assert!(x.is_finite(), "{key} = {x}"),
                ResultValue::Missing => prop_assert!(
                    ["hit_t", "hit_mass", "hit_x", "com_x_hit", "distance"].contains(key)),
                ResultValue::List(_) => prop_assert!(false, "{key} is a list"),
            }
        }
        let ini = Initial::of(&set);
        let t_end = last(&o, "t");
        let dh = num(&o, "H_end") - num(&o, "H0");
        let scale = num(&o, "H0").abs().max(1.0) + ini.delta_h(t_end, g).abs();
        prop_assert!((dh - ini.delta_h(t_end, g)).abs() < 1e-8 * scale);
        if let Some(xc) = o.number("com_x_hit") {
            prop_assert!((xc - ini.com_at(t_end, g).0).abs() < 1e-9);
        }
        prop_assert!(num(&o, "energy_drift") < 1e-8);
    }
}
