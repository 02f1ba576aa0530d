//! The key of a variant: every answer computed by dynlab, and the wrong answers that the
//! common mistakes would give.
//!
//! A numeric question's key is its expression evaluated on a run of the activity with
//! the variant's parameters: at DOP853, rtol = atol = 1e-12 ([`Numerics::default`], the
//! numerics of `dynlab run`), or at exactly the method and step the question fixes. Runs
//! are shared between questions that need the same parameters and numerics.
//!
//! Alongside each key, the key stores the values of the mistakes the checker can
//! diagnose, all computed, none typed: the key in the wrong unit (degrees for radians,
//! rpm or deg/s for rad/s, grams for kilograms), with its sign flipped, doubled or
//! halved; the simplified model's answer where the activity has one (the small-angle
//! period, the particle model of the ballistic pendulum); the Euler answer at the
//! worksheet's `euler_dt` where the accurate one is asked, or the accurate answer where
//! Euler is asked. A mistake whose value lies within the tolerance of the key is dropped:
//! it could never be told apart from a right answer.

use crate::quantity::{Family, Unit, fmt_sig};
use crate::sheet::{ChoiceAnswer, NumericSpec, QuestionKind, Worksheet};
use crate::variant::{Given, Variant};
use dynlab_activities::param::{Value, fmt_num};
use dynlab_activities::{Activity, Numerics, Outcome, Params, ResultValue};
use dynlab_core::Method;
use dynlab_model::compile::eval_once;
use dynlab_model::expr::Expr;
use serde::Serialize;
use std::collections::BTreeMap;
use std::f64::consts::PI;

/// A common mistake the checker recognises.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum MistakeKind {
    /// The answer's number of degrees, read as radians.
    DegreesAsRadians,
    /// The answer's number of radians, read as degrees.
    RadiansAsDegrees,
    /// The answer in rpm, read as rad/s.
    RpmAsRadPerS,
    /// The answer in rad/s, read as rpm.
    RadPerSAsRpm,
    /// The answer in deg/s, read as rad/s.
    DegPerSAsRadPerS,
    /// The answer in rad/s, read as deg/s.
    RadPerSAsDegPerS,
    /// The answer in grams, read as kilograms.
    GramsAsKilograms,
    /// The answer in kilograms, read as grams.
    KilogramsAsGrams,
    /// The right size with the wrong sign.
    SignError,
    /// Twice the answer.
    Twice,
    /// Half the answer.
    Half,
    /// The small-angle (sin θ ≈ θ) answer where the exact one is asked.
    SmallAngle,
    /// The particle model's answer where the rigid-body one is asked.
    ParticleModel,
    /// Euler's answer at the worksheet's step where the accurate one is asked.
    Euler,
    /// The accurate answer where the question asks for a fixed method and step.
    Accurate,
}

impl MistakeKind {
    /// What the mistake is, in words, to follow "This is …".
    pub fn explain(self, ws: &Worksheet, spec: &NumericSpec) -> String {
        match self {
            MistakeKind::DegreesAsRadians => "the answer in degrees, read as radians: give the unit ('… deg') or convert".into(),
            MistakeKind::RadiansAsDegrees => "the answer in radians, read as degrees: give the unit ('… rad') or convert".into(),
            MistakeKind::RpmAsRadPerS => "the answer in rpm, read as rad/s (1 rpm = 2π/60 rad/s): give the unit ('… rpm') or convert".into(),
            MistakeKind::RadPerSAsRpm => "the answer in rad/s, read as rpm: give the unit ('… rad/s') or convert".into(),
            MistakeKind::DegPerSAsRadPerS => "the answer in deg/s, read as rad/s: give the unit ('… deg/s') or convert".into(),
            MistakeKind::RadPerSAsDegPerS => "the answer in rad/s, read as deg/s: give the unit ('… rad/s') or convert".into(),
            MistakeKind::GramsAsKilograms => "the answer in grams, read as kilograms: give the unit ('… g') or convert".into(),
            MistakeKind::KilogramsAsGrams => "the answer in kilograms, read as grams: give the unit ('… kg') or convert".into(),
            MistakeKind::SignError => "the right size with the wrong sign: check the direction your axes and angles are measured in".into(),
            MistakeKind::Twice => "twice the answer: look for a factor of 2 (a diameter for a radius, a full swing for a half)".into(),
            MistakeKind::Half => "half the answer: look for a lost factor of 2".into(),
            MistakeKind::SmallAngle => "the small-angle answer (sin θ ≈ θ); the question asks for the exact one at this amplitude".into(),
            MistakeKind::ParticleModel => "the particle model's answer (block and bullet as one particle, the dowel ignored); the question asks for the rigid-body model, with the rotational inertia of the dowel and the block".into(),
            MistakeKind::Euler => format!(
                "what Euler's method gives at Δt = {} s; the question asks for the accurate answer: take a smaller step or a higher-order method (Heun, RK4)",
                fmt_num(ws.euler_dt)
            ),
            MistakeKind::Accurate => match &spec.numerics {
                Some(n) => format!(
                    "the accurate answer; the question asks for what {} gives at Δt = {} s, the spreadsheet's number",
                    n.method,
                    n.dt.map_or("?".into(), fmt_num)
                ),
                None => "the accurate answer".into(),
            },
        }
    }
}

/// A mistake and the value it gives.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Mistake {
    /// Which mistake.
    pub kind: MistakeKind,
    /// The value it gives, SI.
    pub si: f64,
}

/// The key of one question.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "type", rename_all = "snake_case")]
pub enum KeyAnswer {
    /// A number.
    Numeric {
        /// The value, SI.
        si: f64,
        /// The shown unit.
        unit: String,
        /// The value in the shown unit.
        shown: f64,
        /// As printed (`3.842 m/s`; to the question's significant figures if it has them).
        text: String,
        /// How it was computed (`dop853 rtol=1e-12 atol=1e-12`, `euler dt=0.01 s`).
        numerics: String,
        /// The values of the mistakes the checker can diagnose.
        mistakes: Vec<Mistake>,
        /// The run's names and values, kept for error carried forward.
        #[serde(skip_serializing_if = "BTreeMap::is_empty")]
        scope: BTreeMap<String, f64>,
    },
    /// A choice.
    Choice {
        /// Its number, from 1.
        number: usize,
        /// Its text.
        choice: String,
    },
    /// Marked by the instructor.
    Text {
        /// What the instructor looks for.
        model_answer: Option<String>,
    },
    /// A plot of the run.
    Plot {
        /// Its id.
        plot: String,
        /// Its title.
        title: String,
    },
}

impl KeyAnswer {
    /// The key in words, with its unit.
    pub fn text(&self) -> String {
        match self {
            KeyAnswer::Numeric { text, .. } => text.clone(),
            KeyAnswer::Choice { number, choice } => format!("({}) {choice}", letter(*number)),
            KeyAnswer::Text { model_answer } => model_answer
                .clone()
                .unwrap_or_else(|| "(marked by the instructor)".into()),
            KeyAnswer::Plot { plot, title } => format!("{title} ({plot})"),
        }
    }
}

/// The letter of choice `number` (from 1): a, b, c, …
pub(crate) fn letter(number: usize) -> char {
    (b'a' + (number.saturating_sub(1) % 26) as u8) as char
}

/// One question's key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct QuestionKey {
    /// The question's id.
    pub question: String,
    /// Its points.
    pub points: f64,
    /// The key.
    #[serde(flatten)]
    pub answer: KeyAnswer,
}

/// A variant and its key.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Key {
    /// The worksheet's id.
    pub worksheet: String,
    /// The activity's id.
    pub activity: String,
    /// The team's seed.
    pub seed: u64,
    /// The drawn parameters.
    pub given: Vec<Given>,
    /// One key per question, in order.
    pub answers: Vec<QuestionKey>,
}

impl Key {
    /// The key of question `id`.
    pub fn answer(&self, id: &str) -> Option<&QuestionKey> {
        self.answers.iter().find(|a| a.question == id)
    }

    /// The variant this key is for.
    pub fn variant(&self) -> Variant {
        Variant {
            seed: self.seed,
            given: self.given.clone(),
        }
    }
}

/// A key that could not be computed: for which seed and question, and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("seed {seed}{}: {message}", question.as_ref().map(|q| format!(", question \"{q}\"")).unwrap_or_default())]
pub struct KeyError {
    /// The seed.
    pub seed: u64,
    /// The question (None for the variant's own parameters).
    pub question: Option<String>,
    /// Why.
    pub message: String,
}

/// Simplified models of an activity: (activity, exact result, its simplified
/// counterpart, the mistake).
const COUNTERPARTS: &[(&str, &str, &str, MistakeKind)] = &[
    (
        "pendulum-g",
        "period_exact",
        "period_small",
        MistakeKind::SmallAngle,
    ),
    (
        "pendulum-g",
        "period_numeric",
        "period_small",
        MistakeKind::SmallAngle,
    ),
    (
        "pendulum-g",
        "g_corrected",
        "g_small",
        MistakeKind::SmallAngle,
    ),
    (
        "ballistic-pendulum",
        "v_bullet_rigid",
        "v_bullet_particle",
        MistakeKind::ParticleModel,
    ),
];

/// The names a run gives an expression: results (list elements as `key_1`, …) and
/// numeric parameters (list elements as `name_1`, …), all in SI units: a result the
/// activity reports in another unit (`power_hp`, in hp) is converted. Missing results have
/// no value.
pub(crate) fn scope(
    activity: &dyn Activity,
    outcome: &Outcome,
    params: &Params,
) -> BTreeMap<String, f64> {
    let mut s = BTreeMap::new();
    for (spec, v) in params.iter() {
        match v {
            Value::Number(x) => {
                s.insert(spec.name.to_string(), *x);
            }
            Value::List(xs) => {
                for (i, x) in xs.iter().enumerate() {
                    s.insert(format!("{}_{}", spec.name, i + 1), *x);
                }
            }
            Value::Choice(_) | Value::Unset => {}
        }
    }
    for (key, v) in &outcome.results {
        let si = activity
            .results()
            .iter()
            .find(|r| r.key == *key)
            .and_then(|r| Unit::parse(r.unit).ok())
            .map_or(1.0, |u| u.si);
        match v {
            ResultValue::Number(x) => {
                s.insert(key.to_string(), x * si);
            }
            ResultValue::List(xs) => {
                for (i, x) in xs.iter().enumerate() {
                    s.insert(format!("{key}_{}", i + 1), x * si);
                }
            }
            ResultValue::Missing => {}
        }
    }
    s
}

/// The expression's value on a scope, finite, or why not.
pub(crate) fn evaluate(expr: &Expr, scope: &BTreeMap<String, f64>) -> Result<f64, String> {
    let mut missing = None;
    expr.visit_names(&mut |n, _| {
        if missing.is_none() && n != "pi" && !scope.contains_key(n) {
            missing = Some(n.to_string());
        }
    });
    if let Some(n) = missing {
        return Err(format!(
            "{n} has no value in this run (an event that never happens, or an optional parameter not set): choose ranges where it does, or set it"
        ));
    }
    match eval_once(expr, &|n| scope.get(n).copied()) {
        Some(v) if v.is_finite() => Ok(v),
        Some(v) => Err(format!("the value comes out {v}")),
        None => Err("the expression cannot be evaluated".into()),
    }
}

/// The accurate numerics of a key (DOP853, rtol = atol = 1e-12).
fn accurate() -> Numerics {
    Numerics::default()
}

fn euler(dt: f64) -> Numerics {
    Numerics {
        method: Method::Euler,
        dt: Some(dt),
        ..Numerics::default()
    }
}

/// How a run was computed, in words.
pub(crate) fn describe(n: &Numerics) -> String {
    if n.is_fixed_step() {
        format!("{} dt={} s", n.method, n.dt.map_or("?".into(), fmt_num))
    } else {
        format!("{} rtol={:e} atol={:e}", n.method, n.rtol, n.atol)
    }
}

/// A run's scope and whether the activity integrates, or why the run failed.
type RunResult = Result<(BTreeMap<String, f64>, bool), String>;

/// The runs of one key, each computed once.
struct Runs<'w> {
    ws: &'w Worksheet,
    variant: &'w Variant,
    done: Vec<(String, RunResult)>,
}

impl Runs<'_> {
    /// The scope of a run with these extra parameters and numerics, and whether the
    /// activity integrates (an Euler run means something).
    fn get(&mut self, set: &[(String, String)], numerics: &Numerics) -> RunResult {
        let id = format!("{set:?} {}", describe(numerics));
        if let Some((_, r)) = self.done.iter().find(|(k, _)| *k == id) {
            return r.clone();
        }
        let r = (|| {
            let p = self.ws.params(self.variant, set)?;
            let out = self
                .ws
                .activity
                .run(&p, numerics)
                .map_err(|e| format!("the run ({}) failed: {e}", describe(numerics)))?;
            out.finite(&*self.ws.activity)?;
            Ok((scope(&*self.ws.activity, &out, &p), out.stats.is_some()))
        })();
        self.done.push((id, r.clone()));
        r
    }
}

/// The tolerance around `target` (SI): atol + rtol |target|, widened to half a unit in
/// the last significant figure asked for.
pub(crate) fn tolerance(spec: &NumericSpec, target: f64) -> f64 {
    let mut tol = spec.atol + spec.rtol * target.abs();
    if let Some(sig) = spec.sig {
        let shown = spec.unit.from_si(target).abs();
        if shown > 0.0 {
            let last = 10f64.powi(shown.log10().floor() as i32 - sig as i32 + 1);
            tol = tol.max(spec.unit.to_si(0.5 * last));
        }
    }
    tol
}

/// The values the unit and arithmetic mistakes give, for a key in a unit of `family`.
fn slips(family: Family, key: f64) -> Vec<(MistakeKind, f64)> {
    let deg = 180.0 / PI;
    let rpm = 60.0 / (2.0 * PI);
    let mut m = match family {
        Family::Angle => vec![
            (MistakeKind::DegreesAsRadians, key * deg),
            (MistakeKind::RadiansAsDegrees, key / deg),
        ],
        Family::AngularSpeed => vec![
            (MistakeKind::RpmAsRadPerS, key * rpm),
            (MistakeKind::RadPerSAsRpm, key / rpm),
            (MistakeKind::DegPerSAsRadPerS, key * deg),
            (MistakeKind::RadPerSAsDegPerS, key / deg),
        ],
        Family::Mass => vec![
            (MistakeKind::GramsAsKilograms, key * 1000.0),
            (MistakeKind::KilogramsAsGrams, key / 1000.0),
        ],
        Family::Other => Vec::new(),
    };
    m.extend([
        (MistakeKind::SignError, -key),
        (MistakeKind::Twice, 2.0 * key),
        (MistakeKind::Half, 0.5 * key),
    ]);
    m
}

impl Worksheet {
    /// The variant of `seed` and every question's key.
    ///
    /// ```
    /// use dynlab_activities::{Activity, Numerics};
    /// let sheet = dynlab_worksheet::Worksheet::load(r#"
    /// [worksheet]
    /// id = "demo"
    /// activity = "pendulum-g"
    /// [variant.L]
    /// range = [4, 6]
    /// step = 0.5
    /// unit = "m"
    /// [[questions]]
    /// id = "T"
    /// text = "The small-angle period?"
    /// value = "period_small"
    /// unit = "s"
    /// "#).unwrap();
    /// let key = sheet.key(3).unwrap();
    /// let l = key.given[0].si;
    /// let t = match &key.answers[0].answer {
    ///     dynlab_worksheet::KeyAnswer::Numeric { si, .. } => *si,
    ///     _ => unreachable!(),
    /// };
    /// assert!((t - 2.0 * std::f64::consts::PI * (l / 9.81).sqrt()).abs() < 1e-12);
    /// ```
    pub fn key(&self, seed: u64) -> Result<Key, KeyError> {
        let variant = self.variant(seed);
        self.params(&variant, &[]).map_err(|message| KeyError {
            seed,
            question: None,
            message,
        })?;
        let mut runs = Runs {
            ws: self,
            variant: &variant,
            done: Vec::new(),
        };
        let mut answers = Vec::new();
        for q in &self.questions {
            let fail = |message: String| KeyError {
                seed,
                question: Some(q.id.clone()),
                message,
            };
            let answer = match &q.kind {
                QuestionKind::Numeric(spec) => {
                    self.numeric_key(&mut runs, &q.set, spec).map_err(fail)?
                }
                QuestionKind::Choice {
                    choices,
                    answer,
                    expr,
                } => {
                    let k = match (answer, expr) {
                        (ChoiceAnswer::Fixed(k), _) => *k,
                        (ChoiceAnswer::From(text), Some(e)) => {
                            let (scope, _) = runs.get(&q.set, &accurate()).map_err(fail)?;
                            let v = evaluate(e, &scope).map_err(fail)?;
                            let k = v.round();
                            if (v - k).abs() > 1e-9 || k < 1.0 || k > choices.len() as f64 {
                                return Err(fail(format!(
                                    "answer_from '{text}' is {v}, not a choice number from 1 to {}",
                                    choices.len()
                                )));
                            }
                            k as usize - 1
                        }
                        (ChoiceAnswer::From(_), None) => {
                            return Err(fail("answer_from has no expression".into()));
                        }
                    };
                    KeyAnswer::Choice {
                        number: k + 1,
                        choice: choices[k].clone(),
                    }
                }
                QuestionKind::Text { model_answer } => KeyAnswer::Text {
                    model_answer: model_answer.clone(),
                },
                QuestionKind::Plot { plot } => KeyAnswer::Plot {
                    plot: plot.clone(),
                    title: self
                        .activity
                        .plots()
                        .iter()
                        .find(|p| p.id == plot)
                        .map_or(String::new(), |p| p.title.to_string()),
                },
            };
            answers.push(QuestionKey {
                question: q.id.clone(),
                points: q.points,
                answer,
            });
        }
        Ok(Key {
            worksheet: self.id.clone(),
            activity: self.activity.id().to_string(),
            seed,
            given: variant.given,
            answers,
        })
    }

    fn numeric_key(
        &self,
        runs: &mut Runs,
        set: &[(String, String)],
        spec: &NumericSpec,
    ) -> Result<KeyAnswer, String> {
        let numerics = spec.numerics.clone().unwrap_or_else(accurate);
        let (scope, integrates) = runs.get(set, &numerics)?;
        let key = evaluate(&spec.expr, &scope)?;
        let mut candidates = slips(spec.unit.family(), key);

        // The simplified model's answer: the same expression with the exact result
        // replaced by its counterpart.
        for (activity, exact, simple, kind) in COUNTERPARTS {
            let mut uses = false;
            spec.expr.visit_names(&mut |n, _| uses |= n == *exact);
            if *activity == self.activity.id()
                && uses
                && let Some(v) = scope.get(*simple)
            {
                let mut s = scope.clone();
                s.insert(exact.to_string(), *v);
                if let Ok(m) = evaluate(&spec.expr, &s) {
                    candidates.push((*kind, m));
                }
            }
        }
        // Euler where the accurate answer is asked, or the reverse.
        let other = match &spec.numerics {
            None if integrates => Some((MistakeKind::Euler, euler(self.euler_dt))),
            Some(_) => Some((MistakeKind::Accurate, accurate())),
            None => None,
        };
        if let Some((kind, n)) = other
            && let Ok((s, _)) = runs.get(set, &n)
            && let Ok(m) = evaluate(&spec.expr, &s)
        {
            candidates.push((kind, m));
        }
        let mut mistakes: Vec<Mistake> = Vec::new();
        for (kind, si) in candidates {
            let distinct = si.is_finite()
                && (si - key).abs() > tolerance(spec, key)
                && (si - key).abs() > tolerance(spec, si)
                && !mistakes
                    .iter()
                    .any(|m| (m.si - si).abs() <= tolerance(spec, si));
            if distinct {
                mistakes.push(Mistake { kind, si });
            }
        }
        let shown = spec.unit.from_si(key);
        let number = match spec.sig {
            Some(sig) => fmt_sig(shown, sig),
            None => fmt_num(shown),
        };
        Ok(KeyAnswer::Numeric {
            si: key,
            unit: spec.unit.text.clone(),
            shown,
            text: spec.unit.with(&number),
            numerics: describe(&numerics),
            mistakes,
            scope: if spec.carry_forward.is_empty() {
                BTreeMap::new()
            } else {
                scope
            },
        })
    }
}
