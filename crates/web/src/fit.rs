//! `POST /api/fit`: a curve fit of measured columns (the video page's tracks, a typed
//! table) by `dynlab-analysis`, the same code as `dynlab fit FILE.csv`.
//!
//! The request is a small table and the choice of columns and model:
//!
//! ```json
//! {"columns": [{"name": "t", "unit": "s", "values": [0, 0.1, 0.2]},
//!              {"name": "y", "unit": "m", "values": [1.0, 0.95, 0.80]}],
//!  "x": "t", "y": "y", "model": "poly2"}
//! ```
//!
//! The answer carries each parameter with its standard error and unit (derived from the
//! columns' units, as the CLI prints them), the residuals at every point, the residual
//! scatter s, the degrees of freedom and the fitted curve on 200 points for a plot.
//! Refusals are `{"error", "field"}` like every other endpoint; the body limit is the
//! server's ([`crate::BODY_LIMIT`]), which bounds the number of points.

use crate::api::{body, compute};
use crate::error::ApiError;
use axum::Json;
use axum::body::Bytes;
use axum::extract::Extension;
use axum::extract::rejection::BytesRejection;
use dynlab_analysis::fit::{Model, fit as fit_curve};
use serde_json::{Map, Value, json};
use std::sync::Arc;

/// The request's top-level fields.
const FIELDS: [&str; 4] = ["columns", "x", "y", "model"];

/// Points of the fitted curve sent back for the plot.
const CURVE_POINTS: usize = 200;

/// A column as sent.
struct Column {
    name: String,
    unit: String,
    values: Vec<f64>,
}

fn text_field<'a>(fields: &'a Map<String, Value>, name: &str) -> Result<&'a str, ApiError> {
    match fields.get(name) {
        Some(Value::String(s)) => Ok(s),
        None | Some(Value::Null) => Err(ApiError::bad_request("is required", Some(name))),
        Some(other) => Err(ApiError::bad_request(
            format!("must be a string, got {other}"),
            Some(name),
        )),
    }
}

fn columns(fields: &Map<String, Value>) -> Result<Vec<Column>, ApiError> {
    let Some(Value::Array(list)) = fields.get("columns") else {
        return Err(ApiError::bad_request(
            "must be a list of {\"name\", \"unit\", \"values\"}",
            Some("columns"),
        ));
    };
    list.iter()
        .enumerate()
        .map(|(i, c)| {
            let field = format!("columns[{i}]");
            let Value::Object(c) = c else {
                return Err(ApiError::bad_request(
                    "must be an object {\"name\", \"unit\", \"values\"}",
                    Some(&field),
                ));
            };
            let name = match c.get("name") {
                Some(Value::String(s)) if !s.trim().is_empty() => s.trim().to_string(),
                _ => {
                    return Err(ApiError::bad_request(
                        "needs a non-empty \"name\"",
                        Some(&field),
                    ));
                }
            };
            let unit = match c.get("unit") {
                None | Some(Value::Null) => String::new(),
                Some(Value::String(s)) => s.trim().to_string(),
                Some(other) => {
                    return Err(ApiError::bad_request(
                        format!("\"unit\" must be a string, got {other}"),
                        Some(&name),
                    ));
                }
            };
            let Some(Value::Array(vs)) = c.get("values") else {
                return Err(ApiError::bad_request(
                    "needs \"values\": a list of numbers",
                    Some(&name),
                ));
            };
            let values = vs
                .iter()
                .enumerate()
                .map(|(k, v)| {
                    v.as_f64().filter(|v| v.is_finite()).ok_or_else(|| {
                        ApiError::invalid(&name, format!("row {}: {v} is not a number", k + 1))
                    })
                })
                .collect::<Result<Vec<f64>, _>>()?;
            Ok(Column { name, unit, values })
        })
        .collect()
}

/// Reads the request and fits; the whole answer as JSON.
fn fit_json(raw: &[u8]) -> Result<Value, ApiError> {
    let value: Value = serde_json::from_slice(raw)
        .map_err(|e| ApiError::bad_request(format!("the body is not JSON: {e}"), None))?;
    let Value::Object(fields) = value else {
        return Err(ApiError::bad_request(
            "the body must be a JSON object {\"columns\", \"x\", \"y\", \"model\"}",
            None,
        ));
    };
    if let Some(unknown) = fields.keys().find(|k| !FIELDS.contains(&k.as_str())) {
        return Err(ApiError::bad_request(
            format!("unknown field; the fields are {}", FIELDS.join(", ")),
            Some(unknown),
        ));
    }
    let model: Model = text_field(&fields, "model")?
        .parse()
        .map_err(|e: dynlab_analysis::AnalysisError| ApiError::invalid("model", e.message))?;
    let cols = columns(&fields)?;
    let pick = |flag: &str| -> Result<&Column, ApiError> {
        let name = text_field(&fields, flag)?;
        cols.iter()
            .find(|c| c.name.eq_ignore_ascii_case(name))
            .ok_or_else(|| {
                let have: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
                ApiError::invalid(
                    flag,
                    format!("no column '{name}'; the table has {}", have.join(", ")),
                )
            })
    };
    let (x, y) = (pick("x")?, pick("y")?);
    let f = fit_curve(model, &x.values, &y.values).map_err(|e| {
        // The analysis names "data" for a problem with the points: point at the y column.
        let field = if e.field == "data" {
            y.name.as_str()
        } else {
            e.field.as_str()
        };
        ApiError::invalid(field, e.message)
    })?;
    let units = model.param_units(&x.unit, &y.unit);
    let params: Vec<Value> = f
        .params
        .iter()
        .zip(&units)
        .map(|(p, u)| json!({"name": p.name, "value": p.value, "sigma": p.sigma, "unit": u}))
        .collect();
    let (lo, hi) = x
        .values
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let cx: Vec<f64> = (0..CURVE_POINTS)
        .map(|k| lo + (hi - lo) * k as f64 / (CURVE_POINTS - 1) as f64)
        .collect();
    let cy: Vec<f64> = cx.iter().map(|&v| f.predict(v)).collect();
    Ok(json!({
        "model": fields.get("model"),
        "formula": model.formula(),
        "x": {"name": x.name, "unit": x.unit},
        "y": {"name": y.name, "unit": y.unit},
        "params": params,
        "residuals": f.residuals,
        "s": f.s,
        "dof": f.dof,
        "curve": {"x": cx, "y": cy},
    }))
}

/// `POST /api/fit`.
pub async fn fit(
    Extension(limits): Extension<Arc<crate::Limits>>,
    raw: Result<Bytes, BytesRejection>,
) -> Result<Json<Value>, ApiError> {
    let raw = body(raw)?;
    let value = compute(&limits, move || fit_json(&raw)).await?;
    Ok(Json(value))
}
