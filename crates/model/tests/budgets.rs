//! Issue 18, item 1: the loader, the derivation, the simplifier and the compiler have a
//! work and size budget. Each finding of the issue is here as a model that either loads
//! at once or is refused with a message naming the field and the limit; the request's
//! budget (`dynlab_core::budget`) stops them when it is cancelled or runs out.
//!
//! Times are asserted only as hang guards (generous: these machines are shared); what
//! is asserted exactly is what a user reads and that sizes stay within the limits.

use dynlab_activities::{Activity, ActivityError, Numerics};
use dynlab_core::SolveError;
use dynlab_core::budget::Budget;
use dynlab_model::check::{CheckOptions, check};
use dynlab_model::expr::Expr;
use dynlab_model::limits::{
    MAX_COORDINATES, MAX_DERIVATION_WORK, MAX_SHOWN_SIZE, MAX_SIMPLIFY_WORK, MAX_STATES,
};
use dynlab_model::simplify::simplify;
use dynlab_model::{Model, ModelActivity, ModelError};
use proptest::prelude::*;
use std::sync::mpsc;
use std::time::{Duration, Instant};

/// Runs `f` on a thread with the server's 2 MB stack and waits at most `secs` seconds
/// for it: a guard against a hang, not a measurement.
fn within<T: Send + 'static>(secs: u64, f: impl FnOnce() -> T + Send + 'static) -> T {
    let (tx, rx) = mpsc::channel();
    std::thread::Builder::new()
        .stack_size(2 << 20)
        .spawn(move || {
            let _ = tx.send(f());
        })
        .expect("a thread");
    match rx.recv_timeout(Duration::from_secs(secs)) {
        Ok(v) => v,
        Err(mpsc::RecvTimeoutError::Timeout) => panic!("still running after {secs} s"),
        Err(mpsc::RecvTimeoutError::Disconnected) => panic!("the work panicked"),
    }
}

/// `f(f(…f(inner)…))`, `depth` times.
fn nest(f: &str, depth: usize, inner: &str) -> String {
    let mut s = inner.to_string();
    for _ in 0..depth {
        s = format!("{f}({s})");
    }
    s
}

/// A one-coordinate Lagrangian model with kinetic energy `t`.
fn one_coordinate(t: &str, v: &str) -> String {
    format!(
        "[model]\nid = \"b\"\n[state]\nx = 0.1\n[lagrangian]\ncoordinates = [\"x\"]\nT = \"{t}\"\nV = \"{v}\"\n"
    )
}

/// n coordinates `q0x … q(n−1)x` coupled through every pair: T = Σ q̇ᵢ² plus
/// (Σ f(qᵢ) q̇ᵢ)²/2 for each f of `extra`, V = Σ cos qᵢ.
fn coupled(n: usize, extra: &[&str]) -> String {
    coupled_with(n, extra, None)
}

/// [`coupled`] with the potential energy `v` instead.
fn coupled_with(n: usize, extra: &[&str], v: Option<&str>) -> String {
    let q: Vec<String> = (0..n).map(|i| format!("q{i}x")).collect();
    let state: Vec<String> = q.iter().map(|q| format!("{q} = \"0.1\"")).collect();
    let square = |f: &str| {
        let terms: Vec<String> = q.iter().map(|q| format!("{f}({q})*{q}dot")).collect();
        format!("({})^2/2", terms.join(" + "))
    };
    let mut t: Vec<String> = q.iter().map(|q| format!("{q}dot^2")).collect();
    t.extend(extra.iter().map(|f| square(f)));
    let v = match v {
        Some(v) => v.to_string(),
        None => q
            .iter()
            .map(|q| format!("cos({q})"))
            .collect::<Vec<_>>()
            .join(" + "),
    };
    let names: Vec<String> = q.iter().map(|q| format!("\"{q}\"")).collect();
    format!(
        "[model]\nid = \"coupled\"\n[state]\n{}\n[lagrangian]\ncoordinates = [{}]\nT = \"{}\"\nV = \"{}\"\n",
        state.join("\n"),
        names.join(", "),
        t.join(" + "),
        v
    )
}

/// Every size that the limits bound, for a loaded Lagrangian model: nodes of M and f,
/// nodes shown, bytes of the statement and of the LaTeX.
fn sizes(m: &Model) -> (usize, usize, usize, usize) {
    let lag = m.lagrange.as_ref().expect("a Lagrangian model");
    let derived = lag.mass.iter().chain(&lag.force).map(Expr::size).sum();
    let shown = m
        .derived_equations()
        .iter()
        .map(|(l, r)| l.size() + r.size())
        .sum();
    let latex = m.derived_latex().iter().map(String::len).sum();
    (derived, shown, m.to_string().len(), latex)
}

fn refused(text: String) -> ModelError {
    within(60, move || Model::parse(&text)).expect_err("refused")
}

#[test]
fn issue_18_tan_nested_30_deep_in_t_loads_at_once_and_is_shown_bounded() {
    // Was: memory growing ~100 MB/s until the process died (the simplifier expanded
    // the mass matrix ∂²T/∂ẋ², doubling at every level).
    let text = one_coordinate(&nest("tan", 30, "xdot"), "x^2/2");
    let (derived, shown, statement, latex) = within(60, move || {
        let m = Model::parse(&text).expect("accepted");
        let s = sizes(&m);
        let a = ModelActivity::new(m);
        assert!(
            a.statement()
                .contains("1 of the 2 entries of M and f are shown as derived, not simplified"),
            "{}",
            &a.statement()[a.statement().len().saturating_sub(400)..]
        );
        assert!(a.statement().contains("1 000 000 operations for one"));
        s
    });
    assert!(derived <= MAX_DERIVATION_WORK, "{derived}");
    assert!(shown <= MAX_SHOWN_SIZE, "{shown}");
    assert!(
        statement < 200_000 && latex < 400_000,
        "{statement} {latex}"
    );
}

#[test]
fn issue_18_tan_nested_deeper_is_refused_naming_t_and_the_limit() {
    let e = refused(one_coordinate(&nest("tan", 60, "xdot"), "x^2/2"));
    assert_eq!(e.field, "lagrangian.T");
    assert!(
        e.message.contains("∂L/∂xdot has") && e.message.contains("at most 2000"),
        "{}",
        e.message
    );
}

#[test]
fn issue_18_cos_nested_390_deep_loads_at_once_and_too_big_to_show_says_so() {
    // Was: 34 s of CPU simplifying the 77 000-operation ∂L/∂x for the statement.
    let text = one_coordinate(&format!("xdot^2/2 + {}", nest("cos", 390, "x")), "0");
    let (m, statement, latex) = within(60, move || {
        let m = Model::parse(&text).expect("accepted");
        let a = ModelActivity::new(m.clone());
        (m, a.statement().to_string(), a.model().derived_latex())
    });
    assert!(
        statement.contains(
            "operations, too many to show (at most 20 000); they are solved all the same"
        ),
        "{statement}"
    );
    assert_eq!(latex.len(), 1);
    assert!(latex[0].starts_with("% the derived equations have"));
    assert!(m.derived_equations().is_empty());
    // It runs: the equations are there, only not printed.
    let a = ModelActivity::new(m);
    let n = Numerics {
        samples: Some(10),
        ..Numerics::default()
    };
    let out = within(60, move || a.run(&a.defaults(), &n).map(|o| o.table.rows()));
    assert!(out.is_ok(), "{:?}", out.err());
}

#[test]
fn issue_18_cos_nested_390_deep_in_a_velocity_is_refused() {
    let e = refused(one_coordinate(&nest("cos", 390, "xdot"), "0"));
    assert_eq!(e.field, "lagrangian.T");
    assert!(e.message.contains("at most 2000"), "{}", e.message);
}

#[test]
fn issue_18_forty_coupled_coordinates_are_refused_naming_the_limit() {
    // Was: 21 s and 240 MB to load, and a check that ran past 120 s.
    let e = refused(coupled(40, &["cos", "sin"]));
    assert_eq!(e.field, "lagrangian.coordinates");
    assert_eq!(
        e.message,
        format!(
            "lagrangian.coordinates: 40 coordinates; dynlab derives the equations of at most {MAX_COORDINATES} (the mass matrix has n² entries, each a second derivative of T, and is solved at every step; a course's mechanisms have a handful)"
        )
    );
}

#[test]
fn the_largest_accepted_model_loads_derives_compiles_and_checks_within_seconds() {
    // 24 coordinates all coupled, derivation work near its limit: what the limits let
    // through at most. Measured on the shared 2-core machine: 0.12 s to load, 0.26 s
    // with compiling and a check at 1000 points.
    let text = coupled(MAX_COORDINATES, &["cos", "sin"]);
    let text = text.replace(
        "T = \"",
        &format!(
            "T = \"({})^2 + ",
            (0..MAX_COORDINATES)
                .map(|i| format!("q{i}xdot"))
                .collect::<Vec<_>>()
                .join(" + ")
        ),
    );
    let elapsed = within(60, move || {
        let start = Instant::now();
        let m = Model::parse(&text).unwrap_or_else(|e| panic!("{}", e.message));
        let loaded = start.elapsed();
        let _ = m.system(&m.default_values()).expect("no budget");
        let report = check(&m, &m, &CheckOptions::default()).expect("comparable");
        assert!(report.agree);
        (loaded, start.elapsed())
    });
    eprintln!(
        "largest accepted model: loaded in {:?}, loaded + compiled + checked in {:?}",
        elapsed.0, elapsed.1
    );
}

#[test]
fn a_derivation_past_its_work_limit_names_the_energy_at_fault() {
    // ∂V/∂qᵢ of a deep V, for each of 24 coordinates (T is simple).
    let sum: Vec<String> = (0..24).map(|i| format!("q{i}x")).collect();
    let v = nest("cos", 300, &format!("({})", sum.join(" + ")));
    let e = refused(coupled_with(24, &[], Some(&v)));
    assert_eq!(e.field, "lagrangian.V", "{}", e.message);
    assert!(
        e.message.starts_with(
            "lagrangian.V: deriving the equations of motion from it takes more than 500 000 operations"
        ),
        "{}",
        e.message
    );
    // And of a heavily coupled T.
    let e = refused(coupled(24, &["cos", "sin", "tan"]));
    assert_eq!(e.field, "lagrangian.T");
    assert!(
        e.message.contains("more than 500 000 operations"),
        "{}",
        e.message
    );
}

#[test]
fn the_number_of_states_is_limited() {
    // A chain of first-order states: x_k' = x_(k−1) − x_k.
    let chain = |n: usize| {
        let mut t = String::from("[model]\nid = \"states\"\n[state]\n");
        for k in 0..n {
            t += &format!("x{k}s = {}\n", k + 1);
        }
        t += "[equations]\n\"x0s'\" = \"-x0s\"\n";
        for k in 1..n {
            t += &format!("\"x{k}s'\" = \"x{}s - x{k}s\"\n", k - 1);
        }
        t
    };
    let e = refused(chain(MAX_STATES + 1));
    assert_eq!(e.field, "state");
    assert!(
        e.message.contains(&format!(
            "the model has {} states; dynlab runs at most {MAX_STATES}",
            MAX_STATES + 1
        )),
        "{}",
        e.message
    );
    let text = chain(MAX_STATES);
    within(60, move || {
        let m = Model::parse(&text).expect("accepted");
        assert!(
            check(&m, &m, &CheckOptions::default())
                .expect("comparable")
                .agree
        );
    });
}

#[test]
fn a_product_of_nested_functions_is_simplified_within_its_work_limit() {
    // ∂²/∂x² tan(tan(…(x))): the simplifier expanded (1 + tan²u)(1 + tan²v)… into
    // 9.8 million nodes in 7 s at 12 levels. Now it stops at its limit and gives the
    // expression back unchanged (equal, only not simplified).
    let t = Expr::parse(&nest("tan", 14, "x")).expect("parses");
    let m = t.derivative("x").derivative("x");
    let s = within(60, move || simplify(&m).size());
    assert!(s <= MAX_SIMPLIFY_WORK, "{s}");
}

#[test]
fn a_nested_max_is_differentiated_without_doubling_at_every_level() {
    // max(a, b)′ used a′ and b′ twice each: 30 levels made 2³⁰ copies (a hang).
    let mut m = "x".to_string();
    for _ in 0..30 {
        m = format!("max({m}, 1)");
    }
    let text = one_coordinate(&format!("xdot^2*{m}"), "x^2/2");
    let model = within(60, move || Model::parse(&text)).expect("accepted");
    let (derived, ..) = sizes(&model);
    assert!(derived < 20_000, "{derived}");
}

#[test]
fn outputs_that_double_at_every_link_compile_once_each() {
    // o_k uses o_(k−1) twice: substituted, o40 would have 2⁴⁰ operations. Compiled
    // once each and shared it is 40 instructions.
    let chain = |results: &str| {
        let mut t =
            String::from("[model]\nid = \"double\"\n[state]\nx = 1\n[outputs]\no0 = \"x\"\n");
        for k in 1..=40 {
            t += &format!("o{k} = \"(o{} + o{})/2\"\n", k - 1, k - 1);
        }
        t + "[equations]\n\"x'\" = \"-o40\"\n" + results
    };
    let text = chain("[results]\nfinal = [\"o40\"]\n");
    let last = within(60, move || {
        let a = ModelActivity::load(&text).expect("accepted");
        let out = a.run(&a.defaults(), &Numerics::default()).expect("runs");
        out.number("final_o40").expect("a result")
    });
    assert!((last - (-10.0_f64).exp()).abs() < 1e-6, "{last}");
    // A maximum needs the rate, its derivative with the outputs substituted: refused.
    let e = refused(chain("[results]\nmax = [\"o40\"]\n"));
    assert_eq!(e.field, "results.max");
    assert!(
        e.message
            .contains("(at most 20 000 for a maximum or minimum"),
        "{}",
        e.message
    );
}

/// A model with enough derivation work (≈ 10 000 units) to look at the budget during
/// it: a four-link pendulum from its Cartesian velocities.
fn four_links() -> String {
    let mut outputs = String::new();
    for k in 1..=4 {
        let (px, py, pvx, pvy) = if k == 1 {
            (String::new(), "-".to_string(), String::new(), String::new())
        } else {
            (
                format!("x{} + ", k - 1),
                format!("y{} - ", k - 1),
                format!("vx{} + ", k - 1),
                format!("vy{} + ", k - 1),
            )
        };
        outputs += &format!(
            "x{k} = \"{px}l*sin(th{k})\"\ny{k} = \"{py}l*cos(th{k})\"\nvx{k} = \"{pvx}l*cos(th{k})*th{k}dot\"\nvy{k} = \"{pvy}l*sin(th{k})*th{k}dot\"\n"
        );
    }
    let ke: Vec<String> = (1..=4)
        .map(|k| format!("m*(vx{k}^2 + vy{k}^2)/2"))
        .collect();
    let pe: Vec<String> = (1..=4).map(|k| format!("m*g*y{k}")).collect();
    format!(
        "[model]\nid = \"links\"\nt_end = \"1 s\"\n[params]\nm = \"1 kg\"\nl = \"1 m\"\ng = \"9.81 m/s^2\"\n[state]\nth1 = \"10 deg\"\nth2 = \"20 deg\"\nth3 = \"30 deg\"\nth4 = \"40 deg\"\n[outputs]\n{outputs}[lagrangian]\ncoordinates = [\"th1\", \"th2\", \"th3\", \"th4\"]\nT = \"{}\"\nV = \"{}\"\n",
        ke.join(" + "),
        pe.join(" + ")
    )
}

#[test]
fn a_load_under_a_cancelled_budget_stops_with_the_cancelled_error() {
    let b = Budget::new(100.0);
    b.cancel();
    let text = four_links();
    let e = within(60, move || b.run(|| Model::parse(&text))).expect_err("stopped");
    assert_eq!(e.field, "lagrangian");
    assert_eq!(
        e.message,
        "lagrangian: the request was cancelled while deriving the equations of motion (its answer is no longer wanted)"
    );
    // Outside the budget the same file loads.
    assert!(Model::parse(&four_links()).is_ok());
}

#[test]
fn a_load_past_its_time_limit_says_so() {
    let b = Budget::new(0.0);
    let text = four_links();
    let e = within(60, move || b.run(|| Model::parse(&text))).expect_err("stopped");
    assert_eq!(e.field, "lagrangian");
    assert_eq!(
        e.message,
        "lagrangian: the time limit of 0 s for this request was hit while deriving the equations of motion"
    );
}

#[test]
fn compiling_running_and_checking_stop_under_a_cancelled_budget() {
    let m = Model::parse(&four_links()).expect("accepted");
    let b = Budget::new(100.0);
    b.cancel();
    // The derived right-hand side has thousands of nodes: the compiler looks.
    assert!(
        b.run(|| m.system(&m.default_values()))
            .is_err_and(|e| e.cancelled)
    );
    let e = b
        .run(|| check(&m, &m, &CheckOptions::default()))
        .unwrap_err();
    assert_eq!(
        e.0,
        "the request was cancelled while checking the equations (its answer is no longer wanted)"
    );
    let a = ModelActivity::new(m);
    let r = b.run(|| a.run(&a.defaults(), &Numerics::default()));
    assert!(
        matches!(r, Err(ActivityError::Solve(SolveError::Cancelled { .. }))),
        "{:?}",
        r.err()
    );
}

/// One layer of a random nested kinetic energy.
#[derive(Debug, Clone)]
enum Layer {
    Func(&'static str),
    TimesVelocity,
    TimesPosition,
    PlusPosition,
    Square,
    TimesNested(&'static str, usize),
}

fn layer() -> impl Strategy<Value = Layer> {
    prop_oneof![
        4 => prop::sample::select(vec!["tan", "cos", "sin", "exp", "sqrt"]).prop_map(Layer::Func),
        1 => Just(Layer::TimesVelocity),
        1 => Just(Layer::TimesPosition),
        1 => Just(Layer::PlusPosition),
        1 => Just(Layer::Square),
        1 => (prop::sample::select(vec!["tan", "cos", "sin", "exp", "sqrt"]), 1usize..40)
            .prop_map(|(f, d)| Layer::TimesNested(f, d)),
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(64))]

    /// Any nesting of tan, cos, sin, exp, sqrt and products, hundreds deep, as T: the
    /// model loads or is refused, within its budget, on the server's 2 MB stack, and
    /// what it derives and shows stays within the limits.
    #[test]
    fn a_random_nested_kinetic_energy_loads_or_is_refused_within_its_budget(
        layers in prop::collection::vec(layer(), 1..400),
    ) {
        let mut t = "xdot".to_string();
        for l in &layers {
            t = match l {
                Layer::Func(f) => format!("{f}({t})"),
                Layer::TimesVelocity => format!("{t}*xdot"),
                Layer::TimesPosition => format!("x*{t}"),
                Layer::PlusPosition => format!("({t} + x)"),
                Layer::Square => format!("({t})^2"),
                Layer::TimesNested(f, d) => format!("{t}*{}", nest(f, *d, "x*xdot")),
            };
        }
        let text = one_coordinate(&t, "x^2/2");
        let budget = Budget::new(60.0);
        let outcome = within(120, move || {
            budget.run(|| Model::parse(&text).map(|m| sizes(&m)))
        });
        match outcome {
            Ok((derived, shown, statement, latex)) => {
                prop_assert!(derived <= MAX_DERIVATION_WORK, "{}", derived);
                prop_assert!(shown <= MAX_SHOWN_SIZE, "{}", shown);
                prop_assert!(statement <= 40 * MAX_SHOWN_SIZE, "{}", statement);
                prop_assert!(latex <= 80 * MAX_SHOWN_SIZE, "{}", latex);
            }
            Err(e) => {
                prop_assert!(e.field.starts_with("lagrangian"), "{}: {}", e.field, e.message);
                prop_assert!(e.message.starts_with(&e.field), "{}", e.message);
                // The work limits, not the time limit, are what stop it.
                prop_assert!(!e.message.contains("time limit"), "{}", e.message);
            }
        }
    }
}
