//! One JSON file per class: backups, and moving a class from SQLite to PostgreSQL.
//!
//! The file holds the class's rows as they are stored (ids, times in Unix ms, the
//! assignments' worksheet texts, every attempt with its verdict, every mark of a
//! free-text answer with its history), and the staff who teach it by user name, with
//! their argon2 hashes so they can sign in after a move (keep the file as private as the
//! database); a mark names its marker by user name too. Sessions, setup tokens and
//! rate-limit counts are not exported: after an import everyone signs in again.
//!
//! Version 2 added the marks, version 3 the team rooms (the assignments' roles, the
//! staff's roles of teams with their history, drafts, notes, raised hands, messages and
//! the per-member counts); files of versions 1 and 2 still import. A room's shared view
//! (parameters, overlays) and who is present are not kept: they start afresh.
//!
//! [`Classroom::import_class`] loads a file into a database with no class yet (either
//! backend), in one transaction, keeping every id, so the export of the imported class
//! equals the file (a test goes SQLite → JSON → PostgreSQL → JSON). Staff accounts whose
//! user name exists already are reused.

use crate::db::{Pool, with_pool, with_tx};
use crate::error::{Error, Result, invalid};
use crate::{Classroom, Operator, Staff};
use serde::{Deserialize, Serialize};
use sqlx::Row;

/// The `format` field of an export.
pub const EXPORT_FORMAT: &str = "dynlab-class";
/// The `version` field of an export (2: with the marks of free-text answers; 3: with the
/// team rooms). Files of versions 1 to this one import.
pub const EXPORT_VERSION: u32 = 3;

/// A class, exported.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ClassExport {
    /// Always [`EXPORT_FORMAT`].
    pub format: String,
    /// [`EXPORT_VERSION`].
    pub version: u32,
    /// The class.
    pub class: ClassRow,
    /// Its staff.
    pub staff: Vec<StaffRow>,
    /// Its students.
    pub students: Vec<StudentRow>,
    /// Its assignments.
    pub assignments: Vec<AssignmentRow>,
    /// Their teams.
    pub teams: Vec<TeamRow>,
    /// Team memberships.
    pub members: Vec<MemberRow>,
    /// Every attempt.
    pub submissions: Vec<SubmissionRow>,
    /// Every mark of a free-text answer, history included (absent in version 1).
    #[serde(default)]
    pub marks: Vec<MarkRow>,
    /// The team rooms' stored state (absent before version 3).
    #[serde(default)]
    pub rooms: RoomRows,
}

/// The team rooms' rows (version 3); staff named by user name.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct RoomRows {
    pub team_roles: Vec<TeamRolesRow>,
    pub drafts: Vec<DraftRow>,
    pub notes: Vec<NoteRow>,
    pub hands: Vec<HandRow>,
    pub messages: Vec<MessageRow>,
    pub activity: Vec<ActivityRow>,
}
/// Roles the staff gave a team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct TeamRolesRow {
    pub id: i64,
    pub team_id: i64,
    pub roles: String,
    pub staff_username: String,
    pub created_at: i64,
}
/// A question's draft.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct DraftRow {
    pub team_id: i64,
    pub question: String,
    pub text: String,
    pub student_id: i64,
    pub updated_at: i64,
}
/// A note (a student's, or a staff member's by user name).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct NoteRow {
    pub id: i64,
    pub team_id: i64,
    pub question: String,
    pub student_id: Option<i64>,
    pub staff_username: Option<String>,
    pub text: String,
    pub created_at: i64,
}
/// A raised hand.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct HandRow {
    pub id: i64,
    pub team_id: i64,
    pub student_id: i64,
    pub question: Option<String>,
    pub raised_at: i64,
    pub lowered_at: Option<i64>,
    pub lowered_by_username: Option<String>,
}
/// A staff message.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MessageRow {
    pub id: i64,
    pub assignment_id: i64,
    pub team_id: Option<i64>,
    pub staff_username: String,
    pub text: String,
    pub created_at: i64,
}
/// A member's count of one kind of room action.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct ActivityRow {
    pub team_id: i64,
    pub student_id: i64,
    pub kind: String,
    pub count: i64,
}

/// Row types of the export: the tables' columns.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct ClassRow {
    pub id: i64,
    pub name: String,
    pub join_code: String,
    pub created_at: i64,
}
/// A staff member of the class.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StaffRow {
    pub username: String,
    pub display_name: String,
    pub password_hash: String,
    pub is_admin: bool,
    pub role: String,
    pub created_at: i64,
}
/// A student.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct StudentRow {
    pub id: i64,
    pub name: String,
    pub student_number: Option<String>,
    pub rejoin_hash: String,
    pub created_at: i64,
}
/// An assignment.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct AssignmentRow {
    pub id: i64,
    pub title: String,
    pub worksheet_id: String,
    pub worksheet_toml: String,
    pub opens_at: i64,
    pub closes_at: i64,
    pub team_size: i64,
    pub max_attempts: Option<i64>,
    pub created_at: i64,
    /// The roles as stored (JSON), none before version 3.
    #[serde(default)]
    pub roles: Option<String>,
}
/// A team.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct TeamRow {
    pub id: i64,
    pub assignment_id: i64,
    pub name: String,
    pub code: String,
    pub seed: i64,
    pub last_submit_at: Option<i64>,
    pub created_at: i64,
}
/// A membership.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MemberRow {
    pub team_id: i64,
    pub student_id: i64,
    pub assignment_id: i64,
}
/// An attempt.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct SubmissionRow {
    pub id: i64,
    pub assignment_id: i64,
    pub team_id: i64,
    pub student_id: i64,
    pub question: String,
    pub answer: String,
    pub status: String,
    pub counted: bool,
    pub points: f64,
    pub value_si: Option<f64>,
    pub diagnosis: Option<String>,
    pub verdict: String,
    pub created_at: i64,
}

/// A mark of a free-text answer; the marker by user name (staff ids are not kept).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct MarkRow {
    pub id: i64,
    pub submission_id: i64,
    pub staff_username: String,
    pub points: f64,
    pub comment: Option<String>,
    pub created_at: i64,
}

/// A class as the operator lists it (`dynlab class list`).
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct ClassSummary {
    /// Its id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// The code students join with.
    pub join_code: String,
    /// When it was created, Unix ms.
    pub created_at: i64,
    /// Its students.
    pub students: i64,
    /// Its assignments.
    pub assignments: i64,
    /// The user names of its instructors.
    pub instructors: Vec<String>,
}

/// `rows!(pool, SQL, bind, Row { field, … })`: the query's rows into the struct, each
/// field read from the column of the same name; expanded once per backend.
macro_rules! rows {
    ($pool:expr, $sql:expr, $bind:expr, $ty:ident { $($f:ident),* $(,)? }) => {
        $crate::db::with_pool!($pool, p => {
            let rows = sqlx::query($sql).bind($bind).fetch_all(p).await?;
            rows.iter()
                .map(|r| Ok($ty { $($f: r.try_get(stringify!($f))?),* }))
                .collect::<Result<Vec<$ty>>>()?
        })
    };
}

impl Classroom {
    /// Exports a class the caller is an instructor of (not a TA: the file holds the
    /// staff's password hashes).
    pub async fn export_class(&self, staff: &Staff, class_id: i64) -> Result<ClassExport> {
        self.instructor_of(staff, class_id).await?;
        self.export(class_id).await
    }

    /// Exports any class (the command line, which holds the database itself).
    pub async fn export_class_operator(&self, _: Operator, class_id: i64) -> Result<ClassExport> {
        self.export(class_id).await
    }

    async fn export(&self, id: i64) -> Result<ClassExport> {
        let pool = &self.pool;
        let class = rows!(
            pool,
            "SELECT id, name, join_code, created_at FROM classes WHERE id = $1",
            id,
            ClassRow {
                id,
                name,
                join_code,
                created_at
            }
        )
        .pop()
        .ok_or(Error::NotFound { what: "class" })?;
        let staff = rows!(
            pool,
            "SELECT st.username, st.display_name, st.password_hash, st.is_admin,
                cs.role, st.created_at FROM staff st JOIN class_staff cs ON cs.staff_id = st.id
             WHERE cs.class_id = $1 ORDER BY st.username",
            id,
            StaffRow {
                username,
                display_name,
                password_hash,
                is_admin,
                role,
                created_at
            }
        );
        let students = rows!(
            pool,
            "SELECT id, name, student_number, rejoin_hash, created_at
             FROM students WHERE class_id = $1 ORDER BY id",
            id,
            StudentRow {
                id,
                name,
                student_number,
                rejoin_hash,
                created_at
            }
        );
        let assignments = rows!(
            pool,
            "SELECT id, title, worksheet_id, worksheet_toml, opens_at,
                closes_at, team_size, max_attempts, created_at, roles
             FROM assignments WHERE class_id = $1 ORDER BY id",
            id,
            AssignmentRow {
                id,
                title,
                worksheet_id,
                worksheet_toml,
                opens_at,
                closes_at,
                team_size,
                max_attempts,
                created_at,
                roles
            }
        );
        let teams = rows!(
            pool,
            "SELECT t.id, t.assignment_id, t.name, t.code, t.seed,
                t.last_submit_at, t.created_at
             FROM teams t JOIN assignments a ON a.id = t.assignment_id
             WHERE a.class_id = $1 ORDER BY t.id",
            id,
            TeamRow {
                id,
                assignment_id,
                name,
                code,
                seed,
                last_submit_at,
                created_at
            }
        );
        let members = rows!(
            pool,
            "SELECT m.team_id, m.student_id, m.assignment_id
             FROM team_members m JOIN assignments a ON a.id = m.assignment_id
             WHERE a.class_id = $1 ORDER BY m.team_id, m.student_id",
            id,
            MemberRow {
                team_id,
                student_id,
                assignment_id
            }
        );
        let submissions = rows!(
            pool,
            "SELECT x.id, x.assignment_id, x.team_id, x.student_id,
                x.question, x.answer, x.status, x.counted, x.points, x.value_si, x.diagnosis,
                x.verdict, x.created_at
             FROM submissions x JOIN assignments a ON a.id = x.assignment_id
             WHERE a.class_id = $1 ORDER BY x.id",
            id,
            SubmissionRow {
                id,
                assignment_id,
                team_id,
                student_id,
                question,
                answer,
                status,
                counted,
                points,
                value_si,
                diagnosis,
                verdict,
                created_at
            }
        );
        let marks = rows!(
            pool,
            "SELECT mk.id, mk.submission_id, st.username AS staff_username, mk.points,
                mk.comment, mk.created_at
             FROM marks mk JOIN submissions x ON x.id = mk.submission_id
             JOIN assignments a ON a.id = x.assignment_id
             JOIN staff st ON st.id = mk.staff_id
             WHERE a.class_id = $1 ORDER BY mk.id",
            id,
            MarkRow {
                id,
                submission_id,
                staff_username,
                points,
                comment,
                created_at
            }
        );
        const OF_CLASS: &str = "JOIN teams t ON t.id = x.team_id JOIN assignments a ON a.id = t.assignment_id WHERE a.class_id = $1";
        let rooms = RoomRows {
            team_roles: rows!(pool, sqlx::AssertSqlSafe(format!(
                "SELECT x.id, x.team_id, x.roles, st.username AS staff_username, x.created_at
                 FROM team_roles x JOIN staff st ON st.id = x.staff_id {OF_CLASS} ORDER BY x.id")),
                id, TeamRolesRow { id, team_id, roles, staff_username, created_at }),
            drafts: rows!(pool, sqlx::AssertSqlSafe(format!(
                "SELECT x.team_id, x.question, x.text, x.student_id, x.updated_at
                 FROM room_drafts x {OF_CLASS} ORDER BY x.team_id, x.question")),
                id, DraftRow { team_id, question, text, student_id, updated_at }),
            notes: rows!(pool, sqlx::AssertSqlSafe(format!(
                "SELECT x.id, x.team_id, x.question, x.student_id, st.username AS staff_username,
                    x.text, x.created_at
                 FROM room_notes x LEFT JOIN staff st ON st.id = x.staff_id {OF_CLASS} ORDER BY x.id")),
                id, NoteRow { id, team_id, question, student_id, staff_username, text, created_at }),
            hands: rows!(pool, sqlx::AssertSqlSafe(format!(
                "SELECT x.id, x.team_id, x.student_id, x.question, x.raised_at, x.lowered_at,
                    st.username AS lowered_by_username
                 FROM room_hands x LEFT JOIN staff st ON st.id = x.lowered_by {OF_CLASS} ORDER BY x.id")),
                id, HandRow { id, team_id, student_id, question, raised_at, lowered_at, lowered_by_username }),
            messages: rows!(pool,
                "SELECT x.id, x.assignment_id, x.team_id, st.username AS staff_username, x.text, x.created_at
                 FROM room_messages x JOIN staff st ON st.id = x.staff_id
                 JOIN assignments a ON a.id = x.assignment_id WHERE a.class_id = $1 ORDER BY x.id",
                id, MessageRow { id, assignment_id, team_id, staff_username, text, created_at }),
            activity: rows!(pool, sqlx::AssertSqlSafe(format!(
                "SELECT x.team_id, x.student_id, x.kind, x.count
                 FROM room_activity x {OF_CLASS} ORDER BY x.team_id, x.student_id, x.kind")),
                id, ActivityRow { team_id, student_id, kind, count }),
        };
        Ok(ClassExport {
            rooms,
            format: EXPORT_FORMAT.into(),
            version: EXPORT_VERSION,
            class,
            staff,
            students,
            assignments,
            teams,
            members,
            submissions,
            marks,
        })
    }

    /// Every class in the database, by id, with its size and its instructors (the
    /// command line's `dynlab class list`).
    pub async fn list_classes(&self, _: Operator) -> Result<Vec<ClassSummary>> {
        let mut classes: Vec<ClassSummary> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT c.id, c.name, c.join_code, c.created_at,
                    (SELECT COUNT(*) FROM students s WHERE s.class_id = c.id) AS students,
                    (SELECT COUNT(*) FROM assignments a WHERE a.class_id = c.id) AS assignments
                 FROM classes c ORDER BY c.id")
                .fetch_all(p).await?;
            rows.iter().map(|r| Ok(ClassSummary {
                id: r.try_get("id")?, name: r.try_get("name")?, join_code: r.try_get("join_code")?,
                created_at: r.try_get("created_at")?, students: r.try_get("students")?,
                assignments: r.try_get("assignments")?, instructors: Vec::new(),
            })).collect::<Result<Vec<_>>>()?
        });
        let instructors: Vec<(i64, String)> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT cs.class_id, st.username FROM class_staff cs
                 JOIN staff st ON st.id = cs.staff_id
                 WHERE cs.role = 'instructor' ORDER BY st.username")
                .fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("class_id")?, r.try_get("username")?)))
                .collect::<Result<Vec<_>>>()?
        });
        for (class_id, username) in instructors {
            if let Some(c) = classes.iter_mut().find(|c| c.id == class_id) {
                c.instructors.push(username);
            }
        }
        Ok(classes)
    }

    /// Exports as pretty JSON text.
    pub async fn export_json(&self, op: Operator, class_id: i64) -> Result<String> {
        let e = self.export_class_operator(op, class_id).await?;
        serde_json::to_string_pretty(&e).map_err(|e| Error::Internal(format!("json: {e}")))
    }

    /// Imports an exported class (JSON text) into this database, which must hold no
    /// class yet; returns the class id (the file's). One transaction: all or nothing.
    pub async fn import_class(&self, _: Operator, json: &str) -> Result<i64> {
        let e: ClassExport =
            serde_json::from_str(json).map_err(|e| invalid("json", e.to_string()))?;
        if e.format != EXPORT_FORMAT || !(1..=EXPORT_VERSION).contains(&e.version) {
            return Err(invalid(
                "format",
                format!(
                    "expected {EXPORT_FORMAT} version 1 to {EXPORT_VERSION}, got {} version {}",
                    e.format, e.version
                ),
            ));
        }
        let mut tx = self.pool.begin().await?;
        let classes: i64 = with_tx!(&mut tx, c => sqlx::query("SELECT COUNT(*) AS n FROM classes")
            .fetch_one(c).await?.try_get("n")?);
        if classes > 0 {
            return Err(invalid(
                "database",
                "imports go into a database with no class yet",
            ));
        }
        let k = &e.class;
        with_tx!(&mut tx, c => sqlx::query(
            "INSERT INTO classes (id, name, join_code, created_at) VALUES ($1, $2, $3, $4)")
            .bind(k.id).bind(&k.name).bind(&k.join_code).bind(k.created_at).execute(c).await?.rows_affected());
        // The file's staff by user name: marks name their marker so.
        let mut staff_ids: Vec<(&str, i64)> = Vec::new();
        for s in &e.staff {
            crate::class::ClassRole::parse(&s.role)?;
            let existing: Option<i64> = with_tx!(&mut tx, c => sqlx::query(
                "SELECT id FROM staff WHERE username = $1")
                .bind(&s.username).fetch_optional(c).await?.map(|r| r.try_get("id")).transpose()?);
            let id = match existing {
                Some(id) => id,
                None => with_tx!(&mut tx, c => sqlx::query(
                    "INSERT INTO staff (username, display_name, password_hash, is_admin, created_at)
                     VALUES ($1, $2, $3, $4, $5) RETURNING id")
                    .bind(&s.username).bind(&s.display_name).bind(&s.password_hash)
                    .bind(s.is_admin).bind(s.created_at).fetch_one(c).await?.try_get::<i64, _>("id")?),
            };
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO class_staff (class_id, staff_id, role) VALUES ($1, $2, $3)")
                .bind(k.id).bind(id).bind(&s.role).execute(c).await?.rows_affected());
            staff_ids.push((&s.username, id));
        }
        for s in &e.students {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO students (id, class_id, name, student_number, rejoin_hash, created_at)
                 VALUES ($1, $2, $3, $4, $5, $6)")
                .bind(s.id).bind(k.id).bind(&s.name).bind(&s.student_number)
                .bind(&s.rejoin_hash).bind(s.created_at).execute(c).await?.rows_affected());
        }
        for a in &e.assignments {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO assignments (id, class_id, title, worksheet_id, worksheet_toml,
                     opens_at, closes_at, team_size, max_attempts, created_at, roles)
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11)")
                .bind(a.id).bind(k.id).bind(&a.title).bind(&a.worksheet_id).bind(&a.worksheet_toml)
                .bind(a.opens_at).bind(a.closes_at).bind(a.team_size).bind(a.max_attempts)
                .bind(a.created_at).bind(&a.roles).execute(c).await?.rows_affected());
        }
        for t in &e.teams {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO teams (id, assignment_id, name, code, seed, last_submit_at, created_at)
                 VALUES ($1, $2, $3, $4, $5, $6, $7)")
                .bind(t.id).bind(t.assignment_id).bind(&t.name).bind(&t.code).bind(t.seed)
                .bind(t.last_submit_at).bind(t.created_at).execute(c).await?.rows_affected());
        }
        for m in &e.members {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO team_members (team_id, student_id, assignment_id) VALUES ($1, $2, $3)")
                .bind(m.team_id).bind(m.student_id).bind(m.assignment_id).execute(c).await?.rows_affected());
        }
        for s in &e.submissions {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO submissions (id, assignment_id, team_id, student_id, question, answer,
                     status, counted, points, value_si, diagnosis, verdict, created_at)
                 VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12, $13)")
                .bind(s.id).bind(s.assignment_id).bind(s.team_id).bind(s.student_id)
                .bind(&s.question).bind(&s.answer).bind(&s.status).bind(s.counted)
                .bind(s.points).bind(s.value_si).bind(&s.diagnosis).bind(&s.verdict)
                .bind(s.created_at).execute(c).await?.rows_affected());
        }
        for m in &e.marks {
            let staff_id = staff_ids
                .iter()
                .find(|(u, _)| *u == m.staff_username)
                .map(|&(_, id)| id)
                .ok_or_else(|| {
                    invalid(
                        "marks",
                        format!(
                            "mark {} names '{}', who is not among the file's staff",
                            m.id, m.staff_username
                        ),
                    )
                })?;
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO marks (id, submission_id, staff_id, points, comment, created_at)
                 VALUES ($1, $2, $3, $4, $5, $6)")
                .bind(m.id).bind(m.submission_id).bind(staff_id).bind(m.points)
                .bind(&m.comment).bind(m.created_at).execute(c).await?.rows_affected());
        }
        let staff_id = |field: &str, name: &str| -> Result<i64> {
            staff_ids
                .iter()
                .find(|(u, _)| *u == name)
                .map(|&(_, id)| id)
                .ok_or_else(|| invalid(field, format!("'{name}' is not among the file's staff")))
        };
        let r = &e.rooms;
        for x in &r.team_roles {
            let by = staff_id("rooms.team_roles", &x.staff_username)?;
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO team_roles (id, team_id, roles, staff_id, created_at) VALUES ($1, $2, $3, $4, $5)")
                .bind(x.id).bind(x.team_id).bind(&x.roles).bind(by).bind(x.created_at)
                .execute(c).await?.rows_affected());
        }
        for x in &r.drafts {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO room_drafts (team_id, question, text, student_id, updated_at) VALUES ($1, $2, $3, $4, $5)")
                .bind(x.team_id).bind(&x.question).bind(&x.text).bind(x.student_id).bind(x.updated_at)
                .execute(c).await?.rows_affected());
        }
        for x in &r.notes {
            let by = x
                .staff_username
                .as_deref()
                .map(|u| staff_id("rooms.notes", u))
                .transpose()?;
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO room_notes (id, team_id, question, student_id, staff_id, text, created_at)
                 VALUES ($1, $2, $3, $4, $5, $6, $7)")
                .bind(x.id).bind(x.team_id).bind(&x.question).bind(x.student_id).bind(by)
                .bind(&x.text).bind(x.created_at).execute(c).await?.rows_affected());
        }
        for x in &r.hands {
            let by = x
                .lowered_by_username
                .as_deref()
                .map(|u| staff_id("rooms.hands", u))
                .transpose()?;
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO room_hands (id, team_id, student_id, question, raised_at, lowered_at, lowered_by)
                 VALUES ($1, $2, $3, $4, $5, $6, $7)")
                .bind(x.id).bind(x.team_id).bind(x.student_id).bind(&x.question).bind(x.raised_at)
                .bind(x.lowered_at).bind(by).execute(c).await?.rows_affected());
        }
        for x in &r.messages {
            let by = staff_id("rooms.messages", &x.staff_username)?;
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO room_messages (id, assignment_id, team_id, staff_id, text, created_at)
                 VALUES ($1, $2, $3, $4, $5, $6)")
                .bind(x.id).bind(x.assignment_id).bind(x.team_id).bind(by).bind(&x.text)
                .bind(x.created_at).execute(c).await?.rows_affected());
        }
        for x in &r.activity {
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO room_activity (team_id, student_id, kind, count) VALUES ($1, $2, $3, $4)")
                .bind(x.team_id).bind(x.student_id).bind(&x.kind).bind(x.count)
                .execute(c).await?.rows_affected());
        }
        // PostgreSQL's identity sequences do not move for explicit ids: set each past the
        // largest id, or the next insert would collide. (SQLite takes max(id) + 1.)
        if let Pool::Postgres(_) = self.pool {
            for table in [
                "classes",
                "students",
                "assignments",
                "teams",
                "submissions",
                "marks",
                "team_roles",
                "room_notes",
                "room_hands",
                "room_messages",
            ] {
                let sql = format!(
                    "SELECT setval(pg_get_serial_sequence('{table}', 'id'),
                        (SELECT COALESCE(MAX(id), 0) + 1 FROM {table}), false)"
                );
                with_tx!(&mut tx, c => sqlx::query(sqlx::AssertSqlSafe(sql)).execute(c).await?.rows_affected());
            }
        }
        tx.commit().await?;
        Ok(k.id)
    }
}
