//! The instructor's and TAs' routes: classes, rosters, assignments, teams, gradebooks.
//!
//! Every handler takes [`AsStaff`]; the classroom refuses ids outside the caller's
//! classes (404) and instructor-only acts by a TA (403).

use crate::ClassState;
use crate::error::Refusal;
use crate::session::{AsStaff, Id};
use axum::Json;
use axum::extract::rejection::JsonRejection;
use axum::extract::{Query, State};
use axum::http::{HeaderValue, header};
use axum::response::{IntoResponse, Response};
use dynlab_classroom::{AttemptsPolicy, ClassRole, NewAssignment, Roles};
use serde::Deserialize;
use serde_json::{Value, json};

/// A JSON answer no shared cache keeps (everything here is someone's class).
pub(crate) fn private(v: impl serde::Serialize) -> Response {
    let mut r = Json(v).into_response();
    r.headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    r
}

fn to_json(v: impl serde::Serialize) -> Result<Value, Refusal> {
    serde_json::to_value(v)
        .map_err(|e| dynlab_classroom::Error::Internal(format!("an answer as JSON: {e}")).into())
}

/// `GET /api/catalog`: the worksheets an assignment can be made from.
pub async fn catalog(State(state): State<ClassState>, AsStaff(_): AsStaff) -> Response {
    private(state.catalog.as_slice())
}

/// `GET /api/classes`: the classes the caller teaches.
pub async fn classes(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
) -> Result<Response, Refusal> {
    Ok(private(state.classroom.my_classes(&staff).await?))
}

/// A new class.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewClass {
    name: String,
}

/// `POST /api/classes`.
pub async fn create_class(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    body: Result<Json<NewClass>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    Ok(private(
        state.classroom.create_class(&staff, &b.name).await?,
    ))
}

/// `GET /api/classes/{id}`: the class, its roster and its assignments.
pub async fn class(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let c = &state.classroom;
    let class = c.class(&staff, id).await?;
    let roster = c.roster(&staff, id).await?;
    let assignments = c.assignments(&staff, id).await?;
    Ok(private(json!({
        "class": class,
        "roster": roster,
        "assignments": assignments,
    })))
}

/// `POST /api/classes/{id}/join-code`: a fresh join code (instructors only).
pub async fn new_join_code(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let code = state.classroom.new_join_code(&staff, id).await?;
    Ok(private(json!({"join_code": code})))
}

/// A colleague added to a class.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewClassStaff {
    username: String,
    role: ClassRole,
}

/// `POST /api/classes/{id}/staff`.
pub async fn add_class_staff(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    body: Result<Json<NewClassStaff>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    state
        .classroom
        .add_class_staff(&staff, id, &b.username, b.role)
        .await?;
    Ok(private(
        json!({"added": b.username.trim().to_ascii_lowercase()}),
    ))
}

/// `?assignment=ID` of a roster import: place the students in that assignment's teams.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RosterQuery {
    assignment: Option<i64>,
}

/// `POST /api/classes/{id}/roster`: the body is the CSV text.
pub async fn import_roster(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    query: Result<Query<RosterQuery>, axum::extract::rejection::QueryRejection>,
    csv: String,
) -> Result<Response, Refusal> {
    let Query(q) = query.map_err(|e| {
        Refusal::from(dynlab_web::ApiError::bad_request(
            format!("{}; the only query field is ?assignment=ID", e.body_text()),
            Some("assignment"),
        ))
    })?;
    Ok(private(
        state
            .classroom
            .import_roster(&staff, id, q.assignment, &csv)
            .await?,
    ))
}

/// A new assignment: a worksheet of the catalogue by id, or a worksheet's whole TOML.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewAssignmentBody {
    #[serde(default)]
    worksheet: Option<String>,
    #[serde(default)]
    worksheet_toml: Option<String>,
    #[serde(default)]
    title: Option<String>,
    opens_at: i64,
    closes_at: i64,
    team_size: u32,
    #[serde(default)]
    attempts: AttemptsPolicy,
    /// Absent: the POGIL roles (only the recorder hands in); `null`: no roles.
    #[serde(default = "pogil")]
    roles: Option<Roles>,
}

fn pogil() -> Option<Roles> {
    Some(Roles::pogil())
}

/// `POST /api/classes/{id}/assignments` (instructors only).
pub async fn create_assignment(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    body: Result<Json<NewAssignmentBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let worksheet_toml = match (b.worksheet, b.worksheet_toml) {
        (Some(wid), None) => match state.catalog.iter().find(|e| e.id == wid) {
            Some(e) => e.toml.clone(),
            None => {
                let known: Vec<&str> = state.catalog.iter().map(|e| e.id.as_str()).collect();
                return Err(dynlab_web::ApiError::invalid(
                    "worksheet",
                    format!(
                        "no worksheet '{wid}'; the catalogue has {}",
                        known.join(", ")
                    ),
                )
                .into());
            }
        },
        (None, Some(toml)) => toml,
        _ => {
            return Err(dynlab_web::ApiError::invalid(
                "worksheet",
                "give either \"worksheet\" (an id of GET /api/catalog) or \"worksheet_toml\" (a whole worksheet file)",
            )
            .into());
        }
    };
    let new = NewAssignment {
        title: b.title,
        worksheet_toml,
        opens_at: b.opens_at,
        closes_at: b.closes_at,
        team_size: b.team_size,
        attempts: b.attempts,
        roles: b.roles,
    };
    Ok(private(
        state.classroom.create_assignment(&staff, id, &new).await?,
    ))
}

/// `GET /api/classes/{id}/export`: the class as one JSON file (instructors only).
pub async fn export(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let export = state.classroom.export_class(&staff, id).await?;
    let mut r = private(export);
    if let Ok(v) =
        HeaderValue::from_str(&format!("attachment; filename=\"dynlab-class-{id}.json\""))
    {
        r.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(r)
}

/// A new staff account.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct NewStaff {
    username: String,
    display_name: String,
    password: String,
    #[serde(default)]
    admin: bool,
}

/// `POST /api/staff` (admins only).
pub async fn create_staff(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    body: Result<Json<NewStaff>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    Ok(private(
        state
            .classroom
            .create_staff(&staff, &b.username, &b.display_name, &b.password, b.admin)
            .await?,
    ))
}

/// `GET /api/assignments/{id}`: the assignment and its teams.
pub async fn assignment(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let a = state.classroom.assignment_for_staff(&staff, id).await?;
    let teams = state.classroom.teams(&staff, id).await?;
    Ok(private(json!({"assignment": a, "teams": teams})))
}

/// New open and close times.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Times {
    opens_at: i64,
    closes_at: i64,
}

/// `PUT /api/assignments/{id}/times` (instructors only).
pub async fn set_times(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    body: Result<Json<Times>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    state
        .classroom
        .set_assignment_times(&staff, id, b.opens_at, b.closes_at)
        .await?;
    Ok(private(
        state.classroom.assignment_for_staff(&staff, id).await?,
    ))
}

/// How to make teams: one by name, all at random, or a copy of another assignment's.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MakeTeams {
    #[serde(default)]
    name: Option<String>,
    #[serde(default)]
    random: bool,
    #[serde(default)]
    copy_from: Option<i64>,
}

/// `POST /api/assignments/{id}/teams`: answers the assignment's teams after the change.
pub async fn teams(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    body: Result<Json<MakeTeams>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let c = &state.classroom;
    match (b.name, b.random, b.copy_from) {
        (Some(name), false, None) => {
            c.create_team_staff(&staff, id, &name).await?;
        }
        (None, true, None) => {
            c.random_teams(&staff, id).await?;
        }
        (None, false, Some(from)) => {
            c.copy_teams(&staff, from, id).await?;
        }
        _ => {
            return Err(dynlab_web::ApiError::invalid(
                "name",
                "give one of {\"name\": TEXT} (a team), {\"random\": true} (every student without a team, at random) or {\"copy_from\": ASSIGNMENT_ID}",
            )
            .into());
        }
    }
    Ok(private(c.teams(&staff, id).await?))
}

/// A student moved to a team (or out of every team).
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Move {
    student_id: i64,
    team_id: Option<i64>,
}

/// `POST /api/assignments/{id}/members`: answers the teams after the move.
pub async fn move_student(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    body: Result<Json<Move>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let c = &state.classroom;
    c.move_student(&staff, id, b.student_id, b.team_id).await?;
    Ok(private(c.teams(&staff, id).await?))
}

/// `GET /api/assignments/{id}/gradebook`.
pub async fn gradebook(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let book = state.classroom.gradebook(&staff, id).await?;
    Ok(private(to_json(book)?))
}

/// `GET /api/assignments/{id}/gradebook.csv`: one row per student, as an LMS imports.
pub async fn gradebook_csv(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let csv = state.classroom.gradebook_csv(&staff, id).await?;
    let disposition = format!("attachment; filename=\"dynlab-assignment-{id}-grades.csv\"");
    let mut r = (
        [
            (header::CONTENT_TYPE, "text/csv; charset=utf-8"),
            (header::CACHE_CONTROL, "no-store"),
        ],
        csv,
    )
        .into_response();
    if let Ok(v) = HeaderValue::from_str(&disposition) {
        r.headers_mut().insert(header::CONTENT_DISPOSITION, v);
    }
    Ok(r)
}

/// `POST /api/students/{id}/sign-out`: ends every session of a student of the caller's
/// class (a lost phone, a shared computer).
pub async fn sign_out_student(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let n = state.classroom.revoke_student_sessions(&staff, id).await?;
    Ok(private(json!({"sessions_ended": n})))
}

/// `POST /api/classes/demo`: a demo class taught by the caller, with teams, variants and
/// right, wrong, unit-mistaken and free-text attempts, so the instructor's pages show
/// something at once. Answers the class id, join code, assignments and the demo
/// students' names and rejoin codes (to sign in as one of them).
pub async fn create_demo_class(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
) -> Result<Response, Refusal> {
    Ok(private(
        state
            .classroom
            .create_demo_class(&staff, &state.catalog)
            .await?,
    ))
}

/// A mark of a free-text answer.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MarkBody {
    points: f64,
    #[serde(default)]
    comment: Option<String>,
}

/// `POST /api/submissions/{id}/mark`: the instructor's or a TA's mark of a team's
/// free-text answer (the latest mark counts; the team sees it).
pub async fn mark(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
    body: Result<Json<MarkBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    Ok(private(
        state
            .classroom
            .mark(&staff, id, b.points, b.comment.as_deref())
            .await?,
    ))
}

/// `GET /api/assignments/{id}/unmarked`: each team's latest free-text answer that has no
/// mark yet.
pub async fn unmarked(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    Ok(private(state.classroom.unmarked(&staff, id).await?))
}

/// The body of `PUT /api/teams/{id}/roles`: each member's roles, by student id.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RolesBody {
    roles: std::collections::BTreeMap<i64, Vec<String>>,
}

/// `PUT /api/teams/{id}/roles`: the staff give a team's members their roles.
pub async fn set_roles(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(team_id): Id,
    body: Result<Json<RolesBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    Ok(private(
        state.classroom.set_roles(&staff, team_id, &b.roles).await?,
    ))
}

/// `POST /api/teams/{id}/hand/lower`: the staff answered a team's raised hand.
pub async fn lower_hand(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(team_id): Id,
) -> Result<Response, Refusal> {
    let hand = state.classroom.lower_hand(&staff, team_id).await?;
    Ok(private(json!({ "hand": hand })))
}

/// The body of `POST /api/assignments/{id}/messages`.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MessageBody {
    /// One team's id; absent or null: every team of the assignment.
    #[serde(default)]
    team_id: Option<i64>,
    text: String,
}

/// `POST /api/assignments/{id}/messages`: a message (a hint) to one team or all.
pub async fn send_message(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(assignment_id): Id,
    body: Result<Json<MessageBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    Ok(private(
        state
            .classroom
            .send_message(&staff, assignment_id, b.team_id, &b.text)
            .await?,
    ))
}

/// `GET /api/assignments/{id}/reports`: every team's report, in team order (staff).
pub async fn reports(
    State(state): State<ClassState>,
    AsStaff(staff): AsStaff,
    Id(id): Id,
) -> Result<Response, Refusal> {
    let teams = state.classroom.teams(&staff, id).await?;
    let caller = dynlab_classroom::Caller::Staff(staff);
    let mut out = Vec::with_capacity(teams.len());
    for t in teams {
        out.push(crate::student::report_of(&state, &caller, t.id).await?);
    }
    Ok(private(json!({ "reports": out })))
}
