//! The instructor's live view of an assignment: every team's room at once (issue 22).
//!
//! [`Classroom::live_view`] gives the class's staff a [`LiveView`] — per team its
//! members and roles, who is in the room and on which question, each question's state,
//! raised hands, and what each member did — and the events of every room of the
//! assignment after it ([`AssignmentEvents`]), from which the page keeps it current.
//!
//! **A question's state** for a team ([`QuestionState`]), from its stored attempts and
//! drafts:
//! - `correct`: an attempt was right;
//! - `stuck`: [`STUCK_AFTER_WRONG`] or more wrong attempts without a right one, or every
//!   attempt used (the page also calls a `working` question stuck when nothing happened
//!   on it for [`STUCK_AFTER_MS`]);
//! - `answered`: a free-text answer handed in (it awaits the staff's mark);
//! - `working`: a draft, a note or a wrong attempt, and not stuck;
//! - `not_started`: nothing yet.
//!
//! The staff act on what they see through [`Classroom::lower_hand`] and
//! [`Classroom::send_message`] (to one team, or to every team of the assignment); both
//! reach the rooms as events.

use crate::db::with_pool;
use crate::error::{Error, Result, conflict};
use crate::roles::TeamRoles;
use crate::room::{Change, Hand, MAX_MESSAGE, Message, Presence, RoomOf, Who};
use crate::{Classroom, Member, Staff, now_ms};
use serde::Serialize;
use sqlx::Row;
use std::collections::BTreeMap;
use std::sync::Arc;
use tokio::sync::broadcast;

/// Wrong attempts after which a question counts as stuck.
pub const STUCK_AFTER_WRONG: u32 = 2;
/// No change on a question that is being worked on for this long: stuck.
pub const STUCK_AFTER_MS: i64 = 10 * 60_000;

/// The state of one question for one team.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum State {
    /// Nothing yet.
    NotStarted,
    /// A draft, a note or a wrong attempt.
    Working,
    /// A free-text answer handed in.
    Answered,
    /// Right.
    Correct,
    /// Repeated wrong attempts, or none left.
    Stuck,
}

/// One question of one team.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuestionState {
    /// The state.
    pub state: State,
    /// Attempts that counted.
    pub attempts: u32,
    /// Of those, wrong ones.
    pub wrong: u32,
    /// The last draft, note or attempt on it, Unix ms.
    pub last_at: Option<i64>,
}

/// What one member did.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct MemberWork {
    /// The student.
    pub student_id: i64,
    /// Their name.
    pub name: String,
    /// Parameter changes the others followed.
    pub runs: i64,
    /// Drafts typed.
    pub drafts: i64,
    /// Notes written.
    pub notes: i64,
    /// Answers handed in.
    pub submissions: i64,
}

/// One team in the live view.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveTeam {
    /// The team (its room).
    pub team_id: i64,
    /// Its name.
    pub name: String,
    /// Its members.
    pub members: Vec<Member>,
    /// Their roles.
    pub roles: TeamRoles,
    /// Who is in the room.
    pub present: Vec<Presence>,
    /// Per question id.
    pub questions: BTreeMap<String, QuestionState>,
    /// Raised hands not yet lowered.
    pub hands: Vec<Hand>,
    /// Per member.
    pub work: Vec<MemberWork>,
    /// The room's version (events after it change this team).
    pub version: i64,
}

/// The whole assignment, live.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LiveView {
    /// The assignment.
    pub assignment_id: i64,
    /// The question ids, in the worksheet's order.
    pub questions: Vec<String>,
    /// The assignment's roles (none: no roles).
    pub roles: Option<crate::Roles>,
    /// [`STUCK_AFTER_WRONG`].
    pub stuck_after_wrong: u32,
    /// [`STUCK_AFTER_MS`].
    pub stuck_after_ms: i64,
    /// Every team.
    pub teams: Vec<LiveTeam>,
    /// The staff's messages so far.
    pub messages: Vec<Message>,
}

/// Every room event of one assignment (the staff's live view).
#[derive(Debug)]
pub struct AssignmentEvents {
    rx: broadcast::Receiver<Arc<crate::RoomEvent>>,
}

impl AssignmentEvents {
    /// The next event of any team of the assignment ([`Change::Resync`]: take the view
    /// again); `None` once the classroom is closed.
    pub async fn recv(&mut self) -> Option<Arc<crate::RoomEvent>> {
        match self.rx.recv().await {
            Ok(e) => Some(e),
            Err(broadcast::error::RecvError::Lagged(_)) => Some(Arc::new(crate::RoomEvent {
                assignment_id: 0,
                team_id: 0,
                version: 0,
                at: now_ms(),
                by: None,
                change: Change::Resync,
            })),
            Err(broadcast::error::RecvError::Closed) => None,
        }
    }
}

impl Classroom {
    /// The live view of an assignment, for the staff of its class, with the events
    /// after it.
    pub async fn live_view(
        &self,
        staff: &Staff,
        assignment_id: i64,
    ) -> Result<(LiveView, AssignmentEvents)> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let events = {
            let _order = self.hub.order().await;
            AssignmentEvents {
                rx: self.hub.subscribe(a.id),
            }
        };
        let ws = self.worksheet_of(&a).await?;
        let questions: Vec<String> = ws.questions.iter().map(|q| q.id.clone()).collect();
        let text_questions: Vec<&str> = ws
            .questions
            .iter()
            .filter(|q| matches!(q.kind, dynlab_worksheet::QuestionKind::Text { .. }))
            .map(|q| q.id.as_str())
            .collect();
        let max_attempts: BTreeMap<&str, u32> = ws
            .questions
            .iter()
            .map(|q| (q.id.as_str(), q.attempts))
            .collect();
        let teams = self.teams_of_assignment(a.id).await?;
        let submissions = self.submissions_of_assignment(a.id).await?;
        let since = now_ms() - crate::room::PRESENCE_TIMEOUT_MS;
        // Drafts and notes: (team, question) → latest time.
        let mut touched: BTreeMap<(i64, String), i64> = BTreeMap::new();
        let rows: Vec<(i64, String, i64)> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT d.team_id, d.question, d.updated_at AS at FROM room_drafts d
                 JOIN teams t ON t.id = d.team_id WHERE t.assignment_id = $1 AND d.text <> ''
                 UNION ALL
                 SELECT n.team_id, n.question, n.created_at AS at FROM room_notes n
                 JOIN teams t ON t.id = n.team_id WHERE t.assignment_id = $1")
                .bind(a.id).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("team_id")?, r.try_get("question")?, r.try_get("at")?)))
                .collect::<Result<Vec<_>>>()?
        });
        for (t, q, at) in rows {
            let e = touched.entry((t, q)).or_insert(at);
            *e = (*e).max(at);
        }
        let present: Vec<(i64, Presence)> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT p.team_id, p.conn, p.question, p.student_id, p.staff_id,
                        COALESCE(s.name, st.display_name) AS name
                 FROM room_presence p JOIN teams t ON t.id = p.team_id
                 LEFT JOIN students s ON s.id = p.student_id
                 LEFT JOIN staff st ON st.id = p.staff_id
                 WHERE t.assignment_id = $1 AND p.seen_at >= $2 ORDER BY p.seen_at, p.conn")
                .bind(a.id).bind(since).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("team_id")?, Presence {
                conn: r.try_get("conn")?,
                who: crate::room::who_of!(r),
                question: r.try_get("question")?,
            }))).collect::<Result<Vec<_>>>()?
        });
        let hands: Vec<(i64, Hand)> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT h.team_id, h.id, h.student_id, CAST(NULL AS BIGINT) AS staff_id, s.name,
                        h.question, h.raised_at, h.lowered_at
                 FROM room_hands h JOIN teams t ON t.id = h.team_id JOIN students s ON s.id = h.student_id
                 WHERE t.assignment_id = $1 AND h.lowered_at IS NULL ORDER BY h.raised_at")
                .bind(a.id).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("team_id")?, Hand {
                id: r.try_get("id")?,
                by: crate::room::who_of!(r),
                question: r.try_get("question")?,
                raised_at: r.try_get("raised_at")?,
                lowered_at: r.try_get("lowered_at")?,
            }))).collect::<Result<Vec<_>>>()?
        });
        let counts: Vec<(i64, i64, String, i64)> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT r.team_id, r.student_id, r.kind, r.count FROM room_activity r
                 JOIN teams t ON t.id = r.team_id WHERE t.assignment_id = $1")
                .bind(a.id).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("team_id")?, r.try_get("student_id")?, r.try_get("kind")?, r.try_get("count")?)))
                .collect::<Result<Vec<_>>>()?
        });
        let versions: BTreeMap<i64, i64> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT r.team_id, r.version FROM rooms r JOIN teams t ON t.id = r.team_id
                 WHERE t.assignment_id = $1")
                .bind(a.id).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("team_id")?, r.try_get("version")?)))
                .collect::<Result<BTreeMap<_, _>>>()?
        });

        let mut live = Vec::new();
        for team in teams {
            let mut qs = BTreeMap::new();
            for q in &questions {
                let subs: Vec<_> = submissions
                    .iter()
                    .filter(|s| s.team_id == team.id && &s.question == q)
                    .collect();
                let attempts = subs.iter().filter(|s| s.counted).count() as u32;
                let correct = subs.iter().any(|s| s.status == "correct");
                let wrong = subs
                    .iter()
                    .filter(|s| s.counted && s.status != "correct")
                    .count() as u32;
                let answered = subs.iter().any(|s| s.status == "recorded");
                let last_sub = subs.iter().map(|s| s.created_at).max();
                let last_room = touched.get(&(team.id, q.clone())).copied();
                let last_at = last_sub.max(last_room);
                let out_of_attempts = max_attempts.get(q.as_str()).is_some_and(|&n| attempts >= n);
                let state = if correct {
                    State::Correct
                } else if text_questions.contains(&q.as_str()) && answered {
                    State::Answered
                } else if wrong >= STUCK_AFTER_WRONG || (out_of_attempts && attempts > 0) {
                    State::Stuck
                } else if last_at.is_some() {
                    State::Working
                } else {
                    State::NotStarted
                };
                qs.insert(
                    q.clone(),
                    QuestionState {
                        state,
                        attempts,
                        wrong,
                        last_at,
                    },
                );
            }
            let a_ref = &a;
            let roles = self.roles_of(a_ref, &team).await?;
            let work = team
                .members
                .iter()
                .map(|m| {
                    let of = |k: &str| {
                        counts
                            .iter()
                            .find(|c| c.0 == team.id && c.1 == m.student_id && c.2 == k)
                            .map_or(0, |c| c.3)
                    };
                    MemberWork {
                        student_id: m.student_id,
                        name: m.name.clone(),
                        runs: of("runs"),
                        drafts: of("drafts"),
                        notes: of("notes"),
                        submissions: submissions
                            .iter()
                            .filter(|s| s.team_id == team.id && s.student_id == m.student_id)
                            .count() as i64,
                    }
                })
                .collect();
            live.push(LiveTeam {
                team_id: team.id,
                name: team.name.clone(),
                members: team.members.clone(),
                roles,
                present: present
                    .iter()
                    .filter(|(t, _)| *t == team.id)
                    .map(|(_, p)| p.clone())
                    .collect(),
                questions: qs,
                hands: hands
                    .iter()
                    .filter(|(t, _)| *t == team.id)
                    .map(|(_, h)| h.clone())
                    .collect(),
                work,
                version: versions.get(&team.id).copied().unwrap_or(0),
            });
        }
        let messages = self.messages_of(a.id, None).await?;
        Ok((
            LiveView {
                assignment_id: a.id,
                roles: a.roles.clone(),
                questions,
                stuck_after_wrong: STUCK_AFTER_WRONG,
                stuck_after_ms: STUCK_AFTER_MS,
                teams: live,
                messages,
            },
            events,
        ))
    }

    /// Lowers a team's raised hand (the staff answered it); the room hears of it.
    pub async fn lower_hand(&self, staff: &Staff, team_id: i64) -> Result<Option<Hand>> {
        let (a, _) = self.team_for_staff(staff, team_id).await?;
        let now = now_ms();
        let _order = self.hub.order().await;
        let mut tx = self.pool.begin().await?;
        let open: Option<i64> = crate::db::with_tx!(&mut tx, c => sqlx::query(
            "SELECT id FROM room_hands WHERE team_id = $1 AND lowered_at IS NULL ORDER BY id DESC LIMIT 1")
            .bind(team_id).fetch_optional(&mut *c).await?.map(|r| r.try_get("id")).transpose()?);
        let Some(id) = open else {
            tx.commit().await?;
            return Ok(None);
        };
        crate::db::with_tx!(&mut tx, c => sqlx::query(
            "UPDATE room_hands SET lowered_at = $1, lowered_by = $2 WHERE team_id = $3 AND lowered_at IS NULL")
            .bind(now).bind(staff.id()).bind(team_id).execute(&mut *c).await?.rows_affected());
        let hand = self.hand_in(&mut tx, id).await?;
        let event = self
            .bump(
                &mut tx,
                &RoomOf::of_team(&a, team_id),
                Some(Who::staff(staff)),
                Change::Hand { hand: hand.clone() },
            )
            .await?;
        tx.commit().await?;
        self.hub.published(event);
        Ok(Some(hand))
    }

    /// Sends a message (a hint, an announcement) to one team of an assignment, or to
    /// all of its teams (`team_id` none): stored once, heard in every room it goes to.
    pub async fn send_message(
        &self,
        staff: &Staff,
        assignment_id: i64,
        team_id: Option<i64>,
        text: &str,
    ) -> Result<Message> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let text = crate::room::check_body("text", text, MAX_MESSAGE, false)?;
        let rooms: Vec<i64> = match team_id {
            Some(t) => {
                let (ta, _) = self.team_for_staff(staff, t).await?;
                if ta.id != a.id {
                    return Err(Error::NotFound { what: "team" });
                }
                vec![t]
            }
            None => self
                .teams_of_assignment(a.id)
                .await?
                .iter()
                .map(|t| t.id)
                .collect(),
        };
        let n: i64 = with_pool!(&self.pool, p => sqlx::query(
            "SELECT COUNT(*) AS n FROM room_messages WHERE assignment_id = $1")
            .bind(a.id).fetch_one(p).await?.try_get("n")?);
        if n >= crate::room::MAX_MESSAGES {
            return Err(conflict(
                "message",
                format!(
                    "this assignment has {} messages, the most it keeps",
                    crate::room::MAX_MESSAGES
                ),
            ));
        }
        let now = now_ms();
        let _order = self.hub.order().await;
        let mut tx = self.pool.begin().await?;
        let id: i64 = crate::db::with_tx!(&mut tx, c => sqlx::query(
            "INSERT INTO room_messages (assignment_id, team_id, staff_id, text, created_at)
             VALUES ($1, $2, $3, $4, $5) RETURNING id")
            .bind(a.id).bind(team_id).bind(staff.id()).bind(&text).bind(now)
            .fetch_one(&mut *c).await?.try_get("id")?);
        let message = Message {
            id,
            team_id,
            by: Who::staff(staff),
            text,
            at: now,
        };
        let mut events = Vec::new();
        for t in rooms {
            events.push(
                self.bump(
                    &mut tx,
                    &RoomOf::of_team(&a, t),
                    Some(Who::staff(staff)),
                    Change::Message {
                        message: message.clone(),
                    },
                )
                .await?,
            );
        }
        tx.commit().await?;
        for e in events {
            self.hub.published(e);
        }
        Ok(message)
    }

    /// The messages of an assignment: to `team` and to everyone (all, for none).
    pub(crate) async fn messages_of(
        &self,
        assignment_id: i64,
        team: Option<i64>,
    ) -> Result<Vec<Message>> {
        with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT m.id, m.team_id, m.staff_id, CAST(NULL AS BIGINT) AS student_id,
                        st.display_name AS name, m.text, m.created_at
                 FROM room_messages m JOIN staff st ON st.id = m.staff_id
                 WHERE m.assignment_id = $1 AND ($2 = 0 OR m.team_id IS NULL OR m.team_id = $2)
                 ORDER BY m.id")
                .bind(assignment_id).bind(team.unwrap_or(0)).fetch_all(p).await?;
            rows.iter().map(|r| Ok(Message {
                id: r.try_get("id")?,
                team_id: r.try_get("team_id")?,
                by: crate::room::who_of!(r),
                text: r.try_get("text")?,
                at: r.try_get("created_at")?,
            })).collect::<Result<Vec<_>>>()
        })
    }
}
