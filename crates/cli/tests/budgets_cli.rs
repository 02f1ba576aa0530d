//! Issue 18, "Budgets on everything", items 7 and 8: every count flag and every file the
//! command line reads is bounded, refused in one line naming the flag or the file and the
//! limit, quickly; a result that is not finite is an error, not an answer.
//!
//! Each test runs the real binary under a hang guard: a command that has not finished
//! after [`HANG_GUARD`] is killed and the test fails (before the fix, `--samples
//! 100000000` ran until memory ran out and `check --samples 1000000000` for hours).

use std::io::Read;
use std::path::PathBuf;
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long a refusal may take: generous, a refusal takes milliseconds.
const HANG_GUARD: Duration = Duration::from_secs(10);

struct Run {
    status: ExitStatus,
    stdout: String,
    stderr: String,
}

/// Runs `dynlab ARGS`, killing it after [`HANG_GUARD`].
fn dynlab(args: &[&str]) -> Run {
    let mut child = Command::new(env!("CARGO_BIN_EXE_dynlab"))
        .args(args)
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .expect("runs");
    // Drained on their own threads, so a talkative child never blocks on a full pipe.
    let drain = |mut pipe: Box<dyn Read + Send>| {
        std::thread::spawn(move || {
            let mut s = String::new();
            pipe.read_to_string(&mut s).ok();
            s
        })
    };
    let out = drain(Box::new(child.stdout.take().expect("piped")));
    let err = drain(Box::new(child.stderr.take().expect("piped")));
    let started = Instant::now();
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        if started.elapsed() > HANG_GUARD {
            child.kill().ok();
            child.wait().ok();
            panic!("dynlab {args:?} still running after {HANG_GUARD:?}: killed");
        }
        std::thread::sleep(Duration::from_millis(10));
    };
    Run {
        status,
        stdout: out.join().expect("stdout"),
        stderr: err.join().expect("stderr"),
    }
}

/// Asserts a refusal: exit status 2 (bad input), no panic, and every one of `says` in
/// the message.
fn refused(args: &[&str], says: &[&str]) -> String {
    let o = dynlab(args);
    assert_eq!(o.status.code(), Some(2), "{args:?}: {}", o.stderr);
    assert!(!o.stderr.contains("panicked"), "{args:?}: {}", o.stderr);
    for s in says {
        assert!(
            o.stderr.contains(s),
            "{args:?} should say {s:?}: {}",
            o.stderr
        );
    }
    o.stderr
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("dynlab-budgets-{name}-{}", std::process::id()));
    std::fs::remove_dir_all(&dir).ok();
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn model() -> String {
    concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/damped-oscillator.toml"
    )
    .to_string()
}

#[test]
fn samples_are_bounded_before_anything_is_allocated() {
    let m = model();
    // Before: a panic (capacity overflow), and an abort (allocation failed).
    for n in [
        "18446744073709551615",
        "100000000",
        "99999999999999999999999",
    ] {
        refused(
            &["solve", &m, "--samples", n],
            &["--samples", "at most 1000000"],
        );
        refused(
            &["run", "pendulum-g", "--samples", n],
            &["--samples", "at most 1000000"],
        );
    }
    // Before: ran on (150 µs a point).
    let lagrange = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/double-pendulum-lagrange.toml"
    );
    let yours = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../models/double-pendulum.toml"
    );
    refused(
        &[
            "check",
            yours,
            "--against",
            lagrange,
            "--samples",
            "1000000000",
        ],
        &["--samples", "at most 100000"],
    );
    refused(
        &["check", yours, "--against", lagrange, "--samples", "0"],
        &["--samples", "at least 1"],
    );
}

#[test]
fn initial_conditions_are_bounded_alone_and_times_the_samples() {
    let mut args = vec!["run", "pendulum-g"];
    let ics: Vec<String> = (1..=21).map(|i| format!("L={i}")).collect();
    for ic in &ics {
        args.extend(["--ic", ic]);
    }
    refused(&args, &["--ic", "at most 20", "got 21"]);
    refused(
        &[
            "run",
            "pendulum-g",
            "--samples",
            "1000000",
            "--ic",
            "L=1",
            "--ic",
            "L=2",
            "--ic",
            "L=3",
        ],
        &["--samples", "3000000 in all", "at most 2000000"],
    );
}

fn sweep<'a>(extra: &[&'a str]) -> Vec<&'a str> {
    let mut a = vec!["sweep", "pendulum-g", "--result", "period_exact"];
    a.extend(extra);
    a
}

#[test]
fn a_workbook_too_large_to_build_is_refused_before_anything_is_written() {
    let dir = scratch("xlsx");
    let (xlsx, csv) = (dir.join("big.xlsx"), dir.join("big.csv"));
    // Before: 3.4 GB of memory and 43 s (two runs of a million rows of 9 columns).
    refused(
        &[
            "run",
            "elastic-pendulum",
            "--samples",
            "1000000",
            "--ic",
            "k=10",
            "--ic",
            "k=12",
            "--xlsx",
            xlsx.to_str().unwrap(),
            "--csv",
            csv.to_str().unwrap(),
        ],
        &["--xlsx", "18000000 cells", "at most 2000000", "--samples"],
    );
    assert!(!xlsx.exists() && !dir.join("big-1.csv").exists());
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn sweep_grids_and_threads_are_bounded() {
    refused(
        &sweep(&["--vary", "L=1..2:1000000"]),
        &[
            "--vary L=1..2:1000000",
            "at most 10000 points per parameter",
        ],
    );
    refused(
        &sweep(&["--vary", "L=1..2:18446744073709551616"]),
        &["--vary", "at most 10000"],
    );
    refused(
        &sweep(&["--vary", "L=1..2:1000", "--vary", "g=1..20:1000"]),
        &["--vary", "1000000 points", "at most 100000"],
    );
    refused(
        &sweep(&["--vary", "L=1..2:3", "--threads", "1000000"]),
        &["--threads", "at most 256"],
    );
}

#[test]
fn compare_lists_are_bounded() {
    let steps = vec!["1e-3"; 21].join(",");
    refused(
        &["compare", "pendulum-g", "--dt", &steps],
        &["--dt", "at most 20", "got 21"],
    );
    let methods = vec!["rk4"; 21].join(",");
    refused(
        &["compare", "pendulum-g", "--methods", &methods],
        &["--methods", "at most 20"],
    );
}

/// A sparse file of `len` bytes: as large as it says, without the disk space.
fn sparse(path: &std::path::Path, len: u64) {
    std::fs::File::create(path).unwrap().set_len(len).unwrap();
}

#[test]
fn oversized_files_are_refused_before_they_are_read() {
    let dir = scratch("files");
    let csv = dir.join("huge.csv");
    sparse(&csv, 1 << 30);
    let csv = csv.to_str().unwrap();
    let says = [csv, "1 GiB (1073741824 bytes)", "at most 16 MiB"];
    refused(&["analyze", "pendulum-g", csv], &says);
    refused(
        &["fit", csv, "--model", "line", "--x", "t", "--y", "x"],
        &says,
    );
    let toml = dir.join("huge.toml");
    sparse(&toml, (1 << 20) + 1);
    let toml = toml.to_str().unwrap();
    let says = [toml, "(1048577 bytes)", "at most 1 MiB"];
    refused(&["solve", toml], &says);
    refused(&["run", toml], &says);
    refused(
        &["sweep", toml, "--vary", "k=1..2:3", "--result", "x"],
        &says,
    );
    refused(&["check", toml, "--against", "pendulum-g"], &says);
    refused(&["check", &model(), "--against", toml], &says);
    std::fs::remove_dir_all(&dir).ok();
}

#[cfg(unix)]
#[test]
fn endless_files_are_read_up_to_the_limit_and_refused() {
    // Before: /dev/zero was read until memory ran out.
    refused(
        &["analyze", "pendulum-g", "/dev/zero"],
        &["/dev/zero", "not a regular file", "at most 16 MiB"],
    );
    refused(&["solve", "/dev/zero"], &["/dev/zero", "at most 1 MiB"]);
    refused(
        &["check", &model(), "--against", "/dev/zero"],
        &["/dev/zero", "at most 1 MiB"],
    );
}

#[test]
fn a_fit_that_overflows_exits_non_zero_naming_the_number() {
    let dir = scratch("fit");
    let path = dir.join("big.csv");
    std::fs::write(&path, "t [s],x [m]\n0,1e300\n1,-1e300\n2,1e300\n3,-1e300\n").unwrap();
    let p = path.to_str().unwrap();
    // Before: exit 0, `s = inf` (and `"sigma": null` in JSON).
    for model in ["line", "poly2"] {
        let e = refused(
            &["fit", p, "--model", model, "--x", "t", "--y", "x"],
            &["overflows", "residual standard deviation s", "inf", "1e300"],
        );
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
        refused(
            &["fit", p, "--model", model, "--x", "t", "--y", "x", "--json"],
            &["overflows"],
        );
    }
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_semicolon_table_with_decimal_commas_gives_what_the_comma_table_gives() {
    let dir = scratch("semicolons");
    // The repository's trials, and the same as Excel saves them in a German locale.
    let commas = PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../data/pendulum-trials.csv"
    ));
    let text = std::fs::read_to_string(&commas).unwrap();
    let excel = dir.join("trials-excel.csv");
    std::fs::write(&excel, text.replace(',', ";").replace('.', ",")).unwrap();
    let json = |p: &PathBuf| {
        let o = dynlab(&["analyze", "pendulum-g", p.to_str().unwrap(), "--json"]);
        // Before: "unknown unit 'ft];sigma_L [in'".
        assert!(o.status.success(), "{}: {}", p.display(), o.stderr);
        serde_json::from_str::<serde_json::Value>(&o.stdout).unwrap()
    };
    let (a, b) = (json(&excel), json(&commas));
    assert_eq!(a, b);
    assert!(
        a["regression"]["g"]
            .as_f64()
            .is_some_and(|g| (g - 9.8).abs() < 0.3)
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn a_table_with_two_columns_of_one_name_is_refused_naming_it() {
    let dir = scratch("duplicate");
    let path = dir.join("two-L.csv");
    // Before: accepted, the first L read and the second ignored.
    std::fs::write(&path, "L [m],T [s],L [ft]\n2,2.84,6.56\n3,3.47,9.84\n").unwrap();
    let p = path.to_str().unwrap();
    let says = [p, "the column 'L' twice", "columns 1 and 3"];
    refused(&["analyze", "pendulum-g", p], &says);
    refused(
        &["fit", p, "--model", "line", "--x", "L", "--y", "T"],
        &says,
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn results_that_are_not_finite_are_an_error_not_an_answer() {
    // Before: exit 0 with `max_piston_accel -inf`, `top_speed NaN`.
    for (args, says) in [
        (
            ["run", "slider-crank", "--set", "omega0=1e200"],
            "max_piston_accel comes out -inf m/s²",
        ),
        (
            ["run", "stacked-balls", "--set", "h=1e308"],
            "top_speed comes out NaN m/s",
        ),
    ] {
        let o = dynlab(&args);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {}", o.stderr);
        assert!(o.stderr.contains(says), "{args:?}: {}", o.stderr);
        assert!(
            o.stdout.is_empty(),
            "nothing printed as a result: {}",
            o.stdout
        );
    }
}

#[test]
fn a_parameter_estimated_twice_is_refused_before_the_fit() {
    let swing = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data/swing.csv");
    refused(
        &[
            "fit",
            swing,
            "--activity",
            "pendulum-g",
            "--estimate",
            "g,g",
            "--x",
            "t",
            "--y",
            "theta",
        ],
        &["estimate", "g is named twice"],
    );
}
