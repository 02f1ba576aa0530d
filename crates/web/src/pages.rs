//! The pages: HTML rendered from templates, so the head, the header and the footer exist
//! once.
//!
//! Every page extends `base.html` (in `crates/web/templates/`), which holds the doctype,
//! the `<head>` (charset, viewport, favicon, `app.css`, `common.js`), the header with the
//! brand, and the one footer (the site's links, uPlot's licence, the API). A page fills
//! its blocks:
//!
//! | block | what goes in it |
//! |---|---|
//! | `title` | the document's title (default `dynlab`) |
//! | `styles` | stylesheets before `app.css` (a library's, which `app.css` adjusts) |
//! | `head` | the page's scripts, after `common.js` (all `defer`: they run in order) |
//! | `body_attrs` | attributes of `<body>`, each with a leading space |
//! | `nav` | after the brand: the breadcrumb, `<nav aria-label="breadcrumb">` |
//! | `main` | the page's `<main>` element, with its own id and class |
//! | `foot_extra` | more links at the end of the footer, each after a ` · ` |
//!
//! `activity.html` adds blocks of its own, through which `model.html` (`/models`) and
//! `worksheet.html` (`/activities/{id}/worksheet`) are the activity page with their parts
//! in it: `scripts` (before `activity.js`), `main_class`, `crumbs`, `after_summary`,
//! `problem`, `results_card` and `after_output`. `worksheet.html` in turn has `ws_team`
//! (the line above the questions: whose numbers these are) and `ws_about` (the note
//! below them: where the answers are kept), through which the classroom's assignment
//! page is the worksheet page with a team's numbers and its answers kept by the server
//! (`worksheet.js` takes its backend from the page: see that file).
//!
//! The templates are embedded in the binary (rust-embed, as the assets are), so the server
//! needs nothing on disk at run time. This crate's pages are static: each is rendered once,
//! at its first request, and kept. A template that does not render is our defect, not the
//! visitor's: the answer is a 500 refusal in the API's JSON that says so, never a panic.
//!
//! Another crate adds pages of its own by extending `base.html`: it makes an
//! [`environment_with`] its own templates, which are looked up first, and renders them with
//! [`render`] (or renders to a string and answers with [`html`]). The environment trims
//! the newline after a block tag and the indentation before one (`trim_blocks`,
//! `lstrip_blocks`; the file's last newline stays), so a template reads like the HTML it
//! makes; a variable it prints is
//! HTML-escaped (the names end in `.html`), and one it does not have is an error
//! (`SemiStrict`: only `{% if x %}` may test a missing `x`). The engine is
//! [`minijinja`], re-exported so both crates use the same one; it has `extends`, blocks,
//! `include` and `import`, and the filters `escape` and `safe`; a crate that needs more of
//! Jinja's filters turns on minijinja's `builtins` feature in its own dependency line.
//!
//! ```
//! use axum::http::StatusCode;
//! use dynlab_web::pages;
//! use dynlab_web::pages::minijinja::context;
//!
//! const CLASS: &str = r#"{% extends "base.html" %}
//! {% block title %}{{ name }} — dynlab{% endblock %}
//! {% block nav %}
//!   <nav aria-label="breadcrumb"><a href="/">Activities</a> › <span>{{ name }}</span></nav>
//! {% endblock %}
//! {% block main %}
//! <main id="main" class="index">
//!   <h1>{{ name }}</h1>
//! </main>
//! {% endblock %}
//! "#;
//! let env = pages::environment_with(|name| (name == "class.html").then(|| CLASS.to_string()));
//! let page = env
//!     .get_template("class.html")
//!     .and_then(|t| t.render(context! { name => "Physics 2 & lab" }))
//!     .unwrap();
//! assert!(page.starts_with("<!doctype html>"));
//! assert!(page.contains("<title>Physics 2 &amp; lab — dynlab</title>"));
//! assert!(page.contains("<main id=\"main\" class=\"index\">\n  <h1>Physics 2 &amp; lab</h1>"));
//! assert_eq!(page.matches("<footer class=\"foot\">").count(), 1);
//!
//! // As a response: the page with its headers, or the 500 refusal if it does not render.
//! let response = pages::render(&env, "class.html", StatusCode::OK, context! { name => "P2" });
//! assert_eq!(response.status(), StatusCode::OK);
//! assert_eq!(response.headers()["cache-control"], "no-cache");
//! let broken = pages::render(&env, "no-such.html", StatusCode::OK, ());
//! assert_eq!(broken.status(), StatusCode::INTERNAL_SERVER_ERROR);
//! ```

use crate::error::ApiError;
use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use minijinja::syntax::SyntaxConfig;
use minijinja::{Environment, UndefinedBehavior};
use rust_embed::Embed;
use std::sync::OnceLock;

pub use minijinja;

#[derive(Embed)]
#[folder = "templates/"]
struct Templates;

/// The source of the embedded template `name` (`"base.html"`, `"activity.html"`, …), or
/// None if there is no such template (or it is not UTF-8, which the tests rule out).
pub fn template_source(name: &str) -> Option<String> {
    String::from_utf8(Templates::get(name)?.data.into_owned()).ok()
}

/// The names of the embedded templates, sorted.
pub fn template_names() -> Vec<String> {
    let mut names: Vec<String> = Templates::iter().map(|n| n.into_owned()).collect();
    names.sort();
    names
}

/// [`template_source`] as a minijinja loader: `env.set_loader(dynlab_web::pages::loader)`.
/// To look up templates of your own first, see [`environment_with`].
pub fn loader(name: &str) -> Result<Option<String>, minijinja::Error> {
    Ok(template_source(name))
}

/// An environment with this crate's templates and its settings (see the module's
/// comment): the one its own pages are rendered with.
pub fn environment() -> Environment<'static> {
    let mut env = Environment::new();
    // The builder fails only on clashing delimiters, and these are the defaults; were it
    // to fail, the pages would render the same with more blank lines.
    if let Ok(syntax) = SyntaxConfig::builder()
        .trim_blocks(true)
        .lstrip_blocks(true)
        .keep_trailing_newline(true)
        .build()
    {
        env.set_syntax(syntax);
    }
    env.set_undefined_behavior(UndefinedBehavior::SemiStrict);
    env.set_loader(loader);
    env
}

/// [`environment`] with templates of your own, looked up by name before this crate's: a
/// template of yours may extend `base.html` (or `activity.html`), and one of yours with
/// the same name as ours replaces it for your pages.
pub fn environment_with<F>(own: F) -> Environment<'static>
where
    F: Fn(&str) -> Option<String> + Send + Sync + 'static,
{
    let mut env = environment();
    env.set_loader(move |name| Ok(own(name).or_else(|| template_source(name))));
    env
}

/// A page as the answer: `status`, `Content-Type: text/html; charset=utf-8` and
/// `Cache-Control: no-cache` (the page changes with every build, so the browser
/// revalidates it).
pub fn html(status: StatusCode, body: String) -> Response {
    (
        status,
        [
            (header::CONTENT_TYPE, "text/html; charset=utf-8"),
            (header::CACHE_CONTROL, "no-cache"),
        ],
        body,
    )
        .into_response()
}

/// The template `name` of `env` rendered with `context` as the answer with `status`
/// ([`html`]), or, if it does not render (a missing template, a syntax error, an undefined
/// variable), the 500 refusal [`defect`].
pub fn render(
    env: &Environment<'_>,
    name: &str,
    status: StatusCode,
    context: impl Into<minijinja::Value>,
) -> Response {
    match render_string(env, name, context) {
        Ok(body) => html(status, body),
        Err(message) => defect(message),
    }
}

/// The 500 refusal for a page that could not be rendered, in the API's JSON, with what
/// went wrong: the template is ours, so this is a defect to report, not the visitor's
/// fault.
pub fn defect(message: String) -> Response {
    ApiError {
        status: StatusCode::INTERNAL_SERVER_ERROR,
        message: format!("{message} (a defect, please report it)"),
        field: None,
    }
    .into_response()
}

/// The template rendered, or what went wrong in a sentence: the error with its causes (an
/// error inside an extended template is the cause of the page's).
fn render_string(
    env: &Environment<'_>,
    name: &str,
    context: impl Into<minijinja::Value>,
) -> Result<String, String> {
    env.get_template(name)
        .and_then(|t| t.render(context))
        .map_err(|e| {
            let mut message = format!("the page {name} could not be rendered: {e}");
            let mut cause = std::error::Error::source(&e);
            while let Some(c) = cause {
                message.push_str(&format!(": {c}"));
                cause = c.source();
            }
            message
        })
}

/// This crate's environment, made once.
fn ours() -> &'static Environment<'static> {
    static ENV: OnceLock<Environment<'static>> = OnceLock::new();
    ENV.get_or_init(environment)
}

/// One of this crate's static pages: `name` rendered once, at the first request that asks
/// for it, into `cell`, then the same text for every request (a failure is kept too: the
/// templates are in the binary, so it would fail the same way again).
fn once(
    cell: &'static OnceLock<Result<String, String>>,
    name: &str,
    status: StatusCode,
) -> Response {
    match cell.get_or_init(|| render_string(ours(), name, ())) {
        Ok(body) => html(status, body.clone()),
        Err(message) => defect(message.clone()),
    }
}

/// `GET /`: the index of the activities.
pub(crate) async fn index() -> Response {
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "index.html", StatusCode::OK)
}

/// `GET /activities/{id}`: the activity page (it reads its id from the URL and fetches
/// the rest from the API); an unknown id gets the not-found page with a 404.
pub(crate) async fn activity(Path(id): Path<String>) -> Response {
    if dynlab_activities::find(&id).is_none() {
        return not_found();
    }
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "activity.html", StatusCode::OK)
}

/// `GET /activities/{id}/worksheet`: the activity page with its worksheet beside it
/// (`worksheet.js` reads the seed from the URL and the questions from the API); an
/// activity without a worksheet gets the not-found page.
pub(crate) async fn worksheet(Path(id): Path<String>) -> Response {
    if crate::worksheet::for_activity(&id).is_none() {
        return not_found();
    }
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "worksheet.html", StatusCode::OK)
}

/// `GET /models`: the model editor, which is the activity page with the editor in it
/// (the model travels in the URL's fragment, which the server never sees).
pub(crate) async fn models() -> Response {
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "model.html", StatusCode::OK)
}

/// `GET /video`: the video-analysis page (everything runs in the browser).
pub(crate) async fn video() -> Response {
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "video.html", StatusCode::OK)
}

/// `GET /analysis`: the data-analysis page (tables typed or opened in the browser, sent
/// to the analysis API as text).
pub(crate) async fn analysis() -> Response {
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "analysis.html", StatusCode::OK)
}

/// The not-found page, with a 404.
pub(crate) fn not_found() -> Response {
    static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
    once(&PAGE, "404.html", StatusCode::NOT_FOUND)
}
