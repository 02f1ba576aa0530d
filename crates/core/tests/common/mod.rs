//! Test problems with known solutions, shared by the core's tests.
// Problem data keep the digits their sources publish.
#![allow(clippy::excessive_precision)]
#![allow(dead_code)]

use dynlab_core::{FnSystem, System};

/// y' = y cos t, y(0) = 1: y(t) = exp(sin t). Non-autonomous, so the nodes c_i matter.
pub fn exp_sin() -> impl System {
    FnSystem::new(1, |t, y: &[f64], dy: &mut [f64]| dy[0] = y[0] * t.cos())
}
pub fn exp_sin_exact(t: f64) -> f64 {
    t.sin().exp()
}

/// The harmonic oscillator q'' = −q as [q, v], second-order: q = cos t.
pub fn oscillator() -> impl System {
    FnSystem::new(2, |_t, y: &[f64], dy: &mut [f64]| {
        dy[0] = y[1];
        dy[1] = -y[0];
    })
    .second_order(false)
}

/// The pendulum θ'' = −sin θ as [θ, ω], second-order, energy ω²/2 − cos θ.
pub fn pendulum() -> impl System {
    FnSystem::new(2, |_t, y: &[f64], dy: &mut [f64]| {
        dy[0] = y[1];
        dy[1] = -y[0].sin();
    })
    .second_order(false)
}

/// The damped oscillator q'' = −q − 2ζ q' (ζ = 0.1), velocity-dependent, second-order:
/// q = e^{−ζt}(cos ωt + ζ/ω sin ωt), ω = sqrt(1 − ζ²), from q(0) = 1, q'(0) = 0.
pub const ZETA: f64 = 0.1;
pub fn damped() -> impl System {
    FnSystem::new(2, |_t, y: &[f64], dy: &mut [f64]| {
        dy[0] = y[1];
        dy[1] = -y[0] - 2.0 * ZETA * y[1];
    })
    .second_order(true)
}
pub fn damped_exact(t: f64) -> f64 {
    let w = (1.0 - ZETA * ZETA).sqrt();
    (-ZETA * t).exp() * ((w * t).cos() + ZETA / w * (w * t).sin())
}

/// The elastic pendulum of the course, as in `shared/bench-anchors` (k/m = 40, L0 = 0.5,
/// g = 9.81), state [R, θ, Ṙ, θ̇], from [0.75, 0, 0, 0] over [0, 10].
pub fn elastic_pendulum() -> impl System {
    FnSystem::new(4, |_t, y: &[f64], dy: &mut [f64]| {
        let (r, th, rd, thd) = (y[0], y[1], y[2], y[3]);
        dy[0] = rd;
        dy[1] = thd;
        dy[2] = r * thd * thd + 9.81 * th.sin() - 40.0 * (r - 0.5);
        dy[3] = (9.81 * th.cos() - 2.0 * rd * thd) / r;
    })
}
/// Its state at t = 10 (bench-anchors reference.json: GBS extrapolation at 34 digits).
pub const ELASTIC_PENDULUM_T10: [f64; 4] = [
    0.889557540832357,
    1.4335209437854735,
    0.8246449539743819,
    -4.0592227099624605,
];

/// The Arenstorf orbit (HNW I §II.0), one period.
pub const ARENSTORF_T: f64 = 17.0652165601579625588917206249;
pub const ARENSTORF_Y0: [f64; 4] = [0.994, 0.0, 0.0, -2.00158510637908252240537862224];
pub fn arenstorf() -> impl System {
    FnSystem::new(4, |_t, y: &[f64], dy: &mut [f64]| {
        let mu = 0.012277471;
        let mup = 1.0 - mu;
        let (a, b) = (y[0] + mu, y[0] - mup);
        let d1 = (a * a + y[1] * y[1]).powf(1.5);
        let d2 = (b * b + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mup * a / d1 - mu * b / d2;
        dy[3] = y[1] - 2.0 * y[2] - mup * y[1] / d1 - mu * y[1] / d2;
    })
}

/// Mean of log2 of successive error ratios when h halves: the observed order.
pub fn observed_order(errors: &[f64]) -> f64 {
    let slopes: Vec<f64> = errors.windows(2).map(|w| (w[0] / w[1]).log2()).collect();
    slopes.iter().sum::<f64>() / slopes.len() as f64
}
