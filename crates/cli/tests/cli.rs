//! The command line end to end: the real binary, real files.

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

#[test]
fn list_shows_the_activities() {
    let o = dynlab(&["list"]);
    assert!(o.status.success());
    for id in ["elastic-pendulum", "whirling-mass"] {
        assert!(stdout(&o).contains(id), "{}", stdout(&o));
    }
}

#[test]
fn show_prints_the_parameter_table() {
    let o = dynlab(&["show", "elastic-pendulum"]);
    assert!(o.status.success());
    let s = stdout(&o);
    assert!(s.contains("R̈ = R θ̇² + g sin θ − (k/m)(R − L0)"));
    assert!(s.contains("0.25 kg") && s.contains("> 0 kg") && s.contains("max_speed"));
}

#[test]
fn run_json_is_the_contract_object() {
    let o = dynlab(&[
        "run",
        "elastic-pendulum",
        "--json",
        "--set",
        "k=12 N/m",
        "--set",
        "m=300g",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["activity"], "elastic-pendulum");
    assert_eq!(v["method"]["name"], "dop853");
    assert_eq!(v["params"]["k"], 12.0);
    assert!((v["params"]["m"].as_f64().unwrap() - 0.3).abs() < 1e-15);
    for key in [
        "max_speed",
        "t_max_speed",
        "max_R",
        "t_max_R",
        "slack_t",
        "slack_theta",
    ] {
        assert!(
            v["results"][key].is_number(),
            "{key}: {}",
            v["results"][key]
        );
    }
    assert!(v["stats"]["n_rhs"].as_u64().unwrap() > 100);
}

#[test]
fn a_missing_event_is_null_in_json() {
    let o = dynlab(&["run", "whirling-mass", "--json", "--set", "t_end=1"]);
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert!(v["results"]["settle_t"].is_null());
}

#[test]
fn fixed_step_methods_take_dt() {
    let o = dynlab(&[
        "run",
        "elastic-pendulum",
        "--method",
        "heun",
        "--dt",
        "1ms",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["method"]["name"], "heun");
    assert_eq!(v["method"]["dt"], 1e-3);
    assert_eq!(v["stats"]["n_accepted"], 10_000);
}

#[test]
fn csv_has_every_state_variable_with_units() {
    let dir = std::env::temp_dir().join(format!("dynlab-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("pendulum.csv");
    let o = dynlab(&["run", "elastic-pendulum", "--csv", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t [s],R [m],theta [rad],Rdot [m/s],thetadot [rad/s],x [m],y [m],speed [m/s],E [J]"
    );
    let first: Vec<f64> = lines
        .next()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    // At rest with the rod stretched 0.25 m: E = ½ k (R − L0)² = ½ · 10 · 0.25² J.
    assert_eq!(
        first,
        vec![0.0, 0.75, 0.0, 0.0, 0.0, 0.75, -0.0, 0.0, 0.3125]
    );
    assert!(text.lines().count() > 100);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_input_is_refused_naming_the_field() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", "elastic-pendulm"],
            "unknown activity 'elastic-pendulm'. Did you mean 'elastic-pendulum'?",
        ),
        (
            &["run", "elastic-pendulum", "--set", "kk=3"],
            "kk: unknown parameter; did you mean 'k'?",
        ),
        (
            &["run", "elastic-pendulum", "--set", "k=twelve"],
            "k: expects a stiffness",
        ),
        (
            &["run", "elastic-pendulum", "--set", "m=NaN"],
            "m: expects a mass",
        ),
        (
            &["run", "elastic-pendulum", "--set", "m=inf"],
            "m: expects a mass",
        ),
        (
            &["run", "elastic-pendulum", "--set", "t_end=0"],
            "t_end: must be > 0 s, got 0 s",
        ),
        (
            &["run", "elastic-pendulum", "--set", "t_end=-2"],
            "t_end: must be > 0 s",
        ),
        (
            &["run", "elastic-pendulum", "--method", "euler", "--dt", "0"],
            "--dt must be positive",
        ),
        (
            &[
                "run",
                "elastic-pendulum",
                "--method",
                "euler",
                "--dt",
                "-1e-3",
            ],
            "--dt must be positive",
        ),
        (
            &["run", "elastic-pendulum", "--rtol", "0"],
            "--rtol must be a positive finite number",
        ),
        (
            &["run", "elastic-pendulum", "--rtol", "-1"],
            "--rtol must be a positive finite number",
        ),
        (
            &["run", "elastic-pendulum", "--method", "leapfrog"],
            "--method: unknown method 'leapfrog'",
        ),
        (
            &["run", "elastic-pendulum", "--set", "R0=3 kg"],
            "R0: expects a length; '3 kg' is a mass",
        ),
    ];
    for (args, message) in cases {
        let o = dynlab(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
}

#[test]
fn compare_prints_the_observed_orders_and_json_has_every_run() {
    let o = dynlab(&[
        "compare",
        "pendulum-g",
        "--methods",
        "euler,heun",
        "--dt",
        "4e-3,2e-3,1e-3",
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert_eq!(v["runs"].as_array().unwrap().len(), 6);
    for (m, order) in [("euler", 1.0), ("heun", 2.0)] {
        let slope = v["orders"][m].as_f64().unwrap();
        assert!((slope - order).abs() < 0.15, "{m}: {slope}");
    }
    // The reference's integrated period is the closed-form one (elliptic K).
    let r = &v["reference"]["results"];
    assert!(
        (r["period_numeric"].as_f64().unwrap() - r["period_exact"].as_f64().unwrap()).abs() < 1e-10
    );
    let text = dynlab(&[
        "compare",
        "pendulum-g",
        "--methods",
        "heun",
        "--dt",
        "10ms,5ms",
    ]);
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(out.contains("observed order"), "{out}");
    assert!(out.contains("heun      2.00"), "{out}");
}

#[test]
fn sweep_finds_the_optimum_and_writes_the_grid() {
    let dir = std::env::temp_dir().join(format!("dynlab-sweep-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("grid.csv");
    let o = dynlab(&[
        "sweep",
        "elastic-pendulum",
        "--set",
        "t_end=2",
        "--vary",
        "L0=0.2..1.2:21",
        "--result",
        "max_speed",
        "--minimize",
        "--csv",
        csv.to_str().unwrap(),
        "--json",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let best = v["optimum"]["value"].as_f64().unwrap();
    let grid_min = v["values"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .fold(f64::INFINITY, f64::min);
    assert!(best <= grid_min);
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().next().unwrap(), "L0 [m],max_speed [m/s]");
    assert_eq!(text.lines().count(), 22);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_compare_and_sweep_input_exits_2_naming_the_field() {
    for (args, says) in [
        (&["compare", "slider-crank"][..], "integrates no equation"),
        (
            &["compare", "pendulum-g", "--methods", "eulr"][..],
            "--methods",
        ),
        (&["compare", "pendulum-g", "--dt", "1 kg"][..], "--dt"),
        (
            &[
                "sweep",
                "pendulum-g",
                "--vary",
                "L=1..2",
                "--result",
                "period_exact",
            ][..],
            "NAME=FROM..TO:N",
        ),
        (
            &[
                "sweep",
                "pendulum-g",
                "--vary",
                "L=1..2:3",
                "--result",
                "perod",
            ][..],
            "result",
        ),
        (
            &[
                "sweep",
                "pendulum-g",
                "--vary",
                "L=1..2:3",
                "--result",
                "period_exact",
                "--threads",
                "0",
            ][..],
            "--threads",
        ),
    ] {
        let o = dynlab(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(says), "{args:?}: {}", stderr(&o));
    }
}

/// `dynlab serve` prints the URL it listens on, and that URL answers the API with the
/// same numbers as `dynlab run --json`.
#[test]
fn serve_answers_on_the_url_it_prints() {
    use std::io::{BufRead, BufReader, Read, Write};
    let mut child = Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(["serve", "--addr", "127.0.0.1:0"])
        .stdout(std::process::Stdio::piped())
        .spawn()
        .expect("serve starts");
    let mut line = String::new();
    BufReader::new(child.stdout.take().expect("stdout"))
        .read_line(&mut line)
        .expect("a line");
    let addr = line
        .split("http://")
        .nth(1)
        .and_then(|rest| rest.split('/').next())
        .unwrap_or_else(|| panic!("no URL in {line:?}"))
        .to_string();
    let body = r#"{"params": {"k": "12 N/m"}}"#;
    let mut stream = std::net::TcpStream::connect(&addr).expect("connects");
    write!(
        stream,
        "POST /api/activities/elastic-pendulum/run HTTP/1.1\r\nHost: {addr}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .expect("request");
    let mut response = String::new();
    stream.read_to_string(&mut response).expect("response");
    let _ = child.kill();
    let _ = child.wait();
    assert!(response.starts_with("HTTP/1.1 200"), "{response:.200}");
    let json_start = response.find("\r\n\r\n").expect("headers end") + 4;
    let served: serde_json::Value =
        serde_json::from_str(&response[json_start..]).expect("JSON body");
    let cli: serde_json::Value = serde_json::from_str(&stdout(&dynlab(&[
        "run",
        "elastic-pendulum",
        "--set",
        "k=12",
        "--json",
    ])))
    .expect("CLI JSON");
    assert_eq!(served["results"], cli["results"]);
    assert_eq!(served["params"], cli["params"]);
}
