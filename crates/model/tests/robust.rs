//! No input makes the loader or the parser panic: arbitrary expression text, and the
//! example model with characters deleted or replaced anywhere. Whatever is accepted runs
//! or fails with an error, never a panic or a NaN result.

use dynlab_activities::{Activity, Numerics, ResultValue};
use dynlab_model::expr::Expr;
use dynlab_model::{Model, ModelActivity};
use proptest::prelude::*;

const EXAMPLE: &str = include_str!("../../../models/damped-oscillator.toml");

proptest! {
    #![proptest_config(ProptestConfig::with_cases(2000))]

    #[test]
    fn expressions_parse_or_refuse_and_print_back(text in "[a-z0-9 +*/^().,eE_-]{0,24}") {
        if let Ok(e) = Expr::parse(&text) {
            // What is printed parses to the same tree (printed again identically).
            let printed = e.to_string();
            let again = Expr::parse(&printed).expect("printed expressions parse");
            prop_assert_eq!(again.to_string(), printed);
        }
    }

    #[test]
    fn a_damaged_model_file_is_refused_or_runs(at in 0usize..EXAMPLE.len(), len in 0usize..4, with in "[ \"'=a-z0-9\\[\\]{}.\n*/^-]{0,2}") {
        let mut text = EXAMPLE.to_string();
        let start = (0..=at).rev().find(|&i| text.is_char_boundary(i)).unwrap_or(0);
        let mut end = (start + len).min(text.len());
        while !text.is_char_boundary(end) {
            end += 1;
        }
        text.replace_range(start..end, &with);
        match Model::parse(&text) {
            Err(e) => {
                prop_assert!(e.line >= 1 && e.column >= 1);
                prop_assert!(!e.message.is_empty());
                let _ = e.render("m.toml");
            }
            Ok(model) => {
                let a = ModelActivity::new(model);
                let p = a.defaults();
                let n = Numerics { samples: Some(20), ..Numerics::default() };
                if let Ok(out) = a.run(&p, &n) {
                    for (k, v) in &out.results {
                        if let ResultValue::Number(x) = v {
                            prop_assert!(x.is_finite(), "{} = {}", k, x);
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn deep_expressions_are_refused_or_run_within_a_small_stack() {
    // The server computes on threads with 2 MB stacks; every pass over an expression
    // recurses once per level. Accepted models must run there; deeper ones are refused
    // with a message, not a stack overflow.
    let chain = |n: usize| {
        let mut t =
            String::from("[model]\nid = \"chain\"\n[state]\nx = 1\n[outputs]\no0 = \"x + 1\"\n");
        for i in 1..n {
            t += &format!("o{i} = \"o{}*1.0001 + 1\"\n", i - 1);
        }
        t += &format!(
            "[equations]\n\"x'\" = \"-x + o{}*1e-9\"\n[results]\nmax = [\"o{}\"]\n",
            n - 1,
            n - 1
        );
        t
    };
    let sum = |n: usize| {
        format!(
            "[model]\nid = \"sum\"\n[state]\nx = 1\n[equations]\n\"x'\" = \"-({})/{n}\"\n",
            vec!["x"; n].join(" + ")
        )
    };
    let nested = |n: usize| {
        format!(
            "[model]\nid = \"nest\"\n[state]\nx = 1\n[equations]\n\"x'\" = \"-{}x{}\"\n",
            "(".repeat(n),
            ")".repeat(n)
        )
    };
    // A Lagrangian whose T, outputs substituted, is as deep as its size limit allows.
    let deep_t = {
        let mut t = String::from(
            "[model]\nid = \"deep-t\"\n[state]\nq = 0.1\n[outputs]\no0 = \"qdot^2/2\"\n",
        );
        for i in 1..990 {
            t += &format!("o{i} = \"-o{}\"\n", i - 1);
        }
        t += "[lagrangian]\ncoordinates = [\"q\"]\nT = \"o989 + q^2\"\n";
        t
    };
    let cases = [
        (deep_t, true),
        (chain(600), true),
        (chain(1600), false),
        (sum(300), true),
        (sum(5000), false),
        (nested(300), true),
        (nested(3000), false),
    ];
    for (k, (text, accepted)) in cases.into_iter().enumerate() {
        let handle = std::thread::Builder::new()
            .stack_size(2 << 20)
            .spawn(move || match ModelActivity::load(&text) {
                Ok(a) => {
                    let out = a.run(&a.defaults(), &Numerics::default());
                    assert!(out.is_ok(), "{:?}", out.err());
                    true
                }
                Err(e) => {
                    assert!(
                        e.message.contains("deep") || e.message.contains("nested"),
                        "{}",
                        e.message
                    );
                    false
                }
            })
            .unwrap();
        assert_eq!(
            handle.join().expect("no stack overflow"),
            accepted,
            "case {k}"
        );
    }
}
