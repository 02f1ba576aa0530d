//! Each activity's default run, as a student gets it (results, table and every plot series),
//! and a 100-point what-if sweep on 1 and 2 rayon threads.
//!
//! `cargo bench -p dynlab-activities --bench activities` (short measurement times: this is a
//! 2-core machine). The goal of issue 8 is every default run under 20 ms; the sweep is the
//! paper's §3.2 question (how far does the spring-throw apparatus go as vy2 changes),
//! reported as runs per second.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use dynlab_activities::sweep::{self, Axis, Plan};
use dynlab_activities::{Numerics, all, find, view};
use std::hint::black_box;
use std::time::Duration;

/// One default run: `Activity::run` with the default parameters and numerics (DOP853 at
/// 1e-12, what `dynlab run ID` does), then the plot series the front ends draw.
fn default_runs(c: &mut Criterion) {
    let mut g = c.benchmark_group("default run + plots");
    for a in all() {
        let p = a.defaults();
        let numerics = Numerics::default();
        g.bench_function(a.id(), |b| {
            b.iter(|| {
                let outcome = a.run(black_box(&p), &numerics).expect("default run");
                let plots = view::plots(*a, &p, &outcome);
                (outcome.results.len(), plots.len())
            })
        });
    }
    g.finish();
}

/// spring-throw, vy2 = 10 … 20 m/s in 100 points, collecting `distance`, on a rayon pool of
/// 1 and of 2 threads (throughput in runs per second).
fn sweep_threads(c: &mut Criterion) {
    let a = find("spring-throw").expect("spring-throw exists");
    let base = a.defaults();
    let plan = Plan {
        axes: vec![Axis::parse(a, "vy2=10..20:100").expect("axis")],
        result: "distance".into(),
        numerics: Numerics::default(),
    };
    let mut g = c.benchmark_group("sweep spring-throw vy2 x100");
    g.throughput(Throughput::Elements(100));
    for threads in [1, 2] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("rayon pool");
        g.bench_function(format!("{threads} thread(s)"), |b| {
            b.iter(|| {
                pool.install(|| {
                    let grid = sweep::sweep(a, &base, &plan, &|| ()).expect("sweep");
                    assert_eq!(grid.values.len(), 100);
                    grid.values.iter().flatten().count()
                })
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = activities;
    config = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(1));
    targets = default_runs, sweep_threads
}
criterion_main!(activities);
