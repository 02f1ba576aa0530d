//! The worksheet engine against independent computations: variants against their draw
//! rules, keys against the activity run directly, verdicts against answers built from the
//! physics (units converted by hand, the small-angle period from its formula, Euler runs
//! made here), over many seeds.

use dynlab_activities::{Numerics, params_from_text};
use dynlab_core::Method;
use dynlab_worksheet::{
    DrawRule, History, KeyAnswer, MistakeKind, QuestionKind, Status, Unit, Worksheet, check_answer,
};
use proptest::prelude::*;
use std::f64::consts::PI;

const SHEETS: [&str; 7] = [
    "elastic-pendulum",
    "whirling-mass",
    "spring-throw",
    "pendulum-g",
    "stacked-balls",
    "ballistic-pendulum",
    "slider-crank",
];

fn sheet(name: &str) -> Worksheet {
    let path = format!(
        "{}/../../worksheets/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let text = std::fs::read_to_string(&path).unwrap();
    Worksheet::load(&text).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn numeric_key(ws: &Worksheet, key: &dynlab_worksheet::Key, id: &str) -> f64 {
    match &key.answer(id).unwrap().answer {
        KeyAnswer::Numeric { si, .. } => *si,
        other => panic!("{} {id}: not numeric: {other:?}", ws.id),
    }
}

fn check(
    ws: &Worksheet,
    seed: u64,
    id: &str,
    history: &History,
    text: &str,
) -> dynlab_worksheet::Verdict {
    let key = ws.key(seed).unwrap();
    check_answer(ws, &key, id, history, text).unwrap()
}

#[test]
fn every_shipped_worksheet_covers_its_activity() {
    for name in SHEETS {
        let ws = sheet(name);
        assert_eq!(ws.activity.id(), name);
        assert!(
            ws.questions.len() >= 6,
            "{name}: {} questions",
            ws.questions.len()
        );
        assert!(!ws.draws.is_empty(), "{name} draws nothing");
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(3000))]

    /// A variant is the same every time and lies inside its rule: on the grid of a step
    /// rule, at its figures for a sig rule, one of the values otherwise; and the activity
    /// accepts the parameters.
    #[test]
    fn variants_are_reproducible_and_inside_their_ranges(seed in any::<u64>(), which in 0usize..7) {
        let ws = sheet(SHEETS[which]);
        let v = ws.variant(seed);
        prop_assert_eq!(&v, &ws.variant(seed));
        prop_assert_eq!(v.given.len(), ws.draws.len());
        for (g, d) in v.given.iter().zip(&ws.draws) {
            prop_assert_eq!(&g.param, &d.param);
            match &d.rule {
                DrawRule::Step { lo, hi, step } => {
                    prop_assert!(g.shown >= *lo - 1e-12 && g.shown <= *hi + 1e-12, "{} = {}", g.param, g.shown);
                    let k = (g.shown - lo) / step;
                    prop_assert!((k - k.round()).abs() < 1e-6, "{} = {} is off the grid", g.param, g.shown);
                }
                DrawRule::Sig { lo, hi, .. } => prop_assert!(g.shown >= *lo && g.shown <= *hi),
                DrawRule::Values(vs) => prop_assert!(vs.contains(&g.shown)),
            }
            prop_assert!((g.si - d.unit.to_si(g.shown)).abs() <= 1e-15 * g.si.abs());
        }
        prop_assert!(ws.params(&v, &[]).is_ok());
    }
}

#[test]
fn seeds_spread_over_the_grid() {
    // 2000 teams of the pendulum-g sheet: every amplitude of the 16-point grid is drawn,
    // each about 2000/16 = 125 times (a binomial, σ ≈ 11; 60 and 190 are beyond 5 σ).
    let ws = sheet("pendulum-g");
    let mut counts = std::collections::BTreeMap::new();
    for seed in 0..2000 {
        let v = ws.variant(seed);
        *counts.entry(v.given[0].shown as i64).or_insert(0) += 1;
    }
    assert_eq!(counts.len(), 16, "{counts:?}");
    assert!(counts.values().all(|c| (60..190).contains(c)), "{counts:?}");
}

/// The key of each numeric question that asks for one result equals that result of a run
/// made here from the sheet's text: defaults, `[set]`, the drawn values, the question's
/// `set`, through `params_from_text` as `dynlab run --set` does.
#[test]
fn keys_equal_the_activity_run_with_the_variant() {
    let mut compared = 0;
    for name in SHEETS {
        let ws = sheet(name);
        for seed in [0u64, 1, 99, 12345, u64::MAX] {
            let key = ws.key(seed).unwrap();
            for q in &ws.questions {
                let QuestionKind::Numeric(spec) = &q.kind else {
                    continue;
                };
                let Some(result) = ws.activity.results().iter().find(|r| r.key == spec.value)
                else {
                    continue;
                };
                if q.set.iter().any(|(_, t)| t.contains('{')) {
                    continue;
                }
                let mut sets: Vec<String> =
                    ws.set.iter().map(|(n, t)| format!("{n}={t}")).collect();
                for g in &key.given {
                    // Elements of a list are set through the whole list.
                    if let Some((base, i)) = g.param.rsplit_once('_')
                        && let Ok(i) = i.parse::<usize>()
                        && ws.activity.params().iter().any(|p| p.name == base)
                    {
                        let p = params_from_text(&*ws.activity, sets.iter().map(String::as_str))
                            .unwrap();
                        let mut list = p.list(base).to_vec();
                        list[i - 1] = g.si;
                        let text: Vec<String> = list.iter().map(|v| format!("{v:?}")).collect();
                        sets.push(format!("{base}={}", text.join(",")));
                    } else {
                        sets.push(format!("{}={:?}", g.param, g.si));
                    }
                }
                sets.extend(q.set.iter().map(|(n, t)| format!("{n}={t}")));
                let params =
                    params_from_text(&*ws.activity, sets.iter().map(String::as_str)).unwrap();
                let numerics = spec.numerics.clone().unwrap_or_default();
                let out = ws.activity.run(&params, &numerics).unwrap();
                let si_per_unit = Unit::parse(result.unit).unwrap().si;
                let expected = out.number(&spec.value).unwrap() * si_per_unit;
                let got = numeric_key(&ws, &key, &q.id);
                assert_eq!(got, expected, "{name} seed {seed} {}", q.id);
                compared += 1;
            }
        }
    }
    assert!(compared > 150, "only {compared} keys compared");
}

#[test]
fn expression_keys_follow_their_results() {
    let ws = sheet("elastic-pendulum");
    for seed in 0..20 {
        let key = ws.key(seed).unwrap();
        let stretch = numeric_key(&ws, &key, "max_stretch");
        let max_r = numeric_key(&ws, &key, "max_R");
        assert!((stretch - (max_r - 0.5)).abs() < 1e-15, "seed {seed}");
    }
    let ws = sheet("stacked-balls");
    for seed in 0..20 {
        let key = ws.key(seed).unwrap();
        let h = key.given.iter().find(|g| g.param == "h").unwrap().si;
        // (2ⁿ − 1)² h (paper §3.4.1, the limit of e = 1 and vanishing mass ratios).
        assert!((numeric_key(&ws, &key, "ideal_two") - 9.0 * h).abs() < 1e-12);
        assert!((numeric_key(&ws, &key, "ideal_three") - 49.0 * h).abs() < 1e-12);
        assert!((numeric_key(&ws, &key, "ideal_four") - 225.0 * h).abs() < 1e-12);
        // The choice of the general formula agrees with the computed keys.
        assert!(matches!(&key.answer("ideal_n").unwrap().answer,
            KeyAnswer::Choice { choice, .. } if choice == "(2ⁿ − 1)² h"));
    }
}

#[test]
fn answers_in_other_units_are_accepted() {
    let ws = sheet("elastic-pendulum");
    for seed in 0..10 {
        let key = ws.key(seed).unwrap();
        let v = numeric_key(&ws, &key, "max_speed");
        let h = History::new();
        for text in [
            format!("{} ft/s", v / 0.3048),
            format!("{} km/h", v * 3.6),
            format!("{v} m/s"),
            format!("{v}"),
            format!("{} mph", v / 0.44704),
        ] {
            let r = check(&ws, seed, "max_speed", &h, &text);
            assert_eq!(r.status, Status::Correct, "{text}: {}", r.message);
        }
        // An angle shown in degrees: a bare number is degrees, and radians are read too.
        let theta = numeric_key(&ws, &key, "slack_theta");
        for text in [
            format!("{}", theta * 180.0 / PI),
            format!("{theta} rad"),
            format!("{} rev", theta / (2.0 * PI)),
        ] {
            let r = check(&ws, seed, "slack_theta", &h, &text);
            assert_eq!(r.status, Status::Correct, "{text}: {}", r.message);
        }
        // A stretch shown in cm, answered in inches.
        let s = numeric_key(&ws, &key, "max_stretch");
        let r = check(&ws, seed, "max_stretch", &h, &format!("{} in", s / 0.0254));
        assert_eq!(r.status, Status::Correct, "{}", r.message);
    }
}

#[test]
fn unreadable_answers_cost_no_attempt() {
    let ws = sheet("elastic-pendulum");
    let mut h = History::new();
    for text in [
        "3 m",
        "fast",
        "",
        "3 furlongs/s",
        "NaN",
        "1e999",
        &"9".repeat(300),
    ] {
        let r = check(&ws, 5, "max_speed", &h, text);
        assert_eq!(r.status, Status::Invalid, "{text}: {}", r.message);
        assert!(!r.counted);
        assert_eq!(r.attempts_left, 3);
        h.push("max_speed", text);
    }
    let r = check(&ws, 5, "max_speed", &h, "3 m");
    assert!(r.message.contains("expects a speed"), "{}", r.message);
    assert!(r.message.contains("no attempt used"), "{}", r.message);
    // Invalid texts in the history are not attempts either: the right answer now earns
    // full credit.
    let key = ws.key(5).unwrap();
    let v = numeric_key(&ws, &key, "max_speed");
    let r = check(&ws, 5, "max_speed", &h, &format!("{v}"));
    assert_eq!(
        (r.status, r.attempt, r.credit),
        (Status::Correct, Some(1), 1.0)
    );
}

/// Found by the self-study page, which shows `attempts_left`: an unreadable answer after
/// a wrong one said "2 attempts left" in words but 3 in the field.
#[test]
fn an_unreadable_answer_keeps_the_attempts_already_used() {
    let ws = sheet("elastic-pendulum");
    let key = ws.key(5).unwrap();
    let v = numeric_key(&ws, &key, "max_speed");
    let mut h = History::new();
    h.push("max_speed", &format!("{}", 3.0 * v));
    let r = check(&ws, 5, "max_speed", &h, "fast");
    assert_eq!((r.status, r.counted), (Status::Invalid, false));
    assert_eq!(r.attempts_left, 2);
    assert!(r.message.contains("2 attempts left"), "{}", r.message);
}

#[test]
fn attempts_and_credit() {
    let text = r#"
[worksheet]
id = "credit"
activity = "pendulum-g"
[[questions]]
id = "T"
text = "?"
value = "period_small"
unit = "s"
points = 4
attempts = 3
credit = [1.0, 0.5, 0.25]
"#;
    let ws = Worksheet::load(text).unwrap();
    // 2π √(L/g) at the defaults L = 5 m, g = 9.81 m/s² (ACTIVITIES.md).
    let t = 2.0 * PI * (5.0f64 / 9.81).sqrt();
    let right = format!("{t}");
    let wrong = format!("{}", 1.3 * t);
    let mut h = History::new();
    let expected = [(Status::Wrong, 2u32), (Status::Wrong, 1)];
    for (status, left) in expected {
        let r = check(&ws, 0, "T", &h, &wrong);
        assert_eq!((r.status, r.attempts_left, r.counted), (status, left, true));
        assert_eq!(r.credit, 0.0);
        assert!(r.key.is_none(), "the key is shown too early");
        h.push("T", &wrong);
    }
    let r = check(&ws, 0, "T", &h, &right);
    assert_eq!((r.status, r.attempt), (Status::Correct, Some(3)));
    assert_eq!((r.credit, r.points), (0.25, 1.0));
    // Right at the second attempt: half of 4 points.
    let mut h2 = History::new();
    h2.push("T", &wrong);
    let r = check(&ws, 0, "T", &h2, &right);
    assert_eq!((r.credit, r.points), (0.5, 2.0));
    // Once right, the question is closed and keeps its credit.
    h2.push("T", &right);
    let r = check(&ws, 0, "T", &h2, &wrong);
    assert_eq!(
        (r.status, r.counted, r.credit),
        (Status::AlreadyCorrect, false, 0.5)
    );
    // Three wrong: no attempts left, the key is shown, nothing counts any more.
    h.push("T", &wrong);
    let r = check(&ws, 0, "T", &h, &right);
    assert_eq!(
        (r.status, r.counted, r.credit),
        (Status::NoAttemptsLeft, false, 0.0)
    );
    assert!(r.key.is_some());
    // The last wrong attempt reveals the key in its verdict.
    let mut h3 = History::new();
    h3.push("T", &wrong);
    h3.push("T", &wrong);
    let r = check(&ws, 0, "T", &h3, &wrong);
    assert_eq!(r.attempts_left, 0);
    assert!(r.message.contains("No attempts left"), "{}", r.message);
    assert!(r.key.is_some());
}

#[test]
fn close_answers_say_how_far_and_the_tolerance() {
    let ws = sheet("whirling-mass");
    let key = ws.key(3).unwrap();
    let r_ss = numeric_key(&ws, &key, "steady_R");
    let r = check(
        &ws,
        3,
        "steady_R",
        &History::new(),
        &format!("{}", r_ss * 1.025),
    );
    assert_eq!(r.status, Status::Close, "{}", r.message);
    assert!(r.message.contains("2.5% above"), "{}", r.message);
    assert!(r.message.contains("tolerance is 1%"), "{}", r.message);
    assert!((r.off_percent.unwrap() - 2.5).abs() < 1e-9);
    let r = check(
        &ws,
        3,
        "steady_R",
        &History::new(),
        &format!("{}", r_ss * 0.995),
    );
    assert_eq!(r.status, Status::Correct, "{}", r.message);
}

/// The diagnosis `kind` fires on `mistaken` and not on the right answer.
fn diagnosed(ws: &Worksheet, seed: u64, id: &str, mistaken: &str, right: &str, kind: MistakeKind) {
    let h = History::new();
    let r = check(ws, seed, id, &h, mistaken);
    assert_eq!(
        r.status,
        Status::Wrong,
        "{} seed {seed} {id} {mistaken}: {}",
        ws.id,
        r.message
    );
    assert_eq!(
        r.diagnosis.as_ref().map(|d| d.kind),
        Some(kind),
        "{} seed {seed} {id} {mistaken}: {}",
        ws.id,
        r.message
    );
    let r = check(ws, seed, id, &h, right);
    assert_eq!(
        r.status,
        Status::Correct,
        "{} seed {seed} {id} {right}: {}",
        ws.id,
        r.message
    );
    assert!(r.diagnosis.is_none());
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(24))]

    #[test]
    fn unit_sign_and_factor_mistakes_are_diagnosed(seed in any::<u64>()) {
        let ws = sheet("elastic-pendulum");
        let key = ws.key(seed).unwrap();
        let theta = numeric_key(&ws, &key, "slack_theta");
        let deg = theta * 180.0 / PI;
        // The angle in degrees, typed as radians; in radians, typed as the bare number
        // the sheet reads in degrees.
        diagnosed(&ws, seed, "slack_theta", &format!("{deg} rad"), &format!("{deg}"), MistakeKind::DegreesAsRadians);
        diagnosed(&ws, seed, "slack_theta", &format!("{theta}"), &format!("{theta} rad"), MistakeKind::RadiansAsDegrees);
        let v = numeric_key(&ws, &key, "max_speed");
        diagnosed(&ws, seed, "max_speed", &format!("{}", -v), &format!("{v}"), MistakeKind::SignError);
        diagnosed(&ws, seed, "max_speed", &format!("{}", 2.0 * v), &format!("{v}"), MistakeKind::Twice);
        diagnosed(&ws, seed, "max_speed", &format!("{}", 0.5 * v), &format!("{v}"), MistakeKind::Half);

        let ws = sheet("whirling-mass");
        let key = ws.key(seed).unwrap();
        let w = numeric_key(&ws, &key, "steady_omega");
        // ω in rpm (×60/2π) and in deg/s (×180/π), typed as rad/s.
        diagnosed(&ws, seed, "steady_omega", &format!("{} rad/s", w * 60.0 / (2.0 * PI)), &format!("{} rpm", w * 60.0 / (2.0 * PI)), MistakeKind::RpmAsRadPerS);
        diagnosed(&ws, seed, "steady_omega", &format!("{}", w * 180.0 / PI), &format!("{} deg/s", w * 180.0 / PI), MistakeKind::DegPerSAsRadPerS);
    }

    #[test]
    fn model_and_method_mistakes_are_diagnosed(seed in any::<u64>()) {
        // The small-angle period 2π √(L/g), from the formula, where the numerical one is asked.
        let ws = sheet("pendulum-g");
        let key = ws.key(seed).unwrap();
        let l: f64 = 18.0 * 0.3048;
        let small = 2.0 * PI * (l / 9.81).sqrt();
        let exact = numeric_key(&ws, &key, "period_numeric");
        // The sheet's amplitudes (10° and up) lengthen the period by more than its 0.1 %
        // tolerance (by 0.19 % at 10°: (2/π) K(sin 5°)), so the two are told apart.
        prop_assert!((exact - small).abs() > 1e-3 * exact.max(small));
        diagnosed(&ws, seed, "period_numeric", &format!("{small} s"), &format!("{exact} s"), MistakeKind::SmallAngle);
        // g from the small-angle formula 4π² L / T², where the corrected one is asked.
        let t = key.given.iter().find(|g| g.param == "T_measured").unwrap().si;
        let g_small = 4.0 * PI * PI * l / (t * t);
        let g_corr = numeric_key(&ws, &key, "g_corrected");
        diagnosed(&ws, seed, "g_corrected", &format!("{g_small}"), &format!("{g_corr}"), MistakeKind::SmallAngle);

        // The particle model of the ballistic pendulum, run here.
        let ws = sheet("ballistic-pendulum");
        let key = ws.key(seed).unwrap();
        let sets: Vec<String> = key.given.iter().map(|g| format!("{}={:?}", g.param, g.si)).collect();
        let a = &*ws.activity;
        let p = params_from_text(a, sets.iter().map(String::as_str)).unwrap();
        let out = a.run(&p, &Numerics::default()).unwrap();
        let particle = out.number("v_bullet_particle").unwrap();
        let rigid = numeric_key(&ws, &key, "v_bullet");
        diagnosed(&ws, seed, "v_bullet", &format!("{particle}"), &format!("{rigid}"), MistakeKind::ParticleModel);

        // Euler at the sheet's step where the accurate answer is asked, and the accurate
        // answer where Euler is asked: both runs made here.
        let ws = sheet("elastic-pendulum");
        let key = ws.key(seed).unwrap();
        let sets: Vec<String> = std::iter::once("t_end=10".to_string())
            .chain(key.given.iter().map(|g| format!("{}={:?}", g.param, g.si)))
            .collect();
        let a = &*ws.activity;
        let p = params_from_text(a, sets.iter().map(String::as_str)).unwrap();
        let euler = Numerics { method: Method::Euler, dt: Some(1e-3), ..Numerics::default() };
        let v_euler = a.run(&p, &euler).unwrap().number("max_speed").unwrap();
        let v = a.run(&p, &Numerics::default()).unwrap().number("max_speed").unwrap();
        diagnosed(&ws, seed, "max_speed", &format!("{v_euler}"), &format!("{v}"), MistakeKind::Euler);
        diagnosed(&ws, seed, "euler_max_speed", &format!("{v}"), &format!("{v_euler}"), MistakeKind::Accurate);
    }
}

#[test]
fn grams_for_kilograms_is_diagnosed() {
    let ws = Worksheet::load(
        r#"
[worksheet]
id = "mass"
activity = "ballistic-pendulum"
[variant.m_b]
range = ["2 g", "3 g"]
step = "0.1 g"
unit = "g"
[[questions]]
id = "m_b"
text = "The bullet's mass, in kg?"
value = "m_b"
unit = "kg"
"#,
    )
    .unwrap();
    for seed in 0..50 {
        let key = ws.key(seed).unwrap();
        let grams = key.given[0].shown;
        diagnosed(
            &ws,
            seed,
            "m_b",
            &format!("{grams}"),
            &format!("{grams} g"),
            MistakeKind::GramsAsKilograms,
        );
        diagnosed(
            &ws,
            seed,
            "m_b",
            &format!("{} g", grams / 1000.0),
            &format!("{}", grams / 1000.0),
            MistakeKind::KilogramsAsGrams,
        );
    }
}

#[test]
fn errors_are_carried_forward_where_the_sheet_says_so() {
    let ws = sheet("elastic-pendulum");
    for seed in 0..10 {
        let key = ws.key(seed).unwrap();
        let max_r = numeric_key(&ws, &key, "max_R");
        let theirs = 1.08 * max_r;
        // Their stretch from their own (wrong) max R, in cm; L0 = 0.5 m (the default).
        let stretch_cm = (theirs - 0.5) * 100.0;
        let r = check(
            &ws,
            seed,
            "max_stretch",
            &History::new(),
            &format!("{stretch_cm}"),
        );
        assert_ne!(
            r.status,
            Status::Correct,
            "accepted without the earlier answer"
        );
        let mut h = History::new();
        h.push("max_R", &format!("{theirs} m"));
        let r = check(&ws, seed, "max_stretch", &h, &format!("{stretch_cm}"));
        assert_eq!(r.status, Status::Correct, "{}", r.message);
        assert_eq!(r.carried_forward.as_deref(), Some("max_R"));
        assert!(r.message.contains("carried forward"), "{}", r.message);
        // A question without carry_forward does not accept it.
        let mut h = History::new();
        h.push("max_speed", "1 m/s");
        let r = check(&ws, seed, "slack_t", &h, "1");
        assert!(r.carried_forward.is_none());
    }
}

#[test]
fn choice_text_and_plot_questions() {
    let ws = sheet("spring-throw");
    for seed in 0..10 {
        let key = ws.key(seed).unwrap();
        // The computed choice is the mass that hits first in a run made here.
        let sets: Vec<String> = key
            .given
            .iter()
            .map(|g| format!("{}={:?}", g.param, g.si))
            .collect();
        let p = params_from_text(&*ws.activity, sets.iter().map(String::as_str)).unwrap();
        let hit = ws
            .activity
            .run(&p, &Numerics::default())
            .unwrap()
            .number("hit_mass")
            .unwrap();
        let (right, wrong) = if hit == 1.0 {
            ("a", "mass 2")
        } else {
            ("b", "mass 1")
        };
        assert_eq!(
            check(&ws, seed, "hit_mass", &History::new(), right).status,
            Status::Correct
        );
        assert_eq!(
            check(&ws, seed, "hit_mass", &History::new(), wrong).status,
            Status::Wrong
        );
        assert_eq!(
            check(&ws, seed, "hit_mass", &History::new(), "z").status,
            Status::Invalid
        );
    }
    let r = check(
        &ws,
        0,
        "com",
        &History::new(),
        "a parabola, since only gravity acts",
    );
    assert_eq!(
        (r.status, r.counted, r.credit),
        (Status::Recorded, false, 0.0)
    );
    let r = check(&ws, 0, "plot_energy", &History::new(), "energy");
    assert_eq!(r.status, Status::Correct);
    let r = check(
        &ws,
        0,
        "plot_energy",
        &History::new(),
        "Kinetic, potential and total energy",
    );
    assert_eq!(r.status, Status::Correct);
    let r = check(&ws, 0, "plot_energy", &History::new(), "angular_momentum");
    assert_eq!((r.status, r.counted), (Status::Wrong, true));
    let r = check(&ws, 0, "plot_energy", &History::new(), "a nice plot");
    assert_eq!((r.status, r.counted), (Status::Invalid, false));
    assert!(r.message.contains("trajectories"), "{}", r.message);
}

#[test]
fn bad_files_name_their_field() {
    let head = "[worksheet]\nid = \"x\"\nactivity = \"elastic-pendulum\"\n";
    let q = "[[questions]]\nid = \"v\"\ntext = \"?\"\nvalue = \"max_speed\"\nunit = \"m/s\"\n";
    let cases = [
        (
            format!("{head}{q}rtol = -0.01\n"),
            "questions[0].rtol (question \"v\"): must be positive",
        ),
        (format!("{head}{q}rtoll = 0.1\n"), "unknown field `rtoll`"),
        (format!("{head}{q}attempts = 0\n"), "questions[0].attempts"),
        (
            format!("{head}{q}attempts = 2\ncredit = [1, 0.5, 0.2]\n"),
            "questions[0].credit",
        ),
        (
            format!("{head}{q}credit = [0.5, 1, 0.2]\n"),
            "must not rise",
        ),
        (
            format!("{head}[variant.m]\nrange = [-1, 1]\nstep = 0.1\n"),
            "variant.m: the low end",
        ),
        (
            format!("{head}[variant.kk]\nrange = [1, 2]\nstep = 0.1\n"),
            "variant.kk: unknown parameter; did you mean 'k'?",
        ),
        (
            format!("{head}[variant.m]\nrange = [1, 2]\n"),
            "variant.m: a range needs step",
        ),
        (
            format!("{head}[variant.m]\nrange = [1, 2]\nstep = 0.1\nunit = \"m\"\n"),
            "variant.m.unit",
        ),
        (
            "[worksheet]\nid = \"x\"\nactivity = \"elastic-pendulm\"\n".to_string(),
            "did you mean 'elastic-pendulum'",
        ),
        (
            format!(
                "{head}[[questions]]\nid = \"v\"\ntext = \"?\"\nvalue = \"max_sped\"\nunit = \"m/s\"\n"
            ),
            "did you mean 'max_speed'",
        ),
        (
            format!(
                "{head}[[questions]]\nid = \"v\"\ntext = \"?\"\nvalue = \"max_speed\"\nunit = \"m\"\n"
            ),
            "questions[0].unit",
        ),
        (format!("{head}{q}method = \"euler\"\n"), "questions[0].dt"),
        (
            format!("{head}{q}choices = [\"a\", \"b\"]\n"),
            "a numeric question has no choices",
        ),
        (format!("{head}{q}{q}"), "another question has this id"),
        (
            format!(
                "{head}[[questions]]\nid = \"p\"\ntype = \"plot\"\ntext = \"?\"\nplot = \"R_thta\"\n"
            ),
            "its plots are",
        ),
        (
            format!(
                "{head}[[questions]]\nid = \"t\"\ntext = \"{{mass}}\"\nvalue = \"max_R\"\nunit = \"m\"\n"
            ),
            "questions[0].text",
        ),
        (
            format!("{head}{q}carry_forward = {{ max_speed = \"nope\" }}\n"),
            "no earlier question",
        ),
        (format!("{head}{}", "x".repeat(300_000)), "at most"),
        ("[worksheet\n".to_string(), "toml: line 1"),
    ];
    for (text, expected) in cases {
        let e = Worksheet::load(&text).unwrap_err().to_string();
        assert!(e.contains(expected), "expected '{expected}' in '{e}'");
    }
    let many = format!(
        "{head}{}",
        (0..101)
            .map(|i| q.replace("\"v\"", &format!("\"v{i}\"")))
            .collect::<String>()
    );
    assert!(
        Worksheet::load(&many)
            .unwrap_err()
            .to_string()
            .contains("at most 100 questions")
    );
}

#[test]
fn the_printed_sheet_has_its_key_on_a_separate_page() {
    let ws = sheet("ballistic-pendulum");
    let key = ws.key(4).unwrap();
    let html = dynlab_worksheet::print_html(&ws, &key);
    let (sheet_part, key_part) = html.split_at(html.find("<section class=\"key\">").unwrap());
    assert!(html.contains("page-break-before:always"));
    // The team's numbers are on the sheet, the key's numbers only after the break.
    for g in &key.given {
        assert!(sheet_part.contains(&g.text), "{}", g.text);
    }
    let v = key.answer("v_bullet").unwrap().answer.text();
    assert!(!sheet_part.contains(&v));
    assert!(key_part.contains(&v));
}
