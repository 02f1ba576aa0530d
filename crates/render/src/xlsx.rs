//! Workbooks (xlsx) of one or more runs, for students who work in a spreadsheet.
//!
//! Sheets, in order:
//! - **Results**: key, one value column per run, unit, meaning. A list result (one value
//!   per ball) takes one row per element, `v_final[1]`, `v_final[2]`, …, so that every
//!   value is a number a formula can use. A result that does not exist is a blank cell.
//! - **Parameters**: name, symbol, one value column per run (SI units), unit, meaning;
//!   then how the run was integrated (method, step or tolerances, samples).
//! - One sheet per table of each run: `Table` (the activity's time series or its table)
//!   and `Motion` when the activity has a separate motion table; with several runs
//!   `Table 1`, `Motion 1`, `Table 2`, … Headers are `name [unit]`; a missing value (NaN)
//!   is a blank cell.
//! - **Plot**: a native scatter chart of the activity's first plot, built from the cell
//!   ranges of those sheets (so it follows edits to the data), one series per curve and run.
//!
//! - With [`workbook_with`] and a [`LiveSheet`](crate::sheet_xlsx::LiveSheet): the
//!   **Inputs** and **Integration** sheets, the integration as live formulas.
//!
//! Values are in SI units, as everywhere in dynlab.

use crate::RenderError;
use dynlab_activities::param::Value;
use dynlab_activities::view::{self, Source};
use dynlab_activities::{Activity, Numerics, Outcome, Params, ResultValue, Table};
use rust_xlsxwriter::{Chart, ChartType, Format, Workbook, Worksheet, XlsxError};

/// One run to put in a workbook.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Its name (`R0=0.3, thetadot0=5`); empty for a single run.
    pub name: &'a str,
    /// The parameters it ran with.
    pub params: &'a Params<'a>,
    /// What it computed.
    pub outcome: &'a Outcome<'a>,
}

/// The name of run `i`'s sheet for table `base` (`Table`, or `Table 2` among several).
pub fn sheet_name(base: &str, i: usize, runs: usize) -> String {
    if runs == 1 {
        base.to_string()
    } else {
        format!("{base} {}", i + 1)
    }
}

/// The column header of a run's value column.
fn run_header(run: &Run, i: usize, runs: usize) -> String {
    match (runs, run.name.is_empty()) {
        (1, _) => "value".to_string(),
        (_, true) => format!("run {}", i + 1),
        (_, false) => run.name.to_string(),
    }
}

/// The workbook of `runs` of `activity`, as the bytes of an xlsx file.
pub fn workbook(
    activity: &dyn Activity,
    numerics: &Numerics,
    runs: &[Run],
) -> Result<Vec<u8>, RenderError> {
    workbook_with(activity, numerics, runs, None)
}

/// [`workbook`], plus the sheets of `live` (the integration as live formulas, see
/// [`crate::sheet_xlsx`]) after the others.
pub fn workbook_with(
    activity: &dyn Activity,
    numerics: &Numerics,
    runs: &[Run],
    live: Option<&crate::sheet_xlsx::LiveSheet>,
) -> Result<Vec<u8>, RenderError> {
    if runs.is_empty() {
        return Err(RenderError::Empty(
            "a workbook needs at least one run".into(),
        ));
    }
    let bold = Format::new().set_bold();
    let mut wb = Workbook::new();
    results_sheet(wb.add_worksheet(), activity, runs, &bold)?;
    params_sheet(wb.add_worksheet(), numerics, runs, &bold)?;
    for (i, run) in runs.iter().enumerate() {
        table_sheet(
            wb.add_worksheet(),
            &sheet_name("Table", i, runs.len()),
            &run.outcome.table,
            &bold,
        )?;
        if let Some(motion) = &run.outcome.motion {
            table_sheet(
                wb.add_worksheet(),
                &sheet_name("Motion", i, runs.len()),
                motion,
                &bold,
            )?;
        }
    }
    if let Some(chart) = main_chart(activity, runs) {
        let ws = wb.add_worksheet();
        ws.set_name("Plot")?;
        ws.insert_chart(0, 0, &chart)?;
    }
    if let Some(live) = live {
        crate::sheet_xlsx::add_live_sheets(&mut wb, live)?;
    }
    Ok(wb.save_to_buffer()?)
}

fn results_sheet(
    ws: &mut Worksheet,
    activity: &dyn Activity,
    runs: &[Run],
    bold: &Format,
) -> Result<(), XlsxError> {
    ws.set_name("Results")?;
    let n = runs.len() as u16;
    ws.write_string_with_format(0, 0, "key", bold)?;
    for (i, run) in runs.iter().enumerate() {
        ws.write_string_with_format(0, 1 + i as u16, run_header(run, i, runs.len()), bold)?;
    }
    ws.write_string_with_format(0, 1 + n, "unit", bold)?;
    ws.write_string_with_format(0, 2 + n, "meaning", bold)?;
    let mut row = 1;
    for spec in activity.results() {
        // A list takes as many rows as its longest run has elements.
        let len = runs
            .iter()
            .map(|r| match r.outcome.get(spec.key) {
                Some(ResultValue::List(xs)) => Some(xs.len()),
                _ => None,
            })
            .max()
            .flatten();
        let rows: Vec<(String, Option<usize>)> = match len {
            Some(len) => (0..len)
                .map(|k| (format!("{}[{}]", spec.key, k + 1), Some(k)))
                .collect(),
            None => vec![(spec.key.to_string(), None)],
        };
        for (key, element) in rows {
            ws.write_string(row, 0, &key)?;
            for (i, run) in runs.iter().enumerate() {
                let v = match (run.outcome.get(spec.key), element) {
                    (Some(ResultValue::Number(x)), None) => Some(*x),
                    (Some(ResultValue::List(xs)), Some(k)) => xs.get(k).copied(),
                    _ => None,
                };
                if let Some(v) = v.filter(|v| v.is_finite()) {
                    ws.write_number(row, 1 + i as u16, v)?;
                }
            }
            ws.write_string(row, 1 + n, spec.unit)?;
            ws.write_string(row, 2 + n, spec.meaning)?;
            row += 1;
        }
    }
    ws.set_column_width(0, 24)?;
    for c in 1..=n {
        ws.set_column_width(c, 16)?;
    }
    ws.set_column_width(2 + n, 70)?;
    ws.set_freeze_panes(1, 1)?;
    Ok(())
}

fn params_sheet(
    ws: &mut Worksheet,
    numerics: &Numerics,
    runs: &[Run],
    bold: &Format,
) -> Result<(), XlsxError> {
    ws.set_name("Parameters")?;
    let n = runs.len() as u16;
    ws.write_string_with_format(0, 0, "name", bold)?;
    ws.write_string_with_format(0, 1, "symbol", bold)?;
    for (i, run) in runs.iter().enumerate() {
        ws.write_string_with_format(0, 2 + i as u16, run_header(run, i, runs.len()), bold)?;
    }
    ws.write_string_with_format(0, 2 + n, "unit", bold)?;
    ws.write_string_with_format(0, 3 + n, "meaning", bold)?;
    let mut row = 1;
    for (spec, _) in runs[0].params.iter() {
        let len = runs
            .iter()
            .map(|r| match r.params.get(spec.name) {
                Value::List(xs) => Some(xs.len()),
                _ => None,
            })
            .max()
            .flatten();
        let rows: Vec<(String, Option<usize>)> = match len {
            Some(len) => (0..len)
                .map(|k| (format!("{}[{}]", spec.name, k + 1), Some(k)))
                .collect(),
            None => vec![(spec.name.to_string(), None)],
        };
        for (name, element) in rows {
            ws.write_string(row, 0, &name)?;
            ws.write_string(row, 1, spec.symbol)?;
            for (i, run) in runs.iter().enumerate() {
                let col = 2 + i as u16;
                match (run.params.get(spec.name), element) {
                    (Value::Number(x), None) if x.is_finite() => {
                        ws.write_number(row, col, *x)?;
                    }
                    (Value::List(xs), Some(k)) => {
                        if let Some(x) = xs.get(k).filter(|x| x.is_finite()) {
                            ws.write_number(row, col, *x)?;
                        }
                    }
                    (Value::Choice(w), _) => {
                        ws.write_string(row, col, w)?;
                    }
                    _ => {}
                }
            }
            ws.write_string(row, 2 + n, spec.unit())?;
            ws.write_string(row, 3 + n, spec.meaning)?;
            row += 1;
        }
    }
    // How it was integrated: the numbers above depend on it.
    row += 1;
    ws.write_string_with_format(row, 0, "method", bold)?;
    ws.write_string(row, 2, numerics.method.name())?;
    row += 1;
    if numerics.is_fixed_step() {
        ws.write_string(row, 0, "dt")?;
        if let Some(dt) = numerics.dt {
            ws.write_number(row, 2, dt)?;
        }
        ws.write_string(row, 2 + n, "s")?;
        ws.write_string(row, 3 + n, "fixed step")?;
    } else {
        ws.write_string(row, 0, "rtol")?;
        ws.write_number(row, 2, numerics.rtol)?;
        ws.write_string(row, 3 + n, "relative tolerance")?;
        row += 1;
        ws.write_string(row, 0, "atol")?;
        ws.write_number(row, 2, numerics.atol)?;
        ws.write_string(row, 3 + n, "absolute tolerance")?;
    }
    row += 1;
    ws.write_string(row, 0, "samples")?;
    match numerics.samples {
        Some(s) => ws.write_number(row, 2, s as f64)?,
        None => ws.write_string(row, 2, "step points")?,
    };
    ws.write_string(
        row,
        3 + n,
        "time series on this many equally spaced times, or at the step points",
    )?;
    ws.set_column_width(0, 16)?;
    for c in 2..2 + n {
        ws.set_column_width(c, 16)?;
    }
    ws.set_column_width(3 + n, 60)?;
    ws.set_freeze_panes(1, 1)?;
    Ok(())
}

/// The header of a table column: `name [unit]`, or the bare name for pure numbers.
pub fn header(name: &str, unit: &str) -> String {
    view::axis_label(name, unit)
}

fn table_sheet(
    ws: &mut Worksheet,
    name: &str,
    table: &Table,
    bold: &Format,
) -> Result<(), XlsxError> {
    ws.set_name(name)?;
    for (c, column) in table.columns.iter().enumerate() {
        let c = c as u16;
        ws.write_string_with_format(0, c, header(column.name, column.unit), bold)?;
        for (r, &v) in column.values.iter().enumerate() {
            if v.is_finite() {
                ws.write_number(1 + r as u32, c, v)?;
            }
        }
        ws.set_column_width(c, 14)?;
    }
    ws.set_freeze_panes(1, 0)?;
    Ok(())
}

/// The activity's first plot as a native chart over the runs' sheets.
fn main_chart(activity: &dyn Activity, runs: &[Run]) -> Option<Chart> {
    let spec = activity.plots().first()?;
    let labels = view::plot_from(spec, runs[0].outcome);
    let mut chart = Chart::new(ChartType::ScatterStraight);
    let mut any = false;
    for (i, run) in runs.iter().enumerate() {
        let (base, table) = match (spec.source, &run.outcome.motion) {
            (Source::Motion, Some(m)) => ("Motion", m),
            _ => ("Table", &run.outcome.table),
        };
        let sheet = sheet_name(base, i, runs.len());
        let last = table.rows() as u32;
        if last == 0 {
            continue;
        }
        let index = |name: &str| table.columns.iter().position(|c| c.name == name);
        for &(x, y, label) in spec.series {
            let (Some(cx), Some(cy)) = (index(x), index(y)) else {
                continue; // a curve this run does not have (the 20 balls of the list)
            };
            let label = if label.is_empty() {
                view::display_name(y)
            } else {
                label
            };
            let name = if run.name.is_empty() {
                label.to_string()
            } else {
                format!("{label} ({})", run.name)
            };
            chart
                .add_series()
                .set_name(&name)
                .set_categories((sheet.as_str(), 1, cx as u16, last, cx as u16))
                .set_values((sheet.as_str(), 1, cy as u16, last, cy as u16));
            any = true;
        }
    }
    if !any {
        return None;
    }
    chart.title().set_name(spec.title);
    chart.x_axis().set_name(&labels.x_label);
    chart.y_axis().set_name(&labels.y_label);
    chart.set_width(900).set_height(560);
    Some(chart)
}
