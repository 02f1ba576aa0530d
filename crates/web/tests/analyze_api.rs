//! The analysis API through the router, without a socket: every number is compared with
//! `dynlab-analysis` run on the same text (the path `dynlab analyze … --json` takes), and
//! with the physics computed here by another path (4π²L/T², a closed-form least-squares
//! line, √(h_r/h_d)); every refusal is checked for its status and field.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use dynlab_activities::pendulum_g::elliptic_k;
use dynlab_analysis::fit::{Model, fit};
use dynlab_analysis::measure::{pendulum, restitution, trials_from};
use dynlab_analysis::table::Table;
use dynlab_web::app;
use http_body_util::BodyExt;
use serde_json::{Value, json};
use std::f64::consts::PI;
use tower::ServiceExt;

fn data(name: &str) -> String {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../data")
        .join(name);
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

async fn call(method: &str, uri: &str, body: impl Into<Body>) -> (StatusCode, Value) {
    let request = Request::builder()
        .method(method)
        .uri(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.into())
        .expect("request");
    let response = app().oneshot(request).await.expect("infallible service");
    let status = response.status();
    let bytes = response
        .into_body()
        .collect()
        .await
        .expect("body")
        .to_bytes();
    let v = serde_json::from_slice(&bytes).unwrap_or_else(|e| {
        panic!(
            "{uri}: not JSON ({e}): {}",
            String::from_utf8_lossy(&bytes[..bytes.len().min(300)])
        )
    });
    (status, v)
}

async fn post_csv(uri: &str, csv: &str) -> Value {
    let (status, v) = call("POST", uri, json!({ "csv": csv }).to_string()).await;
    assert_eq!(status, StatusCode::OK, "{uri}: {v}");
    v
}

/// A refusal: its status, field and message (the body is exactly `{"error", "field"}`).
async fn refusal(uri: &str, body: impl Into<Body>) -> (StatusCode, Value, String) {
    let (status, v) = call("POST", uri, body).await;
    assert!(status.is_client_error(), "{uri}: {status} {v}");
    assert_eq!(v.as_object().map(|o| o.len()), Some(2), "{v}");
    let message = v["error"].as_str().expect("error text").to_string();
    assert!(!message.is_empty());
    (status, v["field"].clone(), message)
}

fn num(v: &Value) -> f64 {
    v.as_f64().unwrap_or_else(|| panic!("not a number: {v}"))
}

fn close(a: f64, b: f64, rel: f64, what: &str) {
    assert!(
        (a - b).abs() <= rel * b.abs().max(1e-300),
        "{what}: {a} against {b}"
    );
}

/// The least-squares line y = a + b x and the standard errors of a and b, written out
/// (Taylor, An Introduction to Error Analysis, §8.3–8.4), not through the fit module.
fn line(x: &[f64], y: &[f64]) -> (f64, f64, f64, f64) {
    let n = x.len() as f64;
    let (sx, sy) = (x.iter().sum::<f64>(), y.iter().sum::<f64>());
    let sxx: f64 = x.iter().map(|v| v * v).sum();
    let sxy: f64 = x.iter().zip(y).map(|(a, b)| a * b).sum();
    let d = n * sxx - sx * sx;
    let a = (sxx * sy - sx * sxy) / d;
    let b = (n * sxy - sx * sy) / d;
    let s2 = x
        .iter()
        .zip(y)
        .map(|(xi, yi)| (yi - a - b * xi).powi(2))
        .sum::<f64>()
        / (n - 2.0);
    (a, b, (s2 * sxx / d).sqrt(), (s2 * n / d).sqrt())
}

#[tokio::test]
async fn pendulum_trials_of_data_match_the_library_and_the_physics() {
    let text = data("pendulum-trials.csv");
    let v = post_csv("/api/analyze/pendulum-g", &text).await;
    let table = Table::parse(&text).expect("the example parses");
    let lib = pendulum(&trials_from(&table).expect("trials")).expect("analysis");
    assert_eq!(v["experiment"], "pendulum-g");
    assert_eq!(v["source"], "N, total");
    let trials = v["trials"].as_array().expect("trials");
    assert_eq!(trials.len(), 6);
    // The file: L [ft], sigma_L [in], N = 10, total [s], sigma_total = 0.1 s, θ0 = 10°.
    let lengths_ft = [15.0, 16.0, 17.0, 18.0, 19.0, 20.0];
    let totals = [42.99, 44.51, 45.66, 47.18, 48.34, 49.60];
    let mut x = Vec::new();
    let mut y = Vec::new();
    for (i, (t, l)) in trials.iter().zip(&lib.trials).enumerate() {
        assert_eq!(t["row"], json!(i + 1));
        // Exactly the library's numbers (the same code as `dynlab analyze --json`).
        for (key, want) in [
            ("L", l.trial.l),
            ("sigma_L", l.trial.sigma_l),
            ("T", l.trial.t),
            ("sigma_T", l.trial.sigma_t),
            ("theta0", l.trial.theta0),
            ("g_small", l.g_small),
            ("g_corrected", l.g_corrected),
            ("sigma_g", l.sigma_g),
        ] {
            assert_eq!(num(&t[key]), want, "trial {} {key}", i + 1);
        }
        // And the physics by hand: the units converted, T = total / N, g = 4π² L / T².
        close(num(&t["L"]), lengths_ft[i] * 0.3048, 1e-15, "L in m");
        close(num(&t["sigma_L"]), 0.5 * 0.0254, 1e-15, "sigma_L in m");
        close(
            num(&t["theta0"]),
            10f64.to_radians(),
            1e-15,
            "theta0 in rad",
        );
        assert_eq!(num(&t["N"]), 10.0);
        assert_eq!(num(&t["total"]), totals[i]);
        assert_eq!(num(&t["sigma_total"]), 0.1);
        close(num(&t["T"]), totals[i] / 10.0, 1e-15, "T");
        close(num(&t["sigma_T"]), 0.01, 1e-15, "sigma_T");
        let (l_m, period) = (lengths_ft[i] * 0.3048, totals[i] / 10.0);
        close(
            num(&t["g_small"]),
            4.0 * PI * PI * l_m / (period * period),
            1e-12,
            "g_small",
        );
        // The amplitude raises the period by K(sin 5°)·2/π ≈ 1.0019, so g_corrected is
        // larger by that factor squared.
        let k = elliptic_k((5f64).to_radians().sin()) * 2.0 / PI;
        close(
            num(&t["g_corrected"]),
            num(&t["g_small"]) * k * k,
            1e-9,
            "g_corrected",
        );
        // σ_g = g √((σ_L/L)² + (2σ_T/T)²).
        let sigma = num(&t["g_corrected"]) * (0.0127 / l_m).hypot(2.0 * 0.01 / period);
        close(num(&t["sigma_g"]), sigma, 1e-9, "sigma_g");
        let t0 = period / k;
        close(num(&t["T0"]), t0, 1e-12, "T0");
        close(num(&t["T0_squared"]), t0 * t0, 1e-12, "T0²");
        close(
            num(&t["sigma_T0_squared"]),
            2.0 * t0 * t0 * 0.01 / period,
            1e-12,
            "σ(T0²)",
        );
        x.push(l_m);
        y.push(t0 * t0);
    }
    let (wg, ws) = lib.weighted_mean.expect("every trial has σ");
    assert_eq!(num(&v["weighted_mean"]["g"]), wg);
    assert_eq!(num(&v["weighted_mean"]["sigma_g"]), ws);
    let w: Vec<f64> = trials.iter().map(|t| num(&t["sigma_g"]).powi(-2)).collect();
    let mean = trials
        .iter()
        .zip(&w)
        .map(|(t, w)| num(&t["g_corrected"]) * w)
        .sum::<f64>()
        / w.iter().sum::<f64>();
    close(wg, mean, 1e-13, "weighted mean");
    close(ws, w.iter().sum::<f64>().powf(-0.5), 1e-13, "its σ");

    let r = &v["regression"];
    let lr = lib.regression.expect("six lengths");
    for (key, want) in [
        ("slope", lr.slope),
        ("sigma_slope", lr.sigma_slope),
        ("intercept", lr.intercept),
        ("sigma_intercept", lr.sigma_intercept),
        ("g", lr.g),
        ("sigma_g", lr.sigma_g),
    ] {
        assert_eq!(num(&r[key]), want, "regression {key}");
    }
    let (a, b, sa, sb) = line(&x, &y);
    close(num(&r["slope"]), b, 1e-10, "slope");
    close(num(&r["intercept"]), a, 1e-8, "intercept");
    close(num(&r["sigma_slope"]), sb, 1e-8, "σ slope");
    close(num(&r["sigma_intercept"]), sa, 1e-8, "σ intercept");
    close(num(&r["g"]), 4.0 * PI * PI / b, 1e-10, "g = 4π²/slope");
    close(num(&r["sigma_g"]), 4.0 * PI * PI / b * sb / b, 1e-8, "σ_g");
    let residuals = r["residuals"].as_array().expect("residuals");
    for (i, res) in residuals.iter().enumerate() {
        close(num(res), y[i] - a - b * x[i], 1e-6, "residual");
    }
    // Made from g = 9.81 m/s²: the measurement recovers it within its uncertainty.
    assert!(
        (num(&r["g"]) - 9.81).abs() < 3.0 * num(&r["sigma_g"]),
        "{r}"
    );
    assert_eq!(v["units"]["g"], "m/s²");
    assert_eq!(v["units"]["slope"], "s²/m");
    assert_eq!(v["units"]["L"], "m");
}

#[tokio::test]
async fn pendulum_periods_typed_directly_recover_g() {
    // T = 2π √(L/g) at g = 9.80 m/s², in centimetres, at an amplitude of 1e-6 rad (where
    // the amplitude correction is 1 + θ0²/16 ≈ 1 + 6e-14).
    let g: f64 = 9.80;
    let mut text =
        String::from("# written by the test\nL [cm],T [s],sigma_T [s],sigma_L [cm],theta0 [rad]\n");
    let lengths: [f64; 4] = [50.0, 75.0, 100.0, 150.0];
    for l in lengths {
        let t = 2.0 * PI * (l / 100.0 / g).sqrt();
        text.push_str(&format!("{l},{t:.17},0.005,0.2,1e-6\n"));
    }
    let v = post_csv("/api/analyze/pendulum-g", &text).await;
    assert_eq!(v["source"], "T");
    for (t, l) in v["trials"].as_array().expect("trials").iter().zip(lengths) {
        assert!(t.get("N").is_none(), "no N column: {t}");
        close(num(&t["L"]), l / 100.0, 1e-15, "L");
        close(num(&t["g_small"]), g, 1e-13, "g_small");
        close(num(&t["g_corrected"]), g, 1e-9, "g_corrected at θ0 ≈ 0");
        close(num(&t["sigma_L"]), 0.002, 1e-15, "sigma_L");
    }
    close(num(&v["regression"]["g"]), g, 1e-12, "g from the slope");
    assert!(num(&v["regression"]["intercept"]).abs() < 1e-12);
    close(num(&v["weighted_mean"]["g"]), g, 1e-9, "weighted mean");

    // Two lengths give no regression; without any σ there is no weighted mean.
    let v = post_csv(
        "/api/analyze/pendulum-g",
        "L [m],T [s],theta0 [deg]\n1,2.007,5\n2,2.838,5\n",
    )
    .await;
    assert_eq!(v["regression"], Value::Null);
    assert_eq!(v["weighted_mean"], Value::Null);
    assert_eq!(v["trials"].as_array().map(Vec::len), Some(2));
}

#[tokio::test]
async fn drop_tests_of_data_match_the_library_and_the_physics() {
    let text = data("drops.csv");
    let v = post_csv("/api/analyze/restitution", &text).await;
    let lib = restitution(&Table::parse(&text).expect("parses")).expect("analysis");
    let balls = v["balls"].as_array().expect("balls");
    assert_eq!(balls.len(), 3);
    let rebounds = [
        ("basketball", [0.659_f64, 0.642, 0.640, 0.647, 0.651]),
        ("tennis", [0.722, 0.728, 0.713, 0.719, 0.718]),
        ("pingpong", [0.797, 0.795, 0.794, 0.808, 0.808]),
    ];
    for ((b, l), (name, hr)) in balls.iter().zip(&lib).zip(rebounds) {
        assert_eq!(b["ball"], l.ball);
        assert_eq!(b["ball"], name);
        assert_eq!(num(&b["e"]), l.e);
        assert_eq!(b["sigma_e"], json!(l.sigma));
        assert_eq!(b["drops"], json!(l.drops));
        // e = √(h_r / h_d) per drop (h_d = 1 m), the mean, and its standard error s/√n.
        let e: Vec<f64> = hr.iter().map(|h| h.sqrt()).collect();
        let mean = e.iter().sum::<f64>() / 5.0;
        let sd = (e.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / 4.0).sqrt();
        close(num(&b["e"]), mean, 1e-14, "e");
        close(num(&b["sigma_e"]), sd / 5f64.sqrt(), 1e-12, "σ_e");
    }
    // The text `dynlab analyze restitution` prints for stacked-balls.
    let want: Vec<String> = lib.iter().map(|b| format!("{:.3}", b.e)).collect();
    assert_eq!(v["set"], format!("e={}", want.join(",")));
    assert_eq!(v["set"], "e=0.805,0.849,0.895");
    assert_eq!(
        v["stacked_balls"],
        json!({"n": 3, "e": "0.805,0.849,0.895"})
    );

    // Single drops: σ from the height uncertainty, or none.
    let v = post_csv(
        "/api/analyze/restitution",
        "h_drop [cm],h_rebound [cm],sigma_h [cm]\n200,128,0.5\n",
    )
    .await;
    let e = 0.8f64;
    close(num(&v["balls"][0]["e"]), e, 1e-15, "e");
    let sigma = 0.5 * e * (0.5f64 / 128.0).hypot(0.5 / 200.0);
    close(
        num(&v["balls"][0]["sigma_e"]),
        sigma,
        1e-12,
        "σ_e of one drop",
    );
    assert_eq!(v["balls"][0]["ball"], "1");
    let v = post_csv("/api/analyze/restitution", "h_drop,h_rebound\n1,0.25\n").await;
    assert_eq!(v["balls"][0]["sigma_e"], Value::Null);
    assert_eq!(num(&v["balls"][0]["e"]), 0.5);
}

#[tokio::test]
async fn tables_come_back_as_columns_that_fit_takes() {
    let text = data("swing.csv");
    let v = post_csv("/api/table", &text).await;
    let table = Table::parse(&text).expect("parses");
    let cols = v["columns"].as_array().expect("columns");
    assert_eq!(num(&v["rows"]) as usize, table.rows());
    assert_eq!(cols.len(), 2);
    assert_eq!(
        (cols[0]["name"].as_str(), cols[0]["unit"].as_str()),
        (Some("t"), Some("s"))
    );
    assert_eq!(
        (cols[1]["name"].as_str(), cols[1]["unit"].as_str()),
        (Some("theta"), Some("deg"))
    );
    // The values as the file has them (in the header's unit), row by row.
    let lines: Vec<&str> = text.lines().skip(2).filter(|l| !l.is_empty()).collect();
    assert_eq!(
        cols[1]["values"].as_array().map(Vec::len),
        Some(lines.len())
    );
    for (i, l) in lines.iter().enumerate() {
        let (t, th) = l.split_once(',').expect("two cells");
        assert_eq!(num(&cols[0]["values"][i]), t.parse::<f64>().expect("t"));
        assert_eq!(num(&cols[1]["values"][i]), th.parse::<f64>().expect("θ"));
    }
    // The round trip of the page: these columns to /api/fit, against the library's fit.
    let body = json!({"columns": cols, "x": "t", "y": "theta", "model": "damped-sine"});
    let (status, f) = call("POST", "/api/fit", body.to_string()).await;
    assert_eq!(status, StatusCode::OK, "{f}");
    let x: Vec<f64> = cols[0]["values"]
        .as_array()
        .expect("t")
        .iter()
        .map(num)
        .collect();
    let y: Vec<f64> = cols[1]["values"]
        .as_array()
        .expect("θ")
        .iter()
        .map(num)
        .collect();
    let lib = fit(Model::DampedSine, &x, &y).expect("fit");
    for (p, l) in f["params"]
        .as_array()
        .expect("params")
        .iter()
        .zip(&lib.params)
    {
        assert_eq!(p["name"], l.name);
        assert_eq!(num(&p["value"]), l.value);
        assert_eq!(num(&p["sigma"]), l.sigma);
    }
    // Made from 20° e^(-0.15 t) sin(2.8 t + 0.5): ω comes back within 2σ of 2.8 rad/s.
    let omega = f["params"]
        .as_array()
        .expect("params")
        .iter()
        .find(|p| p["unit"] == "rad/s")
        .expect("an angular frequency");
    assert!(
        (num(&omega["value"]) - 2.8).abs() < 2.0 * num(&omega["sigma"]),
        "{omega}"
    );

    // A column of names has no values, only its cells.
    let v = post_csv("/api/table", &data("drops.csv")).await;
    let ball = &v["columns"][0];
    assert_eq!(ball["name"], "ball");
    assert_eq!(ball["values"], Value::Null);
    assert_eq!(ball["cells"][0], "basketball");
    assert_eq!(v["columns"][2]["name"], "h_rebound");
    assert_eq!(v["columns"][2]["unit"], "m");
    assert_eq!(num(&v["columns"][2]["values"][1]), 0.642);
}

#[tokio::test]
async fn the_examples_are_the_files_of_data() {
    let (status, v) = call("GET", "/api/analyze/examples", Body::empty()).await;
    assert_eq!(status, StatusCode::OK);
    for (key, file) in [
        ("pendulum-g", "pendulum-trials.csv"),
        ("restitution", "drops.csv"),
        ("fit", "swing.csv"),
    ] {
        assert_eq!(v[key]["csv"], data(file), "{key}");
        assert_eq!(v[key]["file"], format!("data/{file}"));
        // Each says in its first line that it is synthetic.
        assert!(data(file).starts_with("# Synthetic"), "{file}");
    }
    assert_eq!(v["fit"]["model"], "damped-sine");
}

#[tokio::test]
async fn refusals_name_the_field_the_table_parser_names() {
    let p = "/api/analyze/pendulum-g";
    let r = "/api/analyze/restitution";
    let cases: Vec<(&str, Value, StatusCode, Value, &str)> = vec![
        (
            p,
            json!({}),
            StatusCode::BAD_REQUEST,
            json!("csv"),
            "required",
        ),
        (
            p,
            json!({"csv": 3}),
            StatusCode::BAD_REQUEST,
            json!("csv"),
            "CSV text",
        ),
        (
            p,
            json!({"csv": "L,T\n1,2\n", "model": "x"}),
            StatusCode::BAD_REQUEST,
            json!("model"),
            "unknown field",
        ),
        (
            p,
            json!([1]),
            StatusCode::BAD_REQUEST,
            Value::Null,
            "JSON object",
        ),
        (
            p,
            json!({"csv": "  \n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("csv"),
            "empty",
        ),
        (
            p,
            json!({"csv": "L [m],T [s]\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("csv"),
            "no rows",
        ),
        (
            p,
            json!({"csv": "L [m],T [s]\n1,2\n2,3,4\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("csv"),
            "line 3",
        ),
        (
            p,
            json!({"csv": "L [m],T [s]\n1,2\nabc,3\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("L"),
            "row 2: 'abc' is not a number",
        ),
        (
            p,
            json!({"csv": "L [furlongz],T [s]\n1,2\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("L"),
            "[furlongz]",
        ),
        (
            p,
            json!({"csv": "length [m],T [s]\n1,2\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("L"),
            "needs a column 'L'",
        ),
        (
            p,
            json!({"csv": "L [m],T [s]\n1,-2\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("T"),
            "row 1",
        ),
        (
            p,
            json!({"csv": "L [m],N,total [s]\n1,2.5,5\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("N"),
            "whole number",
        ),
        (
            p,
            json!({"csv": "L [m],T [kg]\n1,2\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("T"),
            "[kg]",
        ),
        (
            r,
            json!({"csv": "h_drop [m],h_rebound [m]\n1,1.5\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("h_rebound"),
            "row 1",
        ),
        (
            r,
            json!({"csv": "h_drop [m]\n1\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("h_rebound"),
            "needs a column",
        ),
        (
            r,
            json!({"csv": "h_drop [m],h_rebound [m]\n0,0\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("h_drop"),
            "positive",
        ),
        (
            "/api/table",
            json!({"csv": "a,b\n1,2\n3\n"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("csv"),
            "line 3",
        ),
        (
            "/api/table",
            json!({"text": "a\n1\n"}),
            StatusCode::BAD_REQUEST,
            json!("text"),
            "unknown field",
        ),
    ];
    for (uri, body, status, field, words) in cases {
        let (s, f, message) = refusal(uri, body.to_string()).await;
        assert_eq!((s, &f), (status, &field), "{uri} {body}: {message}");
        assert!(
            message.contains(words),
            "{uri} {body}: '{message}' lacks '{words}'"
        );
    }
    let (s, f, message) = refusal(p, "not json").await;
    assert_eq!((s, f), (StatusCode::BAD_REQUEST, Value::Null), "{message}");
    // The body limit is the server's.
    let big = json!({ "csv": "L,T\n".to_string() + &"1,2\n".repeat(20_000) }).to_string();
    assert!(big.len() > dynlab_web::BODY_LIMIT);
    let (s, _, message) = refusal(p, big).await;
    assert_eq!(s, StatusCode::PAYLOAD_TOO_LARGE, "{message}");
}

#[tokio::test]
async fn the_page_is_served_under_the_policy() {
    let request = Request::get("/analysis")
        .body(Body::empty())
        .expect("request");
    let response = app().oneshot(request).await.expect("service");
    assert_eq!(response.status(), StatusCode::OK);
    let csp = response.headers()[header::CONTENT_SECURITY_POLICY]
        .to_str()
        .expect("ascii")
        .to_string();
    assert!(
        csp.contains("script-src 'self'") && !csp.contains("unsafe-inline"),
        "{csp}"
    );
    let html = response
        .into_body()
        .collect()
        .await
        .expect("body")
        .to_bytes();
    let html = String::from_utf8_lossy(&html);
    assert!(html.contains("/assets/analysis.js"), "{html}");
    assert!(
        !html.contains("<script>") && !html.contains("style="),
        "no inline script or style"
    );
}

#[tokio::test]
async fn a_table_without_amplitudes_is_the_small_angle_limit() {
    // No theta0 column: g = 4π² L / T² (the library's small-angle limit).
    let v = post_csv("/api/analyze/pendulum-g", "L [m],T [s]\n1,2\n").await;
    let g = v["trials"][0]["g_corrected"].as_f64().unwrap();
    let expected = 4.0 * std::f64::consts::PI.powi(2) / 4.0;
    assert!((g - expected).abs() < 1e-9 * expected, "{g} vs {expected}");
}
