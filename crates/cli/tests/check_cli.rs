//! `dynlab check` end to end on the mistakes of issue 19: sign-dependent slips refused
//! with the state named (exit 1), the right sets accepted (exit 0), implicit equations
//! checked like explicit ones.

use std::path::PathBuf;
use std::process::{Command, Output};

fn dynlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .output()
        .expect("runs")
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The model crate's test fixtures (the library tests use the same files).
fn fixture(name: &str) -> String {
    format!(
        "{}/../model/tests/fixtures/{name}",
        env!("CARGO_MANIFEST_DIR")
    )
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dynlab-check-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// Writes the fixture `reference` with `from` replaced by `to` and checks it against the
/// fixture; returns the outcome.
fn check_variant(dir: &std::path::Path, reference: &str, from: &str, to: &str) -> Output {
    let text = std::fs::read_to_string(fixture(reference)).unwrap();
    let variant = text.replace(from, to);
    assert_ne!(variant, text, "{from}");
    let file = dir.join(format!("{}.toml", to.len()));
    std::fs::write(&file, variant).unwrap();
    dynlab(&[
        "check",
        file.to_str().unwrap(),
        "--against",
        &fixture(reference),
    ])
}

#[test]
fn sign_dependent_slips_are_refused_with_the_state_on_the_other_side() {
    let dir = scratch("signs");
    for (reference, from, to, off, state) in [
        ("throw-drag.toml", "ydot*abs(ydot)", "ydot^2", "y''", "ydot"),
        ("spring.toml", "-k/m*x", "-k/m*abs(x)", "x''", "x"),
    ] {
        let o = check_variant(&dir, reference, from, to);
        assert_eq!(o.status.code(), Some(1), "{}{}", stdout(&o), stderr(&o));
        let text = stdout(&o);
        assert!(text.contains(&format!("disagree: {off} is off")), "{text}");
        // The state where it differs most has the other sign than at the start.
        let at = text
            .lines()
            .find(|l| l.trim_start().starts_with("t = "))
            .unwrap();
        assert!(at.contains(&format!("{state} = -")), "{text}");
        assert!(stderr(&o).contains("disagrees with"), "{}", stderr(&o));
        // Right however written: accepted.
        let o = check_variant(&dir, reference, from, &format!("({from})"));
        assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
        assert!(stdout(&o).contains("agree: your equations are the reference's."));
    }
}

#[test]
fn psidot_abs_psidot_is_refused_against_the_lagrangian() {
    let dir = scratch("psidot");
    let typed = std::fs::read_to_string(fixture("spherical-pendulum.toml")).unwrap();
    let file = dir.join("mine.toml");
    std::fs::write(&file, &typed).unwrap();
    let against = fixture("spherical-pendulum-lagrange.toml");
    let o = dynlab(&["check", file.to_str().unwrap(), "--against", &against]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    std::fs::write(
        &file,
        typed.replace("cos(theta)*psidot^2", "cos(theta)*psidot*abs(psidot)"),
    )
    .unwrap();
    let o = dynlab(&[
        "check",
        file.to_str().unwrap(),
        "--against",
        &against,
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["agree"], false);
    assert_eq!(r["worst"]["equation"], "theta''");
    let psidot = r["worst"]["state"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s[0] == "psidot")
        .unwrap()[1]
        .as_f64()
        .unwrap();
    assert!(psidot < 0.0, "{r}");
}

#[test]
fn check_help_says_what_may_be_checked() {
    let o = dynlab(&["check", "--help"]);
    let text = stdout(&o);
    assert!(text.contains("[lagrangian]"), "{text}");
    assert!(text.contains("implicit"), "{text}");
    assert!(text.contains("both signs"), "{text}");
}

fn example(name: &str) -> String {
    format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"))
}

#[test]
fn implicit_equations_are_solved_shown_and_checked() {
    let implicit = example("double-pendulum-implicit.toml");
    let lagrange = example("double-pendulum-lagrange.toml");
    let o = dynlab(&["check", &implicit, "--against", &lagrange]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    // The same answers as the typed explicit file (DOP853 at 1e-12 both).
    let answers = |file: &str| -> serde_json::Value {
        let o = dynlab(&["solve", file, "--json"]);
        assert!(o.status.success(), "{}", stderr(&o));
        serde_json::from_str::<serde_json::Value>(&stdout(&o)).unwrap()["results"].clone()
    };
    let (a, b) = (
        answers(&implicit),
        answers(&example("double-pendulum.toml")),
    );
    for key in ["max_theta2dot", "min_y2", "final_E"] {
        let (x, y) = (a[key].as_f64().unwrap(), b[key].as_f64().unwrap());
        assert!((x - y).abs() < 1e-8 * (1.0 + y.abs()), "{key}: {x} vs {y}");
    }
    // Shown as written, in text and LaTeX.
    let o = dynlab(&["solve", &implicit, "--show"]);
    assert!(
        stdout(&o)
            .contains("L1*cos(D)*theta1'' + L2*theta2'' = L1*sin(D)*theta1dot^2 - g*sin(theta2)"),
        "{}",
        stdout(&o)
    );
    let o = dynlab(&["solve", &implicit, "--latex"]);
    assert!(
        stdout(&o).contains(r"L_{2} \ddot{\theta}_{2} = "),
        "{}",
        stdout(&o)
    );
    // A wrong implicit set: refused, both coupled accelerations named.
    let dir = scratch("implicit");
    let wrong = dir.join("wrong.toml");
    let text = std::fs::read_to_string(&implicit).unwrap();
    let slipped = text.replace(
        "\"L1*cos(D)*theta1'' + L2*theta2''\"",
        "\"L1*cos(D)*theta1'' - L2*theta2''\"",
    );
    assert_ne!(slipped, text);
    std::fs::write(&wrong, slipped).unwrap();
    let o = dynlab(&["check", wrong.to_str().unwrap(), "--against", &lagrange]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stdout(&o).contains("theta1''     DISAGREES"),
        "{}",
        stdout(&o)
    );
    assert!(
        stdout(&o).contains("theta2''     DISAGREES"),
        "{}",
        stdout(&o)
    );
    // Not linear in the accelerations: bad input, exit 2, at its place.
    let bad = text.replace("L2*theta2''\"", "L2*theta2''^2\"");
    std::fs::write(&wrong, bad).unwrap();
    let o = dynlab(&["check", wrong.to_str().unwrap(), "--against", &lagrange]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("not linear in the accelerations"),
        "{}",
        stderr(&o)
    );
}
