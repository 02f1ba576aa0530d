//! Events: instants where a function g(t, y) changes sign.
//!
//! An event is data: a function, the direction of crossing that counts, and what to do
//! (record it, or stop the run there). Adaptive runs locate each root on the step's dense
//! interpolant with Brent's method to a few ulps of t; fixed-step runs interpolate g
//! linearly between the two step points that bracket the sign change, the way a student
//! does it in a spreadsheet, so that dynlab and the spreadsheet agree digit for digit.

/// Which sign changes of g count.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Direction {
    /// g goes from negative to non-negative.
    Rising,
    /// g goes from positive to non-positive.
    Falling,
    /// Either.
    Either,
}

/// What happens at an event.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Action {
    /// Record it and go on.
    Record,
    /// Record it and end the run there.
    Stop,
}

/// The event function g(t, y).
pub type EventFn<'a> = Box<dyn Fn(f64, &[f64]) -> f64 + 'a>;

/// An event function g(t, y) with its direction and action.
pub struct Event<'a> {
    /// A short name, for reports.
    pub name: String,
    /// The function whose roots are the events.
    pub g: EventFn<'a>,
    /// Which crossings count.
    pub direction: Direction,
    /// Record or stop.
    pub action: Action,
}

impl<'a> Event<'a> {
    /// An event that is recorded and does not stop the run.
    pub fn record(
        name: impl Into<String>,
        direction: Direction,
        g: impl Fn(f64, &[f64]) -> f64 + 'a,
    ) -> Self {
        Self {
            name: name.into(),
            g: Box::new(g),
            direction,
            action: Action::Record,
        }
    }

    /// An event that ends the run.
    pub fn stop(
        name: impl Into<String>,
        direction: Direction,
        g: impl Fn(f64, &[f64]) -> f64 + 'a,
    ) -> Self {
        Self {
            name: name.into(),
            g: Box::new(g),
            direction,
            action: Action::Stop,
        }
    }

    /// True when a change from `g0` to `g1` is a crossing in this event's direction.
    pub(crate) fn crosses(&self, g0: f64, g1: f64) -> bool {
        let rising = g0 < 0.0 && g1 >= 0.0;
        let falling = g0 > 0.0 && g1 <= 0.0;
        match self.direction {
            Direction::Rising => rising,
            Direction::Falling => falling,
            Direction::Either => rising || falling,
        }
    }
}

impl std::fmt::Debug for Event<'_> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Event")
            .field("name", &self.name)
            .field("direction", &self.direction)
            .field("action", &self.action)
            .finish()
    }
}

/// An event that happened.
#[derive(Debug, Clone, PartialEq)]
pub struct EventHit {
    /// Index of the event in the list given to the solver.
    pub index: usize,
    /// When.
    pub t: f64,
    /// The state then.
    pub y: Vec<f64>,
}

/// Brent's root finder (Brent, *Algorithms for Minimization without Derivatives*, 1973,
/// ch. 4, `zero`): inverse quadratic interpolation, secant and bisection, with the
/// guarantee of bisection. `f(a)` and `f(b)` must have opposite signs (or one be zero).
/// Returns a t with |error| ≤ 2 eps |t| + `tol`.
pub fn brent(mut f: impl FnMut(f64) -> f64, a: f64, b: f64, fa: f64, fb: f64, tol: f64) -> f64 {
    let (mut a, mut b, mut fa, mut fb) = (a, b, fa, fb);
    if fa == 0.0 {
        return a;
    }
    if fb == 0.0 {
        return b;
    }
    let mut c = a;
    let mut fc = fa;
    let mut d = b - a;
    let mut e = d;
    for _ in 0..200 {
        if fb.signum() == fc.signum() {
            c = a;
            fc = fa;
            d = b - a;
            e = d;
        }
        if fc.abs() < fb.abs() {
            a = b;
            b = c;
            c = a;
            fa = fb;
            fb = fc;
            fc = fa;
        }
        let tol1 = 2.0 * f64::EPSILON * b.abs() + 0.5 * tol;
        let m = 0.5 * (c - b);
        if m.abs() <= tol1 || fb == 0.0 {
            return b;
        }
        if e.abs() >= tol1 && fa.abs() > fb.abs() {
            // Interpolate: secant when only two points are distinct, else inverse quadratic.
            let s = fb / fa;
            let (mut p, mut q);
            if a == c {
                p = 2.0 * m * s;
                q = 1.0 - s;
            } else {
                let qa = fa / fc;
                let r = fb / fc;
                p = s * (2.0 * m * qa * (qa - r) - (b - a) * (r - 1.0));
                q = (qa - 1.0) * (r - 1.0) * (s - 1.0);
            }
            if p > 0.0 {
                q = -q;
            } else {
                p = -p;
            }
            if 2.0 * p < (3.0 * m * q - (tol1 * q).abs()).min((e * q).abs()) {
                e = d;
                d = p / q;
            } else {
                d = m;
                e = m;
            }
        } else {
            d = m;
            e = m;
        }
        a = b;
        fa = fb;
        b += if d.abs() > tol1 { d } else { tol1.copysign(m) };
        fb = f(b);
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn brent_finds_cos_root_to_machine_precision() {
        let mut calls = 0;
        let r = brent(
            |x| {
                calls += 1;
                x.cos()
            },
            1.0,
            2.0,
            1f64.cos(),
            2f64.cos(),
            0.0,
        );
        assert!((r - std::f64::consts::FRAC_PI_2).abs() < 4.0 * f64::EPSILON);
        assert!(calls < 15, "{calls} evaluations");
    }

    #[test]
    fn brent_solves_wallis_cubic() {
        // Wallis' x³ − 2x − 5 = 0, the classic test of root finders; root from
        // Cardano's formula.
        let f = |x: f64| x * x * x - 2.0 * x - 5.0;
        let q = 2.5f64;
        let d = (q * q - 8.0 / 27.0).sqrt();
        let exact = (q + d).cbrt() + (q - d).cbrt();
        let r = brent(f, 2.0, 3.0, f(2.0), f(3.0), 0.0);
        assert!((r - exact).abs() < 8.0 * f64::EPSILON, "{r} vs {exact}");
    }

    #[test]
    fn crossing_directions() {
        let up = Event::record("up", Direction::Rising, |_, _| 0.0);
        let down = Event::record("down", Direction::Falling, |_, _| 0.0);
        assert!(up.crosses(-1.0, 0.0) && up.crosses(-1.0, 2.0) && !up.crosses(1.0, -1.0));
        assert!(down.crosses(1.0, 0.0) && !down.crosses(0.0, -1.0) && !down.crosses(-1.0, 1.0));
    }
}
