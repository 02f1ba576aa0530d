//! Parameters with units of any dimension: quadratic drag's `c` in kg/m and a
//! rotational damper's in N·m·s/rad, checked against their exact solutions.

use dynlab_activities::units::Dimension;
use dynlab_activities::{Activity, Numerics};
use dynlab_model::ModelActivity;

/// A ball dropped from rest with quadratic drag F = −c v|v|. Its exact speed is
/// v(t) = −v_t tanh(g t / v_t), with the terminal speed v_t = √(m g / c).
const DROP: &str = r#"
[model]
id = "drop-quadratic-drag"
title = "A drop with quadratic drag"
t_end = "20 s"

[params]
m = "1 kg"
g = "9.81 m/s^2"
c = { value = "0.4 kg/m", meaning = "quadratic drag coefficient", range = [0, inf] }

[state]
y = "100 m"
ydot = "0 m/s"

[equations]
"y''" = "-g - c/m*ydot*abs(ydot)"

[results]
final = ["ydot"]
"#;

fn number(a: &dyn Activity, p: &dynlab_activities::Params, key: &str) -> f64 {
    let n = Numerics {
        rtol: 1e-12,
        atol: 1e-12,
        ..Numerics::default()
    };
    let out = a.run(p, &n).unwrap();
    out.number(key)
        .unwrap_or_else(|| panic!("{key}: {:?}", out.get(key)))
}

#[test]
fn quadratic_drag_in_kg_per_m_reaches_the_terminal_speed() {
    let a = ModelActivity::load(DROP).unwrap_or_else(|e| panic!("{}", e.render("drop")));
    let c = a.params().iter().find(|p| p.name == "c").unwrap();
    assert_eq!(c.unit(), "kg/m");
    let p = a.defaults();
    // After 20 s, tanh(g t / v_t) = tanh(39.6) is 1 to the last digit.
    let terminal = (1.0 * 9.81 / 0.4f64).sqrt();
    let v = number(a, &p, "final_ydot");
    assert!((v + terminal).abs() < 1e-9 * terminal, "{v} vs {terminal}");

    // The same c typed in US units (lbf·s²/ft² is kg/m) and a shorter drop, against
    // the exact tanh at t = 1 s.
    let mut p = a.defaults();
    p.set_text("c", "0.01 lbf*s^2/ft^2").unwrap();
    p.set_text("t_end", "1 s").unwrap();
    let c_si: f64 = 0.01 * 0.453_592_37 * 9.806_65 / 0.3048 / 0.3048;
    let terminal = (9.81 / c_si).sqrt();
    let exact = -terminal * (9.81 / terminal).tanh();
    let v = number(a, &p, "final_ydot");
    assert!((v - exact).abs() < 1e-9 * exact.abs(), "{v} vs {exact}");

    // A value of the wrong dimension names both.
    let err = p.set_text("c", "0.4 N*s/m").unwrap_err().to_string();
    assert!(
        err.contains("expects a quantity in kg/m") && err.contains("is a damping coefficient"),
        "{err}"
    );
}

/// A flywheel (moment of inertia J) slowed by a rotational damper (torque −b ω):
/// ω(t) = ω0 e^(−b t / J).
const FLYWHEEL: &str = r#"
[model]
id = "flywheel-damper"
title = "A flywheel and a rotational damper"
t_end = "3 s"

[params]
J = "0.02 kg*m^2"
b = "0.05 N*m*s/rad"

[state]
phi = "0 rad"
omega = "300 rpm"

[equations]
"phi'" = "omega"
"omega'" = "-b*omega/J"

[results]
final = ["omega"]
"#;

#[test]
fn a_rotational_damper_in_newton_metre_seconds_per_radian_decays_exponentially() {
    let a = ModelActivity::load(FLYWHEEL).unwrap_or_else(|e| panic!("{}", e.render("flywheel")));
    let b = a.params().iter().find(|p| p.name == "b").unwrap();
    assert_eq!(b.unit(), "N·m·s/rad");
    assert!(matches!(
        b.kind,
        dynlab_activities::param::Kind::Quantity(d) if d == Dimension::new(2, 1, -1, -1)
    ));
    let omega0 = 300.0 * std::f64::consts::TAU / 60.0;
    let exact = omega0 * (-0.05 * 3.0 / 0.02f64).exp();
    let v = number(a, &a.defaults(), "final_omega");
    assert!((v - exact).abs() < 1e-9 * exact, "{v} vs {exact}");
}

/// The refusal of `text` with `from` replaced by `to`.
fn refusal(text: &str, from: &str, to: &str) -> String {
    assert!(text.contains(from), "{from}");
    let changed = text.replace(from, to);
    match dynlab_model::Model::parse(&changed) {
        Ok(_) => panic!("{to:?} was accepted"),
        Err(e) => e.message,
    }
}

#[test]
fn a_term_of_the_wrong_dimension_is_refused_with_the_term() {
    // Linear where the drag is quadratic: c/m*ydot is 1/s, not m/s².
    let m = refusal(DROP, "c/m*ydot*abs(ydot)", "c/m*ydot");
    assert_eq!(
        m,
        "y'': the term `c/m*ydot` is in 1/s (c in kg/m, m in kg, ydot in m/s), \
         but `y''` is in m/s²: a term of the wrong dimension"
    );
    // A torque where an angular acceleration is due: the J is missing.
    let m = refusal(FLYWHEEL, "-b*omega/J", "-b*omega");
    assert!(
        m.contains("the term `-b*omega` is in J") && m.contains("`omega'` is in rad/s²"),
        "{m}"
    );
    // The argument of a function must be a plain number or an angle.
    let m = refusal(DROP, "-g - c/m*ydot*abs(ydot)", "-g*cos(y)");
    assert!(
        m.contains("the term `y` is in m") && m.contains("the argument of cos"),
        "{m}"
    );
    // Terms of a sum inside a product must agree with each other.
    let m = refusal(DROP, "-g - c/m*ydot*abs(ydot)", "-g*(ydot + m)/ydot");
    assert!(
        m.contains("the term `m` is in kg (m in kg), but the term `ydot` is in m/s"),
        "{m}"
    );
}

#[test]
fn the_radian_a_plain_number_and_a_free_literal_are_not_mistakes() {
    // θ'' = −(g/l) sin θ: rad/s² on the left, 1/s² on the right.
    let pendulum = r#"
[model]
id = "pendulum"
t_end = "5 s"
[params]
g = "9.81 m/s^2"
l = "2 ft"
mu = 0.1
[state]
theta = "10 deg"
thetadot = "0 rad/s"
[equations]
"theta''" = "-g/l*sin(theta) - mu*thetadot + 0*(theta - 1)*g/l"
[outputs]
x = { expr = "l*sin(theta)", unit = "m" }
drop = { expr = "l - l*cos(theta) + 2*x - x", unit = "m" }
"#;
    dynlab_model::Model::parse(pendulum).unwrap_or_else(|e| panic!("{}", e.render("p")));
    let m = refusal(pendulum, "-g/l*sin(theta)", "-g*sin(theta)");
    assert!(
        m.contains("the term `-g*sin(theta)` is in m/s² (g in m/s², theta in rad)"),
        "{m}"
    );
    let m = refusal(pendulum, "l - l*cos(theta)", "l - theta");
    assert!(
        m.contains("the term `theta` is in rad (theta in rad)"),
        "{m}"
    );
    // The same pendulum in plain SI numbers: nothing to check, nothing refused.
    let plain = pendulum
        .replace("\"9.81 m/s^2\"", "9.81")
        .replace("\"2 ft\"", "0.6")
        .replace("\"10 deg\"", "0.17")
        .replace("\"0 rad/s\"", "0")
        .replace("-g/l*sin(theta)", "-g*sin(theta)");
    dynlab_model::Model::parse(&plain).unwrap_or_else(|e| panic!("{}", e.render("p")));
}

#[test]
fn energies_and_units_of_outputs_are_checked_in_lagrangian_models() {
    let oscillator = r#"
[model]
id = "oscillator"
t_end = "5 s"
[params]
m = "1 kg"
k = "10 N/m"
c = "0.5 N*s/m"
[state]
x = "0.1 m"
[lagrangian]
coordinates = ["x"]
T = "m*xdot^2/2"
V = "k*x^2/2"
[lagrangian.forces]
x = "-c*xdot"
[outputs]
E = { expr = "m*xdot^2/2 + k*x^2/2", unit = "J" }
"#;
    dynlab_model::Model::parse(oscillator).unwrap_or_else(|e| panic!("{}", e.render("o")));
    let m = refusal(oscillator, "k*x^2/2\"", "k*x/2\"");
    assert!(
        m.contains("the term `k*x/2` is in N") && m.contains("the potential energy V is in J"),
        "{m}"
    );
    let m = refusal(oscillator, "-c*xdot", "-c*xdot^2");
    assert!(
        m.contains("the term `-c*xdot^2` is in W")
            && m.contains("Q_x, a generalized force on x, is in N"),
        "{m}"
    );
    let m = refusal(oscillator, "m*xdot^2/2 + k*x^2/2\"", "m*xdot^2/2 + k*x\"");
    assert!(
        m.contains("the term `k*x` is in N") && m.contains("E by its unit is in J"),
        "{m}"
    );
}

#[test]
fn the_two_sides_of_an_implicit_equation_agree_in_dimension() {
    let cart = r#"
[model]
id = "cart"
t_end = "1 s"
[params]
m = "2 kg"
k = "8 N/m"
[state]
x = "0.1 m"
xdot = "0 m/s"
[equations]
"m*x'' + k*x" = "0"
"#;
    dynlab_model::Model::parse(cart).unwrap_or_else(|e| panic!("{}", e.render("cart")));
    let m = refusal(cart, "m*x'' + k*x", "m*x'' + k");
    assert!(
        m.contains("the term `k` is in N/m (k in N/m), but the term `m*x''` is in N"),
        "{m}"
    );
    let m = refusal(cart, "\"0\"", "\"k\"");
    assert!(
        m.contains("the term `k` is in N/m") && m.contains("the left side is in N"),
        "{m}"
    );
}
