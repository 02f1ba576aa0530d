//! What-if sweeps and optimisation: the paper's §3.2, where students change the launch
//! of the spring-throw apparatus to throw it farthest.
//!
//! A sweep runs an activity over a grid of one or two parameters (every other parameter
//! as given) and collects one result at every point. Points are independent, so they run
//! in parallel on rayon's pool, and each lands in its own slot: the grid is the same
//! whatever the number of threads. An optimisation then starts from the best grid point
//! and refines it with a real optimiser from argmin: Brent's method on the bracket of
//! grid points around it (one parameter), Nelder–Mead from a simplex of one grid step
//! (two parameters).
//!
//! ```
//! use dynlab_activities::{find, Numerics};
//! use dynlab_activities::sweep::{self, Axis, Goal, Plan};
//! let a = find("pendulum-g").unwrap();
//! let axis = Axis::parse(a, "L=1..10:10").unwrap();
//! let plan = Plan { axes: vec![axis], result: "period_exact".into(), numerics: Numerics::default() };
//! let grid = sweep::sweep(a, &a.defaults(), &plan, &|| ()).unwrap();
//! assert_eq!(grid.values.len(), 10);
//! let best = sweep::optimize(a, &a.defaults(), &plan, &grid, Goal::Minimize).unwrap();
//! assert!((best.point[0] - 1.0).abs() < 1e-9); // the shortest pendulum is the fastest
//! ```

use crate::activity::{Activity, ActivityError, Numerics, ResultValue};
use crate::param::{Kind, ParamError, Params, fmt_num};
use crate::view::{Heatmap, Plot, Series, Style, axis_label, display_name};
use argmin::core::{CostFunction, Executor};
use argmin::solver::brent::BrentOpt;
use argmin::solver::neldermead::NelderMead;
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};

/// The most grid points one sweep may have.
pub const MAX_POINTS: usize = 1_000_000;

/// One swept parameter: its name and its grid values in SI units.
#[derive(Debug, Clone, PartialEq)]
pub struct Axis {
    /// The parameter.
    pub name: String,
    /// Its SI unit.
    pub unit: String,
    /// The grid, from FROM to TO in equal steps.
    pub values: Vec<f64>,
}

impl Axis {
    /// Parses `NAME=FROM..TO:N`, with units as typed (`theta0=5deg..60deg:12`).
    pub fn parse(activity: &dyn Activity, text: &str) -> Result<Axis, ParamError> {
        let syntax = || {
            ParamError::new(
                "vary",
                format!("expected NAME=FROM..TO:N, e.g. vy2=10..20:11, got '{text}'"),
            )
        };
        let (name, range) = text.split_once('=').ok_or_else(syntax)?;
        let (range, n) = range.rsplit_once(':').ok_or_else(syntax)?;
        let (from, to) = range.split_once("..").ok_or_else(syntax)?;
        let name = name.trim();
        let spec = activity
            .params()
            .iter()
            .find(|s| s.name == name)
            .ok_or_else(|| {
                let names: Vec<&str> = activity.params().iter().map(|s| s.name).collect();
                let hint = crate::param::closest(name, &names)
                    .map(|c| format!(" (did you mean {c}?)"))
                    .unwrap_or_default();
                ParamError::new(
                    "vary",
                    format!("{} has no parameter '{name}'{hint}", activity.id()),
                )
            })?;
        if !matches!(spec.kind, Kind::Quantity(_) | Kind::Integer) {
            return Err(ParamError::new(
                spec.name,
                "only a single number can be swept, not a list or a choice",
            ));
        }
        let n: usize = n.trim().parse().map_err(|_| {
            ParamError::new(
                "vary",
                format!(
                    "the number of points N must be a whole number, got '{}'",
                    n.trim()
                ),
            )
        })?;
        if !(2..=MAX_POINTS).contains(&n) {
            return Err(ParamError::new(
                "vary",
                format!("the number of points N must be from 2 to {MAX_POINTS}, got {n}"),
            ));
        }
        // Parse each end as the parameter itself would be: units converted, range checked.
        let mut scratch = activity.defaults();
        let mut end = |t: &str| -> Result<f64, ParamError> {
            scratch.set_text(spec.name, t)?;
            Ok(scratch.num(spec.name))
        };
        let (a, b) = (end(from)?, end(to)?);
        let values = (0..n)
            .map(|k| {
                if k == n - 1 {
                    b
                } else {
                    a + (b - a) * k as f64 / (n - 1) as f64
                }
            })
            .collect();
        Ok(Axis {
            name: spec.name.to_string(),
            unit: spec.unit().to_string(),
            values,
        })
    }
}

/// What to sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// One or two axes.
    pub axes: Vec<Axis>,
    /// The result key collected at every point.
    pub result: String,
    /// How each run integrates.
    pub numerics: Numerics,
}

impl Plan {
    fn check(&self, activity: &dyn Activity) -> Result<String, ParamError> {
        if !(1..=2).contains(&self.axes.len()) {
            return Err(ParamError::new(
                "vary",
                format!("sweep one or two parameters, got {}", self.axes.len()),
            ));
        }
        if self.axes.len() == 2 && self.axes[0].name == self.axes[1].name {
            return Err(ParamError::new(
                "vary",
                format!("{} is varied twice", self.axes[0].name),
            ));
        }
        let points: usize = self.axes.iter().map(|a| a.values.len()).product();
        if points > MAX_POINTS {
            return Err(ParamError::new(
                "vary",
                format!("the grid has {points} points; at most {MAX_POINTS} are allowed"),
            ));
        }
        let spec = activity
            .results()
            .iter()
            .find(|r| r.key == self.result)
            .ok_or_else(|| {
                let keys: Vec<&str> = activity.results().iter().map(|r| r.key).collect();
                ParamError::new(
                    "result",
                    format!(
                        "{} has no result '{}'; it has {}",
                        activity.id(),
                        self.result,
                        keys.join(", ")
                    ),
                )
            })?;
        self.numerics.check()?;
        Ok(spec.unit.to_string())
    }
}

/// The swept grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Grid {
    /// The axes, as planned.
    pub axes: Vec<Axis>,
    /// The result key.
    pub result: String,
    /// Its SI unit.
    pub unit: String,
    /// The result at every point, first axis fastest: point (i, j) is at `i + n0 * j`.
    /// None where the result does not exist (an event that never happens) or the run
    /// failed.
    pub values: Vec<Option<f64>>,
    /// Why each failed point failed, by point index.
    pub failures: Vec<(usize, String)>,
}

impl Grid {
    /// The parameter values of point `index`.
    pub fn point(&self, index: usize) -> Vec<f64> {
        let n0 = self.axes[0].values.len();
        let mut p = vec![self.axes[0].values[index % n0]];
        if let Some(a) = self.axes.get(1) {
            p.push(a.values[index / n0]);
        }
        p
    }

    /// The index of the best existing value.
    pub fn best(&self, goal: Goal) -> Option<usize> {
        let mut best: Option<(usize, f64)> = None;
        for (i, v) in self.values.iter().enumerate() {
            if let Some(v) = *v
                && best.is_none_or(|(_, b)| goal.better(v, b))
            {
                best = Some((i, v));
            }
        }
        best.map(|(i, _)| i)
    }
}

/// Which way to optimise.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Goal {
    /// The largest result.
    Maximize,
    /// The smallest result.
    Minimize,
}

impl Goal {
    fn better(self, a: f64, b: f64) -> bool {
        match self {
            Goal::Maximize => a > b,
            Goal::Minimize => a < b,
        }
    }

    /// The cost the optimiser minimises.
    fn cost(self, v: f64) -> f64 {
        match self {
            Goal::Maximize => -v,
            Goal::Minimize => v,
        }
    }
}

/// The result at one point of parameter space: the base parameters with the axes set.
fn evaluate(
    activity: &dyn Activity,
    base: &Params,
    axes: &[Axis],
    point: &[f64],
    result: &str,
    numerics: &Numerics,
) -> Result<Option<f64>, ActivityError> {
    let mut p = base.clone();
    for (axis, &v) in axes.iter().zip(point) {
        p.set_number(&axis.name, v)?;
    }
    activity.check(&p)?;
    let outcome = activity.run(&p, numerics)?;
    Ok(match outcome.get(result) {
        Some(ResultValue::Number(v)) if v.is_finite() => Some(*v),
        _ => None,
    })
}

/// Runs the grid in parallel; `progress` is called once per finished point.
pub fn sweep(
    activity: &dyn Activity,
    base: &Params,
    plan: &Plan,
    progress: &(dyn Fn() + Sync),
) -> Result<Grid, ActivityError> {
    let unit = plan.check(activity)?;
    activity.check(base)?;
    let mut grid = Grid {
        axes: plan.axes.clone(),
        result: plan.result.clone(),
        unit,
        values: Vec::new(),
        failures: Vec::new(),
    };
    let points: usize = plan.axes.iter().map(|a| a.values.len()).product();
    let outcomes: Vec<Result<Option<f64>, String>> = (0..points)
        .into_par_iter()
        .map(|i| {
            let r = evaluate(
                activity,
                base,
                &plan.axes,
                &grid.point(i),
                &plan.result,
                &plan.numerics,
            )
            .map_err(|e| e.to_string());
            progress();
            r
        })
        .collect();
    for (i, o) in outcomes.into_iter().enumerate() {
        match o {
            Ok(v) => grid.values.push(v),
            Err(why) => {
                grid.values.push(None);
                grid.failures.push((i, why));
            }
        }
    }
    Ok(grid)
}

/// The optimum found from the best grid point.
#[derive(Debug, Clone, PartialEq)]
pub struct Optimum {
    /// The parameter values, one per axis (SI).
    pub point: Vec<f64>,
    /// The result there.
    pub value: f64,
    /// The best grid point it started from.
    pub start: Vec<f64>,
    /// The result at the start.
    pub start_value: f64,
    /// Runs the optimiser made.
    pub evaluations: u64,
}

/// The cost argmin minimises: the result, signed by the goal, with points outside the
/// swept box or without a result made worse than any real value.
struct Cost<'a> {
    activity: &'a dyn Activity,
    base: &'a Params<'a>,
    plan: &'a Plan,
    goal: Goal,
    /// Runs made so far.
    runs: &'a AtomicU64,
}

/// Worse than any result: argmin needs a finite number.
const PENALTY: f64 = 1e300;

impl Cost<'_> {
    fn at(&self, point: &[f64]) -> f64 {
        let inside = self.plan.axes.iter().zip(point).all(|(a, &v)| {
            let (lo, hi) = (a.values[0], *a.values.last().unwrap_or(&a.values[0]));
            v >= lo.min(hi) && v <= lo.max(hi)
        });
        if !inside {
            return PENALTY;
        }
        self.runs.fetch_add(1, Ordering::Relaxed);
        match evaluate(
            self.activity,
            self.base,
            &self.plan.axes,
            point,
            &self.plan.result,
            &self.plan.numerics,
        ) {
            Ok(Some(v)) => self.goal.cost(v),
            _ => PENALTY,
        }
    }
}

impl CostFunction for Cost<'_> {
    type Param = Vec<f64>;
    type Output = f64;
    fn cost(&self, p: &Vec<f64>) -> Result<f64, argmin::core::Error> {
        Ok(self.at(p))
    }
}

/// The 1-D form of [`Cost`], for Brent's method.
struct Cost1<'a>(Cost<'a>);

impl CostFunction for Cost1<'_> {
    type Param = f64;
    type Output = f64;
    fn cost(&self, p: &f64) -> Result<f64, argmin::core::Error> {
        Ok(self.0.at(&[*p]))
    }
}

/// Refines the best point of `grid` with argmin.
pub fn optimize(
    activity: &dyn Activity,
    base: &Params,
    plan: &Plan,
    grid: &Grid,
    goal: Goal,
) -> Result<Optimum, ActivityError> {
    plan.check(activity)?;
    let best = grid.best(goal).ok_or_else(|| {
        ParamError::new(
            "result",
            format!("{} exists at no point of the grid", plan.result),
        )
    })?;
    let start = grid.point(best);
    let start_value = grid.values[best].unwrap_or(f64::NAN);
    let runs = AtomicU64::new(0);
    let cost = Cost {
        activity,
        base,
        plan,
        goal,
        runs: &runs,
    };
    let failed =
        |e: argmin::core::Error| ParamError::new("optimize", format!("the optimiser failed: {e}"));
    let point: Vec<f64> = if plan.axes.len() == 1 {
        // Brent's method on the bracket of grid points around the best one.
        let v = &plan.axes[0].values;
        let i = best;
        let (a, b) = (v[i.saturating_sub(1)], v[(i + 1).min(v.len() - 1)]);
        let solver = BrentOpt::new(a.min(b), a.max(b)).set_tolerance(1e-10, 1e-12);
        let res = Executor::new(Cost1(cost), solver)
            .configure(|s| s.param(start[0]).max_iters(200))
            .run()
            .map_err(failed)?;
        vec![res.state.best_param.unwrap_or(start[0])]
    } else {
        // Nelder–Mead from the best point and one grid step along each axis (towards the
        // inside of the box).
        let step = |k: usize| {
            let v = &plan.axes[k].values;
            let h = v[1] - v[0];
            let inside = v[0].min(v[v.len() - 1])..=v[0].max(v[v.len() - 1]);
            if inside.contains(&(start[k] + h)) {
                h
            } else {
                -h
            }
        };
        let mut simplex = vec![start.clone()];
        for k in 0..2 {
            let mut p = start.clone();
            p[k] += step(k);
            simplex.push(p);
        }
        let solver = NelderMead::new(simplex)
            .with_sd_tolerance(1e-12)
            .map_err(failed)?;
        let res = Executor::new(cost, solver)
            .configure(|s| s.max_iters(400))
            .run()
            .map_err(failed)?;
        res.state.best_param.unwrap_or_else(|| start.clone())
    };
    let evaluations = runs.into_inner();
    // The value at the optimum, run once more so it is a real result, not a cost.
    let value = evaluate(
        activity,
        base,
        &plan.axes,
        &point,
        &plan.result,
        &plan.numerics,
    )?
    .unwrap_or(start_value);
    // The optimiser never returns worse than where it started.
    let (point, value) = if goal.better(start_value, value) {
        (start.clone(), start_value)
    } else {
        (point, value)
    };
    Ok(Optimum {
        point,
        value,
        start,
        start_value,
        evaluations,
    })
}

/// The sweep as a plot: the result against the parameter (one axis), or a heat map over
/// the two parameters; the optimum, when given, as a marker.
pub fn plot(grid: &Grid, optimum: Option<&Optimum>) -> Plot {
    let result_label = axis_label(display_name(&grid.result), &grid.unit);
    let axis0 = &grid.axes[0];
    let x_label = axis_label(display_name(&axis0.name), &axis0.unit);
    let mark = |label: String, x: f64, y: f64| Series {
        label,
        x: vec![x],
        y: vec![y],
        style: Style::Points,
    };
    if grid.axes.len() == 1 {
        let mut series = vec![Series {
            label: display_name(&grid.result).to_string(),
            x: axis0.values.clone(),
            y: grid.values.iter().map(|v| v.unwrap_or(f64::NAN)).collect(),
            style: Style::Line,
        }];
        if let Some(o) = optimum {
            series.push(mark(
                format!(
                    "optimum {} = {} {}",
                    axis0.name,
                    fmt_num(o.point[0]),
                    axis0.unit
                ),
                o.point[0],
                o.value,
            ));
        }
        return Plot {
            id: "sweep".to_string(),
            title: format!("{} against {}", grid.result, axis0.name),
            x_label,
            y_label: result_label,
            equal_aspect: false,
            x_log: false,
            y_log: false,
            series,
            heatmap: None,
        };
    }
    let axis1 = &grid.axes[1];
    let n0 = axis0.values.len();
    // Cells must increase along both axes; a sweep typed from high to low is flipped.
    let mut x = axis0.values.clone();
    let mut y = axis1.values.clone();
    let mut z: Vec<Vec<f64>> = (0..y.len())
        .map(|j| {
            (0..n0)
                .map(|i| grid.values[i + n0 * j].unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    if x.len() > 1 && x[0] > x[x.len() - 1] {
        x.reverse();
        z.iter_mut().for_each(|row| row.reverse());
    }
    if y.len() > 1 && y[0] > y[y.len() - 1] {
        y.reverse();
        z.reverse();
    }
    let series = optimum
        .map(|o| {
            vec![mark(
                format!(
                    "optimum {} = {} {}, {} = {} {}",
                    axis0.name,
                    fmt_num(o.point[0]),
                    axis0.unit,
                    axis1.name,
                    fmt_num(o.point[1]),
                    axis1.unit
                ),
                o.point[0],
                o.point[1],
            )]
        })
        .unwrap_or_default();
    Plot {
        id: "sweep".to_string(),
        title: format!("{} over {} and {}", grid.result, axis0.name, axis1.name),
        x_label,
        y_label: axis_label(display_name(&axis1.name), &axis1.unit),
        equal_aspect: false,
        x_log: false,
        y_log: false,
        series,
        heatmap: Some(Heatmap {
            x,
            y,
            z,
            z_label: result_label,
        }),
    }
}
