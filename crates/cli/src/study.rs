//! `dynlab compare` and `dynlab sweep`: the numerical-methods lesson and the what-if
//! studies, over [`dynlab_activities::compare`] and [`dynlab_activities::sweep`].

use crate::{Failure, activity, input, limits, parse_numerics};
use dynlab_activities::compare::{self, Plan};
use dynlab_activities::param::fmt_num;
use dynlab_activities::sweep::{self, Axis, Goal};
use dynlab_activities::units::{Dimension, parse_quantity};
use dynlab_activities::view::axis_label;
use dynlab_activities::{ActivityError, ResultValue, params_from_text, report};
use dynlab_core::Method;
use serde_json::{Value, json};
use std::path::PathBuf;

#[derive(clap::Args)]
pub struct CompareArgs {
    /// Activity id (see `dynlab list`; one that integrates equations of motion) or a
    /// model file (`models/double-pendulum.toml`).
    activity: String,
    /// Set a parameter, with or without a unit: `--set k=12`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// Methods to compare, comma-separated (at most 20). Adaptive pairs run at the fixed
    /// steps too.
    #[arg(long, default_value = "euler,heun,rk4,dopri5")]
    methods: String,
    /// Fixed steps, comma-separated (s, or with a unit: 1ms; at most 20).
    #[arg(long, default_value = "1e-2,1e-3,1e-4", allow_hyphen_values = true)]
    dt: String,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
    /// Write the error-versus-dt plot (and the energy-drift plot) as SVG and PNG here.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

fn solve_failure(e: ActivityError) -> Failure {
    match e.field() {
        Some(_) => Failure::Input(e.to_string()),
        None => Failure::Run(e.to_string()),
    }
}

pub fn compare(args: &CompareArgs) -> Result<(), Failure> {
    limits::check_list("--methods", &args.methods)?;
    limits::check_list("--dt", &args.dt)?;
    let a = activity(&args.activity)?;
    let params = params_from_text(a, args.set.iter().map(String::as_str)).map_err(input)?;
    let methods = args
        .methods
        .split(',')
        .map(|m| {
            m.trim()
                .parse::<Method>()
                .map_err(|e| Failure::Input(format!("--methods: {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let dts = args
        .dt
        .split(',')
        .map(|t| {
            parse_quantity(t, Dimension::TIME).map_err(|e| Failure::Input(format!("--dt {e}")))
        })
        .collect::<Result<Vec<_>, _>>()?;
    let plan = Plan::new(methods, dts);
    let c = compare::compare(a, &params, &plan).map_err(solve_failure)?;
    if let Some(dir) = &args.plot {
        for plot in &c.plots {
            crate::write_plot(dir, plot)?;
        }
    }

    if args.json {
        let runs: Vec<Value> = c
            .runs
            .iter()
            .map(|r| {
                let mut o = json!({"method": r.method.name(), "dt": r.dt});
                match &r.measured {
                    Err(why) => o["failed"] = json!(why),
                    Ok(m) => {
                        o["nfev"] = json!(m.nfev);
                        o["time_per_solve"] = json!(m.time_per_solve);
                        o["global_error"] = json!(m.state_error);
                        o["t_error"] = json!(m.t_error);
                        o["energy_drift"] = json!(m.energy_drift);
                        o["results"] = m
                            .results
                            .iter()
                            .map(|e| {
                                (
                                    e.key.to_string(),
                                    json!({"value": e.value, "error": e.error}),
                                )
                            })
                            .collect::<serde_json::Map<_, _>>()
                            .into();
                    }
                }
                o
            })
            .collect();
        let reference: serde_json::Map<String, Value> = c
            .reference
            .iter()
            .map(|(k, v)| (k.to_string(), report::value_json(v)))
            .collect();
        let out = json!({
            "activity": a.id(),
            "reference": {
                "method": plan.reference.method.name(),
                "rtol": plan.reference.rtol,
                "atol": plan.reference.atol,
                "error_estimate": c.reference_error,
                "results": reference,
            },
            "runs": runs,
            "orders": c.slopes.iter().map(|(m, s)| (m.name().to_string(), json!(s))).collect::<serde_json::Map<_, _>>(),
        });
        println!("{out}");
        return Ok(());
    }

    println!("compare {} — {}", a.id(), a.title());
    println!(
        "reference: {} at rtol = atol = {:e} (its own global error ≈ {:.1e})\n",
        plan.reference.method, plan.reference.rtol, c.reference_error
    );
    println!(
        "  {:<9} {:>9} {:>11} {:>12} {:>13} {:>13}",
        "method", "dt [s]", "RHS evals", "time/solve", "global error", "energy drift"
    );
    for r in &c.runs {
        match &r.measured {
            Err(why) => println!(
                "  {:<9} {:>9} failed: {why}",
                r.method.name(),
                fmt_num(r.dt)
            ),
            Ok(m) => println!(
                "  {:<9} {:>9} {:>11} {:>9.3} ms {:>13.3e} {:>13}",
                r.method.name(),
                fmt_num(r.dt),
                m.nfev,
                1e3 * m.time_per_solve,
                m.state_error,
                m.energy_drift.map_or("—".into(), |d| format!("{d:.3e}")),
            ),
        }
    }
    println!(
        "\n  global error: largest component error at the last step point (relative above 1 SI unit)"
    );
    println!("\nobserved order (slope of log error against log dt):");
    for (m, s) in &c.slopes {
        match s {
            Some(s) => println!("  {:<9} {s:.2}   (method order {})", m.name(), m.order()),
            None => println!(
                "  {:<9} —      (fewer than two steps with an error between 10× the reference's and 0.1)",
                m.name()
            ),
        }
    }
    println!("\nresults against the reference:");
    for spec in a.results() {
        let Some(reference) = c.reference.iter().find(|(k, _)| *k == spec.key) else {
            continue;
        };
        if matches!(reference.1, ResultValue::List(_)) {
            continue;
        }
        let errors = c
            .runs
            .iter()
            .filter_map(|r| r.measured.as_ref().ok())
            .map(|m| {
                m.results
                    .iter()
                    .find(|e| e.key == spec.key)
                    .and_then(|e| e.error)
            });
        if matches!(reference.1, ResultValue::Missing) && errors.clone().all(|e| e.is_none()) {
            continue;
        }
        let exact_everywhere = errors.clone().all(|e| e == Some(0.0));
        if exact_everywhere {
            println!(
                "  {} = {} for every method (it does not come from the integration)",
                axis_label(spec.key, spec.unit),
                report::human(&reference.1)
            );
            continue;
        }
        println!(
            "  {}: reference {}",
            axis_label(spec.key, spec.unit),
            report::human(&reference.1)
        );
        for r in &c.runs {
            let Ok(m) = &r.measured else { continue };
            let Some(e) = m.results.iter().find(|e| e.key == spec.key) else {
                continue;
            };
            let value = e
                .value
                .map_or("—".into(), |v| report::human(&ResultValue::Number(v)));
            let error = e
                .error
                .map_or(String::new(), |x| format!("error {x:.2e} {}", spec.unit));
            println!(
                "    {:<9} {:>9}  {:>16}  {error}",
                r.method.name(),
                fmt_num(r.dt),
                value
            );
        }
    }
    if let Some(dir) = &args.plot {
        println!("\nwrote the plots to {}", dir.display());
    }
    Ok(())
}

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Activity id (see `dynlab list`) or a model file (`mine.toml`).
    activity: String,
    /// Set a parameter that is not swept: `--set t_end=5`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// A swept parameter, NAME=FROM..TO:N with units as typed (`theta0=5deg..60deg:12`);
    /// once or twice, N at most 10000 and at most 100000 points in all.
    #[arg(long, value_name = "NAME=FROM..TO:N", required = true)]
    vary: Vec<String>,
    /// The result collected at every point.
    #[arg(long)]
    result: String,
    /// Then find the largest result from the best grid point.
    #[arg(long, conflicts_with = "minimize")]
    maximize: bool,
    /// Then find the smallest result from the best grid point.
    #[arg(long)]
    minimize: bool,
    /// Integration method of every run.
    #[arg(long, default_value = "dop853")]
    method: String,
    /// Fixed step (s) for fixed-step methods.
    #[arg(long, allow_hyphen_values = true)]
    dt: Option<String>,
    /// Relative tolerance of adaptive methods.
    #[arg(long, default_value_t = 1e-10, allow_hyphen_values = true)]
    rtol: f64,
    /// Absolute tolerance of adaptive methods.
    #[arg(long, default_value_t = 1e-10, allow_hyphen_values = true)]
    atol: f64,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long, value_parser = limits::threads)]
    threads: Option<usize>,
    /// Print one JSON object instead of a summary.
    #[arg(long)]
    json: bool,
    /// Write the grid to this CSV file.
    #[arg(long, value_name = "FILE")]
    csv: Option<PathBuf>,
    /// Write the sweep plot (a line, or a heat map for two parameters) as SVG and PNG here.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

pub fn sweep(args: &SweepArgs) -> Result<(), Failure> {
    limits::check_grid(&args.vary)?;
    let a = activity(&args.activity)?;
    let base = params_from_text(a, args.set.iter().map(String::as_str)).map_err(input)?;
    let axes = args
        .vary
        .iter()
        .map(|v| Axis::parse(a, v).map_err(|e| Failure::Input(format!("--vary: {e}"))))
        .collect::<Result<Vec<_>, _>>()?;
    let numerics = parse_numerics(&args.method, args.dt.as_deref(), args.rtol, args.atol)?;
    let plan = sweep::Plan {
        axes,
        result: args.result.clone(),
        numerics,
    };
    let goal = match (args.maximize, args.minimize) {
        (true, _) => Some(Goal::Maximize),
        (_, true) => Some(Goal::Minimize),
        _ => None,
    };
    let threads = match args.threads {
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| Failure::Run(format!("cannot start {threads} threads: {e}")))?;

    let points: usize = plan.axes.iter().map(|x| x.values.len()).product();
    let bar = indicatif::ProgressBar::new(points as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template("{bar:40} {pos}/{len} runs, {elapsed} (eta {eta})")
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
    );
    let started = std::time::Instant::now();
    let (grid, optimum) = pool.install(|| -> Result<_, Failure> {
        let grid = sweep::sweep(a, &base, &plan, &|| bar.inc(1)).map_err(solve_failure)?;
        bar.finish_and_clear();
        let optimum = match goal {
            Some(g) => Some(sweep::optimize(a, &base, &plan, &grid, g).map_err(solve_failure)?),
            None => None,
        };
        Ok((grid, optimum))
    })?;
    let elapsed = started.elapsed().as_secs_f64();

    if let Some(path) = &args.csv {
        write_grid_csv(path, &grid)?;
    }
    if let Some(dir) = &args.plot {
        crate::write_plot(dir, &sweep::plot(&grid, optimum.as_ref()))?;
    }
    if args.json {
        let out = json!({
            "activity": a.id(),
            "result": grid.result,
            "unit": grid.unit,
            "axes": grid.axes.iter().map(|x| json!({"name": x.name, "unit": x.unit, "values": x.values})).collect::<Vec<_>>(),
            "values": grid.values,
            "failures": grid.failures.iter().map(|(i, why)| json!({"point": grid.point(*i), "error": why})).collect::<Vec<_>>(),
            "optimum": optimum.as_ref().map(|o| json!({
                "point": o.point, "value": o.value, "start": o.start,
                "start_value": o.start_value, "evaluations": o.evaluations,
            })),
        });
        println!("{out}");
        return Ok(());
    }

    let names: Vec<String> = grid
        .axes
        .iter()
        .map(|x| format!("{} [{}]", x.name, x.unit))
        .collect();
    println!(
        "sweep {}: {} over {} — {points} runs on {threads} thread{} in {elapsed:.2} s",
        a.id(),
        grid.result,
        names.join(" × "),
        if threads == 1 { "" } else { "s" }
    );
    if grid.axes.len() == 1 && points <= 101 {
        println!("\n  {:>14}  {} [{}]", names[0], grid.result, grid.unit);
        for (i, v) in grid.values.iter().enumerate() {
            let shown = v.map_or("—".into(), |v| report::human(&ResultValue::Number(v)));
            println!("  {:>14}  {shown}", fmt_num(grid.point(i)[0]));
        }
    }
    let missing = grid.values.iter().filter(|v| v.is_none()).count();
    if missing > 0 {
        println!(
            "\n  {missing} points have no {} (the event never happens, or the run was refused)",
            grid.result
        );
        if let Some((i, why)) = grid.failures.first() {
            println!("  e.g. at {:?}: {why}", grid.point(*i));
        }
    }
    let show_point = |p: &[f64]| {
        grid.axes
            .iter()
            .zip(p)
            .map(|(x, v)| format!("{} = {} {}", x.name, fmt_num(*v), x.unit))
            .collect::<Vec<_>>()
            .join(", ")
    };
    if let Some(o) = &optimum {
        println!(
            "\n  best grid point: {}: {} = {} {}",
            show_point(&o.start),
            grid.result,
            fmt_num(o.start_value),
            grid.unit
        );
        println!(
            "  optimum:         {}: {} = {} {}  ({} runs of the optimiser)",
            show_point(&o.point),
            grid.result,
            fmt_num(o.value),
            grid.unit,
            o.evaluations
        );
    }
    if let Some(path) = &args.csv {
        println!("\nwrote {} ({points} rows)", path.display());
    }
    if let Some(dir) = &args.plot {
        println!("wrote the plot to {}", dir.display());
    }
    Ok(())
}

fn write_grid_csv(path: &std::path::Path, grid: &sweep::Grid) -> Result<(), Failure> {
    let fail = |e: String| Failure::Run(format!("cannot write {}: {e}", path.display()));
    let mut w = csv::Writer::from_path(path).map_err(|e| fail(e.to_string()))?;
    let mut header: Vec<String> = grid
        .axes
        .iter()
        .map(|x| format!("{} [{}]", x.name, x.unit))
        .collect();
    header.push(format!("{} [{}]", grid.result, grid.unit));
    w.write_record(&header).map_err(|e| fail(e.to_string()))?;
    for (i, v) in grid.values.iter().enumerate() {
        let mut row: Vec<String> = grid.point(i).iter().map(|x| format!("{x}")).collect();
        row.push(v.map_or(String::new(), |v| format!("{v}")));
        w.write_record(&row).map_err(|e| fail(e.to_string()))?;
    }
    w.flush().map_err(|e| fail(e.to_string()))
}
