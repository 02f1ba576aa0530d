//! Who is calling: the session cookie, the CSRF check, and the extractors that put the
//! caller in a handler's signature.
//!
//! A handler that takes [`AsStaff`] runs only for a signed-in instructor or TA, one that
//! takes [`AsStudent`] only for a signed-in student, [`AsAnyone`] for either. Each
//! extractor reads the session cookie, asks the classroom who it belongs to (the
//! database, so replicas share sessions), and, for every method but GET and HEAD, checks
//! the `X-CSRF-Token` header against the session's CSRF token. So a state-changing route
//! cannot forget the check: it is in the type it takes.
//!
//! Requests without a session (sign in, join) carry no CSRF token; a cross-site form
//! cannot send them anyway, since every body is JSON (`Content-Type: application/json`,
//! which a form cannot set without the CORS preflight this server never grants), and
//! the cookie is `SameSite=Lax`.

use crate::ClassState;
use crate::error::refusal;
use axum::extract::{ConnectInfo, FromRequestParts};
use axum::http::request::Parts;
use axum::http::{HeaderValue, Method, StatusCode, header};
use axum::response::{IntoResponse, Response};
use axum_extra::extract::cookie::{Cookie, CookieJar, SameSite};
use dynlab_classroom::{Caller, Session, Staff, StudentSession};
use std::net::SocketAddr;

/// The session cookie's name.
pub const COOKIE: &str = "dynlab_session";

/// The header a state-changing request carries its CSRF token in.
pub const CSRF_HEADER: &str = "x-csrf-token";

/// A signed-in instructor or TA.
pub struct AsStaff(pub Staff);

/// A signed-in student.
pub struct AsStudent(pub StudentSession);

/// Anyone signed in.
pub struct AsAnyone(pub Caller);

/// The session token from a request's cookie, if any.
pub(crate) fn token(headers: &axum::http::HeaderMap) -> Option<String> {
    CookieJar::from_headers(headers)
        .get(COOKIE)
        .map(|c| c.value().to_string())
}

/// The caller of a request, with the CSRF token checked unless the method is safe.
async fn caller(parts: &Parts, state: &ClassState) -> Result<Caller, Response> {
    let Some(token) = token(&parts.headers) else {
        return Err(refusal(
            StatusCode::UNAUTHORIZED,
            "sign in first (no session)",
            None,
        ));
    };
    let caller = state
        .classroom
        .authenticate(&token)
        .await
        .map_err(|e| crate::error::from_classroom(&e))?;
    if !matches!(parts.method, Method::GET | Method::HEAD) {
        let presented = parts
            .headers
            .get(CSRF_HEADER)
            .and_then(|v| v.to_str().ok())
            .unwrap_or("");
        state
            .classroom
            .check_csrf(&caller, presented)
            .await
            .map_err(|_| {
                refusal(
                    StatusCode::FORBIDDEN,
                    "missing or wrong CSRF token: send the X-CSRF-Token header with the token GET /api/session gives",
                    Some("X-CSRF-Token"),
                )
            })?;
    }
    Ok(caller)
}

impl FromRequestParts<ClassState> for AsAnyone {
    type Rejection = Response;
    async fn from_request_parts(parts: &mut Parts, state: &ClassState) -> Result<Self, Response> {
        caller(parts, state).await.map(AsAnyone)
    }
}

impl FromRequestParts<ClassState> for AsStaff {
    type Rejection = Response;
    async fn from_request_parts(parts: &mut Parts, state: &ClassState) -> Result<Self, Response> {
        match caller(parts, state).await? {
            Caller::Staff(s) => Ok(AsStaff(s)),
            Caller::Student(_) => Err(refusal(
                StatusCode::FORBIDDEN,
                "this needs an instructor's or a TA's sign-in",
                None,
            )),
        }
    }
}

impl FromRequestParts<ClassState> for AsStudent {
    type Rejection = Response;
    async fn from_request_parts(parts: &mut Parts, state: &ClassState) -> Result<Self, Response> {
        match caller(parts, state).await? {
            Caller::Student(s) => Ok(AsStudent(s)),
            Caller::Staff(_) => Err(refusal(
                StatusCode::FORBIDDEN,
                "this is a student's page: sign in with the class's join code",
                None,
            )),
        }
    }
}

/// The client's address (for the rate limits of sign-in and join): the peer of the
/// connection the server accepted, or `unknown` when there is none (tests without a
/// socket). Behind a reverse proxy every peer is the proxy, so a whole class would share
/// one address's limit: with [`ClassState::trust_proxy`] (`dynlab serve --behind-proxy`)
/// the address is the last one of `X-Forwarded-For`, the one the proxy itself added.
pub struct Client(pub String);

impl FromRequestParts<ClassState> for Client {
    type Rejection = std::convert::Infallible;
    async fn from_request_parts(
        parts: &mut Parts,
        state: &ClassState,
    ) -> Result<Self, Self::Rejection> {
        let peer = parts
            .extensions
            .get::<ConnectInfo<SocketAddr>>()
            .map(|c| c.0.ip().to_string());
        let forwarded = state
            .trust_proxy
            .then(|| {
                parts
                    .headers
                    .get_all("x-forwarded-for")
                    .iter()
                    .filter_map(|v| v.to_str().ok())
                    .flat_map(|v| v.split(','))
                    .map(str::trim)
                    .rfind(|a| a.parse::<std::net::IpAddr>().is_ok())
                    .map(str::to_string)
            })
            .flatten();
        Ok(Client(
            forwarded.or(peer).unwrap_or_else(|| "unknown".to_string()),
        ))
    }
}

/// The `Set-Cookie` value that hands a new session to the browser: HttpOnly (no script
/// reads it), SameSite=Lax (not Strict: a link from the course's LMS page must arrive
/// signed in), the whole site, until the session expires; Secure when the server is
/// told it sits behind TLS.
pub fn session_cookie(session: &Session, secure: bool) -> HeaderValue {
    let max_age = (session.expires_at - dynlab_classroom::now_ms()).max(0) / 1000;
    let cookie = Cookie::build((COOKIE, session.token.clone()))
        .http_only(true)
        .same_site(SameSite::Lax)
        .path("/")
        .secure(secure)
        .max_age(cookie::time::Duration::seconds(max_age))
        .build();
    header_value(&cookie.to_string())
}

/// The `Set-Cookie` value that removes the session cookie (sign out).
pub fn cleared_cookie(secure: bool) -> HeaderValue {
    let cookie = Cookie::build((COOKIE, ""))
        .http_only(true)
        .same_site(SameSite::Lax)
        .path("/")
        .secure(secure)
        .max_age(cookie::time::Duration::ZERO)
        .build();
    header_value(&cookie.to_string())
}

fn header_value(s: &str) -> HeaderValue {
    // A session token and a cookie's attributes are ASCII: this cannot fail.
    HeaderValue::from_str(s).unwrap_or_else(|_| HeaderValue::from_static(""))
}

/// An answer with a session cookie set.
pub fn with_cookie(cookie: HeaderValue, body: impl IntoResponse) -> Response {
    let mut response = body.into_response();
    response.headers_mut().insert(header::SET_COOKIE, cookie);
    // A personal answer: never kept by a shared cache.
    response
        .headers_mut()
        .insert(header::CACHE_CONTROL, HeaderValue::from_static("no-store"));
    response
}

/// The id in a route's path (`/api/classes/{id}`); anything but a whole number is a
/// 404 in the API's JSON, as an id that does not exist is.
pub struct Id(pub i64);

impl<S: Send + Sync> FromRequestParts<S> for Id {
    type Rejection = Response;
    async fn from_request_parts(parts: &mut Parts, state: &S) -> Result<Self, Response> {
        match axum::extract::Path::<i64>::from_request_parts(parts, state).await {
            Ok(axum::extract::Path(id)) => Ok(Id(id)),
            Err(_) => Err(refusal(
                StatusCode::NOT_FOUND,
                "no such id: ids are whole numbers",
                None,
            )),
        }
    }
}
