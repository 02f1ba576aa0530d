//! The worksheet file: TOML read with serde, then checked field by field.
//!
//! Reading is in two steps, like model files: serde reads the raw sections exactly as
//! written (unknown fields refused, so a typo such as `rtoll` is an error, not a silently
//! ignored line), then [`Worksheet::load`] checks each value and turns it into the types
//! the key and the checker use. Every refusal names its field the way the file is
//! navigated (`questions[2].rtol: must be positive, got -0.01`, the index counting from
//! 0 as TOML arrays do, followed by the question's id) and nothing a user writes can
//! panic. Sizes are bounded ([`MAX_BYTES`], [`MAX_QUESTIONS`], …) before anything is
//! computed.

use crate::quantity::Unit;
use dynlab_activities::param::{Kind, Value, closest};
use dynlab_activities::{Activity, Numerics, Params};
use dynlab_core::Method;
use dynlab_model::ModelActivity;
use dynlab_model::expr::Expr;
use indexmap::IndexMap;
use serde::Deserialize;
use std::borrow::Cow;
use std::sync::Arc;

/// The largest worksheet file read (the shipped ones are 3 to 8 KB).
pub const MAX_BYTES: usize = 256 * 1024;
/// The most questions in one worksheet (the paper's longest activity asks 12).
pub const MAX_QUESTIONS: usize = 100;
/// The most drawn parameters.
pub const MAX_DRAWS: usize = 32;
/// The most attempts a question may allow.
pub const MAX_ATTEMPTS: u32 = 20;
/// The most choices of a multiple-choice question.
pub const MAX_CHOICES: usize = 26;
/// The longest expression or question text, in bytes.
pub const MAX_TEXT: usize = 4000;
/// The most values a `values = [...]` draw lists.
pub const MAX_VALUES: usize = 1000;

/// The default relative tolerance of numeric questions: 1 %, what a three-figure answer
/// read off a plot or a spreadsheet is good to.
pub const DEFAULT_RTOL: f64 = 0.01;
/// The default number of attempts of numeric and plot questions.
pub const DEFAULT_ATTEMPTS: u32 = 3;
/// The default step of the Euler run behind the "Euler result" diagnosis, in seconds.
pub const DEFAULT_EULER_DT: f64 = 0.01;

/// A number or a text (`0.25`, `"0.25 kg"`).
#[derive(Debug, Clone, Deserialize)]
#[serde(untagged)]
enum NumOrText {
    Num(f64),
    Text(String),
}

impl NumOrText {
    fn text(&self) -> String {
        match self {
            // `{:?}` writes every digit of the f64, and keeps `1e300` parseable.
            NumOrText::Num(v) => format!("{v:?}"),
            NumOrText::Text(s) => s.clone(),
        }
    }
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    worksheet: RawHeader,
    #[serde(default)]
    set: IndexMap<String, NumOrText>,
    #[serde(default)]
    variant: IndexMap<String, RawDraw>,
    #[serde(default)]
    questions: Vec<RawQuestion>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawHeader {
    id: String,
    activity: Option<String>,
    model: Option<String>,
    title: Option<String>,
    intro: Option<String>,
    euler_dt: Option<NumOrText>,
    rtol: Option<f64>,
    #[serde(default)]
    lock: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawDraw {
    range: Option<[NumOrText; 2]>,
    step: Option<NumOrText>,
    sig: Option<u32>,
    values: Option<Vec<NumOrText>>,
    unit: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawQuestion {
    id: String,
    #[serde(rename = "type")]
    kind: Option<String>,
    text: String,
    value: Option<String>,
    unit: Option<String>,
    rtol: Option<f64>,
    atol: Option<NumOrText>,
    sig: Option<u32>,
    points: Option<f64>,
    attempts: Option<u32>,
    credit: Option<Vec<f64>>,
    method: Option<String>,
    dt: Option<NumOrText>,
    #[serde(default)]
    set: IndexMap<String, NumOrText>,
    #[serde(default)]
    carry_forward: IndexMap<String, String>,
    choices: Option<Vec<String>>,
    answer: Option<u32>,
    answer_from: Option<String>,
    plot: Option<String>,
    model_answer: Option<String>,
}

/// A worksheet file that did not load: the field at fault and why.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SheetError {
    /// Where in the file (`questions[2].rtol`, `variant.k.range`, `toml` for syntax).
    pub field: String,
    /// What is wrong, in a sentence.
    pub message: String,
}

fn err(field: impl Into<String>, message: impl Into<String>) -> SheetError {
    SheetError {
        field: field.into(),
        message: message.into(),
    }
}

/// How a drawn parameter is drawn. Numbers are in the draw's unit.
#[derive(Debug, Clone, PartialEq)]
pub enum DrawRule {
    /// `lo, lo + step, …` up to `hi`.
    Step {
        /// Smallest value.
        lo: f64,
        /// Largest value.
        hi: f64,
        /// The spacing.
        step: f64,
    },
    /// Uniform on [lo, hi], rounded to `sig` significant figures.
    Sig {
        /// Smallest value.
        lo: f64,
        /// Largest value.
        hi: f64,
        /// Significant figures.
        sig: u32,
    },
    /// One of these values.
    Values(Vec<f64>),
}

/// A parameter drawn per team.
#[derive(Debug, Clone, PartialEq)]
pub struct Draw {
    /// The parameter (`k`, or `e_2` for the second element of the list `e`).
    pub param: String,
    /// The unit the rule's numbers are in and the value is shown in.
    pub unit: Unit,
    /// How it is drawn.
    pub rule: DrawRule,
}

impl Draw {
    /// The smallest and largest value the rule can give, in its unit.
    pub fn bounds(&self) -> (f64, f64) {
        match &self.rule {
            DrawRule::Step { lo, hi, .. } | DrawRule::Sig { lo, hi, .. } => (*lo, *hi),
            DrawRule::Values(vs) => (
                vs.iter().copied().fold(f64::INFINITY, f64::min),
                vs.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            ),
        }
    }
}

/// What a numeric question asks: an expression of the run's results and parameters.
#[derive(Debug, Clone)]
pub struct NumericSpec {
    /// The expression as written (`max_R - L0`).
    pub value: String,
    pub(crate) expr: Expr,
    /// The unit the answer is shown in; its dimension is the answer's.
    pub unit: Unit,
    /// Relative tolerance.
    pub rtol: f64,
    /// Absolute tolerance, SI.
    pub atol: f64,
    /// Significant figures asked for (the key is shown to them, and an answer right to
    /// them is accepted).
    pub sig: Option<u32>,
    /// The method and step the question fixes (None: the worksheet's accurate numerics).
    pub numerics: Option<Numerics>,
    /// Error carried forward: a name of the expression and the earlier question whose
    /// answer may stand in for it.
    pub carry_forward: Vec<(String, String)>,
}

/// What a multiple-choice question's right choice is.
#[derive(Debug, Clone, PartialEq)]
pub enum ChoiceAnswer {
    /// This choice (from 0).
    Fixed(usize),
    /// The choice numbered (from 1) by the value of this expression of the run (a
    /// computed key: `hit_mass` picks "mass 1" or "mass 2").
    From(String),
}

/// The kinds of question.
#[derive(Debug, Clone)]
pub enum QuestionKind {
    /// A number with a unit, checked against the key.
    Numeric(NumericSpec),
    /// One of several choices.
    Choice {
        /// The choices, in order.
        choices: Vec<String>,
        /// The right one.
        answer: ChoiceAnswer,
        /// Its expression when computed.
        expr: Option<Expr>,
    },
    /// A free-text interpretation, marked by the instructor.
    Text {
        /// What the instructor looks for (printed on the key).
        model_answer: Option<String>,
    },
    /// The team names one of the run's plots.
    Plot {
        /// The plot asked for (an id of the activity's plots).
        plot: String,
    },
}

/// One question.
#[derive(Debug, Clone)]
pub struct Question {
    /// Its id (`max_speed`), unique in the worksheet.
    pub id: String,
    /// The question as the team reads it; `{name}` shows a parameter's value.
    pub text: String,
    /// Points for a right answer at the first attempt.
    pub points: f64,
    /// Attempts allowed.
    pub attempts: u32,
    /// The fraction of the points a right answer earns at attempt 1, 2, … (one per attempt).
    pub credit: Vec<f64>,
    /// Parameters set for this question only (`g = 0`), on top of the variant.
    pub set: Vec<(String, String)>,
    /// What it asks.
    pub kind: QuestionKind,
}

/// The activity a worksheet is about: one of dynlab's seven, or a model file written
/// into the worksheet (`model = """…"""`), so that a worksheet stays one self-contained
/// file (the classroom stores an assignment's worksheet as a snapshot of its text).
#[derive(Clone)]
pub enum SheetActivity {
    /// One of dynlab's activities.
    Builtin(&'static dyn Activity),
    /// A model file's activity, with the model's text (for a page that runs it).
    Model {
        /// The loaded model.
        activity: Arc<ModelActivity>,
        /// The model file, as written in the worksheet.
        text: Arc<str>,
    },
}

impl SheetActivity {
    /// The model file's text, for a worksheet on a model.
    pub fn model_text(&self) -> Option<&str> {
        match self {
            SheetActivity::Builtin(_) => None,
            SheetActivity::Model { text, .. } => Some(text),
        }
    }
}

impl std::ops::Deref for SheetActivity {
    type Target = dyn Activity;
    fn deref(&self) -> &(dyn Activity + 'static) {
        match self {
            SheetActivity::Builtin(a) => *a,
            SheetActivity::Model { activity, .. } => activity.as_ref(),
        }
    }
}

/// A loaded, checked worksheet.
#[derive(Clone)]
pub struct Worksheet {
    /// Its id, part of every variant's seed.
    pub id: String,
    /// The activity it is about.
    pub activity: SheetActivity,
    /// A title.
    pub title: String,
    /// The introduction shown above the questions.
    pub intro: String,
    /// Parameters fixed for every team, as typed (bare numbers SI, as `--set`).
    pub set: Vec<(String, String)>,
    /// Parameters drawn per team.
    pub draws: Vec<Draw>,
    /// The questions.
    pub questions: Vec<Question>,
    /// The step of the Euler run behind the "Euler result" diagnosis, s.
    pub euler_dt: f64,
    /// `lock = true`: the parameters the worksheet sets or draws are fixed on its page
    /// (read-only fields, no "what if"), for a sheet whose point is the team's numbers.
    pub lock: bool,
}

impl std::fmt::Debug for Worksheet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Worksheet")
            .field("id", &self.id)
            .field("activity", &self.activity.id())
            .field("questions", &self.questions.len())
            .finish_non_exhaustive()
    }
}

/// Sets parameter `name` (or element `base_i` of a list parameter) from `text` as
/// `--set` reads it (bare numbers SI).
pub(crate) fn assign(p: &mut Params, name: &str, text: &str) -> Result<(), String> {
    if p.specs().iter().any(|s| s.name == name) {
        return p.set_text(name, text).map_err(|e| e.message);
    }
    let (base, i) = list_element(p, name).ok_or_else(|| unknown_param(p, name))?;
    let mut items: Vec<String> = p.list(base).iter().map(|v| format!("{v:?}")).collect();
    if i >= items.len() {
        return Err(format!(
            "{base} has {} elements, so there is no {name}",
            items.len()
        ));
    }
    items[i] = text.to_string();
    p.set_text(base, &items.join(",")).map_err(|e| e.message)
}

/// `e_2` as (the list parameter `e`, index 1), when `e` is a list parameter.
fn list_element<'p>(p: &Params<'p>, name: &str) -> Option<(&'p str, usize)> {
    let (base, i) = name.rsplit_once('_')?;
    let i: usize = i.parse().ok().filter(|i| *i >= 1)?;
    let spec = p.specs().iter().find(|s| s.name == base)?;
    matches!(spec.kind, Kind::List(_)).then_some((spec.name, i - 1))
}

fn unknown_param(p: &Params, name: &str) -> String {
    let names: Vec<&str> = p.specs().iter().map(|s| s.name).collect();
    let hint = closest(name, &names)
        .map(|c| format!("did you mean '{c}'? "))
        .unwrap_or_default();
    format!(
        "unknown parameter; {hint}the parameters are {} (an element of a list as NAME_1, NAME_2, …)",
        names.join(", ")
    )
}

/// The SI unit of parameter `name` (or a list's element), and whether it is a whole number.
fn param_unit(p: &Params, name: &str) -> Option<(Cow<'static, str>, bool)> {
    let spec = match p.specs().iter().find(|s| s.name == name) {
        Some(s) => *s,
        None => {
            let (base, _) = list_element(p, name)?;
            *p.specs().iter().find(|s| s.name == base)?
        }
    };
    match spec.kind {
        Kind::Quantity(_) | Kind::List(_) => Some((spec.unit(), false)),
        Kind::Integer => Some((Cow::Borrowed(""), true)),
        Kind::Choice(_) => None,
    }
}

/// Every name an expression of this activity's run may use: results (a list result's
/// elements as `key_1`, …) and numeric parameters.
pub(crate) fn known_names(a: &dyn Activity) -> Vec<String> {
    let mut names: Vec<String> = a.results().iter().map(|r| r.key.to_string()).collect();
    let p = a.defaults();
    for (spec, v) in p.iter() {
        match (spec.kind, v) {
            (Kind::Choice(_), _) => {}
            (Kind::List(_), Value::List(xs)) => {
                names.push(spec.name.to_string());
                names.extend((1..=xs.len().max(8)).map(|i| format!("{}_{i}", spec.name)));
            }
            _ => names.push(spec.name.to_string()),
        }
    }
    // List results (stacked-balls' speeds) by element.
    if let Ok(out) = a.run(&p, &Numerics::default()) {
        for (key, v) in &out.results {
            if let dynlab_activities::ResultValue::List(xs) = v {
                names.extend((1..=xs.len().max(8)).map(|i| format!("{key}_{i}")));
            }
        }
    }
    names
}

fn parse_expr(field: &str, text: &str, known: &[String]) -> Result<Expr, SheetError> {
    if text.len() > MAX_TEXT {
        return Err(err(field, format!("at most {MAX_TEXT} bytes")));
    }
    let e = Expr::parse(text).map_err(|e| {
        err(
            field,
            format!(
                "'{text}': {} (at byte {})",
                e.message,
                e.span.start.min(text.len())
            ),
        )
    })?;
    let mut bad = None;
    e.visit_names(&mut |n, _| {
        if bad.is_none() && n != "pi" && !known.iter().any(|k| k == n) {
            bad = Some(n.to_string());
        }
    });
    if let Some(n) = bad {
        let refs: Vec<&str> = known.iter().map(String::as_str).collect();
        let hint = closest(&n, &refs)
            .map(|c| format!("did you mean '{c}'? "))
            .unwrap_or_default();
        return Err(err(
            field,
            format!(
                "'{n}' is not a result or parameter of this activity; {hint}the results are {}",
                refs.iter()
                    .filter(|r| !r.contains('_') || !r.ends_with(|c: char| c.is_ascii_digit()))
                    .copied()
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        ));
    }
    Ok(e)
}

fn positive(field: &str, v: f64) -> Result<f64, SheetError> {
    if v.is_finite() && v > 0.0 {
        Ok(v)
    } else {
        Err(err(field, format!("must be positive, got {v}")))
    }
}

fn unit_field(field: &str, text: &str) -> Result<Unit, SheetError> {
    Unit::parse(text).map_err(|m| err(field, m))
}

impl Worksheet {
    /// Reads and checks a worksheet file.
    ///
    /// ```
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
    /// text = "The small-angle period of a {L} pendulum?"
    /// value = "period_small"
    /// unit = "s"
    /// "#).unwrap();
    /// assert_eq!(sheet.questions[0].attempts, 3);
    ///
    /// let bad = dynlab_worksheet::Worksheet::load(r#"
    /// [worksheet]
    /// id = "demo"
    /// activity = "pendulum-g"
    /// [[questions]]
    /// id = "T"
    /// text = "?"
    /// value = "period_small"
    /// unit = "s"
    /// rtol = -1
    /// "#).unwrap_err();
    /// assert_eq!(bad.to_string(), "questions[0].rtol (question \"T\"): must be positive, got -1");
    /// ```
    pub fn load(text: &str) -> Result<Worksheet, SheetError> {
        if text.len() > MAX_BYTES {
            return Err(err(
                "file",
                format!("{} bytes; at most {MAX_BYTES} are read", text.len()),
            ));
        }
        let raw: RawFile = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let at = e.span().map(|s| {
                let before = &text[..s.start.min(text.len())];
                let line = before.matches('\n').count() + 1;
                let col = before.len() - before.rfind('\n').map_or(0, |i| i + 1) + 1;
                format!("line {line}, column {col}: ")
            });
            err("toml", format!("{}{msg}", at.unwrap_or_default()))
        })?;
        let h = raw.worksheet;
        if h.id.trim().is_empty() {
            return Err(err("worksheet.id", "must not be empty"));
        }
        let activity = sheet_activity(h.activity.as_deref(), h.model.as_deref())?;
        let activity_ref: &dyn Activity = &*activity;
        let sheet_rtol = match h.rtol {
            Some(r) => positive("worksheet.rtol", r)?,
            None => DEFAULT_RTOL,
        };
        let euler_dt = match &h.euler_dt {
            Some(v) => {
                let s = Unit::parse("s")
                    .and_then(|u| u.read(&v.text()))
                    .map_err(|m| err("worksheet.euler_dt", m))?;
                positive("worksheet.euler_dt", s)?
            }
            None => DEFAULT_EULER_DT,
        };

        // Fixed parameters: each must be accepted by the activity.
        let mut base = activity_ref.defaults();
        let mut set = Vec::new();
        for (name, v) in &raw.set {
            let t = v.text();
            assign(&mut base, name, &t).map_err(|m| err(format!("set.{name}"), m))?;
            set.push((name.clone(), t));
        }

        if raw.variant.len() > MAX_DRAWS {
            return Err(err(
                "variant",
                format!(
                    "at most {MAX_DRAWS} drawn parameters, got {}",
                    raw.variant.len()
                ),
            ));
        }
        let mut draws = Vec::new();
        for (name, d) in &raw.variant {
            draws.push(load_draw(activity_ref, &base, name, d)?);
        }

        if raw.questions.len() > MAX_QUESTIONS {
            return Err(err(
                "questions",
                format!(
                    "at most {MAX_QUESTIONS} questions, got {}",
                    raw.questions.len()
                ),
            ));
        }
        let known = known_names(activity_ref);
        let mut questions: Vec<Question> = Vec::new();
        for (i, q) in raw.questions.iter().enumerate() {
            let at = |f: &str| {
                if f.is_empty() {
                    format!("questions[{i}] (question \"{}\")", q.id)
                } else {
                    format!("questions[{i}].{f} (question \"{}\")", q.id)
                }
            };
            if q.id.trim().is_empty() {
                return Err(err(format!("questions[{i}].id"), "must not be empty"));
            }
            if questions.iter().any(|p| p.id == q.id) {
                return Err(err(at("id"), "another question has this id"));
            }
            let question =
                load_question(activity_ref, &base, &known, sheet_rtol, &questions, q, &at)?;
            questions.push(question);
        }
        let title = h.title.unwrap_or_else(|| activity_ref.title().to_string());
        let sheet = Worksheet {
            id: h.id,
            activity,
            title,
            intro: h.intro.unwrap_or_default(),
            set,
            draws,
            questions,
            euler_dt,
            lock: h.lock,
        };
        for (i, q) in sheet.questions.iter().enumerate() {
            sheet
                .placeholders(&q.text)
                .map_err(|m| err(format!("questions[{i}].text (question \"{}\")", q.id), m))?;
        }
        sheet
            .placeholders(&sheet.intro)
            .map_err(|m| err("worksheet.intro", m))?;
        Ok(sheet)
    }

    /// The question with this id.
    pub fn question(&self, id: &str) -> Option<&Question> {
        self.questions.iter().find(|q| q.id == id)
    }

    /// The `{name}` placeholders of a text, each a parameter of the activity.
    fn placeholders(&self, text: &str) -> Result<Vec<String>, String> {
        let mut names = Vec::new();
        let mut rest = text;
        while let Some(open) = rest.find('{') {
            let after = &rest[open + 1..];
            let close = after
                .find('}')
                .ok_or_else(|| "a '{' without its '}'".to_string())?;
            let name = after[..close].trim();
            let p = self.activity.defaults();
            if param_unit(&p, name).is_none() {
                return Err(format!("{{{name}}}: {}", unknown_param(&p, name)));
            }
            names.push(name.to_string());
            rest = &after[close + 1..];
        }
        Ok(names)
    }
}

fn load_draw(
    activity: &dyn Activity,
    base: &Params,
    name: &str,
    d: &RawDraw,
) -> Result<Draw, SheetError> {
    let field = |f: &str| format!("variant.{name}.{f}");
    let (si_unit, whole) = param_unit(base, name).ok_or_else(|| {
        err(
            format!("variant.{name}"),
            if base.specs().iter().any(|s| s.name == name) {
                "only numeric parameters can be drawn".to_string()
            } else {
                unknown_param(base, name)
            },
        )
    })?;
    let unit = unit_field(&field("unit"), d.unit.as_deref().unwrap_or(&si_unit))?;
    let si = Unit::parse(&si_unit).map_err(|m| err(format!("variant.{name}"), m))?;
    if !unit.same_dimension(&si) {
        return Err(err(
            field("unit"),
            format!(
                "{name} is {}, in {si_unit}; '{}' is not",
                si.describe(),
                unit.text
            ),
        ));
    }
    let num = |f: &str, v: &NumOrText| -> Result<f64, SheetError> {
        unit.read(&v.text())
            .map(|s| unit.from_si(s))
            .map_err(|m| err(field(f), m))
    };
    let rule = match (&d.range, &d.values) {
        (Some(_), Some(_)) => {
            return Err(err(
                format!("variant.{name}"),
                "give either range (with step or sig) or values, not both",
            ));
        }
        (None, None) => {
            return Err(err(
                format!("variant.{name}"),
                "give range = [lo, hi] with step or sig, or values = [...]",
            ));
        }
        (None, Some(vs)) => {
            if vs.is_empty() || vs.len() > MAX_VALUES {
                return Err(err(
                    field("values"),
                    format!("needs 1 to {MAX_VALUES} values, got {}", vs.len()),
                ));
            }
            if d.step.is_some() || d.sig.is_some() {
                return Err(err(field("values"), "values take no step or sig"));
            }
            DrawRule::Values(
                vs.iter()
                    .enumerate()
                    .map(|(k, v)| num(&format!("values[{k}]"), v))
                    .collect::<Result<_, _>>()?,
            )
        }
        (Some([lo, hi]), None) => {
            let (lo, hi) = (num("range[0]", lo)?, num("range[1]", hi)?);
            if lo > hi {
                return Err(err(
                    field("range"),
                    format!("the low end {lo} is above the high end {hi}"),
                ));
            }
            match (&d.step, d.sig) {
                (Some(step), None) => {
                    let step = positive(&field("step"), num("step", step)?)?;
                    let n = (hi - lo) / step;
                    if n > 1e9 {
                        return Err(err(
                            field("step"),
                            format!("the range holds {n:.3e} steps; at most 10⁹"),
                        ));
                    }
                    DrawRule::Step { lo, hi, step }
                }
                (None, Some(sig)) if (1..=15).contains(&sig) => DrawRule::Sig { lo, hi, sig },
                (None, Some(sig)) => {
                    return Err(err(field("sig"), format!("must be 1 to 15, got {sig}")));
                }
                (Some(_), Some(_)) => {
                    return Err(err(format!("variant.{name}"), "give step or sig, not both"));
                }
                (None, None) => {
                    return Err(err(
                        format!("variant.{name}"),
                        "a range needs step = ... (a grid) or sig = N (significant figures)",
                    ));
                }
            }
        }
    };
    let draw = Draw {
        param: name.to_string(),
        unit,
        rule,
    };
    // Inside the activity's bounds: the bounds are intervals, so both ends suffice; a
    // whole-number parameter needs whole values.
    let (lo, hi) = draw.bounds();
    for (end, v) in [("low end", lo), ("high end", hi)] {
        let si = draw.unit.to_si(v);
        let mut p = base.clone();
        assign(&mut p, name, &format!("{si:?}")).map_err(|m| {
            err(
                format!("variant.{name}"),
                format!(
                    "the {end} {} is outside the activity's range: {m}",
                    draw.unit.with(&format!("{v}"))
                ),
            )
        })?;
    }
    if whole {
        let ok = match &draw.rule {
            DrawRule::Step { lo, step, .. } => lo.fract() == 0.0 && step.fract() == 0.0,
            DrawRule::Values(vs) => vs.iter().all(|v| v.fract() == 0.0),
            DrawRule::Sig { .. } => false,
        };
        if !ok {
            return Err(err(
                format!("variant.{name}"),
                format!("{name} is a whole number: draw it with whole values and a whole step"),
            ));
        }
    }
    let _ = activity;
    Ok(draw)
}

fn load_question(
    activity: &dyn Activity,
    base: &Params,
    known: &[String],
    sheet_rtol: f64,
    earlier: &[Question],
    q: &RawQuestion,
    at: &dyn Fn(&str) -> String,
) -> Result<Question, SheetError> {
    let kind_name = q.kind.as_deref().unwrap_or("numeric");
    if q.text.len() > MAX_TEXT {
        return Err(err(at("text"), format!("at most {MAX_TEXT} bytes")));
    }
    // Fields that belong to one kind only: refused on the others, so that a `unit` on a
    // choice question is not silently ignored.
    let fields: [(&str, bool, &[&str]); 13] = [
        ("value", q.value.is_some(), &["numeric"]),
        ("unit", q.unit.is_some(), &["numeric"]),
        ("rtol", q.rtol.is_some(), &["numeric"]),
        ("atol", q.atol.is_some(), &["numeric"]),
        ("sig", q.sig.is_some(), &["numeric"]),
        ("method", q.method.is_some(), &["numeric"]),
        ("dt", q.dt.is_some(), &["numeric"]),
        ("carry_forward", !q.carry_forward.is_empty(), &["numeric"]),
        ("choices", q.choices.is_some(), &["choice"]),
        ("answer", q.answer.is_some(), &["choice"]),
        ("answer_from", q.answer_from.is_some(), &["choice"]),
        ("plot", q.plot.is_some(), &["plot"]),
        ("model_answer", q.model_answer.is_some(), &["text"]),
    ];
    if !["numeric", "choice", "text", "plot"].contains(&kind_name) {
        return Err(err(
            at("type"),
            format!("must be numeric, choice, text or plot, got '{kind_name}'"),
        ));
    }
    for (f, present, kinds) in fields {
        if present && !kinds.contains(&kind_name) {
            return Err(err(
                at(f),
                format!(
                    "a {kind_name} question has no {f} (only {})",
                    kinds.join(", ")
                ),
            ));
        }
    }
    let attempts = q.attempts.unwrap_or(match kind_name {
        "choice" | "text" => 1,
        _ => DEFAULT_ATTEMPTS,
    });
    if !(1..=MAX_ATTEMPTS).contains(&attempts) {
        return Err(err(
            at("attempts"),
            format!("must be 1 to {MAX_ATTEMPTS}, got {attempts}"),
        ));
    }
    let credit = match &q.credit {
        Some(c) => {
            if c.len() != attempts as usize {
                return Err(err(
                    at("credit"),
                    format!(
                        "needs one fraction per attempt ({attempts}), got {}",
                        c.len()
                    ),
                ));
            }
            for (k, v) in c.iter().enumerate() {
                if !(0.0..=1.0).contains(v) {
                    return Err(err(
                        at("credit"),
                        format!("credit[{k}] must be 0 to 1, got {v}"),
                    ));
                }
                if k > 0 && *v > c[k - 1] {
                    return Err(err(
                        at("credit"),
                        format!(
                            "must not rise after a wrong attempt: credit[{k}] = {v} is above credit[{}] = {}",
                            k - 1,
                            c[k - 1]
                        ),
                    ));
                }
            }
            c.clone()
        }
        // 1, (n−1)/n, …, 1/n: each wrong attempt costs the same share.
        None => (0..attempts)
            .map(|k| 1.0 - f64::from(k) / f64::from(attempts))
            .collect(),
    };
    let points = match q.points {
        Some(p) if p.is_finite() && (0.0..=1e6).contains(&p) => p,
        Some(p) => return Err(err(at("points"), format!("must be 0 to 10⁶, got {p}"))),
        None => 1.0,
    };
    let mut p = base.clone();
    let mut set = Vec::new();
    for (name, v) in &q.set {
        let t = v.text();
        let exact = crate::variant::exact_values(base, &t);
        assign(&mut p, name, &exact).map_err(|m| err(at(&format!("set.{name}")), m))?;
        set.push((name.clone(), t));
    }
    let kind = match kind_name {
        "numeric" => {
            let value = q.value.clone().ok_or_else(|| {
                err(
                    at("value"),
                    "a numeric question needs value = \"RESULT or expression\"",
                )
            })?;
            let expr = parse_expr(&at("value"), &value, known)?;
            let unit_text = q.unit.as_deref().ok_or_else(|| {
                err(at("unit"), "a numeric question needs the unit its answer is shown in (unit = \"m/s\", \"\" for a pure number)")
            })?;
            let unit = unit_field(&at("unit"), unit_text)?;
            // A result key on its own has a unit: the question's must match it.
            if let Some(r) = activity.results().iter().find(|r| r.key == value.trim()) {
                let si = Unit::parse(r.unit).map_err(|m| err(at("value"), m))?;
                if !unit.same_dimension(&si) {
                    return Err(err(
                        at("unit"),
                        format!(
                            "{} is {} ({}); '{}' is not",
                            r.key,
                            si.describe(),
                            if r.unit.is_empty() {
                                "a pure number"
                            } else {
                                r.unit
                            },
                            unit.text
                        ),
                    ));
                }
            }
            let rtol = match q.rtol {
                Some(r) => positive(&at("rtol"), r)?,
                None => sheet_rtol,
            };
            let atol = match &q.atol {
                Some(v) => {
                    let a = unit.read(&v.text()).map_err(|m| err(at("atol"), m))?;
                    if !(a.is_finite() && a >= 0.0) {
                        return Err(err(at("atol"), format!("must be 0 or more, got {a}")));
                    }
                    a
                }
                None => 0.0,
            };
            let sig = match q.sig {
                Some(s) if (1..=15).contains(&s) => Some(s),
                Some(s) => return Err(err(at("sig"), format!("must be 1 to 15, got {s}"))),
                None => None,
            };
            let numerics = match &q.method {
                None if q.dt.is_some() => {
                    return Err(err(
                        at("dt"),
                        "a step needs its method (method = \"euler\")",
                    ));
                }
                None => None,
                Some(m) => {
                    let method: Method = m.parse().map_err(|e: String| err(at("method"), e))?;
                    let dt = match &q.dt {
                        Some(v) => {
                            let s = Unit::parse("s")
                                .and_then(|u| u.read(&v.text()))
                                .map_err(|m| err(at("dt"), m))?;
                            Some(positive(&at("dt"), s)?)
                        }
                        None if !method.is_adaptive() => {
                            return Err(err(
                                at("dt"),
                                format!(
                                    "{method} is a fixed-step method: give its step, e.g. dt = \"0.01 s\""
                                ),
                            ));
                        }
                        None => None,
                    };
                    Some(Numerics {
                        method,
                        dt,
                        ..Numerics::default()
                    })
                }
            };
            let mut carry_forward = Vec::new();
            for (name, from) in &q.carry_forward {
                let field = at(&format!("carry_forward.{name}"));
                let mut used = false;
                expr.visit_names(&mut |n, _| used |= n == name);
                if !used {
                    return Err(err(
                        field,
                        format!("'{name}' does not appear in the value '{value}'"),
                    ));
                }
                match earlier.iter().find(|e| e.id == *from) {
                    Some(Question {
                        kind: QuestionKind::Numeric(_),
                        ..
                    }) => {}
                    Some(_) => {
                        return Err(err(field, format!("question \"{from}\" is not numeric")));
                    }
                    None => {
                        return Err(err(
                            field,
                            format!(
                                "no earlier question has the id \"{from}\" (an answer is carried forward from a question above this one)"
                            ),
                        ));
                    }
                }
                carry_forward.push((name.clone(), from.clone()));
            }
            QuestionKind::Numeric(NumericSpec {
                value,
                expr,
                unit,
                rtol,
                atol,
                sig,
                numerics,
                carry_forward,
            })
        }
        "choice" => {
            let choices = q.choices.clone().unwrap_or_default();
            if !(2..=MAX_CHOICES).contains(&choices.len()) {
                return Err(err(
                    at("choices"),
                    format!("needs 2 to {MAX_CHOICES} choices, got {}", choices.len()),
                ));
            }
            let (answer, expr) = match (q.answer, &q.answer_from) {
                (Some(k), None) if (1..=choices.len() as u32).contains(&k) => {
                    (ChoiceAnswer::Fixed(k as usize - 1), None)
                }
                (Some(k), None) => {
                    return Err(err(
                        at("answer"),
                        format!(
                            "must be 1 to {} (the choices count from 1), got {k}",
                            choices.len()
                        ),
                    ));
                }
                (None, Some(e)) => {
                    let expr = parse_expr(&at("answer_from"), e, known)?;
                    (ChoiceAnswer::From(e.clone()), Some(expr))
                }
                (Some(_), Some(_)) => {
                    return Err(err(at("answer"), "give answer or answer_from, not both"));
                }
                (None, None) => {
                    return Err(err(
                        at("answer"),
                        "a choice question needs answer = N (from 1) or answer_from = \"expression\"",
                    ));
                }
            };
            QuestionKind::Choice {
                choices,
                answer,
                expr,
            }
        }
        "plot" => {
            let plot = q.plot.clone().ok_or_else(|| {
                err(
                    at("plot"),
                    "a plot question needs plot = \"ID\" of one of the activity's plots",
                )
            })?;
            if !activity.plots().iter().any(|s| s.id == plot) {
                let ids: Vec<&str> = activity.plots().iter().map(|s| s.id).collect();
                return Err(err(
                    at("plot"),
                    format!(
                        "'{plot}' is not a plot of {}; its plots are {}",
                        activity.id(),
                        ids.join(", ")
                    ),
                ));
            }
            QuestionKind::Plot { plot }
        }
        _ => QuestionKind::Text {
            model_answer: q.model_answer.clone(),
        },
    };
    Ok(Question {
        id: q.id.clone(),
        text: q.text.clone(),
        points,
        attempts,
        credit,
        set,
        kind,
    })
}

/// The worksheet's activity: `activity = "ID"` (one of dynlab's) or `model = """…"""` (a
/// model file's text), exactly one of them.
fn sheet_activity(id: Option<&str>, model: Option<&str>) -> Result<SheetActivity, SheetError> {
    match (id, model) {
        (Some(id), None) => dynlab_activities::find(id)
            .map(SheetActivity::Builtin)
            .ok_or_else(|| {
                let ids: Vec<&str> = dynlab_activities::all().iter().map(|a| a.id()).collect();
                let hint = closest(id, &ids)
                    .map(|c| format!("did you mean '{c}'? "))
                    .unwrap_or_default();
                err(
                    "worksheet.activity",
                    format!(
                        "unknown activity '{id}'; {hint}the activities are {} (or give a model file as model = \"\"\"…\"\"\")",
                        ids.join(", ")
                    ),
                )
            }),
        (None, Some(text)) => {
            let model = dynlab_model::Model::parse(text)
                .map_err(|e| err("worksheet.model", e.to_string()))?;
            Ok(SheetActivity::Model {
                activity: Arc::new(ModelActivity::new(model)),
                text: Arc::from(text),
            })
        }
        (Some(_), Some(_)) => Err(err(
            "worksheet.model",
            "give either activity = \"ID\" or model = \"\"\"…\"\"\", not both",
        )),
        (None, None) => Err(err(
            "worksheet.activity",
            "required: activity = \"ID\" (one of dynlab's activities) or model = \"\"\"…\"\"\" (a model file)",
        )),
    }
}
