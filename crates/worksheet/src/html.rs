//! A printable sheet for a paper class: the team's numbers and the questions, then the
//! key on a page of its own (CSS `break-before: page`), as one self-contained HTML page.

use crate::key::{Key, KeyAnswer, letter};
use crate::sheet::{QuestionKind, Worksheet};
use dynlab_activities::param::fmt_num;

/// Escapes text for HTML.
fn esc(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

const STYLE: &str = "body{font-family:Georgia,serif;max-width:46em;margin:2em auto;line-height:1.45}\
h1{font-size:1.5em;margin-bottom:0}.meta{color:#555}\
table{border-collapse:collapse;margin:1em 0}td,th{border:1px solid #999;padding:.25em .6em;text-align:left}\
ol li{margin:0 0 1.4em}.answer{display:block;border-bottom:1px solid #000;height:1.6em;width:60%}\
.unit{color:#555}.key{break-before:page;page-break-before:always}\
@media print{body{margin:0}}";

/// The sheet of `key`'s variant, with the key on a separate printed page.
pub fn print_html(ws: &Worksheet, key: &Key) -> String {
    let variant = key.variant();
    let mut h = String::new();
    h += "<!DOCTYPE html>\n<html lang=\"en\"><head><meta charset=\"utf-8\">";
    h += &format!(
        "<title>{} — team {}</title><style>{STYLE}</style></head><body>\n",
        esc(&ws.title),
        key.seed
    );
    h += &format!(
        "<h1>{}</h1>\n<p class=\"meta\">Activity {} · worksheet {} · team (seed) {} · Name(s): ____________________</p>\n",
        esc(&ws.title),
        esc(ws.activity.id()),
        esc(&ws.id),
        key.seed
    );
    if !ws.intro.is_empty() {
        h += &format!("<p>{}</p>\n", esc(&ws.fill(&variant, &ws.intro)));
    }
    if !key.given.is_empty() {
        h += "<h2>Your numbers</h2>\n<table><tr><th>parameter</th><th>value</th><th>meaning</th></tr>\n";
        for g in &key.given {
            let meaning = ws
                .activity
                .params()
                .iter()
                .find(|p| p.name == g.param || g.param.starts_with(&format!("{}_", p.name)))
                .map_or("", |p| p.meaning);
            h += &format!(
                "<tr><td>{}</td><td>{}</td><td>{}</td></tr>\n",
                esc(&g.param),
                esc(&g.text),
                esc(meaning)
            );
        }
        h += "</table>\n";
    }
    h += "<h2>Questions</h2>\n<ol>\n";
    for q in &ws.questions {
        h += &format!(
            "<li id=\"q-{}\"><p>{} <span class=\"unit\">[{} pt]</span></p>",
            esc(&q.id),
            esc(&ws.fill(&variant, &q.text)),
            fmt_num(q.points)
        );
        match &q.kind {
            QuestionKind::Numeric(spec) => {
                let unit = if spec.unit.text.is_empty() {
                    String::new()
                } else {
                    format!(" <span class=\"unit\">({})</span>", esc(&spec.unit.text))
                };
                h += &format!("<span class=\"answer\"></span>{unit}");
            }
            QuestionKind::Choice { choices, .. } => {
                h += "<ul style=\"list-style:none\">";
                for (k, c) in choices.iter().enumerate() {
                    h += &format!("<li>☐ ({}) {}</li>", letter(k + 1), esc(c));
                }
                h += "</ul>";
            }
            QuestionKind::Text { .. } => {
                h += "<span class=\"answer\"></span><span class=\"answer\"></span><span class=\"answer\"></span>";
            }
            QuestionKind::Plot { .. } => {
                h += "<p class=\"unit\">Attach the plot; write its title here:</p><span class=\"answer\"></span>";
            }
        }
        h += "</li>\n";
    }
    h += "</ol>\n";

    h += &format!(
        "<section class=\"key\"><h1>Key — {} — team {}</h1>\n<table><tr><th>question</th><th>answer</th><th>computed with</th><th>points</th></tr>\n",
        esc(&ws.title),
        key.seed
    );
    for (i, a) in key.answers.iter().enumerate() {
        let how = match &a.answer {
            KeyAnswer::Numeric { numerics, .. } => numerics.clone(),
            KeyAnswer::Choice { .. } | KeyAnswer::Plot { .. } => String::new(),
            KeyAnswer::Text { .. } => "instructor".into(),
        };
        h += &format!(
            "<tr><td>{}. {}</td><td>{}</td><td>{}</td><td>{}</td></tr>\n",
            i + 1,
            esc(&a.question),
            esc(&a.answer.text()),
            esc(&how),
            fmt_num(a.points)
        );
    }
    h += "</table>\n</section>\n</body></html>\n";
    h
}
