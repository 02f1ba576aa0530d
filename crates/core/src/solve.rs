//! The integration driver: one loop for every method; fixed and adaptive runs differ only
//! in how the next step size is chosen.
//!
//! Adaptive step control is Hairer's, as in `dopri5.f` and `dop853.f` (HNW I §II.4 and the
//! codes' documentation): the stabilised controller
//! `h_new = h / clamp(err^(1/(q+1) − 0.75β) / err_old^β / safety, 1/fac_max, 1/fac_min)`,
//! no growth right after a rejection, the step stretched onto t_end when it would end
//! within 1 % of it, and the initial step of `HINIT`. Fixed-step runs take the steps
//! t_k = t0 + k·dt, the last one shortened to end on t_end.

use crate::SolveError;
use crate::events::{Action, Event, EventHit, brent};
use crate::options::{Method, Options, Tolerance};
use crate::rk::{self, RkScheme, Tols};
use crate::solution::{Dense, Solution, Stats, Status, eval_nested};
use crate::system::{State, System};
use crate::tableau::{ErrorEstimate, Tableau};
use crate::verlet::VerletScheme;

/// What the driver needs of a one-step method.
pub(crate) trait Scheme<S: State> {
    /// Number of coefficient vectors of the interpolant of one step.
    fn ncoef(&self) -> usize;
    /// Where f(t_n, y_n) lives (set by the driver at the start).
    fn f0_mut(&mut self) -> &mut S;
    /// f(t_{n+1}, y_{n+1}) after [`Scheme::finish`].
    fn fnew(&self) -> &S;
    /// Computes y_{n+1}; returns the scaled error norm (0 for fixed-step schemes), which
    /// is not finite when a stage was.
    #[allow(clippy::too_many_arguments)]
    fn attempt<Sys: System>(
        &mut self,
        sys: &Sys,
        t: f64,
        h: f64,
        y: &S,
        ynew: &mut S,
        tol: Tols<'_>,
        n_rhs: &mut usize,
    ) -> Result<f64, SolveError>;
    /// After acceptance: f(t_{n+1}, y_{n+1}).
    fn finish<Sys: System>(&mut self, sys: &Sys, t_new: f64, ynew: &S, n_rhs: &mut usize);
    /// Interpolation coefficients of the accepted step, `ncoef × n` numbers.
    #[allow(clippy::too_many_arguments)]
    fn dense<Sys: System>(
        &mut self,
        sys: &Sys,
        t: f64,
        h: f64,
        y: &S,
        ynew: &S,
        out: &mut [f64],
        n_rhs: &mut usize,
    );
    /// f(t_{n+1}, y_{n+1}) becomes the next step's f(t_n, y_n).
    fn advance(&mut self);
    /// True when the stage sums are a large part of the solver's own work, so that the
    /// step loop gains from a copy compiled for wider vectors (see [`Ctx::run`]).
    const WIDE: bool = false;
}

/// Solves `y' = f(t, y)`, `y(t0) = y0` on `[t0, t_end]`, watching `events`.
///
/// ```
/// use dynlab_core::{solve, FnSystem, Options, Method, Event, Direction};
/// // A ball dropped from H = 2 m hits the ground at sqrt(2H/g).
/// let g = 9.81;
/// let ball = FnSystem::new(2, move |_t, y: &[f64], dy: &mut [f64]| { dy[0] = y[1]; dy[1] = -g; });
/// let ground = Event::stop("ground", Direction::Falling, |_t, y: &[f64]| y[0]);
/// let sol = solve(&ball, (0.0, 10.0), [2.0, 0.0], &Options::method(Method::Dopri5), &[ground]).unwrap();
/// assert!((sol.t_end() - (2.0 * 2.0 / g).sqrt()).abs() < 1e-12);
/// ```
pub fn solve<Sys: System, S: State>(
    sys: &Sys,
    span: (f64, f64),
    y0: S,
    opts: &Options,
    events: &[Event<'_>],
) -> Result<Solution, SolveError> {
    solve_on(sys, span, y0, opts, events, true)
}

/// [`solve`], with `allow_wide` saying whether the step loop may run its AVX2 copy.
fn solve_on<Sys: System, S: State>(
    sys: &Sys,
    (t0, t_end): (f64, f64),
    y0: S,
    opts: &Options,
    events: &[Event<'_>],
    allow_wide: bool,
) -> Result<Solution, SolveError> {
    let n = validate(sys, t0, t_end, y0.as_slice(), opts)?;
    let atol = opts.atol.expand(n);
    let rtol = opts.rtol.expand(n);
    let tols = match (&opts.atol, &opts.rtol) {
        (&Tolerance::Scalar(atol), &Tolerance::Scalar(rtol)) => Tols::Scalar { atol, rtol },
        _ => Tols::PerComponent {
            atol: &atol,
            rtol: &rtol,
        },
    };
    let ctx = Ctx {
        sys,
        t0,
        t_end,
        opts,
        events,
        atol: &atol,
        rtol: &rtol,
        tols,
        allow_wide,
    };
    match opts.method {
        Method::Euler => ctx.run(
            RkScheme::<rk::Euler, S>::new(&y0),
            rk_control::<rk::Euler>(opts),
            y0,
        ),
        Method::Heun => ctx.run(
            RkScheme::<rk::Heun, S>::new(&y0),
            rk_control::<rk::Heun>(opts),
            y0,
        ),
        Method::Midpoint => ctx.run(
            RkScheme::<rk::Midpoint, S>::new(&y0),
            rk_control::<rk::Midpoint>(opts),
            y0,
        ),
        Method::Rk4 => ctx.run(
            RkScheme::<rk::Rk4, S>::new(&y0),
            rk_control::<rk::Rk4>(opts),
            y0,
        ),
        Method::Bs23 => ctx.run(
            RkScheme::<rk::Bs23, S>::new(&y0),
            rk_control::<rk::Bs23>(opts),
            y0,
        ),
        Method::Dopri5 => ctx.run(
            RkScheme::<rk::Dopri5, S>::new(&y0),
            rk_control::<rk::Dopri5>(opts),
            y0,
        ),
        Method::Dop853 => ctx.run(
            RkScheme::<rk::Dop853, S>::new(&y0),
            rk_control::<rk::Dop853>(opts),
            y0,
        ),
        Method::Verlet => {
            let velocity_dependent = sys.second_order().is_some_and(|s| s.velocity_dependent);
            ctx.run(
                VerletScheme::new(&y0, velocity_dependent),
                Control::Fixed,
                y0,
            )
        }
    }
}

/// How step sizes are chosen.
#[derive(Debug, Clone, Copy)]
enum Control {
    Fixed,
    Adaptive { tab: &'static Tableau },
}

fn rk_control<M: rk::Rk>(opts: &Options) -> Control {
    if opts.dt.is_some() || !M::T.is_adaptive() {
        Control::Fixed
    } else {
        Control::Adaptive { tab: M::T }
    }
}

fn positive(field: &str, v: Option<f64>) -> Result<(), SolveError> {
    match v {
        Some(v) if !(v.is_finite() && v > 0.0) => Err(SolveError::invalid(
            field,
            format!("must be a positive finite number, got {v}"),
        )),
        _ => Ok(()),
    }
}

fn validate<Sys: System>(
    sys: &Sys,
    t0: f64,
    t_end: f64,
    y0: &[f64],
    opts: &Options,
) -> Result<usize, SolveError> {
    let n = sys.dim();
    if n == 0 {
        return Err(SolveError::invalid(
            "y0",
            "the system has no state components",
        ));
    }
    if y0.len() != n {
        return Err(SolveError::invalid(
            "y0",
            format!("has {} components, the system has {n}", y0.len()),
        ));
    }
    if let Some(i) = y0.iter().position(|v| !v.is_finite()) {
        return Err(SolveError::invalid(
            format!("y0[{i}]"),
            format!("is not finite ({})", y0[i]),
        ));
    }
    if !t0.is_finite() {
        return Err(SolveError::invalid(
            "t0",
            format!("must be finite, got {t0}"),
        ));
    }
    if !(t_end.is_finite() && t_end > t0) {
        return Err(SolveError::invalid(
            "t_end",
            format!("must be a finite time after t0 = {t0} s, got {t_end}"),
        ));
    }
    positive("dt", opts.dt)?;
    positive("h0", opts.h0)?;
    positive("h_max", opts.h_max)?;
    if opts.max_steps == 0 {
        return Err(SolveError::invalid("max_steps", "must be at least 1"));
    }
    for (field, tol, min) in [
        ("rtol", &opts.rtol, 10.0 * f64::EPSILON),
        ("atol", &opts.atol, 0.0),
    ] {
        let v = tol.expand(n);
        if v.len() != n {
            return Err(SolveError::invalid(
                field,
                format!("has {} components, the system has {n}", v.len()),
            ));
        }
        for &x in &v {
            let ok = x.is_finite() && if field == "rtol" { x >= min } else { x >= 0.0 };
            if !ok {
                let need = if field == "rtol" {
                    "a finite number ≥ 2.2e-15 (10 × machine epsilon)"
                } else {
                    "a finite number ≥ 0"
                };
                return Err(SolveError::invalid(
                    field,
                    format!("must be {need}, got {x}"),
                ));
            }
        }
    }
    if opts.is_fixed_step() && opts.dt.is_none() {
        return Err(SolveError::invalid(
            "dt",
            format!(
                "{} is a fixed-step method: give a step size dt > 0",
                opts.method
            ),
        ));
    }
    if opts.method == Method::Verlet && (sys.second_order().is_none() || !n.is_multiple_of(2)) {
        return Err(SolveError::invalid(
            "method",
            "verlet integrates second-order systems (state [q, q']); this system is not declared second-order",
        ));
    }
    Ok(n)
}

/// Fewest components for which the AVX2 step loop is used. Below it a stage is one or
/// two vectors, and assembling the right-hand side's scalar results into a 4-wide vector
/// costs more on the path from one stage to the next than the wider sums save: with
/// 4 components the AVX2 loop was 3 % faster on the Arenstorf orbit but 29 % slower on
/// the elastic pendulum; with 28 (Pleiades) it was 8 % faster.
const WIDE_MIN_DIM: usize = 8;

/// True when the CPU can run the AVX2 step loop (never off x86-64).
fn has_avx2() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

struct Ctx<'a, 'e, Sys> {
    sys: &'a Sys,
    t0: f64,
    t_end: f64,
    opts: &'a Options,
    events: &'a [Event<'e>],
    atol: &'a [f64],
    rtol: &'a [f64],
    /// The same tolerances as the error norm reads them (scalar when both are).
    tols: Tols<'a>,
    /// May the step loop run its AVX2 copy (tests turn it off to compare the two)?
    allow_wide: bool,
}

/// Hairer's `HINIT` (HNW I §II.4, "Starting step size"), `order` = the method's order.
#[allow(clippy::too_many_arguments)]
fn initial_step<Sys: System, S: State>(
    sys: &Sys,
    t: f64,
    y: &S,
    f0: &S,
    order: u32,
    h_max: f64,
    atol: &[f64],
    rtol: &[f64],
    n_rhs: &mut usize,
) -> f64 {
    let (ys, fs) = (y.as_slice(), f0.as_slice());
    let sk = |i: usize| (atol[i] + rtol[i] * ys[i].abs()).max(f64::MIN_POSITIVE);
    let (mut dnf, mut dny) = (0.0, 0.0);
    for i in 0..ys.len() {
        dnf += (fs[i] / sk(i)).powi(2);
        dny += (ys[i] / sk(i)).powi(2);
    }
    let mut h = if dnf <= 1e-10 || dny <= 1e-10 {
        1e-6
    } else {
        (dny / dnf).sqrt() * 0.01
    };
    h = h.min(h_max);
    let mut y1 = y.clone();
    for (i, v) in y1.as_mut_slice().iter_mut().enumerate() {
        *v = ys[i] + h * fs[i];
    }
    let mut f1 = f0.zeros_like();
    sys.rhs(t + h, y1.as_slice(), f1.as_mut_slice());
    *n_rhs += 1;
    let mut der2 = 0.0;
    for (i, &f1i) in f1.as_slice().iter().enumerate() {
        der2 += ((f1i - fs[i]) / sk(i)).powi(2);
    }
    let der2 = der2.sqrt() / h;
    let der12 = der2.abs().max(dnf.sqrt());
    let h1 = if der12.is_nan() || der12 <= 1e-15 {
        (h * 1e-3).max(1e-6)
    } else {
        (0.01 / der12).powf(1.0 / order as f64)
    };
    (100.0 * h).min(h1).min(h_max)
}

#[inline(always)]
fn first_non_finite(v: &[f64]) -> Option<usize> {
    // x · 0 is 0 for finite x and NaN otherwise: one branch-free pass for the common case.
    if v.iter().fold(0.0, |acc, &x| acc + x * 0.0) == 0.0 {
        return None;
    }
    v.iter().position(|x| !x.is_finite())
}

/// The buffers of one run, allocated once: the hot loop allocates nothing but the
/// growth of the stored solution.
struct Work<S> {
    sol: Solution,
    y: S,
    ynew: S,
    /// Interpolation coefficients of the current step.
    coef: Vec<f64>,
    /// A state evaluated from `coef` during event location.
    u: Vec<f64>,
    g_prev: Vec<f64>,
    g_new: Vec<f64>,
    hits: Vec<EventHit>,
}

impl<Sys: System> Ctx<'_, '_, Sys> {
    /// Runs the step loop. For the many-stage methods on states of at least
    /// [`WIDE_MIN_DIM`] components, on an x86-64 CPU with AVX2, it runs a copy of the loop
    /// compiled for AVX2: four components per instruction in the stage sums instead of two.
    /// AVX2 without FMA rounds every operation as SSE2 does, so the results are the same
    /// bits (`tests::the_avx2_loop_gives_the_same_bits`); only the time differs
    /// (docs/performance.md, session 8).
    fn run<S: State, Sc: Scheme<S>>(
        &self,
        scheme: Sc,
        control: Control,
        y0: S,
    ) -> Result<Solution, SolveError> {
        if const { Sc::WIDE && S::MAX_LEN >= WIDE_MIN_DIM }
            && self.allow_wide
            && y0.as_slice().len() >= WIDE_MIN_DIM
            && has_avx2()
        {
            #[cfg(target_arch = "x86_64")]
            // SAFETY: the CPU has AVX2, checked just above.
            return unsafe { self.step_loop_avx2(scheme, control, y0) };
        }
        self.step_loop(scheme, control, y0)
    }

    /// [`Ctx::step_loop`] compiled with AVX2 enabled (everything it inlines included).
    ///
    /// # Safety
    /// The CPU must support AVX2.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn step_loop_avx2<S: State, Sc: Scheme<S>>(
        &self,
        scheme: Sc,
        control: Control,
        y0: S,
    ) -> Result<Solution, SolveError> {
        self.step_loop(scheme, control, y0)
    }

    #[inline(always)]
    fn step_loop<S: State, Sc: Scheme<S>>(
        &self,
        mut scheme: Sc,
        control: Control,
        y0: S,
    ) -> Result<Solution, SolveError> {
        let (sys, opts, t_end) = (self.sys, self.opts, self.t_end);
        let n = y0.as_slice().len();
        let fixed = matches!(control, Control::Fixed);
        let mut t = self.t0;
        sys.rhs(t, y0.as_slice(), scheme.f0_mut().as_mut_slice());
        if let Some(c) = first_non_finite(scheme.f0_mut().as_slice()) {
            return Err(SolveError::NonFinite { t, component: c });
        }
        let ncoef = scheme.ncoef();
        let g0: Vec<f64> = self
            .events
            .iter()
            .map(|e| (e.g)(t, y0.as_slice()))
            .collect();
        let mut w = Work {
            sol: Solution {
                dim: n,
                t: vec![t],
                y: y0.as_slice().to_vec(),
                dense: opts.dense.then(|| Dense {
                    ncoef,
                    coef: Vec::new(),
                }),
                events: Vec::new(),
                stats: Stats {
                    n_rhs: 1,
                    ..Stats::default()
                },
                status: Status::Finished,
                method: opts.method,
                fixed_step: fixed,
            },
            ynew: y0.zeros_like(),
            y: y0,
            coef: vec![0.0; ncoef * n],
            u: vec![0.0; n],
            g_new: g0.clone(),
            g_prev: g0,
            hits: Vec::new(),
        };

        // Fixed steps: t_k = t0 + k dt, the last step ending on t_end.
        let fixed_steps = match (control, opts.dt) {
            (Control::Fixed, Some(dt)) => {
                let r = (t_end - self.t0) / dt;
                let k = if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
                    r.round()
                } else {
                    r.ceil()
                };
                if k > opts.max_steps as f64 {
                    // Known before the first step: say what it would take.
                    return Err(SolveError::invalid(
                        "dt",
                        format!(
                            "a fixed step of {dt:.3e} s over {:.3e} s takes {k:.3e} steps, more than the limit of {}: use a larger dt or a shorter time span",
                            t_end - self.t0,
                            opts.max_steps
                        ),
                    ));
                }
                (k as usize).max(1)
            }
            _ => 0,
        };
        if fixed_steps > 0 {
            // The number of steps is known: store them without regrowing.
            w.sol.t.reserve(fixed_steps);
            w.sol.y.reserve(fixed_steps * n);
            if let Some(d) = &mut w.sol.dense {
                d.coef.reserve(fixed_steps * (1 + ncoef * n));
            }
        }

        // Adaptive state (Hairer's variables).
        let h_max = opts.h_max.unwrap_or(t_end - self.t0).min(t_end - self.t0);
        let mut h = match control {
            Control::Fixed => 0.0,
            Control::Adaptive { tab } => match opts.h0 {
                Some(h0) => h0.min(h_max),
                None => {
                    let f0 = scheme.f0_mut().clone();
                    let (atol, rtol) = (self.atol, self.rtol);
                    initial_step(
                        sys,
                        t,
                        &w.y,
                        &f0,
                        tab.order,
                        h_max,
                        atol,
                        rtol,
                        &mut w.sol.stats.n_rhs,
                    )
                }
            },
        };
        let mut facold: f64 = 1e-4;
        let mut reject = false;
        let mut saw_non_finite = false;

        loop {
            let stats = &mut w.sol.stats;
            if stats.n_steps % 256 == 0 {
                if let Some((deadline, seconds)) = opts.deadline
                    && std::time::Instant::now() >= deadline
                {
                    return Err(SolveError::TimeLimitExceeded { seconds, t });
                }
                // The request's budget, shared by every run it causes (crate::budget).
                if let Err(e) = crate::budget::check() {
                    return Err(if e.cancelled {
                        SolveError::Cancelled { t }
                    } else {
                        SolveError::TimeLimitExceeded {
                            seconds: e.seconds,
                            t,
                        }
                    });
                }
            }
            let last;
            let t_next;
            if fixed {
                let k = stats.n_accepted;
                last = k + 1 == fixed_steps;
                t_next = if last {
                    t_end
                } else {
                    self.t0 + (k + 1) as f64 * opts.dt.unwrap_or(0.0)
                };
                h = t_next - t;
            } else {
                if stats.n_steps >= opts.max_steps {
                    return Err(SolveError::MaxStepsExceeded {
                        max_steps: opts.max_steps,
                        t,
                    });
                }
                if 0.1 * h.abs() <= t.abs() * f64::EPSILON || h <= 0.0 || !h.is_finite() {
                    if saw_non_finite {
                        let c = first_non_finite(w.ynew.as_slice()).unwrap_or(0);
                        return Err(SolveError::NonFinite { t, component: c });
                    }
                    return Err(SolveError::StepSizeUnderflow { t, h });
                }
                // Stretch the step onto t_end when it would end within 1 % of it.
                last = t + 1.01 * h - t_end >= 0.0;
                if last {
                    h = t_end - t;
                }
                t_next = if last { t_end } else { t + h };
            }
            stats.n_steps += 1;
            let err = scheme.attempt(sys, t, h, &w.y, &mut w.ynew, self.tols, &mut stats.n_rhs)?;

            let mut h_next = h;
            if let Control::Adaptive { tab } = control {
                let c = tab.controller;
                if !err.is_finite() {
                    // A stage overflowed: retreat as far as the controller allows.
                    saw_non_finite = true;
                    stats.n_rejected += 1;
                    reject = true;
                    h *= c.fac_min;
                    continue;
                }
                let q = match tab.error {
                    ErrorEstimate::Embedded { .. } => tab.embedded_order.unwrap_or(1) as f64,
                    ErrorEstimate::Dop853 { .. } => 7.0,
                    ErrorEstimate::None => 1.0,
                };
                let expo1 = 1.0 / (q + 1.0) - c.beta * 0.75;
                // DOP853's err^(1/8) as three square roots: each is one instruction, where
                // `powf` is a libm call, and this power stands between the error of one step
                // and the first stage of the next. They round three times, so fac11 may
                // differ from pow's in the last bit.
                let fac11 = if expo1 == 0.125 {
                    err.sqrt().sqrt().sqrt()
                } else {
                    err.powf(expo1)
                };
                // β = 0 (DOP853): facold^0 = 1 exactly, so the power and the division by it
                // are skipped (x / 1 = x: the same bits, one division less on the path from
                // the error to the next step).
                let fac = if c.beta == 0.0 {
                    fac11 / c.safety
                } else {
                    fac11 / facold.powf(c.beta) / c.safety
                };
                let fac = fac.clamp(1.0 / c.fac_max, 1.0 / c.fac_min);
                if err > 1.0 {
                    h /= (1.0 / c.fac_min).min(fac11 / c.safety);
                    reject = true;
                    stats.n_rejected += 1;
                    continue;
                }
                facold = err.max(1e-4);
                h_next = (h / fac).min(h_max);
                if reject {
                    h_next = h_next.min(h);
                }
                reject = false;
                saw_non_finite = false;
            }
            self.accept(&mut scheme, &mut w, t, h, t_next, fixed)?;
            h = h_next;
            t = t_next;
            if last || matches!(w.sol.status, Status::Stopped(_)) {
                break;
            }
        }
        Ok(w.sol)
    }

    /// Bookkeeping of an accepted step from (t, y) to (t_next, ynew): f at the new point,
    /// finiteness, events, dense coefficients, the stored step point. Leaves y = y_{n+1}.
    #[inline(always)]
    fn accept<S: State, Sc: Scheme<S>>(
        &self,
        scheme: &mut Sc,
        w: &mut Work<S>,
        t: f64,
        h: f64,
        t_next: f64,
        fixed: bool,
    ) -> Result<(), SolveError> {
        let sys = self.sys;
        let stats = &mut w.sol.stats;
        stats.n_accepted += 1;
        if let Some(c) = first_non_finite(w.ynew.as_slice()) {
            return Err(SolveError::NonFinite {
                t: t_next,
                component: c,
            });
        }
        scheme.finish(sys, t_next, &w.ynew, &mut stats.n_rhs);
        if let Some(c) = first_non_finite(scheme.fnew().as_slice()) {
            return Err(SolveError::NonFinite {
                t: t_next,
                component: c,
            });
        }

        // Events: sign changes between the step's ends (most runs watch none, and skip
        // this bookkeeping: it was 8 % of a fixed-step RK4 pendulum run).
        let (stop, have_coef) = if self.events.is_empty() {
            (None, false)
        } else {
            self.locate_events(scheme, w, t, h, t_next, fixed)
        };

        if let Some(d) = &mut w.sol.dense {
            if !have_coef {
                let n_rhs = &mut w.sol.stats.n_rhs;
                scheme.dense(sys, t, h, &w.y, &w.ynew, &mut w.coef, n_rhs);
            }
            d.coef.push(h);
            d.coef.extend_from_slice(&w.coef);
        }
        if let Some(p) = stop {
            let e = &w.hits[p];
            w.sol.t.push(e.t);
            w.sol.y.extend_from_slice(&e.y);
            w.sol.status = Status::Stopped(e.index);
        } else {
            w.sol.t.push(t_next);
            w.sol.y.extend_from_slice(w.ynew.as_slice());
        }
        std::mem::swap(&mut w.y, &mut w.ynew);
        scheme.advance();
        Ok(())
    }

    /// The events whose sign changed over the step from (t, y) to (t_next, ynew), located
    /// (on the dense interpolant, or linearly between the step points of a fixed-step run),
    /// sorted by time and cut after the first that stops the run, whose index is returned;
    /// they are kept in the solution. Also says whether it built the step's dense
    /// coefficients (it does when an adaptive step has a sign change).
    fn locate_events<S: State, Sc: Scheme<S>>(
        &self,
        scheme: &mut Sc,
        w: &mut Work<S>,
        t: f64,
        h: f64,
        t_next: f64,
        fixed: bool,
    ) -> (Option<usize>, bool) {
        let sys = self.sys;
        let stats = &mut w.sol.stats;
        let mut have_coef = false;
        w.hits.clear();
        for (i, ev) in self.events.iter().enumerate() {
            w.g_new[i] = (ev.g)(t_next, w.ynew.as_slice());
            if !ev.crosses(w.g_prev[i], w.g_new[i]) {
                continue;
            }
            let (ys, yn) = (w.y.as_slice(), w.ynew.as_slice());
            let (te, ye) = if fixed {
                // The spreadsheet way: linear interpolation between the two step points.
                let s = w.g_prev[i] / (w.g_prev[i] - w.g_new[i]);
                let te = t + s * (t_next - t);
                (
                    te,
                    ys.iter().zip(yn).map(|(a, b)| a + s * (b - a)).collect(),
                )
            } else {
                if !have_coef {
                    scheme.dense(sys, t, h, &w.y, &w.ynew, &mut w.coef, &mut stats.n_rhs);
                    have_coef = true;
                }
                let ncoef = scheme.ncoef();
                let (coef, u) = (&w.coef, &mut w.u);
                let phi = |tau: f64| {
                    eval_nested(coef, ncoef, (tau - t) / h, u);
                    (ev.g)(tau, u)
                };
                let te = brent(phi, t, t_next, w.g_prev[i], w.g_new[i], 0.0);
                let mut ye = vec![0.0; ys.len()];
                eval_nested(coef, ncoef, (te - t) / h, &mut ye);
                (te, ye)
            };
            w.hits.push(EventHit {
                index: i,
                t: te,
                y: ye,
            });
        }
        w.hits.sort_by(|a, b| a.t.total_cmp(&b.t));
        let stop = w
            .hits
            .iter()
            .position(|e| self.events[e.index].action == Action::Stop);
        if let Some(p) = stop {
            w.hits.truncate(p + 1);
        }

        w.sol.events.extend(w.hits.iter().cloned());
        w.g_prev.copy_from_slice(&w.g_new);
        (stop, have_coef)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::events::Direction;
    use crate::system::FnSystem;

    /// A chain of `m` pendulums joined by springs (the Frenkel–Kontorova chain), with
    /// `y = [q_0 … q_{m-1}, p_0 … p_{m-1}]`: nonlinear, coupled and wide enough for the
    /// AVX2 loop.
    fn chain(m: usize) -> impl System {
        FnSystem::new(2 * m, move |_t, y: &[f64], dy: &mut [f64]| {
            let (q, p) = y.split_at(m);
            for i in 0..m {
                let left = if i > 0 { q[i - 1] } else { 0.0 };
                let right = if i + 1 < m { q[i + 1] } else { 0.0 };
                dy[i] = p[i];
                dy[m + i] = -q[i].sin() + 0.7 * (left - 2.0 * q[i] + right);
            }
        })
    }

    fn bits(v: &[f64]) -> Vec<u64> {
        v.iter().map(|x| x.to_bits()).collect()
    }

    /// Everything a solve returns, as bits: step times, states, dense coefficients and
    /// events (index, time, state).
    fn fingerprint(sol: &Solution) -> [Vec<u64>; 4] {
        let events = sol.events.iter().flat_map(|e| {
            [e.index as u64, e.t.to_bits()]
                .into_iter()
                .chain(e.y.iter().map(|x| x.to_bits()))
        });
        [
            bits(&sol.t),
            bits(&sol.y),
            bits(sol.dense.as_ref().map_or(&[][..], |d| &d.coef[..])),
            events.collect(),
        ]
    }

    #[test]
    fn the_avx2_loop_gives_the_same_bits() {
        if !has_avx2() {
            eprintln!("this CPU has no AVX2: both runs take the same loop");
        }
        let m = 7;
        let sys = chain(m);
        let y0: Vec<f64> = (0..2 * m)
            .map(|i| if i < m { 0.3 + 0.2 * i as f64 } else { 0.0 })
            .collect();
        let mut y0_array = [0.0; 14];
        y0_array.copy_from_slice(&y0);
        for method in Method::ALL.into_iter().filter(|m| m.is_adaptive()) {
            for (tol, per_component) in [(1e-5, false), (1e-10, false), (1e-8, true)] {
                let mut opts = Options::method(method).with_tol(tol, tol);
                if per_component {
                    opts.atol = Tolerance::PerComponent(
                        (0..2 * m).map(|i| tol * (1.0 + i as f64)).collect(),
                    );
                }
                let events = || {
                    [Event::record(
                        "q0 up",
                        Direction::Rising,
                        |_t, y: &[f64]| y[0],
                    )]
                };
                let wide = solve_on(&sys, (0.0, 20.0), y0.clone(), &opts, &events(), true).unwrap();
                let narrow =
                    solve_on(&sys, (0.0, 20.0), y0.clone(), &opts, &events(), false).unwrap();
                let array = solve_on(&sys, (0.0, 20.0), y0_array, &opts, &events(), true).unwrap();
                assert!(
                    !wide.events.is_empty(),
                    "{method} {tol:e}: no event to compare"
                );
                assert_eq!(wide.stats, narrow.stats, "{method} {tol:e}");
                assert_eq!(fingerprint(&wide), fingerprint(&narrow), "{method} {tol:e}");
                assert_eq!(
                    fingerprint(&array),
                    fingerprint(&narrow),
                    "{method} {tol:e} [f64; 14]"
                );
            }
        }
    }
}
