//! Forces in `[lagrangian]` that are not in V: Rayleigh's dissipation function D and
//! forces applied at points (`[[lagrangian.point_forces]]`), each against a closed-form
//! solution or against the same model with its generalized force written by hand; and
//! the errors a student meets.

use dynlab_activities::{Activity, Numerics, Outcome};
use dynlab_model::{Model, ModelActivity};

fn load(text: &str) -> &'static ModelActivity {
    ModelActivity::load(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

/// Tight tolerances, the table on 201 equally spaced times (so that two runs compare
/// at the same times).
fn tight() -> Numerics {
    Numerics {
        rtol: 1e-12,
        atol: 1e-12,
        samples: Some(201),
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

const RAYLEIGH: &str = r#"
[model]
id = "rayleigh"
t_end = "10 s"
[params]
m = "1 kg"
k = "16 N/m"
c = "0.8 N*s/m"
[state]
x = "0.1 m"
[lagrangian]
coordinates = ["x"]
T = "m*xdot^2/2"
V = "k*x^2/2"
D = "c*xdot^2/2"
"#;

#[test]
fn a_rayleigh_damped_oscillator_decays_at_the_rate_of_the_closed_form() {
    // m x'' + c x' + k x = 0 from rest at x0 (underdamped): with ω0 = √(k/m),
    // ζ = c/(2 m ω0), ωd = ω0 √(1 − ζ²),
    // x(t) = x0 e^{−ζ ω0 t} (cos ωd t + ζ ω0/ωd sin ωd t)  (e.g. Thomson, Theory of
    // Vibration, §2.6). Here ω0 = 4/s, ζ = 0.1: the amplitude decays at ζ ω0 = 0.4/s.
    let out = run(load(RAYLEIGH));
    let (w0, zeta, x0) = (4.0_f64, 0.1_f64, 0.1);
    let wd = w0 * (1.0 - zeta * zeta).sqrt();
    let exact =
        |t: f64| x0 * (-zeta * w0 * t).exp() * ((wd * t).cos() + zeta * w0 / wd * (wd * t).sin());
    let (t, x) = (column(&out, "t"), column(&out, "x"));
    assert!(t.len() > 100);
    for (t, x) in t.iter().zip(x) {
        assert!(
            (x - exact(*t)).abs() < 1e-10,
            "t = {t}: {x} vs {}",
            exact(*t)
        );
    }
    // The decay rate itself: the energy's envelope over whole periods of the damped
    // motion falls by e^{−2 ζ ω0 Td}.
    let td = 2.0 * std::f64::consts::PI / wd;
    let energy = |t: f64| {
        // x and x' of the closed form at t.
        let h = 1e-6;
        let v = (exact(t + h) - exact(t - h)) / (2.0 * h);
        16.0 * exact(t).powi(2) / 2.0 + v * v / 2.0
    };
    let ratio = energy(3.0 * td) / energy(2.0 * td);
    assert!((ratio.ln() / td + 2.0 * zeta * w0).abs() < 1e-6);
}

#[test]
fn the_dissipation_function_enters_as_minus_its_velocity_derivative() {
    // The same oscillator with the damper as a generalized force.
    let by_hand = RAYLEIGH.replace("D = \"c*xdot^2/2\"", "[lagrangian.forces]\nx = \"-c*xdot\"");
    let (a, b) = (run(load(RAYLEIGH)), run(load(&by_hand)));
    assert_eq!(column(&a, "x"), column(&b, "x"));
    let shown = load(RAYLEIGH).model().to_string();
    assert!(shown.contains("D = c*xdot^2/2"), "{shown}");
}

#[test]
fn a_dissipation_function_must_be_a_power() {
    let e = refused(&RAYLEIGH.replace("c*xdot^2/2", "c*xdot/2"));
    assert_eq!(e.field, "lagrangian.D");
    assert!(
        e.message.contains("power") && e.message.contains("c*xdot/2"),
        "{}",
        e.message
    );
    let e = refused(&RAYLEIGH.replace("c*xdot^2/2", "c*xdott^2/2"));
    assert!(e.message.contains("did you mean xdot?"), "{}", e.message);
}

const PENDULUM_PUSHED: &str = r#"
[model]
id = "pushed"
t_end = "6 s"
[params]
m = "0.4 kg"
l = "0.8 m"
g = "9.81 m/s^2"
P = "1.5 N"
w = "2 1/s"
[state]
theta = "20 deg"
[lagrangian]
coordinates = ["theta"]
T = "m*l^2*thetadot^2/2"
V = "-m*g*l*cos(theta)"
[[lagrangian.point_forces]]
name = "push"
r = ["l*sin(theta)", "-l*cos(theta)"]
F = ["P*cos(w*t)", "0"]
"#;

#[test]
fn a_force_at_the_bob_is_the_generalized_force_written_by_hand() {
    // A horizontal force P cos(ωt) at the bob: δW = P cos(ωt) δx, x = l sin θ, so
    // Q_θ = P cos(ωt) l cos θ.
    let by_hand = PENDULUM_PUSHED.replace(
        "[[lagrangian.point_forces]]\nname = \"push\"\nr = [\"l*sin(theta)\", \"-l*cos(theta)\"]\nF = [\"P*cos(w*t)\", \"0\"]",
        "[lagrangian.forces]\ntheta = \"P*cos(w*t)*l*cos(theta)\"",
    );
    assert_ne!(by_hand, PENDULUM_PUSHED);
    let (a, b) = (load(PENDULUM_PUSHED), load(&by_hand));
    let (oa, ob) = (run(a), run(b));
    // The same equations rounded differently: the runs agree to the integration's
    // tolerance.
    for (x, y) in column(&oa, "theta").iter().zip(column(&ob, "theta")) {
        assert!((x - y).abs() < 1e-10, "{x} vs {y}");
    }
    // And as equations: the check finds them the same function of the state.
    let report = dynlab_model::check::check(a.model(), b.model(), &Default::default()).unwrap();
    assert!(report.agree, "{report:?}");
    let shown = a.model().to_string();
    assert!(
        shown.contains("push: F = (P*cos(w*t), 0) at r = (l*sin(theta), -l*cos(theta))"),
        "{shown}"
    );
}

const FALL_DRAG: &str = r#"
[model]
id = "fall-drag"
t_end = "12 s"
[params]
m = "0.5 kg"
c = "0.02 kg/m"
g = "9.81 m/s^2"
[state]
y = "0 m"
[lagrangian]
coordinates = ["y"]
T = "m*ydot^2/2"
V = "m*g*y"
[[lagrangian.point_forces]]
name = "drag"
r = ["y"]
F = ["-c*abs(ydot)*ydot"]
[results]
final = ["ydot"]
"#;

#[test]
fn quadratic_drag_as_a_point_force_reaches_the_terminal_velocity() {
    // m v' = −m g + c v² falling from rest: v(t) = −v_t tanh(g t / v_t), v_t = √(m g/c)
    // (e.g. Taylor, Classical Mechanics, §2.4).
    let vt = (0.5_f64 * 9.81 / 0.02).sqrt();
    let out = run(load(FALL_DRAG));
    for (t, v) in column(&out, "t").iter().zip(column(&out, "ydot")) {
        let exact = -vt * (9.81 * t / vt).tanh();
        assert!((v - exact).abs() < 1e-9 * vt, "t = {t}: {v} vs {exact}");
    }
    let final_v = out.number("final_ydot").unwrap();
    assert!((final_v + vt).abs() < 1e-6 * vt, "{final_v} vs {}", -vt);
}

#[test]
fn a_thrown_ball_with_quadratic_drag_ends_falling_straight_down_at_terminal_speed() {
    // In two dimensions F = −c |v| v: the horizontal speed dies away and the vertical
    // one tends to √(m g/c) (v_t/g = 1.6 s here, so 40 s is 25 time constants).
    let text = r#"
[model]
id = "throw-drag-2d"
t_end = "40 s"
[params]
m = "0.5 kg"
c = "0.02 kg/m"
g = "9.81 m/s^2"
[state]
x = "0 m"
y = "0 m"
xdot = "20 m/s"
ydot = "10 m/s"
[outputs]
speed = { expr = "sqrt(xdot^2 + ydot^2)", unit = "m/s" }
[lagrangian]
coordinates = ["x", "y"]
T = "m*(xdot^2 + ydot^2)/2"
V = "m*g*y"
[[lagrangian.point_forces]]
r = ["x", "y"]
F = ["-c*speed*xdot", "-c*speed*ydot"]
[results]
final = ["xdot", "ydot"]
"#;
    let out = run(load(text));
    let vt = (0.5_f64 * 9.81 / 0.02).sqrt();
    assert!(out.number("final_xdot").unwrap().abs() < 1e-8);
    assert!((out.number("final_ydot").unwrap() + vt).abs() < 1e-8 * vt);
}

#[test]
fn bad_point_forces_are_refused_naming_the_field() {
    let e = refused(&FALL_DRAG.replace("F = [\"-c*abs(ydot)*ydot\"]", "F = [\"0\", \"1\"]"));
    assert_eq!(e.field, "lagrangian.point_forces.drag.F");
    assert!(
        e.message.contains("2 components but r has 1"),
        "{}",
        e.message
    );
    let e = refused(&FALL_DRAG.replace("r = [\"y\"]", "r = [\"y\", \"y\", \"y\", \"y\"]"));
    assert_eq!(e.field, "lagrangian.point_forces.drag.r");
    assert!(e.message.contains("4 components"), "{}", e.message);
    // A force of the wrong dimension: the linear drag's c*ydot with c in kg/m.
    let e = refused(&FALL_DRAG.replace("-c*abs(ydot)*ydot", "-c*ydot"));
    assert_eq!(e.field, "lagrangian.point_forces.drag.F");
    assert!(
        e.message.contains("`-c*ydot`") || e.message.contains("`c*ydot`"),
        "{}",
        e.message
    );
    assert!(
        e.message.contains("N·s/m") && e.message.contains("is in N"),
        "{}",
        e.message
    );
    // A position that depends on a velocity.
    let e = refused(&FALL_DRAG.replace("r = [\"y\"]", "r = [\"y + ydot*1\"]"));
    assert_eq!(e.field, "lagrangian.point_forces.drag.r");
    assert!(e.message.contains("ydot"), "{}", e.message);
    // A name the model does not have, with the place.
    let e = refused(&FALL_DRAG.replace("-c*abs(ydot)*ydot", "-cc*abs(ydot)*ydot"));
    assert!(e.message.contains("did you mean c?"), "{}", e.message);
    // Unnamed forces are named by their place in the list.
    let unnamed = FALL_DRAG.replace("name = \"drag\"\n", "");
    let e = refused(&unnamed.replace("F = [\"-c*abs(ydot)*ydot\"]", "F = []"));
    assert_eq!(e.field, "lagrangian.point_forces[1].F");
}

#[test]
fn the_pendulum_drag_example_is_the_equation_in_its_header() {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/pendulum-drag.toml"
    );
    let text = std::fs::read_to_string(path).unwrap();
    let example = Model::parse(&text).unwrap();
    // m l² θ'' = −m g l sin θ − b θ̇ − c l³ |θ̇| θ̇, typed.
    let typed = r#"
[model]
id = "pendulum-drag-typed"
[params]
m = { value = "0.2 kg", range = [1e-9, inf] }
l = { value = "0.8 m", range = [1e-9, inf] }
g = "9.81 m/s^2"
b = { value = "0.004 N*m*s/rad", range = [0, inf] }
c = { value = "0.05 kg/m", range = [0, inf] }
[state]
theta = "80 deg"
[equations]
"theta''" = "(-m*g*l*sin(theta) - b*thetadot - c*l^3*abs(thetadot)*thetadot)/(m*l^2)"
"#;
    let typed = Model::parse(typed).unwrap();
    let r = dynlab_model::check::check(&typed, &example, &Default::default()).unwrap();
    assert!(r.agree, "{r}");
}
