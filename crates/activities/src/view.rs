//! What an activity shows: its plots and the scene of its animation, as data.
//!
//! An activity never draws. It names its plots ([`PlotSpec`]: which table, which columns,
//! which axes) and describes its apparatus at one instant as [`Shape`]s (rods, coiled
//! springs, masses, blocks, pins, the ground). Renderers — the command line's SVG, PNG and
//! GIF writers, the spreadsheet's charts and the web page's canvas and charts — draw those
//! descriptions, so every picture of an activity comes from one place and shows the same
//! thing.
//!
//! ```
//! use dynlab_activities::{find, view, Numerics};
//! let pendulum = find("elastic-pendulum").unwrap();
//! let p = pendulum.defaults();
//! let numerics = Numerics { samples: Some(101), ..Numerics::default() };
//! let outcome = pendulum.run(&p, &numerics).unwrap();
//! let plots = view::plots(pendulum, &p, &outcome);
//! assert_eq!(plots[0].x_label, "θ [rad]");
//! let scene = view::animate(pendulum, &p, &outcome);
//! assert_eq!(scene.frames.len(), 101);
//! ```

use crate::activity::{Activity, Outcome, Table};
use crate::param::Params;
use serde::Serialize;

/// A point in the scene's plane, in metres (x right, y up).
pub type Point = [f64; 2];

/// Which table of an [`Outcome`] a plot reads.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Source {
    /// The main table (`Outcome::table`).
    Table,
    /// The time series of the motion (`Outcome::motion()`).
    Motion,
}

/// A plot an activity offers: columns of one of its tables against others.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct PlotSpec<'a> {
    /// A stable id (`R_theta`), used in file names and URLs.
    pub id: &'a str,
    /// The title.
    pub title: &'a str,
    /// The table it reads.
    pub source: Source,
    /// The curves: (x column, y column, legend label) each; an empty label means the y
    /// column's name. All x columns share one unit, and all y columns another.
    pub series: &'a [(&'a str, &'a str, &'a str)],
    /// The x-axis quantity; empty: the first curve's x column.
    pub x_name: &'a str,
    /// The y-axis quantity ("energy"); empty: the first curve's y column.
    pub y_name: &'a str,
    /// Draw x and y to the same scale (trajectories).
    pub equal_aspect: bool,
    /// How the curves are drawn: lines, or markers for values that jump (angles wrapped
    /// to (−π, π]).
    pub style: Style,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Style {
    /// A solid line: a computed result.
    Line,
    /// A dashed line: a reference (an analytic limit, a steady state).
    Dashed,
    /// Markers only: measured or discrete data.
    Points,
}

/// One curve of a plot.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Series {
    /// The legend entry.
    pub label: String,
    /// x values (SI units of the x axis).
    pub x: Vec<f64>,
    /// y values (SI units of the y axis).
    pub y: Vec<f64>,
    /// How to draw it.
    pub style: Style,
}

impl Series {
    /// A dashed reference curve through `points` (a steady orbit, a slack boundary).
    pub fn reference(label: &str, points: &[Point]) -> Series {
        Series {
            label: label.into(),
            x: points.iter().map(|q| q[0]).collect(),
            y: points.iter().map(|q| q[1]).collect(),
            style: Style::Dashed,
        }
    }
}

/// A plot ready to draw: axes with units, and its series.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Plot {
    /// The [`PlotSpec::id`].
    pub id: String,
    /// The title.
    pub title: String,
    /// The x-axis label with its unit (`t [s]`).
    pub x_label: String,
    /// The y-axis label with its unit (`R [m]`).
    pub y_label: String,
    /// Draw x and y to the same scale.
    pub equal_aspect: bool,
    /// Logarithmic x axis (error against step size).
    pub x_log: bool,
    /// Logarithmic y axis.
    pub y_log: bool,
    /// The curves.
    pub series: Vec<Series>,
    /// A colour map over the plane instead of (or under) curves: a two-parameter sweep.
    pub heatmap: Option<Heatmap>,
}

/// Values on a rectangular grid, drawn as coloured cells.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Heatmap {
    /// Cell centres along x (increasing).
    pub x: Vec<f64>,
    /// Cell centres along y (increasing).
    pub y: Vec<f64>,
    /// `z[j][i]` is the value at (`x[i]`, `y[j]`); NaN where there is none (drawn blank).
    pub z: Vec<Vec<f64>>,
    /// The colour bar's label with its unit.
    pub z_label: String,
}

impl Plot {
    /// Overlays several runs' versions of the same plot, one set of series per run, each
    /// label suffixed by its run's name (`R (R0=0.3)`).
    pub fn overlay(runs: &[(String, Plot)]) -> Option<Plot> {
        let (_, first) = runs.first()?;
        let mut merged = Plot {
            series: Vec::new(),
            ..first.clone()
        };
        for (name, plot) in runs {
            for s in &plot.series {
                merged.series.push(Series {
                    label: if name.is_empty() {
                        s.label.clone()
                    } else {
                        format!("{} ({name})", s.label)
                    },
                    ..s.clone()
                });
            }
        }
        Some(merged)
    }
}

/// An axis label: a quantity and its unit in brackets, or the bare name for pure numbers.
pub fn axis_label(name: &str, unit: &str) -> String {
    if unit.is_empty() {
        name.to_string()
    } else {
        format!("{name} [{unit}]")
    }
}

/// The plot a spec describes, read from an outcome's tables.
///
/// Panics if the table lacks the first curve's columns: that is a defect of the activity,
/// caught by the tests that draw every plot of every activity.
pub fn plot_from(spec: &PlotSpec, outcome: &Outcome) -> Plot {
    let table = match spec.source {
        Source::Table => &outcome.table,
        Source::Motion => outcome.motion(),
    };
    let column = |name: &str| {
        table.column(name).unwrap_or_else(|| {
            panic!(
                "plot {} names column {name}, which is not in its table",
                spec.id
            )
        })
    };
    let (x0, y0, _) = spec.series[0];
    fn name_or<'s>(name: &'s str, fallback: &'s str) -> &'s str {
        display_name(if name.is_empty() { fallback } else { name })
    }
    Plot {
        id: spec.id.to_string(),
        title: spec.title.to_string(),
        x_label: axis_label(name_or(spec.x_name, x0), column(x0).unit),
        y_label: axis_label(name_or(spec.y_name, y0), column(y0).unit),
        equal_aspect: spec.equal_aspect,
        x_log: false,
        y_log: false,
        heatmap: None,
        // Curves past the first whose columns this run lacks are left out: an activity may
        // list more curves than a run has (the stacked balls list 20, a run has n).
        series: spec
            .series
            .iter()
            .filter_map(|&(x, y, label)| {
                Some(Series {
                    label: if label.is_empty() {
                        display_name(y)
                    } else {
                        label
                    }
                    .to_string(),
                    x: table.column(x)?.values.clone(),
                    y: table.column(y)?.values.clone(),
                    style: spec.style,
                })
            })
            .collect(),
    }
}

/// Every plot of an activity for one run: its specs drawn from the outcome, with the
/// activity's reference curves added.
pub fn plots(activity: &dyn Activity, p: &Params, outcome: &Outcome) -> Vec<Plot> {
    activity
        .plots()
        .iter()
        .map(|spec| {
            let mut plot = plot_from(spec, outcome);
            plot.series
                .extend(activity.reference_series(spec.id, p, outcome));
            plot
        })
        .collect()
}

/// The Greek letters of the contract's ASCII names, for labels (`thetadot` → `θ̇`).
pub fn display_name(name: &str) -> &str {
    match name {
        "theta" => "θ",
        "thetadot" => "θ̇",
        "Rdot" => "Ṙ",
        "omega" => "ω",
        "alpha" => "α",
        "phi" => "φ",
        "phidot" => "φ̇",
        "rod_alpha" => "α_BC",
        "angle_B" => "∠F_B",
        "angle_C" => "∠F_C",
        other => other,
    }
}

/// A thing in the scene, in metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Shape {
    /// A rigid rod or link from `a` to `b`.
    Rod {
        /// One end.
        a: Point,
        /// The other end.
        b: Point,
        /// Its drawn width (m).
        width: f64,
    },
    /// A coil spring from `a` to `b`: drawn as `coils` turns of radius `radius`, stretching
    /// and compressing with the distance between its ends.
    Spring {
        /// One end.
        a: Point,
        /// The other end.
        b: Point,
        /// Number of turns.
        coils: u32,
        /// Coil radius (m).
        radius: f64,
    },
    /// A point mass drawn as a disc.
    Mass {
        /// Its centre.
        c: Point,
        /// Drawn radius (m).
        r: f64,
        /// Palette index, so the same body keeps its colour across frames and plots.
        tone: usize,
        /// A short label ("m1").
        label: String,
    },
    /// A rectangular rigid body (a block, a piston).
    Block {
        /// Its centre.
        c: Point,
        /// Width along its own x axis (m).
        w: f64,
        /// Height along its own y axis (m).
        h: f64,
        /// Rotation of its x axis from the scene's x axis (rad, counter-clockwise).
        angle: f64,
        /// Palette index.
        tone: usize,
    },
    /// A fixed pin joint.
    Pivot {
        /// Its centre.
        c: Point,
        /// Drawn size (m).
        size: f64,
    },
    /// The ground: a hatched horizontal line at height `y` from `x0` to `x1`
    /// ([`animate`] stretches it across the whole view).
    Ground {
        /// Height (m).
        y: f64,
        /// Left end (m).
        x0: f64,
        /// Right end (m).
        x1: f64,
    },
    /// A fixed guide: a straight wall segment (a cylinder wall, a slot).
    Wall {
        /// One end.
        a: Point,
        /// The other end.
        b: Point,
    },
    /// A fixed reference curve (a steady orbit), drawn dashed.
    Path {
        /// Its points.
        points: Vec<Point>,
    },
}

impl Shape {
    /// The points that must be in view for this shape.
    fn extent(&self) -> Vec<Point> {
        let pad = |c: Point, r: f64| vec![[c[0] - r, c[1] - r], [c[0] + r, c[1] + r]];
        match self {
            Shape::Rod { a, b, .. } | Shape::Wall { a, b } => vec![*a, *b],
            Shape::Spring { a, b, radius, .. } => {
                let mut v = pad(*a, *radius);
                v.extend(pad(*b, *radius));
                v
            }
            Shape::Mass { c, r, .. } => pad(*c, *r),
            Shape::Block { c, w, h, .. } => pad(*c, 0.5 * w.hypot(*h)),
            Shape::Pivot { c, size } => pad(*c, *size),
            Shape::Ground { y, x0, x1 } => vec![[*x0, *y], [*x1, *y]],
            Shape::Path { points } => points.clone(),
        }
    }
}

/// A point traced over the motion (the mass's path), drawn up to the current frame.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct TrailSpec<'a> {
    /// The legend entry.
    pub label: &'a str,
    /// The motion-table column of its x.
    pub x: &'a str,
    /// The motion-table column of its y.
    pub y: &'a str,
    /// Palette index (that of the body it follows).
    pub tone: usize,
}

/// A traced path: one point per frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trail {
    /// The legend entry.
    pub label: String,
    /// Palette index.
    pub tone: usize,
    /// One point per frame.
    pub points: Vec<Point>,
}

/// The scene at one instant.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Frame {
    /// Time (s).
    pub t: f64,
    /// What is drawn, back to front.
    pub shapes: Vec<Shape>,
}

/// An animation: one frame per row of the motion table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Scene {
    /// The view that holds every frame: [x_min, x_max, y_min, y_max] (m).
    pub bounds: [f64; 4],
    /// What stands still behind every frame ([`Activity::backdrop`]), drawn before it.
    pub backdrop: Vec<Shape>,
    /// The frames, in time order.
    pub frames: Vec<Frame>,
    /// Traced paths, one point per frame.
    pub trails: Vec<Trail>,
    /// The playback speed that shows the motion best (1 = real time).
    pub speed: f64,
}

/// One row of a table, read by column name.
#[derive(Debug, Clone, Copy)]
pub struct Row<'a> {
    table: &'a Table<'a>,
    index: usize,
}

impl<'a> Row<'a> {
    /// Row `index` of `table`.
    pub fn new(table: &'a Table, index: usize) -> Self {
        Self { table, index }
    }

    /// The value of column `name` in this row.
    ///
    /// Panics if there is no such column: scene code names its columns statically, and
    /// the tests draw every activity's scene.
    pub fn get(&self, name: &str) -> f64 {
        match self.table.column(name) {
            Some(c) => c.values[self.index],
            None => panic!("scene reads column {name}, which is not in the motion table"),
        }
    }
}

/// The animation of one run: a frame per row of its motion table. For motion at real
/// speed, run with `Numerics::samples` set so the rows are equally spaced in time.
pub fn animate(activity: &dyn Activity, p: &Params, outcome: &Outcome) -> Scene {
    let motion = outcome.motion();
    let mut backdrop = activity.backdrop(p);
    let mut frames: Vec<Frame> = (0..motion.rows())
        .map(|i| {
            let row = Row::new(motion, i);
            Frame {
                t: row.get("t"),
                shapes: activity.scene(p, row),
            }
        })
        .collect();
    let trails: Vec<Trail> = activity
        .trails()
        .iter()
        .map(|spec| Trail {
            label: spec.label.to_string(),
            tone: spec.tone,
            points: (0..motion.rows())
                .map(|i| {
                    let row = Row::new(motion, i);
                    [row.get(spec.x), row.get(spec.y)]
                })
                .collect(),
        })
        .collect();
    let bounds = bounds_of(&backdrop, &frames, &trails);
    // The ground runs across the whole view, however far the motion goes.
    let frame_shapes = frames.iter_mut().flat_map(|f| f.shapes.iter_mut());
    for shape in backdrop.iter_mut().chain(frame_shapes) {
        if let Shape::Ground { x0, x1, .. } = shape {
            *x0 = x0.min(bounds[0]);
            *x1 = x1.max(bounds[1]);
        }
    }
    Scene {
        bounds,
        backdrop,
        frames,
        trails,
        speed: activity.playback_speed(),
    }
}

/// The smallest box holding every shape and trail, with a 5 % margin.
fn bounds_of(backdrop: &[Shape], frames: &[Frame], trails: &[Trail]) -> [f64; 4] {
    let mut b = [
        f64::INFINITY,
        f64::NEG_INFINITY,
        f64::INFINITY,
        f64::NEG_INFINITY,
    ];
    let mut take = |q: Point| {
        if q[0].is_finite() && q[1].is_finite() {
            b[0] = b[0].min(q[0]);
            b[1] = b[1].max(q[0]);
            b[2] = b[2].min(q[1]);
            b[3] = b[3].max(q[1]);
        }
    };
    for s in backdrop.iter().chain(frames.iter().flat_map(|f| &f.shapes)) {
        s.extent().into_iter().for_each(&mut take);
    }
    for t in trails {
        t.points.iter().copied().for_each(&mut take);
    }
    if !b[0].is_finite() {
        return [-1.0, 1.0, -1.0, 1.0];
    }
    let span = (b[1] - b[0]).max(b[3] - b[2]).max(1e-3);
    let m = 0.05 * span;
    [b[0] - m, b[1] + m, b[2] - m, b[3] + m]
}

/// A circle of radius `r` about `c` as a closed path of `n` points.
pub fn circle(c: Point, r: f64, n: usize) -> Vec<Point> {
    (0..=n)
        .map(|k| {
            let a = std::f64::consts::TAU * k as f64 / n as f64;
            [c[0] + r * a.cos(), c[1] + r * a.sin()]
        })
        .collect()
}
