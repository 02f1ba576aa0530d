//! Measured tables on the web: the experiments' analyses of `dynlab analyze` and the
//! table reader of `dynlab fit`, over [`dynlab_analysis`].
//!
//! Every request is `{"csv": TEXT}`: the table exactly as a student types it or as a CSV
//! file holds it, units in the headers (`L [ft],N,total [s]`). The server reads it with
//! the same parser as the command line ([`Table::parse`]), so a table gives the same
//! numbers in both places, and a refusal names the column and row the parser names.
//!
//! - `POST /api/analyze/pendulum-g`: the trials as read (SI), g ± σ per trial (through
//!   the pendulum-g activity, amplitude-corrected), the inverse-variance weighted mean,
//!   and the T0² against L regression with its residuals; the points of that plot with
//!   their error bars, σ(T0²) = 2 T0² σ_T / T (T0 is proportional to T at a fixed θ0).
//! - `POST /api/analyze/restitution`: e ± σ per ball and the `e=…` text for stacked-balls.
//! - `POST /api/table`: the parsed columns `{name, unit, values}` in the header's unit, the
//!   request `POST /api/fit` takes.
//! - `GET /api/analyze/examples`: the example tables of `data/` (synthetic, and said so in
//!   their first line), which the analysis page starts from.
//!
//! Numbers are SI (a `units` object names each); the body limit is the server's.

use crate::api::{JsonBody, compute};
use crate::error::ApiError;
use axum::Json;
use dynlab_activities::pendulum_g::elliptic_k;
use dynlab_activities::units::Dimension;
use dynlab_analysis::AnalysisError;
use dynlab_analysis::measure::{pendulum, restitution, trials_from};
use dynlab_analysis::table::Table;
use serde_json::{Value, json};
use std::f64::consts::PI;

/// The example tables, compiled in from `data/` so the page and the files cannot drift.
const PENDULUM_EXAMPLE: &str = include_str!("../../../data/pendulum-trials.csv");
const DROPS_EXAMPLE: &str = include_str!("../../../data/drops.csv");
const SWING_EXAMPLE: &str = include_str!("../../../data/swing.csv");

/// An analysis refusal as an API refusal: the parser's field (`csv`, a column name) and
/// message (`line 3: …`, `row 2: 'x' is not a number`). The analysis says `data` for a
/// problem with the table as a whole; that is the request's `csv` field.
fn refused(e: AnalysisError) -> ApiError {
    let field = if e.field == "data" {
        "csv"
    } else {
        e.field.as_str()
    };
    ApiError::invalid(field, e.message)
}

/// Reads `{"csv": TEXT}` (nothing else) and parses the table.
fn table(raw: &[u8]) -> Result<Table, ApiError> {
    let value: Value = serde_json::from_slice(raw)
        .map_err(|e| ApiError::bad_request(format!("the body is not JSON: {e}"), None))?;
    let Value::Object(fields) = value else {
        return Err(ApiError::bad_request(
            "the body must be a JSON object {\"csv\": TEXT}",
            None,
        ));
    };
    if let Some(unknown) = fields.keys().find(|k| k.as_str() != "csv") {
        return Err(ApiError::bad_request(
            "unknown field; the only field is csv",
            Some(unknown),
        ));
    }
    let text = match fields.get("csv") {
        Some(Value::String(s)) => s,
        None | Some(Value::Null) => {
            return Err(ApiError::bad_request(
                "is required: the table as CSV text",
                Some("csv"),
            ));
        }
        Some(other) => {
            return Err(ApiError::bad_request(
                format!("must be the table as CSV text, got {other}"),
                Some("csv"),
            ));
        }
    };
    if text.trim().is_empty() {
        return Err(ApiError::invalid(
            "csv",
            "the table is empty: a header line (L [ft],T [s]) and one row per measurement",
        ));
    }
    Table::parse(text).map_err(refused)
}

/// The small-angle-equivalent period T0 = T π / (2 K(sin(θ0/2))), as the regression uses.
fn small_angle_period(t: f64, theta0: f64) -> f64 {
    t * PI / (2.0 * elliptic_k((theta0.abs() / 2.0).sin()))
}

/// The pendulum answer.
fn pendulum_json(table: &Table) -> Result<Value, ApiError> {
    let trials = trials_from(table).map_err(refused)?;
    let a = pendulum(&trials).map_err(refused)?;
    // N swings in a total time, echoed as read when the table has them.
    let swings = table
        .quantity("N", Dimension::DIMENSIONLESS)
        .map_err(refused)?;
    let total = table.quantity("total", Dimension::TIME).map_err(refused)?;
    let sigma_total = table
        .quantity("sigma_total", Dimension::TIME)
        .map_err(refused)?;
    let timed_directly = table.column("T").is_some();
    let rows: Vec<Value> = a
        .trials
        .iter()
        .enumerate()
        .map(|(i, t)| {
            let tr = t.trial;
            let t0 = small_angle_period(tr.t, tr.theta0);
            let mut row = json!({
                "row": i + 1,
                "L": tr.l, "sigma_L": tr.sigma_l,
                "T": tr.t, "sigma_T": tr.sigma_t,
                "theta0": tr.theta0,
                "g_small": t.g_small, "g_corrected": t.g_corrected, "sigma_g": t.sigma_g,
                "T0": t0,
                "T0_squared": t0 * t0,
                "sigma_T0_squared": 2.0 * t0 * t0 * tr.sigma_t / tr.t,
            });
            if !timed_directly && let (Some(n), Some(total)) = (&swings, &total) {
                row["N"] = json!(n[i]);
                row["total"] = json!(total[i]);
                row["sigma_total"] = json!(sigma_total.as_ref().map_or(0.0, |s| s[i]));
            }
            row
        })
        .collect();
    let regression = a.regression.map(|r| {
        let residuals: Vec<f64> = a
            .trials
            .iter()
            .map(|t| {
                let t0 = small_angle_period(t.trial.t, t.trial.theta0);
                t0 * t0 - (r.intercept + r.slope * t.trial.l)
            })
            .collect();
        json!({
            "slope": r.slope, "sigma_slope": r.sigma_slope,
            "intercept": r.intercept, "sigma_intercept": r.sigma_intercept,
            "g": r.g, "sigma_g": r.sigma_g,
            "residuals": residuals,
        })
    });
    Ok(json!({
        "experiment": "pendulum-g",
        "source": if timed_directly { "T" } else { "N, total" },
        "trials": rows,
        "weighted_mean": a.weighted_mean.map(|(g, s)| json!({"g": g, "sigma_g": s})),
        "regression": regression,
        "units": {
            "L": "m", "sigma_L": "m", "T": "s", "sigma_T": "s", "theta0": "rad",
            "total": "s", "sigma_total": "s", "N": "",
            "g_small": "m/s²", "g_corrected": "m/s²", "sigma_g": "m/s²", "g": "m/s²",
            "T0": "s", "T0_squared": "s²", "sigma_T0_squared": "s²",
            "slope": "s²/m", "sigma_slope": "s²/m", "intercept": "s²", "sigma_intercept": "s²",
            "residuals": "s²",
        },
    }))
}

/// The restitution answer.
fn restitution_json(table: &Table) -> Result<Value, ApiError> {
    let balls = restitution(table).map_err(refused)?;
    let e: Vec<f64> = balls.iter().map(|b| b.e).collect();
    // The same text `dynlab analyze restitution` prints (three decimals per ball).
    let list: Vec<String> = e.iter().map(|v| format!("{v:.3}")).collect();
    Ok(json!({
        "experiment": "restitution",
        "balls": balls.iter().map(|b| json!({
            "ball": b.ball, "e": b.e, "sigma_e": b.sigma, "drops": b.drops,
        })).collect::<Vec<_>>(),
        "set": format!("e={}", list.join(",")),
        "stacked_balls": {"n": balls.len(), "e": list.join(",")},
        "units": {"e": "", "sigma_e": "", "drops": ""},
    }))
}

/// The table's columns; a column whose every cell is a number has `values` (in the
/// header's unit, as `dynlab fit` reads them), any other (a ball's name) `values: null`
/// and its `cells`.
fn table_json(table: &Table) -> Value {
    let columns: Vec<Value> = table
        .columns
        .iter()
        .map(|c| {
            let values: Option<Vec<f64>> = c
                .cells
                .iter()
                .map(|s| s.parse::<f64>().ok().filter(|v| v.is_finite()))
                .collect();
            match values {
                Some(v) => json!({"name": c.name, "unit": c.unit, "values": v}),
                None => json!({"name": c.name, "unit": c.unit, "values": null, "cells": c.cells}),
            }
        })
        .collect();
    json!({"rows": table.rows(), "columns": columns})
}

/// `POST /api/analyze/pendulum-g`.
pub async fn pendulum_g(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    Ok(Json(
        compute(&gate, move || pendulum_json(&table(&raw)?)).await?,
    ))
}

/// `POST /api/analyze/restitution`.
pub async fn restitution_route(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    Ok(Json(
        compute(&gate, move || restitution_json(&table(&raw)?)).await?,
    ))
}

/// `POST /api/table`.
pub async fn columns(
    gate: crate::gate::Gate,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    Ok(Json(
        compute(&gate, move || Ok(table_json(&table(&raw)?))).await?,
    ))
}

/// `GET /api/analyze/examples`: the tables of `data/` and what to do with each.
pub async fn examples() -> Json<Value> {
    Json(json!({
        "pendulum-g": {"file": "data/pendulum-trials.csv", "csv": PENDULUM_EXAMPLE},
        "restitution": {"file": "data/drops.csv", "csv": DROPS_EXAMPLE},
        "fit": {"file": "data/swing.csv", "csv": SWING_EXAMPLE, "x": "t", "y": "theta", "model": "damped-sine"},
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn small_angle_period_is_t_at_zero_amplitude() {
        assert_eq!(small_angle_period(2.0, 0.0), 2.0);
        // At 90° the exact period is 1.18034 times the small-angle one (K(sin 45°) = 1.85407).
        let t0 = small_angle_period(1.180_340_599_016_1, PI / 2.0);
        assert!((t0 - 1.0).abs() < 1e-12, "{t0}");
    }
}
