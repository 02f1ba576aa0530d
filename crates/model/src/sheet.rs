//! A model as a spreadsheet of live formulas: the paper's Excel method, generated.
//!
//! The paper's students integrated their equations in Excel: one row per time step,
//! each row computed from the one above by Euler (`y + dt·f`) or by Heun's predictor and
//! corrector columns. [`plan`] writes that sheet for a model: an **Inputs** block with one
//! named cell per parameter, and an **Integration** grid whose every cell is a formula of
//! the row above and of those names, so that changing a parameter's cell re-runs the
//! integration in the spreadsheet. The grid is described here as text and numbers
//! ([`SheetPlan`]); `dynlab-render` writes it into the xlsx workbook.
//!
//! # Names
//! Each parameter's cell is a workbook defined name `p_<name>` (`p_k`, `p_m1`, `p_L0`):
//! bare `m1`, `k1`, `L0` or `R0` would be cell references, `R` and `C` are reserved by
//! Excel (R1C1 notation), and names like `pi` or `ln` are functions. Excel's names are
//! case-insensitive, so when two parameters differ only in case (`l` and `L`) the later
//! one gets a numbered suffix (`p_L_2`); the Inputs sheet lists every name. The step is
//! the name `time_step`.
//!
//! # Translation ([`formula`])
//! Excel's precedence differs from the model format's: its unary minus binds tighter
//! than `^` (`-x^2` is `(-x)^2` in Excel, `-(x^2)` here) and its `^` groups to the left
//! (`2^3^2` is 64 in Excel, 2⁹ here). The translation therefore brackets every negation
//! and both sides of every power that are not a number, a name or a call. `atan2(y, x)`
//! becomes `ATAN2(x, y)` (Excel's arguments are swapped), `pi` becomes `PI()`, and the
//! functions take their Excel names (`ln` → `LN`, `log10` → `LOG10`, `sign` → `SIGN`, …).
//!
//! # What the sheet does not hold
//! Events, results and the stop of a run are not in it: the sheet integrates from 0 to
//! `t_end` (its rows are fixed when it is written; a larger `t_end` or a smaller step in
//! the sheet than the file was written with ends the grid early, and rows past `t_end`
//! repeat the last state). Where the spreadsheet and dynlab's functions differ
//! (Excel's `ATAN2(0, 0)` and `0^0` are errors, Rust's are 0 and 1) the sheet shows the
//! spreadsheet's error.

use crate::expr::{BinOp, Expr, ExprKind, Func};
use crate::model::{Model, Sym};
use std::collections::HashSet;

/// Which fixed-step scheme the sheet writes.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scheme {
    /// y_{k+1} = y_k + h f(t_k, y_k).
    Euler,
    /// Heun (explicit trapezoidal rule): predictor ỹ = y_k + h f(t_k, y_k), corrector
    /// y_{k+1} = y_k + h (f(t_k, y_k) + f(t_{k+1}, ỹ)) / 2.
    Heun,
}

/// A parameter's named cell.
#[derive(Debug, Clone, PartialEq)]
pub struct Input {
    /// The model's name (`L0`).
    pub param: String,
    /// The workbook's defined name (`p_L0`).
    pub defined_name: String,
    /// Its value (SI).
    pub value: f64,
    /// SI unit ("" for pure numbers).
    pub unit: String,
    /// One line of meaning.
    pub meaning: String,
}

/// One cell of the integration grid.
#[derive(Debug, Clone, PartialEq)]
pub enum Cell {
    /// A constant (the step counter k).
    Number(f64),
    /// A formula, with its leading `=`, and the value it gives (computed by dynlab with
    /// the same arithmetic: what a spreadsheet shows before it recalculates).
    Formula {
        /// The formula text.
        text: String,
        /// Its value.
        value: f64,
    },
}

/// What a column of the grid holds.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Role {
    /// The step counter k.
    Step,
    /// Time.
    Time,
    /// A state of the model (its value at t_k).
    State,
    /// An output of the model at t_k.
    Output,
    /// A derivative f(t_k, y_k).
    Slope,
    /// A predictor column (Heun): ỹ, an output at ỹ, or f(t_{k+1}, ỹ).
    Predictor,
}

/// A column of the grid.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// Header (`R`, `R'`, `R~`).
    pub name: String,
    /// SI unit ("" when not known).
    pub unit: String,
    /// What it holds.
    pub role: Role,
}

/// The live sheet of one model run, ready to be written.
#[derive(Debug, Clone, PartialEq)]
pub struct SheetPlan {
    /// Euler or Heun.
    pub scheme: Scheme,
    /// Name of the sheet with the named cells.
    pub inputs_sheet: String,
    /// One named cell per parameter, then the step (`time_step`), in this order, from
    /// row 2 of the inputs sheet (row 1 is the header): cell `B{2+i}`.
    pub inputs: Vec<Input>,
    /// Name of the sheet with the grid.
    pub grid_sheet: String,
    /// Lines explaining the sheet, written above the grid.
    pub notes: Vec<String>,
    /// The grid's columns.
    pub columns: Vec<Column>,
    /// The grid's rows (k = 0, 1, …), one cell per column; the first row is written at
    /// 0-based sheet row [`SheetPlan::first_row`].
    pub rows: Vec<Vec<Cell>>,
    /// 0-based sheet row of k = 0 (the header is the row above). The last row has no
    /// predictor cells (Heun): there is no step after it.
    pub first_row: u32,
}

/// Why a model cannot be written as a sheet.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("{field}: {message}")]
pub struct SheetError {
    /// The parameter, equation or option at fault.
    pub field: String,
    /// What is wrong.
    pub message: String,
}

fn err(field: impl Into<String>, message: impl Into<String>) -> SheetError {
    SheetError {
        field: field.into(),
        message: message.into(),
    }
}

/// The spreadsheet name of a function.
fn excel_function(f: Func) -> &'static str {
    match f {
        Func::Sin => "SIN",
        Func::Cos => "COS",
        Func::Tan => "TAN",
        Func::Asin => "ASIN",
        Func::Acos => "ACOS",
        Func::Atan => "ATAN",
        Func::Atan2 => "ATAN2",
        Func::Sinh => "SINH",
        Func::Cosh => "COSH",
        Func::Tanh => "TANH",
        Func::Exp => "EXP",
        Func::Ln => "LN",
        Func::Log10 => "LOG10",
        Func::Sqrt => "SQRT",
        Func::Abs => "ABS",
        Func::Min => "MIN",
        Func::Max => "MAX",
        Func::Sign => "SIGN",
    }
}

/// A number as formula text that reads back as the same f64 (Rust's shortest
/// round-trip form; an exponent as `E`). Negative numbers are bracketed.
fn number(v: f64) -> Result<String, String> {
    if !v.is_finite() {
        return Err(format!("the number {v} has no spreadsheet form"));
    }
    let text = format!("{:?}", v.abs()).replace('e', "E");
    let text = text.strip_suffix(".0").unwrap_or(&text).to_string();
    Ok(if v < 0.0 || (v == 0.0 && v.is_sign_negative()) {
        format!("(-{text})")
    } else {
        text
    })
}

/// Binding strength in the output: + − 1, * / 2, ^ 3, atoms 4.
fn strength(e: &Expr) -> u8 {
    match &e.kind {
        ExprKind::Bin(BinOp::Add | BinOp::Sub, ..) => 1,
        ExprKind::Bin(BinOp::Mul | BinOp::Div, ..) => 2,
        ExprKind::Bin(BinOp::Pow, ..) => 3,
        // A negation is always bracketed where it is an operand (see the module notes).
        ExprKind::Neg(_) => 0,
        ExprKind::Num(v) if *v < 0.0 => 0,
        _ => 4,
    }
}

/// `e` as spreadsheet formula text (without the leading `=`); `cell(name)` gives the
/// text of every name other than `pi` (a cell reference such as `C7` or a defined name
/// such as `p_k`), or None for a name the sheet does not know.
///
/// ```
/// use dynlab_model::{expr::Expr, sheet::formula};
/// let e = Expr::parse("-x^2 + atan2(y, x)*pi").unwrap();
/// let f = formula(&e, &|n| Some(format!("{n}_cell"))).unwrap();
/// assert_eq!(f, "(-(x_cell^2))+ATAN2(x_cell,y_cell)*PI()");
/// ```
pub fn formula(e: &Expr, cell: &dyn Fn(&str) -> Option<String>) -> Result<String, String> {
    let wrap = |s: String, bracket: bool| if bracket { format!("({s})") } else { s };
    Ok(match &e.kind {
        ExprKind::Num(v) => number(*v)?,
        ExprKind::Var(n) if n == "pi" => "PI()".to_string(),
        ExprKind::Var(n) => {
            cell(n).ok_or_else(|| format!("the name '{n}' has no cell in the sheet"))?
        }
        // Excel's unary minus binds tighter than ^: bracket the operand unless it is an
        // atom, so -(x^2) stays -(x^2).
        ExprKind::Neg(a) => format!("-{}", wrap(formula(a, cell)?, strength(a) < 4)),
        ExprKind::Bin(op, a, b) => {
            let (sa, sb) = (formula(a, cell)?, formula(b, cell)?);
            let (ka, kb) = (strength(a), strength(b));
            let (left, right) = match op {
                // A right operand of equal strength keeps its brackets: a − (b + c) and
                // a/(b*c) must, and a + (b + c), a*(b/c) keep the model's order of
                // evaluation (the same rounding as dynlab's).
                BinOp::Add => (ka < 1, kb <= 1),
                BinOp::Sub => (ka < 1, kb <= 1),
                BinOp::Mul => (ka < 2, kb <= 2),
                BinOp::Div => (ka < 2, kb <= 2),
                // Excel's ^ groups to the left and is weaker than its unary minus: both
                // sides bracketed unless atoms.
                BinOp::Pow => (ka < 4, kb < 4),
            };
            let symbol = match op {
                BinOp::Add => "+",
                BinOp::Sub => "-",
                BinOp::Mul => "*",
                BinOp::Div => "/",
                BinOp::Pow => "^",
            };
            format!("{}{symbol}{}", wrap(sa, left), wrap(sb, right))
        }
        ExprKind::Call(f, args) => {
            let mut texts = args
                .iter()
                .map(|a| formula(a, cell))
                .collect::<Result<Vec<_>, _>>()?;
            // atan2(y, x) is ATAN2(x, y) in every spreadsheet.
            if *f == Func::Atan2 {
                texts.reverse();
            }
            format!("{}({})", excel_function(*f), texts.join(","))
        }
    })
}

/// The defined names of the model's parameters, in [`Model::params`] order: `p_<name>`,
/// with `_2`, `_3`, … added where Excel's case-insensitive names would collide.
pub fn defined_names(model: &Model) -> Vec<String> {
    let mut taken: HashSet<String> = HashSet::new();
    taken.insert(STEP_NAME.to_ascii_lowercase());
    model
        .params
        .iter()
        .map(|p| {
            let base = format!("p_{}", p.name);
            let mut name = base.clone();
            let mut k = 2;
            while !taken.insert(name.to_ascii_lowercase()) {
                name = format!("{base}_{k}");
                k += 1;
            }
            name
        })
        .collect()
}

/// The defined name of the step cell.
pub const STEP_NAME: &str = "time_step";

/// Column letters of 0-based column `c` (0 → A, 26 → AA).
pub fn column_letters(c: usize) -> String {
    let mut c = c + 1;
    let mut s = Vec::new();
    while c > 0 {
        let r = (c - 1) % 26;
        s.push(b'A' + r as u8);
        c = (c - 1) / 26;
    }
    s.reverse();
    String::from_utf8(s).unwrap_or_default()
}

/// The number of fixed steps over a run of length `t_end` (t_end − t0), as `dynlab_core` takes them (a ratio
/// within 1e-9 of a whole number is that number; the last step ends on t_end).
fn steps(t_end: f64, dt: f64) -> usize {
    let r = t_end / dt;
    let k = if (r - r.round()).abs() <= 1e-9 * r.max(1.0) {
        r.round()
    } else {
        r.ceil()
    };
    (k as usize).max(1)
}

/// The largest grid written: a million cells would make a workbook of tens of
/// megabytes that spreadsheets open slowly.
pub const MAX_ROWS: usize = 200_000;

/// The live sheet of `model` run with parameter values `values` (one per
/// [`Model::params`], SI) by `scheme` at step `dt` from 0 to `t_end`.
pub fn plan(
    model: &Model,
    values: &[f64],
    scheme: Scheme,
    dt: f64,
) -> Result<SheetPlan, SheetError> {
    if !(dt.is_finite() && dt > 0.0) {
        return Err(err("dt", format!("must be a positive step, got {dt}")));
    }
    // A Lagrangian model whose accelerations were solved symbolically is written with
    // those formulas, as if typed; the others would need M q'' = f solved in every row.
    let explicit;
    let model = match &model.lagrange {
        Some(lag) if !lag.solved.is_empty() => {
            explicit = model.with_solved_accelerations();
            &explicit
        }
        Some(lag) if !lag.constraints.is_empty() => {
            return Err(err(
                "lagrangian.constraints",
                "this [lagrangian] model has constraints: its accelerations and constraint forces come from solving M q'' = f + Jᵀλ with the constraints at every step, which the sheet's formulas do not do: write it in coordinates that satisfy the constraints (an angle for a rod), or type the equations solved for the accelerations, to get a live sheet",
            ));
        }
        Some(_) => {
            return Err(err(
                "lagrangian",
                "this [lagrangian] model's accelerations come from solving M q'' = f at every step (its mass matrix is neither diagonal nor of one or two coordinates, so dynlab does not invert it symbolically), which the sheet's formulas do not do: type the equations solved for the accelerations to get a live sheet",
            ));
        }
        None => model,
    };
    if model.coupled.is_some() {
        return Err(err(
            "equations",
            "implicit equations (linear in the accelerations, not solved for them) are solved as M q'' = f at every step, which the sheet's formulas do not do: solve them for the accelerations and type those to get a live sheet",
        ));
    }
    let t_end_index = model
        .params
        .iter()
        .position(|p| p.name == "t_end")
        .ok_or_else(|| err("t_end", "the model has no t_end"))?;
    let t_end = values[t_end_index];
    let t0 = model.start_time(values);
    let n_steps = steps(t_end - t0, dt);
    if n_steps + 1 > MAX_ROWS {
        return Err(err(
            "dt",
            format!(
                "{n_steps} steps of {dt} s to t_end = {t_end} s make too large a sheet (at most {MAX_ROWS} rows): use a larger --dt or a shorter t_end"
            ),
        ));
    }
    let names_owned = defined_names(model);
    let names = &names_owned;
    let mut inputs: Vec<Input> = model
        .params
        .iter()
        .zip(names)
        .zip(values)
        .map(|((p, name), &value)| Input {
            param: p.name.clone(),
            defined_name: name.clone(),
            value,
            unit: p.dimension.si_unit().to_string(),
            meaning: p.meaning.clone(),
        })
        .collect();
    inputs.push(Input {
        param: "dt".into(),
        defined_name: STEP_NAME.into(),
        value: dt,
        unit: "s".into(),
        meaning: format!("the integration step ({:?}: each row is one step)", scheme),
    });

    let n = model.states.len();
    let m = model.outputs.len();
    // Columns: k, t, states, outputs, slopes; Heun adds ỹ, the outputs the equations
    // need at ỹ, and the slopes there.
    let needed = outputs_needed(model);
    let mut columns = vec![
        Column {
            name: "k".into(),
            unit: String::new(),
            role: Role::Step,
        },
        Column {
            name: "t".into(),
            unit: "s".into(),
            role: Role::Time,
        },
    ];
    let state_unit = |i: usize| model.states[i].unit.clone();
    for (i, s) in model.states.iter().enumerate() {
        columns.push(Column {
            name: s.name.clone(),
            unit: state_unit(i),
            role: Role::State,
        });
    }
    for o in &model.outputs {
        columns.push(Column {
            name: o.name.clone(),
            unit: o.unit.clone(),
            role: Role::Output,
        });
    }
    let slope_unit = |i: usize| {
        let u = state_unit(i);
        if u.is_empty() {
            "1/s".into()
        } else {
            format!("{u}/s")
        }
    };
    for (i, s) in model.states.iter().enumerate() {
        columns.push(Column {
            name: format!("{}'", s.name),
            unit: slope_unit(i),
            role: Role::Slope,
        });
    }
    let (col_t, col_state, col_out, col_slope) = (1, 2, 2 + n, 2 + n + m);
    let col_pred = col_slope + n;
    let col_pred_out = col_pred + n;
    let col_pred_slope = col_pred_out + needed.len();
    if scheme == Scheme::Heun {
        for (i, s) in model.states.iter().enumerate() {
            columns.push(Column {
                name: format!("{}~", s.name),
                unit: state_unit(i),
                role: Role::Predictor,
            });
        }
        for &j in &needed {
            columns.push(Column {
                name: format!("{}~", model.outputs[j].name),
                unit: model.outputs[j].unit.clone(),
                role: Role::Predictor,
            });
        }
        for (i, s) in model.states.iter().enumerate() {
            columns.push(Column {
                name: format!("{}'~", s.name),
                unit: slope_unit(i),
                role: Role::Predictor,
            });
        }
    }

    let first_row: u32 = (NOTES_LINES + 2) as u32;
    // A1 reference of column c in grid row k.
    let at_fn = |c: usize, k: usize| format!("{}{}", column_letters(c), first_row as usize + k + 1);
    let at = &at_fn;
    let param_name = |name: &str| -> Option<String> {
        match model.sym(name)? {
            Sym::Param(i) => Some(names[i].clone()),
            _ => None,
        }
    };
    // The cell of `name` in row k: the main block, or (predictor) Heun's ỹ block, where
    // t is t_{k+1}.
    let needed_ref = &needed;
    let resolve = move |k: usize, predictor: bool| {
        let needed = needed_ref;
        move |name: &str| -> Option<String> {
            match model.sym(name)? {
                Sym::T => Some(at(col_t, if predictor { k + 1 } else { k })),
                Sym::Param(i) => Some(names[i].clone()),
                Sym::State(i) => Some(at(if predictor { col_pred } else { col_state } + i, k)),
                // Refused above: no Lagrangian or implicit model reaches here.
                Sym::Accel(_) | Sym::Multiplier(_) => None,
                Sym::Output(j) => {
                    if predictor {
                        let p = needed.iter().position(|&x| x == j)?;
                        Some(at(col_pred_out + p, k))
                    } else {
                        Some(at(col_out + j, k))
                    }
                }
            }
        }
    };
    let translate = move |e: &Expr, field: &str, k: usize, predictor: bool| {
        formula(e, &resolve(k, predictor))
            .map(|f| format!("={f}"))
            .map_err(|m| err(field, m))
    };

    // The values every formula gives, computed here by the same arithmetic in the same
    // order (the compiled model), stored with the formulas so that a spreadsheet that
    // shows stored values before recalculating (LibreOffice's default for xlsx) shows
    // the right numbers from the start.
    let values_grid = simulate(model, values, scheme, dt, [t0, t_end], n_steps, &needed)?;
    // A start time other than 0 is the parameter t0's cell.
    let start = model
        .start_index()
        .map(|i| format!("{}+", names[i]))
        .unwrap_or_default();
    let mut rows = Vec::with_capacity(n_steps + 1);
    for (k, cached) in values_grid.into_iter().enumerate() {
        let mut row: Vec<String> = Vec::with_capacity(columns.len());
        // t_k = k dt, the last row on t_end (as the core takes fixed steps); rows past
        // t_end (a larger step typed in the sheet) stay at t_end.
        row.push(format!(
            "=MIN({start}{k}*{STEP_NAME},{})",
            names[t_end_index]
        ));
        for (i, s) in model.states.iter().enumerate() {
            row.push(if k == 0 {
                formula(&s.initial.expr, &param_name)
                    .map(|f| format!("={f}"))
                    .map_err(|m| err(format!("state.{}", s.name), m))?
            } else {
                // y_k from row k−1, with h = t_k − t_{k−1}.
                let (y, h) = (
                    at(col_state + i, k - 1),
                    format!("({}-{})", at(col_t, k), at(col_t, k - 1)),
                );
                match scheme {
                    Scheme::Euler => format!("={y}+{h}*{}", at(col_slope + i, k - 1)),
                    Scheme::Heun => format!(
                        "={y}+{h}*({}+{})/2",
                        at(col_slope + i, k - 1),
                        at(col_pred_slope + i, k - 1)
                    ),
                }
            });
        }
        for o in &model.outputs {
            row.push(translate(&o.expr.expr, &o.name, k, false)?);
        }
        for eq in &model.equations {
            row.push(translate(&eq.rhs.expr, &eq.lhs, k, false)?);
        }
        // Heun's predictor of the step from row k to k + 1 (the last row has none).
        if scheme == Scheme::Heun && k < n_steps {
            let h = format!("({}-{})", at(col_t, k + 1), at(col_t, k));
            for i in 0..n {
                row.push(format!(
                    "={}+{h}*{}",
                    at(col_state + i, k),
                    at(col_slope + i, k)
                ));
            }
            for &j in &needed {
                let o = &model.outputs[j];
                row.push(translate(&o.expr.expr, &o.name, k, true)?);
            }
            for eq in &model.equations {
                row.push(translate(&eq.rhs.expr, &eq.lhs, k, true)?);
            }
        }
        let mut cells = vec![Cell::Number(k as f64)];
        cells.extend(
            row.into_iter()
                .zip(&cached[1..])
                .map(|(text, &value)| Cell::Formula { text, value }),
        );
        rows.push(cells);
    }

    let mut notes = vec![
        format!(
            "{} integrated by {} from t = 0 to t_end, one row per step: every cell is a formula of the row above and of the named cells of the sheet '{INPUTS_SHEET}'. Change a value there and the sheet re-runs.",
            if model.title.is_empty() {
                &model.id
            } else {
                &model.title
            },
            match scheme {
                Scheme::Euler =>
                    "Euler's method, y(k+1) = y(k) + h·f(t(k), y(k)), h = t(k+1) − t(k)",
                Scheme::Heun =>
                    "Heun's method: predictor y~ = y(k) + h·f(t(k), y(k)), corrector y(k+1) = y(k) + h·(f(t(k), y(k)) + f(t(k+1), y~))/2",
            }
        ),
        format!(
            "Names: each parameter is the defined name p_<name> (p_k, p_L0: a bare L0 or R would be a cell reference), the step is {STEP_NAME}. Columns NAME' are the derivatives f; columns ending in ~ are Heun's predictor."
        ),
        format!(
            "The grid has {} rows, fixed when it was written: a smaller step or a larger t_end typed in '{INPUTS_SHEET}' ends it early; rows past t_end repeat the last state. Events and results are not in this sheet (see the Results sheet). The values stored with the formulas are dynlab's; Excel recomputes them on opening, LibreOffice when an input changes (Data > Calculate > Recalculate Hard recomputes everything).",
            n_steps + 1
        ),
    ];
    notes.truncate(NOTES_LINES);
    Ok(SheetPlan {
        scheme,
        inputs_sheet: INPUTS_SHEET.into(),
        inputs,
        grid_sheet: GRID_SHEET.into(),
        notes,
        columns,
        rows,
        first_row,
    })
}

/// The value of every cell of the grid, row by row in column order (k, t, states,
/// outputs, slopes, then Heun's predictor columns), by the sheet's own arithmetic.
fn simulate(
    model: &Model,
    values: &[f64],
    scheme: Scheme,
    dt: f64,
    [t0, t_end]: [f64; 2],
    n_steps: usize,
    needed: &[usize],
) -> Result<Vec<Vec<f64>>, SheetError> {
    use dynlab_core::System;
    let stopped = |e: dynlab_core::budget::Exhausted| {
        err(
            "model",
            crate::limits::exhausted_message(&e, "compiling the equations for the sheet"),
        )
    };
    let sys = model.system(values).map_err(stopped)?;
    let out_exprs: Vec<Expr> = model.outputs.iter().map(|o| o.expr.expr.clone()).collect();
    let outs = model.program(&out_exprs, values).map_err(stopped)?;
    let mut regs = outs.registers();
    let mut y = model
        .initial_state(values)
        .map_err(|e| err(e.field, e.message))?;
    let (n, m) = (y.len(), model.outputs.len());
    let (mut o, mut f, mut op, mut fp) = (vec![0.0; m], vec![0.0; n], vec![0.0; m], vec![0.0; n]);
    let t_of = |k: usize| (t0 + k as f64 * dt).min(t_end);
    let mut grid = Vec::with_capacity(n_steps + 1);
    for k in 0..=n_steps {
        let t = t_of(k);
        outs.eval(t, &y, &mut regs, &mut o);
        sys.rhs(t, &y, &mut f);
        let mut row = Vec::with_capacity(2 + 3 * n + m + needed.len());
        row.push(k as f64);
        row.push(t);
        row.extend_from_slice(&y);
        row.extend_from_slice(&o);
        row.extend_from_slice(&f);
        if k == n_steps {
            grid.push(row);
            break;
        }
        let (t1, h) = (t_of(k + 1), t_of(k + 1) - t);
        match scheme {
            Scheme::Euler => {
                for i in 0..n {
                    y[i] += h * f[i];
                }
            }
            Scheme::Heun => {
                let yp: Vec<f64> = (0..n).map(|i| y[i] + h * f[i]).collect();
                outs.eval(t1, &yp, &mut regs, &mut op);
                sys.rhs(t1, &yp, &mut fp);
                row.extend_from_slice(&yp);
                row.extend(needed.iter().map(|&j| op[j]));
                row.extend_from_slice(&fp);
                for i in 0..n {
                    y[i] += h * (f[i] + fp[i]) / 2.0;
                }
            }
        }
        grid.push(row);
    }
    Ok(grid)
}

/// Lines of notes above the grid.
const NOTES_LINES: usize = 3;
/// Name of the sheet of named inputs.
pub const INPUTS_SHEET: &str = "Inputs";
/// Name of the sheet of the live grid.
pub const GRID_SHEET: &str = "Integration";

/// The outputs the equations use, directly or through other outputs, in output order.
fn outputs_needed(model: &Model) -> Vec<usize> {
    let mut need = vec![false; model.outputs.len()];
    let mut stack: Vec<usize> = Vec::new();
    let visit = |e: &Expr, stack: &mut Vec<usize>| {
        e.visit_names(&mut |name, _| {
            if let Some(Sym::Output(j)) = model.sym(name) {
                stack.push(j);
            }
        });
    };
    for eq in &model.equations {
        visit(&eq.rhs.expr, &mut stack);
    }
    while let Some(j) = stack.pop() {
        if !need[j] {
            need[j] = true;
            visit(&model.outputs[j].expr.expr, &mut stack);
        }
    }
    (0..need.len()).filter(|&j| need[j]).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn f(text: &str) -> String {
        let e = Expr::parse(text).unwrap_or_else(|e| panic!("{text}: {}", e.message));
        formula(&e, &|n| Some(n.to_uppercase() + "1")).unwrap()
    }

    /// A small evaluator of spreadsheet formulas with Excel's own rules (unary minus
    /// binds tighter than ^, ^ groups to the left, ATAN2(x, y)): the reference the
    /// translation must agree with. Cell references `X1` read `cells`.
    struct Excel<'a> {
        s: &'a [u8],
        i: usize,
        cells: &'a dyn Fn(&str) -> f64,
    }

    impl Excel<'_> {
        fn peek(&self) -> Option<u8> {
            self.s.get(self.i).copied()
        }
        fn eat(&mut self, c: u8) -> bool {
            if self.peek() == Some(c) {
                self.i += 1;
                true
            } else {
                false
            }
        }
        fn sum(&mut self) -> f64 {
            let mut v = self.product();
            loop {
                if self.eat(b'+') {
                    v += self.product();
                } else if self.eat(b'-') {
                    v -= self.product();
                } else {
                    return v;
                }
            }
        }
        fn product(&mut self) -> f64 {
            let mut v = self.power();
            loop {
                if self.eat(b'*') {
                    v *= self.power();
                } else if self.eat(b'/') {
                    v /= self.power();
                } else {
                    return v;
                }
            }
        }
        // Left-associative, operands are negations: Excel's rules.
        fn power(&mut self) -> f64 {
            let mut v = self.negation();
            while self.eat(b'^') {
                v = v.powf(self.negation());
            }
            v
        }
        fn negation(&mut self) -> f64 {
            if self.eat(b'-') {
                -self.negation()
            } else {
                self.primary()
            }
        }
        fn primary(&mut self) -> f64 {
            if self.eat(b'(') {
                let v = self.sum();
                assert!(self.eat(b')'), "unclosed bracket");
                return v;
            }
            let start = self.i;
            if self.peek().is_some_and(|c| c.is_ascii_digit() || c == b'.') {
                while self.peek().is_some_and(|c| c.is_ascii_digit() || c == b'.') {
                    self.i += 1;
                }
                if self.eat(b'E') {
                    let _ = self.eat(b'-') || self.eat(b'+');
                    while self.peek().is_some_and(|c| c.is_ascii_digit()) {
                        self.i += 1;
                    }
                }
                let text = std::str::from_utf8(&self.s[start..self.i]).unwrap();
                return text.parse().unwrap();
            }
            while self
                .peek()
                .is_some_and(|c| c.is_ascii_alphanumeric() || c == b'_')
            {
                self.i += 1;
            }
            let name = std::str::from_utf8(&self.s[start..self.i])
                .unwrap()
                .to_string();
            assert!(!name.is_empty(), "expected an operand at {}", self.i);
            if !self.eat(b'(') {
                return (self.cells)(&name);
            }
            let mut args = Vec::new();
            if !self.eat(b')') {
                loop {
                    args.push(self.sum());
                    if self.eat(b')') {
                        break;
                    }
                    assert!(self.eat(b','), "expected , or )");
                }
            }
            let a = |k: usize| args[k];
            match name.as_str() {
                "PI" => std::f64::consts::PI,
                "SIN" => a(0).sin(),
                "COS" => a(0).cos(),
                "TAN" => a(0).tan(),
                "ASIN" => a(0).asin(),
                "ACOS" => a(0).acos(),
                "ATAN" => a(0).atan(),
                // ATAN2(x, y) = the angle of the point (x, y).
                "ATAN2" => a(1).atan2(a(0)),
                "SINH" => a(0).sinh(),
                "COSH" => a(0).cosh(),
                "TANH" => a(0).tanh(),
                "EXP" => a(0).exp(),
                "LN" => a(0).ln(),
                "LOG10" => a(0).log10(),
                "SQRT" => a(0).sqrt(),
                "ABS" => a(0).abs(),
                "MIN" => a(0).min(a(1)),
                "MAX" => a(0).max(a(1)),
                "SIGN" => {
                    if a(0) > 0.0 {
                        1.0
                    } else if a(0) < 0.0 {
                        -1.0
                    } else {
                        // 0, or an error (NaN) passed on, as spreadsheets do.
                        a(0)
                    }
                }
                other => panic!("unknown spreadsheet function {other}"),
            }
        }
    }

    const X: f64 = 0.7;
    const Y: f64 = -1.3;
    const Z: f64 = 2.5;

    fn excel_eval(formula: &str) -> f64 {
        let cells = |n: &str| match n {
            "X1" => X,
            "Y1" => Y,
            "Z1" => Z,
            other => panic!("unknown cell {other}"),
        };
        let mut p = Excel {
            s: formula.as_bytes(),
            i: 0,
            cells: &cells,
        };
        let v = p.sum();
        assert_eq!(p.i, formula.len(), "trailing text in {formula}");
        v
    }

    fn model_eval(text: &str) -> f64 {
        let e = Expr::parse(text).unwrap();
        let lookup = |n: &str| match n {
            "x" => Some(X),
            "y" => Some(Y),
            "z" => Some(Z),
            _ => None,
        };
        crate::compile::eval_once(&e, &lookup).unwrap()
    }

    /// The translation evaluated by Excel's rules equals the model's own evaluation.
    fn agrees(text: &str) {
        let (a, b) = (model_eval(text), excel_eval(&f(text)));
        assert!(
            (a.is_nan() && b.is_nan()) || a == b || (a - b).abs() <= 1e-13 * a.abs().max(1e-300),
            "{text}: model {a} vs spreadsheet {b} for '{}'",
            f(text)
        );
    }

    #[test]
    fn every_function_has_its_spreadsheet_name() {
        for (text, want) in [
            ("sin(x)", "SIN(X1)"),
            ("cos(x)", "COS(X1)"),
            ("tan(x)", "TAN(X1)"),
            ("asin(x)", "ASIN(X1)"),
            ("acos(x)", "ACOS(X1)"),
            ("atan(x)", "ATAN(X1)"),
            ("sinh(x)", "SINH(X1)"),
            ("cosh(x)", "COSH(X1)"),
            ("tanh(x)", "TANH(X1)"),
            ("exp(x)", "EXP(X1)"),
            ("ln(x)", "LN(X1)"),
            ("log10(x)", "LOG10(X1)"),
            ("sqrt(x)", "SQRT(X1)"),
            ("abs(y)", "ABS(Y1)"),
            ("min(x, y)", "MIN(X1,Y1)"),
            ("max(x, y)", "MAX(X1,Y1)"),
            ("sign(y)", "SIGN(Y1)"),
            // Excel's ATAN2 takes x first.
            ("atan2(y, x)", "ATAN2(X1,Y1)"),
            ("pi", "PI()"),
            ("2*pi*x", "2*PI()*X1"),
        ] {
            assert_eq!(f(text), want, "{text}");
            agrees(text);
        }
    }

    #[test]
    fn precedence_traps() {
        for (text, want) in [
            // Excel: -x^2 would be (-x)^2.
            ("-x^2", "-(X1^2)"),
            ("(-x)^2", "(-X1)^2"),
            ("-x", "-X1"),
            ("--x", "-(-X1)"),
            // Excel's ^ groups to the left: 2^3^2 would be 64 there.
            ("2^3^2", "2^(3^2)"),
            ("(2^3)^2", "(2^3)^2"),
            ("x^-1", "X1^(-1)"),
            ("x^(y + 1)", "X1^(Y1+1)"),
            ("(x + y)^2", "(X1+Y1)^2"),
            ("x - (y - z)", "X1-(Y1-Z1)"),
            ("x - y - z", "X1-Y1-Z1"),
            ("x/(y*z)", "X1/(Y1*Z1)"),
            ("x/y/z", "X1/Y1/Z1"),
            ("x*(y/z)", "X1*(Y1/Z1)"),
            ("x*-y", "X1*(-Y1)"),
            ("x - -y", "X1-(-Y1)"),
            ("-(x + y)*z", "(-(X1+Y1))*Z1"),
            ("2*x^2", "2*X1^2"),
            ("1.5e-3*x", "0.0015*X1"),
            ("1e300*x", "1E300*X1"),
            ("sin(x)^2", "SIN(X1)^2"),
            ("-sin(x)^2", "-(SIN(X1)^2)"),
        ] {
            assert_eq!(f(text), want, "{text}");
            agrees(text);
        }
    }

    #[test]
    fn unknown_names_are_refused_by_name() {
        let e = Expr::parse("x + w").unwrap();
        let msg = formula(&e, &|n| (n == "x").then(|| "A1".into())).unwrap_err();
        assert!(msg.contains("'w'"), "{msg}");
    }

    #[test]
    fn names_that_collide_in_a_case_blind_spreadsheet_are_told_apart() {
        let text = "[model]\nid = \"c\"\n[params]\nl = \"1 m\"\nL = \"2 m\"\nR = \"3 m\"\n[state]\nx = 0\n[equations]\n\"x'\" = \"l + L + R\"\n";
        let model = Model::parse(text).unwrap();
        let names = defined_names(&model);
        let lower: HashSet<String> = names.iter().map(|n| n.to_lowercase()).collect();
        assert_eq!(lower.len(), names.len(), "{names:?}");
        assert_eq!(&names[..3], ["p_l", "p_L_2", "p_R"]);
    }

    #[test]
    fn column_letters_run_past_z() {
        assert_eq!(column_letters(0), "A");
        assert_eq!(column_letters(25), "Z");
        assert_eq!(column_letters(26), "AA");
        assert_eq!(column_letters(701), "ZZ");
        assert_eq!(column_letters(702), "AAA");
    }

    fn expr_text() -> impl Strategy<Value = String> {
        let leaf = prop_oneof![
            Just("x".to_string()),
            Just("y".to_string()),
            Just("z".to_string()),
            Just("pi".to_string()),
            (0u32..40).prop_map(|k| format!("{}", f64::from(k) / 8.0)),
        ];
        leaf.prop_recursive(5, 40, 3, |inner| {
            prop_oneof![
                (inner.clone(), inner.clone(), 0usize..5).prop_map(|(a, b, op)| {
                    format!("{a} {} {b}", ["+", "-", "*", "/", "^"][op])
                }),
                (inner.clone(), inner.clone(), 0usize..5).prop_map(|(a, b, op)| {
                    format!("({a}) {} ({b})", ["+", "-", "*", "/", "^"][op])
                }),
                inner.clone().prop_map(|a| format!("-{a}")),
                inner.clone().prop_map(|a| format!("-({a})")),
                (inner.clone(), 0usize..15).prop_map(|(a, k)| {
                    let f = [
                        "sin", "cos", "tan", "atan", "sinh", "cosh", "tanh", "exp", "ln", "log10",
                        "sqrt", "abs", "sign", "asin", "acos",
                    ][k];
                    format!("{f}({a})")
                }),
                (inner.clone(), inner, 0usize..3)
                    .prop_map(|(a, b, k)| { format!("{}({a}, {b})", ["atan2", "min", "max"][k]) }),
            ]
        })
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(2000))]
        /// Random expressions: the formula, read with Excel's precedence, computes what
        /// the model computes (NaN where the model gives NaN).
        #[test]
        fn translated_formulas_compute_what_the_model_computes(text in expr_text()) {
            let Ok(_) = Expr::parse(&text) else { return Ok(()) };
            let (a, b) = (model_eval(&text), excel_eval(&f(&text)));
            prop_assert!(
                (a.is_nan() && b.is_nan()) || a == b
                    || (a.is_infinite() && b.is_infinite() && a.signum() == b.signum())
                    || (a - b).abs() <= 1e-9 * a.abs().max(1e-300),
                "{} : model {} vs spreadsheet {} for '{}'", text, a, b, f(&text)
            );
        }
    }
}

#[cfg(test)]
mod plan_tests {
    use super::*;
    use dynlab_activities::{Activity, Numerics};

    /// The values stored with the formulas are those of dynlab's own fixed-step run (the
    /// core's Runge–Kutta loop, an independent path), for both schemes.
    #[test]
    fn stored_values_are_the_runs_numbers() {
        let text = crate::builtin::builtin_model("elastic-pendulum").unwrap();
        let a = crate::ModelActivity::load(text).unwrap();
        let mut p = a.defaults();
        p.set_text("t_end", "0.5 s").unwrap();
        let model = a.model();
        let values: Vec<f64> = model.params.iter().map(|q| p.num(&q.name)).collect();
        for (scheme, method) in [
            (Scheme::Euler, dynlab_core::Method::Euler),
            (Scheme::Heun, dynlab_core::Method::Heun),
        ] {
            let plan = plan(model, &values, scheme, 1e-3).unwrap();
            let run = a
                .run(
                    &p,
                    &Numerics {
                        method,
                        dt: Some(1e-3),
                        ..Numerics::default()
                    },
                )
                .unwrap();
            assert_eq!(plan.rows.len(), run.table.rows());
            for (c, column) in plan.columns.iter().enumerate() {
                let Some(col) = run.table.column(&column.name) else {
                    continue;
                };
                if !matches!(column.role, Role::Time | Role::State | Role::Output) {
                    continue;
                }
                for (row, want) in plan.rows.iter().zip(&col.values) {
                    let Cell::Formula { value, .. } = &row[c] else {
                        panic!("{} is not a formula", column.name)
                    };
                    assert!(
                        (value - want).abs() <= 1e-12 * want.abs().max(1.0),
                        "{scheme:?} {}: {value} vs {want}",
                        column.name
                    );
                }
            }
            // Heun has predictor columns except in its last row.
            let widths: HashSet<usize> = plan.rows.iter().map(Vec::len).collect();
            assert_eq!(widths.len(), if scheme == Scheme::Heun { 2 } else { 1 });
        }
    }

    #[test]
    fn refuses_a_bad_step_and_a_huge_grid() {
        let text = crate::builtin::builtin_model("whirling-mass").unwrap();
        let model = Model::parse(text).unwrap();
        let values = model.default_values();
        assert_eq!(
            plan(&model, &values, Scheme::Euler, 0.0).unwrap_err().field,
            "dt"
        );
        let e = plan(&model, &values, Scheme::Euler, 1e-6).unwrap_err();
        assert!(e.message.contains("too large"), "{e}");
    }
}
