//! Expressions compiled to a flat register program.
//!
//! A typed model's right-hand side is evaluated millions of times, so it is compiled once
//! per run (parameters are constants for a run and are folded in) into a list of
//! three-address instructions over one array of `f64` registers:
//!
//! ```text
//! registers: [ t | y0 … y(n−1) | constants | temporaries ]
//! R'' = R*thetadot^2 + g*sin(theta) - k/m*(R - L0)   →   r9  = r4*r4      (thetadot²)
//!                                                         r10 = r1*r9
//!                                                         r11 = sin r2
//!                                                         r12 = r5*r11     (r5 = g)
//!                                                         …
//! ```
//!
//! Evaluation is one pass over the instructions: no name lookups, no tree walk, no
//! allocation (the registers live in a buffer the caller keeps). Identical subexpressions
//! are computed once (hash-consing at compile time), so outputs inlined into several
//! equations cost nothing extra. When a value stops being finite, [`Program::diagnose`]
//! replays the instructions with checks and names the operation and the source text at
//! fault (a division by zero, the square root of a negative number).

use crate::expr::{BinOp, Expr, ExprKind, Func, Span};
use std::collections::HashMap;

/// What a name means when a program is compiled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Leaf {
    /// A constant for this run (a parameter).
    Const(f64),
    /// An input: 0 is t, 1 + i is state component i.
    Input(usize),
}

/// One instruction: destination register first.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Op {
    Add(u32, u32, u32),
    Sub(u32, u32, u32),
    Mul(u32, u32, u32),
    Div(u32, u32, u32),
    Pow(u32, u32, u32),
    Powi(u32, u32, i32),
    Neg(u32, u32),
    Sin(u32, u32),
    Cos(u32, u32),
    Sqrt(u32, u32),
    F1(Func, u32, u32),
    F2(Func, u32, u32, u32),
}

impl Op {
    fn dest(self) -> u32 {
        match self {
            Op::Add(d, ..)
            | Op::Sub(d, ..)
            | Op::Mul(d, ..)
            | Op::Div(d, ..)
            | Op::Pow(d, ..)
            | Op::Powi(d, ..)
            | Op::Neg(d, _)
            | Op::Sin(d, _)
            | Op::Cos(d, _)
            | Op::Sqrt(d, _)
            | Op::F1(_, d, _)
            | Op::F2(_, d, ..) => d,
        }
    }

    fn inputs(self) -> Vec<u32> {
        match self {
            Op::Add(_, a, b)
            | Op::Sub(_, a, b)
            | Op::Mul(_, a, b)
            | Op::Div(_, a, b)
            | Op::Pow(_, a, b)
            | Op::F2(_, _, a, b) => vec![a, b],
            Op::Powi(_, a, _)
            | Op::Neg(_, a)
            | Op::Sin(_, a)
            | Op::Cos(_, a)
            | Op::Sqrt(_, a)
            | Op::F1(_, _, a) => vec![a],
        }
    }

    #[inline(always)]
    fn exec(self, r: &mut [f64]) {
        match self {
            Op::Add(d, a, b) => r[d as usize] = r[a as usize] + r[b as usize],
            Op::Sub(d, a, b) => r[d as usize] = r[a as usize] - r[b as usize],
            Op::Mul(d, a, b) => r[d as usize] = r[a as usize] * r[b as usize],
            Op::Div(d, a, b) => r[d as usize] = r[a as usize] / r[b as usize],
            Op::Pow(d, a, b) => r[d as usize] = r[a as usize].powf(r[b as usize]),
            Op::Powi(d, a, n) => r[d as usize] = r[a as usize].powi(n),
            Op::Neg(d, a) => r[d as usize] = -r[a as usize],
            Op::Sin(d, a) => r[d as usize] = r[a as usize].sin(),
            Op::Cos(d, a) => r[d as usize] = r[a as usize].cos(),
            Op::Sqrt(d, a) => r[d as usize] = r[a as usize].sqrt(),
            Op::F1(f, d, a) => r[d as usize] = f.apply(r[a as usize], 0.0),
            Op::F2(f, d, a, b) => r[d as usize] = f.apply(r[a as usize], r[b as usize]),
        }
    }
}

/// Where an instruction came from: which output of the program, which source text.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Origin {
    output: usize,
    span: Span,
}

/// A compiled set of expressions (a model's right-hand side, its outputs, its event
/// functions) of the inputs `t, y`.
#[derive(Debug, Clone)]
pub struct Program {
    ops: Vec<Op>,
    origins: Vec<Origin>,
    n_inputs: usize,
    consts: Vec<f64>,
    n_regs: usize,
    outputs: Vec<u32>,
}

/// Why a value is not finite: the operation, where it is in its source text.
#[derive(Debug, Clone, PartialEq)]
pub struct Fault {
    /// Which output of the program (equation, output or event, in compile order).
    pub output: usize,
    /// The source text of the operation at fault (a span of that output's expression).
    pub span: Span,
    /// What went wrong, in words ("division by zero").
    pub what: String,
}

/// The value of a node during compilation.
#[derive(Debug, Clone, Copy, PartialEq)]
enum Val {
    Const(f64),
    Reg(u32),
}

struct Compiler<'a> {
    leaf: &'a dyn Fn(&str) -> Option<Leaf>,
    ops: Vec<Op>,
    origins: Vec<Origin>,
    n_inputs: usize,
    consts: Vec<f64>,
    const_regs: HashMap<u64, u32>,
    /// Hash-consing: an instruction already emitted with these operands.
    seen: HashMap<(u8, u32, u32, i64), u32>,
    /// Temporaries are numbered after the constants, which are known only at the end;
    /// they are renumbered then.
    n_temps: u32,
    output: usize,
}

/// Register numbers during compilation: inputs and constants are final, temporaries get
/// `TEMP + k` and are moved after the constants at the end.
const TEMP: u32 = 1 << 30;

impl Compiler<'_> {
    fn reg(&mut self, v: Val) -> u32 {
        match v {
            Val::Reg(r) => r,
            Val::Const(c) => {
                if let Some(&r) = self.const_regs.get(&c.to_bits()) {
                    return r;
                }
                let r = (self.n_inputs + self.consts.len()) as u32;
                self.consts.push(c);
                self.const_regs.insert(c.to_bits(), r);
                r
            }
        }
    }

    fn emit(&mut self, key: (u8, u32, u32, i64), span: Span, make: impl FnOnce(u32) -> Op) -> Val {
        if let Some(&r) = self.seen.get(&key) {
            return Val::Reg(r);
        }
        let d = TEMP + self.n_temps;
        self.n_temps += 1;
        self.ops.push(make(d));
        self.origins.push(Origin {
            output: self.output,
            span,
        });
        self.seen.insert(key, d);
        Val::Reg(d)
    }

    fn value(&mut self, e: &Expr) -> Result<Val, String> {
        Ok(match &e.kind {
            ExprKind::Num(v) => Val::Const(*v),
            ExprKind::Var(name) => match (self.leaf)(name) {
                Some(Leaf::Const(c)) => Val::Const(c),
                Some(Leaf::Input(i)) => Val::Reg(i as u32),
                None if name == "pi" => Val::Const(std::f64::consts::PI),
                None => return Err(name.clone()),
            },
            ExprKind::Neg(a) => match self.value(a)? {
                Val::Const(c) => Val::Const(-c),
                Val::Reg(r) => self.emit((0, r, 0, 0), e.span, |d| Op::Neg(d, r)),
            },
            ExprKind::Bin(op, a, b) => {
                let (va, vb) = (self.value(a)?, self.value(b)?);
                self.binary(*op, va, vb, e.span)
            }
            ExprKind::Call(f, args) => {
                let va = self.value(&args[0])?;
                let vb = match args.get(1) {
                    Some(b) => self.value(b)?,
                    None => Val::Const(0.0),
                };
                if let (Val::Const(x), Val::Const(y)) = (va, vb) {
                    let v = f.apply(x, y);
                    // A non-finite constant is left to run time, where the diagnosis
                    // points at it.
                    if v.is_finite() {
                        return Ok(Val::Const(v));
                    }
                }
                let (ra, rb) = (self.reg(va), self.reg(vb));
                let tag = 20 + *f as u8;
                match (f, f.arity()) {
                    (Func::Sin, _) => self.emit((tag, ra, 0, 0), e.span, |d| Op::Sin(d, ra)),
                    (Func::Cos, _) => self.emit((tag, ra, 0, 0), e.span, |d| Op::Cos(d, ra)),
                    (Func::Sqrt, _) => self.emit((tag, ra, 0, 0), e.span, |d| Op::Sqrt(d, ra)),
                    (_, 1) => self.emit((tag, ra, 0, 0), e.span, |d| Op::F1(*f, d, ra)),
                    _ => self.emit((tag, ra, rb, 0), e.span, |d| Op::F2(*f, d, ra, rb)),
                }
            }
        })
    }

    fn binary(&mut self, op: BinOp, va: Val, vb: Val, span: Span) -> Val {
        let apply = |x: f64, y: f64| match op {
            BinOp::Add => x + y,
            BinOp::Sub => x - y,
            BinOp::Mul => x * y,
            BinOp::Div => x / y,
            BinOp::Pow => x.powf(y),
        };
        if let (Val::Const(x), Val::Const(y)) = (va, vb) {
            let v = apply(x, y);
            if v.is_finite() {
                return Val::Const(v);
            }
        }
        // Small whole powers are multiplications (x^2 is x*x, exactly as a student's
        // spreadsheet computes it, and ~20× faster than powf).
        if op == BinOp::Pow
            && let Val::Const(n) = vb
            && n.fract() == 0.0
            && n.abs() <= 16.0
        {
            let ra = self.reg(va);
            let n = n as i32;
            return if n == 2 {
                self.emit((3, ra, ra, 0), span, |d| Op::Mul(d, ra, ra))
            } else {
                self.emit((6, ra, 0, i64::from(n)), span, |d| Op::Powi(d, ra, n))
            };
        }
        let (ra, rb) = (self.reg(va), self.reg(vb));
        // Commutative operations are keyed with sorted operands, so b*a reuses a*b.
        let (ka, kb) = match op {
            BinOp::Add | BinOp::Mul => (ra.min(rb), ra.max(rb)),
            _ => (ra, rb),
        };
        let tag = 1 + op as u8 + 10;
        self.emit((tag, ka, kb, 0), span, |d| match op {
            BinOp::Add => Op::Add(d, ra, rb),
            BinOp::Sub => Op::Sub(d, ra, rb),
            BinOp::Mul => Op::Mul(d, ra, rb),
            BinOp::Div => Op::Div(d, ra, rb),
            BinOp::Pow => Op::Pow(d, ra, rb),
        })
    }
}

impl Program {
    /// Compiles `exprs` as functions of `t` and `n_states` state components; `leaf` says
    /// what each name is (`pi` needs no entry). Fails with the first unknown name (the
    /// model checks names with suggestions before it compiles, so this is a safeguard).
    pub fn compile(
        exprs: &[&Expr],
        n_states: usize,
        leaf: &dyn Fn(&str) -> Option<Leaf>,
    ) -> Result<Program, String> {
        let n_inputs = 1 + n_states;
        let mut c = Compiler {
            leaf,
            ops: Vec::new(),
            origins: Vec::new(),
            n_inputs,
            consts: Vec::new(),
            const_regs: HashMap::new(),
            seen: HashMap::new(),
            n_temps: 0,
            output: 0,
        };
        let mut outputs = Vec::with_capacity(exprs.len());
        for (k, e) in exprs.iter().enumerate() {
            c.output = k;
            let v = c
                .value(e)
                .map_err(|name| format!("unknown name '{name}'"))?;
            outputs.push(c.reg(v));
        }
        let first_temp = (n_inputs + c.consts.len()) as u32;
        let fix = |r: u32| if r >= TEMP { r - TEMP + first_temp } else { r };
        let ops = c
            .ops
            .iter()
            .map(|op| match *op {
                Op::Add(d, a, b) => Op::Add(fix(d), fix(a), fix(b)),
                Op::Sub(d, a, b) => Op::Sub(fix(d), fix(a), fix(b)),
                Op::Mul(d, a, b) => Op::Mul(fix(d), fix(a), fix(b)),
                Op::Div(d, a, b) => Op::Div(fix(d), fix(a), fix(b)),
                Op::Pow(d, a, b) => Op::Pow(fix(d), fix(a), fix(b)),
                Op::Powi(d, a, n) => Op::Powi(fix(d), fix(a), n),
                Op::Neg(d, a) => Op::Neg(fix(d), fix(a)),
                Op::Sin(d, a) => Op::Sin(fix(d), fix(a)),
                Op::Cos(d, a) => Op::Cos(fix(d), fix(a)),
                Op::Sqrt(d, a) => Op::Sqrt(fix(d), fix(a)),
                Op::F1(f, d, a) => Op::F1(f, fix(d), fix(a)),
                Op::F2(f, d, a, b) => Op::F2(f, fix(d), fix(a), fix(b)),
            })
            .collect();
        Ok(Program {
            ops,
            origins: c.origins,
            n_inputs,
            n_regs: first_temp as usize + c.n_temps as usize,
            consts: c.consts,
            outputs: outputs.into_iter().map(fix).collect(),
        })
    }

    /// Number of expressions computed.
    pub fn n_outputs(&self) -> usize {
        self.outputs.len()
    }

    /// Number of instructions (after constant folding and sharing).
    pub fn n_ops(&self) -> usize {
        self.ops.len()
    }

    /// A register buffer for [`Program::eval`], constants loaded.
    pub fn registers(&self) -> Vec<f64> {
        let mut r = vec![0.0; self.n_regs];
        r[self.n_inputs..self.n_inputs + self.consts.len()].copy_from_slice(&self.consts);
        r
    }

    /// Evaluates every expression at `(t, y)` into `out`, using `regs` (from
    /// [`Program::registers`]) as working space.
    #[inline]
    pub fn eval(&self, t: f64, y: &[f64], regs: &mut [f64], out: &mut [f64]) {
        regs[0] = t;
        regs[1..self.n_inputs].copy_from_slice(y);
        for op in &self.ops {
            op.exec(regs);
        }
        for (o, &r) in out.iter_mut().zip(&self.outputs) {
            *o = regs[r as usize];
        }
    }

    /// Replays the program at `(t, y)` with checks and returns the first operation whose
    /// result is not finite although its operands are (None when everything is finite
    /// or an input already was not).
    pub fn diagnose(&self, t: f64, y: &[f64]) -> Option<Fault> {
        let mut r = self.registers();
        r[0] = t;
        r[1..self.n_inputs].copy_from_slice(y);
        for (op, origin) in self.ops.iter().zip(&self.origins) {
            op.exec(&mut r);
            let v = r[op.dest() as usize];
            let args: Vec<f64> = op.inputs().iter().map(|&i| r[i as usize]).collect();
            if v.is_finite() || args.iter().any(|a| !a.is_finite()) {
                continue;
            }
            let a = args[0];
            let what = match *op {
                Op::Div(..) if args[1] == 0.0 => format!("division by zero ({a} / 0)"),
                Op::Sqrt(..) => format!("square root of a negative number, sqrt({a})"),
                Op::F1(Func::Ln | Func::Log10, ..) => {
                    format!("logarithm of a number that is not positive ({a})")
                }
                Op::F1(f @ (Func::Asin | Func::Acos), ..) => {
                    format!("{}({a}): the argument is outside [-1, 1]", f.name())
                }
                Op::Pow(..) | Op::Powi(..) if a == 0.0 => {
                    "zero raised to a negative power".to_string()
                }
                Op::Pow(..) => format!("{a}^{}: not a real number", args[1]),
                _ => "the value overflows (is infinite)".to_string(),
            };
            return Some(Fault {
                output: origin.output,
                span: origin.span,
                what,
            });
        }
        None
    }
}

/// Evaluates one expression directly (initial conditions, tests): `lookup` gives each
/// name's value. None when a name has no value.
pub fn eval_once(e: &Expr, lookup: &dyn Fn(&str) -> Option<f64>) -> Option<f64> {
    let leaf = |n: &str| lookup(n).map(Leaf::Const);
    let p = Program::compile(&[e], 0, &leaf).ok()?;
    let mut regs = p.registers();
    let mut out = [0.0];
    p.eval(0.0, &[], &mut regs, &mut out);
    Some(out[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn program(texts: &[&str], names: &[&str]) -> Program {
        let exprs: Vec<Expr> = texts.iter().map(|t| Expr::parse(t).unwrap()).collect();
        let refs: Vec<&Expr> = exprs.iter().collect();
        let names: Vec<String> = names.iter().map(|s| s.to_string()).collect();
        let leaf = move |n: &str| {
            if n == "t" {
                return Some(Leaf::Input(0));
            }
            names
                .iter()
                .position(|m| m == n)
                .map(|i| Leaf::Input(1 + i))
        };
        Program::compile(&refs, 2, &leaf).unwrap()
    }

    #[test]
    fn evaluates_like_rust() {
        let p = program(
            &[
                "x*y^2 - 3/(1 + x)",
                "atan2(y, x) + sign(-x) + max(x, y)^3",
                "2^-1 + t",
            ],
            &["x", "y"],
        );
        let mut regs = p.registers();
        let mut out = [0.0; 3];
        let (x, y) = (0.7_f64, -1.3_f64);
        p.eval(2.0, &[x, y], &mut regs, &mut out);
        assert_eq!(out[0], x * (y * y) - 3.0 / (1.0 + x));
        assert_eq!(out[1], y.atan2(x) - 1.0 + x.max(y).powi(3));
        assert_eq!(out[2], 2.5);
    }

    #[test]
    fn shared_subexpressions_are_computed_once() {
        let p = program(&["sin(x)*y", "y*sin(x) + 1"], &["x", "y"]);
        // sin x, sin x * y, + 1
        assert_eq!(p.n_ops(), 3);
    }

    #[test]
    fn diagnosis_names_the_operation() {
        let p = program(&["x + 1", "y/(x - 1)"], &["x", "y"]);
        let f = p.diagnose(0.0, &[1.0, 2.0]).unwrap();
        assert_eq!(f.output, 1);
        assert_eq!(f.span, Span { start: 0, end: 9 });
        assert!(f.what.contains("division by zero"));
        let p = program(&["sqrt(x - 2)"], &["x", "y"]);
        let f = p.diagnose(0.0, &[1.0, 0.0]).unwrap();
        assert!(f.what.contains("square root of a negative"), "{}", f.what);
        assert!(p.diagnose(0.0, &[3.0, 0.0]).is_none());
    }
}
