//! `dynlab analyze` and `dynlab fit` end to end, on tables written the way a student
//! would write them (units in the headers, feet and inches, swing counts).

use std::path::PathBuf;
use std::process::{Command, Output};

fn dynlab(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .output()
        .expect("runs")
}

fn file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dynlab-analyze-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    std::fs::write(&path, text).unwrap();
    path
}

/// 4 √(L/g) K(sin(θ0/2)), K by the arithmetic–geometric mean.
fn period(l: f64, g: f64, theta0: f64) -> f64 {
    let (mut a, mut b) = (1.0f64, (theta0 / 2.0).cos());
    for _ in 0..30 {
        (a, b) = ((a + b) / 2.0, (a * b).sqrt());
    }
    4.0 * (l / g).sqrt() * std::f64::consts::PI / (2.0 * a)
}

#[test]
fn pendulum_trials_give_g_with_its_uncertainty() {
    let mut csv = String::from("L [ft],sigma_L [in],N,total [s],sigma_total [s],theta0 [deg]\n");
    for ft in [15.0, 16.0, 17.0, 18.0, 19.0, 20.0] {
        let t = period(ft * 0.3048, 9.81, 10f64.to_radians());
        csv += &format!("{ft},0.5,10,{},0.1,10\n", 10.0 * t);
    }
    let path = file("pendulum.csv", &csv);
    let o = dynlab(&["analyze", "pendulum-g", path.to_str().unwrap(), "--json"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = v["regression"]["g"].as_f64().unwrap();
    assert!((g - 9.81).abs() < 1e-8, "{g}");
    for t in v["trials"].as_array().unwrap() {
        assert!((t["g_corrected"].as_f64().unwrap() - 9.81).abs() < 1e-8);
        assert!(t["sigma_g"].as_f64().unwrap() > 0.0);
    }
    let text = dynlab(&["analyze", "pendulum-g", path.to_str().unwrap()]);
    let out = String::from_utf8_lossy(&text.stdout);
    assert!(out.contains("g = 4π²/slope = 9.81"), "{out}");
    assert!(out.contains("m/s²"));
}

#[test]
fn drop_tests_give_e_per_ball_and_the_stacked_balls_setting() {
    let path = file(
        "drops.csv",
        "ball,h_drop [cm],h_rebound [cm]\nbasketball,100,64\nbasketball,100,64\ntennis,100,49\n",
    );
    let o = dynlab(&["analyze", "restitution", path.to_str().unwrap()]);
    assert!(o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    assert!(out.contains("--set e=0.800,0.700"), "{out}");
}

#[test]
fn fit_recovers_a_damped_swing_and_writes_its_plots() {
    let mut csv = String::from("t [s],theta [deg]\n");
    for i in 0..150 {
        let t = i as f64 / 30.0;
        csv += &format!("{t},{}\n", 20.0 * (-0.15 * t).exp() * (2.8 * t + 0.5).sin());
    }
    let path = file("swing.csv", &csv);
    let dir = path.with_file_name("fit-plots");
    let o = dynlab(&[
        "fit",
        path.to_str().unwrap(),
        "--model",
        "damped-sine",
        "--x",
        "t",
        "--y",
        "theta",
        "--json",
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let p = |name: &str| {
        v["params"]
            .as_array()
            .unwrap()
            .iter()
            .find(|p| p["name"] == name)
            .unwrap()
            .clone()
    };
    assert!((p("gamma")["value"].as_f64().unwrap() - 0.15).abs() < 1e-7);
    assert!((p("omega")["value"].as_f64().unwrap() - 2.8).abs() < 1e-7);
    assert_eq!(p("omega")["unit"], "rad/s");
    assert_eq!(p("A")["unit"], "deg");
    for f in ["fit.svg", "fit.png", "residuals.svg", "residuals.png"] {
        assert!(dir.join(f).exists(), "{f}");
    }
}

#[test]
fn bad_tables_and_options_exit_2_naming_the_problem() {
    let path = file("bad.csv", "L [kg],T [s]\n2,3\n");
    for (args, says) in [
        (vec!["analyze", "pendulum-g", path.to_str().unwrap()], "kg"),
        (
            vec!["analyze", "pendulum-g", "/nonexistent.csv"],
            "cannot read",
        ),
        (
            vec![
                "fit",
                path.to_str().unwrap(),
                "--model",
                "cubic",
                "--x",
                "L",
                "--y",
                "T",
            ],
            "unknown model",
        ),
        (
            vec![
                "fit",
                path.to_str().unwrap(),
                "--model",
                "line",
                "--x",
                "time",
                "--y",
                "T",
            ],
            "no column 'time'",
        ),
    ] {
        let o = dynlab(&args);
        assert_eq!(o.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains(says), "{args:?}: {err}");
    }
}

#[test]
fn an_activity_fitted_to_a_swing_in_degrees_gives_g() {
    // θ(t) of the default pendulum with g = 9.6 m/s², as a tracker would export it.
    let run = dynlab(&[
        "run",
        "pendulum-g",
        "--set",
        "g=9.6",
        "--samples",
        "101",
        "--json",
    ]);
    assert!(run.status.success());
    let csv_path = file("truth.csv", "");
    let o = dynlab(&[
        "run",
        "pendulum-g",
        "--set",
        "g=9.6",
        "--samples",
        "101",
        "--csv",
        csv_path.to_str().unwrap(),
    ]);
    assert!(o.status.success());
    let mut csv = String::from("t [s],theta [deg]\n");
    for line in std::fs::read_to_string(&csv_path).unwrap().lines().skip(1) {
        let c: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        if c[0] <= 8.0 {
            csv += &format!("{},{}\n", c[0], c[1].to_degrees());
        }
    }
    let path = file("swing-deg.csv", &csv);
    let o = dynlab(&[
        "fit",
        path.to_str().unwrap(),
        "--activity",
        "pendulum-g",
        "--estimate",
        "g",
        "--x",
        "t",
        "--y",
        "theta",
        "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let g = v["params"][0]["value"].as_f64().unwrap();
    assert!((g - 9.6).abs() < 1e-6, "{g}");
    assert_eq!(v["params"][0]["unit"], "m/s²");
}

/// A throw tracked on the video page and saved as a project: `dynlab fit` reads the project
/// itself (calibration, slow-motion rate, y up) and the parabola gives g back.
#[test]
fn fit_reads_a_video_project_and_gives_g_from_a_throw() {
    let g = 9.81;
    // 250 px per metre, 720 px high, the origin at the bottom left; filmed at 120 frames/s
    // and played at 30.
    let points: Vec<serde_json::Value> = (0..30)
        .map(|k| {
            let t = k as f64 / 120.0;
            let (x, y) = (0.4 + 2.0 * t, 1.0 + 3.0 * t - g * t * t / 2.0);
            serde_json::json!([k, 250.0 * x, 720.0 - 250.0 * y, 0.98])
        })
        .collect();
    let project = serde_json::json!({
        "dynlab_video_project": 1, "file": "throw.mp4", "width": 1280, "height": 720,
        "fps": 30, "recorded_fps": 120,
        "calibration": {"stick": [{"x": 100, "y": 50}, {"x": 100, "y": 300}], "length": "100 cm"},
        "tracks": [{"name": "marker", "points": []}, {"name": "ball", "points": points}],
        "current": 1
    });
    let path = file("throw.dynlab-video.json", &project.to_string());
    let p = path.to_str().unwrap();
    let o = dynlab(&[
        "fit", p, "--model", "poly2", "--x", "t", "--y", "y", "--json",
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    let c2 = v["params"]
        .as_array()
        .unwrap()
        .iter()
        .find(|q| q["name"] == "c2")
        .unwrap();
    assert!(
        (-2.0 * c2["value"].as_f64().unwrap() - g).abs() < 1e-9,
        "{v}"
    );
    assert_eq!(c2["unit"], "m/s^2");

    // The empty track by name, a track that is not there, --track on a CSV: exit 2, named.
    for (args, words) in [
        (vec!["--track", "marker"], "'marker' has no marked frames"),
        (
            vec!["--track", "sled"],
            "no track 'sled'; the project has marker, ball",
        ),
    ] {
        let mut all = vec!["fit", p, "--model", "line", "--x", "t", "--y", "x"];
        all.extend(args);
        let o = dynlab(&all);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{err}");
        assert!(err.contains(words), "{err}");
    }
    let csv = file("plain.csv", "t [s],x [m]\n0,1\n1,2\n2,3\n");
    let o = dynlab(&[
        "fit",
        csv.to_str().unwrap(),
        "--model",
        "line",
        "--x",
        "t",
        "--y",
        "x",
        "--track",
        "ball",
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("--track: 'ball': only a video project has tracks"),
        "{err}"
    );
}
