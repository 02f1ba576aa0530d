//! Server time per default run of each activity, through the whole router (parse, solve,
//! plots, scene, JSON), the number the speed goal (under 20 ms) is about.
//!
//! `cargo bench -p dynlab-web` (short measurement times: this is a 2-core machine). The
//! other half of the goal, slider change to redrawn plots, is measured in the browser by
//! `tests/browser.rs` and printed with `--nocapture`.

use axum::body::Body;
use axum::http::Request;
use criterion::{Criterion, criterion_group, criterion_main};
use dynlab_activities::all;
use http_body_util::BodyExt;
use std::time::Duration;
use tower::ServiceExt;

fn default_runs(c: &mut Criterion) {
    let rt = tokio::runtime::Runtime::new().expect("runtime");
    let mut group = c.benchmark_group("default_run");
    group
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2))
        .sample_size(20);
    for a in all() {
        let uri = format!("/api/activities/{}/run", a.id());
        group.bench_function(a.id(), |b| {
            b.iter(|| {
                rt.block_on(async {
                    let req = Request::post(&uri)
                        .header("content-type", "application/json")
                        .body(Body::from("{}"))
                        .expect("request");
                    let resp = dynlab_web::app().oneshot(req).await.expect("response");
                    assert!(resp.status().is_success());
                    resp.into_body()
                        .collect()
                        .await
                        .expect("body")
                        .to_bytes()
                        .len()
                })
            })
        });
    }
    group.finish();
}

criterion_group!(benches, default_runs);
criterion_main!(benches);
