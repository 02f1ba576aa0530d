//! "Check my equations": a student's typed equations of motion against a reference (a
//! Lagrangian model, a built-in activity's model, or anyone's model file).
//!
//! Both right-hand sides are evaluated at many random states, times and parameter values,
//! and every state's derivative is compared. Two sets of equations that are the same
//! function of the state agree to rounding at every point however differently they are
//! written; a wrong sign, factor or term shows at almost every random point. The points
//! come from a fixed seed, so a check is reproducible.
//!
//! Where the points lie matters as much as how many there are. A student's mistake is
//! often right for one sign: `-c/m*ydot^2` is the drag `-c/m*ydot*abs(ydot)` while the
//! body rises, `-k*abs(x)` is `-k*x` while x < 0. So the states are drawn in three
//! regimes, in turn ([`Regime`]): around the start state with its signs (a quarter of the
//! points), at the start state's magnitudes with random signs (a quarter), and far from
//! it with random signs and magnitudes from 1/100 to 100 times each state's scale (half).
//! Parameters keep their magnitude within ±50 % of the default and take either sign
//! unless their `range` (in either model) forbids it: a mass with `range = [0, inf]`
//! stays positive.
//!
//! A point where the reference is not finite (R = 0, a square root of a negative
//! parameter) is left out, and so is one where only yours is not (a singular mass matrix
//! of implicit equations, `sqrt(k/m)` at a negative m): both are counted and reported,
//! and a check with fewer than half of its points compared is refused, naming the first
//! state where yours was not finite and why.
//!
//! States and parameters are matched by name (the names of the activity or reference
//! file). Parameters that only one side has are held at their defaults and listed.

use crate::Model;
use crate::expr::Expr;
use crate::limits::exhausted_message;
use dynlab_core::budget::Exhausted;
use std::fmt;

/// How many points and how far from the defaults.
#[derive(Debug, Clone, Copy)]
pub struct CheckOptions {
    /// Number of random points.
    pub samples: usize,
    /// Parameters are drawn from ±default × [1 − spread, 1 + spread] (both signs where
    /// their ranges allow).
    pub spread: f64,
    /// Far points take each state's magnitude from 10^−decades to 10^decades times its
    /// scale (its start value's magnitude, or 1 SI unit when that is zero).
    pub decades: f64,
    /// Two derivatives a and b agree when |a − b| ≤ tolerance · (|a| + |b| + s/1000),
    /// s the reference's typical size for that equation (its root mean square over the
    /// points).
    pub tolerance: f64,
    /// Seed of the point sequence.
    pub seed: u64,
}

impl Default for CheckOptions {
    fn default() -> Self {
        CheckOptions {
            samples: 1000,
            spread: 0.5,
            decades: 2.0,
            tolerance: 1e-9,
            seed: 0x9E37_79B9_7F4A_7C15,
        }
    }
}

/// Why two models cannot be compared.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{0}")]
pub struct CheckError(pub String);

/// One equation's comparison.
#[derive(Debug, Clone, serde::Serialize)]
pub struct EquationCheck {
    /// The student's left side (`R''`, `x'`).
    pub equation: String,
    /// Largest relative difference over the points (see [`CheckOptions::tolerance`]; at
    /// most 1, for values of opposite sign).
    pub max_relative_difference: f64,
    /// Within the tolerance everywhere.
    pub agrees: bool,
}

/// Where the student's equations differ from the reference's: of the points where they
/// disagree, one in the regime nearest the start state ([`Regime`]), there the one where
/// they differ most, and the equation that differs most at it.
#[derive(Debug, Clone, serde::Serialize)]
pub struct Worst {
    /// The equation that differs most there.
    pub equation: String,
    /// Time, s.
    pub t: f64,
    /// The state, by name, with units.
    pub state: Vec<(String, f64, String)>,
    /// The parameter values used there (the varied ones), with units.
    pub params: Vec<(String, f64, String)>,
    /// The student's value of that derivative.
    pub yours: f64,
    /// The reference's.
    pub reference: f64,
    /// Its unit.
    pub unit: String,
}

/// A point where your equations are not finite although the reference's are.
#[derive(Debug, Clone, serde::Serialize)]
pub struct NotFinite {
    /// Time, s.
    pub t: f64,
    /// The state, by name, with units.
    pub state: Vec<(String, f64, String)>,
    /// The parameter values used there (the varied ones), with units.
    pub params: Vec<(String, f64, String)>,
    /// Which of your equations, and what went wrong in it ("division by zero").
    pub why: String,
}

impl fmt::Display for NotFinite {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let list = |v: &[(String, f64, String)]| {
            v.iter()
                .map(|(n, v, u)| format!("{n} = {}", with_unit(*v, u)))
                .collect::<Vec<_>>()
                .join(", ")
        };
        write!(f, "t = {:.6} s, {}", self.t, list(&self.state))?;
        if !self.params.is_empty() {
            write!(f, "; {}", list(&self.params))?;
        }
        write!(f, ": {}", self.why)
    }
}

/// Where the states of a point are drawn (each non-angle state independently; angles
/// are anywhere in a turn in every regime).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Regime {
    /// Between 0.1 and 1.9 times the start value, with its sign (±1 SI unit when it is
    /// zero): where the motion begins.
    Start,
    /// The start value's magnitude × [0.1, 1.9], of either sign: the same scale, the
    /// other side of zero (a body falling instead of rising).
    Mirrored,
    /// Either sign, magnitude log-uniform from 10^−decades to 10^decades times the
    /// state's scale: far from the start, small and large.
    Far,
}

impl Regime {
    /// The regime of point number `k`: Start, Mirrored, Far, Far, Start, …
    pub fn of_point(k: usize) -> Regime {
        match k % 4 {
            0 => Regime::Start,
            1 => Regime::Mirrored,
            _ => Regime::Far,
        }
    }
}

/// The verdict.
#[derive(Debug, Clone, serde::Serialize)]
pub struct CheckReport {
    /// Every equation agrees at every point.
    pub agree: bool,
    /// For a constrained model: whose constraints every point was moved onto ("the
    /// reference's" or "yours"), and their names.
    pub on_constraints: Option<String>,
    /// Points compared.
    pub points: usize,
    /// Points left out because the reference's equations are not finite there (a
    /// singular configuration such as R = 0).
    pub skipped: usize,
    /// Points left out because yours are not finite there while the reference's are
    /// (a singular mass matrix, `sqrt(k/m)` at a negative m).
    pub skipped_yours: usize,
    /// The first of those points, and why yours is not finite there.
    pub yours_not_finite: Option<NotFinite>,
    /// One per student equation, in state order.
    pub equations: Vec<EquationCheck>,
    /// Where they differ most (None when they agree).
    pub worst: Option<Worst>,
    /// Parameters varied at random.
    pub varied: Vec<String>,
    /// Parameters only the student's model has (held at their defaults).
    pub only_yours: Vec<String>,
    /// Parameters only the reference has (held at their defaults).
    pub only_reference: Vec<String>,
}

/// One compared point: where, and both sides' derivatives (in the reference's order).
struct Point {
    regime: Regime,
    t: f64,
    y: Vec<f64>,
    params: Vec<(String, f64)>,
    yours: Vec<f64>,
    reference: Vec<f64>,
}

/// A small, fast, reproducible generator (xorshift64*).
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        let v = self.0.wrapping_mul(0x2545_F491_4F6C_DD1D);
        (v >> 11) as f64 / (1u64 << 53) as f64
    }

    fn between(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }

    /// +1 or −1, evenly.
    fn sign(&mut self) -> f64 {
        if self.next() < 0.5 { -1.0 } else { 1.0 }
    }
}

/// A state's value at a random point: see [`Regime`].
fn state_value(rng: &mut Rng, regime: Regime, angle: bool, y0: f64, decades: f64) -> f64 {
    if angle {
        return rng.between(-std::f64::consts::PI, std::f64::consts::PI);
    }
    match regime {
        Regime::Start if y0 != 0.0 => y0 * rng.between(0.1, 1.9),
        Regime::Start | Regime::Mirrored if y0 == 0.0 => rng.between(-1.0, 1.0),
        Regime::Start | Regime::Mirrored => rng.sign() * y0.abs() * rng.between(0.1, 1.9),
        Regime::Far => {
            let scale = if y0 == 0.0 { 1.0 } else { y0.abs() };
            rng.sign() * scale * 10f64.powf(rng.between(-decades, decades))
        }
    }
}

/// A parameter's value at a random point: magnitude |default| × [1 − spread, 1 + spread]
/// ([−1, 1] when the default is zero), of either sign where `range` allows it. When the
/// range excludes that whole band, a value of the band clamped into the range.
fn parameter_value(rng: &mut Rng, default: f64, range: [f64; 2], spread: f64) -> f64 {
    let (small, big) = if default == 0.0 {
        (0.0, 1.0)
    } else {
        (
            default.abs() * (1.0 - spread),
            default.abs() * (1.0 + spread),
        )
    };
    let [lo, hi] = range;
    let positive = (small.max(lo), big.min(hi));
    let negative = ((-big).max(lo), (-small).min(hi));
    let fits = |(a, b): (f64, f64)| a <= b;
    let band = match (fits(positive), fits(negative)) {
        (true, true) if rng.next() < 0.5 => negative,
        (true, _) => positive,
        (false, true) => negative,
        (false, false) => {
            let v = default * rng.between(1.0 - spread, 1.0 + spread);
            return v.clamp(lo, hi);
        }
    };
    rng.between(band.0, band.1)
}

/// The range both models allow parameter `name` (unbounded when neither gives one).
fn shared_range(a: &Model, b: &Model, name: &str) -> [f64; 2] {
    let of = |m: &Model| {
        m.params
            .iter()
            .find(|p| p.name == name)
            .and_then(|p| p.range)
            .unwrap_or([f64::NEG_INFINITY, f64::INFINITY])
    };
    let ([a0, a1], [b0, b1]) = (of(a), of(b));
    let both = [a0.max(b0), a1.min(b1)];
    // Ranges that do not meet: the reference's (`b`) decides.
    if both[0] <= both[1] { both } else { [b0, b1] }
}

/// Is `name` one of the parameters a model makes for its run rather than its equations:
/// `t_end`, `t0`, or an initial value written as a number (`R0` for `R = "0.75 m"`,
/// `x1_0` for `x1`)?
fn is_run_parameter(m: &Model, name: &str) -> bool {
    name == "t_end"
        || (name == "t0" && m.has_start_time)
        || m.states
            .iter()
            .any(|s| s.initial.text == name && crate::model::start_value_name(&s.name) == name)
}

/// Moves a point onto a constrained model's constraints g(q, t) = 0 and their rates
/// ġ = J q̇ + ∂g/∂t = 0: positions by Gauss–Newton steps of least length,
/// q ← q − Jᵀ(JJᵀ)⁻¹g, then velocities by the projection v ← v − Jᵀ(JJᵀ)⁻¹(Jv + ∂g/∂t).
/// On the constraints the multipliers' system is the same however g is written (its
/// Baumgarte terms vanish there), so two ways of writing a constraint agree.
struct Projection {
    /// g (m), J (m × n, row major) and ∂g/∂t (m), of t, the state and the parameters.
    program: crate::compile::Program,
    regs: Vec<f64>,
    n: usize,
    m: usize,
    /// Whose constraints: the reference's (true) or yours.
    on_reference: bool,
}

impl Projection {
    fn new(model: &Model, on_reference: bool) -> Result<Projection, Exhausted> {
        let lag = model.lagrange.as_ref().expect("a constrained model");
        let mut exprs: Vec<Expr> = lag.constraints.iter().map(|c| c.value.clone()).collect();
        for c in &lag.constraints {
            exprs.extend(c.gradient.iter().cloned());
        }
        exprs.extend(lag.constraints.iter().map(|c| c.partial_t.clone()));
        let program = model.program_of_parameters(&exprs)?;
        Ok(Projection {
            regs: program.registers(),
            program,
            n: lag.n(),
            m: lag.constraints.len(),
            on_reference,
        })
    }

    /// Moves state `z` (the model's own order) at time `t` onto the constraints for
    /// parameter values `params`; false when it does not get there.
    fn project(&mut self, t: f64, z: &mut [f64], params: &[f64]) -> bool {
        let (n, m) = (self.n, self.m);
        let mut out = vec![0.0; 2 * m + m * n];
        let mut inputs: Vec<f64> = Vec::with_capacity(z.len() + params.len());
        let mut eval = |z: &[f64], out: &mut [f64]| {
            inputs.clear();
            inputs.extend_from_slice(z);
            inputs.extend_from_slice(params);
            self.program.eval(t, &inputs, &mut self.regs, out);
        };
        // (JJᵀ)⁻¹ r, then Jᵀ of it, for the J in `out`.
        let correction = |out: &[f64], r: &[f64]| -> Option<Vec<f64>> {
            let j = &out[m..m + m * n];
            let mut block = vec![0.0; m * m + m];
            for a in 0..m {
                for b in 0..m {
                    block[a * m + b] = (0..n).map(|k| j[a * n + k] * j[b * n + k]).sum();
                }
                block[m * m + a] = r[a];
            }
            crate::compile::solve_in_place(&mut block, m);
            let mu = &block[m * m..];
            let dq: Vec<f64> = (0..n)
                .map(|k| (0..m).map(|a| j[a * n + k] * mu[a]).sum())
                .collect();
            dq.iter().all(|v| v.is_finite()).then_some(dq)
        };
        let mut converged = false;
        for _ in 0..60 {
            eval(z, &mut out);
            let g = out[..m].to_vec();
            let Some(dq) = correction(&out, &g) else {
                return false;
            };
            let size = z[..n].iter().fold(1.0_f64, |s, v| s.max(v.abs()));
            for (q, d) in z[..n].iter_mut().zip(&dq) {
                *q -= d;
            }
            if dq.iter().all(|d| d.abs() <= 1e-14 * size) {
                converged = true;
                break;
            }
        }
        if !converged {
            return false;
        }
        eval(z, &mut out);
        let rate: Vec<f64> = (0..m)
            .map(|a| {
                let j = &out[m + a * n..m + (a + 1) * n];
                j.iter().zip(&z[n..2 * n]).map(|(d, v)| d * v).sum::<f64>() + out[m + m * n + a]
            })
            .collect();
        let Some(dv) = correction(&out, &rate) else {
            return false;
        };
        for (v, d) in z[n..2 * n].iter_mut().zip(&dv) {
            *v -= d;
        }
        z.iter().all(|v| v.is_finite())
    }
}

/// Checks `yours` against `reference`.
pub fn check(
    yours: &Model,
    reference: &Model,
    opts: &CheckOptions,
) -> Result<CheckReport, CheckError> {
    if opts.samples == 0 {
        return Err(CheckError("samples must be at least 1".into()));
    }
    // States by name.
    let names = |m: &Model| m.states.iter().map(|s| s.name.clone()).collect::<Vec<_>>();
    let (mine, theirs) = (names(yours), names(reference));
    let missing: Vec<&String> = theirs.iter().filter(|n| !mine.contains(n)).collect();
    let extra: Vec<&String> = mine.iter().filter(|n| !theirs.contains(n)).collect();
    if !missing.is_empty() || !extra.is_empty() {
        let list = |v: &[&String]| v.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ");
        let mut msg = format!(
            "the two models do not have the same states: yours are {}, the reference's {} ({})",
            mine.join(", "),
            theirs.join(", "),
            reference.id
        );
        if !extra.is_empty() {
            msg += &format!("; the reference has no {}", list(&extra));
        }
        if !missing.is_empty() {
            msg += &format!("; yours has no {}", list(&missing));
        }
        msg += ". Name the states as the reference does (the velocity of x is xdot, and x'' = ... makes both)";
        return Err(CheckError(msg));
    }
    let order: Vec<usize> = theirs
        .iter()
        .map(|n| mine.iter().position(|m| m == n).unwrap_or(0))
        .collect();

    // Parameters: those the equations use, shared ones varied.
    let params = |m: &Model| -> Vec<String> {
        m.params
            .iter()
            .map(|p| p.name.clone())
            .filter(|n| !is_run_parameter(m, n))
            .collect()
    };
    let (pm, pr) = (params(yours), params(reference));
    let varied: Vec<String> = pm.iter().filter(|n| pr.contains(n)).cloned().collect();
    let only_yours: Vec<String> = pm.iter().filter(|n| !pr.contains(n)).cloned().collect();
    let only_reference: Vec<String> = pr.iter().filter(|n| !pm.contains(n)).cloned().collect();

    let t_end = reference
        .params
        .iter()
        .find(|p| p.name == "t_end")
        .map_or(10.0, |p| p.value);
    let t_start = reference.start_time(&reference.default_values());
    let initial_ref = reference
        .initial_state(&reference.default_values())
        .map_err(|e| CheckError(format!("the reference's initial state: {e}")))?;

    // Each side is compiled once, with its parameters as inputs, and evaluated at every
    // point: compiling per point (parameters folded in) cost more than evaluating, and
    // for a big derived model made a check take minutes.
    let stopped = |e: Exhausted| CheckError(exhausted_message(&e, "checking the equations"));
    let right_sides =
        |m: &Model| -> Vec<Expr> { m.equations.iter().map(|e| e.rhs.expr.clone()).collect() };
    let ref_program = reference
        .program_of_parameters(&right_sides(reference))
        .map_err(stopped)?;
    let my_program = yours
        .program_of_parameters(&right_sides(yours))
        .map_err(stopped)?;
    let (mut ref_regs, mut my_regs) = (ref_program.registers(), my_program.registers());
    // For a model with constraints, every point is moved onto them (the reference's, or
    // yours when only yours has any): off them the two sides solve different systems.
    let constrained = |m: &Model| {
        m.lagrange
            .as_ref()
            .is_some_and(|l| !l.constraints.is_empty())
    };
    let mut projection = if constrained(reference) {
        Some(Projection::new(reference, true).map_err(stopped)?)
    } else if constrained(yours) {
        Some(Projection::new(yours, false).map_err(stopped)?)
    } else {
        None
    };
    // For each of your states, its place in the reference's order.
    let order_mine: Vec<usize> = mine
        .iter()
        .map(|n| theirs.iter().position(|t| t == n).unwrap_or(0))
        .collect();
    // The inputs after t: the state, then every parameter.
    let mut inputs: Vec<f64> = Vec::new();

    let n = theirs.len();
    let mut rng = Rng(opts.seed.max(1));
    let mut samples: Vec<Point> = Vec::new();
    let (mut skipped, mut skipped_yours) = (0, 0);
    let mut yours_not_finite: Option<NotFinite> = None;
    let ranges: Vec<[f64; 2]> = varied
        .iter()
        .map(|name| shared_range(yours, reference, name))
        .collect();
    let unit_of = |name: &str| -> String {
        reference
            .params
            .iter()
            .find(|p| p.name == name)
            .map(|p| p.dimension.si_unit().to_string())
            .unwrap_or_default()
    };
    let named_state = |y: &[f64]| -> Vec<(String, f64, String)> {
        reference
            .states
            .iter()
            .zip(y)
            .map(|(s, v)| (s.name.clone(), *v, s.unit.clone()))
            .collect()
    };
    let named_params = |p: &[(String, f64)]| -> Vec<(String, f64, String)> {
        p.iter().map(|(n, v)| (n.clone(), *v, unit_of(n))).collect()
    };
    // Points are drawn until `samples` are compared, or eight times as many were tried
    // (a reference that is not finite on much of the space, such as sqrt(x) at both
    // signs of x, still gets its points).
    let attempts = opts.samples.saturating_mul(8);
    for attempt in 0..attempts {
        if samples.len() == opts.samples {
            break;
        }
        if attempt.is_multiple_of(8) {
            dynlab_core::budget::check().map_err(stopped)?;
        }
        // Parameters.
        let mut chosen: Vec<(String, f64)> = Vec::new();
        for (name, range) in varied.iter().zip(&ranges) {
            let default = reference
                .params
                .iter()
                .find(|p| &p.name == name)
                .map_or(1.0, |p| p.value);
            let v = parameter_value(&mut rng, default, *range, opts.spread);
            chosen.push((name.clone(), v));
        }
        let values = |m: &Model| -> Vec<f64> {
            m.params
                .iter()
                .map(|p| {
                    chosen
                        .iter()
                        .find(|(n, _)| *n == p.name)
                        .map_or(p.value, |(_, v)| *v)
                })
                .collect()
        };
        let regime = Regime::of_point(attempt);
        let mut y: Vec<f64> = reference
            .states
            .iter()
            .zip(&initial_ref)
            .map(|(s, &y0)| state_value(&mut rng, regime, s.unit == "rad", y0, opts.decades))
            .collect();
        let t = rng.between(t_start, t_end);
        // A constrained model's equations hold on its constraints: move the point there.
        if let Some(p) = &mut projection {
            let fits = if p.on_reference {
                p.project(t, &mut y, &values(reference))
            } else {
                let mut z: Vec<f64> = order_mine.iter().map(|&i| y[i]).collect();
                let fits = p.project(t, &mut z, &values(yours));
                for (k, &i) in order_mine.iter().enumerate() {
                    y[i] = z[k];
                }
                fits
            };
            if !fits {
                skipped += 1;
                continue;
            }
        }
        let mut dr = vec![0.0; n];
        inputs.clear();
        inputs.extend_from_slice(&y);
        inputs.extend(values(reference));
        ref_program.eval(t, &inputs, &mut ref_regs, &mut dr);
        if dr.iter().any(|v| !v.is_finite()) {
            skipped += 1;
            continue;
        }
        let y_mine: Vec<f64> = (0..n)
            .map(|k| y[theirs.iter().position(|t| *t == mine[k]).unwrap_or(0)])
            .collect();
        let mut dm_own = vec![0.0; n];
        inputs.clear();
        inputs.extend_from_slice(&y_mine);
        inputs.extend(values(yours));
        my_program.eval(t, &inputs, &mut my_regs, &mut dm_own);
        if dm_own.iter().any(|v| !v.is_finite()) {
            skipped_yours += 1;
            if yours_not_finite.is_none() {
                let why = match my_program.diagnose(t, &inputs) {
                    Some(fault) => format!(
                        "{}: {}",
                        yours
                            .equations
                            .get(fault.output)
                            .map_or("?", |e| e.lhs.as_str()),
                        fault.what
                    ),
                    None => "a value is not finite".to_string(),
                };
                yours_not_finite = Some(NotFinite {
                    t,
                    state: named_state(&y),
                    params: named_params(&chosen),
                    why,
                });
            }
            continue;
        }
        // In the reference's order.
        let dm: Vec<f64> = order.iter().map(|&k| dm_own[k]).collect();
        samples.push(Point {
            regime,
            t,
            y,
            params: chosen,
            yours: dm,
            reference: dr,
        });
    }
    let tried = samples.len() + skipped + skipped_yours;
    if samples.len() < opts.samples.div_ceil(2) {
        let mut msg = format!(
            "only {} of {tried} random points could be compared (at least {} are needed): the reference's equations are not finite at {skipped}",
            samples.len(),
            opts.samples.div_ceil(2)
        );
        if let Some(nf) = &yours_not_finite {
            msg +=
                &format!(", yours at {skipped_yours} where the reference's are; the first: {nf}");
        }
        return Err(CheckError(msg));
    }

    // Typical size of each reference derivative: its root mean square.
    let rms: Vec<f64> = (0..n)
        .map(|i| {
            let s: f64 = samples.iter().map(|p| p.reference[i].powi(2)).sum();
            (s / samples.len() as f64).sqrt().max(f64::MIN_POSITIVE)
        })
        .collect();
    let mut max_rel = vec![0.0_f64; n];
    // The point shown: of those that disagree, one in the regime nearest the start
    // (a student learns more from ydot = −15 m/s than from −1900 m/s), there the one
    // that differs most, and the equation that differs most at it.
    let rank = |r: Regime| match r {
        Regime::Start => 0,
        Regime::Mirrored => 1,
        Regime::Far => 2,
    };
    let mut worst: Option<(usize, usize, f64)> = None;
    for (k, p) in samples.iter().enumerate() {
        for i in 0..n {
            // Relative to the two values, with a floor of a thousandth of the typical
            // size where both are near zero (rounding there is relative to the terms,
            // which are of the typical size).
            let (a, b) = (p.yours[i], p.reference[i]);
            // Halved so that two values near the largest float do not overflow.
            let (a, b) = (a / 2.0, b / 2.0);
            let d = (a - b).abs() / (a.abs() + b.abs() + 0.5e-3 * rms[i]);
            max_rel[i] = max_rel[i].max(d);
            let better = |w: (usize, usize, f64)| {
                let (now, then) = (rank(p.regime), rank(samples[w.0].regime));
                now < then || (now == then && d > w.2)
            };
            if d > opts.tolerance && worst.is_none_or(better) {
                worst = Some((k, i, d));
            }
        }
    }
    let lhs = |i: usize| {
        let k = order[i];
        yours.equations[k].lhs.clone()
    };
    let equations: Vec<EquationCheck> = (0..n)
        .map(|i| EquationCheck {
            equation: lhs(i),
            max_relative_difference: max_rel[i],
            agrees: max_rel[i] <= opts.tolerance,
        })
        .collect();
    let agree = equations.iter().all(|e| e.agrees);
    let worst = match worst {
        Some((k, i, _)) if !agree => {
            let p = &samples[k];
            let unit = rate_unit(&reference.states[i].unit);
            Some(Worst {
                equation: lhs(i),
                t: p.t,
                state: named_state(&p.y),
                params: named_params(&p.params),
                yours: p.yours[i],
                reference: p.reference[i],
                unit,
            })
        }
        _ => None,
    };
    let on_constraints = projection.as_ref().map(|p| {
        let (whose, m) = if p.on_reference {
            ("the reference's", reference)
        } else {
            ("your", yours)
        };
        let names: Vec<&str> = m
            .lagrange
            .iter()
            .flat_map(|l| &l.constraints)
            .map(|c| c.name.as_str())
            .collect();
        format!("{whose} constraints ({})", names.join(", "))
    });
    Ok(CheckReport {
        on_constraints,
        agree,
        points: samples.len(),
        skipped,
        skipped_yours,
        yours_not_finite,
        equations,
        worst,
        varied,
        only_yours,
        only_reference,
    })
}

/// The unit of a quantity's rate: m → m/s, m/s → m/s², rad/s → rad/s².
fn rate_unit(unit: &str) -> String {
    match unit {
        "" => String::new(),
        u => match u.strip_suffix("/s") {
            Some(base) => format!("{base}/s²"),
            None => format!("{u}/s"),
        },
    }
}

fn with_unit(v: f64, unit: &str) -> String {
    if unit.is_empty() {
        format!("{v:.6}")
    } else {
        format!("{v:.6} {unit}")
    }
}

impl fmt::Display for CheckReport {
    /// The report as the command line prints it.
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "{} random points (t; the states near their start values, at the same scale of either sign, and far: 1/100 to 100 times their scale, either sign; the parameters {} varied ±50 %, of either sign where their ranges allow){}",
            self.points,
            if self.varied.is_empty() {
                "(none)".to_string()
            } else {
                self.varied.join(", ")
            },
            if self.skipped > 0 {
                format!(
                    "; {} points where the reference is not finite{} left out",
                    self.skipped,
                    if self.on_constraints.is_some() {
                        " or that could not be moved onto the constraints"
                    } else {
                        ""
                    }
                )
            } else {
                String::new()
            }
        )?;
        if let Some(c) = &self.on_constraints {
            writeln!(
                f,
                "each point moved onto {c} and its velocities along them (where the equations of a constrained model hold)"
            )?;
        }
        if let Some(nf) = &self.yours_not_finite {
            writeln!(
                f,
                "  {} points where yours is not finite but the reference is were left out; the first: {nf}",
                self.skipped_yours
            )?;
        }
        for e in &self.equations {
            writeln!(
                f,
                "  {:<12} {:<9} largest relative difference {:.1e}",
                e.equation,
                if e.agrees { "agrees" } else { "DISAGREES" },
                e.max_relative_difference
            )?;
        }
        if !self.only_yours.is_empty() {
            writeln!(
                f,
                "  only in yours (held at their defaults): {}",
                self.only_yours.join(", ")
            )?;
        }
        if !self.only_reference.is_empty() {
            writeln!(
                f,
                "  only in the reference (held at their defaults): {}",
                self.only_reference.join(", ")
            )?;
        }
        match &self.worst {
            None => writeln!(f, "agree: your equations are the reference's.")?,
            Some(w) => {
                writeln!(
                    f,
                    "disagree: {} is off, for example here (of the points where it is off, one nearest the start state):",
                    w.equation
                )?;
                let state: Vec<String> = w
                    .state
                    .iter()
                    .map(|(n, v, u)| format!("{n} = {}", with_unit(*v, u)))
                    .collect();
                writeln!(f, "  t = {:.6} s, {}", w.t, state.join(", "))?;
                if !w.params.is_empty() {
                    let params: Vec<String> = w
                        .params
                        .iter()
                        .map(|(n, v, u)| format!("{n} = {}", with_unit(*v, u)))
                        .collect();
                    writeln!(f, "  {}", params.join(", "))?;
                }
                writeln!(
                    f,
                    "  yours: {} = {}\n  reference: {} = {}",
                    w.equation,
                    with_unit(w.yours, &w.unit),
                    w.equation,
                    with_unit(w.reference, &w.unit)
                )?;
            }
        }
        Ok(())
    }
}
