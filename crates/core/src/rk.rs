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

/// `out = y + h Σ_j coef_j k_j`, skipping zero coefficients.
#[inline(always)]
fn combine<S: State>(out: &mut S, y: &S, h: f64, coef: &[f64], k: &[S]) {
    let y = y.as_slice();
    let out = out.as_mut_slice();
    for (c, o) in out.iter_mut().enumerate() {
        let mut acc = 0.0;
        for (j, &a) in coef.iter().enumerate() {
            if a != 0.0 {
                acc += a * k[j].as_slice()[c];
            }
        }
        *o = y[c] + h * acc;
    }
}

/// Σ_i (Σ_j e_j k_j[i] / sk_i)², the squared, unnormalised error.
#[inline(always)]
fn error_sum<S: State>(e: &[f64], k: &[S], y: &S, ynew: &S, atol: &[f64], rtol: &[f64]) -> f64 {
    let (y, ynew) = (y.as_slice(), ynew.as_slice());
    let mut sum = 0.0;
    for i in 0..y.len() {
        let mut acc = 0.0;
        for (j, &ej) in e.iter().enumerate() {
            if ej != 0.0 {
                acc += ej * k[j].as_slice()[i];
            }
        }
        let sk = atol[i] + rtol[i] * y[i].abs().max(ynew[i].abs());
        let r = acc / sk.max(f64::MIN_POSITIVE);
        sum += r * r;
    }
    sum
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

    #[inline]
    fn attempt<Sys: System>(
        &mut self,
        sys: &Sys,
        t: f64,
        h: f64,
        y: &S,
        ynew: &mut S,
        atol: &[f64],
        rtol: &[f64],
        n_rhs: &mut usize,
    ) -> Result<f64, SolveError> {
        let tab = M::T;
        let s = tab.stages();
        for i in 1..s {
            let (done, rest) = self.k.split_at_mut(i);
            combine(&mut self.ytmp, y, h, tab.a[i], done);
            sys.rhs(
                t + tab.c[i] * h,
                self.ytmp.as_slice(),
                rest[0].as_mut_slice(),
            );
        }
        *n_rhs += s - 1;
        if tab.fsal {
            // The last stage was evaluated at y_{n+1} itself.
            ynew.clone_from(&self.ytmp);
        } else {
            combine(ynew, y, h, tab.b, &self.k);
        }
        let n = y.as_slice().len() as f64;
        Ok(match tab.error {
            ErrorEstimate::None => 0.0,
            ErrorEstimate::Embedded { e } => {
                h.abs() * (error_sum(e, &self.k, y, ynew, atol, rtol) / n).sqrt()
            }
            ErrorEstimate::Dop853 { e5, e3 } => {
                let err5 = error_sum(e5, &self.k, y, ynew, atol, rtol);
                let err3 = error_sum(e3, &self.k, y, ynew, atol, rtol);
                let mut deno = err5 + 0.01 * err3;
                if deno <= 0.0 {
                    deno = 1.0;
                }
                h.abs() * err5 * (1.0 / (n * deno)).sqrt()
            }
        })
    }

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
}
