//! The API through the router, without a socket: every answer is compared with what the
//! library computes by its own path (`report::json`, `view::plots`, `view::animate`,
//! `report::write_csv`), and every refusal is checked for its status and field.

use axum::body::Body;
use axum::http::{HeaderMap, Request, StatusCode, header};
use dynlab_activities::{Numerics, all, find, report, view};
use dynlab_core::Method;
use dynlab_web::{DEFAULT_SAMPLES, Limits, MAX_SAMPLES, MAX_STEPS, app, app_with, default_samples};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

struct Answer {
    status: StatusCode,
    headers: HeaderMap,
    bytes: Vec<u8>,
}

impl Answer {
    fn json(&self) -> Value {
        serde_json::from_slice(&self.bytes).unwrap_or_else(|e| {
            panic!(
                "not JSON ({e}): {}",
                String::from_utf8_lossy(&self.bytes[..self.bytes.len().min(300)])
            )
        })
    }

    /// A refusal: the status, and the `{"error", "field"}` body's field.
    fn refusal(&self) -> (StatusCode, Value, String) {
        let v = self.json();
        let error = v["error"].as_str().expect("error is a string").to_string();
        assert!(!error.is_empty());
        assert_eq!(v.as_object().map(|o| o.len()), Some(2), "{v}");
        (self.status, v["field"].clone(), error)
    }
}

async fn call(method: &str, uri: &str, body: impl Into<Body>) -> Answer {
    call_on(app(), method, uri, body).await
}

async fn call_on(service: axum::Router, method: &str, uri: &str, body: impl Into<Body>) -> Answer {
    let request = Request::builder()
        .method(method)
        .uri(uri)
        .header(header::CONTENT_TYPE, "application/json")
        .body(body.into())
        .expect("request");
    let response = service.oneshot(request).await.expect("infallible service");
    let status = response.status();
    let headers = response.headers().clone();
    let bytes = response
        .into_body()
        .collect()
        .await
        .expect("body")
        .to_bytes()
        .to_vec();
    Answer {
        status,
        headers,
        bytes,
    }
}

async fn get(uri: &str) -> Answer {
    call("GET", uri, Body::empty()).await
}

async fn post(uri: &str, body: Value) -> Answer {
    call("POST", uri, body.to_string()).await
}

/// The response without the keys the web adds, i.e. what `report::json` should equal.
fn report_part(mut v: Value) -> Value {
    let o = v.as_object_mut().expect("object");
    for k in ["plots", "scene", "samples"] {
        assert!(o.remove(k).is_some(), "response lacks {k}");
    }
    v
}

fn numerics(samples: usize) -> Numerics {
    Numerics {
        samples: Some(samples),
        ..Numerics::default()
    }
}

#[tokio::test]
async fn list_names_the_seven_activities_in_order() {
    let a = get("/api/activities").await;
    assert_eq!(a.status, StatusCode::OK);
    let v = a.json();
    let items = v.as_array().expect("array");
    assert_eq!(items.len(), 7);
    for (item, act) in items.iter().zip(all()) {
        assert_eq!(item["id"], act.id());
        assert_eq!(item["title"], act.title());
        assert_eq!(item["summary"], act.summary());
    }
}

#[tokio::test]
async fn detail_carries_the_parameter_table_results_and_plots() {
    for act in all() {
        let a = get(&format!("/api/activities/{}", act.id())).await;
        assert_eq!(a.status, StatusCode::OK, "{}", act.id());
        let v = a.json();
        assert_eq!(v["statement"], act.statement());
        let params = v["params"].as_array().expect("params");
        assert_eq!(params.len(), act.params().len());
        for (p, spec) in params.iter().zip(act.params()) {
            assert_eq!(p["name"], spec.name);
            assert_eq!(p["symbol"], spec.symbol);
            assert_eq!(p["unit"], *spec.unit());
            assert_eq!(p["default"], spec.default_text());
            assert_eq!(p["range"], spec.range_text());
            assert_eq!(p["meaning"], spec.meaning);
            assert!(
                ["quantity", "integer", "list", "choice"].contains(&p["kind"].as_str().unwrap())
            );
        }
        let results = v["results"].as_array().expect("results");
        let keys: Vec<&str> = results.iter().map(|r| r["key"].as_str().unwrap()).collect();
        let want: Vec<&str> = act.results().iter().map(|r| r.key).collect();
        assert_eq!(keys, want);
        for (r, spec) in results.iter().zip(act.results()) {
            assert_eq!(r["unit"], spec.unit);
        }
        let plots: Vec<(&str, &str)> = v["plots"]
            .as_array()
            .expect("plots")
            .iter()
            .map(|p| (p["id"].as_str().unwrap(), p["title"].as_str().unwrap()))
            .collect();
        let want: Vec<(&str, &str)> = act.plots().iter().map(|p| (p.id, p.title)).collect();
        assert_eq!(plots, want);
        assert_eq!(v["numerics"]["samples"], default_samples(*act));
    }
}

#[tokio::test]
async fn default_runs_equal_report_json_and_the_clis_numbers() {
    for act in all() {
        let a = post(&format!("/api/activities/{}/run", act.id()), json!({})).await;
        assert_eq!(a.status, StatusCode::OK, "{}", act.id());
        let v = a.json();
        assert_eq!(v["samples"], default_samples(*act));
        let p = act.defaults();
        let n = numerics(default_samples(*act));
        let outcome = act.run(&p, &n).expect("default run");
        assert_eq!(
            report_part(v.clone()),
            report::json(*act, &p, &n, &outcome),
            "{}",
            act.id()
        );
        // The CLI runs without samples; sampling the time series must not change a result.
        let cli = act.run(&p, &Numerics::default()).expect("cli run");
        let cli_json = report::json(*act, &p, &Numerics::default(), &cli);
        assert_eq!(v["results"], cli_json["results"], "{}", act.id());

        // Plots and scene: as many as the library draws, with the same data.
        let plots = view::plots(*act, &p, &outcome);
        assert_eq!(v["plots"].as_array().unwrap().len(), act.plots().len());
        assert_eq!(v["plots"], serde_json::to_value(&plots).unwrap());
        let scene = view::animate(*act, &p, &outcome);
        assert_eq!(
            v["scene"]["frames"].as_array().unwrap().len(),
            scene.frames.len()
        );
        assert!(!scene.frames.is_empty(), "{}", act.id());
        // The fixed shapes followed by each frame's own are the library's backdrop and
        // frame.
        let fixed = v["scene"]["fixed"].as_array().expect("fixed").clone();
        for (sent, want) in v["scene"]["frames"]
            .as_array()
            .unwrap()
            .iter()
            .zip(&scene.frames)
        {
            let mut shapes = fixed.clone();
            shapes.extend(sent["shapes"].as_array().expect("shapes").iter().cloned());
            let library: Vec<&view::Shape> = scene.backdrop.iter().chain(&want.shapes).collect();
            assert_eq!(
                Value::Array(shapes),
                serde_json::to_value(&library).unwrap(),
                "{}",
                act.id()
            );
            assert_eq!(sent["t"], json!(want.t));
        }
        assert_eq!(v["scene"]["bounds"], json!(scene.bounds));
        assert_eq!(
            v["scene"]["trails"],
            serde_json::to_value(&scene.trails).unwrap()
        );
        assert_eq!(v["scene"]["speed"], json!(scene.speed));
    }
}

#[test]
fn slow_motion_activities_take_more_samples() {
    for act in all() {
        let n = default_samples(*act);
        if act.playback_speed() < 1.0 {
            assert!(n > DEFAULT_SAMPLES && n <= 1200, "{}: {n}", act.id());
        } else {
            assert_eq!(n, DEFAULT_SAMPLES, "{}", act.id());
        }
    }
    assert_eq!(default_samples(find("slider-crank").unwrap()), 1200);
}

#[tokio::test]
async fn samples_set_the_frames_of_the_animation() {
    let v = post(
        "/api/activities/elastic-pendulum/run",
        json!({"samples": 50}),
    )
    .await
    .json();
    assert_eq!(v["scene"]["frames"].as_array().unwrap().len(), 50);
    assert_eq!(
        v["plots"][0]["series"][0]["x"].as_array().unwrap().len(),
        50
    );
    let t = v["scene"]["frames"][49]["t"].as_f64().unwrap();
    let t1 = v["scene"]["frames"][1]["t"].as_f64().unwrap();
    assert!((t / t1 - 49.0).abs() < 1e-9, "equally spaced frames");
}

#[tokio::test]
async fn units_as_strings_equal_si_numbers() {
    let uri = "/api/activities/elastic-pendulum/run";
    // (k = 12 N/m with m = 0.3 kg would keep k/m and so the answers.)
    let text = post(uri, json!({"params": {"k": "12 N/m", "m": "200 g"}}))
        .await
        .json();
    let si = post(uri, json!({"params": {"k": 12, "m": 0.2}}))
        .await
        .json();
    assert_eq!(text["params"]["k"], 12.0);
    assert_eq!(text["params"]["m"], 0.2);
    assert_eq!(text["results"], si["results"]);
    // And both equal the library's run with the CLI's --set.
    let act = find("elastic-pendulum").unwrap();
    let p = dynlab_activities::params_from_text(act, ["k=12", "m=0.2"]).unwrap();
    let n = numerics(DEFAULT_SAMPLES);
    let outcome = act.run(&p, &n).unwrap();
    assert_eq!(report_part(si), report::json(act, &p, &n, &outcome));
    assert_ne!(
        text["results"],
        post(uri, json!({})).await.json()["results"],
        "changing k and m changes the answers"
    );
}

#[tokio::test]
async fn fixed_step_numerics_reach_the_solver() {
    let act = find("elastic-pendulum").unwrap();
    let v = post(
        "/api/activities/elastic-pendulum/run",
        json!({"method": "rk4", "dt": "2 ms", "samples": 100}),
    )
    .await
    .json();
    assert_eq!(v["method"], json!({"name": "rk4", "dt": 0.002}));
    let n = Numerics {
        method: Method::Rk4,
        dt: Some(0.002),
        samples: Some(100),
        ..Numerics::default()
    };
    let p = act.defaults();
    let outcome = act.run(&p, &n).unwrap();
    assert_eq!(report_part(v), report::json(act, &p, &n, &outcome));
    // A fixed-step method without dt takes the CLI's 1 ms.
    let v = post(
        "/api/activities/elastic-pendulum/run",
        json!({"method": "euler"}),
    )
    .await
    .json();
    assert_eq!(v["method"], json!({"name": "euler", "dt": 0.001}));
    let v = post(
        "/api/activities/elastic-pendulum/run",
        json!({"method": "dopri5", "rtol": 1e-6, "atol": 1e-9}),
    )
    .await
    .json();
    assert_eq!(
        v["method"],
        json!({"name": "dopri5", "rtol": 1e-6, "atol": 1e-9})
    );
}

#[tokio::test]
async fn lists_accept_arrays_and_text() {
    let uri = "/api/activities/stacked-balls/run";
    let a = post(
        uri,
        json!({"params": {"n": 2, "m": [0.6, "60 g"], "e": "0.8,0.85"}}),
    )
    .await;
    assert_eq!(
        a.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&a.bytes)
    );
    let v = a.json();
    assert_eq!(v["params"]["m"], json!([0.6, 0.06]));
    assert_eq!(v["params"]["e"], json!([0.8, 0.85]));
}

#[tokio::test]
async fn refusals_are_json_with_status_and_field() {
    let uri = "/api/activities/elastic-pendulum/run";
    let cases: Vec<(&str, StatusCode, Value, &str)> = vec![
        (
            "{\"params\": ",
            StatusCode::BAD_REQUEST,
            Value::Null,
            "not JSON",
        ),
        (
            "[1, 2]",
            StatusCode::BAD_REQUEST,
            Value::Null,
            "JSON object",
        ),
        (
            "\"k=12\"",
            StatusCode::BAD_REQUEST,
            Value::Null,
            "JSON object",
        ),
        (
            r#"{"metod": "rk4"}"#,
            StatusCode::BAD_REQUEST,
            json!("metod"),
            "did you mean 'method'",
        ),
        (
            r#"{"params": [12]}"#,
            StatusCode::BAD_REQUEST,
            json!("params"),
            "object",
        ),
        (
            r#"{"params": {"kk": 12}}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("kk"),
            "unknown parameter",
        ),
        (
            r#"{"params": {"k": "12 kg"}}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("k"),
            "",
        ),
        (
            r#"{"params": {"k": -1}}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("k"),
            "must be",
        ),
        (
            r#"{"params": {"k": true}}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("k"),
            "number",
        ),
        (
            r#"{"params": {"k": "twelve"}}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("k"),
            "",
        ),
        (
            r#"{"samples": 5001}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("samples"),
            "5000",
        ),
        (
            r#"{"samples": 1}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("samples"),
            "",
        ),
        (
            r#"{"samples": 2.5}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("samples"),
            "",
        ),
        (
            r#"{"method": "rk5"}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("method"),
            "rk4",
        ),
        (
            r#"{"dt": -0.001}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("dt"),
            "positive",
        ),
        (
            r#"{"dt": "1 kg"}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("dt"),
            "",
        ),
        (
            r#"{"rtol": 0}"#,
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("rtol"),
            "positive",
        ),
    ];
    assert_eq!(MAX_SAMPLES, 5000);
    for (body, status, field, words) in cases {
        let (s, f, e) = call("POST", uri, body.to_string()).await.refusal();
        assert_eq!((s, &f), (status, &field), "{body}: {e}");
        assert!(e.contains(words), "{body}: '{e}' lacks '{words}'");
    }
    // The wrong dimension is explained as such.
    let (_, _, e) = post(uri, json!({"params": {"k": "12 kg"}})).await.refusal();
    assert!(
        e.to_lowercase().contains("stiffness") || e.contains("N/m"),
        "{e}"
    );
}

#[tokio::test]
async fn cross_checks_of_the_activity_are_applied() {
    // stacked-balls: two masses for three balls is refused by Activity::check, not by a
    // single parameter's range.
    let (s, f, e) = post(
        "/api/activities/stacked-balls/run",
        json!({"params": {"n": 3, "m": [0.6, 0.06]}}),
    )
    .await
    .refusal();
    assert_eq!(s, StatusCode::UNPROCESSABLE_ENTITY, "{e}");
    assert!(f.is_string(), "{e}");
    let act = find("stacked-balls").unwrap();
    let p = dynlab_activities::params_from_text(act, ["n=3", "m=0.6,0.06"]);
    assert_eq!(p.err().map(|e| e.field), f.as_str().map(str::to_string));
}

#[tokio::test]
async fn unknown_activities_and_routes_are_404_json() {
    let (s, f, e) = post("/api/activities/elastic-pendulm/run", json!({}))
        .await
        .refusal();
    assert_eq!((s, f), (StatusCode::NOT_FOUND, Value::Null));
    assert!(
        e.to_lowercase().contains("did you mean 'elastic-pendulum'"),
        "{e}"
    );
    let (s, _, _) = get("/api/activities/nope").await.refusal();
    assert_eq!(s, StatusCode::NOT_FOUND);
    let (s, _, _) = get("/api/nothing-here").await.refusal();
    assert_eq!(s, StatusCode::NOT_FOUND);
    let a = get("/activities/nope").await;
    assert_eq!(a.status, StatusCode::NOT_FOUND);
    assert!(String::from_utf8_lossy(&a.bytes).contains("<html"));
}

#[tokio::test]
async fn large_bodies_are_refused_with_413_json() {
    let big = format!(r#"{{"params": {{"k": "{}"}}}}"#, "1".repeat(70 * 1024));
    let (s, f, e) = call("POST", "/api/activities/elastic-pendulum/run", big)
        .await
        .refusal();
    assert_eq!((s, f), (StatusCode::PAYLOAD_TOO_LARGE, Value::Null), "{e}");
}

#[tokio::test]
async fn csv_download_is_the_library_csv() {
    let a = post("/api/activities/whirling-mass/csv", json!({"samples": 20})).await;
    assert_eq!(a.status, StatusCode::OK);
    assert!(
        a.headers[header::CONTENT_TYPE]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    let act = find("whirling-mass").unwrap();
    let p = act.defaults();
    let outcome = act.run(&p, &numerics(20)).unwrap();
    let mut want = Vec::new();
    report::write_csv(&outcome.table, &mut want).unwrap();
    assert_eq!(a.bytes, want);
    assert_eq!(String::from_utf8_lossy(&a.bytes).lines().count(), 21);
}

#[tokio::test]
async fn xlsx_download_holds_the_runs_numbers() {
    use calamine::{Data, Reader, Xlsx};
    let a = post(
        "/api/activities/elastic-pendulum/xlsx",
        json!({"params": {"k": "12 N/m"}, "samples": 30}),
    )
    .await;
    assert_eq!(a.status, StatusCode::OK);
    assert!(
        a.headers[header::CONTENT_TYPE]
            .to_str()
            .unwrap()
            .contains("spreadsheetml")
    );
    let run = post(
        "/api/activities/elastic-pendulum/run",
        json!({"params": {"k": "12 N/m"}, "samples": 30}),
    )
    .await
    .json();
    let mut wb: Xlsx<_> = Xlsx::new(std::io::Cursor::new(a.bytes)).expect("an xlsx file");
    let results = wb.worksheet_range("Results").expect("Results sheet");
    for key in ["max_speed", "max_R", "slack_t"] {
        let row = results
            .rows()
            .find(|r| r[0] == Data::String(key.into()))
            .unwrap_or_else(|| panic!("no row {key}"));
        assert_eq!(
            Some(row[1].clone()),
            run["results"][key].as_f64().map(Data::Float),
            "{key}"
        );
    }
    // The table sheet: a header and one row per sample.
    assert_eq!(wb.worksheet_range("Table").expect("Table").height(), 31);
    // Refusals as for a run.
    let (s, f, _) = post(
        "/api/activities/elastic-pendulum/xlsx",
        json!({"params": {"k": -1}}),
    )
    .await
    .refusal();
    assert_eq!((s, f), (StatusCode::UNPROCESSABLE_ENTITY, json!("k")));
}

#[tokio::test]
async fn pages_assets_and_security_headers() {
    for uri in ["/", "/activities/slider-crank"] {
        let a = get(uri).await;
        assert_eq!(a.status, StatusCode::OK, "{uri}");
        assert!(
            a.headers[header::CONTENT_TYPE]
                .to_str()
                .unwrap()
                .starts_with("text/html")
        );
        let csp = a.headers[header::CONTENT_SECURITY_POLICY].to_str().unwrap();
        let script = csp
            .split(';')
            .find(|d| d.trim().starts_with("script-src"))
            .expect("script-src");
        assert!(!script.contains("unsafe"), "{csp}");
        assert_eq!(a.headers[header::X_CONTENT_TYPE_OPTIONS], "nosniff");
        let html = String::from_utf8(a.bytes).unwrap();
        assert!(!html.contains("<script>"), "no inline script in {uri}");
        // Every script and stylesheet the page names is served, with its type.
        for attr in ["src=\"", "href=\""] {
            for piece in html.split(attr).skip(1) {
                let path = piece.split('"').next().unwrap();
                if !path.starts_with("/assets/") {
                    continue;
                }
                let asset = get(path).await;
                assert_eq!(asset.status, StatusCode::OK, "{path}");
                let ty = asset.headers[header::CONTENT_TYPE].to_str().unwrap();
                let want = if path.ends_with(".js") {
                    "text/javascript"
                } else if path.ends_with(".css") {
                    "text/css"
                } else {
                    ""
                };
                assert!(ty.starts_with(want), "{path}: {ty}");
            }
        }
    }
    let api = get("/api/activities").await;
    assert_eq!(api.headers[header::X_CONTENT_TYPE_OPTIONS], "nosniff");
    let lic = get("/assets/vendor/uplot-1.6.32/LICENSE").await;
    assert!(String::from_utf8_lossy(&lic.bytes).contains("MIT"));
}

#[tokio::test]
async fn runs_say_how_long_they_took() {
    let a = post("/api/activities/pendulum-g/run", json!({})).await;
    let timing = a.headers["server-timing"].to_str().unwrap();
    let ms: f64 = timing
        .split(';')
        .find_map(|p| p.strip_prefix("dur="))
        .and_then(|d| d.parse().ok())
        .unwrap_or_else(|| panic!("no duration in {timing}"));
    assert!(ms > 0.0 && ms < 60_000.0, "{timing}");
}

#[tokio::test]
async fn a_run_beyond_the_servers_step_budget_is_refused_with_the_reason() {
    // Euler at 10 µs over 10 s is 10⁶ steps: the command line allows it, the server not.
    let a = post(
        "/api/activities/elastic-pendulum/run",
        json!({"method": "euler", "dt": 1e-5}),
    )
    .await;
    let (status, field, error) = a.refusal();
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(field, "dt");
    assert!(error.contains(&MAX_STEPS.to_string()), "{error}");
}

#[tokio::test]
async fn beyond_the_concurrency_limit_the_server_says_it_is_busy() {
    let full = app_with(Limits::new(0, 1, std::time::Duration::from_secs(10)));
    let a = call_on(full, "POST", "/api/activities/pendulum-g/run", "{}").await;
    let (status, field, error) = a.refusal();
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
    assert_eq!(field, Value::Null);
    assert!(error.contains("busy"), "{error}");
    assert_eq!(a.headers[header::RETRY_AFTER], "1");
    // The pages and the parameter tables do not wait for a worker.
    let full = app_with(Limits::new(0, 1, std::time::Duration::from_secs(10)));
    let d = call_on(full, "GET", "/api/activities/pendulum-g", Body::empty()).await;
    assert_eq!(d.status, StatusCode::OK);
}

#[tokio::test]
async fn a_run_that_waited_out_its_time_limit_is_told_the_server_is_busy() {
    let hasty = app_with(Limits::new(8, 1, std::time::Duration::ZERO));
    let a = call_on(hasty, "POST", "/api/activities/slider-crank/run", "{}").await;
    let (status, _, error) = a.refusal();
    assert_eq!(status, StatusCode::SERVICE_UNAVAILABLE);
    assert!(error.contains("busy") && error.contains("limit"), "{error}");
    assert_eq!(a.headers[header::RETRY_AFTER], "1");
}

/// A model whose every step is slow (300 sines in its force) and whose fixed-step run,
/// within the server's step limit, computes for seconds.
fn slow_run() -> String {
    let force: Vec<String> = (0..300).map(|k| format!("sin(x + {k})")).collect();
    let model = format!(
        "[model]\nid = \"slow\"\nt_end = \"150 s\"\n[params]\na = 0.001\n\
         [state]\nx = 1\nv = 0\n[equations]\n\"x'\" = \"v\"\n\
         \"v'\" = \"-a*({})\"\n",
        force.join(" + ")
    );
    json!({"model": model, "method": "rk4", "dt": 1e-3, "samples": 50}).to_string()
}

/// A default pendulum-g run on `service` is computed (a worker was free for it).
async fn cheap_run_is_computed(service: axum::Router) {
    let b = call_on(service, "POST", "/api/activities/pendulum-g/run", "{}").await;
    let body = String::from_utf8_lossy(&b.bytes);
    assert_eq!(b.status, StatusCode::OK, "{body}");
}

/// Issue 18, findings 2 and 3: a request whose work outlasts the time limit is refused at
/// the limit, and its work stops there, so the worker is free for the next request.
/// Before, the work went on after its 503 and kept the worker.
#[tokio::test]
async fn work_past_the_time_limit_stops_and_frees_its_worker() {
    let limit = std::time::Duration::from_secs(1);
    let one_worker = app_with(Limits::new(8, 1, limit));
    let t0 = std::time::Instant::now();
    let a = call_on(one_worker.clone(), "POST", "/api/models/run", slow_run()).await;
    let took = t0.elapsed();
    let (status, _, error) = a.refusal();
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{error}");
    assert!(error.contains("time limit of 1 s"), "{error}");
    assert!(
        took < std::time::Duration::from_secs(3),
        "answered after {took:?}"
    );
    // The worker is free at once: a run right after is computed, not refused as busy.
    cheap_run_is_computed(one_worker).await;
}

/// Finding 3: a fit with t_end = 9000 s held its worker for about 100 s (every run went
/// there with the core's 10⁶ steps); its runs now stop at the last measurement, so it is
/// answered at once, with the estimate of the same fit at a short span.
#[tokio::test]
async fn a_fit_with_a_long_time_span_is_answered_at_once() {
    let fit = |t_end: f64| {
        json!({
            "columns": [
                {"name": "t", "unit": "s", "values": [0, 0.5, 1, 1.5, 2]},
                {"name": "R", "unit": "m", "values": [0.5, 0.52, 0.55, 0.5, 0.48]},
            ],
            "x": "t", "y": "R",
            "activity": "elastic-pendulum", "estimate": ["k"], "params": {"t_end": t_end},
        })
    };
    let t0 = std::time::Instant::now();
    let long = post("/api/fit/activity", fit(9000.0)).await;
    assert!(
        t0.elapsed() < std::time::Duration::from_secs(5),
        "{:?}",
        t0.elapsed()
    );
    let short = post("/api/fit/activity", fit(2.5)).await;
    assert_eq!(long.status, StatusCode::OK);
    assert_eq!(short.status, StatusCode::OK);
    let k = |a: &Answer| a.json()["params"][0]["value"].as_f64().unwrap_or(f64::NAN);
    assert!(
        (k(&long) - k(&short)).abs() <= 1e-9 * k(&short),
        "{} {}",
        k(&long),
        k(&short)
    );
}

/// A request whose client goes away (its future is dropped) cancels its work.
#[tokio::test]
async fn a_request_dropped_before_its_answer_stops_its_work() {
    let one_worker = app_with(Limits::new(8, 1, std::time::Duration::from_secs(30)));
    let dropped = tokio::time::timeout(
        std::time::Duration::from_millis(200),
        call_on(one_worker.clone(), "POST", "/api/models/run", slow_run()),
    )
    .await;
    assert!(dropped.is_err(), "the slow run should still be running");
    // Its worker comes free within a moment (the solver checks every 256 steps); the run
    // alone would have held it for seconds more.
    let t0 = std::time::Instant::now();
    cheap_run_is_computed(one_worker).await;
    assert!(
        t0.elapsed() < std::time::Duration::from_secs(1),
        "the next run waited {:?} for the dropped request's worker",
        t0.elapsed()
    );
}

// ---- POST /api/fit and the video page ----

/// A falling body's y(t) with a deterministic ±2 mm "measurement" scatter.
fn fall_table() -> (Vec<f64>, Vec<f64>) {
    let t: Vec<f64> = (0..30).map(|k| k as f64 / 30.0).collect();
    let y = t
        .iter()
        .enumerate()
        .map(|(k, &t)| 1.5 + 0.2 * t - 4.905 * t * t + 0.002 * ((k as f64) * 2.3).sin())
        .collect();
    (t, y)
}

fn fit_body(t: &[f64], y: &[f64], model: &str) -> Value {
    json!({
        "columns": [{"name": "t", "unit": "s", "values": t}, {"name": "y", "unit": "m", "values": y}],
        "x": "t", "y": "y", "model": model,
    })
}

#[tokio::test]
async fn fit_answers_the_librarys_parameters_with_units_and_residuals() {
    let (t, y) = fall_table();
    let a = post("/api/fit", fit_body(&t, &y, "poly2")).await;
    assert_eq!(a.status, StatusCode::OK);
    let v = a.json();
    let want =
        dynlab_analysis::fit::fit(dynlab_analysis::fit::Model::Poly(2), &t, &y).expect("fit");
    let params = v["params"].as_array().expect("params");
    assert_eq!(params.len(), 3);
    for (p, w) in params.iter().zip(&want.params) {
        assert_eq!(p["name"], w.name.as_str());
        assert_eq!(p["value"].as_f64(), Some(w.value), "{p}");
        assert_eq!(p["sigma"].as_f64(), Some(w.sigma), "{p}");
    }
    let units: Vec<&str> = params
        .iter()
        .map(|p| p["unit"].as_str().expect("unit"))
        .collect();
    assert_eq!(units, ["m", "m/s", "m/s^2"]);
    // g/2 back within its σ-sized neighbourhood of the truth, with a small σ.
    let c2 = params[2]["value"].as_f64().expect("c2");
    assert!((c2 + 4.905).abs() < 0.02, "c2 = {c2}");
    // Residuals are y − f(t) at every point, recomputed here from the parameters.
    let r = v["residuals"].as_array().expect("residuals");
    assert_eq!(r.len(), t.len());
    for (i, ri) in r.iter().enumerate() {
        assert!((ri.as_f64().expect("r") - (y[i] - want.predict(t[i]))).abs() < 1e-12);
    }
    assert_eq!(v["dof"], json!(t.len() - 3));
    assert_eq!(v["s"].as_f64(), Some(want.s));
    let curve = &v["curve"];
    assert_eq!(curve["x"].as_array().map(Vec::len), Some(200));
    assert_eq!(curve["x"][0].as_f64(), Some(0.0));
    assert_eq!(curve["x"][199].as_f64(), t.last().copied());
    assert!((curve["y"][0].as_f64().expect("y0") - want.predict(0.0)).abs() < 1e-12);
    assert_eq!(v["formula"], "y = c0 + c1 x + c2 x^2");
}

#[tokio::test]
async fn fit_of_a_swing_gives_its_angular_frequency() {
    let t: Vec<f64> = (0..90).map(|k| k as f64 / 30.0).collect();
    let th: Vec<f64> = t
        .iter()
        .map(|&t| 20.0 * (3.5 * t + 1.2).sin() + 0.3)
        .collect();
    let mut body = fit_body(&t, &th, "sine");
    body["columns"][1] = json!({"name": "theta", "unit": "deg", "values": th});
    body["y"] = json!("theta");
    let a = post("/api/fit", body).await;
    assert_eq!(
        a.status,
        StatusCode::OK,
        "{}",
        String::from_utf8_lossy(&a.bytes)
    );
    let v = a.json();
    let omega = v["params"]
        .as_array()
        .and_then(|ps| ps.iter().find(|p| p["name"] == "omega"))
        .expect("omega");
    assert!(
        (omega["value"].as_f64().expect("ω") - 3.5).abs() < 1e-6,
        "{omega}"
    );
    assert_eq!(omega["unit"], "rad/s");
}

#[tokio::test]
async fn fit_refusals_name_their_field() {
    let (t, y) = fall_table();
    let cases: Vec<(Value, StatusCode, Value)> = vec![
        (
            fit_body(&t, &y, "cubic"),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("model"),
        ),
        (
            {
                let mut b = fit_body(&t, &y, "line");
                b["y"] = json!("z");
                b
            },
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("y"),
        ),
        (
            {
                let mut b = fit_body(&t, &y, "line");
                b["columns"][1]["values"][3] = json!("4.2");
                b
            },
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("y"),
        ),
        (
            fit_body(&t[..3], &y[..3], "poly2"),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("y"),
        ),
        (
            fit_body(&t, &y[..5], "line"),
            StatusCode::UNPROCESSABLE_ENTITY,
            json!("y"),
        ),
        (
            {
                let mut b = fit_body(&t, &y, "line");
                b["weights"] = json!([1]);
                b
            },
            StatusCode::BAD_REQUEST,
            json!("weights"),
        ),
        (
            json!({"x": "t", "y": "y", "model": "line"}),
            StatusCode::BAD_REQUEST,
            json!("columns"),
        ),
        (json!([1, 2]), StatusCode::BAD_REQUEST, Value::Null),
    ];
    for (body, status, field) in cases {
        let a = post("/api/fit", body.clone()).await;
        let (s, f, e) = a.refusal();
        assert_eq!((s, &f), (status, &field), "{e} for {body}");
    }
    let a = call("POST", "/api/fit", "{not json").await;
    assert_eq!(a.refusal().0, StatusCode::BAD_REQUEST);
    // The server's body limit holds here too.
    let many: Vec<f64> = (0..20_000).map(|k| k as f64 * 1.000_000_1).collect();
    let a = post("/api/fit", fit_body(&many, &many, "line")).await;
    assert_eq!(a.refusal().0, StatusCode::PAYLOAD_TOO_LARGE);
}

#[tokio::test]
async fn video_page_and_its_scripts_are_served_under_the_policy() {
    let a = get("/video").await;
    assert_eq!(a.status, StatusCode::OK);
    let html = String::from_utf8(a.bytes.clone()).expect("utf-8");
    for script in [
        "/assets/tracker.js",
        "/assets/video.js",
        "/assets/charts.js",
    ] {
        assert!(html.contains(script), "{script}");
        let s = get(script).await;
        assert_eq!(s.status, StatusCode::OK, "{script}");
        assert!(
            s.headers[header::CONTENT_TYPE]
                .to_str()
                .expect("type")
                .starts_with("text/javascript")
        );
    }
    // No inline script or style on the page; local videos play through blob: URLs.
    assert!(
        !html.contains("<script>") && !html.contains("style="),
        "inline code"
    );
    let csp = a.headers[header::CONTENT_SECURITY_POLICY]
        .to_str()
        .expect("csp");
    assert!(csp.contains("media-src 'self' blob:"), "{csp}");
    assert!(csp.contains("script-src 'self';"), "{csp}");
    // Linked from the index.
    let index = String::from_utf8(get("/").await.bytes).expect("utf-8");
    assert!(index.contains("href=\"/video\""));
}

#[test]
fn a_parsed_run_carries_the_servers_time_limit_per_solve() {
    // Outside a request's budget (the fuzz target, a library user) a solve still stops at
    // the server's 10 s; inside one, the budget stops it at the server's limit
    // (`work_past_the_time_limit_stops_and_frees_its_worker`).
    let a = find("elastic-pendulum").unwrap();
    let req = dynlab_web::RunRequest::parse(a, b"{}").unwrap();
    assert_eq!(req.numerics.max_seconds, Some(10.0));
    let (deadline, seconds) = req.numerics.options().deadline.expect("a deadline");
    assert_eq!(seconds, 10.0);
    assert!(deadline > std::time::Instant::now());
}

// ---- Issue 18: budgets and refusals that name their field ----

/// Finding 7: a run that cannot be computed names the field to change, never null.
#[tokio::test]
async fn a_run_that_overflows_or_needs_too_many_steps_names_its_field() {
    let uri = "/api/activities/elastic-pendulum/run";
    let cases = [
        // The time span: more steps than the server allows at any tolerance.
        (json!({"params": {"t_end": 1e300}}), "t_end", "200000 steps"),
        // k·x/m overflows at the first step: k is 10^307 times its default.
        (json!({"params": {"k": 1e308}}), "k", "not finite"),
        // Euler at a large step diverges: the step is at fault.
        (
            json!({"method": "euler", "dt": 0.05, "params": {"t_end": 1000}}),
            "dt",
            "not finite",
        ),
    ];
    for (body, field, says) in cases {
        let (status, f, error) = post(uri, body.clone()).await.refusal();
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{body}: {error}");
        assert_eq!(f, field, "{body}: {error}");
        assert!(error.contains(says), "{body}: {error}");
    }
}

/// Finding 7: a 405 is a JSON refusal naming the methods the route takes.
#[tokio::test]
async fn a_wrong_method_is_a_json_refusal_with_the_allowed_methods() {
    for (method, uri, allowed) in [
        ("GET", "/api/activities/elastic-pendulum/run", "POST"),
        ("DELETE", "/api/activities", "GET, HEAD"),
        ("PUT", "/api/fit", "POST"),
    ] {
        let a = call(method, uri, Body::empty()).await;
        let (status, _, error) = a.refusal();
        assert_eq!(status, StatusCode::METHOD_NOT_ALLOWED, "{method} {uri}");
        assert!(error.contains(&format!("takes {allowed}")), "{error}");
        assert_eq!(a.headers[header::ALLOW], allowed);
    }
}

/// Finding 9: a body that is not declared JSON is refused before anything is read or
/// computed (a form post from another site's page cannot start work here).
#[tokio::test]
async fn a_body_not_declared_json_is_refused_on_every_api_route() {
    let routes = [
        "/api/activities/elastic-pendulum/run",
        "/api/activities/elastic-pendulum/csv",
        "/api/activities/elastic-pendulum/xlsx",
        "/api/models/detail",
        "/api/models/run",
        "/api/models/csv",
        "/api/models/check",
        "/api/fit",
        "/api/fit/activity",
        "/api/analyze/pendulum-g",
        "/api/analyze/restitution",
        "/api/table",
    ];
    for uri in routes {
        for content_type in [
            None,
            Some("text/plain"),
            Some("application/x-www-form-urlencoded"),
            Some("multipart/form-data; boundary=x"),
        ] {
            let mut request = Request::builder().method("POST").uri(uri);
            if let Some(t) = content_type {
                request = request.header(header::CONTENT_TYPE, t);
            }
            let response = app()
                .oneshot(request.body(Body::from("{}")).expect("request"))
                .await
                .expect("infallible");
            assert_eq!(
                response.status(),
                StatusCode::UNSUPPORTED_MEDIA_TYPE,
                "{uri} with {content_type:?}"
            );
            let bytes = response
                .into_body()
                .collect()
                .await
                .expect("body")
                .to_bytes();
            let v: Value = serde_json::from_slice(&bytes).expect("json");
            assert_eq!(v["field"], "Content-Type");
            assert!(
                v["error"]
                    .as_str()
                    .unwrap_or("")
                    .contains("application/json")
            );
        }
    }
    // A charset parameter is fine.
    let request = Request::post("/api/activities/pendulum-g/run")
        .header(header::CONTENT_TYPE, "Application/JSON; charset=utf-8")
        .body(Body::from("{}"))
        .expect("request");
    let response = app().oneshot(request).await.expect("infallible");
    assert_eq!(response.status(), StatusCode::OK);
}

/// Finding 7: a fit whose numbers overflow is refused naming what overflowed, never a 200
/// with `sigma: null` and `s: null`.
#[tokio::test]
async fn a_fit_that_overflows_is_refused_not_answered_with_nulls() {
    let body = json!({
        "columns": [
            {"name": "t", "values": [0, 1, 2, 3]},
            {"name": "y", "values": [1e300, -1e300, 1e300, -1e300]},
        ],
        "x": "t", "y": "y", "model": "poly2",
    });
    let (status, field, error) = post("/api/fit", body).await.refusal();
    assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{error}");
    assert_eq!(field, "y");
    assert!(error.contains("overflows"), "{error}");
}

/// Finding 7: a closed-form activity whose results overflow at an extreme parameter is
/// refused naming that parameter, not answered with null results.
#[tokio::test]
async fn results_that_overflow_are_refused_naming_the_parameter() {
    // The run, and the same run's downloads: none passes the infinity off as a number.
    for route in ["run", "csv", "xlsx"] {
        let (status, field, error) = post(
            &format!("/api/activities/slider-crank/{route}"),
            json!({"params": {"omega0": 1e200}}),
        )
        .await
        .refusal();
        assert_eq!(status, StatusCode::UNPROCESSABLE_ENTITY, "{route}: {error}");
        assert_eq!(field, "omega0", "{route}");
        assert!(error.contains("comes out"), "{route}: {error}");
    }
}
