//! # dynlab-worksheet: an activity as questions, a variant per team, answers checked
//!
//! The paper's teams answer each activity's questions in a report; this crate turns an
//! activity into a worksheet that dynlab marks. The design, in the order data flows:
//!
//! 1. **The file** ([`Worksheet::load`], docs/worksheets.md): TOML naming the activity,
//!    the parameters fixed for everyone (`[set]`), the parameters drawn per team
//!    (`[variant.NAME]`: a range with a step or significant figures, or a list of
//!    values, shown in a unit such as `deg`), and the questions: numeric (a result key
//!    or an expression of results and parameters such as `max_R - L0`, parsed by
//!    [`dynlab_model::expr`]), multiple choice, free text, or "which plot". Every
//!    refusal names its field (`questions[2].rtol (question "max_R"): must be positive`).
//! 2. **The variant** ([`Worksheet::variant`]): a pure function of (worksheet, seed),
//!    drawn with a hand-rolled SplitMix64 so no dependency update can change a team's
//!    numbers (see the `rng` module).
//! 3. **The key** ([`Worksheet::key`]): every numeric answer computed by running the
//!    activity with the variant's parameters at DOP853, rtol = atol = 1e-12, or at the
//!    method and step the question fixes (the spreadsheet's Euler numbers); never typed
//!    by hand. The key also holds the values the common mistakes give (wrong units, sign,
//!    factor 2, the small-angle or particle model, Euler where the accurate answer is
//!    asked), each computed.
//! 4. **The check** ([`check_answer`]): one pure function from (worksheet, key, question,
//!    the team's earlier texts, the typed text) to a [`Verdict`] in plain words, with
//!    attempts and credit, a diagnosis where the numbers show a mistake, and error
//!    carried forward where the worksheet allows it. The command line, the web page and
//!    the classroom all call it, so nothing re-implements the rules.
//!
//! Nothing here does I/O: the caller reads the file and stores the history.
//!
//! ```
//! use dynlab_worksheet::{History, Status, Worksheet, check_answer};
//! let ws = Worksheet::load(r#"
//! [worksheet]
//! id = "swing"
//! activity = "pendulum-g"
//! [variant.theta0]
//! range = [10, 30]
//! step = 5
//! unit = "deg"
//! [[questions]]
//! id = "T"
//! text = "The exact period of a 5 m pendulum released at {theta0}?"
//! value = "period_exact"
//! unit = "s"
//! "#).unwrap();
//! let key = ws.key(7).unwrap();
//! let small = 2.0 * std::f64::consts::PI * (5.0f64 / 9.81).sqrt();
//! let v = check_answer(&ws, &key, "T", &History::new(), &format!("{small} s")).unwrap();
//! // Unless theta0 is so small that the two agree to 1 %, the small-angle period is diagnosed.
//! if v.status == Status::Wrong {
//!     assert!(v.message.contains("small-angle"));
//! }
//! ```

mod check;
mod html;
mod key;
mod quantity;
mod rng;
mod sheet;
mod variant;

pub use check::{
    CLOSE_FACTOR, CheckError, Diagnosis, History, MAX_ANSWER_BYTES, Status, Verdict, check_answer,
};
pub use html::print_html;
pub use key::{Key, KeyAnswer, KeyError, Mistake, MistakeKind, QuestionKey};
pub use quantity::{Family, Unit, fmt_sig, round_sig};
pub use sheet::{
    ChoiceAnswer, DEFAULT_ATTEMPTS, DEFAULT_EULER_DT, DEFAULT_RTOL, Draw, DrawRule, MAX_ATTEMPTS,
    MAX_BYTES, MAX_CHOICES, MAX_DRAWS, MAX_QUESTIONS, MAX_TEXT, MAX_VALUES, NumericSpec, Question,
    QuestionKind, SheetActivity, SheetError, Worksheet,
};
pub use variant::{Given, Variant};

/// The tolerance around `target` (SI) that a numeric question accepts: atol + rtol·|target|,
/// widened to half a unit in the last significant figure when the question asks for figures.
pub fn tolerance(spec: &NumericSpec, target: f64) -> f64 {
    key::tolerance(spec, target)
}
