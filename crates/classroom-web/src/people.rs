//! Signing in and out: the first instructor's setup, staff login, students joining and
//! rejoining, and "who am I".

use crate::ClassState;
use crate::error::Refusal;
use crate::session::{AsAnyone, Client, cleared_cookie, session_cookie, with_cookie};
use crate::staff::private;
use axum::Json;
use axum::extract::State;
use axum::extract::rejection::JsonRejection;
use axum::response::Response;
use dynlab_classroom::{Caller, Session};
use serde::Deserialize;
use serde_json::{Value, json};

/// `GET /api/session`: who is signed in, with the CSRF token the pages send back.
/// Without a session (or with an expired one) `{"signed_in": false}`.
pub async fn me(State(state): State<ClassState>, headers: axum::http::HeaderMap) -> Response {
    let caller = match crate::session::token(&headers) {
        Some(t) => state.classroom.authenticate(&t).await.ok(),
        None => None,
    };
    let Some(caller) = caller else {
        return private(json!({"signed_in": false}));
    };
    let csrf = state.classroom.csrf_of(&caller).await.unwrap_or_default();
    private(caller_json(&caller, &csrf))
}

fn caller_json(caller: &Caller, csrf: &str) -> Value {
    match caller {
        Caller::Staff(s) => json!({
            "signed_in": true,
            "kind": "staff",
            "id": s.id(),
            "username": s.username(),
            "name": s.display_name(),
            "admin": s.is_admin(),
            "csrf": csrf,
        }),
        Caller::Student(s) => json!({
            "signed_in": true,
            "kind": "student",
            "id": s.student_id(),
            "class_id": s.class_id(),
            "name": s.name(),
            "csrf": csrf,
        }),
    }
}

fn signed_in(state: &ClassState, caller: &Caller, session: &Session, extra: Value) -> Response {
    let mut body = caller_json(caller, &session.csrf);
    if let (Value::Object(o), Value::Object(extra)) = (&mut body, extra) {
        o.extend(extra);
    }
    with_cookie(session_cookie(session, state.secure_cookies), Json(body))
}

/// The first instructor's account, made with the one-time token the server printed.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SetupBody {
    token: String,
    username: String,
    display_name: String,
    password: String,
}

/// `POST /api/session/setup`.
pub async fn setup(
    State(state): State<ClassState>,
    Client(client): Client,
    body: Result<Json<SetupBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    // The token is 256 bits; still, guesses are counted like sign-ins.
    state.classroom.throttle(&format!("setup:{client}")).await?;
    let (staff, session) = state
        .classroom
        .redeem_setup(&b.token, &b.username, &b.display_name, &b.password)
        .await?;
    Ok(signed_in(
        &state,
        &Caller::Staff(staff),
        &session,
        json!({}),
    ))
}

/// A staff member's sign-in.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoginBody {
    username: String,
    password: String,
}

/// `POST /api/session/login`.
pub async fn login(
    State(state): State<ClassState>,
    Client(client): Client,
    body: Result<Json<LoginBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let (staff, session) = state
        .classroom
        .login(&client, &b.username, &b.password)
        .await?;
    Ok(signed_in(
        &state,
        &Caller::Staff(staff),
        &session,
        json!({}),
    ))
}

/// A student joining a class.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JoinBody {
    join_code: String,
    name: String,
    #[serde(default)]
    student_number: Option<String>,
}

/// `POST /api/session/join`: answers the personal rejoin code (shown once: only its hash
/// is stored).
pub async fn join(
    State(state): State<ClassState>,
    Client(client): Client,
    body: Result<Json<JoinBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let joined = state
        .classroom
        .join(&client, &b.join_code, &b.name, b.student_number.as_deref())
        .await?;
    Ok(signed_in(
        &state,
        &Caller::Student(joined.student),
        &joined.session,
        json!({"rejoin_code": joined.rejoin_code}),
    ))
}

/// A student signing in again.
#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RejoinBody {
    join_code: String,
    name: String,
    rejoin_code: String,
}

/// `POST /api/session/rejoin`.
pub async fn rejoin(
    State(state): State<ClassState>,
    Client(client): Client,
    body: Result<Json<RejoinBody>, JsonRejection>,
) -> Result<Response, Refusal> {
    let Json(b) = body?;
    let (student, session) = state
        .classroom
        .rejoin(&client, &b.join_code, &b.name, &b.rejoin_code)
        .await?;
    Ok(signed_in(
        &state,
        &Caller::Student(student),
        &session,
        json!({}),
    ))
}

/// `POST /api/session/logout`: ends the session and clears the cookie.
pub async fn logout(
    State(state): State<ClassState>,
    AsAnyone(caller): AsAnyone,
) -> Result<Response, Refusal> {
    state.classroom.logout(&caller).await?;
    Ok(with_cookie(
        cleared_cookie(state.secure_cookies),
        Json(json!({"signed_in": false})),
    ))
}
