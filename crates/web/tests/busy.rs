//! A busy server is asked again, so that a student's run is not lost when a class presses
//! Run at once. The server here is the real app behind a switch: the first `busy`
//! computing requests (runs and CSV downloads) go to an app with no room for runs (its
//! real 503 answer, with `Retry-After: 1`), the rest to the normal one. The page (headless
//! Chromium, as in tests/browser.rs) must show the run and give the download after their
//! retries, and give the server's message when the server stays busy.

mod common;
use common::*;

use axum::Router;
use axum::body::Body;
use axum::http::Request;
use dynlab_web::Limits;
use std::sync::Arc;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::{Duration, Instant};
use tower::ServiceExt;

/// The app, with the first `busy` runs and CSV downloads answered by an app that is full;
/// `runs` counts them.
fn switch(busy: Arc<AtomicUsize>, runs: Arc<AtomicUsize>) -> Router {
    let full = dynlab_web::app_with(Limits::new(0, 1, Duration::from_secs(10)));
    let normal = dynlab_web::app();
    let service = tower::service_fn(move |req: Request<Body>| {
        let path = req.uri().path();
        let is_run = path.ends_with("/run") || path.ends_with("/csv");
        let n = if is_run {
            runs.fetch_add(1, Ordering::SeqCst)
        } else {
            usize::MAX
        };
        let app = if is_run && n < busy.load(Ordering::SeqCst) {
            full.clone()
        } else {
            normal.clone()
        };
        async move { app.oneshot(req).await }
    });
    Router::new().fallback_service(service)
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_page_asks_a_busy_server_again() {
    let busy = Arc::new(AtomicUsize::new(2));
    let runs = Arc::new(AtomicUsize::new(0));
    let listener = tokio::net::TcpListener::bind("127.0.0.1:0")
        .await
        .expect("bind");
    let base = format!("http://{}", listener.local_addr().expect("addr"));
    let app = switch(busy.clone(), runs.clone());
    tokio::spawn(async move { axum::serve(listener, app).await });
    let (_guard, driver) = start_driver().await;

    // Busy for the first two tries: the run is shown after waiting 1 s twice.
    let t0 = Instant::now();
    driver
        .goto(format!("{base}/activities/pendulum-g"))
        .await
        .expect("page");
    // While it waits, the page says so.
    wait_for(
        &driver,
        "document.getElementById('status').textContent.includes('busy: trying again in 1 s')",
        "the page saying it will try again",
    )
    .await;
    wait_run(&driver, 0).await;
    let waited = t0.elapsed();
    assert_eq!(runs.load(Ordering::SeqCst), 3, "two refusals, then the run");
    assert!(
        waited >= Duration::from_secs(2),
        "it waited as told: {waited:?}"
    );
    let shown = js(
        &driver,
        "return document.querySelectorAll('#results tr').length;",
        vec![],
    )
    .await;
    assert!(shown.as_u64().unwrap_or(0) > 0, "the results are shown");
    no_errors(&driver, "pendulum-g after two busy answers").await;

    // A CSV download refused once is asked for again and arrives.
    js(
        &driver,
        "window.__downloads = {};
         dyn.download = (blob, name) => blob.text().then(t => { window.__downloads[name] = t; });",
        vec![],
    )
    .await;
    busy.store(4, Ordering::SeqCst);
    click(&driver, "dl-csv").await;
    wait_for(
        &driver,
        "window.__downloads['pendulum-g.csv'] !== undefined",
        "the CSV after a busy answer",
    )
    .await;
    assert_eq!(
        runs.load(Ordering::SeqCst),
        5,
        "one refusal, then the download"
    );
    let csv = js(
        &driver,
        "return window.__downloads['pendulum-g.csv'];",
        vec![],
    )
    .await;
    assert!(
        csv.as_str().unwrap_or("").starts_with("t [s],"),
        "the table arrives: {csv}"
    );

    // Busy for good: after three more tries the page says why it did not run.
    busy.store(usize::MAX, Ordering::SeqCst);
    let before = runs.load(Ordering::SeqCst);
    set_field(&driver, "in-L", "0.9 m").await;
    wait_for(
        &driver,
        "document.body.dataset.state === 'error'",
        "the busy message",
    )
    .await;
    assert_eq!(
        runs.load(Ordering::SeqCst) - before,
        4,
        "one try and three retries"
    );
    let status = status_text(&driver).await;
    assert!(
        status.contains("busy"),
        "the server's reason is shown: {status}"
    );
    println!("busy server: shown after {waited:?}; then refused with \"{status}\"");
}
