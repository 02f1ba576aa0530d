//! # dynlab-web: the interactive classroom
//!
//! `dynlab serve` runs this crate: a JSON API over the activities (the same contract as
//! `dynlab run --json`) and the pages that drive it. The pages are HTML templates that
//! extend one frame (`base.html`: the head, the header and the footer, once), rendered
//! once each ([`pages`], which another crate uses to add pages in the same frame); their
//! scripts and styles are plain JavaScript and CSS under `/assets/`. Templates and assets
//! are embedded in the binary (no CDN, no build step), so one binary serves a class
//! offline; the charting library (uPlot) is vendored at a pinned version with its licence.
//!
//! Routes:
//! - `GET /` — the index of the activities; `GET /activities/{id}` — one activity's page;
//!   `GET /assets/...` — the embedded scripts, styles and vendored libraries.
//! - `GET /video` — the video-analysis page: a clip opened, calibrated and tracked in the
//!   browser (the video is never uploaded).
//! - `GET /api/activities` — id, title, summary of each.
//! - `GET /api/activities/{id}` — the statement, parameter table, results and plots.
//! - `POST /api/activities/{id}/run` — `{"params": {NAME: number | "unit string"},
//!   "method", "dt", "rtol", "atol", "samples"}`, all optional; answers the object of
//!   `dynlab run --json` plus `"plots"` (every plot's series) and `"scene"` (the frames of
//!   the animation, shapes common to every frame sent once: [`scene_json`]).
//! - `POST /api/activities/{id}/csv` and `.../xlsx` — the same run as the CSV table and
//!   the workbook the CLI writes (`--csv`, `--xlsx`).
//!
//! - `GET /models` — the model editor; `/api/models/...` — models typed in the browser,
//!   described, run and checked (see the `models` module).
//! - `POST /api/fit` — `{"columns": [{"name", "unit", "values"}], "x", "y", "model"}`
//!   (model `line`, `poly2` … `poly9`, `sine`, `damped-sine`): the parameters ± σ with
//!   their units, the residuals and the fitted curve (`dynlab-analysis`, as `dynlab fit`).
//! - `POST /api/fit/activity` — the same table with `"activity"`, `"estimate"` and
//!   `"params"`: an activity's parameters estimated from measured motion (as
//!   `dynlab fit --activity`).
//! - `GET /analysis` — the data-analysis page: pendulum trials, drop tests and curve fits
//!   of a typed or opened table; `POST /api/analyze/pendulum-g`, `POST
//!   /api/analyze/restitution` and `POST /api/table`, each `{"csv": TEXT}` (the numbers of
//!   `dynlab analyze` and the columns `POST /api/fit` takes; see the `analyze` module),
//!   and `GET /api/analyze/examples`.
//!
//! - `GET /activities/{id}/worksheet?seed=N` — the activity page with its worksheet's
//!   questions beside it (self-study: progress in the browser); `GET /api/worksheets`,
//!   `GET /api/worksheets/{id}?seed=N` (the variant and the questions, no keys), `POST
//!   /api/worksheets/{id}/check` (`{"seed", "question", "history", "answer"}`: the
//!   verdict of `dynlab_worksheet::check_answer`) and `POST /api/worksheets/{id}/progress`
//!   (`{"seed", "history"}`); see the `worksheet` module.
//!
//! Refusals are JSON `{"error", "field"}` with a 4xx status ([`ApiError`]).
//!
//! ```
//! # tokio::runtime::Runtime::new().unwrap().block_on(async {
//! use tower::ServiceExt;
//! let response = dynlab_web::app()
//!     .oneshot(axum::http::Request::get("/api/activities").body(axum::body::Body::empty()).unwrap())
//!     .await
//!     .unwrap();
//! assert_eq!(response.status(), 200);
//! # });
//! ```

mod analyze;
mod api;
mod assets;
mod error;
mod fit;
mod gate;
mod models;
pub mod pages;
pub mod server;
mod worksheet;

pub use api::{
    DEFAULT_SAMPLES, Limits, MAX_ANSWER_BYTES, MAX_PLOT_POINTS, MAX_SAMPLES, MAX_SCENE_SHAPES,
    MAX_STEPS, RunRequest, default_samples, run_json, run_json_bytes, scene_json,
};
pub use error::ApiError;
pub use fit::fit_json;
pub use worksheet::{
    MAX_HISTORY_ENTRIES, MAX_SEED, public_verdict, sheet_json, worksheet_files, worksheet_sources,
};

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::http::{HeaderValue, header};
use axum::response::Response;
use axum::routing::{get, post};
use std::net::SocketAddr;
use tower_http::compression::CompressionLayer;

/// The largest request body accepted (bytes). A run request is a few hundred bytes; the
/// limit keeps a careless or hostile client from making the server buffer megabytes.
pub const BODY_LIMIT: usize = 64 * 1024;

/// Scripts and styles only from our own files (no inline script, no eval, no inline
/// style attributes: the chart library sets its styles through the CSSOM, which the policy
/// allows), everything else from us too; images may be `data:`/`blob:` URLs (plot PNGs),
/// and media `blob:` URLs (the video page plays a local file through one, never uploaded).
const CSP: &str = "default-src 'self'; script-src 'self'; style-src 'self'; \
     img-src 'self' data: blob:; media-src 'self' blob:; connect-src 'self'; object-src 'none'; base-uri 'none'; \
     form-action 'self'; frame-ancestors 'none'";

/// The whole service: pages, assets and API, with the default [`Limits`]. Tests drive it
/// without a socket through `tower::ServiceExt::oneshot`.
pub fn app() -> Router {
    app_with(Limits::default())
}

/// The service with the given limits on concurrent work.
pub fn app_with(limits: Limits) -> Router {
    finish(routes(limits))
}

/// The routes of the lab (pages, assets and API) with their own body limits and the
/// JSON fallback, before [`finish`]: another crate merges its routes with these (the
/// classroom's, `dynlab-classroom-web`) and finishes the whole.
pub fn routes(limits: Limits) -> Router {
    Router::new()
        .route("/", get(pages::index))
        .route("/activities/{id}", get(pages::activity))
        .route("/activities/{id}/worksheet", get(pages::worksheet))
        .route("/video", get(pages::video))
        .route("/assets/{*path}", get(assets::asset))
        .route("/api/activities", get(api::list))
        .route("/api/activities/{id}", get(api::detail))
        .route("/api/activities/{id}/run", post(api::run))
        .route("/api/activities/{id}/csv", post(api::csv))
        .route("/api/activities/{id}/xlsx", post(api::xlsx))
        .route("/models", get(pages::models))
        .route("/api/models/examples", get(models::examples))
        .route("/api/models/detail", post(models::detail))
        .route("/api/models/run", post(models::run))
        .route("/api/models/csv", post(models::csv))
        .route("/api/models/check", post(models::check))
        .route("/api/fit", post(fit::fit))
        .route("/api/fit/activity", post(fit::fit_activity))
        .route("/analysis", get(pages::analysis))
        .route("/api/analyze/examples", get(analyze::examples))
        .route("/api/analyze/pendulum-g", post(analyze::pendulum_g))
        .route("/api/analyze/restitution", post(analyze::restitution_route))
        .route("/api/table", post(analyze::columns))
        .route("/api/worksheets", get(worksheet::list))
        .route("/api/worksheets/{id}", get(worksheet::detail))
        .route("/api/worksheets/{id}/check", post(worksheet::check))
        .route("/api/worksheets/{id}/progress", post(worksheet::progress))
        .fallback(api::fallback)
        .layer(axum::Extension(std::sync::Arc::new(limits)))
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(tower_http::timeout::RequestBodyTimeoutLayer::new(
            server::BODY_TIMEOUT,
        ))
}

/// The layers every answer passes through: a JSON 405 for a wrong method, the security
/// headers (the content security policy, `nosniff`, no referrer) and compression.
pub fn finish(routes: Router) -> Router {
    // The routes as one service, so the layers below see its finished answers (with the
    // `Allow` header of a 405).
    Router::new()
        .fallback_service(routes)
        .layer(axum::middleware::from_fn(method_not_allowed))
        .layer(axum::middleware::map_response(security_headers))
        .layer(CompressionLayer::new())
}

/// A wrong method is answered in JSON like every other refusal of the API (axum's own
/// 405 has an empty body). This layer wraps the whole router, so axum's `Allow` header
/// is there to read.
async fn method_not_allowed(
    request: axum::extract::Request,
    next: axum::middleware::Next,
) -> Response {
    let (method, path) = (request.method().clone(), request.uri().path().to_string());
    let response = next.run(request).await;
    if response.status() == axum::http::StatusCode::METHOD_NOT_ALLOWED {
        return api::method_not_allowed(&method, &path, response);
    }
    response
}

async fn security_headers(mut response: Response) -> Response {
    let h = response.headers_mut();
    h.insert(
        header::CONTENT_SECURITY_POLICY,
        HeaderValue::from_static(CSP),
    );
    h.insert(
        header::X_CONTENT_TYPE_OPTIONS,
        HeaderValue::from_static("nosniff"),
    );
    h.insert(
        header::REFERRER_POLICY,
        HeaderValue::from_static("no-referrer"),
    );
    response
}

/// Serves [`app`] on `addr` until Ctrl-C or SIGTERM, then finishes the requests in flight.
pub async fn serve(addr: SocketAddr) -> std::io::Result<()> {
    let listener = tokio::net::TcpListener::bind(addr).await?;
    serve_on(listener).await
}

/// Serves [`app`] on a bound listener (tests bind `127.0.0.1:0` and read the port back)
/// until Ctrl-C or SIGTERM.
pub async fn serve_on(listener: tokio::net::TcpListener) -> std::io::Result<()> {
    server::serve(listener, app()).await
}

async fn shutdown_signal() {
    let ctrl_c = async {
        // If the handler cannot be installed, never resolve: the server keeps running
        // and can still be stopped by SIGTERM or by killing it.
        if tokio::signal::ctrl_c().await.is_err() {
            std::future::pending::<()>().await;
        }
    };
    #[cfg(unix)]
    let terminate = async {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut s) => {
                s.recv().await;
            }
            Err(_) => std::future::pending::<()>().await,
        }
    };
    #[cfg(not(unix))]
    let terminate = std::future::pending::<()>();
    tokio::select! {
        () = ctrl_c => {},
        () = terminate => {},
    }
}
