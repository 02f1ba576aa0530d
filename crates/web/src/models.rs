//! The API of the model editor: a model file typed in the browser, read, described, run
//! and checked, with the same answers as `dynlab solve` and `dynlab check`.
//!
//! Every request carries the whole model text (`"model"`), so the server keeps nothing
//! between requests: a loaded model, with its names and tables, lives for its request
//! and is freed with it, so a class editing and re-running models does not grow the
//! server, and no client can fill a store that others need.
//!
//! - `GET /api/models/examples` — the example models, `[{name, title, text}]`.
//! - `POST /api/models/detail` — `{"model": TEXT}`: the page's description (as
//!   `GET /api/activities/{id}`) plus the equations, and for a `[lagrangian]` model the
//!   derived equations as text and LaTeX.
//! - `POST /api/models/run` — `{"model": TEXT, "params", "method", "dt", "rtol", "atol",
//!   "samples"}`: the run, as `POST /api/activities/{id}/run`.
//! - `POST /api/models/csv` — the run's table as CSV.
//! - `POST /api/models/check` — `{"model": TEXT, "against": TEXT | ACTIVITY-ID}`: the
//!   report of `dynlab check --json`.
//!
//! A model the loader refuses is a 422 `{"error", "field": "model", "line", "column",
//! "width"}`, the line and column of the mistake in the text.

use crate::api::{
    JsonBody, RunRequest, compute, csv_response, detail_json, json_response, run_json_bytes,
};
use crate::error::ApiError;
use axum::Json;
use axum::body::Bytes;
use axum::http::StatusCode;
use axum::response::{IntoResponse, Response};
use dynlab_activities::{Activity, report};
use dynlab_model::{Model, ModelActivity, ModelError};
use serde_json::{Map, Value, json};

/// The example models offered in the editor (the files of `models/`).
const EXAMPLES: &[(&str, &str)] = &[
    (
        "elastic-pendulum.toml",
        include_str!("../../../models/elastic-pendulum.toml"),
    ),
    (
        "double-pendulum-lagrange.toml",
        include_str!("../../../models/double-pendulum-lagrange.toml"),
    ),
    (
        "double-pendulum.toml",
        include_str!("../../../models/double-pendulum.toml"),
    ),
    (
        "spring-throw-drag.toml",
        include_str!("../../../models/spring-throw-drag.toml"),
    ),
    (
        "damped-oscillator.toml",
        include_str!("../../../models/damped-oscillator.toml"),
    ),
    (
        "pendulum-cartesian.toml",
        include_str!("../../../models/pendulum-cartesian.toml"),
    ),
    (
        "pendulum-drag.toml",
        include_str!("../../../models/pendulum-drag.toml"),
    ),
];

/// A refusal of a request about a model: an API error, or the model's own error with
/// its place in the text.
pub enum ModelFailure {
    /// Bad request, bad parameter, failed run.
    Api(ApiError),
    /// The model text is refused at a line and column.
    Model(ModelError),
}

impl From<ApiError> for ModelFailure {
    fn from(e: ApiError) -> Self {
        ModelFailure::Api(e)
    }
}

impl IntoResponse for ModelFailure {
    fn into_response(self) -> Response {
        match self {
            ModelFailure::Api(e) => e.into_response(),
            ModelFailure::Model(e) => (
                StatusCode::UNPROCESSABLE_ENTITY,
                Json(json!({
                    "error": e.to_string(),
                    "field": "model",
                    "line": e.line,
                    "column": e.column,
                    "width": e.width,
                })),
            )
                .into_response(),
        }
    }
}

/// The request body as an object, and its model text taken out of it.
fn split(bytes: Bytes) -> Result<(String, Map<String, Value>), ApiError> {
    let value: Value = serde_json::from_slice(&bytes)
        .map_err(|e| ApiError::bad_request(format!("the body is not JSON: {e}"), None))?;
    let Value::Object(mut fields) = value else {
        return Err(ApiError::bad_request(
            "the body must be a JSON object such as {\"model\": \"[model]\\nid = ...\"}",
            None,
        ));
    };
    match fields.remove("model") {
        Some(Value::String(text)) => Ok((text, fields)),
        None => Err(ApiError::bad_request(
            "the body needs \"model\": the text of the model file",
            Some("model"),
        )),
        Some(other) => Err(ApiError::bad_request(
            format!("must be the model file's text as a string, got {other}"),
            Some("model"),
        )),
    }
}

fn load(text: &str) -> Result<ModelActivity, ModelFailure> {
    let model = Model::parse(text).map_err(ModelFailure::Model)?;
    Ok(ModelActivity::new(model))
}

/// Runs `f` on a worker within the server's limits (loading a model is work too: the
/// derivation of a Lagrangian's equations happens there).
async fn with_model<T: Send + 'static>(
    gate: &crate::gate::Gate,
    text: String,
    f: impl FnOnce(ModelActivity) -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ModelFailure> {
    compute(gate, move || {
        Ok(match load(&text) {
            Ok(a) => f(a).map_err(ModelFailure::Api),
            Err(e) => Err(e),
        })
    })
    .await?
}

/// `GET /api/models/examples`: the examples of `models/`, then every built-in activity
/// as a model file (`activities/<id>.toml`: its equations, to change and run).
pub async fn examples() -> Json<Value> {
    let builtins = dynlab_model::builtin::BUILTIN_MODELS
        .iter()
        .map(|(id, text)| (format!("activities/{id}.toml"), *text));
    Json(Value::Array(
        EXAMPLES
            .iter()
            .map(|(name, text)| (name.to_string(), *text))
            .chain(builtins)
            .map(|(name, text)| {
                let title = Model::parse(text).map_or_else(|_| name.clone(), |m| m.title);
                json!({"name": name, "title": title, "text": text})
            })
            .collect(),
    ))
}

/// `POST /api/models/detail`.
pub async fn detail(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ModelFailure> {
    let (text, _) = split(raw)?;
    let value = with_model(&gate, text, |a| {
        let mut v = detail_json(&a);
        let m = a.model();
        let equations: Vec<String> = m.to_string().lines().map(str::to_string).collect();
        let derived: Vec<Value> = m
            .derived_equations()
            .iter()
            .zip(m.derived_latex())
            .map(|((l, r), tex)| {
                json!({
                    "text": format!("{l} = {r}"),
                    "pretty": format!(
                        "{} = {}",
                        dynlab_model::simplify::pretty(l),
                        dynlab_model::simplify::pretty(r)
                    ),
                    "latex": tex,
                })
            })
            .collect();
        if let Value::Object(map) = &mut v {
            map.insert("equations".into(), json!(equations));
            map.insert("lagrangian".into(), json!(m.lagrange.is_some()));
            map.insert("derived".into(), json!(derived));
            // The model page offers CSV, JSON and PNG.
            map.insert("downloads".into(), json!(["csv", "json", "png"]));
        }
        Ok(v)
    })
    .await?;
    Ok(Json(value))
}

/// The run request inside a model request (every field but `"model"`).
fn run_request(a: &ModelActivity, fields: Map<String, Value>) -> Result<RunRequest<'_>, ApiError> {
    let rest = serde_json::to_vec(&Value::Object(fields)).unwrap_or_default();
    RunRequest::parse(a, &rest)
}

/// `POST /api/models/run`.
pub async fn run(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Response, ModelFailure> {
    let (text, fields) = split(raw)?;
    let (bytes, seconds) = with_model(&gate, text, move |a| {
        let t0 = std::time::Instant::now();
        let req = run_request(&a, fields)?;
        let v = run_json_bytes(&a, &req)?;
        Ok((v, t0.elapsed().as_secs_f64()))
    })
    .await?;
    let timing = format!(
        "run;dur={:.3};desc=\"load, solve, plots and scene\"",
        seconds * 1e3
    );
    Ok(json_response(bytes, timing))
}

/// `POST /api/models/csv`.
pub async fn csv(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Response, ModelFailure> {
    let (text, fields) = split(raw)?;
    let (id, bytes) = with_model(&gate, text, move |a| {
        let req = run_request(&a, fields)?;
        let outcome = req.run(&a)?;
        let mut out = Vec::new();
        report::write_csv(&outcome.table, &mut out).map_err(|e| ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: format!("cannot write CSV: {e}"),
            field: None,
        })?;
        Ok((a.id().to_string(), out))
    })
    .await?;
    Ok(csv_response(&id, bytes))
}

/// `POST /api/models/check`: `{"model": YOURS, "against": REFERENCE}`, the reference a
/// model text or a built-in activity's id.
pub async fn check(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ModelFailure> {
    let (text, mut fields) = split(raw)?;
    let against = match fields.remove("against") {
        // An activity id: its equations as a model file.
        Some(Value::String(t)) if dynlab_model::builtin::builtin_model(t.trim()).is_some() => {
            dynlab_model::builtin::builtin_model(t.trim())
                .unwrap_or_default()
                .to_string()
        }
        Some(Value::String(t)) => t,
        _ => {
            return Err(ApiError::bad_request(
                "the body needs \"against\": the text of the reference model (e.g. a [lagrangian] one)",
                Some("against"),
            )
            .into());
        }
    };
    if let Some(unknown) = fields.keys().next() {
        return Err(ApiError::bad_request(
            "unknown field; a check takes \"model\" and \"against\"",
            Some(unknown),
        )
        .into());
    }
    let outcome: Result<Value, ModelFailure> = compute(&gate, move || {
        let yours = Model::parse(&text).map_err(ModelFailure::Model);
        let reference = Model::parse(&against).map_err(|e| {
            ModelFailure::Api(ApiError::invalid(
                "against",
                format!("the reference model: {e}"),
            ))
        });
        Ok((|| -> Result<Value, ModelFailure> {
            let (yours, reference) = (yours?, reference?);
            let report = dynlab_model::check::check(
                &yours,
                &reference,
                &dynlab_model::check::CheckOptions::default(),
            )
            .map_err(|e| ModelFailure::Api(ApiError::invalid("against", e.0)))?;
            let mut v = serde_json::to_value(&report).unwrap_or_default();
            if let Value::Object(map) = &mut v {
                map.insert("text".into(), json!(report.to_string()));
            }
            Ok(v)
        })())
    })
    .await?;
    Ok(Json(outcome?))
}
