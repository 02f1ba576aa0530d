//! `dynlab worksheet check|key|print` and `dynlab answer`: thin wrappers over
//! [`dynlab_worksheet`], which does every computation and every verdict.

use crate::{Failure, limits};
use dynlab_worksheet::{History, KeyAnswer, Worksheet, check_answer, print_html};
use std::path::{Path, PathBuf};

/// `dynlab worksheet ...`
#[derive(clap::Args)]
pub struct WorksheetArgs {
    #[command(subcommand)]
    command: WorksheetCommand,
}

#[derive(clap::Subcommand)]
enum WorksheetCommand {
    /// Validate a worksheet: every field, every drawn range inside the activity's
    /// parameter bounds, and every key computable for seeds 0 to N−1.
    Check {
        /// The worksheet file (TOML, docs/worksheets.md).
        file: PathBuf,
        /// How many seeds to compute the key of (1 to 10000).
        #[arg(long, default_value = "20", value_parser = limits::worksheet_seeds)]
        seeds: u64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Print a team's variant (its drawn parameters) and the key, with units.
    Key {
        /// The worksheet file.
        file: PathBuf,
        /// The team's seed.
        #[arg(long)]
        seed: u64,
        /// Print one JSON object instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Write a printable HTML sheet for a team, with the key on a separate page.
    Print {
        /// The worksheet file.
        file: PathBuf,
        /// The team's seed.
        #[arg(long)]
        seed: u64,
        /// The HTML file to write.
        #[arg(long, value_name = "FILE.html")]
        html: PathBuf,
        /// Print a JSON summary instead of text.
        #[arg(long)]
        json: bool,
    },
}

/// `dynlab answer FILE --seed N --q ID "12.6 ft/s"`
#[derive(clap::Args)]
pub struct AnswerArgs {
    /// The worksheet file.
    file: PathBuf,
    /// The team's seed.
    #[arg(long)]
    seed: u64,
    /// The question's id.
    #[arg(long = "q", value_name = "ID")]
    question: String,
    /// The answer, with or without a unit (a bare number is in the question's unit).
    #[arg(allow_hyphen_values = true)]
    answer: String,
    /// An earlier attempt at this question, oldest first (repeatable, at most 100): the
    /// attempts used and the credit follow from them.
    #[arg(long, value_name = "TEXT", allow_hyphen_values = true)]
    tried: Vec<String>,
    /// The team's answer to another question, for error carried forward (repeatable,
    /// at most 100): --earlier max_R="0.93 m".
    #[arg(long, value_name = "ID=TEXT", allow_hyphen_values = true)]
    earlier: Vec<String>,
    /// Print the verdict as one JSON object.
    #[arg(long)]
    json: bool,
}

fn load(path: &Path) -> Result<Worksheet, Failure> {
    let text = limits::read_text(path, limits::MAX_WORKSHEET_BYTES, "the worksheet file")?;
    Worksheet::load(&text).map_err(|e| Failure::Input(format!("{}: {e}", path.display())))
}

fn to_json<T: serde::Serialize>(v: &T) -> Result<String, Failure> {
    serde_json::to_string_pretty(v).map_err(|e| Failure::Run(format!("cannot write JSON: {e}")))
}

/// `dynlab worksheet ...`
pub fn worksheet(args: &WorksheetArgs) -> Result<(), Failure> {
    match &args.command {
        WorksheetCommand::Check { file, seeds, json } => check(file, *seeds, *json),
        WorksheetCommand::Key { file, seed, json } => key(file, *seed, *json),
        WorksheetCommand::Print {
            file,
            seed,
            html,
            json,
        } => print(file, *seed, html, *json),
    }
}

fn check(file: &Path, seeds: u64, json: bool) -> Result<(), Failure> {
    let ws = load(file)?;
    let errors: Vec<String> = (0..seeds)
        .filter_map(|s| ws.key(s).err().map(|e| e.to_string()))
        .collect();
    if json {
        println!(
            "{}",
            to_json(&serde_json::json!({
                "worksheet": ws.id,
                "activity": ws.activity.id(),
                "questions": ws.questions.len(),
                "drawn": ws.draws.iter().map(|d| d.param.clone()).collect::<Vec<_>>(),
                "seeds": seeds,
                "ok": errors.is_empty(),
                "errors": errors,
            }))?
        );
    } else if errors.is_empty() {
        println!(
            "{}: ok — worksheet {} on {}, {} questions, {} drawn parameters, keys computed for seeds 0 to {}",
            file.display(),
            ws.id,
            ws.activity.id(),
            ws.questions.len(),
            ws.draws.len(),
            seeds - 1
        );
    }
    if errors.is_empty() {
        Ok(())
    } else {
        let shown: Vec<&str> = errors.iter().take(10).map(String::as_str).collect();
        Err(Failure::Input(format!(
            "{}: {} of {seeds} seeds have no key:\n  {}{}",
            file.display(),
            errors.len(),
            shown.join("\n  "),
            if errors.len() > 10 { "\n  …" } else { "" }
        )))
    }
}

fn key(file: &Path, seed: u64, json: bool) -> Result<(), Failure> {
    let ws = load(file)?;
    let key = ws.key(seed).map_err(|e| Failure::Run(e.to_string()))?;
    if json {
        println!("{}", to_json(&key)?);
        return Ok(());
    }
    println!("{} — worksheet {}, team (seed) {seed}\n", ws.title, ws.id);
    if !key.given.is_empty() {
        println!("Drawn parameters:");
        for g in &key.given {
            println!("  {:<12} {}", g.param, g.text);
        }
        println!();
    }
    println!("Key:");
    let width = key
        .answers
        .iter()
        .map(|a| a.question.len())
        .max()
        .unwrap_or(4);
    for (i, a) in key.answers.iter().enumerate() {
        let how = match &a.answer {
            KeyAnswer::Numeric { numerics, .. } => format!("  ({numerics})"),
            _ => String::new(),
        };
        println!(
            "  {:>2}. {:<width$}  {}{how}",
            i + 1,
            a.question,
            a.answer.text()
        );
    }
    Ok(())
}

fn print(file: &Path, seed: u64, html: &Path, json: bool) -> Result<(), Failure> {
    let ws = load(file)?;
    let key = ws.key(seed).map_err(|e| Failure::Run(e.to_string()))?;
    let page = print_html(&ws, &key);
    std::fs::write(html, &page)
        .map_err(|e| Failure::Run(format!("cannot write {}: {e}", html.display())))?;
    if json {
        println!(
            "{}",
            to_json(
                &serde_json::json!({"wrote": html.display().to_string(), "bytes": page.len(), "seed": seed})
            )?
        );
    } else {
        println!(
            "wrote {} (team {seed}: the sheet, then the key on its own page)",
            html.display()
        );
    }
    Ok(())
}

/// `dynlab answer ...`
pub fn answer(args: &AnswerArgs) -> Result<(), Failure> {
    for (flag, n) in [
        ("--tried", args.tried.len()),
        ("--earlier", args.earlier.len()),
    ] {
        if n > limits::MAX_ANSWER_HISTORY {
            return Err(Failure::Input(format!(
                "{flag}: at most {} entries, got {n}",
                limits::MAX_ANSWER_HISTORY
            )));
        }
    }
    let ws = load(&args.file)?;
    let key = ws.key(args.seed).map_err(|e| Failure::Run(e.to_string()))?;
    let mut history = History::new();
    for t in &args.tried {
        history.push(&args.question, t);
    }
    for e in &args.earlier {
        let (id, text) = e.split_once('=').ok_or_else(|| {
            Failure::Input(format!(
                "--earlier {e}: expected ID=TEXT, e.g. max_R=\"0.93 m\""
            ))
        })?;
        if ws.question(id.trim()).is_none() {
            return Err(Failure::Input(format!(
                "--earlier {e}: no question '{}'",
                id.trim()
            )));
        }
        history.push(id.trim(), text);
    }
    let verdict = check_answer(&ws, &key, &args.question, &history, &args.answer)
        .map_err(|e| Failure::Input(format!("--q: {e}")))?;
    if args.json {
        println!("{}", to_json(&verdict)?);
    } else {
        println!("{}", verdict.message);
    }
    Ok(())
}
