//! A model's start time (`[model] t0`): a run of a time-dependent model from t0 against
//! the closed form that depends on t0; the parameter t0 reached by `--set`; the check
//! and the live sheet starting there; the errors.

use dynlab_activities::{Activity, Numerics};
use dynlab_model::{Model, ModelActivity};

const DRIVEN: &str = r#"
[model]
id = "driven"
t0 = "1 s"
t_end = "4 s"
[params]
A = "2 m/s^2"
w = "3 1/s"
[state]
x = "0.1 m"
[equations]
"x''" = "A*cos(w*t)"
[results]
final = ["x", "xdot"]
"#;

/// x'' = A cos ωt from rest at x0, t0: x(t) = x0 + A/ω² (cos ωt0 − cos ωt)
/// − (A/ω) sin(ωt0) (t − t0), x'(t) = (A/ω)(sin ωt − sin ωt0).
fn exact(t0: f64, t: f64) -> (f64, f64) {
    let (a, w, x0) = (2.0, 3.0, 0.1);
    (
        x0 + a / (w * w) * ((w * t0).cos() - (w * t).cos()) - a / w * (w * t0).sin() * (t - t0),
        a / w * ((w * t).sin() - (w * t0).sin()),
    )
}

fn tight() -> Numerics {
    Numerics {
        rtol: 1e-12,
        atol: 1e-12,
        ..Numerics::default()
    }
}

#[test]
fn a_run_starts_at_t0_and_follows_the_closed_form_that_depends_on_it() {
    let a = ModelActivity::load(DRIVEN).unwrap();
    for t0 in [1.0, 2.5, -0.7] {
        let mut p = a.defaults();
        p.set_number("t0", t0).unwrap();
        let out = a.run(&p, &tight()).unwrap();
        let t = &out.table.column("t").unwrap().values;
        assert_eq!(t[0], t0);
        assert_eq!(*t.last().unwrap(), 4.0);
        let (x, v) = exact(t0, 4.0);
        assert!(
            (out.number("final_x").unwrap() - x).abs() < 1e-10,
            "t0 = {t0}"
        );
        assert!(
            (out.number("final_xdot").unwrap() - v).abs() < 1e-10,
            "t0 = {t0}"
        );
        // Started at 0 instead, the answer would differ.
        assert!((exact(0.0, 4.0).0 - x).abs() > 1e-2);
    }
    // A start after the end is refused at run time, naming t_end.
    let mut p = a.defaults();
    p.set_number("t0", 5.0).unwrap();
    let e = a.run(&p, &tight()).err().unwrap();
    assert!(e.to_string().contains("after the start time"), "{e}");
    // The rates at a state are at t0 unless told otherwise.
    let rates = a.rates_at(&a.defaults(), "").unwrap();
    assert!((rates[1].1 - 2.0 * 3f64.cos()).abs() < 1e-12, "{rates:?}");
}

#[test]
fn the_model_without_t0_has_no_such_parameter() {
    let m = Model::parse(&DRIVEN.replace("t0 = \"1 s\"\n", "")).unwrap();
    assert!(m.params.iter().all(|p| p.name != "t0"));
    assert!(!m.has_start_time);
}

#[test]
fn the_check_samples_times_from_t0() {
    // A slip that is right only after t0 = 100 s: sign(t - 100) is −1 before.
    let late = DRIVEN
        .replace("t0 = \"1 s\"", "t0 = \"100 s\"")
        .replace("t_end = \"4 s\"", "t_end = \"110 s\"");
    let wrong = late.replace("A*cos(w*t)", "A*cos(w*t)*sign(t - 100)");
    let (r, y) = (Model::parse(&late).unwrap(), Model::parse(&wrong).unwrap());
    let report = dynlab_model::check::check(&y, &r, &Default::default()).unwrap();
    assert!(report.agree, "{report:?}");
    // t0 is a run parameter, not one the equations use.
    assert!(!report.varied.iter().any(|p| p == "t0"));
    let early = wrong.replace("sign(t - 100)", "sign(t - 105)");
    let y = Model::parse(&early).unwrap();
    assert!(
        !dynlab_model::check::check(&y, &r, &Default::default())
            .unwrap()
            .agree
    );
}

#[test]
fn the_live_sheet_starts_at_t0() {
    use dynlab_model::sheet::{Cell, Scheme, plan};
    let m = Model::parse(DRIVEN).unwrap();
    let plan = plan(&m, &m.default_values(), Scheme::Euler, 0.5).unwrap();
    assert_eq!(plan.rows.len(), 7);
    let Cell::Formula { text, value } = &plan.rows[1][1] else {
        panic!("t is not a formula")
    };
    assert_eq!(*value, 1.5);
    assert!(text.contains("p_t0+1*"), "{text}");
}

#[test]
fn a_bad_start_time_is_refused() {
    let e = Model::parse(&DRIVEN.replace("t0 = \"1 s\"", "t0 = \"5 s\"")).unwrap_err();
    assert_eq!(e.field, "model.t0");
    assert!(e.message.contains("before t_end"), "{}", e.message);
    let e = Model::parse(&DRIVEN.replace("t0 = \"1 s\"", "t0 = \"1 m\"")).unwrap_err();
    assert_eq!(e.field, "model.t0");
    let e = Model::parse(&DRIVEN.replace("[params]", "[params]\nt0 = \"3 s\"")).unwrap_err();
    assert_eq!(e.field, "params.t0");
}

#[test]
fn start_values_of_states_with_digits_take_an_underscore() {
    let text = r#"
[model]
id = "two"
[params]
k = "4 N/m"
m = "1 kg"
r = "2 1/s"
[state]
x1 = "0.1 m"
x1dot = "0.5 m/s"
x = "0.2 m"
[equations]
"x1''" = "-k/m*x1"
"x'" = "-r*x"
[outputs]
moved = "x1 - x1_0"
"#;
    let m = Model::parse(text).unwrap_or_else(|e| panic!("{}", e.render("t.toml")));
    let names: Vec<&str> = m.params.iter().map(|p| p.name.as_str()).collect();
    for name in ["x1_0", "x1dot_0", "x0"] {
        assert!(names.contains(&name), "{names:?}");
    }
    assert!(!names.contains(&"x10"));
    // The old name is refused with the new one.
    let e = Model::parse(&text.replace("x1 - x1_0", "x1 - x10")).unwrap_err();
    assert!(
        e.message.contains("the start value of x1 is x1_0"),
        "{}",
        e.message
    );
    // And the check does not vary them as parameters of the equations.
    let r = dynlab_model::check::check(&m, &m, &Default::default()).unwrap();
    assert!(
        r.varied.iter().all(|p| !p.ends_with("_0")),
        "{:?}",
        r.varied
    );
}
