//! Measurement tables: CSV whose headers carry their units, `L [ft]`, `T [s]`,
//! `theta0 [deg]`; a header without brackets is in SI. Values are read into SI with the
//! same unit parser as the activities' parameters.
//!
//! The columns are separated by commas, or by semicolons or tabs: the separator is the
//! one the header line uses most. Spreadsheets in the many locales that write decimals
//! with a comma (Excel in German, French, Spanish…) save "CSV" with semicolons and
//! `5,0` for 5.0, so in a semicolon-separated file a decimal comma is read as a point.
//! A UTF-8 byte-order mark (Excel's "CSV UTF-8") is skipped, by the `csv` crate. Two
//! columns with one name are refused: which of them an analysis would read is a guess.
//!
//! ```
//! use dynlab_analysis::table::Table;
//! let excel = Table::parse("L [m];T [s]\n2,5;3,17\n").unwrap();
//! assert_eq!(excel, Table::parse("L [m],T [s]\n2.5,3.17\n").unwrap());
//! ```
//!
//! ```
//! use dynlab_analysis::table::Table;
//! use dynlab_activities::units::Dimension;
//! let t = Table::parse("L [ft],T [s]\n15,4.3\n20,4.95\n").unwrap();
//! let l = t.quantity("L", Dimension::LENGTH).unwrap().unwrap();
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

/// The most rows a table may have: 100 000, the most points a fit takes
/// ([`crate::fit::MAX_POINTS`]), and far more trials or drops than any experiment makes.
pub const MAX_ROWS: usize = 100_000;

/// The column separator of a file whose header line is `header`: the most frequent of
/// comma, semicolon and tab outside double quotes; a comma when there is none or a tie.
fn separator(header: &str) -> u8 {
    let mut counts = [(b',', 0usize), (b';', 0), (b'\t', 0)];
    let mut quoted = false;
    for b in header.bytes() {
        if b == b'"' {
            quoted = !quoted;
        } else if !quoted && let Some(c) = counts.iter_mut().find(|(s, _)| *s == b) {
            c.1 += 1;
        }
    }
    // max_by_key keeps the last of equal counts: reversed, a tie goes to the comma.
    counts
        .iter()
        .rev()
        .max_by_key(|(_, n)| *n)
        .map_or(b',', |(s, _)| *s)
}

/// A cell of a semicolon-separated file with its decimal comma made a point (`5,0` →
/// `5.0`, `-1,5e3` → `-1.5e3`), when that makes it a number; any other cell as it is.
fn decimal_point(cell: &str) -> String {
    if cell.matches(',').count() == 1 && !cell.contains('.') {
        let dotted = cell.replace(',', ".");
        if dotted.parse::<f64>().is_ok() {
            return dotted;
        }
    }
    cell.to_string()
}

impl Table {
    /// Reads CSV text (comma, semicolon or tab separated; see the module notes). Blank
    /// lines and lines starting with `#` are skipped.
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
        let sep = separator(body.lines().next().unwrap_or_default());
        let mut reader = csv::ReaderBuilder::new()
            .delimiter(sep)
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
        // The analyses find a column by its name, ignoring case: two of one name would
        // leave it to chance which is read.
        for (j, c) in columns.iter().enumerate() {
            if let Some(k) = columns[..j]
                .iter()
                .position(|d| !c.name.is_empty() && d.name.eq_ignore_ascii_case(&c.name))
            {
                return Err(AnalysisError::new(
                    "csv",
                    format!(
                        "the header names the column '{}' twice (columns {} and {}: '{}' and '{}'); rename or remove one",
                        c.name,
                        k + 1,
                        j + 1,
                        headers.get(k).unwrap_or_default(),
                        headers.get(j).unwrap_or_default()
                    ),
                ));
            }
        }
        let mut rows = 0;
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
            rows += 1;
            if rows > MAX_ROWS {
                return Err(AnalysisError::new(
                    "csv",
                    format!(
                        "the table has more than {MAX_ROWS} rows, the most that is read (thin the data, e.g. every 10th row)"
                    ),
                ));
            }
            for (c, cell) in columns.iter_mut().zip(record.iter()) {
                c.cells.push(if sep == b';' {
                    decimal_point(cell)
                } else {
                    cell.to_string()
                });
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
                    // A decimal comma in a comma- or tab-separated file cannot be told
                    // from a thousands separator; say how to write it.
                    let hint = if cell.contains(',') {
                        " (write decimals with a point, or save the file with ';' between the columns)"
                    } else {
                        ""
                    };
                    AnalysisError::new(
                        &c.name,
                        format!("row {}: '{cell}' is not a number{hint}", i + 1),
                    )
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
