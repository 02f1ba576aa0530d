//! The one stage loop of every explicit Runge–Kutta method.
//!
//! [`RkScheme`] evaluates the stages of any [`Tableau`], forms the new state and, for
//! embedded pairs, the scaled error norm of Hairer's codes (HNW I §II.4, eq. (4.11)):
//! `err = sqrt(1/n Σ_i (e_i / sk_i)²)`, `sk_i = atol_i + rtol_i max(|y_i|, |y_new_i|)`.
//! The tableau is a type parameter so that each method is compiled with its
//! coefficients as constants; the loop itself is written once.

use crate::SolveError;
use crate::solution::hermite;
use crate::solve::Scheme;
use crate::system::{State, System};
use crate::tableau::{self, DenseKind, ErrorEstimate, Tableau};

/// A method given by its tableau, as a type.
pub(crate) trait Rk {
    const T: &'static Tableau;
}

macro_rules! rk_method {
    ($name:ident, $tab:path) => {
        pub(crate) struct $name;
        impl Rk for $name {
            const T: &'static Tableau = &$tab;
        }
    };
}
rk_method!(Euler, tableau::EULER);
rk_method!(Heun, tableau::HEUN);
rk_method!(Midpoint, tableau::MIDPOINT);
rk_method!(Rk4, tableau::RK4);
rk_method!(Bs23, tableau::BS23);
rk_method!(Dopri5, tableau::DOPRI5);
rk_method!(Dop853, tableau::DOP853);

/// Runs `$body` for each stage index `$i = 1, 2, …` below `$s` (at most [`MAX_STAGES`]).
///
/// `$i` is bound to a literal, so once the stage loop is inlined into a method's
/// instantiation the tableau row `a[$i]` is a compile-time constant: the combination over
/// the previous stages is unrolled, its zero coefficients vanish and, for `[f64; N]` states,
/// the loop over components has a fixed length (no bounds checks, vectorised). The body is
/// still written once for every method; this only spells out the stage indices.
macro_rules! for_each_stage {
    ($s:expr, $i:ident => $body:block) => {
        for_each_stage!(@ $s, $i, $body; 1 2 3 4 5 6 7 8 9 10 11 12 13 14 15)
    };
    (@ $s:expr, $i:ident, $body:block; $($n:literal)*) => {
        $(
            if $n < $s {
                let $i: usize = $n;
                $body
            }
        )*
    };
}

/// Most stages a tableau may have for [`for_each_stage`] (DOP853 has 12).
const MAX_STAGES: usize = 16;

/// The tolerances of a run as the error norm reads them. Scalar tolerances (the common
/// case) are kept as two numbers so the norm does no per-component loads.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Tols<'a> {
    /// The same atol and rtol for every component.
    Scalar { atol: f64, rtol: f64 },
    /// One atol and one rtol per component.
    PerComponent { atol: &'a [f64], rtol: &'a [f64] },
}

/// Components handled together by [`combine`] and [`lane_sum`]: four f64 fill two SSE2 or
/// one AVX register.
const LANES: usize = 4;

/// `Σ_j coef_j k_j[c + l]` for `l < L`, skipping zero coefficients.
///
/// The sums live in a local array, not in the output, so that the compiler keeps them in
/// registers across the (unrolled) stages and pairs the lanes into vector instructions.
/// Each lane receives its terms in stage order, starting from 0, so the error estimates are
/// bit for bit those of Hairer's `e_1 k_1 + e_2 k_2 + …` component by component.
#[inline(always)]
fn lane_sum<S: State, const L: usize>(coef: &[f64], k: &[S], c: usize) -> [f64; L] {
    let k = &k[..coef.len()];
    let mut acc = [0.0; L];
    for (j, &a) in coef.iter().enumerate() {
        if a != 0.0 {
            let kj = &k[j].as_slice()[c..c + L];
            for l in 0..L {
                acc[l] += a * kj[l];
            }
        }
    }
    acc
}

/// Calls `f(c, Σ_j coef_j k_j[c])` for every component c, [`LANES`] at a time.
#[inline(always)]
fn for_each_sum<S: State>(n: usize, coef: &[f64], k: &[S], mut f: impl FnMut(usize, f64)) {
    let mut c = 0;
    while c + LANES <= n {
        let acc: [f64; LANES] = lane_sum(coef, k, c);
        for (l, &v) in acc.iter().enumerate() {
            f(c + l, v);
        }
        c += LANES;
    }
    while c < n {
        let [v] = lane_sum(coef, k, c);
        f(c, v);
        c += 1;
    }
}

/// `out = y + h Σ_j coef_j k_j`, skipping zero coefficients.
///
/// Summed as `y + (h coef_1) k_1 + (h coef_2) k_2 + …` (as the ode_solvers crate does),
/// not as Hairer's codes do, `y + h (coef_1 k_1 + coef_2 k_2 + …)`: every stage waits for
/// the one before, and this way only a multiply and an add wait for the newest stage, where
/// Hairer's form has four operations to do once it arrives. The two differ in rounding
/// only; docs/performance.md has what that changes (two step counts in 72 against his
/// Fortran) and what it gains.
#[inline(always)]
fn combine<S: State>(out: &mut S, y: &S, h: f64, coef: &[f64], k: &[S]) {
    #[inline(always)]
    fn lanes<S: State, const L: usize>(
        out: &mut [f64],
        y: &[f64],
        h: f64,
        coef: &[f64],
        k: &[S],
        c: usize,
    ) {
        let k = &k[..coef.len()];
        let mut acc = [0.0; L];
        acc.copy_from_slice(&y[c..c + L]);
        for (j, &a) in coef.iter().enumerate() {
            if a != 0.0 {
                let ha = h * a;
                let kj = &k[j].as_slice()[c..c + L];
                for l in 0..L {
                    acc[l] += ha * kj[l];
                }
            }
        }
        out[c..c + L].copy_from_slice(&acc);
    }
    let out = out.as_mut_slice();
    let n = out.len();
    let y = &y.as_slice()[..n];
    let mut c = 0;
    while c + LANES <= n {
        lanes::<S, LANES>(out, y, h, coef, k, c);
        c += LANES;
    }
    while c < n {
        lanes::<S, 1>(out, y, h, coef, k, c);
        c += 1;
    }
}

/// Σ_i (Σ_j e_j k_j[i] / sk_i)², the squared, unnormalised error norm (without the factor
/// h), with `sk_i = atol_i + rtol_i max(|y_i|, |ynew_i|)`, summed in component order.
#[inline(always)]
fn error_sum<S: State>(e: &[f64], k: &[S], y: &S, ynew: &S, tol: Tols<'_>) -> f64 {
    #[inline(always)]
    fn sum<S: State>(
        e: &[f64],
        k: &[S],
        y: &[f64],
        ynew: &[f64],
        sk: impl Fn(usize, f64) -> f64,
    ) -> f64 {
        let n = y.len();
        let ynew = &ynew[..n];
        let mut sum = 0.0;
        for_each_sum(n, e, k, |i, err| {
            // Compare-and-select rather than `f64::max`, whose NaN rule costs instructions
            // on the path from the last stage to the next step (a NaN here has already made
            // the error non-finite, which the controller handles).
            let (a, b) = (y[i].abs(), ynew[i].abs());
            let sk = sk(i, if a > b { a } else { b });
            let sk = if sk > f64::MIN_POSITIVE {
                sk
            } else {
                f64::MIN_POSITIVE
            };
            let r = err / sk;
            sum += r * r;
        });
        sum
    }
    let (y, ynew) = (y.as_slice(), ynew.as_slice());
    match tol {
        Tols::Scalar { atol, rtol } => sum(e, k, y, ynew, |_, m| atol + rtol * m),
        Tols::PerComponent { atol, rtol } => {
            let n = y.len();
            let (atol, rtol) = (&atol[..n], &rtol[..n]);
            sum(e, k, y, ynew, |i, m| atol[i] + rtol[i] * m)
        }
    }
}

/// Stage storage of an explicit Runge–Kutta method.
pub(crate) struct RkScheme<M, S> {
    /// k[0] = f(t_n, y_n), k[i] the stages.
    k: Vec<S>,
    /// f(t_{n+1}, y_{n+1}) once a step is accepted.
    fnew: S,
    /// DOP853's extra dense-output stages 14–16.
    extra: Vec<S>,
    ytmp: S,
    _method: std::marker::PhantomData<M>,
}

impl<M: Rk, S: State> RkScheme<M, S> {
    pub(crate) fn new(y0: &S) -> Self {
        const { assert!(M::T.stages() <= MAX_STAGES) };
        let z = y0.zeros_like();
        let extra = if M::T.dense == DenseKind::Dop853 {
            vec![z.clone(); 3]
        } else {
            Vec::new()
        };
        Self {
            k: vec![z.clone(); M::T.stages()],
            fnew: z.clone(),
            extra,
            ytmp: z,
            _method: std::marker::PhantomData,
        }
    }
}

impl<M: Rk, S: State> Scheme<S> for RkScheme<M, S> {
    fn ncoef(&self) -> usize {
        match M::T.dense {
            DenseKind::Hermite => 4,
            DenseKind::Dopri5 => 5,
            DenseKind::Dop853 => 8,
        }
    }

    fn f0_mut(&mut self) -> &mut S {
        &mut self.k[0]
    }

    fn fnew(&self) -> &S {
        &self.fnew
    }

    #[inline(always)]
    fn attempt<Sys: System>(
        &mut self,
        sys: &Sys,
        t: f64,
        h: f64,
        y: &S,
        ynew: &mut S,
        tol: Tols<'_>,
        n_rhs: &mut usize,
    ) -> Result<f64, SolveError> {
        let tab = M::T;
        let s = tab.stages();
        let k = &mut self.k[..s];
        for_each_stage!(s, i => {
            let (done, rest) = k.split_at_mut(i);
            combine(&mut self.ytmp, y, h, tab.a[i], done);
            sys.rhs(
                t + tab.c[i] * h,
                self.ytmp.as_slice(),
                rest[0].as_mut_slice(),
            );
        });
        *n_rhs += s - 1;
        if tab.fsal {
            // The last stage was evaluated at y_{n+1} itself.
            ynew.clone_from(&self.ytmp);
        } else {
            combine(ynew, y, h, tab.b, k);
        }
        let n = y.as_slice().len() as f64;
        Ok(match tab.error {
            ErrorEstimate::None => 0.0,
            ErrorEstimate::Embedded { e } => h.abs() * (error_sum(e, k, y, ynew, tol) / n).sqrt(),
            ErrorEstimate::Dop853 { e5, e3 } => {
                let err5 = error_sum(e5, k, y, ynew, tol);
                let err3 = error_sum(e3, k, y, ynew, tol);
                let mut deno = err5 + 0.01 * err3;
                if deno <= 0.0 {
                    deno = 1.0;
                }
                h.abs() * err5 * (1.0 / (n * deno)).sqrt()
            }
        })
    }

    #[inline(always)]
    fn finish<Sys: System>(&mut self, sys: &Sys, t_new: f64, ynew: &S, n_rhs: &mut usize) {
        if M::T.fsal {
            self.fnew.clone_from(&self.k[M::T.stages() - 1]);
        } else {
            sys.rhs(t_new, ynew.as_slice(), self.fnew.as_mut_slice());
            *n_rhs += 1;
        }
    }

    fn dense<Sys: System>(
        &mut self,
        sys: &Sys,
        t: f64,
        h: f64,
        y: &S,
        ynew: &S,
        out: &mut [f64],
        n_rhs: &mut usize,
    ) {
        let (ys, yn) = (y.as_slice(), ynew.as_slice());
        let n = ys.len();
        // The first four coefficients are cubic Hermite interpolation in every case.
        hermite(out, ys, yn, self.k[0].as_slice(), self.fnew.as_slice(), h);
        match M::T.dense {
            DenseKind::Hermite => {}
            DenseKind::Dopri5 => {
                let d = &tableau::DOPRI5_DENSE;
                for i in 0..n {
                    let mut acc = 0.0;
                    for (j, &dj) in d.iter().enumerate() {
                        // Stage 7 is f(t_{n+1}, y_{n+1}) (FSAL).
                        acc += dj * self.k[j].as_slice()[i];
                    }
                    out[4 * n + i] = h * acc;
                }
            }
            DenseKind::Dop853 => {
                // Three more stages, on the 12 stages, f_{n+1} and each other.
                for (e, (row, &c)) in tableau::DOP853_EXTRA_A
                    .iter()
                    .zip(&tableau::DOP853_EXTRA_C)
                    .enumerate()
                {
                    let stage = |j: usize| -> &[f64] {
                        match j {
                            0..12 => self.k[j].as_slice(),
                            12 => self.fnew.as_slice(),
                            _ => self.extra[j - 13].as_slice(),
                        }
                    };
                    let yt = self.ytmp.as_mut_slice();
                    for i in 0..n {
                        let mut acc = 0.0;
                        for (j, &a) in row.iter().enumerate() {
                            if a != 0.0 {
                                acc += a * stage(j)[i];
                            }
                        }
                        yt[i] = ys[i] + h * acc;
                    }
                    sys.rhs(
                        t + c * h,
                        self.ytmp.as_slice(),
                        self.extra[e].as_mut_slice(),
                    );
                }
                *n_rhs += 3;
                for (r, drow) in tableau::DOP853_DENSE_D.iter().enumerate() {
                    for i in 0..n {
                        let mut acc = 0.0;
                        for (j, &d) in drow.iter().enumerate() {
                            if d != 0.0 {
                                let v = match j {
                                    0..12 => self.k[j].as_slice()[i],
                                    12 => self.fnew.as_slice()[i],
                                    _ => self.extra[j - 13].as_slice()[i],
                                };
                                acc += d * v;
                            }
                        }
                        out[(4 + r) * n + i] = h * acc;
                    }
                }
            }
        }
    }

    fn advance(&mut self) {
        std::mem::swap(&mut self.k[0], &mut self.fnew);
    }

    /// The Dormand–Prince pairs (7 and 12 stages): their stage sums are most of the
    /// solver's own work.
    const WIDE: bool = M::T.stages() >= 7;
}
