//! The worksheet API through the router, without a socket: the questions answer holds no
//! key, every verdict is the one `dynlab_worksheet::check_answer` gives (computed here by
//! the library's own path, never typed), the key appears only once the history closes the
//! question, and every refusal names its field.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use dynlab_worksheet::{History, Key, KeyAnswer, Status, Worksheet, check_answer, fmt_sig};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use std::f64::consts::PI;
use tower::ServiceExt;

async fn call(method: &str, uri: &str, content_type: &str, body: String) -> (StatusCode, Value) {
    let request = Request::builder()
        .method(method)
        .uri(uri)
        .header(header::CONTENT_TYPE, content_type)
        .body(Body::from(body))
        .expect("request");
    let response = dynlab_web::app()
        .oneshot(request)
        .await
        .expect("infallible");
    let status = response.status();
    let bytes = response
        .into_body()
        .collect()
        .await
        .expect("body")
        .to_bytes();
    let v = serde_json::from_slice(&bytes)
        .unwrap_or_else(|_| Value::String(String::from_utf8_lossy(&bytes).into_owned()));
    (status, v)
}

async fn get(uri: &str) -> (StatusCode, Value) {
    call("GET", uri, "application/json", String::new()).await
}

async fn post(uri: &str, body: Value) -> (StatusCode, Value) {
    call("POST", uri, "application/json", body.to_string()).await
}

/// A refusal: its status and field, with a message.
fn refusal((status, v): (StatusCode, Value)) -> (StatusCode, String) {
    assert!(status.is_client_error(), "{status}: {v}");
    let error = v["error"].as_str().unwrap_or_default();
    assert!(!error.is_empty(), "{v}");
    (status, v["field"].as_str().unwrap_or("").to_string())
}

fn file(name: &str) -> String {
    let path = format!(
        "{}/../../worksheets/{name}.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn sheet(name: &str) -> Worksheet {
    Worksheet::load(&file(name)).expect("the worksheet loads")
}

/// A numeric question's key (SI, and as the sheet prints it), from the library.
fn numeric(key: &Key, q: &str) -> (f64, String) {
    match &key.answer(q).expect("question").answer {
        KeyAnswer::Numeric { si, text, .. } => (*si, text.clone()),
        other => panic!("{q} is not numeric: {other:?}"),
    }
}

/// The verdict the library gives, as the API should send it.
fn library(
    ws: &Worksheet,
    key: &Key,
    q: &str,
    tried: &[&str],
    answer: &str,
) -> dynlab_worksheet::Verdict {
    let mut h = History::new();
    for t in tried {
        h.push(q, t);
    }
    check_answer(ws, key, q, &h, answer).expect("check")
}

fn history(q: &str, tried: &[&str]) -> Value {
    json!({"answers": {q: tried}})
}

const BALLISTIC: &str = "/api/worksheets/ballistic-pendulum";

#[tokio::test]
async fn every_worksheet_file_is_served() {
    let mut on_disk: Vec<String> =
        std::fs::read_dir(format!("{}/../../worksheets", env!("CARGO_MANIFEST_DIR")))
            .expect("worksheets/")
            .filter_map(|e| e.ok()?.file_name().into_string().ok())
            .filter(|n| n.ends_with(".toml"))
            .collect();
    on_disk.sort();
    let mut served = dynlab_web::worksheet_files();
    served.sort();
    assert_eq!(served, on_disk);

    let (status, list) = get("/api/worksheets").await;
    assert_eq!(status, StatusCode::OK);
    let list = list.as_array().expect("array").clone();
    assert_eq!(list.len(), on_disk.len());
    for item in &list {
        let id = item["id"].as_str().expect("id");
        let ws = sheet(id);
        assert_eq!(item["activity"], ws.activity.id());
        assert_eq!(item["title"], ws.title.as_str());
        assert_eq!(item["questions"], ws.questions.len());
    }
}

/// The texts a number may be written as: the key's own text, its SI and shown values in
/// full, and rounded to 3 to 8 significant figures.
fn spellings(si: f64, text: &str, shown_unit_si: f64) -> Vec<String> {
    let shown = si / shown_unit_si;
    let number = text.split_whitespace().next().unwrap_or(text).to_string();
    let mut out = vec![
        text.to_string(),
        number,
        format!("{si}"),
        format!("{shown}"),
    ];
    for v in [si, shown] {
        for sig in 3..=8 {
            out.push(fmt_sig(v, sig));
        }
    }
    // A short number ("1.5", "100") may well be elsewhere on the sheet (a given value,
    // a tolerance); the search is for the key's digits, so keep the telling ones.
    out.retain(|s| s.trim_start_matches('-').replace(['.', '0'], "").len() >= 3);
    out.sort();
    out.dedup();
    out
}

#[tokio::test]
async fn the_questions_hold_no_key() {
    for name in dynlab_web::worksheet_files() {
        let id = name.trim_end_matches(".toml");
        let ws = sheet(id);
        for seed in [0u64, 1, 7, 42, 123_456, dynlab_web::MAX_SEED] {
            let (status, v) = get(&format!("/api/worksheets/{id}?seed={seed}")).await;
            assert_eq!(status, StatusCode::OK, "{id} {seed}: {v}");
            assert_eq!(v["seed"], seed);
            let text = v.to_string();
            let key = ws.key(seed).expect("key");
            assert_eq!(v["given"], serde_json::to_value(&key.given).expect("given"));
            assert_eq!(v["intro"], ws.fill(&key.variant(), &ws.intro));
            for (q, qk) in ws.questions.iter().zip(&key.answers) {
                let shown_q = v["questions"]
                    .as_array()
                    .expect("questions")
                    .iter()
                    .find(|x| x["id"] == q.id.as_str())
                    .expect("every question");
                for field in [
                    "key",
                    "value",
                    "answer",
                    "answer_from",
                    "plot",
                    "model_answer",
                    "mistakes",
                ] {
                    assert!(
                        shown_q.get(field).is_none(),
                        "{id} {seed} {}: has {field}",
                        q.id
                    );
                }
                match &qk.answer {
                    KeyAnswer::Numeric {
                        si,
                        text: key_text,
                        mistakes,
                        ..
                    } => {
                        let dynlab_worksheet::QuestionKind::Numeric(spec) = &q.kind else {
                            unreachable!()
                        };
                        // A key that equals a drawn value is on the sheet by right.
                        if key
                            .given
                            .iter()
                            .any(|g| (g.si - si).abs() <= 1e-12 * si.abs())
                        {
                            continue;
                        }
                        for s in spellings(*si, key_text, spec.unit.si) {
                            assert!(
                                !text.contains(&s),
                                "{id} seed {seed}: the key of {} ({key_text}) is in the answer as '{s}'",
                                q.id
                            );
                        }
                        for m in mistakes {
                            for s in spellings(m.si, &format!("{}", m.si), 1.0) {
                                assert!(!text.contains(&s), "{id} {seed}: a mistake's value {s}");
                            }
                        }
                    }
                    KeyAnswer::Text {
                        model_answer: Some(m),
                    } => {
                        assert!(
                            !text.contains(m.as_str()),
                            "{id}: the model answer of {}",
                            q.id
                        );
                    }
                    KeyAnswer::Choice { number, .. } => {
                        assert_eq!(shown_q["type"], "choice");
                        let _ = number;
                    }
                    _ => {}
                }
            }
        }
    }
}

#[tokio::test]
async fn the_form_gets_the_variant_in_its_shown_units() {
    let (_, v) = get(&format!("{BALLISTIC}?seed=3")).await;
    let ws = sheet("ballistic-pendulum");
    let variant = ws.variant(3);
    for g in &variant.given {
        assert_eq!(v["params"][&g.param], g.text.as_str(), "{}", g.param);
    }
    assert!(
        v["params"]["phi_max"]
            .as_str()
            .expect("text")
            .ends_with(" deg")
    );
    // A drawn element of a list parameter is sent as the whole list.
    let (_, v) = get("/api/worksheets/stacked-balls?seed=5").await;
    let e = v["params"]["e"].as_str().expect("the list e");
    let stacked = sheet("stacked-balls").variant(5);
    for k in 1..=3 {
        let g = stacked
            .given
            .iter()
            .find(|g| g.param == format!("e_{k}"))
            .expect("drawn");
        assert!(e.contains(&g.text), "{e} lacks {}", g.text);
    }
    assert_eq!(v["params"]["m"], "0.60, 0.06, 0.02");
}

#[tokio::test]
async fn a_wrong_answer_a_unit_mistake_and_a_right_one() {
    let ws = sheet("ballistic-pendulum");
    let seed = 3;
    let key = ws.key(seed).expect("key");
    let (omega, key_text) = numeric(&key, "omega_after");
    let url = format!("{BALLISTIC}/check");

    // Wrong: half again as much (no mistake the engine knows gives it).
    let wrong = format!("{}", 1.5 * omega);
    let (status, v) = post(
        &url,
        json!({"seed": seed, "question": "omega_after", "answer": wrong}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{v}");
    let lib = library(&ws, &key, "omega_after", &[], &wrong);
    assert_eq!(lib.status, Status::Wrong);
    assert_eq!(v["status"], "wrong");
    assert_eq!(v["message"], lib.message.as_str());
    assert_eq!(v["counted"], true);
    assert_eq!(v["attempts_left"], 2);
    assert_eq!(v["closed"], false);
    for hidden in ["key", "off_percent", "tolerance_percent"] {
        assert!(
            v.get(hidden).is_none(),
            "{hidden} before the question is closed: {v}"
        );
    }
    assert!(!v.to_string().contains(&key_text));

    // The answer in deg/s typed where rad/s are asked: diagnosed.
    let degrees = format!("{}", omega * 180.0 / PI);
    let (_, v) = post(
        &url,
        json!({"seed": seed, "question": "omega_after", "history": history("omega_after", &[&wrong]), "answer": degrees}),
    )
    .await;
    let lib = library(&ws, &key, "omega_after", &[&wrong], &degrees);
    assert_eq!(v["status"], "wrong");
    assert_eq!(v["diagnosis"]["kind"], "deg_per_s_as_rad_per_s");
    assert_eq!(v["message"], lib.message.as_str());
    assert!(v["message"].as_str().unwrap().contains("deg/s"), "{v}");
    assert_eq!(v["attempts_left"], 1);
    assert!(v.get("key").is_none());

    // Unreadable, and the wrong dimension: explained, no attempt used.
    for bad in ["fast", "3 m"] {
        let (_, v) = post(
            &url,
            json!({"seed": seed, "question": "omega_after", "history": history("omega_after", &[&wrong, &degrees]), "answer": bad}),
        )
        .await;
        assert_eq!(v["status"], "invalid", "{bad}: {v}");
        assert_eq!(v["counted"], false);
        assert_eq!(v["attempts_left"], 1);
        assert!(
            v["message"].as_str().unwrap().contains("no attempt used"),
            "{v}"
        );
        assert!(v.get("key").is_none());
    }

    // Right, in rpm: correct, with the credit of a third attempt and the key.
    let rpm = format!("{} rpm", omega * 60.0 / (2.0 * PI));
    let (_, v) = post(
        &url,
        json!({"seed": seed, "question": "omega_after", "history": history("omega_after", &[&wrong, &degrees]), "answer": rpm}),
    )
    .await;
    let lib = library(&ws, &key, "omega_after", &[&wrong, &degrees], &rpm);
    assert_eq!(lib.status, Status::Correct);
    assert_eq!(v["status"], "correct");
    assert_eq!(v["message"], lib.message.as_str());
    assert_eq!(v["credit"], json!(lib.credit));
    assert_eq!(v["key"], key_text.as_str());
    assert_eq!(v["closed"], true);
}

#[tokio::test]
async fn the_key_comes_only_after_the_last_attempt() {
    let ws = sheet("elastic-pendulum");
    let seed = 11;
    let key = ws.key(seed).expect("key");
    let (max_r, key_text) = numeric(&key, "max_R");
    let attempts = ws.question("max_R").expect("max_R").attempts as usize;
    assert!(attempts >= 2);
    let wrongs: Vec<String> = (0..attempts)
        .map(|k| format!("{} m", max_r * (1.5 + k as f64)))
        .collect();
    let url = "/api/worksheets/elastic-pendulum/check";
    for used in 0..attempts {
        let tried: Vec<&str> = wrongs[..used].iter().map(String::as_str).collect();
        let (_, v) = post(
            url,
            json!({"seed": seed, "question": "max_R", "history": history("max_R", &tried), "answer": wrongs[used]}),
        )
        .await;
        assert_eq!(v["status"], "wrong", "{v}");
        let last = used + 1 == attempts;
        assert_eq!(v.get("key").is_some(), last, "attempt {}: {v}", used + 1);
        assert_eq!(v["closed"], last);
        assert_eq!(v.to_string().contains(&key_text), last, "{v}");
        if last {
            assert_eq!(v["key"], key_text.as_str());
            assert!(v["message"].as_str().unwrap().contains("No attempts left"));
        }
    }
    // After the last attempt, nothing counts and the key stays shown.
    let all: Vec<&str> = wrongs.iter().map(String::as_str).collect();
    let (_, v) = post(
        url,
        json!({"seed": seed, "question": "max_R", "history": history("max_R", &all), "answer": format!("{max_r}")}),
    )
    .await;
    assert_eq!(v["status"], "no_attempts_left");
    assert_eq!(v["counted"], false);
    assert_eq!(v["key"], key_text.as_str());

    // The progress after a reload: each question's verdict on its last answer.
    let progress = "/api/worksheets/elastic-pendulum/progress";
    let (status, p) = post(
        progress,
        json!({"seed": seed, "history": history("max_R", &all[..1])}),
    )
    .await;
    assert_eq!(status, StatusCode::OK, "{p}");
    let row = |p: &Value, q: &str| {
        p["questions"]
            .as_array()
            .expect("questions")
            .iter()
            .find(|r| r["question"] == q)
            .expect("row")["verdict"]
            .clone()
    };
    assert_eq!(row(&p, "max_R")["status"], "wrong");
    assert_eq!(row(&p, "max_R")["attempts_left"], attempts - 1);
    assert!(row(&p, "max_R").get("key").is_none());
    assert_eq!(row(&p, "max_speed"), Value::Null);
    assert!(!p.to_string().contains(&key_text));
    let (_, p) = post(
        progress,
        json!({"seed": seed, "history": history("max_R", &all)}),
    )
    .await;
    assert_eq!(row(&p, "max_R")["key"], key_text.as_str());
    // A right answer counts its credit in the points.
    let right = format!("{max_r} m");
    let (_, p) = post(
        progress,
        json!({"seed": seed, "history": history("max_R", &[&wrongs[0], &right])}),
    )
    .await;
    let lib = library(&ws, &key, "max_R", &[&wrongs[0]], &right);
    assert_eq!(row(&p, "max_R")["status"], "correct");
    assert_eq!(p["points"], json!(lib.points));
}

#[tokio::test]
async fn refusals_name_their_field() {
    let check = format!("{BALLISTIC}/check");
    let ok = |extra: Value| {
        let mut b = json!({"seed": 1, "question": "omega_after", "answer": "2"});
        for (k, v) in extra.as_object().expect("object") {
            if v.is_null() {
                b.as_object_mut().unwrap().remove(k);
            } else {
                b[k] = v.clone();
            }
        }
        b
    };
    let cases: Vec<(Value, StatusCode, &str)> = vec![
        (
            ok(json!({"seed": null})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            ok(json!({"seed": -1})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            ok(json!({"seed": 1.5})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            ok(json!({"seed": "x"})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            ok(json!({"seed": dynlab_web::MAX_SEED + 1})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            ok(json!({"question": null})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "question",
        ),
        (
            ok(json!({"question": "omega"})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "question",
        ),
        (
            ok(json!({"question": 3})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "question",
        ),
        (
            ok(json!({"answer": null})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "answer",
        ),
        (
            ok(json!({"answer": 2.5})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "answer",
        ),
        (
            ok(json!({"history": []})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "history",
        ),
        (
            ok(json!({"history": {"answer": {}}})),
            StatusCode::BAD_REQUEST,
            "history.answer",
        ),
        (
            ok(json!({"history": {"answers": []}})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "history.answers",
        ),
        (
            ok(json!({"history": {"answers": {"nope": []}}})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "history.answers.nope",
        ),
        (
            ok(json!({"history": {"answers": {"I_O": "1"}}})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "history.answers.I_O",
        ),
        (
            ok(json!({"history": {"answers": {"I_O": [1]}}})),
            StatusCode::UNPROCESSABLE_ENTITY,
            "history.answers.I_O[0]",
        ),
        (
            ok(
                json!({"history": {"answers": {"I_O": vec!["x"; dynlab_web::MAX_HISTORY_ENTRIES + 1]}}}),
            ),
            StatusCode::UNPROCESSABLE_ENTITY,
            "history.answers.I_O",
        ),
        (ok(json!({"seeds": 1})), StatusCode::BAD_REQUEST, "seeds"),
    ];
    for (body, status, field) in cases {
        let got = refusal(post(&check, body.clone()).await);
        assert_eq!(got, (status, field.to_string()), "{body}");
    }
    // Not JSON, not an object, the wrong content type.
    assert_eq!(
        refusal(call("POST", &check, "application/json", "{".into()).await).0,
        StatusCode::BAD_REQUEST
    );
    assert_eq!(
        refusal(call("POST", &check, "application/json", "[1]".into()).await).0,
        StatusCode::BAD_REQUEST
    );
    assert_eq!(
        refusal(call("POST", &check, "text/plain", ok(json!({})).to_string()).await),
        (
            StatusCode::UNSUPPORTED_MEDIA_TYPE,
            "Content-Type".to_string()
        )
    );
    // Too large a body.
    let big = json!({"seed": 1, "question": "I_O", "answer": "x".repeat(dynlab_web::BODY_LIMIT)});
    assert_eq!(
        refusal(post(&check, big).await).0,
        StatusCode::PAYLOAD_TOO_LARGE
    );
    // The progress route reads the same fields.
    let progress = format!("{BALLISTIC}/progress");
    assert_eq!(
        refusal(post(&progress, json!({"history": {}})).await),
        (StatusCode::UNPROCESSABLE_ENTITY, "seed".to_string())
    );
    assert_eq!(
        refusal(post(&progress, json!({"seed": 1, "answer": "2"})).await),
        (StatusCode::BAD_REQUEST, "answer".to_string())
    );
    // The questions: a seed is required and must be a whole number in range.
    for (uri, status, field) in [
        (
            BALLISTIC.to_string(),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            format!("{BALLISTIC}?seed="),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            format!("{BALLISTIC}?seed=abc"),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            format!("{BALLISTIC}?seed=-3"),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            format!("{BALLISTIC}?seed=9007199254740992"),
            StatusCode::UNPROCESSABLE_ENTITY,
            "seed",
        ),
        (
            format!("{BALLISTIC}?seed=1&team=2"),
            StatusCode::BAD_REQUEST,
            "team",
        ),
    ] {
        assert_eq!(
            refusal(get(&uri).await),
            (status, field.to_string()),
            "{uri}"
        );
    }
    // Unknown worksheets, with a suggestion.
    let (status, v) = get("/api/worksheets/balistic-pendulum?seed=1").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    assert!(
        v["error"].as_str().unwrap().contains("ballistic-pendulum"),
        "{v}"
    );
    let (status, _) = post("/api/worksheets/nope/check", ok(json!({}))).await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    // A wrong method.
    let (status, _) = get(&check).await;
    assert_eq!(status, StatusCode::METHOD_NOT_ALLOWED);
}

#[tokio::test]
async fn the_page_is_the_activity_page_with_the_worksheet() {
    let (status, page) = get("/activities/ballistic-pendulum/worksheet?seed=3").await;
    assert_eq!(status, StatusCode::OK);
    let html = page.as_str().expect("html");
    for part in [
        "/assets/worksheet.js",
        "/assets/activity.js",
        "id=\"questions\"",
        "id=\"new-numbers\"",
        "id=\"controls\"",
        "worksheet-page",
    ] {
        assert!(html.contains(part), "the page lacks {part}");
    }
    assert!(
        html.find("worksheet.js") < html.find("activity.js"),
        "worksheet.js first"
    );
    let (status, _) = get("/activities/nope/worksheet").await;
    assert_eq!(status, StatusCode::NOT_FOUND);
    let (status, _) = get("/assets/worksheet.js").await;
    assert_eq!(status, StatusCode::OK);
}
