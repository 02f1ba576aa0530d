//! # Throwing two masses joined by an elastic rod (paper §3.2)
//!
//! ```text
//!     y ▲                 v2 ↗
//!       │          m2 ●             Two masses m1 at r1 and m2 at r2, joined by an elastic
//!       │           ╱               rod (stiffness k, free length L0) that carries tension
//!       │         ╱ k, L0           and compression along the line between them, are thrown
//!       │  v1 ↗ ╱                   in the vertical plane under gravity −g ŷ. The throw
//!       │    ● m1                   ends at the first instant either mass reaches the
//!       │                           ground y = 0 (or at t_end). "How far did it go?" is
//!   ────O──────────────────▶ x      the distance travelled by the centre of mass.
//!   ground y = 0
//! ```
//!
//! State `[x1, y1, x2, y2, vx1, vy1, vx2, vy2]`, positions then velocities, so velocity
//! Verlet applies (the accelerations do not depend on the velocities). With
//! `d = r2 − r1`, `ℓ = |d|` and the rod force on m1 `F = k (ℓ − L0) d/ℓ` (on m2, −F):
//!
//! ```text
//! m1 r̈1 =  k (ℓ − L0) d/ℓ − m1 g ŷ
//! m2 r̈2 = −k (ℓ − L0) d/ℓ − m2 g ŷ
//! ```
//!
//! What the students are asked to see, and what the tests check:
//! - the centre of mass `r_c = (m1 r1 + m2 r2)/M` flies on the projectile's parabola
//!   `x_c = x_c0 + v_cx0 t`, `y_c = y_c0 + v_cy0 t − g t²/2`, whatever the rod does
//!   (the rod's forces are internal);
//! - the total energy `E = ½ m1 |v1|² + ½ m2 |v2|² + g (m1 y1 + m2 y2) + ½ k (ℓ − L0)²`
//!   (gravity's datum at the ground, the rod's at L0) is constant;
//! - the angular momentum about the origin `H = Σ m (x vy − y vx)` obeys
//!   `dH/dt = −g Σ m x = −g M x_c(t)` (the rod's forces are central): it is constant when
//!   g = 0, and otherwise `H(t) − H0 = −g M (x_c0 t + v_cx0 t²/2)`.
//!
//! Results: the hit (`hit_t`, `hit_mass`, `hit_x`, `com_x_hit`, `distance` =
//! com_x_hit − com_x(0)) is located by a stopping event per mass, `y_i` falling through
//! zero; without a hit before t_end (always when g = 0 and the masses rise or drift) these
//! keys are null and the run ends at t_end. Should both masses land at the very same
//! instant, the hit is reported for mass 1. `energy_drift` is max |E(t) − E0| / |E0| over
//! the step points of the run, a measure of the integration's error (an adaptive run's
//! stopping point, on the dense interpolant, is included; a fixed-step run's, a linear
//! interpolation between two steps whose energy error is the interpolation's, order dt²,
//! not the method's, is not); it is 0 in the one case E0 = 0 (everything at rest with g = 0 and
//! the rod at L0, where nothing ever moves). `H_end` is H at the end of the run (the hit,
//! or t_end).
//!
//! Refused: a mass starting on or below the ground (y1, y2 must be > 0), and the two
//! masses starting at the same point (the rod's direction would be undefined).

use crate::activity::{
    Activity, ActivityError, Numerics, Outcome, ResultSpec, Table, for_each_point,
};
use crate::param::{Bound, Default, Kind, ParamError, ParamSpec, Params};
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Shape, Source, Style, TrailSpec};
use dynlab_core::{Direction, Event, SecondOrder, Status, System, solve};

/// The activity.
pub struct SpringThrow;

const fn quantity(
    name: &'static str,
    symbol: &'static str,
    dim: crate::units::Dimension,
    default: f64,
    min: Bound,
    meaning: &'static str,
) -> ParamSpec<'static> {
    ParamSpec {
        name,
        symbol,
        kind: Kind::Quantity(dim),
        default: Default::Number(default),
        min,
        max: Bound::None,
        meaning,
    }
}

const PARAMS: &[ParamSpec] = &[
    quantity(
        "m1",
        "m₁",
        Dimension::MASS,
        1.0,
        Bound::Exclusive(0.0),
        "mass 1",
    ),
    quantity(
        "m2",
        "m₂",
        Dimension::MASS,
        0.5,
        Bound::Exclusive(0.0),
        "mass 2",
    ),
    quantity(
        "k",
        "k",
        Dimension::STIFFNESS,
        500.0,
        Bound::Exclusive(0.0),
        "rod stiffness",
    ),
    quantity(
        "L0",
        "L₀",
        Dimension::LENGTH,
        0.5,
        Bound::Exclusive(0.0),
        "undeformed rod length",
    ),
    quantity(
        "g",
        "g",
        Dimension::ACCELERATION,
        9.81,
        Bound::Inclusive(0.0),
        "gravity (0 is allowed: the throw in free space)",
    ),
    quantity(
        "x1",
        "x₁(0)",
        Dimension::LENGTH,
        0.0,
        Bound::None,
        "initial x of mass 1",
    ),
    quantity(
        "y1",
        "y₁(0)",
        Dimension::LENGTH,
        2.0,
        Bound::Exclusive(0.0),
        "initial height of mass 1 above the ground",
    ),
    quantity(
        "x2",
        "x₂(0)",
        Dimension::LENGTH,
        0.5,
        Bound::None,
        "initial x of mass 2",
    ),
    quantity(
        "y2",
        "y₂(0)",
        Dimension::LENGTH,
        2.0,
        Bound::Exclusive(0.0),
        "initial height of mass 2 above the ground",
    ),
    quantity(
        "vx1",
        "vx₁(0)",
        Dimension::SPEED,
        8.0,
        Bound::None,
        "initial horizontal velocity of mass 1",
    ),
    quantity(
        "vy1",
        "vy₁(0)",
        Dimension::SPEED,
        8.0,
        Bound::None,
        "initial vertical velocity of mass 1",
    ),
    quantity(
        "vx2",
        "vx₂(0)",
        Dimension::SPEED,
        8.0,
        Bound::None,
        "initial horizontal velocity of mass 2",
    ),
    quantity(
        "vy2",
        "vy₂(0)",
        Dimension::SPEED,
        14.0,
        Bound::None,
        "initial vertical velocity of mass 2",
    ),
    quantity(
        "t_end",
        "t_end",
        Dimension::TIME,
        10.0,
        Bound::Exclusive(0.0),
        "end of the integration when no mass reaches the ground first",
    ),
];

const RESULTS: &[ResultSpec] = &[
    ResultSpec {
        key: "hit_t",
        unit: "s",
        meaning: "first instant a mass reaches the ground (null without a hit)",
    },
    ResultSpec {
        key: "hit_mass",
        unit: "",
        meaning: "which mass hits first: 1 or 2 (null without a hit)",
    },
    ResultSpec {
        key: "hit_x",
        unit: "m",
        meaning: "x of that mass at the hit (null without a hit)",
    },
    ResultSpec {
        key: "com_x_hit",
        unit: "m",
        meaning: "x of the centre of mass at the hit (null without a hit)",
    },
    ResultSpec {
        key: "distance",
        unit: "m",
        meaning: "com_x_hit − com_x(0): how far the throw went (null without a hit)",
    },
    ResultSpec {
        key: "E0",
        unit: "J",
        meaning: "initial energy: kinetic + gravity (datum y = 0) + rod (datum L0)",
    },
    ResultSpec {
        key: "energy_drift",
        unit: "",
        meaning: "max |E(t) − E0| / |E0| over the step points (the integration's error)",
    },
    ResultSpec {
        key: "H0",
        unit: "kg·m²/s",
        meaning: "angular momentum about the origin at t = 0, Σ m (x vy − y vx)",
    },
    ResultSpec {
        key: "H_end",
        unit: "kg·m²/s",
        meaning: "angular momentum about the origin at the end of the run (hit or t_end)",
    },
];

/// The equations of motion with the paper's symbols.
pub struct Model {
    /// Mass 1 (kg).
    pub m1: f64,
    /// Mass 2 (kg).
    pub m2: f64,
    /// Rod stiffness (N/m).
    pub k: f64,
    /// Undeformed rod length (m).
    pub l0: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl Model {
    /// From the parameter values.
    pub fn new(p: &Params) -> Self {
        Self {
            m1: p.num("m1"),
            m2: p.num("m2"),
            k: p.num("k"),
            l0: p.num("L0"),
            g: p.num("g"),
        }
    }

    /// Total mass M = m1 + m2.
    pub fn total_mass(&self) -> f64 {
        self.m1 + self.m2
    }

    /// Centre of mass (x_c, y_c) = (m1 r1 + m2 r2) / M.
    pub fn com(&self, y: &[f64]) -> (f64, f64) {
        let m = self.total_mass();
        (
            (self.m1 * y[0] + self.m2 * y[2]) / m,
            (self.m1 * y[1] + self.m2 * y[3]) / m,
        )
    }

    /// Kinetic energy ½ m1 |v1|² + ½ m2 |v2|².
    pub fn kinetic(&self, y: &[f64]) -> f64 {
        0.5 * self.m1 * (y[4] * y[4] + y[5] * y[5]) + 0.5 * self.m2 * (y[6] * y[6] + y[7] * y[7])
    }

    /// Potential energy: gravity g (m1 y1 + m2 y2) (zero at the ground) plus the rod's
    /// ½ k (ℓ − L0)² (zero at L0).
    pub fn potential(&self, y: &[f64]) -> f64 {
        let ell = (y[2] - y[0]).hypot(y[3] - y[1]);
        self.g * (self.m1 * y[1] + self.m2 * y[3]) + 0.5 * self.k * (ell - self.l0).powi(2)
    }

    /// Angular momentum about the origin (z component), Σ m (x vy − y vx).
    pub fn angular_momentum(&self, y: &[f64]) -> f64 {
        self.m1 * (y[0] * y[5] - y[1] * y[4]) + self.m2 * (y[2] * y[7] - y[3] * y[6])
    }
}

impl System for Model {
    fn dim(&self) -> usize {
        8
    }

    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let [x1, y1, x2, y2] = [y[0], y[1], y[2], y[3]];
        // d = r2 − r1, ℓ = |d|
        let (dx, dyy) = (x2 - x1, y2 - y1);
        let ell = dx.hypot(dyy);
        // Rod force on m1: F = k (ℓ − L0) d/ℓ (towards m2 when stretched); on m2, −F.
        // At ℓ = 0 (the masses passing through each other) its direction is undefined;
        // the force is taken as zero there, a single instant of measure zero.
        let (fx, fy) = if ell > 0.0 {
            let s = self.k * (ell - self.l0) / ell;
            (s * dx, s * dyy)
        } else {
            (0.0, 0.0)
        };
        dy[..4].copy_from_slice(&y[4..8]);
        // m1 r̈1 = F − m1 g ŷ
        dy[4] = fx / self.m1;
        dy[5] = fy / self.m1 - self.g;
        // m2 r̈2 = −F − m2 g ŷ
        dy[6] = -fx / self.m2;
        dy[7] = -fy / self.m2 - self.g;
    }

    fn second_order(&self) -> Option<SecondOrder> {
        Some(SecondOrder {
            velocity_dependent: false,
        })
    }
}

impl Activity for SpringThrow {
    fn id(&self) -> &'static str {
        "spring-throw"
    }
    fn title(&self) -> &'static str {
        "Throwing two masses joined by an elastic rod"
    }
    fn summary(&self) -> &'static str {
        "Two masses on an elastic rod thrown through the air: trajectories, centre of mass, energy, angular momentum, distance."
    }
    fn statement(&self) -> &'static str {
        "Two masses (m1 = 1 kg, m2 = 0.5 kg) joined by an elastic rod (k = 500 N/m, L0 = 0.5 m) that\n\
         carries tension and compression are thrown in the vertical plane (y up, ground y = 0).\n\
         With d = r2 − r1 and ℓ = |d|:\n  m1 r̈1 =  k (ℓ − L0) d/ℓ − m1 g ŷ\n  m2 r̈2 = −k (ℓ − L0) d/ℓ − m2 g ŷ\n\
         Plot both trajectories and the centre of mass until the first mass hits the ground;\n\
         plot kinetic, potential and total energy, and the angular momentum about the origin;\n\
         then set g = 0 and plot the angular momentum again. How far does the centre of mass go?"
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    fn check(&self, p: &Params) -> Result<(), ParamError> {
        for (name, mass) in [("y1", 1), ("y2", 2)] {
            let h = p.num(name);
            if h <= 0.0 {
                return Err(ParamError::new(
                    name,
                    format!("mass {mass} must start above the ground ({name} > 0 m), got {h} m"),
                ));
            }
        }
        if p.num("x1") == p.num("x2") && p.num("y1") == p.num("y2") {
            return Err(ParamError::new(
                "x2",
                "the two masses must not start at the same point ((x1, y1) ≠ (x2, y2)): \
                 the rod's direction would be undefined",
            ));
        }
        Ok(())
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        self.check(p)?;
        let model = Model::new(p);
        let y0 = [
            p.num("x1"),
            p.num("y1"),
            p.num("x2"),
            p.num("y2"),
            p.num("vx1"),
            p.num("vy1"),
            p.num("vx2"),
            p.num("vy2"),
        ];
        let events = [
            // y1 falling through 0: mass 1 reaches the ground; the throw ends.
            Event::stop(
                "mass 1 hits the ground",
                Direction::Falling,
                |_t, y: &[f64]| y[1],
            ),
            // y2 falling through 0: mass 2 reaches the ground; the throw ends.
            Event::stop(
                "mass 2 hits the ground",
                Direction::Falling,
                |_t, y: &[f64]| y[3],
            ),
        ];
        let sol = solve(
            &model,
            (0.0, p.num("t_end")),
            y0,
            &numerics.options(),
            &events,
        )?;

        let energy = |y: &[f64]| model.kinetic(y) + model.potential(y);
        let e0 = energy(&y0);
        // A fixed-step run's stopping point is a linear interpolation between two steps,
        // not a step of the method: its energy error is that of the interpolation
        // (order dt²), so the drift is taken over the method's own steps only.
        let n_steps = match sol.status {
            Status::Stopped(_) if sol.fixed_step => sol.len() - 1,
            _ => sol.len(),
        };
        let max_abs_dev = sol
            .steps()
            .take(n_steps)
            .map(|(_, y)| (energy(y) - e0).abs())
            .fold(0.0, f64::max);
        let energy_drift = if max_abs_dev == 0.0 {
            // Covers E0 = 0: nothing moves, E stays exactly 0.
            0.0
        } else {
            max_abs_dev / e0.abs()
        };

        let (com_x0, _) = model.com(&y0);
        let (hit_t, hit_mass, hit_x, com_x_hit) = match sol.status {
            Status::Stopped(i) => {
                let y = sol.final_state();
                let (cx, _) = model.com(y);
                (
                    Some(sol.t_end()),
                    Some((i + 1) as f64),
                    Some(y[2 * i]),
                    Some(cx),
                )
            }
            Status::Finished => (None, None, None, None),
        };

        let mut table = Table::with_columns(&[
            ("t", "s"),
            ("x1", "m"),
            ("y1", "m"),
            ("x2", "m"),
            ("y2", "m"),
            ("vx1", "m/s"),
            ("vy1", "m/s"),
            ("vx2", "m/s"),
            ("vy2", "m/s"),
            ("com_x", "m"),
            ("com_y", "m"),
            ("KE", "J"),
            ("PE", "J"),
            ("E", "J"),
            ("H", "kg·m²/s"),
        ]);
        for_each_point(&sol, numerics.samples, |t, y| {
            let (cx, cy) = model.com(y);
            let (ke, pe) = (model.kinetic(y), model.potential(y));
            let mut row = [0.0; 15];
            row[0] = t;
            row[1..9].copy_from_slice(y);
            row[9..].copy_from_slice(&[cx, cy, ke, pe, ke + pe, model.angular_momentum(y)]);
            table.push(&row);
        })?;

        Ok(Outcome {
            results: vec![
                ("hit_t", hit_t.into()),
                ("hit_mass", hit_mass.into()),
                ("hit_x", hit_x.into()),
                ("com_x_hit", com_x_hit.into()),
                ("distance", com_x_hit.map(|c| c - com_x0).into()),
                ("E0", e0.into()),
                ("energy_drift", energy_drift.into()),
                ("H0", model.angular_momentum(&y0).into()),
                ("H_end", model.angular_momentum(sol.final_state()).into()),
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

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let r1 = [row.get("x1"), row.get("y1")];
        let r2 = [row.get("x2"), row.get("y2")];
        let l0 = p.num("L0");
        // Drawn radii grow with the cube root of the mass, as for balls of one material.
        let radius = |m: f64| 0.25 * l0 * m.cbrt().clamp(0.3, 3.0);
        vec![
            Shape::Ground {
                y: 0.0,
                x0: r1[0].min(r2[0]) - 2.0 * l0,
                x1: r1[0].max(r2[0]) + 2.0 * l0,
            },
            Shape::Spring {
                a: r1,
                b: r2,
                coils: 8,
                radius: 0.12 * l0,
            },
            Shape::Mass {
                c: r1,
                r: radius(p.num("m1")),
                tone: 0,
                label: "m1".into(),
            },
            Shape::Mass {
                c: r2,
                r: radius(p.num("m2")),
                tone: 1,
                label: "m2".into(),
            },
        ]
    }

    fn trails(&self) -> &[TrailSpec<'_>] {
        &[
            TrailSpec {
                label: "mass 1",
                x: "x1",
                y: "y1",
                tone: 0,
            },
            TrailSpec {
                label: "mass 2",
                x: "x2",
                y: "y2",
                tone: 1,
            },
            TrailSpec {
                label: "centre of mass",
                x: "com_x",
                y: "com_y",
                tone: 2,
            },
        ]
    }
}

const PLOTS: &[PlotSpec] = &[
    PlotSpec {
        id: "trajectories",
        title: "Paths of both masses and of the centre of mass",
        source: Source::Table,
        series: &[
            ("x1", "y1", "mass 1"),
            ("x2", "y2", "mass 2"),
            ("com_x", "com_y", "centre of mass"),
        ],
        x_name: "x",
        y_name: "y",
        equal_aspect: true,
        style: Style::Line,
    },
    PlotSpec {
        id: "energy",
        title: "Kinetic, potential and total energy",
        source: Source::Table,
        series: &[("t", "KE", ""), ("t", "PE", ""), ("t", "E", "")],
        x_name: "",
        y_name: "energy",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "angular_momentum",
        title: "Angular momentum about the origin",
        source: Source::Table,
        series: &[("t", "H", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
];
