//! How much work a model file may ask for, and how that work is stopped.
//!
//! A model file is small; what it asks dynlab to compute need not be. Differentiating
//! `tan(tan(…(x)))` copies the argument at every level, expanding a product of sums
//! multiplies its terms, and a second derivative of a long coupled T makes n² entries of
//! a mass matrix. So everything whose cost grows faster than the file — the derivation,
//! the simplifier, the compiler, the check of one model against another — draws on a
//! `Work` allowance counted in the units it actually spends (expression nodes made or
//! visited, bytes of the keys the simplifier prints), and stops with `Stop::Limit`
//! when the allowance is gone. Whatever it had built is dropped on the way out, so the
//! memory goes with it.
//!
//! The same counter watches the request's budget (`dynlab_core::budget`): every
//! [`CHECK_EVERY`] units it calls [`dynlab_core::budget::check`], so a server's time
//! limit, or a client that went away, stops a derivation or a simplification part way
//! (`Stop::Time`) as it stops a solver.
//!
//! The limits are far above what a course's mechanism needs (a double pendulum has 2
//! coordinates and derives in about 1 400 units; a course rarely goes beyond 6
//! coordinates) and low enough that the largest model they admit loads, derives,
//! compiles and checks in well under a second on a small shared machine (measured in
//! `crates/model/tests/budgets.rs`).

use dynlab_core::budget::{self, Exhausted};

/// The most generalized coordinates a `[lagrangian]` may have. The mass matrix has n²
/// entries, each a second derivative of T, and is solved (n³/3 operations) at every
/// evaluation of the right-hand side.
pub const MAX_COORDINATES: usize = 24;

/// The most states a model may have (a `[lagrangian]` one has two per coordinate).
pub const MAX_STATES: usize = 128;

/// Work (expression nodes made, counting every copy) that deriving a `[lagrangian]`'s
/// equations of motion may take: all of ∂L/∂q̇, the mass matrix and the right sides.
/// The entries that come out are smaller, so this also bounds their size (and so the
/// time to compile them). A double pendulum takes 1 400, an eight-link pendulum from
/// its Cartesian velocities 90 000.
pub const MAX_DERIVATION_WORK: usize = 500_000;

/// Work (nodes and key bytes) one expression's simplification may take before it is
/// abandoned and the expression shown as derived: about 50 ms.
pub const MAX_SIMPLIFY_WORK: usize = 1_000_000;

/// Work that simplifying all of a model's derived equations for display may take
/// together; past it the rest are shown as derived. A double pendulum takes 28 000, an
/// eight-link pendulum 980 000.
pub const MAX_SHOW_WORK: usize = 4_000_000;

/// The most operations the derived equations may have, as shown (simplified where
/// possible), to be printed in a statement or as LaTeX (a few hundred kB of text);
/// bigger ones are solved all the same, but not shown. An eight-link pendulum's are
/// 1 900.
pub const MAX_SHOWN_SIZE: usize = 20_000;

/// Units between two looks at the request's budget: a few hundred microseconds of work.
pub const CHECK_EVERY: usize = 4096;

/// Why counted work stopped.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) enum Stop {
    /// The allowance (its value) was spent.
    Limit(usize),
    /// The request's budget ran out or was cancelled.
    Time(Exhausted),
}

impl From<Exhausted> for Stop {
    fn from(e: Exhausted) -> Self {
        Stop::Time(e)
    }
}

/// An allowance of work units that also watches the request's budget.
#[derive(Debug)]
pub(crate) struct Work {
    spent: usize,
    limit: usize,
    next_check: usize,
}

impl Work {
    /// An allowance of `limit` units.
    pub(crate) fn new(limit: usize) -> Self {
        Work {
            spent: 0,
            limit,
            next_check: CHECK_EVERY,
        }
    }

    /// Neither a limit nor a look at the request's budget: for work on expressions whose
    /// size is already bounded (the tests, [`crate::expr::Expr::derivative`]).
    pub(crate) fn free() -> Self {
        Work {
            spent: 0,
            limit: usize::MAX,
            next_check: usize::MAX,
        }
    }

    /// Units spent so far.
    pub(crate) fn spent(&self) -> usize {
        self.spent
    }

    /// Takes `units` from the allowance.
    #[inline]
    pub(crate) fn spend(&mut self, units: usize) -> Result<(), Stop> {
        self.spent = self.spent.saturating_add(units);
        if self.spent > self.limit {
            return Err(Stop::Limit(self.limit));
        }
        if self.spent >= self.next_check {
            self.next_check = self.spent.saturating_add(CHECK_EVERY);
            budget::check()?;
        }
        Ok(())
    }
}

/// What a user reads when the request's budget stopped `doing` ("deriving the
/// equations of motion").
pub fn exhausted_message(e: &Exhausted, doing: &str) -> String {
    if e.cancelled {
        format!("the request was cancelled while {doing} (its answer is no longer wanted)")
    } else {
        format!(
            "the time limit of {} s for this request was hit while {doing}",
            e.seconds
        )
    }
}

/// `n` with thousands separated by spaces, as the limits are written in the docs
/// ("1 000 000").
pub fn grouped(n: usize) -> String {
    let digits = n.to_string();
    let mut out = String::new();
    for (i, c) in digits.chars().enumerate() {
        if i > 0 && (digits.len() - i).is_multiple_of(3) {
            out.push(' ');
        }
        out.push(c);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use dynlab_core::budget::Budget;

    #[test]
    fn work_stops_at_its_limit_and_at_a_cancelled_budget() {
        let mut w = Work::new(10);
        assert!(w.spend(10).is_ok());
        assert_eq!(w.spend(1), Err(Stop::Limit(10)));
        let b = Budget::new(100.0);
        b.cancel();
        let stopped = b.run(|| {
            let mut w = Work::new(usize::MAX);
            (0..10).try_for_each(|_| w.spend(CHECK_EVERY))
        });
        assert!(matches!(stopped, Err(Stop::Time(e)) if e.cancelled));
    }

    #[test]
    fn numbers_are_grouped_as_in_the_docs() {
        assert_eq!(grouped(1_000_000), "1 000 000");
        assert_eq!(grouped(24), "24");
        assert_eq!(grouped(8_000), "8 000");
    }
}
