//! # Elastic pendulum (paper §3.1.1)
//!
//! ```text
//!        O ──────────────▶ x          A mass m on a straight elastic rod (stiffness k,
//!        │╲ θ                         undeformed length L0) pinned at O, in the vertical
//!        │  ╲                         plane under gravity. The rod carries tension and
//!        │    ╲ R                     compression, force k (R − L0) along it.
//!        ▼ y    ●  m                  θ is measured from the horizontal, positive below
//!                                     it: the mass is at (R cos θ, −R sin θ).
//! ```
//!
//! State `[R, θ, Ṙ, θ̇]`; equations of motion (polar coordinates):
//!
//! ```text
//! R̈ = R θ̇² + g sin θ − (k/m)(R − L0)
//! θ̈ = (g cos θ − 2 Ṙ θ̇) / R
//! ```
//!
//! Released from rest at θ = 0 with the rod stretched 0.25 m, integrated over [0, t_end].
//! The paper asks for the largest speed, the largest R, and the first θ at which the rod
//! goes slack (R falls through L0: the rod force vanishes while R decreases).

use crate::activity::{
    Activity, ActivityError, Column, Numerics, Outcome, PolarSense, ResultSpec, maximum,
    polar_table,
};
use crate::param::{Bound, Default, Kind, ParamSpec, Params};
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Series, Shape, Source, Style, TrailSpec, circle};
use dynlab_core::{Direction, Event, SecondOrder, System, solve};

/// The activity.
pub struct ElasticPendulum;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "m",
        symbol: "m",
        kind: Kind::Quantity(Dimension::MASS),
        default: Default::Number(0.25),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "mass",
    },
    ParamSpec {
        name: "k",
        symbol: "k",
        kind: Kind::Quantity(Dimension::STIFFNESS),
        default: Default::Number(10.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "rod stiffness",
    },
    ParamSpec {
        name: "L0",
        symbol: "L₀",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.5),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "undeformed rod length",
    },
    ParamSpec {
        name: "g",
        symbol: "g",
        kind: Kind::Quantity(Dimension::ACCELERATION),
        default: Default::Number(9.81),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "gravity",
    },
    ParamSpec {
        name: "R0",
        symbol: "R(0)",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.75),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "initial rod length",
    },
    ParamSpec {
        name: "theta0",
        symbol: "θ(0)",
        kind: Kind::Quantity(Dimension::ANGLE),
        default: Default::Number(0.0),
        min: Bound::None,
        max: Bound::None,
        meaning: "initial angle below the horizontal",
    },
    ParamSpec {
        name: "Rdot0",
        symbol: "Ṙ(0)",
        kind: Kind::Quantity(Dimension::SPEED),
        default: Default::Number(0.0),
        min: Bound::None,
        max: Bound::None,
        meaning: "initial stretching rate",
    },
    ParamSpec {
        name: "thetadot0",
        symbol: "θ̇(0)",
        kind: Kind::Quantity(Dimension::ANGULAR_SPEED),
        default: Default::Number(0.0),
        min: Bound::None,
        max: Bound::None,
        meaning: "initial angular velocity",
    },
    ParamSpec {
        name: "t_end",
        symbol: "t_end",
        kind: Kind::Quantity(Dimension::TIME),
        default: Default::Number(10.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "end of the integration",
    },
];

const RESULTS: &[ResultSpec] = &[
    ResultSpec {
        key: "max_speed",
        unit: "m/s",
        meaning: "largest speed of the mass over [0, t_end]",
    },
    ResultSpec {
        key: "t_max_speed",
        unit: "s",
        meaning: "when it happens",
    },
    ResultSpec {
        key: "max_R",
        unit: "m",
        meaning: "largest rod length over [0, t_end]",
    },
    ResultSpec {
        key: "t_max_R",
        unit: "s",
        meaning: "when it happens",
    },
    ResultSpec {
        key: "slack_t",
        unit: "s",
        meaning: "first instant the rod goes slack (R falls through L0)",
    },
    ResultSpec {
        key: "slack_theta",
        unit: "rad",
        meaning: "θ at that instant (unwrapped)",
    },
];

/// The equations of motion with the paper's symbols.
pub struct Model {
    /// Mass (kg).
    pub m: f64,
    /// Rod stiffness (N/m).
    pub k: f64,
    /// Undeformed length (m).
    pub l0: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl Model {
    /// From the parameter values.
    pub fn new(p: &Params) -> Self {
        Self {
            m: p.num("m"),
            k: p.num("k"),
            l0: p.num("L0"),
            g: p.num("g"),
        }
    }

    /// Speed² of the mass, Ṙ² + (R θ̇)².
    pub fn speed2(y: &[f64]) -> f64 {
        y[2] * y[2] + (y[0] * y[3]).powi(2)
    }

    /// Total energy: ½ m v² + ½ k (R − L0)² + m g y, with y = −R sin θ (datum at O).
    pub fn energy(&self, y: &[f64]) -> f64 {
        0.5 * self.m * Self::speed2(y) + 0.5 * self.k * (y[0] - self.l0).powi(2)
            - self.m * self.g * y[0] * y[1].sin()
    }
}

impl System for Model {
    fn dim(&self) -> usize {
        4
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let [r, theta, r_dot, theta_dot] = [y[0], y[1], y[2], y[3]];
        dy[0] = r_dot;
        dy[1] = theta_dot;
        // R̈ = R θ̇² + g sin θ − (k/m)(R − L0)
        dy[2] = r * theta_dot * theta_dot + self.g * theta.sin() - self.k / self.m * (r - self.l0);
        // θ̈ = (g cos θ − 2 Ṙ θ̇) / R
        dy[3] = (self.g * theta.cos() - 2.0 * r_dot * theta_dot) / r;
    }

    fn second_order(&self) -> Option<SecondOrder> {
        Some(SecondOrder {
            velocity_dependent: true,
        })
    }
}

impl Activity for ElasticPendulum {
    fn id(&self) -> &'static str {
        "elastic-pendulum"
    }
    fn title(&self) -> &'static str {
        "An elastic pendulum"
    }
    fn summary(&self) -> &'static str {
        "A mass on an elastic rod swinging in the vertical plane: largest speed, largest stretch, first slack."
    }
    fn statement(&self) -> &'static str {
        "A 0.25 kg mass on an elastic rod (k = 10 N/m, L0 = 0.5 m) swings in the vertical plane.\n\
         Released from rest at θ = 0 (horizontal) with the rod stretched 0.25 m.\n\
         θ is measured from the horizontal, positive below it; the mass is at (R cos θ, −R sin θ).\n\
         Equations of motion:\n  R̈ = R θ̇² + g sin θ − (k/m)(R − L0)\n  θ̈ = (g cos θ − 2 Ṙ θ̇) / R\n\
         Find the largest speed and the largest R over 0 ≤ t ≤ t_end, and θ when the rod first goes slack."
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        let model = Model::new(p);
        let y0 = [
            p.num("R0"),
            p.num("theta0"),
            p.num("Rdot0"),
            p.num("thetadot0"),
        ];
        let accel = |t: f64, y: &[f64]| {
            let mut dy = [0.0; 4];
            model.rhs(t, y, &mut dy);
            dy
        };
        let events = [
            // d(speed²)/dt / 2 = Ṙ R̈ + R θ̇ (Ṙ θ̇ + R θ̈), falling through 0: a peak of speed.
            Event::record("speed peak", Direction::Falling, |t, y: &[f64]| {
                let a = accel(t, y);
                y[2] * a[2] + y[0] * y[3] * (y[2] * y[3] + y[0] * a[3])
            }),
            // Ṙ falling through 0: a peak of R.
            Event::record("R peak", Direction::Falling, |_t, y: &[f64]| y[2]),
            // R falling through L0: the rod goes slack.
            Event::record("slack", Direction::Falling, |_t, y: &[f64]| y[0] - model.l0),
        ];
        let sol = solve(
            &model,
            (0.0, p.num("t_end")),
            y0,
            &numerics.options(),
            &events,
        )?;

        let (t_max_speed, max_speed2) = maximum(&sol, 0, |_t, y| Model::speed2(y));
        let (t_max_r, max_r) = maximum(&sol, 1, |_t, y| y[0]);
        let slack = sol.events_of(2).next();

        let mut table = polar_table(&sol, PolarSense::BelowX, numerics.samples)?;
        let energy = Column {
            name: "E",
            unit: "J",
            values: (0..table.rows())
                .map(|i| {
                    let c = |name| table.column(name).map_or(f64::NAN, |c| c.values[i]);
                    model.energy(&[c("R"), c("theta"), c("Rdot"), c("thetadot")])
                })
                .collect(),
        };
        table.columns.push(energy);
        Ok(Outcome {
            results: vec![
                ("max_speed", max_speed2.sqrt().into()),
                ("t_max_speed", t_max_speed.into()),
                ("max_R", max_r.into()),
                ("t_max_R", t_max_r.into()),
                ("slack_t", slack.map(|e| e.t).into()),
                ("slack_theta", slack.map(|e| e.y[1]).into()),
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
        let l0 = p.num("L0");
        match plot_id {
            // The slack boundary: inside the circle R = L0 the rod is compressed.
            "trajectory" => {
                vec![Series::reference("R = L0", &circle([0.0, 0.0], l0, 180))]
            }
            "R_theta" => {
                let th = &outcome
                    .table
                    .column("theta")
                    .map_or(vec![], |c| c.values.clone());
                let (lo, hi) = th
                    .iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                        (a.min(v), b.max(v))
                    });
                vec![Series {
                    label: "R = L0".into(),
                    x: vec![lo, hi],
                    y: vec![l0, l0],
                    style: Style::Dashed,
                }]
            }
            _ => Vec::new(),
        }
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let mass = [row.get("x"), row.get("y")];
        let l0 = p.num("L0");
        vec![
            Shape::Pivot {
                c: [0.0, 0.0],
                size: 0.04 * l0,
            },
            Shape::Spring {
                a: [0.0, 0.0],
                b: mass,
                coils: 12,
                radius: 0.06 * l0,
            },
            Shape::Mass {
                c: mass,
                r: 0.08 * l0,
                tone: 0,
                label: "m".into(),
            },
        ]
    }

    fn trails(&self) -> &[TrailSpec<'_>] {
        &[TrailSpec {
            label: "mass",
            x: "x",
            y: "y",
            tone: 0,
        }]
    }
}

const PLOTS: &[PlotSpec] = &[
    PlotSpec {
        id: "R_theta",
        title: "Rod length against angle",
        source: Source::Table,
        series: &[("theta", "R", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "thetadot_theta",
        title: "Angular velocity against angle",
        source: Source::Table,
        series: &[("theta", "thetadot", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "trajectory",
        title: "Path of the mass",
        source: Source::Table,
        series: &[("x", "y", "mass")],
        x_name: "",
        y_name: "",
        equal_aspect: true,
        style: Style::Line,
    },
    PlotSpec {
        id: "R_t",
        title: "Rod length against time",
        source: Source::Table,
        series: &[("t", "R", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "theta_t",
        title: "Angle against time",
        source: Source::Table,
        series: &[("t", "theta", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "energy",
        title: "Total energy against time (constant: the system is conservative)",
        source: Source::Table,
        series: &[("t", "E", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
];
