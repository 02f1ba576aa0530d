//! Refusals, in the lab's one shape: `{"error": message, "field": name | null}` with
//! the status `dynlab_classroom::Error::status` gives, `Retry-After` on a 429, and
//! internal failures logged on the console, never shown (a database message can name
//! tables and values).

use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::http::{HeaderValue, StatusCode, header};
use axum::response::{IntoResponse, Response};
use dynlab_web::ApiError;
use serde_json::json;

/// A refused request: the handlers' error type.
pub struct Refusal(Response);

impl IntoResponse for Refusal {
    fn into_response(self) -> Response {
        self.0
    }
}

impl From<dynlab_classroom::Error> for Refusal {
    fn from(e: dynlab_classroom::Error) -> Self {
        Refusal(from_classroom(&e))
    }
}

impl From<ApiError> for Refusal {
    fn from(e: ApiError) -> Self {
        Refusal(e.into_response())
    }
}

impl From<JsonRejection> for Refusal {
    /// serde's message names the field (`missing field `name``, `unknown field `x`,
    /// expected one of …`); a body that is not JSON, or not sent as JSON, says so.
    fn from(e: JsonRejection) -> Self {
        let status = match e {
            JsonRejection::JsonDataError(_) => StatusCode::UNPROCESSABLE_ENTITY,
            JsonRejection::MissingJsonContentType(_) => StatusCode::UNSUPPORTED_MEDIA_TYPE,
            _ => StatusCode::BAD_REQUEST,
        };
        Refusal(refusal(status, &e.body_text(), None))
    }
}

/// A refusal with a message and the field at fault.
pub fn refusal(status: StatusCode, message: &str, field: Option<&str>) -> Response {
    let body = Json(json!({"error": message, "field": field}));
    (status, [(header::CACHE_CONTROL, "no-store")], body).into_response()
}

/// The answer for a classroom error.
pub fn from_classroom(e: &dynlab_classroom::Error) -> Response {
    let status = StatusCode::from_u16(e.status()).unwrap_or(StatusCode::INTERNAL_SERVER_ERROR);
    if e.is_internal() {
        eprintln!("dynlab classroom: {e}");
        return refusal(
            status,
            "internal error (logged on the server; please tell the instructor)",
            None,
        );
    }
    let message = match e {
        // The field leads the classroom's message; the answer names it apart.
        dynlab_classroom::Error::Invalid { message, .. }
        | dynlab_classroom::Error::Conflict { message, .. } => message.clone(),
        other => other.to_string(),
    };
    let mut response = refusal(status, &message, e.field());
    if let dynlab_classroom::Error::RateLimited { retry_after_s } = e
        && let Ok(v) = HeaderValue::from_str(&retry_after_s.to_string())
    {
        response.headers_mut().insert(header::RETRY_AFTER, v);
    }
    response
}
