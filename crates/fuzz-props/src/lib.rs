//! # dynlab-fuzz-props: what must hold for any input
//!
//! One function per fuzz target. Each takes arbitrary bytes, feeds them to the part of
//! dynlab that reads untrusted input, and panics if a property fails: no panic inside
//! dynlab, parsed numbers finite, refusals naming their field, results in range.
//!
//! The fuzzers (`fuzz/fuzz_targets/*.rs`, cargo-fuzz on nightly) call these functions on
//! generated inputs. When one finds a failure, its input is copied into
//! `fuzz/regressions/<target>/` *before* the fix, and `cargo test` (this crate's
//! `tests/regressions.rs`, stable toolchain, part of the README's test command) replays
//! every file there for ever after.

use dynlab_activities::all;
use dynlab_activities::units::{Dimension, parse_quantity};

/// `parse_quantity` for every dimension and `Params::set_text` for every parameter of an
/// activity (the first byte picks them): parsed values are finite, refusals name the
/// parameter.
pub fn units(data: &[u8]) {
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let Ok(text) = std::str::from_utf8(rest) else {
        return;
    };
    let dim = Dimension::ALL[pick as usize % Dimension::ALL.len()];
    if let Ok(v) = parse_quantity(text, dim) {
        assert!(v.is_finite(), "{text:?} parsed to {v}");
    }
    let activities = all();
    let a = activities[pick as usize % activities.len()];
    let mut p = a.defaults();
    for spec in a.params() {
        if let Err(e) = p.set_text(spec.name, text) {
            assert_eq!(e.field, spec.name);
        }
    }
    let _ = a.check(&p);
}

/// Any bytes as the body of `POST /api/activities/{id}/run` (the first byte picks the
/// activity): a refusal is a 4xx, an accepted request passes the activity's check.
pub fn run_request(data: &[u8]) {
    let Some((&pick, body)) = data.split_first() else {
        return;
    };
    let activities = all();
    let a = activities[pick as usize % activities.len()];
    match dynlab_web::RunRequest::parse(a, body) {
        Ok(req) => {
            assert!(req.numerics.samples.is_some_and(|n| n >= 2));
            assert!(a.check(&req.params).is_ok());
        }
        Err(e) => assert!(e.status.is_client_error(), "{e:?}"),
    }
}

/// Any bytes as the body of `POST /api/fit` (a table of columns, the two picked and a
/// curve model): never a panic; an answer has only finite numbers (every parameter, its
/// σ, s, every residual and the curve: JSON `null` is how a non-finite number would show);
/// a refusal is a 4xx.
pub fn fit_request(data: &[u8]) {
    match dynlab_web::fit_json(data) {
        Ok(answer) => {
            fn all_finite(v: &serde_json::Value) -> bool {
                match v {
                    serde_json::Value::Null => false,
                    serde_json::Value::Number(n) => n.as_f64().is_some_and(f64::is_finite),
                    serde_json::Value::Array(items) => items.iter().all(all_finite),
                    serde_json::Value::Object(map) => {
                        map.iter().all(|(k, v)| k == "model" || all_finite(v))
                    }
                    _ => true,
                }
            }
            for key in ["params", "s", "dof", "residuals", "curve"] {
                assert!(all_finite(&answer[key]), "{key} in {answer}");
            }
        }
        Err(e) => assert!(e.status.is_client_error(), "{e:?}"),
    }
}

/// Any text as a measurement table, analysed as pendulum trials and as drop tests: every
/// number reported finite (g positive, σ ≥ 0, e in [0, 1]); no two columns of one name;
/// and a comma-separated table read the same with semicolons in place of its commas (the
/// way spreadsheets in decimal-comma locales save it), and the other way round.
pub fn table(data: &[u8]) {
    use dynlab_analysis::measure::{pendulum, restitution, trials_from};
    use dynlab_analysis::table::Table;
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    // A semicolon-separated header (no commas, tabs or quotes anywhere): the file reads
    // as it does with commas.
    let header = text
        .lines()
        .find(|l| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    if header.is_some_and(|h| h.contains(';')) && !text.contains([',', '\t', '"']) {
        let commas = text.replace(';', ",");
        assert_eq!(
            Table::parse(text).ok(),
            Table::parse(&commas).ok(),
            "{text:?} and {commas:?}"
        );
    }
    let Ok(table) = Table::parse(text) else {
        return;
    };
    // Quotes and tabs excepted: a quoted cell may hold a comma, and a tab-separated
    // file's cells may too.
    if !text.contains([';', '\t', '"']) {
        let semicolons = text.replace(',', ";");
        assert_eq!(
            Table::parse(&semicolons).as_ref(),
            Ok(&table),
            "{semicolons:?}"
        );
    }
    for (j, c) in table.columns.iter().enumerate() {
        assert!(
            c.name.is_empty()
                || !table.columns[..j]
                    .iter()
                    .any(|d| d.name.eq_ignore_ascii_case(&c.name)),
            "two columns named {:?}",
            c.name
        );
    }
    let finite = |v: f64| v.is_finite();
    if let Ok(trials) = trials_from(&table)
        && trials.len() <= 16
        && let Ok(a) = pendulum(&trials)
    {
        for t in &a.trials {
            assert!(t.g_corrected.is_finite() && t.g_corrected > 0.0, "{t:?}");
            assert!(
                finite(t.g_small) && finite(t.sigma_g) && t.sigma_g >= 0.0,
                "{t:?}"
            );
        }
        if let Some((g, s)) = a.weighted_mean {
            assert!(
                finite(g) && finite(s) && s >= 0.0,
                "weighted mean {g} ± {s}"
            );
        }
        if let Some(r) = a.regression {
            let all = [
                r.slope,
                r.sigma_slope,
                r.intercept,
                r.sigma_intercept,
                r.g,
                r.sigma_g,
            ];
            assert!(all.into_iter().all(finite) && r.g > 0.0, "{r:?}");
        }
    }
    if let Ok(balls) = restitution(&table) {
        for b in &balls {
            assert!((0.0..=1.0).contains(&b.e), "{b:?}");
            assert!(b.drops.iter().all(|e| (0.0..=1.0).contains(e)), "{b:?}");
            assert!(b.sigma.is_none_or(|s| finite(s) && s >= 0.0), "{b:?}");
        }
    }
}

/// Any text as a video project file (what `dynlab fit` reads when a `.dynlab-video.json`
/// is given): a refusal names its field; an accepted project gives, for every track with
/// marked frames, a table with one row per frame and every cell a finite number.
pub fn project(data: &[u8]) {
    use dynlab_analysis::project::VideoProject;
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let p = match VideoProject::parse(text) {
        Ok(p) => p,
        Err(e) => return assert!(!e.field.is_empty(), "{e:?}"),
    };
    assert!(p.fps > 0.0 && p.fps.is_finite());
    for tr in &p.tracks {
        match p.table(Some(&tr.name)) {
            Ok(t) => {
                // Names match case-insensitively, so a later track may share the table of
                // an earlier one with the same name: compare with the track it found.
                let found = p.track(Some(&tr.name)).expect("the track was just found");
                assert_eq!(t.rows(), found.points.len());
                for c in &t.columns {
                    for cell in &c.cells {
                        let v: f64 = cell.parse().expect("a number");
                        assert!(v.is_finite(), "{}: {cell}", c.name);
                    }
                }
            }
            Err(e) => assert!(!e.field.is_empty(), "{e:?}"),
        }
    }
}

/// Up to 48 arbitrary points for a curve model (the first byte picks it, and with its
/// top bit set the points are little-endian f64 pairs, reaching 1e308, else f32 pairs):
/// a fit reports only finite numbers (parameters, σ ≥ 0, s, residuals).
pub fn fit(data: &[u8]) {
    use dynlab_analysis::fit::{Model, fit};
    let Some((&pick, rest)) = data.split_first() else {
        return;
    };
    let values: Vec<f64> = if pick & 0x80 == 0 {
        rest.chunks_exact(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]) as f64)
            .take(96)
            .collect()
    } else {
        rest.chunks_exact(8)
            .map(|c| f64::from_le_bytes([c[0], c[1], c[2], c[3], c[4], c[5], c[6], c[7]]))
            .take(96)
            .collect()
    };
    let n = values.len() / 2;
    let (x, y) = values.split_at(n);
    let model = match (pick & 0x7f) % 6 {
        0 => Model::Line,
        1 => Model::Poly(2),
        2 => Model::Poly(5),
        3 => Model::Sine,
        _ => Model::DampedSine,
    };
    if let Ok(f) = fit(model, x, &y[..n]) {
        for p in &f.params {
            assert!(
                p.value.is_finite() && p.sigma.is_finite() && p.sigma >= 0.0,
                "{p:?}"
            );
        }
        assert!(f.s.is_finite() && f.s >= 0.0, "s = {}", f.s);
        assert!(f.residuals.iter().all(|r| r.is_finite()), "{f:?}");
    }
}

/// Any text as a model file (typed equations or a Lagrangian, whose derivation and
/// simplification run while it loads) and as an expression: an error carries a position
/// inside the text.
pub fn model(data: &[u8]) {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    if let Err(e) = dynlab_model::expr::Expr::parse(text) {
        assert!(e.span.start <= text.len(), "{e:?}");
    }
    match dynlab_model::Model::parse(text) {
        Ok(m) => {
            // What the statement shows is computed (the derived equations simplified),
            // and the right-hand side compiles (outputs substituted).
            let _ = m.to_string();
            let _ = m.system(&m.default_values());
        }
        Err(e) => assert!(
            e.line >= 1 && e.column >= 1 && !e.message.is_empty(),
            "{e:?}"
        ),
    }
}
