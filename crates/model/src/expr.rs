//! Expressions as students type them: `R*thetadot^2 + g*sin(theta) - k/m*(R - L0)`.
//!
//! A small recursive-descent parser of our own rather than exmex: every node keeps the
//! byte range it came from, so an error can point at the exact column *in the model
//! file* and say what was expected there; names stay names until the model resolves
//! them (with a "did you mean" when they are not found); and the tree is ours to
//! differentiate ([`Expr::derivative`]), which the peak events of reported maxima use
//! today and Lagrange's equations will use later.
//!
//! Grammar (usual precedence; `^` binds tighter than unary minus and is right
//! associative, so `-x^2` is `-(x^2)` and `2^-1` is one half):
//!
//! ```text
//! expr    = term  (("+" | "-") term)*
//! term    = unary (("*" | "/") unary)*
//! unary   = ("-" | "+") unary | power
//! power   = primary (("^" | "**") unary)?
//! primary = number | name | name "(" expr ("," expr)* ")" | "(" expr ")"
//! ```

use crate::limits::{Stop, Work};
use std::fmt;

/// A byte range `start..end` in the text an expression was parsed from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Span {
    /// First byte.
    pub start: usize,
    /// One past the last byte.
    pub end: usize,
}

impl Span {
    fn new(start: usize, end: usize) -> Self {
        Self { start, end }
    }
    fn to(self, other: Span) -> Span {
        Span::new(self.start, other.end)
    }
}

/// A binary operator.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum BinOp {
    /// `+`
    Add,
    /// `-`
    Sub,
    /// `*`
    Mul,
    /// `/`
    Div,
    /// `^`
    Pow,
}

impl BinOp {
    fn symbol(self) -> &'static str {
        match self {
            BinOp::Add => "+",
            BinOp::Sub => "-",
            BinOp::Mul => "*",
            BinOp::Div => "/",
            BinOp::Pow => "^",
        }
    }
    fn precedence(self) -> u8 {
        match self {
            BinOp::Add | BinOp::Sub => 1,
            BinOp::Mul | BinOp::Div => 2,
            BinOp::Pow => 4,
        }
    }
}

/// A built-in function.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Func {
    Sin,
    Cos,
    Tan,
    Asin,
    Acos,
    Atan,
    Atan2,
    Sinh,
    Cosh,
    Tanh,
    Exp,
    Ln,
    Log10,
    Sqrt,
    Abs,
    Min,
    Max,
    Sign,
}

/// Every function with its name and number of arguments.
pub const FUNCTIONS: &[(&str, Func, usize)] = &[
    ("sin", Func::Sin, 1),
    ("cos", Func::Cos, 1),
    ("tan", Func::Tan, 1),
    ("asin", Func::Asin, 1),
    ("acos", Func::Acos, 1),
    ("atan", Func::Atan, 1),
    ("atan2", Func::Atan2, 2),
    ("sinh", Func::Sinh, 1),
    ("cosh", Func::Cosh, 1),
    ("tanh", Func::Tanh, 1),
    ("exp", Func::Exp, 1),
    ("ln", Func::Ln, 1),
    ("log10", Func::Log10, 1),
    ("sqrt", Func::Sqrt, 1),
    ("abs", Func::Abs, 1),
    ("min", Func::Min, 2),
    ("max", Func::Max, 2),
    ("sign", Func::Sign, 1),
];

impl Func {
    /// The name users type.
    pub fn name(self) -> &'static str {
        FUNCTIONS
            .iter()
            .find(|(_, f, _)| *f == self)
            .map_or("?", |(n, _, _)| n)
    }

    /// Number of arguments.
    pub fn arity(self) -> usize {
        FUNCTIONS
            .iter()
            .find(|(_, f, _)| *f == self)
            .map_or(1, |(_, _, a)| *a)
    }

    /// The function applied to `a` (and `b` for the two-argument ones).
    #[inline(always)]
    pub fn apply(self, a: f64, b: f64) -> f64 {
        match self {
            Func::Sin => a.sin(),
            Func::Cos => a.cos(),
            Func::Tan => a.tan(),
            Func::Asin => a.asin(),
            Func::Acos => a.acos(),
            Func::Atan => a.atan(),
            Func::Atan2 => a.atan2(b),
            Func::Sinh => a.sinh(),
            Func::Cosh => a.cosh(),
            Func::Tanh => a.tanh(),
            Func::Exp => a.exp(),
            Func::Ln => a.ln(),
            Func::Log10 => a.log10(),
            Func::Sqrt => a.sqrt(),
            Func::Abs => a.abs(),
            Func::Min => a.min(b),
            Func::Max => a.max(b),
            // sign(0) = 0, as in every maths text (f64::signum(0) is 1).
            Func::Sign => {
                if a > 0.0 {
                    1.0
                } else if a < 0.0 {
                    -1.0
                } else {
                    a
                }
            }
        }
    }
}

/// An expression tree; every node remembers where in the text it came from.
#[derive(Debug, Clone, PartialEq)]
pub struct Expr {
    /// What it is.
    pub kind: ExprKind,
    /// Where it came from (an empty span for nodes made by differentiation).
    pub span: Span,
}

/// The kinds of [`Expr`] node.
#[derive(Debug, Clone, PartialEq)]
pub enum ExprKind {
    /// A number.
    Num(f64),
    /// A name: a parameter, a state, an output, `t` or `pi`.
    Var(String),
    /// `-a`
    Neg(Box<Expr>),
    /// `a op b`
    Bin(BinOp, Box<Expr>, Box<Expr>),
    /// `f(a)` or `f(a, b)`
    Call(Func, Vec<Expr>),
}

/// A syntax error: where, what is wrong, and what was expected there.
#[derive(Debug, Clone, PartialEq)]
pub struct SyntaxError {
    /// The offending text (an empty span at the end for "unexpected end").
    pub span: Span,
    /// The message, naming what was expected.
    pub message: String,
}

impl Expr {
    fn new(kind: ExprKind, span: Span) -> Self {
        Self { kind, span }
    }

    /// A number node without a source.
    pub fn num(v: f64) -> Self {
        Self::new(ExprKind::Num(v), Span::default())
    }

    /// Parses `text`.
    ///
    /// ```
    /// use dynlab_model::expr::Expr;
    /// let e = Expr::parse("-x^2 + 2*sin(pi/2)").unwrap();
    /// assert_eq!(e.to_string(), "-x^2 + 2*sin(pi/2)");
    /// let err = Expr::parse("2*(x + 1").unwrap_err();
    /// assert_eq!(err.span.start, 8);
    /// assert!(err.message.contains("expected ')'"));
    /// ```
    pub fn parse(text: &str) -> Result<Expr, SyntaxError> {
        Self::parse_lexed(text, lex(text, false)?)
    }

    /// Parses `text` in which a name may carry two primes, an acceleration (`x''`, the
    /// name `x''`): the sides of an implicit equation, `m*x'' + c*xdot`. One prime or
    /// three are refused (only accelerations appear in an implicit equation).
    ///
    /// ```
    /// use dynlab_model::expr::Expr;
    /// let e = Expr::parse_with_accelerations("(M + m)*x'' + m*l*cos(phi)*phi''").unwrap();
    /// let mut names = Vec::new();
    /// e.visit_names(&mut |n, _| names.push(n.to_string()));
    /// assert_eq!(names, ["M", "m", "x''", "m", "l", "phi", "phi''"]);
    /// assert!(Expr::parse_with_accelerations("x' + 1").is_err());
    /// ```
    pub fn parse_with_accelerations(text: &str) -> Result<Expr, SyntaxError> {
        Self::parse_lexed(text, lex(text, true)?)
    }

    fn parse_lexed(text: &str, tokens: Vec<(Tok, Span)>) -> Result<Expr, SyntaxError> {
        let mut p = Parser {
            tokens,
            pos: 0,
            len: text.len(),
            depth: 0,
            nesting: 0,
        };
        let e = p.expr()?;
        match p.peek() {
            None => Ok(e),
            Some(tok) => Err(p.after_operand(tok)),
        }
    }

    /// Number of nodes (the cost of differentiating or compiling it).
    pub fn size(&self) -> usize {
        match &self.kind {
            ExprKind::Num(_) | ExprKind::Var(_) => 1,
            ExprKind::Neg(a) => 1 + a.size(),
            ExprKind::Bin(_, a, b) => 1 + a.size() + b.size(),
            ExprKind::Call(_, args) => 1 + args.iter().map(Expr::size).sum::<usize>(),
        }
    }

    /// Calls `f` with every name in the expression and its span.
    pub fn visit_names<'a>(&'a self, f: &mut impl FnMut(&'a str, Span)) {
        match &self.kind {
            ExprKind::Num(_) => {}
            ExprKind::Var(n) => f(n, self.span),
            ExprKind::Neg(a) => a.visit_names(f),
            ExprKind::Bin(_, a, b) => {
                a.visit_names(f);
                b.visit_names(f);
            }
            ExprKind::Call(_, args) => args.iter().for_each(|a| a.visit_names(f)),
        }
    }

    /// The expression with every name `n` for which `sub(n)` is `Some` replaced by that
    /// expression (outputs inlined into the equations that use them).
    pub fn substitute(&self, sub: &impl Fn(&str) -> Option<Expr>) -> Expr {
        let kind = match &self.kind {
            ExprKind::Var(n) => match sub(n) {
                Some(e) => return e,
                None => ExprKind::Var(n.clone()),
            },
            ExprKind::Num(v) => ExprKind::Num(*v),
            ExprKind::Neg(a) => ExprKind::Neg(Box::new(a.substitute(sub))),
            ExprKind::Bin(op, a, b) => ExprKind::Bin(
                *op,
                Box::new(a.substitute(sub)),
                Box::new(b.substitute(sub)),
            ),
            ExprKind::Call(f, args) => {
                ExprKind::Call(*f, args.iter().map(|a| a.substitute(sub)).collect())
            }
        };
        Expr::new(kind, self.span)
    }

    /// The partial derivative with respect to the name `x` (every other name held fixed),
    /// lightly simplified (`0*a`, `a + 0`, `1*a` and constant arithmetic fold away).
    /// `abs`, `sign`, `min` and `max` are differentiated piecewise.
    ///
    /// Without a limit: for expressions whose size is already bounded. Untrusted ones
    /// go through `Expr::derivative_within`, which the loader uses.
    ///
    /// ```
    /// use dynlab_model::expr::Expr;
    /// let e = Expr::parse("x^2*sin(y)").unwrap();
    /// assert_eq!(e.derivative("x").to_string(), "2*x*sin(y)");
    /// ```
    pub fn derivative(&self, x: &str) -> Expr {
        // A free allowance never stops, so there is no error to lose.
        self.derivative_within(x, &mut Work::free())
            .unwrap_or_else(|_| Expr::num(f64::NAN))
    }

    /// [`Expr::derivative`], drawing one unit of `work` per node visited, made or
    /// copied: it stops (and drops what it built) when the allowance is spent or the
    /// request's budget runs out.
    ///
    /// The tree copies a subexpression wherever the rule needs it (the `b` of
    /// (ab)′ = a′b + ab′, the `tan u` of tan′u = 1 + tan²u), so a derivative can be much
    /// bigger than its expression: this is what keeps that bounded. A copy is made only
    /// where its factor is not zero, so the terms that vanish cost nothing.
    pub(crate) fn derivative_within(&self, x: &str, w: &mut Work) -> Result<Expr, Stop> {
        // This frame is on the stack once per level of the expression (up to 1500): the
        // rules that build the result live in functions of their own, so that it stays
        // small.
        use ExprKind::*;
        w.spend(1)?;
        match &self.kind {
            Num(_) => Ok(Expr::num(0.0)),
            Var(n) => Ok(Expr::num(if n == x { 1.0 } else { 0.0 })),
            Neg(a) => Ok(neg(a.derivative_within(x, w)?)),
            Bin(op, a, b) => {
                let da = a.derivative_within(x, w)?;
                let db = b.derivative_within(x, w)?;
                binary_rule(self, *op, a, b, da, db, w)
            }
            Call(f @ (Func::Atan2 | Func::Min | Func::Max), args) => {
                let da = args[0].derivative_within(x, w)?;
                let db = args[1].derivative_within(x, w)?;
                two_arg_rule(*f, &args[0], &args[1], da, db, w)
            }
            Call(f, args) => {
                let da = args[0].derivative_within(x, w)?;
                call_rule(self, *f, &args[0], da, w)
            }
        }
    }
}

fn is_zero_number(e: &Expr) -> bool {
    matches!(e.kind, ExprKind::Num(v) if v == 0.0)
}

/// The derivative of `e` = `a op b` from the derivatives `da`, `db` of its operands.
#[inline(never)]
fn binary_rule(
    e: &Expr,
    op: BinOp,
    a: &Expr,
    b: &Expr,
    da: Expr,
    db: Expr,
    w: &mut Work,
) -> Result<Expr, Stop> {
    let zero = is_zero_number;
    Ok(match op {
        BinOp::Add => add(da, db),
        BinOp::Sub => sub(da, db),
        // (ab)' = a'b + ab'
        BinOp::Mul => {
            let left = if zero(&da) {
                Expr::num(0.0)
            } else {
                mul(da, copy(b, w)?)
            };
            let right = if zero(&db) {
                Expr::num(0.0)
            } else {
                mul(copy(a, w)?, db)
            };
            add(left, right)
        }
        // (a/b)' = a'/b − a b'/b²
        BinOp::Div => {
            let left = if zero(&da) {
                Expr::num(0.0)
            } else {
                div(da, copy(b, w)?)
            };
            let right = if zero(&db) {
                Expr::num(0.0)
            } else {
                div(mul(copy(a, w)?, db), pow(copy(b, w)?, Expr::num(2.0)))
            };
            sub(left, right)
        }
        BinOp::Pow => match b.kind {
            // (a^c)' = c a^(c−1) a'
            ExprKind::Num(_) if zero(&da) => Expr::num(0.0),
            ExprKind::Num(c) => mul(mul(Expr::num(c), pow(copy(a, w)?, Expr::num(c - 1.0))), da),
            // (a^b)' = a^b (b' ln a + b a'/a)
            _ => {
                let by_b = if zero(&db) {
                    Expr::num(0.0)
                } else {
                    mul(db, call(Func::Ln, vec![copy(a, w)?]))
                };
                let by_a = if zero(&da) {
                    Expr::num(0.0)
                } else {
                    div(mul(copy(b, w)?, da), copy(a, w)?)
                };
                let s = add(by_b, by_a);
                if zero(&s) {
                    Expr::num(0.0)
                } else {
                    mul(copy(e, w)?, s)
                }
            }
        },
    })
}

/// The derivative of `e` = `f(a)` (a one-argument function) from the derivative `da`
/// of its argument.
#[inline(never)]
fn call_rule(e: &Expr, f: Func, a: &Expr, da: Expr, w: &mut Work) -> Result<Expr, Stop> {
    if is_zero_number(&da) {
        return Ok(Expr::num(0.0));
    }
    let outer = match f {
        Func::Sin => call(Func::Cos, vec![copy(a, w)?]),
        Func::Cos => neg(call(Func::Sin, vec![copy(a, w)?])),
        Func::Tan => add(Expr::num(1.0), pow(copy(e, w)?, Expr::num(2.0))),
        Func::Asin => div(
            Expr::num(1.0),
            call(
                Func::Sqrt,
                vec![sub(Expr::num(1.0), pow(copy(a, w)?, Expr::num(2.0)))],
            ),
        ),
        Func::Acos => neg(div(
            Expr::num(1.0),
            call(
                Func::Sqrt,
                vec![sub(Expr::num(1.0), pow(copy(a, w)?, Expr::num(2.0)))],
            ),
        )),
        Func::Atan => div(
            Expr::num(1.0),
            add(Expr::num(1.0), pow(copy(a, w)?, Expr::num(2.0))),
        ),
        Func::Sinh => call(Func::Cosh, vec![copy(a, w)?]),
        Func::Cosh => call(Func::Sinh, vec![copy(a, w)?]),
        Func::Tanh => sub(Expr::num(1.0), pow(copy(e, w)?, Expr::num(2.0))),
        Func::Exp => copy(e, w)?,
        Func::Ln => div(Expr::num(1.0), copy(a, w)?),
        Func::Log10 => div(Expr::num(1.0 / std::f64::consts::LN_10), copy(a, w)?),
        Func::Sqrt => div(Expr::num(0.5), copy(e, w)?),
        Func::Abs => call(Func::Sign, vec![copy(a, w)?]),
        Func::Sign | Func::Atan2 | Func::Min | Func::Max => Expr::num(0.0),
    };
    Ok(mul(outer, da))
}

/// A copy of `e`, one unit of `w` per node (a copy can be as big as the expression it
/// is in, and a derivative makes many).
fn copy(e: &Expr, w: &mut Work) -> Result<Expr, Stop> {
    w.spend(1)?;
    let kind = match &e.kind {
        ExprKind::Num(v) => ExprKind::Num(*v),
        ExprKind::Var(n) => ExprKind::Var(n.clone()),
        ExprKind::Neg(a) => ExprKind::Neg(Box::new(copy(a, w)?)),
        ExprKind::Bin(op, a, b) => ExprKind::Bin(*op, Box::new(copy(a, w)?), Box::new(copy(b, w)?)),
        ExprKind::Call(f, args) => ExprKind::Call(
            *f,
            args.iter()
                .map(|a| copy(a, w))
                .collect::<Result<Vec<_>, _>>()?,
        ),
    };
    Ok(Expr::new(kind, e.span))
}

/// The derivative of atan2(a, b), min(a, b) or max(a, b) from the derivatives `da`,
/// `db` of the arguments.
#[inline(never)]
fn two_arg_rule(
    f: Func,
    a: &Expr,
    b: &Expr,
    da: Expr,
    db: Expr,
    w: &mut Work,
) -> Result<Expr, Stop> {
    let zero = is_zero_number;
    if zero(&da) && zero(&db) {
        return Ok(Expr::num(0.0));
    }
    Ok(match f {
        // atan2(a, b)' = (b a' − a b') / (a² + b²)
        Func::Atan2 => {
            let by_a = if zero(&da) {
                Expr::num(0.0)
            } else {
                mul(copy(b, w)?, da)
            };
            let by_b = if zero(&db) {
                Expr::num(0.0)
            } else {
                mul(copy(a, w)?, db)
            };
            div(
                sub(by_a, by_b),
                add(
                    pow(copy(a, w)?, Expr::num(2.0)),
                    pow(copy(b, w)?, Expr::num(2.0)),
                ),
            )
        }
        // max(a, b)' = a' where a > b, else b': with s = sign(a − b),
        // a'(1 + s)/2 + b'(1 − s)/2 (the mean of the two where a = b); min swaps the
        // weights. Each of a' and b' appears once: a nested max(max(…)) would double
        // at every level if they appeared twice.
        _ => {
            let weight = |plus: bool, w: &mut Work| -> Result<Expr, Stop> {
                let s = call(Func::Sign, vec![sub(copy(a, w)?, copy(b, w)?)]);
                let one_s = if plus {
                    add(Expr::num(1.0), s)
                } else {
                    sub(Expr::num(1.0), s)
                };
                Ok(mul(Expr::num(0.5), one_s))
            };
            let a_wins = f == Func::Max;
            let by_a = if zero(&da) {
                Expr::num(0.0)
            } else {
                mul(weight(a_wins, w)?, da)
            };
            let by_b = if zero(&db) {
                Expr::num(0.0)
            } else {
                mul(weight(!a_wins, w)?, db)
            };
            add(by_a, by_b)
        }
    })
}

fn as_num(e: &Expr) -> Option<f64> {
    match e.kind {
        ExprKind::Num(v) => Some(v),
        _ => None,
    }
}

pub(crate) fn neg(a: Expr) -> Expr {
    match as_num(&a) {
        Some(v) => Expr::num(-v),
        None => Expr::new(ExprKind::Neg(Box::new(a)), Span::default()),
    }
}

fn bin(op: BinOp, a: Expr, b: Expr) -> Expr {
    Expr::new(ExprKind::Bin(op, Box::new(a), Box::new(b)), Span::default())
}

pub(crate) fn add(a: Expr, b: Expr) -> Expr {
    match (as_num(&a), as_num(&b)) {
        (Some(x), Some(y)) => Expr::num(x + y),
        (Some(0.0), _) => b,
        (_, Some(0.0)) => a,
        _ => bin(BinOp::Add, a, b),
    }
}

pub(crate) fn sub(a: Expr, b: Expr) -> Expr {
    match (as_num(&a), as_num(&b)) {
        (Some(x), Some(y)) => Expr::num(x - y),
        (Some(0.0), _) => neg(b),
        (_, Some(0.0)) => a,
        _ => bin(BinOp::Sub, a, b),
    }
}

pub(crate) fn mul(a: Expr, b: Expr) -> Expr {
    match (as_num(&a), as_num(&b)) {
        (Some(x), Some(y)) => Expr::num(x * y),
        (Some(0.0), _) | (_, Some(0.0)) => Expr::num(0.0),
        (Some(1.0), _) => b,
        (_, Some(1.0)) => a,
        _ => bin(BinOp::Mul, a, b),
    }
}

pub(crate) fn div(a: Expr, b: Expr) -> Expr {
    match (as_num(&a), as_num(&b)) {
        (Some(0.0), _) => Expr::num(0.0),
        (_, Some(1.0)) => a,
        _ => bin(BinOp::Div, a, b),
    }
}

pub(crate) fn pow(a: Expr, b: Expr) -> Expr {
    match as_num(&b) {
        Some(1.0) => a,
        Some(0.0) => Expr::num(1.0),
        _ => bin(BinOp::Pow, a, b),
    }
}

pub(crate) fn call(f: Func, args: Vec<Expr>) -> Expr {
    Expr::new(ExprKind::Call(f, args), Span::default())
}

impl fmt::Display for Expr {
    /// Prints with the fewest parentheses that keep the meaning.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        fn prec(e: &Expr) -> u8 {
            match &e.kind {
                ExprKind::Bin(op, ..) => op.precedence(),
                ExprKind::Neg(_) => 3,
                ExprKind::Num(v) if *v < 0.0 => 3,
                _ => 5,
            }
        }
        fn wrap(e: &Expr, min: u8, f: &mut fmt::Formatter<'_>) -> fmt::Result {
            if prec(e) < min {
                write!(f, "({e})")
            } else {
                write!(f, "{e}")
            }
        }
        match &self.kind {
            ExprKind::Num(v) => write!(f, "{v}"),
            ExprKind::Var(n) => write!(f, "{n}"),
            ExprKind::Neg(a) => {
                write!(f, "-")?;
                wrap(a, 3, f)
            }
            ExprKind::Bin(op, a, b) => {
                let p = op.precedence();
                // Left-associative ops need parentheses on the right at equal precedence
                // (a - (b - c)); `^` is right-associative, so on the left instead.
                let (lmin, rmin) = match op {
                    BinOp::Pow => (p + 1, p - 1),
                    BinOp::Add | BinOp::Mul => (p, p),
                    BinOp::Sub | BinOp::Div => (p, p + 1),
                };
                wrap(a, lmin, f)?;
                match op {
                    BinOp::Add | BinOp::Sub => write!(f, " {} ", op.symbol())?,
                    _ => write!(f, "{}", op.symbol())?,
                }
                wrap(b, rmin, f)
            }
            ExprKind::Call(func, args) => {
                write!(f, "{}(", func.name())?;
                for (i, a) in args.iter().enumerate() {
                    if i > 0 {
                        write!(f, ", ")?;
                    }
                    write!(f, "{a}")?;
                }
                write!(f, ")")
            }
        }
    }
}

#[derive(Debug, Clone, PartialEq)]
enum Tok {
    Num(f64),
    Name(String),
    Op(BinOp),
    LParen,
    RParen,
    Comma,
}

impl Tok {
    fn describe(&self) -> String {
        match self {
            Tok::Num(v) => format!("the number {v}"),
            Tok::Name(n) => format!("'{n}'"),
            Tok::Op(op) => format!("'{}'", op.symbol()),
            Tok::LParen => "'('".into(),
            Tok::RParen => "')'".into(),
            Tok::Comma => "','".into(),
        }
    }
}

/// `accelerations`: a name may end in two primes (`x''`).
fn lex(text: &str, accelerations: bool) -> Result<Vec<(Tok, Span)>, SyntaxError> {
    let b = text.as_bytes();
    let mut out = Vec::new();
    let mut i = 0;
    while i < b.len() {
        let c = b[i];
        let start = i;
        if c.is_ascii_whitespace() {
            i += 1;
            continue;
        }
        let tok = match c {
            b'0'..=b'9' | b'.' => {
                while i < b.len() && (b[i].is_ascii_digit() || b[i] == b'.') {
                    i += 1;
                }
                // An exponent only when digits follow: `2e` is 2 then the name e.
                if i < b.len() && (b[i] == b'e' || b[i] == b'E') {
                    let mut j = i + 1;
                    if j < b.len() && (b[j] == b'+' || b[j] == b'-') {
                        j += 1;
                    }
                    if j < b.len() && b[j].is_ascii_digit() {
                        while j < b.len() && b[j].is_ascii_digit() {
                            j += 1;
                        }
                        i = j;
                    }
                }
                let s = &text[start..i];
                match s.parse::<f64>() {
                    Ok(v) if v.is_finite() => Tok::Num(v),
                    _ => {
                        return Err(SyntaxError {
                            span: Span::new(start, i),
                            message: format!(
                                "'{s}' is not a number (expected digits with at most one '.', like 0.25 or 1.5e-3)"
                            ),
                        });
                    }
                }
            }
            b'a'..=b'z' | b'A'..=b'Z' | b'_' => {
                while i < b.len() && (b[i].is_ascii_alphanumeric() || b[i] == b'_') {
                    i += 1;
                }
                let name_end = i;
                while accelerations && i < b.len() && b[i] == b'\'' {
                    i += 1;
                }
                let name = &text[start..name_end];
                match i - name_end {
                    0 | 2 => {}
                    1 => {
                        return Err(SyntaxError {
                            span: Span::new(start, i),
                            message: format!(
                                "{name}' in an equation in the accelerations: only second derivatives ({name}'') may appear there; the rate of {name} is {name}dot, or give {name}' an equation of its own"
                            ),
                        });
                    }
                    _ => {
                        return Err(SyntaxError {
                            span: Span::new(start, i),
                            message: format!(
                                "{}: third and higher derivatives cannot appear; introduce the lower ones as states",
                                &text[start..i]
                            ),
                        });
                    }
                }
                Tok::Name(text[start..i].to_string())
            }
            b'+' | b'-' | b'/' | b'^' => {
                i += 1;
                Tok::Op(match c {
                    b'+' => BinOp::Add,
                    b'-' => BinOp::Sub,
                    b'/' => BinOp::Div,
                    _ => BinOp::Pow,
                })
            }
            b'*' => {
                i += 1;
                if b.get(i) == Some(&b'*') {
                    i += 1;
                    Tok::Op(BinOp::Pow)
                } else {
                    Tok::Op(BinOp::Mul)
                }
            }
            b'(' => {
                i += 1;
                Tok::LParen
            }
            b')' => {
                i += 1;
                Tok::RParen
            }
            b',' => {
                i += 1;
                Tok::Comma
            }
            _ => {
                let ch = text[start..].chars().next().unwrap_or('?');
                let hint = match ch {
                    '[' | '{' => " (use round brackets for grouping)",
                    '\'' => " (a derivative R'' belongs on the left of an equation)",
                    '=' => " (an expression has no '='; equations are written \"R''\" = \"...\")",
                    '·' | '×' => " (write * for a product)",
                    '−' => " (that is a typographic minus; type -)",
                    _ => "",
                };
                return Err(SyntaxError {
                    span: Span::new(start, start + ch.len_utf8()),
                    message: format!(
                        "unexpected character '{ch}'{hint}; expected a number, a name, an operator (+ - * / ^) or a bracket"
                    ),
                });
            }
        };
        out.push((tok, Span::new(start, i)));
    }
    Ok(out)
}

struct Parser {
    tokens: Vec<(Tok, Span)>,
    pos: usize,
    len: usize,
    /// Depth of the tree last returned (1 for a leaf).
    depth: usize,
    /// How many parse functions are active (parentheses, signs, powers and calls
    /// recurse).
    nesting: usize,
}

/// The deepest expression tree (and parser recursion) accepted. Every pass over an
/// expression (differentiation, compiling, printing, dropping it) recurses once per
/// level: a limit keeps a hostile or generated expression from overflowing the stack,
/// far above what anyone writes (a sum of 200 terms is 200 deep).
pub const MAX_DEPTH: usize = 400;

impl Parser {
    fn peek(&self) -> Option<&(Tok, Span)> {
        self.tokens.get(self.pos)
    }

    fn next(&mut self) -> Option<(Tok, Span)> {
        let t = self.tokens.get(self.pos).cloned();
        self.pos += 1;
        t
    }

    fn end_span(&self) -> Span {
        Span::new(self.len, self.len)
    }

    /// The error for a token that follows a complete operand but is no operator.
    fn after_operand(&self, (tok, span): &(Tok, Span)) -> SyntaxError {
        let message = match tok {
            Tok::Num(_) | Tok::Name(_) | Tok::LParen => format!(
                "expected an operator (+ - * / ^) before {}; write 2*x for a product",
                tok.describe()
            ),
            Tok::RParen => "unmatched ')': no '(' opens it".into(),
            _ => format!(
                "unexpected {}; expected an operator or the end",
                tok.describe()
            ),
        };
        SyntaxError {
            span: *span,
            message,
        }
    }

    /// Refuses a tree or a recursion deeper than [`MAX_DEPTH`], at `span`.
    fn limit(&self, depth: usize, span: Span) -> Result<(), SyntaxError> {
        // Each level of parentheses is two nested parse calls (expression, sign).
        if depth > MAX_DEPTH || self.nesting > 2 * MAX_DEPTH + 8 {
            return Err(SyntaxError {
                span,
                message: format!(
                    "the expression is nested too deeply (more than {MAX_DEPTH} levels of operations or parentheses); split it into outputs"
                ),
            });
        }
        Ok(())
    }

    /// Runs a parse function one recursion level deeper.
    fn nested(
        &mut self,
        f: impl FnOnce(&mut Self) -> Result<Expr, SyntaxError>,
    ) -> Result<Expr, SyntaxError> {
        self.nesting += 1;
        let at = self.peek().map_or(self.end_span(), |t| t.1);
        self.limit(0, at)?;
        let r = f(self);
        self.nesting -= 1;
        r
    }

    fn expr(&mut self) -> Result<Expr, SyntaxError> {
        self.nested(|p| {
            let mut lhs = p.term()?;
            let mut depth = p.depth;
            while let Some((Tok::Op(op @ (BinOp::Add | BinOp::Sub)), _)) = p.peek() {
                let op = *op;
                p.pos += 1;
                let rhs = p.term()?;
                let span = lhs.span.to(rhs.span);
                depth = depth.max(p.depth) + 1;
                p.limit(depth, span)?;
                lhs = Expr::new(ExprKind::Bin(op, Box::new(lhs), Box::new(rhs)), span);
            }
            p.depth = depth;
            Ok(lhs)
        })
    }

    fn term(&mut self) -> Result<Expr, SyntaxError> {
        let mut lhs = self.unary()?;
        let mut depth = self.depth;
        while let Some((Tok::Op(op @ (BinOp::Mul | BinOp::Div)), _)) = self.peek() {
            let op = *op;
            self.pos += 1;
            let rhs = self.unary()?;
            let span = lhs.span.to(rhs.span);
            depth = depth.max(self.depth) + 1;
            self.limit(depth, span)?;
            lhs = Expr::new(ExprKind::Bin(op, Box::new(lhs), Box::new(rhs)), span);
        }
        self.depth = depth;
        Ok(lhs)
    }

    fn unary(&mut self) -> Result<Expr, SyntaxError> {
        self.nested(|p| match p.peek() {
            Some((Tok::Op(BinOp::Sub), span)) => {
                let start = *span;
                p.pos += 1;
                let a = p.unary()?;
                let span = start.to(a.span);
                p.depth += 1;
                p.limit(p.depth, span)?;
                Ok(Expr::new(ExprKind::Neg(Box::new(a)), span))
            }
            Some((Tok::Op(BinOp::Add), _)) => {
                p.pos += 1;
                p.unary()
            }
            _ => p.power(),
        })
    }

    fn power(&mut self) -> Result<Expr, SyntaxError> {
        let base = self.primary()?;
        let base_depth = self.depth;
        if let Some((Tok::Op(BinOp::Pow), _)) = self.peek() {
            self.pos += 1;
            let exponent = self.unary()?;
            let span = base.span.to(exponent.span);
            self.depth = base_depth.max(self.depth) + 1;
            self.limit(self.depth, span)?;
            return Ok(Expr::new(
                ExprKind::Bin(BinOp::Pow, Box::new(base), Box::new(exponent)),
                span,
            ));
        }
        Ok(base)
    }

    fn primary(&mut self) -> Result<Expr, SyntaxError> {
        let Some((tok, span)) = self.next() else {
            return Err(SyntaxError {
                span: self.end_span(),
                message: "unexpected end; expected a number, a name or '('".into(),
            });
        };
        match tok {
            Tok::Num(v) => {
                self.depth = 1;
                Ok(Expr::new(ExprKind::Num(v), span))
            }
            Tok::Name(name) => {
                if let Some((Tok::LParen, _)) = self.peek() {
                    self.pos += 1;
                    self.call(name, span)
                } else {
                    self.depth = 1;
                    Ok(Expr::new(ExprKind::Var(name), span))
                }
            }
            Tok::LParen => {
                let inner = self.expr()?;
                match self.next() {
                    Some((Tok::RParen, close)) => Ok(Expr::new(inner.kind, span.to(close))),
                    Some(other @ (Tok::Num(_) | Tok::Name(_) | Tok::LParen, _)) => {
                        Err(self.after_operand(&other))
                    }
                    Some(other) => Err(SyntaxError {
                        span: other.1,
                        message: format!(
                            "expected ')' to close the '(', found {}",
                            other.0.describe()
                        ),
                    }),
                    None => Err(SyntaxError {
                        span: self.end_span(),
                        message: "unexpected end; expected ')' to close the '('".into(),
                    }),
                }
            }
            other => Err(SyntaxError {
                span,
                message: format!(
                    "unexpected {}; expected a number, a name or '('",
                    other.describe()
                ),
            }),
        }
    }

    fn call(&mut self, name: String, name_span: Span) -> Result<Expr, SyntaxError> {
        let Some(&(_, func, arity)) = FUNCTIONS.iter().find(|(n, _, _)| *n == name) else {
            let names: Vec<&str> = FUNCTIONS.iter().map(|(n, _, _)| *n).collect();
            let hint = match name.as_str() {
                "log" => "use ln for the natural logarithm or log10 for base 10; ".to_string(),
                "pow" => "write a^b for powers; ".to_string(),
                _ => dynlab_activities::param::closest(&name, &names)
                    .map(|c| format!("did you mean {c}? "))
                    .unwrap_or_default(),
            };
            return Err(SyntaxError {
                span: name_span,
                message: format!(
                    "unknown function '{name}'; {hint}the functions are {}",
                    names.join(", ")
                ),
            });
        };
        let mut args = vec![self.expr()?];
        let mut depth = self.depth;
        loop {
            match self.next() {
                Some((Tok::Comma, _)) => {
                    args.push(self.expr()?);
                    depth = depth.max(self.depth);
                }
                Some((Tok::RParen, close)) => {
                    if args.len() != arity {
                        return Err(SyntaxError {
                            span: name_span.to(close),
                            message: format!(
                                "{name} takes {arity} argument{}, got {}",
                                if arity == 1 { "" } else { "s" },
                                args.len()
                            ),
                        });
                    }
                    self.depth = depth + 1;
                    self.limit(self.depth, name_span.to(close))?;
                    return Ok(Expr::new(ExprKind::Call(func, args), name_span.to(close)));
                }
                Some((tok, span)) => {
                    return Err(SyntaxError {
                        span,
                        message: format!(
                            "expected ',' or ')' in the arguments of {name}, found {}",
                            tok.describe()
                        ),
                    });
                }
                None => {
                    return Err(SyntaxError {
                        span: self.end_span(),
                        message: format!(
                            "unexpected end; expected ')' to close the arguments of {name}"
                        ),
                    });
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn precedence_and_printing_round_trip() {
        for (text, printed) in [
            ("a - (b - c)", "a - (b - c)"),
            ("a - b - c", "a - b - c"),
            ("-x^2", "-x^2"),
            ("(-x)^2", "(-x)^2"),
            ("2^3^2", "2^3^2"),
            ("(2^3)^2", "(2^3)^2"),
            ("a/(b*c)", "a/(b*c)"),
            ("a**2", "a^2"),
            ("atan2(y, x)", "atan2(y, x)"),
        ] {
            let e = Expr::parse(text).unwrap();
            assert_eq!(e.to_string(), printed, "{text}");
            // Printing then parsing gives the same tree (spans aside).
            let again = Expr::parse(&e.to_string()).unwrap();
            assert_eq!(again.to_string(), printed);
        }
    }

    #[test]
    fn errors_point_at_the_offending_text() {
        let e = Expr::parse("2 x").unwrap_err();
        assert_eq!(e.span, Span::new(2, 3));
        assert!(e.message.contains("expected an operator"), "{}", e.message);
        let e = Expr::parse("sin(x").unwrap_err();
        assert_eq!(e.span, Span::new(5, 5));
        assert!(e.message.contains("expected ')'"));
        let e = Expr::parse("sine(x)").unwrap_err();
        assert!(e.message.contains("did you mean sin?"), "{}", e.message);
        let e = Expr::parse("a + * b").unwrap_err();
        assert_eq!(e.span, Span::new(4, 5));
        let e = Expr::parse("atan2(y)").unwrap_err();
        assert!(e.message.contains("takes 2 arguments"));
        let e = Expr::parse("1.2.3").unwrap_err();
        assert!(e.message.contains("not a number"));
    }

    #[test]
    fn derivatives_match_finite_differences() {
        // Independent check: central differences of the evaluated expression.
        let eval = |e: &Expr, x: f64| crate::compile::eval_once(e, &|n| (n == "x").then_some(x));
        for text in [
            "x^3 - 2*x",
            "sin(x)*cos(2*x)",
            "exp(-x)/x",
            "sqrt(1 + x^2)",
            "atan2(x, 2)",
            "ln(x) + log10(x)",
            "x^x",
            "tan(x) + tanh(x) + asin(x/3) + acos(x/3) + atan(x)",
            "sinh(x) * cosh(x)",
            "abs(x - 1) + max(x, 1) + min(x, 2)",
        ] {
            let e = Expr::parse(text).unwrap();
            let d = e.derivative("x");
            for x in [0.3, 0.7, 1.3] {
                let h = 1e-6;
                let fd = (eval(&e, x + h).unwrap() - eval(&e, x - h).unwrap()) / (2.0 * h);
                let exact = eval(&d, x).unwrap();
                assert!(
                    (fd - exact).abs() <= 1e-6 * (1.0 + exact.abs()),
                    "{text} at {x}: {exact} vs {fd} ({d})"
                );
            }
        }
    }
}
