//! # A ballistic pendulum (paper §3.4.2)
//!
//! ```text
//!              O  hinge
//!              │
//!              │  dowel: length l_rod, mass m_rod (thin rod about its end)
//!              │
//!      ┌───────┴───────┐  ─┬─ top face at the dowel's end, depth l_rod
//!  ●→  │       G       │   │ block_h          block: mass M, block_l × block_h,
//!  m_b └───────────────┘  ─┴─                 long side along the bullet's path
//!      ◀─── block_l ───▶
//! ```
//!
//! A bullet of mass m_b moving horizontally at v embeds at depth r_b below O (default
//! through the block's centre G, r_b = l_rod + block_h/2), and the pendulum then swings up
//! to φ_max from the vertical.
//!
//! ## Rigid model (`v_bullet_rigid`)
//! Moment of inertia about O of dowel, block and bullet (parallel-axis theorem for the
//! block, whose centre G is directly below O at depth d_G = l_rod + block_h/2):
//!
//! ```text
//! I_O = m_rod l_rod²/3 + M (block_l² + block_h²)/12 + M d_G² + m_b r_b²
//! ```
//!
//! The impact is short, so the hinge's impulse has no moment about O: angular momentum
//! about O is conserved through it, and energy is conserved in the swing that follows:
//!
//! ```text
//! m_b v r_b = I_O ω                                                (impact)
//! ½ I_O ω²  = g (1 − cos φ_max) (m_rod l_rod/2 + M d_G + m_b r_b)  (swing)
//! ```
//!
//! so ω = √(2 g (1 − cos φ_max) S / I_O) with S the first moment of mass about O, and
//! v = I_O ω / (m_b r_b). The fraction of the bullet's energy lost in the impact is
//! 1 − (½ I_O ω²)/(½ m_b v²) = 1 − m_b r_b²/I_O exactly.
//!
//! ## Particle model (`v_bullet_particle`)
//! What a student who has not met rotational inertia computes: block + bullet as one
//! particle of mass M + m_b at distance r_b from O, the dowel ignored:
//!
//! ```text
//! v' = √(2 g r_b (1 − cos φ_max)),   m_b v = (M + m_b) v'
//! ```
//!
//! ## Table (documented choice)
//! One row per model, `model` = 1 (rigid) or 2 (particle), since a table holds numbers
//! only: the bullet speed, ω just after the impact, the moment of inertia about O the
//! model uses ((M + m_b) r_b² for the particle), the kinetic energy before and just after
//! the impact, and the fraction lost.

use crate::activity::{
    Activity, ActivityError, Numerics, Outcome, ResultSpec, Table, for_each_point,
};
use crate::param::{Bound, Default, Kind, ParamError, ParamSpec, Params};
use crate::pendulum_g::elliptic_k;
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Series, Shape, Source, Style, TrailSpec};
use dynlab_core::{FnSystem, solve};
use std::f64::consts::PI;

/// The activity.
pub struct BallisticPendulum;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "m_b",
        symbol: "m_b",
        kind: Kind::Quantity(Dimension::MASS),
        default: Default::Number(0.0026),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "bullet mass",
    },
    ParamSpec {
        name: "M",
        symbol: "M",
        kind: Kind::Quantity(Dimension::MASS),
        default: Default::Number(1.2),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "block mass",
    },
    ParamSpec {
        name: "block_l",
        symbol: "ℓ_block",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.3048),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "block length, along the bullet's path (12 in)",
    },
    ParamSpec {
        name: "block_h",
        symbol: "h_block",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(0.0889),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "block height (a 4×4 is 3.5 in)",
    },
    ParamSpec {
        name: "l_rod",
        symbol: "ℓ_rod",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(1.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "dowel length, pivot to the block's top face",
    },
    ParamSpec {
        name: "m_rod",
        symbol: "m_rod",
        kind: Kind::Quantity(Dimension::MASS),
        default: Default::Number(0.089),
        min: Bound::Inclusive(0.0),
        max: Bound::None,
        meaning: "dowel mass",
    },
    ParamSpec {
        name: "r_b",
        symbol: "r_b",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Derived("l_rod + block_h/2"),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "depth of the bullet's path below O (within the block)",
    },
    ParamSpec {
        name: "phi_max",
        symbol: "φ_max",
        kind: Kind::Quantity(Dimension::ANGLE),
        default: Default::Number(14.0 * PI / 180.0),
        min: Bound::Exclusive(0.0),
        max: Bound::Inclusive(PI),
        meaning: "largest swing angle from the vertical (measured)",
    },
    ParamSpec {
        name: "g",
        symbol: "g",
        kind: Kind::Quantity(Dimension::ACCELERATION),
        default: Default::Number(9.81),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "gravity",
    },
];

const RESULTS: &[ResultSpec] = &[
    ResultSpec {
        key: "v_bullet_rigid",
        unit: "m/s",
        meaning: "bullet speed: angular momentum about O through the impact, then energy (rigid bodies)",
    },
    ResultSpec {
        key: "v_bullet_particle",
        unit: "m/s",
        meaning: "bullet speed with block + bullet as one particle at r_b, dowel ignored",
    },
    ResultSpec {
        key: "omega_after",
        unit: "rad/s",
        meaning: "pendulum's angular velocity just after the impact (rigid model)",
    },
    ResultSpec {
        key: "I_O",
        unit: "kg·m²",
        meaning: "moment of inertia about O of dowel, block and bullet",
    },
    ResultSpec {
        key: "energy_loss_fraction",
        unit: "",
        meaning: "1 − KE just after / bullet's KE before (rigid model) = 1 − m_b r_b²/I_O",
    },
];

/// The pendulum with the paper's symbols.
pub struct Model {
    /// Bullet mass (kg).
    pub m_b: f64,
    /// Block mass (kg).
    pub big_m: f64,
    /// Block length along the bullet's path (m).
    pub block_l: f64,
    /// Block height (m).
    pub block_h: f64,
    /// Dowel length, pivot to block top (m).
    pub l_rod: f64,
    /// Dowel mass (kg).
    pub m_rod: f64,
    /// Depth of the bullet's path below O (m).
    pub r_b: f64,
    /// Largest swing angle (rad).
    pub phi_max: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

/// The answers of one model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Answer {
    /// Bullet speed before the impact (m/s).
    pub v_bullet: f64,
    /// Angular velocity just after the impact (rad/s).
    pub omega_after: f64,
    /// Moment of inertia about O that the model uses (kg·m²).
    pub i_o: f64,
}

impl Answer {
    /// The bullet's kinetic energy before the impact, ½ m_b v².
    pub fn ke_before(&self, m_b: f64) -> f64 {
        0.5 * m_b * self.v_bullet * self.v_bullet
    }
    /// The pendulum's kinetic energy just after, ½ I_O ω².
    pub fn ke_after(&self) -> f64 {
        0.5 * self.i_o * self.omega_after * self.omega_after
    }
}

impl Model {
    /// From the parameter values, r_b derived if not set.
    pub fn new(p: &Params) -> Self {
        Self {
            m_b: p.num("m_b"),
            big_m: p.num("M"),
            block_l: p.num("block_l"),
            block_h: p.num("block_h"),
            l_rod: p.num("l_rod"),
            m_rod: p.num("m_rod"),
            r_b: r_b(p),
            phi_max: p.num("phi_max"),
            g: p.num("g"),
        }
    }

    /// Depth of the block's centre below O: d_G = l_rod + block_h/2.
    pub fn d_g(&self) -> f64 {
        self.l_rod + self.block_h / 2.0
    }

    /// I_O = m_rod l_rod²/3 + M (block_l² + block_h²)/12 + M d_G² + m_b r_b².
    pub fn i_o(&self) -> f64 {
        let rod = self.m_rod * self.l_rod * self.l_rod / 3.0;
        let block = self.big_m * (self.block_l.powi(2) + self.block_h.powi(2)) / 12.0
            + self.big_m * self.d_g().powi(2);
        let bullet = self.m_b * self.r_b * self.r_b;
        rod + block + bullet
    }

    /// First moment of mass about O (kg·m): m_rod l_rod/2 + M d_G + m_b r_b; the swing
    /// raises the pendulum's centre of mass by (this / total mass)(1 − cos φ).
    pub fn first_moment(&self) -> f64 {
        self.m_rod * self.l_rod / 2.0 + self.big_m * self.d_g() + self.m_b * self.r_b
    }

    /// The swing after the impact, over one period: the rigid pendulum
    /// I_O φ̈ = −g S sin φ (S the first moment of mass about O), from φ = 0 with
    /// φ̇ = ω just after the impact. It reaches φ_max by construction of ω, which the
    /// tests check on the integrated motion.
    pub fn swing(
        &self,
        omega: f64,
        numerics: &Numerics,
    ) -> Result<Table<'static>, dynlab_core::SolveError> {
        let w2 = self.g * self.first_moment() / self.i_o();
        // One period, 4 K(sin(φ_max/2)) / √(gS/I_O); it grows without bound as φ_max → π
        // (the swing creeps up to the top), so the time shown stops at three small-angle
        // periods.
        let small = std::f64::consts::TAU / w2.sqrt();
        let period = (4.0 * elliptic_k((self.phi_max / 2.0).sin()) / w2.sqrt()).min(3.0 * small);
        let pendulum = FnSystem::new(2, move |_t, y: &[f64], dy: &mut [f64]| {
            dy[0] = y[1];
            dy[1] = -w2 * y[0].sin();
        });
        let sol = solve(
            &pendulum,
            (0.0, period),
            [0.0, omega],
            &numerics.options(),
            &[],
        )?;
        let mut table = Table::with_columns(&[
            ("t", "s"),
            ("phi", "rad"),
            ("phidot", "rad/s"),
            ("x_G", "m"),
            ("y_G", "m"),
        ]);
        let d = self.d_g();
        for_each_point(&sol, numerics.samples, |t, y| {
            table.push(&[t, y[0], y[1], d * y[0].sin(), -d * y[0].cos()]);
        })?;
        Ok(table)
    }

    /// 1 − cos φ_max, written 2 sin²(φ/2) to keep its digits at small angles.
    fn one_minus_cos(&self) -> f64 {
        2.0 * (self.phi_max / 2.0).sin().powi(2)
    }

    /// The rigid model.
    pub fn rigid(&self) -> Answer {
        let i_o = self.i_o();
        // ½ I_O ω² = g (1 − cos φ_max) (m_rod l_rod/2 + M d_G + m_b r_b)
        let omega = (2.0 * self.g * self.one_minus_cos() * self.first_moment() / i_o).sqrt();
        // m_b v r_b = I_O ω
        let v = i_o * omega / (self.m_b * self.r_b);
        Answer {
            v_bullet: v,
            omega_after: omega,
            i_o,
        }
    }

    /// The particle model: block + bullet one particle at r_b, dowel ignored.
    pub fn particle(&self) -> Answer {
        let mass = self.big_m + self.m_b;
        // ½ (M + m_b) v'² = (M + m_b) g r_b (1 − cos φ_max)
        let v_after = (2.0 * self.g * self.r_b * self.one_minus_cos()).sqrt();
        // m_b v = (M + m_b) v'
        Answer {
            v_bullet: mass * v_after / self.m_b,
            omega_after: v_after / self.r_b,
            i_o: mass * self.r_b * self.r_b,
        }
    }
}

/// r_b as set, or its default l_rod + block_h/2 (through the block's centre).
fn r_b(p: &Params) -> f64 {
    let mut p = p.clone();
    p.derive("r_b", p.num("l_rod") + p.num("block_h") / 2.0);
    p.num("r_b")
}

impl Activity for BallisticPendulum {
    fn id(&self) -> &'static str {
        "ballistic-pendulum"
    }
    fn title(&self) -> &'static str {
        "A ballistic pendulum"
    }
    fn summary(&self) -> &'static str {
        "A bullet embeds in a block hung from a dowel: its speed from the swing, with and without rotational inertia."
    }
    fn statement(&self) -> &'static str {
        "A bullet (m_b = 2.6 g) moving horizontally embeds in a wooden block (a 12-inch 4×4, M = 1.2 kg)\n\
         hung from a hinge O by a dowel (1.0 m, 89 g), at depth r_b below O (default through the\n\
         block's centre). The pendulum then swings up to φ_max = 14° from the vertical.\n\
         Rigid model: I_O = m_rod l_rod²/3 + M (block_l² + block_h²)/12 + M d_G² + m_b r_b²;\n\
         through the impact m_b v r_b = I_O ω; in the swing ½ I_O ω² = g (1 − cos φ_max)\n\
         (m_rod l_rod/2 + M d_G + m_b r_b). Particle model: block + bullet as one particle at r_b.\n\
         Find the bullet's speed both ways and the fraction of its energy lost in the impact."
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    /// The bullet must hit the block: l_rod ≤ r_b ≤ l_rod + block_h.
    fn check(&self, p: &Params) -> Result<(), ParamError> {
        let (l, h, r) = (p.num("l_rod"), p.num("block_h"), r_b(p));
        // A relative slack of 1e-12 lets r_b typed as the sum (1.0889) pass.
        let slack = 1e-12 * (l + h);
        if r < l - slack || r > l + h + slack {
            return Err(ParamError::new(
                "r_b",
                format!(
                    "must lie within the block, l_rod ≤ r_b ≤ l_rod + block_h ({} … {} m), got {} m",
                    crate::param::fmt_num(l),
                    crate::param::fmt_num(l + h),
                    crate::param::fmt_num(r)
                ),
            ));
        }
        Ok(())
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        self.check(p)?;
        numerics.check()?;
        let model = Model::new(p);
        let rigid = model.rigid();
        let particle = model.particle();
        let loss = |a: &Answer| 1.0 - a.ke_after() / a.ke_before(model.m_b);

        let mut table = Table::with_columns(&[
            ("model", ""),
            ("v_bullet", "m/s"),
            ("omega_after", "rad/s"),
            ("I_O", "kg·m²"),
            ("KE_before", "J"),
            ("KE_after", "J"),
            ("energy_loss_fraction", ""),
        ]);
        for (k, a) in [rigid, particle].iter().enumerate() {
            table.push(&[
                (k + 1) as f64,
                a.v_bullet,
                a.omega_after,
                a.i_o,
                a.ke_before(model.m_b),
                a.ke_after(),
                loss(a),
            ]);
        }
        Ok(Outcome {
            results: vec![
                ("v_bullet_rigid", rigid.v_bullet.into()),
                ("v_bullet_particle", particle.v_bullet.into()),
                ("omega_after", rigid.omega_after.into()),
                ("I_O", rigid.i_o.into()),
                // 1 − (½ I_O ω²)/(½ m_b v²), which equals 1 − m_b r_b²/I_O.
                ("energy_loss_fraction", loss(&rigid).into()),
            ],
            stats: None,
            table,
            motion: Some(model.swing(rigid.omega_after, numerics)?),
            solution: None,
        })
    }

    fn plots(&self) -> &[PlotSpec<'_>] {
        PLOTS
    }

    fn reference_series(&self, plot_id: &str, p: &Params, outcome: &Outcome) -> Vec<Series> {
        if plot_id != "phi_t" {
            return Vec::new();
        }
        let t = outcome
            .motion()
            .column("t")
            .map_or(vec![], |c| c.values.clone());
        let span = vec![
            t.first().copied().unwrap_or(0.0),
            t.last().copied().unwrap_or(0.0),
        ];
        let phi_max = p.num("phi_max");
        vec![Series {
            label: "measured φ_max".into(),
            x: span,
            y: vec![phi_max, phi_max],
            style: Style::Dashed,
        }]
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let model = Model::new(p);
        let phi = row.get("phi");
        // A point at depth d below O along the swinging pendulum.
        let at = |d: f64| [d * phi.sin(), -d * phi.cos()];
        vec![
            Shape::Wall {
                a: [-0.15 * model.l_rod, 0.0],
                b: [0.15 * model.l_rod, 0.0],
            },
            Shape::Pivot {
                c: [0.0, 0.0],
                size: 0.02 * model.l_rod,
            },
            Shape::Rod {
                a: [0.0, 0.0],
                b: at(model.l_rod),
                width: 0.012,
            },
            Shape::Block {
                c: at(model.d_g()),
                w: model.block_l,
                h: model.block_h,
                angle: phi,
                tone: 3,
            },
            Shape::Mass {
                c: at(model.r_b),
                r: 0.01,
                tone: 1,
                label: "bullet".into(),
            },
        ]
    }

    fn trails(&self) -> &[TrailSpec<'_>] {
        &[TrailSpec {
            label: "block centre",
            x: "x_G",
            y: "y_G",
            tone: 3,
        }]
    }
}

const PLOTS: &[PlotSpec] = &[
    PlotSpec {
        id: "phi_t",
        title: "Swing angle after the impact (rigid model)",
        source: Source::Motion,
        series: &[("t", "phi", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
    PlotSpec {
        id: "phidot_t",
        title: "Angular velocity after the impact (rigid model)",
        source: Source::Motion,
        series: &[("t", "phidot", "")],
        x_name: "",
        y_name: "",
        equal_aspect: false,
        style: Style::Line,
    },
];
