//! Lagrangian models: equations derived from T, V and Q, checked against equations
//! derived independently by hand (typed into a second model), against conservation laws,
//! and against equilibria; and the errors a student meets.

use dynlab_activities::{Activity, Numerics, Outcome};
use dynlab_model::{Model, ModelActivity};

fn load(text: &str) -> &'static ModelActivity {
    ModelActivity::load(text).unwrap_or_else(|e| panic!("{}", e.render("test.toml")))
}

fn tight() -> Numerics {
    Numerics {
        rtol: 1e-12,
        atol: 1e-12,
        ..Numerics::default()
    }
}

fn run<'a>(a: &'a ModelActivity, n: &Numerics) -> Outcome<'a> {
    a.run(&a.defaults(), n).unwrap_or_else(|e| panic!("{e}"))
}

fn last(out: &Outcome, column: &str) -> f64 {
    *out.table
        .column(column)
        .unwrap_or_else(|| panic!("no column {column}"))
        .values
        .last()
        .unwrap()
}

/// Runs both models and asserts that the named columns agree at the end.
fn agree(derived: &str, by_hand: &str, columns: &[&str], tol: f64) {
    let (a, b) = (load(derived), load(by_hand));
    let (oa, ob) = (run(a, &tight()), run(b, &tight()));
    for c in columns {
        let (x, y) = (last(&oa, c), last(&ob, c));
        assert!(
            (x - y).abs() <= tol * (1.0 + y.abs()),
            "{c}: derived {x}, by hand {y}"
        );
    }
}

const DOUBLE_PENDULUM: &str = r#"
[model]
id = "double-lagrange"
t_end = "5 s"
[params]
m1 = "1 kg"
m2 = "0.5 kg"
l1 = "1 m"
l2 = "0.7 m"
g = "9.81 m/s^2"
[state]
theta1 = "100 deg"
theta2 = "-20 deg"
theta2dot = "1 rad/s"
[outputs]
x1 = "l1*sin(theta1)"
y1 = "-l1*cos(theta1)"
x2 = "x1 + l2*sin(theta2)"
y2 = "y1 - l2*cos(theta2)"
vx1 = "l1*cos(theta1)*theta1dot"
vy1 = "l1*sin(theta1)*theta1dot"
vx2 = "vx1 + l2*cos(theta2)*theta2dot"
vy2 = "vy1 + l2*sin(theta2)*theta2dot"
E = "m1*(vx1^2 + vy1^2)/2 + m2*(vx2^2 + vy2^2)/2 + m1*g*y1 + m2*g*y2"
[lagrangian]
coordinates = ["theta1", "theta2"]
T = "m1*(vx1^2 + vy1^2)/2 + m2*(vx2^2 + vy2^2)/2"
V = "m1*g*y1 + m2*g*y2"
"#;

#[test]
fn double_pendulum_from_cartesian_energies_matches_the_textbook_equations() {
    // The textbook form (e.g. myPhysicsLab), typed independently of the derivation.
    let by_hand = r#"
[model]
id = "double-typed"
t_end = "5 s"
[params]
m1 = "1 kg"
m2 = "0.5 kg"
l1 = "1 m"
l2 = "0.7 m"
g = "9.81 m/s^2"
[state]
theta1 = "100 deg"
theta2 = "-20 deg"
theta1dot = "0 rad/s"
theta2dot = "1 rad/s"
[outputs]
D = "theta1 - theta2"
den = "2*m1 + m2 - m2*cos(2*D)"
[equations]
"theta1''" = "(-g*(2*m1 + m2)*sin(theta1) - m2*g*sin(theta1 - 2*theta2) - 2*sin(D)*m2*(theta2dot^2*l2 + theta1dot^2*l1*cos(D))) / (l1*den)"
"theta2''" = "2*sin(D)*(theta1dot^2*l1*(m1 + m2) + g*(m1 + m2)*cos(theta1) + theta2dot^2*l2*m2*cos(D)) / (l2*den)"
"#;
    agree(
        DOUBLE_PENDULUM,
        by_hand,
        &["theta1", "theta2", "theta1dot", "theta2dot"],
        1e-7,
    );
    // And its energy is conserved.
    let a = load(DOUBLE_PENDULUM);
    let out = run(a, &tight());
    let e = &out.table.column("E").unwrap().values;
    let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
    assert!(drift < 1e-8, "energy drift {drift} J");
}

#[test]
fn derived_equations_are_shown_simplified() {
    let m = Model::parse(DOUBLE_PENDULUM).unwrap();
    let eqs = m.derived_equations();
    assert_eq!(eqs.len(), 2);
    let first = format!("{} = {}", eqs[0].0, eqs[0].1);
    let second = format!("{} = {}", eqs[1].0, eqs[1].1);
    // The Cartesian T collapses to the textbook mass matrix: (m1 + m2) l1² on the
    // diagonal, m2 l1 l2 cos(θ1 − θ2) off it; sin² + cos² and the angle-difference
    // identities did that.
    assert_eq!(
        first,
        "(l1^2*m1 + l1^2*m2)*theta1'' + l1*l2*m2*cos(theta1 - theta2)*theta2'' = \
         -g*l1*m1*sin(theta1) - g*l1*m2*sin(theta1) - l1*l2*m2*theta2dot^2*sin(theta1 - theta2)"
    );
    assert_eq!(
        second,
        "l1*l2*m2*cos(theta1 - theta2)*theta1'' + l2^2*m2*theta2'' = \
         l1*l2*m2*theta1dot^2*sin(theta1 - theta2) - g*l2*m2*sin(theta2)"
    );
    let tex = m.derived_latex();
    assert!(tex[1].contains(r"\ddot{\theta}_{1}"), "{}", tex[1]);
    assert!(
        tex[1].contains(r"\cos\left(\theta_{1} - \theta_{2}\right)"),
        "{}",
        tex[1]
    );
    // The statement shows T and V as typed and the derived equations.
    let a = ModelActivity::new(m);
    assert!(a.statement().contains("T = m1*(vx1^2"), "{}", a.statement());
    assert!(a.statement().contains("derived by Lagrange's equations"));
}

#[test]
fn bead_on_a_rotating_hoop_stays_at_its_off_centre_equilibrium() {
    // A bead on a hoop of radius R spinning at Ω about its vertical diameter; θ from the
    // bottom. For Ω² > g/R the bottom is unstable and cos θ* = g/(R Ω²) is an
    // equilibrium: started there at rest, the bead stays.
    let hoop = |theta0: &str| {
        format!(
            r#"
[model]
id = "hoop"
t_end = "3 s"
[params]
m = "0.1 kg"
R = "0.5 m"
Omega = "10 rad/s"
g = "9.81 m/s^2"
[state]
theta = "{theta0}"
[lagrangian]
coordinates = ["theta"]
T = "m*R^2*(thetadot^2 + Omega^2*sin(theta)^2)/2"
V = "-m*g*R*cos(theta)"
"#
        )
    };
    let star = (9.81_f64 / (0.5 * 100.0)).acos();
    let a = load(&hoop(&format!("{star} rad")));
    let out = run(a, &tight());
    let drift = out
        .table
        .column("theta")
        .unwrap()
        .values
        .iter()
        .map(|v| (v - star).abs())
        .fold(0.0, f64::max);
    assert!(drift < 1e-9, "the bead left its equilibrium by {drift} rad");
    // Against the equation derived by hand: θ'' = sin θ (Ω² cos θ − g/R).
    let by_hand = r#"
[model]
id = "hoop-typed"
t_end = "3 s"
[params]
R = "0.5 m"
Omega = "10 rad/s"
g = "9.81 m/s^2"
[state]
theta = "0.3 rad"
thetadot = "0 rad/s"
[equations]
"theta''" = "sin(theta)*(Omega^2*cos(theta) - g/R)"
"#;
    agree(&hoop("0.3 rad"), by_hand, &["theta", "thetadot"], 1e-8);
}

const CART_PENDULUM: &str = r#"
[model]
id = "cart-pendulum"
t_end = "4 s"
[params]
M = "2 kg"
m = "0.5 kg"
l = "0.8 m"
g = "9.81 m/s^2"
[state]
x = "0 m"
xdot = "0.3 m/s"
phi = "60 deg"
[outputs]
px = "(M + m)*xdot + m*l*phidot*cos(phi)"
E = "(M + m)*xdot^2/2 + m*l*xdot*phidot*cos(phi) + m*l^2*phidot^2/2 - m*g*l*cos(phi)"
[lagrangian]
coordinates = ["x", "phi"]
T = "(M + m)*xdot^2/2 + m*l*xdot*phidot*cos(phi) + m*l^2*phidot^2/2"
V = "-m*g*l*cos(phi)"
"#;

#[test]
fn cart_with_a_pendulum_conserves_momentum_and_energy_and_matches_cramers_rule() {
    let a = load(CART_PENDULUM);
    let out = run(a, &tight());
    for (c, tol) in [("px", 1e-10), ("E", 1e-9)] {
        let v = &out.table.column(c).unwrap().values;
        let drift = v.iter().map(|y| (y - v[0]).abs()).fold(0.0, f64::max);
        assert!(drift < tol, "{c} drifts by {drift}");
    }
    // The 2 × 2 system solved by hand (Cramer's rule), typed as explicit accelerations.
    let by_hand = r#"
[model]
id = "cart-typed"
t_end = "4 s"
[params]
M = "2 kg"
m = "0.5 kg"
l = "0.8 m"
g = "9.81 m/s^2"
[state]
x = "0 m"
xdot = "0.3 m/s"
phi = "60 deg"
phidot = "0 rad/s"
[equations]
"x''" = "m*sin(phi)*(l*phidot^2 + g*cos(phi))/(M + m*sin(phi)^2)"
"phi''" = "-sin(phi)*((M + m)*g + m*l*phidot^2*cos(phi))/(l*(M + m*sin(phi)^2))"
"#;
    agree(
        CART_PENDULUM,
        by_hand,
        &["x", "xdot", "phi", "phidot"],
        1e-8,
    );
}

#[test]
fn a_moving_pivot_and_a_damper_enter_through_t_and_q() {
    // Pivot driven sideways, x_p = A sin(w t): T depends on t explicitly, so the
    // ∂²L/∂q̇∂t term matters. A viscous damper at the pivot is a generalized force.
    // By hand: l θ'' = −g sin θ + A w² sin(w t) cos θ − c θ'/(m l).
    let derived = r#"
[model]
id = "driven"
t_end = "6 s"
[params]
m = "0.3 kg"
l = "0.6 m"
A = "0.05 m"
w = "5 rad/s"
c = 0.02
g = "9.81 m/s^2"
[state]
theta = "0.2 rad"
[lagrangian]
coordinates = ["theta"]
T = "m*((A*w*cos(w*t) + l*thetadot*cos(theta))^2 + (l*thetadot*sin(theta))^2)/2"
V = "-m*g*l*cos(theta)"
[lagrangian.forces]
theta = "-c*thetadot"
"#;
    let by_hand = r#"
[model]
id = "driven-typed"
t_end = "6 s"
[params]
m = "0.3 kg"
l = "0.6 m"
A = "0.05 m"
w = "5 rad/s"
c = 0.02
g = "9.81 m/s^2"
[state]
theta = "0.2 rad"
thetadot = "0 rad/s"
[equations]
"theta''" = "(-g*sin(theta) + A*w^2*sin(w*t)*cos(theta))/l - c*thetadot/(m*l^2)"
"#;
    agree(derived, by_hand, &["theta", "thetadot"], 1e-8);
}

#[test]
fn a_singular_mass_matrix_is_reported_with_the_state() {
    // T depends on xdot and ydot only through their sum: M = m [[1, 1], [1, 1]].
    let text = r#"
[model]
id = "singular"
[params]
m = "1 kg"
k = "2 N/m"
[state]
x = "0.1 m"
y = "0.2 m"
[lagrangian]
coordinates = ["x", "y"]
T = "m*(xdot + ydot)^2/2"
V = "k*(x^2 + y^2)/2"
"#;
    let a = load(text);
    let err = a.run(&a.defaults(), &Numerics::default()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("singular"), "{msg}");
    assert!(msg.contains("t = 0.000000 s"), "{msg}");
    assert!(msg.contains("x = 0.1") && msg.contains("y = 0.2"), "{msg}");
}

#[test]
fn bad_lagrangians_are_refused_at_the_place() {
    let base = r#"
[model]
id = "p"
[params]
m = "1 kg"
l = "1 m"
g = "9.81 m/s^2"
[state]
theta = "0.1 rad"
[lagrangian]
coordinates = ["theta"]
T = "m*l^2*thetadot^2/2"
V = "-m*g*l*cos(theta)"
"#;
    assert!(Model::parse(base).is_ok());
    let err = |from: &str, to: &str| {
        let text = base.replace(from, to);
        assert_ne!(text, base);
        Model::parse(&text).unwrap_err()
    };
    let e = err("-m*g*l*cos", "-m*gg*l*cos");
    assert!(e.message.contains("did you mean g?"), "{}", e.message);
    assert_eq!(e.line, 13);
    let e = err("thetadot^2", "theta^2");
    assert!(
        e.message.contains("does not depend on thetadot"),
        "{}",
        e.message
    );
    let e = err("[\"theta\"]", "[\"phi\"]");
    assert!(
        e.message.contains("phi has no initial value"),
        "{}",
        e.message
    );
    let e = err(
        "[lagrangian]",
        "[equations]\n\"theta''\" = \"-theta\"\n[lagrangian]",
    );
    assert!(
        e.message.contains("both [equations] and [lagrangian]"),
        "{}",
        e.message
    );
    let e = err("V = ", "forces = { phi = \"0\" }\nV = ");
    assert!(
        e.message.contains("phi is not a coordinate"),
        "{}",
        e.message
    );
}
