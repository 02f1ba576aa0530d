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
                let a = ModelActivity::new(model).expect("the name store has room");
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
