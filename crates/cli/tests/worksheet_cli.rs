//! `dynlab worksheet` and `dynlab answer` end to end: every shipped worksheet checks, the
//! key equals `dynlab run --json` with the variant's parameters, and `answer` gives the
//! library's verdict.

use std::path::PathBuf;
use std::process::{Command, Output};

fn dynlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .output()
        .expect("runs")
}

fn sheet(name: &str) -> String {
    let p: PathBuf = [
        env!("CARGO_MANIFEST_DIR"),
        "..",
        "..",
        "worksheets",
        &format!("{name}.toml"),
    ]
    .iter()
    .collect();
    p.to_str().unwrap().to_string()
}

fn json(o: &Output) -> serde_json::Value {
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    serde_json::from_slice(&o.stdout).unwrap()
}

/// Guards the shipped files: each one loads and has a key for 40 seeds.
#[test]
fn every_shipped_worksheet_checks() {
    let dir: PathBuf = [env!("CARGO_MANIFEST_DIR"), "..", "..", "worksheets"]
        .iter()
        .collect();
    let mut n = 0;
    for entry in std::fs::read_dir(dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            let o = dynlab(&[
                "worksheet",
                "check",
                path.to_str().unwrap(),
                "--seeds",
                "40",
                "--json",
            ]);
            let v = json(&o);
            assert_eq!(v["ok"], true, "{}: {v}", path.display());
            n += 1;
        }
    }
    assert_eq!(n, 7);
}

#[test]
fn the_key_equals_dynlab_run() {
    let file = sheet("elastic-pendulum");
    for seed in ["0", "7", "31337"] {
        let key = json(&dynlab(&[
            "worksheet",
            "key",
            &file,
            "--seed",
            seed,
            "--json",
        ]));
        let mut args = vec![
            "run".to_string(),
            "elastic-pendulum".into(),
            "--json".into(),
            "--set".into(),
            "t_end=10".into(),
        ];
        for g in key["given"].as_array().unwrap() {
            args.push("--set".into());
            args.push(format!(
                "{}={}",
                g["param"].as_str().unwrap(),
                g["si"].as_f64().unwrap()
            ));
        }
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let run = json(&dynlab(&refs));
        let answers = key["answers"].as_array().unwrap();
        let get = |id: &str| {
            answers.iter().find(|a| a["question"] == id).unwrap()["si"]
                .as_f64()
                .unwrap()
        };
        for (q, result) in [
            ("max_speed", "max_speed"),
            ("max_R", "max_R"),
            ("slack_theta", "slack_theta"),
            ("slack_t", "slack_t"),
        ] {
            assert_eq!(
                get(q),
                run["results"][result].as_f64().unwrap(),
                "seed {seed} {q}"
            );
        }
        // The spreadsheet question: Euler at 1 ms, as `dynlab run --method euler --dt 1e-3`.
        let mut euler = refs.clone();
        euler.extend(["--method", "euler", "--dt", "1e-3"]);
        let run = json(&dynlab(&euler));
        assert_eq!(
            get("euler_max_speed"),
            run["results"]["max_speed"].as_f64().unwrap()
        );
    }
}

#[test]
fn answer_gives_the_verdict_with_units_and_history() {
    let file = sheet("elastic-pendulum");
    let key = json(&dynlab(&[
        "worksheet",
        "key",
        &file,
        "--seed",
        "5",
        "--json",
    ]));
    let v = key["answers"]
        .as_array()
        .unwrap()
        .iter()
        .find(|a| a["question"] == "max_speed")
        .unwrap()["si"]
        .as_f64()
        .unwrap();
    let ft = format!("{} ft/s", v / 0.3048);
    let r = json(&dynlab(&[
        "answer",
        &file,
        "--seed",
        "5",
        "--q",
        "max_speed",
        &ft,
        "--json",
    ]));
    assert_eq!(r["status"], "correct");
    assert_eq!(r["credit"], 1.0);
    // Two wrong attempts before: a third of the credit.
    let wrong = format!("{}", 3.0 * v);
    let r = json(&dynlab(&[
        "answer",
        &file,
        "--seed",
        "5",
        "--q",
        "max_speed",
        "--tried",
        &wrong,
        "--tried",
        &wrong,
        &ft,
        "--json",
    ]));
    assert_eq!(r["status"], "correct");
    assert_eq!(r["attempt"], 3);
    // A sign error, diagnosed; a wrong dimension, explained and not counted.
    let neg = format!("{}", -v);
    let r = json(&dynlab(&[
        "answer",
        &file,
        "--seed",
        "5",
        "--q",
        "max_speed",
        &neg,
        "--json",
    ]));
    assert_eq!(r["diagnosis"]["kind"], "sign_error");
    let o = dynlab(&["answer", &file, "--seed", "5", "--q", "max_speed", "3 kg"]);
    assert!(o.status.success());
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        text.contains("no attempt used") && text.contains("expects a speed"),
        "{text}"
    );
    // Unknown question: an input error naming the questions.
    let o = dynlab(&["answer", &file, "--seed", "5", "--q", "nope", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("max_speed"));
}

#[test]
fn print_writes_the_sheet_and_a_separate_key() {
    let dir = std::env::temp_dir().join(format!("dynlab-worksheet-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let html = dir.join("team3.html");
    let o = dynlab(&[
        "worksheet",
        "print",
        &sheet("slider-crank"),
        "--seed",
        "3",
        "--html",
        html.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let page = std::fs::read_to_string(&html).unwrap();
    assert!(page.contains("break-before:page") && page.contains("Key —"));
}

#[test]
fn bad_worksheets_and_limits_are_refused() {
    let dir = std::env::temp_dir().join(format!("dynlab-worksheet-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, "[worksheet]\nid = \"x\"\nactivity = \"pendulum-g\"\n[[questions]]\nid = \"T\"\ntext = \"?\"\nvalue = \"period_small\"\nunit = \"s\"\nrtol = -1\n").unwrap();
    let o = dynlab(&["worksheet", "check", bad.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        String::from_utf8_lossy(&o.stderr)
            .contains("questions[0].rtol (question \"T\"): must be positive")
    );
    let o = dynlab(&[
        "worksheet",
        "check",
        &sheet("pendulum-g"),
        "--seeds",
        "100000",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("at most 10000"));
    let big = dir.join("big.toml");
    std::fs::write(&big, "#".repeat(300_000)).unwrap();
    let o = dynlab(&["worksheet", "key", big.to_str().unwrap(), "--seed", "1"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("at most"));
}
