//! Model files and expressions as a new user types them: parsed, names resolved, checked.
//! Must never panic; an error carries a position inside the text.
#![no_main]
use dynlab_model::Model;
use dynlab_model::expr::Expr;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let _ = Expr::parse(text);
    let _ = Model::parse(text);
});
