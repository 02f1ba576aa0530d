//! The students' routes: my assignments, my team, my team's worksheet and its work,
//! submitting an answer; and a team's work for staff or a member.
//!
//! Every verdict a student receives goes through `dynlab_web::public_verdict`: the key
//! and the exact distance to it only once the question is closed.

use crate::ClassState;
use crate::error::Refusal;
use crate::session::{AsAnyone, AsStudent, Id};
use crate::staff::private;
use axum::Json;
use axum::extract::State;
use axum::extract::rejection::JsonRejection;
use axum::response::Response;
use dynlab_classroom::{Caller, TeamView, now_ms};
use serde::Deserialize;
use serde_json::{Map, Value, json};

/// A team's work as a student may see it: the verdicts made public, and per question
/// the last verdict, the points earned and the attempts used.
fn public_work(view: TeamView) -> Result<Value, Refusal> {
    let mut progress: Map<String, Value> = Map::new();
    let mut submissions = Vec::with_capacity(view.submissions.len());
    for s in view.submissions {
        let verdict = dynlab_web::public_verdict(s.verdict.clone());
        let entry = progress
            .entry(s.question.clone())
            .or_insert_with(|| json!({"points": 0.0, "attempts": 0, "last": null}));
        if let Value::Object(o) = entry {
            let best = o.get("points").and_then(Value::as_f64).unwrap_or(0.0);
            let points = if s.status == "recorded" {
                // A free-text answer: the team's latest one counts, with its mark (0 until
                // the instructor marks it), as in the gradebook.
                s.mark.as_ref().map_or(0.0, |m| m.points)
            } else {
                best.max(s.points)
            };
            o.insert("points".into(), json!(points));
            let used = o.get("attempts").and_then(Value::as_u64).unwrap_or(0);
            o.insert("attempts".into(), json!(used + u64::from(s.counted)));
            o.insert("last".into(), verdict.clone());
        }
        let mut row = serde_json::to_value(&s).map_err(|e| {
            Refusal::from(dynlab_classroom::Error::Internal(format!(
                "a submission as JSON: {e}"
            )))
        })?;
        if let Value::Object(o) = &mut row {
            o.insert("verdict".into(), verdict);
        }
        submissions.push(row);
    }
    let points: f64 = progress
        .values()
        .filter_map(|p| p.get("points").and_then(Value::as_f64))
        .sum();
    Ok(json!({
        "team": view.team,
        "given": view.given,
        "submissions": submissions,
        "progress": progress,
        "points": points,
    }))
}

/// `GET /api/my/assignments`: my class's assignments, each with my team (or null) and
/// whether it is open now.
pub async fn assignments(
    State(state): State<ClassState>,
    AsStudent(me): AsStudent,
) -> Result<Response, Refusal> {
    let c = &state.classroom;
    let now = now_ms();
    let mut out = Vec::new();
    for a in c.my_assignments(&me).await? {
        let team = c.my_team(&me, a.id).await?;
        out.push(json!({"assignment": a, "open": a.is_open(now), "team": team}));
    }
    Ok(private(json!({"name": me.name(), "assignments": out})))
}

/// `GET /api/my/assignments/{id}`: the assignment, my team, and with a team its
/// worksheet for the team's variant (no keys) and the team's work.
pub async fn assignment(
    State(state): State<ClassState>,
    AsStudent(me): AsStudent,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let c = &state.classroom;
    let a = c.assignment_for_student(&me, id).await?;
    let team = c.my_team(&me, id).await?;
    let (sheet, work) = match &team {
        Some(t) => {
            let ws = c.worksheet_of(&a).await?;
            let sheet = dynlab_web::sheet_json(&ws, t.seed as u64)?;
            let work = public_work(c.my_team_work(&me, id).await?)?;
            (sheet, work)
        }
        None => (Value::Null, Value::Null),
    };
    Ok(private(json!({
        "assignment": a,
        "open": a.is_open(now_ms()),
        "team": team,
        "sheet": sheet,
        "work": work,
    })))
}

/// What a student does about their team: make one, join one by its code, or leave.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TeamBody {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    code: Option<String>,
    #[serde(default)]
    leave: bool,
}

/// `POST /api/my/assignments/{id}/team`: answers my team after the change (null after
/// leaving).
pub async fn team(
    State(state): State<ClassState>,
    AsStudent(me): AsStudent,
    Id(id): Id,
    body: Result<Json<TeamBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let c = &state.classroom;
    let team = match (b.name, b.code, b.leave) {
        (Some(name), None, false) => Some(c.create_team(&me, id, &name).await?),
        (None, Some(code), false) => Some(c.join_team(&me, id, &code).await?),
        (None, None, true) => {
            c.leave_team(&me, id).await?;
            None
        }
        _ => {
            return Err(dynlab_web::ApiError::invalid(
                "name",
                "give one of {\"name\": TEXT} (a new team), {\"code\": TEAM_CODE} (join a team) or {\"leave\": true}",
            )
            .into());
        }
    };
    Ok(private(json!({"team": team})))
}

/// An answer handed in.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubmitBody {
    question: String,
    answer: String,
}

/// `POST /api/my/assignments/{id}/submit`: the verdict, answered only once the attempt
/// is committed to the database.
pub async fn submit(
    State(state): State<ClassState>,
    AsStudent(me): AsStudent,
    Id(id): Id,
    body: Result<Json<SubmitBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let done = state
        .classroom
        .submit(&me, id, &b.question, &b.answer)
        .await?;
    let verdict = serde_json::to_value(&done.verdict).map_err(|e| {
        Refusal::from(dynlab_classroom::Error::Internal(format!(
            "a verdict as JSON: {e}"
        )))
    })?;
    Ok(private(json!({
        "id": done.id,
        "verdict": dynlab_web::public_verdict(verdict),
    })))
}

/// `GET /api/teams/{id}/work`: a team's variant and every attempt, for the staff of its
/// class (verdicts whole) or one of its members (verdicts made public).
pub async fn team_work(
    State(state): State<ClassState>,
    AsAnyone(caller): AsAnyone,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let c = &state.classroom;
    match caller {
        Caller::Staff(staff) => Ok(private(c.team_work_staff(&staff, id).await?)),
        Caller::Student(me) => Ok(private(public_work(c.team_work(&me, id).await?)?)),
    }
}

/// A team's report: its record (roles and their changes, notes, the staff's messages),
/// its worksheet on its variant (no keys) and its work, for one of its members (the
/// verdicts made public) or the staff of its class (the verdicts whole).
pub(crate) async fn report_of(
    state: &ClassState,
    caller: &Caller,
    team_id: i64,
) -> Result<Value, Refusal> {
    let c = &state.classroom;
    let record = c.team_record(caller, team_id).await?;
    let ws = c.worksheet_of(&record.assignment).await?;
    let sheet = dynlab_web::sheet_json(&ws, record.team.seed as u64)?;
    let work = match caller {
        Caller::Staff(staff) => serde_json::to_value(c.team_work_staff(staff, team_id).await?)
            .map_err(|e| {
                Refusal::from(dynlab_classroom::Error::Internal(format!(
                    "a team's work as JSON: {e}"
                )))
            })?,
        Caller::Student(me) => public_work(c.team_work(me, team_id).await?)?,
    };
    Ok(json!({
        "assignment": record.assignment,
        "team": record.team,
        "roles": record.roles,
        "role_changes": record.role_changes,
        "notes": record.notes,
        "messages": record.messages,
        "sheet": sheet,
        "work": work,
    }))
}

/// `GET /api/teams/{id}/report`: a team's report (a member, or the staff of its class).
pub async fn report(
    State(state): State<ClassState>,
    AsAnyone(caller): AsAnyone,
    Id(id): Id,
) -> Result<Response, Refusal> {
    Ok(private(report_of(&state, &caller, id).await?))
}
