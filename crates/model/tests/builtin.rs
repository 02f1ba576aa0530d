//! Every built-in activity's model file (models/activities/, embedded by
//! `dynlab_model::builtin`) against the built-in activity itself: independent code (the
//! built-ins' native Rust equations, their own events, closed forms and quadratures)
//! that must give the same numbers — the results both report, the final state, and the
//! table columns both have at common times — at the defaults and with changed
//! parameters, adaptive and fixed-step.

use dynlab_activities::{Activity, Numerics, Outcome, Params, ResultValue, find};
use dynlab_core::Method;
use dynlab_model::ModelActivity;
use dynlab_model::builtin::{BUILTIN_MODELS, builtin_ids, builtin_model};

/// The model of activity `id`, loaded (a refusal prints the file's error).
fn model(id: &str) -> &'static ModelActivity {
    let text = builtin_model(id).unwrap_or_else(|| panic!("no model file for {id}"));
    ModelActivity::load(text).unwrap_or_else(|e| panic!("{}", e.render(&format!("{id}.toml"))))
}

fn builtin(id: &str) -> &'static dyn Activity {
    find(id).unwrap_or_else(|| panic!("no activity {id}"))
}

fn params<'a>(a: &'a dyn Activity, sets: &[(&str, &str)]) -> Params<'a> {
    let mut p = a.defaults();
    for (k, v) in sets {
        p.set_text(k, v)
            .unwrap_or_else(|e| panic!("{}: --set {k}={v}: {e}", a.id()));
    }
    a.check(&p).unwrap_or_else(|e| panic!("{}: {e}", a.id()));
    p
}

/// |a − b| within `tol` relative to `scale` (the size of the quantity compared).
fn close(a: f64, b: f64, scale: f64, tol: f64) -> bool {
    (a - b).abs() <= tol * scale.abs().max(b.abs()).max(1e-300)
}

/// One comparison: parameters for each side, result keys (model, built-in), table
/// columns (model, built-in).
struct Case<'a> {
    id: &'a str,
    sets: &'a [(&'a str, &'a str)],
    /// The same changes under the model file's names.
    model_sets: &'a [(&'a str, &'a str)],
    results: &'a [(&'a str, &'a str)],
    columns: &'a [(&'a str, &'a str)],
}

fn number(o: &Outcome, key: &str, who: &str) -> f64 {
    o.number(key)
        .unwrap_or_else(|| panic!("{who}: result {key} missing or null: {:?}", o.get(key)))
}

/// Runs both sides and compares results and (when the runs have the same times) the
/// tables. Returns the two outcomes for activity-specific checks.
fn compare(case: &Case, numerics: &Numerics, tol: f64) -> (Outcome<'static>, Outcome<'static>) {
    let m = model(case.id);
    let b = builtin(case.id);
    let om = m
        .run(&params(m, case.model_sets), numerics)
        .unwrap_or_else(|e| panic!("model {}: {e}", case.id));
    let ob = b
        .run(&params(b, case.sets), numerics)
        .unwrap_or_else(|e| panic!("built-in {}: {e}", case.id));
    for &(km, kb) in case.results {
        let (vm, vb) = (number(&om, km, "model"), number(&ob, kb, "built-in"));
        assert!(
            close(vm, vb, vb, tol),
            "{}: model {km} = {vm:e} vs built-in {kb} = {vb:e} (rel {:e}, {:?}, {})",
            case.id,
            (vm - vb).abs() / vb.abs(),
            case.sets,
            numerics.method
        );
    }
    compare_tables(case, &om, &ob, tol);
    (om, ob)
}

/// Column by column at common times: both tables must have the same t column (the
/// same grid), then every common column agrees relative to its own size. Adaptive runs
/// at their step points do not share a grid (the two sides round differently, and the
/// step controller follows): there the final rows are compared.
fn compare_tables(case: &Case, om: &Outcome, ob: &Outcome, tol: f64) {
    let (tm, tb) = (om.motion(), ob.motion());
    if let Some(sb) = ob.solution.as_ref().filter(|s| !s.fixed_step) {
        let sm = om.solution.as_ref().expect("model solution");
        if tm.rows() != sm.len() || tb.rows() != sb.len() {
            // Sampled tables share the grid: compared below.
        } else {
            assert!(
                close(sm.t_end(), sb.t_end(), sb.t_end(), tol),
                "{}: t_end",
                case.id
            );
            for &(cm, cb) in case.columns {
                let vm = *tm
                    .column(cm)
                    .unwrap_or_else(|| panic!("model column {cm}"))
                    .values
                    .last()
                    .unwrap();
                let col = &tb
                    .column(cb)
                    .unwrap_or_else(|| panic!("built-in column {cb}"))
                    .values;
                let scale = col.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
                let vb = *col.last().unwrap();
                assert!(
                    close(vm, vb, scale, tol),
                    "{}: final {cm}: model {vm:e} vs built-in {vb:e}",
                    case.id
                );
            }
            return;
        }
    }
    let t_m = &tm.column("t").expect("model t").values;
    let t_b = &tb.column("t").expect("built-in t").values;
    assert_eq!(t_m.len(), t_b.len(), "{}: row counts differ", case.id);
    for (a, b) in t_m.iter().zip(t_b) {
        assert!(
            close(*a, *b, t_b[t_b.len() - 1], 1e-13),
            "{}: t {a} vs {b}",
            case.id
        );
    }
    for &(cm, cb) in case.columns {
        let vm = &tm
            .column(cm)
            .unwrap_or_else(|| panic!("model column {cm}"))
            .values;
        let vb = &tb
            .column(cb)
            .unwrap_or_else(|| panic!("built-in column {cb}"))
            .values;
        let scale = vb.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        for (i, (a, b)) in vm.iter().zip(vb).enumerate() {
            assert!(
                close(*a, *b, scale, tol),
                "{}: column {cm} row {i} (t = {}): model {a:e} vs built-in {b:e} (scale {scale:e})",
                case.id,
                t_b[i]
            );
        }
    }
}

fn sampled(n: usize) -> Numerics {
    Numerics {
        samples: Some(n),
        ..Numerics::default()
    }
}

fn fixed(method: Method, dt: f64) -> Numerics {
    Numerics {
        method,
        dt: Some(dt),
        ..Numerics::default()
    }
}

const POLAR: &[(&str, &str)] = &[
    ("R", "R"),
    ("theta", "theta"),
    ("Rdot", "Rdot"),
    ("thetadot", "thetadot"),
    ("x", "x"),
    ("y", "y"),
    ("speed", "speed"),
];

#[test]
fn every_builtin_activity_has_a_model_file_that_loads() {
    let ids: Vec<&str> = builtin_ids().collect();
    let all: Vec<&str> = dynlab_activities::all().iter().map(|a| a.id()).collect();
    assert_eq!(ids, all, "one model file per activity, in the same order");
    for (id, text) in BUILTIN_MODELS {
        let m = model(id);
        // The file's id is the activity's, and its parameters carry the built-in's
        // names wherever the format allows (each file lists the exceptions).
        assert_eq!(m.id(), *id);
        assert!(
            text.contains(&format!("dynlab show {id} --model")),
            "{id}: header says how"
        );
        let b = builtin(id);
        let names: Vec<&str> = m.params().iter().map(|p| p.name).collect();
        let shared = b
            .params()
            .iter()
            .filter(|p| names.contains(&p.name))
            .count();
        assert!(
            shared >= 2,
            "{id}: only {shared} parameters shared with the built-in"
        );
        // The defaults of shared parameters are the built-in's.
        let (pm, pb) = (m.defaults(), b.defaults());
        for spec in b.params() {
            if names.contains(&spec.name)
                && spec.name != "t_end"
                && let (Some(vm), Some(vb)) = (pm.opt(spec.name), pb.opt(spec.name))
            {
                assert!(
                    close(vm, vb, vb, 1e-15),
                    "{id}: default of {} is {vm} here, {vb} in the built-in",
                    spec.name
                );
            }
        }
    }
}

const ELASTIC_RESULTS: &[(&str, &str)] = &[
    ("max_speed", "max_speed"),
    ("t_max_speed", "t_max_speed"),
    ("max_R", "max_R"),
    ("t_max_R", "t_max_R"),
    ("slack_t", "slack_t"),
    ("slack_theta", "slack_theta"),
];

fn elastic<'a>(sets: &'a [(&'a str, &'a str)]) -> Case<'a> {
    Case {
        id: "elastic-pendulum",
        sets,
        model_sets: sets,
        results: ELASTIC_RESULTS,
        columns: &[
            ("R", "R"),
            ("theta", "theta"),
            ("Rdot", "Rdot"),
            ("thetadot", "thetadot"),
            ("x", "x"),
            ("y", "y"),
            ("speed", "speed"),
            ("E", "E"),
        ],
    }
}

#[test]
fn elastic_pendulum_agrees() {
    compare(&elastic(&[]), &Numerics::default(), 1e-9);
    compare(&elastic(&[]), &sampled(401), 1e-9);
    compare(
        &elastic(&[("k", "12 N/m"), ("theta0", "10 deg")]),
        &sampled(201),
        1e-9,
    );
    // Fixed steps: the spreadsheet's numbers, step for step.
    compare(&elastic(&[]), &fixed(Method::Euler, 1e-3), 1e-9);
    compare(
        &elastic(&[("m", "300 g")]),
        &fixed(Method::Heun, 2e-3),
        1e-9,
    );
}

fn whirling<'a>(sets: &'a [(&'a str, &'a str)]) -> Case<'a> {
    Case {
        id: "whirling-mass",
        sets,
        model_sets: sets,
        results: &[
            ("final_R", "final_R"),
            ("final_omega", "final_omega"),
            ("final_steady_R", "steady_R"),
            ("final_steady_omega", "steady_omega"),
        ],
        columns: POLAR,
    }
}

#[test]
fn whirling_mass_agrees() {
    compare(&whirling(&[]), &Numerics::default(), 1e-9);
    compare(&whirling(&[]), &sampled(301), 1e-9);
    compare(
        &whirling(&[("M", "4 N*m"), ("c", "0.4 N*s/m")]),
        &sampled(301),
        1e-9,
    );
    compare(&whirling(&[]), &fixed(Method::Euler, 1e-4), 1e-9);
    compare(
        &whirling(&[("k", "80 N/m")]),
        &fixed(Method::Heun, 1e-3),
        1e-9,
    );
}

fn throw<'a>(sets: &'a [(&'a str, &'a str)], model_sets: &'a [(&'a str, &'a str)]) -> Case<'a> {
    Case {
        id: "spring-throw",
        sets,
        model_sets,
        results: &[
            ("hit_t", "hit_t"),
            ("hit_mass", "hit_mass"),
            ("hit_x", "hit_x"),
            ("hit_com_x", "com_x_hit"),
            ("hit_distance", "distance"),
            ("final_H", "H_end"),
        ],
        columns: &[
            ("x1", "x1"),
            ("y1", "y1"),
            ("x2", "x2"),
            ("y2", "y2"),
            ("x1dot", "vx1"),
            ("y1dot", "vy1"),
            ("x2dot", "vx2"),
            ("y2dot", "vy2"),
            ("com_x", "com_x"),
            ("com_y", "com_y"),
            ("KE", "KE"),
            ("PE", "PE"),
            ("E", "E"),
            ("H", "H"),
        ],
    }
}

#[test]
fn spring_throw_agrees() {
    let (om, ob) = compare(&throw(&[], &[]), &Numerics::default(), 1e-9);
    // E0 and H0 are the first rows of E and H.
    let first = |o: &Outcome, c: &str| o.table.column(c).unwrap().values[0];
    assert!(close(
        first(&om, "E"),
        number(&ob, "E0", "built-in"),
        1.0,
        1e-14
    ));
    assert!(close(
        first(&om, "H"),
        number(&ob, "H0", "built-in"),
        1.0,
        1e-14
    ));
    compare(&throw(&[], &[]), &sampled(201), 1e-9);
    // Positions: the built-in's parameter x1 is the model's x1_0.
    let sets = [("k", "200 N/m"), ("vy2", "10 m/s"), ("x1", "0.1 m")];
    let model_sets = [("k", "200 N/m"), ("vy2", "10 m/s"), ("x1_0", "0.1 m")];
    compare(&throw(&sets, &model_sets), &sampled(201), 1e-9);
    // Mass 2 thrown down hits first.
    let sets = [("vy2", "-14 m/s")];
    let (om, _) = compare(&throw(&sets, &sets), &Numerics::default(), 1e-9);
    assert_eq!(om.number("hit_mass"), Some(2.0));
    compare(&throw(&[], &[]), &fixed(Method::Heun, 1e-3), 1e-9);
}

#[test]
fn spring_throw_without_gravity_never_hits() {
    let m = model("spring-throw");
    let mut p = m.defaults();
    p.set_text("g", "0").unwrap();
    p.set_text("t_end", "2 s").unwrap();
    let o = m.run(&p, &Numerics::default()).unwrap();
    assert_eq!(o.get("hit_t"), Some(&ResultValue::Missing));
    assert_eq!(o.get("hit_x"), Some(&ResultValue::Missing));
}

/// pendulum-g integrates over two exact periods; the model over t_end: set it to that.
type Sets = Vec<(String, String)>;

fn pendulum_case(sets: &[(&str, &str)]) -> (Sets, Sets) {
    let b = builtin("pendulum-g");
    let ob = b.run(&params(b, sets), &Numerics::default()).unwrap();
    let span = 2.0 * number(&ob, "period_exact", "built-in");
    let own: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    let mut model_sets = own.clone();
    model_sets.push(("t_end".into(), format!("{span:?} s")));
    (own, model_sets)
}

fn as_refs(v: &[(String, String)]) -> Vec<(&str, &str)> {
    v.iter().map(|(a, b)| (a.as_str(), b.as_str())).collect()
}

#[test]
fn pendulum_g_agrees() {
    for sets in [
        &[][..],
        &[("theta0", "40 deg"), ("L", "2 m")][..],
        &[("theta0", "160 deg")][..],
    ] {
        let (own, model_sets) = pendulum_case(sets);
        let (own, model_sets) = (as_refs(&own), as_refs(&model_sets));
        let case = Case {
            id: "pendulum-g",
            sets: &own,
            model_sets: &model_sets,
            results: &[
                ("period_numeric", "period_numeric"),
                ("period_t", "period_numeric"),
                ("period_small", "period_small"),
                ("period_exact", "period_exact"),
                ("period_ratio", "period_ratio"),
            ],
            columns: &[
                ("theta", "theta"),
                ("thetadot", "thetadot"),
                ("x", "x"),
                ("y", "y"),
            ],
        };
        compare(&case, &sampled(201), 1e-9);
        compare(&case, &fixed(Method::Rk4, 1e-3), 1e-9);
    }
}

fn balls<'a>(sets: &'a [(&'a str, &'a str)], model_sets: &'a [(&'a str, &'a str)]) {
    let m = model("stacked-balls");
    let b = builtin("stacked-balls");
    let om = m.run(&params(m, model_sets), &Numerics::default()).unwrap();
    let ob = b.run(&params(b, sets), &Numerics::default()).unwrap();
    for (km, kb) in [
        ("final_top_speed", "top_speed"),
        ("final_rebound_height", "rebound_height"),
        ("final_ideal_height", "ideal_height"),
    ] {
        let (vm, vb) = (number(&om, km, "model"), number(&ob, kb, "built-in"));
        assert!(close(vm, vb, vb, 1e-13), "{km} {vm} vs {kb} {vb}");
    }
    // The top ball's integrated flight reaches the rebound height.
    let rebound = number(&ob, "rebound_height", "built-in");
    assert!(close(
        number(&om, "max_y3", "model"),
        rebound,
        rebound,
        1e-12
    ));
    let Some(ResultValue::List(speeds)) = ob.get("speeds") else {
        panic!("speeds")
    };
    for (i, v) in speeds.iter().enumerate() {
        let vm = number(&om, &format!("final_v{}", i + 1), "model");
        assert!(close(vm, *v, *v, 1e-13), "ball {}: {vm} vs {v}", i + 1);
    }
    // The built-in's motion after the fall (clock restarted at the floor) against the
    // model's integrated flight at the same instants, while the ball is in the air.
    let sol = om.solution.as_ref().expect("the model integrates");
    let g = 9.81;
    let h = number(&ob, "ideal_height", "built-in") / 49.0;
    let t_fall = (2.0 * h / g).sqrt();
    let motion = ob.motion();
    let t = &motion.column("t").unwrap().values;
    let mut compared = 0;
    for (row, &tb) in t.iter().enumerate() {
        let tau = tb - t_fall;
        if tau <= 0.0 || tau > sol.t_end() {
            continue;
        }
        let y = sol.at(tau).unwrap();
        for (i, name) in ["y1", "y2", "y3"].iter().enumerate() {
            let yb = motion.column(name).unwrap().values[row];
            if yb > 0.0 && y[i] > 0.0 {
                assert!(
                    close(y[i], yb, rebound, 1e-12),
                    "{name} at t = {tb}: {} vs {yb}",
                    y[i]
                );
                compared += 1;
            }
        }
    }
    assert!(compared > 100, "only {compared} points compared");
}

#[test]
fn stacked_balls_agree() {
    balls(&[], &[]);
    balls(
        &[("m", "0.6, 0.06, 0.005"), ("e", "0.8, 0.85, 1")],
        &[("m3", "0.005 kg"), ("e3", "1")],
    );
    balls(&[("h", "2 m")], &[("h", "2 m")]);
}

/// ballistic-pendulum swings for one period; the model for t_end: set it to that.
fn ballistic(sets: &[(&str, &str)]) {
    let b = builtin("ballistic-pendulum");
    let ob = b.run(&params(b, sets), &sampled(201)).unwrap();
    let span = *ob.motion().column("t").unwrap().values.last().unwrap();
    let mut model_sets: Vec<(String, String)> = sets
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect();
    model_sets.push(("t_end".into(), format!("{span:?} s")));
    let model_sets = as_refs(&model_sets);
    let case = Case {
        id: "ballistic-pendulum",
        sets,
        model_sets: &model_sets,
        results: &[
            ("final_v_bullet_rigid", "v_bullet_rigid"),
            ("final_v_bullet_particle", "v_bullet_particle"),
            ("final_omega_after", "omega_after"),
            ("final_I_O", "I_O"),
            ("final_energy_loss_fraction", "energy_loss_fraction"),
        ],
        columns: &[
            ("phi", "phi"),
            ("phidot", "phidot"),
            ("x_G", "x_G"),
            ("y_G", "y_G"),
        ],
    };
    let (om, _) = compare(&case, &sampled(201), 1e-9);
    // The swing comes back up to phi_max: the impact and the swing are consistent.
    let phi_max = params(builtin("ballistic-pendulum"), sets).num("phi_max");
    let top = number(&om, "max_phi", "model");
    assert!(
        close(top, phi_max, phi_max, 1e-10),
        "max_phi {top} vs phi_max {phi_max}"
    );
}

#[test]
fn ballistic_pendulum_agrees() {
    ballistic(&[]);
    ballistic(&[("phi_max", "20 deg"), ("m_b", "3 g")]);
}

fn crank(sets: &[(&str, &str)], numerics: &Numerics) {
    let case = Case {
        id: "slider-crank",
        sets,
        model_sets: sets,
        results: &[],
        columns: &[
            ("theta", "theta"),
            ("omega", "omega"),
            ("alpha", "alpha"),
            ("phi", "phi"),
            ("x_C", "x_C"),
            ("a_C", "a_C"),
            ("aD_x", "aD_x"),
            ("aD_y", "aD_y"),
            ("aD", "aD"),
            ("rod_alpha", "rod_alpha"),
            ("F_B", "F_B"),
            ("F_C", "F_C"),
            ("N", "N"),
            ("torque", "torque"),
            ("P", "P"),
            ("x_B", "x_B"),
            ("y_B", "y_B"),
        ],
    };
    let (om, ob) = compare(&case, numerics, 1e-9);
    // The pin-force angles are ill-conditioned where a force nearly vanishes: compare
    // the components they give, |F| cos(angle) and |F| sin(angle), along and across
    // the rod.
    for (f, angle) in [("F_B", "angle_B"), ("F_C", "angle_C")] {
        let col = |o: &Outcome, c: &str| o.table.column(c).unwrap().values.clone();
        let (fm, am, fb, ab) = (col(&om, f), col(&om, angle), col(&ob, f), col(&ob, angle));
        let scale = fb.iter().fold(0.0_f64, |s, v| s.max(v.abs()));
        for i in 0..fb.len() {
            for (a, b) in [
                (fm[i] * am[i].cos(), fb[i] * ab[i].cos()),
                (fm[i] * am[i].sin(), fb[i] * ab[i].sin()),
            ] {
                assert!(close(a, b, scale, 1e-9), "{angle} row {i}: {a} vs {b}");
            }
        }
    }
}

#[test]
fn slider_crank_agrees() {
    crank(&[], &sampled(2001));
    crank(
        &[
            ("m_piston", "0.6 kg"),
            ("omega0", "2000 rpm"),
            ("I_A", "0.002 kg*m^2"),
        ],
        &sampled(1001),
    );
}
