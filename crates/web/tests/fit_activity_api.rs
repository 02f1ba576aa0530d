//! `POST /api/fit/activity`: an activity's parameters estimated from a measured motion
//! column, as `dynlab fit --activity` does: recovered from the activity's own motion,
//! equal to the library's fit of the same numbers, with units converted from the table's
//! headers; and the refusals.

use axum::body::Body;
use axum::http::{Request, StatusCode, header};
use dynlab_activities::{Numerics, find, params_from_text};
use http_body_util::BodyExt;
use serde_json::{Value, json};
use tower::ServiceExt;

async fn post(body: Value) -> (StatusCode, Value) {
    let request = Request::builder()
        .method("POST")
        .uri("/api/fit/activity")
        .header(header::CONTENT_TYPE, "application/json")
        .body(Body::from(body.to_string()))
        .unwrap();
    let response = dynlab_web::app().oneshot(request).await.unwrap();
    let status = response.status();
    let bytes = response.into_body().collect().await.unwrap().to_bytes();
    (status, serde_json::from_slice(&bytes).unwrap())
}

/// The pendulum of L = 1.5 m swinging with g = 9.70 m/s², θ at 41 times over its motion.
fn swing() -> (Vec<f64>, Vec<f64>) {
    let a = find("pendulum-g").unwrap();
    let p = params_from_text(a, ["L=1.5", "g=9.70", "theta0=12deg"]).unwrap();
    let out = a
        .run(
            &p,
            &Numerics {
                samples: Some(41),
                ..Numerics::default()
            },
        )
        .unwrap();
    let m = out.motion();
    // The activity's motion lasts two periods, which depend on g: keep the times that
    // every run near the answer covers.
    let t = &m.column("t").unwrap().values;
    let theta = &m.column("theta").unwrap().values;
    let end = t[t.len() - 1] * 0.9;
    t.iter()
        .zip(theta)
        .filter(|(t, _)| **t <= end)
        .map(|(t, y)| (*t, *y))
        .unzip()
}

#[tokio::test]
async fn g_is_recovered_from_the_swing_in_degrees() {
    let (t, theta) = swing();
    let degrees: Vec<f64> = theta.iter().map(|v| v.to_degrees()).collect();
    let (status, v) = post(json!({
        "columns": [
            {"name": "t", "unit": "s", "values": t},
            {"name": "theta", "unit": "deg", "values": degrees},
        ],
        "x": "t", "y": "theta",
        "activity": "pendulum-g",
        "estimate": ["g"],
        "params": {"L": "150 cm", "theta0": "12 deg"},
    }))
    .await;
    assert_eq!(status, StatusCode::OK, "{v}");
    let g = &v["params"][0];
    assert_eq!(g["name"], "g");
    assert_eq!(g["unit"], "m/s²");
    let value = g["value"].as_f64().unwrap();
    assert!((value - 9.70).abs() < 1e-6, "g = {value}");
    // The same fit by the library on the SI numbers.
    let a = find("pendulum-g").unwrap();
    let base = params_from_text(a, ["L=1.5", "theta0=12deg"]).unwrap();
    let f =
        dynlab_analysis::model_fit::fit_activity(a, &base, &["g"], "theta", &t, &theta).unwrap();
    assert!((f.params[0].value - value).abs() < 1e-9 * value);
    assert_eq!(v["column"]["unit"], "rad");
    assert_eq!(v["fitted"].as_array().unwrap().len(), t.len());
}

#[tokio::test]
async fn refusals_name_their_field() {
    let (t, theta) = swing();
    let table = json!([
        {"name": "t", "unit": "s", "values": t},
        {"name": "theta", "unit": "kg", "values": theta},
        {"name": "angle", "unit": "rad", "values": theta},
    ]);
    for (body, field) in [
        (
            json!({"columns": table, "x": "t", "y": "theta", "activity": "no-such", "estimate": ["g"]}),
            "activity",
        ),
        (
            json!({"columns": table, "x": "t", "y": "angle", "activity": "pendulum-g", "estimate": ["g"]}),
            "y",
        ),
        (
            json!({"columns": table, "x": "t", "y": "theta", "activity": "pendulum-g", "estimate": ["g"]}),
            "theta",
        ),
        (
            json!({"columns": table, "x": "t", "y": "theta", "activity": "pendulum-g"}),
            "estimate",
        ),
        (
            json!({"columns": table, "x": "t", "y": "theta", "activity": "pendulum-g", "estimate": ["g"], "params": {"L": "-1 m"}}),
            "L",
        ),
    ] {
        let (status, v) = post(body).await;
        assert!(status.is_client_error(), "{field}: {status} {v}");
        assert_eq!(v["field"], field, "{v}");
    }
}
