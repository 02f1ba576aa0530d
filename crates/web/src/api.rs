//! The JSON API: the activities, their tables, and runs.
//!
//! A run request is read by hand from a `serde_json::Value` rather than derived, so every
//! refusal can name its field the way the command line does (`k: must be > 0 N/m, got
//! -1 N/m`), and unknown fields are refused instead of silently ignored: a typo in a
//! shared link must not quietly give the default answer.

use crate::error::ApiError;
use crate::gate::{Gate, PER_CLIENT, Places, Refused, Workers};
use axum::Json;
use axum::body::Bytes;
use axum::extract::Path;
use axum::extract::rejection::BytesRejection;
use axum::http::{StatusCode, Uri, header};
use axum::response::{IntoResponse, Response};
use dynlab_activities::param::Value as ParamValue;
use dynlab_activities::param::{Bound, Default as ParamDefault, Kind, closest};
use dynlab_activities::units::{Dimension, parse_quantity};
use dynlab_activities::{
    Activity, ActivityError, Numerics, Outcome, Params, all, find, report, view,
};
use dynlab_core::Method;
use dynlab_core::SolveError;
use dynlab_core::budget::Budget;
use serde_json::{Map, Value, json};
use std::sync::Arc;

/// Frames of the animation (and points of every time series) when the request does not
/// say: smooth at 30 frames per second for the activities' default durations.
pub const DEFAULT_SAMPLES: usize = 400;

/// The most samples a default run of a slow-motion activity takes (see [`default_samples`]).
const SLOW_MOTION_SAMPLES: usize = 1200;

/// The samples of a run whose request does not say: [`DEFAULT_SAMPLES`], or more for an
/// activity played in slow motion, so playback keeps its frame rate and the plots keep
/// their detail (the slider-crank turns 50 times in its 1 s, shown at 0.05×: 1200 samples
/// are 24 per revolution, where 400 would alias its accelerations).
pub fn default_samples(activity: &dyn Activity) -> usize {
    let speed = activity.playback_speed();
    if speed >= 1.0 || speed <= 0.0 {
        DEFAULT_SAMPLES
    } else {
        ((DEFAULT_SAMPLES as f64 / speed).ceil() as usize).min(SLOW_MOTION_SAMPLES)
    }
}

/// The most samples a request may ask for: 5000 frames of a scene is a response of a few
/// megabytes, about the most a classroom's phones should download per run.
pub const MAX_SAMPLES: usize = 5000;

/// The fixed step used when a fixed-step method is chosen without `dt` (as the CLI does).
const DEFAULT_DT: f64 = 1e-3;

/// The most steps one run may take on the server (the command line allows 10⁶): a run of
/// 2·10⁵ steps takes well under a second, and its dense output stays within tens of MB.
pub const MAX_STEPS: usize = 200_000;

/// Whether this build writes XLSX (`POST /api/activities/{id}/xlsx`); the page shows the
/// button only when it does.
const XLSX: bool = true;

/// The fields a run request may carry.
const FIELDS: [&str; 6] = ["params", "method", "dt", "rtol", "atol", "samples"];

fn activity(id: &str) -> Result<&'static dyn Activity, ApiError> {
    find(id).ok_or_else(|| {
        let ids: Vec<&str> = all().iter().map(|a| a.id()).collect();
        let hint = closest(id, &ids)
            .map(|c| format!(" Did you mean '{c}'?"))
            .unwrap_or_default();
        ApiError::not_found(format!(
            "unknown activity '{id}'.{hint} The activities are: {}",
            ids.join(", ")
        ))
    })
}

/// `GET /api/activities`.
pub async fn list() -> Json<Value> {
    Json(Value::Array(
        all()
            .iter()
            .map(|a| json!({"id": a.id(), "title": a.title(), "summary": a.summary()}))
            .collect(),
    ))
}

fn bound(b: Bound) -> Value {
    match b {
        Bound::None => Value::Null,
        Bound::Inclusive(v) => json!({"value": v, "inclusive": true}),
        Bound::Exclusive(v) => json!({"value": v, "inclusive": false}),
    }
}

/// `GET /api/activities/{id}`: everything the page needs to build its form.
pub async fn detail(Path(id): Path<String>) -> Result<Json<Value>, ApiError> {
    Ok(Json(detail_json(activity(&id)?)))
}

/// The description of an activity (or a loaded model) its page is built from.
pub(crate) fn detail_json(a: &dyn Activity) -> Value {
    let params: Vec<Value> = a
        .params()
        .iter()
        .map(|p| {
            let (kind, dimension, choices) = match p.kind {
                Kind::Quantity(d) => ("quantity", d.describe(), Value::Null),
                Kind::Integer => ("integer", "a whole number".into(), Value::Null),
                Kind::List(d) => ("list", d.describe(), Value::Null),
                Kind::Choice(words) => ("choice", "a word".into(), json!(words)),
            };
            let default_si = match p.default {
                ParamDefault::Number(v) => json!(v),
                ParamDefault::List(vs) => json!(vs),
                ParamDefault::Choice(w) => json!(w),
                ParamDefault::Unset | ParamDefault::Derived(_) => Value::Null,
            };
            json!({
                "name": p.name,
                "symbol": p.symbol,
                "unit": p.unit(),
                "kind": kind,
                "dimension": dimension,
                "choices": choices,
                "default": p.default_text(),
                "default_si": default_si,
                "range": p.range_text(),
                "min": bound(p.min),
                "max": bound(p.max),
                "meaning": p.meaning,
            })
        })
        .collect();
    let results: Vec<Value> = a
        .results()
        .iter()
        .map(|r| json!({"key": r.key, "unit": r.unit, "meaning": r.meaning}))
        .collect();
    let plots: Vec<Value> = a
        .plots()
        .iter()
        .map(|p| json!({"id": p.id, "title": p.title}))
        .collect();
    let methods: Vec<Value> = Method::ALL
        .iter()
        .map(|m| json!({"name": m.name(), "adaptive": m.is_adaptive()}))
        .collect();
    let d = Numerics::default();
    let mut downloads = vec!["csv", "json", "png"];
    if XLSX {
        downloads.push("xlsx");
    }
    json!({
        "id": a.id(),
        "title": a.title(),
        "summary": a.summary(),
        "statement": a.statement(),
        "params": params,
        "results": results,
        "plots": plots,
        "methods": methods,
        "numerics": {
            "method": d.method.name(),
            "dt": DEFAULT_DT,
            "rtol": d.rtol,
            "atol": d.atol,
            "samples": default_samples(a),
            "max_samples": MAX_SAMPLES,
        },
        "downloads": downloads,
    })
}

/// A run request, read and checked: the parameters (defaults filled in, units converted to
/// SI, ranges and the activity's own cross-checks passed) and the numerics.
#[derive(Debug, Clone)]
pub struct RunRequest<'a> {
    /// The parameters, in SI units.
    pub params: Params<'a>,
    /// Method, step, tolerances and the number of samples.
    pub numerics: Numerics,
}

fn positive(field: &str, v: &Value) -> Result<f64, ApiError> {
    match v.as_f64() {
        Some(x) if x.is_finite() && x > 0.0 => Ok(x),
        _ => Err(ApiError::invalid(
            field,
            format!("must be a positive number, got {v}"),
        )),
    }
}

impl<'a> RunRequest<'a> {
    /// Reads a request body (`{}` or empty for every default) for `activity`.
    pub fn parse(activity: &'a dyn Activity, body: &[u8]) -> Result<Self, ApiError> {
        let value: Value = if body.iter().all(u8::is_ascii_whitespace) {
            json!({})
        } else {
            serde_json::from_slice(body)
                .map_err(|e| ApiError::bad_request(format!("the body is not JSON: {e}"), None))?
        };
        let Value::Object(fields) = value else {
            return Err(ApiError::bad_request(
                "the body must be a JSON object such as {\"params\": {\"k\": 12}}",
                None,
            ));
        };
        if let Some(unknown) = fields.keys().find(|k| !FIELDS.contains(&k.as_str())) {
            let hint = closest(unknown, &FIELDS)
                .map(|c| format!("did you mean '{c}'? "))
                .unwrap_or_default();
            return Err(ApiError::bad_request(
                format!("unknown field; {hint}the fields are {}", FIELDS.join(", ")),
                Some(unknown),
            ));
        }

        let mut params = activity.defaults();
        match fields.get("params") {
            None | Some(Value::Null) => {}
            Some(Value::Object(map)) => set_params(&mut params, map)?,
            Some(other) => {
                return Err(ApiError::bad_request(
                    format!("must be an object of NAME: value, got {other}"),
                    Some("params"),
                ));
            }
        }
        activity.check(&params)?;

        let method: Method = match fields.get("method") {
            None | Some(Value::Null) => Numerics::default().method,
            Some(Value::String(s)) => s.parse().map_err(|e| ApiError::invalid("method", e))?,
            Some(other) => {
                return Err(ApiError::invalid(
                    "method",
                    format!("must be a method name such as \"rk4\", got {other}"),
                ));
            }
        };
        let dt = match fields.get("dt") {
            None | Some(Value::Null) => (!method.is_adaptive()).then_some(DEFAULT_DT),
            Some(Value::String(s)) => {
                let dt = parse_quantity(s, Dimension::TIME)
                    .map_err(|e| ApiError::invalid("dt", e.to_string()))?;
                Some(positive("dt", &json!(dt))?)
            }
            Some(v) => Some(positive("dt", v)?),
        };
        let tol = |name: &str| match fields.get(name) {
            None | Some(Value::Null) => Ok(Numerics::default().rtol),
            Some(v) => positive(name, v),
        };
        let (rtol, atol) = (tol("rtol")?, tol("atol")?);
        let samples = match fields.get("samples") {
            None | Some(Value::Null) => default_samples(activity),
            Some(v) => match v.as_u64() {
                Some(n) if (2..=MAX_SAMPLES as u64).contains(&n) => n as usize,
                _ => {
                    return Err(ApiError::invalid(
                        "samples",
                        format!("must be a whole number from 2 to {MAX_SAMPLES}, got {v}"),
                    ));
                }
            },
        };
        let numerics = Numerics {
            method,
            dt,
            rtol,
            atol,
            samples: Some(samples),
            max_steps: Some(MAX_STEPS),
            // Each solve's own limit, where no request budget stops it first (the server's
            // handlers run under one: `compute`).
            max_seconds: Some(RUN_TIMEOUT.as_secs_f64()),
        };
        numerics.check()?;
        Ok(Self { params, numerics })
    }
}

impl<'a> RunRequest<'a> {
    /// Runs the request on `activity`, as every route does: a failure is refused naming
    /// the field to change (`run_error`), and so is an outcome with a value that is not
    /// finite (`Outcome::finite`), naming the parameter furthest from its default.
    pub fn run(&self, activity: &'a dyn Activity) -> Result<Outcome<'a>, ApiError> {
        let outcome = activity
            .run(&self.params, &self.numerics)
            .map_err(|e| run_error(activity, &self.params, &self.numerics, e))?;
        outcome.finite(activity).map_err(|message| {
            ApiError::invalid(
                &extreme_param(&self.params).unwrap_or_else(|| "params".into()),
                message,
            )
        })?;
        Ok(outcome)
    }
}

/// Numbers are SI; strings are read as a user types them (`"12 N/m"`, `"3000 rpm"`);
/// arrays are lists (`[0.6, "60 g"]`).
fn set_params(params: &mut Params, map: &Map<String, Value>) -> Result<(), ApiError> {
    for (name, v) in map {
        match v {
            Value::Number(n) => {
                let x = n.as_f64().ok_or_else(|| {
                    ApiError::invalid(name, format!("{n} is not a representable number"))
                })?;
                params.set_number(name, x)?;
            }
            Value::String(s) => params.set_text(name, s)?,
            Value::Array(items) => {
                let text = items
                    .iter()
                    .map(|item| match item {
                        // `{}` prints the shortest text that reads back to the same f64.
                        Value::Number(n) => n.as_f64().map(|x| format!("{x}")),
                        Value::String(s) => Some(s.clone()),
                        _ => None,
                    })
                    .collect::<Option<Vec<String>>>()
                    .ok_or_else(|| {
                        ApiError::invalid(name, "list items must be numbers or strings")
                    })?;
                params.set_text(name, &text.join(","))?;
            }
            other => {
                return Err(ApiError::invalid(
                    name,
                    format!("must be a number (SI) or a string with units, got {other}"),
                ));
            }
        }
    }
    Ok(())
}

/// A request body that says it is JSON, read within [`crate::BODY_LIMIT`]: the one way
/// the API's handlers take a body.
///
/// A form or a `text/plain` post is what another site's page can send from a student's
/// browser without asking (a "simple" cross-origin request); a JSON post cannot be sent
/// that way without the browser first asking this server, which never allows it. So no
/// page elsewhere can make a student's browser start expensive work here, or, once the
/// classroom has cookies, act in their name. Other content types are refused with 415.
pub(crate) struct JsonBody(pub Bytes);

impl<S: Send + Sync> axum::extract::FromRequest<S> for JsonBody {
    type Rejection = ApiError;

    async fn from_request(req: axum::extract::Request, state: &S) -> Result<Self, ApiError> {
        let content_type = req
            .headers()
            .get(header::CONTENT_TYPE)
            .map(|v| String::from_utf8_lossy(v.as_bytes()).into_owned())
            .unwrap_or_default();
        let essence = content_type.split(';').next().unwrap_or("").trim();
        if !essence.eq_ignore_ascii_case("application/json") {
            let got = if content_type.is_empty() {
                "none".to_string()
            } else {
                format!("'{content_type}'")
            };
            return Err(ApiError {
                status: StatusCode::UNSUPPORTED_MEDIA_TYPE,
                message: format!(
                    "the API reads JSON: send the body with Content-Type: application/json (got {got})"
                ),
                field: Some("Content-Type".into()),
            });
        }
        let bytes = Bytes::from_request(req, state)
            .await
            .map_err(|r: BytesRejection| {
                let timed_out =
                    std::iter::successors(Some(&r as &(dyn std::error::Error + 'static)), |e| {
                        e.source()
                    })
                    .any(|e| e.is::<tower_http::timeout::TimeoutError>());
                let (status, message) = if timed_out {
                    (
                        StatusCode::REQUEST_TIMEOUT,
                        format!(
                            "the body did not arrive within the limit of {} s",
                            crate::server::BODY_TIMEOUT.as_secs()
                        ),
                    )
                } else if r.status() == StatusCode::PAYLOAD_TOO_LARGE {
                    (
                        r.status(),
                        format!(
                            "the body is larger than the limit of {} bytes",
                            crate::BODY_LIMIT
                        ),
                    )
                } else {
                    (r.status(), r.body_text())
                };
                ApiError {
                    status,
                    message,
                    field: None,
                }
            })?;
        Ok(JsonBody(bytes))
    }
}

/// Runs a request's work off the async threads, within the server's [`Limits`]: a run is
/// milliseconds of pure computation, and a class of clients must not stall each other's
/// I/O. Beyond `max_in_flight` requests one is turned away at once (503); the others take
/// turns on `workers` threads.
///
/// Every request's work runs under one [`Budget`] of `run_timeout` (queueing included):
/// every solve, fit, derivation and check it causes checks it and stops once it is spent,
/// so the worker is freed at the limit rather than when the work would have ended. If the
/// answer is no longer wanted (the client went away, or the work did not stop in time and
/// the request was answered with a 503), the budget is cancelled and the work stops at its
/// next check.
///
/// A request whose work ran out of its budget is refused with the work's own message
/// (which names how far it got): 422 when the request itself is too costly (it ran out
/// having waited less than half its budget for a worker), 503 with `Retry-After` when it
/// was the waiting (the server is busy).
pub(crate) async fn compute<T: Send + 'static>(
    gate: &Gate,
    f: impl FnOnce() -> Result<T, ApiError> + Send + 'static,
) -> Result<T, ApiError> {
    let limits = &gate.limits;
    let busy = || ApiError {
        status: StatusCode::SERVICE_UNAVAILABLE,
        message: format!(
            "the server is busy ({} runs in progress); try again in a moment",
            limits.max_in_flight
        ),
        field: None,
    };
    let admitted = limits
        .places
        .take(gate.client, limits.per_client, limits.per_address)
        .map_err(|refused| match refused {
            Refused::Full => busy(),
            Refused::Client(n) => ApiError {
                status: StatusCode::TOO_MANY_REQUESTS,
                message: format!(
                    "you have {n} requests in progress, the most the server computes or \
                     queues for one client at once (its limit per client); wait for their \
                     answers, then try again"
                ),
                field: None,
            },
            Refused::Address(n) => ApiError {
                status: StatusCode::TOO_MANY_REQUESTS,
                message: format!(
                    "your address has {n} requests in progress, the most the server computes \
                     or queues for one address at once (its limit per address); wait for \
                     their answers, then try again"
                ),
                field: None,
            },
        })?;
    let budget = Budget::new(limits.run_timeout.as_secs_f64());
    // Dropped with this future: on a timeout, or when the client goes away.
    let _cancel = budget.cancel_on_drop();
    let (workers, client) = (limits.workers.clone(), gate.client.key);
    let queued = std::time::Instant::now();
    let limit = limits.run_timeout;
    let work = async move {
        let worker = workers.acquire(client).await;
        let waited = queued.elapsed();
        if budget.check().is_err() {
            return Err(over_time(limit, waited, None));
        }
        tokio::task::spawn_blocking(move || {
            let result = budget.run(f);
            drop((worker, admitted));
            match result {
                Err(e) if budget.check().is_err() => Err(over_time(limit, waited, Some(e))),
                other => other,
            }
        })
        .await
        .map_err(|e| ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: format!("the run failed inside dynlab (a defect, please report it): {e}"),
            field: None,
        })?
    };
    // The budget stops the work at `run_timeout`; the grace lets its own error, which
    // says how far it got, be the answer.
    match tokio::time::timeout(limits.run_timeout + STOP_GRACE, work).await {
        Ok(result) => result,
        Err(_) => Err(over_time(limit, limit, None)),
    }
}

/// How long past its budget a request's work may take to notice and stop.
const STOP_GRACE: std::time::Duration = std::time::Duration::from_secs(1);

/// The refusal of a request whose work ran out of its budget of `limit`, having waited
/// `waited` for a worker; `cause` is the work's own error, when it stopped with one.
fn over_time(
    limit: std::time::Duration,
    waited: std::time::Duration,
    cause: Option<ApiError>,
) -> ApiError {
    let seconds = limit.as_secs_f64();
    if waited * 2 >= limit {
        return ApiError {
            status: StatusCode::SERVICE_UNAVAILABLE,
            message: format!(
                "the server is busy: this request waited {:.1} s of its {seconds} s limit for \
                 a free worker; try again in a moment",
                waited.as_secs_f64()
            ),
            field: None,
        };
    }
    match cause {
        // The solver's own message says the limit and how far the run got.
        Some(e) if e.message.contains("time limit") => ApiError {
            status: StatusCode::UNPROCESSABLE_ENTITY,
            ..e
        },
        cause => ApiError {
            status: StatusCode::UNPROCESSABLE_ENTITY,
            message: format!(
                "this request needs more than the server's limit of {seconds} s of computation{}: \
                 ask for a shorter time span, fewer steps or samples, or a simpler model",
                cause
                    .as_ref()
                    .map_or(String::new(), |e| format!(" ({})", e.message))
            ),
            field: cause.and_then(|e| e.field),
        },
    }
}

/// The server's default wall-time limit per run, waiting for a worker included.
const RUN_TIMEOUT: std::time::Duration = std::time::Duration::from_secs(10);

/// How much work the server takes on at once, and from whom (see the `gate` module).
#[derive(Debug, Clone)]
pub struct Limits {
    /// Runs accepted at once (computing or waiting for a worker); more get a 503.
    pub max_in_flight: usize,
    /// A run not answered within this time (waiting included) gets a 503.
    pub run_timeout: std::time::Duration,
    /// Runs one client may have accepted at once; more get a 429 at once. Default
    /// [`PER_CLIENT`] (8); a client is its session cookie, or else its address.
    pub per_client: usize,
    /// Runs accepted at once from one address, whatever sessions they carry (a session
    /// cookie is not checked here, so it can be made up); more get a 429. Default half of
    /// `max_in_flight`.
    pub per_address: usize,
    /// Whether a client's address is the last one of `X-Forwarded-For` (the one a reverse
    /// proxy in front added) rather than the connection's peer: set it only behind such a
    /// proxy (`dynlab serve --behind-proxy`), else a client could name any address.
    /// Default false.
    pub trust_proxy: bool,
    places: Arc<Places>,
    workers: Arc<Workers>,
    /// The key a session cookie is hashed with (drawn at random for each `Limits`).
    pub(crate) hasher: std::collections::hash_map::RandomState,
}

impl Limits {
    /// `max_in_flight` runs accepted, `workers` computing at once, each answered within
    /// `run_timeout`; [`PER_CLIENT`] per client, half the places per address, the peer's
    /// address as the client's.
    pub fn new(max_in_flight: usize, workers: usize, run_timeout: std::time::Duration) -> Self {
        Self {
            max_in_flight,
            run_timeout,
            per_client: PER_CLIENT,
            per_address: (max_in_flight / 2).max(PER_CLIENT),
            trust_proxy: false,
            places: Arc::new(Places::new(max_in_flight)),
            workers: Arc::new(Workers::new(workers)),
            hasher: Default::default(),
        }
    }
}

impl Default for Limits {
    /// 256 runs accepted at once, 8 per client and 128 per address, one worker per core,
    /// 10 s per run.
    fn default() -> Self {
        let cores = std::thread::available_parallelism().map_or(2, |n| n.get());
        Self::new(256, cores, RUN_TIMEOUT)
    }
}

/// The parameter furthest from its default by six orders of magnitude or more: the one
/// to blame when numbers overflow.
fn extreme_param(params: &Params) -> Option<String> {
    params
        .iter()
        .filter_map(|(spec, value)| match (spec.default, value) {
            (ParamDefault::Number(d), ParamValue::Number(v)) if d != 0.0 && *v != 0.0 => {
                Some((spec.name, (v.abs() / d.abs()).log10().abs()))
            }
            (ParamDefault::Number(_), ParamValue::Number(v)) if *v != 0.0 => {
                Some((spec.name, v.abs().log10().abs()))
            }
            _ => None,
        })
        .filter(|&(_, orders)| orders >= 6.0)
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .map(|(name, _)| name.to_string())
}

/// A failed run as a refusal that names the field to change. A refused parameter names
/// itself; a run that needed too many steps or too long names `dt` (fixed steps) or
/// `t_end` (its time span); one whose numbers overflowed names the parameter furthest
/// (by orders of magnitude, at least six) from its default, else `dt` or the tolerance.
pub(crate) fn run_error(
    a: &dyn Activity,
    params: &Params,
    numerics: &Numerics,
    e: ActivityError,
) -> ApiError {
    let mut refusal = ApiError::from(e.clone());
    if refusal.field.is_some() {
        return refusal;
    }
    let fixed = numerics.is_fixed_step();
    let span = || {
        a.params()
            .iter()
            .any(|p| p.name == "t_end")
            .then(|| "t_end".to_string())
    };
    let extreme = || extreme_param(params);
    let tolerance = || Some(if fixed { "dt" } else { "rtol" }.to_string());
    refusal.field = match &e {
        ActivityError::Solve(
            SolveError::MaxStepsExceeded { .. } | SolveError::TimeLimitExceeded { .. },
        ) => {
            if fixed {
                Some("dt".into())
            } else {
                span().or_else(tolerance)
            }
        }
        ActivityError::Solve(
            SolveError::NonFinite { .. } | SolveError::StepSizeUnderflow { .. },
        ) => extreme().or_else(tolerance),
        _ => None,
    };
    refusal
}

/// The answer to a run: `report::json` plus the plots and the scene, as JSON bytes.
///
/// Serialized straight from the library's structures: building a `serde_json::Value`
/// of the plots and frames first cost as much as the solve itself (a tree of small
/// allocations per point and per shape) and was half of a request's time under load.
///
/// Its size is bounded before it is built: at most [`MAX_PLOT_POINTS`] points in its
/// plots (checked before the run), [`MAX_SCENE_SHAPES`] shapes in its animation (checked
/// on the first frame, before the others are drawn) and [`MAX_ANSWER_BYTES`] in all;
/// beyond them the request is refused naming `samples` and the most it may ask for.
pub fn run_json_bytes<'a>(
    activity: &'a dyn Activity,
    req: &RunRequest<'a>,
) -> Result<Vec<u8>, ApiError> {
    let samples = req.numerics.samples.unwrap_or(DEFAULT_SAMPLES).max(2);
    let curves: usize = activity.plots().iter().map(|p| p.series.len()).sum();
    if curves.saturating_mul(samples) > MAX_PLOT_POINTS {
        return Err(too_big(
            samples,
            format!("its {curves} plot curves × {samples} samples"),
            curves * samples,
            MAX_PLOT_POINTS,
            "points",
        ));
    }
    let outcome = req.run(activity)?;
    let motion = outcome.motion();
    if motion.rows() > 0 {
        let per_frame =
            activity.scene(&req.params, view::Row::new(motion, 0)).len() + activity.trails().len();
        let shapes = per_frame.saturating_mul(motion.rows());
        if shapes > MAX_SCENE_SHAPES {
            return Err(too_big(
                motion.rows(),
                format!(
                    "its animation ({per_frame} shapes × {} frames)",
                    motion.rows()
                ),
                shapes,
                MAX_SCENE_SHAPES,
                "shapes",
            ));
        }
    }
    let report = report::json(activity, &req.params, &req.numerics, &outcome);
    let plots = view::plots(activity, &req.params, &outcome);
    let scene = view::animate(activity, &req.params, &outcome);
    let Value::Object(report) = report else {
        return Err(ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: "the run's report is not an object (a defect, please report it)".into(),
            field: None,
        });
    };
    let answer = RunAnswer {
        report: &report,
        samples: req.numerics.samples,
        plots: &plots,
        scene: SceneOut::of(&scene),
    };
    // Non-finite numbers are written as null, as report::json does.
    let bytes = serde_json::to_vec(&answer).map_err(|e| ApiError {
        status: StatusCode::INTERNAL_SERVER_ERROR,
        message: format!("cannot write the answer: {e}"),
        field: None,
    })?;
    if bytes.len() > MAX_ANSWER_BYTES {
        return Err(too_big(
            samples,
            "its answer".to_string(),
            bytes.len(),
            MAX_ANSWER_BYTES,
            "bytes",
        ));
    }
    Ok(bytes)
}

/// The most points (x, y pairs) the plots of one run answer may hold. The largest of the
/// built-in activities' answers at [`MAX_SAMPLES`] holds 40,000 (slider-crank).
pub const MAX_PLOT_POINTS: usize = 200_000;

/// The most shapes the frames of one run answer's animation may hold, fixed shapes
/// excepted. The largest of the built-in activities' at [`MAX_SAMPLES`]: 25,000
/// (slider-crank).
pub const MAX_SCENE_SHAPES: usize = 100_000;

/// The most bytes of JSON one run answer may be: four times the largest built-in
/// activity's at [`MAX_SAMPLES`] (slider-crank, 4.2 MB).
pub const MAX_ANSWER_BYTES: usize = 16 << 20;

/// The refusal of an answer too big: `what` (at `samples` samples) comes to `amount`
/// `unit`, over `limit`; it says how many samples would fit.
fn too_big(samples: usize, what: String, amount: usize, limit: usize, unit: &str) -> ApiError {
    let fits = (samples as f64 * limit as f64 / amount as f64).floor() as usize;
    let advice = if fits >= 2 {
        format!("ask for at most {fits} samples")
    } else {
        "draw fewer curves or shapes".to_string()
    };
    ApiError::invalid(
        "samples",
        format!(
            "{what} would be {amount} {unit}, more than the limit of {limit} {unit} for one answer: {advice}"
        ),
    )
}

/// [`run_json_bytes`] as a `Value` (tests compare it field by field).
pub fn run_json(activity: &dyn Activity, req: &RunRequest) -> Result<Value, ApiError> {
    let bytes = run_json_bytes(activity, req)?;
    serde_json::from_slice(&bytes).map_err(|e| ApiError {
        status: StatusCode::INTERNAL_SERVER_ERROR,
        message: format!("cannot read the answer back: {e}"),
        field: None,
    })
}

#[derive(serde::Serialize)]
struct RunAnswer<'a> {
    #[serde(flatten)]
    report: &'a Map<String, Value>,
    samples: Option<usize>,
    plots: &'a [view::Plot],
    scene: SceneOut<'a>,
}

/// The scene as sent: `view::Scene` with its backdrop (a reference orbit) and the shapes
/// that open every frame identically (the ground, the pivot) sent once as `"fixed"` and
/// left out of each frame. They are drawn first, as they were, so the picture is the
/// same; the answer is up to 15 times smaller (the whirling mass's 181-point orbit in
/// each of 400 frames was 3 MB).
#[derive(serde::Serialize)]
struct SceneOut<'a> {
    bounds: &'a [f64; 4],
    fixed: Vec<&'a view::Shape>,
    frames: Vec<FrameOut<'a>>,
    trails: &'a [view::Trail],
    speed: f64,
}

#[derive(serde::Serialize)]
struct FrameOut<'a> {
    t: f64,
    shapes: &'a [view::Shape],
}

impl<'a> SceneOut<'a> {
    fn of(scene: &'a view::Scene) -> Self {
        let first = scene.frames.first().map_or(&[][..], |f| &f.shapes[..]);
        let fixed = (0..first.len())
            .take_while(|&k| {
                scene
                    .frames
                    .iter()
                    .all(|f| f.shapes.get(k) == Some(&first[k]))
            })
            .count();
        SceneOut {
            bounds: &scene.bounds,
            fixed: scene.backdrop.iter().chain(&first[..fixed]).collect(),
            frames: scene
                .frames
                .iter()
                .map(|f| FrameOut {
                    t: f.t,
                    shapes: &f.shapes[fixed..],
                })
                .collect(),
            trails: &scene.trails,
            speed: scene.speed,
        }
    }
}

/// The scene as the run answer sends it (see [`run_json_bytes`]), as a `Value`.
pub fn scene_json(scene: &view::Scene) -> Value {
    serde_json::to_value(SceneOut::of(scene)).unwrap_or_default()
}

/// A JSON answer from bytes already serialized, with its `Server-Timing`.
pub(crate) fn json_response(bytes: Vec<u8>, timing: String) -> Response {
    (
        [
            (header::CONTENT_TYPE, "application/json".to_string()),
            (header::HeaderName::from_static("server-timing"), timing),
        ],
        bytes,
    )
        .into_response()
}

/// `POST /api/activities/{id}/run`. The `Server-Timing` header says how long the run and
/// its plots and scene took (the page shows it; so do the browser's developer tools).
pub async fn run(
    gate: crate::gate::Gate,
    Path(id): Path<String>,
    JsonBody(raw): JsonBody,
) -> Result<Response, ApiError> {
    let a = activity(&id)?;
    let req = RunRequest::parse(a, &raw)?;
    let (bytes, seconds) = compute(&gate, move || {
        let t0 = std::time::Instant::now();
        let v = run_json_bytes(a, &req)?;
        Ok((v, t0.elapsed().as_secs_f64()))
    })
    .await?;
    let timing = format!(
        "run;dur={:.3};desc=\"solve, plots and scene\"",
        seconds * 1e3
    );
    Ok(json_response(bytes, timing))
}

/// `POST /api/activities/{id}/csv`: the run's table as `dynlab run --csv` writes it.
pub async fn csv(
    gate: crate::gate::Gate,
    Path(id): Path<String>,
    JsonBody(raw): JsonBody,
) -> Result<Response, ApiError> {
    let a = activity(&id)?;
    let req = RunRequest::parse(a, &raw)?;
    let bytes = compute(&gate, move || {
        let outcome = req.run(a)?;
        let mut out = Vec::new();
        report::write_csv(&outcome.table, &mut out).map_err(|e| ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: format!("cannot write CSV: {e}"),
            field: None,
        })?;
        Ok(out)
    })
    .await?;
    Ok(csv_response(&id, bytes))
}

/// A CSV table as a download named `<name>.csv`.
pub(crate) fn csv_response(name: &str, bytes: Vec<u8>) -> Response {
    (
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8".to_string()),
            (
                header::CONTENT_DISPOSITION,
                format!("attachment; filename=\"{name}.csv\""),
            ),
        ],
        bytes,
    )
        .into_response()
}

/// `POST /api/activities/{id}/xlsx`: the run as the workbook `dynlab run --xlsx` writes
/// (results, parameters, tables and a native chart; `dynlab_render::xlsx`).
pub async fn xlsx(
    gate: crate::gate::Gate,
    Path(id): Path<String>,
    JsonBody(raw): JsonBody,
) -> Result<Response, ApiError> {
    let a = activity(&id)?;
    let req = RunRequest::parse(a, &raw)?;
    let bytes = compute(&gate, move || {
        let outcome = req.run(a)?;
        let run = dynlab_render::xlsx::Run {
            name: "",
            params: &req.params,
            outcome: &outcome,
        };
        dynlab_render::xlsx::workbook(a, &req.numerics, &[run]).map_err(|e| ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: format!("cannot write the workbook: {e}"),
            field: None,
        })
    })
    .await?;
    let disposition = format!("attachment; filename=\"{id}.xlsx\"");
    Ok((
        [
            (
                header::CONTENT_TYPE,
                "application/vnd.openxmlformats-officedocument.spreadsheetml.sheet".to_string(),
            ),
            (header::CONTENT_DISPOSITION, disposition),
        ],
        bytes,
    )
        .into_response())
}

/// Anything else: JSON under `/api/`, the not-found page elsewhere.
pub async fn fallback(uri: Uri) -> Response {
    if uri.path().starts_with("/api/") {
        ApiError::not_found(format!("no API route {}", uri.path())).into_response()
    } else {
        crate::pages::not_found()
    }
}

/// A 405 (a route asked with the wrong method) as the API's JSON refusal, naming the
/// methods the route takes; axum's `Allow` header is kept.
pub(crate) fn method_not_allowed(
    method: &axum::http::Method,
    path: &str,
    response: Response,
) -> Response {
    let allowed: Vec<&str> = response
        .headers()
        .get_all(header::ALLOW)
        .iter()
        .filter_map(|v| v.to_str().ok())
        .flat_map(|v| v.split(','))
        .map(str::trim)
        .filter(|m| !m.is_empty())
        .collect();
    let allowed = allowed.join(", ");
    let e = ApiError {
        status: StatusCode::METHOD_NOT_ALLOWED,
        message: format!("{path} does not take {method}; it takes {allowed}"),
        field: None,
    };
    let mut answer = e.into_response();
    for (name, value) in response.headers() {
        if name != header::CONTENT_TYPE && name != header::CONTENT_LENGTH && name != header::ALLOW {
            answer.headers_mut().append(name.clone(), value.clone());
        }
    }
    if let Ok(v) = header::HeaderValue::from_str(&allowed) {
        answer.headers_mut().insert(header::ALLOW, v);
    }
    answer
}
