//! Goal (a) of the performance work, as a test: at equal tolerance dynlab's DOPRI5 and
//! DOP853 make at most 1.05× the RHS evaluations of Hairer's own Fortran (`dopri5.f`,
//! `dop853.f`) on the bench-anchors' three problems, take the same accepted steps, and
//! end no farther from the reference.
//!
//! The Fortran's counts and errors are the rows of `docs/bench/hairer_fortran.csv`, from
//! `bench/hairer/run.sh` (72 runs: 3 problems × 12 tolerances rtol = atol × 2 codes; its
//! `*_scipyparams` rows, the Fortran with scipy's parameters, are not Hairer's defaults and
//! are skipped).

mod anchors;

use anchors::{AR_REF, AR_T, AR_Y0, Arenstorf, PEND_REF, PEND_T, PEND_Y0, PL_REF, PL_T, PL_Y0};
use anchors::{Pendulum, Pleiades, max_abs_error};
use dynlab_core::{Method, Options, State, System, solve};

const FORTRAN: &str = include_str!("../../../docs/bench/hairer_fortran.csv");

/// One of the Fortran's runs.
struct Run {
    problem: String,
    method: Method,
    rtol: f64,
    nfev: usize,
    accepted: usize,
    err: f64,
}

fn fortran_runs() -> Vec<Run> {
    let mut lines = FORTRAN.lines();
    assert_eq!(
        lines.next(),
        Some("problem,solver,rtol,nfev,nsteps,err,nrejct,idid"),
        "hairer_fortran.csv: unexpected header"
    );
    lines
        .map(|line| (line, line.split(',').collect::<Vec<&str>>()))
        .filter(|(_, f)| !f[1].ends_with("_scipyparams"))
        .map(|(line, f)| {
            assert_eq!(f[7], "1", "{line}: the Fortran run did not succeed");
            Run {
                problem: f[0].to_string(),
                method: f[1].trim_start_matches("fortran_").parse().expect(line),
                rtol: f[2].parse().expect(line),
                nfev: f[3].parse().expect(line),
                accepted: f[4].parse().expect(line),
                err: f[5].parse().expect(line),
            }
        })
        .collect()
}

/// (evaluations, accepted steps, error against the reference) of dynlab's run.
fn ours<Sys: System, S: State + Copy>(
    sys: &Sys,
    y0: S,
    t_end: f64,
    reference: &[f64],
    run: &Run,
) -> (usize, usize, f64) {
    let opts = Options {
        dense: false,
        ..Options::method(run.method).with_tol(run.rtol, run.rtol)
    };
    let s = solve(sys, (0.0, t_end), y0, &opts, &[]).expect("solve");
    (
        s.stats.n_rhs,
        s.stats.n_accepted,
        max_abs_error(s.final_state(), reference),
    )
}

#[test]
fn evaluations_steps_and_errors_match_hairers_fortran() {
    let runs = fortran_runs();
    assert_eq!(runs.len(), 72, "hairer_fortran.csv: expected 72 runs");
    let mut equal_nfev = 0;
    for run in &runs {
        let (nfev, accepted, err) = match run.problem.as_str() {
            "pendulum" => ours(&Pendulum, PEND_Y0, PEND_T, &PEND_REF, run),
            "arenstorf" => ours(&Arenstorf, AR_Y0, AR_T, &AR_REF, run),
            "pleiades" => ours(&Pleiades, PL_Y0, PL_T, &PL_REF, run),
            other => panic!("hairer_fortran.csv: unknown problem {other}"),
        };
        let what = format!("{} {} rtol {:e}", run.problem, run.method, run.rtol);
        let ratio = nfev as f64 / run.nfev as f64;
        assert!(
            (0.95..=1.05).contains(&ratio),
            "{what}: {nfev} evaluations against the Fortran's {}",
            run.nfev
        );
        assert_eq!(accepted, run.accepted, "{what}: accepted steps");
        // Errors are compared where they mean something: the run has a correct digit
        // (below 0.1) and the tolerance is above round-off (at rtol 1e-12…1e-14 both codes
        // end at round-off, which differs either way by up to 16× on Arenstorf).
        if run.rtol >= 1e-11 && run.err < 0.1 {
            assert!(
                err <= 1.01 * run.err,
                "{what}: error {err:.3e} against the Fortran's {:.3e}",
                run.err
            );
        }
        equal_nfev += usize::from(nfev == run.nfev);
    }
    // docs/performance.md, "(a)": the same evaluations at 70 of the 72 points.
    assert!(
        equal_nfev >= 70,
        "the same evaluations at {equal_nfev} of 72 runs"
    );
}
