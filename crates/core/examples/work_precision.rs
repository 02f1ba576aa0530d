//! Work–precision sweep of dynlab's integrators on the bench-anchors' three problems
//! (elastic pendulum, Arenstorf orbit, Pleiades), with exactly the equations, initial values,
//! end times, tolerances, fixed steps and repeat policy of the harness in
//! `/work/shared/bench-anchors` (`c/problems.h`), so that its rows can sit beside the peers'.
//!
//! ```text
//! cargo run -p dynlab-core --release --example work_precision -- REFERENCE.json [--raw] [PROBLEM...]
//! ```
//!
//! `REFERENCE.json` is the harness's `reference.json` (its `y_ref_float` are the reference
//! final states). Output on stdout, one row per configuration:
//!
//! - default: the harness's `results.csv` format
//!   `problem,solver,rtol,nfev,nsteps,err,time_s,cpu_s,dt,reps`
//!   (err = largest absolute final-state error against `y_ref_float`);
//! - `--once`: one solve per configuration, for the counts and errors only (its times are
//!   a single noisy sample).
//! - `--raw`: the harness's raw format `problem,solver,rtol,dt,nfev,nsteps,time_s,cpu_s,reps,y`
//!   (y space-separated), which is what `py/collect.py` reads from `raw/*.csv` — it recomputes
//!   err itself and rewrites `results.csv` from the raw files, so rows appended to
//!   `results.csv` alone would be dropped by the next `collect.py` run.
//!
//! Timing as in the harness: repeat each solve at least 5 times and until the repeats add up
//! to 0.2 s of wall time (at most 201), report the median wall time and the median thread CPU
//! time (`CLOCK_THREAD_CPUTIME_ID`) of the same repeats.

use dynlab_core::{Method, Options, State, System, solve};
use std::hint::black_box;
use std::time::Instant;

#[path = "../tests/anchors/mod.rs"]
mod anchors;
use anchors::{AR_T, AR_Y0, Arenstorf, PEND_T, PEND_Y0, PL_T, PL_Y0, Pendulum, Pleiades};

/// rtol = atol sweep of the harness (TOLS in c/problems.h).
const TOLS: [f64; 12] = [
    1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12, 1e-13, 1e-14,
];
/// Nominal fixed steps of the harness (DTS); the step taken is t_end / ceil(t_end / dt).
const DTS: [f64; 7] = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5];

// ------------------------------------------------------------------ timing (harness policy)

const MIN_REP: usize = 5;
const MAX_REP: usize = 201;
const MIN_TOTAL_S: f64 = 0.2;
/// `--once`: a single solve per configuration.
static ONCE: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// CPU time of the calling thread in seconds (not inflated by other processes).
fn cpu_now() -> f64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_THREAD_CPUTIME_ID is supported on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    ts.tv_sec as f64 + 1e-9 * ts.tv_nsec as f64
}

fn median(v: &mut [f64]) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

/// Repeats `run`: (last result, median wall s, median thread-CPU s, repeats).
fn timed<R>(mut run: impl FnMut() -> R) -> (R, f64, f64, usize) {
    let (mut walls, mut cpus, mut total) = (Vec::new(), Vec::new(), 0.0);
    loop {
        let t0 = Instant::now();
        let c0 = cpu_now();
        let r = black_box(run());
        let el = t0.elapsed().as_secs_f64();
        cpus.push(cpu_now() - c0);
        walls.push(el);
        total += el;
        let once = ONCE.load(std::sync::atomic::Ordering::Relaxed);
        if once || walls.len() >= MIN_REP && (total >= MIN_TOTAL_S || walls.len() >= MAX_REP) {
            let n = walls.len();
            return (r, median(&mut walls), median(&mut cpus), n);
        }
    }
}

// ------------------------------------------------------------------ sweep

/// `v` as C's `%.{prec}e` spells it (`1e-03`, `6.110e+00`), as in the harness's results.csv.
fn c_exp(v: f64, prec: usize) -> String {
    if !v.is_finite() {
        return format!("{v}");
    }
    let s = format!("{v:.prec$e}");
    let (mant, exp) = s.split_once('e').expect("exponent");
    let e: i32 = exp.parse().expect("exponent");
    format!("{mant}e{}{:02}", if e < 0 { '-' } else { '+' }, e.abs())
}

struct Out {
    raw: bool,
    y_ref: Vec<f64>,
}

impl Out {
    #[allow(clippy::too_many_arguments)]
    fn row(
        &self,
        prob: &str,
        solver: &str,
        rtol: Option<f64>,
        dt: Option<f64>,
        nfev: usize,
        nsteps: usize,
        wall: f64,
        cpu: f64,
        reps: usize,
        y: &[f64],
    ) {
        let r = rtol.map(|v| format!("{v:.0e}")).unwrap_or_default();
        let d = dt.map(|v| format!("{v:.0e}")).unwrap_or_default();
        if self.raw {
            let ys: Vec<String> = y.iter().map(|v| format!("{v:e}")).collect();
            println!(
                "{prob},{solver},{r},{d},{nfev},{nsteps},{wall:.6e},{cpu:.6e},{reps},{}",
                ys.join(" ")
            );
        } else {
            assert_eq!(y.len(), self.y_ref.len(), "{prob}: state length");
            let err = anchors::max_abs_error(y, &self.y_ref);
            let r = rtol.map(|v| c_exp(v, 0)).unwrap_or_default();
            let d = dt.map(|v| c_exp(v, 0)).unwrap_or_default();
            println!(
                "{prob},{solver},{r},{nfev},{nsteps},{},{},{},{d},{reps}",
                c_exp(err, 3),
                c_exp(wall, 4),
                c_exp(cpu, 4)
            );
        }
    }
}

fn sweep<Sys: System, S: State + Copy>(out: &Out, prob: &str, sys: &Sys, y0: S, t_end: f64) {
    let adaptive = [
        (Method::Dopri5, "dynlab_dopri5", 14),
        (Method::Dop853, "dynlab_dop853", 14),
        (Method::Bs23, "dynlab_bs23", 10),
    ];
    for (method, solver, kmax) in adaptive {
        for &tol in TOLS.iter().filter(|&&t| t >= 0.5 * 10f64.powi(-kmax)) {
            let opts = Options {
                dense: false,
                ..Options::method(method).with_tol(tol, tol)
            };
            let (res, wall, cpu, reps) = timed(|| solve(sys, (0.0, t_end), y0, &opts, &[]));
            match res {
                Ok(sol) => out.row(
                    prob,
                    solver,
                    Some(tol),
                    None,
                    sol.stats.n_rhs,
                    sol.stats.n_accepted,
                    wall,
                    cpu,
                    reps,
                    sol.final_state(),
                ),
                Err(e) => eprintln!("{prob} {solver} tol={tol:e}: {e}"),
            }
        }
    }
    for &dt in DTS.iter() {
        let n = (t_end / dt - 1e-9).ceil();
        let h = t_end / n;
        let opts = Options {
            dense: false,
            ..Options::method(Method::Rk4).with_dt(h)
        };
        let (res, wall, cpu, reps) = timed(|| solve(sys, (0.0, t_end), y0, &opts, &[]));
        match res {
            Ok(sol) => out.row(
                prob,
                "dynlab_rk4_fixed",
                None,
                Some(dt),
                sol.stats.n_rhs,
                sol.stats.n_accepted,
                wall,
                cpu,
                reps,
                sol.final_state(),
            ),
            Err(e) => eprintln!("{prob} dynlab_rk4_fixed dt={dt:e}: {e}"),
        }
    }
}

/// `--repeat METHOD TOL N`: N untimed-by-the-harness solves of each chosen problem, printing
/// the median thread-CPU time per solve; for profiling the hot loop (callgrind, perf) and
/// quick before/after checks without the whole sweep. TOL is the step of a fixed-step
/// method; written `dt=H` it makes any method take fixed steps of about H (an adaptive
/// pair then runs its tableau and error estimate without step control).
fn repeat<Sys: System, S: State + Copy>(prob: &str, sys: &Sys, y0: S, t_end: f64, spec: &[String]) {
    let method: Method = spec[0].parse().expect("--repeat METHOD");
    let (fixed, tol) = match spec[1].strip_prefix("dt=") {
        Some(dt) => (true, dt.parse().expect("--repeat dt=H")),
        None => (
            !method.is_adaptive(),
            spec[1].parse().expect("--repeat TOL"),
        ),
    };
    let reps: usize = spec[2].parse().expect("--repeat N");
    let opts = if !fixed {
        Options {
            dense: false,
            ..Options::method(method).with_tol(tol, tol)
        }
    } else {
        // TOL is the step for fixed-step methods.
        let h = t_end / (t_end / tol - 1e-9).ceil();
        Options {
            dense: false,
            ..Options::method(method).with_dt(h)
        }
    };
    let mut cpus = Vec::with_capacity(reps);
    let mut stats = Default::default();
    for _ in 0..reps {
        let c0 = cpu_now();
        let sol = black_box(solve(sys, (0.0, t_end), y0, &opts, &[])).expect("solve");
        cpus.push(cpu_now() - c0);
        stats = sol.stats;
    }
    let cpu = median(&mut cpus);
    let dynlab_core::Stats {
        n_rhs: nfev,
        n_accepted,
        n_rejected,
        ..
    } = stats;
    println!(
        "{prob} {method} {}: nfev {nfev}, cpu {:.2} us/solve, {:.2} ns/eval, {n_accepted} steps accepted, {n_rejected} rejected",
        spec[1],
        cpu * 1e6,
        cpu * 1e9 / nfev as f64
    );
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if let Some(i) = args.iter().position(|a| a == "--repeat") {
        let spec = &args[i + 1..i + 4];
        let probs: Vec<&String> = args[i + 4..].iter().collect();
        let want = |p: &str| probs.is_empty() || probs.iter().any(|w| *w == p);
        if want("pendulum") {
            repeat("pendulum", &Pendulum, PEND_Y0, PEND_T, spec);
        }
        if want("arenstorf") {
            repeat("arenstorf", &Arenstorf, AR_Y0, AR_T, spec);
        }
        if want("pleiades") {
            repeat("pleiades", &Pleiades, PL_Y0, PL_T, spec);
        }
        return;
    }
    let raw = args.iter().any(|a| a == "--raw");
    ONCE.store(
        args.iter().any(|a| a == "--once"),
        std::sync::atomic::Ordering::Relaxed,
    );
    let mut pos = args.iter().filter(|a| !a.starts_with("--"));
    let Some(ref_path) = pos.next() else {
        eprintln!(
            "usage: work_precision REFERENCE.json [--raw] [--once] [pendulum|arenstorf|pleiades...]"
        );
        std::process::exit(2);
    };
    let wanted: Vec<&String> = pos.collect();
    let want = |p: &str| wanted.is_empty() || wanted.iter().any(|w| *w == p);
    let text =
        std::fs::read_to_string(ref_path).unwrap_or_else(|e| panic!("cannot read {ref_path}: {e}"));
    let refs: serde_json::Value = serde_json::from_str(&text).expect("reference.json: bad JSON");
    let y_ref = |p: &str| -> Vec<f64> {
        refs[p]["y_ref_float"]
            .as_array()
            .unwrap_or_else(|| panic!("reference.json: no {p}.y_ref_float"))
            .iter()
            .map(|v| v.as_f64().expect("y_ref_float: not a number"))
            .collect()
    };
    if want("pendulum") {
        let out = Out {
            raw,
            y_ref: y_ref("pendulum"),
        };
        sweep(&out, "pendulum", &Pendulum, PEND_Y0, PEND_T);
    }
    if want("arenstorf") {
        let out = Out {
            raw,
            y_ref: y_ref("arenstorf"),
        };
        sweep(&out, "arenstorf", &Arenstorf, AR_Y0, AR_T);
    }
    if want("pleiades") {
        let out = Out {
            raw,
            y_ref: y_ref("pleiades"),
        };
        sweep(&out, "pleiades", &Pleiades, PL_Y0, PL_T);
    }
}
