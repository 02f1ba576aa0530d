//! Worksheets for self-study: the questions of `worksheets/`, a variant per seed, and
//! answers checked by `dynlab_worksheet::check_answer`.
//!
//! The page `/activities/{id}/worksheet?seed=N` is the activity page with the team's
//! numbers set and the questions beside it. Its progress lives in the browser, so the
//! server keeps nothing: every check carries the team's history (the engine's
//! [`History`], what was typed before, per question), and the server replays it through
//! [`check_answer`], the one function that computes verdicts. Nothing here judges an
//! answer.
//!
//! **The key stays on the server until the question is closed.** The questions answer
//! has no key, no expression and no plot id; a verdict carries the key only when the
//! replayed history ends the question (right, or no attempts left), and it leaves out
//! the engine's `off_percent` and `tolerance_percent` until then, since with the answer
//! typed they would give the key to every digit (the message says how far off in
//! words, to three figures, as the engine intends for a "close" answer). A self-study
//! page trusts the browser's history: a student who edits it can replay attempts they
//! never made and see a key sooner. That is their loss; the classroom stores histories
//! on the server.
//!
//! - `GET /api/worksheets` — `[{id, activity, title, questions, points}]`.
//! - `GET /api/worksheets/{id}?seed=N` — the variant (the drawn values with their units,
//!   the form's parameter texts), the intro and the questions, without keys.
//! - `POST /api/worksheets/{id}/check` — `{"seed", "question", "history", "answer"}`:
//!   the verdict on `answer` after `history`.
//! - `POST /api/worksheets/{id}/progress` — `{"seed", "history"}`: each question's
//!   verdict on its last entry in `history` (what the page shows after a reload), and
//!   the points so far.
//!
//! Checking computes the key, which runs the activity, so it runs under the request's
//! budget ([`compute`]). Seeds are whole numbers up to 2⁵³ − 1, so a seed survives the
//! browser's numbers and its links.

use crate::api::{JsonBody, compute};
use crate::error::ApiError;
use axum::Json;
use axum::extract::rejection::QueryRejection;
use axum::extract::{Path, Query};
use axum::http::StatusCode;
use dynlab_activities::param::{Kind, Value as ParamValue, closest};
use dynlab_worksheet::{History, Key, QuestionKind, Worksheet, check_answer};
use serde_json::{Map, Value, json};
use std::sync::OnceLock;

/// The worksheets served: the files of `worksheets/`, compiled in.
const FILES: &[(&str, &str)] = &[
    (
        "ballistic-pendulum.toml",
        include_str!("../../../worksheets/ballistic-pendulum.toml"),
    ),
    (
        "elastic-pendulum.toml",
        include_str!("../../../worksheets/elastic-pendulum.toml"),
    ),
    (
        "pendulum-g.toml",
        include_str!("../../../worksheets/pendulum-g.toml"),
    ),
    (
        "slider-crank.toml",
        include_str!("../../../worksheets/slider-crank.toml"),
    ),
    (
        "spring-throw.toml",
        include_str!("../../../worksheets/spring-throw.toml"),
    ),
    (
        "stacked-balls.toml",
        include_str!("../../../worksheets/stacked-balls.toml"),
    ),
    (
        "whirling-mass.toml",
        include_str!("../../../worksheets/whirling-mass.toml"),
    ),
];

/// The worksheet files compiled in, `(file name, TOML)`: the catalogue an instructor
/// picks an assignment's worksheet from.
pub fn worksheet_sources() -> &'static [(&'static str, &'static str)] {
    FILES
}

/// The names of the worksheet files compiled in (a test checks that every file of
/// `worksheets/` is among them).
pub fn worksheet_files() -> Vec<&'static str> {
    FILES.iter().map(|(name, _)| *name).collect()
}

/// The largest seed: 2⁵³ − 1, the largest whole number a browser's numbers hold exactly.
pub const MAX_SEED: u64 = (1 << 53) - 1;

/// The most entries the history may hold for one question (invalid answers, which cost
/// no attempt, included; the engine allows at most 20 attempts).
pub const MAX_HISTORY_ENTRIES: usize = 100;

fn defect(message: String) -> ApiError {
    ApiError {
        status: StatusCode::INTERNAL_SERVER_ERROR,
        message,
        field: None,
    }
}

/// Every worksheet, loaded once. A file that does not load is a defect of the build.
fn sheets() -> Result<&'static [Worksheet], ApiError> {
    static SHEETS: OnceLock<Result<Vec<Worksheet>, String>> = OnceLock::new();
    SHEETS
        .get_or_init(|| {
            FILES
                .iter()
                .map(|(name, text)| {
                    Worksheet::load(text).map_err(|e| format!("worksheets/{name}: {e}"))
                })
                .collect()
        })
        .as_deref()
        .map_err(|e| {
            defect(format!(
                "a worksheet does not load (a defect, please report it): {e}"
            ))
        })
}

fn sheet(id: &str) -> Result<&'static Worksheet, ApiError> {
    let all = sheets()?;
    all.iter().find(|w| w.id == id).ok_or_else(|| {
        let ids: Vec<&str> = all.iter().map(|w| w.id.as_str()).collect();
        let hint = closest(id, &ids)
            .map(|c| format!(" Did you mean '{c}'?"))
            .unwrap_or_default();
        ApiError::not_found(format!(
            "unknown worksheet '{id}'.{hint} The worksheets are: {}",
            ids.join(", ")
        ))
    })
}

/// The worksheet of an activity, if it has one (the page's route asks).
pub(crate) fn for_activity(activity: &str) -> Option<&'static Worksheet> {
    sheets().ok()?.iter().find(|w| w.activity.id() == activity)
}

/// A seed as typed in a URL or sent in JSON.
fn seed_from_text(text: &str) -> Result<u64, ApiError> {
    text.trim()
        .parse::<u64>()
        .ok()
        .filter(|s| *s <= MAX_SEED)
        .ok_or_else(|| seed_refusal(&format!("'{text}'")))
}

fn seed_refusal(got: &str) -> ApiError {
    ApiError::invalid(
        "seed",
        format!("must be a whole number from 0 to {MAX_SEED}, got {got}"),
    )
}

fn seed_from_json(v: Option<&Value>) -> Result<u64, ApiError> {
    match v {
        None | Some(Value::Null) => Err(ApiError::invalid(
            "seed",
            "required: the team's seed, a whole number (the page's ?seed=N)",
        )),
        Some(Value::String(s)) => seed_from_text(s),
        Some(v) => v
            .as_u64()
            .filter(|s| *s <= MAX_SEED)
            .ok_or_else(|| seed_refusal(&v.to_string())),
    }
}

/// `GET /api/worksheets`.
pub async fn list() -> Result<Json<Value>, ApiError> {
    Ok(Json(Value::Array(
        sheets()?
            .iter()
            .map(|w| {
                json!({
                    "id": w.id,
                    "activity": w.activity.id(),
                    "title": w.title,
                    "questions": w.questions.len(),
                    "points": w.questions.iter().map(|q| q.points).sum::<f64>(),
                })
            })
            .collect(),
    )))
}

/// `GET /api/worksheets/{id}?seed=N`: the variant and the questions, without keys.
pub async fn detail(
    Path(id): Path<String>,
    query: Result<Query<Vec<(String, String)>>, QueryRejection>,
) -> Result<Json<Value>, ApiError> {
    let ws = sheet(&id)?;
    let Query(query) =
        query.map_err(|e| ApiError::bad_request(format!("the query cannot be read: {e}"), None))?;
    if let Some((unknown, _)) = query.iter().find(|(k, _)| k != "seed") {
        return Err(ApiError::bad_request(
            "unknown query field; the only one is seed (?seed=N)",
            Some(unknown),
        ));
    }
    let seed = match query.iter().find(|(k, _)| k == "seed") {
        Some((_, v)) => seed_from_text(v)?,
        None => {
            return Err(ApiError::invalid(
                "seed",
                "required: ask for ?seed=N, a whole number (each seed is one team's numbers)",
            ));
        }
    };
    Ok(Json(sheet_json(ws, seed)?))
}

/// The page's description of team `seed`'s worksheet (the answer of `GET
/// /api/worksheets/{id}?seed=N`; the classroom sends the same for a team's variant):
/// nothing in it depends on a run, so nothing in it can hold a key.
pub fn sheet_json(ws: &Worksheet, seed: u64) -> Result<Value, ApiError> {
    let variant = ws.variant(seed);
    let plots: Vec<Value> = ws
        .activity
        .plots()
        .iter()
        .map(|p| json!({"id": p.id, "title": p.title}))
        .collect();
    let questions: Vec<Value> = ws
        .questions
        .iter()
        .map(|q| {
            let mut o = json!({
                "id": q.id,
                "text": ws.fill(&variant, &q.text),
                "points": q.points,
                "attempts": q.attempts,
                "credit": q.credit,
            });
            let extra = match &q.kind {
                QuestionKind::Numeric(spec) => json!({
                    "type": "numeric",
                    "unit": spec.unit.text,
                    "dimension": spec.unit.describe(),
                    "rtol": spec.rtol,
                    "atol": spec.atol,
                    "sig": spec.sig,
                }),
                QuestionKind::Choice { choices, .. } => json!({
                    "type": "choice",
                    "choices": choices,
                }),
                QuestionKind::Text { .. } => json!({"type": "text"}),
                // The plot asked for is the key: the page offers every plot of the run.
                QuestionKind::Plot { .. } => json!({"type": "plot", "plots": plots}),
            };
            if let (Value::Object(o), Value::Object(extra)) = (&mut o, extra) {
                o.extend(extra);
            }
            o
        })
        .collect();
    Ok(json!({
        "id": ws.id,
        "activity": ws.activity.id(),
        "title": ws.title,
        "seed": seed,
        "intro": ws.fill(&variant, &ws.intro),
        "given": variant.given,
        "params": form_params(ws, &variant)?,
        "questions": questions,
        "points": ws.questions.iter().map(|q| q.points).sum::<f64>(),
        "lock": ws.lock,
        // A worksheet on a model file: the page runs the model (POST /api/models/run).
        "model": ws.activity.model_text(),
    }))
}

/// The texts the activity page's form gets for this variant (`{"theta0": "15 deg"}`):
/// the worksheet's `[set]` as written, each drawn value in its shown unit, and a list
/// with drawn elements (`e_2`) written out whole, the drawn ones in their unit.
fn form_params(
    ws: &Worksheet,
    variant: &dynlab_worksheet::Variant,
) -> Result<Map<String, Value>, ApiError> {
    let params = ws.params(variant, &[]).map_err(|m| {
        defect(format!(
            "the worksheet's parameters for seed {} are refused (a defect, please report it): {m}",
            variant.seed
        ))
    })?;
    let mut out = Map::new();
    for (name, text) in &ws.set {
        out.insert(name.clone(), json!(text));
    }
    for spec in ws.activity.params() {
        let drawn_whole = variant.given.iter().find(|g| g.param == spec.name);
        if let Some(g) = drawn_whole {
            out.insert(spec.name.to_string(), json!(g.text));
            continue;
        }
        let Kind::List(_) = spec.kind else { continue };
        let ParamValue::List(items) = params.get(spec.name) else {
            continue;
        };
        let mut drawn_any = false;
        let texts: Vec<String> = items
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let element = format!("{}_{}", spec.name, i + 1);
                match variant.given.iter().find(|g| g.param == element) {
                    Some(g) => {
                        drawn_any = true;
                        g.text.clone()
                    }
                    None => format!("{v}"),
                }
            })
            .collect();
        if drawn_any {
            out.insert(spec.name.to_string(), json!(texts.join(", ")));
        }
    }
    Ok(out)
}

/// The engine's history, read from JSON naming the field at fault.
fn history_from_json(ws: &Worksheet, v: Option<&Value>) -> Result<History, ApiError> {
    let mut history = History::new();
    let answers = match v {
        None | Some(Value::Null) => return Ok(history),
        Some(Value::Object(o)) => {
            if let Some(unknown) = o.keys().find(|k| *k != "answers") {
                return Err(ApiError::bad_request(
                    "unknown field; the history is {\"answers\": {QUESTION: [TEXT, ...]}}",
                    Some(&format!("history.{unknown}")),
                ));
            }
            match o.get("answers") {
                None | Some(Value::Null) => return Ok(history),
                Some(Value::Object(a)) => a,
                Some(other) => {
                    return Err(ApiError::invalid(
                        "history.answers",
                        format!("must be an object of QUESTION: [TEXT, ...], got {other}"),
                    ));
                }
            }
        }
        Some(other) => {
            return Err(ApiError::invalid(
                "history",
                format!(
                    "must be an object {{\"answers\": {{QUESTION: [TEXT, ...]}}}}, got {other}"
                ),
            ));
        }
    };
    for (question, texts) in answers {
        let field = format!("history.answers.{question}");
        if ws.question(question).is_none() {
            return Err(ApiError::invalid(&field, unknown_question(ws, question)));
        }
        let Value::Array(texts) = texts else {
            return Err(ApiError::invalid(
                &field,
                format!("must be a list of the texts typed, oldest first, got {texts}"),
            ));
        };
        if texts.len() > MAX_HISTORY_ENTRIES {
            return Err(ApiError::invalid(
                &field,
                format!(
                    "holds {} answers; at most {MAX_HISTORY_ENTRIES}",
                    texts.len()
                ),
            ));
        }
        for (i, t) in texts.iter().enumerate() {
            let Value::String(t) = t else {
                return Err(ApiError::invalid(
                    &format!("{field}[{i}]"),
                    format!("must be the text typed, got {t}"),
                ));
            };
            history.push(question, t);
        }
    }
    Ok(history)
}

fn unknown_question(ws: &Worksheet, id: &str) -> String {
    let ids: Vec<&str> = ws.questions.iter().map(|q| q.id.as_str()).collect();
    let hint = closest(id, &ids)
        .map(|c| format!("did you mean '{c}'? "))
        .unwrap_or_default();
    format!(
        "no question '{id}'; {hint}the questions are {}",
        ids.join(", ")
    )
}

/// A body's object, its fields checked against `fields`.
fn body_object(raw: &[u8], fields: &[&str], example: &str) -> Result<Map<String, Value>, ApiError> {
    let value: Value = serde_json::from_slice(raw)
        .map_err(|e| ApiError::bad_request(format!("the body is not JSON: {e}"), None))?;
    let Value::Object(o) = value else {
        return Err(ApiError::bad_request(
            format!("the body must be a JSON object such as {example}"),
            None,
        ));
    };
    if let Some(unknown) = o.keys().find(|k| !fields.contains(&k.as_str())) {
        let hint = closest(unknown, fields)
            .map(|c| format!("did you mean '{c}'? "))
            .unwrap_or_default();
        return Err(ApiError::bad_request(
            format!("unknown field; {hint}the fields are {}", fields.join(", ")),
            Some(unknown),
        ));
    }
    Ok(o)
}

/// The key of team `seed`, computed under the request's budget.
async fn key(gate: &crate::gate::Gate, ws: &'static Worksheet, seed: u64) -> Result<Key, ApiError> {
    compute(gate, move || {
        ws.key(seed).map_err(|e| ApiError {
            status: StatusCode::INTERNAL_SERVER_ERROR,
            message: format!(
                "the key of this worksheet cannot be computed for seed {seed} (a defect of the \
                 worksheet, please report it; another seed may work): {e}"
            ),
            field: Some("seed".into()),
        })
    })
    .await
}

/// The engine's verdict as sent: the key and the exact distance to it only once the
/// question is closed.
fn verdict_json(v: &dynlab_worksheet::Verdict) -> Result<Value, ApiError> {
    let out =
        serde_json::to_value(v).map_err(|e| defect(format!("cannot write the verdict: {e}")))?;
    Ok(public_verdict(out))
}

/// A verdict (the JSON of a [`dynlab_worksheet::Verdict`], as the classroom stores it)
/// as a student may see it: `off_percent`, `tolerance_percent` and `key` only once the
/// question is closed (the engine gives the key exactly then), and `"closed"` added.
pub fn public_verdict(mut out: Value) -> Value {
    let closed = out.get("key").is_some_and(|k| !k.is_null());
    if let Value::Object(o) = &mut out {
        if !closed {
            o.remove("off_percent");
            o.remove("tolerance_percent");
            o.remove("key");
        }
        o.insert("closed".into(), json!(closed));
    }
    out
}

fn check_error(e: dynlab_worksheet::CheckError) -> ApiError {
    match e {
        dynlab_worksheet::CheckError::UnknownQuestion { .. } => {
            ApiError::invalid("question", e.to_string())
        }
        other => defect(format!("{other} (a defect, please report it)")),
    }
}

/// `POST /api/worksheets/{id}/check`.
pub async fn check(
    gate: crate::gate::Gate,
    Path(id): Path<String>,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    let ws = sheet(&id)?;
    let o = body_object(
        &raw,
        &["seed", "question", "history", "answer"],
        r#"{"seed": 7, "question": "max_R", "history": {"answers": {}}, "answer": "1.2 m"}"#,
    )?;
    let seed = seed_from_json(o.get("seed"))?;
    let question = match o.get("question") {
        Some(Value::String(q)) => q.clone(),
        None | Some(Value::Null) => {
            return Err(ApiError::invalid("question", "required: the question's id"));
        }
        Some(other) => {
            return Err(ApiError::invalid(
                "question",
                format!("must be the question's id, got {other}"),
            ));
        }
    };
    if ws.question(&question).is_none() {
        return Err(ApiError::invalid(
            "question",
            unknown_question(ws, &question),
        ));
    }
    let answer = match o.get("answer") {
        Some(Value::String(a)) => a.clone(),
        None | Some(Value::Null) => {
            return Err(ApiError::invalid("answer", "required: the text typed"));
        }
        Some(other) => {
            return Err(ApiError::invalid(
                "answer",
                format!("must be the text typed (a string such as \"3.8 m/s\"), got {other}"),
            ));
        }
    };
    let history = history_from_json(ws, o.get("history"))?;
    let key = key(&gate, ws, seed).await?;
    let verdict = check_answer(ws, &key, &question, &history, &answer).map_err(check_error)?;
    Ok(Json(verdict_json(&verdict)?))
}

/// `POST /api/worksheets/{id}/progress`: for each question with entries in the history,
/// the verdict its last entry got (replayed after the earlier ones), and the points.
pub async fn progress(
    gate: crate::gate::Gate,
    Path(id): Path<String>,
    JsonBody(raw): JsonBody,
) -> Result<Json<Value>, ApiError> {
    let ws = sheet(&id)?;
    let o = body_object(
        &raw,
        &["seed", "history"],
        r#"{"seed": 7, "history": {"answers": {"max_R": ["1.2 m"]}}}"#,
    )?;
    let seed = seed_from_json(o.get("seed"))?;
    let history = history_from_json(ws, o.get("history"))?;
    let key = key(&gate, ws, seed).await?;
    let mut points = 0.0;
    let mut questions = Vec::new();
    for q in &ws.questions {
        let texts = history.attempts(&q.id);
        let verdict = match texts.split_last() {
            None => Value::Null,
            Some((last, before)) => {
                let mut earlier = history.clone();
                earlier.answers.insert(q.id.clone(), before.to_vec());
                let v = check_answer(ws, &key, &q.id, &earlier, last).map_err(check_error)?;
                points += v.points;
                verdict_json(&v)?
            }
        };
        questions.push(json!({"question": q.id, "verdict": verdict}));
    }
    Ok(Json(json!({
        "seed": seed,
        "questions": questions,
        "points": points,
        "max_points": ws.questions.iter().map(|q| q.points).sum::<f64>(),
    })))
}
