//! Issue 18, item 1, through the real binary: the model files of the issue's findings
//! either finish at once or are refused with the field and the limit. Each run is
//! guarded (killed after a generous time, its memory capped) so that a regression fails
//! the test instead of taking the machine with it.

use std::path::{Path, PathBuf};
use std::process::{Command, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// How long a run may take before it counts as hung (the machine is shared and noisy;
/// the fixed runs take well under a second).
const HANG: Duration = Duration::from_secs(30);

struct Run {
    status: ExitStatus,
    stdout: String,
    stderr: String,
    took: Duration,
}

fn scratch(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "dynlab-budgets-model-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("a scratch directory");
    dir
}

fn write(dir: &Path, name: &str, text: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, text).expect("writable");
    path.display().to_string()
}

/// Runs `dynlab args` with its output in files (a pipe would fill and stall a big
/// `--show`), at most [`HANG`] and 4 GB of address space.
fn dynlab(dir: &Path, args: &[&str]) -> Run {
    let (out, err) = (dir.join("stdout"), dir.join("stderr"));
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_dynlab"));
    cmd.args(args)
        .stdin(Stdio::null())
        .stdout(std::fs::File::create(&out).expect("a file"))
        .stderr(std::fs::File::create(&err).expect("a file"));
    #[cfg(unix)]
    {
        use std::os::unix::process::CommandExt;
        // SAFETY: setrlimit is async-signal-safe, the one call made between fork and
        // exec.
        unsafe {
            cmd.pre_exec(|| {
                let cap = libc::rlimit {
                    rlim_cur: 4 << 30,
                    rlim_max: 4 << 30,
                };
                libc::setrlimit(libc::RLIMIT_AS, &cap);
                Ok(())
            });
        }
    }
    let start = Instant::now();
    let mut child = cmd.spawn().expect("runs");
    let status = loop {
        if let Some(status) = child.try_wait().expect("waits") {
            break status;
        }
        if start.elapsed() > HANG {
            let _ = child.kill();
            let _ = child.wait();
            panic!("dynlab {args:?} still running after {HANG:?}");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    Run {
        status,
        stdout: std::fs::read_to_string(&out).unwrap_or_default(),
        stderr: std::fs::read_to_string(&err).unwrap_or_default(),
        took: start.elapsed(),
    }
}

fn nest(f: &str, depth: usize, inner: &str) -> String {
    let mut s = inner.to_string();
    for _ in 0..depth {
        s = format!("{f}({s})");
    }
    s
}

fn one_coordinate(t: &str) -> String {
    format!(
        "[model]\nid = \"b\"\n[state]\nx = 0.1\n[lagrangian]\ncoordinates = [\"x\"]\nT = \"{t}\"\nV = \"x^2/2\"\n"
    )
}

/// n coordinates, every pair coupled: T = Σ q̇ᵢ² + (Σ q̇ᵢ)² + (Σ cos qᵢ q̇ᵢ)²/2 +
/// (Σ sin qᵢ q̇ᵢ)²/2, V = Σ cos qᵢ.
fn coupled(n: usize) -> String {
    let q: Vec<String> = (0..n).map(|i| format!("q{i}x")).collect();
    let each =
        |f: &dyn Fn(&String) -> String, sep: &str| q.iter().map(f).collect::<Vec<_>>().join(sep);
    let join = |f: &dyn Fn(&String) -> String| each(f, " + ");
    format!(
        "[model]\nid = \"coupled\"\n[state]\n{}\n[lagrangian]\ncoordinates = [{}]\nT = \"{} + ({})^2 + ({})^2/2 + ({})^2/2\"\nV = \"{}\"\n",
        q.iter()
            .map(|q| format!("{q} = \"0.1\""))
            .collect::<Vec<_>>()
            .join("\n"),
        each(&|q| format!("\"{q}\""), ", "),
        join(&|q| format!("{q}dot^2")),
        join(&|q| format!("{q}dot")),
        join(&|q| format!("cos({q})*{q}dot")),
        join(&|q| format!("sin({q})*{q}dot")),
        join(&|q| format!("cos({q})")),
    )
}

#[test]
fn issue_18_tan_nested_deep_in_t_shows_and_checks_at_once() {
    // Was: time and memory doubling per level (17 levels: 6.6 s, 640 MB; 30 levels:
    // until the process died).
    let dir = scratch("tan");
    for depth in [17, 30] {
        let file = write(
            &dir,
            &format!("tan{depth}.toml"),
            &one_coordinate(&nest("tan", depth, "xdot")),
        );
        let r = dynlab(&dir, &["solve", &file, "--show"]);
        assert!(r.status.success(), "{}", r.stderr);
        assert!(
            r.stdout.contains("derived by Lagrange's equations"),
            "{}",
            r.stdout
        );
        assert!(
            r.stdout
                .contains("shown as derived, not simplified: simplifying them would take more than dynlab's limit of 1 000 000 operations for one, 4 000 000 for all"),
            "{}",
            r.stdout
        );
        let r = dynlab(&dir, &["solve", &file, "--latex"]);
        assert!(r.status.success(), "{}", r.stderr);
        // Checked against itself: it agrees (or says why points could not be compared),
        // and says so at once.
        let r = dynlab(&dir, &["check", &file, "--against", &file]);
        assert!(r.status.code().is_some_and(|c| c <= 2), "{}", r.stderr);
        assert!(!(r.stdout.is_empty() && r.stderr.is_empty()));
        eprintln!("tan nested {depth} deep: check took {:?}", r.took);
    }
}

#[test]
fn issue_18_cos_nested_390_deep_shows_that_it_is_too_big_to_show() {
    // Was: 34 s of CPU simplifying ∂L/∂x for the statement.
    let dir = scratch("cos");
    let file = write(
        &dir,
        "cos390.toml",
        &one_coordinate(&format!("xdot^2/2 + {}", nest("cos", 390, "x"))),
    );
    let r = dynlab(&dir, &["solve", &file, "--show"]);
    assert!(r.status.success(), "{}", r.stderr);
    assert!(
        r.stdout.contains(
            "operations, too many to show (at most 20 000); they are solved all the same"
        ),
        "{}",
        r.stdout
    );
    let r = dynlab(&dir, &["solve", &file, "--latex"]);
    assert!(r.status.success(), "{}", r.stderr);
    assert!(
        r.stdout.starts_with("% the derived equations have"),
        "{}",
        r.stdout
    );
    let r = dynlab(&dir, &["check", &file, "--against", &file]);
    assert!(r.status.success(), "{}{}", r.stdout, r.stderr);
    assert!(r.stdout.contains("agree"), "{}", r.stdout);
    // In a velocity it would be differentiated twice: refused, naming T and the limit.
    let file = write(
        &dir,
        "cos390v.toml",
        &one_coordinate(&nest("cos", 390, "xdot")),
    );
    let r = dynlab(&dir, &["solve", &file]);
    assert_eq!(r.status.code(), Some(2), "{}", r.stderr);
    assert!(
        r.stderr.contains("lagrangian.T: ∂L/∂xdot has")
            && r.stderr.contains("dynlab differentiates at most 2000"),
        "{}",
        r.stderr
    );
}

#[test]
fn issue_18_forty_coupled_coordinates_are_refused_at_once() {
    // Was: 21 s and 240 MB to load; `dynlab check` ran past 120 s.
    let dir = scratch("forty");
    let file = write(&dir, "forty.toml", &coupled(40));
    let message =
        "lagrangian.coordinates: 40 coordinates; dynlab derives the equations of at most 24";
    for args in [
        vec!["solve", &file[..]],
        vec!["solve", &file[..], "--show"],
        vec!["check", &file[..], "--against", &file[..]],
    ] {
        let r = dynlab(&dir, &args);
        assert_eq!(r.status.code(), Some(2), "{args:?}: {}", r.stderr);
        assert!(r.stderr.contains(message), "{args:?}: {}", r.stderr);
    }
}

#[test]
fn the_largest_accepted_model_is_checked_at_once() {
    // 24 coordinates, all coupled, its derivation near the work limit.
    let dir = scratch("largest");
    let file = write(&dir, "largest.toml", &coupled(24));
    let r = dynlab(
        &dir,
        &["check", &file, "--against", &file, "--samples", "1000"],
    );
    assert!(r.status.success(), "{}{}", r.stdout, r.stderr);
    assert!(
        r.stdout
            .contains("agree: your equations are the reference's"),
        "{}",
        r.stdout
    );
    eprintln!("24 coupled coordinates: dynlab check took {:?}", r.took);
    let r = dynlab(&dir, &["solve", &file, "--show"]);
    assert!(r.status.success(), "{}", r.stderr);
    eprintln!(
        "24 coupled coordinates: dynlab solve --show took {:?}",
        r.took
    );
}
