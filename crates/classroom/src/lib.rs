//! # dynlab-classroom: who is in a class, which team, every attempt, every grade
//!
//! The storage and domain layer of the classroom (issue 21), with no HTTP in it: the web
//! crate's routes call the async methods of one [`Classroom`] handle (`Clone + Send +
//! Sync`, a pool inside). The design, in the order a term goes:
//!
//! 1. **Storage** ([`Classroom::open`], the `db` module): an embedded SQLite file under a
//!    data directory by default (created with its schema on first open; WAL,
//!    `synchronous = FULL`), or PostgreSQL given a `postgres://` URL. One logical schema
//!    (`schema.txt`), a migration folder per dialect embedded in the binary and applied
//!    at open, one set of query strings run on both through an enum of the two pools
//!    (why not `AnyPool` or generics: the `db` module's comment).
//! 2. **People** (`auth` module): the first open makes a one-time setup token for the
//!    first instructor ([`Classroom::setup_token`], which the server prints); staff
//!    (instructors and TAs) have argon2 passwords hashed on blocking threads; students
//!    join a class with its join code and their name (and get a personal rejoin code),
//!    no email. Sessions live in the database (only a SHA-256 of the token is stored),
//!    each with a CSRF token; login and join attempts are counted in the database
//!    ([`Classroom::throttle`]), so replicas share sessions and limits.
//! 3. **Authorisation in the types**: [`Classroom::authenticate`] turns a session token
//!    into a [`Caller`]: a [`Staff`] or a [`StudentSession`] proof, which only this crate
//!    can construct. Student methods take `&StudentSession`, staff methods `&Staff`, the
//!    command line's (which holds the database itself) an [`Operator`], so a route's
//!    signature shows who may call it. Every lookup by id is joined to the caller's class
//!    (and, for a student, team): another class's or team's id is [`Error::NotFound`],
//!    indistinguishable from an id that does not exist.
//! 4. **Classes, assignments, teams** (`class` module): an assignment stores a snapshot
//!    of its worksheet's TOML (so a later edit of `worksheets/` cannot change a running
//!    assignment's keys), its open and close times, team size and attempts policy.
//!    **Teams belong to one assignment**: students form them with a team code, or the
//!    instructor from a roster CSV or at random, and [`Classroom::copy_teams`] carries
//!    them to the next assignment, so teams can change between assignments without a
//!    separate "team set" object. A team's variant seed is a deterministic function of
//!    (assignment, team), stored on the team.
//! 5. **Submissions** (`work` module): one transaction takes the team's lock, reads the
//!    team's history, calls dynlab-worksheet's [`check_answer`](dynlab_worksheet::check_answer)
//!    (never re-implemented here: attempts are counted by replaying the stored texts, as
//!    its `History` expects), stores the attempt with its verdict, and commits before the
//!    verdict is returned. Gradebook, per-question statistics and the LMS CSV are
//!    computed from the stored attempts.
//! 6. **Marks** (`mark` module): free-text answers get no verdict; the class's staff mark
//!    them ([`Classroom::mark`], the queue [`Classroom::unmarked`]), the gradebook counts
//!    the mark of each team's latest answer, and the team sees it with its comment. A
//!    new mark replaces the old one; the old one is kept as history.
//! 7. **Export/import** (`export` module): one JSON file per class, importable into an
//!    empty database of either backend, ids kept; [`Classroom::list_classes`] for the
//!    command line.
//! 8. **The demo class** (`demo` module): [`Classroom::create_demo_class`] fills a class
//!    with students, teams and work checked by the real checker, so the instructor's
//!    pages show something at once.
//!
//! Every text a person types has a size limit and a refusal naming the field
//! ([`Error::Invalid`]); nothing here panics on user input.
//!
//! ```
//! # #[tokio::main(flavor = "current_thread")]
//! # async fn main() -> Result<(), dynlab_classroom::Error> {
//! use dynlab_classroom::{AttemptsPolicy, Classroom, NewAssignment, Options, Target, now_ms};
//! let dir = tempfile::tempdir().unwrap();
//! let c = Classroom::open(&Target::SqliteDir(dir.path().into()), Options::default()).await?;
//! // The first instructor, with the token the server prints on first start.
//! let token = c.setup_token().unwrap().to_string();
//! let (prof, _session) = c.redeem_setup(&token, "gray", "Prof. Gray", "a long password").await?;
//! let class = c.create_class(&prof, "Dynamics").await?;
//! let a = c.create_assignment(&prof, class.id, &NewAssignment {
//!     title: None,
//!     worksheet_toml: r#"
//!         [worksheet]
//!         id = "swing"
//!         activity = "pendulum-g"
//!         [[questions]]
//!         id = "T"
//!         text = "The small-angle period?"
//!         value = "period_small"
//!         unit = "s"
//!     "#.into(),
//!     opens_at: now_ms() - 1000,
//!     closes_at: now_ms() + 3_600_000,
//!     team_size: 4,
//!     attempts: AttemptsPolicy::Worksheet,
//!     roles: None,
//! }).await?;
//! // A student joins with the class's code, makes a team, and hands in an answer.
//! let ada = c.join("192.0.2.7", &class.join_code, "Ada", None).await?.student;
//! c.create_team(&ada, a.id, "Pendulums").await?;
//! let submitted = c.submit(&ada, a.id, "T", "4.5 s").await?; // committed when this returns
//! assert!(submitted.verdict.counted);
//! let book = c.gradebook(&prof, a.id).await?;
//! assert_eq!(book.teams[0].questions["T"].attempts, 1);
//! # Ok(()) }
//! ```

#![warn(missing_docs)]

mod auth;
mod class;
mod db;
mod demo;
mod error;
mod export;
mod live;
mod mark;
mod report;
mod roles;
mod room;
pub mod secret;
mod work;

pub use auth::{
    Caller, JOINS_PER_GUESS, Joined, MAX_PASSWORD, MIN_PASSWORD, Operator, Session, Staff,
    StaffAccount, StudentSession,
};
pub use class::{
    Assignment, AttemptsPolicy, CatalogEntry, Class, ClassRole, MAX_ROSTER_BYTES, MAX_ROSTER_ROWS,
    MAX_TEAM_SIZE, Member, NewAssignment, RosterReport, Student, Team, load_worksheets,
};
pub use db::{BackendKind, POSTGRES_MIGRATIONS, SQLITE_MIGRATIONS};
pub use demo::{DEMO_CLASS_NAME, DEMO_CLASSES_PER_WINDOW, DemoClass, DemoStudent};
pub use error::{Error, Result};
pub use export::{
    ActivityRow, AssignmentRow, ClassExport, ClassRow, ClassSummary, DraftRow, EXPORT_FORMAT,
    EXPORT_VERSION, HandRow, MarkRow, MemberRow, MessageRow, NoteRow, RoomRows, StaffRow,
    StudentRow, SubmissionRow, TeamRolesRow, TeamRow,
};
pub use live::{
    AssignmentEvents, LiveTeam, LiveView, MemberWork, QuestionState, STUCK_AFTER_MS,
    STUCK_AFTER_WRONG, State,
};
pub use mark::{MAX_COMMENT, Mark};
pub use report::{RoleChange, TeamRecord};
pub use roles::{MAX_ROLE_NAME, MAX_ROLES, MemberRoles, POGIL_ROLES, Roles, SmallTeam, TeamRoles};
pub use room::{
    Action, CHANNEL, Change, Draft, Hand, MAX_MESSAGE, MAX_MESSAGES, MAX_NOTE, MAX_NOTES,
    MAX_OVERLAYS, MAX_QUERY, Message, Note, PRESENCE_TIMEOUT_MS, Participation, Presence, Room,
    RoomEvent, RoomEvents, RoomSnapshot, View, Who,
};
pub use work::{
    Gradebook, QuestionGrade, QuestionStats, StudentGrade, Submission, Submitted, TeamGrade,
    TeamView, WrongAnswer,
};

use dynlab_worksheet::{Key, Worksheet};
use std::collections::HashMap;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::Duration;

/// The SQLite file's name inside the data directory.
pub const SQLITE_FILE: &str = "classroom.sqlite3";

/// Where the classroom stores.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum Target {
    /// `DIR/classroom.sqlite3`, the directory created if missing.
    SqliteDir(PathBuf),
    /// A PostgreSQL URL (`postgres://user@host/db`, or `?host=/socket/dir`).
    Postgres(String),
}

impl Target {
    /// `postgres://…` or `postgresql://…` is PostgreSQL; anything else a data directory.
    pub fn parse(s: &str) -> Target {
        if s.starts_with("postgres://") || s.starts_with("postgresql://") {
            Target::Postgres(s.to_string())
        } else {
            Target::SqliteDir(PathBuf::from(s))
        }
    }
}

/// Settings, each with its default.
#[derive(Debug, Clone)]
pub struct Options {
    /// How long a session lasts from its creation. Default 14 days (a term's week plus
    /// the weekend, so students do not rejoin before every class).
    pub session_ttl: Duration,
    /// How long the setup token stays valid. Default 24 h.
    pub setup_ttl: Duration,
    /// Rate limit: attempts per bucket (an address, a user name) per window. Default 20.
    pub rate_max: u32,
    /// Rate limit window. Default 10 minutes.
    pub rate_window: Duration,
    /// Database connections in the pool. Default 8.
    pub max_connections: u32,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            session_ttl: Duration::from_secs(14 * 24 * 3600),
            setup_ttl: Duration::from_secs(24 * 3600),
            rate_max: 20,
            rate_window: Duration::from_secs(600),
            max_connections: 8,
        }
    }
}

/// Keys per (assignment id, seed).
type KeyCache = Mutex<HashMap<(i64, i64), Arc<Key>>>;

/// The classroom: a handle on the database (cheap to clone; share it between routes).
#[derive(Clone)]
pub struct Classroom {
    pub(crate) pool: db::Pool,
    pub(crate) options: Options,
    setup_token: Option<String>,
    /// Parsed worksheets per assignment id, and keys per (assignment, seed): a key runs
    /// the activity (milliseconds to a second), so it is computed once per team.
    worksheets: Arc<Mutex<HashMap<i64, Arc<Worksheet>>>>,
    keys: Arc<KeyCache>,
    /// The rooms' events in this process (the room module).
    pub(crate) hub: Arc<room::Hub>,
}

impl std::fmt::Debug for Classroom {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Classroom")
            .field("backend", &self.pool.kind())
            .finish_non_exhaustive()
    }
}

/// Milliseconds since the Unix epoch: how every time is stored.
pub fn now_ms() -> i64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_millis() as i64)
}

impl Classroom {
    /// Opens the classroom at `target`, creating the database and its schema if needed
    /// (a SQLite file in a data directory that is created too), and applies any newer
    /// migrations. When no staff account exists yet, a fresh one-time setup token is
    /// made (see [`Classroom::setup_token`]).
    pub async fn open(target: &Target, options: Options) -> Result<Classroom> {
        let pool = match target {
            Target::SqliteDir(dir) => {
                std::fs::create_dir_all(dir).map_err(|e| {
                    error::invalid("data directory", format!("cannot create {dir:?}: {e}"))
                })?;
                db::open_sqlite(&dir.join(SQLITE_FILE), options.max_connections).await?
            }
            Target::Postgres(url) => db::open_postgres(url, options.max_connections).await?,
        };
        let hub = Arc::new(room::Hub::new(pool.kind()));
        room::listen(&hub, &pool).await?;
        let mut classroom = Classroom {
            pool,
            options,
            setup_token: None,
            worksheets: Arc::default(),
            keys: Arc::default(),
            hub,
        };
        classroom.setup_token = classroom.make_setup_token().await?;
        Ok(classroom)
    }

    /// Opens a SQLite classroom in the data directory `dir`.
    pub async fn open_dir(dir: &Path) -> Result<Classroom> {
        Self::open(&Target::SqliteDir(dir.to_path_buf()), Options::default()).await
    }

    /// Which backend this classroom stores in.
    pub fn backend(&self) -> BackendKind {
        self.pool.kind()
    }

    /// The one-time setup token made at open when no staff account existed: the server
    /// prints it (as a link) for the first instructor. `None` once an instructor exists.
    /// Each open while none exists makes a new one (older ones stay valid until used
    /// or expired, so two replicas starting at once both print a working one).
    pub fn setup_token(&self) -> Option<&str> {
        self.setup_token.as_deref()
    }

    /// Stops the rooms' listener and closes the pool (waits for connections to be
    /// returned).
    pub async fn close(&self) {
        self.hub.stop();
        self.pool.close().await
    }

    /// The worksheet of an assignment (its stored TOML, parsed once, with the
    /// assignment's attempts policy applied): what the web layer describes to a team with
    /// its variant. An [`Assignment`] comes only from a call that checked the caller.
    pub async fn worksheet_of(&self, assignment: &Assignment) -> Result<Arc<Worksheet>> {
        if let Some(ws) = lock(&self.worksheets).get(&assignment.id) {
            return Ok(ws.clone());
        }
        let toml = assignment.worksheet_toml.clone();
        let policy = assignment.attempts;
        let ws = tokio::task::spawn_blocking(move || {
            Worksheet::load(&toml).map(|mut ws| {
                policy.apply(&mut ws);
                ws
            })
        })
        .await
        .map_err(|e| Error::Internal(format!("worksheet task: {e}")))?
        .map_err(|e| Error::Worksheet(e.to_string()))?;
        let ws = Arc::new(ws);
        lock(&self.worksheets).insert(assignment.id, ws.clone());
        Ok(ws)
    }

    /// The key of a team's variant (computed off the async threads, once).
    pub(crate) async fn key_of(&self, assignment: &Assignment, seed: i64) -> Result<Arc<Key>> {
        if let Some(k) = lock(&self.keys).get(&(assignment.id, seed)) {
            return Ok(k.clone());
        }
        let ws = self.worksheet_of(assignment).await?;
        let key = tokio::task::spawn_blocking(move || ws.key(seed as u64))
            .await
            .map_err(|e| Error::Internal(format!("key task: {e}")))?
            .map_err(|e| Error::Worksheet(e.to_string()))?;
        let key = Arc::new(key);
        lock(&self.keys).insert((assignment.id, seed), key.clone());
        Ok(key)
    }
}

/// A poisoned cache lock only means a panic elsewhere: the map is still usable.
fn lock<T>(m: &Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|p| p.into_inner())
}

/// Checks a name-like text: trimmed, 1..=max characters, no control characters.
pub(crate) fn check_text(field: &str, text: &str, max: usize) -> Result<String> {
    let t = text.trim();
    if t.is_empty() {
        return Err(error::invalid(field, "must not be empty"));
    }
    let n = t.chars().count();
    if n > max {
        return Err(error::invalid(
            field,
            format!("at most {max} characters, got {n}"),
        ));
    }
    if t.chars().any(char::is_control) {
        return Err(error::invalid(field, "must not contain control characters"));
    }
    Ok(t.to_string())
}

/// The longest name of a person, class, team or assignment, in characters.
pub const MAX_NAME: usize = 100;
/// The longest student id (the LMS's), in characters.
pub const MAX_STUDENT_NUMBER: usize = 64;
