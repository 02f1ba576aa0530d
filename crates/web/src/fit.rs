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

use crate::api::{JsonBody, compute};
use crate::error::ApiError;
use axum::Json;
use dynlab_activities::units::{Dimension, parse_quantity};
use dynlab_analysis::fit::{Model, fit as fit_curve};
use serde_json::{Map, Value, json};
use std::borrow::Cow;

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

/// Reads a `POST /api/fit` body and fits; the whole answer as JSON (what the route
/// answers, without the server around it: the fuzz target calls it).
pub fn fit_json(raw: &[u8]) -> Result<Value, ApiError> {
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
    let pick = |flag: &str| pick_column(&fields, &cols, flag);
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
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    let value = compute(&gate, move || fit_json(&raw)).await?;
    Ok(Json(value))
}

/// The column that field `flag` (`"x"`, `"y"`) names.
fn pick_column<'a>(
    fields: &Map<String, Value>,
    cols: &'a [Column],
    flag: &str,
) -> Result<&'a Column, ApiError> {
    let name = text_field(fields, flag)?;
    cols.iter()
        .find(|c| c.name.eq_ignore_ascii_case(name))
        .ok_or_else(|| {
            let have: Vec<&str> = cols.iter().map(|c| c.name.as_str()).collect();
            ApiError::invalid(
                flag,
                format!("no column '{name}'; the table has {}", have.join(", ")),
            )
        })
}

/// The fields of an activity fit.
const ACTIVITY_FIELDS: [&str; 6] = ["columns", "x", "y", "activity", "estimate", "params"];

/// A column's values in SI units of `dim` (the table's values are in its header's unit).
fn in_si(c: &Column, dim: Dimension) -> Result<Vec<f64>, ApiError> {
    let scale = if c.unit.is_empty() {
        1.0
    } else {
        parse_quantity(&format!("1 {}", c.unit), dim).map_err(|e| {
            ApiError::invalid(
                &c.name,
                format!(
                    "the unit [{}] is not one of {}: {e}",
                    c.unit,
                    dim.describe()
                ),
            )
        })?
    };
    Ok(c.values.iter().map(|v| v * scale).collect())
}

/// Reads an activity-fit request and fits; the answer as JSON.
fn activity_fit_json(raw: &[u8]) -> Result<Value, ApiError> {
    let value: Value = serde_json::from_slice(raw)
        .map_err(|e| ApiError::bad_request(format!("the body is not JSON: {e}"), None))?;
    let Value::Object(fields) = value else {
        return Err(ApiError::bad_request(
            "the body must be a JSON object with columns, x, y, activity and estimate",
            None,
        ));
    };
    if let Some(unknown) = fields
        .keys()
        .find(|k| !ACTIVITY_FIELDS.contains(&k.as_str()))
    {
        return Err(ApiError::bad_request(
            format!(
                "unknown field; the fields are {}",
                ACTIVITY_FIELDS.join(", ")
            ),
            Some(unknown),
        ));
    }
    let id = text_field(&fields, "activity")?;
    let a = dynlab_activities::find(id).ok_or_else(|| {
        let ids: Vec<&str> = dynlab_activities::all().iter().map(|a| a.id()).collect();
        ApiError::invalid(
            "activity",
            format!(
                "unknown activity '{id}'; the activities are {}",
                ids.join(", ")
            ),
        )
    })?;
    let names: Vec<String> = match fields.get("estimate") {
        Some(Value::Array(items)) => items
            .iter()
            .map(|v| v.as_str().map(str::to_string))
            .collect::<Option<Vec<_>>>()
            .ok_or_else(|| ApiError::invalid("estimate", "must be a list of parameter names"))?,
        Some(Value::String(s)) => s.split(',').map(|n| n.trim().to_string()).collect(),
        _ => {
            return Err(ApiError::bad_request(
                "is required: the parameters to estimate, e.g. [\"g\"]",
                Some("estimate"),
            ));
        }
    };
    let mut base = a.defaults();
    if let Some(v) = fields.get("params") {
        let Value::Object(map) = v else {
            return Err(ApiError::invalid(
                "params",
                "must be an object of NAME: value (SI number or \"text with a unit\")",
            ));
        };
        for (name, v) in map {
            match v {
                Value::Number(n) => base.set_number(name, n.as_f64().unwrap_or(f64::NAN))?,
                Value::String(s) => base.set_text(name, s)?,
                other => {
                    return Err(ApiError::invalid(
                        name,
                        format!("must be a number (SI) or a string with units, got {other}"),
                    ));
                }
            }
        }
    }
    a.check(&base)?;
    let cols = columns(&fields)?;
    let pick = |flag: &str| pick_column(&fields, &cols, flag);
    let (xc, yc) = (pick("x")?, pick("y")?);
    // The measured column is compared with the activity's motion column of that name, in
    // that column's SI unit (the CLI's `dynlab fit --activity` does the same).
    // The probe names the motion's columns: a run to the first measurement after t = 0
    // is enough where the activity has a time span (the fit's runs stop at the last).
    let t = in_si(xc, Dimension::TIME)?;
    let mut probe_params = base.clone();
    if let Some(&first) = t.iter().find(|&&v| v > 0.0)
        && a.params().iter().any(|p| p.name == "t_end")
        && probe_params.opt("t_end").is_some_and(|end| end > first)
    {
        probe_params.set_number("t_end", first)?;
    }
    let probe_numerics = dynlab_activities::Numerics {
        samples: Some(2),
        max_steps: Some(crate::MAX_STEPS),
        ..Default::default()
    };
    let probe = a
        .run(&probe_params, &probe_numerics)
        .map_err(|e| crate::api::run_error(a, &probe_params, &probe_numerics, e))?;
    let motion = probe.motion();
    let Some(model_column) = motion.column(&yc.name) else {
        let have: Vec<&str> = motion.columns.iter().map(|c| c.name).collect();
        return Err(ApiError::invalid(
            "y",
            format!(
                "{} has no motion column '{}'; name the measured column as one of {}",
                a.id(),
                yc.name,
                have.join(", ")
            ),
        ));
    };
    let dim = Dimension::of_unit(model_column.unit).unwrap_or(Dimension::DIMENSIONLESS);
    let y = in_si(yc, dim)?;
    let refs: Vec<&str> = names.iter().map(String::as_str).collect();
    let f = dynlab_analysis::model_fit::fit_activity_within(
        a,
        &base,
        &refs,
        model_column.name,
        &t,
        &y,
        Some(crate::MAX_STEPS),
    )
    .map_err(|e| {
        let field = if e.field == "data" {
            yc.name.clone()
        } else {
            e.field.clone()
        };
        ApiError::invalid(&field, e.message)
    })?;
    let unit_of = |n: &str| {
        a.params()
            .iter()
            .find(|s| s.name == n)
            .map_or(Cow::Borrowed(""), |s| s.unit())
    };
    // The fitted motion at the measurement times: measured minus residual.
    let fitted: Vec<f64> = y.iter().zip(&f.residuals).map(|(v, r)| v - r).collect();
    Ok(json!({
        "activity": a.id(),
        "column": {"name": model_column.name, "unit": model_column.unit},
        "params": f.params.iter().map(|p| json!({
            "name": p.name, "value": p.value, "sigma": p.sigma, "unit": unit_of(&p.name),
        })).collect::<Vec<_>>(),
        "t": t,
        "measured": y,
        "fitted": fitted,
        "residuals": f.residuals,
        "s": f.s,
        "dof": f.dof,
        "runs": f.runs,
    }))
}

/// `POST /api/fit/activity`: an activity's parameters estimated from a measured motion
/// column (`dynlab fit FILE --activity ID --estimate NAMES`): `{"columns", "x", "y",
/// "activity", "estimate": ["g"], "params": {"L": "1.2 m"}}`. The answer is in SI units
/// of the activity's column, with each estimate ± σ.
pub async fn fit_activity(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    let value = compute(&gate, move || activity_fit_json(&raw)).await?;
    Ok(Json(value))
}
