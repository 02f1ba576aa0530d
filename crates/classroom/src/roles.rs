//! Roles in a team (the POGIL set by default): who holds which, who may hand in answers.
//!
//! An assignment's [`Roles`] name the roles in the order they are handed out, the roles
//! whose holders may hand in answers (`submit`; empty: every member), and what a team
//! smaller than the list does (a member doubles up, or the last roles are left out).
//!
//! **Rotation.** Unless the staff gave a team its roles, a team's roles follow from its
//! members and the assignment's place among the class's assignments with roles: the
//! members sorted by student id, role `j` goes to member `(j + k) mod n`, where `k` counts
//! the class's earlier assignments with roles. A team that stays together therefore
//! rotates: whoever was the recorder last time is the skeptic this time. A member beyond
//! the roles' count shares the role of the member `R` places before them.
//!
//! **The staff's roles** ([`Classroom::set_roles`]) are stored as a new row each time
//! (`team_roles`, never updated: the history). They hold while the team's members are
//! the ones they were given to; a team that changed since goes back to the rotation.
//! Every role that may hand in answers is always held by someone, so a team can always
//! answer.

use crate::db::{with_pool, with_tx};
use crate::error::{Error, Result, conflict, invalid};
use crate::{Assignment, Classroom, Staff, Team, now_ms};
use serde::{Deserialize, Serialize};
use sqlx::Row;
use std::collections::BTreeMap;

/// The POGIL roles, in the order they are handed out.
pub const POGIL_ROLES: [&str; 4] = ["manager", "recorder", "skeptic", "spokesperson"];
/// The most roles an assignment may name.
pub const MAX_ROLES: usize = 8;
/// The longest role name, in characters.
pub const MAX_ROLE_NAME: usize = 32;

/// What a team smaller than the list of roles does.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum SmallTeam {
    /// Every role is held: members take more than one.
    #[default]
    Double,
    /// Roles past the team's size are left out (except those that hand in answers).
    LeaveOut,
}

/// An assignment's roles.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roles {
    /// The roles, in the order they are handed out (the first ones are never left out).
    pub names: Vec<String>,
    /// The roles whose holders may hand in answers; empty: every member.
    #[serde(default)]
    pub submit: Vec<String>,
    /// A team smaller than `names`.
    #[serde(default)]
    pub small_team: SmallTeam,
}

impl Roles {
    /// Manager, recorder, skeptic, spokesperson; only the recorder hands in answers.
    pub fn pogil() -> Roles {
        Roles {
            names: POGIL_ROLES.iter().map(|s| s.to_string()).collect(),
            submit: vec!["recorder".into()],
            small_team: SmallTeam::Double,
        }
    }

    /// Checks the names (1 to [`MAX_ROLES`], distinct, short, lowercase words) and that
    /// every `submit` role is one of them.
    pub fn check(&self) -> Result<()> {
        if self.names.is_empty() || self.names.len() > MAX_ROLES {
            return Err(invalid(
                "roles.names",
                format!("1 to {MAX_ROLES} roles, got {}", self.names.len()),
            ));
        }
        for (i, n) in self.names.iter().enumerate() {
            let ok = !n.is_empty()
                && n.chars().count() <= MAX_ROLE_NAME
                && n.chars()
                    .all(|c| c.is_ascii_lowercase() || c.is_ascii_digit() || c == '-');
            if !ok {
                return Err(invalid(
                    "roles.names",
                    format!(
                        "'{}': a role is 1 to {MAX_ROLE_NAME} lowercase letters, digits or '-'",
                        n.chars().take(40).collect::<String>()
                    ),
                ));
            }
            if self.names[..i].contains(n) {
                return Err(invalid("roles.names", format!("'{n}' is named twice")));
            }
        }
        if let Some(s) = self.submit.iter().find(|s| !self.names.contains(s)) {
            return Err(invalid(
                "roles.submit",
                format!(
                    "'{}' is not one of the roles",
                    s.chars().take(40).collect::<String>()
                ),
            ));
        }
        Ok(())
    }

    pub(crate) fn to_column(roles: Option<&Roles>) -> Option<String> {
        roles.map(|r| serde_json::to_string(r).unwrap_or_default())
    }

    pub(crate) fn from_column(text: Option<String>) -> Result<Option<Roles>> {
        text.map(|t| {
            serde_json::from_str(&t)
                .map_err(|e| Error::Internal(format!("stored roles unreadable: {e}")))
        })
        .transpose()
    }

    /// The roles of `n` members (sorted by student id) at rotation `k`: one list per
    /// member (see the module comment).
    pub fn rotate(&self, n: usize, k: usize) -> Vec<Vec<String>> {
        let mut out = vec![Vec::new(); n];
        if n == 0 {
            return out;
        }
        let r = self.names.len();
        for (j, name) in self.names.iter().enumerate() {
            if j >= n && self.small_team == SmallTeam::LeaveOut && !self.submit.contains(name) {
                continue;
            }
            out[(j + k) % n].push(name.clone());
        }
        // Members beyond the roles' count share the role of the member R places before.
        for m in r..n {
            let shared = self.names[m % r].clone();
            out[(m + k) % n].push(shared);
        }
        out
    }
}

/// A member with their roles.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct MemberRoles {
    /// The student.
    pub student_id: i64,
    /// Their name.
    pub name: String,
    /// Their roles this assignment (empty when the assignment has none).
    pub roles: Vec<String>,
}

/// A team's roles and where they came from.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct TeamRoles {
    /// `rotation`, `staff` (given by the staff) or `none` (the assignment has no roles).
    pub source: String,
    /// Per member, by name.
    pub members: Vec<MemberRoles>,
    /// The roles that may hand in answers (empty: every member).
    pub submit: Vec<String>,
}

impl TeamRoles {
    /// True when `student_id` may hand in answers.
    pub fn may_submit(&self, student_id: i64) -> bool {
        self.submit.is_empty()
            || self.members.iter().any(|m| {
                m.student_id == student_id && m.roles.iter().any(|r| self.submit.contains(r))
            })
    }

    /// Who holds the roles that hand in answers, as words ("the recorder, Ada").
    pub fn submitters(&self) -> String {
        let holders: Vec<&str> = self
            .members
            .iter()
            .filter(|m| m.roles.iter().any(|r| self.submit.contains(r)))
            .map(|m| m.name.as_str())
            .collect();
        format!("the {} ({})", self.submit.join(" or "), holders.join(", "))
    }
}

impl Classroom {
    /// A team's roles now (see the module comment).
    pub(crate) async fn roles_of(&self, a: &Assignment, team: &Team) -> Result<TeamRoles> {
        let Some(policy) = &a.roles else {
            return Ok(TeamRoles {
                source: "none".into(),
                members: team
                    .members
                    .iter()
                    .map(|m| MemberRoles {
                        student_id: m.student_id,
                        name: m.name.clone(),
                        roles: Vec::new(),
                    })
                    .collect(),
                submit: Vec::new(),
            });
        };
        let mut members = team.members.clone();
        members.sort_by_key(|m| m.student_id);
        let given: Option<String> = with_pool!(&self.pool, p => sqlx::query(
            "SELECT roles FROM team_roles WHERE team_id = $1 ORDER BY id DESC LIMIT 1")
            .bind(team.id).fetch_optional(p).await?.map(|r| r.try_get("roles")).transpose()?);
        if let Some(text) = given {
            let map: BTreeMap<i64, Vec<String>> = serde_json::from_str(&text)
                .map_err(|e| Error::Internal(format!("stored team roles unreadable: {e}")))?;
            let same = map.len() == members.len()
                && members.iter().all(|m| map.contains_key(&m.student_id));
            if same {
                return Ok(TeamRoles {
                    source: "staff".into(),
                    members: members
                        .iter()
                        .map(|m| MemberRoles {
                            student_id: m.student_id,
                            name: m.name.clone(),
                            roles: map[&m.student_id].clone(),
                        })
                        .collect(),
                    submit: policy.submit.clone(),
                });
            }
        }
        let earlier: i64 = with_pool!(&self.pool, p => sqlx::query(
            "SELECT COUNT(*) AS n FROM assignments WHERE class_id = $1 AND id < $2 AND roles IS NOT NULL")
            .bind(a.class_id).bind(a.id).fetch_one(p).await?.try_get("n")?);
        let lists = policy.rotate(members.len(), earlier.max(0) as usize);
        Ok(TeamRoles {
            source: "rotation".into(),
            members: members
                .iter()
                .zip(lists)
                .map(|(m, roles)| MemberRoles {
                    student_id: m.student_id,
                    name: m.name.clone(),
                    roles,
                })
                .collect(),
            submit: policy.submit.clone(),
        })
    }

    /// Gives a team's members their roles (the class's staff, at any time): every
    /// current member listed, each role one of the assignment's, every role that hands
    /// in answers held. Stored as a new row (the old ones are the history); the room
    /// hears of it.
    pub async fn set_roles(
        &self,
        staff: &Staff,
        team_id: i64,
        roles: &BTreeMap<i64, Vec<String>>,
    ) -> Result<TeamRoles> {
        let (a, team) = self.team_for_staff(staff, team_id).await?;
        let Some(policy) = &a.roles else {
            return Err(conflict("roles", "this assignment has no roles"));
        };
        for m in &team.members {
            if !roles.contains_key(&m.student_id) {
                return Err(invalid("roles", format!("no roles given for {}", m.name)));
            }
        }
        for (id, list) in roles {
            if !team.members.iter().any(|m| m.student_id == *id) {
                return Err(invalid(
                    "roles",
                    format!("student {id} is not in this team"),
                ));
            }
            if list.len() > MAX_ROLES {
                return Err(invalid("roles", format!("at most {MAX_ROLES} roles each")));
            }
            if let Some(r) = list.iter().find(|r| !policy.names.contains(r)) {
                return Err(invalid(
                    "roles",
                    format!(
                        "'{}' is not a role of this assignment ({})",
                        r.chars().take(40).collect::<String>(),
                        policy.names.join(", ")
                    ),
                ));
            }
        }
        if let Some(missing) = policy
            .submit
            .iter()
            .find(|s| !roles.values().any(|l| l.contains(s)))
        {
            return Err(invalid(
                "roles",
                format!("someone must be the {missing}: only the {missing} hands in answers"),
            ));
        }
        let text = serde_json::to_string(roles)
            .map_err(|e| Error::Internal(format!("roles as JSON: {e}")))?;
        let now = now_ms();
        let room = crate::room::RoomOf::of_team(&a, team.id);
        let _order = self.hub.order().await;
        let mut tx = self.pool.begin().await?;
        with_tx!(&mut tx, c => sqlx::query(
            "INSERT INTO team_roles (team_id, roles, staff_id, created_at) VALUES ($1, $2, $3, $4)")
            .bind(team.id).bind(&text).bind(staff.id()).bind(now).execute(c).await?.rows_affected());
        let given = TeamRoles {
            source: "staff".into(),
            members: {
                let mut ms: Vec<MemberRoles> = team
                    .members
                    .iter()
                    .map(|m| MemberRoles {
                        student_id: m.student_id,
                        name: m.name.clone(),
                        roles: roles[&m.student_id].clone(),
                    })
                    .collect();
                ms.sort_by_key(|m| m.student_id);
                ms
            },
            submit: policy.submit.clone(),
        };
        let who = crate::room::Who::staff(staff);
        let event = self
            .bump(
                &mut tx,
                &room,
                Some(who),
                crate::room::Change::Roles {
                    roles: given.clone(),
                },
            )
            .await?;
        tx.commit().await?;
        self.hub.published(event);
        Ok(given)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn names(lists: &[Vec<String>]) -> Vec<String> {
        lists.iter().map(|l| l.join("+")).collect()
    }

    #[test]
    fn four_roles_in_teams_of_two_to_five() {
        let r = Roles::pogil();
        assert_eq!(
            names(&r.rotate(4, 0)),
            ["manager", "recorder", "skeptic", "spokesperson"]
        );
        // The next assignment: everyone moves on one role.
        assert_eq!(
            names(&r.rotate(4, 1)),
            ["spokesperson", "manager", "recorder", "skeptic"]
        );
        assert_eq!(
            names(&r.rotate(3, 0)),
            ["manager+spokesperson", "recorder", "skeptic"]
        );
        assert_eq!(
            names(&r.rotate(2, 0)),
            ["manager+skeptic", "recorder+spokesperson"]
        );
        assert_eq!(
            names(&r.rotate(5, 0)),
            ["manager", "recorder", "skeptic", "spokesperson", "manager"]
        );
        assert_eq!(
            names(&r.rotate(1, 3)),
            ["manager+recorder+skeptic+spokesperson"]
        );
        assert!(r.rotate(0, 0).is_empty());
    }

    #[test]
    fn leave_out_keeps_the_roles_that_submit() {
        let r = Roles {
            small_team: SmallTeam::LeaveOut,
            ..Roles::pogil()
        };
        assert_eq!(names(&r.rotate(2, 0)), ["manager", "recorder"]);
        // The recorder is third in this list: a team of two still has one.
        let r = Roles {
            names: ["manager", "skeptic", "recorder"]
                .map(String::from)
                .to_vec(),
            ..r
        };
        assert_eq!(names(&r.rotate(2, 0)), ["manager+recorder", "skeptic"]);
    }

    #[test]
    fn every_role_held_for_every_size_and_rotation() {
        let r = Roles::pogil();
        for n in 1..=6 {
            for k in 0..6 {
                let lists = r.rotate(n, k);
                for name in &r.names {
                    assert!(lists.iter().any(|l| l.contains(name)), "{name} n={n} k={k}");
                }
                assert!(lists.iter().all(|l| !l.is_empty()), "n={n} k={k}");
            }
        }
    }

    #[test]
    fn checks_names() {
        assert!(Roles::pogil().check().is_ok());
        let bad = Roles {
            names: vec!["Manager".into()],
            submit: vec![],
            small_team: SmallTeam::Double,
        };
        assert!(bad.check().unwrap_err().to_string().contains("lowercase"));
        let bad = Roles {
            submit: vec!["scribe".into()],
            ..Roles::pogil()
        };
        assert_eq!(
            bad.check().unwrap_err().to_string(),
            "roles.submit: 'scribe' is not one of the roles"
        );
    }
}
