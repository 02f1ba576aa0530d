//! Live-formula sheets in a workbook: the paper's spreadsheet integration, generated.
//!
//! A [`LiveSheet`] is a grid of formula texts and the named input cells they use, built
//! by `dynlab_model::sheet` from a model's equations (this crate does not know models:
//! it writes cells). [`add_live_sheets`] adds two sheets to a workbook:
//!
//! - the inputs sheet (`Inputs`): one row per parameter — name, value (SI), unit, its
//!   workbook defined name, meaning — the value cell in column B carries the defined
//!   name, so every formula reads it by name (`p_k`);
//! - the grid sheet (`Integration`): the notes, a header row `name [unit]`, then one row
//!   per time step of formulas.
//!
//! Each formula is stored with the value dynlab computed for it, and the workbook asks
//! for a full calculation on load (`fullCalcOnLoad`): Excel recalculates when it opens
//! the file; LibreOffice by default shows the stored values of an xlsx until a cell they
//! depend on changes (Data ▸ Calculate ▸ Recalculate Hard, or its option "Recalculation
//! on file load", recomputes all). The LibreOffice test in `crates/cli/tests` edits a
//! parameter's cell inside the file and checks the spreadsheet's own computation.

use rust_xlsxwriter::{Format, Formula, Workbook, XlsxError};

/// A named input cell.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveInput {
    /// The parameter's name in the model (`L0`).
    pub name: String,
    /// The workbook's defined name of its cell (`p_L0`).
    pub defined_name: String,
    /// Its value (SI).
    pub value: f64,
    /// Unit ("" for pure numbers).
    pub unit: String,
    /// One line of meaning.
    pub meaning: String,
}

/// A cell of the grid.
#[derive(Debug, Clone, PartialEq)]
pub enum LiveCell {
    /// A constant.
    Number(f64),
    /// A formula, with its leading `=`, and its value: what a spreadsheet shows until
    /// it recalculates (not written when not finite).
    Formula {
        /// The formula text.
        text: String,
        /// Its value.
        value: f64,
    },
}

/// Two sheets of live formulas.
#[derive(Debug, Clone, PartialEq)]
pub struct LiveSheet {
    /// Name of the inputs sheet.
    pub inputs_sheet: String,
    /// The named inputs, written from row 2 (cell B2, B3, …), in this order.
    pub inputs: Vec<LiveInput>,
    /// Name of the grid sheet.
    pub grid_sheet: String,
    /// Lines of explanation, written from A1 down.
    pub notes: Vec<String>,
    /// Column headers (`R [m]`), written on the row above the first grid row.
    pub header: Vec<String>,
    /// 0-based sheet row of the grid's first row (must leave room for the notes and
    /// the header).
    pub first_row: u32,
    /// The grid, row by row.
    pub rows: Vec<Vec<LiveCell>>,
}

/// Adds the inputs and grid sheets of `live` to `wb`, with a defined name per input.
pub fn add_live_sheets(wb: &mut Workbook, live: &LiveSheet) -> Result<(), XlsxError> {
    if (live.first_row as usize) < live.notes.len() + 1 {
        return Err(XlsxError::ParameterError(format!(
            "the grid starts at row {} but {} lines of notes and a header come first",
            live.first_row,
            live.notes.len()
        )));
    }
    let bold = Format::new().set_bold();
    // Full precision on screen: the point is comparing numbers.
    let digits = Format::new().set_num_format("0.00000000000000E+00");
    let ws = wb.add_worksheet();
    ws.set_name(&live.inputs_sheet)?;
    for (c, h) in ["parameter", "value", "unit", "defined name", "meaning"]
        .iter()
        .enumerate()
    {
        ws.write_string_with_format(0, c as u16, *h, &bold)?;
    }
    for (i, input) in live.inputs.iter().enumerate() {
        let row = 1 + i as u32;
        ws.write_string(row, 0, &input.name)?;
        ws.write_number(row, 1, input.value)?;
        ws.write_string(row, 2, &input.unit)?;
        ws.write_string(row, 3, &input.defined_name)?;
        ws.write_string(row, 4, &input.meaning)?;
    }
    ws.set_column_width(0, 14)?;
    ws.set_column_width(1, 22)?;
    ws.set_column_width(3, 16)?;
    ws.set_column_width(4, 60)?;
    let inputs_sheet = live.inputs_sheet.clone();
    for (i, input) in live.inputs.iter().enumerate() {
        wb.define_name(
            &input.defined_name,
            &format!("='{}'!$B${}", inputs_sheet, 2 + i),
        )?;
    }

    let ws = wb.add_worksheet();
    ws.set_name(&live.grid_sheet)?;
    for (i, note) in live.notes.iter().enumerate() {
        ws.write_string(i as u32, 0, note)?;
    }
    let header_row = live.first_row - 1;
    for (c, h) in live.header.iter().enumerate() {
        ws.write_string_with_format(header_row, c as u16, h, &bold)?;
    }
    for (k, row) in live.rows.iter().enumerate() {
        let r = live.first_row + k as u32;
        for (c, cell) in row.iter().enumerate() {
            match cell {
                LiveCell::Number(v) => ws.write_number(r, c as u16, *v)?,
                LiveCell::Formula { text, value } => {
                    let mut f = Formula::new(text);
                    if value.is_finite() {
                        f = f.set_result(format!("{value:?}"));
                    }
                    ws.write_formula_with_format(r, c as u16, f, &digits)?
                }
            };
        }
    }
    ws.set_freeze_panes(live.first_row, 2)?;
    ws.set_active(true);
    Ok(())
}
