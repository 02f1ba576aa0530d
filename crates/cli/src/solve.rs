//! `dynlab solve FILE`: a model file run like a built-in activity. The file is read and
//! checked by `dynlab-model` (errors print as `FILE:line:column: message` with the line
//! and a caret); the run itself is `dynlab run`'s, so every option means the same.

use crate::{Failure, RunOptions, run_activity, show};
use dynlab_model::ModelActivity;
use std::path::PathBuf;

/// The options of `dynlab solve`: those of `dynlab run`, with a model file in place of
/// the activity id.
#[derive(clap::Args)]
pub(crate) struct SolveArgs {
    /// The model file (TOML; see docs/models.md and the examples in models/). An initial
    /// value written with a unit (`R = "0.75 m"`) is also the parameter R0: `--set R0=80cm`.
    file: PathBuf,
    /// Print the model (its equations, parameters and results) instead of running it.
    #[arg(long)]
    show: bool,
    /// Parameters, numerics and outputs, as for `run`.
    #[command(flatten)]
    opts: RunOptions,
}

pub(crate) fn solve(args: &SolveArgs) -> Result<(), Failure> {
    let name = args.file.display().to_string();
    let text = std::fs::read_to_string(&args.file)
        .map_err(|e| Failure::Input(format!("cannot read the model file {name}: {e}")))?;
    let model = ModelActivity::load(&text).map_err(|e| Failure::Input(e.render(&name)))?;
    if args.show {
        show(model);
        return Ok(());
    }
    if model.model().scene.is_empty()
        && let Some(path) = &args.opts.animate
    {
        return Err(Failure::Input(format!(
            "--animate {}: the model has no [[scene]] to draw",
            path.display()
        )));
    }
    run_activity(model, &args.opts, Some(model))
}
