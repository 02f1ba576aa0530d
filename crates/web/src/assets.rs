//! The embedded front end: pages, scripts, styles and the vendored chart library.
//!
//! `rust-embed` puts every file of `crates/web/assets/` into the binary (in every
//! profile, thanks to `debug-embed`), so the server needs nothing on disk at run time.

use crate::error::ApiError;
use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use dynlab_activities::find;
use rust_embed::Embed;

#[derive(Embed)]
#[folder = "assets/"]
struct Assets;

/// The content type of an asset, from its extension (the few kinds we ship).
fn content_type(path: &str) -> &'static str {
    match path.rsplit_once('.').map(|(_, ext)| ext) {
        Some("html") => "text/html; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("ico") => "image/x-icon",
        Some("json") => "application/json",
        _ => "text/plain; charset=utf-8",
    }
}

fn file(path: &str, status: StatusCode) -> Response {
    match Assets::get(path) {
        Some(f) => {
            // Vendored files carry their version in the path and never change; our own
            // files change with every build, so the browser revalidates them.
            let cache = if path.starts_with("vendor/") {
                "public, max-age=31536000, immutable"
            } else {
                "no-cache"
            };
            (
                status,
                [
                    (header::CONTENT_TYPE, content_type(path)),
                    (header::CACHE_CONTROL, cache),
                ],
                f.data.into_owned(),
            )
                .into_response()
        }
        None => ApiError::not_found(format!("no asset '{path}'")).into_response(),
    }
}

/// `GET /`: the index of the activities.
pub async fn index_page() -> Response {
    file("index.html", StatusCode::OK)
}

/// `GET /activities/{id}`: the activity page (it reads its id from the URL and fetches
/// the rest from the API); an unknown id gets the not-found page with a 404.
pub async fn activity_page(Path(id): Path<String>) -> Response {
    if find(&id).is_some() {
        file("activity.html", StatusCode::OK)
    } else {
        file("404.html", StatusCode::NOT_FOUND)
    }
}

/// `GET /models`: the model editor, which is the activity page with the editor in it
/// (the model travels in the URL's fragment, which the server never sees).
pub async fn model_page() -> Response {
    static PAGE: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    match PAGE.get_or_init(model_html) {
        Some(html) => (
            StatusCode::OK,
            [
                (header::CONTENT_TYPE, content_type("model.html")),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            html.clone(),
        )
            .into_response(),
        None => ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: "the model page could not be built from the activity page (a defect, please report it)".into(),
            field: None,
        }
        .into_response(),
    }
}

/// `activity.html` with `model-editor.html` after the summary, `model.js` (which makes
/// the typed model the page's source) before `activity.js`, and the breadcrumb and the
/// statement adjusted. None if a marker is missing from the page.
fn model_html() -> Option<String> {
    let text = |path: &str| String::from_utf8(Assets::get(path)?.data.into_owned()).ok();
    let mut page = text("activity.html")?;
    let editor = text("model-editor.html")?;
    let edits = [
        (
            r#"<script src="/assets/activity.js" defer></script>"#,
            "<script src=\"/assets/model.js\" defer></script>\n<script src=\"/assets/activity.js\" defer></script>".to_string(),
        ),
        (
            r#"<main id="main" class="activity">"#,
            r#"<main id="main" class="activity model-page">"#.to_string(),
        ),
        (
            r#"<p id="summary" class="lead"></p>"#,
            format!("<p id=\"summary\" class=\"lead\"></p>\n{editor}"),
        ),
        (
            r#"<a href="/">Activities</a> › <span id="crumb-title">"#,
            r#"<a href="/">Activities</a> › <a href="/models">Your model</a> › <span id="crumb-title">"#.to_string(),
        ),
        (
            "<details open><summary>The problem</summary>",
            "<details><summary>The problem statement</summary>".to_string(),
        ),
    ];
    for (marker, replacement) in edits {
        if !page.contains(marker) {
            return None;
        }
        page = page.replacen(marker, &replacement, 1);
    }
    Some(page)
}

/// `GET /activities/{id}/worksheet`: the activity page with its worksheet beside it
/// (`worksheet.js` reads the seed from the URL and the questions from the API); an
/// activity without a worksheet gets the not-found page.
pub async fn worksheet_page(Path(id): Path<String>) -> Response {
    if crate::worksheet::for_activity(&id).is_none() {
        return file("404.html", StatusCode::NOT_FOUND);
    }
    static PAGE: std::sync::OnceLock<Option<String>> = std::sync::OnceLock::new();
    match PAGE.get_or_init(worksheet_html) {
        Some(html) => (
            StatusCode::OK,
            [
                (header::CONTENT_TYPE, content_type("worksheet.html")),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            html.clone(),
        )
            .into_response(),
        None => ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: "the worksheet page could not be built from the activity page (a defect, please report it)".into(),
            field: None,
        }
        .into_response(),
    }
}

/// `activity.html` with `worksheet.html` (the questions) after the output, `worksheet.js`
/// (which makes the team's variant the page's parameters) before `activity.js`, the
/// results table hidden (the questions ask for them), and the breadcrumb through the
/// activity. None if a marker is missing from the page.
fn worksheet_html() -> Option<String> {
    let text = |path: &str| String::from_utf8(Assets::get(path)?.data.into_owned()).ok();
    let mut page = text("activity.html")?;
    let sheet = text("worksheet.html")?;
    let edits = [
        (
            r#"<script src="/assets/activity.js" defer></script>"#,
            "<script src=\"/assets/worksheet.js\" defer></script>\n<script src=\"/assets/activity.js\" defer></script>".to_string(),
        ),
        (
            r#"<main id="main" class="activity">"#,
            r#"<main id="main" class="activity worksheet-page">"#.to_string(),
        ),
        ("</main>", format!("{sheet}</main>")),
        // The results are what the questions ask: not listed beside them.
        (
            r#"<div class="card">
      <h2>Results</h2>"#,
            r#"<p class="note" id="results-hidden">The results table is hidden on a worksheet: the questions ask for those numbers. Find them from the plots, the motion and the downloads, as the paper's teams did.</p>
    <div class="card" id="results-card" hidden>
      <h2>Results</h2>"#
                .to_string(),
        ),
        (
            r#"<a href="/">Activities</a> › <span id="crumb-title">…</span>"#,
            r#"<a href="/">Activities</a> › <a id="crumb-activity" href="/"><span id="crumb-title">…</span></a> › worksheet"#.to_string(),
        ),
    ];
    for (marker, replacement) in edits {
        if !page.contains(marker) {
            return None;
        }
        page = page.replacen(marker, &replacement, 1);
    }
    Some(page)
}

/// `GET /video`: the video-analysis page (everything runs in the browser).
pub async fn video_page() -> Response {
    file("video.html", StatusCode::OK)
}

/// `GET /analysis`: the data-analysis page (tables typed or opened in the browser, sent
/// to the analysis API as text).
pub async fn analysis_page() -> Response {
    file("analysis.html", StatusCode::OK)
}

/// `GET /assets/{path}`.
pub async fn asset(Path(path): Path<String>) -> Response {
    file(&path, StatusCode::OK)
}

/// The not-found page, with a 404.
pub fn not_found_page() -> Response {
    file("404.html", StatusCode::NOT_FOUND)
}
