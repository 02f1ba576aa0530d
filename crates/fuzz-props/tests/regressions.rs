//! Every input the fuzzers ever failed on (and a few written by hand to the same end),
//! replayed through the same properties: `fuzz/regressions/<target>/<file>`.

use std::path::Path;

fn replay(target: &str, check: fn(&[u8])) -> usize {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../fuzz/regressions")
        .join(target);
    let mut n = 0;
    let mut entries: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("{}: {e}", dir.display()))
        .filter_map(Result::ok)
        .map(|e| e.path())
        .filter(|p| p.is_file() && p.file_name().is_some_and(|n| n != "README.md"))
        .collect();
    entries.sort();
    for path in entries {
        let data = std::fs::read(&path).expect("readable");
        // A panic names the file that caused it.
        let result = std::panic::catch_unwind(|| check(&data));
        assert!(result.is_ok(), "{target}: {} fails again", path.display());
        n += 1;
    }
    n
}

#[test]
fn units() {
    assert!(replay("units", dynlab_fuzz_props::units) > 0);
}

#[test]
fn run_request() {
    assert!(replay("run_request", dynlab_fuzz_props::run_request) > 0);
}

#[test]
fn fit_request() {
    assert!(replay("fit_request", dynlab_fuzz_props::fit_request) > 0);
}

#[test]
fn table() {
    assert!(replay("table", dynlab_fuzz_props::table) > 0);
}

#[test]
fn fit() {
    assert!(replay("fit", dynlab_fuzz_props::fit) > 0);
}

#[test]
fn model() {
    assert!(replay("model", dynlab_fuzz_props::model) > 0);
}

#[test]
fn project() {
    assert!(replay("project", dynlab_fuzz_props::project) > 0);
}
