//! Velocity Verlet (Störmer–Verlet) for second-order systems `q'' = a(t, q, q')`.
//!
//! With the state `y = [q, v]`, one step is (HNW, *Geometric Numerical Integration*,
//! §I.1.4 and §II.2, the composition of symplectic Euler with its adjoint):
//!
//! ```text
//! v½   = v_n + h/2 · a(t_n, q_n, v½)
//! q_n+1 = q_n + h · v½
//! v_n+1 = v½ + h/2 · a(t_n+1, q_n+1, v½)
//! ```
//!
//! When the acceleration depends on positions only, the first line is explicit and this is
//! the textbook velocity Verlet: second order, symplectic, time-reversible, with bounded
//! energy error. When it depends on velocities (polar coordinates, damping) the first line
//! is solved by fixed-point iteration; the method stays symmetric and of second order.
//! Between steps the solution is the cubic Hermite interpolant.

use crate::SolveError;
use crate::rk::Tols;
use crate::solution::hermite;
use crate::solve::Scheme;
use crate::system::{State, System};

pub(crate) struct VerletScheme<S> {
    f0: S,
    fnew: S,
    work: S,
    velocity_dependent: bool,
}

impl<S: State> VerletScheme<S> {
    pub(crate) fn new(y0: &S, velocity_dependent: bool) -> Self {
        let z = y0.zeros_like();
        Self {
            f0: z.clone(),
            fnew: z.clone(),
            work: z,
            velocity_dependent,
        }
    }
}

impl<S: State> Scheme<S> for VerletScheme<S> {
    fn ncoef(&self) -> usize {
        4
    }

    fn f0_mut(&mut self) -> &mut S {
        &mut self.f0
    }

    fn fnew(&self) -> &S {
        &self.fnew
    }

    fn attempt<Sys: System>(
        &mut self,
        sys: &Sys,
        t: f64,
        h: f64,
        y: &S,
        ynew: &mut S,
        _tol: Tols<'_>,
        n_rhs: &mut usize,
    ) -> Result<f64, SolveError> {
        let m = y.as_slice().len() / 2;
        let ys = y.as_slice();
        // v½ from a(t, q, v): exact for position-only forces, the first iterate otherwise.
        {
            let (w, f0) = (self.work.as_mut_slice(), self.f0.as_slice());
            w[..m].copy_from_slice(&ys[..m]);
            for i in 0..m {
                w[m + i] = ys[m + i] + 0.5 * h * f0[m + i];
            }
        }
        if self.velocity_dependent {
            let mut converged = false;
            for _ in 0..100 {
                sys.rhs(t, self.work.as_slice(), self.fnew.as_mut_slice());
                *n_rhs += 1;
                let (w, a) = (self.work.as_mut_slice(), self.fnew.as_slice());
                let mut change: f64 = 0.0;
                let mut size: f64 = 0.0;
                for i in 0..m {
                    let v = ys[m + i] + 0.5 * h * a[m + i];
                    change = change.max((v - w[m + i]).abs());
                    size = size.max(v.abs());
                    w[m + i] = v;
                }
                if !change.is_finite() {
                    break;
                }
                if change <= 4.0 * f64::EPSILON * size.max(f64::MIN_POSITIVE) {
                    converged = true;
                    break;
                }
            }
            if !converged {
                return Err(SolveError::invalid(
                    "dt",
                    format!(
                        "verlet's half-step velocity equation did not converge at t = {t:.6e} s; use a smaller dt"
                    ),
                ));
            }
        }
        // q_{n+1} = q_n + h v½, then a(t+h, q_{n+1}, v½).
        {
            let w = self.work.as_mut_slice();
            for i in 0..m {
                w[i] = ys[i] + h * w[m + i];
            }
        }
        sys.rhs(t + h, self.work.as_slice(), self.fnew.as_mut_slice());
        *n_rhs += 1;
        let (w, a1, yn) = (
            self.work.as_slice(),
            self.fnew.as_slice(),
            ynew.as_mut_slice(),
        );
        for i in 0..m {
            yn[i] = w[i];
            yn[m + i] = w[m + i] + 0.5 * h * a1[m + i];
        }
        Ok(0.0)
    }

    fn finish<Sys: System>(&mut self, sys: &Sys, t_new: f64, ynew: &S, n_rhs: &mut usize) {
        if self.velocity_dependent {
            sys.rhs(t_new, ynew.as_slice(), self.fnew.as_mut_slice());
            *n_rhs += 1;
        } else {
            // a(t+h, q_{n+1}) is already in fnew's second half; q' = v.
            let m = ynew.as_slice().len() / 2;
            self.fnew.as_mut_slice()[..m].copy_from_slice(&ynew.as_slice()[m..]);
        }
    }

    fn dense<Sys: System>(
        &mut self,
        _sys: &Sys,
        _t: f64,
        h: f64,
        y: &S,
        ynew: &S,
        out: &mut [f64],
        _n_rhs: &mut usize,
    ) {
        hermite(
            out,
            y.as_slice(),
            ynew.as_slice(),
            self.f0.as_slice(),
            self.fnew.as_slice(),
            h,
        );
    }

    fn advance(&mut self) {
        std::mem::swap(&mut self.f0, &mut self.fnew);
    }
}
