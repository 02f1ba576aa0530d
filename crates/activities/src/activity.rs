//! What every activity offers: a problem statement, a parameter table, the results it
//! answers, and a run that computes them.

use crate::param::{ParamError, ParamSpec, Params};
use crate::view::{PlotSpec, Row, Series, Shape, TrailSpec};
use dynlab_core::{Method, Options, Solution, SolveError, Stats};

/// One answer an activity gives.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ResultSpec<'a> {
    /// The key in `--json` output (the public contract of ACTIVITIES.md).
    pub key: &'a str,
    /// SI unit ("" for pure numbers).
    pub unit: &'a str,
    /// One line of meaning.
    pub meaning: &'a str,
}

/// A result's value.
#[derive(Debug, Clone, PartialEq)]
pub enum ResultValue {
    /// A number in SI units.
    Number(f64),
    /// Several numbers (one per ball, say).
    List(Vec<f64>),
    /// The event never happened in this run (`null` in JSON).
    Missing,
}

impl From<f64> for ResultValue {
    fn from(v: f64) -> Self {
        ResultValue::Number(v)
    }
}

impl From<Option<f64>> for ResultValue {
    fn from(v: Option<f64>) -> Self {
        v.map_or(ResultValue::Missing, ResultValue::Number)
    }
}

impl From<Vec<f64>> for ResultValue {
    fn from(v: Vec<f64>) -> Self {
        ResultValue::List(v)
    }
}

/// A column of a table: a name, an SI unit, values.
#[derive(Debug, Clone, PartialEq)]
pub struct Column<'a> {
    /// Header without unit (`t`, `R`, `theta`).
    pub name: &'a str,
    /// SI unit ("" for pure numbers).
    pub unit: &'a str,
    /// The values.
    pub values: Vec<f64>,
}

/// A table of numbers: an activity's time series, or its per-body table.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Table<'a> {
    /// The columns, all of one length.
    pub columns: Vec<Column<'a>>,
}

impl<'a> Table<'a> {
    /// A table with these column headers (name, unit) and no rows.
    pub fn with_columns(headers: &[(&'a str, &'a str)]) -> Self {
        Self {
            columns: headers
                .iter()
                .map(|&(name, unit)| Column {
                    name,
                    unit,
                    values: Vec::new(),
                })
                .collect(),
        }
    }

    /// Appends a row; `row` has one value per column.
    pub fn push(&mut self, row: &[f64]) {
        debug_assert_eq!(row.len(), self.columns.len());
        for (c, v) in self.columns.iter_mut().zip(row) {
            c.values.push(*v);
        }
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.values.len())
    }

    /// The column named `name`.
    pub fn column(&self, name: &str) -> Option<&Column<'a>> {
        self.columns.iter().find(|c| c.name == name)
    }
}

/// How to integrate: the method and its step or tolerances.
#[derive(Debug, Clone, PartialEq)]
pub struct Numerics {
    /// The method.
    pub method: Method,
    /// Fixed step (required by fixed-step methods).
    pub dt: Option<f64>,
    /// Relative tolerance (adaptive methods).
    pub rtol: f64,
    /// Absolute tolerance (adaptive methods).
    pub atol: f64,
    /// Time series on this many equally spaced times (from the dense output) instead of
    /// at the step points; animations need it.
    pub samples: Option<usize>,
    /// The most steps a run may take (None: the core's default, 10⁶). The web server sets
    /// a stricter budget than the command line.
    pub max_steps: Option<usize>,
    /// The most wall time each solve of a run may take, in seconds (None: no limit). The
    /// web server's budget is stricter than the command line's.
    pub max_seconds: Option<f64>,
}

impl Default for Numerics {
    /// DOP853 at rtol = atol = 1e-12: every result printed to 6 significant digits is
    /// right to the last digit, at a cost of a millisecond or so per run.
    fn default() -> Self {
        Self {
            method: Method::Dop853,
            dt: None,
            rtol: 1e-12,
            atol: 1e-12,
            samples: None,
            max_steps: None,
            max_seconds: None,
        }
    }
}

impl Numerics {
    /// The solver options these numerics mean.
    pub fn options(&self) -> Options {
        let defaults = Options::default();
        Options {
            method: self.method,
            dt: self.dt,
            max_steps: self.max_steps.unwrap_or(defaults.max_steps),
            // The budget starts when the options are made, at the start of the solve.
            deadline: self
                .max_seconds
                .filter(|s| s.is_finite() && *s > 0.0)
                .map(|s| {
                    (
                        std::time::Instant::now() + std::time::Duration::from_secs_f64(s),
                        s,
                    )
                }),
            ..defaults
        }
        .with_tol(self.rtol, self.atol)
    }

    /// True when results are taken at step points (the spreadsheet way).
    pub fn is_fixed_step(&self) -> bool {
        self.options().is_fixed_step()
    }

    /// Checks `samples`: at least 2 points.
    pub fn check(&self) -> Result<(), ParamError> {
        match self.samples {
            Some(n) if n < 2 => Err(ParamError::new(
                "samples",
                format!("needs at least 2 points, got {n}"),
            )),
            _ => Ok(()),
        }
    }

    /// The times of a time series over [t0, t1] computed without an integrator: the
    /// `samples` grid, or `default_n` points.
    pub fn grid(&self, t0: f64, t1: f64, default_n: usize) -> Vec<f64> {
        let n = self.samples.unwrap_or(default_n).max(2);
        (0..n)
            .map(|k| {
                if k == n - 1 {
                    t1
                } else {
                    t0 + (t1 - t0) * k as f64 / (n - 1) as f64
                }
            })
            .collect()
    }
}

/// Calls `f(t, y)` at every point of a run's time series: the step points, or the
/// `samples` grid from the dense output.
pub fn for_each_point(
    sol: &Solution,
    samples: Option<usize>,
    mut f: impl FnMut(f64, &[f64]),
) -> Result<(), SolveError> {
    match samples {
        None => sol.steps().for_each(|(t, y)| f(t, y)),
        Some(n) => {
            let (ts, ys) = sol.sample(n)?;
            for (t, y) in ts.iter().zip(&ys) {
                f(*t, y);
            }
        }
    }
    Ok(())
}

/// Why a run failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ActivityError {
    /// A parameter was refused.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The integration failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
}

impl ActivityError {
    /// The field at fault, when there is one.
    pub fn field(&self) -> Option<&str> {
        match self {
            ActivityError::Param(p) => Some(&p.field),
            ActivityError::Solve(SolveError::InvalidOption { field, .. }) => Some(field),
            ActivityError::Solve(_) => None,
        }
    }
}

/// What a run produces.
#[derive(Debug, Clone)]
///
/// Its names (result keys, column headers) are its activity's: it borrows them for `'a`.
pub struct Outcome<'a> {
    /// One value per [`ResultSpec`], in the same order.
    pub results: Vec<(&'a str, ResultValue)>,
    /// Integration counters (None for the activities that integrate nothing).
    pub stats: Option<Stats>,
    /// The time series at the step points (or the activity's table).
    pub table: Table<'a>,
    /// The time series of the motion when `table` is not one (the stacked balls' drop and
    /// rebound, the ballistic pendulum's swing); `None` when `table` is the motion.
    pub motion: Option<Table<'a>>,
    /// The integration behind the motion, with its dense output (None for the activities
    /// that integrate nothing): what method comparisons measure errors on.
    pub solution: Option<Solution>,
}

impl<'a> Outcome<'a> {
    /// The time series of the motion: what plots over time and animations read.
    pub fn motion(&self) -> &Table<'a> {
        self.motion.as_ref().unwrap_or(&self.table)
    }

    /// The value of result `key`.
    pub fn get(&self, key: &str) -> Option<&ResultValue> {
        self.results.iter().find(|(k, _)| *k == key).map(|(_, v)| v)
    }

    /// Refuses an outcome with a result that is not finite or a table value that is
    /// infinite, naming the first: at extreme parameters a closed-form activity or a
    /// model's outputs overflow or divide 0 by 0, and `inf` or `NaN` shown as a result
    /// reads as an answer. A NaN in a table is left alone: it is the tables' mark of a
    /// missing value (a blank cell in the workbook).
    pub fn finite(&self, a: &dyn Activity) -> Result<(), String> {
        let extreme = "the parameters are beyond what floating point can compute here (an overflow or 0/0): try less extreme values";
        for (key, value) in &self.results {
            let bad = match value {
                ResultValue::Number(v) => Some(*v).filter(|v| !v.is_finite()),
                ResultValue::List(vs) => vs.iter().copied().find(|v| !v.is_finite()),
                ResultValue::Missing => None,
            };
            if let Some(v) = bad {
                let unit = a
                    .results()
                    .iter()
                    .find(|r| r.key == *key)
                    .map_or("", |r| r.unit);
                return Err(format!(
                    "{}: the result {key} comes out {v} {unit}; {extreme}",
                    a.id()
                ));
            }
        }
        for table in std::iter::once(&self.table).chain(&self.motion) {
            for c in &table.columns {
                if let Some(i) = c.values.iter().position(|v| v.is_infinite()) {
                    return Err(format!(
                        "{}: the table column {} comes out {} {} in row {}; {extreme}",
                        a.id(),
                        c.name,
                        c.values[i],
                        c.unit,
                        i + 1
                    ));
                }
            }
        }
        Ok(())
    }

    /// The number of result `key` (None when missing or not a number).
    pub fn number(&self, key: &str) -> Option<f64> {
        match self.get(key) {
            Some(ResultValue::Number(v)) => Some(*v),
            _ => None,
        }
    }
}

/// An activity of the course.
pub trait Activity: Sync {
    /// The id users type (`elastic-pendulum`).
    fn id(&self) -> &str;
    /// A title.
    fn title(&self) -> &str;
    /// One line.
    fn summary(&self) -> &str;
    /// The problem in a few lines: model, coordinates, equations.
    fn statement(&self) -> &str;
    /// The parameter table.
    fn params(&self) -> &[ParamSpec<'_>];
    /// The results it answers.
    fn results(&self) -> &[ResultSpec<'_>];
    /// Checks that involve several parameters (after each was checked on its own).
    fn check(&self, _p: &Params) -> Result<(), ParamError> {
        Ok(())
    }
    /// Computes every result.
    fn run(&self, p: &Params, numerics: &Numerics) -> Result<Outcome<'_>, ActivityError>;

    /// The default parameters.
    fn defaults(&self) -> Params<'_> {
        Params::defaults(self.params())
    }

    /// The plots it offers (ACTIVITIES.md's list), the first being the main one.
    fn plots(&self) -> &[PlotSpec<'_>];
    /// Reference curves drawn over plot `plot_id` (an analytic limit, a steady state).
    fn reference_series(&self, _plot_id: &str, _p: &Params, _outcome: &Outcome) -> Vec<Series> {
        Vec::new()
    }
    /// The apparatus at the instant of one row of the motion table, back to front.
    fn scene(&self, p: &Params, row: Row) -> Vec<Shape>;
    /// What stands still behind the apparatus (a reference orbit): computed once per
    /// animation and kept once in its [`Scene`](crate::view::Scene), which draws it
    /// behind every frame.
    fn backdrop(&self, _p: &Params) -> Vec<Shape> {
        Vec::new()
    }
    /// The points whose paths the animation traces.
    fn trails(&self) -> &[TrailSpec<'_>] {
        &[]
    }
    /// The playback speed that shows the motion best (1 = real time).
    fn playback_speed(&self) -> f64 {
        1.0
    }
}

/// Which way θ turns the position (R cos θ, ±R sin θ) of a polar-coordinate model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PolarSense {
    /// θ counter-clockwise from x: the point is at (R cos θ, R sin θ).
    CounterClockwise,
    /// θ measured below the x axis: the point is at (R cos θ, −R sin θ).
    BelowX,
}

/// The time series of a polar model with state `[R, θ, Ṙ, θ̇]` at the step points:
/// t, R, θ, Ṙ, θ̇, x, y and the speed sqrt(Ṙ² + (R θ̇)²); at the step points, or on the
/// `samples` grid.
pub fn polar_table(
    sol: &Solution,
    sense: PolarSense,
    samples: Option<usize>,
) -> Result<Table<'static>, SolveError> {
    let mut table = Table::with_columns(&[
        ("t", "s"),
        ("R", "m"),
        ("theta", "rad"),
        ("Rdot", "m/s"),
        ("thetadot", "rad/s"),
        ("x", "m"),
        ("y", "m"),
        ("speed", "m/s"),
    ]);
    let sign = match sense {
        PolarSense::CounterClockwise => 1.0,
        PolarSense::BelowX => -1.0,
    };
    for_each_point(sol, samples, |t, y| {
        let (x, yy) = (y[0] * y[1].cos(), sign * y[0] * y[1].sin());
        let speed = y[2].hypot(y[0] * y[3]);
        table.push(&[t, y[0], y[1], y[2], y[3], x, yy, speed]);
    })?;
    Ok(table)
}

/// Largest value of `q(t, y)` over a run, and when.
///
/// Fixed-step runs take it over the step points, the numbers a spreadsheet gives.
/// Adaptive runs also consider every recorded hit of the event `peak_event`, whose function
/// must be dq/dt falling through zero: those are the local maxima, located on the dense
/// interpolant, so the maximum is exact to the accuracy of the integration.
pub fn maximum(sol: &Solution, peak_event: usize, q: impl Fn(f64, &[f64]) -> f64) -> (f64, f64) {
    let mut best = (f64::NAN, f64::NEG_INFINITY);
    let mut consider = |t: f64, y: &[f64]| {
        let v = q(t, y);
        if v > best.1 {
            best = (t, v);
        }
    };
    for (t, y) in sol.steps() {
        consider(t, y);
    }
    if !sol.fixed_step {
        for e in sol.events_of(peak_event) {
            consider(e.t, &e.y);
        }
    }
    best
}
