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
