//! ballistic-pendulum: the default case recomputed by hand, the particle limit, the
//! conservation laws through the impact and in the swing, and the refusals.

use dynlab_activities::{Activity, Numerics, Outcome, ResultValue, find, params_from_text};
use proptest::prelude::*;
use std::f64::consts::PI;

fn activity() -> &'static dyn Activity {
    find("ballistic-pendulum").expect("ballistic-pendulum is registered")
}

fn run(assignments: &[&str]) -> Outcome<'static> {
    let a = activity();
    let p = params_from_text(a, assignments.iter().copied()).expect("valid parameters");
    a.run(&p, &Numerics::default()).expect("run succeeds")
}

fn num(o: &Outcome, key: &str) -> f64 {
    o.number(key).unwrap_or_else(|| panic!("{key} missing"))
}

fn close(a: f64, b: f64, rel: f64) -> bool {
    (a - b).abs() <= rel * b.abs().max(1e-300)
}

#[test]
fn default_case_recomputed_by_hand() {
    let o = run(&[]);
    // r_b = d_G = 1.0 + 0.0889/2 = 1.04445 m.
    let d = 1.04445f64;
    // I_O, part by part:
    let rod = 0.089 * 1.0 / 3.0; //                         0.0296667 kg·m²
    let block_own = 1.2 * (0.3048f64.powi(2) + 0.0889f64.powi(2)) / 12.0; // 0.0100806
    let block_shift = 1.2 * d * d; //                        1.30905 kg·m²
    let bullet = 0.0026 * d * d; //                          0.00283628 kg·m²
    let i_o = rod + block_own + block_shift + bullet;
    assert!(close(i_o, 1.3516345317531668, 1e-13));
    assert!(close(num(&o, "I_O"), i_o, 1e-13));

    // Swing: ½ I ω² = g (1 − cos 14°) Σ m·depth.
    let rise = 1.0 - (14.0f64).to_radians().cos();
    let moment = 0.089 * 0.5 + 1.2 * d + 0.0026 * d;
    let omega = (2.0 * 9.81 * rise * moment / i_o).sqrt();
    assert!(close(num(&o, "omega_after"), omega, 1e-12));
    assert!(close(num(&o, "omega_after"), 0.7488481962154327, 1e-12));
    // Impact: m_b v r_b = I_O ω.
    let v = i_o * omega / (0.0026 * d);
    assert!(close(num(&o, "v_bullet_rigid"), v, 1e-12));
    assert!(close(num(&o, "v_bullet_rigid"), 372.7280390657763, 1e-12));
    // Particle: (M + m_b) √(2 g r_b (1 − cos φ)) / m_b.
    let vp = 1.2026 * (2.0 * 9.81 * d * rise).sqrt() / 0.0026;
    assert!(close(num(&o, "v_bullet_particle"), vp, 1e-12));
    assert!(close(
        num(&o, "v_bullet_particle"),
        360.8698917255091,
        1e-12
    ));
    // Energy lost.
    let lost = 1.0 - (0.5 * i_o * omega * omega) / (0.5 * 0.0026 * v * v);
    assert!(close(num(&o, "energy_loss_fraction"), lost, 1e-12));
    assert!(close(
        num(&o, "energy_loss_fraction"),
        0.9979015946841627,
        1e-12
    ));
    assert!(o.stats.is_none());
}

#[test]
fn every_result_key_is_present_in_order() {
    let o = run(&[]);
    let keys: Vec<&str> = o.results.iter().map(|(k, _)| *k).collect();
    let specs: Vec<&str> = activity().results().iter().map(|r| r.key).collect();
    assert_eq!(keys, specs);
    assert_eq!(
        keys,
        [
            "v_bullet_rigid",
            "v_bullet_particle",
            "omega_after",
            "I_O",
            "energy_loss_fraction"
        ]
    );
    assert!(
        o.results
            .iter()
            .all(|(_, v)| matches!(v, ResultValue::Number(x) if x.is_finite()))
    );
}

#[test]
fn typed_units_give_the_defaults() {
    // The paper's own units: a 12-inch 4×4 (3.5 in actual), 14°.
    let o = run(&[
        "block_l=12 in",
        "block_h=3.5 in",
        "phi_max=14deg",
        "m_b=2.6 g",
    ]);
    let d = run(&[]);
    for key in ["v_bullet_rigid", "v_bullet_particle", "omega_after", "I_O"] {
        assert!(close(num(&o, key), num(&d, key), 1e-12), "{key}");
    }
}

#[test]
fn massless_dowel_and_point_block_make_rigid_equal_particle() {
    // Exactly a point block.
    let o = run(&["m_rod=0", "block_l=0", "block_h=0"]);
    assert!(close(
        num(&o, "v_bullet_rigid"),
        num(&o, "v_bullet_particle"),
        1e-13
    ));
    // A tiny block: the gap closes like block size².
    let o = run(&["m_rod=0", "block_l=1e-5", "block_h=1e-5", "phi_max=30deg"]);
    assert!(close(
        num(&o, "v_bullet_rigid"),
        num(&o, "v_bullet_particle"),
        1e-8
    ));
    // With the defaults, forgetting rotational inertia underestimates the speed.
    let d = run(&[]);
    assert!(num(&d, "v_bullet_particle") < num(&d, "v_bullet_rigid"));
}

#[test]
fn angular_momentum_through_impact_and_energy_in_swing() {
    for set in [
        vec![],
        vec!["r_b=1.0", "phi_max=40deg", "m_b=0.01"],
        vec![
            "r_b=1.0889",
            "M=2.5",
            "l_rod=1.0",
            "m_rod=0.5",
            "phi_max=120deg",
        ],
        vec![
            "l_rod=0.4",
            "block_h=0.2",
            "block_l=0.1",
            "phi_max=180deg",
            "g=1.62",
        ],
    ] {
        let a = activity();
        let p = params_from_text(a, set.iter().copied()).unwrap();
        let o = a.run(&p, &Numerics::default()).unwrap();
        let (m_b, big_m, l, m_rod, bh, bl, phi, g) = (
            p.num("m_b"),
            p.num("M"),
            p.num("l_rod"),
            p.num("m_rod"),
            p.num("block_h"),
            p.num("block_l"),
            p.num("phi_max"),
            p.num("g"),
        );
        let r_b = p.opt("r_b").unwrap_or(l + bh / 2.0);
        let (v, w, i_o) = (
            num(&o, "v_bullet_rigid"),
            num(&o, "omega_after"),
            num(&o, "I_O"),
        );
        // I_O by the parallel-axis theorem, body by body.
        let i_hand = m_rod * l * l / 3.0
            + big_m * (bl * bl + bh * bh) / 12.0
            + big_m * (l + bh / 2.0).powi(2)
            + m_b * r_b * r_b;
        assert!(close(i_o, i_hand, 1e-13));
        // Angular momentum about O: bullet before = pendulum after.
        assert!(close(m_b * v * r_b, i_o * w, 1e-12));
        // Energy in the swing: each body's centre at depth d rises d (1 − cos φ).
        let bodies = [(m_rod, l / 2.0), (big_m, l + bh / 2.0), (m_b, r_b)];
        let dpe: f64 = bodies
            .iter()
            .map(|(m, depth)| m * g * (depth - depth * phi.cos()))
            .sum();
        assert!(close(0.5 * i_o * w * w, dpe, 1e-12));
        // The identity 1 − KE_after/KE_before = 1 − m_b r_b²/I_O.
        assert!(close(
            num(&o, "energy_loss_fraction"),
            1.0 - m_b * r_b * r_b / i_o,
            1e-12
        ));
    }
}

#[test]
fn table_one_row_per_model() {
    let o = run(&[]);
    let t = &o.table;
    assert_eq!(t.rows(), 2);
    let c = |n: &str| t.column(n).unwrap_or_else(|| panic!("{n}")).values.clone();
    assert_eq!(c("model"), vec![1.0, 2.0]);
    assert_eq!(c("v_bullet")[0], num(&o, "v_bullet_rigid"));
    assert_eq!(c("v_bullet")[1], num(&o, "v_bullet_particle"));
    assert_eq!(t.column("I_O").unwrap().unit, "kg·m²");
    assert_eq!(t.column("KE_before").unwrap().unit, "J");
    let ke0 = c("KE_before");
    let ke1 = c("KE_after");
    let v = c("v_bullet");
    assert!(close(ke0[0], 0.5 * 0.0026 * v[0] * v[0], 1e-14));
    // The particle model is a plain perfectly plastic impact: it keeps m_b/(M + m_b) of
    // the energy, loses M/(M + m_b).
    let loss = c("energy_loss_fraction");
    assert!(close(loss[1], 1.2 / 1.2026, 1e-12));
    assert!(close(ke1[1], ke0[1] * 0.0026 / 1.2026, 1e-12));
    // Its energy after lifts block + bullet by r_b (1 − cos φ).
    let rise = 1.04445 * (1.0 - (14.0f64).to_radians().cos());
    assert!(close(ke1[1], 1.2026 * 9.81 * rise, 1e-12));
    assert!(close(loss[0], num(&o, "energy_loss_fraction"), 1e-15));
}

#[test]
fn derived_r_b_follows_the_geometry() {
    let o = run(&["l_rod=0.5"]);
    let d = 0.5 + 0.0889 / 2.0;
    let i_o =
        0.089 * 0.25 / 3.0 + 1.2 * (0.3048f64.powi(2) + 0.0889f64.powi(2)) / 12.0 + 1.2026 * d * d;
    assert!(close(num(&o, "I_O"), i_o, 1e-13));
}

fn refusal(assignments: &[&str]) -> (String, String) {
    let e = params_from_text(activity(), assignments.iter().copied()).expect_err("refused");
    (e.field.clone(), e.to_string())
}

#[test]
fn refusals_name_the_parameter_and_the_rule() {
    let (f, m) = refusal(&["r_b=0.9"]);
    assert_eq!(f, "r_b");
    assert!(
        m.contains(
            "must lie within the block, l_rod ≤ r_b ≤ l_rod + block_h (1 … 1.0889 m), got 0.9 m"
        ),
        "{m}"
    );
    let (f, _) = refusal(&["r_b=1.1"]);
    assert_eq!(f, "r_b");
    // The block moved down with a longer dowel, the bullet's path did not.
    let (f, _) = refusal(&["r_b=1.05", "l_rod=1.2"]);
    assert_eq!(f, "r_b");
    // The edges are inside.
    run(&["r_b=1.0"]);
    run(&["r_b=1.0889"]);

    let (f, m) = refusal(&["phi_max=0"]);
    assert_eq!(f, "phi_max");
    assert!(m.contains("must be > 0 and ≤ 3.14159 rad"), "{m}");
    let (f, _) = refusal(&["phi_max=200deg"]);
    assert_eq!(f, "phi_max");
    let (f, m) = refusal(&["m_b=-1 g"]);
    assert_eq!(f, "m_b");
    assert!(m.contains("must be > 0 kg"), "{m}");
    let (f, _) = refusal(&["M=0"]);
    assert_eq!(f, "M");
    let (f, _) = refusal(&["m_rod=-0.1"]);
    assert_eq!(f, "m_rod");
    let (f, _) = refusal(&["l_rod=0"]);
    assert_eq!(f, "l_rod");
    let (f, _) = refusal(&["g=0"]);
    assert_eq!(f, "g");
}

#[test]
fn run_refuses_a_bullet_outside_the_block() {
    let a = activity();
    let mut p = a.defaults();
    p.set_text("r_b", "2 m").unwrap();
    let err = a.run(&p, &Numerics::default()).expect_err("refused");
    assert_eq!(err.field(), Some("r_b"));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn random_pendulums_give_finite_results(
        m_b in 1e-5f64..1.0,
        big_m in 1e-3f64..100.0,
        block_l in 0.0f64..2.0,
        block_h in 0.0f64..2.0,
        l_rod in 1e-3f64..10.0,
        m_rod in 0.0f64..10.0,
        frac in 0.0f64..=1.0,
        phi in 1e-6f64..PI,
        g in 0.1f64..30.0,
        derive in any::<bool>(),
    ) {
        let mut set = vec![
            format!("m_b={m_b}"), format!("M={big_m}"), format!("block_l={block_l}"),
            format!("block_h={block_h}"), format!("l_rod={l_rod}"), format!("m_rod={m_rod}"),
            format!("phi_max={phi}"), format!("g={g}"),
        ];
        if !derive {
            set.push(format!("r_b={}", (l_rod + frac * block_h).max(f64::MIN_POSITIVE)));
        }
        let a = activity();
        let p = params_from_text(a, set.iter().map(String::as_str));
        let p = match p { Ok(p) => p, Err(e) => { prop_assert_eq!(e.field, "r_b"); return Ok(()); } };
        let o = a.run(&p, &Numerics::default()).unwrap();
        for (k, v) in &o.results {
            prop_assert!(matches!(v, ResultValue::Number(x) if x.is_finite()), "{} = {:?}", k, v);
        }
        let loss = o.number("energy_loss_fraction").unwrap();
        prop_assert!((0.0..1.0).contains(&loss));
        // Both speeds exist and are positive (which model is larger depends on the
        // dowel's and block's inertia against their first moment, so no order is asserted).
        prop_assert!(o.number("v_bullet_rigid").unwrap() > 0.0);
        prop_assert!(o.number("v_bullet_particle").unwrap() > 0.0);
    }

    #[test]
    fn arbitrary_text_never_panics(
        name in "m_b|M|block_l|block_h|l_rod|m_rod|r_b|phi_max|g",
        text in "\\PC{0,20}",
    ) {
        let a = activity();
        let assignment = format!("{name}={text}");
        if let Ok(p) = params_from_text(a, [assignment.as_str()]) {
            let _ = a.run(&p, &Numerics::default());
        }
    }
}
