//! Issue 18, "cheap runs get 503 during a flood of expensive ones": one client's flood of
//! expensive requests takes that client's share of the server's places, not all of them,
//! and its requests wait their turn for a worker beside everyone else's.
//!
//! Through `app_with`, without a socket: each request carries the peer address the server
//! would insert (`ConnectInfo`), and some a session cookie.

use axum::body::Body;
use axum::extract::ConnectInfo;
use axum::http::{Request, StatusCode, header};
use dynlab_web::{Limits, app_with};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Duration;
use tower::ServiceExt;

struct Answer {
    status: StatusCode,
    retry_after: Option<String>,
    body: Value,
}

/// `POST uri` with `body` from `peer`, with the session cookie `session` if given.
async fn post_from(
    app: axum::Router,
    peer: &str,
    session: Option<&str>,
    uri: &str,
    body: String,
) -> Answer {
    let mut request = Request::post(uri).header(header::CONTENT_TYPE, "application/json");
    if let Some(s) = session {
        request = request.header(header::COOKIE, format!("theme=dark; dynlab_session={s}"));
    }
    let mut request = request.body(Body::from(body)).expect("request");
    let peer: SocketAddr = peer.parse().expect("address");
    request.extensions_mut().insert(ConnectInfo(peer));
    let response = app.oneshot(request).await.expect("infallible service");
    let status = response.status();
    let retry_after = response
        .headers()
        .get(header::RETRY_AFTER)
        .and_then(|v| v.to_str().ok())
        .map(str::to_string);
    let bytes = response
        .into_body()
        .collect()
        .await
        .expect("body")
        .to_bytes();
    Answer {
        status,
        retry_after,
        body: serde_json::from_slice(&bytes).unwrap_or(Value::Null),
    }
}

/// A model whose every step is slow (300 sines in its force): a fixed-step run of
/// `t_end` seconds at 1 ms (about 0.3 s of a debug build's computation for 2 s).
fn expensive(t_end: f64) -> String {
    let force: Vec<String> = (0..300).map(|k| format!("sin(x + {k})")).collect();
    let model = format!(
        "[model]\nid = \"slow\"\nt_end = \"{t_end} s\"\n[params]\na = 0.001\n\
         [state]\nx = 1\nv = 0\n[equations]\n\"x'\" = \"v\"\n\
         \"v'\" = \"-a*({})\"\n",
        force.join(" + ")
    );
    json!({"model": model, "method": "rk4", "dt": 1e-3, "samples": 50}).to_string()
}

const CHEAP: &str = "/api/activities/pendulum-g/run";
const FLOODER: &str = "10.0.0.1:40000";

/// One client sends 60 expensive model runs at once to a server of 32 places and one
/// worker. It gets its 8 places (`Limits::per_client`) and the rest is refused at once
/// with 429, `Retry-After` and the limit named; meanwhile another client's cheap run, and
/// a cheap run of a signed-in student behind the flooder's address (a shared NAT, told
/// apart by the session cookie), are computed: answered 200, and before most of the
/// flooder's queued runs, since a free worker goes to the client with the fewest served.
///
/// Before, the flood took all 32 places, the excess got 503 and so did the cheap runs.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn issue_18_a_flooding_client_gets_its_share_and_others_are_served() {
    let limits = Limits::new(32, 1, Duration::from_secs(20));
    assert_eq!(limits.per_client, 8);
    let app = app_with(limits);
    let body = expensive(2.0);
    let finished = Arc::new(AtomicUsize::new(0));
    let computed = Arc::new(AtomicUsize::new(0));
    let flood: Vec<_> = (0..60)
        .map(|_| {
            let (app, body) = (app.clone(), body.clone());
            let (finished, computed) = (finished.clone(), computed.clone());
            tokio::spawn(async move {
                let a = post_from(app, FLOODER, None, "/api/models/run", body).await;
                if a.status != StatusCode::TOO_MANY_REQUESTS {
                    computed.fetch_add(1, Ordering::SeqCst);
                }
                finished.fetch_add(1, Ordering::SeqCst);
                a
            })
        })
        .collect();
    // The refusals come at once: 52 of them (28 if the flood could take every place).
    let t0 = std::time::Instant::now();
    while finished.load(Ordering::SeqCst) < 28 {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "only {} of the flood's requests answered after 10 s",
            finished.load(Ordering::SeqCst)
        );
        tokio::time::sleep(Duration::from_millis(10)).await;
    }
    let before = computed.load(Ordering::SeqCst);

    let elsewhere = tokio::spawn(post_from(
        app.clone(),
        "10.0.0.2:40000",
        None,
        CHEAP,
        "{}".into(),
    ));
    let signed_in = tokio::spawn(post_from(
        app.clone(),
        "10.0.0.1:40001",
        Some("a-students-session"),
        CHEAP,
        "{}".into(),
    ));
    for (who, cheap) in [("another address", elsewhere), ("a session", signed_in)] {
        let a = cheap.await.expect("task");
        assert_eq!(a.status, StatusCode::OK, "{who}: {}", a.body);
        let served_first = computed.load(Ordering::SeqCst) - before;
        assert!(
            served_first <= 3,
            "{who}: the cheap run waited for {served_first} of the flooder's 8 runs"
        );
    }

    let mut statuses = std::collections::BTreeMap::new();
    for task in flood {
        let a = task.await.expect("task");
        if a.status == StatusCode::TOO_MANY_REQUESTS {
            assert_eq!(a.retry_after.as_deref(), Some("1"));
            let error = a.body["error"].as_str().unwrap_or_default();
            assert!(
                error.contains("8 requests in progress") && error.contains("per client"),
                "{error}"
            );
            assert_eq!(a.body["field"], Value::Null);
        }
        *statuses.entry(a.status.as_u16()).or_insert(0) += 1;
    }
    assert_eq!(statuses.get(&429), Some(&52), "{statuses:?}");
    assert_eq!(statuses.get(&200), Some(&8), "{statuses:?}");
}

/// Without a session cookie a client is its address; several addresses are several
/// clients; and once the flooder's runs are answered it gets places again.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_clients_places_come_back_with_its_answers() {
    let app = app_with(Limits::new(32, 2, Duration::from_secs(20)));
    let run = |peer: &'static str| post_from(app.clone(), peer, None, CHEAP, "{}".into());
    let first: Vec<_> = (0..8).map(|_| tokio::spawn(run(FLOODER))).collect();
    for task in first {
        assert_eq!(task.await.expect("task").status, StatusCode::OK);
    }
    assert_eq!(run(FLOODER).await.status, StatusCode::OK);
}
