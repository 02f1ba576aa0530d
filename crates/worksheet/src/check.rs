//! Checking one answer: [`check_answer`], a pure function of the worksheet, the key, the
//! team's history and the typed text.
//!
//! The history holds what the team typed before, per question, in order; it is replayed
//! to know how many attempts have been used and whether the question is already closed,
//! so the caller stores texts and nothing else (no counters that could drift from the
//! rules). An answer that cannot be read (not a number, a wrong dimension, not one of the
//! choices) is explained and costs no attempt; every other answer costs one.
//!
//! The order of the tests for a number `a` against the key `k`, with the tolerance
//! `tol(x) = atol + rtol·|x|` (widened to half a unit of the last significant figure
//! when the question asks for figures):
//!
//! 1. `|a − k| ≤ tol(k)`: correct.
//! 2. error carried forward: the question's expression evaluated with the team's own
//!    earlier answers in place of the names the worksheet lists; within its tolerance:
//!    correct, saying so.
//! 3. a mistake: `|a − m| ≤ tol(m)` for a value `m` of the key's mistakes (the closest
//!    one if several): wrong, with the diagnosis. Since 1. failed, a diagnosis never
//!    fires on a right answer.
//! 4. `|a − k| ≤ 5 tol(k)`: close, saying how far off in % and what the tolerance is.
//! 5. wrong.

use crate::key::{Key, KeyAnswer, MistakeKind, evaluate, letter, tolerance};
use crate::sheet::{NumericSpec, Question, QuestionKind, Worksheet};
use dynlab_activities::param::fmt_num;
use serde::Serialize;
use std::collections::BTreeMap;

/// The longest answer text read.
pub const MAX_ANSWER_BYTES: usize = 200;
/// How many tolerances off an answer may be and still be called close.
pub const CLOSE_FACTOR: f64 = 5.0;

/// What a team typed before, per question, in order.
#[derive(Debug, Clone, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct History {
    /// Question id → the texts typed, oldest first.
    pub answers: BTreeMap<String, Vec<String>>,
}

impl History {
    /// An empty history.
    pub fn new() -> Self {
        Self::default()
    }

    /// Records that `text` was typed for `question`.
    pub fn push(&mut self, question: &str, text: &str) {
        self.answers
            .entry(question.to_string())
            .or_default()
            .push(text.to_string());
    }

    /// What was typed for `question`, oldest first.
    pub fn attempts(&self, question: &str) -> &[String] {
        self.answers.get(question).map_or(&[], Vec::as_slice)
    }
}

/// The verdict's kind.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Within the tolerance (or consistent with an earlier answer, when carried forward).
    Correct,
    /// Off by less than [`CLOSE_FACTOR`] tolerances: counts as a wrong attempt.
    Close,
    /// Wrong (perhaps with a diagnosis).
    Wrong,
    /// Could not be read: no attempt used.
    Invalid,
    /// A free-text answer, kept for the instructor: no automatic verdict.
    Recorded,
    /// The question was already answered correctly: nothing counted.
    AlreadyCorrect,
    /// Every attempt is used: nothing counted.
    NoAttemptsLeft,
}

/// A diagnosed mistake.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Diagnosis {
    /// Which mistake.
    pub kind: MistakeKind,
    /// In words.
    pub message: String,
}

/// The verdict on one answer.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Verdict {
    /// The question's id.
    pub question: String,
    /// What kind of verdict.
    pub status: Status,
    /// The verdict in plain words.
    pub message: String,
    /// The mistake the numbers show, if any.
    pub diagnosis: Option<Diagnosis>,
    /// True when this answer used an attempt.
    pub counted: bool,
    /// Which attempt this was (from 1), when it counted.
    pub attempt: Option<u32>,
    /// Attempts left after this answer.
    pub attempts_left: u32,
    /// Attempts the question allows.
    pub attempts: u32,
    /// The fraction of the points earned on this question so far.
    pub credit: f64,
    /// The points earned on this question so far.
    pub points: f64,
    /// The points of the question.
    pub max_points: f64,
    /// The answer as read, SI (numeric questions).
    pub value_si: Option<f64>,
    /// How far off, in % of the key (numeric questions with a non-zero key).
    pub off_percent: Option<f64>,
    /// The tolerance, in % of the key.
    pub tolerance_percent: Option<f64>,
    /// The earlier question whose answer this one was accepted as consistent with.
    pub carried_forward: Option<String>,
    /// The key, once the question is closed (right, or no attempts left).
    pub key: Option<String>,
}

/// Why an answer could not be checked at all (a question or key that does not belong
/// to the worksheet): the caller's mistake, not the team's.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CheckError {
    /// No question has this id.
    #[error("no question '{id}'; the questions are {}", known.join(", "))]
    UnknownQuestion {
        /// The id asked for.
        id: String,
        /// The worksheet's question ids.
        known: Vec<String>,
    },
    /// The key is of another worksheet, or lacks the question.
    #[error("the key of worksheet '{key}' has no answer to question '{id}' of worksheet '{sheet}'")]
    KeyMismatch {
        /// The question.
        id: String,
        /// The key's worksheet.
        key: String,
        /// The worksheet's id.
        sheet: String,
    },
}

/// How one answer is judged, before attempts are counted.
enum Judged {
    Invalid(String),
    Recorded,
    Right {
        carried: Option<String>,
        value: Option<f64>,
    },
    Close {
        value: f64,
    },
    Wrong {
        value: Option<f64>,
        diagnosis: Option<Diagnosis>,
        shown: Option<String>,
    },
}

/// Checks `text`, the team's answer to question `question_id`, against `key` (the key of
/// the team's variant of `ws`), given what the team typed before (`history`, which
/// should not yet contain `text`). Pure: no I/O, no clock, the same verdict every time.
///
/// ```
/// use dynlab_worksheet::{History, Status, Worksheet, check_answer};
/// let ws = Worksheet::load(r#"
/// [worksheet]
/// id = "demo"
/// activity = "pendulum-g"
/// [[questions]]
/// id = "T"
/// text = "The small-angle period of the 5 m pendulum?"
/// value = "period_small"
/// unit = "s"
/// "#).unwrap();
/// let key = ws.key(1).unwrap();
/// let t = 2.0 * std::f64::consts::PI * (5.0f64 / 9.81).sqrt();
/// let mut history = History::new();
/// let v = check_answer(&ws, &key, "T", &history, "4.5 ft").unwrap();
/// assert_eq!(v.status, Status::Invalid);
/// assert!(!v.counted);
/// let v = check_answer(&ws, &key, "T", &history, &format!("{} min", t / 60.0)).unwrap();
/// assert_eq!(v.status, Status::Correct);
/// assert_eq!(v.credit, 1.0);
/// history.push("T", &format!("{}", 2.0 * t));
/// let v = check_answer(&ws, &key, "T", &history, &format!("{t}")).unwrap();
/// assert_eq!((v.status, v.attempt), (Status::Correct, Some(2)));
/// assert!((v.credit - 2.0 / 3.0).abs() < 1e-12);
/// ```
pub fn check_answer(
    ws: &Worksheet,
    key: &Key,
    question_id: &str,
    history: &History,
    text: &str,
) -> Result<Verdict, CheckError> {
    let q = ws
        .question(question_id)
        .ok_or_else(|| CheckError::UnknownQuestion {
            id: question_id.to_string(),
            known: ws.questions.iter().map(|q| q.id.clone()).collect(),
        })?;
    let answer = key
        .answer(question_id)
        .filter(|_| key.worksheet == ws.id)
        .ok_or_else(|| CheckError::KeyMismatch {
            id: question_id.to_string(),
            key: key.worksheet.clone(),
            sheet: ws.id.clone(),
        })?;
    let ka = &answer.answer;
    let mut verdict = Verdict {
        question: q.id.clone(),
        status: Status::Invalid,
        message: String::new(),
        diagnosis: None,
        counted: false,
        attempt: None,
        attempts_left: q.attempts,
        attempts: q.attempts,
        credit: 0.0,
        points: 0.0,
        max_points: q.points,
        value_si: None,
        off_percent: None,
        tolerance_percent: None,
        carried_forward: None,
        key: None,
    };

    // Free text: kept for the instructor, whatever it says, as often as the team likes.
    if let QuestionKind::Text { .. } = q.kind {
        verdict.status = Status::Recorded;
        verdict.message = match judge(ws, key, q, ka, history, text) {
            Judged::Invalid(m) => {
                verdict.status = Status::Invalid;
                format!("Not recorded: {m}.")
            }
            _ => "Recorded for your instructor, who marks this question: no automatic verdict."
                .into(),
        };
        return Ok(verdict);
    }

    // Replay the history: attempts used, and credit already earned.
    let mut used = 0u32;
    let mut earned: Option<f64> = None;
    for prior in history.attempts(&q.id) {
        if earned.is_some() || used >= q.attempts {
            break;
        }
        match judge(ws, key, q, ka, history, prior) {
            Judged::Invalid(_) | Judged::Recorded => {}
            Judged::Right { .. } => {
                used += 1;
                earned = Some(q.credit[used as usize - 1]);
            }
            _ => used += 1,
        }
    }
    let credit_words = |c: f64, attempt: u32| {
        format!(
            "{}% credit on attempt {attempt} of {}: {} of {} points",
            fmt_num(100.0 * c),
            q.attempts,
            fmt_num(c * q.points),
            fmt_num(q.points)
        )
    };
    if let Some(c) = earned {
        verdict.status = Status::AlreadyCorrect;
        verdict.credit = c;
        verdict.points = c * q.points;
        verdict.attempts_left = q.attempts - used;
        verdict.key = Some(ka.text());
        verdict.message = format!(
            "Already answered correctly ({}); this answer is not counted.",
            credit_words(c, used)
        );
        return Ok(verdict);
    }
    if used >= q.attempts {
        verdict.status = Status::NoAttemptsLeft;
        verdict.attempts_left = 0;
        verdict.key = Some(ka.text());
        verdict.message = format!(
            "No attempts left (all {} used); this answer is not counted. The key is {}.",
            q.attempts,
            ka.text()
        );
        return Ok(verdict);
    }

    let judged = judge(ws, key, q, ka, history, text);
    if let Judged::Invalid(m) = judged {
        // The attempts already used stay used (a page shows this number).
        verdict.attempts_left = q.attempts - used;
        verdict.message = format!(
            "Not counted (no attempt used): {m}. {} left.",
            attempts_word(q.attempts - used)
        );
        return Ok(verdict);
    }
    let attempt = used + 1;
    let left = q.attempts - attempt;
    verdict.counted = true;
    verdict.attempt = Some(attempt);
    verdict.attempts_left = left;
    let numeric = match (&q.kind, ka) {
        (QuestionKind::Numeric(spec), KeyAnswer::Numeric { si, .. }) => Some((spec, *si)),
        _ => None,
    };
    let measure = |value: Option<f64>, v: &mut Verdict| {
        v.value_si = value;
        if let (Some((spec, k)), Some(a)) = (numeric, value)
            && k != 0.0
        {
            v.off_percent = Some(100.0 * (a - k) / k.abs());
            v.tolerance_percent = Some(100.0 * tolerance(spec, k) / k.abs());
        }
    };
    let closing = |left: u32| {
        if left == 0 {
            format!(" No attempts left; the key is {}.", ka.text())
        } else {
            format!(" {} left.", attempts_word(left))
        }
    };
    match judged {
        Judged::Right { carried, value } => {
            let c = q.credit[attempt as usize - 1];
            measure(value, &mut verdict);
            verdict.status = Status::Correct;
            verdict.credit = c;
            verdict.points = c * q.points;
            verdict.key = Some(ka.text());
            let how = match (&carried, numeric) {
                (Some(from), _) => format!(
                    "consistent with your answer to \"{from}\" (error carried forward), within the tolerance"
                ),
                (None, Some((spec, k))) => {
                    format!("within {} of the key", tolerance_words(spec, k))
                }
                (None, None) => "the right one".into(),
            };
            verdict.carried_forward = carried;
            verdict.message = format!("Correct: {how}. {}.", credit_words(c, attempt));
        }
        Judged::Close { value } => {
            measure(Some(value), &mut verdict);
            verdict.status = Status::Close;
            let (spec, k) = numeric.expect("close answers are numeric");
            let far = match verdict.off_percent {
                Some(off) => format!(
                    "{}% {} the key",
                    fmt_num(round3(off.abs())),
                    if off > 0.0 { "above" } else { "below" }
                ),
                None => format!(
                    "{} off",
                    spec.unit.with(&fmt_num(spec.unit.from_si(value - k)))
                ),
            };
            verdict.message = format!(
                "Close, but not within the tolerance: {far}; the tolerance is {}.{}",
                tolerance_words(spec, k),
                closing(left)
            );
        }
        Judged::Wrong {
            value,
            diagnosis,
            shown,
        } => {
            measure(value, &mut verdict);
            verdict.status = Status::Wrong;
            let what = shown
                .map(|s| format!(" {s} is not the answer."))
                .unwrap_or_default();
            verdict.message = match &diagnosis {
                Some(d) => format!("Wrong: this is {}.{}", d.message, closing(left)),
                None => format!("Wrong.{what}{}", closing(left)),
            };
            verdict.diagnosis = diagnosis;
        }
        Judged::Invalid(_) | Judged::Recorded => unreachable!("handled above"),
    }
    if left == 0 && verdict.status != Status::Correct {
        verdict.key = Some(ka.text());
    }
    Ok(verdict)
}

fn attempts_word(n: u32) -> String {
    if n == 1 {
        "1 attempt".into()
    } else {
        format!("{n} attempts")
    }
}

fn round3(v: f64) -> f64 {
    crate::quantity::round_sig(v, 3)
}

/// The tolerance in words: "1%", "1% or 0.01 m/s", "±0.005 m".
fn tolerance_words(spec: &NumericSpec, key: f64) -> String {
    let tol = tolerance(spec, key);
    if key != 0.0 && spec.atol == 0.0 && spec.sig.is_none() {
        format!("{}%", fmt_num(round3(100.0 * spec.rtol)))
    } else if key != 0.0 {
        format!(
            "±{} ({}%)",
            spec.unit.with(&fmt_num(round3(spec.unit.from_si(tol)))),
            fmt_num(round3(100.0 * tol / key.abs()))
        )
    } else {
        format!(
            "±{}",
            spec.unit.with(&fmt_num(round3(spec.unit.from_si(tol))))
        )
    }
}

fn judge(
    ws: &Worksheet,
    key: &Key,
    q: &Question,
    ka: &KeyAnswer,
    history: &History,
    text: &str,
) -> Judged {
    let text = text.trim();
    if text.is_empty() {
        return Judged::Invalid("the answer is empty".into());
    }
    if text.len() > MAX_ANSWER_BYTES {
        return Judged::Invalid(format!(
            "the answer is {} bytes long; at most {MAX_ANSWER_BYTES}",
            text.len()
        ));
    }
    match (&q.kind, ka) {
        (QuestionKind::Text { .. }, _) => Judged::Recorded,
        (
            QuestionKind::Numeric(spec),
            KeyAnswer::Numeric {
                si: k,
                mistakes,
                scope,
                ..
            },
        ) => {
            let a = match spec.unit.read(text) {
                Ok(a) => a,
                Err(m) => {
                    return Judged::Invalid(format!(
                        "the answer {m}{}",
                        if spec.unit.text.is_empty() {
                            String::new()
                        } else {
                            format!(" (a number alone is read in {})", spec.unit.text)
                        }
                    ));
                }
            };
            if (a - k).abs() <= tolerance(spec, *k) {
                return Judged::Right {
                    carried: None,
                    value: Some(a),
                };
            }
            if let Some(from) = carried_forward(ws, spec, scope, history, a) {
                return Judged::Right {
                    carried: Some(from),
                    value: Some(a),
                };
            }
            let diagnosis = mistakes
                .iter()
                .filter(|m| (a - m.si).abs() <= tolerance(spec, m.si))
                .min_by(|x, y| {
                    let rel = |m: f64| (a - m).abs() / m.abs().max(f64::MIN_POSITIVE);
                    rel(x.si).total_cmp(&rel(y.si))
                })
                .map(|m| Diagnosis {
                    kind: m.kind,
                    message: m.kind.explain(ws, spec),
                });
            if diagnosis.is_none() && (a - k).abs() <= CLOSE_FACTOR * tolerance(spec, *k) {
                return Judged::Close { value: a };
            }
            Judged::Wrong {
                value: Some(a),
                diagnosis,
                shown: None,
            }
        }
        (QuestionKind::Choice { choices, .. }, KeyAnswer::Choice { number, .. }) => {
            let n = choices.len();
            let lower = text.to_lowercase();
            let pick = if lower.len() == 1
                && let Some(c) = lower.chars().next()
                && c.is_ascii_lowercase()
                && ((c as u8 - b'a') as usize) < n
            {
                Some((c as u8 - b'a') as usize + 1)
            } else if let Ok(k) = text.parse::<usize>()
                && (1..=n).contains(&k)
            {
                Some(k)
            } else {
                choices
                    .iter()
                    .position(|c| c.trim().eq_ignore_ascii_case(text))
                    .map(|k| k + 1)
            };
            match pick {
                None => Judged::Invalid(format!(
                    "'{text}' is not one of the choices: answer with its letter (a to {}), its number (1 to {n}) or its text",
                    letter(n)
                )),
                Some(k) if k == *number => Judged::Right {
                    carried: None,
                    value: None,
                },
                Some(k) => Judged::Wrong {
                    value: None,
                    diagnosis: None,
                    shown: Some(format!("({})", letter(k))),
                },
            }
        }
        (QuestionKind::Plot { plot }, KeyAnswer::Plot { .. }) => {
            let plots = ws.activity.plots();
            let named = plots.iter().find(|p| {
                p.id.eq_ignore_ascii_case(text) || p.title.trim().eq_ignore_ascii_case(text)
            });
            match named {
                None => Judged::Invalid(format!(
                    "'{text}' is not a plot of {}; its plots are {}",
                    ws.activity.id(),
                    plots
                        .iter()
                        .map(|p| format!("{} ({})", p.id, p.title))
                        .collect::<Vec<_>>()
                        .join(", ")
                )),
                Some(p) if p.id == plot => Judged::Right {
                    carried: None,
                    value: None,
                },
                Some(p) => Judged::Wrong {
                    value: None,
                    diagnosis: None,
                    shown: Some(format!("'{}'", p.title)),
                },
            }
        }
        _ => {
            let _ = key;
            Judged::Invalid("the key does not match this question's kind".into())
        }
    }
}

/// The earlier question whose answer `a` is consistent with, when the question carries
/// errors forward: the expression evaluated with the team's last readable answer to each
/// listed earlier question in place of its name.
fn carried_forward(
    ws: &Worksheet,
    spec: &NumericSpec,
    scope: &BTreeMap<String, f64>,
    history: &History,
    a: f64,
) -> Option<String> {
    if spec.carry_forward.is_empty() {
        return None;
    }
    let mut s = scope.clone();
    let mut from = Vec::new();
    for (name, earlier) in &spec.carry_forward {
        let Some(QuestionKind::Numeric(e)) = ws.question(earlier).map(|q| &q.kind) else {
            continue;
        };
        let theirs = history.attempts(earlier).iter().rev().find_map(|t| {
            (t.len() <= MAX_ANSWER_BYTES)
                .then(|| e.unit.read(t).ok())
                .flatten()
        });
        if let Some(v) = theirs {
            s.insert(name.clone(), v);
            from.push(earlier.clone());
        }
    }
    if from.is_empty() {
        return None;
    }
    let v = evaluate(&spec.expr, &s).ok()?;
    ((a - v).abs() <= tolerance(spec, v)).then(|| from.join("\", \""))
}
