//! Reports of a run: the JSON object of the public contract, CSV tables, numbers for people.

use crate::activity::{Activity, Numerics, Outcome, ResultValue, Table};
use crate::param::{Kind, Params, Value};
use serde_json::{Map, Value as Json, json};

fn number(v: f64) -> Json {
    // JSON has no NaN or infinity: a non-finite number is reported as null, never as a
    // number (the activities return Missing for results that do not exist).
    serde_json::Number::from_f64(v).map_or(Json::Null, Json::Number)
}

/// A result as JSON: a number, an array, or null when it does not exist (or is not
/// finite).
pub fn value_json(v: &ResultValue) -> Json {
    match v {
        ResultValue::Number(x) => number(*x),
        ResultValue::List(xs) => Json::Array(xs.iter().map(|x| number(*x)).collect()),
        ResultValue::Missing => Json::Null,
    }
}

/// The object `dynlab run --json` prints:
/// `{"activity", "method", "params" (SI), "results", "stats"}`.
pub fn json(
    activity: &dyn Activity,
    params: &Params,
    numerics: &Numerics,
    outcome: &Outcome,
) -> Json {
    let mut p = Map::new();
    for (spec, v) in params.iter() {
        let value = match v {
            Value::Number(x) if spec.kind == Kind::Integer => json!(*x as i64),
            Value::Number(x) => number(*x),
            Value::List(xs) => Json::Array(xs.iter().map(|x| number(*x)).collect()),
            Value::Choice(w) => Json::String(w.clone()),
            Value::Unset => Json::Null,
        };
        p.insert(spec.name.to_string(), value);
    }
    let mut r = Map::new();
    for (key, v) in &outcome.results {
        r.insert(key.to_string(), value_json(v));
    }
    let stats = outcome.stats.map_or(Json::Null, |s| {
        json!({
            "n_rhs": s.n_rhs,
            "n_steps": s.n_steps,
            "n_accepted": s.n_accepted,
            "n_rejected": s.n_rejected,
        })
    });
    let method = if numerics.is_fixed_step() {
        json!({"name": numerics.method.name(), "dt": numerics.dt})
    } else {
        json!({"name": numerics.method.name(), "rtol": numerics.rtol, "atol": numerics.atol})
    };
    json!({
        "activity": activity.id(),
        "method": method,
        "params": Json::Object(p),
        "results": Json::Object(r),
        "stats": stats,
    })
}

/// Writes a table as CSV, headers `name [unit]`.
pub fn write_csv(table: &Table, out: impl std::io::Write) -> Result<(), csv::Error> {
    let mut w = csv::Writer::from_writer(out);
    let headers: Vec<String> = table
        .columns
        .iter()
        .map(|c| {
            if c.unit.is_empty() {
                c.name.to_string()
            } else {
                format!("{} [{}]", c.name, c.unit)
            }
        })
        .collect();
    w.write_record(&headers)?;
    for i in 0..table.rows() {
        w.write_record(table.columns.iter().map(|c| format!("{}", c.values[i])))?;
    }
    w.flush()?;
    Ok(())
}

/// A result for people: 7 significant digits.
pub fn human(v: &ResultValue) -> String {
    let one = |x: f64| {
        if x.fract() == 0.0 && x.abs() < 1e15 {
            format!("{x:.0}")
        } else if (1e-3..1e7).contains(&x.abs()) {
            let decimals = (6 - x.abs().log10().floor() as i32).max(0) as usize;
            format!("{x:.decimals$}")
        } else {
            format!("{x:.6e}")
        }
    };
    match v {
        ResultValue::Number(x) => one(*x),
        ResultValue::List(xs) => xs.iter().map(|x| one(*x)).collect::<Vec<_>>().join(", "),
        ResultValue::Missing => "—".to_string(),
    }
}
