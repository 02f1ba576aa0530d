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
    /// Print the equations of motion as LaTeX (for a [lagrangian] model: the derived,
    /// simplified equations) instead of running it.
    #[arg(long)]
    latex: bool,
    /// Print each state's rate (the right sides, the accelerations) at one state and
    /// time instead of running: --at "theta=0.3,thetadot=1,t=2" (units optional, SI
    /// assumed; states not named at their initial values, t at 0; parameters from --set).
    #[arg(long, value_name = "NAME=VALUE,..")]
    at: Option<String>,
    /// Parameters, numerics and outputs, as for `run`.
    #[command(flatten)]
    opts: RunOptions,
}

pub(crate) fn solve(args: &SolveArgs) -> Result<(), Failure> {
    let name = args.file.display().to_string();
    let text =
        crate::limits::read_text(&args.file, crate::limits::MAX_MODEL_BYTES, "the model file")?;
    let model = ModelActivity::load(&text).map_err(|e| Failure::Input(e.render(&name)))?;
    if args.show {
        show(model);
        return Ok(());
    }
    if args.latex {
        for line in latex_equations(model.model()) {
            println!("{line}");
        }
        return Ok(());
    }
    if let Some(at) = &args.at {
        return rates_at(model, at, &args.opts);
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

/// `--at`: the right sides at one state, one per line with units (or as JSON).
fn rates_at(model: &ModelActivity, at: &str, opts: &RunOptions) -> Result<(), Failure> {
    let runs = crate::output::run_params(model, &opts.set, &[])?;
    let Some((_, params)) = runs.into_iter().next() else {
        return Err(Failure::Input("--at: no parameters".into()));
    };
    let rates = model.rates_at(&params, at).map_err(Failure::Input)?;
    if opts.json {
        let out: serde_json::Map<String, serde_json::Value> = rates
            .iter()
            .map(|(lhs, v, unit)| (lhs.clone(), serde_json::json!({"value": v, "unit": unit})))
            .collect();
        println!("{}", serde_json::Value::Object(out));
        return Ok(());
    }
    println!("At {at} (other states at their initial values, t = 0 s unless given):");
    for (lhs, v, unit) in rates {
        println!("  {lhs} = {} {unit}", dynlab_activities::param::fmt_num(v));
    }
    Ok(())
}

/// The model's equations as LaTeX, one per line: derived ones for a Lagrangian model,
/// the typed ones otherwise.
fn latex_equations(m: &dynlab_model::Model) -> Vec<String> {
    use dynlab_model::simplify::{latex, latex_name};
    if m.lagrange.is_some() || m.coupled.is_some() {
        return m.derived_latex();
    }
    m.equations
        .iter()
        .filter(|e| !e.implicit)
        .map(|e| {
            // x'' is written as the acceleration of x, x' as its rate.
            let lhs = match e.lhs.strip_suffix("''") {
                Some(q) => latex_name(&format!("{q}''")),
                None => format!(r"\dot{{{}}}", latex_name(e.lhs.trim_end_matches('\''))),
            };
            format!("{lhs} = {}", latex(&e.rhs.expr))
        })
        .collect()
}

/// The options of `dynlab check`.
#[derive(clap::Args)]
pub(crate) struct CheckArgs {
    /// Your model file: typed [equations] (explicit, or implicit in the accelerations) or
    /// a [lagrangian].
    file: PathBuf,
    /// What to check against: another model file (a [lagrangian] one derives the
    /// equations from T and V), or a built-in activity id.
    #[arg(long, value_name = "ACTIVITY|FILE")]
    against: String,
    /// Number of random points (states, times, parameters) to compare at, 1 to 100000.
    #[arg(long, default_value = "1000", value_parser = crate::limits::check_samples)]
    samples: usize,
    /// Print the report as JSON.
    #[arg(long)]
    json: bool,
}

fn load_model(path: &std::path::Path) -> Result<dynlab_model::Model, Failure> {
    let name = path.display().to_string();
    let text = crate::limits::read_text(path, crate::limits::MAX_MODEL_BYTES, "the model file")?;
    dynlab_model::Model::parse(&text).map_err(|e| Failure::Input(e.render(&name)))
}

/// The reference named by `--against`: a file when one exists there, else a built-in
/// activity's model.
fn reference(against: &str) -> Result<(String, dynlab_model::Model), Failure> {
    let path = std::path::Path::new(against);
    if path.exists() {
        return Ok((against.to_string(), load_model(path)?));
    }
    if let Some(text) = dynlab_model::builtin::builtin_model(against) {
        let model = dynlab_model::Model::parse(text)
            .map_err(|e| Failure::Run(format!("the built-in model of {against}: {e}")))?;
        return Ok((format!("{against} (the activity's equations)"), model));
    }
    let ids: Vec<&str> = dynlab_model::builtin::builtin_ids().collect();
    let hint = dynlab_activities::param::closest(against, &ids)
        .map(|c| format!("did you mean {c}? "))
        .unwrap_or_default();
    Err(Failure::Input(format!(
        "--against {against}: no such file or activity; {hint}give a model file (e.g. one with a [lagrangian] section) or an activity: {}",
        ids.join(", ")
    )))
}

pub(crate) fn check(args: &CheckArgs) -> Result<(), Failure> {
    let yours = load_model(&args.file)?;
    let (name, reference) = reference(&args.against)?;
    let opts = dynlab_model::check::CheckOptions {
        samples: args.samples,
        ..Default::default()
    };
    let report = dynlab_model::check::check(&yours, &reference, &opts)
        .map_err(|e| Failure::Input(format!("--against {}: {e}", args.against)))?;
    if args.json {
        println!(
            "{}",
            serde_json::to_string_pretty(&report).map_err(|e| Failure::Run(e.to_string()))?
        );
    } else {
        println!("{} against {name}:", args.file.display());
        print!("{report}");
    }
    if report.agree {
        Ok(())
    } else {
        Err(Failure::Run(format!(
            "{} disagrees with {name}",
            args.file.display()
        )))
    }
}
