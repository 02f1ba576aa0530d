//! Measurement tables: CSV whose headers carry their units, `L [ft]`, `T [s]`,
//! `theta0 [deg]`; a header without brackets is in SI. Values are read into SI with the
//! same unit parser as the activities' parameters.
//!
//! ```
//! use dynlab_analysis::table::Table;
//! use dynlab_activities::units::Dimension;
//! let t = Table::parse("L [ft],T [s]\n15,4.3\n20,4.95\n").unwrap();
//! let l = t.quantity("L", Dimension::Length).unwrap().unwrap();
//! assert!((l[0] - 4.572).abs() < 1e-12);
//! ```

use crate::AnalysisError;
use dynlab_activities::units::{Dimension, parse_quantity};

/// A column as read: name, the unit text of its header, the cells.
#[derive(Debug, Clone, PartialEq)]
pub struct Column {
    /// The name before the brackets.
    pub name: String,
    /// The unit inside the brackets ("" for SI).
    pub unit: String,
    /// The cells, trimmed.
    pub cells: Vec<String>,
}

/// A measurement table.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// The columns, in file order.
    pub columns: Vec<Column>,
}

impl Table {
    /// Reads CSV text. Blank lines and lines starting with `#` are skipped.
    pub fn parse(text: &str) -> Result<Table, AnalysisError> {
        // The kept lines, and for each its line number in the file (for the messages).
        let mut body = String::new();
        let mut line_of = Vec::new();
        for (i, l) in text.lines().enumerate() {
            if !l.trim().is_empty() && !l.trim_start().starts_with('#') {
                body.push_str(l);
                body.push('\n');
                line_of.push(i + 1);
            }
        }
        if body.is_empty() {
            return Err(AnalysisError::new(
                "csv",
                "the file is empty: a header line (name [unit], …) and rows of numbers were expected",
            ));
        }
        let in_file = |pos: Option<&csv::Position>| {
            pos.and_then(|p| line_of.get((p.line() as usize).saturating_sub(1)))
                .copied()
        };
        let mut reader = csv::ReaderBuilder::new()
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(body.as_bytes());
        let headers = reader
            .headers()
            .map_err(|e| AnalysisError::new("csv", e.to_string()))?
            .clone();
        let mut columns: Vec<Column> = headers
            .iter()
            .map(|h| {
                let (name, unit) = match h.split_once('[') {
                    Some((n, u)) => (n.trim(), u.trim_end_matches(']').trim()),
                    None => (h.trim(), ""),
                };
                Column {
                    name: name.to_string(),
                    unit: unit.to_string(),
                    cells: Vec::new(),
                }
            })
            .collect();
        for record in reader.records() {
            let record = record.map_err(|e| {
                let at = in_file(e.position()).map_or(String::new(), |l| format!("line {l}: "));
                AnalysisError::new("csv", format!("{at}{e}"))
            })?;
            if record.len() != columns.len() {
                let line = in_file(record.position()).unwrap_or(0);
                return Err(AnalysisError::new(
                    "csv",
                    format!(
                        "line {line}: {} value{}, but the header names {} column{} ({})",
                        record.len(),
                        if record.len() == 1 { "" } else { "s" },
                        columns.len(),
                        if columns.len() == 1 { "" } else { "s" },
                        headers.iter().collect::<Vec<_>>().join(", ")
                    ),
                ));
            }
            for (c, cell) in columns.iter_mut().zip(record.iter()) {
                c.cells.push(cell.to_string());
            }
        }
        if columns.iter().all(|c| c.cells.is_empty()) {
            return Err(AnalysisError::new(
                "csv",
                "the table has a header but no rows",
            ));
        }
        Ok(Table { columns })
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.columns.first().map_or(0, |c| c.cells.len())
    }

    /// The column called `name` (case-insensitive).
    pub fn column(&self, name: &str) -> Option<&Column> {
        self.columns
            .iter()
            .find(|c| c.name.eq_ignore_ascii_case(name))
    }

    /// The column's values in SI units of `dim`, or None if there is no such column.
    /// Empty cells are refused: a measurement table has no gaps.
    pub fn quantity(&self, name: &str, dim: Dimension) -> Result<Option<Vec<f64>>, AnalysisError> {
        let Some(c) = self.column(name) else {
            return Ok(None);
        };
        let scale = if c.unit.is_empty() {
            1.0
        } else {
            parse_quantity(&format!("1 {}", c.unit), dim)
                .map_err(|e| AnalysisError::new(&c.name, format!("the unit [{}] {e}", c.unit)))?
        };
        c.cells
            .iter()
            .enumerate()
            .map(|(i, cell)| {
                let v: f64 = cell.parse().map_err(|_| {
                    AnalysisError::new(&c.name, format!("row {}: '{cell}' is not a number", i + 1))
                })?;
                if !v.is_finite() {
                    return Err(AnalysisError::new(
                        &c.name,
                        format!("row {}: not finite", i + 1),
                    ));
                }
                Ok(v * scale)
            })
            .collect::<Result<Vec<f64>, _>>()
            .map(Some)
    }

    /// Like [`Table::quantity`], for a column that must be there.
    pub fn require(
        &self,
        name: &str,
        dim: Dimension,
        what: &str,
    ) -> Result<Vec<f64>, AnalysisError> {
        self.quantity(name, dim)?.ok_or_else(|| {
            let have: Vec<&str> = self.columns.iter().map(|c| c.name.as_str()).collect();
            AnalysisError::new(
                name,
                format!(
                    "needs a column '{name}' ({what}); the table has {}",
                    have.join(", ")
                ),
            )
        })
    }
}
