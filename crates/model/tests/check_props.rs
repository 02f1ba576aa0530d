//! Property tests of `dynlab check` (issue 19): random sign-dependent perturbations of
//! correct equation sets are refused, random correct rewritings of them accepted.
//!
//! A perturbation replaces, in one equation, a state `x` by `abs(x)` or a square `v^2`
//! by `v*abs(v)` at a site reached from the root through `+ - * /` and unary minus
//! only: such a change alters the equation wherever that state is negative (the other
//! operands on the path are generically non-zero), and is invisible where it is
//! positive, the start state's side for most of these states. A rewriting applies
//! identities of the reals at random nodes (commuting, `a - b = -(b - a)`,
//! `a/b = a*(1/b)`, `v^2 = v*v`, `a = a*(sin(s)^2 + cos(s)^2)`, `a = (a*p)/p`) and, for an
//! implicit equation, scales both sides or adds its right side to both.

use dynlab_model::Model;
use dynlab_model::check::{CheckOptions, check};
use dynlab_model::expr::{BinOp, Expr, ExprKind, Func, Span};
use proptest::prelude::*;

fn fixture(name: &str) -> String {
    let path = format!("{}/tests/fixtures/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

fn example(name: &str) -> String {
    let path = format!("{}/../../models/{name}", env!("CARGO_MANIFEST_DIR"));
    std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{path}: {e}"))
}

/// Correct sets (typed, explicit or implicit) and their references.
fn cases() -> Vec<(String, String)> {
    vec![
        (fixture("throw-drag.toml"), fixture("throw-drag.toml")),
        (fixture("spring.toml"), fixture("spring.toml")),
        (
            fixture("spherical-pendulum.toml"),
            fixture("spherical-pendulum-lagrange.toml"),
        ),
        (
            example("elastic-pendulum.toml"),
            fixture("elastic-lagrange.toml"),
        ),
        (
            example("double-pendulum.toml"),
            example("double-pendulum-lagrange.toml"),
        ),
        (
            example("double-pendulum-implicit.toml"),
            example("double-pendulum-lagrange.toml"),
        ),
    ]
}

fn parse(text: &str) -> Model {
    Model::parse(text).unwrap_or_else(|e| panic!("{}\n{text}", e.render("case.toml")))
}

/// One side of an equation as typed in the file, with what it is a side of.
struct Side {
    /// The text as typed (a TOML string's content).
    text: String,
    /// Its tree.
    expr: Expr,
    /// The other side of an implicit equation (None: an explicit right side).
    other: Option<String>,
    /// This side is the left one of an implicit equation.
    left: bool,
}

/// The sides a rewriting or perturbation may change.
fn sides(m: &Model) -> Vec<Side> {
    let mut out = Vec::new();
    for e in m.equations.iter().filter(|e| !e.implicit) {
        let solved = matches!(&e.rhs.expr.kind, ExprKind::Var(v) if *v == e.lhs);
        if !solved {
            out.push(Side {
                text: e.rhs.text.clone(),
                expr: e.rhs.expr.clone(),
                other: None,
                left: false,
            });
        }
    }
    if let Some(c) = &m.coupled {
        for (l, r) in &c.written {
            out.push(Side {
                text: l.text.clone(),
                expr: l.expr.clone(),
                other: Some(r.text.clone()),
                left: true,
            });
            out.push(Side {
                text: r.text.clone(),
                expr: r.expr.clone(),
                other: Some(l.text.clone()),
                left: false,
            });
        }
    }
    out
}

/// The file with one side's text replaced (each side's text is a quoted TOML string
/// that occurs once).
fn replace_side(file: &str, side: &Side, new: &str) -> String {
    let quoted = format!("\"{}\"", side.text);
    assert_eq!(file.matches(&quoted).count(), 1, "{quoted}");
    file.replacen(&quoted, &format!("\"{new}\""), 1)
}

/// An implicit equation `"l" = "r"` replaced by `"nl" = "nr"`.
fn replace_equation(file: &str, side: &Side, new_this: &str, new_other: &str) -> String {
    let other = side.other.as_ref().expect("an implicit equation");
    let (l, r, nl, nr) = if side.left {
        (&side.text, other, new_this, new_other)
    } else {
        (other, &side.text, new_other, new_this)
    };
    let old = format!("\"{l}\" = \"{r}\"");
    assert_eq!(file.matches(&old).count(), 1, "{old}");
    file.replacen(&old, &format!("\"{nl}\" = \"{nr}\""), 1)
}

fn node(kind: ExprKind) -> Expr {
    Expr {
        kind,
        span: Span::default(),
    }
}

fn var(n: &str) -> Expr {
    node(ExprKind::Var(n.to_string()))
}

fn bin(op: BinOp, a: Expr, b: Expr) -> Expr {
    node(ExprKind::Bin(op, Box::new(a), Box::new(b)))
}

fn abs(a: Expr) -> Expr {
    node(ExprKind::Call(Func::Abs, vec![a]))
}

/// Paths (child indices from the root) to every node reached through `+ - * /` and
/// unary minus only, with the node.
fn arithmetic_sites<'a>(e: &'a Expr, path: &mut Vec<usize>, out: &mut Vec<(Vec<usize>, &'a Expr)>) {
    out.push((path.clone(), e));
    match &e.kind {
        ExprKind::Neg(a) => {
            path.push(0);
            arithmetic_sites(a, path, out);
            path.pop();
        }
        ExprKind::Bin(BinOp::Add | BinOp::Sub | BinOp::Mul | BinOp::Div, a, b) => {
            for (k, c) in [a, b].into_iter().enumerate() {
                path.push(k);
                arithmetic_sites(c, path, out);
                path.pop();
            }
        }
        _ => {}
    }
}

/// Every node, with its path.
fn all_sites<'a>(e: &'a Expr, path: &mut Vec<usize>, out: &mut Vec<(Vec<usize>, &'a Expr)>) {
    out.push((path.clone(), e));
    let children: Vec<&Expr> = match &e.kind {
        ExprKind::Neg(a) => vec![a],
        ExprKind::Bin(_, a, b) => vec![a, b],
        ExprKind::Call(_, args) => args.iter().collect(),
        _ => vec![],
    };
    for (k, c) in children.into_iter().enumerate() {
        path.push(k);
        all_sites(c, path, out);
        path.pop();
    }
}

/// `e` with the node at `path` replaced by `f(node)`.
fn replace_at(e: &Expr, path: &[usize], f: &dyn Fn(&Expr) -> Expr) -> Expr {
    let Some((&k, rest)) = path.split_first() else {
        return f(e);
    };
    let kind = match &e.kind {
        ExprKind::Neg(a) => ExprKind::Neg(Box::new(replace_at(a, rest, f))),
        ExprKind::Bin(op, a, b) if k == 0 => {
            ExprKind::Bin(*op, Box::new(replace_at(a, rest, f)), b.clone())
        }
        ExprKind::Bin(op, a, b) => ExprKind::Bin(*op, a.clone(), Box::new(replace_at(b, rest, f))),
        ExprKind::Call(g, args) => {
            let mut args = args.clone();
            args[k] = replace_at(&args[k], rest, f);
            ExprKind::Call(*g, args)
        }
        other => other.clone(),
    };
    node(kind)
}

/// The sign-dependent perturbations of `e` that must be refused: (path, replacement).
fn perturbations(e: &Expr, states: &[String]) -> Vec<(Vec<usize>, Expr)> {
    let mut sites = Vec::new();
    arithmetic_sites(e, &mut Vec::new(), &mut sites);
    let mut out = Vec::new();
    for (path, n) in sites {
        match &n.kind {
            ExprKind::Var(v) if states.contains(v) => out.push((path, abs(var(v)))),
            ExprKind::Bin(BinOp::Pow, a, b)
                if matches!(&b.kind, ExprKind::Num(p) if *p == 2.0)
                    && matches!(&a.kind, ExprKind::Var(v) if states.contains(v)) =>
            {
                out.push((path, bin(BinOp::Mul, (**a).clone(), abs((**a).clone()))));
            }
            _ => {}
        }
    }
    out
}

/// One identity of the reals applied at the node `n`, chosen by `pick`; `angle` is an
/// angle (a state or a number), `p` a parameter with a non-zero default.
fn rewrite(n: &Expr, pick: u64, angle: &str, p: &str) -> Expr {
    match (&n.kind, pick % 6) {
        (ExprKind::Bin(op @ (BinOp::Add | BinOp::Mul), a, b), _) if pick.is_multiple_of(2) => {
            bin(*op, (**b).clone(), (**a).clone())
        }
        (ExprKind::Bin(BinOp::Sub, a, b), _) => node(ExprKind::Neg(Box::new(bin(
            BinOp::Sub,
            (**b).clone(),
            (**a).clone(),
        )))),
        (ExprKind::Bin(BinOp::Div, a, b), _) => bin(
            BinOp::Mul,
            (**a).clone(),
            bin(BinOp::Div, node(ExprKind::Num(1.0)), (**b).clone()),
        ),
        (ExprKind::Bin(BinOp::Pow, a, b), _) if matches!(&b.kind, ExprKind::Num(v) if *v == 2.0) => {
            bin(BinOp::Mul, (**a).clone(), (**a).clone())
        }
        (_, 0..=2) => {
            let one = bin(
                BinOp::Add,
                bin(
                    BinOp::Pow,
                    node(ExprKind::Call(Func::Sin, vec![var(angle)])),
                    node(ExprKind::Num(2.0)),
                ),
                bin(
                    BinOp::Pow,
                    node(ExprKind::Call(Func::Cos, vec![var(angle)])),
                    node(ExprKind::Num(2.0)),
                ),
            );
            bin(BinOp::Mul, n.clone(), one)
        }
        _ => bin(BinOp::Div, bin(BinOp::Mul, n.clone(), var(p)), var(p)),
    }
}

/// A small generator for choices inside one proptest case.
struct Pick(u64);

impl Pick {
    fn below(&mut self, n: usize) -> usize {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 % n.max(1) as u64) as usize
    }
}

fn states_of(m: &Model) -> Vec<String> {
    m.states.iter().map(|s| s.name.clone()).collect()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(160))]

    #[test]
    fn sign_dependent_perturbations_are_refused(case in 0usize..6, seed in 1u64..u64::MAX) {
        let (text, reference) = &cases()[case];
        let (yours, reference) = (parse(text), parse(reference));
        let states = states_of(&yours);
        let mut pick = Pick(seed);
        let candidates: Vec<(usize, Vec<usize>, Expr)> = sides(&yours)
            .iter()
            .enumerate()
            .flat_map(|(k, s)| {
                perturbations(&s.expr, &states)
                    .into_iter()
                    .map(move |(p, e)| (k, p, e))
            })
            .collect();
        prop_assert!(!candidates.is_empty());
        let (k, path, with) = &candidates[pick.below(candidates.len())];
        let side = &sides(&yours)[*k];
        let changed = replace_at(&side.expr, path, &|_| with.clone()).to_string();
        let file = replace_side(text, side, &changed);
        let perturbed = parse(&file);
        let r = check(&perturbed, &reference, &CheckOptions::default()).unwrap();
        prop_assert!(!r.agree, "accepted {} → {}:\n{}", side.text, changed, r);
        prop_assert!(r.worst.is_some());
    }

    #[test]
    fn correct_rewritings_are_accepted(case in 0usize..6, seed in 1u64..u64::MAX, n in 1usize..5) {
        let (text, reference_text) = &cases()[case];
        let (yours, reference) = (parse(text), parse(reference_text));
        let mut pick = Pick(seed);
        // The argument of sin² + cos² = 1: a state that is an angle or a plain number
        // (the model loader refuses sin of a length), else a number.
        let angles: Vec<String> = yours
            .states
            .iter()
            .filter(|s| s.unit.is_empty() || s.unit == "rad")
            .map(|s| s.name.clone())
            .collect();
        let angle = match angles.len() {
            // In (0, π/2): sin and cos positive, so a rewritten exponent
            // (cos(a)^(2*p/p)) stays real.
            0 => format!("{}", 0.1 + pick.below(14) as f64 / 10.0),
            n => angles[pick.below(n)].clone(),
        };
        let params: Vec<&str> = yours
            .params
            .iter()
            .filter(|p| p.value != 0.0 && p.name != "t_end" && !p.name.ends_with('0'))
            .map(|p| p.name.as_str())
            .collect();
        let p = params[pick.below(params.len())];
        let all = sides(&yours);
        let side = &all[pick.below(all.len())];
        let mut e = side.expr.clone();
        for _ in 0..n {
            let mut sites = Vec::new();
            all_sites(&e, &mut Vec::new(), &mut sites);
            let (path, _) = sites[pick.below(sites.len())].clone();
            let choice = pick.below(1 << 16) as u64;
            e = replace_at(&e, &path, &|node| rewrite(node, choice, &angle, p));
        }
        let new = e.to_string();
        let file = match &side.other {
            // An implicit equation: scale both sides by p, or add the right side to both.
            Some(other) if pick.below(2) == 0 => {
                replace_equation(text, side, &format!("{p}*({new})"), &format!("{p}*({other})"))
            }
            Some(other) => {
                // lhs + rhs = 2 rhs: a term of the right dimension on both sides.
                replace_equation(text, side, &format!("{new} + ({other})"), &format!("2*({other})"))
            }
            None => replace_side(text, side, &new),
        };
        let rewritten = parse(&file);
        let r = check(&rewritten, &reference, &CheckOptions::default()).unwrap();
        prop_assert!(r.agree, "refused {} → {}:\n{}", side.text, new, r);
    }
}
