//! # Kinematic and kinetic analysis of an automotive slider-crank (paper §3.5)
//!
//! ```text
//!         y ▲
//!           │        B
//!           │      ●╲            crank AB (length r) turns about A at the origin,
//!           │ r  ╱    ╲  l       θ from +x counter-clockwise; the connecting rod BC
//!           │  ╱ θ      ╲        (length l, mass m_rod, mass centre D at distance d
//!         A ●────────────●[▓▓▓]◀── P     from B, I_D about D) drives the piston C
//!           │            C  piston       (mass m_piston) along the +x axis; the gas
//!                                        force P pushes the piston toward the crank.
//! ```
//!
//! ## Kinematics (prescribed motion, closed form)
//! The crank speeds up as ω = ω0 (1 − e^(−t/τ)) from θ(0) = 0, so
//!
//! ```text
//! θ(t) = ω0 (t − τ (1 − e^(−t/τ)))      α = θ̈ = (ω0/τ) e^(−t/τ)
//! ```
//!
//! (the paper writes e^(−3t), i.e. τ = 1/3 s). With B = r (cos θ, sin θ) and C = (x_C, 0),
//! the rod angle φ (direction B→C from +x, counter-clockwise) and the piston position are
//!
//! ```text
//! l sin φ = −r sin θ,   l cos φ = q = √(l² − r² sin² θ) > 0   (l > r)
//! x_C = r cos θ + q
//! ```
//!
//! Differentiating the constraint l sin φ = −r sin θ exactly (no finite differences):
//!
//! ```text
//! φ̇ = −r cos θ ω / q
//! φ̈ = (r sin θ ω² − r cos θ α − r sin θ φ̇²) / q
//! a_B = r α (−sin θ, cos θ) − r ω² (cos θ, sin θ)
//! a_P = a_B + s φ̈ (−sin φ, cos φ) − s φ̇² (cos φ, sin φ)    (P = B + s u, s = d for D, l for C)
//! ```
//!
//! with u = (cos φ, sin φ); the y component of a_C vanishes identically.
//!
//! ## Kinetics (Newton–Euler, gravity ignored, no friction)
//! F_B is the force of the crank on the rod at B, F_C the force of the piston on the rod at
//! C, N the wall's normal force on the piston. Five equations for the five unknowns:
//!
//! ```text
//! piston:  m_piston a_C = −F_C + (−P, N)
//! rod:     m_rod a_D    = F_B + F_C
//!          I_D φ̈        = (B − D) × F_B + (C − D) × F_C
//! ```
//!
//! They are solved by elimination every instant: the piston's x equation gives
//! F_Cx = −P − m_piston a_C; with F_B = m_rod a_D − F_C the moment equation becomes
//! l (u × F_C) = I_D φ̈ + d m_rod (u × a_D), which gives F_Cy (u_x = q/l > 0); then
//! F_B = m_rod a_D − F_C and N = F_Cy.
//!
//! The output torque is the torque about A that the rod's push −F_B on the crank at B
//! delivers to the crankshaft, less what the crank's own inertia takes:
//! `torque = (r_B × (−F_B))_z − I_A α`, positive along +θ. The pin-force angles are the
//! directions of F_B and F_C measured from the rod's direction B→C, counter-clockwise,
//! wrapped to (−π, π].
//!
//! ## Gas force
//! `pressure = piecewise`: P = 3000 N for θ mod 2π in [0, π) (explosion), 750 N otherwise
//! (exhaust). `pressure = fourier` (default) replaces it by the first `fourier_terms`
//! non-zero terms of its Fourier series, constant term included. The coefficients are
//! computed here from the definition of the piecewise force (closed-form integrals of the
//! two constant pieces, with cos kπ = (−1)^k and sin kπ = 0 evaluated exactly):
//! a0/2 = 1875, a_k = 0, b_k = 2·(3000 − 750)/(kπ) for odd k and 0 for even k, so the default
//! `fourier_terms = 4` is the paper's 1875 + (4500 sin θ + 1500 sin 3θ + 900 sin 5θ)/π.
//!
//! ## Results: one steady-state cycle (ω = ω0, α = 0)
//! Every `max_` is the largest magnitude over θ ∈ [0, 2π). Each quantity is sampled on
//! 2048 points per smooth piece of the cycle and every sampled local maximum is refined with
//! Brent's minimiser (Brent 1973, ch. 5) on the bracket of its two neighbours, so maxima and
//! their angles are exact to ~1e-8 rad in θ and to rounding in value. With the piecewise
//! force the forces and torque jump at θ = 0 and θ = π: the cycle is then split into the two
//! closed pieces [0, π] and [π, 2π], each evaluated with its own constant P, so a maximum at
//! a jump is the larger of the two one-sided limits and its angle is that of the jump.
//! When two angles give the same maximum (|φ̈| at θ = ±π/2, by symmetry) the first one in
//! [0, 2π) is reported.
//! `mean_torque` is the mean over θ (θ is uniform in time at constant ω) by composite
//! 10-point Gauss–Legendre on each smooth piece, panels doubled until two estimates agree
//! to 1e-13. Over a cycle the kinetic energy returns to its start, so the mean power equals
//! the gas work per cycle over the period: 4500 r ω0/(2π) for the piecewise force, and for
//! every Fourier truncation with `fourier_terms` ≥ 2 too: −dx_C/dθ = r sin θ + r² sin θ cos θ/q,
//! only the sin θ term of P works against r sin θ, and sin θ cos θ/q is odd about θ = π/2
//! while every odd harmonic is even about it (the constant alone, `fourier_terms = 1`, does
//! no work).
//! Extra result keys (limiting positions of the rod, the paper's question):
//! `theta_max_rod_alpha`, `theta_max_aD`.
//!
//! ## Time series
//! Over [0, t_end] on a uniform grid of 100 points per revolution at ω0 (at least 201 rows,
//! at most 100 001: a very long run is then sampled more coarsely than that). `theta` is
//! the crank angle unwrapped (θ(t)), `phi` the rod angle, `N` the wall force.
//!
//! Nothing is integrated (the motion is prescribed in closed form), so the numerics options
//! are not used and `stats` is `None`.

use crate::activity::{Activity, ActivityError, Numerics, Outcome, ResultSpec, Table};
use crate::param::{Bound, Default, Kind, ParamError, ParamSpec, Params, fmt_num};
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Shape, Source, Style, TrailSpec};
use std::f64::consts::PI;

/// The activity.
pub struct SliderCrank;

const TWO_PI: f64 = 2.0 * PI;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "omega0",
        symbol: "ω0",
        kind: Kind::Quantity(Dimension::ANGULAR_SPEED),
        default: Default::Number(3000.0 * TWO_PI / 60.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "steady crank speed (3000 rpm)",
    },
    ParamSpec {
        name: "tau",
        symbol: "τ",
        kind: Kind::Quantity(Dimension::TIME),
        default: Default::Number(1.0 / 3.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "time constant of the spin-up ω = ω0 (1 − e^(−t/τ))",
    },
    ParamSpec {
        name: "r",
        symbol: "r",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.05),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "crank length AB",
    },
    ParamSpec {
        name: "l",
        symbol: "l",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.15),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "connecting-rod length BC (l > r)",
    },
    ParamSpec {
        name: "d",
        symbol: "d",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.05),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "distance BD from the crank pin to the rod's mass centre (d ≤ l)",
    },
    ParamSpec {
        name: "m_rod",
        symbol: "m_rod",
        kind: Kind::Quantity(Dimension::MASS),
        default: Default::Number(0.5),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "connecting-rod mass",
    },
    ParamSpec {
        name: "I_D",
        symbol: "I_D",
        kind: Kind::Quantity(Dimension::MOMENT_OF_INERTIA),
        default: Default::Number(0.001),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "moment of inertia of the rod about its mass centre D",
    },
    ParamSpec {
        name: "m_piston",
        symbol: "m_piston",
        kind: Kind::Quantity(Dimension::MASS),
        default: Default::Number(0.4),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "piston mass",
    },
    ParamSpec {
        name: "I_A",
        symbol: "I_A",
        kind: Kind::Quantity(Dimension::MOMENT_OF_INERTIA),
        default: Default::Number(0.0),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "moment of inertia of the crank about A (0: massless crank)",
    },
    ParamSpec {
        name: "pressure",
        symbol: "P(θ)",
        kind: Kind::Choice(&["fourier", "piecewise"]),
        default: Default::Choice("fourier"),
        min: Bound::None,
        max: Bound::None,
        meaning: "gas force: its Fourier series truncated, or the piecewise 3000 N / 750 N",
    },
    ParamSpec {
        name: "fourier_terms",
        symbol: "N",
        kind: Kind::Integer,
        default: Default::Number(4.0),
        min: Bound::Inclusive(1.0),
        max: Bound::Inclusive(200.0),
        meaning: "non-zero terms of the Fourier series kept, constant included (pressure = fourier)",
    },
    ParamSpec {
        name: "t_end",
        symbol: "t_end",
        kind: Kind::Quantity(Dimension::TIME),
        default: Default::Number(1.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "end of the time series",
    },
];

const RESULTS: &[ResultSpec] = &[
    ResultSpec {
        key: "max_piston_accel",
        unit: "m/s²",
        meaning: "largest |a_C| over a steady cycle",
    },
    ResultSpec {
        key: "theta_max_piston_accel",
        unit: "rad",
        meaning: "crank angle of the largest |a_C| (a limiting position), in (−π, π]",
    },
    ResultSpec {
        key: "max_rod_alpha",
        unit: "rad/s²",
        meaning: "largest |φ̈| of the connecting rod over a steady cycle",
    },
    ResultSpec {
        key: "max_aD",
        unit: "m/s²",
        meaning: "largest |a_D| of the rod's mass centre over a steady cycle",
    },
    ResultSpec {
        key: "max_force_B",
        unit: "N",
        meaning: "largest |F_B| (crank on rod at B) over a steady cycle",
    },
    ResultSpec {
        key: "max_force_C",
        unit: "N",
        meaning: "largest |F_C| (piston on rod at C) over a steady cycle",
    },
    ResultSpec {
        key: "max_torque",
        unit: "N·m",
        meaning: "largest |output torque| over a steady cycle",
    },
    ResultSpec {
        key: "mean_torque",
        unit: "N·m",
        meaning: "mean output torque over a steady cycle",
    },
    ResultSpec {
        key: "power",
        unit: "W",
        meaning: "mean output power over a steady cycle (mean of torque × ω0)",
    },
    ResultSpec {
        key: "power_hp",
        unit: "hp",
        meaning: "power / 745.7",
    },
    ResultSpec {
        key: "theta_max_rod_alpha",
        unit: "rad",
        meaning: "crank angle of the largest |φ̈| (a limiting position), in (−π, π]",
    },
    ResultSpec {
        key: "theta_max_aD",
        unit: "rad",
        meaning: "crank angle of the largest |a_D| (a limiting position), in (−π, π]",
    },
];

/// Gas force during the explosion half of the cycle, θ mod 2π in [0, π) (N).
pub const P_EXPLOSION: f64 = 3000.0;
/// Gas force during the exhaust half, θ mod 2π in [π, 2π) (N).
pub const P_EXHAUST: f64 = 750.0;
/// The piecewise force as data: (value, start, end) with start and end in multiples of π.
const PIECES: [(f64, i64, i64); 2] = [(P_EXPLOSION, 0, 1), (P_EXHAUST, 1, 2)];
/// Watts per (mechanical) horsepower.
const WATTS_PER_HP: f64 = 745.7;

/// cos(kπ), exactly.
fn cos_k_pi(k: i64) -> f64 {
    if k.rem_euclid(2) == 0 { 1.0 } else { -1.0 }
}

/// The piecewise gas force P(θ).
pub fn piecewise_pressure(theta: f64) -> f64 {
    if theta.rem_euclid(TWO_PI) < PI {
        P_EXPLOSION
    } else {
        P_EXHAUST
    }
}

/// A truncated Fourier series a0/2 + Σ (a_k cos kθ + b_k sin kθ).
#[derive(Debug, Clone, PartialEq)]
pub struct FourierSeries {
    /// a0/2, the mean.
    pub mean: f64,
    /// (k, a_k, b_k) for the harmonics kept.
    pub terms: Vec<(u32, f64, f64)>,
}

impl FourierSeries {
    /// The first `n` non-zero terms (constant included) of the series of the piecewise
    /// force, from the coefficient integrals of its constant pieces:
    /// a0/2 = (1/2π) Σ P_j (θ_j1 − θ_j0),
    /// a_k = (1/π) Σ P_j (sin kθ_j1 − sin kθ_j0)/k,
    /// b_k = (1/π) Σ P_j (cos kθ_j0 − cos kθ_j1)/k,
    /// with the piece ends θ = jπ, where sin kjπ = 0 and cos kjπ = (−1)^(kj) exactly.
    pub fn of_piecewise(n: usize) -> Self {
        let mean = PIECES
            .iter()
            .map(|&(p, s, e)| p * (e - s) as f64 * PI)
            .sum::<f64>()
            / TWO_PI;
        let mut count = usize::from(mean != 0.0);
        let mut terms = Vec::new();
        let mut k: i64 = 0;
        // Every other harmonic is non-zero, so this ends after about 2n harmonics.
        while count < n && k < 4 * n as i64 + 4 {
            k += 1;
            let kf = k as f64;
            let a_k = 0.0; // Σ P_j (sin k e π − sin k s π)/(kπ): every sine of kjπ is 0.
            let b_k = PIECES
                .iter()
                .map(|&(p, s, e)| p * (cos_k_pi(k * s) - cos_k_pi(k * e)) / kf)
                .sum::<f64>()
                / PI;
            let nonzero = usize::from(a_k != 0.0) + usize::from(b_k != 0.0);
            if nonzero > 0 {
                terms.push((k as u32, a_k, b_k));
                count += nonzero;
            }
        }
        Self { mean, terms }
    }

    /// The value at θ.
    pub fn value(&self, theta: f64) -> f64 {
        self.mean
            + self
                .terms
                .iter()
                .map(|&(k, a, b)| {
                    let kt = f64::from(k) * theta;
                    a * kt.cos() + b * kt.sin()
                })
                .sum::<f64>()
    }
}

/// The gas force model.
#[derive(Debug, Clone, PartialEq)]
pub enum Pressure {
    /// The truncated Fourier series.
    Fourier(FourierSeries),
    /// The piecewise-constant force with its jumps.
    Piecewise,
}

impl Pressure {
    /// P(θ) (N).
    pub fn at(&self, theta: f64) -> f64 {
        match self {
            Pressure::Fourier(s) => s.value(theta),
            Pressure::Piecewise => piecewise_pressure(theta),
        }
    }
}

/// Positions, velocities and accelerations at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinematics {
    /// Crank angle θ (rad).
    pub theta: f64,
    /// Crank angular velocity ω (rad/s).
    pub omega: f64,
    /// Crank angular acceleration α (rad/s²).
    pub alpha: f64,
    /// Rod angle φ of B→C from +x (rad).
    pub phi: f64,
    /// Rod angular velocity φ̇ (rad/s).
    pub rod_omega: f64,
    /// Rod angular acceleration φ̈ (rad/s²).
    pub rod_alpha: f64,
    /// Crank pin B (m).
    pub b: [f64; 2],
    /// Velocity of B (m/s).
    pub v_b: [f64; 2],
    /// Acceleration of B (m/s²).
    pub a_b: [f64; 2],
    /// Rod mass centre D (m).
    pub d: [f64; 2],
    /// Velocity of D (m/s).
    pub v_d: [f64; 2],
    /// Acceleration of D (m/s²).
    pub a_d: [f64; 2],
    /// Piston pin C (m).
    pub c: [f64; 2],
    /// Velocity of C (m/s).
    pub v_c: [f64; 2],
    /// Acceleration of C (m/s²).
    pub a_c: [f64; 2],
}

/// Forces and torque at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Kinetics {
    /// Gas force P on the piston (N, pushing toward −x).
    pub p: f64,
    /// Force of the crank on the rod at B (N).
    pub f_b: [f64; 2],
    /// Force of the piston on the rod at C (N).
    pub f_c: [f64; 2],
    /// Normal force of the cylinder wall on the piston (N, along +y).
    pub n: f64,
    /// Output torque on the crankshaft about A, positive along +θ (N·m).
    pub torque: f64,
}

fn cross(a: [f64; 2], b: [f64; 2]) -> f64 {
    a[0] * b[1] - a[1] * b[0]
}

fn norm(a: [f64; 2]) -> f64 {
    a[0].hypot(a[1])
}

/// An angle wrapped to (−π, π].
pub fn wrap_angle(x: f64) -> f64 {
    let y = x.rem_euclid(TWO_PI);
    if y > PI { y - TWO_PI } else { y }
}

/// The mechanism with the paper's symbols.
#[derive(Debug, Clone, PartialEq)]
pub struct Model {
    /// Steady crank speed ω0 (rad/s).
    pub omega0: f64,
    /// Spin-up time constant τ (s).
    pub tau: f64,
    /// Crank length r (m).
    pub r: f64,
    /// Rod length l (m).
    pub l: f64,
    /// Distance BD (m).
    pub d: f64,
    /// Rod mass (kg).
    pub m_rod: f64,
    /// Rod moment of inertia about D (kg·m²).
    pub i_d: f64,
    /// Piston mass (kg).
    pub m_piston: f64,
    /// Crank moment of inertia about A (kg·m²).
    pub i_a: f64,
    /// Gas force.
    pub pressure: Pressure,
}

impl Model {
    /// From the parameter values (already checked).
    pub fn new(p: &Params) -> Self {
        let pressure = if p.choice("pressure") == "piecewise" {
            Pressure::Piecewise
        } else {
            Pressure::Fourier(FourierSeries::of_piecewise(
                p.num("fourier_terms").clamp(1.0, 200.0) as usize,
            ))
        };
        Self {
            omega0: p.num("omega0"),
            tau: p.num("tau"),
            r: p.num("r"),
            l: p.num("l"),
            d: p.num("d"),
            m_rod: p.num("m_rod"),
            i_d: p.num("I_D"),
            m_piston: p.num("m_piston"),
            i_a: p.num("I_A"),
            pressure,
        }
    }

    /// The drive law at time t: (θ, ω, α).
    pub fn drive(&self, t: f64) -> (f64, f64, f64) {
        let (w0, tau) = (self.omega0, self.tau);
        let decay = (-t / tau).exp();
        // θ = ω0 (t − τ (1 − e^(−t/τ))); 1 − e^(−x) via exp_m1 keeps early times exact.
        let theta = w0 * (t + tau * (-t / tau).exp_m1());
        // ω = ω0 (1 − e^(−t/τ))
        let omega = -w0 * (-t / tau).exp_m1();
        // α = (ω0/τ) e^(−t/τ)
        let alpha = w0 / tau * decay;
        (theta, omega, alpha)
    }

    /// Kinematics at crank angle θ, speed ω and acceleration α.
    pub fn kinematics(&self, theta: f64, omega: f64, alpha: f64) -> Kinematics {
        let Model { r, l, d, .. } = *self;
        let (s, c) = theta.sin_cos();
        // B = r (cos θ, sin θ)
        let b = [r * c, r * s];
        let v_b = [-r * omega * s, r * omega * c];
        // a_B = r α (−sin θ, cos θ) − r ω² (cos θ, sin θ)
        let a_b = [
            -r * alpha * s - r * omega * omega * c,
            r * alpha * c - r * omega * omega * s,
        ];
        // l sin φ = −r sin θ, l cos φ = q = √(l² − r² sin² θ)
        let q = ((l - r * s) * (l + r * s)).sqrt();
        let (sin_phi, cos_phi) = (-r * s / l, q / l);
        let phi = sin_phi.atan2(cos_phi);
        // φ̇ = −r cos θ ω / q
        let rod_omega = -r * c * omega / q;
        // φ̈ = (r sin θ ω² − r cos θ α − r sin θ φ̇²) / q
        let rod_alpha = (r * s * omega * omega - r * c * alpha - r * s * rod_omega * rod_omega) / q;
        let u = [cos_phi, sin_phi];
        let n = [-sin_phi, cos_phi];
        // A point at distance `at` from B along the rod: P = B + at u,
        // v_P = v_B + at φ̇ n, a_P = a_B + at φ̈ n − at φ̇² u.
        let point = |at: f64| {
            (
                [b[0] + at * u[0], b[1] + at * u[1]],
                [
                    v_b[0] + at * rod_omega * n[0],
                    v_b[1] + at * rod_omega * n[1],
                ],
                [
                    a_b[0] + at * rod_alpha * n[0] - at * rod_omega * rod_omega * u[0],
                    a_b[1] + at * rod_alpha * n[1] - at * rod_omega * rod_omega * u[1],
                ],
            )
        };
        let (pd, v_d, a_d) = point(d);
        let (_, v_c, a_c) = point(l);
        // C is on the x axis by construction: x_C = r cos θ + q, and the y parts of v_C and
        // a_C vanish identically; write them as exactly 0 rather than as rounding noise.
        Kinematics {
            theta,
            omega,
            alpha,
            phi,
            rod_omega,
            rod_alpha,
            b,
            v_b,
            a_b,
            d: pd,
            v_d,
            a_d,
            c: [r * c + q, 0.0],
            v_c: [v_c[0], 0.0],
            a_c: [a_c[0], 0.0],
        }
    }

    /// Kinematics at time t of the spin-up.
    pub fn at_time(&self, t: f64) -> Kinematics {
        let (theta, omega, alpha) = self.drive(t);
        self.kinematics(theta, omega, alpha)
    }

    /// Pin forces, wall force and output torque for these kinematics and gas force P.
    pub fn kinetics(&self, k: &Kinematics, p: f64) -> Kinetics {
        let Model {
            l,
            d,
            m_rod,
            i_d,
            m_piston,
            i_a,
            ..
        } = *self;
        let u = [k.phi.cos(), k.phi.sin()];
        // Piston, x: m_piston a_C = −F_Cx − P
        let f_cx = -p - m_piston * k.a_c[0];
        // Rod moment about D with F_B = m_rod a_D − F_C:
        // l (u × F_C) = I_D φ̈ + d m_rod (u × a_D), u × F_C = u_x F_Cy − u_y F_Cx
        let u_cross_fc = (i_d * k.rod_alpha + d * m_rod * cross(u, k.a_d)) / l;
        let f_cy = (u_cross_fc + u[1] * f_cx) / u[0];
        let f_c = [f_cx, f_cy];
        // Rod: m_rod a_D = F_B + F_C
        let f_b = [m_rod * k.a_d[0] - f_cx, m_rod * k.a_d[1] - f_cy];
        // Piston, y: 0 = −F_Cy + N
        let n = f_cy;
        // torque = (r_B × (−F_B))_z − I_A α
        let torque = cross(k.b, [-f_b[0], -f_b[1]]) - i_a * k.alpha;
        Kinetics {
            p,
            f_b,
            f_c,
            n,
            torque,
        }
    }

    /// The smooth pieces of a steady cycle: (θ start, θ end, P on the piece, or None for
    /// the Fourier force, whose single piece is a whole period).
    fn cycle_pieces(&self) -> Vec<(f64, f64, Option<f64>)> {
        match self.pressure {
            Pressure::Fourier(_) => vec![(0.0, TWO_PI, None)],
            Pressure::Piecewise => PIECES
                .iter()
                .map(|&(p, s, e)| (s as f64 * PI, e as f64 * PI, Some(p)))
                .collect(),
        }
    }

    /// Steady-state state at θ (ω = ω0, α = 0), with P fixed to `piece_p` when given.
    fn steady(&self, theta: f64, piece_p: Option<f64>) -> (Kinematics, Kinetics) {
        let k = self.kinematics(theta, self.omega0, 0.0);
        let p = piece_p.unwrap_or_else(|| self.pressure.at(theta));
        let f = self.kinetics(&k, p);
        (k, f)
    }

    /// The steady cycle sampled once, for the largest values of several quantities.
    pub fn steady_cycle(&self) -> SteadyCycle<'_> {
        let pieces = self.cycle_pieces();
        let periodic = pieces.len() == 1;
        let n = if periodic { SAMPLES } else { SAMPLES + 1 };
        let pieces = pieces
            .into_iter()
            .map(|(a, b, p)| {
                let h = (b - a) / SAMPLES as f64;
                let states = (0..n).map(|i| self.steady(a + i as f64 * h, p)).collect();
                SampledPiece { a, b, p, states }
            })
            .collect();
        SteadyCycle {
            model: self,
            periodic,
            pieces,
        }
    }

    /// Mean of q over a steady cycle (mean over θ, which is uniform in time).
    pub fn cycle_mean(&self, q: impl Fn(&Kinematics, &Kinetics) -> f64) -> f64 {
        let total: f64 = self
            .cycle_pieces()
            .into_iter()
            .map(|(a, b, pp)| {
                integrate(
                    |theta| {
                        let (k, kin) = self.steady(theta, pp);
                        q(&k, &kin)
                    },
                    a,
                    b,
                )
            })
            .sum();
        total / TWO_PI
    }
}

/// Samples per smooth piece of the cycle before refinement.
const SAMPLES: usize = 2048;

/// A steady cycle sampled at `SAMPLES` crank angles per smooth piece: each result scans
/// the same samples, and only the refinement of its peaks evaluates the model again.
pub struct SteadyCycle<'m> {
    model: &'m Model,
    periodic: bool,
    pieces: Vec<SampledPiece>,
}

/// One smooth piece [a, b] of the cycle, its pressure (None: the Fourier force) and the
/// states at a + i (b − a) / `SAMPLES`.
struct SampledPiece {
    a: f64,
    b: f64,
    p: Option<f64>,
    states: Vec<(Kinematics, Kinetics)>,
}

impl SteadyCycle<'_> {
    /// Largest |q| over the cycle and the crank angle (wrapped) where it happens.
    pub fn max(&self, q: impl Fn(&Kinematics, &Kinetics) -> f64) -> (f64, f64) {
        let mut best = (0.0, f64::NEG_INFINITY);
        for piece in &self.pieces {
            let f = |theta: f64| {
                let (k, kin) = self.model.steady(theta, piece.p);
                q(&k, &kin).abs()
            };
            let ys: Vec<f64> = piece.states.iter().map(|(k, f)| q(k, f).abs()).collect();
            let (theta, v) = max_on_interval(&f, &ys, piece.a, piece.b, self.periodic);
            if v > best.1 {
                best = (theta, v);
            }
        }
        (wrap_angle(best.0), best.1)
    }
}

/// Largest f over [a, b] from its samples `ys` at a + i (b − a) / `SAMPLES`: each sampled
/// local maximum is refined with Brent's minimiser on the bracket of its neighbours.
/// `periodic`: f has period b − a, so the neighbours wrap around and brackets may extend
/// past the ends; otherwise the ends are candidates in their own right (one-sided limits
/// at a jump).
fn max_on_interval(
    f: &impl Fn(f64) -> f64,
    ys: &[f64],
    a: f64,
    b: f64,
    periodic: bool,
) -> (f64, f64) {
    let h = (b - a) / SAMPLES as f64;
    let n = ys.len();
    let xs: Vec<f64> = (0..n).map(|i| a + i as f64 * h).collect();
    let mut best = (a, f64::NEG_INFINITY);
    for i in 0..n {
        let left = if i > 0 {
            Some(ys[i - 1])
        } else if periodic {
            Some(ys[n - 1])
        } else {
            None
        };
        let right = if i + 1 < n {
            Some(ys[i + 1])
        } else if periodic {
            Some(ys[0])
        } else {
            None
        };
        let is_peak = left.is_none_or(|v| ys[i] >= v) && right.is_none_or(|v| ys[i] >= v);
        if !is_peak || !ys[i].is_finite() {
            continue;
        }
        let lo = if left.is_some() { xs[i] - h } else { xs[i] };
        let hi = if right.is_some() { xs[i] + h } else { xs[i] };
        let mut cand = (xs[i], ys[i]);
        if hi > lo {
            let (x, negv) = localmin(|x| -f(x), lo, hi, 1e-13);
            // Keep the sample unless refinement strictly improves on it (a maximum that
            // is exactly a sample point, like θ = 0, stays exact).
            if -negv > cand.1 {
                cand = (x, -negv);
            }
        }
        if cand.1 > best.1 {
            best = cand;
        }
    }
    best
}

/// Brent's minimiser (Brent, *Algorithms for Minimization without Derivatives*, 1973,
/// ch. 5, procedure `localmin`): golden section with parabolic steps on [a, b].
fn localmin(f: impl Fn(f64) -> f64, a: f64, b: f64, tol: f64) -> (f64, f64) {
    let golden = 0.5 * (3.0 - 5f64.sqrt());
    let eps = f64::EPSILON.sqrt();
    let (mut a, mut b) = (a, b);
    let mut x = a + golden * (b - a);
    let (mut w, mut v) = (x, x);
    let mut fx = f(x);
    let (mut fw, mut fv) = (fx, fx);
    let (mut d, mut e) = (0.0f64, 0.0f64);
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        let tol1 = eps * x.abs() + tol / 3.0;
        let t2 = 2.0 * tol1;
        if (x - m).abs() <= t2 - 0.5 * (b - a) {
            break;
        }
        let mut parabolic = false;
        if e.abs() > tol1 {
            let r = (x - w) * (fx - fv);
            let mut q = (x - v) * (fx - fw);
            let mut p = (x - v) * q - (x - w) * r;
            q = 2.0 * (q - r);
            if q > 0.0 {
                p = -p;
            } else {
                q = -q;
            }
            let r = e;
            e = d;
            if p.abs() < (0.5 * q * r).abs() && p > q * (a - x) && p < q * (b - x) {
                d = p / q;
                let u = x + d;
                if u - a < t2 || b - u < t2 {
                    d = if x < m { tol1 } else { -tol1 };
                }
                parabolic = true;
            }
        }
        if !parabolic {
            e = if x < m { b - x } else { a - x };
            d = golden * e;
        }
        let u = x + if d.abs() >= tol1 {
            d
        } else if d > 0.0 {
            tol1
        } else {
            -tol1
        };
        let fu = f(u);
        if fu <= fx {
            if u < x {
                b = x;
            } else {
                a = x;
            }
            (v, fv, w, fw, x, fx) = (w, fw, x, fx, u, fu);
        } else {
            if u < x {
                a = u;
            } else {
                b = u;
            }
            if fu <= fw || w == x {
                (v, fv, w, fw) = (w, fw, u, fu);
            } else if fu <= fv || v == x || v == w {
                (v, fv) = (u, fu);
            }
        }
    }
    (x, fx)
}

/// Nodes and weights of n-point Gauss–Legendre on [−1, 1], by Newton's method on the
/// Legendre recurrence (Press et al., *Numerical Recipes*, §4.6 `gauleg`).
fn gauss_legendre(n: usize) -> Vec<(f64, f64)> {
    let mut rule = Vec::with_capacity(n);
    for i in 0..n {
        let mut x = (PI * (i as f64 + 0.75) / (n as f64 + 0.5)).cos();
        let mut dp = 1.0;
        for _ in 0..100 {
            let (mut p0, mut p1) = (1.0, x);
            for j in 2..=n {
                let jf = j as f64;
                (p0, p1) = (p1, ((2.0 * jf - 1.0) * x * p1 - (jf - 1.0) * p0) / jf);
            }
            dp = n as f64 * (x * p1 - p0) / (x * x - 1.0);
            let dx = p1 / dp;
            x -= dx;
            if dx.abs() < 1e-16 {
                break;
            }
        }
        rule.push((x, 2.0 / ((1.0 - x * x) * dp * dp)));
    }
    rule
}

/// ∫_a^b f by composite 10-point Gauss–Legendre, doubling the panels until two estimates
/// agree to 1e-13 (relative to the integral of |f|), at most 8192 panels.
fn integrate(f: impl Fn(f64) -> f64, a: f64, b: f64) -> f64 {
    let rule = gauss_legendre(10);
    let composite = |panels: usize| {
        let h = (b - a) / panels as f64;
        let (mut sum, mut abs) = (0.0, 0.0);
        for j in 0..panels {
            let mid = a + (j as f64 + 0.5) * h;
            for &(x, w) in &rule {
                let v = w * f(mid + 0.5 * h * x);
                sum += v;
                abs += v.abs();
            }
        }
        (0.5 * h * sum, 0.5 * h * abs)
    };
    let mut panels = 16;
    let (mut prev, _) = composite(panels);
    while panels < 8192 {
        panels *= 2;
        let (next, abs) = composite(panels);
        if (next - prev).abs() <= 1e-13 * abs {
            return next;
        }
        prev = next;
    }
    prev
}

/// Rows of the time series per revolution at ω0, and the bounds on the row count.
const ROWS_PER_REV: f64 = 100.0;
const MIN_ROWS: usize = 201;
const MAX_ROWS: usize = 100_001;

impl Activity for SliderCrank {
    fn id(&self) -> &'static str {
        "slider-crank"
    }
    fn title(&self) -> &'static str {
        "Kinematic and kinetic analysis of an automotive slider-crank"
    }
    fn summary(&self) -> &'static str {
        "Crank, connecting rod and piston of an engine spinning up to 3000 rpm: accelerations, pin forces, output torque and power."
    }
    fn statement(&self) -> &'static str {
        "Crank AB (r = 0.05 m) turns about A at the origin, θ from +x counter-clockwise; the connecting\n\
         rod BC (l = 0.15 m, 0.5 kg, mass centre D at d = 0.05 m from B, I_D = 0.001 kg·m²) drives the\n\
         piston C (0.4 kg) along the +x axis. From θ(0) = 0 the crank spins up as ω = ω0 (1 − e^(−t/τ)),\n\
         ω0 = 3000 rpm, τ = 1/3 s. The gas force P pushes the piston toward the crank: 3000 N for θ in\n\
         [0, π), 750 N for θ in [π, 2π), or its first four non-zero Fourier terms\n\
         P ≈ 1875 + (4500 sin θ + 1500 sin 3θ + 900 sin 5θ)/π. Gravity and friction are ignored.\n\
         Find the accelerations of D and C and the rod's angular acceleration, the pin forces at B and C\n\
         and their angles from the rod B→C, and the output torque on the crankshaft, as functions of t;\n\
         at steady state, the crank angles of the largest accelerations, the largest forces and torque,\n\
         and the engine's power from the mean torque over a cycle."
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    fn check(&self, p: &Params) -> Result<(), ParamError> {
        let (r, l, d) = (p.num("r"), p.num("l"), p.num("d"));
        if l <= r {
            return Err(ParamError::new(
                "l",
                format!(
                    "the connecting rod must be longer than the crank (l > r = {} m)",
                    fmt_num(r)
                ),
            ));
        }
        if d > l {
            return Err(ParamError::new(
                "d",
                format!(
                    "the mass centre must lie on the rod (d ≤ l = {} m)",
                    fmt_num(l)
                ),
            ));
        }
        Ok(())
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        self.check(p)?;
        numerics.check()?;
        let model = Model::new(p);
        let w0 = model.omega0;

        // Steady cycle: maxima (limiting positions) and the mean torque.
        let cycle = model.steady_cycle();
        let (theta_ac, max_ac) = cycle.max(|k, _| k.a_c[0]);
        let (theta_alpha, max_alpha) = cycle.max(|k, _| k.rod_alpha);
        let (theta_ad, max_ad) = cycle.max(|k, _| norm(k.a_d));
        let (_, max_fb) = cycle.max(|_, f| norm(f.f_b));
        let (_, max_fc) = cycle.max(|_, f| norm(f.f_c));
        let (_, max_torque) = cycle.max(|_, f| f.torque);
        let mean_torque = model.cycle_mean(|_, f| f.torque);
        let power = mean_torque * w0;

        // Time series over [0, t_end].
        let t_end = p.num("t_end");
        let revs = t_end * w0 / TWO_PI;
        let rows = numerics.samples.unwrap_or(
            ((revs * ROWS_PER_REV).ceil() + 1.0).clamp(MIN_ROWS as f64, MAX_ROWS as f64) as usize,
        );
        let mut table = Table::with_columns(&[
            ("t", "s"),
            ("theta", "rad"),
            ("omega", "rad/s"),
            ("alpha", "rad/s²"),
            ("phi", "rad"),
            ("x_C", "m"),
            ("a_C", "m/s²"),
            ("aD_x", "m/s²"),
            ("aD_y", "m/s²"),
            ("aD", "m/s²"),
            ("rod_alpha", "rad/s²"),
            ("F_B", "N"),
            ("F_C", "N"),
            ("angle_B", "rad"),
            ("angle_C", "rad"),
            ("N", "N"),
            ("torque", "N·m"),
            ("P", "N"),
            ("x_B", "m"),
            ("y_B", "m"),
        ]);
        for i in 0..rows {
            let t = t_end * i as f64 / (rows - 1) as f64;
            let k = model.at_time(t);
            let f = model.kinetics(&k, model.pressure.at(k.theta));
            let angle = |v: [f64; 2]| wrap_angle(v[1].atan2(v[0]) - k.phi);
            table.push(&[
                t,
                k.theta,
                k.omega,
                k.alpha,
                k.phi,
                k.c[0],
                k.a_c[0],
                k.a_d[0],
                k.a_d[1],
                norm(k.a_d),
                k.rod_alpha,
                norm(f.f_b),
                norm(f.f_c),
                angle(f.f_b),
                angle(f.f_c),
                f.n,
                f.torque,
                f.p,
                k.b[0],
                k.b[1],
            ]);
        }

        Ok(Outcome {
            results: vec![
                ("max_piston_accel", max_ac.into()),
                ("theta_max_piston_accel", theta_ac.into()),
                ("max_rod_alpha", max_alpha.into()),
                ("max_aD", max_ad.into()),
                ("max_force_B", max_fb.into()),
                ("max_force_C", max_fc.into()),
                ("max_torque", max_torque.into()),
                ("mean_torque", mean_torque.into()),
                ("power", power.into()),
                ("power_hp", (power / WATTS_PER_HP).into()),
                ("theta_max_rod_alpha", theta_alpha.into()),
                ("theta_max_aD", theta_ad.into()),
            ],
            stats: None,
            table,
            motion: None,
            solution: None,
        })
    }

    fn plots(&self) -> &[PlotSpec<'_>] {
        PLOTS
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let (r, l, d) = (p.num("r"), p.num("l"), p.num("d"));
        let theta = row.get("theta");
        let b = [r * theta.cos(), r * theta.sin()];
        let c = [row.get("x_C"), 0.0];
        let mass_centre = [b[0] + d / l * (c[0] - b[0]), b[1] + d / l * (c[1] - b[1])];
        // The piston and its cylinder, sized from the crank.
        let (piston_w, piston_h) = (0.8 * r, 0.7 * r);
        let bore = 0.5 * piston_h + 0.02 * r;
        let (x0, x1) = (l - r - 0.6 * piston_w, l + r + 0.8 * piston_w);
        vec![
            Shape::Wall {
                a: [x0, bore],
                b: [x1, bore],
            },
            Shape::Wall {
                a: [x0, -bore],
                b: [x1, -bore],
            },
            Shape::Block {
                c,
                w: piston_w,
                h: piston_h,
                angle: 0.0,
                tone: 3,
            },
            Shape::Rod {
                a: [0.0, 0.0],
                b,
                width: 0.25 * r,
            },
            Shape::Rod {
                a: b,
                b: c,
                width: 0.18 * r,
            },
            Shape::Mass {
                c: mass_centre,
                r: 0.08 * r,
                tone: 1,
                label: "D".into(),
            },
            Shape::Pivot {
                c: [0.0, 0.0],
                size: 0.15 * r,
            },
        ]
    }

    fn trails(&self) -> &[TrailSpec<'_>] {
        &[TrailSpec {
            label: "crank pin B",
            x: "x_B",
            y: "y_B",
            tone: 0,
        }]
    }

    /// At 3000 rpm the crank turns 50 times a second: shown 20 times slower.
    fn playback_speed(&self) -> f64 {
        0.05
    }
}

const PLOTS: &[PlotSpec] = &[
    PlotSpec {
        id: "accelerations",
        title: "Acceleration of the piston C and of the rod's mass centre D",
        source: Source::Table,
        series: &[("t", "a_C", ""), ("t", "aD", "")],
        x_name: "",
        y_name: "acceleration",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "rod_alpha",
        title: "Angular acceleration of the connecting rod",
        source: Source::Table,
        series: &[("t", "rod_alpha", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "pin_forces",
        title: "Pin forces at B and C",
        source: Source::Table,
        series: &[("t", "F_B", ""), ("t", "F_C", "")],
        x_name: "",
        y_name: "force",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "pin_force_angles",
        title: "Directions of the pin forces, from the rod's direction B→C",
        source: Source::Table,
        series: &[("t", "angle_B", ""), ("t", "angle_C", "")],
        x_name: "",
        y_name: "angle",
        equal_aspect: false,
        style: Style::Points,
    },
    PlotSpec {
        id: "torque",
        title: "Output torque on the crankshaft",
        source: Source::Table,
        series: &[("t", "torque", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
];
