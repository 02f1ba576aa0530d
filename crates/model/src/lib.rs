//! # dynlab-model: models typed by the user
//!
//! The paper's first task in every activity is "derive the equations of motion"; its
//! students then typed them into spreadsheet cells. Here they type them into a TOML file
//! (see `docs/models.md`) — parameters with units, states with initial values, equations
//! in first- or second-order form, outputs, events, plots and a scene — and the model runs
//! with everything a built-in activity has: [`ModelActivity`] implements
//! [`dynlab_activities::Activity`].
//!
//! The pipeline:
//!
//! 1. [`file`](mod@file): the TOML is read with the byte range of every value.
//! 2. [`expr`]: every expression is parsed by a small recursive-descent parser that keeps
//!    source positions; [`model`] resolves every name (with "did you mean"), matches
//!    equations to states, and reports every error at a line and column of the file.
//! 3. [`compile`]: for a run, the equations (parameters folded in as constants) become
//!    one flat register program, evaluated with no lookups and no allocation.
//! 4. [`run`]: the core integrates the compiled system; maxima are located with peak
//!    events built from the symbolic derivative of the quantity along the motion, like the
//!    built-in activities do; a value that stops being finite is traced to the operation
//!    and the text that produced it.
//!
//! ```
//! use dynlab_activities::{Activity, Numerics};
//! let text = r#"
//! [model]
//! id = "oscillator"
//! t_end = "2 s"
//! [params]
//! k = "4 N/m"
//! m = "1 kg"
//! [state]
//! x = "0.1 m"
//! xdot = "0 m/s"
//! [equations]
//! "x''" = "-k/m*x"
//! [results]
//! final = ["x"]
//! "#;
//! let a = dynlab_model::ModelActivity::load(text).unwrap();
//! let out = a.run(&a.defaults(), &Numerics::default()).unwrap();
//! let x = out.number("final_x").unwrap();
//! assert!((x - 0.1 * (2.0_f64 * 2.0).cos()).abs() < 1e-10);
//! ```

pub mod builtin;
pub mod check;
pub mod compile;
mod dims;
pub mod expr;
pub mod file;
pub mod limits;
pub mod model;
pub mod run;
pub mod sheet;
pub mod simplify;

pub use model::{Model, ModelError};
pub use run::{CompiledSystem, ModelActivity};
