//! The one error type of the API: a status, a sentence, and the field at fault.
//!
//! Every refusal the server gives is `{"error": message, "field": name | null}` with a 4xx
//! status (503 when it is busy), so the page can put the message next to the control that
//! caused it.

use axum::Json;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use dynlab_activities::{ActivityError, ParamError};
use serde_json::json;

/// A refused request.
#[derive(Debug, Clone, PartialEq)]
pub struct ApiError {
    /// 400 (malformed body), 404 (no such activity or page), 413 (body too large),
    /// 422 (well-formed but not acceptable values), 429 (the client has its share of
    /// the server's places already), 500 (a defect), 503 (busy or over the time limit).
    pub status: StatusCode,
    /// What is wrong, in a sentence.
    pub message: String,
    /// The parameter or field at fault (`k`, `dt`, `samples`), when there is one.
    pub field: Option<String>,
}

impl ApiError {
    /// A 400: the body is not what the API reads.
    pub fn bad_request(message: impl Into<String>, field: Option<&str>) -> Self {
        Self {
            status: StatusCode::BAD_REQUEST,
            message: message.into(),
            field: field.map(str::to_string),
        }
    }

    /// A 422: the body is well-formed, but a value is refused.
    pub fn invalid(field: &str, message: impl Into<String>) -> Self {
        Self {
            status: StatusCode::UNPROCESSABLE_ENTITY,
            message: message.into(),
            field: Some(field.to_string()),
        }
    }

    /// A 404.
    pub fn not_found(message: impl Into<String>) -> Self {
        Self {
            status: StatusCode::NOT_FOUND,
            message: message.into(),
            field: None,
        }
    }
}

impl From<ParamError> for ApiError {
    fn from(e: ParamError) -> Self {
        Self::invalid(&e.field, e.message)
    }
}

impl From<ActivityError> for ApiError {
    /// A refused parameter names its field; a failed integration (too many steps, a step
    /// size underflow) is the consequence of the values sent, so it is a 422 as well.
    fn from(e: ActivityError) -> Self {
        match e {
            ActivityError::Param(p) => p.into(),
            other => Self {
                status: StatusCode::UNPROCESSABLE_ENTITY,
                field: other.field().map(str::to_string),
                message: other.to_string(),
            },
        }
    }
}

impl IntoResponse for ApiError {
    /// A 503 (busy, or over the time limit) or a 429 (the client's share of the places
    /// taken) carries `Retry-After: 1`: a client that honours it waits a second instead
    /// of adding to the crowd at once.
    fn into_response(self) -> Response {
        let body = Json(json!({"error": self.message, "field": self.field}));
        if self.status == StatusCode::SERVICE_UNAVAILABLE
            || self.status == StatusCode::TOO_MANY_REQUESTS
        {
            (self.status, [(header::RETRY_AFTER, "1")], body).into_response()
        } else {
            (self.status, body).into_response()
        }
    }
}
