//! The bench-anchors' three problems exactly as `c/problems.h` of the harness in
//! `/work/shared/bench-anchors` defines them (equations, initial values, end times), with the
//! harness's reference final states (`reference.json`'s `y_ref_float`, from a 34-digit
//! extrapolation). Shared by the tests, `benches/solvers.rs` and `examples/work_precision.rs`
//! (`#[path]`), so that all three run the same right sides.

#![allow(dead_code)]

use dynlab_core::System;

const PEND_G: f64 = 9.81;
const PEND_KM: f64 = 10.0 / 0.25; // k/m = 40
const PEND_L0: f64 = 0.5;

/// The elastic pendulum (r, θ, ṙ, θ̇), g = 9.81, k/m = 40, L0 = 0.5.
pub struct Pendulum;
impl System for Pendulum {
    fn dim(&self) -> usize {
        4
    }
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (r, th, rd, thd) = (y[0], y[1], y[2], y[3]);
        dy[0] = rd;
        dy[1] = thd;
        dy[2] = r * thd * thd + PEND_G * th.sin() - PEND_KM * (r - PEND_L0);
        dy[3] = (PEND_G * th.cos() - 2.0 * rd * thd) / r;
    }
}

const AR_MU: f64 = 0.012277471;
const AR_MUP: f64 = 1.0 - 0.012277471;

/// The Arenstorf orbit of the restricted three-body problem (x, y, ẋ, ẏ).
pub struct Arenstorf;
impl System for Arenstorf {
    fn dim(&self) -> usize {
        4
    }
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (y1, y2, y1d, y2d) = (y[0], y[1], y[2], y[3]);
        let a = y1 + AR_MU;
        let b = y1 - AR_MUP;
        let mut d1 = a * a + y2 * y2;
        d1 *= d1.sqrt();
        let mut d2 = b * b + y2 * y2;
        d2 *= d2.sqrt();
        dy[0] = y1d;
        dy[1] = y2d;
        dy[2] = y1 + 2.0 * y2d - AR_MUP * a / d1 - AR_MU * b / d2;
        dy[3] = y2 - 2.0 * y1d - AR_MUP * y2 / d1 - AR_MU * y2 / d2;
    }
}

/// The Pleiades problem: seven bodies in the plane (x₁…₇, y₁…₇, ẋ₁…₇, ẏ₁…₇).
pub struct Pleiades;
impl System for Pleiades {
    fn dim(&self) -> usize {
        28
    }
    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (x, yy) = (&y[0..7], &y[7..14]);
        let mut ax = [0.0f64; 7];
        let mut ay = [0.0f64; 7];
        for i in 0..7 {
            for j in i + 1..7 {
                let dx = x[j] - x[i];
                let dyy = yy[j] - yy[i];
                let r2 = dx * dx + dyy * dyy;
                let r3 = r2 * r2.sqrt();
                let inv = 1.0 / r3;
                let (cx, cy) = (dx * inv, dyy * inv);
                ax[i] += (j + 1) as f64 * cx;
                ay[i] += (j + 1) as f64 * cy;
                ax[j] -= (i + 1) as f64 * cx;
                ay[j] -= (i + 1) as f64 * cy;
            }
        }
        dy[..14].copy_from_slice(&y[14..28]);
        dy[14..21].copy_from_slice(&ax);
        dy[21..28].copy_from_slice(&ay);
    }
}

pub const PEND_Y0: [f64; 4] = [0.75, 0.0, 0.0, 0.0];
pub const PEND_T: f64 = 10.0;
#[allow(clippy::excessive_precision)]
pub const AR_T: f64 = 17.0652165601579625588917206249;
#[allow(clippy::excessive_precision)]
pub const AR_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.00158510637908252240537862224];
pub const PL_T: f64 = 3.0;
pub const PL_Y0: [f64; 28] = [
    3.0, 3.0, -1.0, -3.0, 2.0, -2.0, 2.0, 3.0, -3.0, 2.0, 0.0, 0.0, -4.0, 4.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 1.75, -1.5, 0.0, 0.0, 0.0, -1.25, 1.0, 0.0, 0.0,
];

/// The reference final states (`y_ref_float`).
pub const PEND_REF: [f64; 4] = [
    0.889557540832357,
    1.4335209437854735,
    0.8246449539743819,
    -4.0592227099624605,
];
pub const AR_REF: [f64; 4] = [
    0.993999999999974,
    -8.855134620124074e-14,
    -1.4388667357322989e-11,
    -2.001585106383129,
];
pub const PL_REF: [f64; 28] = [
    0.37061391439705127,
    3.237284092057233,
    -3.2225590324183235,
    0.6597091455775308,
    0.342558170715658,
    1.5621721014006311,
    -0.7003092922212495,
    -3.943437585517392,
    -3.27138097397255,
    5.225081843456544,
    -2.5906124349774693,
    1.1982136933922747,
    -0.24296823449358235,
    1.0914492404289797,
    3.4170038063143147,
    1.3545845016255011,
    -2.5900655978107756,
    2.025053734714241,
    -1.155815100160449,
    -0.8072988170223022,
    0.5952396354208719,
    -3.7412449612340084,
    0.3773459685750629,
    0.9386858869551079,
    0.36679222272005696,
    -0.3474046353808494,
    2.344915448180937,
    -1.947020434263292,
];

/// The largest absolute difference of `y` from `reference`: the harness's error measure.
pub fn max_abs_error(y: &[f64], reference: &[f64]) -> f64 {
    y.iter()
        .zip(reference)
        .map(|(a, b)| {
            if a.is_finite() {
                (a - b).abs()
            } else {
                f64::INFINITY
            }
        })
        .fold(0.0, f64::max)
}
