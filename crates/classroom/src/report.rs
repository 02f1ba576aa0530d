//! A team's record of an assignment, for its printable report (issue 22): the team and
//! its members' roles (with the staff's changes of them), its notes per question and the
//! staff's messages to it. The web layer adds the team's worksheet, variant and
//! attempts (with the verdicts a student may see, or whole for the staff).

use crate::db::with_pool;
use crate::error::{Error, Result};
use crate::roles::TeamRoles;
use crate::room::{Message, Note};
use crate::{Assignment, Caller, Classroom, Team};
use serde::Serialize;
use sqlx::Row;
use std::collections::BTreeMap;

/// Roles the staff gave a team, as one change of its history.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RoleChange {
    /// Each member's roles, by student id.
    pub roles: BTreeMap<i64, Vec<String>>,
    /// Who gave them.
    pub by: String,
    /// When, Unix ms.
    pub at: i64,
}

/// What a team's report holds besides its attempts.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TeamRecord {
    /// The assignment.
    pub assignment: Assignment,
    /// The team and its members.
    pub team: Team,
    /// Its roles now.
    pub roles: TeamRoles,
    /// The staff's changes of its roles, oldest first.
    pub role_changes: Vec<RoleChange>,
    /// Its notes, oldest first.
    pub notes: Vec<Note>,
    /// The staff's messages to it and to every team.
    pub messages: Vec<Message>,
}

impl Classroom {
    /// A team's record: for one of its members, or the staff of its class (another
    /// team's id is NotFound).
    pub async fn team_record(&self, caller: &Caller, team_id: i64) -> Result<TeamRecord> {
        let assignment = match caller {
            Caller::Student(s) => self.assignment_of_member(s, team_id).await?,
            Caller::Staff(s) => self.team_for_staff(s, team_id).await?.0,
        };
        let team = self.team_by_id(team_id).await?;
        let roles = self.roles_of(&assignment, &team).await?;
        let changes: Vec<(String, String, i64)> = with_pool!(&self.pool, p => {
            let rows = sqlx::query(
                "SELECT r.roles, st.display_name, r.created_at FROM team_roles r
                 JOIN staff st ON st.id = r.staff_id WHERE r.team_id = $1 ORDER BY r.id")
                .bind(team_id).fetch_all(p).await?;
            rows.iter().map(|r| Ok((r.try_get("roles")?, r.try_get("display_name")?, r.try_get("created_at")?)))
                .collect::<Result<Vec<_>>>()?
        });
        let role_changes = changes
            .into_iter()
            .map(|(text, by, at)| {
                Ok(RoleChange {
                    roles: serde_json::from_str(&text).map_err(|e| {
                        Error::Internal(format!("stored team roles unreadable: {e}"))
                    })?,
                    by,
                    at,
                })
            })
            .collect::<Result<Vec<_>>>()?;
        let notes = {
            let mut tx = self.pool.begin_read().await?;
            let notes = self.notes_in(&mut tx, team_id).await?;
            tx.commit().await?;
            notes
        };
        let messages = self.messages_of(assignment.id, Some(team_id)).await?;
        Ok(TeamRecord {
            assignment,
            team,
            roles,
            role_changes,
            notes,
            messages,
        })
    }
}
