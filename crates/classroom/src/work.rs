//! Submissions and the gradebook.
//!
//! [`Classroom::submit`] is one transaction: it first writes the team's row
//! (`last_submit_at`), which takes the team's row lock on PostgreSQL and the write lock
//! on SQLite, so two members submitting at once are judged one after the other; then it
//! reads the team's whole history for the assignment (oldest first), calls
//! [`dynlab_worksheet::check_answer`] with it, stores the attempt with its verdict, and
//! commits. Only then is the verdict returned: an acknowledged attempt is on disk
//! (`synchronous = FULL` on SQLite; see the `db` module). The verdict is computed, not
//! stored counters: attempts are whatever replaying the stored texts through the
//! worksheet says, as `History` expects.
//!
//! The gradebook reads the stored attempts back: a team's points on a question are the
//! largest `points` among its verdicts (check_answer reports the points earned so far,
//! which never fall), its attempts the verdicts that counted. A free-text question has
//! no verdict to read points from: its points are the staff's mark of the team's latest
//! recorded answer (0 until that answer is marked; see the `mark` module).

use crate::db::{with_pool, with_tx};
use crate::error::{Error, Result, conflict, invalid};
use crate::mark::{Mark, latest_text_answers};
use crate::room::{Change, RoomOf, Who};
use crate::{Assignment, Classroom, Staff, StudentSession, Team, now_ms};
use dynlab_worksheet::{History, MAX_ANSWER_BYTES, QuestionKind, Verdict, check_answer};
use serde::Serialize;
use sqlx::Row;
use std::collections::BTreeMap;

/// A stored attempt, as the team and the staff see it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Submission {
    /// Its id (increasing in time).
    pub id: i64,
    /// The team.
    pub team_id: i64,
    /// Who submitted it.
    pub student_id: i64,
    /// Their name.
    pub student_name: String,
    /// The question.
    pub question: String,
    /// What they typed.
    pub answer: String,
    /// The verdict's status (`correct`, `wrong`, …).
    pub status: String,
    /// True when it used an attempt.
    pub counted: bool,
    /// Points earned on the question so far, after this attempt.
    pub points: f64,
    /// The answer as read, SI.
    pub value_si: Option<f64>,
    /// The diagnosed mistake's kind (`degrees_as_radians`), if any.
    pub diagnosis: Option<String>,
    /// The whole verdict, as check_answer gave it (JSON).
    pub verdict: serde_json::Value,
    /// When, Unix ms.
    pub created_at: i64,
    /// The staff's latest mark of this answer (free-text questions only; `None` until
    /// marked): what the team sees, with the comment and who marked it.
    pub mark: Option<Mark>,
}

/// What [`Classroom::submit`] returns once the attempt is committed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Submitted {
    /// The stored attempt's id.
    pub id: i64,
    /// The verdict.
    pub verdict: Verdict,
}

/// A team's page data: the team, its variant's drawn parameters (never the key), and
/// its attempts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamView {
    /// The team.
    pub team: Team,
    /// The drawn parameters of the team's variant, as the sheet shows them.
    pub given: Vec<dynlab_worksheet::Given>,
    /// Every attempt, oldest first.
    pub submissions: Vec<Submission>,
}

/// Points and attempts on one question.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct QuestionGrade {
    /// Points earned (a free-text question: the mark of the team's latest answer).
    pub points: f64,
    /// Attempts that counted (free-text answers never count as attempts).
    pub attempts: u32,
    /// A free-text question whose latest answer has no mark yet.
    pub awaiting_mark: bool,
}

/// One team's grades.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamGrade {
    /// The team's id.
    pub team_id: i64,
    /// Its name.
    pub name: String,
    /// Its variant's seed.
    pub seed: i64,
    /// Its members' names.
    pub members: Vec<String>,
    /// Points over all questions.
    pub total: f64,
    /// Per question id.
    pub questions: BTreeMap<String, QuestionGrade>,
}

/// One student's grades: their team's points, their own attempts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudentGrade {
    /// The student's id.
    pub student_id: i64,
    /// Their name.
    pub name: String,
    /// Their LMS id.
    pub student_number: Option<String>,
    /// Their team in this assignment.
    pub team: Option<String>,
    /// Their team's total (0 without a team).
    pub total: f64,
    /// Their team's points per question.
    pub points: BTreeMap<String, f64>,
    /// Attempts this student submitted (that counted).
    pub attempts: u32,
}

/// A wrong answer that several teams gave: the same diagnosed mistake, or the same
/// distance from each team's own key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct WrongAnswer {
    /// One of the texts typed.
    pub answer: String,
    /// The value of the example answer as read (SI), to 3 figures.
    pub value_si: Option<f64>,
    /// For an undiagnosed numeric answer: how far off its team's key, in % of the key,
    /// to 2 figures (what the group shares: +100 is twice the key, -200 its negative).
    pub off_percent: Option<f64>,
    /// How many counted attempts gave it.
    pub count: u32,
    /// The diagnosis kind, if the checker recognised the mistake.
    pub diagnosis: Option<String>,
    /// The diagnosis in words.
    pub diagnosis_message: Option<String>,
}

/// Statistics of one question over the assignment's teams.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuestionStats {
    /// The question's id.
    pub question: String,
    /// Its points.
    pub max_points: f64,
    /// Teams that made a counted attempt (a free-text question: that answered it).
    pub teams_attempted: u32,
    /// Teams that earned points.
    pub teams_correct: u32,
    /// Mean fraction of the points, over all teams (0 for a team that did not try).
    pub mean_score: f64,
    /// Every counted submitted value (SI), in submission order: the distribution.
    pub values: Vec<f64>,
    /// The most common wrong answers (up to 5), most common first.
    pub common_wrong: Vec<WrongAnswer>,
    /// A free-text question: teams whose latest answer awaits a mark (0 otherwise).
    pub awaiting_mark: u32,
}

/// An assignment's gradebook.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Gradebook {
    /// The assignment.
    pub assignment: Assignment,
    /// The question ids, in the worksheet's order.
    pub questions: Vec<String>,
    /// The largest total.
    pub max_total: f64,
    /// Per team.
    pub teams: Vec<TeamGrade>,
    /// Per student of the class (with or without a team).
    pub students: Vec<StudentGrade>,
    /// Per question.
    pub stats: Vec<QuestionStats>,
}

macro_rules! submission_from {
    ($r:expr) => {
        Submission {
            id: $r.try_get("id")?,
            team_id: $r.try_get("team_id")?,
            student_id: $r.try_get("student_id")?,
            student_name: $r.try_get("student_name")?,
            question: $r.try_get("question")?,
            answer: $r.try_get("answer")?,
            status: $r.try_get("status")?,
            counted: $r.try_get("counted")?,
            points: $r.try_get("points")?,
            value_si: $r.try_get("value_si")?,
            diagnosis: $r.try_get("diagnosis")?,
            verdict: serde_json::from_str(&$r.try_get::<String, _>("verdict")?)
                .unwrap_or(serde_json::Value::Null),
            created_at: $r.try_get("created_at")?,
            mark: match $r.try_get::<Option<i64>, _>("mark_id")? {
                Some(id) => Some(Mark {
                    id,
                    submission_id: $r.try_get("id")?,
                    staff_id: $r.try_get("mark_staff_id")?,
                    marked_by: $r.try_get("mark_staff_name")?,
                    points: $r.try_get("mark_points")?,
                    comment: $r.try_get("mark_comment")?,
                    created_at: $r.try_get("mark_created_at")?,
                }),
                None => None,
            },
        }
    };
}

/// Submissions with their student's name and their latest mark (the mark with the
/// largest id, if any, and the display name of the staff member who gave it).
const SUBMISSION_SELECT: &str =
    "SELECT x.id, x.team_id, x.student_id, s.name AS student_name, x.question, x.answer,
        x.status, x.counted, x.points, x.value_si, x.diagnosis, x.verdict, x.created_at,
        mk.id AS mark_id, mk.staff_id AS mark_staff_id, st.display_name AS mark_staff_name,
        mk.points AS mark_points, mk.comment AS mark_comment, mk.created_at AS mark_created_at
 FROM submissions x JOIN students s ON s.id = x.student_id
 LEFT JOIN marks mk ON mk.id = (SELECT MAX(m2.id) FROM marks m2 WHERE m2.submission_id = x.id)
 LEFT JOIN staff st ON st.id = mk.staff_id";

impl Classroom {
    /// Submits `text` as the student's team's answer to `question` of an assignment,
    /// and returns the verdict once the attempt is committed. Refused when the
    /// assignment is not open, the student has no team, the question does not exist or
    /// the text is longer than the worksheet reads.
    pub async fn submit(
        &self,
        student: &StudentSession,
        assignment_id: i64,
        question: &str,
        text: &str,
    ) -> Result<Submitted> {
        let a = self.assignment_for_student(student, assignment_id).await?;
        let now = now_ms();
        if !a.is_open(now) {
            return Err(Error::Closed(if now < a.opens_at {
                "the assignment is not open yet".into()
            } else {
                "the assignment is closed".into()
            }));
        }
        if text.len() > MAX_ANSWER_BYTES {
            return Err(invalid(
                "answer",
                format!("at most {MAX_ANSWER_BYTES} bytes, got {}", text.len()),
            ));
        }
        let ws = self.worksheet_of(&a).await?;
        if ws.question(question).is_none() {
            return Err(invalid(
                "question",
                format!("no question '{}' in this worksheet", truncate(question, 64)),
            ));
        }
        let team_id = self
            .team_of(a.id, student.student_id())
            .await?
            .ok_or_else(|| conflict("team", "join or create a team first"))?;
        let team = self.team_by_id(team_id).await?;
        // Only the roles that hand in answers (the recorder, by default) may.
        let roles = self.roles_of(&a, &team).await?;
        if !roles.may_submit(student.student_id()) {
            return Err(conflict(
                "role",
                format!(
                    "only {} hands in the team's answers: share yours as a draft",
                    roles.submitters()
                ),
            ));
        }
        let key = self.key_of(&a, team.seed).await?;

        let _order = self.hub.order().await;
        let mut tx = self.pool.begin().await?;
        // First a write: the team's lock (see the module comment).
        with_tx!(&mut tx, c => sqlx::query("UPDATE teams SET last_submit_at = $1 WHERE id = $2")
            .bind(now).bind(team_id).execute(c).await?.rows_affected());
        let rows: Vec<(String, String)> = with_tx!(&mut tx, c => sqlx::query(
            "SELECT question, answer FROM submissions WHERE team_id = $1 ORDER BY id")
            .bind(team_id).fetch_all(c).await?.iter()
            .map(|r| Ok((r.try_get("question")?, r.try_get("answer")?)))
            .collect::<Result<Vec<_>>>()?);
        let mut history = History::new();
        for (q, t) in &rows {
            history.push(q, t);
        }
        let verdict = check_answer(&ws, &key, question, &history, text)
            .map_err(|e| invalid("question", e.to_string()))?;
        let json = serde_json::to_string(&verdict)
            .map_err(|e| Error::Internal(format!("verdict as JSON: {e}")))?;
        let status = serde_json::to_value(verdict.status)
            .ok()
            .and_then(|v| v.as_str().map(str::to_string))
            .unwrap_or_default();
        let diagnosis = verdict.diagnosis.as_ref().and_then(|d| {
            serde_json::to_value(d.kind)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
        });
        let id: i64 = with_tx!(&mut tx, c => sqlx::query(
            "INSERT INTO submissions (assignment_id, team_id, student_id, question, answer, status,
                 counted, points, value_si, diagnosis, verdict, created_at)
             VALUES ($1, $2, $3, $4, $5, $6, $7, $8, $9, $10, $11, $12) RETURNING id")
            .bind(a.id).bind(team_id).bind(student.student_id()).bind(question).bind(text)
            .bind(&status).bind(verdict.counted).bind(verdict.points).bind(verdict.value_si)
            .bind(&diagnosis).bind(&json).bind(now)
            .fetch_one(c).await?.try_get("id")?);
        // The room hears of it (the verdict itself is read back through the team's work).
        let event = self
            .bump(
                &mut tx,
                &RoomOf::of_team(&a, team_id),
                Some(Who::student(student)),
                Change::Submitted {
                    question: question.to_string(),
                    status: status.clone(),
                },
            )
            .await?;
        tx.commit().await?;
        self.hub.published(event);
        Ok(Submitted { id, verdict })
    }

    /// The student's team in an assignment with its variant's parameters and every
    /// attempt (all members see all, and who submitted each). The key is not in it:
    /// a verdict carries the key only once its question is closed.
    pub async fn my_team_work(
        &self,
        student: &StudentSession,
        assignment_id: i64,
    ) -> Result<TeamView> {
        let a = self.assignment_for_student(student, assignment_id).await?;
        let team_id = self
            .team_of(a.id, student.student_id())
            .await?
            .ok_or(Error::NotFound { what: "team" })?;
        self.team_view(&a, team_id).await
    }

    /// A team's work by team id, for a student: only their own team's (another
    /// team's id is NotFound).
    pub async fn team_work(&self, student: &StudentSession, team_id: i64) -> Result<TeamView> {
        let assignment_id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT m.assignment_id FROM team_members m WHERE m.team_id = $1 AND m.student_id = $2")
            .bind(team_id).bind(student.student_id()).fetch_optional(p).await?
            .map(|r| r.try_get("assignment_id")).transpose()?);
        let assignment_id = assignment_id.ok_or(Error::NotFound { what: "team" })?;
        let a = self.assignment_for_student(student, assignment_id).await?;
        self.team_view(&a, team_id).await
    }

    /// A team's work, for the staff of its class.
    pub async fn team_work_staff(&self, staff: &Staff, team_id: i64) -> Result<TeamView> {
        let assignment_id: Option<i64> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT assignment_id FROM teams WHERE id = $1")
            .bind(team_id).fetch_optional(p).await?
            .map(|r| r.try_get("assignment_id")).transpose()?);
        let assignment_id = assignment_id.ok_or(Error::NotFound { what: "team" })?;
        let a = self
            .assignment_for_staff(staff, assignment_id)
            .await
            .map_err(|_| Error::NotFound { what: "team" })?;
        self.team_view(&a, team_id).await
    }

    async fn team_view(&self, a: &Assignment, team_id: i64) -> Result<TeamView> {
        let team = self.team_by_id(team_id).await?;
        let ws = self.worksheet_of(a).await?;
        let given = ws.variant(team.seed as u64).given;
        let sql = format!("{SUBMISSION_SELECT} WHERE x.team_id = $1 ORDER BY x.id");
        let submissions = with_pool!(&self.pool, p => {
            let rows = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(team_id).fetch_all(p).await?;
            rows.iter().map(|r| Ok(submission_from!(r))).collect::<Result<Vec<_>>>()?
        });
        Ok(TeamView {
            team,
            given,
            submissions,
        })
    }

    /// Every submission of an assignment, oldest first, with its latest mark.
    pub(crate) async fn submissions_of_assignment(
        &self,
        assignment_id: i64,
    ) -> Result<Vec<Submission>> {
        let sql = format!("{SUBMISSION_SELECT} WHERE x.assignment_id = $1 ORDER BY x.id");
        Ok(with_pool!(&self.pool, p => {
            let rows = sqlx::query(sqlx::AssertSqlSafe(sql)).bind(assignment_id).fetch_all(p).await?;
            rows.iter().map(|r| Ok(submission_from!(r))).collect::<Result<Vec<_>>>()?
        }))
    }

    /// The gradebook of an assignment: per team, per student, per question.
    pub async fn gradebook(&self, staff: &Staff, assignment_id: i64) -> Result<Gradebook> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let ws = self.worksheet_of(&a).await?;
        let teams = self.teams(staff, a.id).await?;
        let students = self.students_of(a.class_id).await?;
        let subs = self.submissions_of_assignment(a.id).await?;
        let questions: Vec<String> = ws.questions.iter().map(|q| q.id.clone()).collect();
        let max_total: f64 = ws.questions.iter().map(|q| q.points).sum();

        let mut per_team: BTreeMap<i64, BTreeMap<String, QuestionGrade>> = BTreeMap::new();
        let mut per_student_attempts: BTreeMap<i64, u32> = BTreeMap::new();
        for s in &subs {
            let g = per_team
                .entry(s.team_id)
                .or_default()
                .entry(s.question.clone())
                .or_default();
            g.points = g.points.max(s.points);
            if s.counted {
                g.attempts += 1;
                *per_student_attempts.entry(s.student_id).or_default() += 1;
            }
        }
        // Free-text questions: the mark of the team's latest answer, or 0 awaiting one.
        for ((team_id, question), s) in latest_text_answers(&ws, &subs) {
            let g = per_team
                .entry(team_id)
                .or_default()
                .entry(question.to_string())
                .or_default();
            g.points = s.mark.as_ref().map_or(0.0, |m| m.points);
            g.awaiting_mark = s.mark.is_none();
        }
        let team_grades: Vec<TeamGrade> = teams
            .iter()
            .map(|t| {
                let mut qs = per_team.remove(&t.id).unwrap_or_default();
                for q in &questions {
                    qs.entry(q.clone()).or_default();
                }
                TeamGrade {
                    team_id: t.id,
                    name: t.name.clone(),
                    seed: t.seed,
                    members: t.members.iter().map(|m| m.name.clone()).collect(),
                    total: qs.values().map(|g| g.points).sum(),
                    questions: qs,
                }
            })
            .collect();
        let student_grades = students
            .iter()
            .map(|s| {
                let tg = teams
                    .iter()
                    .position(|t| t.members.iter().any(|m| m.student_id == s.id))
                    .map(|i| &team_grades[i]);
                StudentGrade {
                    student_id: s.id,
                    name: s.name.clone(),
                    student_number: s.student_number.clone(),
                    team: tg.map(|t| t.name.clone()),
                    total: tg.map_or(0.0, |t| t.total),
                    points: questions
                        .iter()
                        .map(|q| {
                            let p = tg
                                .and_then(|t| t.questions.get(q))
                                .map_or(0.0, |g| g.points);
                            (q.clone(), p)
                        })
                        .collect(),
                    attempts: per_student_attempts.get(&s.id).copied().unwrap_or(0),
                }
            })
            .collect();
        let stats = ws
            .questions
            .iter()
            .map(|q| question_stats(q, &subs, &team_grades))
            .collect();
        Ok(Gradebook {
            assignment: a,
            questions,
            max_total,
            teams: team_grades,
            students: student_grades,
            stats,
        })
    }

    /// The gradebook as CSV, one row per student: `student_id,name,team,total`, then one
    /// column per question (its points), the form LMS gradebook imports read (match on
    /// the student id column). Cells that a spreadsheet would read as a formula are
    /// prefixed with `'`.
    pub async fn gradebook_csv(&self, staff: &Staff, assignment_id: i64) -> Result<String> {
        let g = self.gradebook(staff, assignment_id).await?;
        let mut w = csv::Writer::from_writer(Vec::new());
        let mut header = vec![
            "student_id".to_string(),
            "name".to_string(),
            "team".to_string(),
            format!("total (of {})", fmt_points(g.max_total)),
        ];
        header.extend(g.questions.iter().cloned());
        let csv_err = |e: csv::Error| Error::Internal(format!("csv: {e}"));
        w.write_record(&header).map_err(csv_err)?;
        for s in &g.students {
            let mut row = vec![
                safe_cell(s.student_number.as_deref().unwrap_or("")),
                safe_cell(&s.name),
                safe_cell(s.team.as_deref().unwrap_or("")),
                fmt_points(s.total),
            ];
            row.extend(g.questions.iter().map(|q| fmt_points(s.points[q])));
            w.write_record(&row).map_err(csv_err)?;
        }
        let bytes = w
            .into_inner()
            .map_err(|e| Error::Internal(format!("csv: {e}")))?;
        String::from_utf8(bytes).map_err(|e| Error::Internal(format!("csv: {e}")))
    }
}

fn question_stats(
    q: &dynlab_worksheet::Question,
    subs: &[Submission],
    teams: &[TeamGrade],
) -> QuestionStats {
    let counted: Vec<&Submission> = subs
        .iter()
        .filter(|s| s.question == q.id && s.counted)
        .collect();
    let grades: Vec<QuestionGrade> = teams
        .iter()
        .map(|t| t.questions.get(&q.id).copied().unwrap_or_default())
        .collect();
    let mean_score = if teams.is_empty() || q.points <= 0.0 {
        0.0
    } else {
        grades.iter().map(|g| g.points).sum::<f64>() / (teams.len() as f64 * q.points)
    };
    // Each team has its own numbers, so the same mistake gives each team another value:
    // group a diagnosed answer by its diagnosis, another numeric one by how far off its
    // team's key it is (to 2 figures: a factor of 2 is +100 % for every team), and a
    // choice or an answer without a distance by its text.
    let mut groups: BTreeMap<String, WrongAnswer> = BTreeMap::new();
    let numeric = matches!(q.kind, QuestionKind::Numeric(_));
    for s in counted
        .iter()
        .filter(|s| s.status == "wrong" || s.status == "close")
    {
        let off = s
            .verdict
            .get("off_percent")
            .and_then(serde_json::Value::as_f64)
            .filter(|v| v.is_finite())
            .map(|v| dynlab_worksheet::round_sig(v, 2));
        let group = match (&s.diagnosis, numeric, off) {
            (Some(d), _, _) => format!("diagnosis {d}"),
            (None, true, Some(off)) => format!("off {off:e}"),
            _ => format!("text {}", s.answer.trim().to_lowercase()),
        };
        let e = groups.entry(group).or_insert_with(|| WrongAnswer {
            answer: s.answer.clone(),
            value_si: s.value_si.map(|v| dynlab_worksheet::round_sig(v, 3)),
            off_percent: if s.diagnosis.is_none() { off } else { None },
            count: 0,
            diagnosis: s.diagnosis.clone(),
            diagnosis_message: s
                .verdict
                .pointer("/diagnosis/message")
                .and_then(|m| m.as_str())
                .map(str::to_string),
        });
        e.count += 1;
    }
    let mut common_wrong: Vec<WrongAnswer> = groups.into_values().collect();
    common_wrong.sort_by_key(|w| std::cmp::Reverse(w.count));
    common_wrong.truncate(5);
    // A free-text answer is never a counted attempt: a team that answered has a grade
    // that is marked or awaiting a mark.
    let teams_attempted = match q.kind {
        QuestionKind::Text { .. } => teams
            .iter()
            .filter(|t| {
                subs.iter()
                    .any(|s| s.team_id == t.team_id && s.question == q.id && s.status == RECORDED)
            })
            .count(),
        _ => grades.iter().filter(|g| g.attempts > 0).count(),
    } as u32;
    QuestionStats {
        question: q.id.clone(),
        max_points: q.points,
        teams_attempted,
        teams_correct: grades.iter().filter(|g| g.points > 0.0).count() as u32,
        mean_score,
        values: counted.iter().filter_map(|s| s.value_si).collect(),
        common_wrong,
        awaiting_mark: grades.iter().filter(|g| g.awaiting_mark).count() as u32,
    }
}

/// The status of a free-text answer kept for the staff (check_answer's `Recorded`).
pub(crate) const RECORDED: &str = "recorded";

/// Points as a spreadsheet reads them: up to 4 decimals, no trailing zeros.
pub(crate) fn fmt_points(p: f64) -> String {
    let s = format!("{p:.4}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" { "0".into() } else { s.into() }
}

/// A cell a spreadsheet will not run as a formula (CSV injection: `=`, `+`, `-`, `@`).
fn safe_cell(s: &str) -> String {
    if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        format!("'{s}")
    } else {
        s.to_string()
    }
}

fn truncate(s: &str, n: usize) -> String {
    s.chars().take(n).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn points_and_cells() {
        assert_eq!(fmt_points(2.0), "2");
        assert_eq!(fmt_points(2.0 / 3.0), "0.6667");
        assert_eq!(fmt_points(0.0), "0");
        assert_eq!(safe_cell("=HYPERLINK(\"x\")"), "'=HYPERLINK(\"x\")");
        assert_eq!(safe_cell("Ada"), "Ada");
    }
}
