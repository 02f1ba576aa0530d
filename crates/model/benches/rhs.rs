//! The typed elastic pendulum's right-hand side (models/elastic-pendulum.toml compiled to
//! register bytecode) against the built-in native one
//! (`dynlab_activities::elastic_pendulum::Model`), per evaluation, and a whole default run
//! of each. Issue 6 asks for at most 3× the native cost; the ratio is printed at the end
//! and recorded in docs/models.md.
//!
//! `cargo bench -p dynlab-model --bench rhs`

use criterion::{Criterion, criterion_group};
use dynlab_activities::elastic_pendulum::{ElasticPendulum, Model as Native};
use dynlab_activities::{Activity, Numerics};
use dynlab_core::System;
use dynlab_model::ModelActivity;
use std::hint::black_box;
use std::time::{Duration, Instant};

fn typed() -> &'static ModelActivity {
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/elastic-pendulum.toml"
    ))
    .expect("the example model");
    ModelActivity::load(&text).expect("it loads")
}

/// States along a real swing, so neither side sees one constant input.
fn states() -> Vec<[f64; 4]> {
    (0..64)
        .map(|i| {
            let s = i as f64 / 64.0;
            [0.6 + 0.7 * s, 3.0 * s - 0.5, 1.5 - 3.0 * s, 4.0 * s - 2.0]
        })
        .collect()
}

/// Mean time of one evaluation over `rounds` passes through the states.
fn per_eval<S: System>(sys: &S, ys: &[[f64; 4]], rounds: usize) -> f64 {
    let mut dy = [0.0; 4];
    let start = Instant::now();
    for _ in 0..rounds {
        for y in ys {
            sys.rhs(0.0, black_box(y), &mut dy);
            black_box(&dy);
        }
    }
    start.elapsed().as_secs_f64() / (rounds * ys.len()) as f64
}

fn bench(c: &mut Criterion) {
    let native = Native::new(&ElasticPendulum.defaults());
    let a = typed();
    // No budget is running here, so compiling cannot be stopped.
    let compiled = a
        .model()
        .system(&a.model().default_values())
        .expect("no budget to run out");
    let ys = states();
    let mut g = c.benchmark_group("elastic pendulum rhs (64 states)");
    g.bench_function("native", |b| {
        let mut dy = [0.0; 4];
        b.iter(|| {
            for y in &ys {
                native.rhs(0.0, black_box(y), &mut dy);
                black_box(&dy);
            }
        })
    });
    g.bench_function("typed bytecode", |b| {
        let mut dy = [0.0; 4];
        b.iter(|| {
            for y in &ys {
                compiled.rhs(0.0, black_box(y), &mut dy);
                black_box(&dy);
            }
        })
    });
    // Where the time goes: the bare program (no RefCell around its registers), and the
    // trigonometry both sides must pay.
    let rhs: Vec<dynlab_model::expr::Expr> = a
        .model()
        .equations
        .iter()
        .map(|e| e.rhs.expr.clone())
        .collect();
    let prog = a
        .model()
        .program(&rhs, &a.model().default_values())
        .expect("no budget to run out");
    g.bench_function("program.eval alone", |b| {
        let mut dy = [0.0; 4];
        let mut regs = prog.registers();
        b.iter(|| {
            for y in &ys {
                prog.eval(0.0, black_box(y), &mut regs, &mut dy);
                black_box(&dy);
            }
        })
    });
    g.bench_function("native sin+cos only", |b| {
        let mut dy = [0.0; 4];
        b.iter(|| {
            for y in &ys {
                let y = black_box(y);
                dy[0] = y[1].sin();
                dy[1] = y[1].cos();
                black_box(&dy);
            }
        })
    });
    g.finish();

    let mut g = c.benchmark_group("elastic pendulum run (dop853, 1e-12, 10 s)");
    let n = Numerics::default();
    g.bench_function("built-in activity", |b| {
        let p = ElasticPendulum.defaults();
        b.iter(|| ElasticPendulum.run(&p, &n).map(|o| o.results.len()))
    });
    g.bench_function("typed model", |b| {
        let p = a.defaults();
        b.iter(|| a.run(&p, &n).map(|o| o.results.len()))
    });
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(20).warm_up_time(Duration::from_millis(300)).measurement_time(Duration::from_secs(1));
    targets = bench
}

fn main() {
    benches();
    Criterion::default().configure_from_args().final_summary();
    // The ratio the issue asks for: each side monomorphised (the native one inlined, as
    // in the solver), measured alternately, best of 15, to damp the noise of the
    // machine's other jobs.
    let native = Native::new(&ElasticPendulum.defaults());
    let a = typed();
    // No budget is running here, so compiling cannot be stopped.
    let compiled = a
        .model()
        .system(&a.model().default_values())
        .expect("no budget to run out");
    let ys = states();
    let (mut tn, mut tt) = (f64::INFINITY, f64::INFINITY);
    for _ in 0..15 {
        tn = tn.min(per_eval(&native, &ys, 10_000));
        tt = tt.min(per_eval(&compiled, &ys, 10_000));
    }
    println!(
        "rhs per evaluation: native {:.1} ns, typed {:.1} ns ({} instructions): ratio {:.2}",
        tn * 1e9,
        tt * 1e9,
        compiled.n_ops(),
        tt / tn
    );
}
