//! What `dynlab run` writes besides its printout: several initial conditions, CSV files,
//! plots, the workbook and the animation. The drawing itself is in `dynlab-render`; this
//! file decides names, sizes and which runs go where.

use crate::Failure;
use dynlab_activities::{Activity, Numerics, Outcome, Params, params_from_text, report, view};
use dynlab_core::Method;
use dynlab_model::ModelActivity;
use dynlab_model::sheet::{self, Scheme};
use dynlab_render::anim::{self, GifOptions};
use dynlab_render::sheet_xlsx::{LiveCell, LiveInput, LiveSheet};
use dynlab_render::{RenderError, plot, xlsx};
use std::path::{Path, PathBuf};

/// Size of the written plots (px).
const PLOT_SIZE: (u32, u32) = (800, 560);

/// One run of the command: a name (its initial condition, empty for a single plain run),
/// its parameters and, once run, its outcome.
pub struct Run<'a> {
    /// `R0=0.3, thetadot0=5`, or empty.
    pub name: String,
    /// Defaults, then `--set`, then this run's `--ic`.
    pub params: Params<'a>,
    /// What it computed.
    pub outcome: Outcome<'a>,
}

/// Splits one `--ic` text into assignments: at commas, except commas inside a list value
/// (`m=0.6,0.058`: a piece without `=` belongs to the assignment before it).
pub fn ic_assignments(text: &str) -> Vec<String> {
    let mut out: Vec<String> = Vec::new();
    for piece in text.split(',') {
        let piece = piece.trim();
        match out.last_mut() {
            Some(last) if !piece.contains('=') => {
                last.push(',');
                last.push_str(piece);
            }
            _ if piece.is_empty() => {}
            _ => out.push(piece.to_string()),
        }
    }
    out
}

/// The parameters of each run: one plain run, or one per `--ic` (defaults, then every
/// `--set`, then the IC's assignments), named after its IC.
pub fn run_params<'a>(
    a: &'a dyn Activity,
    set: &[String],
    ics: &[String],
) -> Result<Vec<(String, Params<'a>)>, Failure> {
    let base = || set.iter().map(String::as_str);
    if ics.is_empty() {
        let p = params_from_text(a, base()).map_err(|e| Failure::Input(e.to_string()))?;
        return Ok(vec![(String::new(), p)]);
    }
    ics.iter()
        .map(|ic| {
            let assignments = ic_assignments(ic);
            if assignments.is_empty() {
                return Err(Failure::Input(format!(
                    "--ic \"{ic}\": expected NAME=VALUE[,NAME=VALUE...], e.g. --ic \"R0=0.3,thetadot0=5\""
                )));
            }
            let p = params_from_text(a, base().chain(assignments.iter().map(String::as_str)))
                .map_err(|e| Failure::Input(format!("--ic \"{ic}\": {e}")))?;
            Ok((assignments.join(", "), p))
        })
        .collect()
}

fn render_failure(flag: &str, e: RenderError) -> Failure {
    match e {
        RenderError::Size { .. } => Failure::Input(format!("{flag}: {e}")),
        e => Failure::Run(format!("{flag}: {e}")),
    }
}

fn write_file(flag: &str, path: &Path, bytes: &[u8]) -> Result<(), Failure> {
    std::fs::write(path, bytes)
        .map_err(|e| Failure::Run(format!("{flag}: cannot write {}: {e}", path.display())))
}

/// The CSV file of run `i` of `n`: `FILE` itself for one run, else `FILE-1.csv`, ….
pub fn csv_path(path: &Path, i: usize, n: usize) -> PathBuf {
    if n == 1 {
        return path.to_path_buf();
    }
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "run".into());
    let ext = path
        .extension()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_else(|| "csv".into());
    path.with_file_name(format!("{stem}-{}.{ext}", i + 1))
}

/// `--csv FILE`: each run's table; the paths written.
pub fn write_csvs(path: &Path, runs: &[Run]) -> Result<Vec<PathBuf>, Failure> {
    let mut written = Vec::new();
    for (i, run) in runs.iter().enumerate() {
        let p = csv_path(path, i, runs.len());
        let mut bytes = Vec::new();
        report::write_csv(&run.outcome.table, &mut bytes)
            .map_err(|e| Failure::Run(format!("--csv: {e}")))?;
        write_file("--csv", &p, &bytes)?;
        written.push(p);
    }
    Ok(written)
}

/// The activity's plots, each overlaying every run.
pub fn overlaid_plots(a: &dyn Activity, runs: &[Run]) -> Vec<view::Plot> {
    let per_run: Vec<Vec<view::Plot>> = runs
        .iter()
        .map(|r| view::plots(a, &r.params, &r.outcome))
        .collect();
    let count = per_run.first().map_or(0, Vec::len);
    (0..count)
        .filter_map(|k| {
            let same: Vec<(String, view::Plot)> = runs
                .iter()
                .zip(&per_run)
                .filter_map(|(r, plots)| plots.get(k).map(|p| (r.name.clone(), p.clone())))
                .collect();
            view::Plot::overlay(&same)
        })
        .collect()
}

/// Points per curve of a plot when `--samples` is not given.
const PLOT_SAMPLES: usize = 1001;

/// `--plot DIR`: every plot as `DIR/<id>.svg` and `DIR/<id>.png`; the number of plots.
///
/// An adaptive run's step points can be far apart (DOP853 takes a few steps per swing),
/// and a line through them shows corners the motion does not have; unless `--samples`
/// says otherwise, each run is drawn from its dense output at 1001 equally spaced times.
pub fn write_plots(
    dir: &Path,
    a: &dyn Activity,
    numerics: &Numerics,
    runs: &[Run],
) -> Result<usize, Failure> {
    let resampled;
    let runs = if numerics.samples.is_none() && !numerics.is_fixed_step() {
        let sampled = Numerics {
            samples: Some(PLOT_SAMPLES),
            ..numerics.clone()
        };
        resampled = runs
            .iter()
            .map(|r| {
                let outcome = a
                    .run(&r.params, &sampled)
                    .map_err(|e| Failure::Run(format!("--plot: {e}")))?;
                Ok(Run {
                    name: r.name.clone(),
                    params: r.params.clone(),
                    outcome,
                })
            })
            .collect::<Result<Vec<Run>, Failure>>()?;
        &resampled[..]
    } else {
        runs
    };
    let plots = overlaid_plots(a, runs);
    for p in &plots {
        write_plot(dir, p)?;
    }
    Ok(plots.len())
}

/// One plot as `DIR/<id>.svg` and `DIR/<id>.png` (creating DIR): for `run`, `compare`
/// and `sweep` alike.
pub fn write_plot(dir: &Path, p: &view::Plot) -> Result<(), Failure> {
    std::fs::create_dir_all(dir)
        .map_err(|e| Failure::Run(format!("--plot: cannot create {}: {e}", dir.display())))?;
    let (w, h) = PLOT_SIZE;
    let svg = plot::svg(p, w, h).map_err(|e| render_failure("--plot", e))?;
    write_file("--plot", &dir.join(format!("{}.svg", p.id)), svg.as_bytes())?;
    let png = plot::png(p, w, h).map_err(|e| render_failure("--plot", e))?;
    write_file("--plot", &dir.join(format!("{}.png", p.id)), &png)
}

/// `--xlsx FILE`: the workbook of every run (and the live sheets of `--formulas`).
pub fn write_xlsx(
    path: &Path,
    a: &dyn Activity,
    numerics: &Numerics,
    runs: &[Run],
    live: Option<&LiveSheet>,
) -> Result<(), Failure> {
    let xruns: Vec<xlsx::Run> = runs
        .iter()
        .map(|r| xlsx::Run {
            name: &r.name,
            params: &r.params,
            outcome: &r.outcome,
        })
        .collect();
    let bytes =
        xlsx::workbook_with(a, numerics, &xruns, live).map_err(|e| render_failure("--xlsx", e))?;
    write_file("--xlsx", path, &bytes)
}

/// `--animate FILE.gif`: every run overlaid, at `speed` (default: the activity's) and
/// `fps`. Each run is run again with one sample per GIF frame so the motion is drawn at
/// equally spaced times; returns the frame count and the speed used.
pub fn write_gif(
    path: &Path,
    a: &dyn Activity,
    numerics: &Numerics,
    runs: &[Run],
    speed: Option<f64>,
    fps: f64,
) -> Result<(usize, f64), Failure> {
    let first: Vec<view::Scene> = runs
        .iter()
        .map(|r| view::animate(a, &r.params, &r.outcome))
        .collect();
    let speed = speed.unwrap_or_else(|| first.first().map_or(1.0, |s| s.speed));
    let opts = GifOptions {
        speed,
        fps,
        ..GifOptions::default()
    };
    let frames = anim::timeline(&first, &opts)
        .map_err(|e| render_failure("--animate", e))?
        .len();
    // About four samples per GIF frame: each frame shows the motion within an eighth of a
    // frame interval of its time stamp, and the trails are smooth curves, not polygons.
    let sampled = Numerics {
        samples: Some(4 * frames.max(2) - 3),
        ..numerics.clone()
    };
    let mut scenes = Vec::with_capacity(runs.len());
    for r in runs {
        let outcome = a
            .run(&r.params, &sampled)
            .map_err(|e| Failure::Run(format!("--animate: {e}")))?;
        scenes.push(view::animate(a, &r.params, &outcome));
    }
    let names: Vec<String> = if runs.len() > 1 {
        runs.iter().map(|r| r.name.clone()).collect()
    } else {
        Vec::new()
    };
    let file = std::fs::File::create(path)
        .map_err(|e| Failure::Run(format!("--animate: cannot write {}: {e}", path.display())))?;
    let n = anim::gif_named(&scenes, &names, &opts, std::io::BufWriter::new(file))
        .map_err(|e| render_failure("--animate", e))?;
    Ok((n, speed))
}

/// `--formulas`: the live sheets of `model` run with the parameters `--set` gives, by the
/// run's Euler or Heun steps.
pub fn live_sheet(
    model: &ModelActivity,
    set: &[String],
    ics: &[String],
    numerics: &Numerics,
) -> Result<LiveSheet, Failure> {
    let scheme = match numerics.method {
        Method::Euler => Scheme::Euler,
        Method::Heun => Scheme::Heun,
        other => {
            return Err(Failure::Input(format!(
                "--formulas: the live sheet is written for the spreadsheet methods, --method euler or --method heun (fixed step), not {other}"
            )));
        }
    };
    if !ics.is_empty() {
        return Err(Failure::Input(
            "--formulas writes the sheet of one run: drop --ic (or write one workbook per initial condition)".into(),
        ));
    }
    let dt = numerics
        .dt
        .ok_or_else(|| Failure::Input("--formulas: needs a step --dt".into()))?;
    let (_, params) = run_params(model, set, &[])?
        .into_iter()
        .next()
        .ok_or_else(|| Failure::Input("--formulas: no run".into()))?;
    let m = model.model();
    let values: Vec<f64> = m.params.iter().map(|p| params.num(&p.name)).collect();
    let plan = sheet::plan(m, &values, scheme, dt)
        .map_err(|e| Failure::Input(format!("--formulas: {e}")))?;
    Ok(LiveSheet {
        inputs_sheet: plan.inputs_sheet,
        inputs: plan
            .inputs
            .into_iter()
            .map(|i| LiveInput {
                name: i.param,
                defined_name: i.defined_name,
                value: i.value,
                unit: i.unit,
                meaning: i.meaning,
            })
            .collect(),
        grid_sheet: plan.grid_sheet,
        notes: plan.notes,
        header: plan
            .columns
            .iter()
            .map(|c| {
                if c.unit.is_empty() {
                    c.name.clone()
                } else {
                    format!("{} [{}]", c.name, c.unit)
                }
            })
            .collect(),
        first_row: plan.first_row,
        rows: plan
            .rows
            .into_iter()
            .map(|r| {
                r.into_iter()
                    .map(|c| match c {
                        sheet::Cell::Number(v) => LiveCell::Number(v),
                        sheet::Cell::Formula { text, value } => LiveCell::Formula { text, value },
                    })
                    .collect()
            })
            .collect(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ic_text_splits_at_assignments_not_inside_lists() {
        assert_eq!(
            ic_assignments("R0=0.3, thetadot0=5"),
            vec!["R0=0.3", "thetadot0=5"]
        );
        assert_eq!(
            ic_assignments("m=0.6,0.058,h=1"),
            vec!["m=0.6,0.058", "h=1"]
        );
        assert!(ic_assignments(" , ").is_empty());
    }

    #[test]
    fn csv_files_are_numbered_for_several_runs() {
        let p = Path::new("/tmp/out.csv");
        assert_eq!(csv_path(p, 0, 1), PathBuf::from("/tmp/out.csv"));
        assert_eq!(csv_path(p, 1, 3), PathBuf::from("/tmp/out-2.csv"));
    }
}
