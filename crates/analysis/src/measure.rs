//! The experiments' analyses: g from a long pendulum, e from drop tests.
//!
//! ## Pendulum (paper §3.3)
//! Each trial gives a length L and a period T — measured directly, or as N swings in a
//! total time — with their uncertainties and the release amplitude θ0. Per trial, g comes
//! from the pendulum-g activity itself (the exact period at amplitude θ0, and
//! σ_g = g √((σ_L/L)² + (2σ_T/T)²)), so the experiment and the activity agree by
//! construction. Over several lengths, the small-angle-equivalent period
//! T0 = T π / (2 K(sin(θ0/2))) satisfies T0² = (4π²/g) L + c: the slope of a straight-line
//! fit gives g = 4π²/slope with σ_g = g σ_slope / slope, and the intercept c absorbs a
//! constant error in where L was measured from.
//!
//! ## Drop tests (paper §3.4.1)
//! A ball dropped from h_drop rebounds to h_rebound: e = √(h_rebound / h_drop). Repeated
//! drops of one ball give its mean e and the standard error of that mean; a single drop
//! with a height uncertainty σ_h gives σ_e = (e/2) √((σ_h/h_r)² + (σ_h/h_d)²).

use crate::AnalysisError;
use crate::fit::{Model, fit};
use crate::table::Table;
use dynlab_activities::pendulum_g::elliptic_k;
use dynlab_activities::units::Dimension;
use dynlab_activities::{Numerics, find};
use std::f64::consts::PI;

/// One pendulum trial, SI units.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Trial {
    /// Length (m).
    pub l: f64,
    /// Its uncertainty (m).
    pub sigma_l: f64,
    /// Period (s).
    pub t: f64,
    /// Its uncertainty (s).
    pub sigma_t: f64,
    /// Release amplitude from the vertical (rad).
    pub theta0: f64,
}

/// g from one trial.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrialG {
    /// The trial.
    pub trial: Trial,
    /// 4π² L / T², ignoring the amplitude (m/s²).
    pub g_small: f64,
    /// The g whose exact period at θ0 is T (m/s²).
    pub g_corrected: f64,
    /// Its standard error (m/s²).
    pub sigma_g: f64,
}

/// g from the T0² against L regression.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Regression {
    /// Slope of T0² against L (s²/m).
    pub slope: f64,
    /// Its standard error.
    pub sigma_slope: f64,
    /// Intercept (s²).
    pub intercept: f64,
    /// Its standard error.
    pub sigma_intercept: f64,
    /// 4π² / slope (m/s²).
    pub g: f64,
    /// Its standard error (m/s²).
    pub sigma_g: f64,
}

/// The pendulum analysis.
#[derive(Debug, Clone, PartialEq)]
pub struct PendulumAnalysis {
    /// Per trial.
    pub trials: Vec<TrialG>,
    /// The inverse-variance weighted mean of the trials' g (None when no trial has an
    /// uncertainty), with its standard error.
    pub weighted_mean: Option<(f64, f64)>,
    /// The regression, with three or more distinct lengths.
    pub regression: Option<Regression>,
}

/// Reads trials from a table: `L` (length) and either `T` (period) or `N` (swings) with
/// `total` (time); optional `sigma_L`, `sigma_T` (or `sigma_total`) and `theta0`.
pub fn trials_from(table: &Table) -> Result<Vec<Trial>, AnalysisError> {
    let n = table.rows();
    let l = table.require("L", Dimension::LENGTH, "pendulum length")?;
    let zeros = || vec![0.0; n];
    let sigma_l = table
        .quantity("sigma_L", Dimension::LENGTH)?
        .unwrap_or_else(zeros);
    let theta0 = table
        .quantity("theta0", Dimension::ANGLE)?
        .unwrap_or_else(zeros);
    let (t, sigma_t) = match table.quantity("T", Dimension::TIME)? {
        Some(t) => (
            t,
            table
                .quantity("sigma_T", Dimension::TIME)?
                .unwrap_or_else(zeros),
        ),
        None => {
            let swings = table.require(
                "N",
                Dimension::DIMENSIONLESS,
                "number of swings timed (with 'total')",
            )?;
            let total = table.require("total", Dimension::TIME, "the time of N swings")?;
            let sigma_total = table
                .quantity("sigma_total", Dimension::TIME)?
                .unwrap_or_else(zeros);
            if let Some(i) = swings.iter().position(|&s| s < 1.0 || s.fract() != 0.0) {
                return Err(AnalysisError::new(
                    "N",
                    format!(
                        "row {}: the number of swings must be a whole number ≥ 1",
                        i + 1
                    ),
                ));
            }
            (
                total.iter().zip(&swings).map(|(t, s)| t / s).collect(),
                sigma_total
                    .iter()
                    .zip(&swings)
                    .map(|(t, s)| t / s)
                    .collect(),
            )
        }
    };
    (0..n)
        .map(|i| {
            let trial = Trial {
                l: l[i],
                sigma_l: sigma_l[i],
                t: t[i],
                sigma_t: sigma_t[i],
                theta0: theta0[i],
            };
            let row =
                |field: &str, m: &str| AnalysisError::new(field, format!("row {}: {m}", i + 1));
            if trial.l <= 0.0 {
                return Err(row("L", "the length must be positive"));
            }
            if trial.t <= 0.0 {
                return Err(row("T", "the period must be positive"));
            }
            if trial.sigma_l < 0.0 || trial.sigma_t < 0.0 {
                return Err(row("sigma", "uncertainties cannot be negative"));
            }
            if trial.theta0.abs() >= PI {
                return Err(row("theta0", "the amplitude must be below 180°"));
            }
            Ok(trial)
        })
        .collect()
}

/// The amplitude a trial without one is analysed at (rad): the small-angle limit.
const SMALL_ANGLE: f64 = 1e-6;

/// g per trial (through the pendulum-g activity) and from the regression.
pub fn pendulum(trials: &[Trial]) -> Result<PendulumAnalysis, AnalysisError> {
    if trials.is_empty() {
        return Err(AnalysisError::new("data", "no trials"));
    }
    let activity = find("pendulum-g").expect("pendulum-g is an activity");
    let per_trial = trials
        .iter()
        .enumerate()
        .map(|(i, tr)| {
            let fail = |e: String| AnalysisError::new("data", format!("trial {}: {e}", i + 1));
            let mut p = activity.defaults();
            p.set_number("L", tr.l).map_err(|e| fail(e.to_string()))?;
            // No amplitude given (or zero): the small-angle limit. The activity needs a
            // swing to time, so it is run at an amplitude whose correction (θ0²/16 ≈
            // 6e-14) is below the digits shown.
            let amplitude = if tr.theta0 == 0.0 {
                SMALL_ANGLE
            } else {
                tr.theta0.abs()
            };
            p.set_number("theta0", amplitude)
                .map_err(|e| fail(e.to_string()))?;
            p.set_number("T_measured", tr.t)
                .map_err(|e| fail(e.to_string()))?;
            p.set_number("sigma_T", tr.sigma_t)
                .map_err(|e| fail(e.to_string()))?;
            p.set_number("sigma_L", tr.sigma_l)
                .map_err(|e| fail(e.to_string()))?;
            activity.check(&p).map_err(|e| fail(e.to_string()))?;
            let o = activity
                .run(&p, &Numerics::default())
                .map_err(|e| fail(e.to_string()))?;
            let number = |k: &str| o.number(k).unwrap_or(f64::NAN);
            // A period so short that g overflows, or so long that it underflows to 0, is
            // not a measurement: refuse it rather than report an infinite or zero g.
            let usable = |g: f64| g.is_finite() && g > 0.0;
            if !(usable(number("g_corrected")) && usable(number("g_small"))) {
                return Err(AnalysisError::new(
                    "T",
                    format!(
                        "trial {}: T = {:e} s with L = {} m gives no finite positive g; check the period (or N and total)",
                        i + 1,
                        tr.t,
                        tr.l
                    ),
                ));
            }
            let sigma_g = o.number("sigma_g").unwrap_or(0.0);
            if !sigma_g.is_finite() {
                return Err(AnalysisError::new(
                    "sigma",
                    format!(
                        "trial {}: σ_L = {:e} m and σ_T = {:e} s give σ_g = {sigma_g} m/s²: check the uncertainties",
                        i + 1,
                        tr.sigma_l,
                        tr.sigma_t
                    ),
                ));
            }
            Ok(TrialG {
                trial: *tr,
                g_small: number("g_small"),
                g_corrected: number("g_corrected"),
                sigma_g,
            })
        })
        .collect::<Result<Vec<_>, AnalysisError>>()?;

    // Weights 1/σ² relative to the smallest σ, (σ_min/σ)² in (0, 1]: 1/σ² itself overflows
    // for σ below 1e-154 and underflows to 0 above 1e154, and the mean became 0/0.
    let sigma_min = per_trial
        .iter()
        .map(|t| t.sigma_g)
        .fold(f64::INFINITY, f64::min);
    let weighted_mean = (sigma_min > 0.0 && sigma_min.is_finite()).then(|| {
        let w: Vec<f64> = per_trial
            .iter()
            .map(|t| (sigma_min / t.sigma_g).powi(2))
            .collect();
        let total: f64 = w.iter().sum();
        let mean = per_trial
            .iter()
            .zip(&w)
            .map(|(t, w)| t.g_corrected * w)
            .sum::<f64>()
            / total;
        (mean, sigma_min / total.sqrt())
    });
    if let Some((g, s)) = weighted_mean
        && !(g.is_finite() && s.is_finite())
    {
        return Err(AnalysisError::new(
            "sigma",
            format!(
                "the weighted mean of the trials' g comes out {g} ± {s} m/s²: check the uncertainties"
            ),
        ));
    }

    let mut lengths: Vec<f64> = trials.iter().map(|t| t.l).collect();
    lengths.sort_by(f64::total_cmp);
    lengths.dedup();
    let regression = if lengths.len() >= 3 {
        let x: Vec<f64> = trials.iter().map(|t| t.l).collect();
        // The small-angle-equivalent period, T0 = T π / (2 K(sin(θ0/2))).
        let y: Vec<f64> = trials
            .iter()
            .map(|t| (t.t * PI / (2.0 * elliptic_k((t.theta0.abs() / 2.0).sin()))).powi(2))
            .collect();
        let f = fit(Model::Line, &x, &y)?;
        let (b, sb) = (f.params[1].value, f.params[1].sigma);
        let g = 4.0 * PI * PI / b;
        let sigma_g = g * sb / b;
        // A slope of 0 (periods so short that T0² underflows) or one that overflows gives
        // no g; the per-trial values are then no measurement either.
        if !(g.is_finite() && g > 0.0 && sigma_g.is_finite()) {
            return Err(AnalysisError::new(
                "T",
                format!(
                    "the T0² against L line has slope {b:e} ± {sb:e} s²/m, which gives g = 4π²/slope = {g:e} ± {sigma_g:e} m/s²: check the periods (or N and total)"
                ),
            ));
        }
        Some(Regression {
            slope: b,
            sigma_slope: sb,
            intercept: f.params[0].value,
            sigma_intercept: f.params[0].sigma,
            g,
            sigma_g,
        })
    } else {
        None
    };
    Ok(PendulumAnalysis {
        trials: per_trial,
        weighted_mean,
        regression,
    })
}

/// One ball's restitution.
#[derive(Debug, Clone, PartialEq)]
pub struct BallE {
    /// The ball's name as in the table (or its row number).
    pub ball: String,
    /// e of each drop.
    pub drops: Vec<f64>,
    /// The mean e.
    pub e: f64,
    /// Its standard error (None for a single drop without a height uncertainty).
    pub sigma: Option<f64>,
}

/// e per ball from a table: `h_drop`, `h_rebound` (lengths), optional `ball` (a name or
/// number; rows of one ball are repeated drops) and `sigma_h` (length).
pub fn restitution(table: &Table) -> Result<Vec<BallE>, AnalysisError> {
    let hd = table.require("h_drop", Dimension::LENGTH, "drop height")?;
    let hr = table.require("h_rebound", Dimension::LENGTH, "rebound height")?;
    let sigma_h = table.quantity("sigma_h", Dimension::LENGTH)?;
    let names: Vec<String> = match table.column("ball") {
        Some(c) => c.cells.clone(),
        None => (1..=hd.len()).map(|i| i.to_string()).collect(),
    };
    let mut balls: Vec<(String, Vec<(f64, f64)>)> = Vec::new();
    for i in 0..hd.len() {
        if hd[i] <= 0.0 {
            return Err(AnalysisError::new(
                "h_drop",
                format!("row {}: must be positive", i + 1),
            ));
        }
        if hr[i] < 0.0 || hr[i] > hd[i] {
            return Err(AnalysisError::new(
                "h_rebound",
                format!(
                    "row {}: must be from 0 to the drop height ({} m), got {} m",
                    i + 1,
                    hd[i],
                    hr[i]
                ),
            ));
        }
        let e = (hr[i] / hd[i]).sqrt();
        // σ_e = (e/2) √((σ/h_r)² + (σ/h_d)²), from e² = h_r / h_d; written as
        // σ √(1 + (h_r/h_d)²) / (2 √h_r √h_d), which stays finite for a tiny h_r (σ/h_r
        // alone overflows below h_r ≈ 1e-308 σ).
        let s = sigma_h.as_ref().map_or(0.0, |s| {
            if hr[i] > 0.0 {
                s[i] * (1.0 + (hr[i] / hd[i]).powi(2)).sqrt() / (2.0 * hr[i].sqrt() * hd[i].sqrt())
            } else {
                0.0
            }
        });
        if !s.is_finite() || s < 0.0 {
            return Err(AnalysisError::new(
                "sigma_h",
                format!(
                    "row {}: σ_h = {} m with h_drop = {} m and h_rebound = {} m gives an uncertainty of e that is {s}",
                    i + 1,
                    sigma_h.as_ref().map_or(0.0, |v| v[i]),
                    hd[i],
                    hr[i]
                ),
            ));
        }
        match balls.iter_mut().find(|(n, _)| *n == names[i]) {
            Some((_, v)) => v.push((e, s)),
            None => balls.push((names[i].clone(), vec![(e, s)])),
        }
    }
    Ok(balls
        .into_iter()
        .map(|(ball, drops)| {
            let n = drops.len() as f64;
            let e = drops.iter().map(|d| d.0).sum::<f64>() / n;
            let sigma = if drops.len() >= 2 {
                let var = drops.iter().map(|d| (d.0 - e).powi(2)).sum::<f64>() / (n - 1.0);
                Some((var / n).sqrt())
            } else if drops[0].1 > 0.0 {
                Some(drops[0].1)
            } else {
                None
            };
            BallE {
                ball,
                drops: drops.iter().map(|d| d.0).collect(),
                e,
                sigma,
            }
        })
        .collect())
}
