//! Dimensional analysis of a model's expressions: a term of the wrong dimension
//! (`c/m*ydot` where the drag is `c/m*ydot^2`) is refused with the term named.
//!
//! # Design
//!
//! Every name whose unit the file gives has a [`Dimension`]: a parameter typed
//! with a unit, a state with a unit, an output with a unit (or the dimension of
//! its expression), `t`. From those, each sub-expression's dimension follows by
//! the usual rules, and the terms of every sum must agree with each other and
//! with what the left side of an equation (or an output's unit, or an energy in
//! `[lagrangian]`) says they are.
//!
//! The check says only what it knows, so it never refuses a consistent file:
//! - A name without a unit (a plain-number parameter, a state whose start value
//!   is an expression without `unit`) has an *unknown* dimension, and so does
//!   every product it is part of; unknown terms are not compared.
//! - A number literal is *free*: dimensionless as a factor (`2*x`), and taking
//!   whatever dimension its sum has (`x - 1`), as students write offsets in SI.
//!   So is a function's value (`sin θ`, `exp(-t/tau)`, an angle from `atan2`):
//!   `V = 1 - cos(q)` in a file without units is not a mistake.
//! - The radian is dimensionless here (θ'' = −(g/l) sin θ is rad/s² on the left
//!   and 1/s² on the right), though units keep it apart for typed values.
//! - `x^n` needs a literal `n` to have a dimension; a fractional power of a
//!   quantity (`sqrt` of a length) is unknown rather than refused.

use crate::expr::{BinOp, Expr, ExprKind, Func, Span};
use crate::model::{Model, ModelError, Src, Sym};
use dynlab_activities::units::Dimension;

/// What is known of an expression's dimension.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Dim {
    Known(Dimension),
    /// A pure number (a literal, a function's value): dimensionless in a
    /// product, anything in a sum.
    Free,
    Unknown,
}

/// A term whose dimension disagrees with what its place requires.
struct Mismatch {
    span: Span,
    found: Dimension,
    /// What it should be, and why ("`y''`", "the other terms").
    expected: Dimension,
    because: String,
}

/// Dimensions equal up to the radian (see the module's design notes).
fn same(a: Dimension, b: Dimension) -> bool {
    a.exponents()[..3] == b.exponents()[..3]
}

fn without_radians(d: Dimension) -> bool {
    same(d, Dimension::DIMENSIONLESS)
}

/// A dimension as the messages write it.
fn words(d: Dimension) -> String {
    if d.is_dimensionless() {
        "a plain number (no unit)".into()
    } else {
        format!("{}", d.si_unit())
    }
}

struct Checker<'m> {
    model: &'m Model,
    /// Each output's dimension once found (None: not yet, or being found).
    outputs: Vec<Option<Dim>>,
}

impl<'m> Checker<'m> {
    fn name(&mut self, name: &str) -> Dim {
        let known = |d: Option<Dimension>| d.map_or(Dim::Unknown, Dim::Known);
        match self.model.sym(name) {
            Some(Sym::T) => Dim::Known(Dimension::TIME),
            Some(Sym::Param(i)) => {
                let d = self.model.params[i].dimension;
                // A plain number's dimension is not known (see the design notes).
                if d.is_dimensionless() {
                    Dim::Unknown
                } else {
                    Dim::Known(d)
                }
            }
            Some(Sym::State(i)) => known(self.model.states[i].dimension()),
            Some(Sym::Accel(i)) => match known(self.model.states[i].dimension()) {
                Dim::Known(d) => Dim::Known(d / Dimension::TIME.powi(2)),
                other => other,
            },
            Some(Sym::Output(i)) => self.output(i),
            // λₖ gₖ is an energy: λ is the generalized force per unit of ∂g/∂q.
            Some(Sym::Multiplier(k)) => match self.constraint(k) {
                Dim::Known(d) => Dim::Known(Dimension::ENERGY / d),
                _ => Dim::Unknown,
            },
            // An acceleration in an implicit equation.
            None if name.ends_with("''") => {
                let q = name.trim_end_matches('\'');
                match self.model.states.iter().find(|s| s.name == q) {
                    Some(s) => match known(s.dimension()) {
                        Dim::Known(d) => Dim::Known(d / Dimension::TIME.powi(2)),
                        other => other,
                    },
                    None => Dim::Unknown,
                }
            }
            None => Dim::Free, // pi
        }
    }

    /// The dimension of constraint k's g (unknown when it disagrees with itself: that
    /// is refused where the constraints are checked).
    fn constraint(&mut self, k: usize) -> Dim {
        let Some(c) = self
            .model
            .lagrange
            .as_ref()
            .and_then(|l| l.constraints.get(k))
        else {
            return Dim::Unknown;
        };
        self.infer(&c.g.expr).unwrap_or(Dim::Unknown)
    }

    /// An output's dimension: its unit's, or its expression's.
    fn output(&mut self, i: usize) -> Dim {
        if let Some(d) = self.outputs[i] {
            return d;
        }
        // Mark it while it is being found: a cycle (refused by the loader) stays unknown.
        self.outputs[i] = Some(Dim::Unknown);
        let o = &self.model.outputs[i];
        let d = match o.dimension() {
            Some(d) => Dim::Known(d),
            None => self.infer(&o.expr.expr).unwrap_or(Dim::Unknown),
        };
        self.outputs[i] = Some(d);
        d
    }

    /// The dimension of `e`, or the first term that disagrees inside it.
    fn infer(&mut self, e: &Expr) -> Result<Dim, Mismatch> {
        Ok(match &e.kind {
            ExprKind::Num(_) => Dim::Free,
            ExprKind::Var(name) => self.name(name),
            ExprKind::Neg(a) => self.infer(a)?,
            ExprKind::Bin(BinOp::Add | BinOp::Sub, ..) => self.sum(e, None)?,
            ExprKind::Bin(BinOp::Mul, a, b) => product(self.infer(a)?, self.infer(b)?, 1),
            ExprKind::Bin(BinOp::Div, a, b) => product(self.infer(a)?, self.infer(b)?, -1),
            ExprKind::Bin(BinOp::Pow, a, b) => {
                let base = self.infer(a)?;
                let exponent = self.infer(b)?;
                self.dimensionless(b, exponent, "an exponent")?;
                match (base, literal(b)) {
                    (Dim::Known(d), Some(n)) if n.fract() == 0.0 && n.abs() <= 12.0 => {
                        Dim::Known(d.powi(n as i32))
                    }
                    (Dim::Known(d), _) if without_radians(d) => {
                        Dim::Known(Dimension::DIMENSIONLESS)
                    }
                    (Dim::Free, _) => Dim::Free,
                    _ => Dim::Unknown,
                }
            }
            ExprKind::Call(f, args) => {
                let dims = args
                    .iter()
                    .map(|a| self.infer(a))
                    .collect::<Result<Vec<_>, _>>()?;
                match f {
                    Func::Sin
                    | Func::Cos
                    | Func::Tan
                    | Func::Sinh
                    | Func::Cosh
                    | Func::Tanh
                    | Func::Exp
                    | Func::Ln
                    | Func::Log10 => {
                        let what = format!("the argument of {}", f.name());
                        self.dimensionless(&args[0], dims[0], &what)?;
                        Dim::Free
                    }
                    Func::Asin | Func::Acos | Func::Atan => {
                        let what = format!("the argument of {}", f.name());
                        self.dimensionless(&args[0], dims[0], &what)?;
                        Dim::Free
                    }
                    Func::Atan2 => {
                        agree(&args[1], dims[1], dims[0], "atan2's first argument")?;
                        Dim::Free
                    }
                    Func::Min | Func::Max => {
                        let what = format!("{}'s first argument", f.name());
                        agree(&args[1], dims[1], dims[0], &what)?;
                        if dims[0] == Dim::Free {
                            dims[1]
                        } else {
                            dims[0]
                        }
                    }
                    Func::Abs => dims[0],
                    Func::Sign => Dim::Free,
                    Func::Sqrt => match dims[0] {
                        Dim::Known(d) => d.sqrt().map_or(Dim::Unknown, Dim::Known),
                        other => other,
                    },
                }
            }
        })
    }

    /// A sum's dimension: every known term must agree with `expected` (when the
    /// sum's place fixes it) or else with the first known term.
    fn sum(&mut self, e: &Expr, expected: Option<(Dimension, &str)>) -> Result<Dim, Mismatch> {
        let mut terms = Vec::new();
        flatten(e, &mut terms);
        let mut first: Option<(Dimension, String)> = expected.map(|(d, why)| (d, why.to_string()));
        for term in terms {
            let Dim::Known(d) = self.infer(term)? else {
                continue;
            };
            match &first {
                Some((want, because)) if !same(d, *want) => {
                    return Err(Mismatch {
                        span: term.span,
                        found: d,
                        expected: *want,
                        because: because.clone(),
                    });
                }
                Some(_) => {}
                None => first = Some((d, format!("the term `{term}`"))),
            }
        }
        Ok(first.map_or(Dim::Unknown, |(d, _)| Dim::Known(d)))
    }

    /// Refuses a known dimension that is not a plain number (or an angle).
    fn dimensionless(&self, e: &Expr, d: Dim, what: &str) -> Result<(), Mismatch> {
        match d {
            Dim::Known(d) if !without_radians(d) => Err(Mismatch {
                span: e.span,
                found: d,
                expected: Dimension::DIMENSIONLESS,
                because: what.to_string(),
            }),
            _ => Ok(()),
        }
    }

    /// Checks that `src` has dimension `expected`, as `because` requires.
    fn expect(&mut self, src: &Src, expected: Dimension, because: &str) -> Result<(), Mismatch> {
        match self.sum(&src.expr, Some((expected, because)))? {
            Dim::Known(d) if !same(d, expected) => Err(Mismatch {
                span: src.expr.span,
                found: d,
                expected,
                because: because.to_string(),
            }),
            _ => Ok(()),
        }
    }
}

/// A product's (`sign` 1) or quotient's (`sign` −1) dimension.
fn product(a: Dim, b: Dim, sign: i32) -> Dim {
    match (a, b) {
        (Dim::Unknown, _) | (_, Dim::Unknown) => Dim::Unknown,
        (Dim::Free, Dim::Free) => Dim::Free,
        (Dim::Known(a), Dim::Free) => Dim::Known(a),
        (Dim::Free, Dim::Known(b)) => Dim::Known(b.powi(sign)),
        (Dim::Known(a), Dim::Known(b)) => Dim::Known(a * b.powi(sign)),
    }
}

/// Refuses `d` (of `e`) where it is known and differs from the known `other`.
fn agree(e: &Expr, d: Dim, other: Dim, what: &str) -> Result<(), Mismatch> {
    match (d, other) {
        (Dim::Known(d), Dim::Known(o)) if !same(d, o) => Err(Mismatch {
            span: e.span,
            found: d,
            expected: o,
            because: what.to_string(),
        }),
        _ => Ok(()),
    }
}

/// The value of a number literal (or its negation).
fn literal(e: &Expr) -> Option<f64> {
    match &e.kind {
        ExprKind::Num(v) => Some(*v),
        ExprKind::Neg(a) => literal(a).map(|v| -v),
        _ => None,
    }
}

/// The terms of a sum: `a - b + c` gives `a`, `b`, `c`.
fn flatten<'e>(e: &'e Expr, terms: &mut Vec<&'e Expr>) {
    match &e.kind {
        ExprKind::Bin(BinOp::Add | BinOp::Sub, a, b) => {
            flatten(a, terms);
            flatten(b, terms);
        }
        _ => terms.push(e),
    }
}

/// Refuses the first equation, output or energy of `model` with a term of the
/// wrong dimension, naming the term, both dimensions and the units of its names.
pub fn check(model: &Model) -> Result<(), ModelError> {
    let mut c = Checker {
        model,
        outputs: vec![None; model.outputs.len()],
    };
    let state_dim = |i: usize| model.states[i].dimension();
    let mut places: Vec<(&Src, Dimension, String, String)> = Vec::new();
    if let Some(lag) = &model.lagrange {
        let energy = |what: &str| (Dimension::ENERGY, what.to_string());
        let (d, why) = energy("the kinetic energy T");
        places.push((&lag.kinetic, d, "T".into(), why));
        if let Some(v) = &lag.potential {
            let (d, why) = energy("the potential energy V");
            places.push((v, d, "V".into(), why));
        }
        if let Some(d) = &lag.dissipation {
            let why = "Rayleigh's dissipation function D, a power (energy per time),".to_string();
            places.push((d, Dimension::POWER, "lagrangian.D".into(), why));
        }
        for pf in &lag.point_forces {
            let field = pf.field();
            for r in &pf.r {
                let why = format!("the position r of {}", pf.name);
                places.push((r, Dimension::LENGTH, format!("{field}.r"), why));
            }
            for f in &pf.force {
                let why = format!("the force F of {}", pf.name);
                places.push((f, Dimension::FORCE, format!("{field}.F"), why));
            }
        }
        for (i, q) in lag.forces.iter().enumerate() {
            if let (Some(q), Some(d)) = (q, state_dim(i)) {
                let name = format!("Q_{}", model.states[i].name);
                let why = format!("{name}, a generalized force on {},", model.states[i].name);
                places.push((q, Dimension::ENERGY / d, name, why));
            }
        }
    } else {
        for e in model.equations.iter().filter(|e| !e.implicit) {
            if let Some(d) = state_dim(e.state) {
                let why = format!("`{}`", e.lhs);
                places.push((&e.rhs, d / Dimension::TIME, e.lhs.clone(), why));
            }
        }
    }
    // An implicit equation's two sides agree.
    let mut sides = Vec::new();
    for (lhs, rhs) in model.coupled.iter().flat_map(|c| &c.written) {
        let field = lhs.text.trim().to_string();
        match c.infer(&lhs.expr) {
            Ok(Dim::Known(d)) => sides.push((rhs, d, field, "the left side".to_string())),
            Ok(_) => {}
            Err(m) => return Err(refusal(&mut c, lhs, &field, &m)),
        }
    }
    places.extend(sides);
    for o in &model.outputs {
        if let Some(d) = o.dimension() {
            let why = format!("{} by its unit", o.name);
            places.push((&o.expr, d, format!("outputs.{}", o.name), why));
        }
    }
    for (src, expected, field, because) in places {
        if let Err(m) = c.expect(src, expected, &because) {
            return Err(refusal(&mut c, src, &field, &m));
        }
    }
    // Sums inside constraints, events and unit-less outputs must agree with themselves.
    let constraints = model.lagrange.iter().flat_map(|l| &l.constraints);
    for (src, field) in constraints
        .map(|c| (&c.g, format!("lagrangian.constraints.{}", c.name)))
        .chain(
            model
                .events
                .iter()
                .map(|e| (&e.expr, format!("events.{}", e.name))),
        )
        .chain(
            model
                .outputs
                .iter()
                .map(|o| (&o.expr, format!("outputs.{}", o.name))),
        )
    {
        if let Err(m) = c.infer(&src.expr) {
            return Err(refusal(&mut c, src, &field, &m));
        }
    }
    Ok(())
}

fn refusal(c: &mut Checker, src: &Src, field: &str, m: &Mismatch) -> ModelError {
    let text = src
        .text
        .get(m.span.start..m.span.end)
        .filter(|t| !t.trim().is_empty())
        .unwrap_or(src.text.as_str())
        .trim();
    // The units of the names in the term, so the student sees where it went wrong.
    let mut names: Vec<String> = Vec::new();
    let mut seen = std::collections::BTreeSet::new();
    if let Ok(term) = Expr::parse(text) {
        term.visit_names(&mut |n, _| {
            if seen.insert(n.to_string())
                && let Dim::Known(d) = c.name(n)
            {
                names.push(format!("{n} in {}", words(d)));
            }
        });
    }
    let units = if names.is_empty() {
        String::new()
    } else {
        format!(" ({})", names.join(", "))
    };
    let (offset, len) = src.locate(m.span);
    c.model.source.error(
        offset,
        len,
        field,
        format!(
            "{field}: the term `{text}` is in {}{units}, but {} is in {}: a term of the wrong dimension",
            words(m.found),
            m.because,
            words(m.expected)
        ),
    )
}

/// The dimension of constraint k's multiplier (energy per unit of its g), when g's is
/// known.
pub(crate) fn multiplier_dimension(model: &Model, k: usize) -> Option<Dimension> {
    let mut c = Checker {
        model,
        outputs: vec![None; model.outputs.len()],
    };
    match c.name(&crate::model::multiplier_name(
        &model.lagrange.as_ref()?.constraints.get(k)?.name,
    )) {
        Dim::Known(d) => Some(d),
        _ => None,
    }
}
