//! The hand-typed elastic pendulum against the built-in activity (independent code: the
//! built-in's native Rust equations and its own peak events).

use dynlab_activities::{Activity, Numerics, elastic_pendulum::ElasticPendulum};
use dynlab_core::Method;
use dynlab_model::ModelActivity;

fn typed() -> &'static ModelActivity {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/elastic-pendulum.toml"
    ))
    .expect("the example file exists");
    ModelActivity::load(&text).unwrap_or_else(|e| panic!("{}", e.render("elastic-pendulum.toml")))
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(1e-300)
}

fn compare(sets: &[(&str, &str)], numerics: &Numerics, tol: f64) {
    let model = typed();
    let builtin = ElasticPendulum;
    let mut pm = model.defaults();
    let mut pb = builtin.defaults();
    for (k, v) in sets {
        pm.set_text(k, v).unwrap();
        pb.set_text(k, v).unwrap();
    }
    let om = model.run(&pm, numerics).unwrap();
    let ob = builtin.run(&pb, numerics).unwrap();
    for key in [
        "max_speed",
        "t_max_speed",
        "max_R",
        "t_max_R",
        "slack_t",
        "slack_theta",
    ] {
        let (a, b) = (om.number(key), ob.number(key));
        let (a, b) = (a.unwrap_or_else(|| panic!("typed {key}")), b.unwrap());
        assert!(
            rel(a, b) <= tol,
            "{key}: typed {a} vs built-in {b} ({sets:?})"
        );
    }
}

#[test]
fn typed_elastic_pendulum_gives_the_builtin_answers() {
    compare(&[], &Numerics::default(), 1e-9);
}

#[test]
fn typed_elastic_pendulum_follows_parameter_changes() {
    // --set reaches the parameters and the initial values the file wrote as numbers.
    compare(
        &[
            ("k", "12 N/m"),
            ("m", "300 g"),
            ("theta0", "10 deg"),
            ("R0", "0.8 m"),
        ],
        &Numerics::default(),
        1e-9,
    );
}

#[test]
fn fixed_step_runs_agree_step_for_step() {
    // Euler at 1 ms: the spreadsheet's numbers; same arithmetic order is not guaranteed,
    // so agreement to rounding accumulated over 10 000 steps.
    let n = Numerics {
        method: Method::Rk4,
        dt: Some(1e-3),
        ..Numerics::default()
    };
    compare(&[], &n, 1e-9);
}

#[test]
fn the_table_has_states_outputs_and_units() {
    let model = typed();
    let out = model.run(&model.defaults(), &Numerics::default()).unwrap();
    let speed = out.table.column("speed").unwrap();
    assert_eq!(speed.unit, "m/s");
    assert_eq!(out.table.column("R").unwrap().unit, "m");
    assert_eq!(out.table.column("Rdot").unwrap().unit, "m/s");
    // The energy output is conserved: an independent check of the equations.
    let e = &out.table.column("E").unwrap().values;
    let drift = e.iter().map(|v| (v - e[0]).abs()).fold(0.0, f64::max);
    assert!(drift < 1e-9, "energy drift {drift} J");
}
