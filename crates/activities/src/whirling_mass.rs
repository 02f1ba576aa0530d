//! # A whirling mass in a horizontal plane (paper §3.1.2)
//!
//! ```text
//!          y ▲        ● m          A mass m slides on a lubricated horizontal plane, tied to
//!            │      ╱  ↖ M/R       the fixed origin O by an elastic rod (stiffness k, free
//!            │    ╱ R              length L) that can stretch but not bend. A constant moment
//!            │  ╱ θ                M on the rod pushes the mass with M/R perpendicular to it;
//!            O ─────────▶ x        the lubricant resists with −c v.
//! ```
//!
//! State `[R, θ, Ṙ, θ̇]` (θ counter-clockwise from x); equations of motion:
//!
//! ```text
//! m (R̈ − R θ̇²)      = −k (R − L) − c Ṙ
//! m (R θ̈ + 2 Ṙ θ̇)   = M/R − c R θ̇
//! ```
//!
//! Steady state (analytic): a circle at constant θ̇ with R̈ = θ̈ = Ṙ = 0, so
//! θ̇ = M / (c R²) and m M² = c² k R³ (R − L), the root with R > L.

use crate::activity::{
    Activity, ActivityError, Numerics, Outcome, PolarSense, ResultSpec, polar_table,
};
use crate::param::{Bound, Default, Kind, ParamSpec, Params};
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Series, Shape, Source, Style, TrailSpec, circle};
use dynlab_core::events::brent;
use dynlab_core::{Direction, Event, SecondOrder, System, solve};

/// The activity.
pub struct WhirlingMass;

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
        name: "c",
        symbol: "c",
        kind: Kind::Quantity(Dimension::DAMPING),
        default: Default::Number(0.3),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "viscous coefficient of the lubricant",
    },
    ParamSpec {
        name: "k",
        symbol: "k",
        kind: Kind::Quantity(Dimension::STIFFNESS),
        default: Default::Number(100.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "rod stiffness",
    },
    ParamSpec {
        name: "L",
        symbol: "L",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.5),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "free length of the rod",
    },
    ParamSpec {
        name: "M",
        symbol: "M",
        kind: Kind::Quantity(Dimension::TORQUE),
        default: Default::Number(5.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "moment applied to the rod at O",
    },
    ParamSpec {
        name: "R0",
        symbol: "R(0)",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.1),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "initial distance from O",
    },
    ParamSpec {
        name: "theta0",
        symbol: "θ(0)",
        kind: Kind::Quantity(Dimension::ANGLE),
        default: Default::Number(0.0),
        min: Bound::None,
        max: Bound::None,
        meaning: "initial angle from x",
    },
    ParamSpec {
        name: "Rdot0",
        symbol: "Ṙ(0)",
        kind: Kind::Quantity(Dimension::SPEED),
        default: Default::Number(0.0),
        min: Bound::None,
        max: Bound::None,
        meaning: "initial radial velocity",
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
        default: Default::Number(5.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "end of the integration",
    },
];

const RESULTS: &[ResultSpec] = &[
    ResultSpec {
        key: "steady_R",
        unit: "m",
        meaning: "radius of the steady circle (analytic)",
    },
    ResultSpec {
        key: "steady_omega",
        unit: "rad/s",
        meaning: "angular velocity on the steady circle (analytic)",
    },
    ResultSpec {
        key: "final_R",
        unit: "m",
        meaning: "R at t_end (numerical)",
    },
    ResultSpec {
        key: "final_omega",
        unit: "rad/s",
        meaning: "θ̇ at t_end (numerical)",
    },
    ResultSpec {
        key: "settle_t",
        unit: "s",
        meaning: "last instant with |R − steady_R| > 1 % of steady_R (null if not settled by t_end)",
    },
];

/// The equations of motion with the paper's symbols.
pub struct Model {
    /// Mass (kg).
    pub m: f64,
    /// Viscous coefficient (N·s/m).
    pub c: f64,
    /// Rod stiffness (N/m).
    pub k: f64,
    /// Free length (m).
    pub l: f64,
    /// Applied moment (N·m).
    pub moment: f64,
}

impl Model {
    /// From the parameter values.
    pub fn new(p: &Params) -> Self {
        Self {
            m: p.num("m"),
            c: p.num("c"),
            k: p.num("k"),
            l: p.num("L"),
            moment: p.num("M"),
        }
    }

    /// The steady circle: (R, θ̇) with θ̇ = M/(c R²) and m M² = c² k R³ (R − L), R > L.
    pub fn steady_state(&self) -> (f64, f64) {
        let f = |r: f64| {
            self.c * self.c * self.k * r.powi(3) * (r - self.l) - self.m * self.moment * self.moment
        };
        // f(L) < 0 and f grows without bound for R > L: double until it changes sign.
        let (a, mut b) = (self.l, 2.0 * self.l);
        while f(b) <= 0.0 {
            b *= 2.0;
        }
        let r = brent(f, a, b, f(a), f(b), 0.0);
        (r, self.moment / (self.c * r * r))
    }
}

impl System for Model {
    fn dim(&self) -> usize {
        4
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let [r, _theta, r_dot, theta_dot] = [y[0], y[1], y[2], y[3]];
        let Model { m, c, k, l, moment } = *self;
        dy[0] = r_dot;
        dy[1] = theta_dot;
        // m (R̈ − R θ̇²) = −k (R − L) − c Ṙ
        dy[2] = r * theta_dot * theta_dot + (-k * (r - l) - c * r_dot) / m;
        // m (R θ̈ + 2 Ṙ θ̇) = M/R − c R θ̇
        dy[3] = ((moment / r - c * r * theta_dot) / m - 2.0 * r_dot * theta_dot) / r;
    }

    fn second_order(&self) -> Option<SecondOrder> {
        Some(SecondOrder {
            velocity_dependent: true,
        })
    }
}

impl Activity for WhirlingMass {
    fn id(&self) -> &'static str {
        "whirling-mass"
    }
    fn title(&self) -> &'static str {
        "A whirling mass in a horizontal plane"
    }
    fn summary(&self) -> &'static str {
        "A mass on an elastic rod driven by a constant moment through a viscous film: it settles on a steady circle."
    }
    fn statement(&self) -> &'static str {
        "A 0.25 kg mass slides on a lubricated horizontal plane (viscous force −c v, c = 0.3 N·s/m),\n\
         tied to the origin by an elastic rod (k = 100 N/m, free length L = 0.5 m). A moment M = 5 N·m\n\
         on the rod pushes the mass with M/R perpendicular to it. At t = 0 it is at rest at R = 0.1 m, y = 0.\n\
         Equations of motion:\n  m (R̈ − R θ̇²) = −k (R − L) − c Ṙ\n  m (R θ̈ + 2 Ṙ θ̇) = M/R − c R θ̇\n\
         Find the steady circle analytically, integrate to t_end, and check the motion converges to it."
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        let model = Model::new(p);
        let (steady_r, steady_omega) = model.steady_state();
        let band = 0.01 * steady_r;
        let events = [
            Event::record(
                "R crosses steady_R + 1 %",
                Direction::Either,
                |_t, y: &[f64]| y[0] - (steady_r + band),
            ),
            Event::record(
                "R crosses steady_R − 1 %",
                Direction::Either,
                |_t, y: &[f64]| y[0] - (steady_r - band),
            ),
        ];
        let y0 = [
            p.num("R0"),
            p.num("theta0"),
            p.num("Rdot0"),
            p.num("thetadot0"),
        ];
        let sol = solve(
            &model,
            (0.0, p.num("t_end")),
            y0,
            &numerics.options(),
            &events,
        )?;
        let end = sol.final_state();
        // Settled when R ends inside the band; the settling time is the last exit from it
        // (0 if R never left it).
        let settle_t = if (end[0] - steady_r).abs() <= band {
            Some(sol.events.iter().map(|e| e.t).fold(0.0, f64::max))
        } else {
            None
        };

        let table = polar_table(&sol, PolarSense::CounterClockwise, numerics.samples)?;
        Ok(Outcome {
            results: vec![
                ("steady_R", steady_r.into()),
                ("steady_omega", steady_omega.into()),
                ("final_R", end[0].into()),
                ("final_omega", end[3].into()),
                ("settle_t", settle_t.into()),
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
        let (steady_r, steady_omega) = Model::new(p).steady_state();
        let t_span = || {
            let t = outcome.table.column("t").map_or(&[][..], |c| &c.values[..]);
            vec![
                t.first().copied().unwrap_or(0.0),
                t.last().copied().unwrap_or(0.0),
            ]
        };
        let level = |label: &str, v: f64| Series {
            label: label.into(),
            x: t_span(),
            y: vec![v, v],
            style: Style::Dashed,
        };
        match plot_id {
            "trajectory" => {
                vec![Series::reference(
                    "steady circle",
                    &circle([0.0, 0.0], steady_r, 180),
                )]
            }
            "R_t" => vec![level("steady R", steady_r)],
            "thetadot_t" => vec![level("steady θ̇", steady_omega)],
            _ => Vec::new(),
        }
    }

    fn backdrop(&self, p: &Params) -> Vec<Shape> {
        let (steady_r, _) = Model::new(p).steady_state();
        vec![Shape::Path {
            points: circle([0.0, 0.0], steady_r, 180),
        }]
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let mass = [row.get("x"), row.get("y")];
        let l = p.num("L");
        vec![
            Shape::Pivot {
                c: [0.0, 0.0],
                size: 0.04 * l,
            },
            Shape::Spring {
                a: [0.0, 0.0],
                b: mass,
                coils: 10,
                radius: 0.05 * l,
            },
            Shape::Mass {
                c: mass,
                r: 0.07 * l,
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
        id: "trajectory",
        title: "Path of the mass and the steady circle",
        source: Source::Table,
        series: &[("x", "y", "mass")],
        x_name: "",
        y_name: "",
        equal_aspect: true,
        style: Style::Line,
    },
    PlotSpec {
        id: "R_t",
        title: "Distance from the centre against time",
        source: Source::Table,
        series: &[("t", "R", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "thetadot_t",
        title: "Angular velocity against time",
        source: Source::Table,
        series: &[("t", "thetadot", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
];
