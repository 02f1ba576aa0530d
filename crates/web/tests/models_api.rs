//! The model editor's API through the router: a model typed in the browser gives what
//! `dynlab solve` gives (the library's own report, plots and scene for the same model),
//! a Lagrangian model shows its derived equations, a check gives `dynlab check`'s report,
//! and a broken model is refused at its line and column.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use dynlab_activities::{Activity, report};
use dynlab_model::ModelActivity;
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

/// Tests here run one at a time: one of them counts the bytes the model store holds,
/// which any model loaded concurrently would change.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

async fn post(uri: &str, body: Value) -> (StatusCode, Value) {
    let request = Request::builder()
        .method("POST")
        .uri(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    let response = dynlab_web::app().oneshot(request).await.unwrap();
    let status = response.status();
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let v = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| json!({"raw": String::from_utf8_lossy(&bytes)}));
    (status, v)
}

fn example(name: &str) -> String {
    std::fs::read_to_string(format!(
        "{}/../../models/{name}",
        env!("CARGO_MANIFEST_DIR")
    ))
    .unwrap()
}

#[tokio::test]
async fn a_model_runs_as_the_library_runs_it() {
    let _serial = SERIAL.lock().await;
    let text = example("elastic-pendulum.toml");
    let (status, v) = post(
        "/api/models/run",
        json!({"model": text, "params": {"k": "12 N/m"}, "samples": 50}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{v}");
    // The same run by the library.
    let a = ModelActivity::load(&text).unwrap();
    let mut p = a.defaults();
    p.set_text("k", "12 N/m").unwrap();
    let n = dynlab_activities::Numerics {
        samples: Some(50),
        max_steps: Some(dynlab_web::MAX_STEPS),
        ..Default::default()
    };
    let out = a.run(&p, &n).unwrap();
    let expected = report::json(a, &p, &n, &out);
    assert_eq!(v["results"], expected["results"]);
    assert_eq!(v["params"]["k"], json!(12.0));
    assert_eq!(v["scene"]["frames"].as_array().unwrap().len(), 50);
    assert!(!v["plots"].as_array().unwrap().is_empty());
}

#[tokio::test]
async fn a_lagrangian_model_describes_its_derived_equations() {
    let _serial = SERIAL.lock().await;
    let (status, v) = post(
        "/api/models/detail",
        json!({"model": example("double-pendulum-lagrange.toml")}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{v}");
    assert_eq!(v["lagrangian"], true);
    assert_eq!(v["id"], "double-pendulum-lagrange");
    let derived = v["derived"].as_array().unwrap();
    assert_eq!(derived.len(), 2);
    assert!(
        derived[1]["text"]
            .as_str()
            .unwrap()
            .starts_with("L1*L2*m2*cos(theta1 - theta2)*theta1'' + L2^2*m2*theta2''"),
        "{}",
        derived[1]
    );
    assert!(
        derived[1]["latex"]
            .as_str()
            .unwrap()
            .contains(r"\ddot{\theta}_{2}")
    );
    assert!(
        derived[1]["pretty"]
            .as_str()
            .unwrap()
            .starts_with("L₁·L₂·m₂·cos(θ₁ − θ₂)·θ̈₁ + L₂²·m₂·θ̈₂ = L₁·L₂·m₂·θ̇₁²·sin(θ₁ − θ₂)"),
        "{}",
        derived[1]["pretty"]
    );
    assert!(
        v["params"]
            .as_array()
            .unwrap()
            .iter()
            .any(|p| p["name"] == "theta1_0")
    );
    assert!(v["statement"].as_str().unwrap().contains("T = KE"));
}

#[tokio::test]
async fn a_broken_model_is_refused_at_its_line_and_column() {
    let _serial = SERIAL.lock().await;
    let text = example("elastic-pendulum.toml").replace("- k/m*(R - L0)", "- kk/m*(R - L0)");
    let (status, v) = post("/api/models/run", json!({"model": text})).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["field"], "model");
    // The line of the R'' equation, at the unknown name.
    let line = text.lines().position(|l| l.contains("kk/m")).unwrap() + 1;
    assert_eq!(v["line"], json!(line));
    let col = text.lines().nth(line - 1).unwrap().find("kk").unwrap() + 1;
    assert_eq!(v["column"], json!(col));
    assert!(
        v["error"].as_str().unwrap().contains("did you mean k?"),
        "{v}"
    );
    // A parameter the model does not have, and a missing model.
    let (status, v) = post(
        "/api/models/run",
        json!({"model": example("elastic-pendulum.toml"), "params": {"kk": 3}}),
    )
    .await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["field"], "kk");
    let (status, v) = post("/api/models/run", json!({"params": {}})).await;
    assert_eq!(status, StatusCode::BAD_REQUEST);
    assert_eq!(v["field"], "model");
}

#[tokio::test]
async fn check_gives_the_command_lines_verdict() {
    let _serial = SERIAL.lock().await;
    let typed = example("double-pendulum.toml");
    let reference = example("double-pendulum-lagrange.toml");
    let (status, v) = post(
        "/api/models/check",
        json!({"model": typed, "against": reference}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{v}");
    assert_eq!(v["agree"], true);
    assert_eq!(v["points"], 1000);
    let wrong = typed.replace(
        "- m2*g*sin(theta1 - 2*theta2)",
        "+ m2*g*sin(theta1 - 2*theta2)",
    );
    assert_ne!(wrong, typed);
    let (_, v) = post(
        "/api/models/check",
        json!({"model": wrong, "against": reference}),
    )
    .await;
    assert_eq!(v["agree"], false);
    assert_eq!(v["worst"]["equation"], "theta1''");
    assert!(
        v["text"]
            .as_str()
            .unwrap()
            .contains("disagree: theta1'' is off")
    );
}

/// Issue 18, finding 5: nothing a client sends fills a store that others need. 537 models
/// with a unique 62 kB `meaning` each filled the server's 64 MB store of model names in
/// 1.8 s, and from then on every model, the examples too, was refused until a restart. A
/// model's names now live and die with its request: 1200 such models (74 MB of names)
/// are all answered, and so are the examples after them.
#[tokio::test]
async fn models_with_ever_new_names_never_lock_others_out() {
    let _serial = SERIAL.lock().await;
    let text = example("damped-oscillator.toml");
    assert!(text.contains("meaning = \"mass\""));
    let filler = "x".repeat(61 * 1024);
    for k in 0..1200 {
        let edited = text.replacen(
            "meaning = \"mass\"",
            &format!("meaning = \"mass {k} {filler}\""),
            1,
        );
        let (status, v) = post("/api/models/detail", json!({"model": edited})).await;
        assert_eq!(status, StatusCode::OK, "model {k}: {}", v["error"]);
    }
    for name in ["damped-oscillator.toml", "double-pendulum-lagrange.toml"] {
        let (status, v) = post("/api/models/run", json!({"model": example(name)})).await;
        assert_eq!(status, StatusCode::OK, "{name}: {}", v["error"]);
    }
}

#[tokio::test]
async fn the_examples_are_offered_and_load() {
    let _serial = SERIAL.lock().await;
    let request = Request::builder()
        .uri("/api/models/examples")
        .body(Body::empty())
        .unwrap();
    let response = dynlab_web::app().oneshot(request).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let v: Value = serde_json::from_slice(&bytes).unwrap();
    let list = v.as_array().unwrap();
    assert!(list.len() >= 5);
    for e in list {
        let (status, d) = post("/api/models/detail", json!({"model": e["text"]})).await;
        assert_eq!(status, StatusCode::OK, "{}: {d}", e["name"]);
    }
}

#[tokio::test]
async fn every_activity_opens_as_a_model_and_checks_against_itself() {
    let _serial = SERIAL.lock().await;
    let request = Request::builder()
        .uri("/api/models/examples")
        .body(Body::empty())
        .unwrap();
    let response = dynlab_web::app().oneshot(request).await.unwrap();
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let v: Value = serde_json::from_slice(&bytes).unwrap();
    for a in dynlab_activities::all() {
        let name = format!("activities/{}.toml", a.id());
        let e = v
            .as_array()
            .unwrap()
            .iter()
            .find(|e| e["name"] == name.as_str())
            .unwrap_or_else(|| panic!("{name} is not offered"));
        // It runs (its agreement with the built-in activity, number by number, is
        // crates/model/tests/builtin.rs).
        let (status, run) = post("/api/models/run", json!({"model": e["text"]})).await;
        assert_eq!(status, StatusCode::OK, "{name}: {run}");
        // Checked against the activity by id, the file agrees with itself.
        let (status, r) = post(
            "/api/models/check",
            json!({"model": e["text"], "against": a.id()}),
        )
        .await;
        assert_eq!(status, StatusCode::OK, "{name}: {r}");
        assert_eq!(r["agree"], true, "{name}: {}", r["text"]);
    }
}

#[tokio::test]
async fn the_model_page_is_the_activity_page_with_the_editor() {
    let request = Request::builder()
        .uri("/models")
        .body(Body::empty())
        .unwrap();
    let response = dynlab_web::app().oneshot(request).await.unwrap();
    assert_eq!(response.status(), StatusCode::OK);
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    let html = String::from_utf8(bytes.to_vec()).unwrap();
    for part in [
        "id=\"model-text\"",
        "id=\"check-run\"",
        "/assets/model.js",
        "/assets/activity.js",
        "id=\"results\"",
        "class=\"activity model-page\"",
        "<a href=\"/models\">Your model</a>",
    ] {
        assert!(html.contains(part), "{part} missing");
    }
    // model.js is loaded before activity.js (it sets the page's source).
    assert!(html.find("/assets/model.js") < html.find("/assets/activity.js"));
}

/// Issue 18, finding 4: an answer is bounded before it is computed. A 58 kB model with
/// 2000 plots asked for 5000 samples answered 398 MB; now it is refused naming
/// `samples`, with the most that fit, and the same model at that many samples runs. (500
/// plots of 4 curves: 2000 curves.)
#[tokio::test]
async fn an_answer_too_big_is_refused_before_it_is_computed() {
    let _serial = SERIAL.lock().await;
    let mut model = String::from(
        "[model]\nid = \"many-plots\"\nt_end = \"1 s\"\n[params]\nk = \"1 N/m\"\nm = \"1 kg\"\n\
         [state]\nx = \"1 m\"\nv = \"0 m/s\"\n[equations]\n\"x'\" = \"v\"\n\"v'\" = \"-k*x/m\"\n",
    );
    for i in 0..500 {
        model.push_str(&format!(
            "[[plots]]\nid = \"p{i}\"\nx = \"t\"\ny = [\"x\", \"v\", \"x\", \"v\"]\n"
        ));
    }
    assert!(model.len() < 64 * 1024, "{} bytes", model.len());
    let t0 = std::time::Instant::now();
    let (status, v) = post("/api/models/run", json!({"model": model, "samples": 5000})).await;
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{v}");
    assert_eq!(v["field"], "samples", "{v}");
    let error = v["error"].as_str().unwrap_or("");
    assert!(
        error.contains("2000 plot curves") && error.contains("limit of 200000 points"),
        "{error}"
    );
    assert!(error.contains("at most 100 samples"), "{error}");
    assert!(t0.elapsed() < std::time::Duration::from_secs(5));
    let (status, v) = post("/api/models/run", json!({"model": model, "samples": 100})).await;
    assert_eq!(status, StatusCode::OK, "{v}");
    assert_eq!(v["plots"].as_array().map(Vec::len), Some(500));
}

/// Issue 18, finding 1: the models that took the server down are answered within the time
/// limit (refused with the field and the limit, or described, the simplifier giving up
/// where it must), and a cheap request right after them is served.
#[tokio::test]
async fn models_that_blew_up_the_derivation_are_answered_within_the_limit() {
    let _serial = SERIAL.lock().await;
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../fuzz/regressions/model");
    for name in [
        "tan-nested-30-deep-in-t",
        "cos-nested-390-deep-in-t",
        "max-nested-30-deep-in-t",
        "forty-coupled-coordinates",
        "outputs-doubling-at-every-link",
    ] {
        let text = std::fs::read_to_string(dir.join(name)).expect("regression file");
        for route in ["/api/models/detail", "/api/models/run"] {
            let t0 = std::time::Instant::now();
            let (status, v) = post(route, json!({"model": text, "samples": 50})).await;
            let took = t0.elapsed();
            assert!(
                took < std::time::Duration::from_secs(10),
                "{name} on {route}: {took:?}"
            );
            assert!(
                status == StatusCode::OK || status == StatusCode::UNPROCESSABLE_ENTITY,
                "{name} on {route}: {status} {v}"
            );
            if status != StatusCode::OK {
                let field = v["field"].as_str().unwrap_or("");
                assert!(!field.is_empty(), "{name} on {route}: {v}");
            }
        }
    }
    let (status, _) = post(
        "/api/models/run",
        json!({"model": example("damped-oscillator.toml")}),
    )
    .await;
    assert_eq!(status, StatusCode::OK);
}

/// A constrained model through the web: the pendulum in Cartesian coordinates, released
/// from rest at θ0 = 120°, has the rod's tension N = m g (3 cos θ − 2 cos θ0) by energy
/// conservation: 4 m g at the bottom, m g cos θ0 at the release, and it goes through
/// zero (the string would go slack) where cos θ = (2/3) cos θ0.
#[tokio::test]
async fn a_constrained_model_runs_with_its_rod_tension() {
    let _serial = SERIAL.lock().await;
    let (status, v) = post(
        "/api/models/run",
        json!({"model": example("pendulum-cartesian.toml")}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{}", v["error"]);
    let (m, g, th0) = (0.3, 9.81, 120f64.to_radians());
    let r = &v["results"];
    let close = |key: &str, want: f64| {
        let got = r[key].as_f64().unwrap_or_else(|| panic!("no {key} in {r}"));
        assert!(
            (got - want).abs() <= 1e-6 * want.abs().max(1.0),
            "{key}: {got} against {want}"
        );
    };
    close("max_N", 4.0 * m * g);
    close("min_N", m * g * th0.cos());
    let slack = r["slack_theta"].as_f64().unwrap().abs();
    assert!(
        (slack - (2.0 / 3.0 * th0.cos()).acos()).abs() < 1e-6,
        "slack at {slack} rad"
    );
}
