//! The classroom's HTTP API through the whole router (no socket), on SQLite and on
//! PostgreSQL: a term from the setup link to the gradebook, authorisation with other
//! teams' and classes' ids, CSRF, cookies, rate limits, refusals that name the field,
//! and the key never in a student's answer before the question closes.

#[path = "../../classroom/tests/common/mod.rs"]
mod common;

use axum::Router;
use axum::body::Body;
use axum::http::{HeaderMap, Method, Request, StatusCode, header};
use common::{Backend, TestDb, fresh};
use dynlab_classroom::{Classroom, Options};
use dynlab_classroom_web::{ClassState, app};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

macro_rules! both {
    ($($name:ident),* $(,)?) => {$(
        mod $name {
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn sqlite() {
                super::$name(super::Backend::Sqlite).await
            }
            #[tokio::test(flavor = "multi_thread", worker_threads = 2)]
            async fn postgres() {
                super::$name(super::Backend::Postgres).await
            }
        }
    )*};
}

both!(
    a_term_from_the_setup_link_to_the_gradebook,
    another_teams_and_classes_ids_are_refused,
    state_changes_need_the_sessions_csrf_token,
    the_key_is_not_sent_before_the_question_closes,
    sign_in_and_join_are_rate_limited,
    refusals_name_the_field,
    new_assignments_get_the_pogil_roles,
);

/// A server over a fresh database, and its setup token.
struct Server {
    app: Router,
    classroom: Classroom,
    setup_token: String,
    _db: TestDb,
}

async fn server(backend: Backend, options: Options) -> Server {
    server_with(backend, options, false).await
}

/// A server; `trust_proxy`: behind a reverse proxy (`dynlab serve --behind-proxy`).
async fn server_with(backend: Backend, options: Options, trust_proxy: bool) -> Server {
    let db = fresh(backend);
    let classroom = db.open_with(options).await;
    let setup_token = classroom.setup_token().expect("a first start").to_string();
    let mut state = ClassState::new(classroom.clone(), false).expect("the catalogue loads");
    state.trust_proxy = trust_proxy;
    Server {
        app: app(state, dynlab_web::Limits::default()),
        classroom,
        setup_token,
        _db: db,
    }
}

/// One browser: its session cookie and CSRF token.
#[derive(Clone)]
struct Browser {
    app: Router,
    cookie: Option<String>,
    csrf: Option<String>,
    /// An `X-Forwarded-For` header to send (a reverse proxy's).
    forwarded: Option<String>,
}

struct Answer {
    status: StatusCode,
    headers: HeaderMap,
    body: Value,
    text: String,
}

impl Browser {
    fn new(server: &Server) -> Browser {
        Browser {
            app: server.app.clone(),
            cookie: None,
            csrf: None,
            forwarded: None,
        }
    }

    async fn send(&mut self, method: Method, path: &str, body: Option<Value>) -> Answer {
        let mut req = Request::builder().method(method).uri(path);
        if let Some(c) = &self.cookie {
            req = req.header(header::COOKIE, c);
        }
        if let Some(t) = &self.csrf {
            req = req.header("x-csrf-token", t);
        }
        if let Some(f) = &self.forwarded {
            req = req.header("x-forwarded-for", f);
        }
        let req = match body {
            Some(b) => req
                .header(header::CONTENT_TYPE, "application/json")
                .body(Body::from(b.to_string())),
            None => req.body(Body::empty()),
        }
        .expect("a request");
        let response = self.app.clone().oneshot(req).await.expect("an answer");
        let status = response.status();
        let headers = response.headers().clone();
        if let Some(set) = headers.get(header::SET_COOKIE) {
            let pair = set.to_str().expect("ASCII").split(';').next().unwrap_or("");
            self.cookie = Some(pair.to_string());
        }
        let bytes = response
            .into_body()
            .collect()
            .await
            .expect("a body")
            .to_bytes();
        let text = String::from_utf8_lossy(&bytes).into_owned();
        let body = serde_json::from_str(&text).unwrap_or(Value::Null);
        if let Some(t) = body.get("csrf").and_then(Value::as_str) {
            self.csrf = Some(t.to_string());
        }
        Answer {
            status,
            headers,
            body,
            text,
        }
    }

    async fn get(&mut self, path: &str) -> Answer {
        self.send(Method::GET, path, None).await
    }

    async fn post(&mut self, path: &str, body: Value) -> Answer {
        self.send(Method::POST, path, Some(body)).await
    }

    /// A POST that must succeed; its body.
    async fn ok(&mut self, path: &str, body: Value) -> Value {
        let a = self.post(path, body).await;
        assert_eq!(a.status, StatusCode::OK, "POST {path}: {}", a.text);
        a.body
    }

    /// A GET that must succeed; its body.
    async fn read(&mut self, path: &str) -> Value {
        let a = self.get(path).await;
        assert_eq!(a.status, StatusCode::OK, "GET {path}: {}", a.text);
        a.body
    }
}

fn now_ms() -> i64 {
    dynlab_classroom::now_ms()
}

/// The instructor, signed in through the setup link.
async fn instructor(server: &Server) -> Browser {
    let mut b = Browser::new(server);
    b.ok(
        "/api/session/setup",
        json!({"token": server.setup_token, "username": "gray", "display_name": "Prof. Gray",
               "password": "a long password"}),
    )
    .await;
    b
}

/// A class with an open pendulum-g assignment: (class id, join code, assignment id).
async fn class_with_assignment(prof: &mut Browser, name: &str) -> (i64, String, i64) {
    let class = prof.ok("/api/classes", json!({"name": name})).await;
    let id = class["id"].as_i64().expect("an id");
    let a = prof
        .ok(
            &format!("/api/classes/{id}/assignments"),
            json!({"worksheet": "pendulum-g", "opens_at": now_ms() - 1000,
                   "closes_at": now_ms() + 3_600_000, "team_size": 4, "roles": null}),
        )
        .await;
    (
        id,
        class["join_code"].as_str().expect("a code").to_string(),
        a["id"].as_i64().expect("an id"),
    )
}

async fn student(server: &Server, join_code: &str, name: &str) -> Browser {
    let mut b = Browser::new(server);
    let joined = b
        .ok(
            "/api/session/join",
            json!({"join_code": join_code, "name": name}),
        )
        .await;
    assert_eq!(joined["kind"], "student");
    assert_eq!(
        joined["rejoin_code"].as_str().map(str::len),
        Some(9),
        "{joined}"
    );
    b
}

async fn a_term_from_the_setup_link_to_the_gradebook(backend: Backend) {
    let server = server(backend, Options::default()).await;
    let mut prof = instructor(&server).await;
    // The cookie: HttpOnly, SameSite=Lax, the whole site; the token is single-use.
    let mut again = Browser::new(&server);
    let reused = again
        .post(
            "/api/session/setup",
            json!({"token": server.setup_token, "username": "mallory", "display_name": "M",
                   "password": "a long password"}),
        )
        .await;
    assert_eq!(reused.status, StatusCode::UNAUTHORIZED, "{}", reused.text);

    let (class_id, code, a) = class_with_assignment(&mut prof, "ME 370").await;
    // A join code is read without case, spaces or dashes.
    let typed = format!("{}-{}", &code[..4], &code[4..]).to_lowercase();
    let mut ada = student(&server, &typed, "Ada").await;
    let mut bob = student(&server, &code, "Bob").await;
    let mut cyd = student(&server, &code, "Cyd").await;

    let team = ada
        .ok(
            &format!("/api/my/assignments/{a}/team"),
            json!({"name": "Pendulums"}),
        )
        .await;
    let team_code = team["team"]["code"]
        .as_str()
        .expect("a team code")
        .to_string();
    cyd.ok(
        &format!("/api/my/assignments/{a}/team"),
        json!({"code": team_code}),
    )
    .await;
    bob.ok(
        &format!("/api/my/assignments/{a}/team"),
        json!({"name": "Bobs"}),
    )
    .await;

    // Ada's page: the team's variant, the questions; then an answer from each member.
    let page = ada.read(&format!("/api/my/assignments/{a}")).await;
    assert_eq!(page["team"]["name"], "Pendulums");
    assert_eq!(page["sheet"]["id"], "pendulum-g");
    let seed = page["team"]["seed"].as_u64().expect("a seed");
    assert_eq!(page["sheet"]["seed"].as_u64(), Some(seed));
    let ws = dynlab_worksheet::Worksheet::load(
        dynlab_web::worksheet_sources()
            .iter()
            .find(|(f, _)| *f == "pendulum-g.toml")
            .expect("the worksheet")
            .1,
    )
    .expect("loads");
    let key = ws.key(seed).expect("a key");
    let right = match &key.answer("period_small").expect("the question").answer {
        dynlab_worksheet::KeyAnswer::Numeric { text, .. } => text.clone(),
        other => panic!("{other:?}"),
    };
    let wrong = ada
        .ok(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "period_small", "answer": "1 s"}),
        )
        .await;
    assert_eq!(wrong["verdict"]["status"], "wrong", "{wrong}");
    let correct = cyd
        .ok(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "period_small", "answer": right}),
        )
        .await;
    assert_eq!(correct["verdict"]["status"], "correct", "{correct}");

    // Every member sees both attempts and who made each.
    let work = ada.read(&format!("/api/my/assignments/{a}")).await["work"].clone();
    let who: Vec<(&str, &str)> = work["submissions"]
        .as_array()
        .expect("attempts")
        .iter()
        .map(|s| {
            (
                s["student_name"].as_str().unwrap_or(""),
                s["status"].as_str().unwrap_or(""),
            )
        })
        .collect();
    assert_eq!(who, [("Ada", "wrong"), ("Cyd", "correct")]);
    assert_eq!(work["progress"]["period_small"]["attempts"], 2);
    let team_id = work["team"]["id"].as_i64().expect("an id");
    let seen_by_cyd = cyd.read(&format!("/api/teams/{team_id}/work")).await;
    assert_eq!(seen_by_cyd["submissions"], work["submissions"]);

    // The instructor's class, gradebook and CSV.
    let class = prof.read(&format!("/api/classes/{class_id}")).await;
    let names: Vec<&str> = class["roster"]
        .as_array()
        .expect("a roster")
        .iter()
        .filter_map(|s| s["name"].as_str())
        .collect();
    assert_eq!(names, ["Ada", "Bob", "Cyd"]);
    let book = prof.read(&format!("/api/assignments/{a}/gradebook")).await;
    let pendulums = book["teams"]
        .as_array()
        .expect("teams")
        .iter()
        .find(|t| t["name"] == "Pendulums")
        .expect("the team");
    let points = pendulums["questions"]["period_small"]["points"]
        .as_f64()
        .expect("points");
    // The second attempt of three, right: the worksheet's credit after one wrong one.
    let credit = ws.question("period_small").expect("q").credit[1];
    assert!((points - credit).abs() < 1e-12, "{points} vs {credit}");
    let csv = prof
        .get(&format!("/api/assignments/{a}/gradebook.csv"))
        .await;
    assert_eq!(csv.status, StatusCode::OK);
    assert!(
        csv.headers[header::CONTENT_TYPE]
            .to_str()
            .unwrap()
            .starts_with("text/csv")
    );
    assert!(csv.text.lines().count() == 4, "{}", csv.text);

    // A free-text answer, marked by the instructor: the team sees the points and the
    // comment, its progress counts them; a student cannot mark, nor beyond the points.
    let text = ada
        .ok(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "eom", "answer": "theta'' = -(g/L) sin(theta)"}),
        )
        .await;
    assert_eq!(text["verdict"]["status"], "recorded", "{text}");
    let sid = text["id"].as_i64().expect("an id");
    let queue = prof.read(&format!("/api/assignments/{a}/unmarked")).await;
    assert_eq!(queue[0]["id"].as_i64(), Some(sid), "{queue}");
    let by_student = ada
        .post(
            &format!("/api/submissions/{sid}/mark"),
            json!({"points": 1}),
        )
        .await;
    assert_eq!(by_student.status, StatusCode::FORBIDDEN);
    let too_many = prof
        .post(
            &format!("/api/submissions/{sid}/mark"),
            json!({"points": 5}),
        )
        .await;
    assert_eq!(
        too_many.status,
        StatusCode::UNPROCESSABLE_ENTITY,
        "{}",
        too_many.text
    );
    assert_eq!(too_many.body["field"], "points");
    prof.ok(
        &format!("/api/submissions/{sid}/mark"),
        json!({"points": 1, "comment": "and the small-angle form?"}),
    )
    .await;
    let work = cyd.read(&format!("/api/my/assignments/{a}")).await["work"].clone();
    assert_eq!(work["progress"]["eom"]["points"], 1.0, "{work}");
    let marked = work["submissions"]
        .as_array()
        .unwrap()
        .iter()
        .find(|s| s["id"].as_i64() == Some(sid))
        .expect("the answer")
        .clone();
    assert_eq!(marked["mark"]["comment"], "and the small-angle form?");
    assert_eq!(
        prof.read(&format!("/api/assignments/{a}/unmarked")).await,
        json!([])
    );

    // Sign out: the cookie is cleared and the old session is refused.
    let old = ada.clone();
    let out = ada.post("/api/session/logout", json!({})).await;
    assert_eq!(out.status, StatusCode::OK);
    let set = out.headers[header::SET_COOKIE]
        .to_str()
        .unwrap()
        .to_string();
    assert!(set.contains("Max-Age=0"), "{set}");
    let mut old = old;
    assert_eq!(
        old.get(&format!("/api/my/assignments/{a}")).await.status,
        StatusCode::UNAUTHORIZED
    );
    assert_eq!(old.read("/api/session").await["signed_in"], false);
    drop(server.classroom);
}

async fn another_teams_and_classes_ids_are_refused(backend: Backend) {
    let server = server(backend, Options::default()).await;
    let mut prof = instructor(&server).await;
    let (class_a, code_a, a) = class_with_assignment(&mut prof, "Section A").await;
    let (class_b, code_b, b) = class_with_assignment(&mut prof, "Section B").await;
    // A second instructor, who teaches neither class.
    prof.ok(
        "/api/staff",
        json!({"username": "lee", "display_name": "Dr. Lee", "password": "another long one"}),
    )
    .await;
    let mut lee = Browser::new(&server);
    lee.ok(
        "/api/session/login",
        json!({"username": "lee", "password": "another long one"}),
    )
    .await;
    let mut ada = student(&server, &code_a, "Ada").await;
    let mut bob = student(&server, &code_a, "Bob").await;
    let mut zed = student(&server, &code_b, "Zed").await;
    let ta = ada
        .ok(
            &format!("/api/my/assignments/{a}/team"),
            json!({"name": "A1"}),
        )
        .await["team"]["id"]
        .as_i64()
        .unwrap();
    let tb = bob
        .ok(
            &format!("/api/my/assignments/{a}/team"),
            json!({"name": "A2"}),
        )
        .await["team"]["id"]
        .as_i64()
        .unwrap();
    let tz = zed
        .ok(
            &format!("/api/my/assignments/{b}/team"),
            json!({"name": "B1"}),
        )
        .await["team"]["id"]
        .as_i64()
        .unwrap();
    bob.ok(
        &format!("/api/my/assignments/{a}/submit"),
        json!({"question": "period_small", "answer": "3 s"}),
    )
    .await;

    // A student: another team of the same assignment, another class's team and
    // assignment, and every staff route.
    for path in [
        format!("/api/teams/{tb}/work"),
        format!("/api/teams/{tz}/work"),
        format!("/api/my/assignments/{b}"),
    ] {
        let got = ada.get(&path).await;
        assert_eq!(got.status, StatusCode::NOT_FOUND, "{path}: {}", got.text);
        assert!(!got.text.contains("3 s"), "{}", got.text);
    }
    let other = ada
        .post(
            &format!("/api/my/assignments/{b}/submit"),
            json!({"question": "period_small", "answer": "3 s"}),
        )
        .await;
    assert_eq!(other.status, StatusCode::NOT_FOUND, "{}", other.text);
    let join_other = ada
        .post(
            &format!("/api/my/assignments/{b}/team"),
            json!({"name": "sneak"}),
        )
        .await;
    assert_eq!(
        join_other.status,
        StatusCode::NOT_FOUND,
        "{}",
        join_other.text
    );
    for path in [
        "/api/classes".to_string(),
        format!("/api/classes/{class_a}"),
        format!("/api/assignments/{a}/gradebook"),
        format!("/api/assignments/{a}/gradebook.csv"),
        format!("/api/classes/{class_a}/export"),
        "/api/catalog".to_string(),
    ] {
        let got = ada.get(&path).await;
        assert_eq!(got.status, StatusCode::FORBIDDEN, "{path}: {}", got.text);
    }
    let made = ada
        .post(
            &format!("/api/assignments/{a}/teams"),
            json!({"random": true}),
        )
        .await;
    assert_eq!(made.status, StatusCode::FORBIDDEN, "{}", made.text);

    // Staff of neither class: every id of theirs is 404, as if it did not exist.
    for path in [
        format!("/api/classes/{class_a}"),
        format!("/api/classes/{class_b}"),
        format!("/api/assignments/{a}"),
        format!("/api/assignments/{a}/gradebook"),
        format!("/api/assignments/{b}/gradebook.csv"),
        format!("/api/teams/{ta}/work"),
        format!("/api/teams/{tz}/work"),
        format!("/api/classes/{class_a}/export"),
    ] {
        let got = lee.get(&path).await;
        assert_eq!(got.status, StatusCode::NOT_FOUND, "{path}: {}", got.text);
    }
    let moved = lee
        .post(
            &format!("/api/assignments/{a}/members"),
            json!({"student_id": 1, "team_id": tz}),
        )
        .await;
    assert_eq!(moved.status, StatusCode::NOT_FOUND, "{}", moved.text);
    // The class's own instructor may not move a student into another class's team.
    let across = prof
        .post(
            &format!("/api/assignments/{a}/members"),
            json!({"student_id": 1, "team_id": tz}),
        )
        .await;
    assert_eq!(across.status, StatusCode::NOT_FOUND, "{}", across.text);
    assert_eq!(lee.read("/api/classes").await, json!([]));

    // What is not an id is no such thing, in JSON for the API and the page for a page.
    let not_id = prof.get("/api/classes/abc").await;
    assert_eq!(not_id.status, StatusCode::NOT_FOUND);
    assert!(not_id.body["error"].is_string(), "{}", not_id.text);
    let page = prof.get("/class/a/abc").await;
    assert_eq!(page.status, StatusCode::NOT_FOUND);
    assert!(page.text.starts_with("<!doctype html>"), "{}", page.text);

    // Without a session: 401 everywhere.
    let mut nobody = Browser::new(&server);
    for path in [
        format!("/api/my/assignments/{a}"),
        format!("/api/teams/{ta}/work"),
        format!("/api/classes/{class_a}"),
    ] {
        assert_eq!(nobody.get(&path).await.status, StatusCode::UNAUTHORIZED);
    }
    // A made-up cookie is no session.
    nobody.cookie = Some(format!("dynlab_session={}", "0".repeat(64)));
    assert_eq!(
        nobody.get("/api/classes").await.status,
        StatusCode::UNAUTHORIZED
    );
}

async fn state_changes_need_the_sessions_csrf_token(backend: Backend) {
    let server = server(backend, Options::default()).await;
    let mut prof = instructor(&server).await;
    let (class_id, code, a) = class_with_assignment(&mut prof, "ME 370").await;
    let mut ada = student(&server, &code, "Ada").await;
    let bob = student(&server, &code, "Bob").await;
    ada.ok(
        &format!("/api/my/assignments/{a}/team"),
        json!({"name": "A1"}),
    )
    .await;

    let student_posts = [
        (
            format!("/api/my/assignments/{a}/submit"),
            json!({"question": "period_small", "answer": "3 s"}),
        ),
        (
            format!("/api/my/assignments/{a}/team"),
            json!({"leave": true}),
        ),
        ("/api/session/logout".to_string(), json!({})),
    ];
    let staff_posts = [
        ("/api/classes".to_string(), json!({"name": "X"})),
        (format!("/api/classes/{class_id}/join-code"), json!({})),
        (format!("/api/assignments/{a}/teams"), json!({"name": "T"})),
    ];
    for (who, posts) in [(&ada, &student_posts), (&prof, &staff_posts)] {
        for (path, body) in posts.iter() {
            // No token, a wrong one, and another session's token.
            for token in [None, Some("f".repeat(64)), bob.csrf.clone()] {
                let mut b = who.clone();
                b.csrf = token.clone();
                let got = b.post(path, body.clone()).await;
                assert_eq!(
                    got.status,
                    StatusCode::FORBIDDEN,
                    "{path} with {token:?}: {}",
                    got.text
                );
                assert_eq!(got.body["field"], "X-CSRF-Token");
            }
        }
    }
    // Nothing happened: no attempt, the team kept, the join code unchanged.
    let work = ada.read(&format!("/api/my/assignments/{a}")).await;
    assert_eq!(work["work"]["submissions"], json!([]));
    assert_eq!(work["team"]["name"], "A1");
    let class = prof.read(&format!("/api/classes/{class_id}")).await;
    assert_eq!(class["class"]["join_code"], code.as_str());
    // A PUT is checked like a POST.
    let mut no_token = prof.clone();
    no_token.csrf = None;
    let put = no_token
        .send(
            Method::PUT,
            &format!("/api/assignments/{a}/times"),
            Some(json!({"opens_at": 0, "closes_at": 1})),
        )
        .await;
    assert_eq!(put.status, StatusCode::FORBIDDEN, "{}", put.text);
    let put = prof
        .send(
            Method::PUT,
            &format!("/api/assignments/{a}/times"),
            Some(json!({"opens_at": 0, "closes_at": now_ms() + 60_000})),
        )
        .await;
    assert_eq!(put.status, StatusCode::OK, "{}", put.text);
}

/// Every number in a JSON answer.
fn numbers(v: &Value, out: &mut Vec<f64>) {
    match v {
        Value::Number(n) => out.extend(n.as_f64()),
        Value::Array(a) => a.iter().for_each(|x| numbers(x, out)),
        Value::Object(o) => o.values().for_each(|x| numbers(x, out)),
        Value::String(s) => out.extend(
            s.split(|c: char| !(c.is_ascii_digit() || c == '.' || c == '-' || c == 'e'))
                .filter_map(|w| w.parse::<f64>().ok()),
        ),
        _ => {}
    }
}

/// Asserts that no number of `answer` is one of the key's values (SI or shown) to six
/// figures.
fn holds_no_key(what: &str, answer: &Value, key: &[(String, f64)]) {
    let mut found = Vec::new();
    numbers(answer, &mut found);
    for (question, k) in key {
        for x in &found {
            assert!(
                (x - k).abs() > 1e-6 * k.abs().max(1e-30),
                "{what}: {x} is the key of {question} ({k}): {answer}"
            );
        }
    }
}

async fn the_key_is_not_sent_before_the_question_closes(backend: Backend) {
    let server = server(backend, Options::default()).await;
    let mut prof = instructor(&server).await;
    let (_, code, a) = class_with_assignment(&mut prof, "ME 370").await;
    let mut ada = student(&server, &code, "Ada").await;
    let team = ada
        .ok(
            &format!("/api/my/assignments/{a}/team"),
            json!({"name": "A1"}),
        )
        .await;
    let seed = team["team"]["seed"].as_u64().expect("a seed");
    let team_id = team["team"]["id"].as_i64().expect("an id");
    let ws = dynlab_worksheet::Worksheet::load(
        dynlab_web::worksheet_sources()
            .iter()
            .find(|(f, _)| *f == "pendulum-g.toml")
            .expect("the worksheet")
            .1,
    )
    .expect("loads");
    let key_of = ws.key(seed).expect("a key");
    let key: Vec<(String, f64)> = key_of
        .answers
        .iter()
        .flat_map(|q| match &q.answer {
            dynlab_worksheet::KeyAnswer::Numeric { si, shown, .. } => {
                vec![(q.question.clone(), *si), (q.question.clone(), *shown)]
            }
            _ => vec![],
        })
        .collect();
    assert!(key.len() >= 10, "{key:?}");

    let list = ada.read("/api/my/assignments").await;
    holds_no_key("the assignments", &list, &key);
    // The pages are shells, the same for everyone: no one's numbers in their source.
    let mut nobody = Browser::new(&server);
    for path in [format!("/class/a/{a}"), "/class".to_string()] {
        let mine = ada.get(&path).await;
        assert_eq!(mine.status, StatusCode::OK, "{path}");
        assert_eq!(mine.text, nobody.get(&path).await.text, "{path}");
        holds_no_key(&path, &Value::String(mine.text), &key);
    }
    let page = ada.read(&format!("/api/my/assignments/{a}")).await;
    holds_no_key("the assignment's page", &page, &key);
    // Two wrong answers to a question of three attempts, close and far: no key yet.
    let spec = match &key_of.answer("period_small").expect("q").answer {
        dynlab_worksheet::KeyAnswer::Numeric { si, .. } => *si,
        _ => unreachable!(),
    };
    for typed in [format!("{} s", spec * 1.01), "1 s".to_string()] {
        let v = ada
            .ok(
                &format!("/api/my/assignments/{a}/submit"),
                json!({"question": "period_small", "answer": typed}),
            )
            .await;
        assert_eq!(v["verdict"]["closed"], false, "{v}");
        let without_typed: Vec<(String, f64)> = key.clone();
        // The verdict echoes the value typed; the key is not among its numbers.
        let mut echoed = v.clone();
        echoed["verdict"]["value_si"] = Value::Null;
        holds_no_key(
            "a verdict before the question closes",
            &echoed,
            &without_typed,
        );
        for p in [
            format!("/api/my/assignments/{a}"),
            format!("/api/teams/{team_id}/work"),
        ] {
            let mut seen = ada.read(&p).await;
            // The team's own typed values are theirs to see; the key is not.
            strip_typed(&mut seen);
            holds_no_key(&p, &seen, &key);
        }
    }
    // The third wrong attempt closes the question: now its key is sent, and only its.
    let last = ada
        .ok(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "period_small", "answer": "2 s"}),
        )
        .await;
    assert_eq!(last["verdict"]["closed"], true, "{last}");
    let mut shown = Vec::new();
    numbers(&last["verdict"]["key"], &mut shown);
    assert!(
        shown.iter().any(|x| (x - spec).abs() <= 1e-3 * spec),
        "the key of period_small ({spec} s) once closed: {last}"
    );
    let others: Vec<(String, f64)> = key
        .iter()
        .filter(|(q, _)| q != "period_small")
        .cloned()
        .collect();
    let mut seen = ada.read(&format!("/api/my/assignments/{a}")).await;
    strip_typed(&mut seen);
    holds_no_key("after one question closed", &seen, &others);
    // The instructor sees the stored verdicts whole.
    let staff_view = prof.read(&format!("/api/teams/{team_id}/work")).await;
    assert!(staff_view["submissions"][0]["verdict"]["off_percent"].is_number());
}

/// Removes the values the team typed itself (`answer`, `value_si`) from an answer.
fn strip_typed(v: &mut Value) {
    match v {
        Value::Object(o) => {
            o.remove("answer");
            o.remove("value_si");
            o.values_mut().for_each(strip_typed);
        }
        Value::Array(a) => a.iter_mut().for_each(strip_typed),
        _ => {}
    }
}

async fn sign_in_and_join_are_rate_limited(backend: Backend) {
    let options = Options {
        rate_max: 3,
        ..Options::default()
    };
    let server = server(backend, options.clone()).await;
    let mut prof = instructor(&server).await;
    let (_, code, _) = class_with_assignment(&mut prof, "ME 370").await;
    let mut guesser = Browser::new(&server);
    for _ in 0..3 {
        let got = guesser
            .post(
                "/api/session/login",
                json!({"username": "gray", "password": "not the password"}),
            )
            .await;
        assert_eq!(got.status, StatusCode::UNAUTHORIZED, "{}", got.text);
    }
    // The fourth attempt in the window is refused, right password or not, with the wait.
    let limited = guesser
        .post(
            "/api/session/login",
            json!({"username": "gray", "password": "a long password"}),
        )
        .await;
    assert_eq!(
        limited.status,
        StatusCode::TOO_MANY_REQUESTS,
        "{}",
        limited.text
    );
    let wait: u64 = limited.headers[header::RETRY_AFTER]
        .to_str()
        .unwrap()
        .parse()
        .expect("seconds");
    assert!((1..=600).contains(&wait), "{wait}");
    // Joining with the right code is no guess: more students than the limit join from
    // one address (a lecture hall behind one NAT) ...
    for name in ["A", "B", "C", "D", "E"] {
        student(&server, &code, name).await;
    }
    // ... while wrong codes are counted: the fourth attempt after three is refused, the
    // right code too, with the wait. A header a client writes itself changes nothing
    // unless the server is told it sits behind a proxy.
    let join = |server: &Server, code: &str, name: &str, from: Option<&str>| {
        let mut b = Browser::new(server);
        b.forwarded = from.map(str::to_string);
        let body = json!({"join_code": code, "name": name});
        async move { b.post("/api/session/join", body).await }
    };
    for i in 0..3 {
        let got = join(&server, "WRONGCODE", &format!("G{i}"), None).await;
        assert_eq!(got.status, StatusCode::UNAUTHORIZED, "{}", got.text);
    }
    let refused = join(&server, &code, "F", Some("203.0.113.9")).await;
    assert_eq!(
        refused.status,
        StatusCode::TOO_MANY_REQUESTS,
        "{}",
        refused.text
    );
    assert!(refused.headers.contains_key(header::RETRY_AFTER));

    // Behind a proxy, each client's address is the proxy's last X-Forwarded-For entry
    // (what the client claims comes first): one client's guesses do not lock the class out.
    let proxied = server_with(backend, options, true).await;
    let mut prof = instructor(&proxied).await;
    let (_, code, _) = class_with_assignment(&mut prof, "ME 370").await;
    for i in 0..3 {
        let got = join(
            &proxied,
            "WRONGCODE",
            &format!("G{i}"),
            Some("10.9.9.9, 198.51.100.1"),
        )
        .await;
        assert_eq!(got.status, StatusCode::UNAUTHORIZED, "{}", got.text);
    }
    let guesser = join(&proxied, &code, "A", Some("10.9.9.9, 198.51.100.1")).await;
    assert_eq!(
        guesser.status,
        StatusCode::TOO_MANY_REQUESTS,
        "{}",
        guesser.text
    );
    let other = join(&proxied, &code, "A", Some("198.51.100.1, 198.51.100.2")).await;
    assert_eq!(other.status, StatusCode::OK, "{}", other.text);
}

async fn refusals_name_the_field(backend: Backend) {
    let server = server(backend, Options::default()).await;
    let mut prof = instructor(&server).await;
    let (class_id, code, a) = class_with_assignment(&mut prof, "ME 370").await;
    let cases = [
        (
            format!("/api/classes/{class_id}/assignments"),
            json!({"worksheet": "no-such", "opens_at": 0, "closes_at": 1, "team_size": 4}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "no-such",
        ),
        (
            "/api/classes".to_string(),
            json!({"name": ""}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "empty",
        ),
        (
            "/api/classes".to_string(),
            json!({"nom": "x"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "unknown field `nom`",
        ),
        (
            "/api/classes".to_string(),
            json!({}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "missing field `name`",
        ),
        (
            format!("/api/assignments/{a}/teams"),
            json!({"random": true, "name": "both"}),
            StatusCode::UNPROCESSABLE_ENTITY,
            "give one of",
        ),
    ];
    for (path, body, status, says) in cases {
        let got = prof.post(&path, body).await;
        assert_eq!(got.status, status, "{path}: {}", got.text);
        assert!(got.text.contains(says), "{path}: {}", got.text);
    }
    let mut ada = student(&server, &code, "Ada").await;
    let no_team = ada
        .post(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "period_small", "answer": "3 s"}),
        )
        .await;
    assert_eq!(no_team.status, StatusCode::CONFLICT, "{}", no_team.text);
    assert_eq!(no_team.body["field"], "team");
    ada.ok(
        &format!("/api/my/assignments/{a}/team"),
        json!({"name": "A1"}),
    )
    .await;
    let long = ada
        .post(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "period_small", "answer": "9".repeat(500)}),
        )
        .await;
    assert_eq!(
        long.status,
        StatusCode::UNPROCESSABLE_ENTITY,
        "{}",
        long.text
    );
    assert_eq!(long.body["field"], "answer");
    let unknown = ada
        .post(
            &format!("/api/my/assignments/{a}/submit"),
            json!({"question": "nope", "answer": "3 s"}),
        )
        .await;
    assert_eq!(unknown.body["field"], "question", "{}", unknown.text);
    // A form post (not JSON) is refused before anything is read.
    let mut form = Request::post(format!("/api/my/assignments/{a}/submit"))
        .header(header::CONTENT_TYPE, "application/x-www-form-urlencoded");
    form = form.header(header::COOKIE, ada.cookie.clone().unwrap());
    form = form.header("x-csrf-token", ada.csrf.clone().unwrap());
    let got = server
        .app
        .clone()
        .oneshot(
            form.body(Body::from("question=period_small&answer=3"))
                .unwrap(),
        )
        .await
        .unwrap();
    assert_eq!(got.status(), StatusCode::UNSUPPORTED_MEDIA_TYPE);
}

/// An assignment made without saying has the POGIL roles (only the recorder hands in);
/// `"roles": null` has none; a role that hands in must be one of the roles.
async fn new_assignments_get_the_pogil_roles(b: Backend) {
    let server = server(b, Options::default()).await;
    let mut prof = instructor(&server).await;
    let class = prof.ok("/api/classes", json!({"name": "Roles"})).await;
    let path = format!("/api/classes/{}/assignments", class["id"]);
    let base = json!({"worksheet": "pendulum-g", "opens_at": now_ms() - 1000,
                      "closes_at": now_ms() + 3_600_000, "team_size": 4});
    let a = prof.ok(&path, base.clone()).await;
    assert_eq!(
        a["roles"],
        json!({"names": ["manager", "recorder", "skeptic", "spokesperson"],
               "submit": ["recorder"], "small_team": "double"})
    );
    let mut none = base.clone();
    none["roles"] = Value::Null;
    assert_eq!(prof.ok(&path, none).await["roles"], Value::Null);
    let mut bad = base;
    bad["roles"] = json!({"names": ["manager"], "submit": ["recorder"]});
    let a = prof.post(&path, bad).await;
    assert_eq!(a.status, StatusCode::UNPROCESSABLE_ENTITY);
    assert_eq!(a.body["field"], "roles.submit");
}
