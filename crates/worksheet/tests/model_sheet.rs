//! A worksheet on a model file written into it (`model = """…"""`): its key against the
//! exact solution of the model, answers checked, and refusals that name the field.

use dynlab_worksheet::{History, KeyAnswer, Status, Worksheet, check_answer};

/// A mass on a spring released from x0 = 0.1 m: the largest speed is x0·√(k/m), reached
/// a quarter period after release (well inside t_end).
const SHEET: &str = r#"
[worksheet]
id = "spring-model"
title = "A spring you typed"
model = """
[model]
id = "spring"
t_end = "3 s"
[params]
k = "20 N/m"
m = "0.5 kg"
[state]
x = "0.1 m"
xdot = "0 m/s"
[equations]
"x''" = "-k/m*x"
[results]
max = ["xdot"]
"""

[variant.k]
range = [10, 40]
step = 1
unit = "N/m"

[[questions]]
id = "vmax"
text = "The largest speed of your spring (k = {k})?"
value = "max_xdot"
unit = "m/s"
"#;

#[test]
fn a_worksheet_on_a_model_file_has_the_exact_key() {
    let ws = Worksheet::load(SHEET).expect("the worksheet loads");
    assert_eq!(ws.activity.id(), "spring");
    assert!(ws.activity.model_text().is_some_and(|t| t.contains("x''")));
    for seed in [1_u64, 2, 3, 77, 1234] {
        let key = ws.key(seed).expect("a key");
        let k = key
            .variant()
            .given
            .iter()
            .find(|g| g.param == "k")
            .expect("k drawn")
            .si;
        assert!((10.0..=40.0).contains(&k), "{k}");
        let exact = 0.1 * (k / 0.5_f64).sqrt();
        let KeyAnswer::Numeric { si, text, .. } = &key.answer("vmax").expect("q").answer else {
            panic!("not numeric");
        };
        assert!(
            (si - exact).abs() <= 1e-8 * exact,
            "seed {seed}: {si} vs {exact}"
        );
        let right = check_answer(&ws, &key, "vmax", &History::new(), text).expect("checks");
        assert_eq!(right.status, Status::Correct, "{text}: {right:?}");
        let in_cm = format!("{} cm/s", exact * 100.0);
        let cm = check_answer(&ws, &key, "vmax", &History::new(), &in_cm).expect("checks");
        assert_eq!(cm.status, Status::Correct, "{in_cm}: {cm:?}");
        let wrong = check_answer(&ws, &key, "vmax", &History::new(), "0.1 m/s").expect("checks");
        assert_eq!(wrong.status, Status::Wrong, "{wrong:?}");
    }
}

#[test]
fn a_model_worksheet_names_what_is_wrong() {
    let both = SHEET.replace(
        "title = \"A spring you typed\"",
        "activity = \"pendulum-g\"",
    );
    let e = Worksheet::load(&both)
        .expect_err("both refused")
        .to_string();
    assert!(
        e.contains("worksheet.model") && e.contains("not both"),
        "{e}"
    );

    let broken = SHEET.replace("\"x''\" = \"-k/m*x\"", "\"x''\" = \"-k/m*\"");
    let e = Worksheet::load(&broken)
        .expect_err("a broken model")
        .to_string();
    assert!(e.starts_with("worksheet.model"), "{e}");

    let wrong_dim = SHEET.replace("\"-k/m*x\"", "\"-k*x\"");
    let e = Worksheet::load(&wrong_dim)
        .expect_err("a term in N")
        .to_string();
    assert!(e.contains("worksheet.model") && e.contains("-k*x"), "{e}");

    let neither = SHEET.replace("model = \"\"\"", "notes = \"\"\"");
    let e = Worksheet::load(&neither)
        .expect_err("no activity")
        .to_string();
    assert!(
        e.contains("toml") || e.contains("worksheet.activity"),
        "{e}"
    );

    let unknown_result = SHEET.replace("value = \"max_xdot\"", "value = \"max_x\"");
    let e = Worksheet::load(&unknown_result)
        .expect_err("no such result")
        .to_string();
    assert!(e.contains("max_x"), "{e}");
}
