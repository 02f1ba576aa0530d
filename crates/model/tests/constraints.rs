//! Holonomic constraints with Lagrange multipliers in `[lagrangian]`: a pendulum in
//! Cartesian coordinates against the same pendulum in its angle, its rod's tension
//! against m(g cos θ + l θ̇²), the constraint's drift; a bead on a spinning hoop (a
//! constraint that depends on t) against the hoop's equation in its angle and the two
//! components of the normal force in closed form; and the errors a student meets.

use dynlab_activities::{Activity, Numerics, Outcome};
use dynlab_model::{Model, ModelActivity};

fn load(text: &str) -> &'static ModelActivity {
    ModelActivity::load(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

/// Tight tolerances, the table on equally spaced times (so that two runs compare at the
/// same times).
fn tight() -> Numerics {
    Numerics {
        rtol: 1e-12,
        atol: 1e-12,
        samples: Some(401),
        ..Numerics::default()
    }
}

fn run<'a>(a: &'a ModelActivity) -> Outcome<'a> {
    a.run(&a.defaults(), &tight())
        .unwrap_or_else(|e| panic!("{e}"))
}

fn column<'a>(out: &'a Outcome, name: &str) -> &'a [f64] {
    &out.table
        .column(name)
        .unwrap_or_else(|| panic!("no column {name}"))
        .values
}

fn refused(text: &str) -> dynlab_model::ModelError {
    match Model::parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

const PENDULUM_XY: &str = r#"
[model]
id = "pendulum-xy"
t_end = "20 s"
[params]
m = "0.3 kg"
l = "0.9 m"
g = "9.81 m/s^2"
th = { value = "70 deg", meaning = "start angle" }
[state]
x = { initial = "l*sin(th)", unit = "m" }
y = { initial = "-l*cos(th)", unit = "m" }
[outputs]
theta = "atan2(x, -y)"
drift = { expr = "sqrt(x^2 + y^2) - l", unit = "m" }
[lagrangian]
coordinates = ["x", "y"]
T = "m*(xdot^2 + ydot^2)/2"
V = "m*g*y"
[lagrangian.constraints]
N = "l - sqrt(x^2 + y^2)"
"#;

const PENDULUM_THETA: &str = r#"
[model]
id = "pendulum-theta"
t_end = "20 s"
[params]
m = "0.3 kg"
l = "0.9 m"
g = "9.81 m/s^2"
th = { value = "70 deg", meaning = "start angle" }
[state]
theta = { initial = "th", unit = "rad" }
[lagrangian]
coordinates = ["theta"]
T = "m*l^2*thetadot^2/2"
V = "-m*g*l*cos(theta)"
"#;

#[test]
fn a_cartesian_pendulum_with_a_rod_constraint_swings_like_the_angle_model() {
    let (xy, th) = (run(load(PENDULUM_XY)), run(load(PENDULUM_THETA)));
    let (t1, t2) = (column(&xy, "t"), column(&th, "t"));
    assert_eq!(t1, t2);
    for (k, (a, b)) in column(&xy, "theta")
        .iter()
        .zip(column(&th, "theta"))
        .enumerate()
    {
        assert!((a - b).abs() < 1e-8, "t = {}: {a} vs {b}", t1[k]);
    }
    // The constraint holds over the 20 s (about 9 periods).
    let drift = column(&xy, "drift")
        .iter()
        .fold(0.0_f64, |m, d| m.max(d.abs()));
    assert!(drift < 1e-10, "drift {drift} m");
}

#[test]
fn the_rod_tension_is_m_g_cos_theta_plus_m_l_thetadot_squared() {
    // Newton along the rod: T − m g cos θ = m l θ̇² (the centripetal force), with θ and
    // θ̇ from the angle model at the same times.
    let (m, l, g) = (0.3, 0.9, 9.81);
    let (xy, th) = (run(load(PENDULUM_XY)), run(load(PENDULUM_THETA)));
    let tension = column(&xy, "N");
    let (theta, rate) = (column(&th, "theta"), column(&th, "thetadot"));
    for k in 0..tension.len() {
        let exact = m * (g * theta[k].cos() + l * rate[k] * rate[k]);
        assert!(
            (tension[k] - exact).abs() < 1e-8 * m * g,
            "sample {k}: {} vs {exact}",
            tension[k]
        );
    }
    // The multiplier of l − |r| (a length) is a force.
    let unit = xy.table.column("N").unwrap().unit;
    assert_eq!(unit, "N");
}

#[test]
fn without_stabilisation_the_drift_is_larger_but_the_motion_the_same() {
    let plain = PENDULUM_XY.replace(
        "[lagrangian.constraints]",
        "baumgarte = 0\n[lagrangian.constraints]",
    );
    let (a, b) = (run(load(PENDULUM_XY)), run(load(&plain)));
    for (x, y) in column(&a, "theta").iter().zip(column(&b, "theta")) {
        assert!((x - y).abs() < 1e-7, "{x} vs {y}");
    }
    let max = |o: &Outcome| {
        column(o, "drift")
            .iter()
            .fold(0.0_f64, |m, d| m.max(d.abs()))
    };
    assert!(max(&a) <= max(&b), "{} vs {}", max(&a), max(&b));
}

#[test]
fn the_statement_shows_the_constraint_and_its_force() {
    let a = load(PENDULUM_XY);
    let shown = a.model().to_string();
    assert!(
        shown.contains("constraint N: l - sqrt(x^2 + y^2) = 0"),
        "{shown}"
    );
    // The constraint force on x is λ ∂g/∂x = −N x/√(x² + y²).
    let eqs: Vec<String> = a
        .model()
        .derived_equations()
        .iter()
        .map(|(l, r)| format!("{l} = {r}"))
        .collect();
    assert!(eqs[0].contains('N') && eqs[0].contains("x''"), "{eqs:?}");
    assert!(a.model().derived_latex().len() == 2);
}

const HOOP_XYZ: &str = r#"
[model]
id = "bead-on-hoop"
t_end = "8 s"
[params]
m = "0.05 kg"
R = "0.5 m"
g = "9.81 m/s^2"
w = { value = "5 rad/s", meaning = "the hoop's spin about the vertical" }
th = "60 deg"
[state]
x = { initial = "R*sin(th)", unit = "m" }
y = "0 m"
z = { initial = "-R*cos(th)", unit = "m" }
ydot = { initial = "w*R*sin(th)", unit = "m/s" }
[lagrangian]
coordinates = ["x", "y", "z"]
T = "m*(xdot^2 + ydot^2 + zdot^2)/2"
V = "m*g*z"
[lagrangian.constraints]
Nr = "R - sqrt(x^2 + y^2 + z^2)"
Nphi = "y*cos(w*t) - x*sin(w*t)"
[outputs]
theta = "atan2(x*cos(w*t) + y*sin(w*t), -z)"
"#;

const HOOP_THETA: &str = r#"
[model]
id = "bead-on-hoop-theta"
t_end = "8 s"
[params]
m = "0.05 kg"
R = "0.5 m"
g = "9.81 m/s^2"
w = "5 rad/s"
th = "60 deg"
[state]
theta = { initial = "th", unit = "rad" }
[lagrangian]
coordinates = ["theta"]
T = "m*R^2*(thetadot^2 + w^2*sin(theta)^2)/2"
V = "-m*g*R*cos(theta)"
"#;

#[test]
fn a_bead_on_a_spinning_hoop_feels_the_normal_force_of_the_closed_form() {
    // The bead at θ from the bottom of a hoop of radius R spinning at ω about the
    // vertical: r = R (sin θ cos ωt, sin θ sin ωt, −cos θ). Its acceleration along e_r is
    // −R(θ̇² + ω² sin²θ), along the hoop's normal e_φ it is 2Rωθ̇ cos θ (the Coriolis
    // term), and gravity has −g cos θ along e_r, nothing along e_φ. So the hoop pushes
    // inwards with m(R θ̇² + R ω² sin²θ + g cos θ) and sideways with 2 m R ω θ̇ cos θ
    // (e.g. Goldstein, Classical Mechanics, §2.4; Taylor §7.6). The multiplier of
    // R − |r| is the inward push (∇g = −e_r), that of y cos ωt − x sin ωt the sideways
    // one (∇g = e_φ).
    let (m, r, g, w) = (0.05, 0.5, 9.81, 5.0);
    let (xyz, th) = (run(load(HOOP_XYZ)), run(load(HOOP_THETA)));
    let (theta, rate) = (column(&th, "theta"), column(&th, "thetadot"));
    let (nr, nphi) = (column(&xyz, "Nr"), column(&xyz, "Nphi"));
    let t = column(&xyz, "t");
    for k in 0..t.len() {
        let (s, c) = theta[k].sin_cos();
        let inward = m * (r * rate[k] * rate[k] + r * w * w * s * s + g * c);
        let sideways = 2.0 * m * r * w * rate[k] * c;
        let scale = m * g;
        assert!(
            (column(&xyz, "theta")[k] - theta[k]).abs() < 1e-8,
            "t = {}: θ {} vs {}",
            t[k],
            column(&xyz, "theta")[k],
            theta[k]
        );
        assert!(
            (nr[k] - inward).abs() < 1e-7 * scale,
            "t = {}: {} vs {inward}",
            t[k],
            nr[k]
        );
        assert!(
            (nphi[k] - sideways).abs() < 1e-7 * scale,
            "t = {}: {} vs {sideways}",
            t[k],
            nphi[k]
        );
    }
    // The sideways force does work (the motor keeps the hoop spinning): it changes sign
    // with θ̇, so both signs occur.
    assert!(nphi.iter().any(|v| *v > 1e-3) && nphi.iter().any(|v| *v < -1e-3));
}

#[test]
fn bad_constraints_are_refused_naming_the_field() {
    let field = "lagrangian.constraints.N";
    // No coordinate in it.
    let e = refused(&PENDULUM_XY.replace("N = \"l - sqrt(x^2 + y^2)\"", "N = \"l - 1\""));
    assert_eq!(e.field, field);
    assert!(
        e.message.contains("does not depend on any coordinate"),
        "{}",
        e.message
    );
    // The start state off the constraint.
    let off = PENDULUM_XY.replace(
        "x = { initial = \"l*sin(th)\", unit = \"m\" }",
        "x = \"0.8 m\"",
    );
    let e = refused(&off);
    assert_eq!(e.field, field);
    assert!(
        e.message.contains("does not satisfy the constraint"),
        "{}",
        e.message
    );
    // A start velocity across the rod.
    let e = refused(&PENDULUM_XY.replace("[outputs]", "xdot = \"1 m/s\"\n[outputs]"));
    assert_eq!(e.field, field);
    assert!(e.message.contains("start velocities"), "{}", e.message);
    // The same constraint twice: the system is singular.
    let e = refused(&PENDULUM_XY.replace(
        "N = \"l - sqrt(x^2 + y^2)\"",
        "N = \"l - sqrt(x^2 + y^2)\"\nN2 = \"2*l - 2*sqrt(x^2 + y^2)\"",
    ));
    assert_eq!(e.field, "lagrangian.constraints");
    assert!(e.message.contains("singular"), "{}", e.message);
    // More constraints than coordinates.
    let e = refused(&PENDULUM_XY.replace(
        "N = \"l - sqrt(x^2 + y^2)\"",
        "N = \"l - sqrt(x^2 + y^2)\"\nA = \"x - l*sin(th)\"\nB = \"y + l*cos(th)\"",
    ));
    assert!(
        e.message.contains("3 constraints on 2 coordinates"),
        "{}",
        e.message
    );
    // A velocity constraint.
    let e = refused(&PENDULUM_XY.replace("l - sqrt(x^2 + y^2)", "x*xdot + y*ydot"));
    assert_eq!(e.field, field);
    assert!(
        e.message.contains("velocity xdot") && e.message.contains("integrated"),
        "{}",
        e.message
    );
    // A term of the wrong dimension.
    let e = refused(&PENDULUM_XY.replace("l - sqrt(x^2 + y^2)", "l - (x^2 + y^2)"));
    assert_eq!(e.field, field);
    assert!(e.message.contains("wrong dimension"), "{}", e.message);
    // The multiplier is not known when T is differentiated.
    let e = refused(&PENDULUM_XY.replace("V = \"m*g*y\"", "V = \"m*g*y + N*x\""));
    assert_eq!(e.field, "lagrangian.V");
    assert!(e.message.contains("constraint force"), "{}", e.message);
    // A constraint named like a state.
    let e = refused(&PENDULUM_XY.replace("N = \"l", "x = \"l"));
    assert!(e.message.contains("already"), "{}", e.message);
    // Baumgarte's rate is a rate.
    let e = refused(&PENDULUM_XY.replace(
        "[lagrangian.constraints]",
        "baumgarte = \"3 m\"\n[lagrangian.constraints]",
    ));
    assert_eq!(e.field, "lagrangian.baumgarte");
}

#[test]
fn a_constraint_force_is_an_output_for_events_and_results() {
    // The rod of a whirled pendulum goes slack (N < 0 for a string) near the top.
    let text = PENDULUM_XY.replace("70 deg", "179 deg").replace(
        "[lagrangian]",
        "[[events]]\nname = \"slack\"\nwhen = \"N falling\"\nreport = [\"theta\"]\n[results]\nmax = [\"N\"]\nmin = [\"N\"]\n[lagrangian]",
    );
    let a = load(&text);
    let out = run(a);
    let max = out.number("max_N").unwrap();
    let min = out.number("min_N").unwrap();
    // Released at rest 1° from the top: N = m g cos θ < 0 at first; at the bottom
    // N = m g (3 − 2 cos θ0) ≈ 5 m g.
    let (m, g) = (0.3, 9.81);
    assert!(min < 0.0 && (min - m * g * (179f64.to_radians()).cos()).abs() < 1e-3);
    assert!(
        (max / (m * g) - (3.0 - 2.0 * 179f64.to_radians().cos())).abs() < 1e-3,
        "{max}"
    );
    assert!(out.number("slack_t").is_some());
}

#[test]
fn the_check_compares_constrained_models_on_their_constraints() {
    use dynlab_model::check::check;
    let reference = Model::parse(PENDULUM_XY).unwrap();
    // The same rod written another way: off the constraint the two systems differ (their
    // Baumgarte terms and the scale of J), on it they are the same.
    let squared = Model::parse(&PENDULUM_XY.replace(
        "N = \"l - sqrt(x^2 + y^2)\"",
        "N = \"(l^2 - x^2 - y^2)/(2*l)\"",
    ))
    .unwrap();
    let r = check(&squared, &reference, &Default::default()).unwrap();
    assert!(r.agree, "{r:?}");
    assert!(r.points >= 900, "{r:?}");
    // A student's Newton equations with the tension eliminated, typed: on the rod
    // T = m(v²/l − g y/l), so x'' = −(v² − g y) x/l², y'' = −(v² − g y) y/l² − g.
    let typed = r#"
[model]
id = "pendulum-xy-typed"
t_end = "20 s"
[params]
m = "0.3 kg"
l = "0.9 m"
g = "9.81 m/s^2"
th = "70 deg"
[state]
x = { initial = "l*sin(th)", unit = "m" }
y = { initial = "-l*cos(th)", unit = "m" }
[equations]
"x''" = "-(xdot^2 + ydot^2 - g*y)*x/l^2"
"y''" = "-(xdot^2 + ydot^2 - g*y)*y/l^2 - g"
"#;
    let typed = Model::parse(typed).unwrap();
    let r = check(&typed, &reference, &Default::default()).unwrap();
    assert!(r.agree, "{r:?}");
    // With the centripetal term's sign slipped, it disagrees, and the point shown is on
    // the rod.
    let slipped = Model::parse(
        r#"
[model]
id = "slipped"
[params]
m = "0.3 kg"
l = "0.9 m"
g = "9.81 m/s^2"
th = "70 deg"
[state]
x = { initial = "l*sin(th)", unit = "m" }
y = { initial = "-l*cos(th)", unit = "m" }
[equations]
"x''" = "-(-xdot^2 - ydot^2 - g*y)*x/l^2"
"y''" = "-(-xdot^2 - ydot^2 - g*y)*y/l^2 - g"
"#,
    )
    .unwrap();
    let r = check(&slipped, &reference, &Default::default()).unwrap();
    assert!(!r.agree);
    let w = r.worst.unwrap();
    let at = |n: &str| w.state.iter().find(|s| s.0 == n).unwrap().1;
    let l = w.params.iter().find(|p| p.0 == "l").map_or(0.9, |p| p.1);
    assert!(
        (at("x").hypot(at("y")) - l.abs()).abs() < 1e-12 * l.abs(),
        "{w:?}"
    );
    assert!(
        (at("x") * at("xdot") + at("y") * at("ydot")).abs() < 1e-9,
        "{w:?}"
    );
    // Either way round.
    let r = check(&reference, &typed, &Default::default()).unwrap();
    assert!(r.agree, "{r:?}");
}

#[test]
fn the_check_report_says_the_points_are_on_the_constraints() {
    let reference = Model::parse(PENDULUM_XY).unwrap();
    let r = dynlab_model::check::check(&reference, &reference, &Default::default()).unwrap();
    assert_eq!(
        r.on_constraints.as_deref(),
        Some("the reference's constraints (N)")
    );
    assert!(
        r.to_string()
            .contains("each point moved onto the reference's constraints (N)")
    );
}

#[test]
fn the_live_sheet_refuses_a_constrained_model_saying_why() {
    use dynlab_model::sheet::{Scheme, plan};
    let m = Model::parse(PENDULUM_XY).unwrap();
    let e = plan(&m, &m.default_values(), Scheme::Euler, 1e-3).unwrap_err();
    assert_eq!(e.field, "lagrangian.constraints");
    assert!(e.message.contains("constraints"), "{}", e.message);
}

#[test]
fn the_cartesian_pendulum_example_reports_the_closed_form_tension() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/pendulum-cartesian.toml"
    );
    let a = load(&std::fs::read_to_string(path).unwrap());
    let out = run(a);
    for (n, t) in column(&out, "N").iter().zip(column(&out, "tension")) {
        assert!((n - t).abs() < 1e-8 * 0.3 * 9.81, "{n} vs {t}");
    }
    assert!(out.number("final_drift").unwrap().abs() < 1e-10);
}
