//! Fitting an activity to measured motion: which g, L, c or k makes the activity's
//! model move the way the measurements do?
//!
//! The residuals are the measured values minus the activity's motion-table column at
//! the measured times. The activity runs with DOP853 at rtol = atol = 1e-11 and its time
//! series sampled finely (at least 4000 points, or 8 per measurement), read between
//! samples by linear interpolation: both errors are far below any measurement's. The
//! estimated parameters are found by Levenberg–Marquardt with a central-difference
//! Jacobian, and their standard errors come from s² (JᵀJ)⁻¹ as for the curve fits.
//!
//! ```
//! use dynlab_activities::{find, Numerics};
//! use dynlab_analysis::model_fit::fit_activity;
//! let a = find("pendulum-g").unwrap();
//! // "Measurements": the pendulum with g = 9.6 m/s², read at 50 instants.
//! let mut truth = a.defaults();
//! truth.set_number("g", 9.6).unwrap();
//! let o = a.run(&truth, &Numerics { samples: Some(50), ..Numerics::default() }).unwrap();
//! // The first 8 s (pendulum-g runs for two periods, 9.0 s at the starting g).
//! let m = o.motion();
//! let n = m.column("t").unwrap().values.iter().filter(|&&t| t <= 8.0).count();
//! let t = &m.column("t").unwrap().values[..n];
//! let theta = &m.column("theta").unwrap().values[..n];
//! let f = fit_activity(a, &a.defaults(), &["g"], "theta", t, theta).unwrap();
//! assert!((f.params[0].value - 9.6).abs() < 1e-6);
//! ```

use crate::AnalysisError;
use crate::fit::Param;
use dynlab_activities::{Activity, Numerics, Params};
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn};
use std::cell::RefCell;

/// The estimated parameters of an activity.
#[derive(Debug, Clone, PartialEq)]
pub struct ActivityFit {
    /// The estimates with their standard errors (SI units).
    pub params: Vec<Param>,
    /// measured − model at every point.
    pub residuals: Vec<f64>,
    /// The residual standard deviation.
    pub s: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// Runs of the activity the fit made.
    pub runs: usize,
}

struct Problem<'a> {
    activity: &'a dyn Activity,
    base: &'a Params<'a>,
    names: &'a [&'a str],
    column: &'a str,
    t: &'a [f64],
    y: &'a [f64],
    p: DVector<f64>,
    runs: RefCell<usize>,
    max_steps: Option<usize>,
    /// Why the last evaluation failed, for the error message.
    failure: RefCell<Option<String>>,
}

impl Problem<'_> {
    /// The model's column at the measured times, for parameters p.
    fn model(&self, p: &[f64]) -> Result<Vec<f64>, String> {
        *self.runs.borrow_mut() += 1;
        let mut params = self.base.clone();
        for (name, v) in self.names.iter().zip(p) {
            params.set_number(name, *v).map_err(|e| e.to_string())?;
        }
        self.activity.check(&params).map_err(|e| e.to_string())?;
        let numerics = Numerics {
            rtol: 1e-11,
            atol: 1e-11,
            samples: Some((8 * self.t.len()).max(4000)),
            max_steps: self.max_steps,
            ..Numerics::default()
        };
        let outcome = self
            .activity
            .run(&params, &numerics)
            .map_err(|e| e.to_string())?;
        let motion = outcome.motion();
        let (Some(tm), Some(ym)) = (motion.column("t"), motion.column(self.column)) else {
            return Err(format!("the motion table has no column '{}'", self.column));
        };
        interpolate(&tm.values, &ym.values, self.t)
    }

    fn residuals_at(&self, p: &[f64]) -> Option<DVector<f64>> {
        match self.model(p) {
            Ok(m) => Some(DVector::from_iterator(
                self.t.len(),
                m.iter().zip(self.y).map(|(m, y)| m - y),
            )),
            Err(why) => {
                *self.failure.borrow_mut() = Some(why);
                None
            }
        }
    }
}

/// Linear interpolation of (tm, ym) at the times `t`, which must lie inside tm's span.
fn interpolate(tm: &[f64], ym: &[f64], t: &[f64]) -> Result<Vec<f64>, String> {
    let (t0, t1) = (tm[0], tm[tm.len() - 1]);
    t.iter()
        .map(|&ti| {
            if ti < t0 || ti > t1 {
                return Err(format!(
                    "the measurement at t = {ti} s lies outside the model's run [{t0}, {t1}] s \
                     (set t_end)"
                ));
            }
            let k = tm.partition_point(|&x| x <= ti).clamp(1, tm.len() - 1);
            let (a, b) = (tm[k - 1], tm[k]);
            let w = if b > a { (ti - a) / (b - a) } else { 0.0 };
            Ok(ym[k - 1] + w * (ym[k] - ym[k - 1]))
        })
        .collect()
}

impl LeastSquaresProblem<f64, Dyn, Dyn> for Problem<'_> {
    type ResidualStorage = Owned<f64, Dyn>;
    type JacobianStorage = Owned<f64, Dyn, Dyn>;
    type ParameterStorage = Owned<f64, Dyn>;

    fn set_params(&mut self, p: &DVector<f64>) {
        self.p.copy_from(p);
    }

    fn params(&self) -> DVector<f64> {
        self.p.clone()
    }

    fn residuals(&self) -> Option<DVector<f64>> {
        self.residuals_at(self.p.as_slice())
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let p = self.p.as_slice().to_vec();
        let mut j = DMatrix::zeros(self.t.len(), p.len());
        for k in 0..p.len() {
            // Central differences, a step of 1e-5 relative: the model's own error (1e-11)
            // divided by the step stays far below the derivative.
            let h = 1e-5 * p[k].abs().max(1e-3);
            let (mut lo, mut hi) = (p.clone(), p.clone());
            lo[k] -= h;
            hi[k] += h;
            let (rl, rh) = (self.residuals_at(&lo)?, self.residuals_at(&hi)?);
            j.set_column(k, &((rh - rl) / (2.0 * h)));
        }
        Some(j)
    }
}

/// True when the Jacobian's columns are far from dependent (condition number below 1e6).
fn determined(j: &DMatrix<f64>) -> bool {
    let sv = j.clone().svd(false, false).singular_values;
    let largest = sv.iter().copied().fold(0.0, f64::max);
    sv.iter().all(|&v| v > 1e-6 * largest)
}

fn undetermined(names: &[&str]) -> AnalysisError {
    AnalysisError::new(
        "estimate",
        format!(
            "{} change the measured motion in the same way, so these measurements cannot tell \
             them apart: estimate fewer of them and set the others",
            names.join(" and ")
        ),
    )
}

/// Estimates the parameters `names` of `activity` (the others as in `base`) from the
/// measurements `y` of its motion-table column `column` at times `t` (SI units).
pub fn fit_activity(
    activity: &dyn Activity,
    base: &Params,
    names: &[&str],
    column: &str,
    t: &[f64],
    y: &[f64],
) -> Result<ActivityFit, AnalysisError> {
    fit_activity_within(activity, base, names, column, t, y, None)
}

/// [`fit_activity`] with at most `max_steps` steps for each of its runs (None: the
/// core's default): a server's bound on the time and memory of each run (its dense
/// output grows with its steps).
pub fn fit_activity_within(
    activity: &dyn Activity,
    base: &Params,
    names: &[&str],
    column: &str,
    t: &[f64],
    y: &[f64],
    max_steps: Option<usize>,
) -> Result<ActivityFit, AnalysisError> {
    if names.is_empty() {
        return Err(AnalysisError::new(
            "estimate",
            "name at least one parameter to estimate",
        ));
    }
    if t.len().max(y.len()) > crate::fit::MAX_POINTS {
        return Err(AnalysisError::new(
            "data",
            format!(
                "{} measurements; an activity fit takes at most {} (thin the data, e.g. every 10th row)",
                t.len().max(y.len()),
                crate::fit::MAX_POINTS
            ),
        ));
    }
    if t.len() != y.len() || t.len() <= names.len() {
        return Err(AnalysisError::new(
            "data",
            format!(
                "{} parameters need more than {} measurements, got {} times and {} values",
                names.len(),
                names.len(),
                t.len(),
                y.len()
            ),
        ));
    }
    if let Some(i) = t
        .iter()
        .zip(y)
        .position(|(a, b)| !(a.is_finite() && b.is_finite()))
    {
        return Err(AnalysisError::new(
            "data",
            format!("measurement {} is not a finite number", i + 1),
        ));
    }
    if let Some(n) = names
        .iter()
        .enumerate()
        .find_map(|(i, n)| names[..i].contains(n).then_some(n))
    {
        return Err(AnalysisError::new(
            "estimate",
            format!("{n} is named twice: name each parameter once"),
        ));
    }
    let known: Vec<&str> = activity.params().iter().map(|s| s.name).collect();
    let start: Vec<f64> = names
        .iter()
        .map(|n| {
            if !known.contains(n) {
                let hint = dynlab_activities::param::closest(n, &known)
                    .map(|c| format!(" (did you mean {c}?)"))
                    .unwrap_or_default();
                return Err(AnalysisError::new(
                    "estimate",
                    format!("{} has no parameter '{n}'{hint}", activity.id()),
                ));
            }
            base.opt(n).ok_or_else(|| {
                AnalysisError::new(
                    "estimate",
                    format!("{n} has no value to start from: set it"),
                )
            })
        })
        .collect::<Result<_, _>>()?;
    // The runs need the motion only as far as the last measurement: an activity whose
    // time span is longer runs to that measurement instead. Its motion there is the same,
    // the runs are as short as they can be, and the sampled motion the measurements are
    // interpolated on is as fine as it can be (with t_end = 9000 s against two seconds of
    // measurements, the 4000 samples were 2.25 s apart).
    let mut clamped = base.clone();
    let t_last = t.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if activity.params().iter().any(|p| p.name == "t_end")
        && !names.contains(&"t_end")
        && t_last > 0.0
        && base.opt("t_end").is_some_and(|end| end > t_last)
    {
        clamped
            .set_number("t_end", t_last)
            .map_err(|e| AnalysisError::new("t_end", e.message))?;
    }
    let problem = Problem {
        activity,
        base: &clamped,
        names,
        column,
        t,
        y,
        p: DVector::from_vec(start),
        runs: RefCell::new(0),
        max_steps,
        failure: RefCell::new(None),
    };
    // The first evaluation tells a bad column or time range plainly.
    if problem.residuals().is_none() {
        let why = problem.failure.borrow().clone().unwrap_or_default();
        return Err(AnalysisError::new("data", why));
    }
    // Parameters that change the motion the same way (g and L of a pendulum: only g/L
    // matters) leave the problem without a unique answer; say so before the optimiser
    // wanders off along the valley.
    if names.len() > 1 {
        let j = problem
            .jacobian()
            .ok_or_else(|| AnalysisError::new("data", "the model fails next to the start"))?;
        if !determined(&j) {
            return Err(undetermined(names));
        }
    }
    let (solved, report) = LevenbergMarquardt::new().minimize(problem);
    if !report.termination.was_successful() {
        let why = solved.failure.borrow().clone();
        return Err(AnalysisError::new(
            "fit",
            match why {
                Some(w) => format!("stopped: {w}"),
                None => format!("did not converge ({:?})", report.termination),
            },
        ));
    }
    let r = solved
        .residuals()
        .ok_or_else(|| AnalysisError::new("fit", "the model failed at the solution"))?;
    let j = solved
        .jacobian()
        .ok_or_else(|| AnalysisError::new("fit", "the model failed near the solution"))?;
    let dof = t.len() - names.len();
    let s2 = r.norm_squared() / dof as f64;
    let svd = j.svd(false, true);
    let sv = &svd.singular_values;
    let largest = sv.iter().copied().fold(0.0, f64::max);
    if sv.iter().any(|&v| v <= 1e-12 * largest) {
        return Err(undetermined(names));
    }
    let vt = svd.v_t.as_ref().expect("asked for Vᵀ");
    let params = names
        .iter()
        .enumerate()
        .map(|(k, n)| {
            let var: f64 = (0..sv.len()).map(|i| (vt[(i, k)] / sv[i]).powi(2)).sum();
            Param {
                name: n.to_string(),
                value: solved.p[k],
                sigma: (s2 * var).sqrt(),
            }
        })
        .collect();
    let runs = *solved.runs.borrow();
    let fit = ActivityFit {
        params,
        // measured − model, the sign of the curve fits' residuals.
        residuals: r.iter().map(|v| -v).collect(),
        s: s2.sqrt(),
        dof,
        runs,
    };
    let largest = y.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    crate::fit::check_finite(
        &fit.params,
        fit.s,
        &fit.residuals,
        &format!(
            "the measured {column} reach {}: check the column and its unit",
            dynlab_activities::param::fmt_num(largest)
        ),
    )?;
    Ok(fit)
}
