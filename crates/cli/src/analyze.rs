//! `dynlab analyze` and `dynlab fit`: measured tables in, answers with standard errors out,
//! over [`dynlab_analysis`].

use crate::{Failure, write_plot};
use dynlab_activities::param::fmt_num;
use dynlab_activities::units::Dimension;
use dynlab_activities::view::{Plot, Series, Style};
use dynlab_analysis::AnalysisError;
use dynlab_analysis::fit::{Model, fit};
use dynlab_analysis::measure::{pendulum, restitution, trials_from};
use dynlab_analysis::model_fit::fit_activity;
use dynlab_analysis::project::VideoProject;
use dynlab_analysis::table::Table;
use serde_json::json;
use std::borrow::Cow;
use std::path::{Path, PathBuf};

/// Which experiment a table comes from.
#[derive(Clone, Copy, clap::ValueEnum)]
pub enum Experiment {
    /// Pendulum trials: L, and T or (N, total); optional sigma_L, sigma_T, theta0.
    #[value(name = "pendulum-g")]
    PendulumG,
    /// Drop tests: h_drop, h_rebound; optional ball, sigma_h.
    Restitution,
}

#[derive(clap::Args)]
pub struct AnalyzeArgs {
    /// The experiment: pendulum-g or restitution.
    experiment: Experiment,
    /// The measurements, CSV with units in the headers (`L [ft],T [s]`).
    file: PathBuf,
    /// Print one JSON object instead of tables.
    #[arg(long)]
    json: bool,
}

#[derive(clap::Args)]
pub struct FitArgs {
    /// The data: CSV with units in the headers (`t [s],x [m]`), or a video project saved
    /// by the video page (its columns: frame, t, x, y and, with a pivot, theta).
    file: PathBuf,
    /// The track of a video project to fit (the one the page was showing by default).
    #[arg(long, value_name = "NAME")]
    track: Option<String>,
    /// line, poly2 … poly9, sine or damped-sine.
    #[arg(
        long,
        required_unless_present = "activity",
        conflicts_with = "activity"
    )]
    model: Option<String>,
    /// Fit an activity instead of a curve: its motion-table column --y against time --x.
    #[arg(long, requires = "estimate")]
    activity: Option<String>,
    /// The activity's parameters to estimate, comma-separated (`g` or `k,L0`).
    #[arg(long, value_name = "NAMES")]
    estimate: Option<String>,
    /// The activity's other parameters: `--set L=15ft`.
    #[arg(long = "set", value_name = "NAME=VALUE")]
    set: Vec<String>,
    /// The column along x.
    #[arg(long)]
    x: String,
    /// The column along y.
    #[arg(long)]
    y: String,
    /// Print one JSON object instead of a table.
    #[arg(long)]
    json: bool,
    /// Write the fit and its residuals as SVG and PNG here.
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
}

fn bad(e: AnalysisError) -> Failure {
    Failure::Input(e.to_string())
}

/// A CSV table, or one track of a video project (`.dynlab-video.json`, saved by the video
/// page): a file whose text starts with `{` is read as a project.
fn read(path: &Path, track: Option<&str>) -> Result<Table, Failure> {
    let text = crate::limits::read_text(path, crate::limits::MAX_DATA_BYTES, "the data file")?;
    let table = if text.trim_start().starts_with('{') {
        VideoProject::parse(&text).and_then(|p| p.table(track))
    } else if let Some(name) = track {
        Err(AnalysisError::new(
            "--track",
            format!("'{name}': only a video project has tracks; this file is a CSV table"),
        ))
    } else {
        Table::parse(&text)
    };
    table.map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
}

/// A value with its standard error: the error to two significant digits and the value to
/// the same decimal place (9.804 ± 0.053), the way a lab report writes it.
fn pm(v: f64, s: Option<f64>) -> String {
    match s {
        Some(s) if s > 0.0 && s.is_finite() => {
            let decimals = (1 - s.log10().floor() as i32).max(0) as usize;
            format!("{v:.decimals$} ± {s:.decimals$}")
        }
        _ => fmt_num(v),
    }
}

pub fn analyze(args: &AnalyzeArgs) -> Result<(), Failure> {
    let table = read(&args.file, None)?;
    match args.experiment {
        Experiment::PendulumG => {
            let trials = trials_from(&table).map_err(bad)?;
            let a = pendulum(&trials).map_err(bad)?;
            if args.json {
                let out = json!({
                    "experiment": "pendulum-g",
                    "trials": a.trials.iter().map(|t| json!({
                        "L": t.trial.l, "T": t.trial.t, "theta0": t.trial.theta0,
                        "g_small": t.g_small, "g_corrected": t.g_corrected, "sigma_g": t.sigma_g,
                    })).collect::<Vec<_>>(),
                    "weighted_mean": a.weighted_mean.map(|(g, s)| json!({"g": g, "sigma_g": s})),
                    "regression": a.regression.map(|r| json!({
                        "slope": r.slope, "sigma_slope": r.sigma_slope,
                        "intercept": r.intercept, "sigma_intercept": r.sigma_intercept,
                        "g": r.g, "sigma_g": r.sigma_g,
                    })),
                });
                println!("{out}");
                return Ok(());
            }
            println!(
                "g from {} pendulum trials ({})\n",
                a.trials.len(),
                args.file.display()
            );
            println!(
                "  {:>10} {:>10} {:>9} {:>12} {:>24}",
                "L [m]", "T [s]", "θ0 [°]", "g_small", "g (amplitude-corrected)"
            );
            for t in &a.trials {
                println!(
                    "  {:>10} {:>10} {:>9} {:>12} {:>24}",
                    fmt_num(t.trial.l),
                    fmt_num(t.trial.t),
                    fmt_num(t.trial.theta0.to_degrees()),
                    fmt_num(t.g_small),
                    format!("{} m/s²", pm(t.g_corrected, Some(t.sigma_g))),
                );
            }
            if let Some((g, s)) = a.weighted_mean {
                println!(
                    "\n  weighted mean of the trials: g = {} m/s²",
                    pm(g, Some(s))
                );
            }
            match a.regression {
                Some(r) => println!(
                    "  T0² against L (T0: the small-angle period): slope {} s²/m, intercept {} s²\n  \
                     g = 4π²/slope = {} m/s²",
                    pm(r.slope, Some(r.sigma_slope)),
                    pm(r.intercept, Some(r.sigma_intercept)),
                    pm(r.g, Some(r.sigma_g))
                ),
                None => println!(
                    "  (three or more different lengths give g from the T² against L line too)"
                ),
            }
        }
        Experiment::Restitution => {
            let balls = restitution(&table).map_err(bad)?;
            if args.json {
                let out = json!({
                    "experiment": "restitution",
                    "balls": balls.iter().map(|b| json!({
                        "ball": b.ball, "e": b.e, "sigma_e": b.sigma, "drops": b.drops,
                    })).collect::<Vec<_>>(),
                });
                println!("{out}");
                return Ok(());
            }
            println!(
                "restitution from drop tests ({}): e = √(h_rebound / h_drop)\n",
                args.file.display()
            );
            for b in &balls {
                println!(
                    "  {:<14} e = {:<22} ({} drop{})",
                    b.ball,
                    pm(b.e, b.sigma),
                    b.drops.len(),
                    if b.drops.len() == 1 { "" } else { "s" }
                );
            }
            let list: Vec<String> = balls.iter().map(|b| format!("{:.3}", b.e)).collect();
            println!(
                "\n  for stacked-balls (floor–ball values, bottom ball first): --set e={}",
                list.join(",")
            );
        }
    }
    Ok(())
}

pub fn fit_command(args: &FitArgs) -> Result<(), Failure> {
    if let Some(id) = &args.activity {
        return fit_activity_command(args, id);
    }
    let model: Model = args
        .model
        .as_deref()
        .unwrap_or_default()
        .parse()
        .map_err(bad)?;
    let table = read(&args.file, args.track.as_deref())?;
    let column = |name: &str, flag: &str| {
        let c = table.column(name).ok_or_else(|| {
            let have: Vec<&str> = table.columns.iter().map(|c| c.name.as_str()).collect();
            Failure::Input(format!(
                "{flag}: no column '{name}'; the table has {}",
                have.join(", ")
            ))
        })?;
        let values = c
            .cells
            .iter()
            .enumerate()
            .map(|(i, v)| {
                v.parse::<f64>().map_err(|_| {
                    let hint = if v.contains(',') {
                        " (write decimals with a point, or save the file with ';' between the columns)"
                    } else {
                        ""
                    };
                    Failure::Input(format!(
                        "{}: row {}: '{v}' is not a number{hint}",
                        c.name,
                        i + 1
                    ))
                })
            })
            .collect::<Result<Vec<f64>, _>>()?;
        Ok::<_, Failure>((c.unit.clone(), values))
    };
    let (xu, x) = column(&args.x, "--x")?;
    let (yu, y) = column(&args.y, "--y")?;
    let f = fit(model, &x, &y).map_err(bad)?;
    let units = model.param_units(&xu, &yu);
    if let Some(dir) = &args.plot {
        let label = |n: &str, u: &str| {
            if u.is_empty() {
                n.to_string()
            } else {
                format!("{n} [{u}]")
            }
        };
        let (lo, hi) = x
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
                (a.min(v), b.max(v))
            });
        let xs: Vec<f64> = (0..400)
            .map(|k| lo + (hi - lo) * k as f64 / 399.0)
            .collect();
        let curve = Plot {
            id: "fit".to_string(),
            title: format!(
                "{} fitted to {} against {}",
                model.formula(),
                args.y,
                args.x
            ),
            x_label: label(&args.x, &xu),
            y_label: label(&args.y, &yu),
            equal_aspect: false,
            x_log: false,
            y_log: false,
            series: vec![
                Series {
                    label: "measured".into(),
                    x: x.clone(),
                    y: y.clone(),
                    style: Style::Points,
                },
                Series {
                    label: "fit".into(),
                    y: xs.iter().map(|&v| f.predict(v)).collect(),
                    x: xs,
                    style: Style::Line,
                },
            ],
            heatmap: None,
        };
        let residuals = Plot {
            id: "residuals".to_string(),
            title: format!("Residuals (s = {} {yu})", fmt_num(f.s)),
            x_label: label(&args.x, &xu),
            y_label: label("residual", &yu),
            series: vec![Series {
                label: "y − fit".into(),
                x: x.clone(),
                y: f.residuals.clone(),
                style: Style::Points,
            }],
            ..curve.clone()
        };
        write_plot(dir, &curve)?;
        write_plot(dir, &residuals)?;
    }
    if args.json {
        let out = json!({
            "model": model_name(args),
            "formula": model.formula(),
            "params": f.params.iter().zip(&units).map(|(p, u)| json!({
                "name": p.name, "value": p.value, "sigma": p.sigma, "unit": u,
            })).collect::<Vec<_>>(),
            "s": f.s,
            "dof": f.dof,
            "residuals": f.residuals,
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "{} on {} points ({} degrees of freedom)\n",
        model.formula(),
        x.len(),
        f.dof
    );
    for (p, u) in f.params.iter().zip(&units) {
        println!("  {:<6} = {:>28} {u}", p.name, pm(p.value, Some(p.sigma)));
    }
    println!("\n  residual standard deviation s = {} {yu}", fmt_num(f.s));
    println!("  (± one standard error from the covariance s² (JᵀJ)⁻¹)");
    if let Some(dir) = &args.plot {
        println!("wrote fit and residuals plots to {}", dir.display());
    }
    Ok(())
}

fn model_name(args: &FitArgs) -> String {
    args.model.clone().unwrap_or_default()
}

/// `dynlab fit FILE --activity ID --estimate NAMES --x t --y COLUMN`.
fn fit_activity_command(args: &FitArgs, id: &str) -> Result<(), Failure> {
    let a = crate::activity(id)?;
    let base = dynlab_activities::params_from_text(a, args.set.iter().map(String::as_str))
        .map_err(crate::input)?;
    let names: Vec<&str> = args
        .estimate
        .as_deref()
        .unwrap_or_default()
        .split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .collect();
    // The measured column is read in the SI unit of the activity's column it is compared
    // with: find that column's dimension from a default run's motion table.
    let probe = a
        .run(
            &base,
            &dynlab_activities::Numerics {
                samples: Some(2),
                ..Default::default()
            },
        )
        .map_err(|e| Failure::Input(e.to_string()))?;
    let motion = probe.motion();
    let Some(model_column) = motion.column(&args.y) else {
        let have: Vec<&str> = motion.columns.iter().map(|c| c.name).collect();
        return Err(Failure::Input(format!(
            "--y: {} has no motion column '{}'; it has {}",
            a.id(),
            args.y,
            have.join(", ")
        )));
    };
    let dim = Dimension::of_unit(model_column.unit).unwrap_or(Dimension::DIMENSIONLESS);
    let table = read(&args.file, args.track.as_deref())?;
    let t = table
        .require(&args.x, Dimension::TIME, "the times of the measurements")
        .map_err(bad)?;
    let y = table
        .require(&args.y, dim, "the measured values")
        .map_err(bad)?;
    let f = fit_activity(a, &base, &names, &args.y, &t, &y).map_err(bad)?;
    let unit_of = |n: &str| {
        a.params()
            .iter()
            .find(|s| s.name == n)
            .map_or(Cow::Borrowed(""), |s| s.unit())
    };
    if args.json {
        let out = json!({
            "activity": a.id(),
            "column": args.y,
            "params": f.params.iter().map(|p| json!({
                "name": p.name, "value": p.value, "sigma": p.sigma, "unit": unit_of(&p.name),
            })).collect::<Vec<_>>(),
            "s": f.s,
            "dof": f.dof,
            "runs": f.runs,
            "residuals": f.residuals,
        });
        println!("{out}");
        return Ok(());
    }
    println!(
        "{} fitted to {} measurements of {} ({} degrees of freedom, {} runs of the model)\n",
        a.id(),
        t.len(),
        args.y,
        f.dof,
        f.runs
    );
    for p in &f.params {
        println!(
            "  {:<8} = {:>26} {}",
            p.name,
            pm(p.value, Some(p.sigma)),
            unit_of(&p.name)
        );
    }
    println!(
        "\n  residual standard deviation s = {} {}",
        fmt_num(f.s),
        model_column.unit
    );
    Ok(())
}
