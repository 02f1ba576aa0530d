//! Team rooms: a team's assignment page shared live (issue 22).
//!
//! A room is one team's. Its members (and the class's staff, who watch) [`enter`] it
//! and get a [`RoomSnapshot`] — the whole current state — and a receiver of
//! [`RoomEvent`]s; each [`Action`] a member sends is checked (the caller still signed
//! in and still in the team, the text within its limit, the question one of the
//! worksheet's), stored, and published as an event to everyone in the room.
//!
//! - **What is stored** (migration 0003): the shared view (the parameters the team looks
//!   at, its overlays, the animation's time), each question's draft answer, the note
//!   thread per question, who is present (one row per connection, kept fresh by its
//!   heartbeat), raised hands, the staff's messages, and per-member counts of what they
//!   did. The team's roles are in the roles module.
//! - **Versions.** Every change of a room increments its version (`rooms.version`) in
//!   the transaction that stores it, and the event carries it. A client applies an event
//!   whose version is one more than the last it has; a gap (it lagged, it reconnected)
//!   means asking for a snapshot. Every change is idempotent (a draft is set, a note
//!   carries its id), so replaying an event already reflected in a snapshot is harmless.
//! - **How events travel.** On PostgreSQL the storing transaction also runs
//!   `pg_notify('dynlab_rooms', event)`: PostgreSQL delivers it at commit, in commit
//!   order, to every replica's listener (one `LISTEN` connection per process), which
//!   hands it to that process's subscribers. The row lock on `rooms` orders a room's
//!   commits, so events arrive in version order. On SQLite (one server process) the
//!   event goes to the process's subscribers after the commit, and a process-wide lock
//!   held from the transaction's start to the publication keeps them in order (SQLite
//!   serialises writers anyway). When the listener's connection drops, notifications
//!   can be lost: every subscriber is told to take a snapshot ([`Change::Resync`]).
//! - **Authorisation.** [`enter`] takes a [`Caller`]: a student only into their own
//!   team's room (another team's id is NotFound), staff only into their class's rooms,
//!   read-only except for notes (a hint), raised hands and focus. Every [`act`] checks
//!   again, in one query, that the session is live and the student still in the team.
//!
//! [`enter`]: Classroom::enter_room
//! [`act`]: Classroom::act

use crate::auth::caller_hash;
use crate::db::{Pool, Tx, with_tx};
use crate::error::{Error, Result, conflict, invalid};
use crate::roles::TeamRoles;
use crate::{Assignment, BackendKind, Caller, Classroom, Staff, StudentSession, now_ms, secret};
use serde::{Deserialize, Serialize};
use sqlx::Row;
use std::collections::HashMap;
use std::sync::{Arc, Mutex};
use tokio::sync::broadcast;

/// A row's `student_id`/`staff_id`/`name` as who (a macro: the row's type is each
/// backend's).
macro_rules! who_of {
    ($r:expr) => {{
        let student: Option<i64> = $r.try_get("student_id")?;
        let staff: Option<i64> = $r.try_get("staff_id")?;
        let name: String = $r.try_get("name")?;
        match (student, staff) {
            (Some(id), _) => Who {
                kind: "student".into(),
                id,
                name,
            },
            (None, Some(id)) => Who {
                kind: "staff".into(),
                id,
                name,
            },
            (None, None) => return Err(Error::Internal("a room row without its author".into())),
        }
    }};
}
pub(crate) use who_of;

/// The PostgreSQL channel the rooms' events travel on.
pub const CHANNEL: &str = "dynlab_rooms";
/// The longest shared parameter query, in bytes.
pub const MAX_QUERY: usize = 2000;
/// The most overlays a room shares.
pub const MAX_OVERLAYS: usize = 4;
/// The longest note, in characters.
pub const MAX_NOTE: usize = 500;
/// The most notes a team may write in one assignment.
pub const MAX_NOTES: i64 = 2000;
/// The most hands a team may raise in one assignment.
pub const MAX_HANDS: i64 = 500;
/// The longest staff message, in characters.
pub const MAX_MESSAGE: usize = 1000;
/// The most messages the staff may send in one assignment.
pub const MAX_MESSAGES: i64 = 2000;
/// A connection not heard from for this long is no longer shown as present (its
/// client sends a heartbeat every 20 s).
pub const PRESENCE_TIMEOUT_MS: i64 = 60_000;
/// Events a subscriber may fall behind before it is told to take a snapshot.
const CHANNEL_CAPACITY: usize = 256;

/// Who did something: a student or a staff member.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Who {
    /// `student` or `staff`.
    pub kind: String,
    /// The student's or staff member's id.
    pub id: i64,
    /// Their name.
    pub name: String,
}

impl Who {
    pub(crate) fn student(s: &StudentSession) -> Who {
        Who {
            kind: "student".into(),
            id: s.student_id(),
            name: s.name().into(),
        }
    }
    pub(crate) fn staff(s: &Staff) -> Who {
        Who {
            kind: "staff".into(),
            id: s.id(),
            name: s.display_name().into(),
        }
    }
}

/// What the team looks at besides the parameters: its overlays (each a run's parameter
/// query) and the animation (its time, and whether it plays).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct View {
    /// The overlaid runs' parameter queries, oldest first.
    #[serde(default)]
    pub overlays: Vec<String>,
    /// The animation's time, s.
    #[serde(default)]
    pub t: f64,
    /// Whether the animation plays.
    #[serde(default)]
    pub playing: bool,
}

/// A question's draft answer: what a member typed, not yet handed in.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Draft {
    /// The question.
    pub question: String,
    /// The text.
    pub text: String,
    /// Who typed it last.
    pub by: Who,
    /// When, Unix ms.
    pub at: i64,
}

/// A note in a question's thread (a member's, or a staff member's hint).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Note {
    /// Its id (increasing in time).
    pub id: i64,
    /// The question.
    pub question: String,
    /// The text.
    pub text: String,
    /// Who wrote it.
    pub by: Who,
    /// When, Unix ms.
    pub at: i64,
}

/// A connection in the room.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Presence {
    /// The connection's id (a person with two tabs is present twice).
    pub conn: String,
    /// Who.
    pub who: Who,
    /// The question they are on, if any.
    pub question: Option<String>,
}

/// A raised hand.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Hand {
    /// Its id.
    pub id: i64,
    /// Who raised it.
    pub by: Who,
    /// About which question, if one.
    pub question: Option<String>,
    /// When, Unix ms.
    pub raised_at: i64,
    /// When it was lowered (answered), if it was.
    pub lowered_at: Option<i64>,
}

/// A message of the staff: to one team, or to every team of the assignment.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Message {
    /// Its id.
    pub id: i64,
    /// The team it went to (none: every team).
    pub team_id: Option<i64>,
    /// Who sent it.
    pub by: Who,
    /// The text.
    pub text: String,
    /// When, Unix ms.
    pub at: i64,
}

/// How much each member did in the room (submissions are in the gradebook).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Participation {
    /// The student.
    pub student_id: i64,
    /// Parameter changes the others followed.
    pub runs: i64,
    /// Draft answers typed.
    pub drafts: i64,
    /// Notes written.
    pub notes: i64,
}

/// A change of a room, as its event carries it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Change {
    /// The shared parameters.
    Params {
        /// The form's query string.
        query: String,
    },
    /// The shared overlays and animation.
    View {
        /// The view.
        view: View,
    },
    /// A draft answer.
    Draft {
        /// The draft.
        draft: Draft,
    },
    /// A new note.
    Note {
        /// The note.
        note: Note,
    },
    /// Someone entered the room.
    Enter {
        /// Their connection.
        presence: Presence,
    },
    /// Someone left (their connection closed).
    Leave {
        /// The connection's id.
        conn: String,
    },
    /// Someone moved to another question (or to none).
    Focus {
        /// The connection's id.
        conn: String,
        /// The question.
        question: Option<String>,
    },
    /// An answer was handed in (its verdict is read from the team's work, where the key
    /// stays hidden until the question closes).
    Submitted {
        /// The question.
        question: String,
        /// The verdict's status (`correct`, `wrong`, …).
        status: String,
    },
    /// The team's roles changed.
    Roles {
        /// The roles now.
        roles: TeamRoles,
    },
    /// A hand was raised or lowered.
    Hand {
        /// The hand.
        hand: Hand,
    },
    /// A message of the staff.
    Message {
        /// The message.
        message: Message,
    },
    /// Events may have been lost (the listener reconnected): take a snapshot.
    Resync,
}

/// One change of one room, with the room's version after it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RoomEvent {
    /// The assignment.
    pub assignment_id: i64,
    /// The team (the room).
    pub team_id: i64,
    /// The room's version after this change (0 for [`Change::Resync`]).
    pub version: i64,
    /// When, Unix ms.
    pub at: i64,
    /// Who made it (none for the server's own).
    pub by: Option<Who>,
    /// What changed.
    #[serde(flatten)]
    pub change: Change,
}

/// A room's whole state: what a member gets on entering, and after a gap.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoomSnapshot {
    /// The team.
    pub team_id: i64,
    /// The assignment.
    pub assignment_id: i64,
    /// The version this state is at.
    pub version: i64,
    /// The shared parameter query.
    pub params: String,
    /// The shared overlays and animation.
    pub view: View,
    /// Each question's draft.
    pub drafts: Vec<Draft>,
    /// Every note, oldest first.
    pub notes: Vec<Note>,
    /// Who is present (connections heard from within the presence timeout).
    pub present: Vec<Presence>,
    /// The team's roles.
    pub roles: TeamRoles,
    /// Hands raised and not lowered.
    pub hands: Vec<Hand>,
    /// What each member did.
    pub participation: Vec<Participation>,
    /// The staff's messages to this team and to everyone.
    pub messages: Vec<Message>,
}

/// What a member (or a watching staff member) asks of a room.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
pub enum Action {
    /// Share the parameters (a member ran them).
    Params {
        /// The form's query string.
        query: String,
    },
    /// Share the overlays and the animation.
    View {
        /// The view.
        view: View,
    },
    /// Share a draft answer.
    Draft {
        /// The question.
        question: String,
        /// The text (at most the worksheet's answer length).
        text: String,
    },
    /// Add a note to a question's thread.
    Note {
        /// The question.
        question: String,
        /// The text.
        text: String,
    },
    /// Say which question this connection is on.
    Focus {
        /// The question, or none.
        question: Option<String>,
    },
    /// Raise a hand (or lower the team's raised one).
    Hand {
        /// About which question.
        #[serde(default)]
        question: Option<String>,
        /// True to raise, false to lower.
        raised: bool,
    },
    /// The heartbeat: still here.
    Ping {},
}

/// Which room: a team of an assignment of a class.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct RoomOf {
    pub team_id: i64,
    pub assignment_id: i64,
    pub class_id: i64,
}

impl RoomOf {
    pub(crate) fn of_team(a: &Assignment, team_id: i64) -> RoomOf {
        RoomOf {
            team_id,
            assignment_id: a.id,
            class_id: a.class_id,
        }
    }
}

/// One connection in a room: what [`Classroom::act`] and [`Classroom::leave_room`] take.
#[derive(Debug, Clone)]
pub struct Room {
    of: RoomOf,
    assignment: Assignment,
    /// The worksheet's question ids.
    questions: Vec<String>,
    conn: String,
    who: Who,
    token_hash: Option<String>,
}

impl Room {
    /// The team.
    pub fn team_id(&self) -> i64 {
        self.of.team_id
    }
    /// The connection's id.
    pub fn conn(&self) -> &str {
        &self.conn
    }
    /// Who is connected.
    pub fn who(&self) -> &Who {
        &self.who
    }
    /// True for a staff member (who watches: see the module comment).
    pub fn is_staff(&self) -> bool {
        self.who.kind == "staff"
    }
}

/// A room's events, as they happen: only this room's (the channel is the assignment's).
#[derive(Debug)]
pub struct RoomEvents {
    team_id: i64,
    /// Events up to this version are in the caller's state already.
    seen: i64,
    rx: broadcast::Receiver<Arc<RoomEvent>>,
}

impl RoomEvents {
    /// The caller's state is at `version` now (a snapshot it took).
    pub fn seen(&mut self, version: i64) {
        self.seen = version;
    }

    /// The next event of this room after the state the caller has (an event already
    /// in the snapshot is skipped); [`Change::Resync`] when events were lost (this
    /// receiver fell more than its channel's capacity behind, or the listener
    /// reconnected): take a snapshot and say so with [`RoomEvents::seen`]. `None` once
    /// the classroom is closed.
    pub async fn recv(&mut self) -> Option<Arc<RoomEvent>> {
        loop {
            match self.rx.recv().await {
                Ok(e) if matches!(e.change, Change::Resync) => return Some(e),
                Ok(e) if e.team_id == self.team_id && e.version > self.seen => {
                    self.seen = e.version;
                    return Some(e);
                }
                Ok(_) => {}
                Err(broadcast::error::RecvError::Lagged(_)) => {
                    return Some(Arc::new(RoomEvent {
                        assignment_id: 0,
                        team_id: self.team_id,
                        version: 0,
                        at: now_ms(),
                        by: None,
                        change: Change::Resync,
                    }));
                }
                Err(broadcast::error::RecvError::Closed) => return None,
            }
        }
    }
}

/// The events of one process: a broadcast channel per assignment (a room's connections
/// and the staff's live view subscribe to its assignment's and keep their team's).
pub(crate) struct Hub {
    kind: BackendKind,
    channels: Mutex<HashMap<i64, broadcast::Sender<Arc<RoomEvent>>>>,
    /// SQLite: held from a room transaction's start to its event's publication.
    order: tokio::sync::Mutex<()>,
    listener: Mutex<Option<tokio::task::JoinHandle<()>>>,
}

impl Hub {
    pub(crate) fn new(kind: BackendKind) -> Hub {
        Hub {
            kind,
            channels: Mutex::default(),
            order: tokio::sync::Mutex::new(()),
            listener: Mutex::default(),
        }
    }

    pub(crate) fn subscribe(&self, assignment_id: i64) -> broadcast::Receiver<Arc<RoomEvent>> {
        let mut map = crate::lock(&self.channels);
        map.retain(|_, tx| tx.receiver_count() > 0);
        map.entry(assignment_id)
            .or_insert_with(|| broadcast::channel(CHANNEL_CAPACITY).0)
            .subscribe()
    }

    fn dispatch(&self, event: Arc<RoomEvent>) {
        let map = crate::lock(&self.channels);
        if let Some(tx) = map.get(&event.assignment_id) {
            let _ = tx.send(event);
        }
    }

    /// Every subscriber takes a snapshot (events may have been lost).
    fn resync_all(&self) {
        let map = crate::lock(&self.channels);
        for (&assignment_id, tx) in map.iter() {
            let _ = tx.send(Arc::new(RoomEvent {
                assignment_id,
                team_id: 0,
                version: 0,
                at: now_ms(),
                by: None,
                change: Change::Resync,
            }));
        }
    }

    /// After the commit of `event`'s transaction: on SQLite, hand it to the subscribers
    /// (on PostgreSQL the listener does, for every replica).
    pub(crate) fn published(&self, event: Arc<RoomEvent>) {
        if self.kind == BackendKind::Sqlite {
            self.dispatch(event);
        }
    }

    /// The ordering lock on SQLite (see the module comment); nothing on PostgreSQL.
    pub(crate) async fn order(&self) -> Option<tokio::sync::MutexGuard<'_, ()>> {
        match self.kind {
            BackendKind::Sqlite => Some(self.order.lock().await),
            BackendKind::Postgres => None,
        }
    }

    pub(crate) fn stop(&self) {
        if let Some(task) = crate::lock(&self.listener).take() {
            task.abort();
        }
    }
}

/// Starts the process's listener on PostgreSQL (it runs until the classroom closes).
pub(crate) async fn listen(hub: &Arc<Hub>, pool: &Pool) -> Result<()> {
    let Pool::Postgres(pg) = pool else {
        return Ok(());
    };
    let mut listener = sqlx::postgres::PgListener::connect_with(pg).await?;
    listener.listen(CHANNEL).await?;
    let weak = Arc::downgrade(hub);
    let task = tokio::spawn(async move {
        loop {
            let next = listener.try_recv().await;
            let Some(hub) = weak.upgrade() else { return };
            match next {
                Ok(Some(n)) => match serde_json::from_str::<RoomEvent>(n.payload()) {
                    Ok(event) => hub.dispatch(Arc::new(event)),
                    Err(e) => eprintln!("dynlab: unreadable room event: {e}"),
                },
                // The connection dropped (it reconnects on the next call).
                Ok(None) => hub.resync_all(),
                Err(e) => {
                    eprintln!("dynlab: room listener: {e}");
                    hub.resync_all();
                    drop(hub);
                    tokio::time::sleep(std::time::Duration::from_secs(1)).await;
                }
            }
        }
    });
    *crate::lock(&hub.listener) = Some(task);
    Ok(())
}

/// A note's or draft's text: trimmed of outer space, non-empty (notes), at most `max`
/// characters, no control characters but line breaks.
pub(crate) fn check_body(
    field: &str,
    text: &str,
    max_chars: usize,
    empty_ok: bool,
) -> Result<String> {
    let t = text.trim();
    if t.is_empty() && !empty_ok {
        return Err(invalid(field, "must not be empty"));
    }
    let n = t.chars().count();
    if n > max_chars {
        return Err(invalid(
            field,
            format!("at most {max_chars} characters, got {n}"),
        ));
    }
    if t.chars().any(|c| c.is_control() && c != '\n') {
        return Err(invalid(field, "must not contain control characters"));
    }
    Ok(t.to_string())
}

impl Classroom {
    /// Enters a team's room: a student their own team's, staff any team's of their
    /// class (another team's id is NotFound). Returns the connection, the room's
    /// state and the events after it (which may repeat changes already in the state:
    /// apply those whose version is above the state's).
    pub async fn enter_room(
        &self,
        caller: &Caller,
        team_id: i64,
    ) -> Result<(Room, RoomSnapshot, RoomEvents)> {
        let (assignment, who) = match caller {
            Caller::Student(s) => {
                let a = self.assignment_of_member(s, team_id).await?;
                (a, Who::student(s))
            }
            Caller::Staff(s) => (self.team_for_staff(s, team_id).await?.0, Who::staff(s)),
        };
        let questions = self
            .worksheet_of(&assignment)
            .await?
            .questions
            .iter()
            .map(|q| q.id.clone())
            .collect();
        let room = Room {
            of: RoomOf::of_team(&assignment, team_id),
            assignment,
            questions,
            conn: secret::random_token()?,
            who,
            token_hash: caller_hash(caller).map(str::to_string),
        };
        let now = now_ms();
        let event = {
            let _order = self.hub.order().await;
            let mut tx = self.pool.begin().await?;
            with_tx!(&mut tx, c => sqlx::query("DELETE FROM room_presence WHERE team_id = $1 AND seen_at < $2")
                .bind(team_id).bind(now - PRESENCE_TIMEOUT_MS).execute(&mut *c).await?.rows_affected());
            let (student, staff) = room.ids();
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO room_presence (conn, team_id, student_id, staff_id, question, seen_at)
                 VALUES ($1, $2, $3, $4, NULL, $5)")
                .bind(&room.conn).bind(team_id).bind(student).bind(staff).bind(now)
                .execute(&mut *c).await?.rows_affected());
            let presence = Presence {
                conn: room.conn.clone(),
                who: room.who.clone(),
                question: None,
            };
            let event = self
                .bump(
                    &mut tx,
                    &room.of,
                    Some(room.who.clone()),
                    Change::Enter { presence },
                )
                .await?;
            tx.commit().await?;
            self.hub.published(event.clone());
            event
        };
        // Subscribed after the entry's own event: the snapshot below includes it.
        let _ = event;
        let (snapshot, events) = {
            let _order = self.hub.order().await;
            let mut events = RoomEvents {
                team_id: room.of.team_id,
                seen: 0,
                rx: self.hub.subscribe(room.of.assignment_id),
            };
            let snapshot = self.snapshot_of(&room).await?;
            events.seen(snapshot.version);
            (snapshot, events)
        };
        Ok((room, snapshot, events))
    }

    /// The room's whole state now (after a gap in the events).
    pub async fn room_snapshot(&self, room: &Room) -> Result<RoomSnapshot> {
        self.still_in(room).await?;
        let _order = self.hub.order().await;
        self.snapshot_of(room).await
    }

    /// Leaves the room (the connection closed): the others see it go.
    pub async fn leave_room(&self, room: &Room) -> Result<()> {
        let _order = self.hub.order().await;
        let mut tx = self.pool.begin().await?;
        let gone = with_tx!(&mut tx, c => sqlx::query("DELETE FROM room_presence WHERE conn = $1")
            .bind(&room.conn).execute(&mut *c).await?.rows_affected());
        if gone == 0 {
            tx.commit().await?;
            return Ok(());
        }
        let event = self
            .bump(
                &mut tx,
                &room.of,
                Some(room.who.clone()),
                Change::Leave {
                    conn: room.conn.clone(),
                },
            )
            .await?;
        tx.commit().await?;
        self.hub.published(event);
        Ok(())
    }

    /// Does what a member (or watching staff member) asks: checked, stored, published.
    /// Answers the event it made (none for a heartbeat).
    pub async fn act(&self, room: &Room, action: Action) -> Result<Option<Arc<RoomEvent>>> {
        self.still_in(room).await?;
        let staff = room.is_staff();
        let watching = || Error::Forbidden("staff watch a team's room: only its members change it");
        let now = now_ms();
        // Checked before the transaction: the texts, the questions.
        let question = |q: &str| -> Result<String> {
            if room.questions.iter().any(|x| x == q) {
                Ok(q.to_string())
            } else {
                Err(invalid(
                    "question",
                    format!(
                        "no question '{}' in this worksheet",
                        q.chars().take(64).collect::<String>()
                    ),
                ))
            }
        };
        // After the close the room is read-only: what it holds stays, nothing is added
        // (exploring the parameters, moving between questions and lowering a hand go on).
        let adds = matches!(
            action,
            Action::Draft { .. } | Action::Note { .. } | Action::Hand { raised: true, .. }
        );
        let closes_at = if adds {
            crate::db::with_pool!(&self.pool, p => sqlx::query("SELECT closes_at FROM assignments WHERE id = $1")
                .bind(room.of.assignment_id).fetch_one(p).await?.try_get::<i64, _>("closes_at")?)
        } else {
            i64::MAX
        };
        if now >= closes_at {
            return Err(Error::Closed(
                "the assignment is closed: its room keeps what it holds, read-only".into(),
            ));
        }
        let _order = self.hub.order().await;
        let mut tx = self.pool.begin().await?;
        self.ensure_room(&mut tx, room.of.team_id).await?;
        let (student_id, staff_id) = room.ids();
        let change = match action {
            Action::Ping {} => {
                with_tx!(&mut tx, c => sqlx::query("UPDATE room_presence SET seen_at = $1 WHERE conn = $2")
                    .bind(now).bind(&room.conn).execute(&mut *c).await?.rows_affected());
                tx.commit().await?;
                return Ok(None);
            }
            Action::Params { query } => {
                if staff {
                    return Err(watching());
                }
                if query.len() > MAX_QUERY {
                    return Err(invalid(
                        "query",
                        format!("at most {MAX_QUERY} bytes, got {}", query.len()),
                    ));
                }
                if query.chars().any(char::is_control) {
                    return Err(invalid("query", "must not contain control characters"));
                }
                with_tx!(&mut tx, c => sqlx::query("UPDATE rooms SET params = $1 WHERE team_id = $2")
                    .bind(&query).bind(room.of.team_id).execute(&mut *c).await?.rows_affected());
                self.count(&mut tx, room, "runs").await?;
                Change::Params { query }
            }
            Action::View { view } => {
                if staff {
                    return Err(watching());
                }
                if view.overlays.len() > MAX_OVERLAYS {
                    return Err(invalid(
                        "view.overlays",
                        format!("at most {MAX_OVERLAYS}, got {}", view.overlays.len()),
                    ));
                }
                if let Some(q) = view.overlays.iter().find(|q| q.len() > MAX_QUERY) {
                    return Err(invalid(
                        "view.overlays",
                        format!("each at most {MAX_QUERY} bytes, got {}", q.len()),
                    ));
                }
                if !view.t.is_finite() || view.t < 0.0 {
                    return Err(invalid("view.t", "must be a time ≥ 0 s"));
                }
                let text = serde_json::to_string(&view)
                    .map_err(|e| Error::Internal(format!("view as JSON: {e}")))?;
                with_tx!(&mut tx, c => sqlx::query("UPDATE rooms SET view = $1 WHERE team_id = $2")
                    .bind(&text).bind(room.of.team_id).execute(&mut *c).await?.rows_affected());
                Change::View { view }
            }
            Action::Draft { question: q, text } => {
                if staff {
                    return Err(watching());
                }
                let q = question(&q)?;
                if text.len() > dynlab_worksheet::MAX_ANSWER_BYTES {
                    return Err(invalid(
                        "text",
                        format!(
                            "at most {} bytes, got {}",
                            dynlab_worksheet::MAX_ANSWER_BYTES,
                            text.len()
                        ),
                    ));
                }
                let text = check_body("text", &text, dynlab_worksheet::MAX_ANSWER_BYTES, true)?;
                with_tx!(&mut tx, c => sqlx::query(
                    "INSERT INTO room_drafts (team_id, question, text, student_id, updated_at)
                     VALUES ($1, $2, $3, $4, $5)
                     ON CONFLICT (team_id, question) DO UPDATE
                     SET text = excluded.text, student_id = excluded.student_id, updated_at = excluded.updated_at")
                    .bind(room.of.team_id).bind(&q).bind(&text).bind(student_id).bind(now)
                    .execute(&mut *c).await?.rows_affected());
                self.count(&mut tx, room, "drafts").await?;
                Change::Draft {
                    draft: Draft {
                        question: q,
                        text,
                        by: room.who.clone(),
                        at: now,
                    },
                }
            }
            Action::Note { question: q, text } => {
                let q = question(&q)?;
                let text = check_body("text", &text, MAX_NOTE, false)?;
                let n: i64 = with_tx!(&mut tx, c => sqlx::query(
                    "SELECT COUNT(*) AS n FROM room_notes WHERE team_id = $1")
                    .bind(room.of.team_id).fetch_one(&mut *c).await?.try_get("n")?);
                if n >= MAX_NOTES {
                    return Err(conflict(
                        "note",
                        format!(
                            "this team has written {MAX_NOTES} notes, the most one assignment keeps"
                        ),
                    ));
                }
                let id: i64 = with_tx!(&mut tx, c => sqlx::query(
                    "INSERT INTO room_notes (team_id, question, student_id, staff_id, text, created_at)
                     VALUES ($1, $2, $3, $4, $5, $6) RETURNING id")
                    .bind(room.of.team_id).bind(&q).bind(student_id).bind(staff_id).bind(&text).bind(now)
                    .fetch_one(&mut *c).await?.try_get("id")?);
                if !staff {
                    self.count(&mut tx, room, "notes").await?;
                }
                Change::Note {
                    note: Note {
                        id,
                        question: q,
                        text,
                        by: room.who.clone(),
                        at: now,
                    },
                }
            }
            Action::Focus { question: q } => {
                let q = q.map(|q| question(&q)).transpose()?;
                with_tx!(&mut tx, c => sqlx::query(
                    "UPDATE room_presence SET question = $1, seen_at = $2 WHERE conn = $3")
                    .bind(&q).bind(now).bind(&room.conn).execute(&mut *c).await?.rows_affected());
                Change::Focus {
                    conn: room.conn.clone(),
                    question: q,
                }
            }
            Action::Hand {
                question: q,
                raised,
            } => {
                let q = q.map(|q| question(&q)).transpose()?;
                let open: Option<i64> = with_tx!(&mut tx, c => sqlx::query(
                    "SELECT id FROM room_hands WHERE team_id = $1 AND lowered_at IS NULL ORDER BY id DESC LIMIT 1")
                    .bind(room.of.team_id).fetch_optional(&mut *c).await?
                    .map(|r| r.try_get("id")).transpose()?);
                let id = match (raised, open) {
                    (true, Some(id)) => id,
                    (true, None) => {
                        if staff {
                            return Err(watching());
                        }
                        let n: i64 = with_tx!(&mut tx, c => sqlx::query(
                            "SELECT COUNT(*) AS n FROM room_hands WHERE team_id = $1")
                            .bind(room.of.team_id).fetch_one(&mut *c).await?.try_get("n")?);
                        if n >= MAX_HANDS {
                            return Err(conflict(
                                "hand",
                                format!(
                                    "this team has raised {MAX_HANDS} hands, the most one assignment keeps"
                                ),
                            ));
                        }
                        with_tx!(&mut tx, c => sqlx::query(
                            "INSERT INTO room_hands (team_id, student_id, question, raised_at)
                             VALUES ($1, $2, $3, $4) RETURNING id")
                            .bind(room.of.team_id).bind(student_id).bind(&q).bind(now)
                            .fetch_one(&mut *c).await?.try_get("id")?)
                    }
                    (false, None) => {
                        tx.commit().await?;
                        return Ok(None);
                    }
                    (false, Some(id)) => {
                        with_tx!(&mut tx, c => sqlx::query(
                            "UPDATE room_hands SET lowered_at = $1, lowered_by = $2 WHERE id = $3")
                            .bind(now).bind(staff_id).bind(id).execute(&mut *c).await?.rows_affected());
                        id
                    }
                };
                let hand = self.hand_in(&mut tx, id).await?;
                Change::Hand { hand }
            }
        };
        let event = self
            .bump(&mut tx, &room.of, Some(room.who.clone()), change)
            .await?;
        tx.commit().await?;
        self.hub.published(event.clone());
        Ok(Some(event))
    }

    /// The assignment of a team the student is in (NotFound otherwise).
    pub(crate) async fn assignment_of_member(
        &self,
        s: &StudentSession,
        team_id: i64,
    ) -> Result<Assignment> {
        let assignment_id: Option<i64> = crate::db::with_pool!(&self.pool, p => sqlx::query(
            "SELECT assignment_id FROM team_members WHERE team_id = $1 AND student_id = $2")
            .bind(team_id).bind(s.student_id()).fetch_optional(p).await?
            .map(|r| r.try_get("assignment_id")).transpose()?);
        let id = assignment_id.ok_or(Error::NotFound { what: "team" })?;
        self.assignment_for_student(s, id)
            .await
            .map_err(|_| Error::NotFound { what: "team" })
    }

    /// The session is live and the student still in the team (or the staff member
    /// still of the class): one query per message.
    async fn still_in(&self, room: &Room) -> Result<()> {
        let now = now_ms();
        let (student, staff) = room.ids();
        let ok = match (student, staff) {
            (Some(student), _) => crate::db::with_pool!(&self.pool, p => sqlx::query(
                "SELECT 1 AS ok FROM team_members m
                 WHERE m.team_id = $1 AND m.student_id = $2
                   AND EXISTS (SELECT 1 FROM sessions s
                        WHERE s.token_hash = $3 AND s.student_id = $2 AND s.expires_at > $4)")
                .bind(room.of.team_id).bind(student).bind(room.token_hash.as_deref().unwrap_or(""))
                .bind(now).fetch_optional(p).await?.is_some()),
            (None, staff) => {
                let in_class = crate::db::with_pool!(&self.pool, p => sqlx::query(
                    "SELECT 1 AS ok FROM class_staff WHERE class_id = $1 AND staff_id = $2")
                    .bind(room.of.class_id).bind(staff).fetch_optional(p).await?.is_some());
                // A staff proof made by login (not read from a session) has no hash.
                let live = match &room.token_hash {
                    None => true,
                    Some(hash) => crate::db::with_pool!(&self.pool, p => sqlx::query(
                        "SELECT 1 AS ok FROM sessions WHERE token_hash = $1 AND staff_id = $2 AND expires_at > $3")
                        .bind(hash).bind(staff).bind(now).fetch_optional(p).await?.is_some()),
                };
                in_class && live
            }
        };
        if ok {
            Ok(())
        } else {
            Err(Error::Unauthenticated(
                "signed out, or no longer in this team: enter the room again",
            ))
        }
    }

    async fn ensure_room(&self, tx: &mut Tx, team_id: i64) -> Result<()> {
        with_tx!(tx, c => sqlx::query(
            "INSERT INTO rooms (team_id, version, params, view, updated_at) VALUES ($1, 0, '', '{}', $2)
             ON CONFLICT (team_id) DO NOTHING")
            .bind(team_id).bind(now_ms()).execute(&mut *c).await?.rows_affected());
        Ok(())
    }

    /// Increments the room's version and makes its event (on PostgreSQL, notified at
    /// commit). Call [`Hub::published`] after the commit.
    pub(crate) async fn bump(
        &self,
        tx: &mut Tx,
        of: &RoomOf,
        by: Option<Who>,
        change: Change,
    ) -> Result<Arc<RoomEvent>> {
        self.ensure_room(tx, of.team_id).await?;
        let now = now_ms();
        let version: i64 = with_tx!(tx, c => sqlx::query(
            "UPDATE rooms SET version = version + 1, updated_at = $1 WHERE team_id = $2 RETURNING version")
            .bind(now).bind(of.team_id).fetch_one(&mut *c).await?.try_get("version")?);
        let event = RoomEvent {
            assignment_id: of.assignment_id,
            team_id: of.team_id,
            version,
            at: now,
            by,
            change,
        };
        if let Tx::Postgres(t) = tx {
            let payload = serde_json::to_string(&event)
                .map_err(|e| Error::Internal(format!("room event as JSON: {e}")))?;
            // PostgreSQL's payload limit is 8000 bytes; every text an event carries is
            // bounded well below it (MAX_QUERY, MAX_NOTE, the answer length).
            sqlx::query("SELECT pg_notify($1, $2)")
                .bind(CHANNEL)
                .bind(&payload)
                .execute(&mut **t)
                .await?;
        }
        Ok(Arc::new(event))
    }

    async fn count(&self, tx: &mut Tx, room: &Room, kind: &str) -> Result<()> {
        let (Some(student), _) = room.ids() else {
            return Ok(());
        };
        with_tx!(tx, c => sqlx::query(
            "INSERT INTO room_activity (team_id, student_id, kind, count) VALUES ($1, $2, $3, 1)
             ON CONFLICT (team_id, student_id, kind) DO UPDATE SET count = room_activity.count + 1")
            .bind(room.of.team_id).bind(student).bind(kind).execute(&mut *c).await?.rows_affected());
        Ok(())
    }

    pub(crate) async fn hand_in(&self, tx: &mut Tx, id: i64) -> Result<Hand> {
        with_tx!(tx, c => {
            let r = sqlx::query(
                "SELECT h.id, h.student_id, s.name, h.question, h.raised_at, h.lowered_at
                 FROM room_hands h JOIN students s ON s.id = h.student_id WHERE h.id = $1")
                .bind(id).fetch_one(&mut *c).await?;
            Ok(Hand {
                id: r.try_get("id")?,
                by: Who { kind: "student".into(), id: r.try_get("student_id")?, name: r.try_get("name")? },
                question: r.try_get("question")?,
                raised_at: r.try_get("raised_at")?,
                lowered_at: r.try_get("lowered_at")?,
            })
        })
    }

    /// A team's notes, oldest first (the snapshot's and the report's).
    pub(crate) async fn notes_in(&self, tx: &mut Tx, team_id: i64) -> Result<Vec<Note>> {
        Ok(with_tx!(tx, c => {
            let rows = sqlx::query(
                "SELECT n.id, n.question, n.text, n.created_at, n.student_id, n.staff_id,
                        COALESCE(s.name, st.display_name) AS name
                 FROM room_notes n LEFT JOIN students s ON s.id = n.student_id
                 LEFT JOIN staff st ON st.id = n.staff_id
                 WHERE n.team_id = $1 ORDER BY n.id")
                .bind(team_id).fetch_all(&mut *c).await?;
            rows.iter().map(|r| Ok(Note {
                id: r.try_get("id")?,
                question: r.try_get("question")?,
                text: r.try_get("text")?,
                by: who_of!(r),
                at: r.try_get("created_at")?,
            })).collect::<Result<Vec<_>>>()?
        }))
    }

    /// Reads the state (call with the ordering lock held on SQLite).
    async fn snapshot_of(&self, room: &Room) -> Result<RoomSnapshot> {
        let team = self.team_by_id(room.of.team_id).await?;
        let roles = self.roles_of(&room.assignment, &team).await?;
        let team_id = room.of.team_id;
        let since = now_ms() - PRESENCE_TIMEOUT_MS;
        let mut tx = self.pool.begin_read().await?;
        let head = with_tx!(&mut tx, c => sqlx::query(
            "SELECT version, params, view FROM rooms WHERE team_id = $1")
            .bind(team_id).fetch_optional(&mut *c).await?
            .map(|r| -> Result<(i64, String, String)> {
                Ok((r.try_get("version")?, r.try_get("params")?, r.try_get("view")?))
            }).transpose()?);
        let (version, params, view) = head.unwrap_or((0, String::new(), "{}".into()));
        let view: View = serde_json::from_str(&view).unwrap_or_default();
        let drafts = with_tx!(&mut tx, c => {
            let rows = sqlx::query(
                "SELECT d.question, d.text, d.updated_at, d.student_id, CAST(NULL AS BIGINT) AS staff_id, s.name
                 FROM room_drafts d JOIN students s ON s.id = d.student_id
                 WHERE d.team_id = $1 ORDER BY d.question")
                .bind(team_id).fetch_all(&mut *c).await?;
            rows.iter().map(|r| Ok(Draft {
                question: r.try_get("question")?,
                text: r.try_get("text")?,
                by: who_of!(r),
                at: r.try_get("updated_at")?,
            })).collect::<Result<Vec<_>>>()?
        });
        let notes = self.notes_in(&mut tx, team_id).await?;
        let present = with_tx!(&mut tx, c => {
            let rows = sqlx::query(
                "SELECT p.conn, p.question, p.student_id, p.staff_id,
                        COALESCE(s.name, st.display_name) AS name
                 FROM room_presence p LEFT JOIN students s ON s.id = p.student_id
                 LEFT JOIN staff st ON st.id = p.staff_id
                 WHERE p.team_id = $1 AND p.seen_at >= $2 ORDER BY p.seen_at, p.conn")
                .bind(team_id).bind(since).fetch_all(&mut *c).await?;
            rows.iter().map(|r| Ok(Presence {
                conn: r.try_get("conn")?,
                who: who_of!(r),
                question: r.try_get("question")?,
            })).collect::<Result<Vec<_>>>()?
        });
        let hands = with_tx!(&mut tx, c => {
            let rows = sqlx::query(
                "SELECT h.id, h.student_id, CAST(NULL AS BIGINT) AS staff_id, s.name, h.question, h.raised_at, h.lowered_at
                 FROM room_hands h JOIN students s ON s.id = h.student_id
                 WHERE h.team_id = $1 AND h.lowered_at IS NULL ORDER BY h.id")
                .bind(team_id).fetch_all(&mut *c).await?;
            rows.iter().map(|r| Ok(Hand {
                id: r.try_get("id")?,
                by: who_of!(r),
                question: r.try_get("question")?,
                raised_at: r.try_get("raised_at")?,
                lowered_at: r.try_get("lowered_at")?,
            })).collect::<Result<Vec<_>>>()?
        });
        let counts: Vec<(i64, String, i64)> = with_tx!(&mut tx, c => {
            let rows = sqlx::query(
                "SELECT student_id, kind, count FROM room_activity WHERE team_id = $1")
                .bind(team_id).fetch_all(&mut *c).await?;
            rows.iter().map(|r| Ok((r.try_get("student_id")?, r.try_get("kind")?, r.try_get("count")?)))
                .collect::<Result<Vec<_>>>()?
        });
        tx.commit().await?;
        let participation = team
            .members
            .iter()
            .map(|m| {
                let of = |k: &str| {
                    counts
                        .iter()
                        .find(|(s, kind, _)| *s == m.student_id && kind == k)
                        .map_or(0, |c| c.2)
                };
                Participation {
                    student_id: m.student_id,
                    runs: of("runs"),
                    drafts: of("drafts"),
                    notes: of("notes"),
                }
            })
            .collect();
        let messages = self
            .messages_of(room.of.assignment_id, Some(team_id))
            .await?;
        Ok(RoomSnapshot {
            messages,
            team_id,
            assignment_id: room.of.assignment_id,
            version,
            params,
            view,
            drafts,
            notes,
            present,
            roles,
            hands,
            participation,
        })
    }
}

impl Room {
    /// (student id, staff id): one of them.
    fn ids(&self) -> (Option<i64>, Option<i64>) {
        if self.is_staff() {
            (None, Some(self.who.id))
        } else {
            (Some(self.who.id), None)
        }
    }
}
