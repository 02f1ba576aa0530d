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

/// A fresh directory for one test's files.
fn scratch(name: &str) -> std::path::PathBuf {
    let dir = std::env::temp_dir().join(format!("dynlab-cli-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn svg_text(svg: &str) -> Vec<String> {
    let doc = roxmltree::Document::parse(svg).expect("SVG is XML");
    doc.descendants()
        .filter(|n| n.is_text())
        .filter_map(|n| n.text().map(|t| t.trim().to_string()))
        .collect()
}

#[test]
fn two_initial_conditions_give_two_runs_overlaid_everywhere() {
    use dynlab_activities::{Numerics, find, view};
    let dir = scratch("ic");
    let (plots, csv) = (dir.join("plots"), dir.join("w.csv"));
    let o = dynlab(&[
        "run",
        "whirling-mass",
        "--ic",
        "R0=0.3,thetadot0=5",
        "--ic",
        "R0=1.2",
        "--json",
        "--plot",
        plots.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    let runs = v.as_array().expect("an array of runs");
    assert_eq!(runs.len(), 2);
    assert_eq!(runs[0]["run"], "R0=0.3, thetadot0=5");
    assert_eq!(runs[1]["params"]["R0"], 1.2);
    // Each run is the plain run with the IC given by --set.
    let single = dynlab(&["run", "whirling-mass", "--json", "--set", "R0=1.2"]);
    let single: serde_json::Value = serde_json::from_str(&stdout(&single)).unwrap();
    assert_eq!(runs[1]["results"], single["results"]);

    // Every plot has twice the series of a single run's, each named after its run.
    let a = find("whirling-mass").unwrap();
    let p = a.defaults();
    let one = view::plots(a, &p, &a.run(&p, &Numerics::default()).unwrap());
    for plot in &one {
        let text =
            svg_text(&std::fs::read_to_string(plots.join(format!("{}.svg", plot.id))).unwrap());
        let entries = |name: &str| {
            text.iter()
                .filter(|t| t.ends_with(&format!("({name})")))
                .count()
        };
        assert_eq!(
            entries("R0=0.3, thetadot0=5"),
            plot.series.len(),
            "{}",
            plot.id
        );
        assert_eq!(entries("R0=1.2"), plot.series.len(), "{}", plot.id);
        let png = std::fs::read(plots.join(format!("{}.png", plot.id))).unwrap();
        let info = png::Decoder::new(std::io::Cursor::new(png))
            .read_info()
            .unwrap();
        assert_eq!((info.info().width, info.info().height), (800, 560));
    }
    // One CSV per run, each with its own first row (R at t = 0).
    for (k, r0) in [(1, "0.3"), (2, "1.2")] {
        let text = std::fs::read_to_string(dir.join(format!("w-{k}.csv"))).unwrap();
        let first = text.lines().nth(1).unwrap();
        assert_eq!(first.split(',').nth(1), Some(r0), "w-{k}.csv");
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn animate_writes_a_gif_at_the_asked_speed_and_rate() {
    use dynlab_activities::{Numerics, find};
    let dir = scratch("gif");
    let path = dir.join("swing.gif");
    let o = dynlab(&[
        "run",
        "pendulum-g",
        "--animate",
        path.to_str().unwrap(),
        "--speed",
        "2",
        "--fps",
        "10",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    // The motion lasts as long as the library's run: 10 frames per second at ×2.
    let a = find("pendulum-g").unwrap();
    let outcome = a.run(&a.defaults(), &Numerics::default()).unwrap();
    let t = &outcome.motion().column("t").unwrap().values;
    let expected = ((t[t.len() - 1] - t[0]) / 2.0 * 10.0).floor() as usize + 1;
    let mut dec = gif::DecodeOptions::new()
        .read_info(std::fs::File::open(&path).unwrap())
        .unwrap();
    assert_eq!((dec.width(), dec.height()), (640, 480));
    let mut frames = 0;
    while dec.read_next_frame().unwrap().is_some() {
        frames += 1;
    }
    assert_eq!(frames, expected);
    assert!(stdout(&o).contains(&format!("{expected} frames at ×2 real time")));
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn xlsx_and_samples_carry_the_printed_numbers() {
    use calamine::{Data, Reader, Xlsx};
    let dir = scratch("xlsx");
    let (book, csv) = (dir.join("p.xlsx"), dir.join("p.csv"));
    let o = dynlab(&[
        "run",
        "elastic-pendulum",
        "--json",
        "--samples",
        "50",
        "--xlsx",
        book.to_str().unwrap(),
        "--csv",
        csv.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(std::fs::read_to_string(&csv).unwrap().lines().count(), 51);
    let mut wb: Xlsx<_> = calamine::open_workbook(&book).unwrap();
    let results = wb.worksheet_range("Results").unwrap();
    let row = results
        .rows()
        .find(|r| r[0] == Data::String("max_speed".into()))
        .unwrap();
    assert_eq!(
        Some(row[1].clone()),
        v["results"]["max_speed"].as_f64().map(Data::Float)
    );
    assert_eq!(row[2], Data::String("m/s".into()));
    assert_eq!(wb.worksheet_range("Table").unwrap().height(), 51);
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn bad_output_flags_are_refused_naming_the_flag() {
    let dir = scratch("bad");
    let gif = dir.join("x.gif");
    let gif = gif.to_str().unwrap();
    let cases: &[(&[&str], &str)] = &[
        (
            &["run", "whirling-mass", "--ic", "R0=abc"],
            "--ic \"R0=abc\": R0: expects a length",
        ),
        (
            &["run", "whirling-mass", "--ic", "R9=1"],
            "--ic \"R9=1\": R9: unknown parameter",
        ),
        (
            &["run", "whirling-mass", "--ic", " "],
            "--ic \" \": expected NAME=VALUE",
        ),
        (
            &["run", "whirling-mass", "--samples", "1"],
            "'--samples <N>': needs at least 2 time points",
        ),
        (
            &["run", "whirling-mass", "--animate", gif, "--fps", "0"],
            "--animate: fps: must be 1 to 50",
        ),
        (
            &["run", "whirling-mass", "--animate", gif, "--speed", "-1"],
            "--animate: speed: must be a positive number",
        ),
    ];
    for (args, message) in cases {
        let o = dynlab(args);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains(message), "{args:?}: {}", stderr(&o));
        assert!(!stderr(&o).contains("panicked"));
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn compare_and_sweep_plots_are_written_through_the_renderer() {
    let dir = scratch("study-plots");
    let o = dynlab(&[
        "sweep",
        "spring-throw",
        "--vary",
        "vx2=2..14:5",
        "--vary",
        "vy2=6..20:4",
        "--result",
        "hit_t",
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = svg_text(&std::fs::read_to_string(dir.join("sweep.svg")).unwrap());
    for label in ["vx2 [m/s]", "vy2 [m/s]", "hit_t [s]"] {
        assert!(text.iter().any(|t| t == label), "no '{label}' in {text:?}");
    }
    let o = dynlab(&[
        "compare",
        "pendulum-g",
        "--methods",
        "euler,heun",
        "--dt",
        "1e-2,1e-3",
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let png = std::fs::read(dir.join("error_dt.png")).unwrap();
    let info = png::Decoder::new(std::io::Cursor::new(png))
        .read_info()
        .unwrap();
    assert_eq!((info.info().width, info.info().height), (800, 560));
    std::fs::remove_dir_all(&dir).ok();
}

/// `dynlab serve` prints the URL it listens on, and that URL answers the API with the
/// same numbers as `dynlab run --json`.
#[test]
fn serve_answers_on_the_url_it_prints() {
    use std::io::{Read, Write};
    let (mut child, addr) = serve_on("127.0.0.1:0");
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

/// Starts `dynlab serve` on `addr` and returns it with the address it prints.
fn serve_on(addr: &str) -> (std::process::Child, String) {
    use std::io::{BufRead, BufReader};
    // The classroom's database in a directory of its own, not in the test's folder.
    let data = std::env::temp_dir().join(format!(
        "dynlab-cli-serve-{}-{}",
        std::process::id(),
        addr.replace([':', '.'], "-")
    ));
    let mut child = Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(["serve", "--addr", addr, "--data"])
        .arg(&data)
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
    (child, addr)
}

/// Sends a run of about a second: a typed model whose right side has 200 sines, by RK4
/// at the server's whole step budget (2·10⁵ steps of 50 µs).
fn slow_request(addr: &str) -> std::net::TcpStream {
    use std::io::Write;
    let sines: Vec<String> = (1..=200).map(|k| format!("sin({k}*x)")).collect();
    let model = format!(
        "[model]\nid = \"slow\"\nt_end = \"10 s\"\n[state]\nx = 1\n[equations]\n\"x'\" = \"-x + 1e-9*({})\"\n",
        sines.join(" + ")
    );
    let body =
        serde_json::json!({"model": model, "method": "rk4", "dt": 5e-5, "samples": 50}).to_string();
    let mut stream = std::net::TcpStream::connect(addr).expect("connects");
    write!(
        stream,
        "POST /api/models/run HTTP/1.1\r\nHost: {addr}\r\n\
         Content-Type: application/json\r\nContent-Length: {}\r\nConnection: close\r\n\r\n{body}",
        body.len()
    )
    .expect("request");
    stream
}

#[test]
fn sigterm_finishes_the_run_in_flight_and_a_killed_server_restarts_clean() {
    use std::io::Read;
    // SIGTERM while a run is computing: its answer still arrives whole, then the
    // server exits successfully.
    let (mut child, addr) = serve_on("127.0.0.1:0");
    let mut stream = slow_request(&addr);
    std::thread::sleep(std::time::Duration::from_millis(100));
    // SAFETY: sending a signal to our own child process, whose pid is valid until waited.
    unsafe {
        libc::kill(child.id() as libc::pid_t, libc::SIGTERM);
    }
    let mut response = String::new();
    stream.read_to_string(&mut response).expect("response");
    assert!(response.starts_with("HTTP/1.1 200"), "{response:.200}");
    // The run was still computing when the signal came (it took longer than the wait).
    let ms: f64 = response
        .split("dur=")
        .nth(1)
        .and_then(|r| r.split(';').next())
        .and_then(|d| d.parse().ok())
        .expect("server timing");
    assert!(ms > 150.0, "the run took only {ms} ms");
    let body = &response[response.find("\r\n\r\n").expect("headers") + 4..];
    let v: serde_json::Value = serde_json::from_str(body).expect("a whole JSON answer");
    assert!(v["results"].is_object());
    let status = child.wait().expect("exits");
    assert!(status.success(), "{status:?}");

    // Killed outright mid-request: nothing on disk to recover, so a new server on the
    // same address answers at once.
    let (mut child, addr) = serve_on("127.0.0.1:0");
    let _stream = slow_request(&addr);
    std::thread::sleep(std::time::Duration::from_millis(50));
    let _ = child.kill();
    let _ = child.wait();
    let (mut again, addr2) = serve_on(&addr);
    assert_eq!(addr2, addr);
    let mut stream = std::net::TcpStream::connect(&addr).expect("connects");
    use std::io::Write;
    write!(
        stream,
        "GET /api/activities HTTP/1.1\r\nHost: {addr}\r\nConnection: close\r\n\r\n"
    )
    .expect("request");
    let mut response = String::new();
    stream.read_to_string(&mut response).expect("response");
    let _ = again.kill();
    let _ = again.wait();
    assert!(response.starts_with("HTTP/1.1 200"), "{response:.200}");
}
