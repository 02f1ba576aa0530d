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
use dynlab_core::budget::{self, Exhausted};
use std::collections::HashMap;

/// What a name means when a program is compiled.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Leaf {
    /// A constant for this run (a parameter).
    Const(f64),
    /// An input: 0 is t, 1 + i is state component i.
    Input(usize),
    /// The acceleration of generalized coordinate i of a Lagrangian model: component i of
    /// the solution of M q̈ = f (see [`Accelerations`]).
    Accel(usize),
}

/// A Lagrangian model's equations of motion M(t, y) q̈ = f(t, y): the mass matrix (row
/// major, n × n) and the right side, as expressions of t and the state. A program that
/// uses an acceleration computes M and f and solves for q̈ by Gaussian elimination with
/// partial pivoting at every evaluation.
#[derive(Debug, Clone, Copy)]
pub struct Accelerations<'a> {
    /// M, n² entries, row major.
    pub mass: &'a [Expr],
    /// f, n entries.
    pub force: &'a [Expr],
}

/// Why a program could not be compiled.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompileError {
    /// A name with no meaning (the model checks names, with suggestions, before it
    /// compiles: this is a safeguard).
    #[error("unknown name '{0}'")]
    Unknown(String),
    /// The request's budget ran out or was cancelled while compiling.
    #[error("{0}")]
    Exhausted(Exhausted),
}

/// What the names of the expressions mean, for [`Program::compile_in`].
#[derive(Clone, Copy)]
pub struct Scope<'a> {
    /// What each name is (`pi` needs no entry).
    pub leaf: &'a dyn Fn(&str) -> Option<Leaf>,
    /// Names that stand for an expression (a model's outputs): each is compiled once,
    /// where it is first used, and its register shared by every later use. Substituting
    /// them instead would copy an output into every expression that uses it, and a chain
    /// of outputs each using the previous twice would double at every link.
    pub shared: &'a dyn Fn(&str) -> Option<&'a Expr>,
    /// The accelerations of a Lagrangian model, for names that are [`Leaf::Accel`].
    pub accelerations: Option<Accelerations<'a>>,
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
    /// d = a*b + c (two roundings, as written: not a fused multiply-add)
    MulAdd(u32, u32, u32, u32),
    /// d = c - a*b
    NegMulAdd(u32, u32, u32, u32),
    /// d = a*b - c
    MulSub(u32, u32, u32, u32),
    /// d = sin a, e = cos a in one call (what a compiler does with sin and cos of one
    /// angle, the usual case in mechanics).
    SinCos(u32, u32, u32),
    /// d = a (gathers M and f into one block for `Solve`)
    Mov(u32, u32),
    /// Solves the n × n system whose matrix (row major) and right side are the n² + n
    /// registers from the first operand on; the solution replaces the right side. A
    /// singular matrix gives NaN.
    Solve(u32, u32),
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
            | Op::F2(_, d, ..)
            | Op::MulAdd(d, ..)
            | Op::NegMulAdd(d, ..)
            | Op::MulSub(d, ..)
            | Op::SinCos(d, ..)
            | Op::Mov(d, _) => d,
            // The first unknown (the solution occupies the last n registers of the block).
            Op::Solve(b, n) => b + n * n,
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
            Op::MulAdd(_, a, b, c) | Op::NegMulAdd(_, a, b, c) | Op::MulSub(_, a, b, c) => {
                vec![a, b, c]
            }
            Op::SinCos(_, _, a) | Op::Mov(_, a) => vec![a],
            Op::Solve(b, n) => (b..b + n * n + n).collect(),
        }
    }

    /// The same instruction with every register renamed by `f`.
    fn map(self, f: impl Fn(u32) -> u32) -> Op {
        match self {
            Op::Add(d, a, b) => Op::Add(f(d), f(a), f(b)),
            Op::Sub(d, a, b) => Op::Sub(f(d), f(a), f(b)),
            Op::Mul(d, a, b) => Op::Mul(f(d), f(a), f(b)),
            Op::Div(d, a, b) => Op::Div(f(d), f(a), f(b)),
            Op::Pow(d, a, b) => Op::Pow(f(d), f(a), f(b)),
            Op::Powi(d, a, n) => Op::Powi(f(d), f(a), n),
            Op::Neg(d, a) => Op::Neg(f(d), f(a)),
            Op::Sin(d, a) => Op::Sin(f(d), f(a)),
            Op::Cos(d, a) => Op::Cos(f(d), f(a)),
            Op::Sqrt(d, a) => Op::Sqrt(f(d), f(a)),
            Op::F1(g, d, a) => Op::F1(g, f(d), f(a)),
            Op::F2(g, d, a, b) => Op::F2(g, f(d), f(a), f(b)),
            Op::MulAdd(d, a, b, c) => Op::MulAdd(f(d), f(a), f(b), f(c)),
            Op::NegMulAdd(d, a, b, c) => Op::NegMulAdd(f(d), f(a), f(b), f(c)),
            Op::MulSub(d, a, b, c) => Op::MulSub(f(d), f(a), f(b), f(c)),
            Op::SinCos(d, e, a) => Op::SinCos(f(d), f(e), f(a)),
            Op::Mov(d, a) => Op::Mov(f(d), f(a)),
            // The block's registers are consecutive temporaries and stay so.
            Op::Solve(b, n) => Op::Solve(f(b), n),
        }
    }

    /// Executes the instruction on the register file `r`.
    ///
    /// # Safety
    /// Every register the instruction names must be `< r.len()`. [`Program::compile`]
    /// numbers registers below `n_regs` and [`Program::eval`] checks the buffer's length
    /// once, so the hot loop runs without a bounds check per operand.
    #[inline(always)]
    unsafe fn exec(self, r: &mut [f64]) {
        // SAFETY: the caller guarantees every index is in bounds.
        unsafe {
            let g = |i: u32| *r.get_unchecked(i as usize);
            let v = match self {
                Op::Add(_, a, b) => g(a) + g(b),
                Op::Sub(_, a, b) => g(a) - g(b),
                Op::Mul(_, a, b) => g(a) * g(b),
                Op::Div(_, a, b) => g(a) / g(b),
                Op::Pow(_, a, b) => g(a).powf(g(b)),
                Op::Powi(_, a, n) => g(a).powi(n),
                Op::Neg(_, a) => -g(a),
                Op::Sin(_, a) => g(a).sin(),
                Op::Cos(_, a) => g(a).cos(),
                Op::Sqrt(_, a) => g(a).sqrt(),
                Op::F1(f, _, a) => f.apply(g(a), 0.0),
                Op::F2(f, _, a, b) => f.apply(g(a), g(b)),
                Op::MulAdd(_, a, b, c) => g(a) * g(b) + g(c),
                Op::NegMulAdd(_, a, b, c) => g(c) - g(a) * g(b),
                Op::MulSub(_, a, b, c) => g(a) * g(b) - g(c),
                Op::SinCos(_, e, a) => {
                    let (sin, cos) = g(a).sin_cos();
                    *r.get_unchecked_mut(e as usize) = cos;
                    sin
                }
                Op::Mov(_, a) => g(a),
                Op::Solve(b, n) => {
                    let (b, n) = (b as usize, n as usize);
                    solve_in_place(r.get_unchecked_mut(b..b + n * n + n), n);
                    return;
                }
            };
            *r.get_unchecked_mut(self.dest() as usize) = v;
        }
    }
}

/// Solves `a x = f` for the n × n matrix `a` (row major) and right side `f` stored
/// together in `block` (n² + n values) by Gaussian elimination with partial pivoting; `x`
/// replaces `f`, and the matrix is destroyed. A pivot below n·ε times the largest entry
/// means the matrix is singular (to working precision): then `x` is NaN, which the
/// diagnosis reports as a singular mass matrix.
pub(crate) fn solve_in_place(block: &mut [f64], n: usize) {
    let (a, f) = block.split_at_mut(n * n);
    let scale = a.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let tiny = scale * f64::EPSILON * 16.0 * n as f64;
    for k in 0..n {
        let p = (k..n)
            .max_by(|&i, &j| a[i * n + k].abs().total_cmp(&a[j * n + k].abs()))
            .unwrap_or(k);
        let pivot = a[p * n + k];
        // NaN pivots (a non-finite entry) count as singular too.
        if pivot.abs() <= tiny || pivot.is_nan() {
            f.fill(f64::NAN);
            return;
        }
        if p != k {
            for j in 0..n {
                a.swap(p * n + j, k * n + j);
            }
            f.swap(p, k);
        }
        for i in k + 1..n {
            let m = a[i * n + k] / pivot;
            if m != 0.0 {
                for j in k + 1..n {
                    a[i * n + j] -= m * a[k * n + j];
                }
                f[i] -= m * f[k];
            }
        }
    }
    for k in (0..n).rev() {
        let mut s = f[k];
        for j in k + 1..n {
            s -= a[k * n + j] * f[j];
        }
        f[k] = s / a[k * n + k];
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
    shared: &'a dyn Fn(&str) -> Option<&'a Expr>,
    /// The value of every shared name compiled so far.
    shared_values: HashMap<String, Val>,
    /// Nodes visited, for looking at the request's budget now and then.
    visited: usize,
    /// Whether to look at all.
    watch: bool,
    accelerations: Option<Accelerations<'a>>,
    /// Where the solved accelerations are, once a program has asked for one.
    accel_regs: Option<Vec<u32>>,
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

    fn value(&mut self, e: &Expr) -> Result<Val, CompileError> {
        self.visited += 1;
        if self.watch && self.visited.is_multiple_of(crate::limits::CHECK_EVERY) {
            budget::check().map_err(CompileError::Exhausted)?;
        }
        Ok(match &e.kind {
            ExprKind::Num(v) => Val::Const(*v),
            ExprKind::Var(name) => match (self.leaf)(name) {
                Some(Leaf::Const(c)) => Val::Const(c),
                Some(Leaf::Input(i)) => Val::Reg(i as u32),
                Some(Leaf::Accel(i)) => Val::Reg(self.acceleration(i, name)?),
                None if name == "pi" => Val::Const(std::f64::consts::PI),
                None => match self.shared_values.get(name) {
                    Some(v) => *v,
                    None => {
                        let shared = self.shared;
                        let expr =
                            shared(name).ok_or_else(|| CompileError::Unknown(name.clone()))?;
                        let v = self.value(expr)?;
                        self.shared_values.insert(name.clone(), v);
                        v
                    }
                },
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

    /// The register of acceleration `i`, emitting M, f and the solve the first time.
    fn acceleration(&mut self, i: usize, name: &str) -> Result<u32, CompileError> {
        if self.accel_regs.is_none() {
            let acc = self
                .accelerations
                .ok_or_else(|| CompileError::Unknown(name.to_string()))?;
            let n = acc.force.len();
            let mut vals = Vec::with_capacity(n * n + n);
            for e in acc.mass.iter().chain(acc.force) {
                vals.push(self.value(e)?);
            }
            let block = TEMP + self.n_temps;
            self.n_temps += (n * n + n) as u32;
            for (k, v) in vals.into_iter().enumerate() {
                let r = self.reg(v);
                self.ops.push(Op::Mov(block + k as u32, r));
                self.origins.push(Origin {
                    output: self.output,
                    span: Span::default(),
                });
            }
            self.ops.push(Op::Solve(block, n as u32));
            self.origins.push(Origin {
                output: self.output,
                span: Span::default(),
            });
            let first = block + (n * n) as u32;
            self.accel_regs = Some((0..n as u32).map(|k| first + k).collect());
        }
        self.accel_regs
            .as_ref()
            .and_then(|r| r.get(i).copied())
            .ok_or_else(|| CompileError::Unknown(name.to_string()))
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
    ) -> Result<Program, CompileError> {
        Self::compile_with(exprs, n_states, leaf, None)
    }

    /// [`Program::compile`] for a model whose names may include accelerations
    /// ([`Leaf::Accel`]) defined by `accelerations`.
    pub fn compile_with(
        exprs: &[&Expr],
        n_states: usize,
        leaf: &dyn Fn(&str) -> Option<Leaf>,
        accelerations: Option<Accelerations<'_>>,
    ) -> Result<Program, CompileError> {
        fn no_shared<'x>(_: &str) -> Option<&'x Expr> {
            None
        }
        let scope = Scope {
            leaf,
            shared: &no_shared,
            accelerations,
        };
        Self::compile_in(exprs, n_states, &scope)
    }

    /// [`Program::compile`] with the names of `scope`: shared expressions and
    /// accelerations besides the leaves. The work is one visit per node of the
    /// expressions as written (each shared one once), and the request's budget is
    /// looked at every few thousand.
    pub fn compile_in(
        exprs: &[&Expr],
        n_states: usize,
        scope: &Scope<'_>,
    ) -> Result<Program, CompileError> {
        // A request that is already over starts nothing; a long compile looks again as
        // it goes.
        budget::check().map_err(CompileError::Exhausted)?;
        Self::compile_watching(exprs, n_states, scope, true)
    }

    /// [`Program::compile_in`]; `watch`: look at the request's budget every few thousand
    /// nodes.
    fn compile_watching(
        exprs: &[&Expr],
        n_states: usize,
        scope: &Scope<'_>,
        watch: bool,
    ) -> Result<Program, CompileError> {
        let n_inputs = 1 + n_states;
        let mut c = Compiler {
            leaf: scope.leaf,
            shared: scope.shared,
            shared_values: HashMap::new(),
            visited: 0,
            watch,
            accelerations: scope.accelerations,
            accel_regs: None,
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
            let v = c.value(e)?;
            outputs.push(c.reg(v));
        }
        let first_temp = (n_inputs + c.consts.len()) as u32;
        let fix = |r: u32| if r >= TEMP { r - TEMP + first_temp } else { r };
        let ops: Vec<Op> = c.ops.iter().map(|op| op.map(fix)).collect();
        let outputs: Vec<u32> = outputs.into_iter().map(fix).collect();
        let (ops, origins) = fuse(ops, c.origins, &outputs);
        let (ops, origins) = pair_sin_cos(ops, origins);
        let n_regs = first_temp as usize + c.n_temps as usize;
        debug_assert!(ops.iter().all(|op| {
            op.inputs()
                .iter()
                .chain([&op.dest()])
                .all(|&r| (r as usize) < n_regs)
        }));
        Ok(Program {
            ops,
            origins,
            n_inputs,
            n_regs,
            consts: c.consts,
            outputs,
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
        assert!(regs.len() >= self.n_regs, "register buffer too small");
        regs[0] = t;
        // An element loop, not copy_from_slice: for a handful of states a call to
        // memcpy costs more than the copy.
        for (r, v) in regs[1..self.n_inputs].iter_mut().zip(y) {
            *r = *v;
        }
        for op in &self.ops {
            // SAFETY: every register of every instruction is < n_regs <= regs.len().
            unsafe { op.exec(regs) };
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
            let args: Vec<f64> = op.inputs().iter().map(|&i| r[i as usize]).collect();
            // SAFETY: as in `eval`; `r` has n_regs registers.
            unsafe { op.exec(&mut r) };
            if let Op::Solve(b, n) = *op {
                let x = &r[(b + n * n) as usize..(b + n * n + n) as usize];
                if x.iter().any(|v| !v.is_finite()) && args.iter().all(|a| a.is_finite()) {
                    return Some(Fault {
                        output: origin.output,
                        span: origin.span,
                        what: "the mass matrix (∂²L/∂q̇∂q̇, or the coefficients of the accelerations in implicit equations; with constraints, together with their gradients) is singular here, so the accelerations are not determined".into(),
                    });
                }
                continue;
            }
            let v = r[op.dest() as usize];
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

/// Fuses a product used only once into the addition or subtraction that uses it
/// (`a*b + c` as one instruction): fewer dispatches, the same two roundings.
fn fuse(ops: Vec<Op>, origins: Vec<Origin>, outputs: &[u32]) -> (Vec<Op>, Vec<Origin>) {
    let mut uses: HashMap<u32, usize> = HashMap::new();
    for op in &ops {
        for r in op.inputs() {
            *uses.entry(r).or_default() += 1;
        }
    }
    for &r in outputs {
        *uses.entry(r).or_default() += 1;
    }
    let product: HashMap<u32, (u32, u32)> = ops
        .iter()
        .filter_map(|op| match *op {
            Op::Mul(d, a, b) if uses.get(&d) == Some(&1) => Some((d, (a, b))),
            _ => None,
        })
        .collect();
    let mut fused_away = std::collections::HashSet::new();
    let mut out: Vec<Op> = ops
        .iter()
        .map(|op| match *op {
            Op::Add(d, x, y) => match (product.get(&y), product.get(&x)) {
                (Some(&(a, b)), _) => {
                    fused_away.insert(y);
                    Op::MulAdd(d, a, b, x)
                }
                (None, Some(&(a, b))) => {
                    fused_away.insert(x);
                    Op::MulAdd(d, a, b, y)
                }
                _ => *op,
            },
            Op::Sub(d, x, y) => match (product.get(&y), product.get(&x)) {
                (Some(&(a, b)), _) => {
                    fused_away.insert(y);
                    Op::NegMulAdd(d, a, b, x)
                }
                (None, Some(&(a, b))) => {
                    fused_away.insert(x);
                    Op::MulSub(d, a, b, y)
                }
                _ => *op,
            },
            other => other,
        })
        .collect();
    // A product fused into its one user is no longer needed on its own. (A fused
    // instruction's own result may be a product's operand; those stay.)
    let keep: Vec<bool> = out
        .iter()
        .map(|op| !(matches!(op, Op::Mul(..)) && fused_away.contains(&op.dest())))
        .collect();
    let mut origins_out = Vec::with_capacity(out.len());
    let mut k = 0;
    out.retain(|_| {
        let keep_it = keep[k];
        if keep_it {
            origins_out.push(origins[k]);
        }
        k += 1;
        keep_it
    });
    (out, origins_out)
}

/// Computes sin a and cos a of one register with one call, at the place of the first.
fn pair_sin_cos(ops: Vec<Op>, origins: Vec<Origin>) -> (Vec<Op>, Vec<Origin>) {
    let sin_of: HashMap<u32, u32> = ops
        .iter()
        .filter_map(|op| match *op {
            Op::Sin(d, a) => Some((a, d)),
            _ => None,
        })
        .collect();
    let cos_of: HashMap<u32, u32> = ops
        .iter()
        .filter_map(|op| match *op {
            Op::Cos(d, a) => Some((a, d)),
            _ => None,
        })
        .collect();
    let mut out = Vec::with_capacity(ops.len());
    let mut origins_out = Vec::with_capacity(ops.len());
    let mut done = std::collections::HashSet::new();
    for (op, origin) in ops.into_iter().zip(origins) {
        let arg = match op {
            Op::Sin(_, a) | Op::Cos(_, a) => Some(a),
            _ => None,
        };
        match arg {
            Some(a) if sin_of.contains_key(&a) && cos_of.contains_key(&a) => {
                if done.insert(a) {
                    out.push(Op::SinCos(sin_of[&a], cos_of[&a], a));
                    origins_out.push(origin);
                }
            }
            _ => {
                out.push(op);
                origins_out.push(origin);
            }
        }
    }
    (out, origins_out)
}

/// Evaluates one expression directly (initial conditions, tests): `lookup` gives each
/// name's value. None when a name has no value.
///
/// It does not look at the request's budget: an initial value computed for a request
/// that is over would otherwise read as "not a finite number".
pub fn eval_once(e: &Expr, lookup: &dyn Fn(&str) -> Option<f64>) -> Option<f64> {
    fn no_shared<'x>(_: &str) -> Option<&'x Expr> {
        None
    }
    let leaf = |n: &str| lookup(n).map(Leaf::Const);
    let scope = Scope {
        leaf: &leaf,
        shared: &no_shared,
        accelerations: None,
    };
    let p = Program::compile_watching(&[e], 0, &scope, false).ok()?;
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
