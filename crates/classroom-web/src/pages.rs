//! The classroom's pages: shells rendered from templates that extend the lab's
//! `base.html` (`dynlab_web::pages`), filled in the browser from the API.
//!
//! A page holds no one's data: the script of each asks the API, which checks who is
//! asking. So a page's HTML is the same for everyone (rendered once and kept), and
//! nothing a page's source shows can be another team's work or a key.
//!
//! | page | for | what |
//! |---|---|---|
//! | `/class` | everyone | join a class, sign in again, staff sign-in; then my assignments (a student) or my classes (staff) |
//! | `/class/setup` | the first instructor | the account made with the setup link's token (in the URL's fragment, never sent to the server in a request line) |
//! | `/class/classes/{id}` | staff | the class: join code, roster, assignments, staff |
//! | `/class/assignments/{id}` | staff | teams, gradebook, per-question statistics, each team's work |
//! | `/class/a/{id}` | a student | the assignment: my team, and the worksheet on the activity page with my team's numbers |
//!
//! Templates live in `crates/classroom-web/templates/`, scripts and styles in
//! `crates/classroom-web/assets/` (served under `/class/assets/`), both embedded.

use axum::extract::Path;
use axum::http::{StatusCode, header};
use axum::response::{IntoResponse, Response};
use dynlab_web::pages;
use rust_embed::Embed;
use std::sync::OnceLock;

#[derive(Embed)]
#[folder = "templates/"]
struct Templates;

#[derive(Embed)]
#[folder = "assets/"]
struct Assets;

fn own_template(name: &str) -> Option<String> {
    Templates::get(name).and_then(|f| String::from_utf8(f.data.into_owned()).ok())
}

/// The environment: the classroom's templates first, then the lab's.
fn environment() -> &'static pages::minijinja::Environment<'static> {
    static ENV: OnceLock<pages::minijinja::Environment<'static>> = OnceLock::new();
    ENV.get_or_init(|| pages::environment_with(own_template))
}

/// A static page: rendered once, kept.
fn page(name: &'static str, cell: &'static OnceLock<Result<String, String>>) -> Response {
    let rendered = cell.get_or_init(|| {
        environment()
            .get_template(name)
            .and_then(|t| t.render(()))
            .map_err(|e| {
                format!("the page {name} does not render (a defect, please report it): {e:#}")
            })
    });
    match rendered {
        Ok(html) => pages::html(StatusCode::OK, html.clone()),
        Err(message) => pages::defect(message.clone()),
    }
}

macro_rules! static_page {
    ($($fn_name:ident => $file:literal),* $(,)?) => {$(
        #[doc = concat!("`", $file, "`.")]
        pub async fn $fn_name() -> Response {
            static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
            page($file, &PAGE)
        }
    )*};
}

static_page!(
    home => "class.html",
    setup => "setup.html",
);

macro_rules! page_with_id {
    ($($fn_name:ident => $file:literal),* $(,)?) => {$(
        #[doc = concat!("`", $file, "` (its script reads the id from the URL).")]
        pub async fn $fn_name(Path(id): Path<String>) -> Response {
            static PAGE: OnceLock<Result<String, String>> = OnceLock::new();
            if id.parse::<i64>().is_err() {
                return pages::render(environment(), "404.html", StatusCode::NOT_FOUND, ());
            }
            page($file, &PAGE)
        }
    )*};
}

page_with_id!(
    staff_class => "staff-class.html",
    staff_assignment => "staff-assignment.html",
    staff_live => "staff-live.html",
    report => "report.html",
    student_assignment => "student-assignment.html",
);

/// `GET /class/assets/{path}`: the classroom's scripts and styles.
pub async fn asset(Path(path): Path<String>) -> Response {
    let kind = match path.rsplit_once('.').map(|(_, e)| e) {
        Some("js") => "text/javascript; charset=utf-8",
        Some("css") => "text/css; charset=utf-8",
        _ => "text/plain; charset=utf-8",
    };
    match Assets::get(&path) {
        Some(f) => (
            [
                (header::CONTENT_TYPE, kind),
                (header::CACHE_CONTROL, "no-cache"),
            ],
            f.data.into_owned(),
        )
            .into_response(),
        None => dynlab_web::ApiError::not_found(format!("no asset '{path}'")).into_response(),
    }
}
