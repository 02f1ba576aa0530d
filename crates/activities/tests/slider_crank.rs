//! slider-crank: every check is against something independent of the module's formulas:
//! finite differences of the closed-form positions, the classical piston-acceleration
//! formula, the constraint, a 5×5 Newton–Euler system solved by Gaussian elimination,
//! the power balance, the gas work per cycle, virtual work for massless links, the paper's
//! Fourier formula, and brute-force sampling of the cycle.

use dynlab_activities::slider_crank::{FourierSeries, Kinematics, Model, piecewise_pressure};
use dynlab_activities::{Activity, Numerics, Outcome, Params, find, params_from_text};
use proptest::prelude::*;
use std::f64::consts::PI;

const W0: f64 = 3000.0 * 2.0 * PI / 60.0;

fn act() -> &'static dyn Activity {
    find("slider-crank").expect("slider-crank is registered")
}

fn params(sets: &[&str]) -> Params<'static> {
    params_from_text(act(), sets.iter().copied()).expect("valid parameters")
}

fn run(sets: &[&str]) -> Outcome<'static> {
    act()
        .run(&params(sets), &Numerics::default())
        .expect("run succeeds")
}

fn model(sets: &[&str]) -> Model {
    Model::new(&params(sets))
}

fn close(a: f64, b: f64, tol: f64) -> bool {
    (a - b).abs() <= tol
}

const OTHER: &[&str] = &[
    "omega0=2000rpm",
    "tau=0.2",
    "r=0.04",
    "l=0.2",
    "d=0.08",
    "m_rod=0.7",
    "I_D=0.003",
    "m_piston=0.9",
];

#[test]
fn default_results_every_key_present_and_printed() {
    let out = run(&[]);
    for spec in act().results() {
        let v = out
            .number(spec.key)
            .unwrap_or_else(|| panic!("{} missing", spec.key));
        assert!(v.is_finite(), "{} = {v}", spec.key);
        println!("{:24} {:>22.12} {}", spec.key, v, spec.unit);
    }
    for key in [
        "max_piston_accel",
        "theta_max_piston_accel",
        "max_rod_alpha",
        "max_aD",
        "max_force_B",
        "max_force_C",
        "max_torque",
        "mean_torque",
        "power",
        "power_hp",
    ] {
        assert!(out.number(key).is_some(), "contract key {key}");
    }
    assert!(out.stats.is_none(), "nothing is integrated");
}

/// Positions from the closed form, written independently of the module:
/// [B_x, B_y, D_x, D_y, C_x, φ].
fn positions(m: &Model, t: f64) -> [f64; 6] {
    let theta = m.omega0 * (t - m.tau * (1.0 - (-t / m.tau).exp()));
    let (bx, by) = (m.r * theta.cos(), m.r * theta.sin());
    let cx = bx + (m.l * m.l - by * by).sqrt();
    let phi = (-by / m.l).asin();
    let f = m.d / m.l;
    [bx, by, bx + f * (cx - bx), by + f * (0.0 - by), cx, phi]
}

/// First and second derivatives by central differences with two Richardson steps
/// (error O(h⁶)).
fn derivatives(f: impl Fn(f64) -> [f64; 6], t: f64, h: f64) -> ([f64; 6], [f64; 6]) {
    let d = |h: f64| {
        let (p, z, m) = (f(t + h), f(t), f(t - h));
        let mut d1 = [0.0; 6];
        let mut d2 = [0.0; 6];
        for i in 0..6 {
            d1[i] = (p[i] - m[i]) / (2.0 * h);
            d2[i] = (p[i] - 2.0 * z[i] + m[i]) / (h * h);
        }
        (d1, d2)
    };
    let (a, b, c) = (d(h), d(h / 2.0), d(h / 4.0));
    let rich = |x: f64, y: f64, z: f64| {
        let (r1, r2) = ((4.0 * y - x) / 3.0, (4.0 * z - y) / 3.0);
        (16.0 * r2 - r1) / 15.0
    };
    let mut d1 = [0.0; 6];
    let mut d2 = [0.0; 6];
    for i in 0..6 {
        d1[i] = rich(a.0[i], b.0[i], c.0[i]);
        d2[i] = rich(a.1[i], b.1[i], c.1[i]);
    }
    (d1, d2)
}

fn check_kinematics(m: &Model) {
    let (r, w0) = (m.r, m.omega0);
    for &t in &[0.0013, 0.011, 0.1, 0.37, 0.9] {
        let k = m.at_time(t);
        let pos = positions(m, t);
        let (vel, acc) = derivatives(|t| positions(m, t), t, 1e-4);
        let got_pos = [k.b[0], k.b[1], k.d[0], k.d[1], k.c[0], k.phi];
        let got_vel = [
            k.v_b[0],
            k.v_b[1],
            k.v_d[0],
            k.v_d[1],
            k.v_c[0],
            k.rod_omega,
        ];
        let got_acc = [
            k.a_b[0],
            k.a_b[1],
            k.a_d[0],
            k.a_d[1],
            k.a_c[0],
            k.rod_alpha,
        ];
        let vs = [r * w0, r * w0, r * w0, r * w0, r * w0, w0];
        let mut as_ = [r * w0 * w0; 6];
        as_[5] = w0 * w0 * r / m.l;
        for i in 0..6 {
            assert!(close(got_pos[i], pos[i], 1e-14), "t={t} pos {i}");
            assert!(
                close(got_vel[i], vel[i], 1e-9 * vs[i]),
                "t={t} vel {i}: {} vs {}",
                got_vel[i],
                vel[i]
            );
            assert!(
                close(got_acc[i], acc[i], 1e-8 * as_[i]),
                "t={t} acc {i}: {} vs {}",
                got_acc[i],
                acc[i]
            );
        }
        assert_eq!(k.v_c[1], 0.0);
        assert_eq!(k.a_c[1], 0.0);
        // The drive law itself: ω and α are the derivatives of θ.
        let theta = |t: f64| m.omega0 * (t - m.tau * (1.0 - (-t / m.tau).exp()));
        let (d1, d2) = derivatives(|t| [theta(t), 0.0, 0.0, 0.0, 0.0, 0.0], t, 1e-4);
        assert!(close(k.omega, d1[0], 1e-9 * w0));
        assert!(close(k.alpha, d2[0], 1e-6 * w0 / m.tau));
    }
}

#[test]
fn kinematics_match_richardson_differences_of_the_positions() {
    check_kinematics(&model(&[]));
    check_kinematics(&model(OTHER));
}

#[test]
fn piston_acceleration_classical_formula_and_evenness() {
    for sets in [&[][..], OTHER] {
        let m = model(sets);
        let (r, l, w) = (m.r, m.l, m.omega0);
        let a = |theta: f64| m.kinematics(theta, w, 0.0).a_c[0];
        // Top dead centre: a_C = −r ω² (1 + r/l); bottom: r ω² (1 − r/l).
        assert!(close(a(0.0), -r * w * w * (1.0 + r / l), 1e-12 * r * w * w));
        assert!(close(a(PI), r * w * w * (1.0 - r / l), 1e-12 * r * w * w));
        for i in 1..100 {
            let theta = i as f64 * 0.0631;
            assert!(close(a(theta), a(-theta), 1e-12 * r * w * w), "θ={theta}");
        }
    }
    // With r/l = 1/3 the largest |a_C| is at top dead centre.
    let out = run(&[]);
    let (r, l) = (0.05, 0.15);
    let expect = r * W0 * W0 * (1.0 + r / l);
    let got = out.number("max_piston_accel").unwrap();
    assert!(close(got, expect, 1e-12 * expect), "{got} vs {expect}");
    assert_eq!(out.number("theta_max_piston_accel").unwrap().abs(), 0.0);
    // Hand values at the limiting positions: at θ = π/2 the rod is momentarily not
    // turning (φ̇ = 0), so φ̈ = r ω²/√(l² − r²); at θ = 0 (φ = 0, φ̈ = 0, φ̇ = −r ω/l)
    // a_D = −r ω² (1 + d r/l²) along x.
    let d = 0.05;
    let alpha = r * W0 * W0 / (l * l - r * r).sqrt();
    assert!(close(
        out.number("max_rod_alpha").unwrap(),
        alpha,
        1e-12 * alpha
    ));
    assert!(close(
        out.number("theta_max_rod_alpha").unwrap(),
        PI / 2.0,
        1e-12
    ));
    let a_d = r * W0 * W0 * (1.0 + d * r / (l * l));
    assert!(close(out.number("max_aD").unwrap(), a_d, 1e-12 * a_d));
    assert_eq!(out.number("theta_max_aD").unwrap().abs(), 0.0);
}

#[test]
fn constraints_hold_at_all_times() {
    for sets in [&[][..], OTHER] {
        let m = model(sets);
        for i in 0..=2000 {
            let t = i as f64 * 0.0005;
            let k = m.at_time(t);
            let bc = (k.c[0] - k.b[0]).hypot(k.c[1] - k.b[1]);
            let bd = (k.d[0] - k.b[0]).hypot(k.d[1] - k.b[1]);
            assert!(close(bc, m.l, 1e-15), "|BC| at t={t}");
            assert!(close(bd, m.d, 1e-15), "|BD| at t={t}");
            assert_eq!(k.c[1], 0.0);
            assert!(k.c[0] > 0.0);
            // D lies on the segment BC.
            let cr = (k.d[0] - k.b[0]) * (k.c[1] - k.b[1]) - (k.d[1] - k.b[1]) * (k.c[0] - k.b[0]);
            assert!(cr.abs() < 1e-15);
        }
    }
}

/// Gaussian elimination with partial pivoting (the test's own solver).
fn solve5(mut a: [[f64; 5]; 5], mut b: [f64; 5]) -> [f64; 5] {
    for col in 0..5 {
        let piv = (col..5)
            .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
            .unwrap();
        a.swap(col, piv);
        b.swap(col, piv);
        let pivot = a[col];
        for row in col + 1..5 {
            let f = a[row][col] / pivot[col];
            for (x, p) in a[row][col..].iter_mut().zip(&pivot[col..]) {
                *x -= f * p;
            }
            b[row] -= f * b[col];
        }
    }
    let mut x = [0.0; 5];
    for row in (0..5).rev() {
        let s: f64 = (row + 1..5).map(|k| a[row][k] * x[k]).sum();
        x[row] = (b[row] - s) / a[row][row];
    }
    x
}

fn check_newton_euler(m: &Model, k: &Kinematics, p: f64) {
    let f = m.kinetics(k, p);
    let (bd, cd) = (
        [k.b[0] - k.d[0], k.b[1] - k.d[1]],
        [k.c[0] - k.d[0], k.c[1] - k.d[1]],
    );
    // Unknowns [F_Bx, F_By, F_Cx, F_Cy, N].
    let a = [
        [1.0, 0.0, 1.0, 0.0, 0.0],           // rod x
        [0.0, 1.0, 0.0, 1.0, 0.0],           // rod y
        [-bd[1], bd[0], -cd[1], cd[0], 0.0], // rod moment about D
        [0.0, 0.0, -1.0, 0.0, 0.0],          // piston x
        [0.0, 0.0, 0.0, -1.0, 1.0],          // piston y
    ];
    let rhs = [
        m.m_rod * k.a_d[0],
        m.m_rod * k.a_d[1],
        m.i_d * k.rod_alpha,
        m.m_piston * k.a_c[0] + p,
        0.0,
    ];
    let x = solve5(a, rhs);
    let scale = 1e-11 * (p.abs() + (m.m_rod + m.m_piston) * m.r * m.omega0 * m.omega0 + 1.0);
    let got = [f.f_b[0], f.f_b[1], f.f_c[0], f.f_c[1], f.n];
    for i in 0..5 {
        assert!(
            close(got[i], x[i], scale),
            "unknown {i}: {} vs {}",
            got[i],
            x[i]
        );
    }
    // Moments about A of the rod: B × F_B + C × F_C = I_D φ̈ + D × m_rod a_D.
    let cr = |u: [f64; 2], v: [f64; 2]| u[0] * v[1] - u[1] * v[0];
    let lhs = cr(k.b, f.f_b) + cr(k.c, f.f_c);
    let rhs = m.i_d * k.rod_alpha + cr(k.d, [m.m_rod * k.a_d[0], m.m_rod * k.a_d[1]]);
    assert!(close(lhs, rhs, scale * m.l));
}

#[test]
fn pin_forces_satisfy_newton_euler_solved_independently() {
    for sets in [&[][..], OTHER, &["I_A=0.01", "pressure=piecewise"][..]] {
        let m = model(sets);
        for i in 0..50 {
            let t = 0.0003 + i as f64 * 0.0191;
            let k = m.at_time(t);
            check_newton_euler(&m, &k, m.pressure.at(k.theta));
        }
        for i in 0..40 {
            let k = m.kinematics(i as f64 * 0.157, m.omega0, 0.0);
            check_newton_euler(&m, &k, 1234.5);
        }
    }
}

/// Kinetic energy of rod, piston and crank from the module's velocities.
fn kinetic_energy(m: &Model, k: &Kinematics) -> f64 {
    0.5 * m.m_rod * (k.v_d[0].powi(2) + k.v_d[1].powi(2))
        + 0.5 * m.i_d * k.rod_omega.powi(2)
        + 0.5 * m.m_piston * k.v_c[0].powi(2)
        + 0.5 * m.i_a * k.omega.powi(2)
}

#[test]
fn power_balance_pointwise() {
    // Output power T ω = gas power −P v_C − d/dt (kinetic energy), the derivative by
    // Richardson differences of the energy (the normal force does no work).
    for sets in [
        &[][..],
        OTHER,
        &["I_A=0.02"][..],
        &["pressure=piecewise", "fourier_terms=9"][..],
    ] {
        let m = model(sets);
        let ke = |t: f64| [kinetic_energy(&m, &m.at_time(t)), 0.0, 0.0, 0.0, 0.0, 0.0];
        let ke_steady = |t: f64| {
            let k = m.kinematics(m.omega0 * t, m.omega0, 0.0);
            [kinetic_energy(&m, &k), 0.0, 0.0, 0.0, 0.0, 0.0]
        };
        let scale =
            (m.m_rod + m.m_piston) * (m.r * m.omega0).powi(2) * m.omega0 + 3000.0 * m.r * m.omega0;
        for i in 0..30 {
            // Transient (α ≠ 0, crank inertia included in the energy).
            let t = 0.0007 + i as f64 * 0.0311;
            let k = m.at_time(t);
            let f = m.kinetics(&k, 2000.0);
            let (d1, _) = derivatives(ke, t, 2e-5);
            let expect = -2000.0 * k.v_c[0] - d1[0];
            assert!(close(f.torque * k.omega, expect, 1e-8 * scale), "t={t}");
            // Steady state.
            let ts = i as f64 * 0.00071;
            let k = m.kinematics(m.omega0 * ts, m.omega0, 0.0);
            let p = m.pressure.at(k.theta);
            let f = m.kinetics(&k, p);
            let (d1, _) = derivatives(ke_steady, ts, 2e-5);
            let expect = -p * k.v_c[0] - d1[0];
            assert!(
                close(f.torque * m.omega0, expect, 1e-8 * scale),
                "steady t={ts}"
            );
        }
    }
}

#[test]
fn massless_links_give_the_virtual_work_torque() {
    // With no rod or piston inertia the torque is P · (−dx_C/dθ)
    // = P r sin θ (1 + r cos θ / √(l² − r² sin² θ)).
    let m = model(&[
        "m_rod=0",
        "I_D=0",
        "m_piston=0",
        "r=0.06",
        "l=0.21",
        "d=0.1",
    ]);
    for i in 0..100 {
        let theta = -3.0 + i as f64 * 0.0613;
        let k = m.kinematics(theta, m.omega0, 0.0);
        let f = m.kinetics(&k, 2500.0);
        let (r, l) = (m.r, m.l);
        let expect = 2500.0
            * r
            * theta.sin()
            * (1.0 + r * theta.cos() / (l * l - (r * theta.sin()).powi(2)).sqrt());
        assert!(close(f.torque, expect, 1e-12 * 2500.0 * r), "θ={theta}");
    }
}

#[test]
fn mean_power_is_the_gas_work_per_cycle() {
    // Gas work per revolution: 3000 N over the stroke 2r inward, 750 N over 2r outward,
    // = 4500 r; power = 4500 r ω0 / 2π. By the symmetry of x_C about θ = π/2 the Fourier
    // truncations that keep the sin θ term do the same work; the constant alone does none.
    let out = run(&["fourier_terms=1"]);
    assert!(out.number("power").unwrap().abs() < 1e-9 * 4500.0 * 0.05 * W0);
    for (sets, r, w0) in [
        (&["pressure=piecewise"][..], 0.05, W0),
        (&[][..], 0.05, W0),
        (&["fourier_terms=7"][..], 0.05, W0),
        (
            &[
                "pressure=piecewise",
                "omega0=2000rpm",
                "r=0.04",
                "l=0.2",
                "d=0.08",
                "m_rod=0.7",
                "I_D=0.003",
                "m_piston=0.9",
                "I_A=0.05",
            ][..],
            0.04,
            2000.0 * 2.0 * PI / 60.0,
        ),
    ] {
        let out = run(sets);
        let expect = 4500.0 * r * w0 / (2.0 * PI);
        let power = out.number("power").unwrap();
        assert!(
            close(power, expect, 1e-9 * expect),
            "{sets:?}: {power} vs {expect}"
        );
        assert!(close(
            out.number("mean_torque").unwrap(),
            4500.0 * r / (2.0 * PI),
            1e-9 * 4500.0 * r
        ));
        assert!(close(
            out.number("power_hp").unwrap(),
            power / 745.7,
            1e-12 * power
        ));
    }
}

#[test]
fn fourier_series_with_four_terms_is_the_papers_formula() {
    let s = FourierSeries::of_piecewise(4);
    assert_eq!(s.terms.len(), 3);
    assert_eq!(s.mean, 1875.0);
    for (&(k, a, b), (kk, bb)) in s.terms.iter().zip([(1, 4500.0), (3, 1500.0), (5, 900.0)]) {
        assert_eq!(k, kk);
        assert_eq!(a, 0.0);
        assert!(close(b * PI, bb, 1e-12 * bb));
    }
    let m = model(&[]);
    for i in 0..1000 {
        let th = -7.0 + i as f64 * 0.0141;
        let paper = 1875.0
            + (4500.0 * th.sin() + 1500.0 * (3.0 * th).sin() + 900.0 * (5.0 * th).sin()) / PI;
        assert!(close(m.pressure.at(th), paper, 1e-12 * 3000.0), "θ={th}");
    }
    // One term: the mean; many terms converge to the piecewise force away from the jumps.
    assert_eq!(FourierSeries::of_piecewise(1).value(1.0), 1875.0);
    let many = FourierSeries::of_piecewise(200);
    assert_eq!(many.terms.len(), 199);
    for th in [0.5, PI / 2.0, 2.5, 4.0, 5.5] {
        assert!(
            (many.value(th) - piecewise_pressure(th)).abs() < 10.0,
            "θ={th}"
        );
    }
    assert_eq!(piecewise_pressure(0.0), 3000.0);
    assert_eq!(piecewise_pressure(PI), 750.0);
    assert_eq!(piecewise_pressure(-0.1), 750.0);
}

/// A steady-cycle quantity of (kinematics, P).
type Quantity<'a> = Box<dyn Fn(&Kinematics, f64) -> f64 + 'a>;

/// Brute-force maxima over a dense θ grid (lower bounds of the true maxima).
fn dense_max(m: &Model, q: impl Fn(&Kinematics, f64) -> f64) -> f64 {
    (0..200_000)
        .map(|i| {
            let th = i as f64 * 2.0 * PI / 200_000.0;
            let k = m.kinematics(th, m.omega0, 0.0);
            q(&k, m.pressure.at(th)).abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn maxima_agree_with_brute_force_sampling() {
    for sets in [&[][..], &["pressure=piecewise"][..], OTHER] {
        let m = model(sets);
        let out = run(sets);
        let checks: [(&str, Quantity); 6] = [
            ("max_piston_accel", Box::new(|k, _| k.a_c[0])),
            ("max_rod_alpha", Box::new(|k, _| k.rod_alpha)),
            ("max_aD", Box::new(|k, _| k.a_d[0].hypot(k.a_d[1]))),
            (
                "max_force_B",
                Box::new(|k, p| {
                    let f = m.kinetics(k, p);
                    f.f_b[0].hypot(f.f_b[1])
                }),
            ),
            (
                "max_force_C",
                Box::new(|k, p| {
                    let f = m.kinetics(k, p);
                    f.f_c[0].hypot(f.f_c[1])
                }),
            ),
            ("max_torque", Box::new(|k, p| m.kinetics(k, p).torque)),
        ];
        for (key, q) in checks {
            let sampled = dense_max(&m, &q);
            let got = out.number(key).unwrap();
            assert!(
                got >= sampled * (1.0 - 1e-14) && got <= sampled * (1.0 + 1e-8),
                "{sets:?} {key}: {got} vs sampled {sampled}"
            );
        }
        // Each limiting position gives back its maximum.
        for (key, at) in [
            ("max_rod_alpha", "theta_max_rod_alpha"),
            ("max_aD", "theta_max_aD"),
            ("max_piston_accel", "theta_max_piston_accel"),
        ] {
            let th = out.number(at).unwrap();
            assert!(th > -PI && th <= PI);
            let k = m.kinematics(th, m.omega0, 0.0);
            let v = match key {
                "max_rod_alpha" => k.rod_alpha.abs(),
                "max_aD" => k.a_d[0].hypot(k.a_d[1]),
                _ => k.a_c[0].abs(),
            };
            let got = out.number(key).unwrap();
            assert!(close(v, got, 1e-13 * got), "{key} at {th}");
        }
    }
}

#[test]
fn table_columns_and_grid() {
    let out = run(&[]);
    let t = &out.table;
    for name in [
        "t",
        "theta",
        "omega",
        "alpha",
        "x_C",
        "a_C",
        "aD_x",
        "aD_y",
        "aD",
        "rod_alpha",
        "F_B",
        "F_C",
        "angle_B",
        "angle_C",
        "torque",
        "P",
    ] {
        assert!(t.column(name).is_some(), "column {name}");
    }
    // 50 revolutions at 100 rows per revolution, plus the end point.
    assert_eq!(t.rows(), 5001);
    let tc = &t.column("t").unwrap().values;
    assert_eq!(tc[0], 0.0);
    assert!(close(*tc.last().unwrap(), 1.0, 1e-15));
    let om = &t.column("omega").unwrap().values;
    assert!(close(
        *om.last().unwrap(),
        W0 * (1.0 - (-3.0f64).exp()),
        1e-9
    ));
    for name in ["angle_B", "angle_C"] {
        for &a in &t.column(name).unwrap().values {
            assert!(a > -PI && a <= PI);
        }
    }
    // At t = 0 (θ = 0, ω = 0) the crank pin's acceleration r α is vertical and the rod lies
    // on the x axis, so the piston's acceleration is 0.
    assert!(t.column("a_C").unwrap().values[0].abs() < 1e-9);
    assert_eq!(t.column("P").unwrap().values[0], 1875.0);
}

#[test]
fn refusals_name_the_parameter_and_the_rule() {
    let err = params_from_text(act(), ["l=0.04"]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "l: the connecting rod must be longer than the crank (l > r = 0.05 m)"
    );
    assert!(params_from_text(act(), ["l=0.05"]).is_err());
    let err = params_from_text(act(), ["d=0.2"]).unwrap_err();
    assert_eq!(err.field, "d");
    let err = params_from_text(act(), ["m_rod=-1"]).unwrap_err();
    assert_eq!(err.to_string(), "m_rod: must be ≥ 0 kg, got -1 kg");
    let err = params_from_text(act(), ["m_piston=-0.1kg"]).unwrap_err();
    assert_eq!(err.field, "m_piston");
    let err = params_from_text(act(), ["pressure=steam"]).unwrap_err();
    assert_eq!(
        err.to_string(),
        "pressure: must be one of fourier, piecewise, got 'steam'"
    );
    let err = params_from_text(act(), ["fourier_terms=0"]).unwrap_err();
    assert_eq!(err.field, "fourier_terms");
    assert!(params_from_text(act(), ["fourier_terms=2.5"]).is_err());
    assert!(params_from_text(act(), ["fourier_terms=201"]).is_err());
    assert!(params_from_text(act(), ["omega0=0"]).is_err());
    // run() re-checks, so a Params built by hand cannot bypass the rule.
    let mut p = act().defaults();
    p.set_text("l", "0.01").unwrap();
    assert!(act().run(&p, &Numerics::default()).is_err());
    // Units are converted: 3000 rpm is the default ω0.
    assert!(close(params(&["omega0=3000rpm"]).num("omega0"), W0, 1e-12));
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]
    #[test]
    fn random_valid_parameters_give_finite_results(
        rpm in 100.0f64..8000.0,
        tau in 0.01f64..2.0,
        r in 0.01f64..0.2,
        ratio in 1.05f64..6.0,
        dfrac in 0.0f64..1.0,
        m_rod in 0.0f64..3.0,
        i_d in 0.0f64..0.01,
        m_piston in 0.0f64..3.0,
        i_a in 0.0f64..0.1,
        piecewise in any::<bool>(),
        terms in 1u32..30,
        t_end in 0.01f64..0.3,
    ) {
        let l = r * ratio;
        let sets = [
            format!("omega0={rpm}rpm"),
            format!("tau={tau}"),
            format!("r={r}"),
            format!("l={l}"),
            format!("d={}", dfrac * l),
            format!("m_rod={m_rod}"),
            format!("I_D={i_d}"),
            format!("m_piston={m_piston}"),
            format!("I_A={i_a}"),
            format!("pressure={}", if piecewise { "piecewise" } else { "fourier" }),
            format!("fourier_terms={terms}"),
            format!("t_end={t_end}"),
        ];
        let p = params_from_text(act(), sets.iter().map(String::as_str)).unwrap();
        let out = act().run(&p, &Numerics::default()).unwrap();
        for spec in act().results() {
            let v = out.number(spec.key).unwrap();
            prop_assert!(v.is_finite(), "{} = {}", spec.key, v);
        }
        for c in &out.table.columns {
            prop_assert!(c.values.iter().all(|v| v.is_finite()), "column {}", c.name);
        }
        // The constraints in every row: the crank pin B on its circle of radius r about O,
        // the rod BC of length l, the piston pin C on the x axis (x_C, 0).
        let col = |n: &str| out.table.column(n).expect(n).values.clone();
        let (xb, yb, xc) = (col("x_B"), col("y_B"), col("x_C"));
        for i in 0..xb.len() {
            prop_assert!((xb[i].hypot(yb[i]) - r).abs() <= 1e-12 * l, "row {i}: |OB| = {}", xb[i].hypot(yb[i]));
            let bc = (xc[i] - xb[i]).hypot(yb[i]);
            prop_assert!((bc - l).abs() <= 1e-12 * l, "row {i}: |BC| = {bc}, l = {l}");
        }
        // Work per cycle is 4500 r whatever the masses (kinetic energy is periodic); the
        // constant term alone (fourier_terms = 1) does no work.
        let power = out.number("power").unwrap();
        let w0 = rpm * 2.0 * PI / 60.0;
        let work = if piecewise || terms >= 2 { 4500.0 * r } else { 0.0 };
        prop_assert!(close(power, work * w0 / (2.0 * PI), 1e-7 * 4500.0 * r * w0));
    }
}
