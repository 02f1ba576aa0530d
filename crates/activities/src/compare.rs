//! Comparing integration methods on an activity: the numerical-methods lesson of the
//! paper's §3.1, where students ran Euler and Heun side by side in a spreadsheet.
//!
//! Each method runs at each fixed step `dt` (adaptive pairs such as dopri5 run their
//! higher-order formula at the fixed step, so every method's order shows). Every result
//! is compared with a reference run far tighter than any of them (DOP853 at
//! rtol = atol = 1e-13), and so is the state at the run's last step point, from the
//! reference's dense output: that *global error* falls as dt^p, and the slope of
//! log(error) against log(dt) is the method's observed order p.
//!
//! ```
//! use dynlab_activities::{compare, find};
//! use dynlab_core::Method;
//! let a = find("pendulum-g").unwrap();
//! let plan = compare::Plan::new(vec![Method::Heun], vec![1e-2, 5e-3]);
//! let c = compare::compare(a, &a.defaults(), &plan).unwrap();
//! assert!((c.slopes[0].1.unwrap() - 2.0).abs() < 0.2);
//! ```

use crate::activity::{Activity, ActivityError, Numerics, Outcome, ResultValue};
use crate::param::{ParamError, Params};
use crate::view::{Plot, Series, Style, axis_label};
use dynlab_core::{Method, Solution, Status};
use std::time::{Duration, Instant};

/// What to compare.
#[derive(Debug, Clone, PartialEq)]
pub struct Plan {
    /// The methods, each run at every step.
    pub methods: Vec<Method>,
    /// The fixed steps (s).
    pub dts: Vec<f64>,
    /// The reference run's numerics.
    pub reference: Numerics,
    /// Least wall time spent timing each run (the solve is repeated until it is reached).
    pub min_timing: Duration,
}

impl Plan {
    /// These methods at these steps against DOP853 at rtol = atol = 1e-13.
    pub fn new(methods: Vec<Method>, dts: Vec<f64>) -> Self {
        Self {
            methods,
            dts,
            reference: Numerics {
                method: Method::Dop853,
                rtol: 1e-13,
                atol: 1e-13,
                ..Numerics::default()
            },
            min_timing: Duration::from_millis(20),
        }
    }

    fn check(&self) -> Result<(), ParamError> {
        if self.methods.is_empty() {
            return Err(ParamError::new("methods", "name at least one method"));
        }
        if self.dts.is_empty() {
            return Err(ParamError::new(
                "dt",
                "give at least one step, e.g. 1e-2,1e-3",
            ));
        }
        if let Some(dt) = self.dts.iter().find(|dt| !(dt.is_finite() && **dt > 0.0)) {
            return Err(ParamError::new(
                "dt",
                format!("every step must be a positive number of seconds, got {dt}"),
            ));
        }
        Ok(())
    }
}

/// One result of one run beside the reference.
#[derive(Debug, Clone, PartialEq)]
pub struct ResultError {
    /// The result key.
    pub key: String,
    /// Its SI unit.
    pub unit: String,
    /// The run's value (None when the run has none, e.g. an event it missed).
    pub value: Option<f64>,
    /// |value − reference| (None when either is missing).
    pub error: Option<f64>,
}

/// One method at one step.
#[derive(Debug, Clone, PartialEq)]
pub struct Run {
    /// The method.
    pub method: Method,
    /// The step (s).
    pub dt: f64,
    /// What it measured, or why the run failed (Euler at a large step can blow up: the
    /// lesson, not a defect).
    pub measured: Result<Measured, String>,
}

impl Run {
    /// The global error, when the run succeeded.
    pub fn state_error(&self) -> Option<f64> {
        self.measured.as_ref().ok().map(|m| m.state_error)
    }
}

/// What one successful run measured.
#[derive(Debug, Clone, PartialEq)]
pub struct Measured {
    /// Right-hand-side evaluations.
    pub nfev: usize,
    /// Wall time per solve, results included (s).
    pub time_per_solve: f64,
    /// Global error at the last step point: the largest component error, relative where a
    /// component exceeds 1 in SI units.
    pub state_error: f64,
    /// The time of that step point (s).
    pub t_error: f64,
    /// Every numeric result with its error.
    pub results: Vec<ResultError>,
    /// Largest |E(t) − E(0)| / |E(0)| over the run, when the activity tabulates a total
    /// energy `E` (its system conserves energy).
    pub energy_drift: Option<f64>,
}

/// The comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// The reference's results.
    pub reference: Vec<(String, ResultValue)>,
    /// Every method at every step, methods in the order given.
    pub runs: Vec<Run>,
    /// The reference's own global error, estimated as a tenth of its difference from a
    /// run at ten times its tolerances.
    pub reference_error: f64,
    /// Observed order of each method: the least-squares slope of log(state error)
    /// against log(dt) over the steps whose error lies between 10× the reference's error
    /// and 1e-1 (None with fewer than two such steps).
    pub slopes: Vec<(Method, Option<f64>)>,
    /// Error against dt (log–log) and, when the activity tabulates E, the energy drift.
    pub plots: Vec<Plot>,
}

/// Errors above this are outside the asymptotic range: left out of the slope fit.
const FIT_CEILING: f64 = 1e-1;

/// Runs every method at every step and compares it with the reference.
pub fn compare(
    activity: &dyn Activity,
    params: &Params,
    plan: &Plan,
) -> Result<Comparison, ActivityError> {
    plan.check()?;
    activity.check(params)?;
    let reference = activity.run(params, &plan.reference)?;
    let Some(ref_sol) = &reference.solution else {
        return Err(ParamError::new(
            "activity",
            format!(
                "{} integrates no equation of motion (its answers are closed-form), so there \
                 are no methods to compare",
                activity.id()
            ),
        )
        .into());
    };

    // The reference's accuracy: errors below 10× it are partly the reference's own.
    let looser = Numerics {
        rtol: 10.0 * plan.reference.rtol,
        atol: 10.0 * plan.reference.atol,
        ..plan.reference.clone()
    };
    let check_run = activity.run(params, &looser)?;
    let check_sol = check_run
        .solution
        .as_ref()
        .expect("an integrating activity");
    let reference_error = global_error(check_sol, ref_sol)?.1 / 10.0;
    let fit_floor = (10.0 * reference_error).max(1e-14);

    let mut runs = Vec::new();
    let mut drift_series = Vec::new();
    for &method in &plan.methods {
        for (k, &dt) in plan.dts.iter().enumerate() {
            let numerics = Numerics {
                method,
                dt: Some(dt),
                ..plan.reference.clone()
            };
            let run = timed(plan.min_timing, || activity.run(params, &numerics));
            let measured = match run {
                Err(e) => Err(e.to_string()),
                Ok((outcome, time_per_solve)) => {
                    let sol = outcome.solution.as_ref().expect("an integrating activity");
                    let (t_error, state_error) = global_error(sol, ref_sol)?;
                    let energy = energy_drift(&outcome, sol);
                    if k == 0
                        && let Some((_, (t, drift))) = &energy
                    {
                        drift_series.push(Series {
                            label: format!("{} (dt = {dt} s)", method.name()),
                            x: t.clone(),
                            y: drift.clone(),
                            style: Style::Line,
                        });
                    }
                    Ok(Measured {
                        nfev: sol.stats.n_rhs,
                        time_per_solve,
                        state_error,
                        t_error,
                        results: result_errors(activity, &outcome, &reference),
                        energy_drift: energy.map(|e| e.0),
                    })
                }
            };
            runs.push(Run {
                method,
                dt,
                measured,
            });
        }
    }

    let slopes: Vec<(Method, Option<f64>)> = plan
        .methods
        .iter()
        .map(|&m| {
            let points: Vec<(f64, f64)> = runs
                .iter()
                .filter(|r| r.method == m)
                .filter_map(|r| Some((r.dt, r.state_error()?)))
                .filter(|&(_, e)| e > fit_floor && e < FIT_CEILING)
                .map(|(dt, e)| (dt.ln(), e.ln()))
                .collect();
            (m, slope(&points))
        })
        .collect();

    let mut plots = vec![error_plot(&runs, &slopes)];
    if !drift_series.is_empty() {
        plots.push(Plot {
            id: "energy_drift".to_string(),
            title: "Energy drift |E(t) − E(0)| / |E(0)| at the largest step".into(),
            x_label: axis_label("t", "s"),
            y_label: "relative energy drift".into(),
            equal_aspect: false,
            x_log: false,
            y_log: true,
            series: drift_series,
            heatmap: None,
        });
    }
    Ok(Comparison {
        reference: reference
            .results
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect(),
        reference_error,
        runs,
        slopes,
        plots,
    })
}

/// Runs `f` once, then repeats it until `min` has passed, and returns the last value and
/// the mean time per call.
fn timed<T, E>(min: Duration, mut f: impl FnMut() -> Result<T, E>) -> Result<(T, f64), E> {
    let start = Instant::now();
    let mut value = f()?;
    let mut calls = 1u32;
    while start.elapsed() < min && calls < 1000 {
        value = f()?;
        calls += 1;
    }
    Ok((value, start.elapsed().as_secs_f64() / f64::from(calls)))
}

/// The error of `sol` at its last step point against the reference's dense output. A run
/// stopped by an event ends at an interpolated point, not a step: the step before it is
/// used.
fn global_error(sol: &Solution, reference: &Solution) -> Result<(f64, f64), ActivityError> {
    let last = match sol.status {
        Status::Stopped(_) if sol.len() > 1 => sol.len() - 2,
        _ => sol.len() - 1,
    };
    let t = sol.times()[last];
    // The reference may stop a little earlier than a coarse run (its event is located
    // precisely); step back until the reference covers the time.
    let mut i = last;
    while i > 0 && sol.times()[i] > reference.t_end() {
        i -= 1;
    }
    let t = if i == last { t } else { sol.times()[i] };
    let exact = reference.at(t)?;
    let err = sol
        .state(i)
        .iter()
        .zip(&exact)
        .map(|(y, e)| (y - e).abs() / e.abs().max(1.0))
        .fold(0.0, f64::max);
    // A run that blew up has a non-finite error; the solver reports that as a failure
    // before it gets here, so this is a finite number.
    Ok((t, err))
}

/// The run's results beside the reference's.
fn result_errors(activity: &dyn Activity, run: &Outcome, reference: &Outcome) -> Vec<ResultError> {
    activity
        .results()
        .iter()
        .filter_map(|spec| {
            let r = match reference.get(spec.key)? {
                ResultValue::Number(v) => Some(*v),
                ResultValue::Missing => None,
                ResultValue::List(_) => return None,
            };
            let value = run.number(spec.key);
            Some(ResultError {
                key: spec.key.to_string(),
                unit: spec.unit.to_string(),
                value,
                error: value.zip(r).map(|(v, r)| (v - r).abs()),
            })
        })
        .collect()
}

/// Largest relative energy drift, and the drift against time (NaN where it is exactly
/// zero, which a log axis cannot show).
type Drift = (f64, (Vec<f64>, Vec<f64>));

/// The drift over the method's own steps: a fixed-step run stopped by an event ends at a
/// point interpolated linearly between two steps, whose energy error is the
/// interpolation's (order dt²), not the method's.
fn energy_drift(outcome: &Outcome, sol: &Solution) -> Option<Drift> {
    let table = outcome.motion();
    let (t, e) = (table.column("t")?, table.column("E")?);
    let e0 = *e.values.first()?;
    if e0 == 0.0 {
        return None;
    }
    let own_steps = match sol.status {
        Status::Stopped(_) if sol.fixed_step => e.values.len().saturating_sub(1),
        _ => e.values.len(),
    };
    let drift: Vec<f64> = e.values[..own_steps]
        .iter()
        .map(|v| ((v - e0) / e0).abs())
        .collect();
    let t = t.values[..own_steps].to_vec();
    let max = drift.iter().copied().fold(0.0, f64::max);
    let shown = drift
        .iter()
        .map(|&d| if d > 0.0 { d } else { f64::NAN })
        .collect();
    Some((max, (t, shown)))
}

/// Least-squares slope of y against x.
fn slope(points: &[(f64, f64)]) -> Option<f64> {
    if points.len() < 2 {
        return None;
    }
    let n = points.len() as f64;
    let (mx, my) = points
        .iter()
        .fold((0.0, 0.0), |(a, b), (x, y)| (a + x / n, b + y / n));
    let (sxy, sxx) = points.iter().fold((0.0, 0.0), |(a, b), (x, y)| {
        (a + (x - mx) * (y - my), b + (x - mx) * (x - mx))
    });
    (sxx > 0.0).then(|| sxy / sxx)
}

fn error_plot(runs: &[Run], slopes: &[(Method, Option<f64>)]) -> Plot {
    let series = slopes
        .iter()
        .map(|&(m, p)| {
            let (x, y) = runs
                .iter()
                .filter(|r| r.method == m)
                .filter_map(|r| Some((r.dt, r.state_error()?)))
                .unzip();
            Series {
                label: match p {
                    Some(p) => format!("{} (slope {p:.2}, order {})", m.name(), m.order()),
                    None => format!("{} (order {})", m.name(), m.order()),
                },
                x,
                y,
                style: Style::Points,
            }
        })
        .collect();
    Plot {
        id: "error_dt".to_string(),
        title: "Global error against step size (slope = observed order)".into(),
        x_label: axis_label("dt", "s"),
        y_label: "global error at the last step".into(),
        equal_aspect: false,
        x_log: true,
        y_log: true,
        series,
        heatmap: None,
    }
}
