//! `dynlab`: the command line of the dynamics lab. A thin layer over the library crates:
//! parse arguments, call [`dynlab_activities`], print.

use clap::{Parser, Subcommand};
use dynlab_activities::param::closest;
use dynlab_activities::units::{Dimension, parse_quantity};
use dynlab_activities::{
    Activity, Numerics, ParamError, ResultValue, all, find, params_from_text, report,
};
use dynlab_core::Method;
use std::process::ExitCode;

mod study;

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
    Show {
        /// Activity id (see `dynlab list`).
        activity: String,
    },
    /// Run an activity and print its results.
    Run(RunArgs),
    /// Serve the web app: every activity in the browser (loopback only unless told).
    Serve {
        /// Address to listen on; `0.0.0.0:8080` opens it to the network (a class).
        #[arg(long, default_value = "127.0.0.1:8080")]
        addr: std::net::SocketAddr,
    },
    /// Compare integration methods on an activity: errors against a far tighter reference,
    /// observed orders, cost.
    Compare(study::CompareArgs),
    /// What if: run an activity over a grid of one or two parameters, and find the best.
    Sweep(study::SweepArgs),
}

#[derive(clap::Args)]
struct RunArgs {
    /// Activity id (see `dynlab list`).
    activity: String,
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
    /// Write the time series (or the activity's table) to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<std::path::PathBuf>,
}

/// Why the command failed, and the exit code that says so.
enum Failure {
    /// Bad input (exit 2).
    Input(String),
    /// The computation failed (exit 1).
    Run(String),
}

fn activity(id: &str) -> Result<&'static dyn Activity, Failure> {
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

/// A refused parameter is bad input.
fn input(e: ParamError) -> Failure {
    Failure::Input(e.to_string())
}

fn numerics(args: &RunArgs) -> Result<Numerics, Failure> {
    parse_numerics(&args.method, args.dt.as_deref(), args.rtol, args.atol)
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
            parse_quantity(text, Dimension::Time)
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
    })
}

fn run(args: &RunArgs) -> Result<(), Failure> {
    let a = activity(&args.activity)?;
    let params = params_from_text(a, args.set.iter().map(String::as_str))
        .map_err(|e: ParamError| Failure::Input(e.to_string()))?;
    let numerics = numerics(args)?;
    let outcome = a.run(&params, &numerics).map_err(|e| match e.field() {
        Some(_) => Failure::Input(e.to_string()),
        None => Failure::Run(e.to_string()),
    })?;
    if let Some(path) = &args.csv {
        let file = std::fs::File::create(path)
            .map_err(|e| Failure::Run(format!("cannot write {}: {e}", path.display())))?;
        report::write_csv(&outcome.table, std::io::BufWriter::new(file))
            .map_err(|e| Failure::Run(format!("cannot write {}: {e}", path.display())))?;
    }
    if args.json {
        println!("{}", report::json(a, &params, &numerics, &outcome));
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
    if let Some(path) = &args.csv {
        println!("\nwrote {} ({} rows)", path.display(), outcome.table.rows());
    }
    Ok(())
}

fn serve(addr: std::net::SocketAddr) -> Result<(), Failure> {
    let runtime = tokio::runtime::Runtime::new()
        .map_err(|e| Failure::Run(format!("cannot start the server: {e}")))?;
    runtime.block_on(async {
        // Bind first, so the URL printed is one that answers (and shows the port of :0).
        let listener = tokio::net::TcpListener::bind(addr)
            .await
            .map_err(|e| Failure::Run(format!("cannot listen on {addr}: {e}")))?;
        let local = listener.local_addr().unwrap_or(addr);
        println!("dynlab serving on http://{local}/ (Ctrl-C stops it)");
        dynlab_web::serve_on(listener)
            .await
            .map_err(|e| Failure::Run(format!("serving on {local} failed: {e}")))
    })
}

/// Writes a plot as `DIR/<id>.svg` and `.png`.
fn write_plot(_dir: &std::path::Path, plot: &dynlab_activities::view::Plot) -> Result<(), Failure> {
    // Wired to dynlab-render when it lands (this session).
    Err(Failure::Input(format!(
        "--plot is not available yet ({})",
        plot.id
    )))
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match &cli.command {
        Command::List => {
            list();
            Ok(())
        }
        Command::Show { activity: id } => activity(id).map(show),
        Command::Run(args) => run(args),
        Command::Serve { addr } => serve(*addr),
        Command::Compare(args) => study::compare(args),
        Command::Sweep(args) => study::sweep(args),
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
