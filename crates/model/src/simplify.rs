//! Algebraic simplification, for showing derived equations to a student, and LaTeX.
//!
//! Derivatives of a Lagrangian come out of [`Expr::derivative`] as big trees
//! (`0.5*m*(2*l*thetadot*l)`); the integrator does not care, a reader does. [`simplify`]
//! rewrites an expression as a sum of terms, each a coefficient times a product of
//! powers of factors, with like terms collected and the identities a mechanics student
//! uses applied:
//!
//! - sin²u + cos²u = 1,
//! - cos a cos b ± sin a sin b = cos(a ∓ b),
//! - sin a cos b ± cos a sin b = sin(a ± b).
//!
//! Products of sums are expanded (up to a size limit, beyond which the product is kept
//! as a factor), so `(l*thetadot)^2` becomes `l^2*thetadot^2`. The result is equal to
//! the input wherever the input is defined; the tests check that numerically.
//!
//! What it costs is counted ([`crate::limits`]): every factor is keyed by its printed
//! form, so the work is in bytes of keys built, compared and copied, and in nodes
//! visited. Expanding multiplies terms and nested functions print their arguments once
//! per level, so a hostile expression could otherwise take time and memory that double
//! with every level (`tan(tan(…))` differentiated twice did). When the allowance is
//! spent the simplification is abandoned as a whole and the expression is shown as it
//! was: equal, only less readable.

use crate::expr::{BinOp, Expr, ExprKind, Func, add, call, div, mul, neg, pow, sub};
use crate::limits::{MAX_SIMPLIFY_WORK, Stop, Work};
use std::collections::HashMap;

/// Beyond this many terms a product of sums is kept unexpanded.
const MAX_TERMS: usize = 400;

/// Beyond this many bytes of factors (the printed keys of all its terms) a product of
/// sums is kept unexpanded too: a few products of short sums are what a mechanics
/// derivation expands; a product of sums of long nested functions is clearer, and far
/// cheaper, as it is.
const MAX_EXPANDED_BYTES: usize = 20_000;

/// A factor of a term: `base^exp`.
#[derive(Debug, Clone)]
struct Factor {
    /// Sorting and comparison key: the base as printed, with a class prefix so that
    /// names come before functions.
    key: String,
    base: Expr,
    exp: f64,
}

/// `coef * Π factors`, factors sorted by key, each key once.
#[derive(Debug, Clone)]
struct Term {
    coef: f64,
    factors: Vec<Factor>,
}

/// Copies of factors, paid for by their keys' length (a factor's base has at most
/// about as many nodes as its key has bytes).
fn copied(factors: &[Factor], w: &mut Work) -> Result<Vec<Factor>, Stop> {
    w.spend(weight(factors))?;
    Ok(factors.to_vec())
}

/// Bytes of keys in `factors`, plus one per factor.
fn weight(factors: &[Factor]) -> usize {
    factors.iter().map(|f| f.key.len() + 1).sum()
}

impl Term {
    fn constant(c: f64) -> Self {
        Term {
            coef: c,
            factors: Vec::new(),
        }
    }

    /// The monomial's identity (without the coefficient).
    fn mono(&self, w: &mut Work) -> Result<String, Stop> {
        w.spend(weight(&self.factors) + 1)?;
        Ok(self
            .factors
            .iter()
            .map(|f| format!("{}^{}", f.key, f.exp))
            .collect::<Vec<_>>()
            .join("*"))
    }

    fn times(&self, other: &Term, w: &mut Work) -> Result<Term, Stop> {
        let mut factors = copied(&self.factors, w)?;
        w.spend(weight(&other.factors) + self.factors.len() * other.factors.len())?;
        for f in &other.factors {
            match factors.iter_mut().find(|g| g.key == f.key) {
                Some(g) => g.exp += f.exp,
                None => factors.push(f.clone()),
            }
        }
        factors.retain(|f| f.exp != 0.0);
        factors.sort_by(|a, b| a.key.cmp(&b.key));
        Ok(Term {
            coef: self.coef * other.coef,
            factors,
        })
    }

    fn without(&self, drop: &[usize], w: &mut Work) -> Result<Vec<Factor>, Stop> {
        w.spend(weight(&self.factors))?;
        Ok(self
            .factors
            .iter()
            .enumerate()
            .filter(|(i, _)| !drop.contains(i))
            .map(|(_, f)| f.clone())
            .collect())
    }
}

type Poly = Vec<Term>;

/// Bytes of keys in all of `p`'s terms.
fn poly_weight(p: &Poly) -> usize {
    p.iter().map(|t| weight(&t.factors) + 1).sum()
}

fn key_of(e: &Expr, w: &mut Work) -> Result<String, Stop> {
    let class = match e.kind {
        ExprKind::Var(_) => '0',
        ExprKind::Call(..) => '1',
        _ => '2',
    };
    let key = format!("{class}{e}");
    w.spend(key.len())?;
    Ok(key)
}

fn atom(e: Expr, exp: f64, w: &mut Work) -> Result<Poly, Stop> {
    if let ExprKind::Num(v) = e.kind {
        return Ok(constant(v.powf(exp)));
    }
    Ok(vec![Term {
        coef: 1.0,
        factors: vec![Factor {
            key: key_of(&e, w)?,
            base: e,
            exp,
        }],
    }])
}

fn constant(c: f64) -> Poly {
    if c == 0.0 {
        Vec::new()
    } else {
        vec![Term::constant(c)]
    }
}

/// Merges like terms; drops those whose coefficients cancel (to rounding).
fn collect(p: Poly, w: &mut Work) -> Result<Poly, Stop> {
    w.spend(p.len() + 1)?;
    // Like terms found by their monomial, kept in the order they first appear.
    let mut out: Vec<(Term, f64)> = Vec::with_capacity(p.len());
    let mut index: HashMap<String, usize> = HashMap::with_capacity(p.len());
    for t in p {
        let m = t.mono(w)?;
        match index.get(&m) {
            Some(&k) => {
                let (u, size) = &mut out[k];
                *size = size.max(t.coef.abs());
                u.coef += t.coef;
            }
            None => {
                index.insert(m, out.len());
                let size = t.coef.abs();
                out.push((t, size));
            }
        }
    }
    Ok(out
        .into_iter()
        .filter(|(t, size)| t.coef.abs() > 1e-13 * size && t.coef != 0.0)
        .map(|(t, _)| t)
        .collect())
}

fn times(a: &Poly, b: &Poly, w: &mut Work) -> Result<Poly, Stop> {
    let bytes = b.len() * poly_weight(a) + a.len() * poly_weight(b);
    if a.len() * b.len() > MAX_TERMS || bytes > MAX_EXPANDED_BYTES {
        return atom(mul(rebuild(a, w)?, rebuild(b, w)?), 1.0, w);
    }
    let mut out = Vec::with_capacity(a.len() * b.len());
    for s in a {
        for t in b {
            out.push(s.times(t, w)?);
        }
    }
    collect(out, w)
}

fn scaled(a: Poly, c: f64) -> Poly {
    a.into_iter()
        .map(|mut t| {
            t.coef *= c;
            t
        })
        .collect()
}

/// `p^k` for a number k.
fn power(p: Poly, k: f64, w: &mut Work) -> Result<Poly, Stop> {
    if k == 0.0 {
        return Ok(constant(1.0));
    }
    if p.is_empty() {
        return if k > 0.0 {
            Ok(Vec::new())
        } else {
            atom(Expr::num(0.0), k, w)
        };
    }
    let whole = k.fract() == 0.0;
    if p.len() == 1 && (whole || (p[0].coef > 0.0 && p[0].factors.is_empty())) {
        // (c x^a y^b)^k = c^k x^(ak) y^(bk): exact for whole k.
        let t = &p[0];
        return Ok(vec![Term {
            coef: t.coef.powf(k),
            factors: copied(&t.factors, w)?
                .into_iter()
                .map(|f| Factor {
                    exp: f.exp * k,
                    ..f
                })
                .collect(),
        }]);
    }
    if whole && (2.0..=4.0).contains(&k) {
        let mut out = p.clone();
        w.spend(poly_weight(&p))?;
        for _ in 1..k as usize {
            out = times(&out, &p, w)?;
        }
        return Ok(out);
    }
    atom(rebuild(&p, w)?, k, w)
}

fn poly(e: &Expr, w: &mut Work) -> Result<Poly, Stop> {
    w.spend(1)?;
    Ok(match &e.kind {
        ExprKind::Num(v) => constant(*v),
        ExprKind::Var(_) => atom(e.clone(), 1.0, w)?,
        ExprKind::Neg(a) => scaled(poly(a, w)?, -1.0),
        ExprKind::Bin(op, a, b) => {
            let (pa, pb) = (poly(a, w)?, poly(b, w)?);
            match op {
                BinOp::Add => collect([pa, pb].concat(), w)?,
                BinOp::Sub => collect([pa, scaled(pb, -1.0)].concat(), w)?,
                BinOp::Mul => times(&pa, &pb, w)?,
                BinOp::Div => times(&pa, &power(pb, -1.0, w)?, w)?,
                BinOp::Pow => match b.kind {
                    ExprKind::Num(k) => power(pa, k, w)?,
                    _ => match rebuild(&pb, w)?.kind {
                        ExprKind::Num(k) => power(pa, k, w)?,
                        _ => atom(pow(rebuild(&pa, w)?, rebuild(&pb, w)?), 1.0, w)?,
                    },
                },
            }
        }
        ExprKind::Call(f, args) => {
            let args: Vec<Expr> = args
                .iter()
                .map(|a| simplify_in(a, w))
                .collect::<Result<_, _>>()?;
            if let Some(v) = args.first().and_then(as_num) {
                let value = f.apply(v, args.get(1).and_then(as_num).unwrap_or(0.0));
                if value.is_finite() && args.iter().all(|a| as_num(a).is_some()) {
                    return Ok(constant(value));
                }
            }
            match f {
                Func::Sqrt => atom(args[0].clone(), 0.5, w)?,
                _ => atom(call(*f, args), 1.0, w)?,
            }
        }
    })
}

fn as_num(e: &Expr) -> Option<f64> {
    match e.kind {
        ExprKind::Num(v) => Some(v),
        _ => None,
    }
}

/// The argument of `sin(u)` / `cos(u)` factors.
fn trig_arg(f: &Factor, which: Func) -> Option<&Expr> {
    match &f.base.kind {
        ExprKind::Call(g, args) if *g == which => args.first(),
        _ => None,
    }
}

fn same_coef(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-12 * a.abs().max(b.abs())
}

/// Builds the term `coef * rest * extra`.
fn term_with(coef: f64, rest: Vec<Factor>, extra: Expr, w: &mut Work) -> Result<Term, Stop> {
    let extra = atom(extra, 1.0, w)?;
    let t = Term {
        coef,
        factors: rest,
    };
    match extra.first() {
        Some(x) => t.times(x, w),
        // A number (the angle sum folded): no factor to add.
        None => Ok(t),
    }
}

/// One application of a trigonometric identity to a pair of terms, if any applies.
fn apply_identity(p: &mut Poly, w: &mut Work) -> Result<bool, Stop> {
    let n = p.len();
    for i in 0..n {
        for j in 0..n {
            if i == j {
                continue;
            }
            w.spend(1 + p[i].factors.len())?;
            if let Some(t) = pair(&p[i], &p[j], w)? {
                let (hi, lo) = (i.max(j), i.min(j));
                p.remove(hi);
                p.remove(lo);
                p.extend(t);
                return Ok(true);
            }
        }
    }
    Ok(false)
}

/// The identity for terms `a` and `b`, replacing both.
fn pair(a: &Term, b: &Term, w: &mut Work) -> Result<Option<Poly>, Stop> {
    // sin²u·R·c + cos²u·R·c = R·c
    for (ia, fa) in a.factors.iter().enumerate() {
        if fa.exp != 2.0 {
            continue;
        }
        let Some(u) = trig_arg(fa, Func::Sin) else {
            continue;
        };
        w.spend(fa.key.len())?;
        let cos_u = key_of(&call(Func::Cos, vec![u.clone()]), w)?;
        if let Some(ib) = b
            .factors
            .iter()
            .position(|f| f.key == cos_u && f.exp == 2.0)
            && same_coef(a.coef, b.coef)
            && mono_of(&a.without(&[ia], w)?, w)? == mono_of(&b.without(&[ib], w)?, w)?
        {
            return Ok(Some(vec![Term {
                coef: a.coef,
                factors: a.without(&[ia], w)?,
            }]));
        }
    }
    // Products of two first powers of sin/cos of different angles.
    let trig: Vec<(usize, Func, &Expr)> = a
        .factors
        .iter()
        .enumerate()
        .filter(|(_, f)| f.exp == 1.0)
        .filter_map(|(i, f)| {
            trig_arg(f, Func::Sin)
                .map(|u| (i, Func::Sin, u))
                .or_else(|| trig_arg(f, Func::Cos).map(|u| (i, Func::Cos, u)))
        })
        .collect();
    for (x, &(i1, f1, u1)) in trig.iter().enumerate() {
        for &(i2, f2, u2) in &trig[x + 1..] {
            if key_of(u1, w)? == key_of(u2, w)? {
                continue;
            }
            // The partner has the other functions of the same two angles.
            let swap = |f: Func| if f == Func::Sin { Func::Cos } else { Func::Sin };
            let (g1, g2) = match (f1, f2) {
                (Func::Cos, Func::Cos) | (Func::Sin, Func::Sin) => (swap(f1), swap(f2)),
                _ => (f2, f1),
            };
            w.spend(a.factors[i1].key.len() + a.factors[i2].key.len())?;
            let k1 = key_of(&call(g1, vec![u1.clone()]), w)?;
            let k2 = key_of(&call(g2, vec![u2.clone()]), w)?;
            let j1 = b.factors.iter().position(|f| f.key == k1 && f.exp == 1.0);
            let j2 = b.factors.iter().position(|f| f.key == k2 && f.exp == 1.0);
            let (Some(j1), Some(j2)) = (j1, j2) else {
                continue;
            };
            let rest = a.without(&[i1, i2], w)?;
            if mono_of(&rest, w)? != mono_of(&b.without(&[j1, j2], w)?, w)? {
                continue;
            }
            let plus = same_coef(a.coef, b.coef);
            let minus = same_coef(a.coef, -b.coef);
            if !plus && !minus {
                continue;
            }
            let angle = |first: &Expr, op: fn(Expr, Expr) -> Expr, second: &Expr, w: &mut Work| {
                simplify_in(&op(first.clone(), second.clone()), w)
            };
            let t = match (f1, f2) {
                // cos u1 cos u2 + sin u1 sin u2 = cos(u1 − u2); with − : cos(u1 + u2)
                (Func::Cos, Func::Cos) => {
                    let u = if plus {
                        angle(u1, sub, u2, w)?
                    } else {
                        angle(u1, add, u2, w)?
                    };
                    term_with(a.coef, rest, call(Func::Cos, vec![u]), w)?
                }
                // sin u1 sin u2 + cos u1 cos u2 is the case above seen from b.
                (Func::Sin, Func::Sin) => continue,
                // sin u1 cos u2 + cos u1 sin u2 = sin(u1 + u2); with − : sin(u1 − u2)
                (Func::Sin, Func::Cos) => {
                    let u = if plus {
                        angle(u1, add, u2, w)?
                    } else {
                        angle(u1, sub, u2, w)?
                    };
                    term_with(a.coef, rest, call(Func::Sin, vec![u]), w)?
                }
                // cos u1 sin u2 ± sin u1 cos u2 = sin(u2 ± u1)
                _ => {
                    let u = if plus {
                        angle(u1, add, u2, w)?
                    } else {
                        angle(u2, sub, u1, w)?
                    };
                    term_with(a.coef, rest, call(Func::Sin, vec![u]), w)?
                }
            };
            return Ok(Some(normalise_trig(t, w)?));
        }
    }
    Ok(None)
}

/// sin(−x) = −sin x and cos(−x) = cos x, so that an angle and its negative are one
/// factor: the argument is made to start without a minus sign.
fn normalise_trig(t: Term, w: &mut Work) -> Result<Poly, Stop> {
    let mut coef = t.coef;
    let mut out = Term::constant(1.0);
    for f in t.factors {
        let flipped = match &f.base.kind {
            ExprKind::Call(g @ (Func::Sin | Func::Cos), args) if starts_negative(&args[0], w)? => {
                let arg = simplify_in(&neg(args[0].clone()), w)?;
                if *g == Func::Sin && f.exp.fract() == 0.0 && (f.exp as i64) % 2 != 0 {
                    coef = -coef;
                }
                Some(call(*g, vec![arg]))
            }
            _ => None,
        };
        let base = flipped.unwrap_or(f.base);
        out = match atom(base, f.exp, w)?.first() {
            Some(x) => out.times(x, w)?,
            None => out,
        };
    }
    out.coef *= coef;
    Ok(vec![out])
}

/// The orientation of an angle: negative when its first term (in the fixed order of
/// monomials) has a negative coefficient, so θ2 − θ1 is the negative of θ1 − θ2.
fn starts_negative(e: &Expr, w: &mut Work) -> Result<bool, Stop> {
    let p = poly(e, w)?;
    let mut first: Option<((bool, String), f64)> = None;
    for t in &p {
        let key = (t.factors.is_empty(), t.mono(w)?);
        if first.as_ref().is_none_or(|(k, _)| key < *k) {
            first = Some((key, t.coef));
        }
    }
    Ok(first.is_some_and(|(_, c)| c < 0.0))
}

fn mono_of(factors: &[Factor], w: &mut Work) -> Result<String, Stop> {
    Term {
        coef: 1.0,
        factors: factors.to_vec(),
    }
    .mono(w)
}

/// The expression of a polynomial: positive terms first, then negative ones, each group
/// in a fixed order, `a - b` rather than `a + -1*b`.
fn rebuild(p: &Poly, w: &mut Work) -> Result<Expr, Stop> {
    let mut terms: Vec<((bool, bool, String), &Term)> = Vec::with_capacity(p.len());
    for t in p {
        terms.push(((t.coef < 0.0, t.factors.is_empty(), t.mono(w)?), t));
    }
    terms.sort_by(|a, b| a.0.cmp(&b.0));
    let mut out: Option<Expr> = None;
    for (_, t) in terms {
        w.spend(weight(&t.factors))?;
        let magnitude = term_expr(t.coef.abs(), &t.factors);
        out = Some(match out {
            None if t.coef < 0.0 => term_expr(t.coef, &t.factors),
            None => magnitude,
            Some(sum) if t.coef < 0.0 => sub(sum, magnitude),
            Some(sum) => add(sum, magnitude),
        });
    }
    Ok(out.unwrap_or_else(|| Expr::num(0.0)))
}

fn term_expr(coef: f64, factors: &[Factor]) -> Expr {
    let power_of = |f: &Factor, e: f64| -> Expr {
        if e == 1.0 {
            f.base.clone()
        } else if e == 0.5 {
            call(Func::Sqrt, vec![f.base.clone()])
        } else {
            pow(f.base.clone(), Expr::num(e))
        }
    };
    // −1 is written as a minus sign on the first factor: −g·l·sin θ, not −(g·l·sin θ).
    let mut negate = coef == -1.0;
    let mut num: Option<Expr> = (coef.abs() != 1.0).then(|| Expr::num(coef));
    let mut den: Option<Expr> = None;
    for f in factors {
        if f.exp > 0.0 {
            let mut x = power_of(f, f.exp);
            if negate {
                x = neg(x);
                negate = false;
            }
            num = Some(match num {
                None => x,
                Some(n) => mul(n, x),
            });
        } else {
            let x = power_of(f, -f.exp);
            den = Some(match den {
                None => x,
                Some(d) => mul(d, x),
            });
        }
    }
    let num = num.unwrap_or_else(|| Expr::num(if negate { -1.0 } else { 1.0 }));
    match den {
        Some(d) => div(num, d),
        None => num,
    }
}

/// `e` simplified (see the module notes); `e` itself when simplifying it would take
/// more than [`MAX_SIMPLIFY_WORK`].
///
/// ```
/// use dynlab_model::expr::Expr;
/// use dynlab_model::simplify::simplify;
/// let e = Expr::parse("0.5*m*(2*(l*thetadot)*l)").unwrap();
/// assert_eq!(simplify(&e).to_string(), "l^2*m*thetadot");
/// let e = Expr::parse("cos(a)*cos(b) + sin(a)*sin(b) + sin(c)^2 + cos(c)^2").unwrap();
/// assert_eq!(simplify(&e).to_string(), "cos(a - b) + 1");
/// ```
pub fn simplify(e: &Expr) -> Expr {
    simplify_within(e, &mut Work::new(MAX_SIMPLIFY_WORK)).unwrap_or_else(|_| e.clone())
}

/// [`simplify`] drawing on `w`: stops when it is spent or the request's budget runs
/// out (the caller then has the expression as it was).
pub(crate) fn simplify_within(e: &Expr, w: &mut Work) -> Result<Expr, Stop> {
    simplify_in(e, w)
}

/// One simplification; nested ones (arguments of functions, angle sums) share `w`.
fn simplify_in(e: &Expr, w: &mut Work) -> Result<Expr, Stop> {
    let mut p = poly(e, w)?;
    let mut rounds = 0;
    while rounds < 64 && apply_identity(&mut p, w)? {
        p = collect(p, w)?;
        rounds += 1;
    }
    rebuild(&p, w)
}

/// `e` simplified and then factored for reading, as a textbook writes a derived
/// acceleration: a factor common to every term is taken out (`(g cos θ − 2 Ṙ θ̇)/R`),
/// then, greedily, the largest monomial shared by two or more terms
/// (`R θ̇² + g sin θ − k/m (R − L0)`, not `L0 k/m + … − R k/m`). Inside a bracket the
/// terms holding a name of `leading` (the states) come first and are made positive:
/// `−k (R − L0)`, not `k (L0 − R)`. Equal to `e` wherever `e` is defined; `e` itself
/// when the work would exceed [`MAX_SIMPLIFY_WORK`].
///
/// ```
/// use dynlab_model::expr::Expr;
/// use dynlab_model::simplify::factored;
/// let e = Expr::parse("(L0*k + R*m*thetadot^2 - R*k)/m").unwrap();
/// assert_eq!(factored(&e, &["R"]).to_string(), "R*thetadot^2 - k/m*(R - L0)");
/// let e = Expr::parse("(R*g*cos(theta) - 2*R*Rdot*thetadot)/R^2").unwrap();
/// assert_eq!(factored(&e, &["R", "theta"]).to_string(), "(g*cos(theta) - 2*Rdot*thetadot)/R");
/// ```
pub fn factored(e: &Expr, leading: &[&str]) -> Expr {
    factored_within(e, leading, &mut Work::new(MAX_SIMPLIFY_WORK)).unwrap_or_else(|_| e.clone())
}

/// [`factored`] drawing on `w`.
pub(crate) fn factored_within(e: &Expr, leading: &[&str], w: &mut Work) -> Result<Expr, Stop> {
    let mut p = poly(e, w)?;
    let mut rounds = 0;
    while rounds < 64 && apply_identity(&mut p, w)? {
        p = collect(p, w)?;
        rounds += 1;
    }
    factor(p, leading, w)
}

/// `num/den` simplified and factored for reading ([`factored`]): the two are simplified
/// apart, a monomial common to both cancels, and a one-term denominator is folded into
/// the numerator's terms; otherwise the quotient of the two factored sums, the
/// denominator's leading term made positive. Cramer's rule gives such quotients.
pub(crate) fn factored_quotient_within(
    num: &Expr,
    den: &Expr,
    leading: &[&str],
    w: &mut Work,
) -> Result<Expr, Stop> {
    let simplified = |e: &Expr, w: &mut Work| -> Result<Poly, Stop> {
        let mut p = poly(e, w)?;
        let mut rounds = 0;
        while rounds < 64 && apply_identity(&mut p, w)? {
            p = collect(p, w)?;
            rounds += 1;
        }
        Ok(p)
    };
    let (pn, pd) = (simplified(num, w)?, simplified(den, w)?);
    if pd.is_empty() {
        return Ok(div(rebuild(&pn, w)?, Expr::num(0.0)));
    }
    // The monomial both share: what each has of it, to the smaller positive power.
    let cn = common_monomial(&pn.iter().collect::<Vec<_>>(), w)?;
    let cd = common_monomial(&pd.iter().collect::<Vec<_>>(), w)?;
    let shared: Vec<Factor> = cn
        .iter()
        .filter(|f| f.exp > 0.0)
        .filter_map(|f| {
            let g = cd.iter().find(|g| g.key == f.key && g.exp > 0.0)?;
            Some(Factor {
                exp: f.exp.min(g.exp),
                ..f.clone()
            })
        })
        .collect();
    let cancel = |p: &Poly, w: &mut Work| -> Result<Poly, Stop> {
        p.iter().map(|t| divided(t, &shared, w)).collect()
    };
    let (pn, pd) = (cancel(&pn, w)?, cancel(&pd, w)?);
    if pd.len() == 1 {
        let inverse = power(pd, -1.0, w)?;
        return factor(times(&pn, &inverse, w)?, leading, w);
    }
    let (sign, pd) = positive_lead(pd, leading, w)?;
    let pn = scaled(pn, sign);
    Ok(div(factor(pn, leading, w)?, factor(pd, leading, w)?))
}

/// The monomial every term of `terms` shares: each key present in all of them, to the
/// power nearest zero among theirs (and of one sign in all).
fn common_monomial(terms: &[&Term], w: &mut Work) -> Result<Vec<Factor>, Stop> {
    let Some(first) = terms.first() else {
        return Ok(Vec::new());
    };
    let mut common = Vec::new();
    for f in &first.factors {
        w.spend(terms.len())?;
        let mut exp = f.exp;
        let shared = terms.iter().all(|t| {
            t.factors.iter().any(|g| {
                let same = g.key == f.key && g.exp.signum() == f.exp.signum();
                if same && g.exp.abs() < exp.abs() {
                    exp = g.exp;
                }
                same
            })
        });
        if shared {
            common.push(Factor { exp, ..f.clone() });
        }
    }
    Ok(common)
}

/// `t` divided by the monomial `by`.
fn divided(t: &Term, by: &[Factor], w: &mut Work) -> Result<Term, Stop> {
    let inverse = Term {
        coef: 1.0,
        factors: by
            .iter()
            .map(|f| Factor {
                exp: -f.exp,
                ..f.clone()
            })
            .collect(),
    };
    t.times(&inverse, w)
}

/// True when the term holds one of the `leading` names (in any factor), read off the
/// factors' printed keys (paid for by their length).
fn leads(t: &Term, leading: &[&str], w: &mut Work) -> Result<bool, Stop> {
    w.spend(weight(&t.factors))?;
    Ok(t.factors.iter().any(|f| {
        // The key is the printed base after a one-character class prefix.
        f.key[1..]
            .split(|c: char| !(c.is_alphanumeric() || c == '_' || c == '\''))
            .any(|word| leading.contains(&word))
    }))
}

/// A factored sum of `p`'s terms (see [`factored`]).
fn factor(p: Poly, leading: &[&str], w: &mut Work) -> Result<Expr, Stop> {
    if p.len() < 2 {
        return rebuild(&p, w);
    }
    // A factor of every term comes out in front (or below): (…)/R.
    let all: Vec<&Term> = p.iter().collect();
    let common = common_monomial(&all, w)?;
    if !common.is_empty() {
        let inner = p
            .iter()
            .map(|t| divided(t, &common, w))
            .collect::<Result<Poly, _>>()?;
        let (sign, inner) = positive_lead(inner, leading, w)?;
        return Ok(with_monomial(sign, &common, factor(inner, leading, w)?));
    }
    // Greedily, the pair of terms sharing the biggest monomial, with every other term
    // that shares it, becomes one bracketed term.
    let mut best: Option<(usize, Vec<Factor>)> = None;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            let shared = common_monomial(&[&p[i], &p[j]], w)?;
            if shared.len() > best.as_ref().map_or(0, |(_, b)| b.len()) {
                best = Some((i, shared));
            }
        }
    }
    let Some((_, shared)) = best else {
        return rebuild(&p, w);
    };
    let (grouped, rest): (Poly, Poly) = p.into_iter().partition(|t| {
        shared.iter().all(|f| {
            t.factors.iter().any(|g| {
                g.key == f.key && g.exp.signum() == f.exp.signum() && g.exp.abs() >= f.exp.abs()
            })
        })
    });
    let inner = grouped
        .iter()
        .map(|t| divided(t, &shared, w))
        .collect::<Result<Poly, _>>()?;
    let (sign, inner) = positive_lead(inner, leading, w)?;
    let bracket = with_monomial(1.0, &shared, factor(inner, leading, w)?);
    // The other terms, factored among themselves, then the bracket with its sign.
    let others = factor(rest, leading, w)?;
    // sub and add drop a zero `others` themselves.
    Ok(if sign < 0.0 {
        sub(others, bracket)
    } else {
        add(others, bracket)
    })
}

/// `inner` with its sign chosen so that its first term, in reading order (terms with a
/// `leading` name first), is positive: (sign, inner · sign).
fn positive_lead(inner: Poly, leading: &[&str], w: &mut Work) -> Result<(f64, Poly), Stop> {
    let mut first = None;
    for t in &inner {
        if leads(t, leading, w)? {
            first = Some(t);
            break;
        }
    }
    let first = first.or(inner.first());
    let sign = if first.is_some_and(|t| t.coef < 0.0) {
        -1.0
    } else {
        1.0
    };
    Ok((sign, scaled(inner, sign)))
}

/// `sign · monomial · inner`, the monomial's negative powers written below:
/// `k/m*(R - L0)`, `(…)/R`.
fn with_monomial(sign: f64, monomial: &[Factor], inner: Expr) -> Expr {
    let up: Vec<Factor> = monomial.iter().filter(|f| f.exp > 0.0).cloned().collect();
    let down: Vec<Factor> = monomial
        .iter()
        .filter(|f| f.exp < 0.0)
        .map(|f| Factor {
            exp: -f.exp,
            ..f.clone()
        })
        .collect();
    let body = match (up.is_empty(), down.is_empty()) {
        (true, true) => inner,
        (false, true) => mul(term_expr(1.0, &up), inner),
        (true, false) => div(inner, term_expr(1.0, &down)),
        (false, false) => mul(div(term_expr(1.0, &up), term_expr(1.0, &down)), inner),
    };
    if sign < 0.0 { neg(body) } else { body }
}

/// True when `e` simplifies to zero (a derivative that vanishes identically); false
/// also when simplifying it would take more than [`MAX_SIMPLIFY_WORK`].
pub fn is_zero(e: &Expr) -> bool {
    is_zero_within(e, &mut Work::new(MAX_SIMPLIFY_WORK)).unwrap_or(false)
}

/// [`is_zero`] drawing on `w`.
pub(crate) fn is_zero_within(e: &Expr, w: &mut Work) -> Result<bool, Stop> {
    Ok(matches!(simplify_within(e, w)?.kind, ExprKind::Num(v) if v == 0.0))
}

/// `e` as LaTeX: Greek names as letters, trailing digits as subscripts, `thetadot` as
/// θ̇ and `theta''` as θ̈, fractions, roots and function names.
///
/// ```
/// use dynlab_model::expr::Expr;
/// use dynlab_model::simplify::latex;
/// let e = Expr::parse("m1*l1^2*theta1dot - g/L0*sin(theta1)").unwrap();
/// assert_eq!(
///     latex(&e),
///     r"m_{1} l_{1}^{2} \dot{\theta}_{1} - \frac{g}{L_{0}} \sin \theta_{1}"
/// );
/// ```
pub fn latex(e: &Expr) -> String {
    fn prec(e: &Expr) -> u8 {
        match &e.kind {
            ExprKind::Bin(BinOp::Add | BinOp::Sub, ..) => 1,
            ExprKind::Bin(BinOp::Mul, ..) => 2,
            ExprKind::Neg(_) => 2,
            ExprKind::Num(v) if *v < 0.0 => 2,
            _ => 5,
        }
    }
    fn wrapped(e: &Expr, min: u8) -> String {
        if prec(e) < min {
            format!(r"\left({}\right)", latex(e))
        } else {
            latex(e)
        }
    }
    match &e.kind {
        ExprKind::Num(v) => format!("{v}"),
        ExprKind::Var(n) => latex_name(n),
        ExprKind::Neg(a) => format!("-{}", wrapped(a, 2)),
        ExprKind::Bin(op, a, b) => match op {
            BinOp::Add => format!("{} + {}", latex(a), latex(b)),
            BinOp::Sub => format!("{} - {}", latex(a), wrapped(b, 2)),
            BinOp::Mul => {
                let right = wrapped(b, 2);
                // A number on the right of a product needs a visible sign.
                let sep = if right.starts_with(|c: char| c.is_ascii_digit() || c == '-') {
                    r" \cdot "
                } else {
                    " "
                };
                format!("{}{sep}{right}", wrapped(a, 2))
            }
            BinOp::Div => format!(r"\frac{{{}}}{{{}}}", latex(a), latex(b)),
            // sin²θ as a textbook writes it: the power on the function's name.
            BinOp::Pow => match (&a.kind, &b.kind) {
                (ExprKind::Call(f, args), ExprKind::Num(k)) if k.fract() == 0.0 && *k > 0.0 => {
                    match function_name(*f) {
                        Some(name) => format!("{name}^{{{k}}}{}", function_argument(&args[0])),
                        None => format!("{}^{{{k}}}", wrapped(a, 5)),
                    }
                }
                _ => format!("{}^{{{}}}", wrapped(a, 5), latex(b)),
            },
        },
        ExprKind::Call(f, args) => {
            // Each argument is written once: nested calls must not be redone per level.
            if let Some(name) = function_name(*f) {
                return format!("{name}{}", function_argument(&args[0]));
            }
            let a: Vec<String> = args.iter().map(latex).collect();
            match f {
                Func::Sqrt => format!(r"\sqrt{{{}}}", a[0]),
                Func::Abs => format!(r"\left|{}\right|", a[0]),
                Func::Log10 => format!(r"\log_{{10}}\left({}\right)", a[0]),
                _ => {
                    let name = match f {
                        Func::Min => r"\min",
                        Func::Max => r"\max",
                        Func::Atan2 => r"\operatorname{atan2}",
                        _ => r"\operatorname{sign}",
                    };
                    format!(r"{name}\left({}\right)", a.join(", "))
                }
            }
        }
    }
}

/// The LaTeX name of a function of one argument written before it (`\sin`), which a
/// power may sit on (`\sin^{2}\theta`).
fn function_name(f: Func) -> Option<&'static str> {
    Some(match f {
        Func::Sin => r"\sin",
        Func::Cos => r"\cos",
        Func::Tan => r"\tan",
        Func::Asin => r"\arcsin",
        Func::Acos => r"\arccos",
        Func::Atan => r"\arctan",
        Func::Sinh => r"\sinh",
        Func::Cosh => r"\cosh",
        Func::Tanh => r"\tanh",
        Func::Exp => r"\exp",
        Func::Ln => r"\ln",
        _ => return None,
    })
}

/// A function's argument: bare when it is one name or number (`\sin\theta`),
/// bracketed otherwise (`\sin\left(\theta_{1} - \theta_{2}\right)`).
fn function_argument(arg: &Expr) -> String {
    match &arg.kind {
        ExprKind::Var(_) => format!(" {}", latex(arg)),
        ExprKind::Num(v) if *v >= 0.0 => format!(" {}", latex(arg)),
        _ => format!(r"\left({}\right)", latex(arg)),
    }
}

/// `e` in readable Unicode math, for a terminal or a page without a maths renderer:
/// Greek letters, θ̇ and θ̈ for velocities and accelerations, subscript digits, superscript
/// whole powers, · for products and − for minus.
///
/// ```
/// use dynlab_model::expr::Expr;
/// use dynlab_model::simplify::pretty;
/// let e = Expr::parse("m1*l1^2*theta1dot^2 - g/L0*sin(theta1 - theta2)").unwrap();
/// assert_eq!(pretty(&e), "m₁·l₁²·θ̇₁² − g/L₀·sin(θ₁ − θ₂)");
/// ```
pub fn pretty(e: &Expr) -> String {
    fn prec(e: &Expr) -> u8 {
        match &e.kind {
            ExprKind::Bin(BinOp::Add | BinOp::Sub, ..) => 1,
            ExprKind::Bin(BinOp::Mul | BinOp::Div, ..) => 2,
            ExprKind::Neg(_) => 2,
            ExprKind::Num(v) if *v < 0.0 => 2,
            _ => 5,
        }
    }
    fn wrapped(e: &Expr, min: u8) -> String {
        if prec(e) < min {
            format!("({})", pretty(e))
        } else {
            pretty(e)
        }
    }
    match &e.kind {
        ExprKind::Num(v) if *v < 0.0 => format!("−{}", -v),
        ExprKind::Num(v) => format!("{v}"),
        ExprKind::Var(n) => pretty_name(n),
        ExprKind::Neg(a) => format!("−{}", wrapped(a, 2)),
        ExprKind::Bin(op, a, b) => match op {
            BinOp::Add => format!("{} + {}", pretty(a), pretty(b)),
            BinOp::Sub => format!("{} − {}", pretty(a), wrapped(b, 2)),
            BinOp::Mul => format!("{}·{}", wrapped(a, 2), wrapped(b, 2)),
            BinOp::Div => format!("{}/{}", wrapped(a, 2), wrapped(b, 3)),
            BinOp::Pow => match b.kind {
                ExprKind::Num(k) if k.fract() == 0.0 && k.abs() < 100.0 => {
                    format!("{}{}", wrapped(a, 5), superscript(k as i64))
                }
                _ => format!("{}^{}", wrapped(a, 5), wrapped(b, 5)),
            },
        },
        ExprKind::Call(f, args) => {
            let a: Vec<String> = args.iter().map(pretty).collect();
            match f {
                Func::Sqrt => format!("√({})", a[0]),
                Func::Abs => format!("|{}|", a[0]),
                _ => format!("{}({})", f.name(), a.join(", ")),
            }
        }
    }
}

fn superscript(k: i64) -> String {
    let digits = ['⁰', '¹', '²', '³', '⁴', '⁵', '⁶', '⁷', '⁸', '⁹'];
    let mut out = String::new();
    if k < 0 {
        out.push('⁻');
    }
    for c in k.unsigned_abs().to_string().chars() {
        out.push(digits[c.to_digit(10).unwrap_or(0) as usize]);
    }
    out
}

/// A name in Unicode: `theta1` → θ₁, `thetadot` → θ̇, `theta''` → θ̈, `L0` → L₀.
pub fn pretty_name(name: &str) -> String {
    let (core, accent) = if let Some(q) = name.strip_suffix("''") {
        (q, Some('\u{308}'))
    } else if let Some(q) = name
        .strip_suffix("dot")
        .filter(|q| !q.is_empty() && !q.ends_with('_'))
    {
        (q, Some('\u{307}'))
    } else {
        (name, None)
    };
    let (base, sub) = split_subscript(core);
    let mut out = match GREEK_UNICODE.iter().find(|(n, _)| *n == base) {
        Some((_, g)) => g.to_string(),
        None => base.to_string(),
    };
    if let Some(a) = accent {
        // A combining dot sits on one letter: on a longer name it is written after it.
        out.push(a);
    }
    if let Some(s) = sub {
        let subs = ['₀', '₁', '₂', '₃', '₄', '₅', '₆', '₇', '₈', '₉'];
        if s.chars().all(|c| c.is_ascii_digit()) {
            out.extend(
                s.chars()
                    .map(|c| subs[c.to_digit(10).unwrap_or(0) as usize]),
            );
        } else {
            out.push('_');
            out.push_str(s);
        }
    }
    out
}

const GREEK_UNICODE: &[(&str, &str)] = &[
    ("alpha", "α"),
    ("beta", "β"),
    ("gamma", "γ"),
    ("delta", "δ"),
    ("epsilon", "ε"),
    ("zeta", "ζ"),
    ("eta", "η"),
    ("theta", "θ"),
    ("iota", "ι"),
    ("kappa", "κ"),
    ("lambda", "λ"),
    ("mu", "μ"),
    ("nu", "ν"),
    ("xi", "ξ"),
    ("rho", "ρ"),
    ("sigma", "σ"),
    ("tau", "τ"),
    ("phi", "φ"),
    ("chi", "χ"),
    ("psi", "ψ"),
    ("omega", "ω"),
    ("Gamma", "Γ"),
    ("Delta", "Δ"),
    ("Theta", "Θ"),
    ("Lambda", "Λ"),
    ("Xi", "Ξ"),
    ("Sigma", "Σ"),
    ("Phi", "Φ"),
    ("Psi", "Ψ"),
    ("Omega", "Ω"),
];

const GREEK: &[&str] = &[
    "alpha", "beta", "gamma", "delta", "epsilon", "zeta", "eta", "theta", "iota", "kappa",
    "lambda", "mu", "nu", "xi", "pi", "rho", "sigma", "tau", "phi", "chi", "psi", "omega", "Gamma",
    "Delta", "Theta", "Lambda", "Xi", "Sigma", "Phi", "Psi", "Omega",
];

/// A name as LaTeX: `theta1` → `\theta_{1}`, `x_B` → `x_{B}`, `thetadot` → `\dot{\theta}`,
/// `theta''` → `\ddot{\theta}`; other long names upright.
pub fn latex_name(name: &str) -> String {
    if let Some(q) = name.strip_suffix("''") {
        return accent(r"\ddot", q);
    }
    if let Some(q) = name.strip_suffix("dot")
        && !q.is_empty()
        && !q.ends_with('_')
    {
        return accent(r"\dot", q);
    }
    symbol(name)
}

fn accent(cmd: &str, q: &str) -> String {
    let (base, sub) = split_subscript(q);
    let core = format!("{cmd}{{{}}}", letter(base));
    match sub {
        Some(s) => format!("{core}_{{{s}}}"),
        None => core,
    }
}

fn symbol(name: &str) -> String {
    let (base, sub) = split_subscript(name);
    let core = letter(base);
    match sub {
        Some(s) => format!("{core}_{{{s}}}"),
        None => core,
    }
}

/// `theta12` → ("theta", "12"), `x_B` → ("x", "B").
fn split_subscript(name: &str) -> (&str, Option<&str>) {
    if let Some((b, s)) = name.split_once('_')
        && !b.is_empty()
        && !s.is_empty()
    {
        return (b, Some(s));
    }
    let digits = name.len() - name.trim_end_matches(|c: char| c.is_ascii_digit()).len();
    if digits > 0 && digits < name.len() {
        let (b, s) = name.split_at(name.len() - digits);
        return (b, Some(s));
    }
    (name, None)
}

fn letter(base: &str) -> String {
    if GREEK.contains(&base) {
        format!(r"\{base}")
    } else if base.chars().count() == 1 {
        base.to_string()
    } else {
        format!(r"\mathrm{{{base}}}")
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::compile::eval_once;

    fn check_equal(a: &Expr, b: &Expr, names: &[&str]) {
        // Equal at pseudo-random points (a fixed sequence: reproducible).
        let mut seed = 0x2545F4914F6CDD1D_u64;
        for _ in 0..50 {
            let vals: Vec<f64> = names
                .iter()
                .map(|_| {
                    seed ^= seed << 13;
                    seed ^= seed >> 7;
                    seed ^= seed << 17;
                    0.2 + 1.6 * (seed % 10_000) as f64 / 10_000.0
                })
                .collect();
            let look = |n: &str| names.iter().position(|m| *m == n).map(|i| vals[i]);
            let (x, y) = (eval_once(a, &look).unwrap(), eval_once(b, &look).unwrap());
            assert!(
                (x - y).abs() <= 1e-10 * (1.0 + x.abs()),
                "{a} = {x} but {b} = {y} at {vals:?}"
            );
        }
    }

    #[test]
    fn simplified_forms_are_equal_to_the_originals() {
        let names = ["a", "b", "c", "x", "y", "m", "l"];
        for text in [
            "0.5*m*(l*x)^2 + 0.5*m*(l*y*cos(a))^2 - m*9.81*l*cos(a)",
            "(x + y)^3 - (x - y)^2/(x + 1)",
            "sin(a)*cos(b) - cos(a)*sin(b) + cos(a)*cos(b) - sin(a)*sin(b)",
            "m*l^2*(sin(a)^2 + cos(a)^2)*x + sqrt(x*y)^2",
            "x/(y*x) - 1/y + exp(-x)*ln(y)",
            "((x*y)^0.5)^2 + (x^2)^1.5 - a^b",
        ] {
            let e = Expr::parse(text).unwrap();
            check_equal(&e, &simplify(&e), &names);
        }
    }

    #[test]
    fn identities_and_cancellations() {
        let s = |t: &str| simplify(&Expr::parse(t).unwrap()).to_string();
        assert_eq!(s("x - x + 0*y"), "0");
        assert_eq!(s("x/(y*x)"), "1/y");
        assert_eq!(s("sin(a)*cos(b) - cos(a)*sin(b)"), "sin(a - b)");
        assert_eq!(s("cos(b)*sin(a) - sin(b)*cos(a)"), "sin(a - b)");
        assert_eq!(s("cos(a)*sin(b) - sin(a)*cos(b)"), "-sin(a - b)");
        assert_eq!(s("cos(a)*cos(b) - sin(a)*sin(b)"), "cos(a + b)");
        assert_eq!(s("m*(l*sin(a)*x)^2 + m*(l*cos(a)*x)^2"), "l^2*m*x^2");
    }

    #[test]
    fn a_huge_expression_is_left_partly_simplified_not_hung() {
        // (x1 + … + x30)^4 would expand to ~46,000 terms; the work is bounded and the
        // answer is still equal to the input.
        let names: Vec<String> = (1..=30).map(|i| format!("x{i}")).collect();
        let text = format!("({})^4 - ({})^4", names.join(" + "), names.join(" + "));
        let e = Expr::parse(&text).unwrap();
        let s = simplify(&e);
        let refs: Vec<&str> = names.iter().map(String::as_str).collect();
        check_equal(&e, &s, &refs);
    }

    #[test]
    fn latex_names() {
        assert_eq!(latex_name("thetadot"), r"\dot{\theta}");
        assert_eq!(latex_name("theta2''"), r"\ddot{\theta}_{2}");
        assert_eq!(latex_name("x_B"), "x_{B}");
        assert_eq!(latex_name("Rdot"), r"\dot{R}");
        assert_eq!(latex_name("k"), "k");
    }
}
