//! # dynlab-core: the numerical core of dynlab
//!
//! Initial-value problems `y' = f(t, y)` solved by explicit Runge–Kutta methods written
//! as Butcher tableaus ([`tableau`]) and run by one stage loop, and by velocity Verlet for
//! second-order systems. Fixed-step methods (Euler, Heun, midpoint, RK4) and adaptive
//! embedded pairs (Bogacki–Shampine 3(2), Dormand–Prince 5(4), DOP853) share one driver
//! ([`solve`]); they differ only in how the step size is chosen. Every run can watch
//! [`Event`]s, keeps a dense interpolant ([`Solution::at`]), and reports [`Stats`].
//!
//! This crate does no I/O: no files, no terminal, no network.
//!
//! ```
//! use dynlab_core::{solve, FnSystem, Method, Options};
//! // y' = y, y(0) = 1: y(1) = e.
//! let growth = FnSystem::new(1, |_t, y: &[f64], dy: &mut [f64]| dy[0] = y[0]);
//! let sol = solve(&growth, (0.0, 1.0), [1.0], &Options::method(Method::Dop853).with_tol(1e-12, 1e-12), &[]).unwrap();
//! assert!((sol.final_state()[0] - std::f64::consts::E).abs() < 1e-11);
//! assert!((sol.at(0.5).unwrap()[0] - 0.5f64.exp()).abs() < 1e-11);
//! ```

pub mod budget;
mod error;
pub mod events;
mod options;
mod rk;
mod solution;
mod solve;
mod system;
pub mod tableau;
mod verlet;

pub use error::SolveError;
pub use events::{Action, Direction, Event, EventHit};
pub use options::{Method, Options, Tolerance};
pub use solution::{Solution, Stats, Status};
pub use solve::solve;
pub use system::{FnSystem, SecondOrder, State, System};
