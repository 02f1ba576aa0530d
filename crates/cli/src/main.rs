//! `dynlab`: the command line of the dynamics lab. A thin layer over the library crates:
//! parse arguments, call [`dynlab_activities`], print.
//!
//! The doc comments of the argument types are clap's `--help` text, written for the
//! terminal: `[lagrangian]` there names a section of a model file, and `<name>` a
//! placeholder, not a link or an HTML tag.
#![allow(rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]

mod analyze;
mod class;
mod limits;
mod output;
mod serve;
mod solve;
mod study;
mod worksheet;

use clap::{Parser, Subcommand};
use dynlab_activities::param::closest;
use dynlab_activities::units::{Dimension, parse_quantity};
use dynlab_activities::{Activity, Numerics, ParamError, ResultValue, all, find, report};
use dynlab_core::Method;
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "dynlab",
    version,
    about = "An interactive dynamics lab: the activities of Interactive Dynamics, solved, checked and explained."
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// List the activities.
    List,
    /// Show an activity: the problem, its parameters (symbol, unit, default, range), its results.
    ///
    /// With --model, print the activity as a model file instead, to edit and run with
    /// `dynlab solve`: `dynlab show spring-throw --model > mine.toml`.
    Show {
        /// Activity id (see `dynlab list`).
        activity: String,
        /// Print the activity's equations as a model file (docs/models.md).
        #[arg(long)]
        model: bool,
    },
    /// Run an activity and print its results; optionally write plots, a workbook, an animation.
    ///
    /// Several initial conditions: each `--ic` is one more run (defaults, then every
    /// `--set`, then that IC), named after its IC ("R0=0.3, thetadot0=5"). Results are
    /// printed per run, `--json` prints an array of the run objects (each with its "run"
    /// name), `--csv FILE` writes FILE-1.csv, FILE-2.csv, …, and the plots, the workbook
    /// (one value column per run) and the animation overlay the runs.
    Run(Box<RunArgs>),
    /// Serve the web app: every activity in the browser, and the classroom (loopback only
    /// unless told).
    Serve(serve::ServeArgs),
    /// Compare integration methods on an activity: errors against a far tighter reference,
    /// observed orders, cost.
    Compare(study::CompareArgs),
    /// What if: run an activity over a grid of one or two parameters, and find the best.
    Sweep(study::SweepArgs),
    /// Analyse an experiment's measurements: g ± σ from pendulum trials, e ± σ from drop tests.
    Analyze(analyze::AnalyzeArgs),
    /// Fit a line, a polynomial, a sinusoid or a damped sinusoid to two columns of a CSV file.
    Fit(analyze::FitArgs),
    /// Run your own model: a TOML file of parameters, states, equations, outputs, events,
    /// plots and a scene (docs/models.md), with every option of `run`.
    Solve(Box<solve::SolveArgs>),
    /// Check your equations of motion: compare them at many random states and parameters
    /// with a reference (a Lagrangian model file, another model file, or an activity).
    ///
    /// Your file may give its equations explicitly ("x''" = "..."), implicitly, linear in
    /// the accelerations as Lagrange's equations come out on paper
    /// ("(M + m)*x'' + m*l*cos(phi)*phi''" = "..."), or as a [lagrangian] (T and V): all
    /// three are checked alike. The states are sampled near the start state, at both
    /// signs and far from it (1/100 to 100 times their scale), the parameters at both
    /// signs unless their range forbids it, so a slip that is right only on one side of
    /// zero (-c*v^2 for -c*v*abs(v)) is refused and the state where it is wrong shown.
    /// Exit status 0: they agree; 1: they disagree; 2: bad input.
    Check(solve::CheckArgs),
    /// Worksheets (docs/worksheets.md): validate one, print a team's key, print a sheet.
    Worksheet(worksheet::WorksheetArgs),
    /// Check a team's answer to one worksheet question: the verdict the web page gives.
    Answer(worksheet::AnswerArgs),
    /// The classroom's database (docs/classroom.md): export a class to a JSON file,
    /// import one into an empty database, list the classes.
    Class(class::ClassArgs),
}

#[derive(clap::Args)]
struct RunArgs {
    /// Activity id (see `dynlab list`).
    activity: String,
    #[command(flatten)]
    opts: RunOptions,
}

/// What `run` and `solve` share: the parameters, numerics and outputs of a run.
#[derive(clap::Args)]
struct RunOptions {
    /// Set a parameter, with or without a unit: `--set k=12`, `--set omega0=3000rpm`.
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
    /// Write the time series (or the activity's table) to this CSV file (with several
    /// --ic: FILE-1.csv, FILE-2.csv, … one per run).
    #[arg(long, value_name = "FILE")]
    csv: Option<std::path::PathBuf>,
    /// One more run from these initial values, e.g. --ic "R0=0.3,thetadot0=5"
    /// (repeatable, up to 20 times; every plot, the workbook and the animation overlay
    /// the runs).
    #[arg(long = "ic", value_name = "NAME=V,..")]
    ic: Vec<String>,
    /// Time series on N equally spaced times (csv, xlsx, plots) instead of the step points;
    /// N from 2 to 1000000, and at most 2000000 over all the runs of --ic.
    #[arg(long, value_name = "N", value_parser = limits::samples)]
    samples: Option<usize>,
    /// Write every plot as DIR/<plot id>.svg and DIR/<plot id>.png (800×560 px).
    #[arg(long, value_name = "DIR")]
    plot: Option<std::path::PathBuf>,
    /// Write a workbook: results, parameters, time series, a chart of the main plot (at
    /// most 2000000 table cells, e.g. 200000 rows of 10 columns).
    #[arg(long, value_name = "FILE.xlsx")]
    xlsx: Option<std::path::PathBuf>,
    /// With --xlsx and --method euler or heun: add the sheets Inputs (one named cell per
    /// parameter, p_<name>) and Integration (one row per step, every cell a live formula
    /// of the row above), so that changing a parameter in the spreadsheet re-runs the
    /// integration. `run` uses the activity's model file (`dynlab show ID --model`).
    #[arg(long, requires = "xlsx")]
    formulas: bool,
    /// Write the motion as an animated GIF (640×480, at most 600 frames: a long motion
    /// gets a lower frame rate at the same speed).
    #[arg(long, value_name = "FILE.gif")]
    animate: Option<std::path::PathBuf>,
    /// Playback speed of --animate (simulated seconds per second; default: the
    /// activity's, e.g. 0.05 for the slider-crank, 1 = real time for the others).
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

/// Why the command failed, and the exit code that says so.
pub(crate) enum Failure {
    /// Bad input (exit 2).
    Input(String),
    /// The computation failed (exit 1).
    Run(String),
}

/// The activity named on the command line: a built-in id, or a model file (a path
/// ending in `.toml`, or any existing file), so `compare`, `sweep` and `run` take a
/// user's model as they take an activity.
fn activity(id: &str) -> Result<&'static dyn Activity, Failure> {
    let path = std::path::Path::new(id);
    if find(id).is_none() && (id.ends_with(".toml") || path.is_file()) {
        let text = limits::read_text(path, limits::MAX_MODEL_BYTES, "the model file")?;
        let model =
            dynlab_model::ModelActivity::load(&text).map_err(|e| Failure::Input(e.render(id)))?;
        return Ok(model);
    }
    find(id).ok_or_else(|| {
        let ids: Vec<&str> = all().iter().map(|a| a.id()).collect();
        let hint = closest(id, &ids)
            .map(|c| format!(" Did you mean '{c}'?"))
            .unwrap_or_default();
        Failure::Input(format!(
            "unknown activity '{id}'.{hint} The activities are: {}",
            ids.join(", ")
        ))
    })
}

fn list() {
    for a in all() {
        println!("{:<20} {}", a.id(), a.summary());
    }
}

fn show(a: &dyn Activity) {
    println!("{} — {}\n", a.id(), a.title());
    println!("{}\n", a.statement());
    println!("Parameters (set with --set NAME=VALUE; units optional, SI assumed):");
    println!(
        "  {:<14} {:<8} {:<10} {:<22} {:<28} meaning",
        "name", "symbol", "unit", "default", "allowed"
    );
    for p in a.params() {
        println!(
            "  {:<14} {:<8} {:<10} {:<22} {:<28} {}",
            p.name,
            p.symbol,
            p.unit(),
            p.default_text(),
            p.range_text(),
            p.meaning
        );
    }
    println!("\nResults:");
    for r in a.results() {
        println!("  {:<24} {:<8} {}", r.key, r.unit, r.meaning);
    }
}

/// Prints the model file of a built-in activity (`dynlab show ID --model`).
fn show_model(id: &str) -> Result<(), Failure> {
    let text = dynlab_model::builtin::builtin_model(id)
        .ok_or_else(|| Failure::Input(format!("activity '{id}' has no model file")))?;
    print!("{text}");
    Ok(())
}

/// A refused parameter is bad input.
fn input(e: ParamError) -> Failure {
    Failure::Input(e.to_string())
}

fn numerics(args: &RunOptions) -> Result<Numerics, Failure> {
    let n = parse_numerics(&args.method, args.dt.as_deref(), args.rtol, args.atol)?;
    Ok(Numerics {
        samples: args.samples,
        ..n
    })
}

/// The numerics the flags `--method --dt --rtol --atol` ask for.
fn parse_numerics(
    method: &str,
    dt: Option<&str>,
    rtol: f64,
    atol: f64,
) -> Result<Numerics, Failure> {
    let method: Method = method
        .parse()
        .map_err(|e| Failure::Input(format!("--method: {e}")))?;
    let dt = match dt {
        Some(text) => Some(
            parse_quantity(text, Dimension::TIME)
                .map_err(|e| Failure::Input(format!("--dt {e}")))?,
        ),
        None if !method.is_adaptive() => Some(1e-3),
        None => None,
    };
    if let Some(dt) = dt
        && dt <= 0.0
    {
        return Err(Failure::Input(format!("--dt must be positive, got {dt} s")));
    }
    for (name, v) in [("--rtol", rtol), ("--atol", atol)] {
        if !(v.is_finite() && v > 0.0) {
            return Err(Failure::Input(format!(
                "{name} must be a positive finite number, got {v}"
            )));
        }
    }
    Ok(Numerics {
        method,
        dt,
        rtol,
        atol,
        samples: None,
        max_steps: None,
        max_seconds: Some(CLI_MAX_SECONDS),
    })
}

/// The wall time one solve may take on the command line (the server allows 10 s): ten
/// minutes, far beyond the 10⁶-step budget of any built-in activity, a bound for a typed
/// model that has gone wrong.
const CLI_MAX_SECONDS: f64 = 600.0;

fn run(args: &RunArgs) -> Result<(), Failure> {
    let a = activity(&args.activity)?;
    // --formulas writes the equations of the activity's model file.
    let model = if args.opts.formulas {
        let text = dynlab_model::builtin::builtin_model(a.id()).ok_or_else(|| {
            Failure::Input(format!(
                "--formulas: activity '{}' has no model file",
                a.id()
            ))
        })?;
        Some(dynlab_model::ModelActivity::load(text).map_err(|e| {
            Failure::Run(format!(
                "the model file of {}: {}",
                a.id(),
                e.render(a.id())
            ))
        })?)
    } else {
        None
    };
    run_activity(a, &args.opts, model)
}

/// Everything `run` does, for any activity (`solve` passes a model file's); `model` is
/// the model whose equations `--formulas` writes.
fn run_activity(
    a: &dyn Activity,
    args: &RunOptions,
    model: Option<&dynlab_model::ModelActivity>,
) -> Result<(), Failure> {
    limits::check_runs(args.ic.len(), args.samples)?;
    let numerics = numerics(args)?;
    numerics
        .check()
        .map_err(|e| Failure::Input(format!("--{e}")))?;
    let mut runs = Vec::new();
    for (name, params) in output::run_params(a, &args.set, &args.ic)? {
        let outcome = a.run(&params, &numerics).map_err(|e| {
            let m = if name.is_empty() {
                e.to_string()
            } else {
                format!("--ic \"{name}\": {e}")
            };
            match e.field() {
                Some(_) => Failure::Input(m),
                None => Failure::Run(m),
            }
        })?;
        outcome.finite(a).map_err(|m| {
            Failure::Run(if name.is_empty() {
                m
            } else {
                format!("--ic \"{name}\": {m}")
            })
        })?;
        runs.push(output::Run {
            name,
            params,
            outcome,
        });
    }
    // Before anything is written: a workbook too large to build is refused.
    if args.xlsx.is_some() {
        limits::check_workbook(&runs)?;
    }
    let mut notes = Vec::new();
    if let Some(path) = &args.csv {
        for (p, r) in output::write_csvs(path, &runs)?.iter().zip(&runs) {
            notes.push(format!(
                "wrote {} ({} rows)",
                p.display(),
                r.outcome.table.rows()
            ));
        }
    }
    if let Some(dir) = &args.plot {
        let n = output::write_plots(dir, a, &numerics, &runs)?;
        notes.push(format!(
            "wrote {n} plots to {} (SVG and PNG)",
            dir.display()
        ));
    }
    if let Some(path) = &args.xlsx {
        let live = match (args.formulas, model) {
            (true, Some(m)) => Some(output::live_sheet(m, &args.set, &args.ic, &numerics)?),
            (true, None) => {
                return Err(Failure::Input(format!(
                    "--formulas: '{}' has no model file to write as formulas",
                    a.id()
                )));
            }
            (false, _) => None,
        };
        output::write_xlsx(path, a, &numerics, &runs, live.as_ref())?;
        notes.push(match &live {
            Some(l) => format!(
                "wrote {} (with the live sheets {} and {}: {} rows of formulas)",
                path.display(),
                l.inputs_sheet,
                l.grid_sheet,
                l.rows.len()
            ),
            None => format!("wrote {}", path.display()),
        });
    }
    if let Some(path) = &args.animate {
        let (frames, speed) = output::write_gif(path, a, &numerics, &runs, args.speed, args.fps)?;
        notes.push(format!(
            "wrote {} ({frames} frames at ×{speed} real time)",
            path.display()
        ));
    }
    if args.json {
        if runs.len() == 1 {
            let r = &runs[0];
            println!("{}", report::json(a, &r.params, &numerics, &r.outcome));
        } else {
            let all: Vec<serde_json::Value> = runs
                .iter()
                .map(|r| {
                    let mut v = report::json(a, &r.params, &numerics, &r.outcome);
                    if let Some(o) = v.as_object_mut() {
                        o.insert("run".into(), serde_json::Value::String(r.name.clone()));
                    }
                    v
                })
                .collect();
            println!("{}", serde_json::Value::Array(all));
        }
        for n in &notes {
            eprintln!("{n}");
        }
        return Ok(());
    }
    println!("{} — {}", a.id(), a.title());
    let how = if numerics.is_fixed_step() {
        format!(
            "{}, fixed step dt = {} s",
            numerics.method,
            numerics.dt.unwrap_or_default()
        )
    } else {
        format!(
            "{}, rtol = {:e}, atol = {:e}",
            numerics.method, numerics.rtol, numerics.atol
        )
    };
    for (i, r) in runs.iter().enumerate() {
        if runs.len() > 1 {
            println!("\nrun {}: {}", i + 1, r.name);
        }
        print_results(a, &how, &r.outcome);
    }
    if !notes.is_empty() {
        println!();
        for n in &notes {
            println!("{n}");
        }
    }
    Ok(())
}

fn print_results(a: &dyn Activity, how: &str, outcome: &dynlab_activities::Outcome) {
    match outcome.stats {
        Some(s) => println!(
            "{how}: {} steps, {} RHS evaluations\n",
            s.n_accepted, s.n_rhs
        ),
        None => println!("(closed-form model: nothing to integrate)\n"),
    }
    let width = a.results().iter().map(|r| r.key.len()).max().unwrap_or(8);
    for spec in a.results() {
        let (v, unit) = match outcome.get(spec.key) {
            Some(ResultValue::Missing) | None => ("—".to_string(), ""),
            Some(v) => (report::human(v), spec.unit),
        };
        println!(
            "  {:<width$}  {:>16} {:<8} {}",
            spec.key, v, unit, spec.meaning
        );
    }
}

/// Writes a plot as `DIR/<id>.svg` and `.png` (creating DIR).
fn write_plot(dir: &std::path::Path, plot: &dynlab_activities::view::Plot) -> Result<(), Failure> {
    output::write_plot(dir, plot)
}

/// Output piped into `head` and closed early ends the program quietly, as for any Unix
/// tool, instead of a panic in `println!`: restore the default action of SIGPIPE, which
/// Rust's runtime sets to ignore.
fn quiet_on_broken_pipe() {
    #[cfg(unix)]
    // SAFETY: called once at the start of main, before any thread exists; SIG_DFL is a
    // valid disposition for SIGPIPE.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

fn main() -> ExitCode {
    quiet_on_broken_pipe();
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::List => {
            list();
            Ok(())
        }
        Command::Show {
            activity: id,
            model,
        } => activity(id).and_then(|a| {
            if *model {
                show_model(a.id())
            } else {
                show(a);
                Ok(())
            }
        }),
        Command::Run(args) => run(args),
        Command::Serve(args) => serve::serve(args),
        Command::Compare(args) => study::compare(args),
        Command::Sweep(args) => study::sweep(args),
        Command::Analyze(args) => analyze::analyze(args),
        Command::Fit(args) => analyze::fit_command(args),
        Command::Solve(args) => solve::solve(args),
        Command::Check(args) => solve::check(args),
        Command::Worksheet(args) => worksheet::worksheet(args),
        Command::Answer(args) => worksheet::answer(args),
        Command::Class(args) => class::class(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::Input(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(2)
        }
        Err(Failure::Run(m)) => {
            eprintln!("error: {m}");
            ExitCode::from(1)
        }
    }
}
