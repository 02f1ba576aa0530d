//! The integrators on the bench-anchors' problems (elastic pendulum, Arenstorf, Pleiades),
//! with the bare cost of the right-hand side measured in the same run so that overheads
//! (time ÷ (evaluations × RHS cost)) can be quoted as ratios.
//!
//! `cargo bench -p dynlab-core` (short measurement times: this is a 2-core machine).

use criterion::{Criterion, criterion_group, criterion_main};
use dynlab_core::{Method, Options, System, solve};
use std::hint::black_box;
use std::time::Duration;

#[path = "../tests/anchors/mod.rs"]
mod anchors;
use anchors::{AR_T, AR_Y0, Arenstorf, PEND_T, PEND_Y0, PL_T, PL_Y0, Pendulum, Pleiades};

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
    bench_problem(c, "pendulum", &Pendulum, PEND_Y0, PEND_T);
    bench_problem(c, "arenstorf", &Arenstorf, AR_Y0, AR_T);
    bench_problem(c, "pleiades", &Pleiades, PL_Y0, PL_T);
}

criterion_group! {
    name = solvers;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    targets = benches
}
criterion_main!(solvers);
