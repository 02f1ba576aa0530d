//! # Stacked balls dropped together (paper §3.4.1)
//!
//! ```text
//!        ○ m3         n balls, ball 1 at the bottom, touching, are dropped together from
//!        ◯ m2         height h and all reach the floor at V = √(2gh) downward.
//!       ◯◯◯ m1        The impacts are taken in sequence, bottom first:
//!     ▔▔▔▔▔▔▔▔▔       ball 1 hits the floor and rebounds with e[0] V;
//!       floor         then ball 2, still falling at V, meets ball 1 (restitution e[1]),
//!                     then ball 3, still falling at V, meets ball 2 (e[2]), and so on.
//! ```
//!
//! Velocities are up positive. Each collision is 1-D: ball i (below, velocity u) meets
//! ball i+1 (above, velocity w = −V) with restitution e:
//!
//! ```text
//! m_i u' + m_{i+1} w' = m_i u + m_{i+1} w            (momentum)
//! w' − u'            = e (u − w)                      (Newton's restitution law)
//! u' = [m_i u + m_{i+1} w − e m_{i+1} (u − w)] / (m_i + m_{i+1})
//! w' = [m_i u + m_{i+1} w + e m_i     (u − w)] / (m_i + m_{i+1})
//! ```
//!
//! With e = 1 and `m[i+1]/m[i]` → 0 each collision doubles the approach speed and adds it:
//! w' = 2u + V, so ball k leaves at (2^k − 1) V and the top ball rises (2ⁿ − 1)² h.
//!
//! ## What this model leaves out (documented interpretation)
//! Each pair collides exactly once, in order. After being struck from above, a lower
//! ball may move down (or slower than the one beneath); any later collision that would
//! cause is not modelled: `speeds` are the velocities right after the sequence, the
//! numbers the paper's hand calculation gives. `top_speed` is the top ball's *signed*
//! upward velocity (negative if it still moves down, e.g. plastic impacts with a heavy
//! top ball), and `rebound_height` is 0 when it does not rise.
//!
//! The coefficient of restitution of a ball is measured by dropping it on the floor from
//! h_drop: it rebounds to e² h_drop, so e = √(h_rebound / h_drop), see
//! [`restitution_from_drop`].

use crate::activity::{Activity, ActivityError, Numerics, Outcome, ResultSpec, Table};
use crate::param::{Bound, Default, Kind, ParamError, ParamSpec, Params};
use crate::units::Dimension;
use crate::view::{PlotSpec, Row, Shape, Source, Style};

/// The activity.
pub struct StackedBalls;

/// Largest number of balls: (2ⁿ − 1)² h is already 10¹² h at n = 20.
pub const MAX_BALLS: usize = 20;

const PARAMS: &[ParamSpec] = &[
    ParamSpec {
        name: "n",
        symbol: "n",
        kind: Kind::Integer,
        default: Default::Number(3.0),
        min: Bound::Inclusive(1.0),
        max: Bound::Inclusive(MAX_BALLS as f64),
        meaning: "number of balls in the stack",
    },
    ParamSpec {
        name: "m",
        symbol: "mᵢ",
        kind: Kind::List(Dimension::MASS),
        default: Default::List(&[0.60, 0.06, 0.02]),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "masses, bottom to top (one per ball)",
    },
    ParamSpec {
        name: "e",
        symbol: "eᵢ",
        kind: Kind::List(Dimension::DIMENSIONLESS),
        default: Default::List(&[0.80, 0.85, 0.90]),
        min: Bound::Inclusive(0.0),
        max: Bound::Inclusive(1.0),
        meaning: "coefficients of restitution: floor–1, 1–2, 2–3, … (one per ball)",
    },
    ParamSpec {
        name: "h",
        symbol: "h",
        kind: Kind::Quantity(Dimension::LENGTH),
        default: Default::Number(1.0),
        min: Bound::Exclusive(0.0),
        max: Bound::None,
        meaning: "drop height (of the bottom of the stack above the floor)",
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
        key: "top_speed",
        unit: "m/s",
        meaning: "top ball's upward velocity after its impact (negative if it still moves down)",
    },
    ResultSpec {
        key: "rebound_height",
        unit: "m",
        meaning: "top_speed² / 2g above the impact point (0 if the top ball does not rise)",
    },
    ResultSpec {
        key: "ideal_height",
        unit: "m",
        meaning: "(2ⁿ − 1)² h: the limit of e = 1 and m[i+1]/m[i] → 0",
    },
    ResultSpec {
        key: "speeds",
        unit: "m/s",
        meaning: "every ball's velocity after the sequence, bottom to top, up positive",
    },
];

/// The coefficient of restitution from a drop test: a ball dropped on the floor from
/// `h_drop` reaches the floor at √(2 g h_drop), leaves at e times that, and rises to
/// e² h_drop, so e = √(h_rebound / h_drop).
///
/// Meant for `h_drop > 0` and `0 ≤ h_rebound`; other inputs give NaN or infinity.
///
/// ```
/// use dynlab_activities::stacked_balls::restitution_from_drop;
/// assert!((restitution_from_drop(1.0, 0.64) - 0.8).abs() < 1e-15);
/// ```
pub fn restitution_from_drop(h_drop: f64, h_rebound: f64) -> f64 {
    (h_rebound / h_drop).sqrt()
}

/// One 1-D collision: ball `low` (mass, velocity) below, ball `high` above, restitution e.
/// Returns the velocities after it, `(u', w')`, up positive.
///
/// ```
/// use dynlab_activities::stacked_balls::collide;
/// // Equal masses, perfectly elastic: they swap velocities.
/// let (u, w) = collide((1.0, 2.0), (1.0, -3.0), 1.0);
/// assert!((u + 3.0).abs() < 1e-15 && (w - 2.0).abs() < 1e-15);
/// ```
pub fn collide(low: (f64, f64), high: (f64, f64), e: f64) -> (f64, f64) {
    let ((m1, u), (m2, w)) = (low, high);
    let total = m1 + m2;
    let p = m1 * u + m2 * w; // momentum, conserved
    let approach = u - w; // closing speed (> 0 when they meet)
    // u' = [p − e m2 (u − w)] / (m1 + m2),  w' = [p + e m1 (u − w)] / (m1 + m2):
    // then m1 u' + m2 w' = p and w' − u' = e (u − w).
    (
        (p - e * m2 * approach) / total,
        (p + e * m1 * approach) / total,
    )
}

/// One ball's history through the sequence, up positive.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ball {
    /// Velocity just before it is struck from below (the floor for ball 1): −√(2gh).
    pub v_in: f64,
    /// Velocity just after that impact.
    pub v_out: f64,
    /// Velocity after the whole sequence (after the ball above struck it; `v_out` for the
    /// top ball).
    pub v_final: f64,
}

/// The stack with the paper's symbols.
pub struct Model {
    /// Masses, bottom to top (kg).
    pub m: Vec<f64>,
    /// Restitution coefficients: floor–1, 1–2, … .
    pub e: Vec<f64>,
    /// Drop height (m).
    pub h: f64,
    /// Gravity (m/s²).
    pub g: f64,
}

impl Model {
    /// From the parameter values (after [`StackedBalls::check`]).
    pub fn new(p: &Params) -> Self {
        Self {
            m: p.list("m").to_vec(),
            e: p.list("e").to_vec(),
            h: p.num("h"),
            g: p.num("g"),
        }
    }

    /// Time of the fall from h to the floor, √(2h/g).
    pub fn fall_time(&self) -> f64 {
        (2.0 * self.h / self.g).sqrt()
    }

    /// The drop and the rebound in time: every ball falls from h with the stack, leaves
    /// the floor at t = √(2h/g) with its velocity after the impact sequence, and flies
    /// freely until it is back on the floor, where it stays (the model's balls are points:
    /// they pass through each other in flight). Until the top ball lands again.
    pub fn motion(&self, balls: &[Ball], numerics: &Numerics) -> Table<'static> {
        let (g, t_fall) = (self.g, self.fall_time());
        let flight = |v: f64| if v > 0.0 { 2.0 * v / g } else { 0.0 };
        let longest = balls.iter().map(|b| flight(b.v_final)).fold(0.0, f64::max);
        let mut headers = vec![("t", "s")];
        headers.extend(
            BALL_HEIGHT
                .iter()
                .take(balls.len())
                .map(|&name| (name, "m")),
        );
        let mut table = Table::with_columns(&headers);
        let mut row = vec![0.0; balls.len() + 1];
        for t in numerics.grid(0.0, t_fall + longest.max(t_fall), 301) {
            row[0] = t;
            for (i, b) in balls.iter().enumerate() {
                row[i + 1] = if t <= t_fall {
                    self.h - 0.5 * g * t * t
                } else {
                    let tau = t - t_fall;
                    (b.v_final * tau - 0.5 * g * tau * tau).max(0.0)
                };
            }
            table.push(&row);
        }
        table
    }

    /// The impact speed after the drop, V = √(2gh).
    pub fn drop_speed(&self) -> f64 {
        (2.0 * self.g * self.h).sqrt()
    }

    /// The sequence of impacts, bottom first; one [`Ball`] per ball.
    pub fn impacts(&self) -> Vec<Ball> {
        let n = self.m.len().min(self.e.len());
        let v = -self.drop_speed(); // every ball falls at V before its impact
        let mut balls: Vec<Ball> = Vec::with_capacity(n);
        for i in 0..n {
            let v_out = match balls.last_mut() {
                // Ball 1 on the (immovable) floor: v' = −e v.
                None => -self.e[0] * v,
                // Ball i+1 (falling at V) meets ball i (moving at its v_out).
                Some(below) => {
                    let (u_after, w_after) =
                        collide((self.m[i - 1], below.v_out), (self.m[i], v), self.e[i]);
                    below.v_final = u_after;
                    w_after
                }
            };
            balls.push(Ball {
                v_in: v,
                v_out,
                v_final: v_out,
            });
        }
        balls
    }
}

/// The height a ball moving up at `v` rises (0 if it moves down).
fn rise(v: f64, g: f64) -> f64 {
    if v > 0.0 { v * v / (2.0 * g) } else { 0.0 }
}

impl Activity for StackedBalls {
    fn id(&self) -> &'static str {
        "stacked-balls"
    }
    fn title(&self) -> &'static str {
        "Elastic impact of stacked balls"
    }
    fn summary(&self) -> &'static str {
        "A stack of balls dropped together: how high does the top one rebound?"
    }
    fn statement(&self) -> &'static str {
        "n balls stacked (ball 1 at the bottom, masses m, bottom to top) are dropped together from\n\
         height h and reach the floor at V = √(2gh). The impacts are taken in sequence, bottom first:\n\
         ball 1 rebounds from the floor with e[0] V; then ball i+1, still falling at V, meets ball i\n\
         with restitution e[i]. Each collision is 1-D: momentum is conserved and the separation\n\
         speed is e times the approach speed. Find the top ball's speed and rebound height, and\n\
         compare with the ideal (2ⁿ − 1)² h of e = 1 and m[i+1] ≪ m[i].\n\
         A ball's e from a drop test: e = √(h_rebound / h_drop)."
    }
    fn params(&self) -> &[ParamSpec<'_>] {
        PARAMS
    }
    fn results(&self) -> &[ResultSpec<'_>] {
        RESULTS
    }

    /// One mass and one restitution coefficient per ball.
    fn check(&self, p: &Params) -> Result<(), ParamError> {
        let n = p.num("n");
        if !(n >= 1.0 && n <= MAX_BALLS as f64 && n.fract() == 0.0) {
            return Err(ParamError::new(
                "n",
                format!("must be a whole number from 1 to {MAX_BALLS}, got {n}"),
            ));
        }
        let n = n as usize;
        for (name, what) in [
            ("m", "one mass per ball, bottom to top"),
            ("e", "one restitution coefficient per ball: floor–1, 1–2, …"),
        ] {
            let len = p.list(name).len();
            if len != n {
                let hint = if p.is_set(name) {
                    String::new()
                } else {
                    format!(
                        " (the default list is for n = {len}; set {name} too when you change n)"
                    )
                };
                return Err(ParamError::new(
                    name,
                    format!("has {len} values but n = {n}; give {what}{hint}"),
                ));
            }
        }
        Ok(())
    }

    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError> {
        self.check(p)?;
        numerics.check()?;
        let model = Model::new(p);
        let balls = model.impacts();
        let g = model.g;
        let n = balls.len();
        let top = balls[n - 1].v_final;
        // (2ⁿ − 1)² h, n ≤ 20 so 2ⁿ is exact.
        let ideal = (2f64.powi(n as i32) - 1.0).powi(2) * model.h;

        let mut table = Table::with_columns(&[
            ("ball", ""),
            ("m", "kg"),
            ("e", ""),
            ("v_before", "m/s"),
            ("v_after_impact", "m/s"),
            ("v_final", "m/s"),
            ("rebound_height", "m"),
        ]);
        for (i, b) in balls.iter().enumerate() {
            table.push(&[
                (i + 1) as f64,
                model.m[i],
                model.e[i],
                b.v_in,
                b.v_out,
                b.v_final,
                rise(b.v_final, g),
            ]);
        }
        Ok(Outcome {
            results: vec![
                ("top_speed", top.into()),
                ("rebound_height", rise(top, g).into()),
                ("ideal_height", ideal.into()),
                (
                    "speeds",
                    balls.iter().map(|b| b.v_final).collect::<Vec<f64>>().into(),
                ),
            ],
            stats: None,
            table,
            motion: Some(model.motion(&balls, numerics)),
            solution: None,
        })
    }

    fn plots(&self) -> &[PlotSpec<'_>] {
        PLOTS
    }

    fn scene(&self, p: &Params, row: Row) -> Vec<Shape> {
        let model = Model::new(p);
        let radii: Vec<f64> = model.m.iter().map(|&m| drawn_radius(m)).collect();
        let widest = radii.iter().copied().fold(0.0, f64::max);
        let mut shapes = vec![Shape::Ground {
            y: 0.0,
            x0: -4.0 * widest,
            x1: 4.0 * widest,
        }];
        // The model's balls are points, all at the heights of the motion table. Each is
        // drawn on top of the balls below it: in flight, its height plus the diameters of
        // the stack below it; back on the floor, on top of the balls already landed.
        let mut below = 0.0;
        let mut landed = 0.0;
        for (i, &r) in radii.iter().enumerate() {
            let y = row.get(BALL_HEIGHT[i]);
            let on_floor = y <= 0.0 && row.get("t") > model.fall_time();
            let c = if on_floor {
                landed += 2.0 * r;
                landed - r
            } else {
                y + below + r
            };
            shapes.push(Shape::Mass {
                c: [0.0, c],
                r,
                tone: i,
                label: format!("{}", i + 1),
            });
            below += 2.0 * r;
        }
        shapes
    }
}

/// A ball's drawn radius: that of a basketball (0.12 m for 0.6 kg) scaled by the cube root
/// of the mass, as for balls of one density; tennis balls and ping-pong balls come out
/// about the right size.
fn drawn_radius(m: f64) -> f64 {
    (0.12 * (m / 0.6).cbrt()).clamp(0.01, 0.3)
}

/// Column names of the balls' heights in the motion table, bottom ball first.
const BALL_HEIGHT: [&str; MAX_BALLS] = [
    "y1", "y2", "y3", "y4", "y5", "y6", "y7", "y8", "y9", "y10", "y11", "y12", "y13", "y14", "y15",
    "y16", "y17", "y18", "y19", "y20",
];

const PLOTS: &[PlotSpec] = &[PlotSpec {
    id: "heights",
    title: "Height of each ball (1 = bottom) through the drop and the rebound",
    source: Source::Motion,
    series: &[
        ("t", "y1", "ball 1"),
        ("t", "y2", "ball 2"),
        ("t", "y3", "ball 3"),
        ("t", "y4", "ball 4"),
        ("t", "y5", "ball 5"),
        ("t", "y6", "ball 6"),
        ("t", "y7", "ball 7"),
        ("t", "y8", "ball 8"),
        ("t", "y9", "ball 9"),
        ("t", "y10", "ball 10"),
        ("t", "y11", "ball 11"),
        ("t", "y12", "ball 12"),
        ("t", "y13", "ball 13"),
        ("t", "y14", "ball 14"),
        ("t", "y15", "ball 15"),
        ("t", "y16", "ball 16"),
        ("t", "y17", "ball 17"),
        ("t", "y18", "ball 18"),
        ("t", "y19", "ball 19"),
        ("t", "y20", "ball 20"),
    ],
    x_name: "",
    y_name: "height",
    equal_aspect: false,
    style: Style::Line,
}];
