//! Options of a solve: one struct with documented defaults, never a long argument list.

use crate::tableau::{self, Tableau};
use std::fmt;
use std::str::FromStr;

/// An integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Method {
    /// Explicit Euler, order 1, fixed step.
    Euler,
    /// Heun (explicit trapezoid, "modified Euler"), order 2, fixed step.
    Heun,
    /// Explicit midpoint, order 2, fixed step.
    Midpoint,
    /// Classical Runge–Kutta, order 4, fixed step.
    Rk4,
    /// Bogacki–Shampine 3(2), adaptive.
    Bs23,
    /// Dormand–Prince 5(4), adaptive, 4th-order dense output.
    Dopri5,
    /// Dormand–Prince 8(5,3), adaptive, 7th-order dense output.
    Dop853,
    /// Velocity Verlet (Störmer–Verlet), order 2, fixed step, second-order systems only.
    Verlet,
}

impl Method {
    /// Every method, in the order they are listed to users.
    pub const ALL: [Method; 8] = [
        Method::Euler,
        Method::Heun,
        Method::Midpoint,
        Method::Rk4,
        Method::Bs23,
        Method::Dopri5,
        Method::Dop853,
        Method::Verlet,
    ];

    /// The name users type.
    pub fn name(self) -> &'static str {
        match self {
            Method::Verlet => "verlet",
            m => m.tableau().map_or("?", |t| t.name),
        }
    }

    /// The Butcher tableau (every method but Verlet).
    pub fn tableau(self) -> Option<&'static Tableau> {
        Some(match self {
            Method::Euler => &tableau::EULER,
            Method::Heun => &tableau::HEUN,
            Method::Midpoint => &tableau::MIDPOINT,
            Method::Rk4 => &tableau::RK4,
            Method::Bs23 => &tableau::BS23,
            Method::Dopri5 => &tableau::DOPRI5,
            Method::Dop853 => &tableau::DOP853,
            Method::Verlet => return None,
        })
    }

    /// Order of accuracy.
    pub fn order(self) -> u32 {
        self.tableau().map_or(2, |t| t.order)
    }

    /// Order of the interpolant between steps (see [`tableau::DenseKind`]).
    pub fn dense_order(self) -> u32 {
        self.tableau().map_or(2, |t| t.dense_order())
    }

    /// True for the methods that choose their own step size.
    pub fn is_adaptive(self) -> bool {
        self.tableau().is_some_and(|t| t.is_adaptive())
    }
}

impl fmt::Display for Method {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Method {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let s = s.trim().to_ascii_lowercase();
        Method::ALL
            .into_iter()
            .find(|m| m.name() == s)
            .ok_or_else(|| {
                let names: Vec<_> = Method::ALL.iter().map(|m| m.name()).collect();
                format!("unknown method '{s}'; choose one of {}", names.join(", "))
            })
    }
}

/// A tolerance, the same for every component or one per component.
#[derive(Debug, Clone, PartialEq)]
pub enum Tolerance {
    /// One value for all components.
    Scalar(f64),
    /// One value per component.
    PerComponent(Vec<f64>),
}

impl From<f64> for Tolerance {
    fn from(v: f64) -> Self {
        Tolerance::Scalar(v)
    }
}

impl Tolerance {
    pub(crate) fn expand(&self, n: usize) -> Vec<f64> {
        match self {
            Tolerance::Scalar(v) => vec![*v; n],
            Tolerance::PerComponent(v) => v.clone(),
        }
    }
}

/// Options of a solve.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// The method. Default: [`Method::Dopri5`].
    pub method: Method,
    /// Relative tolerance of adaptive methods. Default 1e-6.
    pub rtol: Tolerance,
    /// Absolute tolerance of adaptive methods. Default 1e-9.
    pub atol: Tolerance,
    /// Fixed step size. Required by the fixed-step methods; given to an adaptive method
    /// it makes the run fixed-step too (same tableau, no step control). Default `None`.
    pub dt: Option<f64>,
    /// First step of an adaptive run. Default `None`: chosen by Hairer's `HINIT`
    /// (HNW I §II.4).
    pub h0: Option<f64>,
    /// Largest step of an adaptive run. Default `None`: the whole interval.
    pub h_max: Option<f64>,
    /// Largest number of step attempts. Default 1 000 000.
    pub max_steps: usize,
    /// Wall-time budget: the run stops with [`crate::SolveError::TimeLimitExceeded`]
    /// once this instant has passed (checked every 256 steps, a few microseconds apart),
    /// and the `f64` is the budget in seconds it was set from, for the message. Default
    /// `None`.
    pub deadline: Option<(std::time::Instant, f64)>,
    /// Keep the interpolant of every step so the solution can be evaluated at any t.
    /// Default true. Without it, only step points, events and statistics are kept.
    pub dense: bool,
}

impl Default for Options {
    fn default() -> Self {
        Self {
            method: Method::Dopri5,
            rtol: Tolerance::Scalar(1e-6),
            atol: Tolerance::Scalar(1e-9),
            dt: None,
            h0: None,
            h_max: None,
            max_steps: 1_000_000,
            deadline: None,
            dense: true,
        }
    }
}

impl Options {
    /// Options for `method` with otherwise default values.
    pub fn method(method: Method) -> Self {
        Self {
            method,
            ..Self::default()
        }
    }

    /// Sets a fixed step size.
    pub fn with_dt(mut self, dt: f64) -> Self {
        self.dt = Some(dt);
        self
    }

    /// Sets both tolerances.
    pub fn with_tol(mut self, rtol: f64, atol: f64) -> Self {
        self.rtol = Tolerance::Scalar(rtol);
        self.atol = Tolerance::Scalar(atol);
        self
    }

    /// True when the run will take fixed steps.
    pub fn is_fixed_step(&self) -> bool {
        self.dt.is_some() || !self.method.is_adaptive()
    }
}
