//! The integrators on the bench-anchors' problems (elastic pendulum, Arenstorf, Pleiades),
//! with the bare cost of the right-hand side measured in the same run so that overheads
//! (time ÷ (evaluations × RHS cost)) can be quoted as ratios.
//!
//! `cargo bench -p dynlab-core` (short measurement times: this is a 2-core machine).

use criterion::{Criterion, criterion_group, criterion_main};
use dynlab_core::{Method, Options, System, solve};
use std::hint::black_box;
use std::time::Duration;

struct Pendulum;
impl System for Pendulum {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (r, th, rd, thd) = (y[0], y[1], y[2], y[3]);
        dy[0] = rd;
        dy[1] = thd;
        dy[2] = r * thd * thd + 9.81 * th.sin() - 40.0 * (r - 0.5);
        dy[3] = (9.81 * th.cos() - 2.0 * rd * thd) / r;
    }
}

struct Arenstorf;
impl System for Arenstorf {
    fn dim(&self) -> usize {
        4
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let mu = 0.012277471;
        let mup = 1.0 - mu;
        let (a, b) = (y[0] + mu, y[0] - mup);
        let d1 = (a * a + y[1] * y[1]).powf(1.5);
        let d2 = (b * b + y[1] * y[1]).powf(1.5);
        dy[0] = y[2];
        dy[1] = y[3];
        dy[2] = y[0] + 2.0 * y[3] - mup * a / d1 - mu * b / d2;
        dy[3] = y[1] - 2.0 * y[2] - mup * y[1] / d1 - mu * y[1] / d2;
    }
}

struct Pleiades;
impl System for Pleiades {
    fn dim(&self) -> usize {
        28
    }
    fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
        let (x, yy) = (&y[0..7], &y[7..14]);
        let (mut ax, mut ay) = ([0.0; 7], [0.0; 7]);
        for i in 0..7 {
            for j in i + 1..7 {
                let (dx, dyy) = (x[j] - x[i], yy[j] - yy[i]);
                let r2 = dx * dx + dyy * dyy;
                let inv = 1.0 / (r2 * r2.sqrt());
                let (cx, cy) = (dx * inv, dyy * inv);
                ax[i] += (j + 1) as f64 * cx;
                ay[i] += (j + 1) as f64 * cy;
                ax[j] -= (i + 1) as f64 * cx;
                ay[j] -= (i + 1) as f64 * cy;
            }
        }
        dy[..14].copy_from_slice(&y[14..]);
        dy[14..21].copy_from_slice(&ax);
        dy[21..].copy_from_slice(&ay);
    }
}

const PLEIADES_Y0: [f64; 28] = [
    3.0, 3.0, -1.0, -3.0, 2.0, -2.0, 2.0, 3.0, -3.0, 2.0, 0.0, 0.0, -4.0, 4.0, 0.0, 0.0, 0.0, 0.0,
    0.0, 1.75, -1.5, 0.0, 0.0, 0.0, -1.25, 1.0, 0.0, 0.0,
];

fn bench_problem<S: System, const N: usize>(
    c: &mut Criterion,
    name: &str,
    sys: &S,
    y0: [f64; N],
    t_end: f64,
) {
    let mut g = c.benchmark_group(name);
    g.bench_function("rhs", |b| {
        let mut dy = [0.0; N];
        b.iter(|| sys.rhs(0.0, black_box(&y0), black_box(&mut dy)))
    });
    for (method, tol) in [
        (Method::Dopri5, 1e-6),
        (Method::Dopri5, 1e-10),
        (Method::Dop853, 1e-6),
        (Method::Dop853, 1e-10),
    ] {
        let opts = Options {
            dense: false,
            ..Options::method(method).with_tol(tol, tol)
        };
        g.bench_function(format!("{method} rtol {tol:e}"), |b| {
            b.iter(|| solve(sys, (0.0, t_end), black_box(y0), &opts, &[]).map(|s| s.stats.n_rhs))
        });
    }
    let opts = Options {
        dense: false,
        ..Options::method(Method::Rk4).with_dt(1e-3)
    };
    g.bench_function("rk4 dt 1e-3", |b| {
        b.iter(|| solve(sys, (0.0, t_end), black_box(y0), &opts, &[]).map(|s| s.stats.n_rhs))
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    bench_problem(c, "pendulum", &Pendulum, [0.75, 0.0, 0.0, 0.0], 10.0);
    bench_problem(
        c,
        "arenstorf",
        &Arenstorf,
        [0.994, 0.0, 0.0, -2.001_585_106_379_082_5],
        17.065_216_560_157_96,
    );
    bench_problem(c, "pleiades", &Pleiades, PLEIADES_Y0, 3.0);
}

criterion_group! {
    name = solvers;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(solvers);
