//! # Measuring g with a pendulum (paper §3.3)
//!
//! ```text
//!          O                         An ideal pendulum: a point mass on a massless rod of
//!          │╲                        length L pinned at O, released from rest at the
//!          │θ╲ L                     amplitude θ0 (measured from the downward vertical).
//!          │   ╲                     The students time its swing to find g, then integrate
//!          │     ●                   the nonlinear equation to see how much the amplitude
//!          ▼ down                    changes the period they measured.
//! ```
//!
//! State `[θ, θ̇]`; equation of motion `θ̈ = −(g/L) sin θ`, from rest at θ = +θ0.
//!
//! Periods:
//! - `period_small` = 2π √(L/g), the linearised (sin θ ≈ θ) period;
//! - `period_exact` = 4 √(L/g) K(sin(θ0/2)), K the complete elliptic integral of the
//!   first kind with modulus k = sin(θ0/2) (the classical result, e.g. Whittaker & Watson;
//!   DLMF §19.2). K is computed by [`elliptic_k`] from the arithmetic–geometric mean,
//!   K(k) = π / (2 AGM(1, √(1 − k²))) (Abramowitz & Stegun 17.6; DLMF 19.8.5), started
//!   from k' = √(1 − k²) = cos(θ0/2) directly so that amplitudes near π keep their digits;
//! - `period_numeric`: the equation integrated over [0, 2 period_exact] (the table
//!   shows two full swings), and the period taken as the first return to +θ0, located as a
//!   turning point. Which zero of θ̇ that is: released at +θ0, θ̇ turns negative at once;
//!   at T/2 the bob is at −θ0 and θ̇ *rises* through zero (− to +); at T it is back at
//!   +θ0, a maximum of θ, and θ̇ *falls* through zero (+ to −). So the period is the first
//!   zero of θ̇ falling from positive to negative (the second zero of θ̇ after release);
//!   the rising zeros are the turning points at −θ0. The zero at t = 0 itself is not a
//!   crossing (θ̇ starts at exactly 0). Adaptive runs locate it on the dense interpolant;
//!   fixed-step runs by linear interpolation of θ̇ between step points.
//! - `period_ratio` = period_exact / period_small = (2/π) K(sin(θ0/2)).
//!
//! `period_numeric` is null if the integration shows no return within its two periods
//! (only possible with a fixed step too coarse to resolve the swing). The table holds
//! t, θ, θ̇ and the bob's position x = L sin θ, y = −L cos θ (pivot at the origin, y up)
//! at the step points over [0, 2 period_exact].
//!
//! From a measured period (optional `T_measured`, with optional uncertainties `sigma_T`,
//! `sigma_L`):
//! - `g_small` = 4π² L / T², what the small-angle formula gives;
//! - `g_corrected` = L (4 K(sin(θ0/2)) / T)², the g whose exact period at θ0 is T;
//! - `sigma_g` = g_corrected √((σ_L/L)² + (2 σ_T/T)²), first-order error propagation
//!   with independent errors (the amplitude's uncertainty is not included).
//!
//! Without `T_measured`, the three are null. `sigma_g` is also null when neither
//! `sigma_T` nor `sigma_L` is given; when only one is given, the other counts as 0 (a
//! quantity measured exactly).

use crate::activity::{
    Activity, ActivityError, Numerics, Outcome, ResultSpec, Table, for_each_point,
};
use crate::param::{Bound, Default, Kind, ParamSpec, Params};
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Series, Shape, Source, Style, TrailSpec};
use dynlab_core::{Direction, Event, SecondOrder, System, solve};
use std::f64::consts::PI;

/// The activity.
pub struct PendulumG;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "L",
        symbol: "L",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(5.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "pendulum length, pivot to the bob's centre",
    },
    ParamSpec {
        name: "theta0",
        symbol: "θ₀",
        kind: Kind::Quantity(Dimension::ANGLE),
        default: Default::Number(15.0 * PI / 180.0),
        min: Bound::Exclusive(0.0),
        max: Bound::Exclusive(PI),
        meaning: "release amplitude from the downward vertical (released from rest)",
    },
    ParamSpec {
        name: "g",
        symbol: "g",
        kind: Kind::Quantity(Dimension::ACCELERATION),
        default: Default::Number(9.81),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "gravity (the model's; for the period results)",
    },
    ParamSpec {
        name: "T_measured",
        symbol: "T",
        kind: Kind::Quantity(Dimension::TIME),
        default: Default::Unset,
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "measured period (optional): gives g_small, g_corrected",
    },
    ParamSpec {
        name: "sigma_T",
        symbol: "σ_T",
        kind: Kind::Quantity(Dimension::TIME),
        default: Default::Unset,
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "uncertainty of T_measured (optional; 0 if only sigma_L is given)",
    },
    ParamSpec {
        name: "sigma_L",
        symbol: "σ_L",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Unset,
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "uncertainty of L (optional; 0 if only sigma_T is given)",
    },
];

const RESULTS: &[ResultSpec] = &[
    ResultSpec {
        key: "period_small",
        unit: "s",
        meaning: "small-angle period 2π √(L/g)",
    },
    ResultSpec {
        key: "period_exact",
        unit: "s",
        meaning: "exact period 4 √(L/g) K(sin(θ0/2))",
    },
    ResultSpec {
        key: "period_numeric",
        unit: "s",
        meaning: "period from the integration: first return to +θ0 (θ̇ falling through 0)",
    },
    ResultSpec {
        key: "period_ratio",
        unit: "",
        meaning: "period_exact / period_small",
    },
    ResultSpec {
        key: "g_small",
        unit: "m/s²",
        meaning: "4π² L / T_measured² (null without T_measured)",
    },
    ResultSpec {
        key: "g_corrected",
        unit: "m/s²",
        meaning: "L (4 K(sin(θ0/2)) / T_measured)², corrected for the amplitude (null without T_measured)",
    },
    ResultSpec {
        key: "sigma_g",
        unit: "m/s²",
        meaning: "g_corrected √((σ_L/L)² + (2σ_T/T)²) (null without T_measured or without any σ)",
    },
];

/// The complete elliptic integral of the first kind, K(k) = ∫₀^{π/2} dφ / √(1 − k² sin² φ),
/// for modulus 0 ≤ k < 1, by the arithmetic–geometric mean (Gauss; Abramowitz & Stegun
/// 17.6; DLMF 19.8.5): K(k) = π / (2 AGM(1, √(1 − k²))). The AGM converges
/// quadratically: five or six iterations reach machine precision for k ≤ sin(89.9°).
///
/// ```
/// use dynlab_activities::pendulum_g::elliptic_k;
/// // K(0) = π/2; K(1/√2) = 1.8540746773013719 (A&S Table 17.1, modular angle 45°).
/// assert!((elliptic_k(0.0) - std::f64::consts::FRAC_PI_2).abs() < 1e-15);
/// assert!((elliptic_k(0.5f64.sqrt()) - 1.8540746773013719).abs() < 1e-15);
/// ```
pub fn elliptic_k(k: f64) -> f64 {
    elliptic_k_from_complement(((1.0 - k) * (1.0 + k)).sqrt())
}

/// K as a function of the complementary modulus k' = √(1 − k²), 0 < k' ≤ 1: the AGM
/// starts from (1, k'), so amplitudes near π (k' = cos(θ0/2) small) keep every digit
/// that forming 1 − k² would lose.
///
/// ```
/// use dynlab_activities::pendulum_g::elliptic_k_from_complement;
/// // Near k = 1, K ≈ ln(4/k') (A&S 17.3.26).
/// let kp = 1e-7;
/// assert!((elliptic_k_from_complement(kp) - (4.0f64 / kp).ln()).abs() < 1e-12);
/// ```
pub fn elliptic_k_from_complement(kp: f64) -> f64 {
    let (mut a, mut b) = (1.0_f64, kp);
    for _ in 0..64 {
        if (a - b).abs() <= 2.0 * f64::EPSILON * a {
            break;
        }
        (a, b) = (0.5 * (a + b), (a * b).sqrt());
    }
    PI / (a + b)
}

/// The equation of motion with the paper's symbols.
pub struct Model {
    /// Length (m).
    pub l: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl System for Model {
    fn dim(&self) -> usize {
        2
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        dy[0] = y[1];
        // θ̈ = −(g/L) sin θ
        dy[1] = -(self.g / self.l) * y[0].sin();
    }

    fn second_order(&self) -> Option<SecondOrder> {
        Some(SecondOrder {
            velocity_dependent: false,
        })
    }
}

impl Activity for PendulumG {
    fn id(&self) -> &'static str {
        "pendulum-g"
    }
    fn title(&self) -> &'static str {
        "Measuring g with a pendulum"
    }
    fn summary(&self) -> &'static str {
        "An ideal pendulum's period: small-angle, exact (elliptic integral) and numerical; g from a measured period."
    }
    fn statement(&self) -> &'static str {
        "An ideal pendulum of length L = 5 m is released from rest at θ0 = 15° from the vertical.\n\
         Equation of motion: θ̈ = −(g/L) sin θ; for small swings, T = 2π √(L/g).\n\
         Integrate the nonlinear equation to find the period at the amplitude of your experiment,\n\
         compare it with the small-angle and the exact period 4 √(L/g) K(sin(θ0/2)),\n\
         and find g from your measured period with and without the amplitude correction."
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        let (l, theta0, g) = (p.num("L"), p.num("theta0"), p.num("g"));
        // K(sin(θ0/2)), from k' = cos(θ0/2) for accuracy near θ0 = π.
        let kk = elliptic_k_from_complement((0.5 * theta0).cos());
        let period_small = 2.0 * PI * (l / g).sqrt();
        let period_exact = 4.0 * (l / g).sqrt() * kk;

        let model = Model { l, g };
        let events = [
            // θ̇ falling through 0 (+ to −): a maximum of θ, the bob back at +θ0.
            Event::record("return to +θ0", Direction::Falling, |_t, y: &[f64]| y[1]),
        ];
        let sol = solve(
            &model,
            (0.0, 2.0 * period_exact),
            [theta0, 0.0],
            &numerics.options(),
            &events,
        )?;
        let period_numeric = sol.events_of(0).next().map(|e| e.t);

        let t_meas = p.opt("T_measured");
        let g_small = t_meas.map(|t| 4.0 * PI * PI * l / (t * t));
        let g_corrected = t_meas.map(|t| l * (4.0 * kk / t).powi(2));
        let (s_t, s_l) = (p.opt("sigma_T"), p.opt("sigma_L"));
        let sigma_g = match (t_meas, g_corrected) {
            (Some(t), Some(gc)) if s_t.is_some() || s_l.is_some() => {
                let (s_t, s_l) = (s_t.unwrap_or(0.0), s_l.unwrap_or(0.0));
                Some(gc * (s_l / l).hypot(2.0 * s_t / t))
            }
            _ => None,
        };

        let mut table = Table::with_columns(&[
            ("t", "s"),
            ("theta", "rad"),
            ("thetadot", "rad/s"),
            ("x", "m"),
            ("y", "m"),
        ]);
        for_each_point(&sol, numerics.samples, |t, y| {
            table.push(&[t, y[0], y[1], l * y[0].sin(), -l * y[0].cos()]);
        })?;
        Ok(Outcome {
            results: vec![
                ("period_small", period_small.into()),
                ("period_exact", period_exact.into()),
                ("period_numeric", period_numeric.into()),
                ("period_ratio", (period_exact / period_small).into()),
                ("g_small", g_small.into()),
                ("g_corrected", g_corrected.into()),
                ("sigma_g", sigma_g.into()),
            ],
            stats: Some(sol.stats),
            table,
            motion: None,
            solution: Some(sol),
        })
    }

    fn plots(&self) -> &[PlotSpec<'_>] {
        PLOTS
    }

    fn reference_series(&self, plot_id: &str, p: &Params, outcome: &Outcome) -> Vec<Series> {
        if plot_id != "theta_t" {
            return Vec::new();
        }
        // The small-angle solution θ0 cos(√(g/L) t), which the exact motion lags behind.
        let (l, theta0, g) = (p.num("L"), p.num("theta0"), p.num("g"));
        let t = outcome
            .table
            .column("t")
            .map_or(vec![], |c| c.values.clone());
        let omega = (g / l).sqrt();
        let y = t.iter().map(|&t| theta0 * (omega * t).cos()).collect();
        vec![Series {
            label: "small-angle θ0 cos(√(g/L) t)".into(),
            x: t,
            y,
            style: Style::Dashed,
        }]
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let l = p.num("L");
        let bob = [row.get("x"), row.get("y")];
        vec![
            Shape::Wall {
                a: [-0.2 * l, 0.0],
                b: [0.2 * l, 0.0],
            },
            Shape::Pivot {
                c: [0.0, 0.0],
                size: 0.02 * l,
            },
            Shape::Rod {
                a: [0.0, 0.0],
                b: bob,
                width: 0.005 * l,
            },
            Shape::Mass {
                c: bob,
                r: 0.04 * l,
                tone: 0,
                label: String::new(),
            },
        ]
    }

    fn trails(&self) -> &[TrailSpec<'_>] {
        &[TrailSpec {
            label: "bob",
            x: "x",
            y: "y",
            tone: 0,
        }]
    }
}

const PLOTS: &[PlotSpec] = &[
    PlotSpec {
        id: "theta_t",
        title: "Swing angle against time, with the small-angle solution",
        source: Source::Table,
        series: &[("t", "theta", "θ (integrated)")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "phase",
        title: "Phase portrait",
        source: Source::Table,
        series: &[("theta", "thetadot", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
];
