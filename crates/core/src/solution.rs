//! The result of a solve: step points, the dense interpolant, events, statistics, status.

use crate::SolveError;
use crate::events::EventHit;
use crate::options::Method;

/// Counters of a solve (Hairer's NFCN, NSTEP, NACCPT, NREJCT).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations, those spent on dense output and event location included.
    pub n_rhs: usize,
    /// Step attempts.
    pub n_steps: usize,
    /// Accepted steps.
    pub n_accepted: usize,
    /// Rejected steps (adaptive runs only).
    pub n_rejected: usize,
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// It reached t_end.
    Finished,
    /// A stopping event ended it; the index of that event.
    Stopped(usize),
}

/// Interpolation coefficients of every accepted step, in the nested form Hairer's codes
/// use: `u(t + θh) = r1 + θ(r2 + (1−θ)(r3 + θ(r4 + (1−θ)(r5 + …))))`.
#[derive(Debug, Clone, Default)]
pub(crate) struct Dense {
    /// Coefficient vectors per step.
    pub(crate) ncoef: usize,
    /// `ncoef × dim` numbers per step.
    pub(crate) coef: Vec<f64>,
}

/// Evaluates the nested interpolant with coefficient vectors `r` (each of length `out.len()`).
pub(crate) fn eval_nested(r: &[f64], ncoef: usize, theta: f64, out: &mut [f64]) {
    let n = out.len();
    let theta1 = 1.0 - theta;
    for (i, o) in out.iter_mut().enumerate() {
        let mut acc = r[(ncoef - 1) * n + i];
        for j in (1..ncoef - 1).rev() {
            let w = if j % 2 == 1 { theta1 } else { theta };
            acc = r[j * n + i] + w * acc;
        }
        *o = r[i] + theta * acc;
    }
}

/// The cubic Hermite interpolant of a step, in nested form: the first four coefficient
/// vectors of every interpolant dynlab uses.
pub(crate) fn hermite(out: &mut [f64], y: &[f64], ynew: &[f64], f0: &[f64], f1: &[f64], h: f64) {
    let n = y.len();
    for i in 0..n {
        let dy = ynew[i] - y[i];
        let bspl = h * f0[i] - dy;
        out[i] = y[i];
        out[n + i] = dy;
        out[2 * n + i] = bspl;
        out[3 * n + i] = dy - h * f1[i] - bspl;
    }
}

/// A solution of an initial-value problem.
#[derive(Debug, Clone)]
pub struct Solution {
    pub(crate) dim: usize,
    pub(crate) t: Vec<f64>,
    pub(crate) y: Vec<f64>,
    pub(crate) dense: Option<Dense>,
    /// The events that happened, in time order.
    pub events: Vec<EventHit>,
    /// Counters.
    pub stats: Stats,
    /// How the run ended.
    pub status: Status,
    /// The method used.
    pub method: Method,
    /// True when the run took fixed steps.
    pub fixed_step: bool,
}

impl Solution {
    /// Number of state components.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of step points (the initial point included).
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True when there are no step points (never: the initial point is always kept).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// Times of the step points.
    pub fn times(&self) -> &[f64] {
        &self.t
    }

    /// State at step point `i`.
    pub fn state(&self, i: usize) -> &[f64] {
        &self.y[i * self.dim..(i + 1) * self.dim]
    }

    /// Iterates over `(t, y)` at the step points.
    pub fn steps(&self) -> impl Iterator<Item = (f64, &[f64])> + '_ {
        self.t.iter().copied().zip(self.y.chunks_exact(self.dim))
    }

    /// First time.
    pub fn t_start(&self) -> f64 {
        self.t[0]
    }

    /// Last time (t_end, or the stopping event).
    pub fn t_end(&self) -> f64 {
        self.t[self.t.len() - 1]
    }

    /// Last state.
    pub fn final_state(&self) -> &[f64] {
        self.state(self.len() - 1)
    }

    /// The events with index `index`, in time order.
    pub fn events_of(&self, index: usize) -> impl Iterator<Item = &EventHit> + '_ {
        self.events.iter().filter(move |e| e.index == index)
    }

    /// The state at any `t` in the solved interval, from the dense interpolant.
    ///
    /// Between step points the interpolant is the method's continuous extension (order 4
    /// for dopri5, 7 for dop853, cubic Hermite otherwise): one order below the step, so its
    /// error is typically 10–50 times the tolerance where the step points' is about the
    /// tolerance.
    pub fn at(&self, t: f64) -> Result<Vec<f64>, SolveError> {
        let mut out = vec![0.0; self.dim];
        self.at_into(t, &mut out)?;
        Ok(out)
    }

    /// Like [`Solution::at`], writing into `out`.
    pub fn at_into(&self, t: f64, out: &mut [f64]) -> Result<(), SolveError> {
        let (t0, t1) = (self.t_start(), self.t_end());
        if !(t >= t0.min(t1) && t <= t0.max(t1)) {
            return Err(SolveError::OutOfRange { t, t0, t1 });
        }
        let Some(dense) = &self.dense else {
            return Err(SolveError::invalid(
                "dense",
                "this solution was computed without dense output (Options::dense = false)",
            ));
        };
        if self.len() == 1 {
            out.copy_from_slice(self.state(0));
            return Ok(());
        }
        // Segment i spans [t_i, t_{i+1}]; the last one may be cut short by a stop event,
        // but its coefficients are those of the whole step, whose length is stored.
        let forward = t1 >= t0;
        let i = self
            .t
            .partition_point(|&ti| if forward { ti <= t } else { ti >= t })
            .clamp(1, self.len() - 1)
            - 1;
        let stride = dense.ncoef * self.dim + 1;
        let seg = &dense.coef[i * stride..(i + 1) * stride];
        let h = seg[0];
        let theta = if h == 0.0 { 0.0 } else { (t - self.t[i]) / h };
        eval_nested(&seg[1..], dense.ncoef, theta, out);
        Ok(())
    }

    /// The solution on `n` equally spaced times from start to end (both included).
    pub fn sample(&self, n: usize) -> Result<(Vec<f64>, Vec<Vec<f64>>), SolveError> {
        if n < 2 {
            return Err(SolveError::invalid(
                "samples",
                format!("needs at least 2 points, got {n}"),
            ));
        }
        let (t0, t1) = (self.t_start(), self.t_end());
        let ts: Vec<f64> = (0..n)
            .map(|k| {
                if k == n - 1 {
                    t1
                } else {
                    t0 + (t1 - t0) * k as f64 / (n - 1) as f64
                }
            })
            .collect();
        let ys = ts.iter().map(|&t| self.at(t)).collect::<Result<_, _>>()?;
        Ok((ts, ys))
    }
}
