//! The embedded front end: scripts, styles, the favicon and the vendored chart library,
//! under `/assets/`. The pages that load them are templates (see the `pages` module).
//!
//! `rust-embed` puts every file of `crates/web/assets/` into the binary (in every
//! profile, thanks to `debug-embed`), so the server needs nothing on disk at run time.

use crate::error::ApiError;
use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use rust_embed::Embed;

#[derive(Embed)]
#[folder = "assets/"]
struct Assets;

/// The content type of an asset, from its extension (the few kinds we ship).
fn content_type(path: &str) -> &'static str {
    match path.rsplit_once('.').map(|(_, ext)| ext) {
        Some("css") => "text/css; charset=utf-8",
        Some("js") => "text/javascript; charset=utf-8",
        Some("svg") => "image/svg+xml",
        Some("png") => "image/png",
        Some("ico") => "image/x-icon",
        Some("json") => "application/json",
        _ => "text/plain; charset=utf-8",
    }
}

/// `GET /assets/{path}`: the embedded file, or a 404 refusal.
pub async fn asset(Path(path): Path<String>) -> Response {
    match Assets::get(&path) {
        Some(f) => {
            // Vendored files carry their version in the path and never change; our own
            // files change with every build, so the browser revalidates them.
            let cache = if path.starts_with("vendor/") {
                "public, max-age=31536000, immutable"
            } else {
                "no-cache"
            };
            (
                StatusCode::OK,
                [
                    (header::CONTENT_TYPE, content_type(&path)),
                    (header::CACHE_CONTROL, cache),
                ],
                f.data.into_owned(),
            )
                .into_response()
        }
        None => ApiError::not_found(format!("no asset '{path}'")).into_response(),
    }
}
