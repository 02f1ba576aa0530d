//! Work budgets: how long one request's computation may take, and how it is stopped.
//!
//! A server answers a request that runs too long with a refusal; that alone frees
//! nothing, because the thread computing it goes on. Here the computation itself stops:
//! whoever starts work for a request makes a [`Budget`] (a wall-time limit and a cancel
//! flag) and runs the work inside [`Budget::run`], which makes it the thread's *current*
//! budget. The loops that can run long — the solver's steps, the model crate's
//! differentiation and simplification — call [`check`] now and then and stop with an
//! [`Exhausted`] error once the time is up or the budget was cancelled (the client went
//! away, the server gave up waiting). Every solve, fit, sweep and check that one request
//! causes draws on the same budget, so a request that starts a hundred runs gets one
//! time limit, not a hundred.
//!
//! Outside [`Budget::run`] there is no budget and [`check`] always passes: the command
//! line and the library's users set their own limits where they want them.
//!
//! Work handed to other threads (a parallel sweep) takes the budget with it:
//! [`current`] on the starting thread, [`Budget::run`] on each worker.
//!
//! ```
//! use dynlab_core::budget::{self, Budget};
//! let b = Budget::new(10.0);
//! assert!(b.run(budget::check).is_ok());
//! b.cancel();
//! assert!(b.run(budget::check).unwrap_err().cancelled);
//! assert!(budget::check().is_ok()); // no budget outside `run`
//! ```

use std::cell::RefCell;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

/// A wall-time limit and a cancel flag, shared by every thread working for one request.
#[derive(Debug, Clone)]
pub struct Budget {
    inner: Arc<Inner>,
}

#[derive(Debug)]
struct Inner {
    deadline: Instant,
    seconds: f64,
    cancelled: AtomicBool,
}

/// Why a budgeted computation stopped.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("{}", self.describe())]
pub struct Exhausted {
    /// The time limit, in seconds.
    pub seconds: f64,
    /// True when the budget was cancelled (the answer is no longer wanted) rather than
    /// run out of time.
    pub cancelled: bool,
}

impl Exhausted {
    fn describe(&self) -> String {
        if self.cancelled {
            "the computation was cancelled (its answer is no longer wanted)".to_string()
        } else {
            format!(
                "the computation took longer than its time limit of {} s",
                self.seconds
            )
        }
    }
}

impl Budget {
    /// A budget of `seconds` of wall time from now (NaN or a negative value is taken as
    /// no time at all; infinity as no limit).
    pub fn new(seconds: f64) -> Self {
        let s = if seconds.is_nan() {
            0.0
        } else {
            seconds.max(0.0)
        };
        let now = Instant::now();
        let deadline = now
            .checked_add(Duration::from_secs_f64(s.min(1e9)))
            .unwrap_or(now);
        Self {
            inner: Arc::new(Inner {
                deadline,
                seconds: s,
                cancelled: AtomicBool::new(false),
            }),
        }
    }

    /// Stops every computation running under this budget at its next [`check`].
    pub fn cancel(&self) {
        self.inner.cancelled.store(true, Ordering::Relaxed);
    }

    /// The time limit, in seconds.
    pub fn seconds(&self) -> f64 {
        self.inner.seconds
    }

    /// `Ok` while there is time left and nobody cancelled.
    pub fn check(&self) -> Result<(), Exhausted> {
        let cancelled = self.inner.cancelled.load(Ordering::Relaxed);
        if cancelled || Instant::now() >= self.inner.deadline {
            Err(Exhausted {
                seconds: self.inner.seconds,
                cancelled,
            })
        } else {
            Ok(())
        }
    }

    /// Runs `f` with this budget as the thread's current one (the previous one is put
    /// back afterwards, also when `f` panics).
    pub fn run<T>(&self, f: impl FnOnce() -> T) -> T {
        struct Restore(Option<Budget>);
        impl Drop for Restore {
            fn drop(&mut self) {
                let previous = self.0.take();
                CURRENT.with(|c| *c.borrow_mut() = previous);
            }
        }
        let previous = CURRENT.with(|c| c.borrow_mut().replace(self.clone()));
        let _restore = Restore(previous);
        f()
    }

    /// A guard that cancels this budget when it is dropped: an async task holds it, so
    /// that when the task is dropped (a timeout, a client that went away) the blocking
    /// work it started stops too.
    pub fn cancel_on_drop(&self) -> CancelOnDrop {
        CancelOnDrop(self.clone())
    }
}

/// Cancels its budget when dropped ([`Budget::cancel_on_drop`]).
#[derive(Debug)]
pub struct CancelOnDrop(Budget);

impl CancelOnDrop {
    /// Lets the work finish: the budget is no longer cancelled on drop.
    pub fn disarm(self) {
        std::mem::forget(self);
    }
}

impl Drop for CancelOnDrop {
    fn drop(&mut self) {
        self.0.cancel();
    }
}

thread_local! {
    static CURRENT: RefCell<Option<Budget>> = const { RefCell::new(None) };
}

/// The current thread's budget, to hand to work started on other threads.
pub fn current() -> Option<Budget> {
    CURRENT.with(|c| c.borrow().clone())
}

/// `Ok` while the current thread's budget (if any) has time left. Costs a clock read:
/// call it every few thousand operations, not every one.
pub fn check() -> Result<(), Exhausted> {
    CURRENT.with(|c| match &*c.borrow() {
        Some(b) => b.check(),
        None => Ok(()),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_budget_runs_out_and_is_restored_after_run() {
        let b = Budget::new(0.0);
        let err = b.run(check).unwrap_err();
        assert!(!err.cancelled);
        assert_eq!(
            err.to_string(),
            "the computation took longer than its time limit of 0 s"
        );
        assert!(check().is_ok());
        let outer = Budget::new(100.0);
        outer.run(|| {
            assert!(b.run(check).is_err());
            assert!(check().is_ok(), "the outer budget is current again");
        });
    }

    #[test]
    fn dropping_the_guard_cancels_and_disarming_does_not() {
        let b = Budget::new(100.0);
        b.cancel_on_drop().disarm();
        assert!(b.check().is_ok());
        drop(b.cancel_on_drop());
        assert!(b.check().unwrap_err().cancelled);
    }

    #[test]
    fn nonsense_limits_are_no_time() {
        for s in [f64::NAN, -1.0, f64::NEG_INFINITY] {
            assert!(Budget::new(s).check().is_err(), "{s}");
        }
        assert!(Budget::new(f64::INFINITY).check().is_ok());
        assert!(Budget::new(1e300).check().is_ok());
    }
}
