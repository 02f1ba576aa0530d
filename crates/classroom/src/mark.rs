//! Marking free-text answers.
//!
//! A worksheet's free-text questions (`type = "text"`, [`QuestionKind::Text`]) ask for an
//! interpretation: dynlab-worksheet records the answer and gives no verdict, and the
//! class's instructor or a TA marks it with [`Classroom::mark`]: points from 0 to the
//! question's, an optional comment, who and when. [`Classroom::unmarked`] is the queue:
//! each team's latest answer to each free-text question that has no mark yet.
//!
//! **Which answer counts.** A team may hand in a free-text answer as often as it likes
//! (the checker records each), so the gradebook counts the mark of the team's *latest*
//! recorded answer, and 0 while that answer has no mark: a team that rewrites its
//! answer after a mark puts it back in the queue. A mark on an earlier answer stays
//! with that answer, so the team still sees it beside the text it was given for.
//!
//! **History is kept.** A mark is a row of its own (the `marks` table), never updated:
//! marking a submission again adds a row, and the latest row is the mark (the gradebook
//! and the team see only it). The earlier rows are the history of a regrade, kept as the
//! submissions are, and exported with the class.

use crate::db::with_pool;
use crate::error::{Error, Result, invalid};
use crate::work::{RECORDED, Submission, fmt_points};
use crate::{Classroom, Staff, now_ms};
use dynlab_worksheet::{QuestionKind, Worksheet};
use serde::Serialize;
use sqlx::Row;
use std::collections::BTreeMap;

/// The longest comment on a mark, in characters.
pub const MAX_COMMENT: usize = 2000;

/// A staff member's mark of a free-text answer, as the team and the staff see it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mark {
    /// Its id (a later mark of the same submission has a larger one).
    pub id: i64,
    /// The submission it marks.
    pub submission_id: i64,
    /// Who marked it.
    pub staff_id: i64,
    /// Their display name, as the team sees it.
    pub marked_by: String,
    /// Points given, 0 to the question's points.
    pub points: f64,
    /// The comment for the team, if any.
    pub comment: Option<String>,
    /// When, Unix ms.
    pub created_at: i64,
}

impl Classroom {
    /// Marks a team's free-text answer: `points` from 0 to the question's points, and an
    /// optional comment for the team (up to [`MAX_COMMENT`] characters; line breaks
    /// allowed). Any staff member of the submission's class may mark (a TA too); another
    /// class's submission is [`Error::NotFound`]. A submission of a question that is not
    /// free text, or an answer that was not recorded (an empty one), is refused naming
    /// `submission`; points out of range naming `points`. Marking the same submission
    /// again replaces its mark; the earlier one is kept as history (module comment).
    pub async fn mark(
        &self,
        staff: &Staff,
        submission_id: i64,
        points: f64,
        comment: Option<&str>,
    ) -> Result<Mark> {
        let row: Option<(i64, String, String)> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT x.assignment_id, x.question, x.status FROM submissions x
             JOIN assignments a ON a.id = x.assignment_id
             JOIN class_staff cs ON cs.class_id = a.class_id
             WHERE x.id = $1 AND cs.staff_id = $2")
            .bind(submission_id).bind(staff.id()).fetch_optional(p).await?
            .map(|r| -> Result<_, sqlx::Error> {
                Ok((r.try_get("assignment_id")?, r.try_get("question")?, r.try_get("status")?))
            }).transpose()?);
        let (assignment_id, question, status) =
            row.ok_or(Error::NotFound { what: "submission" })?;
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let ws = self.worksheet_of(&a).await?;
        let q = ws.question(&question).ok_or_else(|| {
            Error::Internal(format!(
                "submission {submission_id}: question '{question}' is not in its worksheet"
            ))
        })?;
        if !matches!(q.kind, QuestionKind::Text { .. }) {
            return Err(invalid(
                "submission",
                format!(
                    "question '{}' is not a free-text question: the checker marks it",
                    q.id
                ),
            ));
        }
        if status != RECORDED {
            return Err(invalid(
                "submission",
                "this answer was not recorded (it was empty): there is nothing to mark",
            ));
        }
        if !(points.is_finite() && (0.0..=q.points).contains(&points)) {
            return Err(invalid(
                "points",
                format!(
                    "0 to {} (the question's points), got {points}",
                    fmt_points(q.points)
                ),
            ));
        }
        let comment = check_comment(comment)?;
        let now = now_ms();
        let id: i64 = with_pool!(&self.pool, p => sqlx::query(
            "INSERT INTO marks (submission_id, staff_id, points, comment, created_at)
             VALUES ($1, $2, $3, $4, $5) RETURNING id")
            .bind(submission_id).bind(staff.id()).bind(points).bind(&comment).bind(now)
            .fetch_one(p).await?.try_get("id")?);
        Ok(Mark {
            id,
            submission_id,
            staff_id: staff.id(),
            marked_by: staff.display_name().to_string(),
            points,
            comment,
            created_at: now,
        })
    }

    /// What is left to mark in an assignment: each team's latest recorded answer to each
    /// free-text question, when it has no mark yet, oldest first (the order they came in).
    pub async fn unmarked(&self, staff: &Staff, assignment_id: i64) -> Result<Vec<Submission>> {
        let a = self.assignment_for_staff(staff, assignment_id).await?;
        let ws = self.worksheet_of(&a).await?;
        let subs = self.submissions_of_assignment(a.id).await?;
        let mut queue: Vec<Submission> = latest_text_answers(&ws, &subs)
            .into_values()
            .filter(|s| s.mark.is_none())
            .cloned()
            .collect();
        queue.sort_by_key(|s| s.id);
        Ok(queue)
    }
}

/// Each team's latest recorded answer to each free-text question of `ws`, by (team,
/// question), from an assignment's submissions in id order.
pub(crate) fn latest_text_answers<'s>(
    ws: &Worksheet,
    subs: &'s [Submission],
) -> BTreeMap<(i64, &'s str), &'s Submission> {
    let mut latest = BTreeMap::new();
    for s in subs {
        let text = ws
            .question(&s.question)
            .is_some_and(|q| matches!(q.kind, QuestionKind::Text { .. }));
        if text && s.status == RECORDED {
            // Later ids overwrite earlier ones.
            latest.insert((s.team_id, s.question.as_str()), s);
        }
    }
    latest
}

/// A comment trimmed, empty as none, at most [`MAX_COMMENT`] characters, no control
/// characters but line breaks and tabs.
fn check_comment(comment: Option<&str>) -> Result<Option<String>> {
    let Some(c) = comment.map(str::trim).filter(|c| !c.is_empty()) else {
        return Ok(None);
    };
    let n = c.chars().count();
    if n > MAX_COMMENT {
        return Err(invalid(
            "comment",
            format!("at most {MAX_COMMENT} characters, got {n}"),
        ));
    }
    if c.chars()
        .any(|ch| ch.is_control() && !matches!(ch, '\n' | '\r' | '\t'))
    {
        return Err(invalid(
            "comment",
            "must not contain control characters (line breaks and tabs are fine)",
        ));
    }
    Ok(Some(c.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn comments_are_trimmed_bounded_and_printable() {
        assert_eq!(check_comment(None).unwrap(), None);
        assert_eq!(check_comment(Some("  \n ")).unwrap(), None);
        assert_eq!(
            check_comment(Some(" Good.\nBut see §3. "))
                .unwrap()
                .as_deref(),
            Some("Good.\nBut see §3.")
        );
        // 2000 characters of two bytes each pass; one more does not.
        assert!(check_comment(Some(&"é".repeat(MAX_COMMENT))).is_ok());
        let long = check_comment(Some(&"é".repeat(MAX_COMMENT + 1))).unwrap_err();
        assert_eq!(long.field(), Some("comment"));
        assert!(check_comment(Some("bell\u{7}")).is_err());
    }
}
