//! The demo class: a class with people and work in it, so that an instructor trying
//! dynlab sees the roster, the teams, the gradebook, the statistics of wrong answers and
//! the marking queue filled at once, before any student has joined.
//!
//! [`Classroom::create_demo_class`] builds it through the same paths a real class takes:
//! the students join with the class's join code (the crate's join without the rate
//! limit, since fifteen joins from one caller would use up a bucket that protects the
//! codes), form teams with the team codes, and the teams are copied to the second
//! assignment; so every team has its own variant (its seed from the assignment and the
//! team). Every answer goes through [`Classroom::submit`], i.e. through
//! dynlab-worksheet's `check_answer` against the team's own key, and is stored with the
//! verdict it gets. Nothing is faked: the answers are *made from that key*.
//!
//! - A right answer is the key's value written in the question's unit (6 figures).
//! - A wrong answer is the key times 0.71 (or 1.37, 0.44, 1.83: the first that no
//!   diagnosis and no "close" fits; below 1 first, so a percentage stays under 100),
//!   in the question's unit, to 4 figures.
//! - A diagnosed answer is a value the key lists among its mistakes, the ones
//!   `check_answer` diagnoses: first a unit slip when the question is an angle, an
//!   angular speed or a mass (the SI number typed bare where the question's unit is
//!   degrees, rpm or grams: radians read as degrees; the number in degrees, rpm or grams
//!   typed where the unit is SI: rpm read as rad/s), else a model's mistake (the
//!   particle model, Euler's answer, the small-angle period), else a factor of 2 or a
//!   sign; to 4 figures.
//! - A free-text answer is a short paragraph, better or worse, per team; two are marked
//!   by the instructor (one in full, one in part, with comments) and the rest wait in
//!   the queue of [`Classroom::unmarked`].
//!
//! Which team does what follows a fixed rota over the numeric questions (team `i`,
//! numeric question `n`, `(i + n) mod 4`: right; diagnosed then right; wrong then
//! right; wrong and left), so each question has a right, a wrong and a diagnosed
//! attempt and the teams' totals differ. The students' sessions are revoked at the end
//! (their tokens were never shown); the instructor signs in as a student with a name and
//! its rejoin code from [`DemoClass`].
//!
//! The first assignment has the POGIL roles (anyone hands in, since the work above is
//! handed in by every member in turn), and its rooms hold a note per team, a raised
//! hand and a draft, so the live view shows a class at work.
//!
//! The demo is made in many transactions, as a class would be: a failure part way (a
//! database gone) leaves a partial demo class behind, which the instructor can ignore.

use crate::error::{Error, Result, invalid};
use crate::{
    AttemptsPolicy, CatalogEntry, Classroom, NewAssignment, Roles, Staff, StudentSession, now_ms,
};
use dynlab_worksheet::{
    CLOSE_FACTOR, Family, Key, KeyAnswer, Mistake, MistakeKind, NumericSpec, QuestionKind,
    Worksheet, fmt_sig, round_sig, tolerance,
};
use serde::Serialize;
use std::collections::BTreeMap;

/// The demo teams' notes, one per team.
const DEMO_NOTES: [&str; 4] = [
    "Check the units before we hand this in.",
    "We are stuck here: which formula applies?",
    "Mine differs from the plot by a factor of 2.",
    "The skeptic asks: does the small-angle result hold at our amplitude?",
];

/// Demo classes one staff member may make per rate-limit window (10 minutes by
/// default).
pub const DEMO_CLASSES_PER_WINDOW: u32 = 3;

/// The demo class's name.
pub const DEMO_CLASS_NAME: &str = "Demo — Interactive Dynamics";

/// The worksheets the demo prefers, in order: each has free-text questions, an angle or
/// angular-speed question for a unit slip, and a model's mistake (the particle model,
/// Euler's answer). Others of the catalogue stand in when these are missing.
const PREFERRED: [&str; 2] = ["ballistic-pendulum", "elastic-pendulum"];

/// How long the demo's assignments stay open, ms (14 days).
const OPEN_MS: i64 = 14 * 24 * 3600 * 1000;

/// The teams and their members: three of four and one of three.
const TEAMS: [(&str, &[&str]); 4] = [
    (
        "Team Euler",
        &[
            "Amara Okafor",
            "Ben Tanaka",
            "Chloé Martin",
            "Diego Ramírez",
        ],
    ),
    (
        "Team Lagrange",
        &["Elif Yılmaz", "Farah Haddad", "Gus Lindqvist", "Hana Kim"],
    ),
    (
        "Team Noether",
        &["Ivan Petrov", "Jaya Raman", "Kofi Mensah", "Lena Schulz"],
    ),
    (
        "Team Kovalevskaya",
        &["Mateo Rossi", "Nia Williams", "Oscar Nguyen"],
    ),
];

/// A student of the demo class.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DemoStudent {
    /// The name (sign in as them with it, the join code and the rejoin code).
    pub name: String,
    /// Their team (the same in both assignments).
    pub team: String,
    /// Their personal rejoin code.
    pub rejoin_code: String,
}

/// What [`Classroom::create_demo_class`] made.
#[derive(Debug, Clone, PartialEq, Eq, Serialize)]
pub struct DemoClass {
    /// The class's id.
    pub class_id: i64,
    /// Its join code.
    pub join_code: String,
    /// Its two assignments' ids.
    pub assignment_ids: Vec<i64>,
    /// Its students, team by team.
    pub students: Vec<DemoStudent>,
}

impl Classroom {
    /// Creates the demo class, owned by `staff` (its instructor): "Demo — Interactive
    /// Dynamics", two assignments from worksheets of `catalog` (from
    /// [`load_worksheets`](crate::load_worksheets) of the repository's `worksheets/`;
    /// the ballistic and the elastic pendulum when there) open now and for 14 days, 15
    /// students in four teams (4, 4, 4 and 3), and their work: right, wrong and diagnosed
    /// answers, free-text answers marked and awaiting a mark, all checked by the real
    /// checker against each team's key (the `demo` module's comment says how). Refused
    /// naming `catalog` when it holds fewer than two worksheets. A demo class costs
    /// seconds of computing (every team's key): a staff member may make
    /// [`DEMO_CLASSES_PER_WINDOW`] per rate-limit window (429 after).
    pub async fn create_demo_class(
        &self,
        staff: &Staff,
        catalog: &[CatalogEntry],
    ) -> Result<DemoClass> {
        self.throttle_max(&format!("demo:{}", staff.id()), DEMO_CLASSES_PER_WINDOW)
            .await?;
        let mut chosen: Vec<&CatalogEntry> = PREFERRED
            .iter()
            .filter_map(|id| catalog.iter().find(|e| e.id == *id))
            .collect();
        for e in catalog {
            if chosen.len() < 2 && !chosen.iter().any(|c| c.id == e.id) {
                chosen.push(e);
            }
        }
        if chosen.len() < 2 {
            return Err(invalid(
                "catalog",
                format!(
                    "the demo needs two worksheets; the catalogue has {}",
                    catalog.len()
                ),
            ));
        }
        chosen.truncate(2);

        let class = self.create_class(staff, DEMO_CLASS_NAME).await?;
        let now = now_ms();
        let mut assignments = Vec::new();
        for (k, e) in chosen.iter().enumerate() {
            let new = NewAssignment {
                title: None,
                worksheet_toml: e.toml.clone(),
                opens_at: now,
                closes_at: now + OPEN_MS,
                team_size: 4,
                attempts: AttemptsPolicy::Worksheet,
                // The first with the POGIL roles (anyone hands in: the work below is
                // handed in by every member in turn), the second without.
                roles: (k == 0).then(|| Roles {
                    submit: Vec::new(),
                    ..Roles::pogil()
                }),
            };
            assignments.push(self.create_assignment(staff, class.id, &new).await?);
        }

        // The students join and form the first assignment's teams with team codes.
        let mut students = Vec::new();
        let mut teams: Vec<Vec<StudentSession>> = Vec::new();
        for (team, names) in TEAMS {
            let mut members = Vec::new();
            for name in names {
                let joined = self.join_unthrottled(&class.join_code, name, None).await?;
                students.push(DemoStudent {
                    name: name.to_string(),
                    team: team.to_string(),
                    rejoin_code: joined.rejoin_code,
                });
                members.push(joined.student);
            }
            let t = self
                .create_team(&members[0], assignments[0].id, team)
                .await?;
            for m in &members[1..] {
                self.join_team(m, assignments[0].id, &t.code).await?;
            }
            teams.push(members);
        }
        self.copy_teams(staff, assignments[0].id, assignments[1].id)
            .await?;

        // The first assignment's first free-text question: two teams' answers to it
        // are marked below.
        let first_ws = self.worksheet_of(&assignments[0]).await?;
        let to_mark = first_ws
            .questions
            .iter()
            .find(|q| matches!(q.kind, QuestionKind::Text { .. }))
            .map(|q| (q.id.clone(), q.points));
        let mut to_mark_ids: BTreeMap<usize, i64> = BTreeMap::new();

        // Their work, question by question, as each team's key makes it.
        for (k, a) in assignments.iter().enumerate() {
            let ws = self.worksheet_of(a).await?;
            for (i, members) in teams.iter().enumerate() {
                let team_id = self
                    .team_of(a.id, members[0].student_id())
                    .await?
                    .ok_or_else(|| Error::Internal("a demo student without a team".into()))?;
                let seed = self.team_by_id(team_id).await?.seed;
                let key = self.key_of(a, seed).await?;
                for (n, (question, text)) in team_answers(&ws, &key, i).into_iter().enumerate() {
                    let by = &members[n % members.len()];
                    let submitted = self.submit(by, a.id, &question, &text).await?;
                    if k == 0 && to_mark.as_ref().is_some_and(|(q, _)| *q == question) {
                        to_mark_ids.insert(i, submitted.id);
                    }
                }
            }
        }
        if let Some((question, points)) = &to_mark {
            let partly = if question == "properties" {
                "The dowel is not light next to the block: its inertia about the pivot matters."
            } else {
                "Half of it: compare with what the question asks for, part by part."
            };
            let marks = [
                (0, *points, "Complete, and each part argued."),
                (1, points / 2.0, partly),
            ];
            for (team, p, comment) in marks {
                if let Some(&id) = to_mark_ids.get(&team) {
                    self.mark(staff, id, p, Some(comment)).await?;
                }
            }
        }
        // The first assignment's rooms: a note in every team's thread, a draft, a raised
        // hand, so the live view shows them.
        let a0 = &assignments[0];
        let questions: Vec<String> = first_ws.questions.iter().map(|q| q.id.clone()).collect();
        for (i, members) in teams.iter().enumerate() {
            let team_id = self
                .team_of(a0.id, members[0].student_id())
                .await?
                .ok_or_else(|| Error::Internal("a demo student without a team".into()))?;
            let by = &members[1 % members.len()];
            let (room, _, _) = self
                .enter_room(&crate::Caller::Student(by.clone()), team_id)
                .await?;
            let q = &questions[i % questions.len()];
            self.act(
                &room,
                crate::Action::Note {
                    question: q.clone(),
                    text: DEMO_NOTES[i % DEMO_NOTES.len()].into(),
                },
            )
            .await?;
            if i == 1 {
                self.act(
                    &room,
                    crate::Action::Hand {
                        question: Some(q.clone()),
                        raised: true,
                    },
                )
                .await?;
            }
            if let Some(last) = questions.last().filter(|_| i == 2) {
                self.act(
                    &room,
                    crate::Action::Draft {
                        question: last.clone(),
                        text: "about 2 %".into(),
                    },
                )
                .await?;
            }
            self.leave_room(&room).await?;
        }
        // The sessions made by joining were never handed out.
        for s in teams.iter().flatten() {
            self.revoke_student_sessions(staff, s.student_id()).await?;
        }
        Ok(DemoClass {
            class_id: class.id,
            join_code: class.join_code,
            assignment_ids: assignments.iter().map(|a| a.id).collect(),
            students,
        })
    }
}

/// What team `team` (0 to 3) hands in on a worksheet: (question, text), in order.
fn team_answers(ws: &Worksheet, key: &Key, team: usize) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut numeric = 0;
    let mut other = 0;
    for q in &ws.questions {
        let Some(k) = key.answer(&q.id) else {
            continue;
        };
        let mut give = |text: String| out.push((q.id.clone(), text));
        match (&q.kind, &k.answer) {
            (QuestionKind::Numeric(spec), KeyAnswer::Numeric { si, mistakes, .. }) => {
                let right = in_unit(spec, *si, 6);
                match (team + numeric) % 4 {
                    0 => give(right),
                    1 => {
                        give(
                            diagnosed(spec, *si, mistakes)
                                .unwrap_or_else(|| wrong(spec, *si, mistakes)),
                        );
                        give(right);
                    }
                    2 => {
                        give(wrong(spec, *si, mistakes));
                        give(right);
                    }
                    _ => give(wrong(spec, *si, mistakes)),
                }
                numeric += 1;
            }
            (QuestionKind::Choice { choices, .. }, KeyAnswer::Choice { number, .. }) => {
                // Right for three teams of four; the next choice for the fourth.
                let pick = if (team + other) % 4 == 3 {
                    number % choices.len() + 1
                } else {
                    *number
                };
                give(pick.to_string());
                other += 1;
            }
            (QuestionKind::Plot { .. }, KeyAnswer::Plot { plot, .. }) => {
                if (team + other) % 4 != 3 {
                    give(plot.clone());
                }
                other += 1;
            }
            (QuestionKind::Text { .. }, _) => {
                if (team + other) % 4 != 3 {
                    give(text_answer(&q.id, team).to_string());
                }
                other += 1;
            }
            _ => {}
        }
    }
    out
}

/// An SI value written in the question's unit, to `sig` figures.
fn in_unit(spec: &NumericSpec, si: f64, sig: u32) -> String {
    spec.unit.with(&fmt_sig(spec.unit.from_si(si), sig))
}

/// The SI value the checker reads from [`in_unit`]'s text (or from the bare number).
fn read_back(spec: &NumericSpec, si: f64, sig: u32) -> f64 {
    spec.unit.to_si(round_sig(spec.unit.from_si(si), sig))
}

/// True when check_answer would diagnose `value` (SI) as one of `mistakes`.
fn is_diagnosed(spec: &NumericSpec, value: f64, mistakes: &[Mistake]) -> bool {
    mistakes
        .iter()
        .any(|m| (value - m.si).abs() <= tolerance(spec, m.si))
}

/// A wrong answer no diagnosis and no "close" fits.
fn wrong(spec: &NumericSpec, key: f64, mistakes: &[Mistake]) -> String {
    let value = |f: f64| {
        if key == 0.0 {
            spec.unit.to_si(f)
        } else {
            f * key
        }
    };
    let f = [0.71, 1.37, 0.44, 1.83]
        .into_iter()
        .find(|&f| {
            let v = read_back(spec, value(f), 4);
            (v - key).abs() > CLOSE_FACTOR * tolerance(spec, key)
                && !is_diagnosed(spec, v, mistakes)
        })
        .unwrap_or(0.71);
    in_unit(spec, value(f), 4)
}

/// A mistake check_answer diagnoses: a unit slip typed as a bare number where the
/// question's unit invites one, else a model's mistake, else a factor or a sign.
fn diagnosed(spec: &NumericSpec, key: f64, mistakes: &[Mistake]) -> Option<String> {
    use std::f64::consts::PI;
    // The number a student working in the family's other unit types without a unit:
    // SI (rad, rad/s, kg) where the question shows deg, rpm or g; deg, rpm or g where
    // it shows SI.
    let other_unit = match spec.unit.family() {
        Family::Angle => Some(180.0 / PI),
        Family::AngularSpeed => Some(60.0 / (2.0 * PI)),
        Family::Mass => Some(1000.0),
        Family::Other => None,
    };
    if let Some(factor) = other_unit {
        let typed = round_sig(
            if spec.unit.si == 1.0 {
                key * factor
            } else {
                key
            },
            4,
        );
        if is_diagnosed(spec, spec.unit.to_si(typed), mistakes) {
            return Some(fmt_sig(typed, 4));
        }
    }
    // A model's mistake first, then a factor of 2, then a sign (a negative moment of
    // inertia is unlikely); a slip in the other direction (degrees read as radians on a
    // question in degrees) is no one's mistake, so last.
    let rank = |k: MistakeKind| match k {
        MistakeKind::ParticleModel
        | MistakeKind::Euler
        | MistakeKind::Accurate
        | MistakeKind::SmallAngle => 0,
        MistakeKind::Twice | MistakeKind::Half => 1,
        MistakeKind::SignError => 2,
        _ => 3,
    };
    mistakes
        .iter()
        .min_by_key(|m| rank(m.kind))
        .map(|m| in_unit(spec, m.si, 4))
}

/// A team's free-text answer: short paragraphs of the shipped worksheets' questions,
/// better and worse (at most 200 bytes, the checker's limit), and a plain one for any
/// other question.
fn text_answer(question: &str, team: usize) -> &'static str {
    let answers: [&str; 4] = match question {
        "properties" => [
            "Masses of block, dowel and bullet; the dowel's length and the block's size (inertia about the pivot, centre of mass); the bullet's depth below the pivot; the largest swing angle.",
            "The block's and the bullet's masses and the swing angle. The dowel is light, so we leave it out.",
            "All the masses and the length of the pendulum: the speed comes from energy conservation in the swing.",
            "The masses, and the angle from the video.",
        ],
        "compare_device" => [
            "Ours is about 4 % above the device's. The particle model is further off; reading φ_max from 30 frame/s video is our largest error.",
            "The device read lower; friction at the pivot and air drag slow the pendulum, so we overestimate.",
            "Close to the device. The difference is measurement error.",
            "We did not get a reading from the device.",
        ],
        "eom" => [
            "R'' = R θ'^2 + g sin θ − (k/m)(R − L0); θ'' = (g cos θ − 2 R' θ')/R. At t = 0: R = R0, θ = 0, R' = θ' = 0.",
            "From T = ½m(R'^2 + R^2 θ'^2), V = −m g R sin θ + ½k(R − L0)^2 and Lagrange's equations; released from rest at R0, θ = 0.",
            "m R'' = −k(R − L0) + m g sin θ along the rod, and R θ'' = g cos θ across it. Starts at rest.",
            "Newton's second law in polar coordinates.",
        ],
        _ => [
            "Our numbers agree with the model to within what we can measure; the largest difference comes from the simplifications.",
            "The model leaves out friction, which explains most of the difference we see.",
            "It depends on the parameters of our variant.",
            "We ran out of time on this one.",
        ],
    };
    answers[team % 4]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_text_answer_fits_the_checker() {
        for q in ["properties", "compare_device", "eom", "other"] {
            for team in 0..4 {
                let t = text_answer(q, team);
                assert!(
                    t.len() <= dynlab_worksheet::MAX_ANSWER_BYTES,
                    "{q} {team}: {}",
                    t.len()
                );
            }
        }
        let members: usize = TEAMS.iter().map(|(_, m)| m.len()).sum();
        assert_eq!(members, 15);
    }
}
