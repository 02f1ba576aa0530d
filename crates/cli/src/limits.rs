//! The command line's budgets: how much one command may ask for.
//!
//! Every count a command takes from its flags, and every file it reads, is bounded
//! before anything is allocated or run. A typo (`--samples 100000000`) or a hostile
//! value gets a one-line refusal that names the flag or the file and the limit, instead
//! of a panic on a capacity overflow, an abort when memory runs out, or a run that goes
//! on for hours. The limits are far above anything a course asks for (the defaults are
//! 2 to 1000 times smaller); each says what it protects and what a command costs at the
//! limit, measured on a release build on one core of a 2-core machine.
//!
//! Single values are checked by clap while the arguments are parsed (the value parsers
//! below), so `--help` and the refusal agree; counts of lists (`--ic`, `--dt` of
//! `compare`, `--vary`) and their products are checked by the commands first thing.
//! The libraries bound what they are given too ([`dynlab_analysis::fit::MAX_POINTS`],
//! [`dynlab_analysis::table::MAX_ROWS`], the sweep's and the GIF's limits); these are
//! the command line's, tighter where a command multiplies them.

use crate::Failure;
use std::io::Read;
use std::path::Path;

/// `--samples` of `run` and `solve`: time points per run. A million take about 0.5 GB
/// and 6 s (slider-crank 536 MB, 6.4 s; a double pendulum 427 MB, 4.7 s) and still fit
/// a spreadsheet's 1 048 576 rows.
pub const MAX_SAMPLES: usize = 1_000_000;

/// `--samples` times the number of runs (one per `--ic`): the time points held at once.
/// Two slider-crank runs of a million points, written as CSV, take 692 MB and 12 s.
pub const MAX_TOTAL_SAMPLES: usize = 2_000_000;

/// `--ic`: initial conditions, one run each, all drawn over each other in the plots and
/// the animation (more than 20 curves cannot be told apart).
pub const MAX_RUNS: usize = 20;

/// `--samples` of `check`: random points. A double pendulum takes 150 µs a point: 15 s
/// and 75 MB for this many (the default is 1000).
pub const MAX_CHECK_SAMPLES: usize = 100_000;

/// `--threads` of `sweep`: far more than the cores of any lab machine; each thread is a
/// stack of its own.
pub const MAX_THREADS: usize = 256;

/// N of one `--vary NAME=FROM..TO:N`: more points than a plot 800 px wide can show.
pub const MAX_AXIS_POINTS: usize = 10_000;

/// The points of a whole sweep (the product of its N): a 316 × 316 heat map. An
/// elastic-pendulum run takes 1.4 ms and a slider-crank run 3 ms, so this many take 2 to
/// 5 minutes on one core.
pub const MAX_GRID_POINTS: usize = 100_000;

/// Entries of `compare --dt` and of `compare --methods`: every method runs at every
/// step, each run timed for at least 20 ms, so 20 × 20 runs take 8 s or more.
pub const MAX_COMPARE_LIST: usize = 20;

/// Cells of the tables `--xlsx` writes (rows × columns over every run's tables): the
/// workbook is built in memory at about 190 bytes a cell, so 200 000 rows of the elastic
/// pendulum's 9 columns take 346 MB and 6 s. Without the bound, `--samples 1000000` with
/// two runs took 3.4 GB and 43 s.
pub const MAX_WORKBOOK_CELLS: usize = 2_000_000;

/// A model file (TOML): the largest in the repository is 9 KB.
pub const MAX_MODEL_BYTES: u64 = 1 << 20;

/// A worksheet file (TOML): the library's own bound, [`dynlab_worksheet::MAX_BYTES`].
pub const MAX_WORKSHEET_BYTES: u64 = dynlab_worksheet::MAX_BYTES as u64;

/// `worksheet check --seeds`: keys computed. A key of the slowest shipped worksheet
/// (elastic pendulum: a few DOP853 and Euler runs) takes about 10 ms, so this many take
/// a minute or two.
pub const MAX_WORKSHEET_SEEDS: usize = 10_000;

/// `answer --tried` and `--earlier`: entries of a team's history (a question allows at
/// most [`dynlab_worksheet::MAX_ATTEMPTS`] attempts, so more only repeat).
pub const MAX_ANSWER_HISTORY: usize = 100;

/// A measurement table (CSV) or a video project: 100 000 rows of a few columns, the most
/// an analysis reads ([`dynlab_analysis::table::MAX_ROWS`]), are about 5 MB.
pub const MAX_DATA_BYTES: u64 = 16 << 20;

/// A whole number from `min` to `max` for clap: `what` names the unit of the count.
fn count(text: &str, min: usize, max: usize, what: &str) -> Result<usize, String> {
    let t = text.trim();
    match t.parse::<usize>() {
        Ok(n) if n < min => Err(format!("needs at least {min} {what}, got {n}")),
        Ok(n) if n > max => Err(format!("at most {max} {what}, got {n}")),
        Ok(n) => Ok(n),
        // Digits that do not fit a usize are over any limit.
        Err(_) if !t.is_empty() && t.bytes().all(|b| b.is_ascii_digit()) => {
            Err(format!("at most {max} {what}, got {t}"))
        }
        Err(_) => Err(format!(
            "expected a whole number of {what} from {min} to {max}"
        )),
    }
}

/// The value parser of `--samples` (run, solve).
pub fn samples(text: &str) -> Result<usize, String> {
    count(text, 2, MAX_SAMPLES, "time points")
}

/// The value parser of `check --samples`.
pub fn check_samples(text: &str) -> Result<usize, String> {
    count(text, 1, MAX_CHECK_SAMPLES, "points")
}

/// The value parser of `worksheet check --seeds`.
pub fn worksheet_seeds(text: &str) -> Result<u64, String> {
    count(text, 1, MAX_WORKSHEET_SEEDS, "seeds").map(|n| n as u64)
}

/// The value parser of `sweep --threads`.
pub fn threads(text: &str) -> Result<usize, String> {
    count(text, 1, MAX_THREADS, "threads")
}

/// `--ic` and `--samples` together: at most [`MAX_RUNS`] runs and
/// [`MAX_TOTAL_SAMPLES`] time points in all.
pub fn check_runs(ics: usize, samples: Option<usize>) -> Result<(), Failure> {
    if ics > MAX_RUNS {
        return Err(Failure::Input(format!(
            "--ic: at most {MAX_RUNS} initial conditions (one run each), got {ics}"
        )));
    }
    let runs = ics.max(1);
    if let Some(n) = samples
        && n.saturating_mul(runs) > MAX_TOTAL_SAMPLES
    {
        return Err(Failure::Input(format!(
            "--samples: {n} time points in each of {runs} runs (--ic) are {} in all; at most {MAX_TOTAL_SAMPLES}",
            n.saturating_mul(runs)
        )));
    }
    Ok(())
}

/// The N of each `--vary NAME=FROM..TO:N`, checked before the axes are built: one or two
/// axes, each N at most [`MAX_AXIS_POINTS`], their product at most
/// [`MAX_GRID_POINTS`]. A malformed text is left to the axis parser to explain.
pub fn check_grid(vary: &[String]) -> Result<(), Failure> {
    if vary.len() > 2 {
        return Err(Failure::Input(format!(
            "--vary: sweep one or two parameters, got {}",
            vary.len()
        )));
    }
    let mut points: usize = 1;
    for v in vary {
        let Some((_, n)) = v.rsplit_once(':') else {
            continue;
        };
        let n = n.trim();
        let Ok(n) = n.parse::<usize>().or_else(|e| {
            if !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()) {
                Ok(usize::MAX)
            } else {
                Err(e)
            }
        }) else {
            continue;
        };
        if n > MAX_AXIS_POINTS {
            let shown = v.rsplit_once(':').map_or("", |(_, n)| n.trim());
            return Err(Failure::Input(format!(
                "--vary {v}: at most {MAX_AXIS_POINTS} points per parameter, got {shown}"
            )));
        }
        points = points.saturating_mul(n);
    }
    if points > MAX_GRID_POINTS {
        return Err(Failure::Input(format!(
            "--vary: the grid has {points} points (runs); at most {MAX_GRID_POINTS}"
        )));
    }
    Ok(())
}

/// A comma-separated list flag of `compare` with at most [`MAX_COMPARE_LIST`] entries.
pub fn check_list(flag: &str, text: &str) -> Result<(), Failure> {
    let n = text.split(',').count();
    if n > MAX_COMPARE_LIST {
        return Err(Failure::Input(format!(
            "{flag}: at most {MAX_COMPARE_LIST} entries, got {n}"
        )));
    }
    Ok(())
}

/// `--xlsx`: the tables of `runs` hold at most [`MAX_WORKBOOK_CELLS`] cells.
pub fn check_workbook(runs: &[crate::output::Run]) -> Result<(), Failure> {
    let tables = runs
        .iter()
        .flat_map(|r| std::iter::once(&r.outcome.table).chain(&r.outcome.motion));
    let (mut cells, mut rows) = (0usize, 0usize);
    for t in tables {
        cells = cells.saturating_add(t.rows().saturating_mul(t.columns.len()));
        rows = rows.max(t.rows());
    }
    if cells > MAX_WORKBOOK_CELLS {
        return Err(Failure::Input(format!(
            "--xlsx: the workbook's tables would hold {cells} cells (up to {rows} rows, {} run{}); at most {MAX_WORKBOOK_CELLS}: use fewer --samples (or a larger --dt)",
            runs.len(),
            if runs.len() == 1 { "" } else { "s" }
        )));
    }
    Ok(())
}

/// A byte count for people: `16 MiB`, `1.5 GiB`, `532 bytes`.
fn size(bytes: u64) -> String {
    const UNITS: [(&str, u64); 3] = [("GiB", 1 << 30), ("MiB", 1 << 20), ("KiB", 1 << 10)];
    for (unit, scale) in UNITS {
        if bytes >= scale {
            let v = bytes as f64 / scale as f64;
            return if bytes.is_multiple_of(scale) {
                format!("{v} {unit}")
            } else {
                format!("{v:.1} {unit}")
            };
        }
    }
    format!("{bytes} bytes")
}

/// The text of `path`, refused when it is larger than `limit` bytes: a regular file by
/// its length, before reading; anything else (a device such as /dev/zero, a pipe) by
/// reading at most `limit + 1` bytes. `what` names the file for the messages ("the
/// model file", "the data file").
pub fn read_text(path: &Path, limit: u64, what: &str) -> Result<String, Failure> {
    let name = path.display();
    let cannot = |e: std::io::Error| Failure::Input(format!("cannot read {what} {name}: {e}"));
    let file = std::fs::File::open(path).map_err(cannot)?;
    let meta = file.metadata().map_err(cannot)?;
    let too_large = |size_text: String| {
        Failure::Input(format!(
            "{what} {name} is {size_text}; at most {} ({limit} bytes) is read",
            size(limit)
        ))
    };
    if meta.is_file() && meta.len() > limit {
        return Err(too_large(format!(
            "{} ({} bytes)",
            size(meta.len()),
            meta.len()
        )));
    }
    let mut bytes = Vec::new();
    file.take(limit + 1)
        .read_to_end(&mut bytes)
        .map_err(cannot)?;
    if bytes.len() as u64 > limit {
        return Err(too_large(format!(
            "not a regular file and gives more than {}",
            size(limit)
        )));
    }
    String::from_utf8(bytes).map_err(|e| {
        Failure::Input(format!(
            "cannot read {what} {name}: it is not UTF-8 text (byte {} is not; save it as UTF-8)",
            e.utf8_error().valid_up_to() + 1
        ))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_name_their_limit() {
        assert_eq!(samples("1000"), Ok(1000));
        assert!(samples("1").unwrap_err().contains("at least 2"));
        assert!(
            samples("18446744073709551615")
                .unwrap_err()
                .contains("at most 1000000")
        );
        assert!(
            samples("99999999999999999999999")
                .unwrap_err()
                .contains("at most 1000000")
        );
        assert!(samples("-3").unwrap_err().contains("whole number"));
        assert!(threads("0").unwrap_err().contains("at least 1"));
    }

    #[test]
    fn sizes_read_as_people_write_them() {
        assert_eq!(size(16 << 20), "16 MiB");
        assert_eq!(size(1 << 30), "1 GiB");
        assert_eq!(size(1536), "1.5 KiB");
        assert_eq!(size(12), "12 bytes");
    }

    #[test]
    fn grids_are_bounded_per_axis_and_in_all() {
        assert!(check_grid(&["L=1..2:10000".into()]).is_ok());
        assert!(check_grid(&["L=1..2:10001".into()]).is_err());
        assert!(check_grid(&["L=1..2:400".into(), "g=1..2:400".into()]).is_err());
        assert!(check_grid(&["L=1..2:99999999999999999999999".into()]).is_err());
        // Malformed texts are the axis parser's to explain.
        assert!(check_grid(&["L=1..2".into(), "g=1..2:x".into()]).is_ok());
    }
}
