//! Bad input: every refusal names the line and column of the file (found here by
//! searching the text for the offending token, independently of the parser), says what
//! was expected, and suggests the name meant.

use dynlab_activities::{Activity, Numerics};
use dynlab_core::Method;
use dynlab_model::{Model, ModelActivity, ModelError};

const BASE: &str = r#"[model]
id = "pendulum"
t_end = "2 s"

[params]
m = "0.25 kg"
k = "10 N/m"
L0 = "0.5 m"
g = "9.81 m/s^2"

[state]
R = "0.75 m"
theta = "0 rad"
Rdot = "0 m/s"
thetadot = "0 rad/s"

[equations]
"R''" = "R*thetadot^2 + g*sin(theta) - k/m*(R - L0)"
"theta''" = "(g*cos(theta) - 2*Rdot*thetadot)/R"
"#;

/// Line and column (1-based) of the first occurrence of `needle` in `text`.
fn position(text: &str, needle: &str) -> (usize, usize) {
    let at = text
        .find(needle)
        .unwrap_or_else(|| panic!("{needle} not in the text"));
    let line = text[..at].matches('\n').count() + 1;
    let line_start = text[..at].rfind('\n').map_or(0, |i| i + 1);
    (line, text[line_start..at].chars().count() + 1)
}

fn refuse(text: &str) -> ModelError {
    match Model::parse(text) {
        Ok(_) => panic!("accepted:\n{text}"),
        Err(e) => e,
    }
}

fn expect(text: &str, at: &str, words: &[&str]) {
    let e = refuse(text);
    assert_eq!(
        (e.line, e.column),
        position(text, at),
        "{}",
        e.render("m.toml")
    );
    for w in words {
        assert!(e.message.contains(w), "'{w}' missing from: {}", e.message);
    }
}

#[test]
fn the_base_model_is_accepted() {
    Model::parse(BASE).unwrap();
}

#[test]
fn a_syntax_error_points_into_the_equation_and_says_what_was_expected() {
    let text = BASE.replace("g*sin(theta) - k/m", "g*sin(theta - k/m");
    // The '(' of sin( is never closed: the parser reaches the end of the expression.
    let e = refuse(&text);
    let (line, _) = position(&text, "\"R''\"");
    assert_eq!(e.line, line);
    let end_col = position(&text, "L0)\"\n").1 + 3;
    assert_eq!(e.column, end_col, "{}", e.render("m.toml"));
    assert!(e.message.contains("expected ')'"), "{}", e.message);

    let text = BASE.replace("2*Rdot*thetadot", "2 Rdot*thetadot");
    expect(
        &text,
        "Rdot*thetadot)/R",
        &["expected an operator", "write 2*x"],
    );

    let text = BASE.replace("g*cos(theta)", "g*cos(theta) +* 1");
    expect(&text, "* 1", &["expected a number, a name or '('"]);
}

#[test]
fn an_unknown_name_gets_a_suggestion() {
    let text = BASE.replace("2*Rdot*thetadot", "2*Rdot*thetadott");
    expect(
        &text,
        "thetadott",
        &["unknown name 'thetadott'", "did you mean thetadot?"],
    );
    let text = BASE.replace("k/m*(R - L0)", "k/m*(R - L_0)");
    expect(&text, "L_0", &["did you mean L0?"]);
    let text = BASE.replace("g*sin(theta)", "g*sine(theta)");
    expect(
        &text,
        "sine",
        &["unknown function 'sine'", "did you mean sin?"],
    );
}

#[test]
fn an_equation_for_a_missing_state_is_refused() {
    let text = BASE.replace("\"theta''\"", "\"thet''\"");
    expect(
        &text,
        "\"thet''\"",
        &["no state thet", "did you mean theta?"],
    );
}

#[test]
fn a_state_without_an_equation_is_refused() {
    let text = BASE.replace(
        "thetadot = \"0 rad/s\"",
        "thetadot = \"0 rad/s\"\nphi = \"0 rad\"",
    );
    expect(
        &text,
        "\"0 rad\"\n\n",
        &["state phi has no equation", "\"phi'\""],
    );
}

#[test]
fn a_second_order_equation_without_its_velocity_starts_from_rest() {
    // Issue 19, item 8: as in [lagrangian], Rdot defaults to 0 in R's unit per second.
    let text = BASE.replace("Rdot = \"0 m/s\"\n", "");
    assert_ne!(text, BASE);
    let m = dynlab_model::Model::parse(&text).unwrap_or_else(|e| panic!("{}", e.render("m")));
    let rdot = m
        .states
        .iter()
        .find(|s| s.name == "Rdot")
        .expect("Rdot made");
    assert_eq!(rdot.unit, "m/s");
    let values = m.default_values();
    let y0 = m.initial_state(&values).unwrap();
    let i = m.states.iter().position(|s| s.name == "Rdot").unwrap();
    assert_eq!(y0[i], 0.0);
}

#[test]
fn a_velocity_name_as_a_left_side_gets_the_primes_hint() {
    let text = BASE.replace("\"theta''\" =", "\"thetaddot\" =");
    expect(
        &text,
        "\"thetaddot\"",
        &["for the acceleration of theta write \"theta''\""],
    );
    let text = BASE.replace("\"theta''\" =", "\"thetadot\" =");
    expect(
        &text,
        "\"thetadot\"",
        &["for the rate of theta write \"theta'\""],
    );
}

#[test]
fn two_equations_for_one_state_are_refused() {
    let text = format!("{BASE}\"Rdot'\" = \"0\"\n");
    expect(&text, "\"Rdot'\"", &["both give the derivative of Rdot"]);
}

#[test]
fn toml_mistakes_are_located_with_a_hint() {
    // The left side of an equation must be quoted in TOML.
    let text = BASE.replace("\"R''\" =", "R'' =");
    let e = refuse(&text);
    assert_eq!(e.line, position(&text, "R'' =").0, "{}", e.render("m.toml"));
    assert!(e.message.contains("double quotes"), "{}", e.message);
    // A misspelt section field.
    let text = BASE.replace("t_end = ", "tend = ");
    let e = refuse(&text);
    assert_eq!(e.line, position(&text, "tend").0);
}

#[test]
fn a_parameter_with_an_unknown_unit_is_refused() {
    let text = BASE.replace("\"10 N/m\"", "\"10 N/mm2\"");
    expect(
        &text,
        "\"10 N/mm2\"",
        &["params.k", "not a number with a unit"],
    );
}

#[test]
fn outputs_defined_in_a_circle_are_refused() {
    let text = format!("{BASE}\n[outputs]\na = \"b + 1\"\nb = \"2*a\"\n");
    expect(&text, "b + 1", &["a → b"]);
}

#[test]
fn plots_and_results_name_existing_quantities() {
    let text = format!("{BASE}\n[results]\nmax = [\"Rdott\"]\n");
    expect(
        &text,
        "\"Rdott\"",
        &["unknown quantity 'Rdott'", "did you mean Rdot?"],
    );
    let text = format!("{BASE}\n[[plots]]\nx = \"t\"\ny = [\"R\", \"thta\"]\n");
    expect(&text, "thta", &["did you mean theta?"]);
}

#[test]
fn an_event_with_a_bad_action_is_refused() {
    let text = format!(
        "{BASE}\n[[events]]\nname = \"slack\"\nwhen = \"R - L0 falling\"\naction = \"halt\"\n"
    );
    expect(&text, "\"halt\"", &["record or stop"]);
}

const DIVIDES: &str = r#"[model]
id = "divides"
t_end = "2 s"

[state]
x = 1
y = 0

[equations]
"x'" = "-1"
"y'" = "1/x"
"#;

#[test]
fn division_by_zero_at_run_time_names_t_and_the_equation() {
    // Euler with dt = 0.25 s reaches x = 1 − 4·0.25 = 0 exactly at t = 1 s.
    let a = ModelActivity::load(DIVIDES).unwrap();
    let n = Numerics {
        method: Method::Euler,
        dt: Some(0.25),
        ..Numerics::default()
    };
    let e = a.run(&a.defaults(), &n).unwrap_err();
    let m = e.to_string();
    assert_eq!(e.field(), Some("y'"), "{m}");
    assert!(m.contains("t = 1.000000 s"), "{m}");
    assert!(m.contains("division by zero"), "{m}");
    let (line, column) = position(DIVIDES, "1/x");
    assert!(m.contains(&format!("line {line}, column {column}")), "{m}");
    assert!(m.contains("x = 0.000000"), "{m}");
}

#[test]
fn square_root_of_a_negative_number_at_run_time_is_an_error_not_nan() {
    let text = DIVIDES.replace("1/x", "sqrt(x)");
    let a = ModelActivity::load(&text).unwrap();
    let n = Numerics {
        method: Method::Euler,
        dt: Some(0.25),
        ..Numerics::default()
    };
    let m = a.run(&a.defaults(), &n).unwrap_err().to_string();
    assert!(m.contains("square root of a negative number"), "{m}");
    assert!(m.contains("t = 1.250000 s"), "{m}");
    // Adaptive methods too: no NaN ever reaches the results.
    let m = a
        .run(&a.defaults(), &Numerics::default())
        .unwrap_err()
        .to_string();
    assert!(m.contains("square root of a negative number"), "{m}");
}

#[test]
fn a_non_finite_output_is_an_error_naming_the_output() {
    let text = format!("{DIVIDES}\n[outputs]\nr = \"ln(x + 0.5)\"\n").replace("\"1/x\"", "\"1\"");
    let a = ModelActivity::load(&text).unwrap();
    let e = a.run(&a.defaults(), &Numerics::default()).unwrap_err();
    assert_eq!(e.field(), Some("r"));
    assert!(e.to_string().contains("logarithm"), "{e}");
}
