//! What the integrators integrate: a right-hand side `y' = f(t, y)` and the state it acts on.

/// A system of first-order ordinary differential equations `y' = f(t, y)`.
///
/// ```
/// use dynlab_core::System;
/// /// Exponential decay y' = −y.
/// struct Decay;
/// impl System for Decay {
///     fn dim(&self) -> usize { 1 }
///     fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) { dy[0] = -y[0]; }
/// }
/// let mut dy = [0.0];
/// Decay.rhs(0.0, &[2.0], &mut dy);
/// assert_eq!(dy, [-2.0]);
/// ```
pub trait System {
    /// Number of state components.
    fn dim(&self) -> usize;

    /// Writes `f(t, y)` into `dy`. Both slices have length [`System::dim`].
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]);

    /// `Some` when the state is laid out as `y = [q, v]` (positions, then velocities, each
    /// of length `dim / 2`) with `q' = v`, so that velocity Verlet can integrate it.
    fn second_order(&self) -> Option<SecondOrder> {
        None
    }
}

/// Describes a second-order system `q'' = a(t, q, q')` stored as `y = [q, q']`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SecondOrder {
    /// True when the acceleration depends on the velocities (Coriolis terms, damping):
    /// Verlet then solves its half-step velocity equation by fixed-point iteration.
    pub velocity_dependent: bool,
}

impl<T: System + ?Sized> System for &T {
    fn dim(&self) -> usize {
        (**self).dim()
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        (**self).rhs(t, y, dy)
    }
    fn second_order(&self) -> Option<SecondOrder> {
        (**self).second_order()
    }
}

/// A system given by a closure, for tests and quick experiments.
///
/// ```
/// use dynlab_core::{FnSystem, System};
/// let osc = FnSystem::new(2, |_t, y: &[f64], dy: &mut [f64]| { dy[0] = y[1]; dy[1] = -y[0]; });
/// assert_eq!(osc.dim(), 2);
/// ```
pub struct FnSystem<F> {
    dim: usize,
    f: F,
    second_order: Option<SecondOrder>,
}

impl<F: Fn(f64, &[f64], &mut [f64])> FnSystem<F> {
    /// A first-order system of `dim` components.
    pub fn new(dim: usize, f: F) -> Self {
        Self {
            dim,
            f,
            second_order: None,
        }
    }

    /// Declares the system second-order (see [`System::second_order`]).
    pub fn second_order(mut self, velocity_dependent: bool) -> Self {
        self.second_order = Some(SecondOrder { velocity_dependent });
        self
    }
}

impl<F: Fn(f64, &[f64], &mut [f64])> System for FnSystem<F> {
    fn dim(&self) -> usize {
        self.dim
    }
    fn rhs(&self, t: f64, y: &[f64], dy: &mut [f64]) {
        (self.f)(t, y, dy)
    }
    fn second_order(&self) -> Option<SecondOrder> {
        self.second_order
    }
}

/// Storage for one state vector. Fixed-size arrays let the compiler unroll the stage
/// loop for small systems; `Vec<f64>` serves systems whose size is known only at run time.
pub trait State: Clone + std::fmt::Debug {
    /// A zero vector of the same length.
    fn zeros_like(&self) -> Self;
    /// The components.
    fn as_slice(&self) -> &[f64];
    /// The components, mutably.
    fn as_mut_slice(&mut self) -> &mut [f64];
    /// The most components a state of this type can have, when the type says
    /// (`[f64; N]`: N); lets the solver skip code that only serves larger states.
    const MAX_LEN: usize = usize::MAX;
}

impl<const N: usize> State for [f64; N] {
    const MAX_LEN: usize = N;
    #[inline(always)]
    fn zeros_like(&self) -> Self {
        [0.0; N]
    }
    #[inline(always)]
    fn as_slice(&self) -> &[f64] {
        self
    }
    #[inline(always)]
    fn as_mut_slice(&mut self) -> &mut [f64] {
        self
    }
}

impl State for Vec<f64> {
    #[inline(always)]
    fn zeros_like(&self) -> Self {
        vec![0.0; self.len()]
    }
    #[inline(always)]
    fn as_slice(&self) -> &[f64] {
        self
    }
    #[inline(always)]
    fn as_mut_slice(&mut self) -> &mut [f64] {
        self
    }
}
