//! Least-squares fits with parameter standard errors.
//!
//! Linear models (a line, a polynomial) are solved through the singular value
//! decomposition of the design matrix A; nonlinear ones (a sinusoid, a damped sinusoid)
//! by Levenberg–Marquardt (the `levenberg-marquardt` crate) from a starting point found
//! by scanning the frequency, for which the model is linear in its other parameters.
//!
//! In both cases the covariance of the parameters is s² (JᵀJ)⁻¹, with J the Jacobian at
//! the solution (A itself for linear models) and s² = Σ r² / (n − p) the residual
//! variance: the standard errors assume independent errors of one common size, which is
//! what the scatter of the residuals measures (Bevington & Robinson, *Data Reduction and
//! Error Analysis*, ch. 7–8).

use crate::AnalysisError;
use dynlab_activities::param::fmt_num;
use levenberg_marquardt::{LeastSquaresProblem, LevenbergMarquardt};
use nalgebra::storage::Owned;
use nalgebra::{DMatrix, DVector, Dyn, Matrix3, Vector3};
use std::f64::consts::PI;

/// A model to fit, y = f(x).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Model {
    /// y = a + b x.
    Line,
    /// y = c0 + c1 x + … + cN x^N.
    Poly(usize),
    /// y = A sin(ω x + φ) + C.
    Sine,
    /// y = A e^(−γ x) sin(ω x + φ) + C.
    DampedSine,
}

impl std::str::FromStr for Model {
    type Err = AnalysisError;
    fn from_str(s: &str) -> Result<Self, Self::Err> {
        let t = s.trim().to_ascii_lowercase();
        match t.as_str() {
            "line" => return Ok(Model::Line),
            "sine" | "sinusoid" => return Ok(Model::Sine),
            "damped-sine" | "damped_sine" | "damped" => return Ok(Model::DampedSine),
            _ => {}
        }
        if let Some(n) = t.strip_prefix("poly").map(|n| n.trim_start_matches(':'))
            && let Ok(n) = n.parse::<usize>()
            && (1..=9).contains(&n)
        {
            return Ok(Model::Poly(n));
        }
        Err(AnalysisError::new(
            "model",
            format!("unknown model '{s}': use line, poly2 … poly9, sine or damped-sine"),
        ))
    }
}

impl Model {
    /// The unit of each parameter, in order, for y in `yu` against x in `xu` (an empty
    /// unit: none): `Poly(2)` of m against s is m, m/s, m/s^2.
    ///
    /// ```
    /// use dynlab_analysis::fit::Model;
    /// assert_eq!(Model::Poly(2).param_units("s", "m"), ["m", "m/s", "m/s^2"]);
    /// assert_eq!(Model::Sine.param_units("s", "rad")[1], "rad/s");
    /// ```
    pub fn param_units(self, xu: &str, yu: &str) -> Vec<String> {
        let per = |k: usize| match k {
            0 => yu.to_string(),
            _ if xu.is_empty() => yu.to_string(),
            1 => format!("{yu}/{xu}"),
            k => format!("{yu}/{xu}^{k}"),
        };
        let inv = if xu.is_empty() {
            String::new()
        } else {
            format!("1/{xu}")
        };
        let rad_per = if xu.is_empty() {
            "rad".to_string()
        } else {
            format!("rad/{xu}")
        };
        match self {
            Model::Line => vec![per(0), per(1)],
            Model::Poly(n) => (0..=n).map(per).collect(),
            Model::Sine => vec![yu.into(), rad_per, "rad".into(), yu.into()],
            Model::DampedSine => vec![yu.into(), inv, rad_per, "rad".into(), yu.into()],
        }
    }

    /// The formula, for people.
    pub fn formula(&self) -> String {
        match self {
            Model::Line => "y = a + b x".into(),
            Model::Poly(n) => {
                let terms: Vec<String> = (0..=*n)
                    .map(|k| match k {
                        0 => "c0".to_string(),
                        1 => "c1 x".to_string(),
                        k => format!("c{k} x^{k}"),
                    })
                    .collect();
                format!("y = {}", terms.join(" + "))
            }
            Model::Sine => "y = A sin(ω x + φ) + C".into(),
            Model::DampedSine => "y = A exp(−γ x) sin(ω x + φ) + C".into(),
        }
    }

    /// The parameter names, in order.
    pub fn names(&self) -> Vec<String> {
        match self {
            Model::Line => vec!["a".into(), "b".into()],
            Model::Poly(n) => (0..=*n).map(|k| format!("c{k}")).collect(),
            Model::Sine => ["A", "omega", "phi", "C"].map(String::from).to_vec(),
            Model::DampedSine => ["A", "gamma", "omega", "phi", "C"]
                .map(String::from)
                .to_vec(),
        }
    }

    /// The model's value at x for parameters p.
    pub fn eval(&self, p: &[f64], x: f64) -> f64 {
        match self {
            Model::Line => p[0] + p[1] * x,
            Model::Poly(_) => p.iter().rev().fold(0.0, |acc, c| acc * x + c),
            Model::Sine => p[0] * (p[1] * x + p[2]).sin() + p[3],
            Model::DampedSine => p[0] * (-p[1] * x).exp() * (p[2] * x + p[3]).sin() + p[4],
        }
    }

    /// ∂f/∂p at x, into `row`.
    fn gradient(&self, p: &[f64], x: f64, row: &mut [f64]) {
        match self {
            Model::Line => row.copy_from_slice(&[1.0, x]),
            Model::Poly(_) => {
                let mut xk = 1.0;
                for r in row.iter_mut() {
                    *r = xk;
                    xk *= x;
                }
            }
            Model::Sine => {
                let (s, c) = (p[1] * x + p[2]).sin_cos();
                row.copy_from_slice(&[s, p[0] * x * c, p[0] * c, 1.0]);
            }
            Model::DampedSine => {
                let e = (-p[1] * x).exp();
                let (s, c) = (p[2] * x + p[3]).sin_cos();
                row.copy_from_slice(&[
                    e * s,
                    -p[0] * x * e * s,
                    p[0] * e * x * c,
                    p[0] * e * c,
                    1.0,
                ]);
            }
        }
    }

    fn len(&self) -> usize {
        match self {
            Model::Line => 2,
            Model::Poly(n) => n + 1,
            Model::Sine => 4,
            Model::DampedSine => 5,
        }
    }
}

/// A fitted parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Param {
    /// Its name (`b`, `omega`).
    pub name: String,
    /// The best value.
    pub value: f64,
    /// Its standard error.
    pub sigma: f64,
}

/// The result of a fit.
#[derive(Debug, Clone, PartialEq)]
pub struct Fit {
    /// The model.
    pub model: Model,
    /// The parameters with their standard errors.
    pub params: Vec<Param>,
    /// y − f(x) at every point.
    pub residuals: Vec<f64>,
    /// The residual standard deviation s = √(Σ r² / (n − p)).
    pub s: f64,
    /// Degrees of freedom, n − p.
    pub dof: usize,
}

impl Fit {
    /// The value of parameter `name`.
    pub fn value(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.name == name).map(|p| p.value)
    }

    /// The standard error of parameter `name`.
    pub fn sigma(&self, name: &str) -> Option<f64> {
        self.params.iter().find(|p| p.name == name).map(|p| p.sigma)
    }

    /// The fitted curve at x.
    pub fn predict(&self, x: f64) -> f64 {
        let p: Vec<f64> = self.params.iter().map(|p| p.value).collect();
        self.model.eval(&p, x)
    }
}

/// The most points one fit takes: 100 000, a minute of a 1 kHz data logger or nearly an
/// hour of video at 30 frames/s. The budget is the sinusoids' frequency scan, 1500 trial
/// frequencies each costing a pass over the points: about 20 s for this many on one core
/// (a line or a polynomial takes a tenth of a second).
pub const MAX_POINTS: usize = 100_000;

fn check_data(model: Model, x: &[f64], y: &[f64]) -> Result<(), AnalysisError> {
    if x.len().max(y.len()) > MAX_POINTS {
        return Err(AnalysisError::new(
            "data",
            format!(
                "{} points; a fit takes at most {MAX_POINTS} (thin the data, e.g. every 10th row)",
                x.len().max(y.len())
            ),
        ));
    }
    if x.len() != y.len() {
        return Err(AnalysisError::new(
            "data",
            format!("x has {} values but y has {}", x.len(), y.len()),
        ));
    }
    let p = model.len();
    if x.len() <= p {
        return Err(AnalysisError::new(
            "data",
            format!(
                "{} has {p} parameters: it needs at least {} points to estimate their errors, got {}",
                model.formula(),
                p + 1,
                x.len()
            ),
        ));
    }
    if let Some(i) = x
        .iter()
        .zip(y)
        .position(|(a, b)| !(a.is_finite() && b.is_finite()))
    {
        return Err(AnalysisError::new(
            "data",
            format!("point {} is not a finite number", i + 1),
        ));
    }
    Ok(())
}

/// Fits `model` to the points (x, y) by least squares.
pub fn fit(model: Model, x: &[f64], y: &[f64]) -> Result<Fit, AnalysisError> {
    check_data(model, x, y)?;
    let p = match model {
        Model::Line | Model::Poly(_) => linear(model, x, y)?,
        Model::Sine => {
            let start = sine_start(x, y)?;
            nonlinear(model, x, y, start)?
        }
        Model::DampedSine => {
            let start = damped_start(x, y)?;
            nonlinear(model, x, y, start)?
        }
    };
    let f = finish(model, x, y, normalise(model, p))?;
    let largest = |v: &[f64]| v.iter().fold(0.0_f64, |m, a| m.max(a.abs()));
    check_finite(
        &f.params,
        f.s,
        &f.residuals,
        &format!(
            "|x| reaches {} and |y| {}: rescale the data (a larger unit) before fitting",
            fmt_num(largest(x)),
            fmt_num(largest(y))
        ),
    )?;
    Ok(f)
}

/// Refuses a fit that would report a number that is not finite: a parameter, its standard
/// error, the residual standard deviation s or a residual. Each is finite for finite data
/// in exact arithmetic, but the sums of squares overflow once the residuals pass about
/// 1e154, and an answer of `s = inf` or `σ = NaN` is not one. `hint` says what to do.
pub(crate) fn check_finite(
    params: &[Param],
    s: f64,
    residuals: &[f64],
    hint: &str,
) -> Result<(), AnalysisError> {
    let overflow = |what: String, v: f64| {
        AnalysisError::new(
            "data",
            format!("the fit overflows: {what} comes out {v} ({hint})"),
        )
    };
    if let Some(p) = params.iter().find(|p| !p.value.is_finite()) {
        return Err(overflow(format!("the parameter {}", p.name), p.value));
    }
    if !s.is_finite() {
        return Err(overflow("the residual standard deviation s".into(), s));
    }
    if let Some(p) = params.iter().find(|p| !p.sigma.is_finite()) {
        return Err(overflow(
            format!("the standard error of {}", p.name),
            p.sigma,
        ));
    }
    if let Some(i) = residuals.iter().position(|r| !r.is_finite()) {
        return Err(overflow(
            format!("the residual at point {}", i + 1),
            residuals[i],
        ));
    }
    Ok(())
}

/// Linear least squares through the SVD of the design matrix.
fn linear(model: Model, x: &[f64], y: &[f64]) -> Result<Vec<f64>, AnalysisError> {
    let a = jacobian(model, &vec![0.0; model.len()], x);
    let svd = svd_of(a, true)?;
    let beta = svd
        .solve(&DVector::from_column_slice(y), 1e-12)
        .map_err(|e| AnalysisError::new("data", e.to_string()))?;
    Ok(beta.iter().copied().collect())
}

/// The SVD of `m`, or a refusal when it has non-finite entries (an overflowing
/// exponential at extreme x) or does not converge: nalgebra's plain `svd` iterates for
/// ever on such a matrix.
fn svd_of(
    m: DMatrix<f64>,
    compute_u: bool,
) -> Result<nalgebra::linalg::SVD<f64, Dyn, Dyn>, AnalysisError> {
    let refused = || {
        AnalysisError::new(
            "data",
            "the model cannot be evaluated at these points (the numbers are too large or too small for it)",
        )
    };
    if m.iter().any(|v| !v.is_finite()) {
        return Err(refused());
    }
    m.try_svd(compute_u, true, f64::EPSILON, 10_000)
        .ok_or_else(refused)
}

fn jacobian(model: Model, p: &[f64], x: &[f64]) -> DMatrix<f64> {
    let mut j = DMatrix::zeros(x.len(), model.len());
    let mut row = vec![0.0; model.len()];
    for (i, &xi) in x.iter().enumerate() {
        model.gradient(p, xi, &mut row);
        for (k, v) in row.iter().enumerate() {
            j[(i, k)] = *v;
        }
    }
    j
}

/// Residuals, s and the covariance s² (JᵀJ)⁻¹ at the solution.
fn finish(model: Model, x: &[f64], y: &[f64], p: Vec<f64>) -> Result<Fit, AnalysisError> {
    let residuals: Vec<f64> = x
        .iter()
        .zip(y)
        .map(|(&xi, &yi)| yi - model.eval(&p, xi))
        .collect();
    let dof = x.len() - model.len();
    let s2 = residuals.iter().map(|r| r * r).sum::<f64>() / dof as f64;
    let j = jacobian(model, &p, x);
    let svd = svd_of(j, false)?;
    let sv = &svd.singular_values;
    let largest = sv.iter().copied().fold(0.0, f64::max);
    if sv.iter().any(|&v| v <= 1e-12 * largest) {
        // x far from 0 beside its spread (clock times since 1970, 1.7e9 s, over a few
        // seconds) makes 1, x, x², … nearly parallel: the cure is an offset.
        let (lo, hi) = x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let why = if hi > lo && lo.abs().max(hi.abs()) > 1e3 * (hi - lo) {
            format!(
                "x spans only {} from {}, far from 0 beside its spread: subtract an offset from x",
                fmt_num(hi - lo),
                fmt_num(lo)
            )
        } else {
            "too few distinct x, or a sinusoid with no full swing".to_string()
        };
        return Err(AnalysisError::new(
            "data",
            format!(
                "the x values do not determine every parameter of {} ({why})",
                model.formula()
            ),
        ));
    }
    let vt = svd.v_t.as_ref().expect("asked for Vᵀ");
    // (JᵀJ)⁻¹ = V Σ⁻² Vᵀ.
    let names = model.names();
    let params = (0..model.len())
        .map(|k| {
            let var: f64 = (0..sv.len()).map(|i| (vt[(i, k)] / sv[i]).powi(2)).sum();
            Param {
                name: names[k].clone(),
                value: p[k],
                sigma: (s2 * var).sqrt(),
            }
        })
        .collect();
    Ok(Fit {
        model,
        params,
        residuals,
        s: s2.sqrt(),
        dof,
    })
}

/// A positive amplitude and a phase in (−π, π].
fn normalise(model: Model, mut p: Vec<f64>) -> Vec<f64> {
    let (amp, phase) = match model {
        Model::Sine => (0, 2),
        Model::DampedSine => (0, 3),
        _ => return p,
    };
    if p[amp] < 0.0 {
        p[amp] = -p[amp];
        p[phase] += PI;
    }
    p[phase] = (p[phase] + PI).rem_euclid(2.0 * PI) - PI;
    if p[phase] == -PI {
        p[phase] = PI;
    }
    p
}

/// For a fixed ω (and decay γ), e^(−γx)(a sin ωx + b cos ωx) + C is linear in (a, b, C):
/// its least-squares residual picks the frequency to start from.
fn linear_at(x: &[f64], y: &[f64], omega: f64, gamma: f64) -> Option<(f64, [f64; 3])> {
    // The 3×3 normal equations: the scan runs this thousands of times, and the fit proper
    // (by Levenberg–Marquardt, from here) is what must be accurate.
    let mut ata = Matrix3::zeros();
    let mut aty = Vector3::zeros();
    for (&xi, &yi) in x.iter().zip(y) {
        let e = (-gamma * xi).exp();
        let (s, c) = (omega * xi).sin_cos();
        let row = Vector3::new(e * s, e * c, 1.0);
        ata += row * row.transpose();
        aty += row * yi;
    }
    let beta = ata.cholesky()?.solve(&aty);
    let rss: f64 = x
        .iter()
        .zip(y)
        .map(|(&xi, &yi)| {
            let e = (-gamma * xi).exp();
            let (s, c) = (omega * xi).sin_cos();
            (yi - e * (beta[0] * s + beta[1] * c) - beta[2]).powi(2)
        })
        .sum();
    rss.is_finite()
        .then_some((rss, [beta[0], beta[1], beta[2]]))
}

/// The frequencies worth trying: from one cycle over the data to the Nyquist limit of
/// the median spacing, log-spaced.
fn omega_scan(x: &[f64]) -> Result<Vec<f64>, AnalysisError> {
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = hi - lo;
    let mut sorted = x.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mut gaps: Vec<f64> = sorted
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|d| *d > 0.0)
        .collect();
    gaps.sort_by(f64::total_cmp);
    if span <= 0.0 || gaps.is_empty() {
        return Err(AnalysisError::new("data", "the x values are all equal"));
    }
    let dx = gaps[gaps.len() / 2];
    let (w0, w1) = (PI / span, PI / dx);
    let n = 1500;
    Ok((0..n)
        .map(|k| w0 * (w1 / w0).powf(k as f64 / (n - 1) as f64))
        .collect())
}

/// [A, ω, φ, C] from the best frequency of the scan.
fn sine_start(x: &[f64], y: &[f64]) -> Result<Vec<f64>, AnalysisError> {
    let (omega, beta) = omega_scan(x)?
        .into_iter()
        .filter_map(|w| linear_at(x, y, w, 0.0).map(|(rss, b)| (rss, w, b)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, w, b)| (w, b))
        .ok_or_else(|| AnalysisError::new("data", "no frequency fits these points"))?;
    // a sin + b cos = A sin(ωx + φ) with A cos φ = a, A sin φ = b.
    Ok(vec![
        beta[0].hypot(beta[1]),
        omega,
        beta[1].atan2(beta[0]),
        beta[2],
    ])
}

/// [A, γ, ω, φ, C]: the sinusoid's frequency, then the decay rate scanned at it.
fn damped_start(x: &[f64], y: &[f64]) -> Result<Vec<f64>, AnalysisError> {
    let sine = sine_start(x, y)?;
    let omega = sine[1];
    let (lo, hi) = x
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let span = hi - lo;
    let (gamma, beta) = (0..400)
        .map(|k| 10.0 / span * k as f64 / 399.0)
        .filter_map(|g| linear_at(x, y, omega, g).map(|(rss, b)| (rss, g, b)))
        .min_by(|a, b| a.0.total_cmp(&b.0))
        .map(|(_, g, b)| (g, b))
        .ok_or_else(|| AnalysisError::new("data", "no decay rate fits these points"))?;
    Ok(vec![
        beta[0].hypot(beta[1]),
        gamma,
        omega,
        beta[1].atan2(beta[0]),
        beta[2],
    ])
}

/// The problem handed to Levenberg–Marquardt.
struct Problem<'a> {
    model: Model,
    x: &'a [f64],
    y: &'a [f64],
    p: DVector<f64>,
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
        let p = self.p.as_slice();
        let r = DVector::from_iterator(
            self.x.len(),
            self.x
                .iter()
                .zip(self.y)
                .map(|(&xi, &yi)| self.model.eval(p, xi) - yi),
        );
        r.iter().all(|v| v.is_finite()).then_some(r)
    }

    fn jacobian(&self) -> Option<DMatrix<f64>> {
        let j = jacobian(self.model, self.p.as_slice(), self.x);
        j.iter().all(|v| v.is_finite()).then_some(j)
    }
}

fn nonlinear(
    model: Model,
    x: &[f64],
    y: &[f64],
    start: Vec<f64>,
) -> Result<Vec<f64>, AnalysisError> {
    let problem = Problem {
        model,
        x,
        y,
        p: DVector::from_vec(start),
    };
    let (solved, report) = LevenbergMarquardt::new().minimize(problem);
    if !report.termination.was_successful() {
        return Err(AnalysisError::new(
            "fit",
            format!(
                "{} did not converge ({:?})",
                model.formula(),
                report.termination
            ),
        ));
    }
    Ok(solved.p.iter().copied().collect())
}
