//! Classes, their staff and students, assignments, and teams.
//!
//! **Teams belong to one assignment.** A team is formed for an assignment (by students
//! with a team code, by the instructor from a roster CSV, or at random) and
//! [`Classroom::copy_teams`] carries a whole assignment's teams to the next one, so a
//! class keeps its teams for a month and reshuffles for the next activity without a
//! separate "team set" object; the gradebook of each assignment shows the teams that
//! did it. The variant seed is a deterministic function of (assignment, team id)
//! ([`crate::secret::team_seed`]), stored on the team so it never changes.
//!
//! Every lookup by id goes through the caller's class: for staff, `class_staff`; for a
//! student, their `class_id` (and team membership for team data). An id of another class
//! is [`Error::NotFound`], as if it did not exist.

use crate::db::{with_pool, with_tx};
use crate::error::{Error, Result, conflict, invalid, is_unique_violation};
use crate::roles::Roles;
use crate::secret::{self, JOIN_CODE_LEN, TEAM_CODE_LEN};
use crate::{Classroom, MAX_NAME, MAX_STUDENT_NUMBER, Staff, StudentSession, check_text, now_ms};
use dynlab_worksheet::Worksheet;
use serde::{Deserialize, Serialize};
use sqlx::Row;

/// The largest roster CSV read, in bytes.
pub const MAX_ROSTER_BYTES: usize = 1 << 20;
/// The most rows of a roster CSV.
pub const MAX_ROSTER_ROWS: usize = 5000;
/// The largest team.
pub const MAX_TEAM_SIZE: u32 = 20;

/// A staff member's role in a class.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ClassRole {
    /// Sets the class up: assignments, staff, join code; everything a TA does.
    Instructor,
    /// Sees the roster, teams and gradebook; manages teams.
    Ta,
}

impl ClassRole {
    pub(crate) fn as_str(self) -> &'static str {
        match self {
            ClassRole::Instructor => "instructor",
            ClassRole::Ta => "ta",
        }
    }
    pub(crate) fn parse(s: &str) -> Result<ClassRole> {
        match s {
            "instructor" => Ok(ClassRole::Instructor),
            "ta" => Ok(ClassRole::Ta),
            _ => Err(invalid("role", format!("'{s}': 'instructor' or 'ta'"))),
        }
    }
}

/// A class, as its staff see it.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Class {
    /// Its id.
    pub id: i64,
    /// Its name.
    pub name: String,
    /// The code students join with.
    pub join_code: String,
    /// The caller's role in it.
    pub role: ClassRole,
}

/// A student of a class.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Student {
    /// Its id.
    pub id: i64,
    /// The class.
    pub class_id: i64,
    /// The name (unique in the class).
    pub name: String,
    /// The LMS's student id, if given.
    pub student_number: Option<String>,
    /// False for a roster entry no one has joined as yet.
    pub joined: bool,
}

/// How many attempts each question allows.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum AttemptsPolicy {
    /// The worksheet's attempts and credit per question.
    #[default]
    Worksheet,
    /// This many attempts for every question, credit falling as the worksheet's
    /// default (1 − k/n at attempt k + 1).
    Limit(u32),
}

impl AttemptsPolicy {
    /// Applies the policy to a loaded worksheet (what check_answer then enforces).
    pub fn apply(self, ws: &mut Worksheet) {
        if let AttemptsPolicy::Limit(n) = self {
            for q in &mut ws.questions {
                q.attempts = n;
                q.credit = (0..n).map(|k| 1.0 - f64::from(k) / f64::from(n)).collect();
            }
        }
    }
    fn to_column(self) -> Option<i64> {
        match self {
            AttemptsPolicy::Worksheet => None,
            AttemptsPolicy::Limit(n) => Some(i64::from(n)),
        }
    }
    fn from_column(v: Option<i64>) -> AttemptsPolicy {
        v.map_or(AttemptsPolicy::Worksheet, |n| {
            AttemptsPolicy::Limit(n.clamp(1, 20) as u32)
        })
    }
}

/// What an instructor gives to create an assignment.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct NewAssignment {
    /// The title; default the worksheet's.
    pub title: Option<String>,
    /// The worksheet file's text (TOML, docs/worksheets.md): stored with the assignment.
    pub worksheet_toml: String,
    /// When submissions open, Unix ms.
    pub opens_at: i64,
    /// When they close, Unix ms.
    pub closes_at: i64,
    /// The largest team (1–20).
    pub team_size: u32,
    /// Attempts per question.
    #[serde(default)]
    pub attempts: AttemptsPolicy,
    /// The team's roles (none: every member hands in answers).
    #[serde(default)]
    pub roles: Option<Roles>,
}

/// An assignment.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Assignment {
    /// Its id.
    pub id: i64,
    /// The class.
    pub class_id: i64,
    /// The title.
    pub title: String,
    /// The worksheet's id.
    pub worksheet_id: String,
    /// The worksheet's stored text.
    #[serde(skip)]
    pub worksheet_toml: String,
    /// Opens, Unix ms.
    pub opens_at: i64,
    /// Closes, Unix ms.
    pub closes_at: i64,
    /// The largest team.
    pub team_size: u32,
    /// Attempts per question.
    pub attempts: AttemptsPolicy,
    /// The team's roles (none: every member hands in answers).
    pub roles: Option<Roles>,
}

impl Assignment {
    /// True when submissions are accepted at `now` (Unix ms).
    pub fn is_open(&self, now: i64) -> bool {
        self.opens_at <= now && now < self.closes_at
    }
}

/// A team member.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Member {
    /// The student.
    pub student_id: i64,
    /// Their name.
    pub name: String,
}

/// A team of an assignment.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct Team {
    /// Its id.
    pub id: i64,
    /// The assignment.
    pub assignment_id: i64,
    /// Its name (unique in the assignment).
    pub name: String,
    /// The code other students join it with.
    pub code: String,
    /// The variant's seed (`dynlab worksheet key FILE --seed SEED` prints its key).
    pub seed: i64,
    /// Its members, by name.
    pub members: Vec<Member>,
}

/// A worksheet file that an assignment can be made from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct CatalogEntry {
    /// The worksheet's id.
    pub id: String,
    /// Its title.
    pub title: String,
    /// The activity it is about.
    pub activity: String,
    /// The file's text (what [`NewAssignment::worksheet_toml`] takes).
    #[serde(skip)]
    pub toml: String,
}

/// Reads every `*.toml` worksheet in `dir` (the repository's `worksheets/`), sorted by
/// id; a file that does not load is refused with its name and the worksheet's message.
pub fn load_worksheets(dir: &std::path::Path) -> Result<Vec<CatalogEntry>> {
    let entries = std::fs::read_dir(dir)
        .map_err(|e| invalid("worksheets", format!("cannot read {}: {e}", dir.display())))?;
    let mut out = Vec::new();
    for e in entries.flatten() {
        let path = e.path();
        if path.extension().and_then(|x| x.to_str()) != Some("toml") {
            continue;
        }
        let field = format!("worksheets/{}", e.file_name().to_string_lossy());
        let meta = std::fs::metadata(&path).map_err(|e| invalid(&field, e.to_string()))?;
        if meta.len() > dynlab_worksheet::MAX_BYTES as u64 {
            return Err(invalid(
                &field,
                format!("at most {} bytes", dynlab_worksheet::MAX_BYTES),
            ));
        }
        let toml = std::fs::read_to_string(&path).map_err(|e| invalid(&field, e.to_string()))?;
        let ws = Worksheet::load(&toml).map_err(|e| invalid(&field, e.to_string()))?;
        out.push(CatalogEntry {
            id: ws.id.clone(),
            title: ws.title.clone(),
            activity: ws.activity.id().to_string(),
            toml,
        });
    }
    out.sort_by(|a, b| a.id.cmp(&b.id));
    Ok(out)
}

/// What a roster import did.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize)]
pub struct RosterReport {
    /// Students created (they claim their entry when they join with that name).
    pub students_created: u32,
    /// Rows that matched a student already in the class.
    pub students_found: u32,
    /// Teams created.
    pub teams_created: u32,
    /// Students placed in a team.
    pub placed: u32,
}

/// A team joined to one of its members (or none): id, assignment, name, code, seed,
/// student id, student name.
type TeamMemberRow = (i64, i64, String, String, i64, Option<i64>, Option<String>);

macro_rules! assignment_from {
    ($r:expr) => {
        Assignment {
            id: $r.try_get("id")?,
            class_id: $r.try_get("class_id")?,
            title: $r.try_get("title")?,
            worksheet_id: $r.try_get("worksheet_id")?,
            worksheet_toml: $r.try_get("worksheet_toml")?,
            opens_at: $r.try_get("opens_at")?,
            closes_at: $r.try_get("closes_at")?,
            team_size: $r.try_get::<i64, _>("team_size")?.clamp(1, 20) as u32,
            attempts: AttemptsPolicy::from_column($r.try_get("max_attempts")?),
            roles: Roles::from_column($r.try_get("roles")?)?,
        }
    };
}

const ASSIGNMENT_COLUMNS: &str = "a.id, a.class_id, a.title, a.worksheet_id, a.worksheet_toml, a.opens_at, a.closes_at, a.team_size, a.max_attempts, a.roles";

impl Classroom {
    /// The caller's role in class `class_id`; NotFound when they do not teach it.
    pub(crate) async fn role_in(&self, staff: &Staff, class_id: i64) -> Result<ClassRole> {
        let role: Option<String> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT role FROM class_staff WHERE class_id = $1 AND staff_id = $2")
            .bind(class_id).bind(staff.id()).fetch_optional(p).await?
            .map(|r| r.try_get("role")).transpose()?);
        role.map_or(Err(Error::NotFound { what: "class" }), |r| {
            ClassRole::parse(&r)
        })
    }

    pub(crate) async fn instructor_of(&self, staff: &Staff, class_id: i64) -> Result<()> {
        match self.role_in(staff, class_id).await? {
            ClassRole::Instructor => Ok(()),
            ClassRole::Ta => Err(Error::Forbidden("only the class's instructors do this")),
        }
    }

    /// Creates a class; its creator is its instructor. The join code is fresh random.
    pub async fn create_class(&self, staff: &Staff, name: &str) -> Result<Class> {
        let name = check_text("name", name, MAX_NAME)?;
        for _ in 0..5 {
            let code = secret::random_code(JOIN_CODE_LEN)?;
            let mut tx = self.pool.begin().await?;
            let r = with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO classes (name, join_code, created_at) VALUES ($1, $2, $3) RETURNING id")
                .bind(&name).bind(&code).bind(now_ms()).fetch_one(c).await
                .and_then(|r| r.try_get::<i64, _>("id")));
            let id = match r {
                Ok(id) => id,
                Err(e) if is_unique_violation(&e) => continue,
                Err(e) => return Err(e.into()),
            };
            with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO class_staff (class_id, staff_id, role) VALUES ($1, $2, 'instructor')")
                .bind(id).bind(staff.id()).execute(c).await?.rows_affected());
            tx.commit().await?;
            return Ok(Class {
                id,
                name,
                join_code: code,
                role: ClassRole::Instructor,
            });
        }
        Err(Error::Internal("no free join code in 5 draws".into()))
    }

    /// The classes the caller teaches.
    pub async fn my_classes(&self, staff: &Staff) -> Result<Vec<Class>> {
        with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT c.id, c.name, c.join_code, cs.role FROM classes c
                 JOIN class_staff cs ON cs.class_id = c.id WHERE cs.staff_id = $1 ORDER BY c.id")
                .bind(staff.id()).fetch_all(p).await?;
            rows.iter().map(|r| Ok(Class {
                id: r.try_get("id")?, name: r.try_get("name")?, join_code: r.try_get("join_code")?,
                role: ClassRole::parse(&r.try_get::<String, _>("role")?)?,
            })).collect()
        })
    }

    /// One class the caller teaches.
    pub async fn class(&self, staff: &Staff, class_id: i64) -> Result<Class> {
        self.my_classes(staff)
            .await?
            .into_iter()
            .find(|c| c.id == class_id)
            .ok_or(Error::NotFound { what: "class" })
    }

    /// A new join code for the class (the old one stops working); instructors only.
    pub async fn new_join_code(&self, staff: &Staff, class_id: i64) -> Result<String> {
        self.instructor_of(staff, class_id).await?;
        for _ in 0..5 {
            let code = secret::random_code(JOIN_CODE_LEN)?;
            let r = with_pool!(&self.pool, p => sqlx::query(
                "UPDATE classes SET join_code = $1 WHERE id = $2")
                .bind(&code).bind(class_id).execute(p).await.map(|r| r.rows_affected()));
            match r {
                Ok(_) => return Ok(code),
                Err(e) if is_unique_violation(&e) => continue,
                Err(e) => return Err(e.into()),
            }
        }
        Err(Error::Internal("no free join code in 5 draws".into()))
    }

    /// Adds the staff account `username` to the class as `role`; instructors only.
    pub async fn add_class_staff(
        &self,
        staff: &Staff,
        class_id: i64,
        username: &str,
        role: ClassRole,
    ) -> Result<()> {
        self.instructor_of(staff, class_id).await?;
        let username = username.trim().to_ascii_lowercase();
        let id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT id FROM staff WHERE username = $1")
            .bind(&username).fetch_optional(p).await?.map(|r| r.try_get("id")).transpose()?);
        let id = id.ok_or_else(|| invalid("username", format!("no staff account '{username}'")))?;
        let r = with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO class_staff (class_id, staff_id, role) VALUES ($1, $2, $3)")
            .bind(class_id).bind(id).bind(role.as_str()).execute(p).await.map(|r| r.rows_affected()));
        match r {
            Ok(_) => Ok(()),
            Err(e) if is_unique_violation(&e) => Err(conflict(
                "username",
                format!("'{username}' already teaches this class"),
            )),
            Err(e) => Err(e.into()),
        }
    }

    /// The class's students, by name.
    pub async fn roster(&self, staff: &Staff, class_id: i64) -> Result<Vec<Student>> {
        self.role_in(staff, class_id).await?;
        self.students_of(class_id).await
    }

    pub(crate) async fn students_of(&self, class_id: i64) -> Result<Vec<Student>> {
        with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT id, class_id, name, student_number, rejoin_hash FROM students
                 WHERE class_id = $1 ORDER BY name, id")
                .bind(class_id).fetch_all(p).await?;
            rows.iter().map(|r| Ok(Student {
                id: r.try_get("id")?, class_id: r.try_get("class_id")?, name: r.try_get("name")?,
                student_number: r.try_get("student_number")?,
                joined: !r.try_get::<String, _>("rejoin_hash")?.is_empty(),
            })).collect::<Result<Vec<_>>>()
        })
    }

    /// A student of one of the caller's classes.
    pub(crate) async fn student_for_staff(
        &self,
        staff: &Staff,
        student_id: i64,
    ) -> Result<Student> {
        let class_id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT s.class_id FROM students s JOIN class_staff cs ON cs.class_id = s.class_id
             WHERE s.id = $1 AND cs.staff_id = $2")
            .bind(student_id).bind(staff.id()).fetch_optional(p).await?
            .map(|r| r.try_get("class_id")).transpose()?);
        let class_id = class_id.ok_or(Error::NotFound { what: "student" })?;
        self.students_of(class_id)
            .await?
            .into_iter()
            .find(|s| s.id == student_id)
            .ok_or(Error::NotFound { what: "student" })
    }

    /// Creates an assignment from a worksheet's text (checked by loading it: a bad file
    /// is refused with the worksheet's own message); instructors only.
    pub async fn create_assignment(
        &self,
        staff: &Staff,
        class_id: i64,
        new: &NewAssignment,
    ) -> Result<Assignment> {
        self.instructor_of(staff, class_id).await?;
        if new.worksheet_toml.len() > dynlab_worksheet::MAX_BYTES {
            return Err(invalid(
                "worksheet",
                format!("at most {} bytes", dynlab_worksheet::MAX_BYTES),
            ));
        }
        if new.closes_at <= new.opens_at {
            return Err(invalid("closes_at", "must be after opens_at"));
        }
        if !(1..=MAX_TEAM_SIZE).contains(&new.team_size) {
            return Err(invalid(
                "team_size",
                format!("1 to {MAX_TEAM_SIZE}, got {}", new.team_size),
            ));
        }
        if let AttemptsPolicy::Limit(n) = new.attempts
            && !(1..=dynlab_worksheet::MAX_ATTEMPTS).contains(&n)
        {
            return Err(invalid(
                "attempts",
                format!("1 to {}, got {n}", dynlab_worksheet::MAX_ATTEMPTS),
            ));
        }
        if let Some(r) = &new.roles {
            r.check()?;
        }
        let toml = new.worksheet_toml.clone();
        let ws = tokio::task::spawn_blocking(move || Worksheet::load(&toml))
            .await
            .map_err(|e| Error::Internal(format!("worksheet task: {e}")))?
            .map_err(|e| invalid("worksheet", e.to_string()))?;
        let title = match &new.title {
            Some(t) if !t.trim().is_empty() => check_text("title", t, MAX_NAME)?,
            _ => ws.title.chars().take(MAX_NAME).collect(),
        };
        let id: i64 = with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO assignments (class_id, title, worksheet_id, worksheet_toml, opens_at,
                 closes_at, team_size, max_attempts, created_at, roles)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10) RETURNING id")
            .bind(class_id).bind(&title).bind(&ws.id).bind(&new.worksheet_toml)
            .bind(new.opens_at).bind(new.closes_at).bind(i64::from(new.team_size))
            .bind(new.attempts.to_column()).bind(now_ms()).bind(Roles::to_column(new.roles.as_ref()))
            .fetch_one(p).await?.try_get("id")?);
        Ok(Assignment {
            id,
            class_id,
            title,
            worksheet_id: ws.id.clone(),
            worksheet_toml: new.worksheet_toml.clone(),
            opens_at: new.opens_at,
            closes_at: new.closes_at,
            team_size: new.team_size,
            attempts: new.attempts,
            roles: new.roles.clone(),
        })
    }

    /// Changes when an assignment is open; instructors only.
    pub async fn set_assignment_times(
        &self,
        staff: &Staff,
        assignment_id: i64,
        opens_at: i64,
        closes_at: i64,
    ) -> Result<()> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        self.instructor_of(staff, a.class_id).await?;
        if closes_at <= opens_at {
            return Err(invalid("closes_at", "must be after opens_at"));
        }
        with_pool!(&self.pool, p => sqlx::query(
            "UPDATE assignments SET opens_at = $1, closes_at = $2 WHERE id = $3")
            .bind(opens_at).bind(closes_at).bind(a.id).execute(p).await?.rows_affected());
        Ok(())
    }

    /// The assignments of a class the caller teaches.
    pub async fn assignments(&self, staff: &Staff, class_id: i64) -> Result<Vec<Assignment>> {
        self.role_in(staff, class_id).await?;
        self.assignments_of(class_id).await
    }

    /// The assignments of the student's class (all of them, with their times: the page
    /// shows which are open).
    pub async fn my_assignments(&self, student: &StudentSession) -> Result<Vec<Assignment>> {
        self.assignments_of(student.class_id()).await
    }

    async fn assignments_of(&self, class_id: i64) -> Result<Vec<Assignment>> {
        let sql = format!(
            "SELECT {ASSIGNMENT_COLUMNS} FROM assignments a WHERE a.class_id = $1 ORDER BY a.opens_at, a.id"
        );
        with_pool!(&self.pool, p => {
            let rows = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(class_id).fetch_all(p).await?;
            rows.iter().map(|r| Ok(assignment_from!(r))).collect::<Result<Vec<_>>>()
        })
    }

    /// An assignment of a class the caller teaches.
    pub async fn assignment_for_staff(&self, staff: &Staff, id: i64) -> Result<Assignment> {
        let sql = format!(
            "SELECT {ASSIGNMENT_COLUMNS} FROM assignments a
             JOIN class_staff cs ON cs.class_id = a.class_id WHERE a.id = $1 AND cs.staff_id = $2"
        );
        let a: Option<Assignment> = with_pool!(&self.pool, p => sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id).bind(staff.id()).fetch_optional(p).await?
            .map(|r| -> Result<Assignment> { Ok(assignment_from!(r)) }).transpose()?);
        a.ok_or(Error::NotFound { what: "assignment" })
    }

    /// An assignment of the student's class.
    pub async fn assignment_for_student(
        &self,
        student: &StudentSession,
        id: i64,
    ) -> Result<Assignment> {
        let sql = format!(
            "SELECT {ASSIGNMENT_COLUMNS} FROM assignments a WHERE a.id = $1 AND a.class_id = $2"
        );
        let a: Option<Assignment> = with_pool!(&self.pool, p => sqlx::query(sqlx::AssertSqlSafe(sql))
            .bind(id).bind(student.class_id()).fetch_optional(p).await?
            .map(|r| -> Result<Assignment> { Ok(assignment_from!(r)) }).transpose()?);
        a.ok_or(Error::NotFound { what: "assignment" })
    }

    /// Creates a team in an assignment (the student is its first member) with a fresh
    /// team code to give the others.
    pub async fn create_team(
        &self,
        student: &StudentSession,
        assignment_id: i64,
        name: &str,
    ) -> Result<Team> {
        let a = self.assignment_for_student(student, assignment_id).await?;
        let name = check_text("name", name, MAX_NAME)?;
        let team = self
            .insert_team_with(a.id, &name, Some(student.student_id()))
            .await?;
        self.team_by_id(team).await
    }

    /// Staff create an (empty) team in an assignment.
    pub async fn create_team_staff(
        &self,
        staff: &Staff,
        assignment_id: i64,
        name: &str,
    ) -> Result<Team> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let name = check_text("name", name, MAX_NAME)?;
        let team = self.insert_team(a.id, &name).await?;
        self.team_by_id(team).await
    }

    /// Inserts a team (and its first member, when given) in one transaction: a refused
    /// member leaves no empty team behind.
    async fn insert_team(&self, assignment_id: i64, name: &str) -> Result<i64> {
        self.insert_team_with(assignment_id, name, None).await
    }

    async fn insert_team_with(
        &self,
        assignment_id: i64,
        name: &str,
        first_member: Option<i64>,
    ) -> Result<i64> {
        for _ in 0..8 {
            let code = secret::random_code(TEAM_CODE_LEN)?;
            let mut tx = self.pool.begin().await?;
            // The name is checked before the insert: a failed statement aborts a
            // PostgreSQL transaction, so a unique violation below means the code clashed
            // (or a racing team took the name: the next round's check says so).
            let taken: i64 = with_tx!(&mut tx, c => sqlx::query(
                "SELECT COUNT(*) AS n FROM teams WHERE assignment_id = $1 AND name = $2")
                .bind(assignment_id).bind(name).fetch_one(c).await?.try_get("n")?);
            if taken > 0 {
                return Err(conflict(
                    "name",
                    format!("a team is already called '{name}'"),
                ));
            }
            if let Some(student) = first_member {
                let n: i64 = with_tx!(&mut tx, c => sqlx::query(
                    "SELECT COUNT(*) AS n FROM team_members WHERE assignment_id = $1 AND student_id = $2")
                    .bind(assignment_id).bind(student).fetch_one(c).await?.try_get("n")?);
                if n > 0 {
                    return Err(conflict(
                        "team",
                        "already in a team for this assignment: leave it first",
                    ));
                }
            }
            let r = with_tx!(&mut tx, c => sqlx::query(
                "INSERT INTO teams (assignment_id, name, code, seed, created_at)
                 VALUES ($1, $2, $3, 0, $4) RETURNING id")
                .bind(assignment_id).bind(name).bind(&code).bind(now_ms()).fetch_one(c).await
                .and_then(|r| r.try_get::<i64, _>("id")));
            let id = match r {
                Ok(id) => id,
                Err(e) if is_unique_violation(&e) => continue,
                Err(e) => return Err(e.into()),
            };
            with_tx!(&mut tx, c => sqlx::query("UPDATE teams SET seed = $1 WHERE id = $2")
                .bind(secret::team_seed(assignment_id, id)).bind(id).execute(c).await?.rows_affected());
            if let Some(student) = first_member {
                insert_member(&mut tx, id, student, assignment_id).await?;
            }
            tx.commit().await?;
            return Ok(id);
        }
        Err(Error::Internal("no free team code in 8 draws".into()))
    }

    /// Adds a student to a team, in one transaction that locks the team first (so two
    /// students joining the last place at once cannot both get it). `enforce_size`:
    /// students joining are held to the team size; staff placing students are not.
    async fn add_member(
        &self,
        a: &Assignment,
        team_id: i64,
        student_id: i64,
        enforce_size: bool,
    ) -> Result<()> {
        let mut tx = self.pool.begin().await?;
        with_tx!(&mut tx, c => sqlx::query("UPDATE teams SET seed = seed WHERE id = $1")
            .bind(team_id).execute(c).await?.rows_affected());
        let n: i64 = with_tx!(&mut tx, c => sqlx::query(
            "SELECT COUNT(*) AS n FROM team_members WHERE team_id = $1")
            .bind(team_id).fetch_one(c).await?.try_get("n")?);
        if enforce_size && n >= i64::from(a.team_size) {
            return Err(conflict(
                "team",
                format!("the team is full ({} members)", a.team_size),
            ));
        }
        insert_member(&mut tx, team_id, student_id, a.id).await?;
        tx.commit().await?;
        Ok(())
    }

    /// Joins the team whose code is `code` in an assignment.
    pub async fn join_team(
        &self,
        student: &StudentSession,
        assignment_id: i64,
        code: &str,
    ) -> Result<Team> {
        // Team codes are short (29 bits): a student trying codes is throttled too.
        self.throttle(&format!("team:{}", student.student_id()))
            .await?;
        let a = self.assignment_for_student(student, assignment_id).await?;
        let code = secret::normalise_code(code);
        let id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT id FROM teams WHERE assignment_id = $1 AND code = $2")
            .bind(a.id).bind(&code).fetch_optional(p).await?.map(|r| r.try_get("id")).transpose()?);
        let id = id.ok_or_else(|| invalid("code", "no team of this assignment has this code"))?;
        self.add_member(&a, id, student.student_id(), true).await?;
        self.team_by_id(id).await
    }

    /// Leaves the student's team in an assignment (their earlier attempts stay the team's).
    pub async fn leave_team(&self, student: &StudentSession, assignment_id: i64) -> Result<()> {
        let a = self.assignment_for_student(student, assignment_id).await?;
        with_pool!(&self.pool, p => sqlx::query(
            "DELETE FROM team_members WHERE assignment_id = $1 AND student_id = $2")
            .bind(a.id).bind(student.student_id()).execute(p).await?.rows_affected());
        Ok(())
    }

    /// The student's team in an assignment, if any.
    pub async fn my_team(
        &self,
        student: &StudentSession,
        assignment_id: i64,
    ) -> Result<Option<Team>> {
        let a = self.assignment_for_student(student, assignment_id).await?;
        match self.team_of(a.id, student.student_id()).await? {
            Some(id) => Ok(Some(self.team_by_id(id).await?)),
            None => Ok(None),
        }
    }

    pub(crate) async fn team_of(&self, assignment_id: i64, student_id: i64) -> Result<Option<i64>> {
        Ok(with_pool!(&self.pool, p => sqlx::query(
            "SELECT team_id FROM team_members WHERE assignment_id = $1 AND student_id = $2")
            .bind(assignment_id).bind(student_id).fetch_optional(p).await?
            .map(|r| r.try_get("team_id")).transpose()?))
    }

    /// A team of an assignment of a class the staff member teaches, with its assignment
    /// (another class's team is NotFound).
    pub(crate) async fn team_for_staff(
        &self,
        staff: &Staff,
        team_id: i64,
    ) -> Result<(Assignment, Team)> {
        let assignment_id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT assignment_id FROM teams WHERE id = $1")
            .bind(team_id).fetch_optional(p).await?
            .map(|r| r.try_get("assignment_id")).transpose()?);
        let assignment_id = assignment_id.ok_or(Error::NotFound { what: "team" })?;
        let a = self
            .assignment_for_staff(staff, assignment_id)
            .await
            .map_err(|_| Error::NotFound { what: "team" })?;
        Ok((a, self.team_by_id(team_id).await?))
    }

    /// Every team of an assignment (the caller checked who may see them).
    pub(crate) async fn teams_of_assignment(&self, assignment_id: i64) -> Result<Vec<Team>> {
        self.teams_where("t.assignment_id = $1", assignment_id)
            .await
    }

    pub(crate) async fn team_by_id(&self, id: i64) -> Result<Team> {
        let mut teams = self.teams_where("t.id = $1", id).await?;
        teams.pop().ok_or(Error::NotFound { what: "team" })
    }

    async fn teams_where(&self, condition: &str, value: i64) -> Result<Vec<Team>> {
        let sql = format!(
            "SELECT t.id, t.assignment_id, t.name, t.code, t.seed, m.student_id, s.name AS student_name
             FROM teams t
             LEFT JOIN team_members m ON m.team_id = t.id
             LEFT JOIN students s ON s.id = m.student_id
             WHERE {condition} ORDER BY t.id, s.name, m.student_id"
        );
        let rows: Vec<TeamMemberRow> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(value).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("id")?, r.try_get("assignment_id")?,
                r.try_get("name")?, r.try_get("code")?, r.try_get("seed")?,
                r.try_get("student_id")?, r.try_get("student_name")?)))
                .collect::<Result<Vec<_>>>()?
        });
        let mut teams: Vec<Team> = Vec::new();
        for (id, assignment_id, name, code, seed, sid, sname) in rows {
            if teams.last().is_none_or(|t| t.id != id) {
                teams.push(Team {
                    id,
                    assignment_id,
                    name,
                    code,
                    seed,
                    members: Vec::new(),
                });
            }
            if let (Some(student_id), Some(name), Some(t)) = (sid, sname, teams.last_mut()) {
                t.members.push(Member { student_id, name });
            }
        }
        Ok(teams)
    }

    /// The teams of an assignment the caller teaches.
    pub async fn teams(&self, staff: &Staff, assignment_id: i64) -> Result<Vec<Team>> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        self.teams_where("t.assignment_id = $1", a.id).await
    }

    /// Moves a student to another team of the assignment (`None`: out of every team).
    /// Staff are not held to the team size (the page warns instead).
    pub async fn move_student(
        &self,
        staff: &Staff,
        assignment_id: i64,
        student_id: i64,
        to_team: Option<i64>,
    ) -> Result<()> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let student = self.student_for_staff(staff, student_id).await?;
        if student.class_id != a.class_id {
            return Err(Error::NotFound { what: "student" });
        }
        if let Some(t) = to_team {
            let team = self.team_by_id(t).await?;
            if team.assignment_id != a.id {
                return Err(Error::NotFound { what: "team" });
            }
        }
        with_pool!(&self.pool, p => sqlx::query(
            "DELETE FROM team_members WHERE assignment_id = $1 AND student_id = $2")
            .bind(a.id).bind(student.id).execute(p).await?.rows_affected());
        if let Some(t) = to_team {
            self.add_member(&a, t, student.id, false).await?;
        }
        Ok(())
    }

    /// Puts the assignment's students who are in no team into new teams of at most the
    /// team size, at random (a uniform shuffle from the OS's generator), with sizes
    /// differing by at most one. Returns the new teams.
    pub async fn random_teams(&self, staff: &Staff, assignment_id: i64) -> Result<Vec<Team>> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let placed: Vec<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT student_id FROM team_members WHERE assignment_id = $1")
            .bind(a.id).fetch_all(p).await?.iter()
            .map(|r| r.try_get("student_id")).collect::<Result<_, _>>()?);
        let mut free: Vec<i64> = self
            .students_of(a.class_id)
            .await?
            .into_iter()
            .map(|s| s.id)
            .filter(|id| !placed.contains(id))
            .collect();
        // Fisher–Yates; the modulo bias of a 64-bit draw over a class is below 1e-15.
        for i in (1..free.len()).rev() {
            let j = (secret::random_u64()? % (i as u64 + 1)) as usize;
            free.swap(i, j);
        }
        let size = a.team_size as usize;
        let k = free.len().div_ceil(size);
        let existing = self.teams_where("t.assignment_id = $1", a.id).await?;
        let mut number = existing.len() + 1;
        let mut out = Vec::new();
        for t in 0..k {
            let name = loop {
                let n = format!("Team {number}");
                number += 1;
                if !existing.iter().any(|e| e.name == n) {
                    break n;
                }
            };
            let id = self.insert_team(a.id, &name).await?;
            for &s in free.iter().skip(t).step_by(k) {
                self.add_member(&a, id, s, false).await?;
            }
            out.push(self.team_by_id(id).await?);
        }
        Ok(out)
    }

    /// Copies the teams of assignment `from` into assignment `to` (same class, no teams
    /// yet): the same names and members, new codes and new seeds.
    pub async fn copy_teams(&self, staff: &Staff, from: i64, to: i64) -> Result<Vec<Team>> {
        let a = self.assignment_for_staff(staff, from).await?;
        let b = self.assignment_for_staff(staff, to).await?;
        if a.class_id != b.class_id {
            return Err(Error::NotFound { what: "assignment" });
        }
        if !self
            .teams_where("t.assignment_id = $1", b.id)
            .await?
            .is_empty()
        {
            return Err(conflict("to", "the assignment already has teams"));
        }
        let mut out = Vec::new();
        for t in self.teams_where("t.assignment_id = $1", a.id).await? {
            let id = self.insert_team(b.id, &t.name).await?;
            for m in &t.members {
                self.add_member(&b, id, m.student_id, false).await?;
            }
            out.push(self.team_by_id(id).await?);
        }
        Ok(out)
    }

    /// Reads a roster CSV into the class: a header row naming the columns `name`
    /// (required), `student_id` and `team` (optional; any order, any case). Each row's
    /// student is found by student id, else by name, else created (unclaimed until a
    /// student joins with that name, and that student id when the roster gives one);
    /// with `assignment_id` and a `team` column, students are placed in the named teams
    /// of that assignment (created as needed). A refusal names the line and column.
    pub async fn import_roster(
        &self,
        staff: &Staff,
        class_id: i64,
        assignment_id: Option<i64>,
        csv_text: &str,
    ) -> Result<RosterReport> {
        self.role_in(staff, class_id).await?;
        let assignment = match assignment_id {
            Some(id) => {
                let a = self.assignment_for_staff(staff, id).await?;
                if a.class_id != class_id {
                    return Err(Error::NotFound { what: "assignment" });
                }
                Some(a)
            }
            None => None,
        };
        let rows = parse_roster(csv_text)?;
        let mut report = RosterReport::default();
        let mut students = self.students_of(class_id).await?;
        let mut teams = match &assignment {
            Some(a) => self.teams_where("t.assignment_id = $1", a.id).await?,
            None => Vec::new(),
        };
        for row in rows {
            let found = students
                .iter()
                .find(|s| row.student_number.is_some() && s.student_number == row.student_number)
                .or_else(|| students.iter().find(|s| s.name == row.name))
                .map(|s| s.id);
            let sid = match found {
                Some(id) => {
                    report.students_found += 1;
                    id
                }
                None => {
                    let id: i64 = with_pool!(&self.pool, p => sqlx::query(
                        "INSERT INTO students (class_id, name, student_number, rejoin_hash, created_at)
                         VALUES ($1, $2, $3, '', $4) RETURNING id")
                        .bind(class_id).bind(&row.name).bind(&row.student_number).bind(now_ms())
                        .fetch_one(p).await?.try_get("id")?);
                    report.students_created += 1;
                    students.push(Student {
                        id,
                        class_id,
                        name: row.name.clone(),
                        student_number: row.student_number.clone(),
                        joined: false,
                    });
                    id
                }
            };
            if let (Some(a), Some(team_name)) = (&assignment, &row.team) {
                let tid = match teams.iter().find(|t| &t.name == team_name) {
                    Some(t) => t.id,
                    None => {
                        let id = self.insert_team(a.id, team_name).await?;
                        report.teams_created += 1;
                        teams.push(self.team_by_id(id).await?);
                        id
                    }
                };
                if self.team_of(a.id, sid).await? != Some(tid) {
                    with_pool!(&self.pool, p => sqlx::query(
                        "DELETE FROM team_members WHERE assignment_id = $1 AND student_id = $2")
                        .bind(a.id).bind(sid).execute(p).await?.rows_affected());
                    self.add_member(a, tid, sid, false).await?;
                }
                report.placed += 1;
            }
        }
        Ok(report)
    }
}

#[derive(Debug, PartialEq)]
pub(crate) struct RosterRow {
    name: String,
    student_number: Option<String>,
    team: Option<String>,
}

/// Parses and checks a roster CSV (no database): every refusal names its line.
pub(crate) fn parse_roster(text: &str) -> Result<Vec<RosterRow>> {
    if text.len() > MAX_ROSTER_BYTES {
        return Err(invalid(
            "roster",
            format!("at most {MAX_ROSTER_BYTES} bytes, got {}", text.len()),
        ));
    }
    let mut reader = csv::ReaderBuilder::new()
        .flexible(true)
        .trim(csv::Trim::All)
        .from_reader(text.trim_start_matches('\u{feff}').as_bytes());
    let headers = reader
        .headers()
        .map_err(|e| invalid("roster line 1", e.to_string()))?
        .clone();
    let col = |want: &[&str]| {
        headers.iter().position(|h| {
            let h = h.to_ascii_lowercase().replace([' ', '-'], "_");
            want.contains(&h.as_str())
        })
    };
    let name_col = col(&["name", "student", "student_name"])
        .ok_or_else(|| invalid("roster line 1", "no 'name' column"))?;
    let id_col = col(&["student_id", "id", "sis_user_id", "student_number"]);
    let team_col = col(&["team", "group"]);
    let mut rows = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let line = i + 2;
        if rows.len() >= MAX_ROSTER_ROWS {
            return Err(invalid("roster", format!("at most {MAX_ROSTER_ROWS} rows")));
        }
        let record = record.map_err(|e| invalid(format!("roster line {line}"), e.to_string()))?;
        let cell = |c: Option<usize>| c.and_then(|c| record.get(c)).filter(|s| !s.is_empty());
        if record.iter().all(str::is_empty) {
            continue;
        }
        let name = check_text(
            &format!("roster line {line}: name"),
            cell(Some(name_col)).unwrap_or(""),
            MAX_NAME,
        )?;
        let student_number = cell(id_col)
            .map(|s| {
                check_text(
                    &format!("roster line {line}: student_id"),
                    s,
                    MAX_STUDENT_NUMBER,
                )
            })
            .transpose()?;
        let team = cell(team_col)
            .map(|s| check_text(&format!("roster line {line}: team"), s, MAX_NAME))
            .transpose()?;
        rows.push(RosterRow {
            name,
            student_number,
            team,
        });
    }
    Ok(rows)
}

/// Puts a student in a team inside `tx`; a student already in a team of the assignment
/// (the unique key on student and assignment) is refused.
async fn insert_member(
    tx: &mut crate::db::Tx,
    team_id: i64,
    student_id: i64,
    assignment_id: i64,
) -> Result<()> {
    let r = with_tx!(tx, c => sqlx::query(
        "INSERT INTO team_members (team_id, student_id, assignment_id) VALUES ($1, $2, $3)")
        .bind(team_id).bind(student_id).bind(assignment_id).execute(c).await.map(|r| r.rows_affected()));
    match r {
        Ok(_) => Ok(()),
        Err(e) if is_unique_violation(&e) => Err(conflict(
            "team",
            "already in a team for this assignment: leave it first",
        )),
        Err(e) => Err(e.into()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roster_columns_in_any_order_and_case() {
        let rows =
            parse_roster("Team,Name,Student ID\nA,Ada Lovelace,123\n,Bob,\n\nB,Cy,9\n").unwrap();
        assert_eq!(rows.len(), 3);
        assert_eq!(rows[0].name, "Ada Lovelace");
        assert_eq!(rows[0].student_number.as_deref(), Some("123"));
        assert_eq!(rows[0].team.as_deref(), Some("A"));
        assert_eq!(rows[1].team, None);
        assert_eq!(rows[1].student_number, None);
    }

    #[test]
    fn roster_refusals_name_the_line() {
        let e = parse_roster("id,team\n1,A\n").unwrap_err().to_string();
        assert!(e.contains("line 1") && e.contains("name"), "{e}");
        let long = "x".repeat(MAX_NAME + 1);
        let e = parse_roster(&format!("name\nok\n{long}\n"))
            .unwrap_err()
            .to_string();
        assert!(e.starts_with("roster line 3: name"), "{e}");
        let e = parse_roster(&"name\n".repeat(1 + MAX_ROSTER_BYTES / 5))
            .unwrap_err()
            .to_string();
        assert!(e.contains("bytes"), "{e}");
        let e = parse_roster(&format!("name\n{}", "a\n".repeat(MAX_ROSTER_ROWS + 1)))
            .unwrap_err()
            .to_string();
        assert!(e.contains("rows"), "{e}");
    }

    #[test]
    fn attempts_policy_overrides_the_worksheet() {
        let mut ws = Worksheet::load(
            "[worksheet]\nid = \"w\"\nactivity = \"pendulum-g\"\n[[questions]]\nid = \"T\"\ntext = \"T?\"\nvalue = \"period_small\"\nunit = \"s\"\n",
        )
        .unwrap();
        AttemptsPolicy::Limit(4).apply(&mut ws);
        assert_eq!(ws.questions[0].attempts, 4);
        assert_eq!(ws.questions[0].credit, vec![1.0, 0.75, 0.5, 0.25]);
    }
}
