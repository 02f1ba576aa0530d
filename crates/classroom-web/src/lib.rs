//! # dynlab-classroom-web: the classroom over HTTP
//!
//! The routes `dynlab serve` adds to the lab when it holds a class: sessions, classes,
//! rosters, assignments, teams, submissions and gradebooks, over the storage of
//! `dynlab-classroom` (which has no HTTP in it), and the classroom's pages. [`app`] is
//! the whole server: these routes merged with the lab's (`dynlab_web::routes`) and
//! finished with its security headers and compression.
//!
//! **Who may call a route is in its handler's signature**: a handler takes
//! [`session::AsStaff`], [`session::AsStudent`] or [`session::AsAnyone`], extractors that
//! read the session cookie, authenticate it against the database and check the CSRF
//! token of every state-changing request (the `session` module). The classroom crate
//! then joins every id to the caller's class and team, so another team's or class's id
//! answers 404, exactly like a missing one.
//!
//! **The key is never sent early**: a team's worksheet is described by
//! `dynlab_web::sheet_json` (the variant and the questions, nothing computed from a run),
//! and every verdict a student receives passes through `dynlab_web::public_verdict`,
//! which keeps the key and the exact distance to it out until the question is closed.
//! Staff see the stored verdicts whole.
//!
//! The routes, what each takes and answers, and who may call it: docs/classroom.md (the
//! table there is this crate's API; [`routes`] is where each is bound to its handler).

pub mod error;
pub mod pages;
pub mod people;
pub mod room;
pub mod session;
pub mod staff;
pub mod student;

use axum::Router;
use axum::extract::DefaultBodyLimit;
use axum::routing::{get, post, put};
use dynlab_classroom::{CatalogEntry, Classroom};
use std::sync::Arc;

/// The largest JSON body of a classroom request (a worksheet's TOML may be sent whole
/// with a new assignment: up to 256 KiB).
pub const BODY_LIMIT: usize = 320 * 1024;

/// The largest roster CSV (the classroom's own limit).
pub const ROSTER_LIMIT: usize = dynlab_classroom::MAX_ROSTER_BYTES;

/// What every classroom handler shares.
#[derive(Clone)]
pub struct ClassState {
    /// The storage.
    pub classroom: Classroom,
    /// The worksheets an instructor may pick for an assignment.
    pub catalog: Arc<Vec<CatalogEntry>>,
    /// Mark session cookies `Secure` (the server sits behind TLS).
    pub secure_cookies: bool,
    /// Take the client's address from the last `X-Forwarded-For` entry (the server sits
    /// behind a reverse proxy that sets it); otherwise from the connection.
    pub trust_proxy: bool,
}

impl ClassState {
    /// The state with the worksheets compiled into the lab as the catalogue.
    pub fn new(classroom: Classroom, secure_cookies: bool) -> Result<ClassState, String> {
        Ok(ClassState {
            classroom,
            catalog: Arc::new(catalog()?),
            secure_cookies,
            trust_proxy: false,
        })
    }
}

/// The worksheets of `worksheets/` compiled into the lab, as a catalogue.
pub fn catalog() -> Result<Vec<CatalogEntry>, String> {
    dynlab_web::worksheet_sources()
        .iter()
        .map(|(file, toml)| {
            let ws = dynlab_worksheet::Worksheet::load(toml)
                .map_err(|e| format!("worksheets/{file}: {e}"))?;
            Ok(CatalogEntry {
                id: ws.id.clone(),
                title: ws.title.clone(),
                activity: ws.activity.id().to_string(),
                toml: (*toml).to_string(),
            })
        })
        .collect()
}

/// The classroom's routes (API and pages), to merge with the lab's.
pub fn routes(state: ClassState) -> Router {
    Router::new()
        .route("/class", get(pages::home))
        .route("/class/setup", get(pages::setup))
        .route("/class/classes/{id}", get(pages::staff_class))
        .route("/class/assignments/{id}", get(pages::staff_assignment))
        .route("/class/a/{id}", get(pages::student_assignment))
        .route("/class/assets/{*path}", get(pages::asset))
        .route("/api/session", get(people::me))
        .route("/api/session/setup", post(people::setup))
        .route("/api/session/login", post(people::login))
        .route("/api/session/join", post(people::join))
        .route("/api/session/rejoin", post(people::rejoin))
        .route("/api/session/logout", post(people::logout))
        .route("/api/catalog", get(staff::catalog))
        .route(
            "/api/classes",
            get(staff::classes).post(staff::create_class),
        )
        .route("/api/classes/demo", post(staff::create_demo_class))
        .route("/api/classes/{id}", get(staff::class))
        .route("/api/classes/{id}/join-code", post(staff::new_join_code))
        .route("/api/classes/{id}/staff", post(staff::add_class_staff))
        .route(
            "/api/classes/{id}/roster",
            post(staff::import_roster).layer(DefaultBodyLimit::max(ROSTER_LIMIT)),
        )
        .route(
            "/api/classes/{id}/assignments",
            post(staff::create_assignment),
        )
        .route("/api/classes/{id}/export", get(staff::export))
        .route("/api/staff", post(staff::create_staff))
        .route("/api/assignments/{id}", get(staff::assignment))
        .route("/api/assignments/{id}/times", put(staff::set_times))
        .route("/api/assignments/{id}/teams", post(staff::teams))
        .route("/api/assignments/{id}/members", post(staff::move_student))
        .route("/api/assignments/{id}/gradebook", get(staff::gradebook))
        .route(
            "/api/assignments/{id}/gradebook.csv",
            get(staff::gradebook_csv),
        )
        .route("/api/assignments/{id}/unmarked", get(staff::unmarked))
        .route("/api/submissions/{id}/mark", post(staff::mark))
        .route("/api/students/{id}/sign-out", post(staff::sign_out_student))
        .route("/api/teams/{id}/work", get(student::team_work))
        .route("/api/teams/{id}/room", get(room::room))
        .route("/api/teams/{id}/roles", put(staff::set_roles))
        .route("/api/teams/{id}/hand/lower", post(staff::lower_hand))
        .route("/api/assignments/{id}/live", get(room::live))
        .route("/api/assignments/{id}/messages", post(staff::send_message))
        .route("/class/assignments/{id}/live", get(pages::staff_live))
        .route("/api/teams/{id}/report", get(student::report))
        .route("/api/assignments/{id}/reports", get(staff::reports))
        .route("/class/teams/{id}/report", get(pages::report))
        .route("/class/teams/{id}/room", get(pages::student_assignment))
        .route("/class/assignments/{id}/reports", get(pages::report))
        .route("/api/my/assignments", get(student::assignments))
        .route("/api/my/assignments/{id}", get(student::assignment))
        .route("/api/my/assignments/{id}/team", post(student::team))
        .route("/api/my/assignments/{id}/submit", post(student::submit))
        .layer(DefaultBodyLimit::max(BODY_LIMIT))
        .layer(tower_http::timeout::RequestBodyTimeoutLayer::new(
            dynlab_web::server::BODY_TIMEOUT,
        ))
        .with_state(state)
}

/// The whole server: the lab's routes and the classroom's, with the lab's layers.
pub fn app(state: ClassState, limits: dynlab_web::Limits) -> Router {
    dynlab_web::finish(routes(state).merge(dynlab_web::routes(limits)))
}
