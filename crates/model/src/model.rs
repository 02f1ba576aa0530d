//! A model file read and checked: every name resolved, every equation matched to its
//! state, every error located at a line and column of the file.

use crate::expr::{Expr, ExprKind, FUNCTIONS, Span};
use crate::file::{self, NumOrText, RawFile, RawOutput, RawParam, RawShape, RawState};
use crate::limits::{
    MAX_COORDINATES, MAX_DERIVATION_WORK, MAX_SHOW_WORK, MAX_SHOWN_SIZE, MAX_SIMPLIFY_WORK,
    MAX_STATES, Stop, Work, exhausted_message, grouped,
};
use dynlab_activities::param::closest;
use dynlab_activities::units::{Dimension, UnitError, parse_any, parse_quantity};
use std::collections::{HashMap, HashSet};
use std::fmt;
use toml::Spanned;

/// A refused model file: where (line and column, 1-based, columns in characters), what
/// is wrong and what was expected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("line {line}, column {column}: {message}")]
pub struct ModelError {
    /// Line in the file (1-based).
    pub line: usize,
    /// Column in that line (1-based, in characters).
    pub column: usize,
    /// The section or name at fault (`equations`, `params.k`, `R''`).
    pub field: String,
    /// What is wrong, and what was expected.
    pub message: String,
    /// The text of that line, for [`ModelError::render`].
    pub line_text: String,
    /// How many characters to underline.
    pub width: usize,
}

impl ModelError {
    /// The error as a compiler prints it: `file:line:column: message`, the line, a caret.
    pub fn render(&self, file_name: &str) -> String {
        let gutter = self.line.to_string().len();
        format!(
            "{file_name}:{}:{}: {}\n{:gutter$} |\n{} | {}\n{:gutter$} | {}{}",
            self.line,
            self.column,
            self.message,
            "",
            self.line,
            self.line_text,
            "",
            " ".repeat(self.column.saturating_sub(1)),
            "^".repeat(self.width.max(1)),
        )
    }
}

/// The file text, to turn byte offsets into lines and columns.
#[derive(Debug, Clone)]
pub struct Source {
    text: String,
}

impl Source {
    /// Line and column (1-based, columns in characters) of byte `offset`.
    pub fn line_col(&self, offset: usize) -> (usize, usize) {
        let offset = offset.min(self.text.len());
        let before = self.text.get(..offset).unwrap_or("");
        let line = before.matches('\n').count() + 1;
        let line_start = before.rfind('\n').map_or(0, |i| i + 1);
        let column = self
            .text
            .get(line_start..offset)
            .map_or(1, |s| s.chars().count() + 1);
        (line, column)
    }

    /// An error at bytes `offset..offset + len`.
    pub fn error(
        &self,
        offset: usize,
        len: usize,
        field: impl Into<String>,
        message: impl Into<String>,
    ) -> ModelError {
        let (line, column) = self.line_col(offset);
        let line_text = self.text.lines().nth(line - 1).unwrap_or("").to_string();
        let width = self
            .text
            .get(offset..(offset + len).min(self.text.len()))
            .map_or(1, |s| s.lines().next().unwrap_or("").chars().count());
        ModelError {
            line,
            column,
            field: field.into(),
            message: message.into(),
            line_text,
            width,
        }
    }
}

/// An expression with where it was written.
#[derive(Debug, Clone)]
pub struct Src {
    /// The parsed expression.
    pub expr: Expr,
    /// As typed.
    pub text: String,
    /// File offset of the text's first byte.
    pub origin: usize,
    /// True when byte k of the text is byte origin + k of the file (no escapes).
    pub exact: bool,
}

impl Src {
    /// File offset and length of `span` of this expression.
    pub fn locate(&self, span: Span) -> (usize, usize) {
        if self.exact {
            (
                self.origin + span.start,
                span.end.saturating_sub(span.start),
            )
        } else {
            (self.origin, self.text.len())
        }
    }
}

/// A parameter.
#[derive(Debug, Clone)]
pub struct Param {
    /// Name (`k`).
    pub name: String,
    /// Default in SI units.
    pub value: f64,
    /// Its dimension, from the unit it was written with (plain numbers: dimensionless).
    pub dimension: Dimension,
    /// One line of meaning.
    pub meaning: String,
    /// Allowed range (SI, inclusive).
    pub range: Option<[f64; 2]>,
}

/// A state variable.
#[derive(Debug, Clone)]
pub struct State {
    /// Name (`R`, `Rdot`).
    pub name: String,
    /// SI unit text ("" when not known).
    pub unit: String,
    /// Initial value: an expression of the parameters.
    pub initial: Src,
    /// One line of meaning.
    pub meaning: String,
}

/// The dimension of a unit text as a file gives it: None when no unit is given (or
/// one that cannot be read), so "unknown" is not mistaken for "a plain number".
fn declared_dimension(unit: &str) -> Option<Dimension> {
    Dimension::of_unit(unit).filter(|_| !unit.trim().is_empty())
}

impl State {
    /// Its dimension, when its unit is known.
    pub fn dimension(&self) -> Option<Dimension> {
        declared_dimension(&self.unit)
    }
}

impl Output {
    /// Its dimension, when its unit is given.
    pub fn dimension(&self) -> Option<Dimension> {
        declared_dimension(&self.unit)
    }
}

/// The equation giving one state's derivative.
#[derive(Debug, Clone)]
pub struct Equation {
    /// How it was written on the left (`R''`, `x'`).
    pub lhs: String,
    /// The state whose derivative the right side is (for `R''`: `Rdot`).
    pub state: usize,
    /// The right side as written.
    pub rhs: Src,
    /// True for the implicit `R' = Rdot` of a second-order equation.
    pub implicit: bool,
}

/// A derived quantity.
#[derive(Debug, Clone)]
pub struct Output {
    /// Name (`speed`).
    pub name: String,
    /// Unit text as given ("" when not given).
    pub unit: String,
    /// The expression.
    pub expr: Src,
    /// One line of meaning.
    pub meaning: String,
}

/// An event: a function of the state whose sign change is recorded or ends the run.
#[derive(Debug, Clone)]
pub struct EventDef {
    /// Name (`slack`); results are `<name>_t` and `<name>_<var>`.
    pub name: String,
    /// g(t, y).
    pub expr: Src,
    /// Which crossings count.
    pub direction: dynlab_core::Direction,
    /// Stop the run there.
    pub stop: bool,
    /// States or outputs whose values at the first hit are results.
    pub report: Vec<String>,
}

/// How a reported quantity is summarised.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Summary {
    /// Largest value and when: `max_q`, `t_max_q`.
    Max,
    /// Smallest value and when: `min_q`, `t_min_q`.
    Min,
    /// Value at the end of the run: `final_q`.
    Final,
}

/// A plot: columns against one column.
#[derive(Debug, Clone)]
pub struct PlotDef {
    /// Id.
    pub id: String,
    /// Title.
    pub title: String,
    /// x column: one for every curve, or one per curve.
    pub x: Vec<String>,
    /// y columns.
    pub y: Vec<String>,
    /// Legend entries (empty: the y columns' names).
    pub labels: Vec<String>,
    /// Same scale on both axes.
    pub equal_aspect: bool,
}

/// The kinds of scene shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ShapeKind {
    /// `at`, `size`
    Pivot,
    /// `from`, `to`, `width`
    Rod,
    /// `from`, `to`, `coils`, `radius`
    Spring,
    /// `at`, `r`, `label`, `trail`
    Mass,
    /// `y`, `x0`, `x1`
    Ground,
    /// `from`, `to`
    Wall,
}

/// A shape of the scene with its coordinates as expressions.
#[derive(Debug, Clone)]
pub struct ShapeDef {
    /// Which shape.
    pub kind: ShapeKind,
    /// Its expressions, in the order the kind lists them.
    pub exprs: Vec<Src>,
    /// Turns of a spring.
    pub coils: u32,
    /// A mass's label.
    pub label: String,
    /// Trace a mass's path (its `at` are two column names).
    pub trail: bool,
}

/// A checked model.
#[derive(Debug, Clone)]
pub struct Model {
    /// Id (`dynlab solve` prints it).
    pub id: String,
    /// Title.
    pub title: String,
    /// One line.
    pub summary: String,
    /// The problem statement as given (the equations are appended when shown).
    pub statement: String,
    /// Parameters, `t_end` and the initial values written as numbers (`R0`) included.
    pub params: Vec<Param>,
    /// The state vector, in order: positions of second-order equations, their
    /// velocities, then the first-order states.
    pub states: Vec<State>,
    /// One per state, in state order.
    pub equations: Vec<Equation>,
    /// Derived quantities.
    pub outputs: Vec<Output>,
    /// Events.
    pub events: Vec<EventDef>,
    /// Reported summaries of states and outputs.
    pub summaries: Vec<(Summary, String)>,
    /// Plots.
    pub plots: Vec<PlotDef>,
    /// The scene.
    pub scene: Vec<ShapeDef>,
    /// Every equation is second order: the state is `[q, q']` (Verlet can run it).
    pub second_order: bool,
    /// For a model given by `[lagrangian]`: the energies and the equations derived from
    /// them. Its coordinates are the first n states, their velocities the next n, and
    /// the right side of each velocity's equation is the acceleration `q''`.
    pub lagrange: Option<Lagrange>,
    /// For a model whose `[equations]` are (partly) implicit, linear in the
    /// accelerations but not solved for them: those equations and the mass matrix and
    /// right side made from them. Its coordinates are the first n states, as for a
    /// Lagrangian model.
    pub coupled: Option<Coupled>,
    /// The file sets a start time (`[model] t0`): the parameter `t0`, the time of the
    /// initial values. Without it a run starts at t = 0.
    pub has_start_time: bool,
    /// The file, for locating run-time errors.
    pub source: Source,
}

/// A model given by its energies: `[lagrangian]` with T, V and generalized forces Q, and
/// the Euler–Lagrange equations derived from them,
///
/// d/dt ∂L/∂q̇ᵢ − ∂L/∂qᵢ = Qᵢ,  L = T − V,
///
/// written as M(t, q, q̇) q̈ = f(t, q, q̇) with
/// Mᵢⱼ = ∂²L/∂q̇ᵢ∂q̇ⱼ and fᵢ = Qᵢ + ∂L/∂qᵢ − Σⱼ ∂²L/∂q̇ᵢ∂qⱼ q̇ⱼ − ∂²L/∂q̇ᵢ∂t.
/// M is solved numerically at every evaluation ([`crate::compile::Accelerations`]).
#[derive(Debug, Clone)]
pub struct Lagrange {
    /// Kinetic energy as written.
    pub kinetic: Src,
    /// Potential energy as written (None: zero).
    pub potential: Option<Src>,
    /// Generalized force on each coordinate as written (None: zero).
    pub forces: Vec<Option<Src>>,
    /// M, n × n row major, outputs inlined.
    pub mass: Vec<Expr>,
    /// f, outputs inlined.
    pub force: Vec<Expr>,
    /// The equations as [`Model::derived_equations`] gives them: simplified for reading
    /// once, when the file was read. Empty when they are too big to show (`hidden`).
    pub shown: Vec<(Expr, Expr)>,
    /// How many entries of M and f are shown as derived, not simplified (simplifying them
    /// would have taken more than [`MAX_SIMPLIFY_WORK`], or all of them together more than
    /// [`MAX_SHOW_WORK`]).
    pub unsimplified: usize,
    /// The size (operations) of the equations when it is more than [`MAX_SHOWN_SIZE`]:
    /// they are solved all the same, but not shown.
    pub hidden: Option<usize>,
    /// The accelerations solved for, `q'' = …`, factored for reading, where M is small
    /// or diagonal enough to invert symbolically (`solved_accelerations`); empty
    /// otherwise (and for a constrained model).
    pub solved: Vec<(Expr, Expr)>,
    /// Rayleigh's dissipation function D as written: Qᵢ gets −∂D/∂q̇ᵢ.
    pub dissipation: Option<Src>,
    /// Forces applied at points: Qᵢ gets F·∂r/∂qᵢ from each.
    pub point_forces: Vec<PointForce>,
    /// Holonomic constraints gₖ(q, t) = 0, each with its multiplier λₖ.
    pub constraints: Vec<Constraint>,
    /// For a constrained model, the system solved at every evaluation for q̈ and λ
    /// together (see [`Constraint`]): the (n + m)² entries of [M −Jᵀ; J 0], row major,
    /// and the right side [f; −ḡ̇ − 2α ġ − α² g]. None without constraints.
    pub augmented: Option<(Vec<Expr>, Vec<Expr>)>,
    /// Baumgarte's rate α (1/s) with which a drift from the constraints decays.
    pub baumgarte: f64,
}

/// A force applied at a point of the mechanism (`[[lagrangian.point_forces]]`): its
/// generalized force on coordinate qᵢ is the virtual work per δqᵢ, Qᵢ = F·∂r/∂qᵢ.
#[derive(Debug, Clone)]
pub struct PointForce {
    /// Its name in messages (`drag`, or `point_forces[2]`).
    pub name: String,
    /// The point's position, one expression per component.
    pub r: Vec<Src>,
    /// The force, one expression per component.
    pub force: Vec<Src>,
}

impl PointForce {
    /// The field errors name: `lagrangian.point_forces.drag`, or
    /// `lagrangian.point_forces[2]` for one without a name.
    pub fn field(&self) -> String {
        if self.name.starts_with("point_forces[") {
            format!("lagrangian.{}", self.name)
        } else {
            format!("lagrangian.point_forces.{}", self.name)
        }
    }
}

/// A holonomic constraint g(q, t) = 0 of a `[lagrangian]` model, with its Lagrange
/// multiplier λ, reported under the constraint's name.
///
/// With m constraints the equations of motion are M q̈ = f + Jᵀλ, J = ∂g/∂q (m × n): the
/// constraint force on coordinate qᵢ is Σₖ λₖ ∂gₖ/∂qᵢ, so λₖ is the force along gₖ's
/// gradient per unit of that gradient (for g = l − |r| in Cartesian coordinates, a rod's
/// tension, pulling towards the pivot). Differentiating g twice along the motion,
/// g̈ = J q̈ + h with h = Σⱼ ∂ġ/∂qⱼ q̇ⱼ + ∂ġ/∂t, makes the index-1 system
///
/// ```text
/// [ M  −Jᵀ ] [ q̈ ]   [ f                     ]
/// [ J   0  ] [ λ ] = [ −h − 2α ġ − α² g      ]
/// ```
///
/// solved at every evaluation. The last two terms are Baumgarte's stabilisation
/// (Baumgarte 1972, Comput. Methods Appl. Mech. Eng. 1, 1–16) with β = α: on the exact
/// solution g = ġ = 0 and they vanish; a numerical drift obeys g̈ + 2αġ + α²g = 0 and
/// decays like e^{−αt} instead of growing.
#[derive(Debug, Clone)]
pub struct Constraint {
    /// The multiplier's name (the key in `[lagrangian.constraints]`).
    pub name: String,
    /// g as written.
    pub g: Src,
    /// g with the outputs it uses substituted.
    pub value: Expr,
    /// ∂g/∂qⱼ, one per coordinate.
    pub gradient: Vec<Expr>,
    /// ∂g/∂t.
    pub partial_t: Expr,
    /// ġ = Σⱼ ∂g/∂qⱼ q̇ⱼ + ∂g/∂t.
    pub rate: Expr,
}

impl Lagrange {
    /// Number of coordinates.
    pub fn n(&self) -> usize {
        self.force.len()
    }
}

/// Equations linear in the accelerations, not solved for them: M(t, q, q̇) q̈ = f(t, q, q̇)
/// as Lagrange's equations come out on paper, each equation written with its
/// accelerations on either side (`"(M + m)*x'' + m*l*cos(phi)*phi''" = "..."`).
///
/// For each equation, with r = left − right (linear in q̈, checked when the file is read):
/// Mᵢⱼ = ∂r/∂q̈ⱼ and fᵢ = −r at q̈ = 0. A second-order coordinate with an explicit equation
/// `q'' = g` is a row q̈ = g of the same system, so implicit equations may use its
/// acceleration. M is solved numerically at every evaluation, by the same elimination as
/// a Lagrangian model's ([`crate::compile::Accelerations`]).
#[derive(Debug, Clone)]
pub struct Coupled {
    /// The implicit equations as written: left side, right side.
    pub written: Vec<(Src, Src)>,
    /// M, n × n row major, over the first n states (the second-order coordinates).
    pub mass: Vec<Expr>,
    /// f.
    pub force: Vec<Expr>,
}

impl Coupled {
    /// Number of coordinates solved for together.
    pub fn n(&self) -> usize {
        self.force.len()
    }
}

/// The name that stands for coordinate q's acceleration inside a Lagrangian model's
/// equations (`theta''`: no typed expression can contain it).
pub fn acceleration_name(q: &str) -> String {
    format!("{q}''")
}

/// The name that stands for a constraint's multiplier inside the model (`λ[N]`: no
/// typed expression can contain it); the constraint's own name is an output of it.
pub fn multiplier_name(constraint: &str) -> String {
    format!("λ[{constraint}]")
}

/// The constraint whose multiplier `name` stands for ([`multiplier_name`]).
fn multiplier_of(name: &str) -> Option<&str> {
    name.strip_prefix("λ[")?.strip_suffix(']')
}

/// Does `e` (outputs substituted) use a constraint's multiplier?
pub(crate) fn uses_multiplier(e: &Expr) -> bool {
    let mut found = false;
    e.visit_names(&mut |n, _| found |= multiplier_of(n).is_some());
    found
}

/// The parameter that holds the start value of a state written as a number: `R0` for
/// `R`, `thetadot0` for `thetadot`, and `theta1_0`, `theta1dot_0` for names with a
/// digit in them (`theta10` would read as θ₁₀, `theta1dot0` as θ̇₁ times 0).
///
/// ```
/// use dynlab_model::model::start_value_name;
/// assert_eq!(start_value_name("R"), "R0");
/// assert_eq!(start_value_name("thetadot"), "thetadot0");
/// assert_eq!(start_value_name("theta1"), "theta1_0");
/// assert_eq!(start_value_name("x2dot"), "x2dot_0");
/// ```
pub fn start_value_name(state: &str) -> String {
    if state.contains(|c: char| c.is_ascii_digit()) {
        format!("{state}_0")
    } else {
        format!("{state}0")
    }
}

const RESERVED: &[&str] = &["t", "pi"];

fn is_identifier(name: &str) -> bool {
    let mut chars = name.chars();
    chars
        .next()
        .is_some_and(|c| c.is_ascii_alphabetic() || c == '_')
        && chars.all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// What a name refers to.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Sym {
    /// Time.
    T,
    /// Parameter i.
    Param(usize),
    /// State i.
    State(usize),
    /// Output i.
    Output(usize),
    /// The acceleration of coordinate i of a Lagrangian model.
    Accel(usize),
    /// The multiplier of constraint k of a Lagrangian model (its constraint force).
    Multiplier(usize),
}

impl fmt::Display for Model {
    /// The model's equations, as the statement shows them: typed ones as written; for a
    /// Lagrangian model the energies as written and the equations derived from them,
    /// simplified.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let Some(lag) = &self.lagrange else {
            for e in self
                .equations
                .iter()
                .filter(|e| !e.implicit && !is_solved(e))
            {
                writeln!(f, "  {} = {}", e.lhs, e.rhs.text.trim())?;
            }
            if let Some(c) = &self.coupled {
                for (lhs, rhs) in &c.written {
                    writeln!(f, "  {} = {}", lhs.text.trim(), rhs.text.trim())?;
                }
                writeln!(
                    f,
                    "solved for the accelerations {} at every step",
                    self.states[..c.n()]
                        .iter()
                        .map(|s| acceleration_name(&s.name))
                        .collect::<Vec<_>>()
                        .join(", ")
                )?;
            }
            return Ok(());
        };
        writeln!(f, "  T = {}", lag.kinetic.text.trim())?;
        if let Some(v) = &lag.potential {
            writeln!(f, "  V = {}", v.text.trim())?;
        }
        for (s, q) in self.states.iter().zip(&lag.forces) {
            if let Some(q) = q {
                writeln!(f, "  Q_{} = {}", s.name, q.text.trim())?;
            }
        }
        if let Some(d) = &lag.dissipation {
            writeln!(f, "  D = {}", d.text.trim())?;
        }
        let list = |v: &[Src]| {
            v.iter()
                .map(|s| s.text.trim())
                .collect::<Vec<_>>()
                .join(", ")
        };
        for pf in &lag.point_forces {
            writeln!(
                f,
                "  {}: F = ({}) at r = ({})",
                pf.name,
                list(&pf.force),
                list(&pf.r)
            )?;
        }
        for c in &lag.constraints {
            writeln!(f, "  constraint {}: {} = 0", c.name, c.g.text.trim())?;
        }
        let mut with = Vec::new();
        if lag.dissipation.is_some() {
            with.push("Q includes −∂D/∂q̇");
        }
        if !lag.point_forces.is_empty() {
            with.push("Q includes F·∂r/∂q of each point force");
        }
        if !lag.constraints.is_empty() {
            with.push("each constraint force λ ∂g/∂q on the right, λ under the constraint's name");
        }
        writeln!(
            f,
            "derived by Lagrange's equations, d/dt ∂L/∂q̇ − ∂L/∂q = Q, L = T − V{}:",
            if with.is_empty() {
                String::new()
            } else {
                format!(" ({})", with.join("; "))
            }
        )?;
        for (lhs, rhs) in &lag.shown {
            writeln!(f, "  {lhs} = {rhs}")?;
        }
        if !lag.solved.is_empty() {
            writeln!(f, "solved for the accelerations:")?;
            for (lhs, rhs) in &lag.solved {
                writeln!(f, "  {lhs} = {rhs}")?;
            }
        }
        if let Some(size) = lag.hidden {
            writeln!(f, "  ({})", hidden_note(size))?;
        } else if lag.unsimplified > 0 {
            writeln!(
                f,
                "  ({} of the {} entries of M and f are shown as derived, not simplified: simplifying them would take more than dynlab's limit of {} operations for one, {} for all)",
                lag.unsimplified,
                lag.n() * lag.n() + lag.n(),
                grouped(MAX_SIMPLIFY_WORK),
                grouped(MAX_SHOW_WORK)
            )?;
        }
        Ok(())
    }
}

/// Why a model's derived equations are not shown.
fn hidden_note(size: usize) -> String {
    format!(
        "the derived equations have {} operations, too many to show (at most {}); they are solved all the same",
        grouped(size),
        grouped(MAX_SHOWN_SIZE)
    )
}

impl Model {
    /// How many accelerations are solved for at each evaluation (the first n states'),
    /// for a Lagrangian model or one with implicit equations; None when every equation
    /// is explicit.
    pub fn n_accelerations(&self) -> Option<usize> {
        match (&self.lagrange, &self.coupled) {
            (Some(lag), _) => Some(lag.n()),
            (None, Some(c)) => Some(c.n()),
            (None, None) => None,
        }
    }

    /// The mass matrix and right side solved for the accelerations, when there are any
    /// ([`Model::n_accelerations`]).
    pub fn accelerations(&self) -> Option<crate::compile::Accelerations<'_>> {
        use crate::compile::Accelerations;
        match (&self.lagrange, &self.coupled) {
            (Some(lag), _) => Some(match &lag.augmented {
                Some((mass, force)) => Accelerations { mass, force },
                None => Accelerations {
                    mass: &lag.mass,
                    force: &lag.force,
                },
            }),
            (None, Some(c)) => Some(Accelerations {
                mass: &c.mass,
                force: &c.force,
            }),
            (None, None) => None,
        }
    }

    /// A Lagrangian model's equations of motion, simplified for reading: for each
    /// coordinate, Σⱼ Mᵢⱼ q̈ⱼ on the left and fᵢ on the right (empty for typed models).
    ///
    /// They were simplified once, when the file was read (within a work limit: entries
    /// too big to simplify are shown as derived, and [`Lagrange::unsimplified`] counts
    /// them), so asking again costs a copy.
    pub fn derived_equations(&self) -> Vec<(Expr, Expr)> {
        self.lagrange
            .as_ref()
            .map(|lag| lag.shown.clone())
            .unwrap_or_default()
    }

    /// [`Model::derived_equations`] as LaTeX, one `lhs = rhs` per coordinate; for a model
    /// with implicit equations, its explicit equations and then the implicit ones as
    /// written (empty for a model whose equations are all explicit).
    pub fn derived_latex(&self) -> Vec<String> {
        use crate::simplify::latex;
        let Some(lag) = &self.lagrange else {
            let Some(c) = &self.coupled else {
                return Vec::new();
            };
            // The explicit equations, then the implicit ones as written.
            let mut out: Vec<String> = self
                .equations
                .iter()
                .filter(|e| !e.implicit && !is_solved(e))
                .map(|e| {
                    // x'' is written as the acceleration of x, x' as its rate.
                    let lhs = match e.lhs.strip_suffix("''") {
                        Some(_) => crate::simplify::latex_name(&e.lhs),
                        None => format!(
                            r"\dot{{{}}}",
                            crate::simplify::latex_name(e.lhs.trim_end_matches('\''))
                        ),
                    };
                    format!("{lhs} = {}", latex(&e.rhs.expr))
                })
                .collect();
            out.extend(
                c.written
                    .iter()
                    .map(|(l, r)| format!("{} = {}", latex(&l.expr), latex(&r.expr))),
            );
            return out;
        };
        if let Some(size) = lag.hidden {
            // A LaTeX comment: pasted into a document it says why nothing is there.
            return vec![format!("% {}", hidden_note(size))];
        }
        lag.shown
            .iter()
            .chain(&lag.solved)
            .map(|(l, r)| format!("{} = {}", latex(l), latex(r)))
            .collect()
    }
}

struct Loader<'a> {
    src: &'a Source,
    text: &'a str,
}

impl Loader<'_> {
    fn err_at(&self, span: std::ops::Range<usize>, field: &str, message: String) -> ModelError {
        self.src.error(
            span.start,
            span.end.saturating_sub(span.start),
            field,
            message,
        )
    }

    /// Parses an expression that is the whole TOML value at `span`.
    fn expr_value(
        &self,
        text: &str,
        span: std::ops::Range<usize>,
        field: &str,
    ) -> Result<Src, ModelError> {
        let start = file::content_start(self.text, span.clone());
        self.expr_at(text, start, span.start, field)
    }

    /// Parses an expression written inside the inline table at `within`.
    fn expr_inside(
        &self,
        text: &str,
        within: std::ops::Range<usize>,
        field: &str,
    ) -> Result<Src, ModelError> {
        let start = file::find_inside(self.text, within.clone(), text);
        self.expr_at(text, start, within.start, field)
    }

    fn expr_at(
        &self,
        text: &str,
        start: Option<usize>,
        fallback: usize,
        field: &str,
    ) -> Result<Src, ModelError> {
        self.parsed_at(text, start, fallback, field, Expr::parse)
    }

    /// Parses a side of an equation, in which accelerations (`x''`) may appear, that is
    /// the whole TOML value (or key) at `span`.
    fn equation_side(
        &self,
        text: &str,
        span: std::ops::Range<usize>,
        field: &str,
    ) -> Result<Src, ModelError> {
        let start = file::content_start(self.text, span.clone());
        self.parsed_at(
            text,
            start,
            span.start,
            field,
            Expr::parse_with_accelerations,
        )
    }

    fn parsed_at(
        &self,
        text: &str,
        start: Option<usize>,
        fallback: usize,
        field: &str,
        parse: fn(&str) -> Result<Expr, crate::expr::SyntaxError>,
    ) -> Result<Src, ModelError> {
        let src = Src {
            expr: Expr::num(0.0),
            text: text.to_string(),
            origin: start.unwrap_or(fallback),
            exact: start.is_some(),
        };
        match parse(text) {
            Ok(expr) => Ok(Src { expr, ..src }),
            Err(e) => {
                let (offset, len) = src.locate(e.span);
                Err(self
                    .src
                    .error(offset, len, field, format!("{field}: {}", e.message)))
            }
        }
    }
}

/// The dimension and SI value of a number typed with a unit of any dimension
/// (`0.4 kg/m`). Plain numbers are dimensionless.
fn quantity(text: &str) -> Result<(Dimension, f64), UnitError> {
    parse_any(text).map(|(v, d)| (d, v))
}

/// The start value of a velocity left out: rest, in the coordinate's unit per second
/// when it has one (0 rad/s, 0 m/s), else a plain 0.
fn rest_velocity(position: &RawState) -> NumOrText {
    let position = match position {
        RawState::Short(t) => t.text(),
        RawState::Full(f) => with_unit(&f.initial.text(), f.unit.as_deref()),
    };
    quantity(&position)
        .ok()
        .filter(|(d, _)| !d.is_dimensionless())
        .map(|(d, _)| format!("0 {}", (d / Dimension::TIME).si_unit()))
        .filter(|t| quantity(t).is_ok())
        .map_or(NumOrText::Num(0.0), NumOrText::Text)
}

/// True when `text` starts like a number (so it is meant as a quantity, not an
/// expression).
fn starts_numeric(text: &str) -> bool {
    let t = text.trim().trim_start_matches(['+', '-']);
    t.starts_with(|c: char| c.is_ascii_digit() || c == '.')
}

impl Model {
    /// Reads and checks a model file.
    ///
    /// ```
    /// let text = r#"
    /// [model]
    /// id = "decay"
    /// [params]
    /// k = "2 1/s"
    /// [state]
    /// x = "1 m"
    /// [equations]
    /// "x'" = "-k*x"
    /// "#;
    /// let model = dynlab_model::Model::parse(text).unwrap();
    /// assert_eq!(model.states[0].name, "x");
    /// let err = dynlab_model::Model::parse(&text.replace("-k*x", "-kk*x")).unwrap_err();
    /// assert_eq!((err.line, err.column), (9, 10));
    /// assert!(err.message.contains("did you mean k?"));
    /// ```
    pub fn parse(text: &str) -> Result<Model, ModelError> {
        let source = Source {
            text: text.to_string(),
        };
        let mut raw: RawFile = toml::from_str(text).map_err(|e| toml_error(&source, text, &e))?;
        let l = Loader { src: &source, text };
        let model_span = raw.model.span();
        let m = raw.model.into_inner();
        if !m
            .id
            .chars()
            .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
            || m.id.is_empty()
        {
            return Err(l.err_at(
                model_span,
                "model.id",
                format!("model.id '{}' must be letters, digits, '-' or '_'", m.id),
            ));
        }

        // Parameters.
        let mut params: Vec<Param> = Vec::new();
        let mut param_spans: Vec<std::ops::Range<usize>> = Vec::new();
        for (name, entry) in &raw.params {
            let span = entry.span();
            let field = format!("params.{name}");
            check_new_name(&l, name, span.clone(), &field, &[])?;
            let (value, unit, meaning, range) = match entry.get_ref() {
                RawParam::Short(v) => (v.clone(), None, None, None),
                RawParam::Full(f) => (f.value.clone(), f.unit.clone(), f.meaning.clone(), f.range),
            };
            let text = match unit {
                Some(u) => format!("{} {u}", value.text()),
                None => value.text(),
            };
            let (dimension, v) = quantity(&text).map_err(|e| {
                l.err_at(
                    span.clone(),
                    &field,
                    format!(
                        "{field}: '{text}' is not a number with a unit dynlab knows ({e}); \
                         write e.g. \"0.25 kg\", \"10 N/m\", \"0.4 kg/m\", \"9.81 m/s^2\" \
                         or a plain number in SI units"
                    ),
                )
            })?;
            if let Some([lo, hi]) = range
                && !(lo <= v && v <= hi)
            {
                return Err(l.err_at(
                    span,
                    &field,
                    format!("{field}: the value {v} (SI) is outside its range [{lo}, {hi}]"),
                ));
            }
            params.push(Param {
                name: name.clone(),
                value: v,
                dimension,
                meaning: meaning.unwrap_or_default(),
                range,
            });
            param_spans.push(span);
        }
        if !params.iter().any(|p| p.name == "t_end") {
            let (v, at) = match &m.t_end {
                Some(t) => {
                    let text = t.get_ref().text();
                    let v = parse_quantity(&text, Dimension::TIME).map_err(|e| {
                        l.err_at(t.span(), "model.t_end", format!("model.t_end {e}"))
                    })?;
                    (v, t.span())
                }
                None => (10.0, model_span.clone()),
            };
            if v <= 0.0 {
                return Err(l.err_at(at, "model.t_end", "model.t_end must be positive".into()));
            }
            params.push(Param {
                name: "t_end".into(),
                value: v,
                dimension: Dimension::TIME,
                meaning: "end of the integration".into(),
                range: Some([f64::MIN_POSITIVE, f64::INFINITY]),
            });
            param_spans.push(at);
        }

        let has_start_time = m.t0.is_some();
        if let Some(t0) = &m.t0 {
            let text = t0.get_ref().text();
            let v = parse_quantity(&text, Dimension::TIME)
                .map_err(|e| l.err_at(t0.span(), "model.t0", format!("model.t0 {e}")))?;
            if let Some(k) = params.iter().position(|p| p.name == "t0") {
                return Err(l.err_at(
                    param_spans[k].clone(),
                    "params.t0",
                    "params.t0: [model] t0 makes the parameter t0, the start time; give the start time there only, or rename this parameter".into(),
                ));
            }
            let t_end = params
                .iter()
                .find(|p| p.name == "t_end")
                .map_or(10.0, |p| p.value);
            if !v.is_finite() || v >= t_end {
                return Err(l.err_at(
                    t0.span(),
                    "model.t0",
                    format!("model.t0 = {v} s must be before t_end = {t_end} s"),
                ));
            }
            params.push(Param {
                name: "t0".into(),
                value: v,
                dimension: Dimension::TIME,
                meaning: "start of the integration (the time of the initial values)".into(),
                range: None,
            });
            param_spans.push(t0.span());
        }

        // Equations: which states have derivatives, and of which order.
        struct Eq {
            name: String,
            order: u8,
            rhs: Src,
            lhs: String,
            span: std::ops::Range<usize>,
        }
        impl Eq {
            /// `q'' = q''`: the acceleration of `q`, solved with the others at each
            /// evaluation (implicit equations, or Lagrange's).
            fn solved_together(q: &str, span: std::ops::Range<usize>) -> Eq {
                let acc = acceleration_name(q);
                Eq {
                    name: q.to_string(),
                    order: 2,
                    rhs: Src {
                        expr: Expr {
                            kind: ExprKind::Var(acc.clone()),
                            span: Span::default(),
                        },
                        text: acc.clone(),
                        origin: span.start,
                        exact: false,
                    },
                    lhs: acc,
                    span,
                }
            }
        }
        let mut eqs: Vec<Eq> = Vec::new();
        // Equations in the accelerations, not solved for them: both sides as written.
        let mut implicit_eqs: Vec<ImplicitEq> = Vec::new();
        let raw_states: Vec<&str> = raw.state.keys().map(String::as_str).collect();
        for (key, value) in &raw.equations {
            let lhs = key.get_ref().trim().to_string();
            let key_span = key.span();
            let primes = lhs.len() - lhs.trim_end_matches('\'').len();
            let name = lhs.trim_end_matches('\'').trim().to_string();
            let single = (primes == 1 || primes == 2) && is_identifier(&name);
            let field = if single {
                lhs.clone()
            } else {
                implicit_field(&lhs)
            };
            let rhs = l.equation_side(value.get_ref(), value.span(), &field)?;
            if single && !has_acceleration(&rhs.expr) {
                eqs.push(Eq {
                    name,
                    order: primes as u8,
                    rhs,
                    lhs,
                    span: key_span,
                });
                continue;
            }
            let bad_left = || {
                l.err_at(
                    key_span.clone(),
                    "equations",
                    format!(
                        "equations: the left side '{lhs}' should be a state name with one or two primes, like \"x'\" or \"R''\", or a side of an equation in the accelerations, like \"m*x'' + c*xdot\" = \"-k*x\"{}",
                        if primes > 2 {
                            " (third and higher derivatives: introduce the lower ones as states)".to_string()
                        } else if let Some(q) = lhs.strip_suffix("ddot").filter(|q| raw_states.contains(q)) {
                            format!("; for the acceleration of {q} write \"{q}''\"")
                        } else if let Some(q) = lhs.strip_suffix("dot").filter(|q| raw_states.contains(q)) {
                            format!("; for the rate of {q} write \"{q}'\" (or \"{q}''\" for its acceleration)")
                        } else {
                            String::new()
                        }
                    ),
                )
            };
            if single && primes == 1 {
                return Err(l.err_at(
                    value.span(),
                    &lhs,
                    format!(
                        "{lhs}: accelerations on the right of a first-order equation; an equation in the accelerations gives second derivatives (\"{name}''\" = \"...\", or both sides as written, \"m*x'' + c*xdot\" = \"-k*x\")"
                    ),
                ));
            }
            let left = match l.equation_side(key.get_ref(), key_span.clone(), &field) {
                Ok(left) => left,
                // A key with primes is meant as an equation: say where it fails to parse.
                Err(e) if lhs.contains('\'') && primes <= 2 => return Err(e),
                Err(_) => return Err(bad_left()),
            };
            if !has_acceleration(&left.expr) && !has_acceleration(&rhs.expr) {
                return Err(bad_left());
            }
            implicit_eqs.push(ImplicitEq {
                field,
                lhs: left,
                rhs,
                span: key_span,
            });
        }
        // The coordinates whose accelerations the implicit equations hold, in order of
        // appearance; those with no explicit equation get q' = qdot and qdot' = q'', the
        // latter from solving the equations for the accelerations at each evaluation.
        let mut coupled: Vec<(String, std::ops::Range<usize>)> = Vec::new();
        for ie in &implicit_eqs {
            for side in [&ie.lhs, &ie.rhs] {
                let mut found: Vec<(String, Span)> = Vec::new();
                side.expr.visit_names(&mut |n, span| {
                    if let Some(q) = n.strip_suffix("''") {
                        found.push((q.to_string(), span));
                    }
                });
                for (q, span) in found {
                    let (offset, len) = side.locate(span);
                    if !raw.state.contains_key(&q) {
                        let names: Vec<&str> = raw.state.keys().map(String::as_str).collect();
                        let hint = closest(&q, &names)
                            .map(|c| format!("did you mean {c}''? "))
                            .unwrap_or_default();
                        return Err(source.error(
                            offset,
                            len,
                            &ie.field,
                            format!(
                                "{}: {q}'' is the acceleration of {q}, but [state] has no state {q}; {hint}the states are {}",
                                ie.field,
                                names.join(", ")
                            ),
                        ));
                    }
                    if !coupled.iter().any(|(c, _)| *c == q) {
                        coupled.push((q, offset..offset + len));
                    }
                }
            }
        }
        if !implicit_eqs.is_empty() {
            let explicit: Vec<&str> = eqs
                .iter()
                .filter(|e| e.order == 2)
                .map(|e| e.name.as_str())
                .collect();
            let unknown: Vec<&(String, std::ops::Range<usize>)> = coupled
                .iter()
                .filter(|(q, _)| !explicit.contains(&q.as_str()))
                .collect();
            if unknown.len() != implicit_eqs.len() {
                let names: Vec<String> = unknown.iter().map(|(q, _)| format!("{q}''")).collect();
                return Err(l.err_at(
                    implicit_eqs[0].span.clone(),
                    "equations",
                    format!(
                        "equations: {} equation{} in the accelerations for {} acceleration{} that no explicit equation gives ({}); give one equation per acceleration",
                        implicit_eqs.len(),
                        if implicit_eqs.len() == 1 { "" } else { "s" },
                        unknown.len(),
                        if unknown.len() == 1 { "" } else { "s" },
                        if names.is_empty() {
                            "none".to_string()
                        } else {
                            names.join(", ")
                        }
                    ),
                ));
            }
            for (q, span) in unknown {
                eqs.push(Eq::solved_together(q, span.clone()));
            }
            let n = eqs.iter().filter(|e| e.order == 2).count();
            if n > MAX_COORDINATES {
                return Err(l.err_at(
                    implicit_eqs[0].span.clone(),
                    "equations",
                    format!(
                        "equations: {n} second-order coordinates in equations solved together for their accelerations; dynlab solves at most {MAX_COORDINATES} at once (the mass matrix has n² entries and is solved at every step)"
                    ),
                ));
            }
        }
        let lagrangian = raw.lagrangian.take();
        if let Some(lag) = &lagrangian {
            let lag_span = lag.span();
            if let Some(first) = raw.equations.keys().next() {
                return Err(l.err_at(
                    first.span(),
                    "equations",
                    "this model has both [equations] and [lagrangian]; give the motion one way: typed equations, or T and V to derive them from".into(),
                ));
            }
            let coords = &lag.get_ref().coordinates;
            if coords.get_ref().is_empty() {
                return Err(l.err_at(
                    coords.span(),
                    "lagrangian.coordinates",
                    "lagrangian.coordinates is empty; name the generalized coordinates, e.g. coordinates = [\"theta\"]".into(),
                ));
            }
            if coords.get_ref().len() > MAX_COORDINATES {
                return Err(l.err_at(
                    coords.span(),
                    "lagrangian.coordinates",
                    format!(
                        "lagrangian.coordinates: {} coordinates; dynlab derives the equations of at most {MAX_COORDINATES} (the mass matrix has n² entries, each a second derivative of T, and is solved at every step; a course's mechanisms have a handful)",
                        coords.get_ref().len()
                    ),
                ));
            }
            for (k, q) in coords.get_ref().iter().enumerate() {
                let at = file::find_inside(text, coords.span(), q)
                    .map_or(coords.span(), |i| i..i + q.len());
                if !is_identifier(q) {
                    return Err(l.err_at(
                        at,
                        "lagrangian.coordinates",
                        format!("lagrangian.coordinates: '{q}' must be a name like theta or x1"),
                    ));
                }
                if coords.get_ref()[..k].contains(q) {
                    return Err(l.err_at(
                        at,
                        "lagrangian.coordinates",
                        format!("lagrangian.coordinates: {q} is listed twice"),
                    ));
                }
                if !raw.state.contains_key(q) {
                    return Err(l.err_at(
                        at,
                        &format!("state.{q}"),
                        format!("the coordinate {q} has no initial value; add it to [state], e.g. {q} = \"0.3 rad\" or \"0.1 m\""),
                    ));
                }
                // Released from rest unless told otherwise.
                let v = format!("{q}dot");
                if !raw.state.contains_key(&v) {
                    let rest = rest_velocity(raw.state[q].get_ref());
                    raw.state
                        .insert(v, Spanned::new(at.clone(), RawState::Short(rest)));
                }
                eqs.push(Eq::solved_together(q, at));
            }
            if eqs.is_empty() {
                return Err(l.err_at(lag_span, "lagrangian", "no coordinates".into()));
            }
        }
        if eqs.is_empty() {
            return Err(l.err_at(
                model_span,
                "equations",
                "the model has no equations; expected an [equations] section such as \"x''\" = \"-k/m*x\"".into(),
            ));
        }

        // A second-order coordinate typed without its velocity starts from rest, as in
        // [lagrangian].
        for e in eqs.iter().filter(|e| e.order == 2) {
            let v = format!("{}dot", e.name);
            if !raw.state.contains_key(&v)
                && let Some(position) = raw.state.get(&e.name)
            {
                let rest = rest_velocity(position.get_ref());
                raw.state
                    .insert(v, Spanned::new(e.span.clone(), RawState::Short(rest)));
            }
        }

        // States: the order of the state vector.
        let state_names: Vec<&str> = raw.state.keys().map(String::as_str).collect();
        let dot = |n: &str| format!("{n}dot");
        // Each state and where its derivative comes from: the right side of equation i,
        // or (None) the implicit q' = qdot of a second-order equation.
        let mut order: Vec<(String, Option<usize>)> = Vec::new();
        let mut defined: HashMap<String, &str> = HashMap::new();
        for e in &eqs {
            let missing = |name: &str| {
                let hint = closest(name, &state_names)
                    .map(|c| format!("did you mean {c}? "))
                    .unwrap_or_default();
                l.err_at(
                    e.span.clone(),
                    &e.lhs,
                    format!(
                        "equation for {}, but [state] has no state {name}; {hint}the states are {}",
                        e.lhs,
                        if state_names.is_empty() {
                            "(none)".to_string()
                        } else {
                            state_names.join(", ")
                        }
                    ),
                )
            };
            if !raw.state.contains_key(&e.name) {
                return Err(missing(&e.name));
            }
            if e.order == 2 && !raw.state.contains_key(&dot(&e.name)) {
                return Err(l.err_at(
                    e.span.clone(),
                    &e.lhs,
                    format!(
                        "{} makes two states, {} and {} = {}'; give {} an initial value in [state] ({} = 0)",
                        e.lhs,
                        e.name,
                        dot(&e.name),
                        e.name,
                        dot(&e.name),
                        dot(&e.name)
                    ),
                ));
            }
            let mut claim = |state: String| -> Result<(), ModelError> {
                if let Some(prev) = defined.insert(state.clone(), &e.lhs) {
                    return Err(l.err_at(
                        e.span.clone(),
                        &e.lhs,
                        format!(
                            "{} and {prev} both give the derivative of {state}; keep one",
                            e.lhs
                        ),
                    ));
                }
                Ok(())
            };
            claim(e.name.clone())?;
            if e.order == 2 {
                claim(dot(&e.name))?;
            }
        }
        let all_second = eqs.iter().all(|e| e.order == 2);
        let n_states: usize = eqs.iter().map(|e| usize::from(e.order)).sum();
        if n_states > MAX_STATES {
            let at = raw
                .state
                .values()
                .nth(MAX_STATES)
                .map_or(model_span.clone(), |e| e.span());
            return Err(l.err_at(
                at,
                "state",
                format!(
                    "state: the model has {n_states} states; dynlab runs at most {MAX_STATES} (a course's mechanisms have a few dozen at most)"
                ),
            ));
        }
        for e in eqs.iter().filter(|e| e.order == 2) {
            order.push((e.name.clone(), None));
        }
        for (i, e) in eqs.iter().enumerate().filter(|(_, e)| e.order == 2) {
            order.push((dot(&e.name), Some(i)));
        }
        for (i, e) in eqs.iter().enumerate().filter(|(_, e)| e.order == 1) {
            order.push((e.name.clone(), Some(i)));
        }
        for (name, entry) in &raw.state {
            if !defined.contains_key(name) {
                let velocity_of = name
                    .strip_suffix("dot")
                    .filter(|q| raw.state.contains_key(*q));
                let how = match velocity_of {
                    Some(q) => format!(
                        "\"{q}''\" = \"...\" (it is the velocity of {q}) or \"{name}'\" = \"...\""
                    ),
                    None => format!("\"{name}'\" = \"...\""),
                };
                return Err(l.err_at(
                    entry.span(),
                    &format!("state.{name}"),
                    format!("state {name} has no equation; add {how} to [equations]"),
                ));
            }
        }

        // Initial values: numbers with units become parameters `<state>0` (so --set and
        // --ic reach them); expressions of parameters stay expressions.
        let mut states: Vec<State> = Vec::new();
        let mut pending_ic: Vec<(usize, Src)> = Vec::new();
        for (name, _) in &order {
            let entry = &raw.state[name];
            let span = entry.span();
            let field = format!("state.{name}");
            check_new_name(
                &l,
                name,
                span.clone(),
                &field,
                &params.iter().map(|p| p.name.as_str()).collect::<Vec<_>>(),
            )?;
            let (initial, unit, meaning, inline) = match entry.get_ref() {
                RawState::Short(v) => (v.clone(), None, None, false),
                RawState::Full(f) => (f.initial.clone(), f.unit.clone(), f.meaning.clone(), true),
            };
            let text = initial.text();
            let numeric = matches!(initial, NumOrText::Num(_)) || starts_numeric(&text);
            let mut state_unit = unit.clone().unwrap_or_default();
            let typed = numeric
                .then(|| quantity(&with_unit(&text, unit.as_deref())).ok())
                .flatten();
            let ic = if let Some((dim, v)) = typed {
                if unit.is_none() {
                    state_unit = dim.si_unit().to_string();
                }
                let pname = start_value_name(name);
                if params.iter().any(|p| p.name == pname) {
                    Src {
                        expr: Expr::num(v),
                        text: format!("{v}"),
                        origin: span.start,
                        exact: false,
                    }
                } else {
                    params.push(Param {
                        name: pname.clone(),
                        value: v,
                        dimension: dim,
                        meaning: format!("initial value of {name}"),
                        range: None,
                    });
                    param_spans.push(span.clone());
                    Src {
                        expr: Expr::parse(&pname).unwrap_or_else(|_| Expr::num(v)),
                        text: pname,
                        origin: span.start,
                        exact: false,
                    }
                }
            } else if numeric && !text.trim().contains(|c: char| c.is_ascii_alphabetic()) {
                // Looks like a number but is not one: let the parser say why.
                if inline {
                    l.expr_inside(&text, span.clone(), &field)?
                } else {
                    l.expr_value(&text, span.clone(), &field)?
                }
            } else if numeric && Expr::parse(&text).is_err() {
                // "0.75 mm" with an unknown unit, "3 kgg".
                return Err(l.err_at(
                    span,
                    &field,
                    format!("{field}: '{text}' is neither a number with a known unit nor an expression of the parameters"),
                ));
            } else if inline {
                l.expr_inside(&text, span.clone(), &field)?
            } else {
                l.expr_value(&text, span.clone(), &field)?
            };
            pending_ic.push((states.len(), ic.clone()));
            states.push(State {
                name: name.clone(),
                unit: state_unit,
                initial: ic,
                meaning: meaning.unwrap_or_default(),
            });
        }
        // A velocity's unit follows from its position's: m → m/s.
        for i in 0..states.len() {
            if states[i].unit.is_empty()
                && let Some(q) = states[i].name.strip_suffix("dot")
                && let Some(qs) = states.iter().find(|s| s.name == q)
                && !qs.unit.is_empty()
            {
                states[i].unit = format!("{}/s", qs.unit);
            }
        }
        let param_names: Vec<String> = params.iter().map(|p| p.name.clone()).collect();
        for (i, ic) in &pending_ic {
            check_names(
                &l,
                ic,
                &format!("state.{}", states[*i].name),
                &param_names.iter().map(String::as_str).collect::<Vec<_>>(),
                "the initial values may use the parameters",
            )?;
        }

        let equations: Vec<Equation> = order
            .iter()
            .enumerate()
            .map(|(k, (name, idx))| match idx {
                None => {
                    // q' = qdot, implicit in a second-order equation.
                    let v = dot(name);
                    Equation {
                        lhs: format!("{name}'"),
                        state: k,
                        rhs: Src {
                            expr: Expr::parse(&v).unwrap_or_else(|_| Expr::num(0.0)),
                            text: v,
                            origin: 0,
                            exact: false,
                        },
                        implicit: true,
                    }
                }
                Some(i) => Equation {
                    lhs: eqs[*i].lhs.clone(),
                    state: k,
                    rhs: eqs[*i].rhs.clone(),
                    implicit: false,
                },
            })
            .collect();

        // Outputs.
        let mut taken: Vec<&str> = params.iter().map(|p| p.name.as_str()).collect();
        taken.extend(states.iter().map(|s| s.name.as_str()));
        let mut outputs: Vec<Output> = Vec::new();
        for (name, entry) in &raw.outputs {
            let span = entry.span();
            let field = format!("outputs.{name}");
            check_new_name(&l, name, span.clone(), &field, &taken)?;
            let (text, unit, meaning, inline) = match entry.get_ref() {
                RawOutput::Short(s) => (s.clone(), None, None, false),
                RawOutput::Full(f) => (f.expr.clone(), f.unit.clone(), f.meaning.clone(), true),
            };
            let expr = if inline {
                l.expr_inside(&text, span, name)?
            } else {
                l.expr_value(&text, span, name)?
            };
            outputs.push(Output {
                name: name.clone(),
                unit: unit.unwrap_or_default(),
                expr,
                meaning: meaning.unwrap_or_default(),
            });
        }
        // Each constraint's multiplier is an output under the constraint's name, so that
        // tables, plots, events and other outputs reach it.
        let n_user_outputs = outputs.len();
        if let Some(lag) = &lagrangian {
            for key in lag.get_ref().constraints.keys() {
                let name = key.get_ref().trim().to_string();
                let field = format!("lagrangian.constraints.{name}");
                let mut taken = taken.clone();
                taken.extend(outputs.iter().map(|o| o.name.as_str()));
                check_new_name(&l, &name, key.span(), &field, &taken)?;
                let inner = multiplier_name(&name);
                outputs.push(Output {
                    unit: String::new(),
                    expr: Src {
                        expr: Expr {
                            kind: ExprKind::Var(inner.clone()),
                            span: Span::default(),
                        },
                        text: inner,
                        origin: key.span().start,
                        exact: false,
                    },
                    meaning: format!(
                        "constraint force of {name}: the Lagrange multiplier of its constraint"
                    ),
                    name,
                });
            }
        }

        // States first: of two equally close names, the state is the likelier meant
        // (thetadot rather than the parameter thetadot0).
        let mut all_names: Vec<&str> = vec!["t"];
        all_names.extend(states.iter().map(|s| s.name.as_str()));
        all_names.extend(outputs.iter().map(|o| o.name.as_str()));
        all_names.extend(params.iter().map(|p| p.name.as_str()));
        for e in equations.iter().filter(|e| !e.implicit) {
            if lagrangian.is_none() && !is_solved(e) {
                check_names(&l, &e.rhs, &e.lhs, &all_names, "")?;
            }
        }
        // The accelerations that may appear in implicit equations: those of every
        // second-order coordinate (the first n states).
        let n_second = eqs.iter().filter(|e| e.order == 2).count();
        let accelerations: Vec<String> = states[..n_second]
            .iter()
            .map(|s| acceleration_name(&s.name))
            .collect();
        let mut with_accelerations = all_names.clone();
        with_accelerations.extend(accelerations.iter().map(String::as_str));
        for ie in &implicit_eqs {
            for side in [&ie.lhs, &ie.rhs] {
                check_names(&l, side, &ie.field, &with_accelerations, "")?;
            }
        }
        for o in &outputs[..n_user_outputs] {
            check_names(&l, &o.expr, &o.name, &all_names, "")?;
        }
        check_cycles(&l, &outputs)?;
        let sides: Vec<(&str, &Src)> = implicit_eqs
            .iter()
            .flat_map(|ie| [(ie.field.as_str(), &ie.lhs), (ie.field.as_str(), &ie.rhs)])
            .collect();
        let output_sizes = check_inlined(&l, &outputs, &equations, &sides)?;

        // Events.
        let columns: Vec<&str> = std::iter::once("t")
            .chain(states.iter().map(|s| s.name.as_str()))
            .chain(outputs.iter().map(|o| o.name.as_str()))
            .collect();
        let mut events = Vec::new();
        for ev in &raw.events {
            let ev = ev.get_ref();
            let name = ev.name.get_ref().clone();
            if !is_identifier(&name) {
                return Err(l.err_at(
                    ev.name.span(),
                    "events.name",
                    format!("event name '{name}' must be a name like slack or hit"),
                ));
            }
            let when = ev.when.get_ref();
            let (body, direction) = match when.trim_end().rsplit_once(char::is_whitespace) {
                Some((body, "falling")) => (body, dynlab_core::Direction::Falling),
                Some((body, "rising")) => (body, dynlab_core::Direction::Rising),
                Some((body, "either")) => (body, dynlab_core::Direction::Either),
                _ => (when.as_str(), dynlab_core::Direction::Either),
            };
            // The condition is a prefix of the string, so its offsets are the string's.
            let start = file::content_start(text, ev.when.span());
            let expr = l.expr_at(body, start, ev.when.span().start, &name)?;
            check_names(&l, &expr, &name, &all_names, "")?;
            let stop = match ev.action.as_ref().map(|a| (a.get_ref().as_str(), a.span())) {
                None | Some(("record", _)) => false,
                Some(("stop", _)) => true,
                Some((other, span)) => {
                    return Err(l.err_at(
                        span,
                        &name,
                        format!("event {name}: action '{other}' should be record or stop"),
                    ));
                }
            };
            let mut report = Vec::new();
            for r in &ev.report {
                check_column(&l, r, &columns)?;
                report.push(r.get_ref().clone());
            }
            events.push(EventDef {
                name,
                expr,
                direction,
                stop,
                report,
            });
        }

        // Summaries.
        let mut summaries = Vec::new();
        if let Some(r) = &raw.results {
            let r = r.get_ref();
            for (kind, list) in [
                (Summary::Max, &r.max),
                (Summary::Min, &r.min),
                (Summary::Final, &r.last),
            ] {
                for name in list {
                    check_column(&l, name, &columns[1..])?;
                    // A maximum is located where the quantity's rate is zero, and the
                    // rate is its derivative with its outputs substituted.
                    let size = outputs
                        .iter()
                        .position(|o| o.name == *name.get_ref())
                        .map_or(1, |k| output_sizes[k]);
                    if kind != Summary::Final && size > MAX_INLINED_SIZE {
                        let field = if kind == Summary::Max {
                            "results.max"
                        } else {
                            "results.min"
                        };
                        return Err(l.err_at(
                            name.span(),
                            field,
                            format!(
                                "{field}: {} has {} operations with the outputs it uses substituted (at most {} for a maximum or minimum, which is located where its rate, differentiated symbolically, is zero); report a simpler quantity, or its final value",
                                name.get_ref(),
                                grouped(size),
                                grouped(MAX_INLINED_SIZE)
                            ),
                        ));
                    }
                    summaries.push((kind, name.get_ref().clone()));
                }
            }
        }

        // Plots.
        let mut plots = Vec::new();
        for p in &raw.plots {
            let p = p.get_ref();
            // TOML's untagged one-or-many form loses the inner spans; find each name
            // inside the value instead.
            let names = |v: &Spanned<file::OneOrMany>| -> Vec<Spanned<String>> {
                let span = v.span();
                let list = match v.get_ref() {
                    file::OneOrMany::One(y) => vec![y.clone()],
                    file::OneOrMany::Many(ys) => ys.clone(),
                };
                list.into_iter()
                    .map(|n| {
                        let at = file::find_inside(text, span.clone(), &n)
                            .map_or(span.clone(), |i| i..i + n.len());
                        Spanned::new(at, n)
                    })
                    .collect()
            };
            let (xs, ys) = (names(&p.x), names(&p.y));
            if ys.is_empty() || xs.is_empty() {
                return Err(l.err_at(
                    p.y.span(),
                    "plots",
                    "plots: x and y need at least one column each".into(),
                ));
            }
            if xs.len() != 1 && xs.len() != ys.len() {
                return Err(l.err_at(
                    p.x.span(),
                    "plots",
                    format!(
                        "plots: x names {} columns and y {}; expected one x, or one x per y",
                        xs.len(),
                        ys.len()
                    ),
                ));
            }
            for c in xs.iter().chain(&ys) {
                check_column(&l, c, &columns)?;
            }
            let x: Vec<String> = xs.iter().map(|s| s.get_ref().clone()).collect();
            let y: Vec<String> = ys.iter().map(|s| s.get_ref().clone()).collect();
            if !p.labels.is_empty() && p.labels.len() != y.len() {
                return Err(l.err_at(
                    p.y.span(),
                    "plots",
                    format!(
                        "plots: {} labels for {} curves; expected one label per y",
                        p.labels.len(),
                        y.len()
                    ),
                ));
            }
            plots.push(PlotDef {
                labels: p.labels.clone(),
                id: p.id.clone().unwrap_or_else(|| format!("{}_{}", y[0], x[0])),
                title: p
                    .title
                    .clone()
                    .unwrap_or_else(|| format!("{} against {}", y.join(", "), x[0])),
                x,
                y,
                equal_aspect: p.equal_aspect,
            });
        }
        if plots.is_empty() {
            for s in &states {
                plots.push(PlotDef {
                    id: format!("{}_t", s.name),
                    title: format!("{} against time", s.name),
                    x: vec!["t".into()],
                    y: vec![s.name.clone()],
                    labels: Vec::new(),
                    equal_aspect: false,
                });
            }
        }

        let scene = raw
            .scene
            .iter()
            .map(|s| shape(&l, s, &all_names, &columns))
            .collect::<Result<Vec<_>, _>>()?;

        let mut keys = HashSet::new();
        let mut result_keys: Vec<String> = Vec::new();
        for (kind, name) in &summaries {
            match kind {
                Summary::Max => {
                    result_keys.extend([format!("max_{name}"), format!("t_max_{name}")])
                }
                Summary::Min => {
                    result_keys.extend([format!("min_{name}"), format!("t_min_{name}")])
                }
                Summary::Final => result_keys.push(format!("final_{name}")),
            }
        }
        for e in &events {
            result_keys.push(format!("{}_t", e.name));
            result_keys.extend(e.report.iter().map(|r| format!("{}_{r}", e.name)));
        }
        for k in &result_keys {
            if !keys.insert(k.clone()) {
                return Err(l.err_at(
                    model_span.clone(),
                    "results",
                    format!("the result {k} is asked for twice"),
                ));
            }
        }

        let title = m.title.clone().unwrap_or_else(|| m.id.clone());
        let known: Vec<String> = all_names.iter().map(|n| n.to_string()).collect();
        let mut model = Model {
            id: m.id.clone(),
            summary: m.summary.clone().unwrap_or_else(|| title.clone()),
            title,
            statement: m.statement.clone().unwrap_or_default(),
            params,
            states,
            equations,
            outputs,
            events,
            summaries,
            plots,
            scene,
            second_order: all_second,
            lagrange: None,
            coupled: None,
            has_start_time,
            source: source.clone(),
        };
        if !implicit_eqs.is_empty() {
            model.coupled = Some(couple(&l, &model, implicit_eqs, n_second)?);
        }
        if let Some(lag) = lagrangian {
            let known: Vec<&str> = known.iter().map(String::as_str).collect();
            model.lagrange = Some(derive(&l, &model, lag.get_ref(), &known, &output_sizes)?);
        }
        crate::dims::check(&model)?;
        if let Some(lag) = model.lagrange.clone()
            && !lag.constraints.is_empty()
        {
            // Each multiplier's unit, for the tables: energy per unit of its g.
            let units: Vec<(String, String)> = (0..lag.constraints.len())
                .filter_map(|k| {
                    let d = crate::dims::multiplier_dimension(&model, k)?;
                    Some((lag.constraints[k].name.clone(), d.si_unit().into_owned()))
                })
                .collect();
            for (name, unit) in units {
                if let Some(o) = model.outputs.iter_mut().find(|o| o.name == name) {
                    o.unit = unit;
                }
            }
            // The start state must satisfy the constraints, and the system be solvable
            // there.
            let values = model.default_values();
            if let Err(fault) = model.constraints_hold(&values) {
                let k = fault.constraint.unwrap_or(0);
                let c = &lag.constraints[k];
                let field = match fault.constraint {
                    Some(_) => format!("lagrangian.constraints.{}", c.name),
                    None => "lagrangian.constraints".to_string(),
                };
                return Err(l.err_at(
                    c.g.origin..c.g.origin + c.g.text.len(),
                    &field,
                    format!("{field}: {}", fault.message),
                ));
            }
        }
        Ok(model)
    }

    /// A Lagrangian model written as a typed one: each velocity's equation is the
    /// acceleration solved for ([`Lagrange::solved`]) and the model has no `lagrange`
    /// any more. The model itself when nothing was solved.
    pub fn with_solved_accelerations(&self) -> Model {
        let mut m = self.clone();
        let Some(lag) = m.lagrange.take() else {
            return m;
        };
        if lag.solved.is_empty() {
            m.lagrange = Some(lag);
            return m;
        }
        let n = lag.n();
        for e in &mut m.equations {
            if (n..2 * n).contains(&e.state) {
                let (lhs, rhs) = &lag.solved[e.state - n];
                e.lhs = lhs.to_string();
                e.rhs = Src {
                    expr: rhs.clone(),
                    text: rhs.to_string(),
                    origin: 0,
                    exact: false,
                };
            }
        }
        m
    }

    /// What `name` refers to.
    pub fn sym(&self, name: &str) -> Option<Sym> {
        if name == "t" {
            return Some(Sym::T);
        }
        if let Some(n) = self.n_accelerations()
            && let Some(q) = name.strip_suffix("''")
            && let Some(i) = self.states[..n].iter().position(|s| s.name == q)
        {
            return Some(Sym::Accel(i));
        }
        if let Some(c) = multiplier_of(name)
            && let Some(lag) = &self.lagrange
            && let Some(k) = lag.constraints.iter().position(|x| x.name == c)
        {
            return Some(Sym::Multiplier(k));
        }
        if let Some(i) = self.states.iter().position(|s| s.name == name) {
            return Some(Sym::State(i));
        }
        if let Some(i) = self.outputs.iter().position(|o| o.name == name) {
            return Some(Sym::Output(i));
        }
        self.params
            .iter()
            .position(|p| p.name == name)
            .map(Sym::Param)
    }

    /// `e` with every output replaced by its expression (recursively; the loader has
    /// refused cycles).
    pub fn inline(&self, e: &Expr) -> Expr {
        e.substitute(&|n: &str| match self.sym(n) {
            Some(Sym::Output(i)) => Some(self.inline(&self.outputs[i].expr.expr)),
            _ => None,
        })
    }

    /// How result meanings name the start of a run: `t0`, or `0`.
    fn start_label(&self) -> &'static str {
        if self.has_start_time { "t0" } else { "0" }
    }

    /// The result keys, in order.
    pub fn result_keys(&self) -> Vec<(String, String, String)> {
        let unit_of = |name: &str| -> String {
            match self.sym(name) {
                Some(Sym::State(i)) => self.states[i].unit.clone(),
                Some(Sym::Output(i)) => self.outputs[i].unit.clone(),
                Some(Sym::T) => "s".into(),
                _ => String::new(),
            }
        };
        let mut keys = Vec::new();
        for (kind, name) in &self.summaries {
            match kind {
                Summary::Max => {
                    keys.push((
                        format!("max_{name}"),
                        unit_of(name),
                        format!("largest {name} over [{}, t_end]", self.start_label()),
                    ));
                    keys.push((
                        format!("t_max_{name}"),
                        "s".into(),
                        "when it happens".into(),
                    ));
                }
                Summary::Min => {
                    keys.push((
                        format!("min_{name}"),
                        unit_of(name),
                        format!("smallest {name} over [{}, t_end]", self.start_label()),
                    ));
                    keys.push((
                        format!("t_min_{name}"),
                        "s".into(),
                        "when it happens".into(),
                    ));
                }
                Summary::Final => keys.push((
                    format!("final_{name}"),
                    unit_of(name),
                    format!("{name} at the end of the run"),
                )),
            }
        }
        for e in &self.events {
            keys.push((
                format!("{}_t", e.name),
                "s".into(),
                format!("first instant of event {}", e.name),
            ));
            for r in &e.report {
                keys.push((
                    format!("{}_{r}", e.name),
                    unit_of(r),
                    format!("{r} at that instant"),
                ));
            }
        }
        keys
    }

    /// Where the right side of equation `k` (state order) is, for run-time errors:
    /// "line 12, column 14".
    pub fn where_is(&self, src: &Src, span: Span) -> String {
        let (offset, _) = src.locate(span);
        let (line, column) = self.source.line_col(offset);
        format!("line {line}, column {column}")
    }
}

/// An equation in the accelerations as read: both sides, the field errors name (its left
/// side, shortened), where its key is.
struct ImplicitEq {
    field: String,
    lhs: Src,
    rhs: Src,
    span: std::ops::Range<usize>,
}

/// The field that names an implicit equation in errors: its left side in quotes,
/// shortened to 40 characters.
fn implicit_field(lhs: &str) -> String {
    let short: String = lhs.chars().take(40).collect();
    if short.len() < lhs.len() {
        format!("\"{short}…\"")
    } else {
        format!("\"{lhs}\"")
    }
}

/// Does `e` name an acceleration (`x''`)?
fn has_acceleration(e: &Expr) -> bool {
    let mut found = false;
    e.visit_names(&mut |n, _| found |= n.ends_with("''"));
    found
}

/// Is `e` the velocity equation of a coordinate whose acceleration comes from solving
/// implicit equations (`thetadot' = theta''`, the right side its own left side)?
fn is_solved(e: &Equation) -> bool {
    matches!(&e.rhs.expr.kind, ExprKind::Var(v) if *v == e.lhs && v.ends_with("''"))
}

/// The degree of `e` in the accelerations (names ending in `''`): 0 or 1, or the span of
/// the first operation that makes it nonlinear (a product of two accelerations, one
/// inside a function, a power or a denominator).
fn acceleration_degree(e: &Expr) -> Result<u8, Span> {
    use crate::expr::BinOp;
    Ok(match &e.kind {
        ExprKind::Num(_) => 0,
        ExprKind::Var(n) => u8::from(n.ends_with("''")),
        ExprKind::Neg(a) => acceleration_degree(a)?,
        ExprKind::Bin(op, a, b) => {
            let (da, db) = (acceleration_degree(a)?, acceleration_degree(b)?);
            match op {
                BinOp::Add | BinOp::Sub => da.max(db),
                BinOp::Mul if da + db <= 1 => da + db,
                BinOp::Div if db == 0 => da,
                BinOp::Pow if da == 0 && db == 0 => 0,
                BinOp::Pow if db == 0 && matches!(b.kind, ExprKind::Num(v) if v == 1.0) => da,
                _ => return Err(e.span),
            }
        }
        ExprKind::Call(_, args) => {
            for a in args {
                if acceleration_degree(a)? > 0 {
                    return Err(e.span);
                }
            }
            0
        }
    })
}

/// Makes the mass matrix and right side of a model's implicit equations (see
/// [`Coupled`]); `n` is the number of second-order coordinates (the first n states).
fn couple(
    l: &Loader<'_>,
    model: &Model,
    implicit: Vec<ImplicitEq>,
    n: usize,
) -> Result<Coupled, ModelError> {
    use crate::expr::{neg, sub};
    let accelerations: Vec<String> = model.states[..n]
        .iter()
        .map(|s| acceleration_name(&s.name))
        .collect();
    let zero = |name: &str| name.ends_with("''").then(|| Expr::num(0.0));
    let mut mass = Vec::with_capacity(n * n);
    let mut force = Vec::with_capacity(n);
    // The explicit second-order equations are rows q̈ = g.
    for (k, s) in model.states[..n].iter().enumerate() {
        let acc = &accelerations[k];
        let Some(e) = model
            .equations
            .iter()
            .find(|e| e.lhs == *acc && !is_solved(e))
        else {
            continue;
        };
        debug_assert_eq!(model.equations[e.state].lhs, *acc, "{}", s.name);
        mass.extend((0..n).map(|j| Expr::num(if j == k { 1.0 } else { 0.0 })));
        force.push(e.rhs.expr.clone());
    }
    // Every node the derivatives make is counted, as for a Lagrangian.
    let mut w = Work::new(MAX_DERIVATION_WORK);
    let mut written = Vec::with_capacity(implicit.len());
    for ie in implicit {
        let residual = sub(ie.lhs.expr.clone(), ie.rhs.expr.clone());
        for side in [&ie.lhs, &ie.rhs] {
            if let Err(span) = acceleration_degree(&side.expr) {
                let (offset, len) = side.locate(span);
                return Err(l.src.error(
                    offset,
                    len,
                    &ie.field,
                    format!(
                        "{}: the equation is not linear in the accelerations here ('{}'); dynlab solves M q'' = f, so each acceleration may only be multiplied by an expression of t, the state and the parameters",
                        ie.field,
                        side.text.get(span.start..span.end).unwrap_or(side.text.as_str())
                    ),
                ));
            }
        }
        for acc in &accelerations {
            let m = residual
                .derivative_within(acc, &mut w)
                .map_err(|stop| derivation_stopped(l, stop, &ie.field, &ie.lhs))?;
            mass.push(m.substitute(&zero));
        }
        force.push(neg(residual.substitute(&zero)));
        written.push((ie.lhs, ie.rhs));
    }
    Ok(Coupled {
        written,
        mass,
        force,
    })
}

/// The largest T, V or Q (nodes, outputs substituted) a Lagrangian model may have.
const MAX_ENERGY_SIZE: usize = 1_000;
/// The largest generalized momentum ∂L/∂q̇ (nodes) that is differentiated again.
const MAX_MOMENTUM_SIZE: usize = 2_000;

/// Checks a `[lagrangian]` section and derives its equations of motion.
fn derive(
    l: &Loader<'_>,
    model: &Model,
    lag: &file::RawLagrangian,
    names: &[&str],
    output_sizes: &[usize],
) -> Result<Lagrange, ModelError> {
    let n = lag.coordinates.get_ref().len();
    let coords: Vec<&str> = model.states[..n].iter().map(|s| s.name.as_str()).collect();
    let vels: Vec<&str> = model.states[n..2 * n]
        .iter()
        .map(|s| s.name.as_str())
        .collect();
    let kinetic = l.expr_value(lag.kinetic.get_ref(), lag.kinetic.span(), "lagrangian.T")?;
    check_names(l, &kinetic, "lagrangian.T", names, "")?;
    let potential = match &lag.potential {
        Some(v) => {
            let src = l.expr_value(v.get_ref(), v.span(), "lagrangian.V")?;
            check_names(l, &src, "lagrangian.V", names, "")?;
            Some(src)
        }
        None => None,
    };
    let mut forces: Vec<Option<Src>> = vec![None; n];
    for (key, value) in &lag.forces {
        let q = key.get_ref().trim();
        let Some(i) = coords.iter().position(|c| *c == q) else {
            let hint = closest(q, &coords)
                .map(|c| format!("did you mean {c}? "))
                .unwrap_or_default();
            return Err(l.err_at(
                key.span(),
                "lagrangian.forces",
                format!(
                    "lagrangian.forces: {q} is not a coordinate; {hint}the coordinates are {}",
                    coords.join(", ")
                ),
            ));
        };
        let field = format!("lagrangian.forces.{q}");
        let src = l.expr_value(value.get_ref(), value.span(), &field)?;
        check_names(l, &src, &field, names, "")?;
        forces[i] = Some(src);
    }
    let dissipation = match &lag.dissipation {
        Some(d) => {
            let src = l.expr_value(d.get_ref(), d.span(), "lagrangian.D")?;
            check_names(l, &src, "lagrangian.D", names, "")?;
            Some(src)
        }
        None => None,
    };
    let mut point_forces = Vec::with_capacity(lag.point_forces.len());
    for (k, pf) in lag.point_forces.iter().enumerate() {
        let pf = pf.get_ref();
        let (name, field) = match &pf.name {
            Some(name) => (name.clone(), format!("lagrangian.point_forces.{name}")),
            None => {
                let name = format!("point_forces[{}]", k + 1);
                let field = format!("lagrangian.{name}");
                (name, field)
            }
        };
        let (nr, nf) = (pf.r.get_ref().len(), pf.force.get_ref().len());
        if !(1..=3).contains(&nr) {
            return Err(l.err_at(
                pf.r.span(),
                &format!("{field}.r"),
                format!(
                    "{field}.r: the point's position has {nr} components; give 1, 2 or 3 (x, y, z), e.g. r = [\"l*sin(theta)\", \"-l*cos(theta)\"]"
                ),
            ));
        }
        if nf != nr {
            return Err(l.err_at(
                pf.force.span(),
                &format!("{field}.F"),
                format!(
                    "{field}.F has {nf} component{} but r has {nr}: give the force's component along each of r's axes",
                    if nf == 1 { "" } else { "s" }
                ),
            ));
        }
        let parse = |list: &Spanned<Vec<Spanned<String>>>, what: &str| {
            let field = format!("{field}.{what}");
            list.get_ref()
                .iter()
                .map(|c| {
                    let src = l.expr_value(c.get_ref(), c.span(), &field)?;
                    check_names(l, &src, &field, names, "")?;
                    Ok(src)
                })
                .collect::<Result<Vec<Src>, ModelError>>()
        };
        point_forces.push(PointForce {
            r: parse(&pf.r, "r")?,
            force: parse(&pf.force, "F")?,
            name,
        });
        debug_assert_eq!(point_forces[k].field(), field);
    }
    let mut constraint_srcs: Vec<(String, String, Src)> = Vec::new();
    for (key, value) in &lag.constraints {
        let name = key.get_ref().trim().to_string();
        let field = format!("lagrangian.constraints.{name}");
        let src = l.expr_value(value.get_ref(), value.span(), &field)?;
        check_names(l, &src, &field, names, "")?;
        constraint_srcs.push((name, field, src));
    }
    if constraint_srcs.len() > n {
        let (_, field, src) = &constraint_srcs[n];
        return Err(l.err_at(
            src.origin..src.origin + src.text.len(),
            field,
            format!(
                "lagrangian.constraints: {} constraints on {n} coordinate{}; each constraint removes a degree of freedom, so there can be at most as many as coordinates",
                constraint_srcs.len(),
                if n == 1 { "" } else { "s" }
            ),
        ));
    }
    let baumgarte = match &lag.baumgarte {
        None => DEFAULT_BAUMGARTE,
        Some(b) => {
            let value = match b.get_ref() {
                NumOrText::Num(v) => Ok(*v),
                NumOrText::Text(t) => parse_quantity(t, Dimension::FREQUENCY),
            };
            match value {
                Ok(v) if v.is_finite() && v >= 0.0 && !constraint_srcs.is_empty() => v,
                Ok(_) if constraint_srcs.is_empty() => {
                    return Err(l.err_at(
                        b.span(),
                        "lagrangian.baumgarte",
                        "lagrangian.baumgarte is the rate at which a drift from the constraints decays, and this model has no [lagrangian.constraints]".into(),
                    ));
                }
                Ok(v) => {
                    return Err(l.err_at(
                        b.span(),
                        "lagrangian.baumgarte",
                        format!("lagrangian.baumgarte must be a rate of at least 0 1/s, not {v}"),
                    ));
                }
                Err(e) => {
                    return Err(l.err_at(
                        b.span(),
                        "lagrangian.baumgarte",
                        format!("lagrangian.baumgarte {e}; write a rate such as \"10 1/s\""),
                    ));
                }
            }
        }
    };
    // T, V and Q are differentiated with the outputs they use substituted: their sizes
    // are known (from the outputs' sizes) before anything is substituted, since a chain
    // of outputs each using the previous twice doubles at every link.
    let inlined = |s: &Src, what: &str, field: &str| {
        let size = size_with(&s.expr, &|n| {
            model
                .outputs
                .iter()
                .position(|o| o.name == n)
                .map(|k| output_sizes[k])
        });
        if size > MAX_ENERGY_SIZE {
            return Err(l.err_at(
                s.origin..s.origin + s.text.len(),
                field,
                format!(
                    "{field}: {what} has {size} terms and operations (outputs substituted); dynlab differentiates at most {MAX_ENERGY_SIZE}: use fewer nested outputs or simpler coordinates"
                ),
            ));
        }
        let e = model.inline(&s.expr);
        if uses_multiplier(&e) {
            return Err(l.err_at(
                s.origin..s.origin + s.text.len(),
                field,
                format!(
                    "{field}: {what} uses a constraint force (a multiplier of [lagrangian.constraints]), which is known only once the equations are solved; write it without"
                ),
            ));
        }
        Ok(e)
    };
    // A position or a holonomic constraint depends on the coordinates and t only.
    let no_velocity = |e: &Expr, s: &Src, what: &str, field: &str| {
        let mut found = None;
        e.visit_names(&mut |name, _| {
            if found.is_none() && vels.contains(&name) {
                found = Some(name.to_string());
            }
        });
        match found {
            None => Ok(()),
            Some(v) => Err(l.err_at(
                s.origin..s.origin + s.text.len(),
                field,
                format!("{field}: {what} may depend on the coordinates and t only, not on the velocity {v}{}", if what == "a constraint" {
                    " (dynlab takes holonomic constraints g(q, t) = 0; a velocity constraint that integrates, such as rolling without slipping x' = R*phi', is written integrated, x - R*phi)"
                } else {
                    ""
                }),
            )),
        }
    };
    let t_expr = inlined(&kinetic, "T", "lagrangian.T")?;
    let v_expr = match &potential {
        Some(v) => Some(inlined(v, "V", "lagrangian.V")?),
        None => None,
    };
    let mut q_inlined = Vec::with_capacity(n);
    for (q, c) in forces.iter().zip(&coords) {
        q_inlined.push(match q {
            Some(q) => Some(inlined(
                q,
                "a generalized force",
                &format!("lagrangian.forces.{c}"),
            )?),
            None => None,
        });
    }
    let d_inlined = match &dissipation {
        Some(d) => Some(inlined(d, "D", "lagrangian.D")?),
        None => None,
    };
    // Each point force: (r, F) inlined, its field.
    let mut pf_inlined: Vec<(Vec<Expr>, Vec<Expr>, String)> = Vec::new();
    for pf in &point_forces {
        let field = pf.field();
        let (fr, ff) = (format!("{field}.r"), format!("{field}.F"));
        let mut r = Vec::with_capacity(pf.r.len());
        for c in &pf.r {
            let e = inlined(c, "the point's position", &fr)?;
            no_velocity(&e, c, "the point's position", &fr)?;
            r.push(e);
        }
        let mut f = Vec::with_capacity(pf.force.len());
        for c in &pf.force {
            f.push(inlined(c, "the force", &ff)?);
        }
        pf_inlined.push((r, f, field));
    }
    let mut g_inlined = Vec::with_capacity(constraint_srcs.len());
    for (_, field, src) in &constraint_srcs {
        let e = inlined(src, "a constraint", field)?;
        no_velocity(&e, src, "a constraint", field)?;
        g_inlined.push(e);
    }

    // Every node the derivation makes, copies included, is counted: the derivatives of
    // a nested or long coupled T can be far bigger than T, and this bounds their size
    // and the time to make them. The field at fault is the energy being differentiated.
    let mut w = Work::new(MAX_DERIVATION_WORK);
    let at = |s: &Src| s.origin..s.origin + s.text.len();
    let stopped = |stop: Stop, field: &str, src: &Src| derivation_stopped(l, stop, field, src);
    let by_t = |e: &Expr, x: &str, w: &mut Work| {
        e.derivative_within(x, w)
            .map_err(|s| stopped(s, "lagrangian.T", &kinetic))
    };
    // ∂L/∂x = ∂T/∂x − ∂V/∂x
    let by_l = |x: &str, w: &mut Work| -> Result<Expr, ModelError> {
        let dt = by_t(&t_expr, x, w)?;
        match (&v_expr, &potential) {
            (Some(v), Some(src)) => {
                let dv = v
                    .derivative_within(x, w)
                    .map_err(|s| stopped(s, "lagrangian.V", src))?;
                Ok(crate::expr::sub(dt, dv))
            }
            _ => Ok(dt),
        }
    };
    let mut mass = Vec::with_capacity(n * n);
    let mut force = Vec::with_capacity(n);
    // One allowance for asking of every ∂L/∂q̇ whether it vanishes.
    let mut zero_work = Work::new(MAX_SIMPLIFY_WORK);
    for i in 0..n {
        let p = by_l(vels[i], &mut w)?;
        if p.size() > MAX_MOMENTUM_SIZE {
            return Err(l.err_at(
                at(&kinetic),
                "lagrangian.T",
                format!(
                    "lagrangian.T: ∂L/∂{} has {} terms and operations (outputs substituted); dynlab differentiates at most {MAX_MOMENTUM_SIZE}: use fewer nested outputs or simpler coordinates",
                    vels[i],
                    p.size()
                ),
            ));
        }
        let zero = crate::simplify::is_zero_within(&p, &mut zero_work);
        match zero {
            // Too big to decide: not refused here; a mass matrix that is singular shows
            // at the first evaluation of the run.
            Ok(false) | Err(Stop::Limit(_)) => {}
            Err(s @ Stop::Time(_)) => return Err(stopped(s, "lagrangian.T", &kinetic)),
            Ok(true) => {
                return Err(l.err_at(
                    lag.kinetic.span(),
                    "lagrangian.T",
                    format!(
                        "lagrangian.T does not depend on {}: the coordinate {} has no inertia, so its equation cannot be solved for {}''",
                        vels[i], coords[i], coords[i]
                    ),
                ));
            }
        }
        for v in &vels {
            mass.push(by_t(&p, v, &mut w)?);
        }
        let mut f = by_l(coords[i], &mut w)?;
        for (q, v) in coords.iter().zip(&vels) {
            let term = crate::expr::mul(
                by_t(&p, q, &mut w)?,
                Expr::parse(v).unwrap_or(Expr::num(0.0)),
            );
            f = crate::expr::sub(f, term);
        }
        f = crate::expr::sub(f, by_t(&p, "t", &mut w)?);
        if let Some(q) = &q_inlined[i] {
            f = crate::expr::add(q.clone(), f);
        }
        // Rayleigh's dissipation: Qᵢ = −∂D/∂q̇ᵢ.
        if let (Some(d), Some(src)) = (&d_inlined, &dissipation) {
            let dd = d
                .derivative_within(vels[i], &mut w)
                .map_err(|s| stopped(s, "lagrangian.D", src))?;
            f = crate::expr::sub(f, dd);
        }
        // A force at a point: Qᵢ = F·∂r/∂qᵢ (the virtual work per δqᵢ).
        for ((r, fs, field), pf) in pf_inlined.iter().zip(&point_forces) {
            for ((rc, fc), src) in r.iter().zip(fs).zip(&pf.r) {
                let dr = rc
                    .derivative_within(coords[i], &mut w)
                    .map_err(|s| stopped(s, &format!("{field}.r"), src))?;
                if !is_zero_number(&dr) {
                    w.spend(fc.size())
                        .map_err(|s| stopped(s, &format!("{field}.F"), src))?;
                    f = crate::expr::add(f, crate::expr::mul(fc.clone(), dr));
                }
            }
        }
        force.push(f);
    }

    // Constraints: their gradients J, rates ġ and the right sides of J q̈ = …
    let velocity = |v: &str| Expr {
        kind: ExprKind::Var(v.to_string()),
        span: Span::default(),
    };
    let m = constraint_srcs.len();
    let mut constraints = Vec::with_capacity(m);
    let mut constraint_rhs = Vec::with_capacity(m);
    for ((name, field, src), g) in constraint_srcs.into_iter().zip(g_inlined) {
        let stop = |s: Stop| derivation_stopped(l, s, &field, &src);
        let mut gradient = Vec::with_capacity(n);
        for q in &coords {
            gradient.push(g.derivative_within(q, &mut w).map_err(stop)?);
        }
        let mut depends = false;
        for d in &gradient {
            match crate::simplify::is_zero_within(d, &mut zero_work) {
                Ok(true) => {}
                Ok(false) | Err(Stop::Limit(_)) => depends = true,
                Err(s @ Stop::Time(_)) => return Err(stop(s)),
            }
        }
        if !depends {
            return Err(l.err_at(
                src.origin..src.origin + src.text.len(),
                &field,
                format!(
                    "{field}: the constraint does not depend on any coordinate ({}); a constraint g(q, t) = 0 ties the coordinates together, such as a rod's \"l - sqrt(x^2 + y^2)\"",
                    coords.join(", ")
                ),
            ));
        }
        let partial_t = g.derivative_within("t", &mut w).map_err(stop)?;
        // ġ = Σⱼ ∂g/∂qⱼ q̇ⱼ + ∂g/∂t
        let mut rate = partial_t.clone();
        for (d, v) in gradient.iter().zip(&vels) {
            if !is_zero_number(d) {
                w.spend(d.size()).map_err(stop)?;
                rate = crate::expr::add(rate, crate::expr::mul(d.clone(), velocity(v)));
            }
        }
        // g̈ = J q̈ + h, h = Σⱼ ∂ġ/∂qⱼ q̇ⱼ + ∂ġ/∂t
        let mut h = rate.derivative_within("t", &mut w).map_err(stop)?;
        for (q, v) in coords.iter().zip(&vels) {
            let d = rate.derivative_within(q, &mut w).map_err(stop)?;
            h = crate::expr::add(h, crate::expr::mul(d, velocity(v)));
        }
        // J q̈ = −h − 2α ġ − α² g (Baumgarte)
        w.spend(rate.size() + g.size()).map_err(stop)?;
        let a = baumgarte;
        let mut rhs = crate::expr::neg(h);
        if a > 0.0 {
            rhs = crate::expr::sub(rhs, crate::expr::mul(Expr::num(2.0 * a), rate.clone()));
            rhs = crate::expr::sub(rhs, crate::expr::mul(Expr::num(a * a), g.clone()));
        }
        constraint_rhs.push(rhs);
        constraints.push(Constraint {
            name,
            g: src,
            value: g,
            gradient,
            partial_t,
            rate,
        });
    }
    let augmented = (m > 0).then(|| {
        let size = n + m;
        let mut a = Vec::with_capacity(size * size);
        for i in 0..n {
            a.extend(mass[i * n..(i + 1) * n].iter().cloned());
            a.extend(
                constraints
                    .iter()
                    .map(|c| crate::expr::neg(c.gradient[i].clone())),
            );
        }
        for c in &constraints {
            a.extend(c.gradient.iter().cloned());
            a.extend((0..m).map(|_| Expr::num(0.0)));
        }
        let mut b = force.clone();
        b.extend(constraint_rhs);
        (a, b)
    });
    // Shown: M q̈ = f + Jᵀλ, each multiplier by its name.
    let shown_force: Vec<Expr> = (0..n)
        .map(|i| {
            constraints.iter().fold(force[i].clone(), |f, c| {
                crate::expr::add(
                    f,
                    crate::expr::mul(c.gradient[i].clone(), velocity(&c.name)),
                )
            })
        })
        .collect();
    let display = shown_equations(&mass, &shown_force, &coords).map_err(|e| {
        l.err_at(
            at(&kinetic),
            "lagrangian",
            format!(
                "lagrangian: {}",
                exhausted_message(&e, "simplifying the derived equations for display")
            ),
        )
    })?;
    let (mut shown, unsimplified) = (display.shown, display.unsimplified);
    let size: usize = shown.iter().map(|(a, b)| a.size() + b.size()).sum();
    let hidden = (size > MAX_SHOWN_SIZE).then(|| {
        shown.clear();
        size
    });
    let solved = if hidden.is_some() || unsimplified > 0 || m > 0 {
        Vec::new()
    } else {
        solved_accelerations(&display.mass, &display.force, &coords, &model.states).map_err(
            |e| {
                l.err_at(
                    at(&kinetic),
                    "lagrangian",
                    format!(
                        "lagrangian: {}",
                        exhausted_message(&e, "solving the derived equations for display")
                    ),
                )
            },
        )?
    };
    Ok(Lagrange {
        kinetic,
        potential,
        forces,
        mass,
        force,
        shown,
        unsimplified,
        hidden,
        solved,
        dissipation,
        point_forces,
        constraints,
        augmented,
        baumgarte,
    })
}

/// Baumgarte's rate α (1/s) when the file gives none: drift decays within a few tenths
/// of a second, faster than a course mechanism moves, slow enough not to make the
/// equations stiff for an explicit method.
pub const DEFAULT_BAUMGARTE: f64 = 10.0;

/// The error for a derivation that `stop`ped while differentiating `field` (written at
/// `src`).
fn derivation_stopped(l: &Loader<'_>, stop: Stop, field: &str, src: &Src) -> ModelError {
    let at = src.origin..src.origin + src.text.len();
    match stop {
        Stop::Limit(limit) => l.err_at(
            at,
            field,
            format!(
                "{field}: deriving the equations of motion from it takes more than {} operations (dynlab's limit, far beyond any mechanism of a course: a double pendulum takes about 1 400); write it with fewer nested functions, or use fewer coordinates",
                grouped(limit)
            ),
        ),
        Stop::Time(e) => l.err_at(
            at,
            "lagrangian",
            format!(
                "lagrangian: {}",
                exhausted_message(&e, "deriving the equations of motion")
            ),
        ),
    }
}

/// The derived equations simplified for reading, once, when the file is read: for each
/// coordinate Σⱼ Mᵢⱼ q̈ⱼ on the left and fᵢ on the right; and how many of the entries
/// are shown as derived because simplifying them would take more than
/// [`MAX_SIMPLIFY_WORK`] (or all of them together more than [`MAX_SHOW_WORK`]).
/// Fails only when the request's budget runs out.
fn shown_equations(
    mass: &[Expr],
    force: &[Expr],
    coords: &[&str],
) -> Result<ShownEquations, dynlab_core::budget::Exhausted> {
    use crate::expr::{add, mul};
    let n = force.len();
    let mut left = MAX_SHOW_WORK;
    let mut unsimplified = 0;
    let mut show = |e: &Expr| -> Result<Expr, dynlab_core::budget::Exhausted> {
        let mut w = Work::new(MAX_SIMPLIFY_WORK.min(left));
        let out = crate::simplify::simplify_within(e, &mut w);
        left -= w.spent().min(left);
        match out {
            Ok(s) => Ok(s),
            Err(Stop::Limit(_)) => {
                unsimplified += 1;
                Ok(e.clone())
            }
            Err(Stop::Time(t)) => Err(t),
        }
    };
    let simple_mass = mass.iter().map(&mut show).collect::<Result<Vec<_>, _>>()?;
    let simple_force = force.iter().map(&mut show).collect::<Result<Vec<_>, _>>()?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let mut lhs = Expr::num(0.0);
        for (j, q) in coords.iter().enumerate() {
            let m = &simple_mass[i * n + j];
            if is_zero_number(m) {
                continue;
            }
            let acc = Expr {
                kind: ExprKind::Var(acceleration_name(q)),
                span: Span::default(),
            };
            lhs = add(lhs, mul(m.clone(), acc));
        }
        out.push((lhs, simple_force[i].clone()));
    }
    Ok(ShownEquations {
        shown: out,
        unsimplified,
        mass: simple_mass,
        force: simple_force,
    })
}

/// What [`shown_equations`] gives: the equations as shown, how many entries are shown
/// unsimplified, and the entries of M and f as simplified (or as derived, for those).
struct ShownEquations {
    shown: Vec<(Expr, Expr)>,
    unsimplified: usize,
    mass: Vec<Expr>,
    force: Vec<Expr>,
}

fn is_zero_number(e: &Expr) -> bool {
    matches!(e.kind, ExprKind::Num(v) if v == 0.0)
}

/// The accelerations solved from M q̈ = f symbolically, where the result reads like a
/// textbook's: one coordinate (q̈ = f/M), two (Cramer's rule, over det M), or a diagonal
/// M (q̈ᵢ = fᵢ/Mᵢᵢ); each factored with the states leading ([`crate::simplify::factored`]).
/// `ms` and `fs` are the entries of M and f already simplified for display, so that an
/// angle difference stays one factor (cos(θ1 − θ2)) and is not expanded by the products
/// of Cramer's rule. Empty for larger coupled systems, or when factoring would take more
/// than [`MAX_SHOW_WORK`] or the result more than [`MAX_SHOWN_SIZE`] operations. Fails
/// only when the request's budget runs out.
pub(crate) fn solved_accelerations(
    ms: &[Expr],
    fs: &[Expr],
    coords: &[&str],
    states: &[State],
) -> Result<Vec<(Expr, Expr)>, dynlab_core::budget::Exhausted> {
    use crate::expr::{mul, sub};
    let n = fs.len();
    let diagonal = (0..n).all(|i| (0..n).all(|j| i == j || is_zero_number(&ms[i * n + j])));
    if !diagonal && n != 2 {
        return Ok(Vec::new());
    }
    let mut w = Work::new(MAX_SHOW_WORK);
    let stopped = |stop: Stop| match stop {
        Stop::Limit(_) => Ok(Vec::new()),
        Stop::Time(t) => Err(t),
    };
    let m = |i: usize, j: usize| ms[i * n + j].clone();
    let quotients: Vec<(Expr, Expr)> = if diagonal {
        (0..n).map(|i| (fs[i].clone(), m(i, i))).collect()
    } else {
        let det = sub(mul(m(0, 0), m(1, 1)), mul(m(0, 1), m(1, 0)));
        vec![
            (
                sub(mul(fs[0].clone(), m(1, 1)), mul(m(0, 1), fs[1].clone())),
                det.clone(),
            ),
            (
                sub(mul(m(0, 0), fs[1].clone()), mul(m(1, 0), fs[0].clone())),
                det,
            ),
        ]
    };
    let leading: Vec<&str> = states.iter().map(|s| s.name.as_str()).collect();
    let mut out = Vec::with_capacity(n);
    for (q, (num, den)) in coords.iter().zip(&quotients) {
        let acc = Expr {
            kind: ExprKind::Var(acceleration_name(q)),
            span: Span::default(),
        };
        match crate::simplify::factored_quotient_within(num, den, &leading, &mut w) {
            Ok(f) if f.size() <= MAX_SHOWN_SIZE => out.push((acc, f)),
            Ok(_) => return Ok(Vec::new()),
            Err(stop) => return stopped(stop),
        }
    }
    Ok(out)
}

/// Size of `e` (nodes) with the size of each output name given by `of`, saturating
/// (iterative: the tree may be deep).
fn size_with(e: &Expr, of: &dyn Fn(&str) -> Option<usize>) -> usize {
    let mut stack = vec![e];
    let mut size: usize = 0;
    while let Some(n) = stack.pop() {
        size = size.saturating_add(match &n.kind {
            ExprKind::Num(_) => 1,
            ExprKind::Var(name) => of(name).unwrap_or(1),
            ExprKind::Neg(a) => {
                stack.push(a);
                1
            }
            ExprKind::Bin(_, a, b) => {
                stack.push(a);
                stack.push(b);
                1
            }
            ExprKind::Call(_, args) => {
                stack.extend(args.iter());
                1
            }
        });
    }
    size
}

/// The deepest expression accepted once outputs are substituted into it (as the
/// compiler and differentiation do): each level is a stack frame of those passes.
const MAX_INLINED_DEPTH: usize = 1_500;

/// Depth of `e` with the depth of each output name given by `of` (iterative: the tree
/// may be deep).
fn depth_with(e: &Expr, of: &dyn Fn(&str) -> Option<usize>) -> usize {
    let mut stack = vec![(e, 1usize)];
    let mut max = 0;
    while let Some((n, d)) = stack.pop() {
        match &n.kind {
            ExprKind::Num(_) => max = max.max(d),
            ExprKind::Var(name) => max = max.max(d - 1 + of(name).unwrap_or(1)),
            ExprKind::Neg(a) => stack.push((a, d + 1)),
            ExprKind::Bin(_, a, b) => {
                stack.push((a, d + 1));
                stack.push((b, d + 1));
            }
            ExprKind::Call(_, args) => stack.extend(args.iter().map(|a| (a, d + 1))),
        }
    }
    max
}

/// The largest output whose maximum or minimum may be reported: its rate is its
/// derivative with the outputs it uses substituted, and a chain of outputs each using
/// the previous several times (a Newton iteration written out) multiplies at every link.
/// (Everywhere else an output is compiled once and shared, whatever its size.)
const MAX_INLINED_SIZE: usize = 20_000;

/// Refuses equations and outputs that become too deep with their outputs substituted
/// (a long chain of outputs each using the previous one); gives each output's size with
/// its outputs substituted (saturating: it may be astronomical).
fn check_inlined(
    l: &Loader<'_>,
    outputs: &[Output],
    equations: &[Equation],
    sides: &[(&str, &Src)],
) -> Result<Vec<usize>, ModelError> {
    // Outputs are acyclic (checked before): settle their depths and sizes in passes.
    let mut depth: Vec<Option<usize>> = vec![None; outputs.len()];
    let mut size: Vec<usize> = vec![0; outputs.len()];
    let index: HashMap<&str, usize> = outputs
        .iter()
        .enumerate()
        .map(|(i, o)| (o.name.as_str(), i))
        .collect();
    let index = |name: &str| index.get(name).copied();
    loop {
        let mut progressed = false;
        for (i, o) in outputs.iter().enumerate() {
            if depth[i].is_some() {
                continue;
            }
            let mut ready = true;
            o.expr.expr.visit_names(&mut |n, _| {
                if let Some(k) = index(n)
                    && depth[k].is_none()
                {
                    ready = false;
                }
            });
            if ready {
                let d = depth_with(&o.expr.expr, &|n| index(n).and_then(|k| depth[k]));
                depth[i] = Some(d);
                progressed = true;
                let at = o.expr.origin..o.expr.origin + o.expr.text.len();
                if d > MAX_INLINED_DEPTH {
                    return Err(l.err_at(
                        at,
                        &o.name,
                        format!(
                            "{}: with the outputs it uses substituted, it is {d} levels deep (at most {MAX_INLINED_DEPTH}); use fewer chained outputs",
                            o.name
                        ),
                    ));
                }
                size[i] = size_with(&o.expr.expr, &|n| index(n).map(|k| size[k]));
            }
        }
        if !progressed {
            break;
        }
    }
    let explicit = equations
        .iter()
        .filter(|e| !e.implicit)
        .map(|e| (e.lhs.as_str(), &e.rhs));
    for (field, src) in explicit.chain(sides.iter().copied()) {
        // One level more for an implicit equation's left − right.
        let d = depth_with(&src.expr, &|n| index(n).and_then(|k| depth[k])) + 1;
        if d > MAX_INLINED_DEPTH {
            return Err(l.err_at(
                src.origin..src.origin + src.text.len(),
                field,
                format!(
                    "{field}: with the outputs it uses substituted, it is {d} levels deep (at most {MAX_INLINED_DEPTH}); use fewer chained outputs"
                ),
            ));
        }
    }
    Ok(size)
}

fn with_unit(text: &str, unit: Option<&str>) -> String {
    match unit {
        Some(u) => format!("{text} {u}"),
        None => text.to_string(),
    }
}

/// Refuses names that are not identifiers, are reserved, are functions, or are taken.
fn check_new_name(
    l: &Loader<'_>,
    name: &str,
    span: std::ops::Range<usize>,
    field: &str,
    taken: &[&str],
) -> Result<(), ModelError> {
    let why = if !is_identifier(name) {
        Some("must start with a letter and contain only letters, digits and _".to_string())
    } else if RESERVED.contains(&name) {
        Some(format!("'{name}' is reserved (t is time, pi is π)"))
    } else if FUNCTIONS.iter().any(|(f, ..)| *f == name) {
        Some(format!("'{name}' is the name of a function"))
    } else if taken.contains(&name) {
        Some(format!("'{name}' is already a parameter or state"))
    } else {
        None
    };
    match why {
        Some(w) => Err(l.err_at(span, field, format!("{field}: the name {w}"))),
        None => Ok(()),
    }
}

/// Every name in `src` must be in `known` (or be `pi`); else an error at the name with
/// the closest known name.
fn check_names(
    l: &Loader<'_>,
    src: &Src,
    field: &str,
    known: &[&str],
    note: &str,
) -> Result<(), ModelError> {
    let mut bad = None;
    src.expr.visit_names(&mut |name, span| {
        if bad.is_none() && name != "pi" && !known.contains(&name) {
            bad = Some((name.to_string(), span));
        }
    });
    let Some((name, span)) = bad else {
        return Ok(());
    };
    // The start value of a state with a digit in its name was once `theta10`.
    let renamed = name
        .strip_suffix('0')
        .filter(|stem| known.contains(stem) && known.contains(&start_value_name(stem).as_str()))
        .filter(|stem| start_value_name(stem) != name);
    let hint = if FUNCTIONS.iter().any(|(f, ..)| *f == name) {
        format!("{name} is a function: write {name}(...)")
    } else if let Some(stem) = renamed {
        format!(
            "the start value of {stem} is {} (a name with a digit takes _0, so that {name} is not read as a subscript)",
            start_value_name(stem)
        )
    } else {
        match closest(&name, known) {
            Some(c) => format!("did you mean {c}?"),
            None => format!("the names are {}", known.join(", ")),
        }
    };
    let note = if note.is_empty() {
        String::new()
    } else {
        format!(" ({note})")
    };
    let (offset, len) = src.locate(span);
    Err(l.src.error(
        offset,
        len,
        field,
        format!("{field}: unknown name '{name}'{note}; {hint}"),
    ))
}

fn check_column(
    l: &Loader<'_>,
    name: &Spanned<String>,
    columns: &[&str],
) -> Result<(), ModelError> {
    let n = name.get_ref();
    if columns.contains(&n.as_str()) {
        return Ok(());
    }
    let hint = closest(n, columns)
        .map(|c| format!("did you mean {c}? "))
        .unwrap_or_default();
    Err(l.err_at(
        name.span(),
        n,
        format!(
            "unknown quantity '{n}'; {hint}expected t, a state or an output: {}",
            columns.join(", ")
        ),
    ))
}

/// Outputs may use other outputs, but not in a circle.
fn check_cycles(l: &Loader<'_>, outputs: &[Output]) -> Result<(), ModelError> {
    fn visit(
        i: usize,
        outputs: &[Output],
        stack: &mut Vec<usize>,
        done: &mut HashSet<usize>,
    ) -> Option<Vec<usize>> {
        if done.contains(&i) {
            return None;
        }
        if let Some(pos) = stack.iter().position(|&j| j == i) {
            return Some(stack[pos..].to_vec());
        }
        stack.push(i);
        let mut uses = Vec::new();
        outputs[i].expr.expr.visit_names(&mut |n, _| {
            if let Some(j) = outputs.iter().position(|o| o.name == n) {
                uses.push(j);
            }
        });
        for j in uses {
            if let Some(c) = visit(j, outputs, stack, done) {
                return Some(c);
            }
        }
        stack.pop();
        done.insert(i);
        None
    }
    let mut done = HashSet::new();
    for i in 0..outputs.len() {
        if let Some(cycle) = visit(i, outputs, &mut Vec::new(), &mut done) {
            let o = &outputs[cycle[0]];
            let names: Vec<&str> = cycle.iter().map(|&j| outputs[j].name.as_str()).collect();
            return Err(l.src.error(
                o.expr.origin,
                o.expr.text.len(),
                &o.name,
                format!(
                    "outputs {} are defined in terms of each other",
                    names.join(" → ")
                ),
            ));
        }
    }
    Ok(())
}

fn shape(
    l: &Loader<'_>,
    s: &Spanned<RawShape>,
    names: &[&str],
    columns: &[&str],
) -> Result<ShapeDef, ModelError> {
    let span = s.span();
    let s = s.get_ref();
    let kind = match s.kind.get_ref().as_str() {
        "pivot" => ShapeKind::Pivot,
        "rod" => ShapeKind::Rod,
        "spring" => ShapeKind::Spring,
        "mass" => ShapeKind::Mass,
        "ground" => ShapeKind::Ground,
        "wall" => ShapeKind::Wall,
        other => {
            return Err(l.err_at(
                s.kind.span(),
                "scene.kind",
                format!("scene: unknown shape '{other}'; expected pivot, rod, spring, mass, ground or wall"),
            ));
        }
    };
    let kind_name = s.kind.get_ref().as_str();
    let need = |v: &Option<[Spanned<NumOrText>; 2]>,
                what: &str|
     -> Result<[Spanned<NumOrText>; 2], ModelError> {
        v.clone().ok_or_else(|| {
            l.err_at(
                span.clone(),
                "scene",
                format!("scene: a {kind_name} needs {what} = [\"x\", \"y\"]"),
            )
        })
    };
    let one = |v: &Spanned<NumOrText>| -> Result<Src, ModelError> {
        let text = v.get_ref().text();
        let src = l.expr_value(&text, v.span(), &format!("scene {kind_name}"))?;
        check_names(l, &src, &format!("scene {kind_name}"), names, "")?;
        Ok(src)
    };
    let opt = |v: &Option<Spanned<NumOrText>>, default: f64| -> Result<Src, ModelError> {
        match v {
            Some(v) => one(v),
            None => Ok(Src {
                expr: Expr::num(default),
                text: format!("{default}"),
                origin: span.start,
                exact: false,
            }),
        }
    };
    let pair = |p: [Spanned<NumOrText>; 2]| -> Result<Vec<Src>, ModelError> {
        Ok(vec![one(&p[0])?, one(&p[1])?])
    };
    let mut exprs = Vec::new();
    match kind {
        ShapeKind::Pivot => {
            exprs.extend(pair(need(&s.at, "at")?)?);
            exprs.push(opt(&s.size, 0.03)?);
        }
        ShapeKind::Rod => {
            exprs.extend(pair(need(&s.from, "from")?)?);
            exprs.extend(pair(need(&s.to, "to")?)?);
            exprs.push(opt(&s.width, 0.02)?);
        }
        ShapeKind::Spring => {
            exprs.extend(pair(need(&s.from, "from")?)?);
            exprs.extend(pair(need(&s.to, "to")?)?);
            exprs.push(opt(&s.radius, 0.03)?);
        }
        ShapeKind::Wall => {
            exprs.extend(pair(need(&s.from, "from")?)?);
            exprs.extend(pair(need(&s.to, "to")?)?);
        }
        ShapeKind::Mass => {
            let at = need(&s.at, "at")?;
            if s.trail {
                for c in &at {
                    let text = c.get_ref().text();
                    if !columns.contains(&text.as_str()) {
                        return Err(l.err_at(
                            c.span(),
                            "scene",
                            format!("scene: a traced mass needs at = two states or outputs (columns), and '{text}' is not one; add an output for it"),
                        ));
                    }
                }
            }
            exprs.extend(pair(at)?);
            exprs.push(opt(&s.r, 0.05)?);
        }
        ShapeKind::Ground => {
            exprs.push(opt(&s.y, 0.0)?);
            exprs.push(opt(&s.x0, -1.0)?);
            exprs.push(opt(&s.x1, 1.0)?);
        }
    }
    Ok(ShapeDef {
        kind,
        exprs,
        coils: s.coils.unwrap_or(10),
        label: s.label.clone().unwrap_or_default(),
        trail: s.trail,
    })
}

/// A TOML error at its line and column, with a hint for the usual slip: an equation's
/// left side written without quotes.
fn toml_error(source: &Source, text: &str, e: &toml::de::Error) -> ModelError {
    let span = e.span().unwrap_or(0..0);
    let mut message = e.message().trim().to_string();
    let (line, _) = source.line_col(span.start);
    let line_text = text.lines().nth(line - 1).unwrap_or("");
    if let Some((lhs, _)) = line_text.split_once('=')
        && lhs.contains('\'')
        && !lhs.trim_start().starts_with('"')
    {
        message.push_str(&format!(
            "; write the left side of an equation in double quotes: \"{}\" = \"...\"",
            lhs.trim()
        ));
    }
    source.error(
        span.start,
        span.end.saturating_sub(span.start),
        "file",
        message,
    )
}
