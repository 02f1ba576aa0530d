//! Why a solve can fail. Never a panic, never a NaN passed off as a result.

/// A failed solve.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// An option or input is out of its domain; `field` names it.
    #[error("{field}: {reason}")]
    InvalidOption {
        /// The option or input at fault (`dt`, `rtol`, `t_end`, `y0[2]`, …).
        field: String,
        /// What is wrong with it.
        reason: String,
    },
    /// The adaptive step size fell below what floating point can resolve at `t`.
    #[error(
        "step size underflow at t = {t:.6e} s (h = {h:.3e} s): the problem is stiff or singular there"
    )]
    StepSizeUnderflow {
        /// Where it happened.
        t: f64,
        /// The step size that was too small.
        h: f64,
    },
    /// The run needed more steps than allowed.
    #[error(
        "the run needs more than its limit of {max_steps} steps (it got to t = {t:.6e} s): use a larger dt, looser tolerances or a shorter time span"
    )]
    MaxStepsExceeded {
        /// The limit.
        max_steps: usize,
        /// How far the run got.
        t: f64,
    },
    /// The run took longer than its wall-time budget ([`crate::Options::deadline`]).
    #[error(
        "the run took longer than its time limit of {seconds} s (it got to t = {t:.6e} s): use a larger dt, looser tolerances or a shorter time span"
    )]
    TimeLimitExceeded {
        /// The limit, in seconds of wall time.
        seconds: f64,
        /// How far the run got.
        t: f64,
    },
    /// The run was cancelled through its [`crate::budget::Budget`]: its answer is no
    /// longer wanted (the request timed out, or its client went away).
    #[error("the run was cancelled at t = {t:.6e} s: its answer is no longer wanted")]
    Cancelled {
        /// How far the run got.
        t: f64,
    },
    /// The state or its derivative stopped being finite: the solution diverged.
    #[error(
        "the solution is not finite at t = {t:.6e} s (component {component}): it diverges there, or dt is too large"
    )]
    NonFinite {
        /// Where it happened.
        t: f64,
        /// Which component.
        component: usize,
    },
    /// Dense output asked for a time outside the solved interval.
    #[error("t = {t} s is outside the solved interval [{t0}, {t1}] s")]
    OutOfRange {
        /// The requested time.
        t: f64,
        /// Start of the solution.
        t0: f64,
        /// End of the solution.
        t1: f64,
    },
}

impl SolveError {
    pub(crate) fn invalid(field: impl Into<String>, reason: impl Into<String>) -> Self {
        SolveError::InvalidOption {
            field: field.into(),
            reason: reason.into(),
        }
    }
}
