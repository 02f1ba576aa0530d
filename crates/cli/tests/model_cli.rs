//! `dynlab solve FILE` end to end: the real binary on the example models and on broken
//! files written here.

use std::path::{Path, PathBuf};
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

fn example(name: &str) -> String {
    format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"))
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dynlab-model-cli-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", stderr(o));
    serde_json::from_str(&stdout(o)).unwrap()
}

#[test]
fn solve_gives_the_builtin_elastic_pendulum_answers() {
    for sets in [
        vec![],
        vec![
            "--set",
            "k=12 N/m",
            "--set",
            "m=300g",
            "--set",
            "theta0=10deg",
        ],
    ] {
        let mut typed = vec!["solve", &example("elastic-pendulum.toml")[..], "--json"]
            .into_iter()
            .map(String::from)
            .collect::<Vec<_>>();
        typed.extend(sets.iter().map(|s| s.to_string()));
        let typed: Vec<&str> = typed.iter().map(String::as_str).collect();
        let mut builtin = vec!["run", "elastic-pendulum", "--json"];
        builtin.extend(&sets);
        let (a, b) = (json(&dynlab(&typed)), json(&dynlab(&builtin)));
        assert_eq!(a["activity"], "elastic-pendulum-typed");
        for key in [
            "max_speed",
            "t_max_speed",
            "max_R",
            "t_max_R",
            "slack_t",
            "slack_theta",
        ] {
            let (x, y) = (
                a["results"][key].as_f64().unwrap(),
                b["results"][key].as_f64().unwrap(),
            );
            assert!(
                (x - y).abs() <= 1e-9 * y.abs(),
                "{key}: {x} vs {y} ({sets:?})"
            );
        }
        assert_eq!(a["params"]["k"], b["params"]["k"]);
    }
}

#[test]
fn solve_writes_csv_plots_workbook_and_animation() {
    let dir = scratch("outputs");
    let csv = dir.join("dp.csv");
    let gif = dir.join("dp.gif");
    let xlsx = dir.join("dp.xlsx");
    let plots = dir.join("plots");
    let o = dynlab(&[
        "solve",
        &example("double-pendulum.toml"),
        "--samples",
        "120",
        "--csv",
        csv.to_str().unwrap(),
        "--plot",
        plots.to_str().unwrap(),
        "--xlsx",
        xlsx.to_str().unwrap(),
        "--animate",
        gif.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // CSV: a header with units, 120 rows, and the energy column constant.
    let mut r = csv::Reader::from_path(&csv).unwrap();
    let header: Vec<String> = r.headers().unwrap().iter().map(String::from).collect();
    assert_eq!(&header[..3], ["t [s]", "theta1 [rad]", "theta2 [rad]"]);
    let e_col = header.iter().position(|h| h == "E [J]").unwrap();
    let e: Vec<f64> = r
        .records()
        .map(|rec| rec.unwrap()[e_col].parse().unwrap())
        .collect();
    assert_eq!(e.len(), 120);
    assert!(e.iter().all(|v| (v - e[0]).abs() < 1e-8), "energy drifts");
    // Plots: every [[plots]] entry as SVG (parsed) and PNG (signature).
    for id in ["trajectory", "angles", "energy"] {
        let svg = std::fs::read_to_string(plots.join(format!("{id}.svg"))).unwrap();
        roxmltree::Document::parse(&svg).unwrap();
        let png = std::fs::read(plots.join(format!("{id}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
    }
    // The GIF decodes to frames of the scene.
    let decoder = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&gif).unwrap())
        .unwrap();
    let frames = decoder.into_iter().count();
    assert!(frames > 50, "{frames} frames");
    // The workbook opens and names the model's results.
    use calamine::{Reader, Xlsx, open_workbook};
    let mut wb: Xlsx<_> = open_workbook(&xlsx).unwrap();
    let names = wb.sheet_names();
    let first = wb.worksheet_range(&names[0]).unwrap();
    let cells: Vec<String> = first.cells().map(|(_, _, c)| c.to_string()).collect();
    assert!(cells.iter().any(|c| c == "max_theta2dot"), "{cells:?}");
}

#[test]
fn several_initial_conditions_are_several_runs() {
    let o = dynlab(&[
        "solve",
        &example("damped-oscillator.toml"),
        "--json",
        "--ic",
        "x0=0.1",
        "--ic",
        "x0=0.2",
    ]);
    let v = json(&o);
    let runs = v.as_array().unwrap();
    assert_eq!(runs.len(), 2);
    // Linear: twice the release, twice the deepest point.
    let m1 = runs[0]["results"]["min_x"].as_f64().unwrap();
    let m2 = runs[1]["results"]["min_x"].as_f64().unwrap();
    assert!((m2 - 2.0 * m1).abs() < 1e-12, "{m1} {m2}");
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p.to_str().unwrap().to_string()
}

#[test]
fn a_broken_file_is_refused_with_its_line_column_and_a_suggestion() {
    let dir = scratch("broken");
    let text = std::fs::read_to_string(example("elastic-pendulum.toml"))
        .unwrap()
        .replace("2*Rdot*thetadot)/R", "2*Rdot*thetadott)/R");
    let path = write(&dir, "bad.toml", &text);
    let o = dynlab(&["solve", &path]);
    assert_eq!(o.status.code(), Some(2));
    let line = text.lines().position(|l| l.contains("thetadott")).unwrap() + 1;
    let column = text
        .lines()
        .nth(line - 1)
        .unwrap()
        .find("thetadott")
        .unwrap()
        + 1;
    let err = stderr(&o);
    assert!(err.contains(&format!("bad.toml:{line}:{column}:")), "{err}");
    assert!(err.contains("did you mean thetadot?"), "{err}");
    assert!(err.contains("^^^^^^^^^"), "{err}");

    let o = dynlab(&["solve", &dir.join("missing.toml").to_string_lossy()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("cannot read the model file"));

    let o = dynlab(&["solve", &example("damped-oscillator.toml"), "--set", "kk=3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("did you mean 'k'?"), "{}", stderr(&o));
}

#[test]
fn division_by_zero_at_run_time_is_an_error_naming_t() {
    let dir = scratch("divide");
    let path = write(
        &dir,
        "divide.toml",
        "[model]\nid = \"divide\"\n[state]\nx = 1\ny = 0\n[equations]\n\"x'\" = \"-1\"\n\"y'\" = \"1/x\"\n",
    );
    let o = dynlab(&[
        "solve", &path, "--method", "euler", "--dt", "0.25", "--json",
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stdout(&o));
    assert!(stdout(&o).is_empty(), "no numbers printed: {}", stdout(&o));
    let err = stderr(&o);
    assert!(
        err.contains("y'") && err.contains("t = 1.000000 s"),
        "{err}"
    );
    assert!(
        err.contains("division by zero") && err.contains("line 8, column 9"),
        "{err}"
    );
}

#[test]
fn show_prints_the_model() {
    let o = dynlab(&["solve", &example("elastic-pendulum.toml"), "--show"]);
    assert!(o.status.success());
    let s = stdout(&o);
    assert!(
        s.contains("R'' = R*thetadot^2 + g*sin(theta) - k/m*(R - L0)"),
        "{s}"
    );
    assert!(
        s.contains("R0") && s.contains("0.75 m") && s.contains("slack_theta"),
        "{s}"
    );
}

#[test]
fn a_lagrangian_model_shows_its_derived_equations_and_latex() {
    let file = example("double-pendulum-lagrange.toml");
    let o = dynlab(&["solve", &file, "--show"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("derived by Lagrange's equations"), "{text}");
    assert!(
        text.contains("L2^2*m2*theta2'' = L1*L2*m2*theta1dot^2*sin(theta1 - theta2)"),
        "{text}"
    );
    let o = dynlab(&["solve", &file, "--latex"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let tex = stdout(&o);
    // M q'' = f, then the accelerations solved for.
    assert_eq!(tex.lines().count(), 4, "{tex}");
    assert!(tex.contains(r"L_{2}^{2} m_{2} \ddot{\theta}_{2}"), "{tex}");
    assert!(
        tex.lines()
            .nth(2)
            .unwrap()
            .starts_with(r"\ddot{\theta}_{1} = \frac{"),
        "{tex}"
    );
    // Typed models print their own equations.
    let o = dynlab(&["solve", &example("elastic-pendulum.toml"), "--latex"]);
    assert!(
        stdout(&o).contains(r"\ddot{R} = R \dot{\theta}^{2}"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn check_says_agree_or_names_the_wrong_equation() {
    // The typed double pendulum against the one derived from its energies.
    let o = dynlab(&[
        "check",
        &example("double-pendulum.toml"),
        "--against",
        &example("double-pendulum-lagrange.toml"),
    ]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("agree: your equations are the reference's."));
    // A student's slip: 2*m1 written as m1 in the denominator.
    let dir = scratch("check");
    let wrong = dir.join("wrong.toml");
    let text = std::fs::read_to_string(example("double-pendulum.toml")).unwrap();
    let slipped = text.replace("den = \"2*m1 + m2", "den = \"m1 + m2");
    assert_ne!(slipped, text);
    std::fs::write(&wrong, slipped).unwrap();
    let o = dynlab(&[
        "check",
        wrong.to_str().unwrap(),
        "--against",
        &example("double-pendulum-lagrange.toml"),
        "--json",
    ]);
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    let r: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(r["agree"], false);
    let bad: Vec<&str> = r["equations"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|e| e["agrees"] == false)
        .map(|e| e["equation"].as_str().unwrap())
        .collect();
    assert_eq!(bad, ["theta1''", "theta2''"]);
    // Bad input exits 2 and says what is wrong.
    let o = dynlab(&[
        "check",
        wrong.to_str().unwrap(),
        "--against",
        "no-such-thing",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--against no-such-thing"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn compare_and_sweep_take_a_model_file() {
    // compare: the observed orders on a typed model are the methods' own.
    let o = dynlab(&[
        "compare",
        &example("damped-oscillator.toml"),
        "--methods",
        "euler,heun",
        "--json",
    ]);
    let v = json(&o);
    let orders = &v["orders"];
    let euler = orders["euler"].as_f64().unwrap_or(f64::NAN);
    let heun = orders["heun"].as_f64().unwrap_or(f64::NAN);
    assert!((euler - 1.0).abs() < 0.15, "{orders}");
    assert!((heun - 2.0).abs() < 0.15, "{orders}");
    // sweep: a model parameter over a grid; the final energy of a pendulum released from
    // rest at angle θ0 is that of its start, −m g L cos θ0 (energy is conserved).
    let dir = scratch("sweep-model");
    let csv = dir.join("sweep.csv");
    let o = dynlab(&[
        "sweep",
        &example("double-pendulum-lagrange.toml"),
        "--vary",
        "theta2_0=0deg..30deg:4",
        "--result",
        "final_E",
        "--set",
        "t_end=1",
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&csv).unwrap();
    let rows: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|c| c.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    assert_eq!(rows.len(), 4, "{text}");
    let header: Vec<&str> = text.lines().next().unwrap().split(',').collect();
    let e = header
        .iter()
        .position(|h| h.starts_with("final_E"))
        .unwrap();
    for r in &rows {
        let theta2 = r[0];
        let theta1 = 120f64.to_radians();
        // m1 = m2 = 1 kg, L1 = L2 = 1 m: V = −g(2 cos θ1 + cos θ2).
        let start = -9.81 * (2.0 * theta1.cos() + theta2.cos());
        assert!(
            (r[e] - start).abs() < 1e-8,
            "θ2(0) = {theta2}: {} vs {start}",
            r[e]
        );
    }
}

#[test]
fn show_model_prints_each_activity_as_a_file_that_solves_like_the_activity() {
    let dir = scratch("show-model");
    for id in [
        "elastic-pendulum",
        "whirling-mass",
        "spring-throw",
        "pendulum-g",
        "stacked-balls",
        "ballistic-pendulum",
        "slider-crank",
    ] {
        let o = dynlab(&["show", id, "--model"]);
        assert!(o.status.success(), "{id}: {}", stderr(&o));
        // What is printed is the file in the repository, byte for byte.
        let file = std::fs::read_to_string(example(&format!("activities/{id}.toml"))).unwrap();
        assert_eq!(stdout(&o), file, "{id}");
        let path = dir.join(format!("{id}.toml"));
        std::fs::write(&path, stdout(&o)).unwrap();
        let o = dynlab(&["solve", path.to_str().unwrap(), "--json"]);
        assert!(o.status.success(), "{id}: {}", stderr(&o));
        let json: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        assert_eq!(json["activity"], id, "{json}");
    }
    // The elastic pendulum's answers through the printed file are the activity's.
    let typed: serde_json::Value = serde_json::from_slice(
        &dynlab(&[
            "solve",
            dir.join("elastic-pendulum.toml").to_str().unwrap(),
            "--json",
        ])
        .stdout,
    )
    .unwrap();
    let builtin: serde_json::Value =
        serde_json::from_slice(&dynlab(&["run", "elastic-pendulum", "--json"]).stdout).unwrap();
    for key in ["max_speed", "t_max_R", "slack_theta"] {
        let (a, b) = (
            typed["results"][key].as_f64().unwrap(),
            builtin["results"][key].as_f64().unwrap(),
        );
        assert!((a - b).abs() <= 1e-9 * b.abs(), "{key}: {a} vs {b}");
    }
    let o = dynlab(&["show", "no-such", "--model"]);
    assert_eq!(o.status.code(), Some(2));
}

#[test]
fn check_against_a_built_in_activity() {
    // A student's spring throw, written from the free-body diagrams without outputs.
    let mine = r#"
[model]
id = "my-throw"
[params]
m1 = "1 kg"
m2 = "0.5 kg"
k = "500 N/m"
L0 = "0.5 m"
g = "9.81 m/s^2"
[state]
x1 = "0 m"
y1 = "2 m"
x2 = "0.5 m"
y2 = "2 m"
x1dot = "8 m/s"
y1dot = "8 m/s"
x2dot = "8 m/s"
y2dot = "14 m/s"
[equations]
"x1''" = "k*(1 - L0/sqrt((x2-x1)^2 + (y2-y1)^2))*(x2 - x1)/m1"
"y1''" = "k*(1 - L0/sqrt((x2-x1)^2 + (y2-y1)^2))*(y2 - y1)/m1 - g"
"x2''" = "-k*(1 - L0/sqrt((x2-x1)^2 + (y2-y1)^2))*(x2 - x1)/m2"
"y2''" = "-k*(1 - L0/sqrt((x2-x1)^2 + (y2-y1)^2))*(y2 - y1)/m2 - g"
"#;
    let dir = scratch("check-activity");
    let file = dir.join("mine.toml");
    std::fs::write(&file, mine).unwrap();
    let o = dynlab(&["check", file.to_str().unwrap(), "--against", "spring-throw"]);
    assert!(o.status.success(), "{}{}", stdout(&o), stderr(&o));
    assert!(stdout(&o).contains("against spring-throw (the activity's equations)"));
    // m2 where m1 belongs in the first equation: caught, and named.
    let slip = mine.replacen("(x2 - x1)/m1", "(x2 - x1)/m2", 1);
    std::fs::write(&file, slip).unwrap();
    let o = dynlab(&["check", file.to_str().unwrap(), "--against", "spring-throw"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stdout(&o).contains("disagree: x1'' is off"),
        "{}",
        stdout(&o)
    );
}

/// Issue 19, item 3: the derived accelerations, solved and factored, and evaluated at a
/// state a student picks.
#[test]
fn show_solves_the_accelerations_and_at_evaluates_them() {
    let path = example("double-pendulum-lagrange.toml");
    let o = dynlab(&["solve", &path, "--show"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let shown = stdout(&o);
    assert!(
        shown.contains("solved for the accelerations:\n  theta1'' = "),
        "{shown}"
    );

    // The accelerations at a state, against the same pendulum's equations typed out by
    // hand (models/double-pendulum.toml), at the same state and parameters.
    let (t1, t2, w1, w2) = (0.7_f64, -0.4_f64, 1.3_f64, -0.6_f64);
    let at = format!("theta1={t1},theta2={t2},theta1dot={w1},theta2dot={w2}");
    let o = dynlab(&["solve", &path, "--at", &at, "--set", "m1=2kg", "--json"]);
    let rates = json(&o);
    let o2 = dynlab(&[
        "solve",
        &example("double-pendulum.toml"),
        "--at",
        &at,
        "--set",
        "m1=2kg",
        "--json",
    ]);
    let typed_rates = json(&o2);
    for q in ["theta1''", "theta2''"] {
        let (a, b) = (
            rates[q]["value"].as_f64().unwrap(),
            typed_rates[q]["value"].as_f64().unwrap(),
        );
        assert!((a - b).abs() < 1e-12 * (1.0 + b.abs()), "{q}: {a} vs {b}");
        assert_eq!(rates[q]["unit"], "rad/s²");
    }
    assert!((rates["theta1'"]["value"].as_f64().unwrap() - w1).abs() < 1e-15);

    // Mistakes name the state.
    let o = dynlab(&["solve", &path, "--at", "theta1dott=1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("unknown state 'theta1dott'; did you mean theta1dot?"),
        "{}",
        stderr(&o)
    );
    let o = dynlab(&["solve", &path, "--at", "theta1=3 m"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        stderr(&o).contains("--at theta1: expects an angle; '3 m' is a length"),
        "{}",
        stderr(&o)
    );
}
