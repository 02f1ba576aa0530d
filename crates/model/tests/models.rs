//! The example models in models/: each loads, runs, draws its plots and scene, and its
//! physics is checked against something computed another way.

use dynlab_activities::{Activity, Numerics, view};
use dynlab_core::Method;
use dynlab_model::ModelActivity;

fn load(name: &str) -> &'static ModelActivity {
    let path = format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"));
    let text = std::fs::read_to_string(&path).expect("example exists");
    ModelActivity::load(&text).unwrap_or_else(|e| panic!("{}", e.render(&path)))
}

#[test]
fn every_example_runs_and_draws() {
    for name in [
        "elastic-pendulum.toml",
        "spring-throw-drag.toml",
        "double-pendulum.toml",
        "double-pendulum-lagrange.toml",
        "damped-oscillator.toml",
        "pendulum-cartesian.toml",
        "pendulum-drag.toml",
    ] {
        let a = load(name);
        let p = a.defaults();
        let n = Numerics {
            samples: Some(50),
            ..Numerics::default()
        };
        let out = a.run(&p, &n).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(out.results.len(), a.results().len(), "{name}");
        for plot in view::plots(a, &p, &out) {
            assert!(!plot.series.is_empty(), "{name} {}", plot.id);
            for s in &plot.series {
                assert_eq!(s.x.len(), 50, "{name} {}", plot.id);
                assert!(s.y.iter().all(|v| v.is_finite()), "{name} {}", plot.id);
            }
        }
        let scene = view::animate(a, &p, &out);
        assert_eq!(scene.frames.len(), 50, "{name}");
        assert!(!scene.frames[0].shapes.is_empty(), "{name}");
        assert!(scene.bounds.iter().all(|b| b.is_finite()));
    }
}

#[test]
fn double_pendulum_conserves_energy_to_the_tolerance() {
    // The energy (T + V from the masses' positions and velocities) is an independent
    // function of the state: a wrong sign or factor in the typed equations breaks it.
    let a = load("double-pendulum.toml");
    for (rtol, bound) in [(1e-8, 1e-6), (1e-12, 1e-9)] {
        let n = Numerics {
            rtol,
            atol: rtol,
            ..Numerics::default()
        };
        let out = a.run(&a.defaults(), &n).unwrap();
        let e = &out.table.column("E").unwrap().values;
        let scale = out
            .table
            .column("T")
            .unwrap()
            .values
            .iter()
            .fold(0.0_f64, |m, v| m.max(v.abs()));
        let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max) / scale;
        assert!(drift < bound, "rtol {rtol}: relative energy drift {drift}");
        // The lower mass really swings (the motion is not trivially at rest).
        assert!(scale > 1.0, "largest kinetic energy {scale} J");
    }
}

#[test]
fn double_pendulum_small_swings_have_the_normal_mode_frequencies() {
    // Linearised, equal masses and lengths: ω² = (2 ± √2) g / L. Released in the slow
    // mode (θ2 = √2 θ1), θ1 stays cos(ω t) θ1(0).
    let a = load("double-pendulum.toml");
    let mut p = a.defaults();
    let th = 1e-4;
    p.set_number("theta1_0", th).unwrap();
    p.set_number("theta2_0", th * 2f64.sqrt()).unwrap();
    let out = a.run(&p, &Numerics::default()).unwrap();
    let w = ((2.0 - 2f64.sqrt()) * 9.81_f64).sqrt();
    let t = &out.table.column("t").unwrap().values;
    let th1 = &out.table.column("theta1").unwrap().values;
    for (t, v) in t.iter().zip(th1) {
        assert!((v - th * (w * t).cos()).abs() < 1e-3 * th, "t = {t}: {v}");
    }
}

#[test]
fn damped_oscillator_matches_its_closed_form() {
    let a = load("damped-oscillator.toml");
    let p = a.defaults();
    let (m, k, c, x0) = (p.num("m"), p.num("k"), p.num("c"), p.num("x0"));
    let w0 = (k / m).sqrt();
    let zeta = c / (2.0 * (k * m).sqrt());
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let exact = |t: f64| {
        (-zeta * w0 * t).exp() * (x0 * (wd * t).cos() + zeta * w0 * x0 / wd * (wd * t).sin())
    };
    let out = a.run(&p, &Numerics::default()).unwrap();
    let t = &out.table.column("t").unwrap().values;
    let x = &out.table.column("x").unwrap().values;
    for (t, x) in t.iter().zip(x) {
        assert!(
            (x - exact(*t)).abs() < 1e-11,
            "t = {t}: {x} vs {}",
            exact(*t)
        );
    }
    // The first downward crossing of x = 0 and the deepest point, located by events.
    let cross = out.number("cross_t").unwrap();
    assert!(exact(cross).abs() < 1e-11, "x({cross}) = {}", exact(cross));
    let t_min = out.number("t_min_x").unwrap();
    let dx = |t: f64| (exact(t + 1e-6) - exact(t - 1e-6)) / 2e-6;
    assert!(dx(t_min).abs() < 1e-6, "x' at the minimum: {}", dx(t_min));
    assert!((out.number("min_x").unwrap() - exact(t_min)).abs() < 1e-11);
    // Energy left = ½ m v² + ½ k x² at the end, from the closed form.
    let t_end = p.num("t_end");
    let (a_, b_) = (x0, zeta * w0 * x0 / wd);
    let s = zeta * w0;
    let v_end = (-s * t_end).exp()
        * ((-s * a_ + b_ * wd) * (wd * t_end).cos() - (s * b_ + a_ * wd) * (wd * t_end).sin());
    let e_end = 0.5 * m * v_end * v_end + 0.5 * k * exact(t_end).powi(2);
    let got = out.number("final_E").unwrap();
    assert!((got - e_end).abs() < 1e-8 * e_end, "{got} vs {e_end} J");
}

#[test]
fn damped_oscillator_converges_at_rk4_order() {
    // Fixed-step RK4 on the typed model: error ratio ~16 per halving of dt.
    let a = load("damped-oscillator.toml");
    let p = a.defaults();
    let err = |dt: f64| {
        let n = Numerics {
            method: Method::Rk4,
            dt: Some(dt),
            ..Numerics::default()
        };
        let exact = a
            .run(&p, &Numerics::default())
            .unwrap()
            .number("final_x")
            .unwrap();
        (a.run(&p, &n).unwrap().number("final_x").unwrap() - exact).abs()
    };
    let order = (err(0.02) / err(0.01)).log2();
    assert!((order - 4.0).abs() < 0.2, "observed order {order}");
}

#[test]
fn spring_throw_without_drag_lands_where_the_builtin_does() {
    let typed = load("spring-throw-drag.toml");
    let mut p = typed.defaults();
    p.set_number("c", 0.0).unwrap();
    let out = typed.run(&p, &Numerics::default()).unwrap();
    let builtin = dynlab_activities::find("spring-throw").unwrap();
    let b = builtin
        .run(&builtin.defaults(), &Numerics::default())
        .unwrap();
    // Exactly one of the two stopping events happened, at the built-in's hit.
    let (hit, com) = match b.number("hit_mass") {
        Some(1.0) => ("hit1_t", "hit1_com_x"),
        _ => ("hit2_t", "hit2_com_x"),
    };
    let rel = |a: f64, b: f64| (a - b).abs() / b.abs();
    assert!(rel(out.number(hit).unwrap(), b.number("hit_t").unwrap()) < 1e-9);
    assert!(rel(out.number(com).unwrap(), b.number("com_x_hit").unwrap()) < 1e-9);
    // Drag shortens the throw.
    let with_drag = typed.run(&typed.defaults(), &Numerics::default()).unwrap();
    let d = with_drag.number(com).unwrap();
    assert!(d < out.number(com).unwrap(), "with drag {d}");
}

#[test]
fn plot_labels_and_axes_come_from_the_file() {
    let a = load("spring-throw-drag.toml");
    let p = a.defaults();
    let out = a.run(&p, &Numerics::default()).unwrap();
    let plots = view::plots(a, &p, &out);
    let t = plots.iter().find(|p| p.id == "trajectories").unwrap();
    let labels: Vec<&str> = t.series.iter().map(|s| s.label.as_str()).collect();
    assert_eq!(labels, ["mass 1", "mass 2", "centre of mass"]);
    assert_eq!(t.x_label, "x1, x2, com_x [m]");
    assert!(t.equal_aspect);
    // The centre-of-mass curve is the mass-weighted mean of the two, point by point.
    let (m1, m2) = (p.num("m1"), p.num("m2"));
    for i in 0..t.series[0].x.len() {
        let cx = (m1 * t.series[0].x[i] + m2 * t.series[1].x[i]) / (m1 + m2);
        assert!((cx - t.series[2].x[i]).abs() < 1e-12);
    }
}

#[test]
fn the_lagrangian_double_pendulum_is_the_typed_one() {
    // Derived from Cartesian energies against the textbook equations typed in
    // double-pendulum.toml: same parameters, same start.
    let (a, b) = (
        load("double-pendulum-lagrange.toml"),
        load("double-pendulum.toml"),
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
