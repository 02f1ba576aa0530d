//! `dynlab solve FILE`: a model file run like a built-in activity. The file is read and
//! checked by `dynlab-model` (errors print as `FILE:line:column: message` with the line
//! and a caret); the run itself is `dynlab run`'s, so every option means the same.

use crate::{Failure, RunArgs, run_activity, show};
use dynlab_model::ModelActivity;
use std::path::PathBuf;

/// The options of `dynlab solve`: those of `dynlab run`, with a model file in place of
/// the activity id.
#[derive(clap::Args)]
pub(crate) struct SolveArgs {
    /// The model file (TOML; see docs/models.md and the examples in models/).
    file: PathBuf,
    /// Print the model (its equations, parameters and results) instead of running it.
    #[arg(long)]
    show: bool,
    /// Set a parameter, with or without a unit: `--set k=12`, `--set R0=80cm`
    /// (an initial value written as a number, `R = "0.75 m"`, is the parameter `R0`).
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Integration method: euler, heun, midpoint, rk4, bs23, dopri5, dop853, verlet.
    #[arg(long, default_value = "dop853")]
    method: String,
    /// Fixed step (s, or with a unit: 1ms). Fixed-step methods default to 1e-3 s.
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<String>,
    /// Relative tolerance of adaptive methods.
    #[arg(long, default_value_t = 1e-12, allow_hyphen_values = true)]
    rtol: f64,
    /// Absolute tolerance of adaptive methods.
    #[arg(long, default_value_t = 1e-12, allow_hyphen_values = true)]
    atol: f64,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the time series (t, states, outputs) to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// One more run from these initial values, e.g. --ic "R0=0.3,thetadot0=5".
    #[arg(long = "ic", value_name = "NAME=V,..")]
    ic: Vec<String>,
    /// Time series on N equally spaced times instead of the step points.
    #[arg(long, value_name = "N")]
    samples: Option<usize>,
    /// Write every plot as DIR/<plot id>.svg and DIR/<plot id>.png.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    /// Write a workbook: results, parameters, time series, a chart of the main plot.
    #[arg(long, value_name = "FILE.xlsx")]
    xlsx: Option<PathBuf>,
    /// Write the model's scene as an animated GIF.
    #[arg(long, value_name = "FILE.gif")]
    animate: Option<PathBuf>,
    /// Playback speed of --animate (1 = real time).
    #[arg(long, value_name = "X", allow_hyphen_values = true)]
    speed: Option<f64>,
    /// Frames per second of --animate, 1 to 50.
    #[arg(
        long,
        value_name = "N",
        default_value_t = 25.0,
        allow_hyphen_values = true
    )]
    fps: f64,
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
        && let Some(path) = &args.animate
    {
        return Err(Failure::Input(format!(
            "--animate {}: the model has no [[scene]] to draw",
            path.display()
        )));
    }
    let run = RunArgs {
        activity: model.model().id.clone(),
        set: args.set.clone(),
        method: args.method.clone(),
        dt: args.dt.clone(),
        rtol: args.rtol,
        atol: args.atol,
        json: args.json,
        csv: args.csv.clone(),
        ic: args.ic.clone(),
        samples: args.samples,
        plot: args.plot.clone(),
        xlsx: args.xlsx.clone(),
        animate: args.animate.clone(),
        speed: args.speed,
        fps: args.fps,
    };
    run_activity(model, &run)
}
